//! Pass 2: the Shepard-like interpolant of the Tait pressure over fluid neighbours
//! (Imoto, Tsuzuki & Nishiura 2019), pᵢ ← Σⱼ pⱼ Vⱼ Wᵢⱼ / Σⱼ Vⱼ Wᵢⱼ, self included; and from the
//! same pairs the superfluid's mutual friction (Tsuzuki 2021 Eqs. 9–10), which reads velocities
//! only, final after pass 1: Fs(i) = CL Σⱼ (vᵢ − vⱼ) Wᵢⱼ / Σⱼ Wᵢⱼ over normal (and wall)
//! neighbours, the acceleration −Fs/ρs and the reaction share gᵢ = mᵢ Fs(i)/(ρs Σⱼ Wᵢⱼ) that
//! each normal neighbour j gathers in pass 5 as gᵢ Wᵢⱼ/mⱼ.

use super::{lanes, Gather, View};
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
            // < n already (the lists hold particle indices); the clamp tells the compiler so,
            // and every load below goes without a bounds test
            let j = q.j.min(n - 1);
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
        self.close(v, i, friction.is_some(), num, den, (sx, sy, sw))
    }
}

impl<T: Real> Pressure<'_, T> {
    /// Particle i's output from its sums; `friction` when the particle has one (superfluid).
    #[inline(always)]
    fn close(
        &self,
        v: &View<'_, T>,
        i: usize,
        friction: bool,
        num: T,
        den: T,
        (sx, sy, sw): (T, T, T),
    ) -> PressureOut<T> {
        let p = v.p;
        let zero = T::zero();
        let friction = self.friction.filter(|_| friction);
        let raw = self.p_tait;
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

impl<T: Real> Pressure<'_, T> {
    /// The gathers of particles i0..i0 + N in SIMD lanes (N = [`lanes::width`], the length of
    /// `out`), equal to [`Gather::gather`] of each bit for bit; `kind32` holds the kinds as i32;
    /// `cache`, when pass 1 kept it, the group's kernel values ([`lanes::WCache`]); `fluid`,
    /// each particle's (pⱼVⱼ, Vⱼ) from the Tait pressures, +0 for a wall. Only where
    /// [`lanes::available`].
    #[allow(clippy::too_many_arguments)]
    pub fn gather_lanes(
        &self,
        v: &View<'_, T>,
        kind32: &[i32],
        (pv, vf): (&[T], &[T]),
        i0: usize,
        cache: Option<&lanes::WCache<T>>,
        out: &mut [PressureOut<T>],
    ) {
        let p = v.p;
        let n = lanes::width::<T>();
        assert_eq!(out.len(), n);
        let zero = [T::zero(); 8];
        let (mut num, mut den, mut sx, mut sy, mut sw) = (zero, zero, zero, zero, zero);
        #[cfg(target_arch = "x86_64")]
        {
            use lanes::Lane;
            assert!(lanes::available::<T>());
            let (inv_h, sigma) = v.kernel.constants();
            let input = lanes::InterpolantInput {
                kind: kind32,
                pv,
                vf,
                vx: &p.vx,
                vy: &p.vy,
                inv_h,
                sigma,
                interpolate: self.interpolate,
                friction: self.friction.map(|(_, walls)| walls),
            };
            let selfterm =
                |l: usize| pressure_interpolant_term(self.p_tait[i0 + l], p.vol[i0 + l], self.w0);
            let num0 = T::Lane::arr(|l| selfterm(l).0);
            let den0 = T::Lane::arr(|l| selfterm(l).1);
            // SAFETY: AVX2 is present (asserted above)
            let s = unsafe {
                lanes::interpolant4::<T::Lane>(&lanes::geo(v), &input, i0, num0, den0, cache)
            };
            num[..n].copy_from_slice(s.num.as_ref());
            den[..n].copy_from_slice(s.den.as_ref());
            sx[..n].copy_from_slice(s.sx.as_ref());
            sy[..n].copy_from_slice(s.sy.as_ref());
            sw[..n].copy_from_slice(s.sw.as_ref());
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("no lanes on this target");
        for (l, o) in out.iter_mut().enumerate() {
            let i = i0 + l;
            *o = if self.gathers(p.kind[i]) {
                let friction = p.kind[i] == Kind::Superfluid;
                self.close(v, i, friction, num[l], den[l], (sx[l], sy[l], sw[l]))
            } else {
                PressureOut::default()
            };
        }
    }
}
