//! Running a scene end to end: validate, refuse what cannot fit, create the run directory, step the
//! backend, write metrics as it goes, and write the scene's validation at the end.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use serde_json::json;

use crate::analysis::fit::linear_fit;
use crate::analysis::ghia;
use crate::backend::cpu::CpuBackend;
use crate::backend::Backend;
use crate::config::{ConfigError, Precision, Scene, SceneKind};
use crate::error::{Error, Result};
use crate::output::checkpoint;
use crate::output::metrics::{CsvWriter, Row, METRICS_COLUMNS, TIMING_COLUMNS};
use crate::output::vtk;
use crate::output::{write_atomic, write_json};
use crate::render::{Field, FrameContext, FrameSettings, Renderer};
use crate::scenes;
use crate::sph::grid::Neighbours;
use crate::sph::real::Real;
use crate::sph::state::{Particles, Snapshot};
use crate::telemetry::progress::Progress;
use crate::telemetry::rerun_sink::{self, Sink, Target as RerunTarget};
use crate::telemetry::{available_memory, peak_rss};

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
        Precision::F64 => {
            Particles::<f64>::bytes_per_particle() + Neighbours::<f64>::bytes_estimate(1, 32)
        }
        Precision::F32 => {
            Particles::<f32>::bytes_per_particle() + Neighbours::<f32>::bytes_estimate(1, 32)
        }
    } as u64;
    // scratch arrays, snapshots and sort buffers: about twice the state again
    n * (per + 3 * Particles::<f64>::bytes_per_particle() as u64)
}

fn resolution_key(scene: &Scene) -> (&'static str, u64) {
    match scene.kind {
        SceneKind::Cavity => ("cavity.resolution", scene.cavity.resolution),
        SceneKind::TaylorGreen => ("taylor_green.resolution", scene.taylor_green.resolution),
        SceneKind::RotatingCylinder => ("cylinder.resolution", scene.cylinder.resolution),
    }
}

