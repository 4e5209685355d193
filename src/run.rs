//! Running a scene end to end: validate, refuse what cannot fit, create the run directory, step the
//! backend, write metrics as it goes, and write the scene's validation at the end.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::json;

use crate::analysis::fit::linear_fit;
use crate::analysis::ghia;
use crate::backend::cpu::CpuBackend;
use crate::backend::Backend;
use crate::config::{ConfigError, Precision, Scene, SceneKind};
use crate::error::{Error, Result};
use crate::output::metrics::{MetricsWriter, Row};
use crate::output::{write_atomic, write_json};
use crate::scenes;
use crate::sph::grid::Neighbours;
use crate::sph::real::Real;
use crate::sph::state::{Particles, Snapshot};
use crate::telemetry::progress::Progress;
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
    let scene = Scene::load(&opts.scene, &opts.sets)?;
    check_memory(&scene)?;
    let dir = opts
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(&scene.name));
    prepare_dir(&dir, opts.force)?;
    let pool = thread_pool(scene.run.threads)?;
    let threads = pool.current_num_threads();
    pool.install(|| drive(&scene, &dir, threads, opts.quiet))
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
    })
}

fn drive(scene: &Scene, dir: &Path, threads: usize, quiet: bool) -> Result<RunSummary> {
    let mut b = match make_backend(scene) {
        Ok(b) => b,
        Err(e) => {
            let _ = write_json(
                &dir.join("manifest.json"),
                &json!({"status": "failed", "message": e.to_string(), "scene": scene}),
            );
            return Err(e);
        }
    };
    let mpath = dir.join("manifest.json");
    write_json(
        &mpath,
        &manifest(scene, b.as_ref(), threads, 0.0, "running", None),
    )?;
    let mut metrics = MetricsWriter::create(&dir.join("metrics.csv"))?;
    let rho0 = scene.fluid.density;
    let mut history: Vec<(f64, f64)> = vec![];
    let write_row = |b: &dyn Backend, metrics: &mut MetricsWriter, wall: f64| -> Result<f64> {
        let s = b.snapshot();
        let ke = s.kinetic_energy();
        metrics.write(&Row {
            step: b.steps(),
            time: b.time(),
            dt: b.dt(),
            kinetic_energy: ke,
            max_speed: s.max_speed(),
            max_density_error: density_error(&s, rho0),
            wall_seconds: wall,
            particle_steps_per_second: b.len() as f64 * b.steps() as f64 / wall.max(1e-12),
        })?;
        Ok(ke)
    };
    history.push((0.0, write_row(b.as_ref(), &mut metrics, 0.0)?));
    let end = scene.run.end_time;
    let interval = scene.output.interval;
    let mut next_out = interval;
    let progress = Progress::new(end, quiet);
    let mut steady_at: Option<f64> = None;
    let mut last_row_step = 0;
    let loop_start = Instant::now();
    loop {
        if b.time() >= end * (1.0 - 1e-12) {
            break;
        }
        if scene.run.max_steps > 0 && b.steps() >= scene.run.max_steps {
            break;
        }
        if let Err(e) = b.step() {
            progress.finish();
            let wall = loop_start.elapsed().as_secs_f64();
            write_json(
                &mpath,
                &manifest(
                    scene,
                    b.as_ref(),
                    threads,
                    wall,
                    "blow-up",
                    Some(&e.to_string()),
                ),
            )?;
            return Err(e.into());
        }
        let wall = loop_start.elapsed().as_secs_f64();
        if b.steps() % 25 == 0 {
            progress.update(
                b.steps(),
                b.time(),
                b.len() as f64 * b.steps() as f64 / wall.max(1e-12),
            );
        }
        if b.time() >= next_out * (1.0 - 1e-9) {
            while next_out <= b.time() * (1.0 + 1e-9) {
                next_out += interval;
            }
            let ke = write_row(b.as_ref(), &mut metrics, wall)?;
            last_row_step = b.steps();
            history.push((b.time(), ke));
            if scene.kind == SceneKind::Cavity && steady_at.is_none() {
                if let Some(t) = steady_check(scene, &history) {
                    steady_at = Some(t);
                    break;
                }
            }
        }
    }
    let wall = loop_start.elapsed().as_secs_f64();
    if last_row_step != b.steps() {
        write_row(b.as_ref(), &mut metrics, wall)?;
    }
    progress.finish();
    let validation = match scene.kind {
        SceneKind::Cavity => Some(cavity_results(scene, b.as_ref(), dir, steady_at)?),
        SceneKind::TaylorGreen => Some(taylor_green_results(scene, dir)?),
    };
    let status = if steady_at.is_some() {
        "steady"
    } else {
        "completed"
    };
    write_json(
        &mpath,
        &manifest(scene, b.as_ref(), threads, wall, status, None),
    )?;
    Ok(RunSummary {
        dir: dir.to_path_buf(),
        steps: b.steps(),
        time: b.time(),
        wall_seconds: wall,
        particles: b.len(),
        particle_steps_per_second: b.len() as f64 * b.steps() as f64 / wall.max(1e-12),
        state_hash: b.state_hash(),
        validation,
        status: status.into(),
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
