//! `he4sph calibrate`: the paper's calibration of Cω (its §5.2): run the scene at two values,
//! take each plateau vortex count (the mean of `n_vortices` over the last quarter of the run),
//! extrapolate linearly to Feynman's count, run once more at the result, and write
//! `calibration.json` and `calibration.csv`.

use std::path::{Path, PathBuf};

use serde_json::json;

use crate::config::Scene;
use crate::error::{Error, Result};
use crate::output::{write_atomic, write_json};

/// What `calibrate` was asked for.
#[derive(Clone, Debug)]
pub struct CalibrateOptions {
    pub scene: PathBuf,
    /// The two values of Cω to start from.
    pub c_omega: Vec<f64>,
    /// End time of every run (s); default the scene's.
    pub until: Option<f64>,
    /// `--set` assignments for every run.
    pub sets: Vec<String>,
    /// Calibration directory (default runs/calibrate-<scene name>).
    pub out: Option<PathBuf>,
    pub force: bool,
}

/// One run of the calibration.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Point {
    pub c_omega: f64,
    pub dir: String,
    /// Mean `n_vortices` over the last quarter of the run.
    pub plateau: f64,
    pub feynman_target: f64,
    /// ΣΓ/κ at the end.
    pub circulation_budget: f64,
    pub wall_seconds: f64,
}

/// The plateau count, Feynman's count and the budget of a finished run's metrics.csv.
pub fn plateau(dir: &Path) -> Result<(f64, f64, f64)> {
    let path = dir.join("metrics.csv");
    let text = std::fs::read_to_string(&path).map_err(Error::io(&path))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            Error::Refused(format!(
                "{}: no `{name}` column (is `vortex.enabled` true?)",
                path.display()
            ))
        })
    };
    let (t, n, f, b) = (
        col("time")?,
        col("n_vortices")?,
        col("feynman_target")?,
        col("circulation_budget")?,
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let end = rows.last().map(|r| r[t]).unwrap_or(0.0);
    let mean = crate::vortex::report::plateau_mean(rows.iter().map(|r| (r[t], r[n])), end)
        .filter(|_| end > 0.0)
        .ok_or_else(|| Error::Refused(format!("{}: no rows", path.display())))?;
    let final_row = rows.last().expect("rows");
    Ok((mean, final_row[f], final_row[b]))
}

/// The Cω at which the line through two (Cω, count) points reaches `target`.
pub fn extrapolate(a: (f64, f64), b: (f64, f64), target: f64) -> Option<f64> {
    if (b.1 - a.1).abs() < 1e-12 {
        return None;
    }
    Some(a.0 + (target - a.1) * (b.0 - a.0) / (b.1 - a.1))
}

fn run_point(o: &CalibrateOptions, out: &Path, c: f64, k: usize) -> Result<Point> {
    start_point(o, out, c, k)?;
    read_point(out, c, k)
}

/// Runs the calibration's run `k` at Cω = `c` as its own process (an error when it fails).
fn start_point(o: &CalibrateOptions, out: &Path, c: f64, k: usize) -> Result<()> {
    let dir = out.join(format!("c_omega_{k}"));
    let exe = std::env::current_exe()
        .map_err(|e| Error::Other(format!("cannot find own executable: {e}")))?;
    let mut cmd = std::process::Command::new(exe);
    cmd.arg("run")
        .arg(&o.scene)
        .arg("-o")
        .arg(&dir)
        .arg("--quiet")
        .arg("--force")
        .arg("--set")
        .arg(format!("spin.c_omega={c:?}"));
    if let Some(t) = o.until {
        cmd.arg("--set").arg(format!("run.end_time={t:?}"));
    }
    for s in &o.sets {
        cmd.arg("--set").arg(s);
    }
    crate::ranks::strip_launcher_env(&mut cmd);
    eprintln!("calibrate: run {k} at Cω = {c:.6} into {}", dir.display());
    let (out, _, signal) = super::run_child(&mut cmd, false)?;
    if let Some(signal) = signal {
        return Err(Error::Stopped {
            signal,
            what: format!(
                "calibration run {k} at Cω = {c} in {} (checkpointed; `he4sph resume {}` continues it)",
                dir.display(),
                dir.display()
            ),
        });
    }
    if !out.success() {
        return Err(Error::Other(format!(
            "the calibration run at Cω = {c} failed (exit {}); see {}",
            out.code().unwrap_or(-1),
            dir.display()
        )));
    }
    Ok(())
}

