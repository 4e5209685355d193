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
    /// Fields kept of each line: a table an earlier version began, whose header is a prefix of
    /// this version's columns, goes on with its own columns (None: every field).
    width: Option<usize>,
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
        if Self::width(header, columns).is_none() {
            return Err(Error::Refused(format!(
                "{}: header `{header}` is neither what this version writes nor the start of it (`{}`)",
                path.display(),
                columns.join(",")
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

    /// How many of `columns` a table with `header` goes on with: all when the header is
    /// `columns`, the first k when it is their first k (the table of an earlier version, which
    /// appended columns since); None otherwise.
    fn width(header: &str, columns: &[&str]) -> Option<usize> {
        let have: Vec<&str> = header.split(',').collect();
        (!header.is_empty() && have.len() <= columns.len() && have[..] == columns[..have.len()])
            .then_some(have.len())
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
        let mut w = Self::open(path, rows)?;
        w.width = Self::width(header, columns).filter(|&k| k < columns.len());
        Ok(w)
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
            width: None,
        })
    }

    /// Appends one line or several (each ending in a newline), whole or not at all.
    pub fn write_line(&mut self, line: &str) -> Result<()> {
        let cut;
        let line = match self.width {
            Some(k) => {
                cut = line
                    .lines()
                    .map(|l| l.split(',').take(k).collect::<Vec<_>>().join(",") + "\n")
                    .collect::<String>();
                cut.as_str()
            }
            None => line,
        };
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

#[cfg(test)]
mod tests {
    use super::CsvWriter;

    /// A table an earlier version wrote with fewer columns resumes with its own columns; one
    /// whose header is not a start of this version's is refused and left as it was.
    #[test]
    fn an_older_table_goes_on_with_its_columns() {
        let dir = std::env::temp_dir().join(format!("he4sph-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("metrics.csv");
        std::fs::write(&p, "a,b\n1,2\n3,4\n5,").unwrap();
        let mut w = CsvWriter::resume(&p, &["a", "b", "c"], 2).unwrap();
        w.write_line("7,8,9\n10,11,12\n").unwrap();
        assert_eq!(w.rows, 4);
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "a,b\n1,2\n3,4\n7,8\n10,11\n"
        );
        std::fs::write(&p, "a,x\n1,2\n").unwrap();
        assert!(CsvWriter::check_resume(&p, &["a", "b", "c"], 1).is_err());
        assert!(CsvWriter::resume(&p, &["a", "b", "c"], 1).is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "a,x\n1,2\n");
        // the same header: every field
        std::fs::write(&p, "a,b,c\n1,2,3\n").unwrap();
        let mut w = CsvWriter::resume(&p, &["a", "b", "c"], 1).unwrap();
        w.write_line("4,5,6\n").unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "a,b,c\n1,2,3\n4,5,6\n"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
