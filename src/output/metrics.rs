//! metrics.csv: one row per output interval, flushed as it is written.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Column names of metrics.csv, in order.
pub const COLUMNS: &[&str] = &[
    "step",
    "time",
    "dt",
    "kinetic_energy",
    "max_speed",
    "max_density_error",
    "wall_seconds",
    "particle_steps_per_second",
];

/// One row of metrics.csv.
#[derive(Clone, Debug, Default)]
pub struct Row {
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    pub kinetic_energy: f64,
    pub max_speed: f64,
    pub max_density_error: f64,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
}

/// Appends rows to metrics.csv.
pub struct MetricsWriter {
    path: PathBuf,
    file: File,
}

impl MetricsWriter {
    pub fn create(path: &Path) -> Result<Self> {
        let mut file = File::create(path).map_err(Error::io(path))?;
        writeln!(file, "{}", COLUMNS.join(",")).map_err(Error::io(path))?;
        Ok(MetricsWriter {
            path: path.to_path_buf(),
            file,
        })
    }

    pub fn write(&mut self, r: &Row) -> Result<()> {
        let line = format!(
            "{},{:.9e},{:.6e},{:.9e},{:.6e},{:.6e},{:.3},{:.4e}\n",
            r.step,
            r.time,
            r.dt,
            r.kinetic_energy,
            r.max_speed,
            r.max_density_error,
            r.wall_seconds,
            r.particle_steps_per_second
        );
        self.file
            .write_all(line.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(Error::io(&self.path))
    }
}