/// Refuses a scene whose memory estimate exceeds what the machine has available.
pub fn check_memory(scene: &Scene) -> Result<()> {
    let need = memory_estimate(scene);
    if let Some(avail) = available_memory() {
        if need > avail {
            let (key, val) = resolution_key(scene);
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

/// Builds the backend a scene asks for.
pub fn make_backend(scene: &Scene) -> Result<Box<dyn Backend>> {
    fn build<T: Real>(scene: &Scene) -> Result<Box<dyn Backend>> {
        let setup = scenes::build::<T>(scene);
        Ok(Box::new(CpuBackend::new(setup.params, setup.particles)?))
    }
    match scene.run.precision {
        Precision::F64 => build::<f64>(scene),
        Precision::F32 => build::<f32>(scene),
    }
}

/// A rayon pool with `threads` workers (0 = one per core).
pub fn thread_pool(threads: u64) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads as usize)
        .build()
        .map_err(|e| Error::Other(format!("cannot start worker threads: {e}")))
}

/// Validates, prepares the run directory and runs the scene.
pub fn run(opts: &RunOptions) -> Result<RunSummary> {
    signal_flags();
    let scene = Scene::load(&opts.scene, &opts.sets)?;
    check_memory(&scene)?;
    let dir = opts
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(&scene.name));
    prepare_dir(&dir, opts.force)?;
    let rerun = match open_rerun(&opts.rerun, &scene) {
        Ok(r) => r,
        Err(e) => {
            let _ = std::fs::remove_dir(&dir);
            return Err(e);
        }
    };
    write_atomic(&dir.join("scene.toml"), scene.resolved_toml.as_bytes())?;
    let pool = thread_pool(scene.run.threads)?;
    let threads = pool.current_num_threads();
    pool.install(|| {
        let b = match make_backend(&scene) {
            Ok(b) => b,
            Err(e) => {
                let _ = write_json(
                    &dir.join("manifest.json"),
                    &json!({"status": "failed", "message": e.to_string(), "scene": scene}),
                );
                return Err(e);
            }
        };
        let metrics = CsvWriter::create(&dir.join("metrics.csv"), &metrics_columns(&scene))?;
        let timing = CsvWriter::create(&dir.join("timing.csv"), TIMING_COLUMNS)?;
        let mut d = Driver {
            next_output: scene.output.interval,
            scene: &scene,
            dir: &dir,
            threads,
            b,
            metrics,
            timing,
            history: vec![],
            last_row_step: 0,
            wall_before: 0.0,
            start: Instant::now(),
            frames: Frames::open(&scene),
            rerun,
        };
        d.write_row()?;
        if scene.output.vtk_every > 0 {
            d.write_vtk()?;
        }
        d.write_frames()?;
        d.run(opts.quiet)
    })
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

/// Continues a run from its newest valid checkpoint, cutting metrics, timing and VTK output back
/// to it so that no row is missing or written twice.
pub fn resume(opts: &ResumeOptions) -> Result<RunSummary> {
    signal_flags();
    let dir = &opts.dir;
    let scene_path = dir.join("scene.toml");
    if !scene_path.is_file() {
        return Err(Error::Refused(format!(
            "{}: not a run directory (no scene.toml)",
            dir.display()
        )));
    }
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
    let scene = Scene::load(&scene_path, &sets)?;
    let (path, header, payload) = checkpoint::newest_valid(dir)?;
    let expected = scenes::particle_count(&scene) as u64;
    if header.particles != expected || header.precision != precision_name(&scene) {
        return Err(Error::Refused(format!(
            "{}: holds {} {} particles, the run's scene has {expected} {}",
            path.display(),
            header.particles,
            header.precision,
            precision_name(&scene)
        )));
    }
    eprintln!(
        "resuming {} from {} (step {}, t = {:.6e} s)",
        dir.display(),
        path.display(),
        header.step,
        header.time
    );
    let rerun = open_rerun(&opts.rerun, &scene)?;
    write_atomic(&scene_path, scene.resolved_toml.as_bytes())?;
    let pool = thread_pool(scene.run.threads)?;
    let threads = pool.current_num_threads();
    pool.install(|| {
        let b = restore_backend(&scene, &header, &payload)?;
        let metrics = CsvWriter::resume(
            &dir.join("metrics.csv"),
            &metrics_columns(&scene),
            header.metrics_rows,
        )?;
        let timing =
            CsvWriter::resume(&dir.join("timing.csv"), TIMING_COLUMNS, header.timing_rows)?;
        vtk::truncate_after(dir, header.step, scene.output.vtk_every)?;
        crate::render::truncate_after(dir, header.step, scene.output.frame_every)?;
        let wall_before = std::fs::read_to_string(dir.join("manifest.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|m| m["wall_seconds"].as_f64())
            .unwrap_or(0.0);
        let mut d = Driver {
            next_output: header.next_output,
            scene: &scene,
            dir,
            threads,
            b,
            metrics,
            timing,
            history: header.history.clone(),
            last_row_step: header.last_row_step,
            wall_before,
            start: Instant::now(),
            frames: Frames::open(&scene),
            rerun,
        };
        d.run(opts.quiet)
    })
}

/// Columns of metrics.csv for a scene: the common ones, then for the rotating cylinder the
/// kinetic energy per species, angular momentum, rigid-rotation fits and the clustering measure with
/// its two baselines.
pub fn metrics_columns(scene: &Scene) -> Vec<&'static str> {
    let mut c = METRICS_COLUMNS.to_vec();
    if scene.kind == SceneKind::RotatingCylinder {
        c.extend(ROTATING_COLUMNS);
    }
    c
}

const ROTATING_COLUMNS: [&str; 8] = [
    "kinetic_energy_superfluid",
    "kinetic_energy_normal",
    "angular_momentum",
    "omega_fit_superfluid",
    "omega_fit_normal",
    "cluster_size",
    "cluster_size_shuffled",
    "cluster_size_rings",
];

/// The rotating-scene columns of one row.
fn rotating_extras(scene: &Scene, s: &Snapshot, step: u64) -> Vec<f64> {
    use crate::analysis::{clustering, rotation};
    use crate::sph::state::Kind;
    let dp = scene.cylinder.dp();
    let c = clustering::clustering(s, dp, 3.0 * dp, 2, scene.seed.wrapping_add(step));
    vec![
        rotation::kinetic_energy(s, Kind::Superfluid),
        rotation::kinetic_energy(s, Kind::Normal),
        rotation::angular_momentum(s),
        rotation::omega_fit(s, Kind::Superfluid),
        rotation::omega_fit(s, Kind::Normal),
        c.measure,
        c.shuffled,
        c.rings,
    ]
}

fn precision_name(scene: &Scene) -> &'static str {
    match scene.run.precision {
        Precision::F64 => "f64",
        Precision::F32 => "f32",
    }
}

/// Rebuilds a backend from a checkpoint payload.
fn restore_backend(
    scene: &Scene,
    h: &checkpoint::Header,
    payload: &[u8],
) -> Result<Box<dyn Backend>> {
    fn build<T: Real>(
        scene: &Scene,
        h: &checkpoint::Header,
        payload: &[u8],
    ) -> Result<Box<dyn Backend>> {
        let setup = scenes::build::<T>(scene);
        let saved = checkpoint::decode::<T>(payload, h.particles as usize)
            .map_err(|e| Error::Refused(format!("checkpoint payload: {e}")))?;
        Ok(Box::new(CpuBackend::restore(
            setup.params,
            &setup.particles,
            saved,
            h.time,
            h.step,
            h.dt,
        )))
    }
    match scene.run.precision {
        Precision::F64 => build::<f64>(scene, h, payload),
        Precision::F32 => build::<f32>(scene, h, payload),
    }
}

/// SIGINT and SIGTERM flags, registered once per process.
fn signal_flags() -> &'static (Arc<AtomicBool>, Arc<AtomicBool>) {
    static FLAGS: OnceLock<(Arc<AtomicBool>, Arc<AtomicBool>)> = OnceLock::new();
    FLAGS.get_or_init(|| {
        let int = Arc::new(AtomicBool::new(false));
        let term = Arc::new(AtomicBool::new(false));
        let _ = signal_hook::flag::register(signal_hook::consts::SIGINT, int.clone());
        let _ = signal_hook::flag::register(signal_hook::consts::SIGTERM, term.clone());
        (int, term)
    })
}

