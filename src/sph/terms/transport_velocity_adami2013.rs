//! Transport-velocity correction of Adami, Hu & Adams (2013), "A transport-velocity formulation for
//! smoothed particle hydrodynamics", J. Comput. Phys. 241:292–307, Eq. (13): particles are advected
//! with ṽ = v + (Δt/2) bᵢ, bᵢ = −(1/mᵢ) Σⱼ (Vᵢ² + Vⱼ²) p_t ∇ᵢWᵢⱼ, a constant background pressure p_t
//! acting on the positions only. It keeps the particle distribution uniform where a strained flow
//! (Taylor–Green, the cavity's corners) would otherwise pair and clump particles. The extra stress
//! ρ v(ṽ − v) of the paper's Eq. (15) is neglected (it is O(Δt) and small at the Reynolds numbers
//! of our scenes).

use crate::sph::real::Real;

/// Contribution of neighbour j to bᵢ·mᵢ (divide the sum by mᵢ).
#[inline(always)]
pub fn transport_velocity_pair<T: Real>(vol_i: T, vol_j: T, p_t: T, f: T, dx: T, dy: T) -> (T, T) {
    let s = -(vol_i * vol_i + vol_j * vol_j) * p_t * f;
    (s * dx, s * dy)
}
