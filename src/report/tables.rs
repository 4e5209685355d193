//! What `analyze` reads of a run directory: its manifest, its CSV tables by column name, its
//! validation.json, and whether a run still holds it. Nothing here recomputes a quantity: the
//! report shows the run's own numbers.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::error::{Error, Result};
use crate::output::lock::RunLock;

pub use crate::output::table::Table;

/// One run directory as `analyze` sees it.
pub struct Run {
    pub dir: PathBuf,
    pub manifest: Value,
    pub metrics: Option<Table>,
    pub vortices: Option<Table>,
    pub profile: Option<Table>,
    pub centrelines: Option<Table>,
    pub validation: Option<Value>,
    /// The process writing it, when a run still holds the directory.
    pub in_progress: Option<String>,
}

fn read_json(path: &Path) -> Result<Option<Value>> {
    match std::fs::read_to_string(path) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .map_err(|e| Error::Refused(format!("{}: not valid JSON ({e})", path.display()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::Refused(format!(
            "{}: cannot read ({e})",
            path.display()
        ))),
    }
}

impl Run {
    /// Reads a run directory; refuses (exit 2) one that is not a run or has no rows yet.
    pub fn load(dir: &Path) -> Result<Run> {
        if !dir.is_dir() {
            return Err(Error::Refused(format!(
                "{}: no such directory; name a run directory (one `he4sph run` wrote)",
                dir.display()
            )));
        }
        let manifest = read_json(&dir.join("manifest.json"))?.ok_or_else(|| {
            Error::Refused(format!(
                "{}: not a run directory (no manifest.json); name a directory `he4sph run` wrote",
                dir.display()
            ))
        })?;
        if manifest.get("scene").and_then(|s| s.get("kind")).is_none() {
            return Err(Error::Refused(format!(
                "{}: manifest.json names no scene; it is not a he4sph run's manifest",
                dir.join("manifest.json").display()
            )));
        }
        let metrics = Table::read(&dir.join("metrics.csv"))?;
        if metrics.as_ref().is_none_or(|m| m.rows.is_empty()) {
            return Err(Error::Refused(format!(
                "{}: no rows in metrics.csv yet; a run writes its first row at step 0 (wait for it, or see the run's log)",
                dir.display()
            )));
        }
        Ok(Run {
            manifest,
            metrics,
            vortices: Table::read(&dir.join("vortices.csv"))?,
            profile: Table::read(&dir.join("profile.csv"))?,
            centrelines: Table::read(&dir.join("centrelines.csv"))?,
            validation: read_json(&dir.join("validation.json"))?,
            in_progress: RunLock::holder(dir),
            dir: dir.to_path_buf(),
        })
    }

    /// The scene's kind: rotating_cylinder, cavity, taylor_green.
    pub fn kind(&self) -> &str {
        self.manifest["scene"]["kind"].as_str().unwrap_or("")
    }

    pub fn name(&self) -> String {
        self.manifest["scene"]["name"]
            .as_str()
            .map(String::from)
            .unwrap_or_else(|| self.dir.display().to_string())
    }

    /// A number of the scene as run, by dotted key (`cylinder.omega`).
    pub fn scene_f64(&self, key: &str) -> Option<f64> {
        let mut v = &self.manifest["scene"];
        for k in key.split('.') {
            v = v.get(k)?;
        }
        v.as_f64()
    }

    /// A number of validation.json, by dotted key.
    pub fn validation_f64(&self, key: &str) -> Option<f64> {
        let mut v = self.validation.as_ref()?;
        for k in key.split('.') {
            v = v.get(k)?;
        }
        v.as_f64()
    }

    pub fn metrics(&self) -> &Table {
        self.metrics.as_ref().expect("checked at load")
    }
}

/// The scene keys whose values differ between runs, as `key=value` labels, one per run (the
/// directory name where none differ).
pub fn differing_labels(runs: &[Run]) -> Vec<String> {
    fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
        match v {
            Value::Object(m) => {
                for (k, x) in m {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&p, x, out);
                }
            }
            other => out.push((prefix.to_string(), other.to_string())),
        }
    }
    let flat: Vec<Vec<(String, String)>> = runs
        .iter()
        .map(|r| {
            let mut out = Vec::new();
            flatten("", &r.manifest["scene"], &mut out);
            // what changes the physics or the numerics: not the names, not the output
            out.retain(|(k, _)| {
                !matches!(k.as_str(), "file" | "name" | "description") && !k.starts_with("output.")
            });
            out
        })
        .collect();
    let differs = |key: &str| {
        let vals: Vec<Option<&String>> = flat
            .iter()
            .map(|f| f.iter().find(|(k, _)| k == key).map(|(_, v)| v))
            .collect();
        vals.windows(2).any(|w| w[0] != w[1])
    };
    runs.iter()
        .zip(&flat)
        .map(|(r, f)| {
            let keys: Vec<String> = f
                .iter()
                .filter(|(k, _)| runs.len() > 1 && differs(k))
                .map(|(k, v)| format!("{k}={}", v.trim_matches('"')))
                .collect();
            if keys.is_empty() {
                r.dir
                    .file_name()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| r.name())
            } else {
                keys.join(", ")
            }
        })
        .collect()
}
