//! Pass 3: the ghost state of every wall particle from its fluid neighbours (Adami, Hu & Adams
//! 2012): pressure extrapolated with the wall's acceleration, the density that pressure gives,
//! the no-slip ghost velocity 2v_w − ṽ, and, for the normal fluid's own viscosity, a ghost velocity
//! from the normal fluid alone.

use super::{lanes, Gather, View};
use crate::sph::real::Real;
use crate::sph::state::Kind;
use crate::sph::terms::tait::Tait;
use crate::sph::terms::walls_adami2012::WallSums;

/// The wall pass's constants.
pub struct Walls<T> {
    pub eos: Tait<T>,
    /// Rest density of wall particles.
    pub rest: T,
    /// Also the ghost velocity from the normal fluid only (`two_fluid.ghost_velocity = "normal"`);
    /// else that one equals the all-fluid ghost velocity.
    pub normal_ghost: bool,
}

/// One wall particle's ghost state.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallOut<T> {
    pub p: T,
    pub rho: T,
    pub vol: T,
    /// Ghost velocity from every fluid neighbour.
    pub gx: T,
    pub gy: T,
    /// Ghost velocity for the normal fluid's viscosity.
    pub gnx: T,
    pub gny: T,
}

impl<T: Real> Gather<T> for Walls<T> {
    type Out = WallOut<T>;

    fn gathers(&self, kind: Kind) -> bool {
        kind == Kind::Wall
    }

    #[inline]
    fn gather(&self, v: &View<'_, T>, w: usize) -> WallOut<T> {
        let p = v.p;
        let mut s = WallSums::default();
        let mut sn = WallSums::default();
        v.pairs(w, |q| {
            let f = q.j;
            if p.kind[f].is_fluid() {
                let wk = v.kernel.w(q.r2.sqrt());
                s.add(wk, p.vx[f], p.vy[f], p.p[f], p.rho[f], q.dx, q.dy);
                if self.normal_ghost && p.kind[f] == Kind::Normal {
                    sn.add_velocity(wk, p.vx[f], p.vy[f]);
                }
            }
        });
        self.close(v, w, &s, &sn)
    }
}

impl<T: Real> Walls<T> {
    /// Wall particle w's ghost state from its sums over the fluid (`s`) and over the normal
    /// fluid (`sn`, with `normal_ghost`).
    #[inline(always)]
    fn close(&self, v: &View<'_, T>, w: usize, s: &WallSums<T>, sn: &WallSums<T>) -> WallOut<T> {
        let p = v.p;
        let (vwx, vwy, awx, awy) = (p.vx[w], p.vy[w], p.ax[w], p.ay[w]);
        let (pw, gx, gy) = s.adami_wall_state(vwx, vwy, awx, awy, self.eos.pb);
        let (gnx, gny) = if self.normal_ghost {
            sn.ghost_velocity(vwx, vwy)
        } else {
            (gx, gy)
        };
        let rho = self.eos.tait_density_rest(pw, self.rest);
        WallOut {
            p: pw,
            rho,
            vol: p.mass[w] / rho,
            gx,
            gy,
            gnx,
            gny,
        }
    }

    /// The gathers of the wall particles `il` (N = [`lanes::width`] of them, as many as `out`
    /// holds) in SIMD lanes, equal to [`Gather::gather`] of each bit for bit; `kind32` holds the
    /// kinds as i32. Only where [`lanes::available`].
    pub fn gather_lanes(
        &self,
        v: &View<'_, T>,
        kind32: &[i32],
        il: &[usize],
        out: &mut [WallOut<T>],
    ) {
        assert!(il.len() == lanes::width::<T>() && out.len() == il.len());
        assert!(il.iter().all(|&i| v.p.kind[i] == Kind::Wall));
        #[cfg(target_arch = "x86_64")]
        {
            use lanes::Lane;
            assert!(lanes::available::<T>());
            let p = v.p;
            let (inv_h, sigma) = v.kernel.constants();
            let input = lanes::WallInput {
                kind: kind32,
                vx: &p.vx,
                vy: &p.vy,
                p: &p.p,
                rho: &p.rho,
                inv_h,
                sigma,
                normal: self.normal_ghost,
            };
            let il = T::Lane::arr(|l| il[l]);
            // SAFETY: AVX2 is present (asserted above)
            let s = unsafe { lanes::walls4::<T::Lane>(&lanes::geo(v), &input, il) };
            for (l, o) in out.iter_mut().enumerate() {
                let (a, n) = (
                    s.fluid.map(|a| a.as_ref()[l]),
                    s.normal.map(|a| a.as_ref()[l]),
                );
                let sums = WallSums {
                    w: a[0],
                    vx: a[1],
                    vy: a[2],
                    p: a[3],
                    rx: a[4],
                    ry: a[5],
                };
                let normal = WallSums {
                    w: n[0],
                    vx: n[1],
                    vy: n[2],
                    ..WallSums::default()
                };
                *o = self.close(v, il.as_ref()[l], &sums, &normal);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("no lanes on this target: {kind32:?} {out:?}");
    }
}
