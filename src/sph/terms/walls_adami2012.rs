//! Generalised wall boundary of Adami, Hu & Adams (2012), "A generalized wall boundary condition for
//! smoothed particle hydrodynamics", J. Comput. Phys. 231:7057–7075, Eqs. (22)–(23): ghost velocity
//! 2v_w − ṽ for no-slip and ghost pressure extrapolated from the fluid with the wall acceleration.

use crate::sph::real::Real;

/// Running sums over the fluid neighbours f of wall particle w.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallSums<T> {
    pub w: T,
    pub vx: T,
    pub vy: T,
    pub p: T,
    /// Σ ρ_f (r_w − r_f) W.
    pub rx: T,
    pub ry: T,
}

impl<T: Real> WallSums<T> {
    /// Adds fluid neighbour f; `dx, dy` = r_w − r_f.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn add(&mut self, w: T, vx: T, vy: T, p: T, rho: T, dx: T, dy: T) {
        self.w += w;
        self.vx += vx * w;
        self.vy += vy * w;
        self.p += p * w;
        self.rx += rho * dx * w;
        self.ry += rho * dy * w;
    }

    /// Adds neighbour f to the velocity sums only (for a ghost velocity of one species).
    #[inline(always)]
    pub fn add_velocity(&mut self, w: T, vx: T, vy: T) {
        self.w += w;
        self.vx += vx * w;
        self.vy += vy * w;
    }

    /// No-slip ghost velocity 2v_w − ṽ of a wall moving at (vwx, vwy); v_w where no fluid is
    /// within reach.
    pub fn ghost_velocity(&self, vwx: T, vwy: T) -> (T, T) {
        if self.w <= T::zero() {
            return (vwx, vwy);
        }
        (
            T::c(2.0) * vwx - self.vx / self.w,
            T::c(2.0) * vwy - self.vy / self.w,
        )
    }

    /// Ghost (pressure, velocity) of a wall with prescribed velocity (vwx, vwy) and acceleration
    /// (awx, awy), no body force; `p_rest` where no fluid is within reach.
    #[allow(clippy::too_many_arguments)]
    pub fn adami_wall_state(&self, vwx: T, vwy: T, awx: T, awy: T, p_rest: T) -> (T, T, T) {
        if self.w <= T::zero() {
            return (p_rest, vwx, vwy);
        }
        let p = (self.p - (awx * self.rx + awy * self.ry)) / self.w;
        let (gx, gy) = self.ghost_velocity(vwx, vwy);
        (p, gx, gy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hydrostatics: a wall accelerating upwards at a feels p_f + ρ a h more below the fluid.
    #[test]
    fn pressure_extrapolation_with_acceleration() {
        let mut s = WallSums::<f64>::default();
        // one fluid particle 0.01 above the wall particle, at pressure 5, density 1
        s.add(2.0, 0.3, 0.0, 5.0, 1.0, 0.0, -0.01);
        let (p, gx, _) = s.adami_wall_state(1.0, 0.0, 0.0, 10.0, 0.0);
        assert!((p - (5.0 + 1.0 * 10.0 * 0.01)).abs() < 1e-12);
        assert!((gx - 1.7).abs() < 1e-12);
    }
}
