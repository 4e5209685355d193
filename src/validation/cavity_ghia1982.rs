//! The lid-driven cavity against Ghia, Ghia & Shin (1982), J. Comput. Phys. 48:387: centreline
//! velocities at the reference points and on a uniform line (centrelines.csv), their RMS and
//! largest errors, and the steady-state test that may end the run early.

use std::path::Path;

use serde_json::json;

use super::Validation;
use crate::analysis::ghia;
use crate::config::Scene;
use crate::error::Result;
use crate::output::table::Table;
use crate::output::{write_atomic, write_json};
use crate::sph::state::Snapshot;

/// `[scene] kind = "cavity"`.
pub struct Cavity;

/// The cavity's metrics.csv columns: the RMS errors against Ghia of that row's state (NaN at a
/// Reynolds number without reference data), so that the error's drift and scatter in time are
/// on record beside the final state's figure of validation.json.
const COLUMNS: [&str; 2] = ["u_rms_error", "v_rms_error"];

/// The mean and standard deviation of the rows' errors (columns `u_rms_error`, `v_rms_error` of
/// the run's metrics.csv, the durable record of every row, resumed runs included) over the rows
/// at t ≥ `from`, and how many rows; None without such rows or with NaN errors (no reference).
fn window_means(metrics: &Table, from: f64) -> Option<([(f64, f64); 2], usize)> {
    if !metrics.has("time") || !COLUMNS.iter().all(|c| metrics.has(c)) {
        return None;
    }
    let time = metrics.col("time");
    let kept = |name: &str| -> Vec<f64> {
        metrics
            .col(name)
            .into_iter()
            .zip(&time)
            .filter(|&(_, &t)| t >= from)
            .map(|(x, _)| x)
            .collect()
    };
    let xs = COLUMNS.map(kept);
    let n = xs[0].len();
    if n == 0 || xs.iter().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    let stats = |a: &[f64]| {
        let m = a.iter().sum::<f64>() / n as f64;
        (
            m,
            (a.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n as f64).sqrt(),
        )
    };
    Some(([stats(&xs[0]), stats(&xs[1])], n))
}

/// The state's centreline velocities at Ghia's reference points.
fn at_reference(scene: &Scene, s: &Snapshot) -> Vec<(ghia::GhiaPoint, ghia::Sample)> {
    let c = &scene.cavity;
    let h = scene.sph.h_over_dp * c.size / c.resolution as f64;
    ghia::reference()
        .into_iter()
        .map(|g| {
            let smp = ghia::sample_line(s, h, c.size, c.lid_speed, g.line, g.coord);
            (g, smp)
        })
        .collect()
}

impl Validation for Cavity {
    fn resolution(&self, scene: &Scene) -> (&'static str, u64) {
        ("cavity.resolution", scene.cavity.resolution)
    }

    fn reference_speed(&self, scene: &Scene) -> f64 {
        scene.cavity.lid_speed
    }

