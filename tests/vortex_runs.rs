//! Runs with vortex dynamics end to end: a resumed run matches the uninterrupted one bit for bit
//! (the vortex state rides in the checkpoint), the thread count does not change the result, the
//! extremes run without NaN or are refused with a reason, and bad input exits 2 writing nothing.

mod common;
use common::*;

use std::path::Path;

/// A small cylinder whose normal fluid is half the particles, so that clusters and vortices
/// exist from the first detection; detection every 3 steps, so that a checkpoint falls between
/// detections.
const SCENE: &str = r#"
[scene]
kind = "rotating_cylinder"
[cylinder]
diameter = 0.2
omega = 5.0
resolution = 40
initial_state = "rigid"
[helium]
rho_s_fraction = 0.5
kappa = 0.01
[two_fluid]
eta = 1.364e-5
[spin]
c_omega = 0.09
[vortex]
enabled = true
detect_every = 3
[output]
interval = 0.004
checkpoint_every = 100
"#;

fn write_scene(dir: &Path) {
    std::fs::write(dir.join("v.toml"), SCENE).unwrap();
}

fn run(dir: &Path, args: &[&str]) -> std::process::Output {
    let out = run_in(dir, args);
    assert_success(&out);
    out
}

#[test]
fn resume_with_vortex_dynamics_is_bit_for_bit() {
    resumes_bit_for_bit("spin", "vortex.mobility=0");
}

#[test]
fn resume_with_the_contour_reading_is_bit_for_bit() {
    resumes_bit_for_bit("contour", "vortex.mobility=0");
}

/// `vortex.mobility` moves the members at the end of the force evaluation, from forces that the
/// checkpoint keeps: a resumed run drifts as the original did.
#[test]
fn resume_with_the_vortex_mobility_is_bit_for_bit() {
    resumes_bit_for_bit("spin", "vortex.mobility=1");
}

/// `vortex.mobility_schedule`: μ follows the simulated time, which the checkpoint keeps; a
/// schedule that changes μ at every step resumes to the same bits.
#[test]
fn resume_with_a_mobility_schedule_is_bit_for_bit() {
    resumes_bit_for_bit("spin", "vortex.mobility_schedule=[[0.0, 2.0], [1.0, 0.0]]");
}

fn resumes_bit_for_bit(reading: &str, mob: &str) {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_scene(d);
    let set = format!("vortex.circulation=\"{reading}\"");
    let mobile = !mob.ends_with("=0");
    let s = ["--set", set.as_str(), "--set", mob];
    let full = ["run", "v.toml", "-o", "full", "--quiet", "--steps", "250"];
    run(d, &[&full[..], &s].concat());
    // stopped at 200 (a checkpoint between detections: 200 is not a multiple of 3), resumed
    let part = ["run", "v.toml", "-o", "part", "--quiet", "--steps", "200"];
    run(d, &[&part[..], &s].concat());
    run(d, &["resume", "part", "--quiet", "--steps", "250"]);
    let (a, b) = (
        json(d.join("full/manifest.json")),
        json(d.join("part/manifest.json")),
    );
    assert_eq!(a["final_state_sha256"], b["final_state_sha256"]);
    for f in ["metrics.csv", "vortices.csv"] {
        let (x, y) = (
            std::fs::read_to_string(d.join("full").join(f)).unwrap(),
            std::fs::read_to_string(d.join("part").join(f)).unwrap(),
        );
        assert_eq!(x, y, "{f} differs after resume");
    }
    // the run had vortices and clusters, and applied their forces
    let table = std::fs::read_to_string(d.join("full/vortices.csv")).unwrap();
    let vortices = table
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(6) == Some("1"))
        .count();
    assert!(vortices > 0, "no vortex in the test scene:\n{table}");
    let stages = a["stage_seconds"].as_object().unwrap();
    assert!(stages.contains_key("vortex_detect") && stages.contains_key("vortex_forces"));
    let terms: Vec<&str> = a["terms"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|t| t.as_str())
        .collect();
    for t in ["vortex_detection", "magnus", "vortex_interaction"] {
        assert!(terms.contains(&t), "{terms:?}");
    }
    assert_eq!(terms.contains(&"vortex_mobility"), mobile, "{terms:?}");
}

