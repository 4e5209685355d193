//! Pass 4 (only with surface tension): the Hu–Adams colour gradient of each fluid particle over
//! its unlike fluid neighbours, and the surface stress it gives.

use super::{Gather, View};
use crate::sph::real::Real;
use crate::sph::state::Kind;
use crate::sph::terms::surface_tension_hu_adams2006::{
    colour_gradient_pair, surface_stress, Stress,
};

/// The surface-stress coefficient α (dyn/cm).
pub struct Colour<T> {
    pub alpha: T,
}

impl<T: Real> Gather<T> for Colour<T> {
    type Out = Stress<T>;

    fn gathers(&self, kind: Kind) -> bool {
        kind.is_fluid()
    }

    #[inline]
    fn gather(&self, v: &View<'_, T>, i: usize) -> Stress<T> {
        let p = v.p;
        let ki = p.kind[i];
        let (mut nx, mut ny) = (T::zero(), T::zero());
        v.pairs(i, |q| {
            let j = q.j;
            let kj = p.kind[j];
            if kj.is_fluid() && kj != ki {
                let f = v.kernel.grad_factor(q.r2.sqrt());
                let (a, b) =
                    colour_gradient_pair(p.vol[i], p.vol[j], p.rho[i], p.rho[j], f, q.dx, q.dy);
                nx += a;
                ny += b;
            }
        });
        surface_stress(self.alpha, nx / p.vol[i], ny / p.vol[i])
    }
}
