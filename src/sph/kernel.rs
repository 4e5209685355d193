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

    /// W(r) = σ/4 [(2 − q)₊³ − 4(1 − q)₊³], q = r/h, written without branches (the pair loops run
    /// it for every neighbour, and q < 1 is unpredictable).
    #[inline(always)]
    pub fn w(&self, r: T) -> T {
        let q = r * self.inv_h;
        let a = (T::c(2.0) - q).max(T::zero());
        let b = (T::one() - q).max(T::zero());
        self.sigma * T::c(0.25) * (a * a * a - T::c(4.0) * b * b * b)
    }

    /// (1/h, σ) of the closed forms.
    pub fn constants(&self) -> (T, T) {
        (self.inv_h, self.sigma)
    }

    /// (dW/dr)/r, so that ∇ᵢWᵢⱼ = f · (rᵢ − rⱼ); σ/(4h²) [12(1 − q)₊² − 3(2 − q)₊²]/q, branch-free.
    /// At r = 0 it returns 0 (∇W = 0 there either way, and coincident particles give no NaN).
    #[inline(always)]
    pub fn grad_factor(&self, r: T) -> T {
        let q = r * self.inv_h;
        let a = (T::c(2.0) - q).max(T::zero());
        let b = (T::one() - q).max(T::zero());
        let num = T::c(12.0) * b * b - T::c(3.0) * a * a;
        self.sigma * T::c(0.25) * self.inv_h * self.inv_h * num / q.max(T::c(1e-12))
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
        // the branch-free forms equal the piecewise polynomials
        for i in 0..=250 {
            let r = i as f64 * 0.01;
            let q = r;
            let sigma = 10.0 / (7.0 * std::f64::consts::PI);
            let w = if q < 1.0 {
                sigma * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
            } else if q < 2.0 {
                sigma * 0.25 * (2.0 - q).powi(3)
            } else {
                0.0
            };
            assert!((k.w(r) - w).abs() < 1e-14, "r={r}");
            if r > 0.0 {
                let f = if q < 1.0 {
                    sigma * (-3.0 + 2.25 * q)
                } else if q < 2.0 {
                    -0.75 * sigma * (2.0 - q).powi(2) / r
                } else {
                    0.0
                };
                assert!((k.grad_factor(r) - f).abs() < 1e-12, "r={r}");
            }
        }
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
