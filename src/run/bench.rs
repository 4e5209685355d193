//! `he4sph bench`: particle-steps per second and where a step goes, for each backend at several
//! sizes of the lid-driven cavity (or one scene as it is), on whatever machine and adapter are
//! present, written as a JSON report. Meant to finish in a few minutes, so that the figures for a
//! new machine (a data-centre GPU, say) are one command away.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use crate::config::{BackendKind, Scene};
use crate::error::{Error, Result};

/// What `bench` measures.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    pub backends: Vec<BackendKind>,
    /// Target particle counts of the cavity (ignored with `scene`).
    pub sizes: Vec<usize>,
    /// A scene to measure as it is, instead of the cavity sizes.
    pub scene: Option<PathBuf>,
    /// Wall seconds of timed steps per measurement (at least 5 steps).
    pub seconds: f64,
    /// Worker threads of the CPU backend (0 = one per core).
    pub threads: u64,
    /// The JSON report.
    pub out: PathBuf,
    /// Scene overrides.
    pub sets: Vec<String>,
}

/// The cavity used for sizes: Re 100, h = 1.5 dp, no frames, no checkpoints.
const CAVITY: &str = "[scene]\nkind = \"cavity\"\nname = \"bench_cavity\"\n[cavity]\nreynolds = 100.0\n[sph]\nh_over_dp = 1.5\n[output]\nframe_every = 0\ncheckpoint_every = 0\n";

/// The cavity whose particle count is closest to `n` from above.
fn cavity_of_size(n: usize, sets: &[String]) -> Result<Scene> {
    let with = |r: u64| -> Result<Scene> {
        let mut s = sets.to_vec();
        s.push(format!("cavity.resolution={r}"));
        Ok(Scene::parse("bench cavity", CAVITY, &s)?)
    };
    let mut r = ((n as f64).sqrt() as u64).max(8);
    while r > 8 && crate::scenes::particle_count(&with(r)?) > n {
        r -= 1;
    }
    while crate::scenes::particle_count(&with(r)?) < n {
        r += 1;
    }
    with(r)
}

/// One measurement.
fn measure(scene: &Scene, seconds: f64, threads: u64) -> Result<serde_json::Value> {
    let pool = super::thread_pool(threads)?;
    pool.install(|| {
        let t0 = Instant::now();
        let mut b = super::make_backend(scene)?;
        let setup_s = t0.elapsed().as_secs_f64();
        let n = b.len();
        for _ in 0..3 {
            b.step()?;
        }
        // throughput: as a run steps (one submission a step on the GPU)
        let before = b.timers().stages.clone();
        let t0 = Instant::now();
        let mut steps = 0u64;
        while steps < 5 || t0.elapsed().as_secs_f64() < seconds {
            b.step()?;
            steps += 1;
        }
        let wall = t0.elapsed().as_secs_f64();
        // where a step goes: the CPU's stage timers over the same steps; on the GPU a second,
        // shorter window with each pass submitted and waited for on its own
        let mut stages = BTreeMap::new();
        let mut stage_steps = steps;
        let mut from = before;
        if b.set_profile(true) {
            from = b.timers().stages.clone();
            stage_steps = steps.clamp(5, 20);
            for _ in 0..stage_steps {
                b.step()?;
            }
            b.set_profile(false);
        }
        for (k, v) in &b.timers().stages {
            let d = v.saturating_sub(from.get(k).copied().unwrap_or_default());
            if !d.is_zero() && *k != "gpu_step" {
                stages.insert(k.to_string(), 1e3 * d.as_secs_f64() / stage_steps as f64);
            }
        }
        let ps = n as f64 * steps as f64 / wall;
        Ok::<_, Error>(serde_json::json!({
            "backend": b.name(),
            "precision": b.precision(),
            "threads": pool.current_num_threads(),
            "particles": n,
            "steps": steps,
            "seconds": wall,
            "setup_seconds": setup_s,
            "ms_per_step": 1e3 * wall / steps as f64,
            "particle_steps_per_second": ps,
            "ns_per_particle_step": 1e9 / ps,
            "stages_ms_per_step": stages,
            "stages_steps": stage_steps,
            "stages_timing": b.timing_method(),
        }))
    })
}

/// The machine, for the report: CPU model and cores.
fn machine() -> serde_json::Value {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    serde_json::json!({
        "cpu": model,
        "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "os": std::env::consts::OS,
    })
}

/// Runs the measurements, prints a table and writes the report.
pub fn bench(o: &BenchOptions) -> Result<serde_json::Value> {
    let mut scenes = vec![];
    match &o.scene {
        Some(path) => scenes.push(Scene::load(path, &o.sets)?),
        None => {
            for &n in &o.sizes {
                scenes.push(cavity_of_size(n, &o.sets)?);
            }
        }
    }
    for scene in &scenes {
        crate::run::check_memory(scene)?;
    }
    crate::output::require_parent("-o", &o.out, "create it first")?;
    if o.out.is_dir() {
        return Err(Error::Refused(format!(
            "-o {}: is a directory; name the report file, e.g. {}",
            o.out.display(),
            o.out.join("bench.json").display()
        )));
    }
    let _lock = crate::output::lock::lock_outputs(&[("-o", &o.out)], &[], None)?;
    let mut results = vec![];
    println!(
        "{:<12} {:>10} {:>8} {:>10} {:>12} {:>10}  stages (ms per step)",
        "backend", "particles", "steps", "ms/step", "p-steps/s", "ns/p-step"
    );
    for scene in &scenes {
        for &kind in &o.backends {
            let mut sc = scene.clone();
            sc.run.backend = kind;
            if kind == BackendKind::Gpu {
                sc.run.precision = crate::config::Precision::F32;
            }
            let r = match measure(&sc, o.seconds, o.threads) {
                Ok(r) => r,
                Err(e) if kind == BackendKind::Gpu => {
                    eprintln!("bench: the GPU backend cannot run here: {e}");
                    continue;
                }
                Err(e) => return Err(e),
            };
            let stages: Vec<String> = r["stages_ms_per_step"]
                .as_object()
                .map(|m| {
                    m.iter()
                        .map(|(k, v)| format!("{k} {:.2}", v.as_f64().unwrap_or(0.0)))
                        .collect()
                })
                .unwrap_or_default();
            println!(
                "{:<12} {:>10} {:>8} {:>10.3} {:>12.3e} {:>10.0}  {}",
                kind.name(),
                r["particles"],
                r["steps"],
                r["ms_per_step"].as_f64().unwrap_or(0.0),
                r["particle_steps_per_second"].as_f64().unwrap_or(0.0),
                r["ns_per_particle_step"].as_f64().unwrap_or(0.0),
                stages.join(", ")
            );
            results.push(r);
        }
    }
    let report = serde_json::json!({
        "he4sph": env!("CARGO_PKG_VERSION"),
        "machine": machine(),
        "scene": o.scene.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "cavity Re 100, h = 1.5 dp".into()),
        "results": results,
    });
    let text = serde_json::to_string_pretty(&report).map_err(|e| Error::Other(e.to_string()))?;
    crate::output::write_atomic(&o.out, text.as_bytes())?;
    println!("wrote {}", o.out.display());
    Ok(report)
}
