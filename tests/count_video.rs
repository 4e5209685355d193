//! `he4sph count` and `he4sph video` end to end: tables from a rendered run with cm² and
//! circulations, bad input refused with exit 2 and no output written, and a movie whose frame
//! count ffprobe confirms.

mod common;

use std::process::Command;

use common::{assert_success, he4sph};

/// A short rotating run with species and circulation frames at steps 0, 300 and 600.
fn rendered_run(dir: &std::path::Path) -> Option<std::path::PathBuf> {
    let run = dir.join("run");
    if !common::run_with_frames(&run, 600, 300, 400, &["species", "circulation"], &[]) {
        return None;
    }
    let m = common::json(run.join("manifest.json"));
    assert_eq!(m["frames"]["frames_written"], 6);
    Some(run)
}

#[test]
fn count_writes_imagej_columns_with_area_and_circulation() {
    let dir = tempfile::tempdir().unwrap();
    let Some(run) = rendered_run(dir.path()) else {
        return;
    };
    let frames = run.join("frames");
    let results = dir.path().join("results.csv");
    let summary = dir.path().join("summary.csv");
    let out = he4sph()
        .arg("count")
        .arg(frames.join("species_00000600.png"))
        .args(["--dark", "--min-area", "2", "--results"])
        .arg(&results)
        .arg("--summary")
        .arg(&summary)
        .arg("--circulation")
        .arg(frames.join("circulation_00000600.png"))
        .output()
        .unwrap();
    assert_success(&out);
    let text = std::fs::read_to_string(&results).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        " ,Area,X,Y,Perim.,Circ.,Area_cm2,Circulation,Circulation_over_kappa,Label"
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert!(rows.len() > 100, "{} particles", rows.len());
    let meta = common::json(frames.join("species_00000600.json"));
    let cmpp = meta["cm_per_pixel"].as_f64().unwrap();
    let kappa = meta["kappa"].as_f64().unwrap();
    let mut total_gamma = 0.0;
    for r in &rows {
        let area: f64 = r[1].parse().unwrap();
        let cm2: f64 = r[6].parse().unwrap();
        assert!((cm2 / (area * cmpp * cmpp) - 1.0).abs() < 1e-5);
        let g: f64 = r[7].parse().unwrap();
        let gk: f64 = r[8].parse().unwrap();
        assert!(g > 0.0 && (gk - g / kappa).abs() < 1e-3 * gk.max(1.0));
        total_gamma += g;
        assert_eq!(r[9], "species_00000600.png");
    }
    // Every normal particle is in some blob: the blob circulations add up to 2ω0 Σ V over them.
    let m = common::json(run.join("manifest.json"));
    let omega0 = m["two_fluid"]["spin_omega0"].as_f64().unwrap();
    let s = he4sph::run::load_snapshot(&run).unwrap();
    let want: f64 = (0..s.x.len())
        .filter(|&k| s.kind[k] == he4sph::sph::state::Kind::Normal)
        .map(|k| 2.0 * omega0 * s.mass[k] / s.rho[k])
        .sum();
    assert!(
        (total_gamma / want - 1.0).abs() < 2e-3,
        "{total_gamma} vs {want}"
    );
    let sum = std::fs::read_to_string(&summary).unwrap();
    assert!(sum.starts_with("Slice,Count,Total Area,Average Size,%Area,Threshold,Level"));
    assert!(sum
        .lines()
        .nth(1)
        .unwrap()
        .contains(&format!(",{},", rows.len())));
}

#[test]
fn count_refuses_bad_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let not_png = dir.path().join("fake.png");
    std::fs::write(&not_png, b"GIF89a not a png").unwrap();
    let results = dir.path().join("r.csv");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["missing.png".into()], "missing.png"),
        (vec![not_png.display().to_string()], "not a readable PNG"),
        (
            vec![
                not_png.display().to_string(),
                "--threshold".into(),
                "triangle".into(),
            ],
            "expected default, otsu",
        ),
        (
            vec![
                not_png.display().to_string(),
                "--threshold".into(),
                "256".into(),
            ],
            "level 0-255",
        ),
        (
            vec![
                not_png.display().to_string(),
                "--circularity".into(),
                "0.9-0.2".into(),
            ],
            "MIN <= MAX",
        ),
        (
            vec![
                not_png.display().to_string(),
                "--min-area".into(),
                "9".into(),
                "--max-area".into(),
                "3".into(),
            ],
            "below --min-area",
        ),
        (
            vec![
                not_png.display().to_string(),
                "--circulation".into(),
                not_png.display().to_string(),
            ],
            "not a readable PNG",
        ),
    ];
    for (args, needle) in cases {
        let out = he4sph()
            .arg("count")
            .args(&args)
            .arg("--results")
            .arg(&results)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!results.exists(), "{args:?} wrote results");
    }
}