/// The step loop with its outputs.
struct Driver<'a> {
    scene: &'a Scene,
    dir: &'a Path,
    threads: usize,
    b: Box<dyn Backend>,
    metrics: CsvWriter,
    timing: CsvWriter,
    history: Vec<(f64, f64)>,
    next_output: f64,
    last_row_step: u64,
    /// Wall seconds of earlier sessions of this run (resume).
    wall_before: f64,
    start: Instant,
    /// Frames: the renderer, or why there is none.
    frames: Frames,
    rerun: Option<Sink>,
}

/// The frame renderer of a run, if frames are asked for and a device serves.
enum Frames {
    Off,
    On(Box<Renderer>),
    /// No device could be opened at the start (no adapter): the run goes on without frames.
    NoAdapter(String),
    /// The device failed after frames had started: recorded apart from a missing adapter.
    Failed {
        adapter: String,
        step: u64,
        frames_written: u64,
        error: String,
    },
}

impl Frames {
    fn open(scene: &Scene) -> Frames {
        if scene.output.frame_every == 0 {
            return Frames::Off;
        }
        match Renderer::new(frame_settings(scene)) {
            Ok(mut r) => {
                r.set_view(initial_view(scene));
                Frames::On(Box::new(r))
            }
            Err(e) => {
                eprintln!("warning: {e}; the run goes on without frames");
                Frames::NoAdapter(e)
            }
        }
    }

    fn manifest(&self) -> serde_json::Value {
        match self {
            Frames::Off => serde_json::Value::Null,
            Frames::On(r) => json!({
                "adapter": r.adapter(),
                "frames_written": r.frames,
                "render_seconds": r.seconds,
            }),
            Frames::NoAdapter(e) => json!({"no_adapter": e}),
            Frames::Failed {
                adapter,
                step,
                frames_written,
                error,
            } => json!({
                "adapter": adapter,
                "frames_written": frames_written,
                "error": error,
                "failed_at_step": step,
            }),
        }
    }
}

/// Opens the Rerun sink a run asked for (exit 2 when it cannot be opened).
fn open_rerun(target: &RerunTarget, scene: &Scene) -> Result<Option<Sink>> {
    if !target.is_some() {
        return Ok(None);
    }
    Sink::open(target, &scene.name)
        .map(Some)
        .map_err(Error::Refused)
}

/// The field of view of a scene's frames: fitted to its initial state, so that a resumed run or
/// a later `render` draws in the same pixels as the run did.
fn initial_view(scene: &Scene) -> crate::render::View {
    let setup = scenes::build::<f64>(scene);
    let s = Snapshot::from_particles(&setup.particles);
    crate::render::View::fit(&s, setup.params.dp, scene.output.frame_width as u32)
}

