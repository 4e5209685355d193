//! Checkpoints: the full solver state, bit-exact, in a versioned file with a SHA-256 trailer,
//! written atomically (temporary file, fsync, rename) into `checkpoints/`, the newest K kept.
//!
//! Layout: `HE4SPHCK` | u32 version | u64 header length | header (JSON) | payload | SHA-256 of all
//! that precedes it. The payload holds every particle array in internal order, then, for a scene
//! with vortex dynamics, the vortex state (`vortex::VortexState`, JSON).
//!
//! Test hook: with `HE4SPH_ABORT_IN_CHECKPOINT=STAGE@STEP` set (STAGE one of `partial`,
//! `written`, `synced`, `renamed`; see [`Stage`]), the process aborts (`std::process::abort`) at
//! that point of writing the checkpoint of step STEP, as a kill at that moment would: the tests
//! show that the previous checkpoint stays valid and `resume` takes it. Read only here.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::{write_atomic_staged, Stage};
use crate::error::{Error, Result};
use crate::sph::real::Real;
use crate::sph::state::Particles;

const MAGIC: &[u8; 8] = b"HE4SPHCK";
/// Format version; a reader refuses other versions.
/// 2: the payload ends with the vortex state (JSON) when the scene has vortex dynamics.
pub const VERSION: u32 = 2;

/// What a checkpoint says about itself.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Header {
    pub version: u32,
    pub he4sph_version: String,
    pub scene_name: String,
    pub seed: u64,
    /// "f64" or "f32".
    pub precision: String,
    pub particles: u64,
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    /// Data rows of metrics.csv and timing.csv written when the checkpoint was taken.
    pub metrics_rows: u64,
    pub timing_rows: u64,
    /// Lines of vortices.csv (scenes with vortex dynamics).
    #[serde(default)]
    pub vortex_rows: u64,
    /// Driver state: the next output time, the step of the last metrics row, and the
    /// (time, kinetic energy) history the steady-state test reads.
    pub next_output: f64,
    pub last_row_step: u64,
    pub history: Vec<(f64, f64)>,
    /// What the last metrics row saw of the clusters, from which the next row's events start.
    #[serde(default)]
    pub vortex_row: Option<crate::vortex::report::RowMark>,
}

/// Directory of a run's checkpoints.
pub fn dir(run: &Path) -> PathBuf {
    run.join("checkpoints")
}

fn file_name(step: u64) -> String {
    format!("checkpoint_{step:012}.bin")
}

/// Encodes the particle arrays (bit-exact): [`Particles::encode`].
pub fn encode<T: Real>(p: &Particles<T>) -> Vec<u8> {
    p.encode()
}

/// Decodes what [`encode`] wrote for `n` particles: [`Particles::decode`].
pub fn decode<T: Real>(bytes: &[u8], n: usize) -> std::result::Result<Particles<T>, String> {
    Particles::decode(bytes, n)
}

/// A checkpoint's payload (the particles of `h`, then the vortex state, if any) re-encoded in
/// precision `to` ("f32" or "f64"): every value rounds to the nearest in `to` when it narrows and
/// is exact when it widens; ids, kinds and the vortex state are kept byte for byte. The payload
/// itself when the precisions agree.
pub fn recode(h: &Header, payload: &[u8], to: &str) -> std::result::Result<Vec<u8>, String> {
    fn cast<S: Real, U: Real>(payload: &[u8], n: usize) -> std::result::Result<Vec<u8>, String> {
        let len = Particles::<S>::encoded_len(n);
        if payload.len() < len {
            return Err(format!(
                "payload holds {} bytes, {len} expected for {n} particles in {}",
                payload.len(),
                S::NAME
            ));
        }
        let (particles, rest) = payload.split_at(len);
        let mut out = Particles::<S>::decode(particles, n)?.cast::<U>().encode();
        out.extend_from_slice(rest);
        Ok(out)
    }
    let n = h.particles as usize;
    match (h.precision.as_str(), to) {
        (a, b) if a == b => Ok(payload.to_vec()),
        ("f32", "f64") => cast::<f32, f64>(payload, n),
        ("f64", "f32") => cast::<f64, f32>(payload, n),
        (a, b) => Err(format!("cannot re-encode a checkpoint from `{a}` to `{b}`")),
    }
}

