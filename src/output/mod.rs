//! The run directory: manifest, metrics tables, checkpoints, VTK snapshots and result files, each
//! written so that a final name never holds a half-written file.

pub mod checkpoint;
pub mod frame_meta;
pub mod lock;
pub mod metrics;
pub mod table;
pub mod vtk;

use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use crate::error::{Error, Result};

/// Test hook: with `HE4SPH_FAIL_WRITES_AFTER_BYTES=N` set, every output write after the first N
/// bytes fails with ENOSPC, as a full disk would (for machines where a small tmpfs cannot be
/// mounted).
fn budget() -> Option<&'static AtomicU64> {
    static B: OnceLock<Option<AtomicU64>> = OnceLock::new();
    B.get_or_init(|| {
        std::env::var("HE4SPH_FAIL_WRITES_AFTER_BYTES")
            .ok()
            .and_then(|v| v.parse().ok())
            .map(AtomicU64::new)
    })
    .as_ref()
}

/// `write_all` that honours the injected write budget.
pub fn guarded_write(f: &mut File, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(b) = budget() {
        let n = bytes.len() as u64;
        let ok = b
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |left| {
                left.checked_sub(n)
            })
            .is_ok();
        if !ok {
            return Err(std::io::Error::from_raw_os_error(28));
        }
    }
    f.write_all(bytes)
}

/// The points of an atomic write, in order, at which a checkpoint's fault injection can stop the
/// process (see `checkpoint`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The temporary file holds the first half of the bytes.
    Partial,
    /// The temporary file holds every byte, not yet fsynced.
    Written,
    /// The temporary file is fsynced, not yet renamed.
    Synced,
    /// The file has its final name.
    Renamed,
}

impl Stage {
    pub const ALL: [Stage; 4] = [
        Stage::Partial,
        Stage::Written,
        Stage::Synced,
        Stage::Renamed,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Partial => "partial",
            Stage::Written => "written",
            Stage::Synced => "synced",
            Stage::Renamed => "renamed",
        }
    }
}

/// Refuses (exit 2) an output path `flag PATH` whose directory does not exist, naming both;
/// `hint` ends the message.
pub fn require_parent(flag: &str, path: &Path, hint: &str) -> Result<()> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if parent.is_dir() {
        return Ok(());
    }
    Err(crate::error::Error::Refused(format!(
        "{flag} {}: the directory {} does not exist; {hint}",
        path.display(),
        parent.display()
    )))
}

/// Writes `bytes` to `path` atomically: temporary file in the same directory, fsync, rename. On
/// failure the temporary file is removed and `path` keeps what it held.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_staged(path, bytes, &mut |_| {})
}

/// [`write_atomic`], calling `at` at each [`Stage`] it passes.
pub fn write_atomic_staged(path: &Path, bytes: &[u8], at: &mut dyn FnMut(Stage)) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        let (first, rest) = bytes.split_at(bytes.len() / 2);
        guarded_write(&mut f, first)?;
        at(Stage::Partial);
        guarded_write(&mut f, rest)?;
        at(Stage::Written);
        f.sync_all()?;
        at(Stage::Synced);
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::Io {
            path: path.to_path_buf(),
            source: e,
        });
    }
    std::fs::rename(&tmp, path).map_err(Error::io(path))?;
    at(Stage::Renamed);
    Ok(())
}

/// Writes a value as pretty JSON, atomically.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let mut s = serde_json::to_string_pretty(value).map_err(|e| Error::Other(e.to_string()))?;
    s.push('\n');
    write_atomic(path, s.as_bytes())
}
