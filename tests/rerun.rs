//! Rerun streaming. With the `rerun` feature: `--rerun-save` writes a recording that
//! `rerun rrd verify` (the CLI of `pip install rerun-sdk==0.36.3`) accepts and whose entity paths
//! are the ones the README documents. Without it: the flags are refused with exit 2 and a hint.

mod common;

/// The rerun CLI of `pip install rerun-sdk==0.36.3`, needed to read recordings back.
#[cfg(feature = "rerun")]
fn rerun_cli() -> bool {
    let have = std::process::Command::new("rerun")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    common::peer(have, "the rerun CLI (pip install rerun-sdk==0.36.3)")
}

/// The rerun CLI that checks the recordings (`.ci/run` installs it from PyPI) is the version of the
/// SDK that Cargo.toml pins: a newer CLI may read what an older SDK wrote differently, and then a
/// passing `rrd verify` would say nothing about what users' viewers see.
#[test]
fn rerun_cli_matches_the_pinned_sdk() {
    let out = std::process::Command::new("rerun")
        .arg("--version")
        .output();
    let Ok(out) = out
        .map_err(|_| ())
        .and_then(|o| if o.status.success() { Ok(o) } else { Err(()) })
    else {
        common::peer(false, "the rerun CLI (pip install rerun-sdk==0.36.3)");
        return;
    };
    let cli = String::from_utf8_lossy(&out.stdout).to_string();
    let manifest = std::fs::read_to_string(common::root("Cargo.toml")).unwrap();
    let pinned = manifest
        .lines()
        .find(|l| l.trim_start().starts_with("rerun = "))
        .and_then(|l| l.split("version = \"=").nth(1))
        .and_then(|v| v.split('"').next())
        .expect("Cargo.toml pins rerun with version = \"=X.Y.Z\"");
    let version = cli
        .split_whitespace()
        .find(|w| w.chars().next().is_some_and(|c| c.is_ascii_digit()))
        .unwrap_or("");
    assert_eq!(
        version, pinned,
        "rerun --version says {cli:?}; Cargo.toml pins {pinned}"
    );
}

#[cfg(feature = "rerun")]
#[test]
fn recording_verifies_and_holds_the_documented_entities() {
    use std::process::Command;
    if !rerun_cli() {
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

/// `--rerun-connect` streams to a running Rerun server: `rerun --port P --save FILE` receives the
/// particles and scalars. The server is stopped by a signal, so its file has no footer and is
/// read with `rrd print` (which does not need one) rather than `rrd verify`.
#[cfg(feature = "rerun")]
#[test]
fn connect_streams_to_a_running_server() {
    use std::os::unix::process::CommandExt;
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};
    if !rerun_cli() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("received.rrd");
    let port = 20000 + (std::process::id() % 20000);
    let mut server = Command::new("rerun")
        .args(["--port", &port.to_string(), "--save"])
        .arg(&rrd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    let group = format!("-{}", server.id());
    let stop = |server: &mut std::process::Child| {
        let _ = Command::new("kill")
            .args(["-s", "TERM", "--", &group])
            .status();
        let deadline = Instant::now() + Duration::from_secs(10);
        while server.try_wait().unwrap().is_none() {
            if Instant::now() > deadline {
                let _ = Command::new("kill")
                    .args(["-s", "KILL", "--", &group])
                    .status();
                let _ = server.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    };
    std::thread::sleep(Duration::from_secs(3));
    let log = dir.path().join("he4sph.log");
    let mut run = common::he4sph()
        .arg("run")
        .arg(common::root("configs/cavity_re100.toml"))
        .arg("-o")
        .arg(dir.path().join("run"))
        .args([
            "--steps",
            "40",
            "--quiet",
            "--set",
            "cavity.resolution=16",
            "--rerun-connect",
        ])
        .arg(format!("127.0.0.1:{port}"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(st) = run.try_wait().unwrap() {
            break Some(st);
        }
        if Instant::now() > deadline {
            let _ = run.kill();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    std::thread::sleep(Duration::from_secs(2));
    stop(&mut server);
    let log = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(
        status.is_some_and(|s| s.success()),
        "he4sph --rerun-connect: {status:?}\n{log}"
    );
    let p = Command::new("rerun")
        .args(["rrd", "print", "--continue-on-error", "true"])
        .arg(&rrd)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&p.stdout);
    for path in ["/particles/normal", "/velocity", "/scalars/kinetic_energy"] {
        assert!(
            text.contains(&format!("{path} ")),
            "the server did not receive {path}:\n{text}"
        );
    }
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

/// A run with vortex dynamics records the solver's vortices: centres labelled with id and Γ/κ,
/// the Magnus and repulsion arrows, and the lattice scalars.
#[cfg(feature = "rerun")]
#[test]
fn recording_holds_the_vortices() {
    use std::process::Command;
    if !rerun_cli() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("v.rrd");
    let scene = dir.path().join("v.toml");
    std::fs::write(
        &scene,
        "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 40\ninitial_state = \"rigid\"\n\
         [helium]\nrho_s_fraction = 0.5\nkappa = 0.01\n[two_fluid]\neta = 1.364e-5\n[spin]\nc_omega = 0.09\n\
         [vortex]\nenabled = true\n[output]\ninterval = 0.004\n",
    )
    .unwrap();
    let out = common::he4sph()
        .arg("run")
        .arg(&scene)
        .arg("-o")
        .arg(dir.path().join("run"))
        .args(["--quiet", "--steps", "40", "--rerun-save"])
        .arg(&rrd)
        .output()
        .unwrap();
    common::assert_success(&out);
    let v = Command::new("rerun")
        .args(["rrd", "verify"])
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    let p = Command::new("rerun")
        .args(["rrd", "print"])
        .arg(&rrd)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&p.stdout);
    for path in [
        "/vortices/centres",
        "/vortices/magnus",
        "/vortices/interaction",
        "/scalars/n_vortices",
        "/scalars/n_clusters",
        "/scalars/circulation_budget",
        "/scalars/feynman_target",
        "/scalars/psi6",
    ] {
        assert!(
            text.contains(&format!("{path} ")),
            "`rerun rrd print` lacks {path}:\n{text}"
        );
    }
}
