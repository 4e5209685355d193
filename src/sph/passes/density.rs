//! Pass 1: the summation density ρᵢ = mᵢ Σⱼ Wᵢⱼ (self and walls included), the volume mᵢ/ρᵢ and
//! the Tait pressure of each fluid particle, and from the same pairs the pair-collision velocity
//! correction (Jacobi: every correction from the pre-collision velocities).

use super::{Gather, View};
use crate::sph::params::SolverParams;
use crate::sph::real::Real;
use crate::sph::state::Kind;
use crate::sph::terms::collision_shakibaeinia2012::collision_dv;
use crate::sph::terms::tait::Tait;

/// The density pass's constants.
pub struct Density<T> {
    /// W(0), the self term.
    pub w0: T,
    /// Rest density by kind.
    pub rest: [T; 3],
    pub eos: Tait<T>,
    /// (αc dp)², e: pairs closer than αc dp collide, when collisions are on.
    pub collision: Option<(T, T)>,
}

impl<T: Real> Density<T> {
    pub fn new(params: &SolverParams, eos: Tait<T>, w0: T) -> Self {
        let dc = T::c(params.collision_distance * params.dp);
        Density {
            w0,
            rest: super::rest_densities(params),
            eos,
            collision: params
                .collision
                .then(|| (dc * dc, T::c(params.restitution))),
        }
    }
}

/// One fluid particle's density, volume, Tait pressure and collision correction.
#[derive(Clone, Copy, Debug, Default)]
pub struct DensityOut<T> {
    pub rho: T,
    pub vol: T,
    /// Tait pressure before the Shepard interpolant.
    pub p_tait: T,
    /// Δv of the pair collisions.
    pub dvx: T,
    pub dvy: T,
}

impl<T: Real> Gather<T> for Density<T> {
    type Out = DensityOut<T>;

    fn gathers(&self, kind: Kind) -> bool {
        kind.is_fluid()
    }

    #[inline]
    fn gather(&self, v: &View<'_, T>, i: usize) -> DensityOut<T> {
        let (p, k) = (v.p, v.kernel);
        let mut wsum = T::zero();
        let (mut sx, mut sy) = (T::zero(), T::zero());
        v.pairs(i, |q| {
            let r = q.r2.sqrt();
            wsum += k.w(r);
            if let Some((dc2, e)) = self.collision {
                let r2 = r * r;
                if r2 < dc2 {
                    let j = q.j;
                    let ratio = if p.kind[j] == Kind::Wall {
                        T::one()
                    } else {
                        p.mass[j] / (p.mass[i] + p.mass[j])
                    };
                    let (a, b) = collision_dv(
                        p.vx[i] - p.vx[j],
                        p.vy[i] - p.vy[j],
                        q.dx,
                        q.dy,
                        r2,
                        e,
                        ratio,
                    );
                    sx += a;
                    sy += b;
                }
            }
        });
        let m = p.mass[i];
        let rho = m * (self.w0 + wsum);
        DensityOut {
            rho,
            vol: m / rho,
            p_tait: self
                .eos
                .tait_pressure_rest(rho, self.rest[p.kind[i] as usize]),
            dvx: sx,
            dvy: sy,
        }
    }
}
