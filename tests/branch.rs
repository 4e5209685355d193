//! `he4sph run SCENE --from RUN_DIR`: a run that starts from another run's newest checkpoint.
//! The branch of an unchanged scene is the source run continued, bit for bit; a branch in the
//! other precision starts from the rounded state; the source is only read; what cannot continue
//! is refused with exit 2 before anything is written.

mod common;

use common::{assert_success, he4sph, json, run_scene, tree};
use std::path::Path;

const TG: &str = "configs/taylor_green.toml";
const BASE: [&str; 7] = [
    "--quiet",
    "--set",
    "taylor_green.resolution=16",
    "--set",
    "output.interval=0.01",
    "--set",
    "output.checkpoint_every=40",
];

fn branch(scene: &str, from: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["--from", from.to_str().unwrap()];
    args.extend(extra);
    run_scene(scene, out, &args)
}

fn text(p: impl AsRef<Path>) -> String {
    std::fs::read_to_string(p).unwrap()
}

/// Branching an unchanged scene continues the source: the same rows and the same final state as
/// one run to the branch's end; the source's files are untouched.
#[test]
fn a_branch_of_the_same_scene_is_the_run_continued() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let mut args = BASE.to_vec();
    args.extend(["--until", "0.3"]);
    assert_success(&run_scene(TG, &whole, &args));
    let src = tmp.path().join("src");
    let mut args = BASE.to_vec();
    args.extend(["--until", "0.13"]);
    assert_success(&run_scene(TG, &src, &args));
    let before = tree(&src);
    let b = tmp.path().join("b");
    let mut args = BASE.to_vec();
    args.extend(["--until", "0.3"]);
    let out = branch(TG, &src, &b, &args);
    assert_success(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("branching"));
    assert_eq!(tree(&src), before, "the source changed");
    let (mw, mb) = (
        json(whole.join("manifest.json")),
        json(b.join("manifest.json")),
    );
    assert_eq!(mw["final_state_sha256"], mb["final_state_sha256"]);
    assert_eq!(mw["steps"], mb["steps"]);
    assert_eq!(text(whole.join("metrics.csv")), text(b.join("metrics.csv")));
    let origin = &mb["branched_from"];
    assert_eq!(origin["precision"], "f64");
    assert_eq!(
        origin["step"],
        json(src.join("manifest.json"))["steps"],
        "the branch starts at the source's last checkpoint, its end"
    );
    // a resume of the branch keeps its origin in the manifest
    assert_success(
        &he4sph()
            .arg("resume")
            .arg(&b)
            .args(["--until", "0.35", "--quiet"])
            .output()
            .unwrap(),
    );
    assert_eq!(json(b.join("manifest.json"))["branched_from"], *origin);
}

/// A branch in f32 of an f64 run starts from the state rounded to f32 and runs on in f32; its
/// first checkpoint is that state, and its rows up to the branch are the source's.
#[test]
fn a_branch_in_the_other_precision_starts_from_the_rounded_state() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("src");
    let mut args = BASE.to_vec();
    args.extend(["--until", "0.1"]);
    assert_success(&run_scene(TG, &src, &args));
    let b = tmp.path().join("b32");
    let mut args = BASE.to_vec();
    args.extend(["--until", "0.2", "--precision", "f32"]);
    assert_success(&branch(TG, &src, &b, &args));
    let m = json(b.join("manifest.json"));
    assert_eq!(m["precision"], "f32");
    assert_eq!(m["branched_from"]["precision"], "f64");
    let (a, c) = (text(src.join("metrics.csv")), text(b.join("metrics.csv")));
    assert!(
        c.len() > a.len() && c.starts_with(&a),
        "the source's rows, then the branch's"
    );
    // an f32 run of the same scene from the start differs: the branch began from f64's state
    let f32_whole = tmp.path().join("w32");
    assert_success(&run_scene(TG, &f32_whole, &args));
    assert_ne!(
        json(f32_whole.join("manifest.json"))["final_state_sha256"],
        m["final_state_sha256"]
    );
    // and back: an f64 branch of the f32 branch runs
    let b64 = tmp.path().join("b64");
    let mut args = BASE.to_vec();
    args.extend(["--until", "0.25", "--precision", "f64"]);
    assert_success(&branch(TG, &b, &b64, &args));
    assert_eq!(
        json(b64.join("manifest.json"))["branched_from"]["precision"],
        "f32"
    );
}

