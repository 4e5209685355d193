//! Interfacial tension between the species with the colour-function surface stress of Hu & Adams
//! (2006), "A multi-phase SPH method for macroscopic and mesoscopic flows", J. Comput. Phys.
//! 213:844–861, §2.3: the colour gradient nᵢ = (1/Vᵢ) Σⱼ (Vᵢ² + Vⱼ²) c̃ᵢⱼ ∇ᵢWᵢⱼ with
//! c̃ᵢⱼ = ρᵢ/(ρᵢ + ρⱼ) for unlike pairs and 0 otherwise, the stress
//! Πᵢ = α (I/d − n̂ n̂) |n| (d = 2), and the acceleration (1/mᵢ) Σⱼ (Vᵢ² Πᵢ + Vⱼ² Πⱼ)·∇ᵢWᵢⱼ.

use crate::sph::real::Real;

/// A symmetric 2×2 stress (xx, xy, yy).
pub type Stress<T> = (T, T, T);

/// Contribution of an unlike neighbour j to Vᵢ nᵢ.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn colour_gradient_pair<T: Real>(
    vol_i: T,
    vol_j: T,
    rho_i: T,
    rho_j: T,
    f: T,
    dx: T,
    dy: T,
) -> (T, T) {
    let s = (vol_i * vol_i + vol_j * vol_j) * rho_i / (rho_i + rho_j) * f;
    (s * dx, s * dy)
}

/// Π = α (I/2 − n̂ n̂) |n| from the colour gradient n.
#[inline(always)]
pub fn surface_stress<T: Real>(alpha: T, nx: T, ny: T) -> Stress<T> {
    let m = (nx * nx + ny * ny).sqrt();
    if m <= T::zero() {
        return (T::zero(), T::zero(), T::zero());
    }
    let half = T::c(0.5);
    (
        alpha * (half * m - nx * nx / m),
        -alpha * nx * ny / m,
        alpha * (half * m - ny * ny / m),
    )
}

/// Contribution of neighbour j to mᵢ aᵢ: (Vᵢ² Πᵢ + Vⱼ² Πⱼ)·∇ᵢWᵢⱼ.
#[inline(always)]
pub fn surface_force_pair<T: Real>(
    vol_i: T,
    pi: Stress<T>,
    vol_j: T,
    pj: Stress<T>,
    f: T,
    dx: T,
    dy: T,
) -> (T, T) {
    let (a, b) = (vol_i * vol_i, vol_j * vol_j);
    let (sxx, sxy, syy) = (
        a * pi.0 + b * pj.0,
        a * pi.1 + b * pj.1,
        a * pi.2 + b * pj.2,
    );
    let (gx, gy) = (f * dx, f * dy);
    (sxx * gx + sxy * gy, sxy * gx + syy * gy)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat interface with normal x̂: tension along it (Πyy > 0), compression across (Πxx < 0),
    /// traceless in 2-D.
    #[test]
    fn stress_of_a_flat_interface() {
        let (xx, xy, yy) = surface_stress(2.0f64, 3.0, 0.0);
        assert!((xx + 3.0).abs() < 1e-12 && xy == 0.0 && (yy - 3.0).abs() < 1e-12);
        assert_eq!(surface_stress(2.0f64, 0.0, 0.0), (0.0, 0.0, 0.0));
    }
}
