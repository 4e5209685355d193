//! Running a scene end to end: validate, refuse what cannot fit, create the run directory, step the
//! backend, write metrics as it goes, and write the scene's validation at the end. The jobs live
//! apart: `driver` (the step loop), `schedule` (every N steps, and what a resumed run keeps),
//! `observers` (frames and Rerun), `manifest`, `signals`; the scene kinds' own parts are
//! `crate::validation`'s.

pub mod bench;
mod branch;
pub mod calibrate;
mod driver;
mod manifest;
mod observers;
pub mod schedule;

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::analysis::diagnostics::Diagnostics;
use crate::backend::{self, Backend};
use crate::config::{ConfigError, Precision, Scene};
use crate::error::{Error, Result};
use crate::output::checkpoint;
use crate::output::lock::{create_run_dir, RunLock};
use crate::output::metrics::{CsvWriter, METRICS_COLUMNS, TIMING_COLUMNS};
use crate::output::{write_atomic, write_json};
use crate::render::{FrameSettings, Renderer};
use crate::scenes;
use crate::sph::real::Real;
use crate::sph::state::{Particles, Snapshot};
use crate::telemetry::available_memory;
use crate::telemetry::rerun_sink::Target as RerunTarget;
use crate::validation;
use crate::vortex::VortexState;
use crate::{ranks, signals};
use branch::Branch;
use driver::{Carried, Driver};
use schedule::Schedule;

/// What `he4sph run` was asked for.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    pub scene: PathBuf,
    /// Run directory; default `runs/<scene name>`.
    pub out: Option<PathBuf>,
    /// `--set KEY=VALUE` assignments, applied in order.
    pub sets: Vec<String>,
    pub force: bool,
    pub quiet: bool,
    /// Rerun recording or viewer, if any.
    pub rerun: RerunTarget,
    /// `--from RUN_DIR`: start from that run's newest valid checkpoint instead of the scene's
    /// initial state (a branch: [`Branch`]).
    pub from: Option<PathBuf>,
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct RunSummary {
    pub dir: PathBuf,
    pub steps: u64,
    pub time: f64,
    pub wall_seconds: f64,
    pub particles: usize,
    pub particle_steps_per_second: f64,
    pub state_hash: String,
    pub validation: Option<serde_json::Value>,
    pub status: String,
}

/// Bytes a scene is expected to need, estimated before anything is allocated.
pub fn memory_estimate(scene: &Scene) -> u64 {
    let n = scenes::particle_count(scene) as u64;
    let per = match scene.run.precision {
        Precision::F64 => crate::backend::cpu::bytes_per_particle::<f64>(32),
        Precision::F32 => crate::backend::cpu::bytes_per_particle::<f32>(32),
    } as u64;
    // the output snapshot and the scene's initial state (f64), sort buffers: about twice the
    // f64 state again
    n * (per + 2 * Particles::<f64>::bytes_per_particle() as u64)
}

/// Refuses a scene whose memory estimate exceeds what the machine has available.
pub fn check_memory(scene: &Scene) -> Result<()> {
    let need = memory_estimate(scene);
    if let Some(avail) = available_memory() {
        if need > avail {
            let (key, val) = validation::of(scene.kind).resolution(scene);
            return Err(ConfigError::new(
                &scene.file,
                key,
                format!(
                    "`{key}` = {val} needs about {:.1} GiB for {} particles, but this machine has {:.1} GiB available; lower the resolution",
                    need as f64 / 2f64.powi(30),
                    scenes::particle_count(scene),
                    avail as f64 / 2f64.powi(30)
                ),
            )
            .into());
        }
    }
    Ok(())
}