/// What cannot continue is refused with exit 2, naming the reason, and writes nothing: another
/// particle count, an end before the checkpoint, the source or a directory inside it as the
/// output, a directory that is not a run.
#[test]
fn a_branch_that_cannot_continue_is_refused_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("src");
    let mut args = BASE.to_vec();
    args.extend(["--until", "0.1"]);
    assert_success(&run_scene(TG, &src, &args));
    let before = tree(&src);
    let cases: [(&[&str], &str, &str); 4] = [
        (
            &["--set", "taylor_green.resolution=20", "--until", "0.2"],
            "particles",
            "other",
        ),
        (&["--until", "0.05"], "run.end_time", "early"),
        (&["--until", "0.2", "--force"], "inside its source", "src"),
        (&["--until", "0.2"], "inside its source", "src/inner"),
    ];
    for (extra, says, name) in cases {
        let out_dir = tmp.path().join(name);
        let mut args = vec!["--quiet", "--set", "output.interval=0.01"];
        if !extra.contains(&"taylor_green.resolution=20") {
            args.extend(["--set", "taylor_green.resolution=16"]);
        }
        args.extend(extra);
        let out = branch(TG, &src, &out_dir, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(says), "{name}: {err}");
        if name != "src" {
            assert!(
                !out_dir.exists(),
                "{name}: the refused branch made its directory"
            );
        }
        assert_eq!(tree(&src), before, "{name}: the source changed");
    }
    let not_a_run = tmp.path().join("empty");
    std::fs::create_dir(&not_a_run).unwrap();
    let out = branch(TG, &not_a_run, &tmp.path().join("x"), &["--quiet"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a run directory"));
    assert!(!tmp.path().join("x").exists());
}

/// A vortex scene's branch carries the vortex state: the small vortex scene at 60 across,
/// branched in f32 with another lever (`vortex.capture`), keeps its clusters' ids and tables.
#[test]
fn a_vortex_branch_carries_the_clusters() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = "configs/vortex_lattice_small.toml";
    let base = [
        "--quiet",
        "--set",
        "cylinder.resolution=60",
        "--set",
        "output.frame_every=0",
        "--set",
        "output.interval=0.05",
        "--threads",
        "1",
    ];
    let src = tmp.path().join("src");
    let mut args = base.to_vec();
    args.extend(["--until", "1.0"]);
    assert_success(&run_scene(scene, &src, &args));
    let b = tmp.path().join("b");
    let mut args = base.to_vec();
    args.extend([
        "--until",
        "1.2",
        "--precision",
        "f32",
        "--set",
        "vortex.capture=2",
    ]);
    assert_success(&branch(scene, &src, &b, &args));
    let (a, c) = (text(src.join("vortices.csv")), text(b.join("vortices.csv")));
    assert!(a.lines().count() > 1, "the source has clusters to carry");
    assert!(c.len() > a.len() && c.starts_with(&a));
    let m = json(b.join("manifest.json"));
    assert_eq!(m["scene"]["vortex"]["capture"], 2.0, "{}", m["scene"]);
    // vortex dynamics off in the branch: refused, the checkpoint holds a vortex state
    let mut args = base.to_vec();
    args.extend(["--until", "1.2", "--set", "vortex.enabled=false"]);
    let out = branch(scene, &src, &tmp.path().join("off"), &args);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("vortex"));
}