#[test]
fn switched_off_forces_are_absent_from_the_step() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_scene(d);
    let off = [
        "run",
        "v.toml",
        "-o",
        "off",
        "--quiet",
        "--steps",
        "30",
        "--set",
        "physics.magnus=false",
        "--set",
        "physics.vortex_interaction=false",
    ];
    run(d, &off);
    let m = json(d.join("off/manifest.json"));
    let terms: Vec<&str> = m["terms"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|t| t.as_str())
        .collect();
    assert!(terms.contains(&"vortex_detection"));
    assert!(
        !terms.contains(&"magnus") && !terms.contains(&"vortex_interaction"),
        "{terms:?}"
    );
    let table = std::fs::read_to_string(d.join("off/vortices.csv")).unwrap();
    for l in table.lines().skip(1) {
        let f: Vec<f64> = l
            .split(',')
            .skip(11)
            .take(4)
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(f, vec![0.0; 4], "a force with both switched off: {l}");
    }
}

#[test]
fn thread_count_does_not_change_the_result() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_scene(d);
    run(
        d,
        &[
            "run",
            "v.toml",
            "-o",
            "one",
            "--quiet",
            "--steps",
            "60",
            "--threads",
            "1",
        ],
    );
    run(
        d,
        &[
            "run",
            "v.toml",
            "-o",
            "two",
            "--quiet",
            "--steps",
            "60",
            "--threads",
            "2",
        ],
    );
    let (a, b) = (
        json(d.join("one/manifest.json")),
        json(d.join("two/manifest.json")),
    );
    assert_eq!(a["final_state_sha256"], b["final_state_sha256"]);
    assert_eq!(
        std::fs::read_to_string(d.join("one/vortices.csv")).unwrap(),
        std::fs::read_to_string(d.join("two/vortices.csv")).unwrap()
    );
}

#[test]
fn quadtree_and_mesh_runs_agree() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_scene(d);
    run(
        d,
        &["run", "v.toml", "-o", "mesh", "--quiet", "--steps", "30"],
    );
    run(
        d,
        &[
            "run",
            "v.toml",
            "-o",
            "tree",
            "--quiet",
            "--steps",
            "30",
            "--set",
            "vortex.method=\"quadtree\"",
        ],
    );
    let (a, b) = (
        json(d.join("mesh/manifest.json")),
        json(d.join("tree/manifest.json")),
    );
    assert_eq!(a["final_state_sha256"], b["final_state_sha256"]);
}

