//! Rotational force of the spin-conserving viscosity, Tsuzuki (2021) Eq. (8): 2ηr ∇×ω on normal
//! particles with (∇×G)ᵢ = Σⱼ Vⱼ ∇ᵢWᵢⱼ × (Gᵢ + Gⱼ), G = ω ẑ (fixed spin ω0 on normal and wall
//! particles, 0 on superfluid ones, SPEC §2). In 2-D, ∇W × (g ẑ) = g (∂yW, −∂xW).

use crate::sph::real::Real;

/// Contribution of neighbour j to (∇×ω)ᵢ; `f` is (dW/dr)/r, `dx, dy` = rᵢ − rⱼ.
#[inline(always)]
pub fn curl_pair<T: Real>(vol_j: T, f: T, dx: T, dy: T, spin_sum: T) -> (T, T) {
    let s = vol_j * f * spin_sum;
    (s * dy, -s * dx)
}

#[cfg(test)]
mod tests {
    use crate::sph::kernel::CubicSpline;

    /// A normal particle on a lattice whose +x half is superfluid: ∂xω < 0, so
    /// ∇×(ω ẑ) = (∂yω, −∂xω) points to +y (a counter-clockwise push around a normal cluster).
    #[test]
    fn curl_points_along_the_interface() {
        let dp = 0.01;
        let k = CubicSpline::<f64>::new(1.2 * dp);
        let (w0, mut cx, mut cy) = (10.0, 0.0, 0.0);
        for j in -3i32..=3 {
            for i in -3i32..=3 {
                if i == 0 && j == 0 {
                    continue;
                }
                let (x, y) = (i as f64 * dp, j as f64 * dp);
                let spin_j = if i > 0 { 0.0 } else { w0 };
                let r = x.hypot(y);
                let (a, b) = super::curl_pair(dp * dp, k.grad_factor(r), -x, -y, w0 + spin_j);
                cx += a;
                cy += b;
            }
        }
        assert!(cx.abs() < 1e-9, "{cx}");
        assert!(cy > 0.0, "{cy}");
        // magnitude of order ω0/(2h)
        assert!(
            cy > 0.1 * w0 / (2.4 * dp) && cy < 10.0 * w0 / (2.4 * dp),
            "{cy}"
        );
    }
}
