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

#[cfg(test)]
mod tests {
    use super::*;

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
