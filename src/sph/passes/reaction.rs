//! Pass 6 (only with mutual friction): each normal particle j gathers the reaction of its
//! superfluid neighbours i, aⱼ = Σᵢ gᵢ Wᵢⱼ / mⱼ with gᵢ = mᵢ Fs(i)/(ρs Σₖ Wᵢₖ) from pass 5, so the
//! reaction of each superfluid particle is shared by kernel weight and Σ m a = 0 exactly.

use super::{Gather, View};
use crate::sph::real::Real;
use crate::sph::state::Kind;

/// The reaction shares gᵢ of every superfluid particle (zero elsewhere).
pub struct Reaction<'a, T> {
    pub share: &'a [(T, T)],
}

impl<T: Real> Gather<T> for Reaction<'_, T> {
    type Out = (T, T);

    fn gathers(&self, kind: Kind) -> bool {
        kind == Kind::Normal
    }

    #[inline]
    fn gather(&self, v: &View<'_, T>, j: usize) -> (T, T) {
        let p = v.p;
        let (mut gx, mut gy) = (T::zero(), T::zero());
        v.pairs(j, |q| {
            let i = q.j;
            if p.kind[i] == Kind::Superfluid {
                let w = v.kernel.w(q.r2.sqrt());
                let g = self.share[i];
                gx += g.0 * w;
                gy += g.1 * w;
            }
        });
        (gx / p.mass[j], gy / p.mass[j])
    }
}
