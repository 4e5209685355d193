//! Inter-particle-averaged pressure gradient of Hu & Adams (2006), "A multi-phase SPH method for
//! macroscopic and mesoscopic flows", J. Comput. Phys. 213:844–861, Eq. (12) with the
//! density-weighted inter-particle pressure p̃ᵢⱼ.

use crate::sph::real::Real;

/// p̃ᵢⱼ = (ρⱼ pᵢ + ρᵢ pⱼ)/(ρᵢ + ρⱼ). Symmetric in (i, j) bit for bit.
#[inline(always)]
pub fn inter_particle_pressure<T: Real>(rho_i: T, p_i: T, rho_j: T, p_j: T) -> T {
    (rho_j * p_i + rho_i * p_j) / (rho_i + rho_j)
}

/// Force on i from j, −(Vᵢ² + Vⱼ²) p̃ ∇ᵢWᵢⱼ (dyn/cm per unit length); divide by mᵢ for the
/// acceleration. Exactly the negative of the force on j from i.
#[inline(always)]
pub fn pressure_force_pair<T: Real>(vol_i: T, vol_j: T, p_tilde: T, f: T, dx: T, dy: T) -> (T, T) {
    let s = -(vol_i * vol_i + vol_j * vol_j) * p_tilde * f;
    (s * dx, s * dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn antisymmetric_pair_force() {
        let pij = inter_particle_pressure(1.01, 3.0, 0.99, 2.5);
        let pji = inter_particle_pressure(0.99, 2.5, 1.01, 3.0);
        assert_eq!(pij, pji);
        let (fx, fy) = pressure_force_pair(1e-4, 1.1e-4, pij, -3.0, 0.004, -0.007);
        let (gx, gy) = pressure_force_pair(1.1e-4, 1e-4, pji, -3.0, -0.004, 0.007);
        assert_eq!(fx, -gx);
        assert_eq!(fy, -gy);
        // Pressure pushes i away from j (f < 0 inside the support).
        assert!(fx > 0.0 && fy < 0.0);
    }
}
