//! Thermomechanical force ±ρs σ ∇T of Tsuzuki (2021) Eqs. (1)–(2) with the difference-form
//! gradient ∇Tᵢ = Σⱼ Vⱼ (Tⱼ − Tᵢ) ∇ᵢWᵢⱼ (SPEC §2), exactly zero for a uniform temperature; the
//! superfluid receives +σ∇T, the normal fluid −(ρs/ρn) σ∇T.

use crate::sph::real::Real;

/// Contribution of neighbour j to ∇Tᵢ.
#[inline(always)]
pub fn temperature_gradient_pair<T: Real>(vol_j: T, dt: T, f: T, dx: T, dy: T) -> (T, T) {
    let s = vol_j * dt * f;
    (s * dx, s * dy)
}
