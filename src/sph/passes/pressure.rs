//! Pass 2: the Shepard-like interpolant of the Tait pressure over fluid neighbours
//! (Imoto, Tsuzuki & Nishiura 2019), pᵢ ← Σⱼ pⱼ Vⱼ Wᵢⱼ / Σⱼ Vⱼ Wᵢⱼ, self included; and from the
//! same pairs the superfluid's mutual friction (Tsuzuki 2021 Eqs. 9–10), which reads velocities
//! only, final after pass 1: Fs(i) = CL Σⱼ (vᵢ − vⱼ) Wᵢⱼ / Σⱼ Wᵢⱼ over normal (and wall)
//! neighbours, the acceleration −Fs/ρs and the reaction share gᵢ = mᵢ Fs(i)/(ρs Σⱼ Wᵢⱼ) that
//! each normal neighbour j gathers in pass 5 as gᵢ Wᵢⱼ/mⱼ.

use super::{Gather, View};
use crate::sph::real::Real;
use crate::sph::state::Kind;
use crate::sph::terms::mutual_friction_tsuzuki2021::mutual_friction_superfluid;
use crate::sph::terms::pressure_interpolant_imoto2019::pressure_interpolant_term;

/// The interpolant over the Tait pressures of pass 1, and the friction.
pub struct Pressure<'a, T> {
    pub p_tait: &'a [T],
    /// W(0), the self term.
    pub w0: T,
    /// Interpolate (`sph.shepard_pressure`); else the Tait pressure stands.
    pub interpolate: bool,
    /// (CL/ρs, include wall neighbours), when mutual friction is on.
    pub friction: Option<(T, bool)>,
}

/// One fluid particle's pressure and, for a superfluid particle, its friction.
#[derive(Clone, Copy, Debug, Default)]
pub struct PressureOut<T> {
    pub p: T,
    /// The superfluid's mutual-friction acceleration −Fs/ρs.
    pub fax: T,
    pub fay: T,
    /// Its reaction share gᵢ.
    pub share_x: T,
    pub share_y: T,
}

impl<T: Real> Gather<T> for Pressure<'_, T> {
    type Out = PressureOut<T>;

    fn gathers(&self, kind: Kind) -> bool {
        kind.is_fluid()
    }

    #[inline]
    fn gather(&self, v: &View<'_, T>, i: usize) -> PressureOut<T> {
        let p = v.p;
        // every neighbour index is < n: one test of j, not one per array
        let n = p.len();
        let (kind, vol, raw) = (&p.kind[..n], &p.vol[..n], &self.p_tait[..n]);
        let (vx, vy) = (&p.vx[..n], &p.vy[..n]);
        let friction = self.friction.filter(|_| kind[i] == Kind::Superfluid);
        let zero = T::zero();
        let (mut num, mut den) = pressure_interpolant_term(raw[i], vol[i], self.w0);
        let (vxi, vyi) = (vx[i], vy[i]);
        let (mut sx, mut sy, mut sw) = (zero, zero, zero);
        v.pairs(i, |q| {
            let j = q.j;
            assert!(j < n);
            let w = v.kernel.w(q.r2.sqrt());
            if self.interpolate && kind[j].is_fluid() {
                let (a, b) = pressure_interpolant_term(raw[j], vol[j], w);
                num += a;
                den += b;
            }
            if let Some((_, walls)) = friction {
                let kj = kind[j];
                let wc = if kj == Kind::Normal || (walls && kj == Kind::Wall) {
                    w
                } else {
                    zero
                };
                sx += wc * (vxi - vx[j]);
                sy += wc * (vyi - vy[j]);
                sw += wc;
            }
        });
        let ((fax, fay), (share_x, share_y)) = match friction {
            Some((cl_s, _)) => mutual_friction_superfluid(cl_s, (sx, sy), sw, p.mass[i]),
            None => ((zero, zero), (zero, zero)),
        };
        PressureOut {
            p: if self.interpolate { num / den } else { raw[i] },
            fax,
            fay,
            share_x,
            share_y,
        }
    }
}
