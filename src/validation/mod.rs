//! What a scene kind adds to a run, one file per benchmark behind one trait: its metrics.csv
//! columns, its early stop, the constants its manifest records, and the result files and
//! validation.json it writes at the end. [`of`] is the one place that picks by scene kind, so a new
//! scene kind adds a file here and an arm there.

pub mod cavity_ghia1982;
pub mod rotating_cylinder;
pub mod taylor_green;

use std::path::Path;

use crate::config::{Scene, SceneKind};
use crate::error::Result;
use crate::sph::state::Snapshot;

/// A scene kind as the driver and its observers see it.
pub trait Validation: Sync {
    /// The key and value of the scene's resolution, named when the scene needs more memory than
    /// the machine has.
    fn resolution(&self, scene: &Scene) -> (&'static str, u64);

    /// Rest density the `max_density_error` column is measured against (g/cm³).
    fn rest_density(&self, scene: &Scene) -> f64 {
        scene.fluid.density
    }

    /// Speed that scales the speed colours and the arrows of frames and Rerun (cm/s).
    fn reference_speed(&self, scene: &Scene) -> f64;

    /// Quantum of circulation κ (cm²/s), for scenes with quantised vortices.
    fn kappa(&self, _scene: &Scene) -> Option<f64> {
        None
    }

    /// Columns of metrics.csv after the common ones.
    fn metrics_columns(&self) -> &'static [&'static str] {
        &[]
    }

    /// The values of those columns for the row of `s`, at `step`.
    fn row_values(&self, _scene: &Scene, _s: &Snapshot, _step: u64) -> Vec<f64> {
        vec![]
    }

    /// After each row: the time at which the run has become steady and may stop, given the
    /// (time, kinetic energy) of every row so far.
    fn steady(&self, _scene: &Scene, _history: &[(f64, f64)]) -> Option<f64> {
        None
    }

    /// The manifest's `two_fluid` entry: the derived constants of a two-fluid scene.
    fn two_fluid_constants(&self, _scene: &Scene) -> Option<serde_json::Value> {
        None
    }

    /// Writes the scene's result files and validation.json into `dir` from the final state `s`
    /// at time `time` (s); `steady_at` is when the run stopped as steady, if it did. Returns
    /// validation.json's content.
    fn results(
        &self,
        scene: &Scene,
        s: &Snapshot,
        time: f64,
        dir: &Path,
        steady_at: Option<f64>,
    ) -> Result<serde_json::Value>;
}

/// The validation of a scene kind.
pub fn of(kind: SceneKind) -> &'static dyn Validation {
    match kind {
        SceneKind::Cavity => &cavity_ghia1982::Cavity,
        SceneKind::TaylorGreen => &taylor_green::TaylorGreen,
        SceneKind::RotatingCylinder => &rotating_cylinder::RotatingCylinder,
    }
}
