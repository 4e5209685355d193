//! Every class of bad input gives exit code 2, a message naming the key, and no run directory.

mod common;
use common::*;

fn check(name: &str, toml: &str, extra: &[&str], expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, toml).unwrap();
    let mut args = vec!["run", "scene.toml", "-o", "out", "--quiet"];
    args.extend_from_slice(extra);
    let out = run_in(dir.path(), &args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{name}: exit code, stderr: {err}"
    );
    for e in expect {
        assert!(err.contains(e), "{name}: message `{err}` lacks `{e}`");
    }
    assert!(!err.contains("panicked"), "{name}: panic: {err}");
    assert!(
        !dir.path().join("out").exists(),
        "{name}: left a run directory"
    );
}

const OK: &str = "[scene]\nkind = \"cavity\"\n[cavity]\nresolution = 8\n[run]\nend_time = 0.001\n";

#[test]
fn malformed_toml() {
    check(
        "malformed",
        "[scene\nkind = 3",
        &[],
        &["scene.toml", "malformed TOML"],
    );
}

#[test]
fn unknown_key_names_nearest() {
    check(
        "unknown",
        &format!("{OK}[cavity]\nreynols = 5\n").replace("[cavity]\nresolution = 8\n", ""),
        &[],
        &["cavity.reynols", "did you mean `cavity.reynolds`"],
    );
}

#[test]
fn unknown_section() {
    check(
        "section",
        &format!("{OK}[cavty]\nresolution = 8\n"),
        &[],
        &["cavty", "did you mean `cavity`"],
    );
}

#[test]
fn wrong_type() {
    check(
        "type",
        &OK.replace("resolution = 8", "resolution = \"many\""),
        &[],
        &["cavity.resolution", "integer"],
    );
}

#[test]
fn out_of_range() {
    check(
        "range",
        OK,
        &["--set", "cavity.reynolds=-5"],
        &["cavity.reynolds", "-5", "allowed (0, 10000000]"],
    );
}

#[test]
fn zero_size() {
    check(
        "zero",
        OK,
        &["--set", "cavity.size=0"],
        &["cavity.size", "allowed"],
    );
}

#[test]
fn bad_enum() {
    check(
        "enum",
        OK,
        &["--set", "run.precision=f16"],
        &["run.precision", "f64, f32"],
    );
}

#[test]
fn missing_kind() {
    check(
        "kind",
        "[cavity]\nresolution = 8\n",
        &[],
        &["scene.kind", "missing"],
    );
}

#[test]
fn bad_set_syntax() {
    check("set", OK, &["--set", "cavity.reynolds"], &["KEY=VALUE"]);
}

#[test]
fn inconsistent_wall_layers() {
    check(
        "layers",
        OK,
        &["--set", "sph.wall_layers=2"],
        &["sph.wall_layers", "at least 3"],
    );
}

#[test]
fn periodic_box_too_small() {
    check("tg", "[scene]\nkind = \"taylor_green\"\n[taylor_green]\nresolution = 10\n[sph]\nh_over_dp = 2.0\n", &[], &["taylor_green.resolution", "at least 12"]);
}

#[test]
fn memory_beyond_machine_is_refused_before_allocating() {
    check(
        "memory",
        OK,
        &["--set", "cavity.resolution=100000"],
        &["cavity.resolution", "GiB", "available"],
    );
}