/// Steps a scene is expected to take: `run.end_time` over the time step at the scene's reference
/// speed (every bound of SPEC §3, with `run.safety`), or `run.max_steps` where lower; with the
/// time step and the name of the bound that governs it.
pub fn step_estimate(scene: &Scene) -> (f64, f64, &'static str) {
    let params = scenes::build::<f32>(scene).params;
    let vref = validation::of(scene.kind).reference_speed(scene);
    let (name, dt) = params
        .time_step_bounds(vref)
        .fold(("", f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    let dt = dt * scene.run.safety;
    let mut steps = scene.run.end_time / dt;
    if scene.run.max_steps > 0 {
        steps = steps.min(scene.run.max_steps as f64);
    }
    (steps, dt, name)
}

/// Refuses (exit 2) a scene whose step estimate ([`step_estimate`]) passes `run.step_limit`:
/// a run that would not end in any reasonable time, named with the bound that governs.
pub fn check_duration(scene: &Scene) -> Result<()> {
    let (steps, dt, name) = step_estimate(scene);
    if steps.is_finite() && steps <= scene.run.step_limit {
        return Ok(());
    }
    Err(ConfigError::new(
        &scene.file,
        "run.step_limit",
        format!(
            "the scene needs about {steps:.2e} steps to run.end_time = {:?} s: its time step is {dt:.3e} s (run.safety = {:?} times {name}), and `run.step_limit` is {:.0e}; lower the end time, raise run.safety or change what governs the step, or set `run.max_steps` or raise `run.step_limit` if a run that long is meant",
            scene.run.end_time, scene.run.safety, scene.run.step_limit
        ),
    )
    .into())
}

/// Builds the backend a scene asks for (`[run] backend`, `run.precision`) over its initial state.
pub fn make_backend(scene: &Scene) -> Result<Box<dyn Backend>> {
    open_backend(scene, None)
}

/// Rebuilds a scene's backend from a checkpoint payload.
fn restore_backend(
    scene: &Scene,
    h: &checkpoint::Header,
    payload: &[u8],
) -> Result<Box<dyn Backend>> {
    open_backend(scene, Some((h, payload)))
}

/// The backend of a scene in its precision, over its initial state or restored from a
/// checkpoint; `backend::open` and `backend::restore` choose the implementation.
fn open_backend(
    scene: &Scene,
    saved: Option<(&checkpoint::Header, &[u8])>,
) -> Result<Box<dyn Backend>> {
    fn build<T: Real>(
        scene: &Scene,
        saved: Option<(&checkpoint::Header, &[u8])>,
    ) -> Result<Box<dyn Backend>> {
        let setup = scenes::build::<T>(scene);
        let kind = scene.run.backend;
        let Some((h, payload)) = saved else {
            return backend::open(kind, setup.params, setup.particles);
        };
        let n = h.particles as usize;
        let (particles, rest) = payload.split_at(Particles::<T>::encoded_len(n).min(payload.len()));
        let state = checkpoint::decode::<T>(particles, n)
            .map_err(|e| Error::Refused(format!("checkpoint payload: {e}")))?;
        let vortex = match (setup.params.vortex.is_some(), rest.is_empty()) {
            (true, false) => Some(
                VortexState::decode(rest)
                    .map_err(|e| Error::Refused(format!("checkpoint payload: {e}")))?,
            ),
            (true, true) => {
                return Err(Error::Refused(
                    "the checkpoint holds no vortex state, but the scene has vortex dynamics (`vortex.enabled = true`); resume it with the scene it was written with".into(),
                ))
            }
            (false, false) => {
                return Err(Error::Refused(
                    "the checkpoint holds a vortex state, but the scene has no vortex dynamics; resume it with the scene it was written with".into(),
                ))
            }
            (false, true) => None,
        };
        backend::restore(
            kind,
            setup.params,
            &setup.particles,
            state,
            vortex,
            h.time,
            h.step,
            h.dt,
        )
    }
    match scene.run.precision {
        Precision::F64 => build::<f64>(scene, saved),
        Precision::F32 => build::<f32>(scene, saved),
    }
}

/// The circulation budget against Feynman's count at the start of a run with vortex dynamics
/// (SPEC §2): a warning, with the Cω that would reach it, when the normal fluid cannot hold
/// Feynman's count of vortices.
fn warn_budget(scene: &Scene, b: &dyn Backend) {
    let (Some(vp), Some(_)) = (b.params().vortex.as_ref(), b.vortices()) else {
        return;
    };
    let s = b.snapshot();
    let budget = crate::vortex::report::budget(&s, vp.spin, vp.kappa) / vp.q;
    let dp = vp.dp;
    let target = crate::vortex::feynman_target(
        scene.cylinder.omega,
        vp.kappa,
        crate::vortex::report::fluid_area(&s, dp),
    );
    if budget < target {
        let c = scene.cylinder.c_omega * target / budget.max(1e-300);
        eprintln!(
            "warning: the circulation budget ΣΓ/(qκ) = {budget:.1} is below Feynman's count {target:.1}: at most {} vortices can form; `spin.c_omega` ≥ {c:.4} would reach it (now {})",
            budget.floor(),
            scene.cylinder.c_omega
        );
    }
}

/// The sound speed's hold on the interface pressure, when a rotating scene moves it: the pressure
/// between the species is k·p0 with p0 = ρ0 c0²/7, so a sound speed factor F other than the
/// default 10 scales the force that gathers the normal fluid by (F/10)², not only the step
/// (BENCHMARKS.md, "The sound speed, and the interface pressure that scales with it").
fn interface_warning(scene: &Scene) -> Option<String> {
    use crate::config::cylinder::InterfaceModel;
    let (c, f) = (&scene.cylinder, scene.sph.sound_speed_factor);
    let default = crate::config::SphSection::default().sound_speed_factor;
    let holds = scene.kind == crate::config::SceneKind::RotatingCylinder
        && c.interface_model != InterfaceModel::None
        && c.interface_tension > 0.0
        && c.interface_pressure.is_none()
        && f != default;
    holds.then(|| {
        let k = c.interface_tension;
        let scale = (f / default).powi(2);
        format!(
            "`sph.sound_speed_factor` = {f} also scales the interface pressure k·p0 (p0 = ρ0 c0²/7): `two_fluid.interface_tension` = {k} here is the pressure that k = {:.4} gives at the default factor {default} (k × (F/{default})² = k × {scale:.3}); to keep a pressure chosen at {default}, divide k by {scale:.3}",
            k * scale
        )
    })
}

/// Runs a child he4sph (a point of a sweep or a calibration) to its end. A SIGINT or SIGTERM
/// that reaches this process meanwhile is passed on to the child, which checkpoints and stops as
/// a run does; the signal is returned with the child's status, so that the caller stops too
/// instead of starting the next point. The child's standard error is captured (its output
/// dropped) when `capture`, else both are inherited; it never reads standard input.
pub fn run_child(
    cmd: &mut std::process::Command,
    capture: bool,
) -> Result<(std::process::ExitStatus, String, Option<&'static str>)> {
    use std::io::Read;
    use std::process::Stdio;
    signals::register();
    cmd.stdin(Stdio::null());
    if capture {
        cmd.stdout(Stdio::null()).stderr(Stdio::piped());
    }
    let mut child = cmd
        .spawn()
        .map_err(|e| Error::Other(format!("cannot start a run: {e}")))?;
    let reader = child.stderr.take().map(|mut e| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = e.read_to_string(&mut s);
            s
        })
    });
    let mut signal = None;
    let status = loop {
        if let Some(s) = child
            .try_wait()
            .map_err(|e| Error::Other(format!("waiting for a run: {e}")))?
        {
            break s;
        }
        if signal.is_none() {
            if let Some(sig) = signals::take() {
                let num = if sig == "SIGINT" {
                    libc::SIGINT
                } else {
                    libc::SIGTERM
                };
                // SAFETY: kill(2) on our own child's id, which it keeps until we reap it
                unsafe {
                    libc::kill(child.id() as libc::pid_t, num);
                }
                signal = Some(sig);
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let stderr = reader.and_then(|r| r.join().ok()).unwrap_or_default();
    Ok((status, stderr, signal))
}

/// A rayon pool with `threads` workers (0 = one per core).
pub fn thread_pool(threads: u64) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads as usize)
        .build()
        .map_err(|e| Error::Other(format!("cannot start worker threads: {e}")))
}

