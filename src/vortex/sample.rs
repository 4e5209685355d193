//! The per-particle sample the vortex forces need from a cluster's members, as one gather over
//! each member's neighbours within 2h (a WGSL file of the same stem will mirror it): the sum and
//! the number of its superfluid neighbours' velocities (Eq. 20's inner mean), and the SPH curl
//! of the velocity (the `vorticity` reading of Γ, Eq. 17).

use crate::sph::passes::{Gather, View};
use crate::sph::real::Real;
use crate::sph::state::Kind;

/// One member's sample.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sample {
    /// Σ vs over superfluid neighbours within 2h (cm/s).
    pub svx: f64,
    pub svy: f64,
    /// How many there are.
    pub count: u32,
    /// (∇×v)·ẑ at the particle (1/s), when asked for; else 0.
    pub curl: f64,
}

/// The sample pass.
pub struct SamplePass {
    /// Compute the curl too.
    pub curl: bool,
}

impl<T: Real> Gather<T> for SamplePass {
    type Out = Sample;

    fn gathers(&self, kind: Kind) -> bool {
        kind == Kind::Normal
    }

    fn gather(&self, v: &View<'_, T>, i: usize) -> Sample {
        let p = v.p;
        let (vxi, vyi) = (p.vx[i].f64(), p.vy[i].f64());
        let mut s = Sample::default();
        v.nb.for_each(i, &p.x, &p.y, |q| {
            let j = q.j;
            let (vxj, vyj) = (p.vx[j].f64(), p.vy[j].f64());
            if p.kind[j] == Kind::Superfluid {
                s.svx += vxj;
                s.svy += vyj;
                s.count += 1;
            }
            if self.curl {
                // ∂x vy − ∂y vx with ∇ᵢWᵢⱼ = f (rᵢ − rⱼ)
                let f = v.kernel.grad_factor(q.r2.sqrt()).f64() * p.vol[j].f64();
                let (dx, dy) = (q.dx.f64(), q.dy.f64());
                s.curl += f * ((vyj - vyi) * dx - (vxj - vxi) * dy);
            }
        });
        s
    }
}
