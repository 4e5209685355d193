//! The rigid rotation that best fits a set of moving points about the origin, shared by the
//! particle fits (`analysis::rotation::omega_fit`) and the vortices' own motion
//! (`vortex::report::vortex_motion`).

/// Ω = Σ (r × v) / Σ r² over (position, velocity) pairs, summed in order: the least-squares
/// angular velocity of a rigid rotation about the origin (rad/s, counter-clockwise positive); 0
/// when every point sits at the origin or there is none.
pub fn omega_fit(points: impl IntoIterator<Item = ((f64, f64), (f64, f64))>) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for ((x, y), (vx, vy)) in points {
        num += x * vy - y * vx;
        den += x * x + y * y;
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn recovers_a_rigid_rotation_and_ignores_a_radial_flow() {
        let om = 3.5;
        let pts: Vec<_> = [(0.1, 0.0), (0.0, -0.2), (-0.05, 0.07)]
            .iter()
            .map(|&(x, y)| ((x, y), (-om * y + 2.0 * x, om * x + 2.0 * y)))
            .collect();
        assert!((super::omega_fit(pts) - om).abs() < 1e-12);
        assert_eq!(super::omega_fit([((0.0, 0.0), (1.0, 1.0))]), 0.0);
        assert_eq!(super::omega_fit(std::iter::empty()), 0.0);
    }
}