/// Writes a checkpoint atomically and prunes all but the newest `keep`.
pub fn write(run: &Path, header: &Header, payload: &[u8], keep: usize) -> Result<PathBuf> {
    let d = dir(run);
    std::fs::create_dir_all(&d).map_err(Error::io(&d))?;
    let h = serde_json::to_vec(header).map_err(|e| Error::Other(e.to_string()))?;
    let mut bytes = Vec::with_capacity(8 + 4 + 8 + h.len() + payload.len() + 32);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&header.version.to_le_bytes());
    bytes.extend_from_slice(&(h.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&h);
    bytes.extend_from_slice(payload);
    let digest = Sha256::digest(&bytes);
    bytes.extend_from_slice(&digest);
    let path = d.join(file_name(header.step));
    let abort_at = abort_point().filter(|&(_, step)| step == header.step);
    write_atomic_staged(&path, &bytes, &mut |stage| {
        if abort_at.is_some_and(|(s, _)| s == stage) {
            eprintln!(
                "HE4SPH_ABORT_IN_CHECKPOINT: aborting at `{}` of {}",
                stage.name(),
                path.display()
            );
            std::process::abort();
        }
    })?;
    if let Ok(f) = std::fs::File::open(&d) {
        let _ = f.sync_all();
    }
    prune(run, &path, keep);
    Ok(path)
}

/// Keeps the checkpoint just written and the newest valid ones below it, `keep` in all, and
/// removes the older ones. Only valid checkpoints count: a corrupt file (one at a higher step,
/// left by an interrupted session, or a damaged one between) never takes a valid one's place,
/// so pruning cannot leave a run with no checkpoint to resume from. Corrupt files above the one
/// just written are left for `resume` to report; those below the oldest kept one go with it.
fn prune(run: &Path, written: &Path, keep: usize) {
    let mut kept = 0;
    let mut below = false;
    for f in list(run) {
        if f == written {
            below = true;
            kept += 1;
            continue;
        }
        if !below {
            continue;
        }
        if kept < keep && read(&f).is_ok() {
            kept += 1;
        } else if kept >= keep {
            let _ = std::fs::remove_file(&f);
        }
    }
}

/// The fault-injection point of `HE4SPH_ABORT_IN_CHECKPOINT` (module docs), if set.
fn abort_point() -> Option<(Stage, u64)> {
    let v = std::env::var("HE4SPH_ABORT_IN_CHECKPOINT").ok()?;
    let parsed = v.split_once('@').and_then(|(stage, step)| {
        let stage = Stage::ALL.into_iter().find(|s| s.name() == stage)?;
        Some((stage, step.parse().ok()?))
    });
    if parsed.is_none() {
        eprintln!("warning: HE4SPH_ABORT_IN_CHECKPOINT={v:?} is not STAGE@STEP; ignored");
    }
    parsed
}

/// Checkpoint files of a run, newest (highest step) first.
pub fn list(run: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir(run))
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("checkpoint_") && n.ends_with(".bin"))
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v.reverse();
    v
}

/// Why a checkpoint file cannot be used.
#[derive(Clone, Debug, PartialEq)]
pub enum Unusable {
    /// Written in another format version (by another build of he4sph).
    Version {
        found: u32,
        /// The writer's he4sph version, where its header still reads.
        writer: Option<String>,
    },
    /// Truncated, corrupt or not a checkpoint.
    Corrupt(String),
}

impl std::fmt::Display for Unusable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unusable::Version { found, writer } => {
                write!(f, "checkpoint format version {found}")?;
                if let Some(w) = writer {
                    write!(f, " (written by he4sph {w})")?;
                }
                write!(
                    f,
                    ", and this build (he4sph {}) reads version {VERSION} only",
                    env!("CARGO_PKG_VERSION")
                )
            }
            Unusable::Corrupt(why) => f.write_str(why),
        }
    }
}

