//! Shepard-like pressure interpolant pᵢ ← Σⱼ pⱼ Vⱼ Wᵢⱼ / Σⱼ Vⱼ Wᵢⱼ (self included), after Imoto,
//! Tsuzuki & Nishiura (2019), cited by the paper §2.2 as its pressure stabilisation.

use crate::sph::real::Real;

/// Accumulates one term (pⱼ Vⱼ Wᵢⱼ, Vⱼ Wᵢⱼ) of the interpolant.
#[inline(always)]
pub fn pressure_interpolant_term<T: Real>(p_j: T, vol_j: T, w: T) -> (T, T) {
    (p_j * vol_j * w, vol_j * w)
}
