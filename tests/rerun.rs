//! Rerun streaming. With the `rerun` feature: `--rerun-save` writes a recording that
//! `rerun rrd verify` (the CLI of `pip install rerun-sdk==0.36.3`) accepts and whose entity paths
//! are the ones the README documents. Without it: the flags are refused with exit 2 and a hint.

mod common;

#[cfg(feature = "rerun")]
#[test]
fn recording_verifies_and_holds_the_documented_entities() {
    use std::process::Command;
    let have = Command::new("rerun")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            std::env::var("CI").is_err(),
            "CI must install the rerun CLI (pip install rerun-sdk==0.36.3)"
        );
        eprintln!("SKIPPED: rerun CLI not installed (pip install rerun-sdk==0.36.3)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("run.rrd");
    let extra = [
        "--set",
        "output.cluster_min=3",
        "--rerun-save",
        rrd.to_str().unwrap(),
    ];
    if !common::run_with_frames(
        &dir.path().join("run"),
        400,
        200,
        300,
        &["species", "forces"],
        &extra,
    ) {
        return;
    }
    let v = Command::new("rerun")
        .args(["rrd", "verify"])
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(
        v.status.success(),
        "rrd verify: {}{}",
        String::from_utf8_lossy(&v.stdout),
        String::from_utf8_lossy(&v.stderr)
    );
    let p = Command::new("rerun")
        .args(["rrd", "print"])
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(p.status.success());
    let text = String::from_utf8_lossy(&p.stdout);
    for path in [
        "/particles/normal",
        "/particles/superfluid",
        "/particles/wall",
        "/clusters",
        "/forces/rotational",
        "/velocity",
        "/scalars/kinetic_energy",
        "/scalars/angular_momentum",
        "/scalars/cluster_size",
        "/scalars/clusters",
        "/frames/species",
        "/frames/forces",
    ] {
        assert!(
            text.contains(&format!("{path} ")),
            "`rerun rrd print` lacks {path}:\n{text}"
        );
    }
    assert!(
        text.contains("Points2D:positions")
            && text.contains("Arrows2D:vectors")
            && text.contains("EncodedImage:blob")
    );
}

#[cfg(not(feature = "rerun"))]
#[test]
fn rerun_flags_need_the_feature() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = common::run_scene(
        "configs/rotating_cylinder_small.toml",
        &run,
        &[
            "--steps",
            "1",
            "--quiet",
            "--rerun-save",
            dir.path().join("x.rrd").to_str().unwrap(),
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--features rerun"));
    assert!(!run.exists(), "left a run directory");
}
