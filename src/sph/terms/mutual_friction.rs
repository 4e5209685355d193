//! Mutual friction between the superfluid and the normal fluid, Tsuzuki (2021) Eqs. (9)–(10) in the
//! momentum-conserving form of SPEC §3: for a superfluid particle i,
//! Fs(i) = CL Σⱼ∈n (vs,i − vn,j) Wᵢⱼ / Σⱼ∈n Wᵢⱼ with CL = (2/3) ρs α κ L(t); it receives −Fs(i)/ρs,
//! and each normal neighbour j the share Fs(i) (Wᵢⱼ/Σₖ Wᵢₖ)(Vᵢ/Vⱼ)/ρn (the sign of the paper's
//! Eq. (10) is a misprint). Σ ρₖ V a over both species is then zero to round-off.

use crate::sph::real::Real;

/// CL = (2/3) ρs α κ L (g/(cm³ s)).
pub fn friction_coefficient(rho_s: f64, alpha: f64, kappa: f64, line_density: f64) -> f64 {
    2.0 / 3.0 * rho_s * alpha * kappa * line_density
}

/// From the sums over i's normal neighbours, Σ W (vs,i − vn,j) and Σ W, returns (the force
/// density Fs(i), the reaction weight Gᵢ = Fs(i) Vᵢ / Σ W that each neighbour j multiplies by
/// Wᵢⱼ). Zero without normal neighbours.
#[inline(always)]
pub fn mutual_friction_superfluid<T: Real>(
    cl: T,
    sum_wdv: (T, T),
    sum_w: T,
    vol_i: T,
) -> ((T, T), (T, T)) {
    if sum_w <= T::zero() {
        return ((T::zero(), T::zero()), (T::zero(), T::zero()));
    }
    let f = (cl * sum_wdv.0 / sum_w, cl * sum_wdv.1 / sum_w);
    let g = (f.0 * vol_i / sum_w, f.1 * vol_i / sum_w);
    (f, g)
}

#[cfg(test)]
mod tests {
    #[test]
    fn coefficient_at_the_papers_values() {
        // ρs = 0.834·0.14521, α = 0.0968, κ = 1e-3, L = 1e4
        let cl = super::friction_coefficient(0.834 * 0.14521, 0.0968, 1e-3, 1e4);
        assert!((cl - 2.0 / 3.0 * 0.834 * 0.14521 * 0.0968 * 10.0).abs() < 1e-15);
    }
}
