//! The lid-driven cavity against Ghia, Ghia & Shin (1982), J. Comput. Phys. 48:387: centreline
//! velocities at the reference points and on a uniform line (centrelines.csv), their RMS and
//! largest errors, and the steady-state test that may end the run early.

use std::path::Path;

use serde_json::json;

use super::Validation;
use crate::analysis::ghia;
use crate::config::Scene;
use crate::error::Result;
use crate::output::{write_atomic, write_json};
use crate::sph::state::Snapshot;

/// `[scene] kind = "cavity"`.
pub struct Cavity;

impl Validation for Cavity {
    fn resolution(&self, scene: &Scene) -> (&'static str, u64) {
        ("cavity.resolution", scene.cavity.resolution)
    }

    fn reference_speed(&self, scene: &Scene) -> f64 {
        scene.cavity.lid_speed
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
        let reference = ghia::reference();
        let mut csv = String::from("line,coord,velocity,kind\n");
        let mut at_ref = vec![];
        for g in &reference {
            let smp = ghia::sample_line(s, h, c.size, c.lid_speed, g.line, g.coord);
            csv.push_str(&format!(
                "{},{:.4},{:.6},ghia\n",
                smp.line, smp.coord, smp.velocity
            ));
            at_ref.push((g.clone(), smp));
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