#[test]
fn count_refuses_a_circulation_frame_without_sidecar_or_of_another_size() {
    let dir = tempfile::tempdir().unwrap();
    let Some(run) = rendered_run(dir.path()) else {
        return;
    };
    let frames = run.join("frames");
    // An 8-bit image is no circulation frame.
    let out = he4sph()
        .arg("count")
        .arg(frames.join("species_00000000.png"))
        .arg("--circulation")
        .arg(frames.join("species_00000000.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("16-bit grey"));
    // A 16-bit frame without its sidecar.
    let lone = dir.path().join("lone.png");
    std::fs::copy(frames.join("circulation_00000000.png"), &lone).unwrap();
    let out = he4sph()
        .arg("count")
        .arg(frames.join("species_00000000.png"))
        .arg("--circulation")
        .arg(&lone)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no sidecar"));
}

fn has(cmd: &str) -> bool {
    common::peer(
        Command::new(cmd).arg("-version").output().is_ok(),
        &format!("{cmd} (apt-get install -y ffmpeg)"),
    )
}

#[test]
fn video_has_one_frame_per_rendered_step() {
    if !has("ffmpeg") || !has("ffprobe") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let Some(run) = rendered_run(dir.path()) else {
        return;
    };
    let movie = dir.path().join("species.mp4");
    let out = he4sph()
        .arg("video")
        .arg(&run)
        .args(["--field", "species", "--fps", "5", "-o"])
        .arg(&movie)
        .output()
        .unwrap();
    assert_success(&out);
    let probe = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-select_streams",
            "v:0",
            "-show_entries",
        ])
        .args(["stream=nb_read_frames,codec_name,pix_fmt", "-of", "csv=p=0"])
        .arg(&movie)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&probe.stdout);
    assert_eq!(text.trim(), "h264,yuv420p,3", "{text}");
    // No frames of that field: exit 2, nothing written.
    let none = dir.path().join("none.mp4");
    let out = he4sph()
        .arg("video")
        .arg(&run)
        .args(["--field", "speed", "-o"])
        .arg(&none)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(!none.exists());
}

#[test]
fn video_without_ffmpeg_says_how_to_install_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("frames")).unwrap();
    std::fs::write(dir.path().join("frames/species_00000000.png"), b"x").unwrap();
    let out = he4sph()
        .env("PATH", dir.path())
        .arg("video")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("apt-get install -y ffmpeg"));
    assert!(!dir.path().join("species.mp4").exists());
}

/// A TIFF stack is counted slice by slice (issue 18): page k holds k bright 3×3 squares, and the
/// tables carry a `Slice` column (results) and one `FILE:SLICE` row per slice (summary).
#[test]
fn count_analyses_a_tiff_stack_slice_by_slice() {
    use tiff::encoder::{colortype, TiffEncoder};
    let dir = tempfile::tempdir().unwrap();
    let stack = dir.path().join("stack.tif");
    let (w, h) = (40u32, 10u32);
    {
        let f = std::io::BufWriter::new(std::fs::File::create(&stack).unwrap());
        let mut enc = TiffEncoder::new(f).unwrap();
        for k in 1..=3u32 {
            let mut px = vec![100u16; (w * h) as usize];
            for s in 0..k {
                for y in 3..6 {
                    for x in 2 + 8 * s..5 + 8 * s {
                        px[(y * w + x) as usize] = 900 + 100 * k as u16;
                    }
                }
            }
            enc.write_image::<colortype::Gray16>(w, h, &px).unwrap();
        }
    }
    let results = dir.path().join("r.csv");
    let summary = dir.path().join("s.csv");
    let out = he4sph()
        .arg("count")
        .arg(&stack)
        .args(["--dark", "--results"])
        .arg(&results)
        .arg("--summary")
        .arg(&summary)
        .output()
        .unwrap();
    assert_success(&out);
    let text = std::fs::read_to_string(&results).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), " ,Area,X,Y,Perim.,Circ.,Slice,Label");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 1 + 2 + 3);
    let slices: Vec<&str> = rows.iter().map(|r| r[6]).collect();
    assert_eq!(slices, ["1", "2", "2", "3", "3", "3"]);
    assert!(rows.iter().all(|r| r[1] == "9" && r[7] == "stack.tif"));
    let sum = std::fs::read_to_string(&summary).unwrap();
    let labels: Vec<(&str, &str)> = sum
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0], f[1])
        })
        .collect();
    assert_eq!(
        labels,
        [
            ("stack.tif:1", "1"),
            ("stack.tif:2", "2"),
            ("stack.tif:3", "3")
        ]
    );
}