/// Reads and verifies one checkpoint: magic, version, length and checksum.
pub fn read(path: &Path) -> std::result::Result<(Header, Vec<u8>), Unusable> {
    let bytes = std::fs::read(path).map_err(|e| Unusable::Corrupt(format!("cannot read: {e}")))?;
    if bytes.len() < 8 + 4 + 8 + 32 || &bytes[..8] != MAGIC {
        return Err(Unusable::Corrupt(
            "not a he4sph checkpoint (bad magic or too short)".into(),
        ));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or([0; 4]));
    let hlen = u64::from_le_bytes(bytes[12..20].try_into().unwrap_or([0; 8]));
    let header_bytes = usize::try_from(hlen)
        .ok()
        .and_then(|n| bytes.get(20..20usize.checked_add(n)?));
    let (body, digest) = bytes.split_at(bytes.len() - 32);
    let verifies = Sha256::digest(body).as_slice() == digest;
    if version != VERSION {
        // Another layout may follow; its header's he4sph version is read where it still parses.
        // A version field that does not verify, in a file this very build wrote (or one whose
        // header does not read), is damage, and the file is skipped like any corrupt one.
        let writer = header_bytes
            .and_then(|h| serde_json::from_slice::<serde_json::Value>(h).ok())
            .and_then(|v| v["he4sph_version"].as_str().map(String::from));
        let other_build = writer
            .as_deref()
            .is_some_and(|w| w != env!("CARGO_PKG_VERSION"));
        if verifies || other_build {
            return Err(Unusable::Version {
                found: version,
                writer,
            });
        }
        return Err(Unusable::Corrupt(format!(
            "format version field reads {version} and the file does not verify (corrupt)"
        )));
    }
    if !verifies {
        return Err(Unusable::Corrupt(
            "checksum mismatch (truncated or corrupt)".into(),
        ));
    }
    let hlen = hlen as usize;
    if 20 + hlen > body.len() {
        return Err(Unusable::Corrupt("header length beyond the file".into()));
    }
    let header: Header = serde_json::from_slice(&body[20..20 + hlen])
        .map_err(|e| Unusable::Corrupt(format!("bad header: {e}")))?;
    Ok((header, body[20 + hlen..].to_vec()))
}