/// `[output]` frame keys as renderer settings.
pub fn frame_settings(scene: &Scene) -> FrameSettings {
    let o = &scene.output;
    FrameSettings {
        width: o.frame_width as u32,
        fields: o.fields.iter().filter_map(|f| Field::parse(f)).collect(),
        colormap: crate::render::colormap::ColourMap::parse(&o.colormap),
        speed_max: o.speed_max,
        radius_factor: o.frame_radius_factor,
        arrows_across: o.arrows_across as u32,
        cluster_link: o.cluster_link,
        cluster_min: o.cluster_min as usize,
    }
}

/// What frames and Rerun draw a snapshot of the backend with.
fn frame_context<'a>(scene: &'a Scene, b: &dyn Backend, s: &'a Snapshot) -> FrameContext<'a> {
    let p = b.params();
    let tf = p.two_fluid.as_ref();
    FrameContext {
        scene: &scene.name,
        step: b.steps(),
        time: b.time(),
        snapshot: s,
        dp: p.dp,
        h: p.h,
        spin: tf.map(|t| t.spin).unwrap_or(0.0),
        kappa: (scene.kind == SceneKind::RotatingCylinder).then_some(scene.cylinder.kappa),
        reference_speed: reference_speed(scene),
        rotational: tf.and_then(|t| t.rotational),
    }
}

/// Speed that scales the speed colours and arrows (cm/s).
fn reference_speed(scene: &Scene) -> f64 {
    match scene.kind {
        SceneKind::RotatingCylinder => scene.cylinder.wall_speed(),
        SceneKind::Cavity => scene.cavity.lid_speed,
        SceneKind::TaylorGreen => scene.taylor_green.speed,
    }
}

