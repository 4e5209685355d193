//! The mutual-friction force on a vortex line moving relative to the fluid around it (the
//! HVBK / vortex-filament form, Schwarz 1988; SPEC §4's candidate damping): per unit length
//!
//!   f = −α ρs κ ŝ×[ŝ×(v_n − v_L)] − α′ ρs κ ŝ×(v_n − v_L),
//!
//! which for a straight line along ŝ = ẑ and in-plane velocities is f = −α ρs κ w + α′ ρs κ ẑ×w
//! with w = v_L − v_n. Here the line is a cluster of normal particles, v_L its members' mean
//! velocity, and the fluid it moves through is the superfluid around it (V, the velocity the
//! Magnus force reads): in the rotating cylinder both species turn with Ω, so w is the cluster's
//! motion relative to the rigid rotation. The α term damps that motion at a rate α ρs κ / M per
//! cluster of mass M; α′ turns it without work. κ is the cluster's min(Γ, qκ), as the Magnus
//! force caps it. The paper has no such term (`vortex.damping = "none"`).

use serde::Serialize;

/// α, α′ and a factor on both (`vortex.damping_factor`, 1 for the helium table's values).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Drag {
    pub alpha: f64,
    pub alpha_prime: f64,
    pub factor: f64,
}

impl Drag {
    /// The force per unit length (dyn/cm) on a cluster of capped circulation `gamma` (cm²/s)
    /// moving at `motion` through a superfluid of density `rho_s` moving at `fluid` (cm/s).
    pub fn force(
        &self,
        rho_s: f64,
        motion: (f64, f64),
        fluid: (f64, f64),
        gamma: f64,
    ) -> (f64, f64) {
        let g = gamma.max(0.0) * rho_s * self.factor;
        let (wx, wy) = (motion.0 - fluid.0, motion.1 - fluid.1);
        // −α w + α′ ẑ × w, ẑ × (wx, wy) = (−wy, wx)
        (
            g * (-self.alpha * wx - self.alpha_prime * wy),
            g * (-self.alpha * wy + self.alpha_prime * wx),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opposes_relative_motion_and_does_no_work_transversely() {
        let d = Drag {
            alpha: 0.0968,
            alpha_prime: 0.0161,
            factor: 1.0,
        };
        let (rho_s, k) = (0.1216, 0.01);
        // at rest relative to the fluid: no force
        assert_eq!(d.force(rho_s, (0.3, -0.2), (0.3, -0.2), k), (0.0, 0.0));
        let f = d.force(rho_s, (0.5, 0.0), (0.2, 0.0), k);
        // along −w with α ρs κ |w|, across (ẑ × w = +y) with α′ ρs κ |w|
        assert!((f.0 + 0.0968 * rho_s * k * 0.3).abs() < 1e-15, "{f:?}");
        assert!((f.1 - 0.0161 * rho_s * k * 0.3).abs() < 1e-15, "{f:?}");
        // power against the relative motion is −α ρs κ |w|² ≤ 0 whatever its direction
        for w in [(1.0, 0.0), (0.0, 1.0), (-0.3, 0.7), (0.2, -0.9)] {
            let f = d.force(rho_s, w, (0.0, 0.0), k);
            let p = f.0 * w.0 + f.1 * w.1;
            let want = -0.0968 * rho_s * k * (w.0 * w.0 + w.1 * w.1);
            assert!((p - want).abs() < 1e-15, "{p} {want}");
        }
        let twice = Drag { factor: 2.0, ..d };
        assert_eq!(twice.force(rho_s, (0.5, 0.0), (0.2, 0.0), k).0, 2.0 * f.0);
    }
}
