//! `he4sph run SCENE --from RUN_DIR`: a new run that starts from another run's newest valid
//! checkpoint instead of its scene's initial state, with its own scene: a lever changed on a
//! plateau, a longer anneal, the same state in the other precision. The new run directory holds
//! the source's tables up to that checkpoint and continues them, so its figures read the whole
//! history; its manifest names the source (`branched_from`). The source is only read.
//!
//! What must agree, refused (exit 2) before anything is written: the scene kind, the particle
//! count, vortex dynamics on or off (the checkpoint holds the vortex state or not), and the
//! tables' columns; the new end time (or step limit) must lie past the checkpoint. The precision
//! may differ: the state is re-encoded ([`checkpoint::recode`]).

use std::path::{Path, PathBuf};

use super::driver::Carried;
use super::{metrics_columns, resumable_checkpoint, run_scene_file, TIMING_COLUMNS};
use crate::config::Scene;
use crate::error::{Error, Result};
use crate::output::checkpoint;
use crate::output::metrics::CsvWriter;
use crate::scenes;

/// The source of a branch, read and checked; nothing written yet.
pub struct Branch {
    /// The source run directory, as given.
    pub source: PathBuf,
    /// The checkpoint taken.
    pub checkpoint: PathBuf,
    /// Its header, in the branch's precision and under the branch's scene name.
    pub header: checkpoint::Header,
    /// Its payload, re-encoded to the branch's precision.
    pub payload: Vec<u8>,
    pub source_precision: String,
    pub recoded: bool,
    /// The source's manifest: what its sessions spent, carried as `resume` carries it.
    before: serde_json::Value,
}

impl Branch {
    /// Reads the newest valid checkpoint of `source` for a run of `scene` into `out`; refuses
    /// what cannot continue there.
    pub fn read(source: &Path, scene: &Scene, out: &Path) -> Result<Branch> {
        let refuse = |why: String| {
            Err(Error::Refused(format!(
                "--from {}: {why}",
                source.display()
            )))
        };
        let src_scene_path = run_scene_file(source)?;
        if lies_within(out, source) {
            return refuse(format!(
                "the branch's directory {} is or lies inside its source, which a branch only reads; give another `--out`",
                out.display()
            ));
        }
        let src = Scene::load(&src_scene_path, &[])?;
        if src.kind != scene.kind {
            return refuse(format!(
                "the source is a `{}` scene, this one a `{}`: a branch keeps the scene kind",
                kind_name(src.kind),
                kind_name(scene.kind)
            ));
        }
        let (n_src, n) = (scenes::particle_count(&src), scenes::particle_count(scene));
        if n_src != n {
            return refuse(format!(
                "the source holds {n_src} particles, this scene {n}: a branch keeps the geometry and resolution"
            ));
        }
        if src.vortex.enabled != scene.vortex.enabled {
            return refuse(format!(
                "the source has vortex dynamics {}, this scene {} (`vortex.enabled`): the checkpoint {} a vortex state",
                on_off(src.vortex.enabled),
                on_off(scene.vortex.enabled),
                if src.vortex.enabled { "holds" } else { "holds no" }
            ));
        }
        let columns = metrics_columns(&src);
        if columns != metrics_columns(scene) {
            return refuse(
                "the source's metrics.csv has other columns than this scene writes".into(),
            );
        }
        let (path, mut header, payload) = resumable_checkpoint(source, &src, &columns)?;
        if scene.run.end_time <= header.time * (1.0 + 1e-12) {
            return refuse(format!(
                "its checkpoint {} is at t = {:.6e} s, and this scene ends at `run.end_time` = {} s; give a later --until",
                path.display(),
                header.time,
                scene.run.end_time
            ));
        }
        if scene.run.max_steps != 0 && scene.run.max_steps <= header.step {
            return refuse(format!(
                "its checkpoint {} is at step {}, and this scene stops at `run.max_steps` = {}; --steps is the total step count, so give more",
                path.display(),
                header.step,
                scene.run.max_steps
            ));
        }
        let to = super::precision_name(scene);
        let source_precision = header.precision.clone();
        let payload = checkpoint::recode(&header, &payload, to)
            .map_err(|e| Error::Refused(format!("{}: {e}", path.display())))?;
        let recoded = source_precision != to;
        header.precision = to.into();
        header.scene_name = scene.name.clone();
        header.seed = scene.seed;
        let before = std::fs::read_to_string(source.join("manifest.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .unwrap_or_default();
        Ok(Branch {
            source: source.to_path_buf(),
            checkpoint: path,
            header,
            payload,
            source_precision,
            recoded,
            before,
        })
    }

    /// The source's tables up to the checkpoint's rows, copied into `dir` and open to continue.
    pub fn tables(
        &self,
        dir: &Path,
        scene: &Scene,
        columns: &[&str],
    ) -> Result<(CsvWriter, CsvWriter, Option<CsvWriter>)> {
        let h = &self.header;
        let open = |name: &str, cols: &[&str], rows: u64| -> Result<CsvWriter> {
            let (from, to) = (self.source.join(name), dir.join(name));
            std::fs::copy(&from, &to).map_err(Error::io(&from))?;
            CsvWriter::resume(&to, cols, rows)
        };
        let metrics = open("metrics.csv", columns, h.metrics_rows)?;
        let timing = open("timing.csv", TIMING_COLUMNS, h.timing_rows)?;
        let vortices = if scene.vortex.enabled {
            Some(open(
                "vortices.csv",
                crate::vortex::report::TABLE_COLUMNS,
                h.vortex_rows,
            )?)
        } else {
            None
        };
        Ok((metrics, timing, vortices))
    }

    /// The driver's state at the checkpoint, with the source's spent time, so that the branch's
    /// cost per step reads as a resumed run's does.
    pub fn carried(&self) -> Carried {
        let h = &self.header;
        let b = &self.before;
        Carried {
            next_output: h.next_output,
            last_row_step: h.last_row_step,
            history: h.history.clone(),
            events_mark: h.vortex_row.clone(),
            wall_before: b["wall_seconds"].as_f64().unwrap_or(0.0),
            stages_before: b["stage_seconds"].as_object().cloned().unwrap_or_default(),
            setup_before: b["setup_seconds"].as_f64().unwrap_or(0.0),
            origin: Some(self.origin()),
        }
    }

    /// `branched_from` in the manifest.
    fn origin(&self) -> serde_json::Value {
        let h = &self.header;
        serde_json::json!({
            "run": self.source.display().to_string(),
            "checkpoint": self.checkpoint.file_name().map(|f| f.to_string_lossy().into_owned()),
            "step": h.step,
            "time": h.time,
            "precision": self.source_precision,
            "source_scene": self.before.get("scene").and_then(|s| s.get("name")).cloned(),
        })
    }
}

/// Whether `path` (which need not exist yet) is `dir` or lies inside it, judged from the nearest
/// existing ancestor of `path` with links resolved.
fn lies_within(path: &Path, dir: &Path) -> bool {
    let Ok(dir) = dir.canonicalize() else {
        return false;
    };
    let path = match std::env::current_dir() {
        Ok(cwd) if path.is_relative() => cwd.join(path),
        _ => path.to_path_buf(),
    };
    path.ancestors()
        .find_map(|a| a.canonicalize().ok())
        .is_some_and(|a| a.starts_with(&dir))
}

fn kind_name(k: crate::config::SceneKind) -> String {
    serde_json::to_value(k)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_else(|| format!("{k:?}"))
}

fn on_off(b: bool) -> &'static str {
    if b {
        "on"
    } else {
        "off"
    }
}