impl Driver<'_> {
    fn wall(&self) -> f64 {
        self.wall_before + self.start.elapsed().as_secs_f64()
    }

    fn rate(&self) -> f64 {
        let session = self.start.elapsed().as_secs_f64().max(1e-12);
        self.b.len() as f64 * self.b.steps() as f64 / (self.wall_before + session)
    }

    fn write_row(&mut self) -> Result<()> {
        let s = self.b.snapshot();
        let ke = s.kinetic_energy();
        let row = Row {
            step: self.b.steps(),
            time: self.b.time(),
            dt: self.b.dt(),
            kinetic_energy: ke,
            max_speed: s.max_speed(),
            max_density_error: density_error(&s, rest_density(self.scene)),
            extra: if self.scene.kind == SceneKind::RotatingCylinder {
                rotating_extras(self.scene, &s, self.b.steps())
            } else {
                vec![]
            },
        };
        self.metrics.write_line(&row.line())?;
        if let Some(r) = &self.rerun {
            r.time(row.step, row.time);
            let cols = metrics_columns(self.scene);
            let vals = [
                row.dt,
                row.kinetic_energy,
                row.max_speed,
                row.max_density_error,
            ];
            for (name, v) in cols[2..].iter().zip(vals.iter().chain(row.extra.iter())) {
                r.scalar(name, *v);
            }
            if self.scene.output.frame_every == 0 {
                let ctx = frame_context(self.scene, self.b.as_ref(), &s);
                let settings = frame_settings(self.scene);
                r.state(&rerun_sink::Scene {
                    ctx: &ctx,
                    settings: &settings,
                });
            }
        }
        let timing = format!("{},{:.3},{:.4e}\n", row.step, self.wall(), self.rate());
        self.timing.write_line(&timing)?;
        self.last_row_step = row.step;
        self.history.push((row.time, ke));
        Ok(())
    }

    /// Renders the scene's fields at the current step; a device failure turns frames off with a
    /// warning, a write failure stops the run.
    fn write_frames(&mut self) -> Result<()> {
        let drawing = matches!(self.frames, Frames::On(_));
        if self.scene.output.frame_every == 0 || (!drawing && self.rerun.is_none()) {
            return Ok(());
        }
        let s = self.b.snapshot();
        let ctx = frame_context(self.scene, self.b.as_ref(), &s);
        if let Some(r) = &self.rerun {
            r.time(self.b.steps(), self.b.time());
            let settings = frame_settings(self.scene);
            r.state(&rerun_sink::Scene {
                ctx: &ctx,
                settings: &settings,
            });
        }
        let Frames::On(r) = &mut self.frames else {
            return Ok(());
        };
        let written = r.write_all(&ctx, self.dir)?;
        if let (Ok(paths), Some(rr)) = (&written, &self.rerun) {
            for p in paths {
                if let (Ok(bytes), Some(field)) =
                    (std::fs::read(p), p.file_stem().and_then(|s| s.to_str()))
                {
                    rr.frame(field.rsplit_once('_').map(|x| x.0).unwrap_or(field), bytes);
                }
            }
        }
        if let Err(e) = written {
            eprintln!(
                "warning: rendering stopped at step {}: {e}; the run goes on without frames",
                self.b.steps()
            );
            self.frames = Frames::Failed {
                adapter: r.adapter().to_string(),
                step: self.b.steps(),
                frames_written: r.frames,
                error: e.to_string(),
            };
        }
        Ok(())
    }

    fn write_vtk(&self) -> Result<()> {
        vtk::write(self.dir, self.b.steps(), self.b.time(), &self.b.snapshot())
    }

    fn checkpoint(&self) -> Result<PathBuf> {
        let h = checkpoint::Header {
            version: checkpoint::VERSION,
            he4sph_version: env!("CARGO_PKG_VERSION").into(),
            scene_name: self.scene.name.clone(),
            seed: self.scene.seed,
            precision: self.b.precision().into(),
            particles: self.b.len() as u64,
            step: self.b.steps(),
            time: self.b.time(),
            dt: self.b.dt(),
            metrics_rows: self.metrics.rows,
            timing_rows: self.timing.rows,
            next_output: self.next_output,
            last_row_step: self.last_row_step,
            history: self.history.clone(),
        };
        checkpoint::write(
            self.dir,
            &h,
            &self.b.encode_state(),
            self.scene.output.checkpoint_keep as usize,
        )
    }

    fn write_manifest(&self, status: &str, message: Option<&str>) -> Result<()> {
        write_json(&self.dir.join("manifest.json"), &{
            let mut m = manifest(
                self.scene,
                self.b.as_ref(),
                self.threads,
                self.wall(),
                status,
                message,
            );
            m["frames"] = self.frames.manifest();
            m
        })
    }

    /// Steps to the end, writing rows, checkpoints and snapshots; on a write error the run stops
    /// with the error and the last good checkpoint stays in place.
    fn run(&mut self, quiet: bool) -> Result<RunSummary> {
        let result = self.step_loop(quiet);
        if let Some(r) = &self.rerun {
            r.flush();
        }
        if let Err(e) = &result {
            if !matches!(e, Error::BlowUp(_) | Error::Interrupted { .. }) {
                let _ = self.write_manifest("failed", Some(&e.to_string()));
            }
        }
        result
    }

    fn step_loop(&mut self, quiet: bool) -> Result<RunSummary> {
        let scene = self.scene;
        self.write_manifest("running", None)?;
        let end = scene.run.end_time;
        let interval = scene.output.interval;
        let progress = Progress::new(end, quiet);
        let mut steady_at: Option<f64> = None;
        let (sigint, sigterm) = signal_flags();
        loop {
            let signal = if sigint.swap(false, Ordering::SeqCst) {
                Some("SIGINT")
            } else if sigterm.swap(false, Ordering::SeqCst) {
                Some("SIGTERM")
            } else {
                None
            };
            if let Some(signal) = signal {
                progress.finish();
                self.checkpoint()?;
                let e = Error::Interrupted {
                    signal,
                    step: self.b.steps(),
                    time: self.b.time(),
                    dir: self.dir.display().to_string(),
                };
                self.write_manifest("interrupted", Some(&e.to_string()))?;
                return Err(e);
            }
            if self.b.time() >= end * (1.0 - 1e-12) {
                break;
            }
            if scene.run.max_steps > 0 && self.b.steps() >= scene.run.max_steps {
                break;
            }
            if let Err(e) = self.b.step() {
                progress.finish();
                self.write_manifest("blow-up", Some(&e.to_string()))?;
                return Err(e.into());
            }
            let steps = self.b.steps();
            if steps % 25 == 0 {
                progress.update(steps, self.b.time(), self.rate());
            }
            if self.b.time() >= self.next_output * (1.0 - 1e-9) {
                while self.next_output <= self.b.time() * (1.0 + 1e-9) {
                    self.next_output += interval;
                }
                self.write_row()?;
                if scene.kind == SceneKind::Cavity {
                    if let Some(t) = steady_check(scene, &self.history) {
                        steady_at = Some(t);
                        break;
                    }
                }
            }
            if scene.output.vtk_every > 0 && steps % scene.output.vtk_every == 0 {
                self.write_vtk()?;
            }
            if scene.output.frame_every > 0 && steps % scene.output.frame_every == 0 {
                self.write_frames()?;
            }
            if scene.output.checkpoint_every > 0 && steps % scene.output.checkpoint_every == 0 {
                self.checkpoint()?;
            }
        }
        // The final checkpoint is taken before the off-schedule last row and snapshot, so that a
        // run extended with `resume --until` writes exactly the rows of one longer run.
        self.checkpoint()?;
        if self.last_row_step != self.b.steps() {
            self.write_row()?;
        }
        if scene.output.vtk_every > 0 && self.b.steps() % scene.output.vtk_every != 0 {
            self.write_vtk()?;
        }
        if scene.output.frame_every > 0 && self.b.steps() % scene.output.frame_every != 0 {
            self.write_frames()?;
        }
        progress.finish();
        let b = self.b.as_ref();
        let validation = match scene.kind {
            SceneKind::Cavity => Some(cavity_results(scene, b, self.dir, steady_at)?),
            SceneKind::TaylorGreen => Some(taylor_green_results(scene, self.dir)?),
            SceneKind::RotatingCylinder => Some(cylinder_results(scene, b, self.dir)?),
        };
        let status = if steady_at.is_some() {
            "steady"
        } else {
            "completed"
        };
        self.write_manifest(status, None)?;
        Ok(RunSummary {
            dir: self.dir.to_path_buf(),
            steps: b.steps(),
            time: b.time(),
            wall_seconds: self.wall(),
            particles: b.len(),
            particle_steps_per_second: self.rate(),
            state_hash: b.state_hash(),
            validation,
            status: status.into(),
        })
    }
}