/// The extremes of SPEC §4: each runs without NaN (exit 0) or is refused with a reason (exit 2).
#[test]
fn extremes_run_or_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_scene(d);
    let runs: &[(&str, &[&str])] = &[
        ("a budget far above Feynman's count", &["spin.c_omega=3.0"]),
        (
            "the same at the paper's fractions",
            &["spin.c_omega=3.0", "helium.rho_s_fraction=0.834"],
        ),
        (
            "no rotation",
            &["cylinder.omega=0.0", "cylinder.initial_state=\"rest\""],
        ),
        (
            "the paper's normal fraction, so few clusters",
            &["helium.rho_s_fraction=0.834"],
        ),
        (
            "two vortices closer than ξh + dp (a huge ξh)",
            &["vortex.xi_h=0.1"],
        ),
        ("almost all normal fluid", &["helium.rho_s_fraction=0.02"]),
        ("almost all superfluid", &["helium.rho_s_fraction=0.98"]),
        ("detection every 100 steps", &["vortex.detect_every=100"]),
        (
            "the vorticity reading of Γ",
            &["vortex.circulation=\"vorticity\""],
        ),
        (
            "the contour reading of Γ",
            &["vortex.circulation=\"contour\""],
        ),
    ];
    for (k, (what, sets)) in runs.iter().enumerate() {
        let out_dir = format!("x{k}");
        let mut args = vec!["run", "v.toml", "-o", &out_dir, "--quiet", "--steps", "120"];
        for s in *sets {
            args.push("--set");
            args.push(s);
        }
        let out = run_in(d, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !err.contains("NaN") && !err.contains("panicked"),
            "{what}: {err}"
        );
        // a run that the vortex forces drive past the sound speed stops at once and says why
        assert!(
            out.status.success()
                || (out.status.code() == Some(3)
                    && err.contains("vortex forces")
                    && err.contains("spin.c_omega")),
            "{what}: {err}"
        );
    }
    std::fs::write(
        d.join("n.toml"),
        SCENE.replace("rho_s_fraction = 0.5\n", ""),
    )
    .unwrap();
    for (what, file, set, key) in [
        (
            "no normal fluid",
            "v.toml",
            "helium.rho_s_fraction=1.0",
            "helium.rho_s_fraction",
        ),
        (
            "no superfluid",
            "n.toml",
            "helium.rho_n_fraction=1.0",
            "helium.rho_n_fraction",
        ),
    ] {
        let out = run_in(d, &["run", file, "-o", "refused", "--quiet", "--set", set]);
        assert_eq!(out.status.code(), Some(2), "{what}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(key), "{what}");
        assert!(!d.join("refused").exists());
    }
}