/// The plateau and costs of run `k` at Cω = `c`, read from its run directory.
fn read_point(out: &Path, c: f64, k: usize) -> Result<Point> {
    let dir = out.join(format!("c_omega_{k}"));
    let (plateau, feynman_target, circulation_budget) = plateau(&dir)?;
    let wall = std::fs::read_to_string(dir.join("manifest.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|m| m["wall_seconds"].as_f64())
        .unwrap_or(0.0);
    eprintln!(
        "calibrate: Cω = {c:.6}: plateau {plateau:.2} vortices (Feynman {feynman_target:.2}, budget {circulation_budget:.2})"
    );
    Ok(Point {
        c_omega: c,
        dir: dir.display().to_string(),
        plateau,
        feynman_target,
        circulation_budget,
        wall_seconds: wall,
    })
}

/// Checks the request before anything is written (exit 2 on a bad one).
pub fn check(o: &CalibrateOptions) -> Result<Scene> {
    let file = o.scene.display().to_string();
    if o.c_omega.len() != 2 {
        return Err(Error::Refused(format!(
            "--c-omega takes two values A,B (got {}): the calibration extrapolates the line through two runs",
            o.c_omega.len()
        )));
    }
    if o.c_omega[0] == o.c_omega[1] {
        return Err(Error::Refused(format!(
            "--c-omega {},{}: the two values must differ",
            o.c_omega[0], o.c_omega[1]
        )));
    }
    if let Some(&c) = o.c_omega.iter().find(|&&c| !(c > 0.0 && c <= 10.0)) {
        return Err(Error::Refused(format!(
            "--c-omega {c}: Cω must lie in (0, 10]"
        )));
    }
    let mut sets = o.sets.clone();
    if let Some(t) = o.until {
        sets.push(format!("run.end_time={t:?}"));
    }
    let scene = Scene::load(&o.scene, &sets)?;
    if !scene.vortex.enabled {
        return Err(Error::Refused(format!(
            "{file}: calibrate needs vortex dynamics (`vortex.enabled = true`): it counts vortices against Feynman's rule"
        )));
    }
    Ok(scene)
}

/// Runs the calibration.
pub fn calibrate(o: &CalibrateOptions) -> Result<()> {
    let scene = check(o)?;
    let out = match &o.out {
        Some(d) => d.clone(),
        None => super::default_dir(&format!("calibrate-{}", scene.name))?,
    };
    // under mpirun (feature `mpi`) the two first runs go to ranks 0 and 1 at once; rank 0 then
    // extrapolates and runs the check alone
    let ranks = crate::ranks::Ranks::init()?;
    let _lock = ranks.agree_at_root(|| super::prepare_dir(&out, o.force), "the calibration")?;
    let mut points = if ranks.size == 1 {
        vec![
            run_point(o, &out, o.c_omega[0], 0)?,
            run_point(o, &out, o.c_omega[1], 1)?,
        ]
    } else {
        let mut mine = vec![i32::MIN; 2];
        if ranks.rank < 2 {
            let k = ranks.rank;
            mine[k] = match start_point(o, &out, o.c_omega[k], k) {
                Ok(()) => 0,
                Err(e) => {
                    eprintln!("calibrate: {e}");
                    1
                }
            };
        }
        let Some(codes) = ranks.merge_at_root(&mine) else {
            return Ok(());
        };
        if let Some(k) = codes.iter().position(|&c| c != 0) {
            return Err(Error::Other(format!(
                "the calibration run at Cω = {} failed; see {}",
                o.c_omega[k],
                out.join(format!("c_omega_{k}")).display()
            )));
        }
        vec![
            read_point(&out, o.c_omega[0], 0)?,
            read_point(&out, o.c_omega[1], 1)?,
        ]
    };
    let (a, b) = (&points[0], &points[1]);
    let target = a.feynman_target;
    let result = extrapolate((a.c_omega, a.plateau), (b.c_omega, b.plateau), target);
    let write_table = |points: &[Point], result: Option<f64>| -> Result<()> {
        let mut csv = String::from("c_omega,plateau_n_vortices,feynman_target,circulation_budget,plateau_over_feynman,wall_seconds\n");
        for p in points {
            csv.push_str(&format!(
                "{:.6e},{:.4},{:.4},{:.4},{:.4},{:.1}\n",
                p.c_omega,
                p.plateau,
                p.feynman_target,
                p.circulation_budget,
                p.plateau / p.feynman_target,
                p.wall_seconds
            ));
        }
        write_atomic(&out.join("calibration.csv"), csv.as_bytes())?;
        write_json(
            &out.join("calibration.json"),
            &json!({
                "scene": scene.file,
                "scene_name": scene.name,
                "feynman_target": target,
                "plateau": "mean n_vortices over the last quarter of each run",
                "extrapolated_c_omega": result,
                "calibrated_c_omega": points.get(2).map(|p| p.c_omega),
                "calibrated_plateau": points.get(2).map(|p| p.plateau),
                "points": points,
            }),
        )
    };
    let Some(c) = result else {
        write_table(&points, None)?;
        return Err(Error::Refused(format!(
            "both runs gave the same plateau count ({:.2}): no line to extrapolate; choose values of Cω further apart",
            a.plateau
        )));
    };
    if !(c > 0.0 && c <= 10.0) {
        write_table(&points, Some(c))?;
        return Err(Error::Refused(format!(
            "the extrapolation gives Cω = {c:.4e}, outside (0, 10]: the counts ({:.2} at {}, {:.2} at {}) do not bracket a reachable Feynman count {target:.2}",
            a.plateau, a.c_omega, b.plateau, b.c_omega
        )));
    }
    eprintln!("calibrate: extrapolated Cω = {c:.6}; checking it with a third run");
    points.push(run_point(o, &out, c, 2)?);
    write_table(&points, Some(c))?;
    let p = &points[2];
    println!(
        "calibrated Cω = {c:.6}: plateau {:.2} vortices against Feynman's {:.2} ({:+.1} %)",
        p.plateau,
        p.feynman_target,
        100.0 * (p.plateau / p.feynman_target - 1.0)
    );
    Ok(())
}
