//! Pass 1: the summation density ρᵢ = mᵢ Σⱼ Wᵢⱼ (self and walls included), the volume mᵢ/ρᵢ and
//! the Tait pressure of each fluid particle, and from the same pairs the pair-collision velocity
//! correction (Jacobi: every correction from the pre-collision velocities).

use super::{lanes, Gather, View};
use crate::sph::params::SolverParams;
use crate::sph::real::Real;
use crate::sph::state::{Kind, Particles};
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
            if let Some((dc2, _)) = self.collision {
                if r * r < dc2 {
                    let (a, b) = self.collide(p, i, q.j, q.dx, q.dy, r);
                    sx += a;
                    sy += b;
                }
            }
        });
        self.close(p, i, wsum, (sx, sy))
    }
}

impl<T: Real> Density<T> {
    /// The collision correction of pair (i, j) at r < αc dp (collisions on).
    #[inline(always)]
    fn collide(&self, p: &Particles<T>, i: usize, j: usize, dx: T, dy: T, r: T) -> (T, T) {
        let (_, e) = self.collision.expect("collisions");
        let ratio = if p.kind[j] == Kind::Wall {
            T::one()
        } else {
            p.mass[j] / (p.mass[i] + p.mass[j])
        };
        collision_dv(
            p.vx[i] - p.vx[j],
            p.vy[i] - p.vy[j],
            dx,
            dy,
            r * r,
            e,
            ratio,
        )
    }

    /// Particle i's output from Σ W and the collision sums.
    #[inline(always)]
    fn close(&self, p: &Particles<T>, i: usize, wsum: T, (sx, sy): (T, T)) -> DensityOut<T> {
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

impl<T: Real> Density<T> {
    /// The gathers of particles i0..i0 + N in SIMD lanes (N = [`lanes::width`], the length of
    /// `out`), equal to [`Gather::gather`] of each bit for bit; with `cache`, the group's kernel
    /// values go there for pass 2 ([`lanes::WCache`]). Only where [`lanes::available`].
    pub fn gather_lanes(
        &self,
        v: &View<'_, T>,
        i0: usize,
        cache: Option<&mut lanes::WCache<T>>,
        out: &mut [DensityOut<T>],
    ) {
        let p = v.p;
        let n = lanes::width::<T>();
        assert_eq!(out.len(), n);
        let mut w = [T::zero(); 8];
        let mut dv = [(T::zero(), T::zero()); 8];
        #[cfg(target_arch = "x86_64")]
        {
            assert!(lanes::available::<T>());
            let geo = lanes::geo(v);
            let (inv_h, sigma) = v.kernel.constants();
            let dc2 = self.collision.map_or(-T::one(), |(d, _)| d);
            // SAFETY: AVX2 is present (asserted above)
            let s = unsafe {
                lanes::density4::<T::Lane>(&geo, inv_h, sigma, dc2, i0, cache, |l, j, dx, dy, r| {
                    let (a, b) = self.collide(p, i0 + l, j, dx, dy, r);
                    dv[l].0 += a;
                    dv[l].1 += b;
                })
            };
            w[..n].copy_from_slice(s.as_ref());
        }
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("no lanes on this target");
        for (l, o) in out.iter_mut().enumerate() {
            let i = i0 + l;
            *o = if self.gathers(p.kind[i]) {
                self.close(p, i, w[l], dv[l])
            } else {
                DensityOut::default()
            };
        }
    }
}