#[test]
fn missing_scene_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_in(dir.path(), &["run", "nope.toml", "-o", "out"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.toml"));
    assert!(!dir.path().join("out").exists());
}

#[test]
fn existing_directory_needs_force() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), OK).unwrap();
    std::fs::create_dir(dir.path().join("out")).unwrap();
    std::fs::write(dir.path().join("out/keep.txt"), "mine").unwrap();
    let out = run_in(dir.path(), &["run", "scene.toml", "-o", "out", "--quiet"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out/keep.txt")).unwrap(),
        "mine"
    );
    // --force removes only a he4sph run: a folder holding a user's file is refused, and kept
    let out = run_in(
        dir.path(),
        &["run", "scene.toml", "-o", "out", "--quiet", "--force"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("keep.txt") && err.contains("did not write"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out/keep.txt")).unwrap(),
        "mine"
    );
    // a run is replaced with --force
    assert_success(&run_in(
        dir.path(),
        &["run", "scene.toml", "-o", "run", "--quiet"],
    ));
    let out = run_in(
        dir.path(),
        &["run", "scene.toml", "-o", "run", "--quiet", "--force"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.path().join("run/manifest.json").exists());
}

#[test]
fn sweep_rejects_bad_grid_before_running() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), OK).unwrap();
    let out = run_in(
        dir.path(),
        &[
            "sweep",
            "scene.toml",
            "--grid",
            "cavity.resolution=8,2",
            "-o",
            "sw",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cavity.resolution"));
    assert!(!dir.path().join("sw").exists());
}

#[test]
fn nan_value() {
    check(
        "nan",
        OK,
        &["--set", "run.end_time=nan"],
        &["run.end_time", "NaN", "allowed"],
    );
}

#[test]
fn infinite_value() {
    check(
        "inf",
        OK,
        &["--set", "run.end_time=inf"],
        &["run.end_time", "inf", "allowed"],
    );
}

#[test]
fn negative_integer() {
    check(
        "neg",
        OK,
        &["--set", "run.threads=-1"],
        &["run.threads", "-1", "[0, 1024]"],
    );
}

#[test]
fn boolean_expected() {
    check(
        "bool",
        OK,
        &["--set", "sph.riemann=1"],
        &["sph.riemann", "true or false"],
    );
}

#[test]
fn smoothing_length_out_of_range() {
    check(
        "h",
        OK,
        &["--set", "sph.h_over_dp=0.5"],
        &["sph.h_over_dp", "0.5", "[1, 2]"],
    );
}

#[test]
fn empty_scene_name() {
    check(
        "name",
        OK,
        &["--set", "scene.name=\"\""],
        &["scene.name", "is empty"],
    );
}

#[test]
fn scene_name_with_path_separator() {
    check(
        "slash",
        OK,
        &["--set", "scene.name=\"a/b\""],
        &["scene.name", "path separator"],
    );
}

#[test]
fn set_through_a_value() {
    check(
        "through",
        OK,
        &["--set", "run.end_time.x=1"],
        &["run.end_time.x", "not a section"],
    );
}

#[test]
fn scene_path_is_a_directory() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("scene.toml")).unwrap();
    let out = run_in(dir.path(), &["run", "scene.toml", "-o", "out"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read scene file"));
    assert!(!dir.path().join("out").exists());
}

#[test]
fn scenes_directory_missing() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_in(dir.path(), &["scenes", "--dir", "nowhere"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nowhere"));
}

#[test]
fn sweep_grid_without_values() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), OK).unwrap();
    let out = run_in(
        dir.path(),
        &[
            "sweep",
            "scene.toml",
            "--grid",
            "cavity.resolution",
            "-o",
            "sw",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("KEY=V1,V2"));
    assert!(!dir.path().join("sw").exists());
}

/// Snapshot of every file under a directory, to show a refused command changed nothing.
fn tree(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut v = vec![];
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            v.extend(tree(&p));
        } else {
            v.push((p.display().to_string(), std::fs::read(&p).unwrap()));
        }
    }
    v.sort();
    v
}

#[test]
fn resume_of_a_directory_that_is_not_a_run() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("notes.txt"), "x").unwrap();
    let before = tree(dir.path());
    let out = run_in(dir.path(), &["resume", "."]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a run directory"));
    assert_eq!(tree(dir.path()), before);
}

