//! The Magnus force on a cluster (Tsuzuki 2021 Eq. 20, SPEC §4): F = ρs |V| min(Γ, qκ) along
//! n × V/|V|, n = ẑ for counter-clockwise spin, with V the lab-frame mean superfluid velocity
//! around the cluster. For a counter-clockwise rigid rotation V = Ω × r it points to the axis.
//! (This follows the paper, not the Kutta–Joukowski sign for a vortex moving through a fluid.)

/// The Magnus force per unit length (dyn/cm) on a cluster of circulation `gamma` (cm²/s) in a
/// superfluid of density `rho_s` (g/cm³) moving at `v` (cm/s) around it, the circulation capped
/// at `q_kappa` = qκ.
pub fn magnus_force(rho_s: f64, v: (f64, f64), gamma: f64, q_kappa: f64) -> (f64, f64) {
    let g = gamma.min(q_kappa).max(0.0);
    // ρs |V| min(Γ, qκ) · ẑ × V/|V| = ρs min(Γ, qκ) (−Vy, Vx)
    (-rho_s * g * v.1, rho_s * g * v.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_to_the_axis_for_counter_clockwise_rotation() {
        let omega = 5.0;
        for &(x, y) in &[(0.03, 0.0), (0.0, -0.02), (-0.01, 0.04), (0.02, 0.02)] {
            let v = (-omega * y, omega * x);
            let f = magnus_force(0.12, v, 1e-3, 1e-3);
            let r: f64 = (x * x + y * y).sqrt();
            let fm = (f.0 * f.0 + f.1 * f.1).sqrt();
            // antiparallel to the position, magnitude ρs Ω r κ
            assert!(((f.0 * x + f.1 * y) / (fm * r) + 1.0).abs() < 1e-12);
            assert!((fm - 0.12 * omega * r * 1e-3).abs() < 1e-15);
        }
    }

    #[test]
    fn circulation_is_capped_at_q_kappa() {
        let a = magnus_force(0.1, (1.0, 0.0), 5e-3, 1e-3);
        let b = magnus_force(0.1, (1.0, 0.0), 1e-3, 1e-3);
        let c = magnus_force(0.1, (1.0, 0.0), 0.5e-3, 1e-3);
        assert_eq!(a, b);
        assert!((c.1 - 0.5 * b.1).abs() < 1e-18);
        assert_eq!(magnus_force(0.1, (0.0, 0.0), 1e-3, 1e-3), (0.0, -0.0));
    }
}