#[test]
fn bad_vortex_input_exits_2_and_writes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    write_scene(d);
    std::fs::write(
        d.join("cavity.toml"),
        "[scene]\nkind = \"cavity\"\n[vortex]\nenabled = true\n",
    )
    .unwrap();
    std::fs::write(
        d.join("off.toml"),
        SCENE.replace("enabled = true", "enabled = false"),
    )
    .unwrap();
    let before = tree(d);
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["run", "v.toml", "--set", "vortex.q=0"],
            &["vortex.q", "0"],
        ),
        (&["run", "v.toml", "--set", "vortex.q=1000"], &["vortex.q"]),
        (
            &["run", "v.toml", "--set", "vortex.detect_every=0"],
            &["vortex.detect_every"],
        ),
        (
            &["run", "v.toml", "--set", "vortex.xi_h=-1"],
            &["vortex.xi_h"],
        ),
        (
            &["run", "v.toml", "--set", "vortex.circulation=\"curl\""],
            &["vortex.circulation", "spin", "vorticity"],
        ),
        (
            &[
                "run",
                "v.toml",
                "--set",
                "vortex.interaction_circulation=\"half\"",
            ],
            &["vortex.interaction_circulation", "full", "capped"],
        ),
        (
            &["run", "v.toml", "--set", "vortex.enable=true"],
            &["vortex.enable"],
        ),
        (
            &["run", "v.toml", "--set", "vortex.mobility=-0.5"],
            &["vortex.mobility", "-0.5"],
        ),
        (
            &["run", "cavity.toml"],
            &["vortex.enabled", "rotating_cylinder"],
        ),
        (
            &["calibrate", "v.toml", "--c-omega", "0.05"],
            &["--c-omega", "two values"],
        ),
        (
            &["calibrate", "v.toml", "--c-omega", "0.05,0.05"],
            &["must differ"],
        ),
        (&["calibrate", "v.toml", "--c-omega", "0.05,-1"], &["-1"]),
        (
            &["calibrate", "off.toml", "--c-omega", "0.05,0.09"],
            &["vortex.enabled"],
        ),
    ];
    let mut failed = vec![];
    for (args, want) in cases {
        let out = run_in(d, args);
        let err = String::from_utf8_lossy(&out.stderr);
        if out.status.code() != Some(2)
            || !want.iter().all(|w| err.contains(w))
            || err.contains("panicked")
        {
            failed.push(format!("{args:?}: exit {:?}: {err}", out.status.code()));
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
    assert_eq!(before, tree(d), "a refused command wrote something");
}

/// Calibration with the same plateau at both values is refused after the runs, naming why.
#[test]
fn calibrate_with_equal_counts_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    // no clusters at all in 20 steps of the paper's fractions from rest: both plateaus are 0
    std::fs::write(
        d.join("z.toml"),
        SCENE
            .replace("rho_s_fraction = 0.5", "rho_s_fraction = 0.834")
            .replace("\"rigid\"", "\"rest\""),
    )
    .unwrap();
    let out = run_in(
        d,
        &[
            "calibrate",
            "z.toml",
            "--c-omega",
            "0.05,0.09",
            "--steps",
            "20",
            "-o",
            "cal",
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("same plateau"));
    let cal = std::fs::read_to_string(d.join("cal/calibration.csv")).unwrap();
    assert_eq!(cal.lines().count(), 3, "{cal}");
}

/// The manifest's `particles_per_quantum` (issue 33's diagnostics): qκ/(2ω0 dp²), with ω0 the
/// manifest's own spin and dp = D/resolution; absent (null) without vortex dynamics.
#[test]
fn the_manifest_gives_particles_per_quantum() {
    let tmp = tempfile::tempdir().unwrap();
    write_scene(tmp.path());
    run(
        tmp.path(),
        &["run", "v.toml", "-o", "v", "--steps", "3", "--quiet"],
    );
    let m = json(tmp.path().join("v/manifest.json"));
    let omega0 = m["two_fluid"]["spin_omega0"].as_f64().unwrap();
    let dp = 0.2 / 40.0;
    let expected = 0.01 / (2.0 * omega0 * dp * dp);
    let got = m["particles_per_quantum"].as_f64().unwrap();
    assert!(
        (got / expected - 1.0).abs() < 1e-12,
        "{got} against {expected}"
    );
    assert!(got > 1.0 && got < 1e4, "{got}");
    run(
        tmp.path(),
        &[
            "run",
            "v.toml",
            "-o",
            "off",
            "--steps",
            "3",
            "--quiet",
            "--set",
            "vortex.enabled=false",
        ],
    );
    assert!(json(tmp.path().join("off/manifest.json"))["particles_per_quantum"].is_null());
}

/// Rows of a CSV as maps of column to cell.
fn rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn f(r: &std::collections::HashMap<String, String>, k: &str) -> f64 {
    r[k].parse().unwrap_or(f64::NAN)
}

/// Issue 33's diagnostics, each against what vortices.csv says of the same row: ΣΓ/2ΩA is
/// ΣΓ/κ of the row's vortices times one constant; the noise is the rms of their motion about the
/// rotation fitted to it; Γ/κ at birth is at least one quantum and stays with its id;
/// the events are rates ≥ 0 and some happen; the equilibrium's ψ6 is there where ψ6 is. The
/// mutual-friction drag is zero unless asked for, and opposes the vortices' relative motion.
#[test]
fn the_diagnostics_agree_with_the_vortex_table() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write_scene(d);
    run(
        d,
        &["run", "v.toml", "-o", "v", "--steps", "250", "--quiet"],
    );
    let damped = [
        "run",
        "v.toml",
        "-o",
        "damped",
        "--steps",
        "250",
        "--quiet",
        "--set",
        "vortex.damping=\"mutual_friction\"",
    ];
    run(d, &damped);
    let m = rows(&d.join("v/metrics.csv"));
    let v = rows(&d.join("v/vortices.csv"));
    let mut ratio = vec![];
    let mut events = 0.0;
    let (mut flicker, mut row_sum) = (0.0, 0.0);
    for r in &m[1..] {
        let t = &r["time"];
        let here: Vec<_> = v
            .iter()
            .filter(|x| &x["time"] == t && x["vortex"] == "1")
            .collect();
        let sum: f64 = here.iter().map(|x| f(x, "gamma_over_kappa")).sum();
        if sum > 0.0 {
            ratio.push(f(r, "stokes_ratio") / sum);
        }
        for k in ["births", "deaths", "mergers", "splits"] {
            assert!(f(r, k) >= 0.0, "{k} {}", r[k]);
            events += f(r, k);
        }
        let rows_events: f64 = ["births", "deaths", "mergers", "splits"]
            .iter()
            .map(|k| f(r, k))
            .sum();
        assert!(f(r, "detection_events") >= 0.0);
        flicker += f(r, "detection_events");
        row_sum += rows_events;
        // the noise from the table's centres and motions
        let (mut l, mut i2) = (0.0, 0.0);
        for x in &here {
            let (px, py, u, w) = (f(x, "x"), f(x, "y"), f(x, "motion_x"), f(x, "motion_y"));
            l += px * w - py * u;
            i2 += px * px + py * py;
        }
        if !here.is_empty() {
            let om = l / i2;
            let s: f64 = here
                .iter()
                .map(|x| {
                    let (px, py, u, w) = (f(x, "x"), f(x, "y"), f(x, "motion_x"), f(x, "motion_y"));
                    (u + om * py).powi(2) + (w - om * px).powi(2)
                })
                .sum();
            let noise = (s / here.len() as f64).sqrt();
            assert!(
                (f(r, "vortex_noise") / noise - 1.0).abs() < 1e-4,
                "{} against {noise}",
                r["vortex_noise"]
            );
            assert!((f(r, "vortex_rotation") / om - 1.0).abs() < 1e-4);
        }
        // (a few points all lie on their hull: ψ6 0, as for the run's own centres)
        let e = f(r, "psi6_equilibrium");
        assert!((0.0..=1.0).contains(&e), "{e}");
        if f(r, "n_vortices") >= 10.0 {
            assert!(e > 0.0, "{e}");
        }
    }
    assert!(ratio.len() > 3, "too few rows with vortices");
    for q in &ratio {
        assert!((q / ratio[0] - 1.0).abs() < 1e-5, "{ratio:?}");
    }
    assert!(events > 0.0, "no tracking event in 250 steps");
    // (a cluster whose members all change slowly is one id at every detection and a birth and
    // a death between rows far apart, so neither sum bounds the other)
    assert!(flicker > 0.0 && row_sum > 0.0, "{flicker} {row_sum}");
    // Γ at birth: the first vortex row of each id, kept after
    let mut born: std::collections::HashMap<String, String> = Default::default();
    let mut checked = 0;
    for x in &v {
        if x["vortex"] == "1" {
            let g = born
                .entry(x["id"].clone())
                .or_insert_with(|| x["gamma_at_birth"].clone());
            assert_eq!(&x["gamma_at_birth"], g, "id {}", x["id"]);
            assert!(f(x, "gamma_at_birth") >= 1.0);
            checked += 1;
        }
        assert_eq!((f(x, "damping_x"), f(x, "damping_y")), (0.0, 0.0));
    }
    assert!(checked > 0);
    // damped: a drag against each vortex's motion relative to the superfluid, and another state
    let dv = rows(&d.join("damped/vortices.csv"));
    let mut dragged = 0;
    for x in dv.iter().filter(|x| x["vortex"] == "1") {
        let (dx, dy) = (f(x, "damping_x"), f(x, "damping_y"));
        let (wx, wy) = (f(x, "motion_x") - f(x, "vx"), f(x, "motion_y") - f(x, "vy"));
        if wx.hypot(wy) > 0.0 {
            assert!(dx * wx + dy * wy < 0.0, "drag {dx},{dy} along {wx},{wy}");
            dragged += 1;
        }
    }
    assert!(dragged > 0);
    let (a, b) = (
        json(d.join("v/manifest.json")),
        json(d.join("damped/manifest.json")),
    );
    assert_ne!(a["final_state_sha256"], b["final_state_sha256"]);
}