#[test]
fn resume_without_checkpoints_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), OK).unwrap();
    let out = run_in(dir.path(), &["run", "scene.toml", "-o", "out", "--quiet"]);
    assert!(out.status.success());
    std::fs::remove_dir_all(dir.path().join("out/checkpoints")).unwrap();
    let before = tree(&dir.path().join("out"));
    let out = run_in(dir.path(), &["resume", "out"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no checkpoint"));
    assert_eq!(tree(&dir.path().join("out")), before);
}

#[test]
fn resume_with_a_bad_until() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), OK).unwrap();
    assert!(
        run_in(dir.path(), &["run", "scene.toml", "-o", "out", "--quiet"])
            .status
            .success()
    );
    let before = tree(&dir.path().join("out"));
    let out = run_in(dir.path(), &["resume", "out", "--until=-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("run.end_time"));
    assert_eq!(tree(&dir.path().join("out")), before);
}

#[test]
fn frame_keys() {
    check(
        "unknown field",
        OK,
        &["--set", "output.fields=[\"species\", \"vorticty\"]"],
        &["output.fields", "vorticty", "choose from"],
    );
    check(
        "field twice",
        OK,
        &["--set", "output.fields=[\"speed\", \"speed\"]"],
        &["output.fields", "twice"],
    );
    check(
        "fields not an array",
        OK,
        &["--set", "output.fields=\"speed\""],
        &["output.fields", "array of strings"],
    );
    check(
        "two-fluid field in a cavity",
        OK,
        &["--set", "output.fields=[\"circulation\"]"],
        &["output.fields", "circulation", "rotating_cylinder"],
    );
    check(
        "frame width",
        OK,
        &["--set", "output.frame_width=9000"],
        &["output.frame_width", "[16, 8192]"],
    );
    check(
        "colour map",
        OK,
        &["--set", "output.colormap=\"jet\""],
        &["output.colormap", "viridis"],
    );
    check(
        "background",
        OK,
        &["--set", "output.background=\"grey\""],
        &["output.background", "black", "white"],
    );
    check(
        "annotate not a boolean",
        OK,
        &["--set", "output.annotate=\"yes\""],
        &["output.annotate", "true or false"],
    );
    check(
        "scale bar without annotations",
        OK,
        &[
            "--set",
            "output.scale_bar=true",
            "--set",
            "output.annotate=false",
        ],
        &["output.scale_bar", "output.annotate"],
    );
}

/// `--steps 0` used to set `run.max_steps = 0`, which means "no limit", and so ran to the scene's
/// end time; it is refused (clap's exit 2), for `run` and `resume`.
#[test]
fn zero_steps_is_refused() {
    check("steps 0", OK, &["--steps", "0"], &["--steps", "0"]);
    let out = he4sph()
        .args(["resume", "nowhere", "--steps", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--steps"));
}

/// `--backend` (run and sweep) and `[run] backend` accept cpu, gpu and auto: any other value exits
/// 2 naming the file, the key, the value and the allowed values; the GPU backend with an explicit
/// f64 precision is refused naming `run.precision`.
#[test]
fn backend_other_than_cpu_gpu_auto_is_refused() {
    let allowed = "choose one of cpu, gpu, auto";
    check(
        "--backend quantum",
        OK,
        &["--backend", "quantum"],
        &["scene.toml", "`run.backend`", "\"quantum\"", allowed],
    );
    check(
        "backend key",
        &OK.replace("[run]\n", "[run]\nbackend = \"quantum\"\n"),
        &[],
        &["scene.toml", "`run.backend`", "\"quantum\"", allowed],
    );
    check(
        "backend not a string",
        &OK.replace("[run]\n", "[run]\nbackend = 1\n"),
        &[],
        &["`run.backend`", "must be a string"],
    );
    check(
        "gpu in f64",
        &OK.replace("[run]\n", "[run]\nprecision = \"f64\"\n"),
        &["--backend", "gpu"],
        &[
            "scene.toml",
            "`run.precision`",
            "runs in f32",
            "--backend cpu",
        ],
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), OK).unwrap();
    let out = run_in(
        dir.path(),
        &[
            "sweep",
            "scene.toml",
            "--grid",
            "cavity.resolution=8",
            "--backend",
            "quantum",
            "-o",
            "sw",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains(allowed));
    assert!(!dir.path().join("sw").exists());
}

/// `--backend cpu` runs, records the backend in the scene the run directory keeps, and `resume`
/// reads it from there: a run directory whose scene asks for another backend is refused.
#[test]
fn backend_cpu_runs_and_resume_reads_it_from_the_run() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), OK).unwrap();
    let out = run_in(
        dir.path(),
        &[
            "run",
            "scene.toml",
            "-o",
            "out",
            "--quiet",
            "--backend",
            "cpu",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = json(dir.path().join("out/manifest.json"));
    assert!(m["backend"].as_str().unwrap().starts_with("cpu"), "{m}");
    let kept = std::fs::read_to_string(dir.path().join("out/scene.toml")).unwrap();
    assert!(kept.contains("backend = \"cpu\""), "{kept}");
    std::fs::write(
        dir.path().join("out/scene.toml"),
        kept.replace("backend = \"cpu\"", "backend = \"quantum\""),
    )
    .unwrap();
    let out = run_in(
        dir.path(),
        &["resume", "out", "--quiet", "--until", "0.002"],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("out/scene.toml") && err.contains("`run.backend`") && err.contains("quantum"),
        "{err}"
    );
}

/// The viscous sub-steps out of their range are refused as any key is.
#[test]
fn viscous_substeps_out_of_range_are_refused() {
    check(
        "substeps range",
        OK,
        &["--set", "sph.viscous_substeps=0"],
        &["sph.viscous_substeps"],
    );
    check(
        "substeps range high",
        OK,
        &["--set", "sph.viscous_substeps=65"],
        &["sph.viscous_substeps", "64"],
    );
}

/// `two_fluid.interface_pressure` is the pair pressure itself: not beside `interface_tension`
/// (k·p0), and only for the pair-pressure interface.
#[test]
fn interface_pressure_beside_tension_or_another_model_is_refused() {
    let cyl = "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 20\n[two_fluid]\ninterface_pressure = 0.005\n";
    check(
        "interface_pressure and interface_tension",
        &format!("{cyl}interface_tension = 0.04\n"),
        &[],
        &[
            "two_fluid.interface_pressure",
            "interface_tension",
            "one of",
        ],
    );
    check(
        "interface_pressure with the CSF model",
        &format!("{cyl}interface_model = \"hu_adams_csf\"\n"),
        &[],
        &["two_fluid.interface_pressure", "pair_pressure"],
    );
    check(
        "negative interface_pressure",
        cyl,
        &["--set", "two_fluid.interface_pressure=-1"],
        &["two_fluid.interface_pressure", "-1"],
    );
}

#[test]
fn a_bad_mobility_schedule_is_refused() {
    let cyl = "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 20\n[vortex]\nenabled = true\n";
    for (what, value, want) in [
        (
            "falling times",
            "[[2.0, 1.0], [1.0, 0.0]]",
            &["must rise", "1 s follows 2 s"][..],
        ),
        (
            "a negative mobility",
            "[[0.0, -1.0]]",
            &["mobility -1", "out of range"][..],
        ),
        (
            "a negative time",
            "[[-1.0, 1.0]]",
            &["time -1", "out of range"][..],
        ),
        ("not pairs", "[1.0, 2.0]", &["pairs of numbers"][..]),
        (
            "a pair of strings",
            "[[\"a\", 1.0]]",
            &["pairs of numbers"][..],
        ),
        ("an empty schedule", "[]", &["an empty array"][..]),
    ] {
        let mut expect = vec!["vortex.mobility_schedule"];
        expect.extend_from_slice(want);
        check(
            what,
            &format!("{cyl}mobility_schedule = {value}\n"),
            &[],
            &expect,
        );
    }
    check(
        "mobility beside its schedule",
        &format!("{cyl}mobility = 1.0\nmobility_schedule = [[0.0, 1.0]]\n"),
        &[],
        &["vortex.mobility", "vortex.mobility_schedule", "both set"],
    );
}

#[test]
fn split_with_the_contour_reading_is_refused() {
    check(
        "split with contour",
        "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 20\n[vortex]\nenabled = true\nsplit = true\ncirculation = \"contour\"\n",
        &[],
        &["vortex.split", "contour", "spin"],
    );
}
