//! Pass 3: the ghost state of every wall particle from its fluid neighbours (Adami, Hu & Adams
//! 2012): pressure extrapolated with the wall's acceleration, the density that pressure gives,
//! the no-slip ghost velocity 2v_w − ṽ, and, for the normal fluid's own viscosity, a ghost velocity
//! from the normal fluid alone.

use super::{Gather, View};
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
}