/// Refuses an existing directory without `force`; with it, empties it. Then creates it.
pub fn prepare_dir(dir: &Path, force: bool) -> Result<()> {
    if dir.exists() {
        if !force {
            return Err(Error::Refused(format!(
                "output directory {} already exists; pass --force to overwrite it or -o to choose another",
                dir.display()
            )));
        }
        std::fs::remove_dir_all(dir).map_err(Error::io(dir))?;
    }
    std::fs::create_dir_all(dir).map_err(Error::io(dir))
}

fn density_error(s: &Snapshot, rho0: f64) -> f64 {
    (0..s.x.len())
        .filter(|&k| s.kind[k].is_fluid())
        .map(|k| (s.rho[k] / rho0 - 1.0).abs())
        .fold(0.0, f64::max)
}

fn manifest(
    scene: &Scene,
    b: &dyn Backend,
    threads: usize,
    wall: f64,
    status: &str,
    message: Option<&str>,
) -> serde_json::Value {
    let psps = b.len() as f64 * b.steps() as f64 / wall.max(1e-12);
    json!({
        "he4sph_version": env!("CARGO_PKG_VERSION"),
        "status": status,
        "message": message,
        "scene": scene,
        "seed": scene.seed,
        "backend": b.name(),
        "precision": scene.run.precision,
        "threads": threads,
        "particles": b.len(),
        "fluid_particles": b.fluid_len(),
        "steps": b.steps(),
        "sim_time": b.time(),
        "wall_seconds": wall,
        "particle_steps_per_second": psps,
        "peak_rss_bytes": peak_rss(),
        "stage_seconds": b.timers().seconds(),
        "final_state_sha256": b.state_hash(),
        "two_fluid": (scene.kind == SceneKind::RotatingCylinder).then(|| two_fluid_constants(scene)),
    })
}

/// The cavity is steady once t ≥ steady_min_time and the kinetic energy changed by less than
/// steady_tolerance (relative) over the last steady_window seconds. Returns the time it became so.
fn steady_check(scene: &Scene, history: &[(f64, f64)]) -> Option<f64> {
    let c = &scene.cavity;
    if c.steady_tolerance <= 0.0 {
        return None;
    }
    let &(t, ke) = history.last()?;
    if t < c.steady_min_time || ke <= 0.0 {
        return None;
    }
    let &(_, ke_old) = history
        .iter()
        .rev()
        .find(|(tt, _)| *tt <= t - c.steady_window)?;
    ((ke - ke_old).abs() / ke < c.steady_tolerance).then_some(t)
}

