//! Rotating-flow diagnostics: kinetic energy per species, angular momentum, the rigid-rotation fit
//! ω = Σ r v_θ / Σ r² (least-squares slope of the signed azimuthal velocity against radius through
//! the origin, the paper's Fig. 6b with the sense of rotation kept), and the radial speed profile.

use crate::sph::state::{Kind, Snapshot};

/// ½ Σ m v² of one kind (erg/cm).
pub fn kinetic_energy(s: &Snapshot, kind: Kind) -> f64 {
    (0..s.x.len())
        .filter(|&k| s.kind[k] == kind)
        .map(|k| 0.5 * s.mass[k] * (s.vx[k].powi(2) + s.vy[k].powi(2)))
        .sum()
}

/// Σ m (x vy − y vx) of the fluid about the origin (g cm/s per unit length).
pub fn angular_momentum(s: &Snapshot) -> f64 {
    (0..s.x.len())
        .filter(|&k| s.kind[k].is_fluid())
        .map(|k| s.mass[k] * (s.x[k] * s.vy[k] - s.y[k] * s.vx[k]))
        .sum()
}

/// Σ m (x vy − y vx) of one kind about the origin (g cm/s per unit length).
pub fn angular_momentum_of(s: &Snapshot, kind: Kind) -> f64 {
    (0..s.x.len())
        .filter(|&k| s.kind[k] == kind)
        .map(|k| s.mass[k] * (s.x[k] * s.vy[k] - s.y[k] * s.vx[k]))
        .sum()
}

/// Least-squares ω of v_θ = ω r through the origin over particles of one kind (rad/s), v_θ the
/// signed azimuthal velocity (positive counter-clockwise), so r v_θ = x v_y − y v_x: a fluid
/// turning the wrong way fits a negative ω and a radial flow none (a fit of |v| would pass both).
pub fn omega_fit(s: &Snapshot, kind: Kind) -> f64 {
    crate::sph::rotation::omega_fit(
        (0..s.x.len())
            .filter(|&k| s.kind[k] == kind)
            .map(|k| ((s.x[k], s.y[k]), (s.vx[k], s.vy[k]))),
    )
}

/// profile.csv: `bins` radius bins over [0, R] with the mean speed of each species.
pub fn profile_csv(s: &Snapshot, radius: f64, bins: usize, omega: f64) -> String {
    let mut sum = vec![[0.0f64; 2]; bins];
    let mut count = vec![[0usize; 2]; bins];
    for k in 0..s.x.len() {
        let col = match s.kind[k] {
            Kind::Superfluid => 0,
            Kind::Normal => 1,
            Kind::Wall => continue,
        };
        let r = s.x[k].hypot(s.y[k]);
        let b = ((r / radius) * bins as f64) as usize;
        if b < bins {
            sum[b][col] += s.vx[k].hypot(s.vy[k]);
            count[b][col] += 1;
        }
    }
    let mut out = String::from(
        "r_inner_cm,r_outer_cm,r_mid_cm,speed_superfluid,count_superfluid,speed_normal,count_normal,speed_rigid\n",
    );
    for b in 0..bins {
        let (r0, r1) = (
            b as f64 * radius / bins as f64,
            (b + 1) as f64 * radius / bins as f64,
        );
        let mean = |c: usize| {
            if count[b][c] > 0 {
                format!("{:.6e}", sum[b][c] / count[b][c] as f64)
            } else {
                String::new()
            }
        };
        out.push_str(&format!(
            "{r0:.6e},{r1:.6e},{:.6e},{},{},{},{},{:.6e}\n",
            0.5 * (r0 + r1),
            mean(0),
            count[b][0],
            mean(1),
            count[b][1],
            omega * 0.5 * (r0 + r1)
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_rotation_fits_exactly() {
        let mut s = Snapshot::default();
        for (k, (x, y)) in [(0.01, 0.0), (0.0, 0.03), (-0.02, 0.02), (0.05, -0.01)]
            .into_iter()
            .enumerate()
        {
            s.kind.push(if k % 2 == 0 {
                Kind::Normal
            } else {
                Kind::Superfluid
            });
            s.x.push(x);
            s.y.push(y);
            s.vx.push(-5.0 * y);
            s.vy.push(5.0 * x);
            s.mass.push(1.0);
        }
        assert!((omega_fit(&s, Kind::Normal) - 5.0).abs() < 1e-12);
        assert!((omega_fit(&s, Kind::Superfluid) - 5.0).abs() < 1e-12);
        let l: f64 = (0..4)
            .map(|k| 5.0 * (s.x[k].powi(2) + s.y[k].powi(2)))
            .sum();
        assert!((angular_momentum(&s) - l).abs() < 1e-15);
        // per species: 5 r² of particles 0, 2 (normal) and 1, 3 (superfluid), summing to the whole
        let of = |ks: [usize; 2]| -> f64 {
            ks.iter()
                .map(|&k| 5.0 * (s.x[k].powi(2) + s.y[k].powi(2)))
                .sum()
        };
        assert!((angular_momentum_of(&s, Kind::Normal) - of([0, 2])).abs() < 1e-15);
        assert!((angular_momentum_of(&s, Kind::Superfluid) - of([1, 3])).abs() < 1e-15);
        // turning the wrong way fits −Ω; a purely radial flow of the same speed fits nothing
        for k in 0..4 {
            s.vx[k] = -s.vx[k];
            s.vy[k] = -s.vy[k];
        }
        assert!((omega_fit(&s, Kind::Normal) + 5.0).abs() < 1e-12);
        for k in 0..4 {
            (s.vx[k], s.vy[k]) = (5.0 * s.x[k], 5.0 * s.y[k]);
        }
        assert!(omega_fit(&s, Kind::Normal).abs() < 1e-12);
    }
}