/// A run whose tables an earlier version began (fewer columns: the diagnostics appended since)
/// resumes with its own columns, and its rows are those of the uninterrupted run cut to them.
#[test]
fn a_run_begun_with_fewer_columns_resumes_with_them() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write_scene(d);
    run(
        d,
        &["run", "v.toml", "-o", "full", "--quiet", "--steps", "250"],
    );
    run(
        d,
        &["run", "v.toml", "-o", "part", "--quiet", "--steps", "200"],
    );
    // every line of a table less its last `drop` fields
    let less = |text: &str, drop: usize| -> String {
        text.lines()
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                f[..f.len() - drop].join(",") + "\n"
            })
            .collect()
    };
    let cut = |file: &str, drop: usize| {
        let p = d.join("part").join(file);
        let text = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, less(&text, drop)).unwrap();
    };
    cut("metrics.csv", 9);
    cut("vortices.csv", 5);
    run(d, &["resume", "part", "--quiet", "--steps", "250"]);
    for (file, drop) in [("metrics.csv", 9), ("vortices.csv", 5)] {
        let full = std::fs::read_to_string(d.join("full").join(file)).unwrap();
        let want = less(&full, drop);
        assert_eq!(
            std::fs::read_to_string(d.join("part").join(file)).unwrap(),
            want,
            "{file}"
        );
    }
}

