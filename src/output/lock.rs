//! One writer per run directory: an exclusive lock on `DIR/he4sph.lock`, taken by every command
//! that writes into the directory (`run`, `resume`, `render`, `video`, and `sweep` on its sweep
//! directory) before it writes anything, and held until it ends. The lock is the operating
//! system's (`flock`, through `File::try_lock`): it goes with the process, so a run that crashed
//! or was killed never leaves a stale lock. The file holds the holder's process id and command
//! line while it is held, so that a second writer can name it; it is emptied on release.
//!
//! The lock file lives inside the run directory and is never removed while the directory exists:
//! `run --force` clears everything else, under the lock, so that two processes clearing and
//! creating the same directory always lock the same file.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Name of the lock file in a run directory.
pub const LOCK_FILE: &str = "he4sph.lock";

/// The held lock of a run directory; dropping it releases the lock.
#[derive(Debug)]
pub struct RunLock {
    file: Option<File>,
    path: PathBuf,
    dir: PathBuf,
    /// Whether this process created the directory (so that giving up may remove it).
    created: bool,
}

/// What the lock file says about its holder, for the message of a refused writer.
fn describe_holder(text: &str) -> String {
    let mut lines = text.lines();
    match lines.next().map(str::trim).filter(|l| !l.is_empty()) {
        Some(pid) => {
            let command = lines.next().map(str::trim).unwrap_or("");
            if command.is_empty() {
                format!("process {pid}")
            } else {
                format!("process {pid} (`{command}`)")
            }
        }
        None => "another process (which has not yet written its id)".into(),
    }
}

fn busy(dir: &Path, holder: &str) -> Error {
    Error::Refused(format!(
        "{} is being written by {holder}; wait until it ends (or stop it), then retry",
        dir.display()
    ))
}

/// The command line of this process, as the lock file records it.
fn command_line() -> String {
    let args: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let mut s = args.join(" ");
    s.retain(|c| c != '\n');
    s
}

impl RunLock {
    /// Locks the existing directory `dir`, creating its lock file if needed; a directory locked
    /// by another process is refused (exit 2) with that process's id and command.
    pub fn acquire(dir: &Path) -> Result<RunLock> {
        Self::acquire_inner(dir, false)
    }

    fn acquire_inner(dir: &Path, created: bool) -> Result<RunLock> {
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(Error::io(&path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                return Err(busy(dir, &describe_holder(&text)));
            }
            Err(TryLockError::Error(e)) if e.kind() == ErrorKind::Unsupported => {
                eprintln!(
                    "warning: cannot lock {} ({e}); nothing stops a second writer of this directory",
                    path.display()
                );
            }
            Err(TryLockError::Error(e)) => return Err(Error::io(&path)(e)),
        }
        file.set_len(0).map_err(Error::io(&path))?;
        writeln!(file, "{}\n{}", std::process::id(), command_line()).map_err(Error::io(&path))?;
        Ok(RunLock {
            file: Some(file),
            path,
            dir: dir.to_path_buf(),
            created,
        })
    }

    /// The holder of `dir`'s lock, when another process holds it; writes nothing (a missing lock
    /// file is not created).
    pub fn holder(dir: &Path) -> Option<String> {
        let mut file = File::open(dir.join(LOCK_FILE)).ok()?;
        match file.try_lock() {
            Err(TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                Some(describe_holder(&text))
            }
            _ => None,
        }
    }

    /// Refuses (exit 2) when another process holds `dir`'s lock; writes nothing.
    pub fn refuse_if_held(dir: &Path) -> Result<()> {
        match Self::holder(dir) {
            Some(h) => Err(busy(dir, &h)),
            None => Ok(()),
        }
    }

