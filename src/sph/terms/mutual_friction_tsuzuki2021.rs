//! Mutual friction between the superfluid and the normal fluid, Tsuzuki (2021) Eqs. (9)–(10) in the
//! momentum-conserving form of SPEC §3: for a superfluid particle i,
//! Fs(i) = CL Σⱼ (vs,i − vⱼ) Wᵢⱼ / Σⱼ Wᵢⱼ over its normal and wall neighbours (the paper's §5.1:
//! the walls are normal fluid, and their velocity is the wall's motion), with
//! CL = (2/3) ρs α κ L(t). It receives −Fs(i)/ρs, and each normal neighbour j the share of the
//! reaction on i's whole particle, aⱼ = Σᵢ (mᵢ Fs(i)/ρs)(Wᵢⱼ/Σₖ Wᵢₖ)/mⱼ (the sign of the paper's
//! Eq. (10) is a misprint). Σ m a over the fluid is then zero to round-off, in both density
//! readings, up to the shares that wall neighbours take (the wall holds them).

use crate::sph::real::Real;

/// CL = (2/3) ρs α κ L (g/(cm³ s)).
pub fn friction_coefficient(rho_s: f64, alpha: f64, kappa: f64, line_density: f64) -> f64 {
    2.0 / 3.0 * rho_s * alpha * kappa * line_density
}

/// From the sums over i's normal (and wall) neighbours, Σ W (vs,i − vⱼ) and Σ W, returns (the
/// acceleration −Fs(i)/ρs of i, the reaction weight Gᵢ = mᵢ Fs(i)/(ρs Σ W) that each normal
/// neighbour j multiplies by Wᵢⱼ/mⱼ). Zero without such neighbours.
#[inline(always)]
pub fn mutual_friction_superfluid<T: Real>(
    cl_over_rho_s: T,
    sum_wdv: (T, T),
    sum_w: T,
    mass_i: T,
) -> ((T, T), (T, T)) {
    if sum_w <= T::zero() {
        return ((T::zero(), T::zero()), (T::zero(), T::zero()));
    }
    // Fs(i)/ρs
    let f = (
        cl_over_rho_s * sum_wdv.0 / sum_w,
        cl_over_rho_s * sum_wdv.1 / sum_w,
    );
    let g = (f.0 * mass_i / sum_w, f.1 * mass_i / sum_w);
    ((-f.0, -f.1), g)
}

#[cfg(test)]
mod tests {
    #[test]
    fn coefficient_at_the_papers_values() {
        // ρs = 0.834·0.14521, α = 0.0968, κ = 1e-3, L = 1e4
        let cl = super::friction_coefficient(0.834 * 0.14521, 0.0968, 1e-3, 1e4);
        assert!((cl - 2.0 / 3.0 * 0.834 * 0.14521 * 0.0968 * 10.0).abs() < 1e-15);
    }

    /// One superfluid particle between two normal ones: its loss m a equals what the two gain.
    #[test]
    fn reaction_balances_the_action() {
        let (m_i, m_j) = (2.0f64, 0.5f64);
        let (w1, w2) = (3.0f64, 1.0f64);
        let (vs, v1, v2) = (1.0f64, 0.2f64, -0.4f64);
        let sum = (w1 * (vs - v1) + w2 * (vs - v2), 0.0);
        let (a, g) = super::mutual_friction_superfluid(0.7, sum, w1 + w2, m_i);
        let gained = m_j * (g.0 * w1 / m_j) + m_j * (g.0 * w2 / m_j);
        assert!((m_i * a.0 + gained).abs() < 1e-14);
        assert!((a.0 + 0.7 * sum.0 / (w1 + w2)).abs() < 1e-14);
    }
}
