//! Low-dissipation Riemann-solver pressure of Zhang, Hu & Adams (2017), "A weakly compressible SPH
//! method based on a low-dissipation Riemann solver", J. Comput. Phys. 335:605–620, Eqs. (13)–(16),
//! used only for pairs closer than dp (SPEC §3).

use crate::sph::real::Real;

/// Interface pressure P* between i (left) and j (right).
///
/// `dx, dy` = rᵢ − rⱼ, `r` its length (> 0); `c` the sound speed. uL = −e·vᵢ, uR = −e·vⱼ with
/// e = (rᵢ − rⱼ)/r, so uL − uR > 0 when the pair approaches; β limits the dissipation.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn riemann_pressure<T: Real>(
    rho_i: T,
    p_i: T,
    vxi: T,
    vyi: T,
    rho_j: T,
    p_j: T,
    vxj: T,
    vyj: T,
    dx: T,
    dy: T,
    r: T,
    c: T,
) -> T {
    let ex = dx / r;
    let ey = dy / r;
    let ul = -(ex * vxi + ey * vyi);
    let ur = -(ex * vxj + ey * vyj);
    let zl = rho_i * c;
    let zr = rho_j * c;
    let beta = (T::c(3.0) * ((ul - ur) / c).max(T::zero())).min(T::one());
    (zl * p_j + zr * p_i + zl * zr * (ul - ur) * beta) / (zl + zr)
}

/// [`riemann_pressure`] without a division, for the force pass: `ex, ey` = (rᵢ − rⱼ)/r,
/// `inv_c` = 1/c, `inv_rho_sum` = 1/(ρᵢ + ρⱼ). With Z = ρc the common c cancels:
/// P* = [ρᵢ pⱼ + ρⱼ pᵢ + c ρᵢ ρⱼ (uL − uR) β]/(ρᵢ + ρⱼ).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn riemann_pressure_inv<T: Real>(
    rho_i: T,
    p_i: T,
    vxi: T,
    vyi: T,
    rho_j: T,
    p_j: T,
    vxj: T,
    vyj: T,
    ex: T,
    ey: T,
    c: T,
    inv_c: T,
    inv_rho_sum: T,
) -> T {
    let du = ex * (vxj - vxi) + ey * (vyj - vyi);
    let beta = (T::c(3.0) * (du * inv_c).max(T::zero())).min(T::one());
    (rho_i * p_j + rho_j * p_i + c * rho_i * rho_j * du * beta) * inv_rho_sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The division-free form equals the paper's, approaching and separating.
    #[test]
    fn reciprocal_form_matches() {
        let (dx, dy) = (0.003f64, -0.004f64);
        let r = (dx * dx + dy * dy).sqrt();
        for (vi, vj) in [((1.0, 0.3), (-1.0, 0.1)), ((-0.5, 0.2), (0.7, -0.4))] {
            let a = riemann_pressure(
                1.02, 2.0, vi.0, vi.1, 0.97, 2.4, vj.0, vj.1, dx, dy, r, 10.0,
            );
            let b = riemann_pressure_inv(
                1.02,
                2.0,
                vi.0,
                vi.1,
                0.97,
                2.4,
                vj.0,
                vj.1,
                dx / r,
                dy / r,
                10.0,
                0.1,
                1.0 / (1.02 + 0.97),
            );
            assert!((a - b).abs() < 1e-13 * a.abs(), "{a} {b}");
        }
    }

    #[test]
    fn symmetric_and_dissipative_on_approach() {
        // i at origin moving right, j at +x moving left: approaching.
        let (dx, dy, r) = (-0.01f64, 0.0, 0.01);
        let pij = riemann_pressure(1.0, 2.0, 1.0, 0.0, 1.0, 2.0, -1.0, 0.0, dx, dy, r, 10.0);
        let pji = riemann_pressure(1.0, 2.0, -1.0, 0.0, 1.0, 2.0, 1.0, 0.0, -dx, -dy, r, 10.0);
        assert_eq!(pij, pji);
        assert!(pij > 2.0, "approach raises the pressure: {pij}");
        // Separating pairs get the plain average.
        let sep = riemann_pressure(1.0f64, 2.0, -1.0, 0.0, 1.0, 4.0, 1.0, 0.0, dx, dy, r, 10.0);
        assert!((sep - 3.0).abs() < 1e-12);
    }
}
