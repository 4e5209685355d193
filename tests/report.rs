//! `he4sph analyze` end to end: a short vortex run, a cavity and a Taylor–Green run turned into
//! figures (PNG and SVG) and report.html/report.md; the report's numbers equal the run's tables;
//! two figures against golden images; the page in headless Chromium; bad input refused with
//! exit 2 and nothing written.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{assert_success, he4sph};

/// A short run of the small vortex scene at 60 across (Cω raised so that vortices form within
/// 0.6 s), rows every 0.02 s, frames at both ends.
fn vortex_run(dir: &Path, c_omega: &str) -> PathBuf {
    let run = dir.join(format!("vortex-{c_omega}"));
    let c = format!("spin.c_omega={c_omega}");
    let o = common::run_scene(
        "configs/vortex_lattice_small.toml",
        &run,
        &[
            "--until",
            "0.6",
            "--quiet",
            "--threads",
            "2",
            "--set",
            "cylinder.resolution=60",
            "--set",
            &c,
            "--set",
            "output.interval=0.02",
            "--set",
            "output.frame_every=100000",
            "--set",
            "output.frame_width=300",
            "--set",
            "output.fields=[\"species\"]",
        ],
    );
    assert_success(&o);
    run
}

fn analyze(dirs: &[&Path], out: &Path) -> std::process::Output {
    he4sph()
        .arg("analyze")
        .args(dirs)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

/// The report's key numbers: (quantity, value) from the `numbers` table of report.html.
fn numbers(html: &str) -> Vec<(String, String)> {
    let table = &html[html.find("id=\"numbers\"").expect("numbers table")..];
    let table = &table[..table.find("</table>").unwrap()];
    table
        .split("<tr><td>")
        .skip(1)
        .map(|row| {
            let what = row[..row.find("</td>").unwrap()].to_string();
            let v = &row[row.find("class=\"value\">").unwrap() + 14..];
            (what, v[..v.find("</td>").unwrap()].to_string())
        })
        .collect()
}

fn value(nums: &[(String, String)], what: &str) -> f64 {
    nums.iter()
        .find(|(w, _)| w == what)
        .unwrap_or_else(|| panic!("no `{what}` in the report: {nums:?}"))
        .1
        .parse()
        .unwrap_or_else(|_| panic!("`{what}` is not a number"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-5 * b.abs().max(1e-12)
}

fn png_size(path: &Path) -> (u32, u32, Vec<u8>) {
    common::read_rgb(path)
}

#[test]
fn a_vortex_run_becomes_figures_and_a_report_with_its_own_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let run = vortex_run(dir.path(), "0.3");
    let out = dir.path().join("report");
    let o = analyze(&[&run], &out);
    assert_success(&o);
    for stem in [
        "vortex_count",
        "speed_radius",
        "gamma_histogram",
        "area_histogram",
        "psi6",
        "lattice_over_time",
        "lattice",
        "kinetic_energy",
        "angular_momentum",
        "clustering",
    ] {
        let png = out.join(format!("{stem}.png"));
        let (w, h, rgb) = png_size(&png);
        assert!(w > 400 && h > 300, "{stem}: {w}×{h}");
        // not blank: ink on the white page
        let inked = rgb.chunks(3).filter(|p| p[0] < 200 || p[2] < 200).count();
        assert!(inked > 2000, "{stem}: {inked} inked pixels");
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("</svg>"),
            "{stem}.svg"
        );
        // ink is not enough (axes and labels alone have it): the figure draws data, in colour
        let marks = data_marks(&svg);
        assert!(
            marks >= 1,
            "{stem}.svg: no coloured data mark (axes alone?)"
        );
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        !html.contains("src=\"http"),
        "the report loads something from the network"
    );
    assert!(html.contains("data:image/png;base64,"));
    assert!(
        html.contains("species, step 0"),
        "the first frame is embedded"
    );
    let nums = numbers(&html);
    // every number equals the run's tables
    let m = common::json(run.join("manifest.json"));
    let metrics = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let header: Vec<&str> = metrics.lines().next().unwrap().split(',').collect();
    let last: Vec<f64> = metrics
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let col = |name: &str| last[header.iter().position(|h| *h == name).unwrap()];
    assert!(close(
        value(&nums, "Feynman's count"),
        col("feynman_target")
    ));
    assert!(close(
        value(&nums, "circulation budget ΣΓ/κ"),
        col("circulation_budget")
    ));
    assert!(close(value(&nums, "ψ6 at the end"), col("psi6")));
    assert!(close(
        value(&nums, "lattice defects at the end"),
        col("lattice_defects")
    ));
    // the plateau as its definition says, from the table itself (not the report's function):
    // the mean of n_vortices over the rows of the last quarter of the run's time
    let rows: Vec<Vec<f64>> = metrics
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (t_col, n_col) = (
        header.iter().position(|h| *h == "time").unwrap(),
        header.iter().position(|h| *h == "n_vortices").unwrap(),
    );
    let end = rows.last().unwrap()[t_col];
    let quarter: Vec<f64> = rows
        .iter()
        .filter(|r| r[t_col] >= 0.75 * end)
        .map(|r| r[n_col])
        .collect();
    assert!(
        quarter.len() >= 2,
        "{} rows in the last quarter",
        quarter.len()
    );
    let plateau = quarter.iter().sum::<f64>() / quarter.len() as f64;
    assert!(close(
        value(&nums, "plateau vortex count (mean over the last quarter)"),
        plateau
    ));
    assert!(close(value(&nums, "steps"), m["steps"].as_f64().unwrap()));
    let v = common::json(run.join("validation.json"));
    assert!(close(
        value(&nums, "rigid-rotation slope, superfluid (rad/s)"),
        v["omega_fit_superfluid"].as_f64().unwrap()
    ));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("| Feynman's count |"));
    // two figures against golden images (the run is deterministic)
    for stem in ["vortex_count", "speed_radius"] {
        let (w, h, rgb) = png_size(&out.join(format!("{stem}.png")));
        common::golden_rgb(&format!("report-{stem}"), w, h, &rgb);
    }
    chromium_shows(&out.join("report.html"), dir.path());
    // two runs overlaid, each labelled by the key that differs
    let other = vortex_run(dir.path(), "0.25");
    let both = dir.path().join("both");
    assert_success(&analyze(&[&run, &other], &both));
    let svg = std::fs::read_to_string(both.join("vortex_count.svg")).unwrap();
    // (the keys as the manifest's resolved scene names them: `spin.c_omega` is `cylinder.c_omega`)
    for label in ["cylinder.c_omega=0.3", "cylinder.c_omega=0.25"] {
        assert!(svg.contains(label), "no series labelled {label}");
    }
}