/// `he4sph lattice` on a vortex run: the row's vortices as run and relaxed in place, the force
/// the vortex model leaves on them and its persistence; a run without vortex dynamics and a
/// directory that is not a run are refused with exit 2.
#[test]
fn the_lattice_command_reads_a_vortex_run_and_refuses_others() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    write_scene(d);
    run(
        d,
        &["run", "v.toml", "-o", "v", "--steps", "150", "--quiet"],
    );
    let out = run(d, &["lattice", "v", "--window", "0.2", "--steps", "500"]);
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "as run:",
        "relaxed in place:",
        "500 overdamped steps",
        "relaxed from random:",
        "persistence over the",
    ] {
        assert!(text.contains(want), "{want}: {text}");
    }
    let n: usize = text
        .split(" vortices (Γ ≥ qκ)")
        .next()
        .and_then(|h| h.rsplit(' ').next())
        .and_then(|w| w.parse().ok())
        .expect("the vortex count");
    let v = rows(&d.join("v/vortices.csv"));
    let last = v.last().expect("rows")["time"].clone();
    let at_last = v
        .iter()
        .filter(|r| r["time"] == last && r["vortex"] == "1")
        .count();
    assert_eq!(n, at_last, "{text}");
    std::fs::write(
        d.join("c.toml"),
        "[scene]\nkind = \"cavity\"\n[cavity]\nresolution = 12\n",
    )
    .unwrap();
    run(d, &["run", "c.toml", "-o", "c", "--steps", "2", "--quiet"]);
    for (dir, want) in [
        ("c", "no vortex dynamics"),
        ("nothing", "not a run directory"),
    ] {
        let out = run_in(d, &["lattice", dir]);
        assert_eq!(out.status.code(), Some(2), "{dir}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{dir}: {err}");
    }
}

