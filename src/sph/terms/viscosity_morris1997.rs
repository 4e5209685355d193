//! Laminar viscosity of Morris, Fox & Zhu (1997), "Modeling low Reynolds number incompressible flows
//! using SPH", J. Comput. Phys. 136:214–226, Eq. (8), with the factor 2 carried by (ηᵢ + ηⱼ).

use crate::sph::real::Real;

/// Acceleration of i from j: mⱼ (ηᵢ + ηⱼ)/(ρᵢ ρⱼ) (rᵢⱼ·∇ᵢWᵢⱼ)/(rᵢⱼ² + 0.01h²) (vᵢ − vⱼ).
///
/// `f` is (dW/dr)/r, so rᵢⱼ·∇ᵢWᵢⱼ = f r²; `eps` = 0.01 h².
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn morris_acceleration<T: Real>(
    m_j: T,
    eta_sum: T,
    rho_i: T,
    rho_j: T,
    f: T,
    r2: T,
    eps: T,
    dvx: T,
    dvy: T,
) -> (T, T) {
    let s = m_j * eta_sum / (rho_i * rho_j) * f * r2 / (r2 + eps);
    (s * dvx, s * dvy)
}

/// The density ρ̂ᵢ = ρᵢ · share that a normal particle carries in a viscous sum over the normal
/// fluid (and walls) only, `share` = ρn/ρ, the probability that a fluid site is normal.
///
/// Such a sum samples the normal fluid alone, so its volumes must be the normal fluid's own
/// (SPEC §3), or the Laplacian comes out at ρn/ρ of its value. Each normal particle carries the
/// normal-fluid mass of 1/share fluid sites, so its volume in the normal fluid is Vᵢ/share:
/// in `equal`, mᵢ/ρ̂ᵢ ≈ m/ρn, the coefficient ρn of the normal fluid's equation. (The
/// species' own kernel number density, 1/Σⱼ∈n∪w Wᵢⱼ, is biased by the self term when the
/// normal fluid is dispersed, with about three normal neighbours within 2h at ρn/ρ = 0.17:
/// a variant of tests/two_fluid_terms.rs's shear-wave check gave 0.36 ν with it, 1.04 ν with this
/// form.)
#[inline(always)]
pub fn species_density<T: Real>(rho: T, share: T) -> T {
    rho * share
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::kernel::CubicSpline;

    /// On a lattice, the sum over neighbours reproduces ν∇²v of a quadratic field: v_x = y²
    /// gives 2ν, v_x = x² + y² gives 4ν (within 3 %, the lattice and the 0.01h² regulariser).
    #[test]
    fn laplacian_of_a_quadratic_field() {
        let (dp, rho, nu) = (0.01, 0.145, 1.1e-3);
        for h_over_dp in [1.2, 1.5] {
            let h = h_over_dp * dp;
            let k = CubicSpline::<f64>::new(h);
            for (field, want) in [
                (
                    &(|_x: f64, y: f64| y * y) as &dyn Fn(f64, f64) -> f64,
                    2.0 * nu,
                ),
                (&|x: f64, y: f64| x * x + y * y, 4.0 * nu),
            ] {
                let mut ax = 0.0;
                for j in -4i32..=4 {
                    for i in -4i32..=4 {
                        let (x, y) = (i as f64 * dp, j as f64 * dp);
                        let r2 = x * x + y * y;
                        if r2 == 0.0 || r2.sqrt() >= 2.0 * h {
                            continue;
                        }
                        let (a, _) = morris_acceleration(
                            rho * dp * dp,
                            2.0 * rho * nu,
                            rho,
                            rho,
                            k.grad_factor(r2.sqrt()),
                            r2,
                            0.01 * h * h,
                            field(0.0, 0.0) - field(x, y),
                            0.0,
                        );
                        ax += a;
                    }
                }
                assert!(
                    (ax / want - 1.0).abs() < 0.03,
                    "h = {h_over_dp} dp: {ax:e} against {want:e}"
                );
            }
        }
    }

    #[test]
    fn opposes_relative_velocity() {
        let (ax, ay) = morris_acceleration(1e-4, 0.02, 1.0, 1.0, -50.0, 1e-4, 1e-6, 1.0, 0.0);
        assert!(ax < 0.0 && ay == 0.0);
    }
}
