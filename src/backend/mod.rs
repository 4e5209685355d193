//! Backends schedule the SPH passes (neighbours → density → pressure → walls → forces → integrate)
//! over the particle state. The physics lives in `sph::terms`; a backend only decides where it runs.

pub mod cpu;
pub mod domain;
pub mod gpu;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use crate::sph::state::Snapshot;

pub use crate::error::BlowUp;

/// Wall time spent per stage of the step, for the manifest: `stages` over the steps taken, and
/// `setup` the backend's work before the first step (the initial sort, lists and evaluation), so
/// that Σ `stages` / steps is the cost of one step on every backend.
#[derive(Clone, Debug, Default)]
pub struct StageTimers {
    pub stages: BTreeMap<&'static str, Duration>,
    pub setup: Duration,
}

impl StageTimers {
    /// Runs `f`, charging its wall time to `stage`.
    pub fn time<R>(&mut self, stage: &'static str, f: impl FnOnce() -> R) -> R {
        let t0 = Instant::now();
        let r = f();
        *self.stages.entry(stage).or_default() += t0.elapsed();
        r
    }

    /// Ends the setup: what the stages hold so far (the evaluation before the first step) moves
    /// to `setup`.
    pub fn close_setup(&mut self) {
        self.setup += self.stages.values().sum::<Duration>();
        self.stages.clear();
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
    /// The SIMD lanes the passes run in (`"avx2"`, or `"avx2+avx512vl"` for the same lanes in the
    /// AVX-512VL encoding), or `"off"` (manifest `simd`).
    fn simd(&self) -> &'static str {
        "off"
    }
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
    /// The device the backend computes on (a clone sharing it), for the renderer; None on the CPU.
    fn device(&self) -> Option<crate::device::Device> {
        None
    }
    /// Where the state lives on a device: frames' splat inputs written there, so that frames
    /// are drawn without reading the state back. None on the CPU.
    fn frames(&self) -> Option<&dyn crate::device::DeviceFrames> {
        None
    }
    /// How the particles are split over MPI ranks (None in one process).
    fn decomposition(&self) -> Option<serde_json::Value> {
        None
    }
    /// Device memory the backend's buffers take (bytes; None on the CPU).
    fn device_bytes(&self) -> Option<u64> {
        None
    }
    /// How often the whole state was read back from a device (None on the CPU).
    fn state_reads(&self) -> Option<u64> {
        None
    }
    /// The device adapter the backend computes on, e.g. "NVIDIA H100 (Vulkan, DiscreteGpu)";
    /// None on the CPU.
    fn adapter(&self) -> Option<String> {
        None
    }
    /// Time each pass on its own (the GPU backend then submits and waits for every pass, which
    /// costs throughput); false when the backend's stage timers need no such mode.
    fn set_profile(&mut self, _on: bool) -> bool {
        false
    }
    /// How the per-stage times are measured.
    fn timing_method(&self) -> &'static str {
        "host timing of each stage"
    }
}

/// Builds the backend `kind` (a scene's `[run] backend`) over an initial state: with
/// [`restore`], the one place that names a backend's type. The GPU backend runs in f32 (the
/// scene's `run.precision` is then f32, see `config`).
pub fn open<T: crate::sph::real::Real>(
    kind: crate::config::BackendKind,
    params: crate::sph::params::SolverParams,
    particles: crate::sph::state::Particles<T>,
) -> Result<Box<dyn Backend>, crate::Error> {
    if let Some(ranks) = crate::ranks::scene_ranks() {
        over_ranks(kind)?;
        return Ok(Box::new(domain::DomainBackend::new(
            ranks, params, particles,
        )?));
    }
    match kind {
        // `run::resolve_backend` resolves auto before a run; a caller that skips it gets the CPU
        crate::config::BackendKind::Cpu | crate::config::BackendKind::Auto => {
            Ok(Box::new(cpu::CpuBackend::new(params, particles)?))
        }
        crate::config::BackendKind::Gpu => {
            Ok(Box::new(gpu::GpuBackend::new(params, particles.to_f32())?))
        }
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
) -> Result<Box<dyn Backend>, crate::Error> {
    if let Some(ranks) = crate::ranks::scene_ranks() {
        over_ranks(kind)?;
        return Ok(Box::new(domain::DomainBackend::restore(
            ranks, params, initial, saved, vortex, time, step, dt,
        )?));
    }
    match kind {
        crate::config::BackendKind::Cpu | crate::config::BackendKind::Auto => Ok(Box::new(
            cpu::CpuBackend::restore(params, initial, saved, vortex, time, step, dt),
        )),
        crate::config::BackendKind::Gpu => Ok(Box::new(gpu::GpuBackend::restore(
            params,
            &initial.clone().to_f32(),
            saved.to_f32(),
            vortex,
            time,
            step,
            dt,
        )?)),
    }
}

/// Over several MPI ranks only the CPU backend runs (refused with exit 2 otherwise).
pub fn over_ranks(kind: crate::config::BackendKind) -> Result<(), crate::Error> {
    if kind == crate::config::BackendKind::Gpu {
        return Err(crate::Error::Refused(
            "`--backend gpu` over several MPI ranks is not built; the ranks split the scene on the CPU backend (`--backend cpu`)".into(),
        ));
    }
    Ok(())
}

/// What is wrong with fluid particle `i` that a backend's scan found unphysical: a non-finite
/// value, a position outside the domain, or a speed above the sound speed `c_max`.
pub fn describe_bad<T: crate::sph::real::Real>(
    p: &crate::sph::state::Particles<T>,
    i: usize,
    c_max: f64,
) -> String {
    let names = ["x", "y", "vx", "vy", "density", "pressure", "ax", "ay"];
    let vals = [
        p.x[i], p.y[i], p.vx[i], p.vy[i], p.rho[i], p.p[i], p.ax[i], p.ay[i],
    ];
    if let Some(k) = vals.iter().position(|v| !v.is_finite()) {
        return format!("has non-finite {} = {:?}", names[k], vals[k].f64());
    }
    let speed = (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]).sqrt().f64();
    if speed > c_max {
        format!(
            "moves at {speed:.4e} cm/s, above the sound speed c0 = {c_max:.4e} cm/s (time step too large or flow too fast for this c0)"
        )
    } else {
        format!(
            "left the domain at ({:.4e}, {:.4e}) cm",
            p.x[i].f64(),
            p.y[i].f64()
        )
    }
}

/// SHA-256 of positions and velocities (as f64) in original particle order (hex): the
/// manifest's `final_state_sha256`, the same function for every backend.
pub fn state_hash<T: crate::sph::real::Real>(p: &crate::sph::state::Particles<T>) -> String {
    use sha2::{Digest, Sha256};
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_unstable_by_key(|&k| p.id[k]);
    let mut h = Sha256::new();
    for k in order {
        for v in [p.x[k], p.y[k], p.vx[k], p.vy[k]] {
            h.update(v.f64().to_le_bytes());
        }
    }
    format!("{:x}", h.finalize())
}
