//! Cubic spline kernel in 2-D (Monaghan & Lattanzio 1985, Astron. Astrophys. 149:135),
//! support 2h, normalisation σ = 10/(7πh²).

use super::real::Real;

/// The cubic spline kernel for one smoothing length.
#[derive(Clone, Copy, Debug)]
pub struct CubicSpline<T> {
    /// Smoothing length h (cm).
    pub h: T,
    inv_h: T,
    sigma: T,
    /// Support radius squared, (2h)².
    pub support2: T,
}

impl<T: Real> CubicSpline<T> {
    pub fn new(h: f64) -> Self {
        let sigma = 10.0 / (7.0 * std::f64::consts::PI * h * h);
        Self {
            h: T::c(h),
            inv_h: T::c(1.0 / h),
            sigma: T::c(sigma),
            support2: T::c(4.0 * h * h),
        }
    }

    /// Support radius 2h.
    pub fn support(&self) -> T {
        T::c(2.0) * self.h
    }

    /// W(r).
    #[inline(always)]
    pub fn w(&self, r: T) -> T {
        let q = r * self.inv_h;
        let one = T::one();
        let two = T::c(2.0);
        if q < one {
            self.sigma * (one - T::c(1.5) * q * q + T::c(0.75) * q * q * q)
        } else if q < two {
            let t = two - q;
            self.sigma * T::c(0.25) * t * t * t
        } else {
            T::zero()
        }
    }

    /// (dW/dr)/r, so that ∇ᵢWᵢⱼ = f · (rᵢ − rⱼ). Finite at r = 0 (coincident particles give ∇W = 0).
    #[inline(always)]
    pub fn grad_factor(&self, r: T) -> T {
        let q = r * self.inv_h;
        let one = T::one();
        let two = T::c(2.0);
        if q < one {
            self.sigma * self.inv_h * self.inv_h * (T::c(-3.0) + T::c(2.25) * q)
        } else if q < two {
            let t = two - q;
            T::c(-0.75) * self.sigma * self.inv_h * t * t / r
        } else {
            T::zero()
        }
    }

    /// dW/dr.
    pub fn dw_dr(&self, r: T) -> T {
        self.grad_factor(r) * r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫W dA = 1, computed on a fine polar quadrature.
    #[test]
    fn normalised() {
        let k = CubicSpline::<f64>::new(0.7);
        let n = 20000;
        let dr = 2.0 * 0.7 / n as f64;
        let integral: f64 = (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                2.0 * std::f64::consts::PI * r * k.w(r) * dr
            })
            .sum();
        assert!((integral - 1.0).abs() < 1e-6, "∫W = {integral}");
    }

    /// The analytic derivative matches a central difference everywhere in the support.
    #[test]
    fn gradient_consistent_with_w() {
        let k = CubicSpline::<f64>::new(1.0);
        for i in 1..199 {
            let r = i as f64 * 0.01;
            let fd = (k.w(r + 1e-6) - k.w(r - 1e-6)) / 2e-6;
            assert!(
                (k.dw_dr(r) - fd).abs() < 1e-6,
                "r={r}: {} vs {fd}",
                k.dw_dr(r)
            );
        }
        assert_eq!(k.w(2.0), 0.0);
        assert_eq!(k.grad_factor(2.5), 0.0);
        assert!(k.grad_factor(0.0).is_finite());
    }

    /// On a regular lattice, Σ V W = 1 and Σ V (rⱼ − rᵢ) ⊗ ∇ᵢW = I to within lattice error.
    #[test]
    fn lattice_partition_of_unity_and_gradient() {
        let dp = 0.01;
        let k = CubicSpline::<f64>::new(1.2 * dp);
        let (mut s, mut gxx, mut gxy, mut gyy) = (0.0, 0.0, 0.0, 0.0);
        for i in -5i32..=5 {
            for j in -5i32..=5 {
                let (x, y) = (i as f64 * dp, j as f64 * dp);
                let r = (x * x + y * y).sqrt();
                s += dp * dp * k.w(r);
                // ∇ᵢW with rᵢ = 0, rⱼ = (x, y): f·(rᵢ − rⱼ)
                let f = k.grad_factor(r);
                gxx += dp * dp * x * (f * -x);
                gxy += dp * dp * x * (f * -y);
                gyy += dp * dp * y * (f * -y);
            }
        }
        assert!((s - 1.0).abs() < 0.01, "ΣVW = {s}");
        assert!(
            (gxx - 1.0).abs() < 0.01 && (gyy - 1.0).abs() < 0.01,
            "{gxx} {gyy}"
        );
        assert!(gxy.abs() < 1e-12);
    }
}
