//! Pass 2: the Shepard-like interpolant of the Tait pressure over fluid neighbours
//! (Imoto, Tsuzuki & Nishiura 2019), pᵢ ← Σⱼ pⱼ Vⱼ Wᵢⱼ / Σⱼ Vⱼ Wᵢⱼ, self included.

use super::{Gather, View};
use crate::sph::real::Real;
use crate::sph::state::Kind;
use crate::sph::terms::pressure_interpolant_imoto2019::pressure_interpolant_term;

/// The interpolant over the Tait pressures of pass 1.
pub struct Shepard<'a, T> {
    pub p_tait: &'a [T],
    /// W(0), the self term.
    pub w0: T,
}

impl<T: Real> Gather<T> for Shepard<'_, T> {
    type Out = T;

    fn gathers(&self, kind: Kind) -> bool {
        kind.is_fluid()
    }

    #[inline]
    fn gather(&self, v: &View<'_, T>, i: usize) -> T {
        let (kind, vol, raw) = (&v.p.kind, &v.p.vol, self.p_tait);
        let (mut num, mut den) = pressure_interpolant_term(raw[i], vol[i], self.w0);
        v.pairs(i, |q| {
            let j = q.j;
            if kind[j].is_fluid() {
                let (a, b) = pressure_interpolant_term(raw[j], vol[j], v.kernel.w(q.r2.sqrt()));
                num += a;
                den += b;
            }
        });
        num / den
    }
}
