//! Pair collision of Shakibaeinia & Jin (2012), "MPS mesh-free particle method for multiphase flows",
//! Comput. Methods Appl. Mech. Engrg. 229–232:13–26 (after Lee et al. 2011): approaching pairs closer
//! than αc·dp exchange momentum as an inelastic collision with restitution e.

use crate::sph::real::Real;

/// Velocity change of i from its collision with j, or zero when they do not approach.
///
/// `dx, dy` = rᵢ − rⱼ; `mass_ratio` = mⱼ/(mᵢ + mⱼ) (1 for a wall of infinite mass).
/// Δvᵢ = −(1+e) mⱼ/(mᵢ+mⱼ) [(vᵢ − vⱼ)·(rⱼ − rᵢ)] (rⱼ − rᵢ)/|rⱼ − rᵢ|².
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn collision_dv<T: Real>(
    dvx: T,
    dvy: T,
    dx: T,
    dy: T,
    r2: T,
    restitution: T,
    mass_ratio: T,
) -> (T, T) {
    // (vᵢ − vⱼ)·(rⱼ − rᵢ) > 0 means approach.
    let approach = -(dvx * dx + dvy * dy);
    if approach <= T::zero() || r2 <= T::zero() {
        return (T::zero(), T::zero());
    }
    let s = -(T::one() + restitution) * mass_ratio * approach / r2;
    // direction rⱼ − rᵢ = −(dx, dy)
    (-s * dx, -s * dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_equal_masses_conserves_momentum_and_restitutes() {
        // i at 0 moving +x at 1, j at +0.5dp moving −x at 1.
        let e = 0.2f64;
        let (dix, _) = collision_dv(2.0, 0.0, -0.005, 0.0, 2.5e-5, e, 0.5);
        let (djx, _) = collision_dv(-2.0, 0.0, 0.005, 0.0, 2.5e-5, e, 0.5);
        assert!((dix + djx).abs() < 1e-12);
        let (vi, vj) = (1.0 + dix, -1.0 + djx);
        assert!(
            ((vj - vi) - e * 2.0).abs() < 1e-12,
            "separation speed e·approach"
        );
        // Separating pairs are left alone.
        assert_eq!(
            collision_dv(-2.0, 0.0, -0.005, 0.0, 2.5e-5, e, 0.5),
            (0.0, 0.0)
        );
    }
}
