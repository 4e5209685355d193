//! Laminar viscosity of Morris, Fox & Zhu (1997), "Modeling low Reynolds number incompressible flows
//! using SPH", J. Comput. Phys. 136:214–226, Eq. (8), with the factor 2 carried by (ηᵢ + ηⱼ).

use crate::sph::real::Real;

/// Acceleration of i from j: mⱼ (ηᵢ + ηⱼ)/(ρᵢ ρⱼ) (rᵢⱼ·∇ᵢWᵢⱼ)/(rᵢⱼ² + 0.01h²) (vᵢ − vⱼ).
///
/// `f` is (dW/dr)/r, so rᵢⱼ·∇ᵢWᵢⱼ = f r²; `eps` = 0.01 h².
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn morris_acceleration<T: Real>(
    m_j: T,
    eta_sum: T,
    rho_i: T,
    rho_j: T,
    f: T,
    r2: T,
    eps: T,
    dvx: T,
    dvy: T,
) -> (T, T) {
    let s = m_j * eta_sum / (rho_i * rho_j) * f * r2 / (r2 + eps);
    (s * dvx, s * dvy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opposes_relative_velocity() {
        let (ax, ay) = morris_acceleration(1e-4, 0.02, 1.0, 1.0, -50.0, 1e-4, 1e-6, 1.0, 0.0);
        assert!(ax < 0.0 && ay == 0.0);
    }
}
