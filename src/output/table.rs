//! The CSV tables of a run directory (metrics.csv, vortices.csv, profile.csv, centrelines.csv)
//! read back by column name: for `analyze` and for a validation that reads its own rows.

use std::path::Path;

use crate::error::{Error, Result};

/// A CSV table with a header row; cells that are not numbers read as NaN.
#[derive(Clone, Debug, Default)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// The cells as written, for columns that hold names.
    pub cells: Vec<Vec<String>>,
}

impl Table {
    /// Reads `path`; `Ok(None)` when it does not exist. A table whose rows do not match its
    /// header is refused, naming the file and the line.
    pub fn read(path: &Path) -> Result<Option<Table>> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => {
                return Err(Error::Refused(format!(
                    "{}: cannot read the table ({e})",
                    path.display()
                )))
            }
        };
        Table::parse(&text, path).map(Some)
    }

    /// The table in `text`, read from `path` (named in errors).
    pub fn parse(text: &str, path: &Path) -> Result<Table> {
        let mut lines = text.lines();
        let Some(header) = lines.next() else {
            return Ok(Table::default());
        };
        let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
        let mut rows = Vec::new();
        let mut cells = Vec::new();
        for (k, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let row: Vec<f64> = line
                .split(',')
                .map(|v| v.trim().parse().unwrap_or(f64::NAN))
                .collect();
            if row.len() != columns.len() {
                // a run being written may hold a last line cut short: keep what is whole
                if k + 2 == text.lines().count() && !text.ends_with('\n') {
                    break;
                }
                return Err(Error::Refused(format!(
                    "{}: line {} has {} fields, the header {}; the table is damaged",
                    path.display(),
                    k + 2,
                    row.len(),
                    columns.len()
                )));
            }
            rows.push(row);
            cells.push(line.split(',').map(|v| v.trim().to_string()).collect());
        }
        Ok(Table {
            columns,
            rows,
            cells,
        })
    }

    pub fn has(&self, name: &str) -> bool {
        self.columns.iter().any(|c| c == name)
    }

    /// A column's values (empty when there is no such column).
    pub fn col(&self, name: &str) -> Vec<f64> {
        match self.columns.iter().position(|c| c == name) {
            Some(i) => self.rows.iter().map(|r| r[i]).collect(),
            None => Vec::new(),
        }
    }

    /// A column's cells as written.
    pub fn text(&self, name: &str) -> Vec<&str> {
        match self.columns.iter().position(|c| c == name) {
            Some(i) => self.cells.iter().map(|r| r[i].as_str()).collect(),
            None => Vec::new(),
        }
    }

    /// Pairs of two columns, rows where both are finite.
    pub fn xy(&self, x: &str, y: &str) -> Vec<(f64, f64)> {
        self.col(x)
            .into_iter()
            .zip(self.col(y))
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .collect()
    }

    /// The last row's value of a column.
    pub fn last(&self, name: &str) -> Option<f64> {
        self.col(name).last().copied().filter(|v| v.is_finite())
    }
}
