//! Reliability: a run killed (SIGKILL) or stopped (SIGTERM) at a random step and resumed ends with
//! the same state hash and the same metrics.csv as an uninterrupted run; corrupt checkpoints are
//! skipped; a full disk stops the run cleanly with its last checkpoint resumable; ParaView files
//! are read by a real reader.

mod common;
use common::*;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant, SystemTime};

const ARGS: &[&str] = &[
    "--quiet",
    "--set",
    "cavity.resolution=24",
    "--steps",
    "2400",
    "--set",
    "output.checkpoint_every=100",
    "--set",
    "output.interval=0.02",
    "--set",
    "cavity.steady_tolerance=0",
    "--threads",
    "2",
];

fn manifest(dir: &Path) -> serde_json::Value {
    json(dir.join("manifest.json"))
}

fn random_fraction() -> f64 {
    let nanos = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos() as u64;
    let x = nanos
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (x >> 11) as f64 / (1u64 << 53) as f64
}

/// Runs the reference, then a copy interrupted by `signal` after a random share of the reference's
/// wall time, resumes it, and compares.
fn interrupted_run_matches(signal: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let t0 = Instant::now();
    assert_success(&run_scene("configs/cavity_re100.toml", &a, ARGS));
    let full = t0.elapsed();
    let b = tmp.path().join("b");
    let mut killed_mid_run = false;
    for attempt in 0..5 {
        let _ = std::fs::remove_dir_all(&b);
        let frac = 0.2 + 0.6 * random_fraction();
        let wait = full.mul_f64(frac / (attempt + 1) as f64);
        let mut child = he4sph()
            .arg("run")
            .arg(root("configs/cavity_re100.toml"))
            .arg("-o")
            .arg(&b)
            .args(ARGS)
            .spawn()
            .unwrap();
        std::thread::sleep(wait.max(Duration::from_millis(50)));
        let status = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let exit = child.wait().unwrap();
        let m = manifest(&b);
        if m["status"] == "completed" {
            continue; // finished before the signal: try again, earlier
        }
        if signal == "TERM" {
            assert_eq!(exit.code(), Some(143), "SIGTERM exit code");
            assert_eq!(m["status"], "interrupted");
            assert!(m["message"].as_str().unwrap().contains("he4sph resume"));
        }
        if std::fs::read_dir(b.join("checkpoints"))
            .map(|d| d.count())
            .unwrap_or(0)
            == 0
        {
            continue; // killed before the first checkpoint
        }
        eprintln!(
            "{signal} after {:.0} % of the reference's wall time, at step {}",
            100.0 * frac / (attempt + 1) as f64,
            m["steps"]
        );
        killed_mid_run = true;
        break;
    }
    assert!(killed_mid_run, "could not interrupt the run mid-way");
    let out = he4sph()
        .arg("resume")
        .arg(&b)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_success(&out);
    assert_eq!(
        manifest(&a)["final_state_sha256"],
        manifest(&b)["final_state_sha256"]
    );
    assert_eq!(manifest(&b)["status"], "completed");
    let ma = std::fs::read_to_string(a.join("metrics.csv")).unwrap();
    let mb = std::fs::read_to_string(b.join("metrics.csv")).unwrap();
    assert_eq!(ma, mb, "metrics.csv must match row for row");
    let rows_a = std::fs::read_to_string(a.join("timing.csv"))
        .unwrap()
        .lines()
        .count();
    let rows_b = std::fs::read_to_string(b.join("timing.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows_a, rows_b);
}

#[test]
fn sigkill_then_resume_matches_uninterrupted_run() {
    interrupted_run_matches("KILL");
}

#[test]
fn sigterm_then_resume_matches_uninterrupted_run() {
    interrupted_run_matches("TERM");
}

/// Extending a finished run with `resume --until` gives the rows and state of one longer run.
#[test]
fn extending_a_finished_run_equals_one_longer_run() {
    let tmp = tempfile::tempdir().unwrap();
    let base = [
        "--quiet",
        "--set",
        "taylor_green.resolution=16",
        "--set",
        "output.interval=0.01",
        "--set",
        "output.vtk_every=40",
    ];
    let a = tmp.path().join("a");
    let mut args = base.to_vec();
    args.extend(["--until", "0.3"]);
    assert_success(&run_scene("configs/taylor_green.toml", &a, &args));
    let b = tmp.path().join("b");
    let mut args = base.to_vec();
    args.extend(["--until", "0.13"]);
    assert_success(&run_scene("configs/taylor_green.toml", &b, &args));
    let first = manifest(&b);
    assert_success(
        &he4sph()
            .arg("resume")
            .arg(&b)
            .args(["--until", "0.3", "--quiet"])
            .output()
            .unwrap(),
    );
    // the manifest's times cover both sessions: the setup is the first session's (the resumed
    // backend sets nothing up), and every stage adds the second session's steps to the first's
    let resumed = manifest(&b);
    assert!(first["setup_seconds"].as_f64().unwrap() > 0.0);
    assert_eq!(resumed["setup_seconds"], first["setup_seconds"]);
    let stages = first["stage_seconds"].as_object().unwrap();
    assert!(stages.contains_key("forces"));
    for (stage, t) in stages {
        let after = resumed["stage_seconds"][stage].as_f64().unwrap();
        assert!(
            after > t.as_f64().unwrap(),
            "{stage}: {after} after, {t} before"
        );
    }
    assert_eq!(
        manifest(&a)["final_state_sha256"],
        manifest(&b)["final_state_sha256"]
    );
    assert_eq!(
        std::fs::read_to_string(a.join("metrics.csv")).unwrap(),
        std::fs::read_to_string(b.join("metrics.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read_to_string(a.join("particles.pvd")).unwrap(),
        std::fs::read_to_string(b.join("particles.pvd")).unwrap()
    );
}

/// A corrupt newest checkpoint is reported and the previous good one is used; with none valid,
/// resume is refused with exit 2.
#[test]
fn corrupt_checkpoint_falls_back_to_previous() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let args = [
        "--quiet",
        "--set",
        "taylor_green.resolution=16",
        "--steps",
        "300",
        "--set",
        "output.checkpoint_every=100",
    ];
    assert_success(&run_scene("configs/taylor_green.toml", &a, &args));
    let reference = manifest(&a)["final_state_sha256"].clone();
    let ck = a.join("checkpoints");
    let newest = ck.join("checkpoint_000000000300.bin");
    let bytes = std::fs::read(&newest).unwrap();
    std::fs::write(&newest, &bytes[..bytes.len() / 2]).unwrap();
    let out = he4sph()
        .arg("resume")
        .arg(&a)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("skipping checkpoint") && err.contains("checkpoint_000000000300"),
        "{err}"
    );
    assert!(err.contains("checkpoint_000000000200"), "{err}");
    assert_eq!(
        manifest(&a)["final_state_sha256"],
        reference,
        "resumed from 200 to 300"
    );
    for f in std::fs::read_dir(&ck).unwrap() {
        std::fs::write(f.unwrap().path(), b"garbage").unwrap();
    }
    let out = he4sph().arg("resume").arg(&a).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("none of its"));
}

fn try_mount_tmpfs(dir: &Path, size: &str) -> bool {
    Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
        .arg(dir)
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

/// A full disk stops the run with a clear message and exit 1; no file under a final name is half
/// written, and the last checkpoint is intact and resumable. Uses a small tmpfs where one can be
/// mounted, else the injected write failure.
#[test]
fn disk_full_keeps_last_checkpoint_resumable() {
    let tmp = tempfile::tempdir().unwrap();
    let mnt = tmp.path().join("mnt");
    std::fs::create_dir(&mnt).unwrap();
    let mounted = try_mount_tmpfs(&mnt, "600k");
    let run = mnt.join("run");
    let args = [
        "--quiet",
        "--set",
        "cavity.resolution=20",
        "--steps",
        "2000",
        "--set",
        "output.checkpoint_every=50",
        "--set",
        "output.vtk_every=50",
        "--set",
        "cavity.steady_tolerance=0",
    ];
    let mut cmd = he4sph();
    cmd.arg("run")
        .arg(root("configs/cavity_re100.toml"))
        .arg("-o")
        .arg(&run)
        .args(args);
    if !mounted {
        eprintln!("tmpfs not mountable here: injecting the write failure");
        cmd.env("HE4SPH_FAIL_WRITES_AFTER_BYTES", "600000");
    }
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    // copy what the run left to a disk with room, then release the tmpfs
    let saved = tmp.path().join("saved");
    copy_dir(&run, &saved);
    if mounted {
        let _ = Command::new("umount").arg(&mnt).status();
    }
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    for entry in walk(&saved) {
        assert!(
            !entry.to_string_lossy().ends_with(".tmp")
                || entry.starts_with(saved.join("checkpoints"))
                || entry.starts_with(saved.join("vtk")),
            "{}",
            entry.display()
        );
        if entry.extension().is_some_and(|e| e == "json") {
            let t = std::fs::read_to_string(&entry).unwrap();
            serde_json::from_str::<serde_json::Value>(&t)
                .unwrap_or_else(|e| panic!("{}: {e}", entry.display()));
        }
    }
    let out = he4sph()
        .arg("resume")
        .arg(&saved)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    // the newest checkpoint on the full disk was whole: resume used it and skipped none
    assert!(!err.contains("skipping checkpoint"), "{err}");
    assert_eq!(manifest(&saved)["steps"], 2000);
    // and the resumed run is the run that never met a full disk
    let whole = tmp.path().join("whole");
    assert_success(
        &he4sph()
            .arg("run")
            .arg(root("configs/cavity_re100.toml"))
            .arg("-o")
            .arg(&whole)
            .args(args)
            .output()
            .unwrap(),
    );
    assert_eq!(
        manifest(&saved)["final_state_sha256"],
        manifest(&whole)["final_state_sha256"]
    );
    let metrics = |d: &Path| std::fs::read_to_string(d.join("metrics.csv")).unwrap();
    assert_eq!(metrics(&saved), metrics(&whole));
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = vec![];
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let q = to.join(e.file_name());
        if p.is_dir() {
            copy_dir(&p, &q);
        } else {
            std::fs::copy(&p, &q).unwrap();
        }
    }
}

/// The .vtu files are read by meshio (PyPI), with counts and fields checked. Skipped with a
/// message where meshio is not installed, unless CI is set (CI installs it).
#[test]
fn vtu_files_read_by_meshio() {
    let have = Command::new("python3")
        .args(["-c", "import meshio"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !peer(have, "meshio (pip install meshio)") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    assert_success(&run_scene(
        "configs/cavity_re100.toml",
        &run,
        &[
            "--quiet",
            "--set",
            "cavity.resolution=10",
            "--steps",
            "60",
            "--set",
            "output.vtk_every=30",
        ],
    ));
    let script = r#"
import sys, xml.etree.ElementTree as ET, meshio, numpy as np
run = sys.argv[1]
files = [d.get("file") for d in ET.parse(run + "/particles.pvd").getroot().iter("DataSet")]
assert files == ["vtk/particles_000000000000.vtu", "vtk/particles_000000000030.vtu", "vtk/particles_000000000060.vtu"], files
m = meshio.read(run + "/" + files[-1])
n = 16 * 16
assert m.points.shape == (n, 3), m.points.shape
for k in ["velocity", "pressure", "density", "kind", "id"]:
    assert k in m.point_data, (k, list(m.point_data))
kind = np.asarray(m.point_data["kind"]).ravel()
assert (kind == 0).sum() == 100 and (kind == 2).sum() == n - 100
assert m.point_data["velocity"].shape == (n, 3)
rho = np.asarray(m.point_data["density"]).ravel()[kind == 0]
assert abs(rho.mean() - 1.0) < 0.05, rho.mean()
lid = (kind == 2) & (m.points[:, 1] > 1.0)
assert np.allclose(m.point_data["velocity"][lid, 0], 1.0)
fluid = kind == 0
assert (m.points[fluid, 0] > 0).all() and (m.points[fluid, 0] < 1).all()
print("ok", n)
"#;
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(&run)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Regression: a scene without `scene.name` is named after its file, and `resume` read the copy in
/// the run directory, `scene.toml`, so a resumed run was renamed "scene" (in the manifest and in
/// every frame's sidecar). The name is now written into that copy.
#[test]
fn resume_keeps_the_scene_name() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    assert_success(&run_scene(
        "configs/cavity_re100.toml",
        &run,
        &["--quiet", "--set", "cavity.resolution=12", "--steps", "40"],
    ));
    assert_eq!(manifest(&run)["scene"]["name"], "cavity_re100");
    assert_success(
        &he4sph()
            .arg("resume")
            .arg(&run)
            .args(["--steps", "80", "--quiet"])
            .output()
            .unwrap(),
    );
    assert_eq!(manifest(&run)["scene"]["name"], "cavity_re100");
    assert_eq!(manifest(&run)["steps"], 80);
}