/// Polylines of three points or more, rectangles and dots of a colour other than grey in an SVG
/// chart: the data, where axes, ticks and frames are black or grey.
fn data_marks(svg: &str) -> usize {
    let coloured = |attr: &str, line: &str| {
        line.split(&format!("{attr}=\"#"))
            .nth(1)
            .and_then(|r| r.get(..6))
            .is_some_and(|h| !(h[..2] == h[2..4] && h[2..4] == h[4..]))
    };
    svg.lines()
        .filter(|l| {
            (l.starts_with("<polyline")
                && coloured("stroke", l)
                && l.split("points=\"")
                    .nth(1)
                    .is_some_and(|p| p.split('"').next().unwrap_or("").split(' ').count() >= 3))
                || ((l.starts_with("<rect x=") || l.starts_with("<circle")) && coloured("fill", l))
        })
        .count()
}

/// The report in headless Chromium: a screenshot that is not blank, and no console messages
/// (the page has no script, so any is a resource that failed).
fn chromium_shows(html: &Path, scratch: &Path) {
    let found = Command::new("chromium").arg("--version").output().is_ok();
    if !common::peer(found, "chromium (apt-get install -y chromium)") {
        return;
    }
    let shot = scratch.join("shot.png");
    let o = Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1200,1600",
        ])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", html.display()))
        .env("HOME", scratch)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(shot.is_file(), "no screenshot: {err}");
    let console: Vec<&str> = err.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.is_empty(), "console messages: {console:?}");
    let (w, h, rgb) = common::read_rgb(&shot);
    let (w, h) = (w as usize, h as usize);
    let inked = rgb.chunks(3).filter(|p| p[0] < 200).count();
    assert!(
        inked > w * h / 50,
        "the screenshot is nearly blank: {inked} of {} pixels",
        w * h
    );
    // figures in colour, not only text: the blue of the first series
    let blue = rgb
        .chunks(3)
        .filter(|p| p[2] > 150 && p[0] < 80 && p[1] > 90 && p[1] < 150)
        .count();
    assert!(blue > 200, "no figure colours in the screenshot ({blue})");
}