/// Resolves `run.backend = "auto"`: the GPU backend (f32) when a hardware adapter is there, else
/// the CPU backend, saying why on stderr. An explicit `run.precision = "f64"` keeps the run on the
/// CPU.
pub fn resolve_backend(scene: &mut Scene) {
    use crate::config::BackendKind;
    if scene.run.backend != BackendKind::Auto {
        return;
    }
    let cpu_because = if scene.run.precision_set && scene.run.precision == Precision::F64 {
        Some(
            "the scene asks for `run.precision = \"f64\"` and the GPU solver runs in f32"
                .to_string(),
        )
    } else {
        match crate::device::open("he4sph probe", wgpu::Features::empty()) {
            Err(e) => Some(e),
            Ok(d) if d.is_software() => Some(format!(
                "the only adapter, {}, is a software one (`--backend gpu` uses it anyway)",
                d.describe()
            )),
            Ok(d) => {
                eprintln!("backend auto: the GPU solver on {}", d.describe());
                None
            }
        }
    };
    match cpu_because {
        Some(why) => {
            eprintln!("warning: backend auto: running on the CPU backend: {why}");
            scene.run.backend = BackendKind::Cpu;
        }
        None => {
            scene.run.backend = BackendKind::Gpu;
            scene.run.precision = Precision::F32;
        }
    }
}

