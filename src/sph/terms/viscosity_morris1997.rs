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
/// it gave 0.36 ν in tests/two_fluid_terms.rs's shear wave, this form 1.04 ν.)
#[inline(always)]
pub fn species_density<T: Real>(rho: T, share: T) -> T {
    rho * share
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opposes_relative_velocity() {
        let (ax, ay) = morris_acceleration(1e-4, 0.02, 1.0, 1.0, -50.0, 1e-4, 1e-6, 1.0, 0.0);
        assert!(ax < 0.0 && ay == 0.0);
    }
}
