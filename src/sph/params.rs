//! Resolved solver parameters: what a backend needs to advance a scene, in CGS units.

use super::grid::Domain;

/// How wall particles move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WallMotion {
    /// Positions fixed; each wall particle keeps its prescribed (tangential) velocity, as a lid.
    Fixed,
    /// The wall turns rigidly at Ω (rad/s, counter-clockwise) about (cx, cy).
    Rotating { omega: f64, cx: f64, cy: f64 },
}

/// Everything a backend needs besides the particles.
#[derive(Clone, Debug)]
pub struct SolverParams {
    /// Initial particle spacing dp (cm).
    pub dp: f64,
    /// Smoothing length h (cm).
    pub h: f64,
    /// Rest density ρ0 (g/cm³).
    pub rho0: f64,
    /// Artificial sound speed c0 (cm/s).
    pub c0: f64,
    /// Background pressure pb (dyn/cm²).
    pub pb: f64,
    /// Kinematic viscosity ν (cm²/s); 0 for an inviscid run.
    pub nu: f64,
    /// Use the Riemann-solver pressure for pairs closer than dp.
    pub riemann: bool,
    /// Apply the pair-collision velocity correction.
    pub collision: bool,
    /// Collision distance as a fraction αc of dp.
    pub collision_distance: f64,
    /// Restitution coefficient e of the pair collision.
    pub restitution: f64,
    /// Apply the Shepard-like pressure interpolant.
    pub shepard_pressure: bool,
    /// Transport-velocity background pressure p_t (dyn/cm²); 0 = particles move with v.
    pub transport_pressure: f64,
    /// Verlet skin of the neighbour lists, as a fraction of h: lists hold pairs within (2 + skin)h
    /// and are rebuilt once a particle has moved skin·h/2; 0 rebuilds every step.
    pub neighbour_skin: f64,
    /// Re-sort particles along the Morton curve every this many steps.
    pub resort_every: u64,
    /// Safety factor multiplying all three time-step bounds.
    pub safety: f64,
    /// The domain (bounding box, periodicity).
    pub domain: Domain,
    /// Motion of the wall particles.
    pub wall_motion: WallMotion,
}

impl SolverParams {
    /// p0 = ρ0 c0²/7 (dyn/cm²).
    pub fn p0(&self) -> f64 {
        self.rho0 * self.c0 * self.c0 / 7.0
    }

    /// The stable time step for the given largest speed and acceleration (SPEC §3).
    pub fn time_step(&self, vmax: f64, amax: f64) -> f64 {
        let mut dt = 0.25 * self.h / (self.c0 + vmax);
        if self.nu > 0.0 {
            dt = dt.min(0.125 * self.h * self.h / self.nu);
        }
        if amax > 0.0 {
            dt = dt.min(0.25 * (self.h / amax).sqrt());
        }
        self.safety * dt
    }
}
