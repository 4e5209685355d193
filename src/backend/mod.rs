//! Backends schedule the SPH passes (neighbours → density → pressure → walls → forces → integrate)
//! over the particle state. The physics lives in `sph::terms`; a backend only decides where it runs.

pub mod cpu;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use crate::sph::state::Snapshot;

/// A run stopped because the state became unphysical (exit code 3).
#[derive(Debug, Clone, thiserror::Error)]
#[error("blow-up at step {step} (t = {time:.6e} s): particle {particle} {what}")]
pub struct BlowUp {
    pub step: u64,
    pub time: f64,
    pub particle: u32,
    pub what: String,
}

/// Wall time spent per stage of the step, for the manifest.
#[derive(Clone, Debug, Default)]
pub struct StageTimers {
    pub stages: BTreeMap<&'static str, Duration>,
}

impl StageTimers {
    /// Runs `f`, charging its wall time to `stage`.
    pub fn time<R>(&mut self, stage: &'static str, f: impl FnOnce() -> R) -> R {
        let t0 = Instant::now();
        let r = f();
        *self.stages.entry(stage).or_default() += t0.elapsed();
        r
    }

    /// Seconds per stage.
    pub fn seconds(&self) -> BTreeMap<String, f64> {
        self.stages
            .iter()
            .map(|(k, v)| (k.to_string(), v.as_secs_f64()))
            .collect()
    }
}

/// One way of advancing the particle state.
pub trait Backend: Send {
    /// Backend name and precision, e.g. "cpu-rayon f64".
    fn name(&self) -> String;
    /// Number of particles (fluid and wall).
    fn len(&self) -> usize;
    /// True when the backend holds no particle.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Number of fluid particles.
    fn fluid_len(&self) -> usize;
    /// Simulated time (s).
    fn time(&self) -> f64;
    /// Steps taken.
    fn steps(&self) -> u64;
    /// The time step the next step will take (s).
    fn dt(&self) -> f64;
    /// Advances one step.
    fn step(&mut self) -> Result<(), BlowUp>;
    /// f64 copy of the state in original particle order.
    fn snapshot(&self) -> Snapshot;
    /// SHA-256 of positions and velocities in original particle order (hex).
    fn state_hash(&self) -> String;
    /// Per-stage wall time.
    fn timers(&self) -> &StageTimers;
    /// "f64" or "f32".
    fn precision(&self) -> &'static str;
    /// The full particle state, bit-exact, for a checkpoint (see `output::checkpoint`).
    fn encode_state(&self) -> Vec<u8>;
    /// The terms each step sums (see `sph::passes::terms`).
    fn terms(&self) -> Vec<&'static str> {
        crate::sph::passes::terms(self.params())
    }
    /// The clusters of the last detection with their forces, when the scene has vortex dynamics.
    fn vortices(&self) -> Option<&crate::vortex::VortexState> {
        None
    }
    /// The solver parameters the backend runs with.
    fn params(&self) -> &crate::sph::params::SolverParams;
}

/// Builds the backend `kind` (a scene's `[run] backend`) over an initial state: with
/// [`restore`], the one place that names a backend's type.
pub fn open<T: crate::sph::real::Real>(
    kind: crate::config::BackendKind,
    params: crate::sph::params::SolverParams,
    particles: crate::sph::state::Particles<T>,
) -> Result<Box<dyn Backend>, BlowUp> {
    match kind {
        crate::config::BackendKind::Cpu => Ok(Box::new(cpu::CpuBackend::new(params, particles)?)),
    }
}

/// Rebuilds the backend `kind` from a checkpoint: `saved` is the particle state as written (in
/// the backend's internal order), `vortex` its vortex state, `initial` the scene's initial state, and time, step and dt
/// those of the checkpoint, so that the next step is the one the original run would have taken.
#[allow(clippy::too_many_arguments)]
pub fn restore<T: crate::sph::real::Real>(
    kind: crate::config::BackendKind,
    params: crate::sph::params::SolverParams,
    initial: &crate::sph::state::Particles<T>,
    saved: crate::sph::state::Particles<T>,
    vortex: Option<crate::vortex::VortexState>,
    time: f64,
    step: u64,
    dt: f64,
) -> Box<dyn Backend> {
    match kind {
        crate::config::BackendKind::Cpu => Box::new(cpu::CpuBackend::restore(
            params, initial, saved, vortex, time, step, dt,
        )),
    }
}