    fn metrics_columns(&self) -> &'static [&'static str] {
        &COLUMNS
    }

    fn row_values(&self, scene: &Scene, s: &Snapshot, _step: u64) -> Vec<f64> {
        let at_ref = at_reference(scene, s);
        ["u_vertical_centreline", "v_horizontal_centreline"]
            .map(|line| {
                ghia::errors(&at_ref, scene.cavity.reynolds, line).map_or(f64::NAN, |e| e.rms)
            })
            .to_vec()
    }

    /// Steady once t ≥ steady_min_time and the kinetic energy changed by less than
    /// steady_tolerance (relative) over the last steady_window seconds.
    fn steady(&self, scene: &Scene, history: &[(f64, f64)]) -> Option<f64> {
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

    /// Writes centrelines.csv and validation.json.
    fn results(
        &self,
        scene: &Scene,
        s: &Snapshot,
        time: f64,
        dir: &Path,
        steady_at: Option<f64>,
    ) -> Result<serde_json::Value> {
        let c = &scene.cavity;
        let dp = c.size / c.resolution as f64;
        let h = scene.sph.h_over_dp * dp;
        let mut csv = String::from("line,coord,velocity,kind\n");
        let at_ref = at_reference(scene, s);
        for (_, smp) in &at_ref {
            csv.push_str(&format!(
                "{},{:.4},{:.6},ghia\n",
                smp.line, smp.coord, smp.velocity
            ));
        }
        for line in ["u_vertical_centreline", "v_horizontal_centreline"] {
            for k in 0..=100 {
                let coord = k as f64 / 100.0;
                let smp = ghia::sample_line(s, h, c.size, c.lid_speed, line, coord);
                csv.push_str(&format!(
                    "{},{:.4},{:.6},uniform\n",
                    smp.line, smp.coord, smp.velocity
                ));
            }
        }
        write_atomic(&dir.join("centrelines.csv"), csv.as_bytes())?;
        let u = ghia::errors(&at_ref, c.reynolds, "u_vertical_centreline");
        let v = ghia::errors(&at_ref, c.reynolds, "v_horizontal_centreline");
        let from = time - c.error_window;
        let means = Table::read(&dir.join("metrics.csv"))
            .ok()
            .flatten()
            .and_then(|m| window_means(&m, from - 1e-9 * time.abs().max(1.0)));
        let val = json!({
            "benchmark": "lid-driven cavity, Ghia, Ghia & Shin (1982) J. Comput. Phys. 48:387",
            "reynolds": c.reynolds,
            "resolution": c.resolution,
            "reference_available": u.is_some(),
            "u_rms": u.as_ref().map(|e| e.rms),
            "u_max": u.as_ref().map(|e| e.max),
            "v_rms": v.as_ref().map(|e| e.rms),
            "v_max": v.as_ref().map(|e| e.max),
            "u_rms_mean": means.map(|m| m.0[0].0),
            "u_rms_std": means.map(|m| m.0[0].1),
            "v_rms_mean": means.map(|m| m.0[1].0),
            "v_rms_std": means.map(|m| m.0[1].1),
            "error_window": format!(
                "u/v_rms_mean and _std: over the {} metrics rows at t >= {:.4} s (the last {} s)",
                means.map_or(0, |m| m.1),
                from,
                c.error_window
            ),
            "steady": steady_at.is_some(),
            "steady_time": steady_at,
            "steady_criterion": format!(
                "relative change of kinetic energy < {} over {} s, t >= {} s",
                c.steady_tolerance, c.steady_window, c.steady_min_time
            ),
            "end_time": time,
        });
        write_json(&dir.join("validation.json"), &val)?;
        Ok(val)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> Scene {
        let text = "[scene]\nkind = \"cavity\"\n[cavity]\nsteady_tolerance = 0.01\nsteady_window = 1.0\nsteady_min_time = 2.0\n";
        Scene::parse("t.toml", text, &[]).unwrap()
    }

    #[test]
    fn window_means_of_the_rows_errors() {
        let csv =
            "step,time,u_rms_error,v_rms_error\n0,0.0,0.5,0.4\n10,1.0,0.2,0.1\n20,2.0,0.4,0.3\n";
        let table = |t: &str| Table::parse(t, std::path::Path::new("metrics.csv")).unwrap();
        let ([(um, us), (vm, vs)], n) = window_means(&table(csv), 1.0).unwrap();
        assert_eq!(n, 2);
        assert!((um - 0.3).abs() < 1e-12 && (us - 0.1).abs() < 1e-12);
        assert!((vm - 0.2).abs() < 1e-12 && (vs - 0.1).abs() < 1e-12);
        assert!(window_means(&table(csv), 3.0).is_none());
        let nan = "time,u_rms_error,v_rms_error\n1.0,NaN,NaN\n";
        assert!(window_means(&table(nan), 0.0).is_none());
    }

    #[test]
    fn steady_after_the_window_and_not_before_the_earliest_time() {
        let s = scene();
        // energy settles at 1: changes 0.5 % over the last second at t = 3
        let settled = [(0.0, 0.5), (1.0, 0.9), (2.0, 0.995), (3.0, 1.0)];
        assert_eq!(Cavity.steady(&s, &settled), Some(3.0));
        // the same change, but before steady_min_time
        let early = [(0.0, 0.995), (1.0, 1.0)];
        assert_eq!(Cavity.steady(&s, &early), None);
        // still growing 5 % a second
        let growing = [(0.0, 0.5), (1.0, 0.9), (2.0, 0.95), (3.0, 1.0)];
        assert_eq!(Cavity.steady(&s, &growing), None);
    }
}