#[test]
fn cavity_and_taylor_green_runs_get_their_figures() {
    let dir = tempfile::tempdir().unwrap();
    let cav = dir.path().join("cavity");
    let o = common::run_scene(
        "configs/cavity_re100.toml",
        &cav,
        &["--set", "cavity.resolution=20", "--steps", "200", "--quiet"],
    );
    assert_success(&o);
    let out = dir.path().join("cav-report");
    assert_success(&analyze(&[&cav], &out));
    for f in [
        "centreline_u.png",
        "centreline_v.svg",
        "kinetic_energy.png",
        "report.html",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let nums = numbers(&std::fs::read_to_string(out.join("report.html")).unwrap());
    let v = common::json(cav.join("validation.json"));
    assert!(close(value(&nums, "u_rms"), v["u_rms"].as_f64().unwrap()));
    // a run still holding its directory is reported as far as it goes, and says so
    {
        let _held = he4sph::output::lock::RunLock::acquire(&cav).unwrap();
        let going = dir.path().join("going");
        assert_success(&analyze(&[&cav], &going));
        let html = std::fs::read_to_string(going.join("report.html")).unwrap();
        assert!(html.contains("still being written"), "no status line");
    }
    let tg = dir.path().join("tg");
    let o = common::run_scene(
        "configs/taylor_green.toml",
        &tg,
        &[
            "--set",
            "taylor_green.resolution=20",
            "--steps",
            "200",
            "--quiet",
        ],
    );
    assert_success(&o);
    // the default output directory is RUN_DIR/report
    let o = he4sph().arg("analyze").arg(&tg).output().unwrap();
    assert_success(&o);
    assert!(tg.join("report/taylor_green_decay.png").is_file());
    // runs of two kinds are not one report
    let o = analyze(&[&cav, &tg], &dir.path().join("mixed"));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("one kind"));
    assert!(!dir.path().join("mixed").exists());
}

#[test]
fn bad_input_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out");
    let refused = |dirs: &[&Path], expect: &str| {
        let o = analyze(dirs, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{expect}: {err}");
        assert!(err.contains(expect), "`{expect}` not in: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "{expect}: wrote {}", out.display());
    };
    refused(&[&d.join("missing")], "no such directory");
    let empty = d.join("empty");
    std::fs::create_dir(&empty).unwrap();
    refused(&[&empty], "not a run directory");
    // a run with no rows yet
    let fresh = d.join("fresh");
    std::fs::create_dir(&fresh).unwrap();
    std::fs::write(
        fresh.join("manifest.json"),
        r#"{"status": "running", "scene": {"kind": "cavity", "name": "x"}}"#,
    )
    .unwrap();
    std::fs::write(fresh.join("metrics.csv"), "step,time,dt\n").unwrap();
    refused(&[&fresh], "no rows");
    // a damaged table
    std::fs::write(
        fresh.join("metrics.csv"),
        "step,time,dt\n0,0,1\n1,0.1\n2,0.2,1\n",
    )
    .unwrap();
    refused(&[&fresh], "line 3");
    std::fs::write(fresh.join("manifest.json"), "{ not json").unwrap();
    refused(&[&fresh], "not valid JSON");
    // several runs and no -o
    let o = he4sph()
        .arg("analyze")
        .arg(&empty)
        .arg(&fresh)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("-o"));
}

#[test]
fn a_sweep_becomes_error_against_cost_with_its_pareto_front() {
    let dir = tempfile::tempdir().unwrap();
    let sw = dir.path().join("sweep");
    let o = he4sph()
        .arg("sweep")
        .arg(common::root("configs/cavity_re100.toml"))
        .args(["--grid", "cavity.resolution=16,24", "--steps", "100", "-o"])
        .arg(&sw)
        .output()
        .unwrap();
    assert_success(&o);
    let o = he4sph().arg("analyze").arg(&sw).output().unwrap();
    assert_success(&o);
    for f in [
        "sweep_u_rms.png",
        "sweep_u_rms.svg",
        "sweep_v_max.png",
        "report.html",
        "report.md",
    ] {
        assert!(sw.join("report").join(f).is_file(), "{f}");
    }
    let nums = numbers(&std::fs::read_to_string(sw.join("report/report.html")).unwrap());
    assert_eq!(value(&nums, "sweep points"), 2.0);
    assert!(nums
        .iter()
        .any(|(w, _)| w.starts_with("front of u_rms: cavity.resolution=")));
}
