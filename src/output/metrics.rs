//! metrics.csv (the simulation's numbers, deterministic for a given scene, seed and backend) and
//! timing.csv (wall-clock measurements), one row per output interval each, flushed row by row.

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

use super::{guarded_write, write_atomic};
use crate::error::{Error, Result};

/// Column names of metrics.csv, in order.
pub const METRICS_COLUMNS: &[&str] = &[
    "step",
    "time",
    "dt",
    "kinetic_energy",
    "max_speed",
    "max_density_error",
];

/// Column names of timing.csv, in order.
pub const TIMING_COLUMNS: &[&str] = &["step", "wall_seconds", "particle_steps_per_second"];

/// One row of metrics.csv.
#[derive(Clone, Debug, Default)]
pub struct Row {
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    pub kinetic_energy: f64,
    pub max_speed: f64,
    pub max_density_error: f64,
    /// Scene-specific columns after the common ones (see `run::metrics_columns`).
    pub extra: Vec<f64>,
}

impl Row {
    pub fn line(&self) -> String {
        let mut s = format!(
            "{},{:.9e},{:.6e},{:.9e},{:.6e},{:.6e}",
            self.step,
            self.time,
            self.dt,
            self.kinetic_energy,
            self.max_speed,
            self.max_density_error
        );
        for v in &self.extra {
            s.push_str(&format!(",{v:.9e}"));
        }
        s.push('\n');
        s
    }
}

/// Appends rows to a CSV table; a row is either written whole or the file is cut back to the
/// last whole row.
pub struct CsvWriter {
    path: PathBuf,
    file: File,
    len: u64,
    /// Data rows in the file.
    pub rows: u64,
}

impl CsvWriter {
    /// A new table with its header.
    pub fn create(path: &Path, columns: &[&str]) -> Result<Self> {
        write_atomic(path, format!("{}\n", columns.join(",")).as_bytes())?;
        Self::open(path, 0)
    }

    /// Whether the table at `path` can be resumed at `rows` rows: its header is `columns` and it
    /// holds at least `rows` data rows. Reads only; the refusal names the file and both counts.
    pub fn check_resume(path: &Path, columns: &[&str], rows: u64) -> Result<()> {
        let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
        Self::kept(path, &text, columns, rows).map(|_| ())
    }

    /// The header and the first `rows` data rows of `text`, or why the table cannot be resumed.
    fn kept<'a>(
        path: &Path,
        text: &'a str,
        columns: &[&str],
        rows: u64,
    ) -> Result<(&'a str, Vec<&'a str>)> {
        let mut lines = text.lines();
        let header = lines.next().unwrap_or_default();
        if header != columns.join(",") {
            return Err(Error::Refused(format!(
                "{}: header `{header}` is not what this version writes",
                path.display()
            )));
        }
        // a last line without its newline was cut by a crash mid-write: not a row
        let mut kept: Vec<&str> = lines.collect();
        if !text.ends_with('\n') && !kept.is_empty() {
            kept.pop();
        }
        kept.truncate(rows as usize);
        if (kept.len() as u64) < rows {
            return Err(Error::Refused(format!(
                "{}: holds {} rows, the checkpoint expects {rows}",
                path.display(),
                kept.len()
            )));
        }
        Ok((header, kept))
    }

    /// An existing table cut back to its header and first `rows` data rows (resume).
    pub fn resume(path: &Path, columns: &[&str], rows: u64) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
        let (header, kept) = Self::kept(path, &text, columns, rows)?;
        let mut out = String::from(header);
        out.push('\n');
        for l in kept {
            out.push_str(l);
            out.push('\n');
        }
        write_atomic(path, out.as_bytes())?;
        Self::open(path, rows)
    }

    fn open(path: &Path, rows: u64) -> Result<Self> {
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(Error::io(path))?;
        let len = file.metadata().map_err(Error::io(path))?.len();
        Ok(CsvWriter {
            path: path.to_path_buf(),
            file,
            len,
            rows,
        })
    }

    /// Appends one line or several (each ending in a newline), whole or not at all.
    pub fn write_line(&mut self, line: &str) -> Result<()> {
        match guarded_write(&mut self.file, line.as_bytes()) {
            Ok(()) => {
                self.len += line.len() as u64;
                self.rows += line.bytes().filter(|&b| b == b'\n').count() as u64;
                Ok(())
            }
            Err(e) => {
                let _ = self.file.set_len(self.len);
                Err(Error::Io {
                    path: self.path.clone(),
                    source: e,
                })
            }
        }
    }
}