    /// Removes everything in the directory but the lock file (`--force`), under the lock.
    pub fn clear(&self) -> Result<()> {
        let rd = std::fs::read_dir(&self.dir).map_err(Error::io(&self.dir))?;
        for e in rd {
            let e = e.map_err(Error::io(&self.dir))?;
            if e.file_name() == LOCK_FILE {
                continue;
            }
            let p = e.path();
            let is_dir = e.file_type().map(|t| t.is_dir()).unwrap_or(false);
            let r = if is_dir {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            r.map_err(Error::io(&p))?;
        }
        Ok(())
    }

    /// Gives up before anything else was written: a directory this process created is removed
    /// with its lock file; otherwise the lock is only released.
    pub fn abandon(mut self) {
        if self.created {
            self.file = None;
            let _ = std::fs::remove_file(&self.path);
            let _ = std::fs::remove_dir(&self.dir);
        }
    }
}

impl Drop for RunLock {
    /// Empties the lock file and releases the lock (closing the file does).
    fn drop(&mut self) {
        if let Some(f) = self.file.take() {
            let _ = f.set_len(0);
        }
    }
}

/// Files and folders that he4sph writes at the top of a run directory (the `run` and `resume`
/// outputs, `render`'s frames, `analyze`'s default report).
pub const RUN_ENTRIES: &[&str] = &[
    LOCK_FILE,
    "scene.toml",
    "manifest.json",
    "metrics.csv",
    "timing.csv",
    "vortices.csv",
    "validation.json",
    "profile.csv",
    "centrelines.csv",
    "particles.pvd",
    "checkpoints",
    "frames",
    "vtk",
    "report",
];

/// Files whose presence marks a directory as one of he4sph's: a run, a sweep or a calibration.
const MARKERS: &[&str] = &[
    "scene.toml",
    "manifest.json",
    "sweep.csv",
    "calibration.json",
];

/// Whether `name` (a top-level entry of a he4sph directory) is one that he4sph writes: a run's
/// own entries, `video`'s default `FIELD.mp4`, a sweep's `sweep.csv` and `pointNNN/`, a
/// calibration's `calibration.{json,csv}` and `c_omega_K/`, and the temporary files of an
/// interrupted atomic write.
fn is_own_entry(name: &str) -> bool {
    let numbered = |prefix: &str| {
        name.strip_prefix(prefix)
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    };
    RUN_ENTRIES.contains(&name)
        || matches!(name, "sweep.csv" | "calibration.json" | "calibration.csv")
        || numbered("point")
        || numbered("c_omega_")
        || name.ends_with(".mp4")
        || name.ends_with(".tmp")
}

/// Whether `dir` is a directory of he4sph's own: it holds a marker file (or a sweep's or a
/// calibration's sub-run that does), and nothing at its top level that he4sph does not write.
/// A directory that holds nothing but a lock file counts as one (a run stopped before it wrote).
fn is_he4sph_dir(dir: &Path) -> bool {
    foreign_entries(dir).is_some_and(|f| f.is_empty())
}

/// The top-level entries of `dir` that he4sph did not write (empty when every entry is its
/// own), or None when `dir` cannot be read or holds no run, sweep or calibration at all.
fn foreign_entries(dir: &Path) -> Option<Vec<String>> {
    let mut foreign = vec![];
    let mut marked = false;
    let mut entries = 0;
    for e in std::fs::read_dir(dir).ok()? {
        let e = e.ok()?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name == LOCK_FILE {
            continue;
        }
        entries += 1;
        let sub_run = (name.starts_with("point") || name.starts_with("c_omega_"))
            && e.file_type().is_ok_and(|t| t.is_dir());
        // a sweep's or calibration's sub-run is read once, recursively
        let sub_ok = sub_run && is_he4sph_dir(&e.path());
        marked |= MARKERS.contains(&name.as_str()) || sub_ok;
        if !is_own_entry(&name) || (sub_run && !sub_ok) {
            foreign.push(name);
        }
    }
    if !marked && entries > 0 && foreign.is_empty() {
        return None;
    }
    foreign.sort();
    Some(foreign)
}

/// Refuses (exit 2) to clear `dir` for `--force` unless it is a he4sph run, sweep or calibration
/// directory holding only what he4sph writes: `--force` never deletes a user's file. Writes
/// nothing.
pub fn check_clearable(dir: &Path) -> Result<()> {
    match foreign_entries(dir) {
        Some(f) if f.is_empty() => Ok(()),
        Some(f) => {
            let shown: Vec<&str> = f.iter().take(5).map(String::as_str).collect();
            Err(Error::Refused(format!(
                "output directory {} holds {} that he4sph did not write ({}{}); --force removes only a he4sph run, sweep or calibration, so move them away or choose another -o",
                dir.display(),
                if f.len() == 1 { "a file".to_string() } else { format!("{} files", f.len()) },
                shown.join(", "),
                if f.len() > 5 { ", ..." } else { "" }
            )))
        }
        None => Err(Error::Refused(format!(
            "output directory {} is not a he4sph run (no scene.toml or manifest.json); --force removes only a he4sph run, sweep or calibration, so choose another -o",
            dir.display()
        ))),
    }
}

/// `path` made absolute through its nearest existing ancestor (canonical), with the missing
/// rest appended as given.
fn absolute(path: &Path) -> Option<PathBuf> {
    let path = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().ok()?.join(path)
    };
    let mut rest = vec![];
    let mut at = path.as_path();
    loop {
        if let Ok(c) = std::fs::canonicalize(at) {
            return Some(rest.iter().rev().fold(c, |p, r| p.join(r)));
        }
        rest.push(at.file_name()?.to_os_string());
        at = at.parent()?;
    }
}