/// Removes the temporary files an interrupted checkpoint write left. Only a process holding the
/// run directory's lock may: a reader would delete a writer's file before its rename.
pub fn remove_leftovers(run: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir(run)) {
        for e in rd.flatten() {
            if e.path().extension().is_some_and(|x| x == "tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// The newest checkpoint that verifies; every corrupt one is reported on stderr and skipped. A
/// checkpoint of another format version is refused (exit 2) with both versions and what to do:
/// falling back to an older one would throw away the later one's steps. Writes nothing.
pub fn newest_valid(run: &Path) -> Result<(PathBuf, Header, Vec<u8>)> {
    newest_valid_where(run, |_| Ok(()))
}

/// [`newest_valid`] among the checkpoints that `accept` takes: a valid checkpoint it refuses
/// (say, one whose rows the tables no longer hold) is reported on stderr and an older one is
/// tried. When none is taken, the refusal gives `accept`'s reason for the newest valid one.
pub fn newest_valid_where(
    run: &Path,
    accept: impl Fn(&Header) -> std::result::Result<(), String>,
) -> Result<(PathBuf, Header, Vec<u8>)> {
    let files = list(run);
    let mut refused: Option<String> = None;
    if files.is_empty() {
        return Err(Error::Refused(format!(
            "{}: no checkpoint to resume from (is this a run directory?)",
            run.display()
        )));
    }
    for f in &files {
        match read(f) {
            Ok((h, payload)) => match accept(&h) {
                Ok(()) => return Ok((f.clone(), h, payload)),
                Err(why) => {
                    eprintln!("warning: not resuming from {}: {why}", f.display());
                    refused.get_or_insert(format!("{}: {why}", f.display()));
                }
            },
            Err(e @ Unusable::Version { .. }) => {
                return Err(Error::Refused(format!(
                    "{}: {e}; continue the run with the he4sph that wrote it, or start it again with this one (`he4sph run {} -o {} --force`)",
                    f.display(),
                    run.join("scene.toml").display(),
                    run.display()
                )))
            }
            Err(e) => eprintln!("warning: skipping checkpoint {}: {e}", f.display()),
        }
    }
    if let Some(why) = refused {
        return Err(Error::Refused(format!(
            "{}: no valid checkpoint can be resumed; the newest: {why}",
            run.display()
        )));
    }
    Err(Error::Refused(format!(
        "{}: none of its {} checkpoints is valid",
        run.display(),
        files.len()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::state::Kind;

    #[test]
    fn round_trip_is_bit_exact_and_corruption_is_caught() {
        let mut p = Particles::<f32>::default();
        p.push(Kind::Normal, 0.1, 0.2, -0.3, 1e-7, 1e-4, 1.0);
        p.push(Kind::Wall, 0.5, 0.6, 1.0, 0.0, 1e-4, 1.0);
        p.p[1] = f32::MIN_POSITIVE;
        let bytes = encode(&p);
        let q = decode::<f32>(&bytes, 2).unwrap();
        assert_eq!(encode(&q), bytes);
        assert_eq!(q.kind, p.kind);
        assert!(decode::<f64>(&bytes, 2).is_err());

        let dir = tempfile::tempdir().unwrap();
        let h = Header {
            version: VERSION,
            he4sph_version: "t".into(),
            scene_name: "s".into(),
            seed: 1,
            precision: "f32".into(),
            particles: 2,
            step: 7,
            time: 0.5,
            dt: 1e-3,
            metrics_rows: 3,
            timing_rows: 3,
            vortex_rows: 0,
            next_output: 0.6,
            last_row_step: 5,
            history: vec![(0.0, 0.25), (0.1, 0.2)],
            vortex_row: None,
        };
        let path = write(dir.path(), &h, &bytes, 2).unwrap();
        let (h2, b2) = read(&path).unwrap();
        assert_eq!(h2, h);
        assert_eq!(b2, bytes);
        let mut raw = std::fs::read(&path).unwrap();
        let mid = raw.len() / 2;
        raw[mid] ^= 1;
        std::fs::write(&path, &raw).unwrap();
        assert!(read(&path).unwrap_err().to_string().contains("checksum"));
        std::fs::write(&path, &raw[..raw.len() - 10]).unwrap();
        assert!(read(&path).is_err());
    }

    /// The header's floats come back bit for bit (serde_json's default parser may be off by an
    /// ulp, which made a resumed run diverge now and then; `float_roundtrip` is on).
    #[test]
    fn header_floats_round_trip_exactly() {
        let mut rng = crate::sph::rng::SplitMix64::new(11);
        for _ in 0..200_000 {
            // random mantissas over the exponents of times, steps and energies (1e-12 .. 1e3)
            let x = (1.0 + rng.next_f64()) * 2f64.powi((rng.next_u64() % 50) as i32 - 40);
            let s = serde_json::to_string(&x).unwrap();
            assert_eq!(
                serde_json::from_str::<f64>(&s).unwrap().to_bits(),
                x.to_bits(),
                "{s}"
            );
        }
    }

    /// A checkpoint of another format version is told apart from a corrupt one: it verifies (or
    /// names another build), and both versions are named.
    #[test]
    fn another_format_version_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let h = Header {
            version: VERSION,
            he4sph_version: "9.9.9".into(),
            scene_name: "s".into(),
            seed: 1,
            precision: "f64".into(),
            particles: 0,
            step: 5,
            time: 0.0,
            dt: 0.0,
            metrics_rows: 0,
            timing_rows: 0,
            vortex_rows: 0,
            next_output: 0.0,
            last_row_step: 0,
            history: vec![],
            vortex_row: None,
        };
        let path = write(dir.path(), &h, &[], 2).unwrap();
        let mut raw = std::fs::read(&path).unwrap();
        raw[8..12].copy_from_slice(&(VERSION + 1).to_le_bytes());
        std::fs::write(&path, &raw).unwrap();
        // the checksum no longer verifies, but the header names another build
        let e = read(&path).unwrap_err();
        assert_eq!(
            e,
            Unusable::Version {
                found: VERSION + 1,
                writer: Some("9.9.9".into())
            }
        );
        let msg = e.to_string();
        assert!(msg.contains(&format!("version {}", VERSION + 1)), "{msg}");
        assert!(msg.contains(&format!("reads version {VERSION}")), "{msg}");
        // a flipped version field in a file of this build, not verifying: corrupt
        let mut own = h.clone();
        own.he4sph_version = env!("CARGO_PKG_VERSION").into();
        let path = write(dir.path(), &own, &[], 2).unwrap();
        let mut raw = std::fs::read(&path).unwrap();
        raw[8] ^= 4;
        std::fs::write(&path, &raw).unwrap();
        assert!(matches!(read(&path), Err(Unusable::Corrupt(_))));
        // re-sealed with its checksum, it is another version whatever its header says
        let n = raw.len() - 32;
        let digest = Sha256::digest(&raw[..n]);
        raw[n..].copy_from_slice(&digest);
        std::fs::write(&path, &raw).unwrap();
        assert!(matches!(read(&path), Err(Unusable::Version { .. })));
    }

    #[test]
    fn keeps_the_newest() {
        let dir = tempfile::tempdir().unwrap();
        let mut h = Header {
            version: VERSION,
            he4sph_version: "t".into(),
            scene_name: "s".into(),
            seed: 1,
            precision: "f64".into(),
            particles: 0,
            step: 0,
            time: 0.0,
            dt: 0.0,
            metrics_rows: 0,
            timing_rows: 0,
            vortex_rows: 0,
            next_output: 0.0,
            last_row_step: 0,
            history: vec![],
            vortex_row: None,
        };
        for step in [10, 20, 30, 40] {
            h.step = step;
            write(dir.path(), &h, &[], 2).unwrap();
        }
        let names: Vec<String> = list(dir.path())
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
            .collect();
        assert_eq!(
            names,
            ["checkpoint_000000000040.bin", "checkpoint_000000000030.bin"]
        );
    }
}
