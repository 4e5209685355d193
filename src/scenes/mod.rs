//! Scene setups: particle layouts, wall motions and solver parameters for each scene kind.

pub mod cavity;
pub mod rotating_cylinder;
pub mod taylor_green;

use crate::config::{Scene, SceneKind};
use crate::sph::params::SolverParams;
use crate::sph::real::Real;
use crate::sph::state::Particles;

/// What a backend is built from.
pub struct Setup<T> {
    pub params: SolverParams,
    pub particles: Particles<T>,
}

/// Number of particles (fluid + wall) a scene will hold, computed without allocating them.
pub fn particle_count(scene: &Scene) -> usize {
    match scene.kind {
        SceneKind::Cavity => cavity::particle_count(scene),
        SceneKind::TaylorGreen => taylor_green::particle_count(scene),
        SceneKind::RotatingCylinder => rotating_cylinder::particle_count(scene),
    }
}

/// Builds the initial state of a scene.
pub fn build<T: Real>(scene: &Scene) -> Setup<T> {
    match scene.kind {
        SceneKind::Cavity => cavity::build(scene),
        SceneKind::TaylorGreen => taylor_green::build(scene),
        SceneKind::RotatingCylinder => rotating_cylinder::build(scene),
    }
}

/// Solver parameters common to every scene, for spacing `dp`, reference speed `vref` and domain.
pub fn base_params(
    scene: &Scene,
    dp: f64,
    vref: f64,
    domain: crate::sph::grid::Domain,
) -> SolverParams {
    let s = &scene.sph;
    let c0 = s.sound_speed_factor * vref;
    let rho0 = scene.fluid.density;
    let p0 = rho0 * c0 * c0 / 7.0;
    SolverParams {
        dp,
        h: s.h_over_dp * dp,
        rho0,
        c0,
        pb: s.background_pressure * p0,
        nu: scene.viscosity(),
        riemann: s.riemann,
        collision: s.collision,
        collision_distance: s.collision_distance,
        restitution: s.restitution,
        shepard_pressure: s.shepard_pressure,
        resort_every: s.resort_every,
        simd: scene.run.simd,
        neighbour_skin: s.neighbour_skin,
        transport_pressure: s.transport_velocity * p0,
        safety: scene.run.safety,
        viscous_substeps: s.viscous_substeps as u32,
        domain,
        wall_motion: crate::sph::params::WallMotion::Fixed,
        c_max: c0,
        two_fluid: None,
        vortex: None,
    }
}