/// `vortex.mobility_schedule`: held at its one value it is that constant μ, bit for bit; zero
/// until a time past the run's end it is the paper's model, bit for bit; and a spell of μ that
/// ends within the run moves the members during the spell only.
#[test]
fn a_mobility_schedule_moves_the_members_during_its_spell_only() {
    use he4sph::backend::cpu::CpuBackend;
    use he4sph::backend::Backend;
    let run = |key: &str, steps: usize| {
        let s = four_discs::<f64>(&[key.to_string()]);
        let mut b = CpuBackend::new(s.params, s.particles).unwrap();
        for _ in 0..steps {
            b.step().unwrap();
        }
        b
    };
    let same = |a: &CpuBackend<f64>, b: &CpuBackend<f64>| {
        a.particles.id == b.particles.id
            && a.particles.x == b.particles.x
            && a.particles.y == b.particles.y
            && a.particles.vx == b.particles.vx
    };
    let paper = run("vortex.mobility=0", 12);
    let constant = run("vortex.mobility=1", 12);
    assert!(!same(&paper, &constant), "μ = 1 moved nothing");
    assert!(same(
        &constant,
        &run("vortex.mobility_schedule=[[0.5, 1.0]]", 12)
    ));
    let t_end = paper.time();
    let late = format!(
        "vortex.mobility_schedule=[[0, 0], [{}, 0], [{}, 1]]",
        2.0 * t_end,
        3.0 * t_end
    );
    assert!(
        same(&paper, &run(&late, 12)),
        "a spell after the run moved the members"
    );
    // a spell over the first 6 steps, then none: the last 6 steps move as the paper's do
    let six = run("vortex.mobility=0", 6).time();
    let spell = run(
        &format!(
            "vortex.mobility_schedule=[[{six}, 1], [{}, 0]]",
            six * 1.000001
        ),
        12,
    );
    let hot6 = run("vortex.mobility=1", 6);
    let spell6 = run(
        &format!(
            "vortex.mobility_schedule=[[{six}, 1], [{}, 0]]",
            six * 1.000001
        ),
        6,
    );
    assert!(
        same(&hot6, &spell6),
        "the spell's steps are the constant μ's"
    );
    assert!(!same(&spell, &paper) && !same(&spell, &constant));
}

/// `vortex.mobility` μ: one step from the same state moves each vortex's members by exactly
/// μ (F_Magnus + F_interaction) / (ρs qκ) × dt more than the paper's model does, and nothing
/// else: the members' velocities (Σ m v), the other particles and the forces are the same.
#[test]
fn mobility_moves_the_members_of_vortices_and_nothing_else() {
    use he4sph::backend::cpu::CpuBackend;
    use he4sph::backend::Backend;
    let step = |mobility: f64| {
        let s = four_discs::<f64>(&[format!("vortex.mobility={mobility}")]);
        let mut b = CpuBackend::new(s.params, s.particles).unwrap();
        let dt = b.dt();
        b.step().unwrap();
        (b, dt)
    };
    let ((paper, dt), (mobile, dt1)) = (step(0.0), step(1.0));
    assert_eq!(dt, dt1);
    let vp = mobile.params().vortex.clone().unwrap();
    let (pa, pm) = (&paper.particles, &mobile.particles);
    assert_eq!(pa.id, pm.id, "the same order");
    let state = mobile.vortices().unwrap();
    assert_eq!(state.clusters, paper.vortices().unwrap().clusters);
    let mut drift = std::collections::HashMap::new();
    for c in &state.clusters {
        let u = c.drift(&vp, mobile.time());
        for &id in &c.ids {
            drift.insert(id, u);
        }
    }
    let moved = state
        .clusters
        .iter()
        .filter(|c| c.is_vortex(vp.q * vp.kappa))
        .count();
    assert!(
        moved > 0,
        "no vortex among {} clusters",
        state.clusters.len()
    );
    let mut shifted = 0;
    for i in 0..pa.len() {
        let (ux, uy) = drift.get(&pa.id[i]).copied().unwrap_or((0.0, 0.0));
        if ux != 0.0 || uy != 0.0 {
            shifted += 1;
            // a drift of a few percent of a spacing per hundred steps: far above round-off
            assert!(ux.hypot(uy) * dt > 1e-9 * vp.dp, "{ux} {uy}");
        }
        let (dx, dy) = (pm.x[i] - pa.x[i], pm.y[i] - pa.y[i]);
        assert!(
            (dx - ux * dt).abs() <= 1e-15 && (dy - uy * dt).abs() <= 1e-15,
            "particle {}: moved ({dx}, {dy}) against ({}, {})",
            pa.id[i],
            ux * dt,
            uy * dt
        );
        assert_eq!(
            (pa.vx[i], pa.vy[i]),
            (pm.vx[i], pm.vy[i]),
            "velocity of {}",
            pa.id[i]
        );
    }
    assert!(shifted > 0);
}