/// Validates, prepares the run directory and runs the scene.
pub fn run(opts: &RunOptions) -> Result<RunSummary> {
    let ranks = ranks::for_scene()?;
    signals::register();
    if ranks.is_some() {
        signals::set_collective();
    }
    // over several ranks only rank 0 writes; the others run the same driver into a scratch
    // directory that is removed at the end
    let root = ranks.is_none_or(|r| r.rank == 0);
    let mut scene = Scene::load(&opts.scene, &opts.sets)?;
    resolve_backend(&mut scene);
    let scene = scene;
    check_memory(&scene)?;
    check_duration(&scene)?;
    if let Some(r) = ranks {
        refuse_over_ranks(&scene, r.size)?;
    }
    if scene.run.backend == crate::config::BackendKind::Gpu {
        // no adapter: refused before the run directory is made
        crate::device::open_explaining(
            "he4sph probe",
            wgpu::Features::empty(),
            wgpu::Features::empty(),
            crate::device::no_solver_adapter_help,
        )
        .map_err(|e| Error::Refused(format!("`--backend gpu`: {e}")))?;
    }
    // every check that writes nothing comes before the run directory is made or cleared
    if root {
        opts.rerun.check().map_err(Error::Refused)?;
    }
    let dir = match (&opts.out, root) {
        (_, false) => rank_scratch(ranks),
        (Some(d), true) => d.clone(),
        (None, true) => default_dir(&scene.name)?,
    };
    let branch = match &opts.from {
        Some(src) => {
            if ranks.is_some() {
                return Err(Error::Refused(
                    "`--from` starts a branch in one process; run it without mpirun, then `he4sph resume` the branch over ranks".into(),
                ));
            }
            Some(Branch::read(src, &scene, &dir)?)
        }
        None => None,
    };
    // held to the end of the run; the OS releases it if the process dies
    let lock = agree_to_start(ranks, prepare_dir(&dir, opts.force || !root))?;
    let rerun = if !root {
        Ok(None)
    } else {
        observers::open_rerun(&opts.rerun, &scene)
    };
    let rerun = match rerun {
        Ok(r) => r,
        Err(e) => {
            lock.abandon();
            return Err(e);
        }
    };
    write_atomic(&dir.join("scene.toml"), scene.resolved_toml.as_bytes())?;
    let pool = thread_pool(scene.run.threads)?;
    let threads = pool.current_num_threads();
    let result = pool.install(|| {
        let built = match &branch {
            Some(br) => restore_backend(&scene, &br.header, &br.payload),
            None => make_backend(&scene),
        };
        let b = match built {
            Ok(b) => b,
            Err(e) => {
                let _ = write_json(
                    &dir.join("manifest.json"),
                    &manifest::failed_to_start(&scene, &e.to_string()),
                );
                return Err(e);
            }
        };
        let columns = metrics_columns(&scene);
        let (metrics, timing, vortices) = match &branch {
            Some(br) => br.tables(&dir, &scene, &columns)?,
            None => (
                CsvWriter::create(&dir.join("metrics.csv"), &columns)?,
                CsvWriter::create(&dir.join("timing.csv"), TIMING_COLUMNS)?,
                if scene.vortex.enabled {
                    Some(CsvWriter::create(
                        &dir.join("vortices.csv"),
                        crate::vortex::report::TABLE_COLUMNS,
                    )?)
                } else {
                    None
                },
            ),
        };
        warn_budget(&scene, b.as_ref());
        if let Some(w) = interface_warning(&scene) {
            eprintln!("warning: {w}");
        }
        let device = b.device();
        let schedule = Schedule::of(&scene.output);
        let mut d = Driver {
            scene: &scene,
            validation: validation::of(scene.kind),
            schedule,
            dir: &dir,
            threads,
            b,
            metrics,
            timing,
            vortices,
            carried: match &branch {
                Some(br) => br.carried(),
                None => Carried {
                    next_output: scene.output.interval,
                    ..Carried::default()
                },
            },
            observers: observers::open(&scene, &schedule, rerun, device, root),
            start: Instant::now(),
            lockstep: ranks.is_some(),
        };
        match &branch {
            Some(br) => {
                eprintln!(
                    "branching {} from {} (step {}, t = {:.6e} s{})",
                    dir.display(),
                    br.checkpoint.display(),
                    br.header.step,
                    br.header.time,
                    if br.recoded {
                        format!(", {} to {}", br.source_precision, br.header.precision)
                    } else {
                        String::new()
                    }
                );
                // the branch is resumable from its first moment
                d.checkpoint()?;
            }
            None => d.write_initial()?,
        }
        d.run(opts.quiet || !root)
    });
    if !root {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}

/// What one scene over `size` ranks cannot do, refused before the run directory is made (the
/// same checks as `backend::domain` makes when it opens).
fn refuse_over_ranks(scene: &Scene, size: usize) -> Result<()> {
    backend::over_ranks(scene.run.backend)?;
    let setup = scenes::build::<f64>(scene);
    match backend::domain::unsupported(&setup.params, setup.particles.len(), size) {
        Some(why) => Err(Error::Refused(why)),
        None => Ok(()),
    }
}

/// The scratch directory of an MPI rank other than 0 (it writes nothing that stays).
fn rank_scratch(ranks: Option<&ranks::Ranks>) -> PathBuf {
    std::env::temp_dir().join(format!(
        "he4sph-rank{}-{}",
        ranks.map_or(0, |r| r.rank),
        std::process::id()
    ))
}

/// Over several ranks, a start that failed on one rank (its directory refused, its lock held)
/// stops every rank, before any collective step: each returns its own error or says which rank
/// failed.
fn agree_to_start<T>(ranks: Option<&ranks::Ranks>, mine: Result<T>) -> Result<T> {
    let Some(r) = ranks else { return mine };
    let mut failed = [if mine.is_err() {
        r.rank as f64 + 1.0
    } else {
        0.0
    }];
    r.max_f64(&mut failed);
    match mine {
        Err(e) => Err(e),
        Ok(_) if failed[0] > 0.0 => Err(Error::Refused(format!(
            "rank {} of the MPI job could not start the run (its message says why)",
            failed[0] as usize - 1
        ))),
        ok => ok,
    }
}

/// Over several ranks, every rank must restore the same checkpoint: each reports the step and a
/// digest of the payload it read, and a rank that differs from rank 0 (a file that changed
/// between the reads, a directory not shared alike) stops the job before any step.
fn agree_on_checkpoint(r: &ranks::Ranks, h: &checkpoint::Header, payload: &[u8]) -> Result<()> {
    use sha2::{Digest, Sha256};
    let d = Sha256::digest(payload);
    // 48 bits of the digest, exact in an f64
    let digest = d[..6].iter().fold(0u64, |a, &b| a << 8 | b as u64) as f64;
    let all = r.all_gather_f64(&[h.step as f64, digest]);
    let root = (all[0], all[1]);
    match all.chunks(2).position(|c| (c[0], c[1]) != root) {
        None => Ok(()),
        Some(k) => Err(Error::Refused(format!(
            "rank {k} read another checkpoint (step {}) than rank 0 (step {}), or the same file changed between their reads; resume again once the run directory is stable",
            all[2 * k], root.0
        ))),
    }
}

/// What `he4sph resume` was asked for.
#[derive(Clone, Debug, Default)]
pub struct ResumeOptions {
    pub dir: PathBuf,
    /// New end time (s).
    pub until: Option<f64>,
    /// New step limit.
    pub steps: Option<u64>,
    pub threads: Option<u64>,
    pub quiet: bool,
    pub rerun: RerunTarget,
}

/// Continues a run from its newest valid checkpoint, cutting metrics, timing, VTK and frames
/// back to it so that no row or file is missing or written twice.
pub fn resume(opts: &ResumeOptions) -> Result<RunSummary> {
    let ranks = ranks::for_scene()?;
    signals::register();
    if ranks.is_some() {
        signals::set_collective();
    }
    let root = ranks.is_none_or(|r| r.rank == 0);
    let src = &opts.dir;
    let scene_path = run_scene_file(src)?;
    let mut sets = vec![];
    if let Some(t) = opts.until {
        sets.push(format!("run.end_time={t:?}"));
    }
    if let Some(n) = opts.steps {
        sets.push(format!("run.max_steps={n}"));
    }
    if let Some(n) = opts.threads {
        sets.push(format!("run.threads={n}"));
    }
    let mut scene = Scene::load(&scene_path, &sets)?;
    resolve_backend(&mut scene);
    let scene = scene;
    check_duration(&scene)?;
    if root {
        opts.rerun.check().map_err(Error::Refused)?;
    }
    let columns = metrics_columns(&scene);
    // over several ranks only rank 0 writes into the run; the others read its checkpoint and
    // continue their copies of its tables in a scratch directory, removed at the end
    let scratch = (!root).then(|| rank_scratch(ranks));
    let started = (|| -> Result<_> {
        let lock = match &scratch {
            None => RunLock::acquire(src)?,
            Some(s) => {
                let lock = prepare_dir(s, true)?;
                for f in ["metrics.csv", "timing.csv", "vortices.csv"] {
                    if src.join(f).is_file() {
                        std::fs::copy(src.join(f), s.join(f)).map_err(Error::io(s.join(f)))?;
                    }
                }
                lock
            }
        };
        let found = resumable_checkpoint(src, &scene, &columns)?;
        check_extension(opts, &scene, &found.1)?;
        Ok((lock, found))
    })();
    let (_lock, (path, header, payload)) = agree_to_start(ranks, started)?;
    if let Some(r) = ranks {
        agree_on_checkpoint(r, &header, &payload)?;
    }
    let dir: &Path = scratch.as_deref().unwrap_or(src);
    let pool = thread_pool(scene.run.threads)?;
    let threads = pool.current_num_threads();
    let result = pool.install(|| {
        // the last check: the state decodes; only then is anything in the run rewritten
        let b = restore_backend(&scene, &header, &payload)?;
        if root {
            eprintln!(
                "resuming {} from {} (step {}, t = {:.6e} s)",
                dir.display(),
                path.display(),
                header.step,
                header.time
            );
        }
        let rerun = if root {
            observers::open_rerun(&opts.rerun, &scene)?
        } else {
            None
        };
        if root {
            checkpoint::remove_leftovers(dir);
            write_atomic(&scene_path, scene.resolved_toml.as_bytes())?;
        }
        let metrics = CsvWriter::resume(&dir.join("metrics.csv"), &columns, header.metrics_rows)?;
        let timing =
            CsvWriter::resume(&dir.join("timing.csv"), TIMING_COLUMNS, header.timing_rows)?;
        let vortices = if scene.vortex.enabled {
            Some(CsvWriter::resume(
                &dir.join("vortices.csv"),
                crate::vortex::report::TABLE_COLUMNS,
                header.vortex_rows,
            )?)
        } else {
            None
        };
        let device = b.device();
        let schedule = Schedule::of(&scene.output);
        schedule.cut_back(dir, header.step)?;
        // what the earlier sessions spent, from their manifest
        let before = std::fs::read_to_string(src.join("manifest.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .unwrap_or_default();
        let wall_before = before["wall_seconds"].as_f64().unwrap_or(0.0);
        let stages_before = before["stage_seconds"]
            .as_object()
            .cloned()
            .unwrap_or_default();
        let setup_before = before["setup_seconds"].as_f64().unwrap_or(0.0);
        let mut d = Driver {
            scene: &scene,
            validation: validation::of(scene.kind),
            schedule,
            dir,
            threads,
            b,
            metrics,
            timing,
            vortices,
            carried: Carried {
                next_output: header.next_output,
                last_row_step: header.last_row_step,
                history: header.history.clone(),
                events_mark: header.vortex_row.clone(),
                wall_before,
                stages_before,
                setup_before,
                origin: Some(before["branched_from"].clone()).filter(|o| !o.is_null()),
            },
            observers: observers::open(&scene, &schedule, rerun, device, root),
            start: Instant::now(),
            lockstep: ranks.is_some(),
        };
        d.run(opts.quiet || !root)
    });
    if let Some(s) = &scratch {
        let _ = std::fs::remove_dir_all(s);
    }
    result
}

/// Columns of metrics.csv for a scene: the common ones, then the scene kind's own.
pub fn metrics_columns(scene: &Scene) -> Vec<&'static str> {
    let mut c = METRICS_COLUMNS.to_vec();
    c.extend(validation::of(scene.kind).metrics_columns());
    if scene.vortex.enabled {
        c.extend(crate::vortex::report::COLUMNS);
    }
    c
}

fn precision_name(scene: &Scene) -> &'static str {
    match scene.run.precision {
        Precision::F64 => "f64",
        Precision::F32 => "f32",
    }
}

/// Creates the run (or sweep) directory and locks it for this process: an existing one is refused
/// without `force` and, with it, emptied under the lock; one that another process is writing is
/// refused either way, and a missing parent is refused before anything is written (all exit 2).
pub fn prepare_dir(dir: &Path, force: bool) -> Result<RunLock> {
    create_run_dir(dir, force)
}

/// `runs/NAME`, the default directory of a run or sweep, with `runs/` created where missing.
pub fn default_dir(name: &str) -> Result<PathBuf> {
    let runs = Path::new("runs");
    std::fs::create_dir_all(runs).map_err(Error::io(runs))?;
    Ok(runs.join(name))
}

/// Why checkpoint header `h` cannot hold the particles of `scene`, the scene of run `dir` (a
/// `scene.toml` edited after the run), if it cannot.
fn scene_mismatch(dir: &Path, scene: &Scene, h: &checkpoint::Header) -> Option<String> {
    let expected = scenes::particle_count(scene) as u64;
    let precision = precision_name(scene);
    (h.particles != expected || h.precision != precision).then(|| {
        format!(
            "holds {} {} particles, the run's scene ({}) has {expected} {precision}",
            h.particles,
            h.precision,
            dir.join("scene.toml").display()
        )
    })
}

/// The newest valid checkpoint of a run, refused (exit 2) when it does not hold the particles of
/// the run's scene.
fn newest_checkpoint(dir: &Path, scene: &Scene) -> Result<(PathBuf, checkpoint::Header, Vec<u8>)> {
    let (path, header, payload) = checkpoint::newest_valid(dir)?;
    if let Some(why) = scene_mismatch(dir, scene, &header) {
        return Err(Error::Refused(format!("{}: {why}", path.display())));
    }
    Ok((path, header, payload))
}

/// The newest valid checkpoint of a run whose rows its tables still hold (metrics.csv and
/// timing.csv are appended without fsync, so after a crash they may end before the newest
/// checkpoint's rows: an older checkpoint that they cover is taken then). Reads only.
fn resumable_checkpoint(
    dir: &Path,
    scene: &Scene,
    columns: &[&str],
) -> Result<(PathBuf, checkpoint::Header, Vec<u8>)> {
    checkpoint::newest_valid_where(dir, |h| {
        if let Some(why) = scene_mismatch(dir, scene, h) {
            return Err(why);
        }
        let mut tables = vec![
            ("metrics.csv", columns, h.metrics_rows),
            ("timing.csv", TIMING_COLUMNS, h.timing_rows),
        ];
        if scene.vortex.enabled {
            tables.push((
                "vortices.csv",
                crate::vortex::report::TABLE_COLUMNS,
                h.vortex_rows,
            ));
        }
        for (f, cols, rows) in tables {
            CsvWriter::check_resume(&dir.join(f), cols, rows).map_err(|e| e.to_string())?;
        }
        Ok(())
    })
}

/// Refuses a `resume --steps N` or `--until T` that would not take the run past its checkpoint
/// (`--steps` is the run's total step count, `--until` its end time): such a resume would
/// "complete" at once and store a limit that stops every later one. Writes nothing.
fn check_extension(opts: &ResumeOptions, scene: &Scene, h: &checkpoint::Header) -> Result<()> {
    if let Some(n) = opts.steps {
        if n <= h.step {
            return Err(Error::Refused(format!(
                "--steps {n}: the run is at step {} already; --steps is the run's total step count, so give more than {}",
                h.step, h.step
            )));
        }
    }
    if let Some(t) = opts.until {
        if t <= h.time * (1.0 + 1e-12) {
            return Err(Error::Refused(format!(
                "--until {t}: the run is at t = {:.6e} s already; --until is the run's end time, so give a later one",
                h.time
            )));
        }
    }
    let steps_left = scene.run.max_steps == 0 || scene.run.max_steps > h.step;
    let time_left = scene.run.end_time > h.time * (1.0 + 1e-12);
    if !steps_left {
        return Err(Error::Refused(format!(
            "the run stops at `run.max_steps` = {} and its checkpoint is at step {}; give --steps N with N > {} to extend it",
            scene.run.max_steps, h.step, h.step
        )));
    }
    if !time_left {
        return Err(Error::Refused(format!(
            "the run ends at `run.end_time` = {} s and its checkpoint is at t = {:.6e} s; give --until T with a later T to extend it",
            scene.run.end_time, h.time
        )));
    }
    Ok(())
}

/// The scene file of a run directory, or why `dir` is none.
fn run_scene_file(dir: &Path) -> Result<PathBuf> {
    let scene_path = dir.join("scene.toml");
    if !scene_path.is_file() {
        return Err(Error::Refused(format!(
            "{}: not a run directory (no scene.toml)",
            dir.display()
        )));
    }
    Ok(scene_path)
}

/// The particle state of a run's newest valid checkpoint, with its scene.
pub fn load_checkpoint(dir: &Path) -> Result<(Scene, Box<dyn Backend>)> {
    let scene = Scene::load(&run_scene_file(dir)?, &[])?;
    let (_, header, payload) = newest_checkpoint(dir, &scene)?;
    let b = restore_backend(&scene, &header, &payload)?;
    Ok((scene, b))
}

/// The snapshot of a run's newest valid checkpoint.
pub fn load_snapshot(dir: &Path) -> Result<Snapshot> {
    Ok(load_checkpoint(dir)?.1.snapshot())
}

/// Renders the newest checkpoint of a run into its frames directory; returns the files written.
pub fn render_checkpoint(
    dir: &Path,
    fields: &[String],
    width: Option<u64>,
    output_sets: &[String],
) -> Result<Vec<PathBuf>> {
    if let Some(bad) = output_sets
        .iter()
        .find(|s| !s.trim_start().starts_with("output."))
    {
        return Err(Error::Refused(format!(
            "--set {bad}: `render` draws the checkpoint as it was computed; only `output.` keys (how frames look) can be set here"
        )));
    }
    let mut sets: Vec<String> = output_sets.to_vec();
    if !fields.is_empty() {
        let list: Vec<String> = fields.iter().map(|f| format!("{f:?}")).collect();
        sets.push(format!("output.fields=[{}]", list.join(",")));
    }
    if let Some(w) = width {
        sets.push(format!("output.frame_width={w}"));
    }
    let scene = Scene::load(&run_scene_file(dir)?, &sets)?;
    let _lock = RunLock::acquire(dir)?;
    if checkpoint::list(dir).is_empty() {
        return Err(Error::Refused(format!(
            "{}: no checkpoint to draw; `render` draws a run's newest checkpoint, which a run \
             writes at its end and every `output.checkpoint_every` steps (`--set \
             output.checkpoint_every=N`): run the scene (its copy is {}) until it has written one",
            dir.display(),
            dir.join("scene.toml").display()
        )));
    }
    let (_, header, payload) = newest_checkpoint(dir, &scene)?;
    let b = restore_backend(&scene, &header, &payload)?;
    let mut r = Renderer::new(FrameSettings::from(&scene.output)).map_err(Error::Refused)?;
    r.set_view(observers::initial_view(&scene));
    let s = b.snapshot();
    let params = driver::diagnostics_params(&scene, validation::of(scene.kind), b.as_ref());
    let qk = b.params().vortex.as_ref().map(|v| v.q_kappa());
    let diag = Diagnostics::new(&s, params).with_vortices(b.vortices().zip(qk));
    let at = observers::Moment {
        scene: &scene,
        dir,
        step: b.steps(),
        time: b.time(),
        diagnostics: Some(&diag),
        params,
        device: None,
        vortices: diag.vortices,
        particles: b.len(),
        frames: vec![],
    };
    let ctx = observers::frame_context(&scene, &at);
    let written = r.write_all(&ctx, Some(&diag), dir)?.map_err(Error::Other)?;
    Ok(written.into_iter().map(|w| w.path).collect())
}
