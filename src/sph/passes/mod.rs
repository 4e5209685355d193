//! The passes of one step, written once for every backend. Each pass says, for one particle, which
//! neighbours it gathers over, which terms (from `sph::terms`) it sums and in which order, and what
//! it returns; a backend only maps [`Gather::gather`] over the particles (rayon on the CPU; a WGSL
//! file of the same stem will mirror each pass on the GPU) and stores the outputs.
//!
//! The step runs them in this order, each reading only what the earlier ones wrote:
//!
//! 1. [`density`]: kernel sum → density, volume, Tait pressure; the pair-collision velocity
//!    correction from the same pairs (both read positions and pre-collision velocities only).
//! 2. [`pressure`]: the Shepard-like interpolant of the Tait pressure over fluid neighbours; the
//!    superfluid's mutual friction from the same pairs (it reads velocities only), with the share
//!    of its reaction that each normal neighbour will receive.
//! 3. [`walls`]: the Adami ghost state of every wall particle from its fluid neighbours.
//! 4. [`colour`]: the Hu–Adams surface stress, only when the scene has surface tension.
//! 5. [`forces`]: every acceleration of a fluid particle in one sum over its neighbours:
//!    pressure (Hu–Adams, Riemann for close pairs), viscosity (Morris), transport velocity,
//!    rotational force, thermomechanical force, surface force, and on a normal particle the
//!    mutual-friction reaction of its superfluid neighbours (a gather of pass 2's shares, so the
//!    sum does not depend on threads).
//!
//! Every pass is a gather (no particle writes into another's output), so results are the same
//! on any number of threads and need no atomics on a GPU. Pair geometry is recomputed from the
//! positions in each pass rather than stored: memory traffic, not arithmetic, limits the step.

pub mod colour;
pub mod density;
pub mod forces;
pub mod lanes;
pub mod pressure;
pub mod walls;

use super::grid::{Neighbours, Pair};
use super::kernel::CubicSpline;
use super::real::Real;
use super::state::{Kind, Particles};

/// What every gather reads: the state as the previous passes left it, the neighbour lists and
/// the kernel.
pub struct View<'a, T> {
    pub p: &'a Particles<T>,
    pub nb: &'a Neighbours<T>,
    pub kernel: &'a CubicSpline<T>,
}

impl<T: Real> View<'_, T> {
    /// Calls `f` for each candidate neighbour of i (within 2h + skin), in ascending index. Every
    /// pass weights its pair terms by W or ∇W, which are exactly zero beyond the support 2h, so
    /// candidates beyond it add zeros: the sums equal those over the neighbours within 2h, and
    /// the loop has no unpredictable branch. A term that is not weighted by the kernel must test
    /// `r2` itself (the pair collision does).
    #[inline(always)]
    pub fn pairs(&self, i: usize, f: impl FnMut(Pair<T>)) {
        self.nb.for_each_candidate(i, &self.p.x, &self.p.y, f)
    }
}

/// One pass: a sum over the neighbours of each particle that takes part.
pub trait Gather<T: Real>: Sync {
    /// What one particle's sum gives.
    type Out: Copy + Default + Send + Sync;
    /// Whether a particle of this kind takes part; the others get `Out::default()`.
    fn gathers(&self, kind: Kind) -> bool;
    /// The sum of particle i.
    fn gather(&self, v: &View<'_, T>, i: usize) -> Self::Out;
}

/// The terms the passes sum for these parameters, in pass order (the manifest's `terms`; the
/// passes' constructors read the same parameters).
pub fn terms(params: &super::params::SolverParams) -> Vec<&'static str> {
    let tf = params.two_fluid.as_ref();
    let mut t = vec!["summation_density"];
    if params.collision {
        t.push("collision");
    }
    t.push("tait");
    if params.shepard_pressure {
        t.push("shepard_pressure");
    }
    t.push("wall_ghosts");
    if tf.is_some_and(|t| t.surface_tension > 0.0) {
        t.push("surface_tension");
    }
    t.push("pressure_hu_adams");
    if params.riemann {
        t.push("riemann");
    }
    if tf.is_some_and(|t| t.interface_pressure > 0.0) {
        t.push("interface_pressure");
    }
    if params.nu > 0.0 {
        t.push("viscosity");
    }
    if params.transport_pressure > 0.0 {
        t.push("transport_velocity");
    }
    if tf.is_some_and(|t| t.rotational.is_some()) {
        t.push("rotational_force");
    }
    if tf.is_some_and(|t| t.thermomechanical.is_some()) {
        t.push("thermomechanical");
    }
    if tf.is_some_and(|t| t.mutual_friction.is_some()) {
        t.push("mutual_friction");
    }
    if let Some(v) = &params.vortex {
        t.push("vortex_detection");
        if v.magnus {
            t.push("magnus");
        }
        if v.interaction {
            t.push("vortex_interaction");
        }
        if v.damping.is_some() {
            t.push("vortex_damping");
        }
        if v.split {
            t.push("vortex_split");
        }
        if v.mobile() {
            t.push("vortex_mobility");
        }
    }
    t
}

/// Rest density by particle kind (all ρ0 for a single fluid).
pub fn rest_densities<T: Real>(params: &super::params::SolverParams) -> [T; 3] {
    match &params.two_fluid {
        Some(tf) => tf.rest_density.map(T::c),
        None => [T::c(params.rho0); 3],
    }
}