/// Writes centrelines.csv and validation.json of a cavity run.
fn cavity_results(
    scene: &Scene,
    b: &dyn Backend,
    dir: &Path,
    steady_at: Option<f64>,
) -> Result<serde_json::Value> {
    let c = &scene.cavity;
    let s = b.snapshot();
    let dp = c.size / c.resolution as f64;
    let h = scene.sph.h_over_dp * dp;
    let reference = ghia::reference();
    let mut csv = String::from("line,coord,velocity,kind\n");
    let mut at_ref = vec![];
    for g in &reference {
        let smp = ghia::sample_line(&s, h, c.size, c.lid_speed, g.line, g.coord);
        csv.push_str(&format!(
            "{},{:.4},{:.6},ghia\n",
            smp.line, smp.coord, smp.velocity
        ));
        at_ref.push((g.clone(), smp));
    }
    for line in ["u_vertical_centreline", "v_horizontal_centreline"] {
        for k in 0..=100 {
            let coord = k as f64 / 100.0;
            let smp = ghia::sample_line(&s, h, c.size, c.lid_speed, line, coord);
            csv.push_str(&format!(
                "{},{:.4},{:.6},uniform\n",
                smp.line, smp.coord, smp.velocity
            ));
        }
    }
    write_atomic(&dir.join("centrelines.csv"), csv.as_bytes())?;
    let u = ghia::errors(&at_ref, c.reynolds, "u_vertical_centreline");
    let v = ghia::errors(&at_ref, c.reynolds, "v_horizontal_centreline");
    let val = json!({
        "benchmark": "lid-driven cavity, Ghia, Ghia & Shin (1982) J. Comput. Phys. 48:387",
        "reynolds": c.reynolds,
        "resolution": c.resolution,
        "reference_available": u.is_some(),
        "u_rms": u.as_ref().map(|e| e.rms),
        "u_max": u.as_ref().map(|e| e.max),
        "v_rms": v.as_ref().map(|e| e.rms),
        "v_max": v.as_ref().map(|e| e.max),
        "steady": steady_at.is_some(),
        "steady_time": steady_at,
        "steady_criterion": format!(
            "relative change of kinetic energy < {} over {} s, t >= {} s",
            c.steady_tolerance, c.steady_window, c.steady_min_time
        ),
        "end_time": b.time(),
    });
    write_json(&dir.join("validation.json"), &val)?;
    Ok(val)
}

/// The derived constants of a two-fluid scene, for the manifest.
fn two_fluid_constants(scene: &Scene) -> serde_json::Value {
    use crate::physics::helium;
    let c = &scene.cylinder;
    json!({
        "rho_s": c.rho_s(),
        "rho_n": c.rho_n(),
        "eta": c.eta(),
        "eta_source": "η = ηr = 0.566 κ ρn (paper §5.1); the helium table's ηn (eta_table) is not used",
        "eta_table": c.helium.eta_n,
        "kinematic_viscosity_normal": scene.viscosity(),
        "spin_omega0": c.spin(),
        "line_density0": c.line_density,
        "friction_coefficient0": crate::sph::terms::mutual_friction_tsuzuki2021::friction_coefficient(
            c.rho_s(), c.helium.alpha, c.kappa, c.line_density),
        "entropy_sigma0": helium::entropy_sigma0(c.temperature, c.helium.density),
        "entropy_sigma": c.entropy(),
        "entropy_scale_ce": helium::ENTROPY_SCALE,
        "feynman_vortex_count": helium::feynman_density(c.omega, c.kappa)
            * std::f64::consts::PI * (0.5 * c.diameter).powi(2),
    })
}

/// Total rest density of the scene's fluid (g/cm³).
fn rest_density(scene: &Scene) -> f64 {
    match scene.kind {
        SceneKind::RotatingCylinder => scene.cylinder.helium.density,
        _ => scene.fluid.density,
    }
}

