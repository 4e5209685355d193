//! Periodic Taylor–Green vortices: the kinetic energy decays as exp(−16π²νt/L²); the decay rate
//! fitted to metrics.csv against the analytic one.

use std::path::Path;

use serde_json::json;

use super::Validation;
use crate::analysis::fit::linear_fit;
use crate::config::Scene;
use crate::error::{Error, Result};
use crate::output::write_json;
use crate::scenes;
use crate::sph::state::Snapshot;

/// `[scene] kind = "taylor_green"`.
pub struct TaylorGreen;

impl Validation for TaylorGreen {
    fn resolution(&self, scene: &Scene) -> (&'static str, u64) {
        ("taylor_green.resolution", scene.taylor_green.resolution)
    }

    fn reference_speed(&self, scene: &Scene) -> f64 {
        scene.taylor_green.speed
    }

    /// Fits the kinetic-energy decay rate to the rows of metrics.csv from `fit_start` on (every
    /// session's rows, as written) and writes validation.json.
    fn results(
        &self,
        scene: &Scene,
        _s: &Snapshot,
        _time: f64,
        dir: &Path,
        _steady_at: Option<f64>,
    ) -> Result<serde_json::Value> {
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
}
