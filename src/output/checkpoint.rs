//! Checkpoints: the full solver state, bit-exact, in a versioned file with a SHA-256 trailer,
//! written atomically (temporary file, fsync, rename) into `checkpoints/`, the newest K kept.
//!
//! Layout: `HE4SPHCK` | u32 version | u64 header length | header (JSON) | payload | SHA-256 of all
//! that precedes it. The payload holds every particle array in internal order.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::write_atomic;
use crate::error::{Error, Result};
use crate::sph::real::Real;
use crate::sph::state::Particles;

const MAGIC: &[u8; 8] = b"HE4SPHCK";
/// Format version; a reader refuses other versions.
pub const VERSION: u32 = 1;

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
    /// Driver state: the next output time, the step of the last metrics row, and the
    /// (time, kinetic energy) history the steady-state test reads.
    pub next_output: f64,
    pub last_row_step: u64,
    pub history: Vec<(f64, f64)>,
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
    write_atomic(&path, &bytes)?;
    if let Ok(f) = std::fs::File::open(&d) {
        let _ = f.sync_all();
    }
    for old in list(run).into_iter().skip(keep) {
        let _ = std::fs::remove_file(old);
    }
    Ok(path)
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

/// Reads and verifies one checkpoint: magic, version, length and checksum.
pub fn read(path: &Path) -> std::result::Result<(Header, Vec<u8>), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    if bytes.len() < 8 + 4 + 8 + 32 || &bytes[..8] != MAGIC {
        return Err("not a he4sph checkpoint (bad magic or too short)".into());
    }
    let (body, digest) = bytes.split_at(bytes.len() - 32);
    if Sha256::digest(body).as_slice() != digest {
        return Err("checksum mismatch (truncated or corrupt)".into());
    }
    let version = u32::from_le_bytes(body[8..12].try_into().unwrap_or([0; 4]));
    if version != VERSION {
        return Err(format!(
            "format version {version}, this build reads {VERSION}"
        ));
    }
    let hlen = u64::from_le_bytes(body[12..20].try_into().unwrap_or([0; 8])) as usize;
    if 20 + hlen > body.len() {
        return Err("header length beyond the file".into());
    }
    let header: Header =
        serde_json::from_slice(&body[20..20 + hlen]).map_err(|e| format!("bad header: {e}"))?;
    Ok((header, body[20 + hlen..].to_vec()))
}

/// The newest checkpoint that verifies; every one that does not is reported on stderr and
/// skipped. Leftover temporary files of an interrupted write are removed.
pub fn newest_valid(run: &Path) -> Result<(PathBuf, Header, Vec<u8>)> {
    if let Ok(rd) = std::fs::read_dir(dir(run)) {
        for e in rd.flatten() {
            if e.path().extension().is_some_and(|x| x == "tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let files = list(run);
    if files.is_empty() {
        return Err(Error::Refused(format!(
            "{}: no checkpoint to resume from (is this a run directory?)",
            run.display()
        )));
    }
    for f in &files {
        match read(f) {
            Ok((h, payload)) => return Ok((f.clone(), h, payload)),
            Err(e) => eprintln!("warning: skipping checkpoint {}: {e}", f.display()),
        }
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
            next_output: 0.6,
            last_row_step: 5,
            history: vec![(0.0, 0.25), (0.1, 0.2)],
        };
        let path = write(dir.path(), &h, &bytes, 2).unwrap();
        let (h2, b2) = read(&path).unwrap();
        assert_eq!(h2, h);
        assert_eq!(b2, bytes);
        let mut raw = std::fs::read(&path).unwrap();
        let mid = raw.len() / 2;
        raw[mid] ^= 1;
        std::fs::write(&path, &raw).unwrap();
        assert!(read(&path).unwrap_err().contains("checksum"));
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
            next_output: 0.0,
            last_row_step: 0,
            history: vec![],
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