/// Whether `dir` is a run directory: its manifest, or its scene copy beside its lock file (a
/// folder of scene files is not one).
fn is_run(dir: &Path) -> bool {
    dir.join("manifest.json").is_file()
        || (dir.join("scene.toml").is_file() && dir.join(LOCK_FILE).is_file())
}

/// The run directory that `path` (a file or folder to be written) lies in, if any, canonical:
/// the nearest folder above it that holds a run's manifest, or its scene copy and lock; with the
/// path's place under it.
fn place_in_run(path: &Path) -> Option<(PathBuf, PathBuf)> {
    let full = absolute(path)?;
    let run = full
        .parent()?
        .ancestors()
        .find(|a| is_run(a))?
        .to_path_buf();
    let rel = full.strip_prefix(&run).ok()?.to_path_buf();
    Some((run, rel))
}

/// Refuses (exit 2) an output path `path` of flag `flag` that lands on one of a run's own files
/// (its tables, manifest, scene, lock, checkpoints, frames or VTK snapshots), unless its first
/// component under the run is in `allowed` (the command's own output there); returns the run it
/// lands in. Writes nothing.
pub fn refuse_run_file(flag: &str, path: &Path, allowed: &[&str]) -> Result<Option<PathBuf>> {
    let Some((run, rel)) = place_in_run(path) else {
        return Ok(None);
    };
    let first = rel
        .components()
        .next()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .unwrap_or_default();
    if RUN_ENTRIES.contains(&first.as_str()) && !allowed.contains(&first.as_str()) {
        return Err(Error::Refused(format!(
            "{flag} {}: lands on the run's own `{}` in {}; write it elsewhere (a run's tables, checkpoints and frames are written by its run alone)",
            path.display(),
            rel.display(),
            run.display()
        )));
    }
    Ok(Some(run))
}

/// For a command writing the output paths `outputs` (each with its flag): refuses any that lands
/// on a run's own files ([`refuse_run_file`]), then locks each run directory among them once,
/// other than `held` (a run this command already locked), so that no run is written by two
/// processes at once.
pub fn lock_outputs(
    outputs: &[(&str, &Path)],
    allowed: &[&str],
    held: Option<&Path>,
) -> Result<Vec<RunLock>> {
    let mut runs = vec![];
    for (flag, p) in outputs {
        runs.extend(refuse_run_file(flag, p, allowed)?);
    }
    let held = held.and_then(|h| std::fs::canonicalize(h).ok());
    runs.retain(|r| Some(r) != held.as_ref());
    runs.sort();
    runs.dedup();
    runs.iter().map(|r| RunLock::acquire(r)).collect()
}