/// Annotations change no count: `count` on an annotated frame (title and key in margins) gives
/// the particles of the same frame drawn bare (`output.annotate = false`), with the same areas
/// and circulations and centroids moved by the top margin, on a white background too; only
/// `--whole-image` reads the margins' text and key.
#[test]
fn count_leaves_the_annotation_margins_out() {
    let dir = tempfile::tempdir().unwrap();
    let (annotated, bare) = (dir.path().join("annotated"), dir.path().join("bare"));
    let fields = ["species", "circulation"];
    if !common::run_with_frames(
        &annotated,
        300,
        300,
        400,
        &fields,
        &["--set", "output.scale_bar=true"],
    ) {
        return;
    }
    assert!(common::run_with_frames(
        &bare,
        300,
        300,
        400,
        &fields,
        &["--set", "output.annotate=false"]
    ));
    let table = |run: &std::path::Path, extra: &[&str]| -> Vec<Vec<f64>> {
        let frames = run.join("frames");
        let results = run.join(format!("results{}.csv", extra.len()));
        let out = he4sph()
            .arg("count")
            .arg(frames.join("species_00000300.png"))
            .args(["--dark", "--min-area", "2", "--results"])
            .arg(&results)
            .arg("--circulation")
            .arg(frames.join("circulation_00000300.png"))
            .args(extra)
            .output()
            .unwrap();
        assert_success(&out);
        std::fs::read_to_string(&results)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .skip(1)
                    .take(8)
                    .map(|v| v.parse().unwrap())
                    .collect()
            })
            .collect()
    };
    let meta = common::json(annotated.join("frames/species_00000300.json"));
    let top = meta["margin_px"]["top"].as_f64().unwrap();
    let right = meta["margin_px"]["right"].as_u64().unwrap();
    assert!(top > 0.0 && right > 0, "{meta}");
    let bare_meta = common::json(bare.join("frames/species_00000300.json"));
    assert_eq!(
        meta["width"].as_u64().unwrap(),
        bare_meta["width"].as_u64().unwrap() + right
    );
    let a = table(&annotated, &[]);
    let b = table(&bare, &[]);
    assert!(a.len() > 50, "{} particles", a.len());
    assert_eq!(a.len(), b.len());
    for (ra, rb) in a.iter().zip(&b) {
        // area, x, y, perimeter, circularity, cm², Γ, Γ/κ
        assert_eq!(ra[0], rb[0]);
        assert!((ra[1] - rb[1]).abs() < 1e-9 && (ra[2] - top - rb[2]).abs() < 1e-9);
        assert_eq!(&ra[3..], &rb[3..]);
    }
    // the whole image holds the title's letters and the key as well, and its light text moves
    // the automatic threshold above the normal fluid: another count altogether
    let whole = table(&annotated, &["--whole-image"]);
    assert!(whole.len() != a.len(), "{} vs {}", whole.len(), a.len());
}

/// `render --set output.…` draws the newest checkpoint again with other frame settings: the
/// same run on white with a scale bar, for print.
#[test]
fn render_draws_a_checkpoint_again_on_white() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    if !common::run_with_frames(&run, 100, 100, 300, &["species"], &[]) {
        return;
    }
    let out = he4sph()
        .arg("render")
        .arg(&run)
        .args(["--field", "speed", "--set", "output.background=\"white\""])
        .args(["--set", "output.scale_bar=true"])
        .output()
        .unwrap();
    assert_success(&out);
    let meta = common::json(run.join("frames/speed_00000100.json"));
    assert_eq!(meta["background"], "white");
    assert!(meta["margin_px"]["right"].as_u64().unwrap() > 0);
    // the field's background is white: the frame's top-left corner of the field of view
    let (w, _, rgb) = common::read_rgb(&run.join("frames/speed_00000100.png"));
    let top = meta["margin_px"]["top"].as_u64().unwrap() as usize;
    let k = (top * w as usize) * 3;
    assert_eq!(&rgb[k..k + 3], &[255, 255, 255]);
}
