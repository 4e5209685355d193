//! Tait's equation of state, P = p0 (ρ/ρ0)^αP − βP with αP = 7 and βP = p0 − pb (paper Eq. 4; the
//! background pressure pb is the choice of SPEC §3 that keeps P positive).

use crate::sph::real::Real;

/// The equation of state's constants.
#[derive(Clone, Copy, Debug)]
pub struct Tait<T> {
    /// Rest density ρ0 (g/cm³).
    pub rho0: T,
    /// p0 = ρ0 c0² / 7 (dyn/cm²).
    pub p0: T,
    /// Background pressure pb (dyn/cm²); P(ρ0) = pb.
    pub pb: T,
}

impl<T: Real> Tait<T> {
    pub fn new(rho0: f64, c0: f64, pb: f64) -> Self {
        Tait {
            rho0: T::c(rho0),
            p0: T::c(rho0 * c0 * c0 / 7.0),
            pb: T::c(pb),
        }
    }

    /// P(ρ).
    #[inline(always)]
    pub fn tait_pressure(&self, rho: T) -> T {
        self.tait_pressure_rest(rho, self.rho0)
    }

    /// P(ρ) of a species with rest density `rest` (Hu & Adams multiphase: common p0).
    #[inline(always)]
    pub fn tait_pressure_rest(&self, rho: T, rest: T) -> T {
        let r = rho / rest;
        let r2 = r * r;
        self.p0 * (r2 * r2 * r2 * r) - self.p0 + self.pb
    }

    /// ρ(P), the inverse, for wall particles whose pressure is extrapolated; clamped at 1e-3 ρ0
    /// where P falls below the equation's range.
    #[inline(always)]
    pub fn tait_density(&self, p: T) -> T {
        self.tait_density_rest(p, self.rho0)
    }

    /// ρ(P) of a species with rest density `rest`.
    #[inline(always)]
    pub fn tait_density_rest(&self, p: T, rest: T) -> T {
        let arg = ((p - self.pb) / self.p0 + T::one()).max(T::c(1e-21));
        (rest * arg.powf(T::c(1.0 / 7.0))).max(T::c(1e-3) * rest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_and_rest_state() {
        let eos = Tait::<f64>::new(1.0, 10.0, 0.7);
        assert!((eos.tait_pressure(1.0) - 0.7).abs() < 1e-12);
        for rho in [0.95, 1.0, 1.03] {
            let p = eos.tait_pressure(rho);
            assert!((eos.tait_density(p) - rho).abs() < 1e-12);
        }
        // dP/dρ at ρ0 equals c0².
        let d = (eos.tait_pressure(1.0 + 1e-7) - eos.tait_pressure(1.0 - 1e-7)) / 2e-7;
        assert!((d - 100.0).abs() < 1e-4, "{d}");
    }
}