/// Writes profile.csv and validation.json of a rotating run: rigid-rotation fits against Ω,
/// clustering against its baselines, and the derived two-fluid constants.
fn cylinder_results(scene: &Scene, b: &dyn Backend, dir: &Path) -> Result<serde_json::Value> {
    use crate::analysis::{clustering, rotation};
    use crate::physics::helium;
    use crate::sph::state::Kind;
    let c = &scene.cylinder;
    let s = b.snapshot();
    let radius = 0.5 * c.diameter;
    write_atomic(
        &dir.join("profile.csv"),
        rotation::profile_csv(&s, radius, 20, c.omega).as_bytes(),
    )?;
    let ws = rotation::omega_fit(&s, Kind::Superfluid);
    let wn = rotation::omega_fit(&s, Kind::Normal);
    let rel = |w: f64| {
        if c.omega > 0.0 {
            Some((w - c.omega).abs() / c.omega)
        } else {
            None
        }
    };
    let cl = clustering::clustering(&s, c.dp(), 3.0 * c.dp(), 5, scene.seed);
    let val = json!({
        "benchmark": "rotating cylinder, two-fluid model (Tsuzuki 2021, previous model without vortex dynamics)",
        "omega": c.omega,
        "omega_fit_superfluid": ws,
        "omega_fit_normal": wn,
        "omega_fit_superfluid_rel_error": rel(ws),
        "omega_fit_normal_rel_error": rel(wn),
        "clustering": cl,
        "clustering_over_shuffled": cl.measure / cl.shuffled.max(1e-300),
        "clustering_over_rings": cl.measure / cl.rings.max(1e-300),
        "feynman_vortex_count": helium::feynman_density(c.omega, c.kappa) * std::f64::consts::PI * radius * radius,
        "spin_omega0": c.spin(),
        "entropy_sigma0": helium::entropy_sigma0(c.temperature, c.helium.density),
        "entropy_sigma": c.entropy(),
        "line_density_end": c.line_density / (1.0 + c.line_density * c.beta_v * b.time()),
        "end_time": b.time(),
    });
    write_json(&dir.join("validation.json"), &val)?;
    Ok(val)
}

/// Fits the kinetic-energy decay rate of a Taylor–Green run from metrics.csv and writes
/// validation.json.
fn taylor_green_results(scene: &Scene, dir: &Path) -> Result<serde_json::Value> {
    let path = dir.join("metrics.csv");
    let text = std::fs::read_to_string(&path).map_err(Error::io(&path))?;
    let (mut t, mut lk) = (vec![], vec![]);
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line.split(',').filter_map(|v| v.parse().ok()).collect();
        if f.len() >= 4 && f[1] >= scene.taylor_green.fit_start && f[3] > 0.0 {
            t.push(f[1]);
            lk.push(f[3].ln());
        }
    }
    let analytic = scenes::taylor_green::energy_decay_rate(scene);
    let fitted = linear_fit(&t, &lk).map(|(_, b)| -b);
    let val = json!({
        "benchmark": "Taylor–Green vortices, kinetic energy ∝ exp(−16π²νt/L²)",
        "reynolds": scene.taylor_green.reynolds,
        "resolution": scene.taylor_green.resolution,
        "fit_window_s": [t.first(), t.last()],
        "fit_points": t.len(),
        "analytic_decay_rate": analytic,
        "fitted_decay_rate": fitted,
        "decay_rate_rel_error": fitted.map(|f| ((f - analytic) / analytic).abs()),
    });
    write_json(&dir.join("validation.json"), &val)?;
    Ok(val)
}

/// The particle state of a run's newest valid checkpoint, with its scene.
pub fn load_checkpoint(dir: &Path) -> Result<(Scene, Box<dyn Backend>)> {
    let scene_path = dir.join("scene.toml");
    if !scene_path.is_file() {
        return Err(Error::Refused(format!(
            "{}: not a run directory (no scene.toml)",
            dir.display()
        )));
    }
    let scene = Scene::load(&scene_path, &[])?;
    let (_, header, payload) = checkpoint::newest_valid(dir)?;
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
) -> Result<Vec<PathBuf>> {
    let mut sets: Vec<String> = vec![];
    if !fields.is_empty() {
        let list: Vec<String> = fields.iter().map(|f| format!("{f:?}")).collect();
        sets.push(format!("output.fields=[{}]", list.join(",")));
    }
    if let Some(w) = width {
        sets.push(format!("output.frame_width={w}"));
    }
    let scene_path = dir.join("scene.toml");
    if !scene_path.is_file() {
        return Err(Error::Refused(format!(
            "{}: not a run directory (no scene.toml)",
            dir.display()
        )));
    }
    let scene = Scene::load(&scene_path, &sets)?;
    let (_, header, payload) = checkpoint::newest_valid(dir)?;
    let b = restore_backend(&scene, &header, &payload)?;
    let mut r = Renderer::new(frame_settings(&scene)).map_err(Error::Refused)?;
    r.set_view(initial_view(&scene));
    let s = b.snapshot();
    let ctx = frame_context(&scene, b.as_ref(), &s);
    r.write_all(&ctx, dir)?.map_err(Error::Other)
}