/// Creates the run directory `dir` and locks it. An existing directory is refused without
/// `force` (or while another process writes it); with `force` it is locked and emptied, so a
/// directory in use is never cleared, and only when it is a he4sph directory holding only what
/// he4sph writes ([`check_clearable`]). The parent must exist: a missing one is refused (exit 2)
/// before anything is written, naming it.
pub fn create_run_dir(dir: &Path, force: bool) -> Result<RunLock> {
    // at most twice: a directory created by another process between the two checks is then
    // handled as an existing one
    for _ in 0..2 {
        match std::fs::metadata(dir) {
            Ok(m) => {
                if !m.is_dir() {
                    return Err(Error::Refused(format!(
                        "output directory {} exists and is not a directory; choose another -o",
                        dir.display()
                    )));
                }
                RunLock::refuse_if_held(dir)?;
                if !force {
                    return Err(Error::Refused(format!(
                        "output directory {} already exists; pass --force to overwrite it or -o to choose another",
                        dir.display()
                    )));
                }
                check_clearable(dir)?;
                let lock = RunLock::acquire(dir)?;
                lock.clear()?;
                return Ok(lock);
            }
            Err(e) if matches!(e.kind(), ErrorKind::NotFound | ErrorKind::NotADirectory) => {
                let parent = dir
                    .parent()
                    .filter(|p| !p.as_os_str().is_empty())
                    .unwrap_or(Path::new("."));
                if !parent.is_dir() {
                    let what = if parent.exists() {
                        "is not a directory"
                    } else {
                        "does not exist"
                    };
                    return Err(Error::Refused(format!(
                        "output directory {}: its parent {} {what}; create it first or choose another -o",
                        dir.display(),
                        parent.display()
                    )));
                }
                match std::fs::create_dir(dir) {
                    Ok(()) => return RunLock::acquire_inner(dir, true),
                    Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
                    Err(e) => return Err(Error::io(dir)(e)),
                }
            }
            Err(e) => return Err(Error::io(dir)(e)),
        }
    }
    Err(Error::Refused(format!(
        "output directory {} appeared and disappeared while it was being created; retry",
        dir.display()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Locks are per open file: a second acquire, even from this process, is refused and names
    /// the holder; the lock file is emptied on release and the lock is free again.
    #[test]
    fn second_writer_is_refused_and_release_frees_it() {
        let d = tempfile::tempdir().unwrap();
        let first = RunLock::acquire(d.path()).unwrap();
        let text = std::fs::read_to_string(d.path().join(LOCK_FILE)).unwrap();
        assert!(
            text.starts_with(&format!("{}\n", std::process::id())),
            "{text}"
        );
        let e = RunLock::acquire(d.path()).unwrap_err().to_string();
        assert!(
            e.contains(&format!("process {}", std::process::id())),
            "{e}"
        );
        assert!(e.contains(&d.path().display().to_string()), "{e}");
        assert!(RunLock::holder(d.path()).is_some());
        drop(first);
        assert_eq!(std::fs::read(d.path().join(LOCK_FILE)).unwrap(), b"");
        assert!(RunLock::holder(d.path()).is_none());
        drop(RunLock::acquire(d.path()).unwrap());
    }

    #[test]
    fn force_clears_all_but_the_lock_and_refuses_a_held_directory() {
        let d = tempfile::tempdir().unwrap();
        let run = d.path().join("run");
        let lock = create_run_dir(&run, false).unwrap();
        std::fs::create_dir(run.join("frames")).unwrap();
        std::fs::write(run.join("frames/a"), "a").unwrap();
        std::fs::write(run.join("scene.toml"), "b").unwrap();
        // held: refused with and without force, nothing removed
        assert!(create_run_dir(&run, true).is_err());
        assert!(create_run_dir(&run, false)
            .unwrap_err()
            .to_string()
            .contains("being written"));
        assert!(run.join("frames/a").exists());
        drop(lock);
        assert!(create_run_dir(&run, false)
            .unwrap_err()
            .to_string()
            .contains("--force"));
        let lock = create_run_dir(&run, true).unwrap();
        let names: Vec<_> = std::fs::read_dir(&run)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, [LOCK_FILE]);
        lock.abandon();
        assert!(run.exists(), "abandon keeps a directory it did not create");
        // a directory with a file he4sph did not write, or no run at all, is never cleared
        std::fs::write(run.join("scene.toml"), "s").unwrap();
        std::fs::write(run.join("thesis.tex"), "t").unwrap();
        let e = create_run_dir(&run, true).unwrap_err().to_string();
        assert!(
            e.contains("thesis.tex") && e.contains("did not write"),
            "{e}"
        );
        assert!(run.join("thesis.tex").exists() && run.join("scene.toml").exists());
        std::fs::remove_file(run.join("scene.toml")).unwrap();
        std::fs::create_dir(run.join("frames")).unwrap();
        std::fs::remove_file(run.join("thesis.tex")).unwrap();
        let e = create_run_dir(&run, true).unwrap_err().to_string();
        assert!(e.contains("not a he4sph run"), "{e}");
        assert!(run.join("frames").is_dir());
        let fresh = d.path().join("fresh");
        create_run_dir(&fresh, false).unwrap().abandon();
        assert!(!fresh.exists(), "abandon removes a directory it created");
        let e = create_run_dir(&d.path().join("no/such/run"), false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no/such") && e.contains("does not exist"), "{e}");
        assert!(!d.path().join("no").exists());
    }
}
