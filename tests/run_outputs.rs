//! End-to-end runs of the binary: run directory contents, scenes listing, sweep table.

mod common;
use common::*;

#[test]
fn cavity_run_writes_manifest_metrics_centrelines_validation() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_scene(
        "configs/cavity_re100.toml",
        &dir.path().join("run"),
        &[
            "--set",
            "cavity.resolution=16",
            "--until",
            "0.05",
            "--quiet",
        ],
    );
    assert_success(&out);
    let run = dir.path().join("run");
    let m = json(run.join("manifest.json"));
    assert_eq!(m["status"], "completed");
    assert_eq!(m["scene"]["cavity"]["resolution"], 16);
    assert!(m["particle_steps_per_second"].as_f64().unwrap() > 0.0);
    assert_eq!(m["final_state_sha256"].as_str().unwrap().len(), 64);
    let metrics = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let rows: Vec<&str> = metrics.lines().collect();
    assert!(rows[0].starts_with("step,time,dt,kinetic_energy,max_speed"));
    assert!(rows.len() >= 3, "{metrics}");
    let cl = std::fs::read_to_string(run.join("centrelines.csv")).unwrap();
    assert!(cl.starts_with("line,coord,velocity"));
    assert_eq!(cl.lines().filter(|l| l.ends_with(",ghia")).count(), 34);
    let v = json(run.join("validation.json"));
    assert!(v["u_rms"].as_f64().unwrap() > 0.0);
}

#[test]
fn scenes_lists_every_config() {
    let out = he4sph()
        .args(["scenes", "--dir"])
        .arg(root("configs"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    for name in [
        "cavity_re100.toml",
        "cavity_re1000.toml",
        "taylor_green.toml",
    ] {
        assert!(s.contains(name), "{s}");
    }
    assert!(!s.contains("invalid"), "{s}");
}

#[test]
fn sweep_tabulates_cost_and_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = he4sph()
        .args(["sweep", root("configs/taylor_green.toml").to_str().unwrap()])
        .args([
            "--grid",
            "taylor_green.resolution=10,12",
            "--grid",
            "run.precision=\"f32\",\"f64\"",
        ])
        .args(["--until", "0.12", "-o"])
        .arg(dir.path().join("sw"))
        .output()
        .unwrap();
    assert_success(&out);
    let csv = std::fs::read_to_string(dir.path().join("sw/sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5, "{csv}");
    assert!(
        lines[0].contains("particle_steps_per_second") && lines[0].contains("decay_rate_rel_error")
    );
    let col = lines[0]
        .split(',')
        .position(|c| c == "decay_rate_rel_error")
        .unwrap();
    for l in &lines[1..] {
        assert!(l.contains(",ok,"), "{l}");
        let err: f64 = l.split(',').nth(col).unwrap().parse().unwrap();
        // measured 0.8 % at 10×10 and 2.4 % at 12×12 to t = 0.12; a viscosity off by a factor 2
        // gives 50 %
        assert!(err.is_finite() && err < 0.05, "decay-rate error {err}: {l}");
    }
}

/// A short, coarse cavity (20×20, Re = 100, to t = 6 s, the shipped scene's precision) is already
/// near Ghia et al. (1982): the RMS centreline errors averaged over the rows of the last 3 s
/// (validation.json's u/v_rms_mean) below 0.0245 and 0.033. Measured u 0.019–0.023 and v
/// 0.025–0.028 in f32 and in f64 at four time-step safety factors (1, 0.995, 0.99, 0.98); twice
/// the viscosity gives u 0.026–0.027, half of it u 0.041 and v 0.039, so a broken viscosity or wall
/// fails here. The final state's own figure scatters too much for this (u 0.010–0.026 over the
/// same runs).
#[test]
fn short_cavity_is_near_ghia() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    assert_success(&run_scene(
        "configs/cavity_re100.toml",
        &run,
        &["--set", "cavity.resolution=20", "--until", "6", "--quiet"],
    ));
    let v = json(run.join("validation.json"));
    let (u, w) = (
        v["u_rms_mean"].as_f64().unwrap(),
        v["v_rms_mean"].as_f64().unwrap(),
    );
    assert!(
        u < 0.0245 && w < 0.033,
        "RMS error against Ghia over the last 3 s: u {u}, v {w}"
    );
}
