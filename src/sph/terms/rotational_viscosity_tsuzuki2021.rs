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
    }

    /// For a known smooth spin field ω = a x + b y the sum gives ∇×(ω ẑ) = (∂yω, −∂xω) = (b, −a)
    /// within 2 %, at a particle anywhere in the field (the Gᵢ term cancels on the lattice).
    #[test]
    fn curl_of_a_linear_spin_field() {
        let dp = 0.01;
        let (a, b) = (300.0, -120.0);
        for h_over_dp in [1.2, 1.5] {
            let k = CubicSpline::<f64>::new(h_over_dp * dp);
            let (xi, yi) = (0.03, -0.02);
            let omega = |x: f64, y: f64| 7.0 + a * x + b * y;
            let (mut cx, mut cy) = (0.0, 0.0);
            for j in -4i32..=4 {
                for i in -4i32..=4 {
                    let (dx, dy) = (-(i as f64) * dp, -(j as f64) * dp);
                    let r = dx.hypot(dy);
                    if r == 0.0 {
                        continue;
                    }
                    let (xj, yj) = (xi - dx, yi - dy);
                    let (p, q) = super::curl_pair(
                        dp * dp,
                        k.grad_factor(r),
                        dx,
                        dy,
                        omega(xi, yi) + omega(xj, yj),
                    );
                    cx += p;
                    cy += q;
                }
            }
            assert!(
                (cx / b - 1.0).abs() < 0.02 && (cy / -a - 1.0).abs() < 0.02,
                "h = {h_over_dp} dp: ({cx}, {cy}) against ({b}, {})",
                -a
            );
        }
    }
}
