//! The bad-input corpus (issue 15): one table of command lines across `run`, `resume`, `sweep`,
//! `count`, `video` and `render`, each of which must exit 2 with a message naming the problem
//! (the file, key or flag and the bad value), never panic, and write nothing: every file and
//! directory of the working directory, run directories included, is the same afterwards. Every
//! failing row is reported, not only the first. (More cases, one test each, are in
//! config_errors.rs, count_video.rs and two_fluid.rs.)

mod common;
use common::*;

use std::path::Path;

use sha2::{Digest, Sha256};

const SCENE: &str =
    "[scene]\nkind = \"cavity\"\n[cavity]\nresolution = 8\n[run]\nend_time = 0.001\n";

/// A small grey PNG.
fn write_png(path: &Path) {
    let f = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), 8, 8);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().unwrap();
    let data: Vec<u8> = (0..64).map(|k| if k % 9 == 0 { 0 } else { 255 }).collect();
    w.write_image_data(&data).unwrap();
}

/// The working directory the cases run in: a scene, a finished run `R` (with a frame file), a
/// run without checkpoints, one whose checkpoint has another format version, one whose
/// `scene.toml` was edited after the run, a run directory with a malformed `scene.toml`, and
/// images good and bad.
fn fixture(dir: &Path) {
    std::fs::write(dir.join("scene.toml"), SCENE).unwrap();
    std::fs::write(dir.join("empty.toml"), "").unwrap();
    std::fs::write(dir.join("binary.toml"), [0xff, 0xfe, 0x00, 0x9f]).unwrap();
    std::fs::write(dir.join("notes.txt"), "notes").unwrap();
    for run in ["R", "nock", "oldver", "resized"] {
        assert_success(&run_in(dir, &["run", "scene.toml", "-o", run, "--quiet"]));
    }
    assert_success(&run_in(
        dir,
        &["run", "scene.toml", "-o", "Rplus", "--quiet"],
    ));
    std::fs::write(dir.join("Rplus/thesis.tex"), "a user's file").unwrap();
    std::fs::create_dir(dir.join("notrun")).unwrap();
    std::fs::write(dir.join("notrun/thesis.tex"), "a user's file").unwrap();
    std::fs::write(
        dir.join("cyl.toml"),
        "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 16\n[run]\nend_time = 0.01\n",
    )
    .unwrap();
    std::fs::create_dir(dir.join("R/frames")).unwrap();
    std::fs::write(dir.join("R/frames/species_00000000.png"), b"frame").unwrap();
    std::fs::remove_dir_all(dir.join("nock/checkpoints")).unwrap();
    // another format version, sealed with its checksum as its writer would have
    for e in std::fs::read_dir(dir.join("oldver/checkpoints")).unwrap() {
        let p = e.unwrap().path();
        let mut raw = std::fs::read(&p).unwrap();
        raw[8..12].copy_from_slice(&(he4sph::output::checkpoint::VERSION + 1).to_le_bytes());
        let n = raw.len() - 32;
        let digest = Sha256::digest(&raw[..n]);
        raw[n..].copy_from_slice(&digest);
        std::fs::write(&p, raw).unwrap();
    }
    let edited = std::fs::read_to_string(dir.join("resized/scene.toml"))
        .unwrap()
        .replace("resolution = 8", "resolution = 9");
    assert!(edited.contains("resolution = 9"));
    std::fs::write(dir.join("resized/scene.toml"), edited).unwrap();
    std::fs::create_dir(dir.join("badscene")).unwrap();
    std::fs::write(dir.join("badscene/scene.toml"), "[scene\nkind = 1").unwrap();
    write_png(&dir.join("real.png"));
    let png = std::fs::read(dir.join("real.png")).unwrap();
    std::fs::write(dir.join("trunc.png"), &png[..30]).unwrap();
    std::fs::write(dir.join("empty.png"), b"").unwrap();
    std::fs::write(dir.join("fake.png"), b"GIF89a").unwrap();
    // TIFF and JPEG: cut short, a TIFF whose header claims 65535×65535 pixels, text as BMP
    let tif = tiff_bytes();
    std::fs::write(dir.join("trunc.tif"), &tif[..tif.len() - 20]).unwrap();
    let mut bomb = tif.clone();
    let at = u32::from_le_bytes(bomb[4..8].try_into().unwrap()) as usize;
    let n = u16::from_le_bytes([bomb[at], bomb[at + 1]]) as usize;
    for e in 0..n {
        let t = at + 2 + 12 * e;
        if matches!(u16::from_le_bytes([bomb[t], bomb[t + 1]]), 256 | 257) {
            bomb[t + 8..t + 12].copy_from_slice(&[0xff, 0xff, 0, 0]);
        }
    }
    std::fs::write(dir.join("bomb.tif"), bomb).unwrap();
    let mut jpg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new(&mut jpg)
        .encode(&[128u8; 64], 8, 8, image::ExtendedColorType::L8)
        .unwrap();
    std::fs::write(dir.join("trunc.jpg"), &jpg[..jpg.len() / 3]).unwrap();
    std::fs::write(dir.join("text.bmp"), b"not a bitmap").unwrap();
}

/// A small little-endian grey TIFF of two pages.
fn tiff_bytes() -> Vec<u8> {
    use tiff::encoder::{colortype, TiffEncoder};
    let mut out = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut out).unwrap();
    for _ in 0..2 {
        enc.write_image::<colortype::Gray8>(8, 8, &[200u8; 64])
            .unwrap();
    }
    out.into_inner()
}

struct Case {
    name: &'static str,
    args: Vec<String>,
    want: Vec<String>,
}

fn case<A: AsRef<str>>(name: &'static str, args: &[A], want: &[&str]) -> Case {
    Case {
        name,
        args: args.iter().map(|s| s.as_ref().to_string()).collect(),
        want: want.iter().map(|s| s.to_string()).collect(),
    }
}

fn run_cases(abs: &str) -> Vec<Case> {
    let abs_out = format!("{abs}/gone/parent/dir");
    let abs_parent = format!("{abs}/gone/parent");
    let r = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["run", "scene.toml", "-o", "out", "--quiet"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let mut v = vec![
        case(
            "run -o under a missing parent (issue 15)",
            &["run", "scene.toml", "-o", "missing/parent/out", "--quiet"],
            &[
                "missing/parent/out",
                "its parent missing/parent does not exist",
            ],
        ),
        Case {
            name: "run -o an absolute path under a missing parent (issue 15)",
            args: vec![
                "run".into(),
                "scene.toml".into(),
                "-o".into(),
                abs_out.clone(),
            ],
            want: vec![abs_parent.clone(), "does not exist".into()],
        },
        case(
            "run -o an existing file",
            &["run", "scene.toml", "-o", "notes.txt", "--quiet"],
            &["notes.txt", "not a directory"],
        ),
        case(
            "run --force -o an existing file (was exit 1)",
            &["run", "scene.toml", "-o", "notes.txt", "--force", "--quiet"],
            &["notes.txt", "not a directory"],
        ),
        case(
            "run -o under a file",
            &["run", "scene.toml", "-o", "notes.txt/out", "--quiet"],
            &["notes.txt", "is not a directory"],
        ),
        case(
            "run -o an existing run without --force",
            &["run", "scene.toml", "-o", "R", "--quiet"],
            &["R", "already exists", "--force"],
        ),
        case(
            "a unitless key of the wrong type (issue 15: no empty unit)",
            &r(&["--set", "cavity.reynolds=\"x\""]),
            &[
                "scene.toml",
                "`cavity.reynolds` must be a number in (0, 10000000], got a string \"x\"",
            ],
        ),
        case(
            "a key with a unit, of the wrong type",
            &r(&["--set", "run.end_time=\"soon\""]),
            &[
                "`run.end_time` must be a number in",
                " s, got a string \"soon\"",
            ],
        ),
        case(
            "--until not a number",
            &r(&["--until", "abc"]),
            &["--until", "'abc'"],
        ),
        case(
            "--until negative",
            &r(&["--until=-1"]),
            &["run.end_time", "-1", "allowed"],
        ),
        case(
            "--threads too many",
            &r(&["--threads", "5000"]),
            &["run.threads", "5000", "[0, 1024]"],
        ),
        case(
            "--precision f16",
            &r(&["--precision", "f16"]),
            &["--precision", "'f16'"],
        ),
        case("--seed negative", &r(&["--seed=-1"]), &["--seed", "'-1'"]),
        case("an unknown flag", &r(&["--frobnicate"]), &["--frobnicate"]),
        case("run without a scene", &["run"], &["<SCENE>"]),
        case(
            "--set with an empty key",
            &r(&["--set", "=5"]),
            &["=5", "empty key"],
        ),
        case(
            "--set with an empty part",
            &r(&["--set", "cavity..reynolds=5"]),
            &["cavity..reynolds", "empty key"],
        ),
        case(
            "output.interval zero",
            &r(&["--set", "output.interval=0"]),
            &["output.interval", "= 0", "allowed"],
        ),
        case(
            "cavity.resolution 1",
            &r(&["--set", "cavity.resolution=1"]),
            &["cavity.resolution", "= 1"],
        ),
        case(
            "scene.seed negative",
            &r(&["--set", "scene.seed=-3"]),
            &["scene.seed", "-3"],
        ),
        case(
            "scene.kind unknown",
            &r(&["--set", "scene.kind=\"sphere\""]),
            &["scene.kind", "sphere"],
        ),
        case(
            "fluid.density zero",
            &r(&["--set", "fluid.density=0"]),
            &["fluid.density", "= 0", "allowed"],
        ),
        case(
            "run.safety above 10",
            &r(&["--set", "run.safety=11"]),
            &["run.safety", "= 11", "allowed (0, 10]"],
        ),
        case(
            "output.frame_every negative",
            &r(&["--set", "output.frame_every=-1"]),
            &["output.frame_every", "-1"],
        ),
        case(
            "scene.seed not an integer",
            &r(&["--set", "scene.seed=1.5"]),
            &["scene.seed", "1.5", "integer"],
        ),
        case(
            "run.max_steps a string",
            &r(&["--set", "run.max_steps=\"ten\""]),
            &["run.max_steps", "ten", "integer"],
        ),
        case(
            "output.checkpoint_keep zero",
            &r(&["--set", "output.checkpoint_keep=0"]),
            &["output.checkpoint_keep", "0", "[1, 1000]"],
        ),
        case(
            "sph.collision not a boolean",
            &r(&["--set", "sph.collision=\"yes\""]),
            &["sph.collision", "true or false", "yes"],
        ),
        case(
            "an empty scene file",
            &["run", "empty.toml", "-o", "out"],
            &["empty.toml", "scene.kind"],
        ),
        case(
            "a scene file that is not text",
            &["run", "binary.toml", "-o", "out"],
            &["binary.toml"],
        ),
        case(
            "--rerun-save with --rerun-connect",
            &r(&["--rerun-save", "x.rrd", "--rerun-connect", "127.0.0.1:9876"]),
            &["--rerun-save", "--rerun-connect", "cannot be used with"],
        ),
    ];
    v.extend(other_cases());
    v.extend(safety_cases());
    v
}

/// Issue 32: what lost users' files, what changed the disk on a refusal, and what never ended.
fn safety_cases() -> Vec<Case> {
    let long = "n".repeat(300);
    let r = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["run", "scene.toml", "-o", "out", "--quiet"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let cyl = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["run", "cyl.toml", "-o", "out", "--quiet"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    vec![
        case(
            "run --force over a directory that holds no run (it emptied it)",
            &["run", "scene.toml", "-o", "notrun", "--force", "--quiet"],
            &["notrun", "thesis.tex", "--force removes only"],
        ),
        case(
            "run --force over a run holding a user's file",
            &["run", "scene.toml", "-o", "Rplus", "--force", "--quiet"],
            &["Rplus", "thesis.tex", "did not write"],
        ),
        case(
            "run --force -o . (the working directory)",
            &["run", "scene.toml", "-o", ".", "--force", "--quiet"],
            &["--force removes only"],
        ),
        // (a path through `..` that ends at the working directory: a `-o ..` here would be the
        // system's temporary directory, which a regression would empty)
        case(
            "run --force -o R/.. (a path through .. to the working directory)",
            &["run", "scene.toml", "-o", "R/..", "--force", "--quiet"],
            &["--force removes only"],
        ),
        case(
            "scene.name = \".\" (runs/ itself; --force deleted every run)",
            &r(&["--set", "scene.name=\".\"", "--force"]),
            &["scene.name", "directory reference"],
        ),
        case(
            "scene.name = \"..\"",
            &r(&["--set", "scene.name=\"..\""]),
            &["scene.name", "directory reference"],
        ),
        case(
            "scene.name of 300 bytes (was exit 1)",
            &r(&["--set", &format!("scene.name=\"{long}\"")]),
            &["scene.name", "300 bytes", "at most 200"],
        ),
        case(
            "scene.name holding a NUL (was exit 1)",
            &r(&["--set", "scene.name=\"a\\u0000b\""]),
            &["scene.name", "control character"],
        ),
        case(
            "scene.name holding a newline",
            &r(&["--set", "scene.name=\"a\\nb\""]),
            &["scene.name", "control character"],
        ),
        case(
            "scene.name with a separator",
            &r(&["--set", "scene.name=\"a/b\""]),
            &["scene.name", "path separator"],
        ),
        case(
            "run --force on a run with a Rerun recording onto the run's own file (it emptied the run first)",
            &["run", "scene.toml", "-o", "R", "--force", "--quiet", "--rerun-save", "R/metrics.csv"],
            &["--rerun-save"],
        ),
        case(
            "video -o onto a checkpoint of the run",
            &["video", "R", "-o", "R/checkpoints/checkpoint_000000000001.bin"],
            &["-o", "lands on the run's own", "checkpoints"],
        ),
        case(
            "video -o onto the run's metrics",
            &["video", "R", "-o", "R/metrics.csv"],
            &["lands on the run's own", "metrics.csv"],
        ),
        case(
            "video -o into another run's checkpoints",
            &["video", "R", "-o", "oldver/checkpoints/x.mp4"],
            &["lands on the run's own", "checkpoints"],
        ),
        case(
            "count --results onto a run's metrics.csv",
            &["count", "real.png", "--results", "R/metrics.csv"],
            &["--results", "lands on the run's own", "metrics.csv"],
        ),
        case(
            "count --summary onto a run's manifest",
            &["count", "real.png", "--summary", "R/manifest.json"],
            &["--summary", "manifest.json"],
        ),
        case(
            "count --results onto its own input image",
            &["count", "real.png", "--results", "real.png"],
            &["--results real.png", "one of the images"],
        ),
        case(
            "count --summary onto a run's scene.toml",
            &["count", "real.png", "--summary", "R/scene.toml"],
            &["--summary", "scene.toml"],
        ),
        case(
            "bench -o onto a run's validation.json",
            &["bench", "--sizes", "1000", "-o", "R/validation.json"],
            &["-o", "validation.json", "lands on the run's own"],
        ),
        case(
            "bench --threads 100000",
            &["bench", "--threads", "100000", "-o", "b.json"],
            &["--threads 100000", "1024"],
        ),
        // (50000000 itself is refused by the memory estimate on a machine of 24 GiB, and would
        // run on a larger one, so the corpus takes the count past the flag's range)
        case(
            "bench --sizes past the flag's range",
            &["bench", "--sizes", "50000001", "-o", "b.json"],
            &["--sizes 50000001", "50000000"],
        ),
        case(
            "bench -o a directory",
            &["bench", "--sizes", "1000", "-o", "R"],
            &["-o R", "is a directory"],
        ),
        case(
            "analyze -o into the run's frames",
            &["analyze", "R", "-o", "R/frames"],
            &["-o", "lands on the run's own", "frames"],
        ),
        case(
            "analyze -o onto the run's checkpoints",
            &["analyze", "R", "-o", "R/checkpoints"],
            &["lands on the run's own", "checkpoints"],
        ),
        case(
            "resume --steps below the checkpoint's step (it stored max_steps = 1)",
            &["resume", "R", "--steps", "1"],
            &["--steps 1", "at step", "total step count"],
        ),
        case(
            "resume --until before the checkpoint's time",
            &["resume", "R", "--until", "0.0005"],
            &["--until 0.0005", "already"],
        ),
        case(
            "resume of a finished run without --until or --steps",
            &["resume", "R"],
            &["run.end_time", "--until"],
        ),
        case(
            "output.interval that cannot advance time (the row loop never ended)",
            &r(&["--set", "output.interval=1e-300"]),
            &["output.interval", "output.row_limit"],
        ),
        case(
            "output.row_limit of 0",
            &r(&["--set", "output.row_limit=0"]),
            &["output.row_limit", "0"],
        ),
        case(
            "run.step_limit of 0",
            &r(&["--set", "run.step_limit=0"]),
            &["run.step_limit", "0"],
        ),
        case(
            "a cavity of ν = 1e12 (about 1e17 steps)",
            &r(&["--set", "fluid.kinematic_viscosity=1e12"]),
            &["run.step_limit", "steps", "viscosity"],
        ),
        case(
            "a cavity at run.safety = 1e-12",
            &r(&["--set", "run.safety=1e-12"]),
            &["run.step_limit", "run.safety = 1e-12"],
        ),
        case(
            "a cylinder at run.safety = 1e-12",
            &cyl(&["--set", "run.safety=1e-12"]),
            &["run.step_limit", "cyl.toml"],
        ),
        case(
            "a cylinder with α and L at their limits (friction far past stability)",
            &cyl(&[
                "--set",
                "helium.alpha=10",
                "--set",
                "two_fluid.line_density=1e12",
                "--set",
                "run.end_time=100",
            ]),
            &["run.step_limit", "mutual friction"],
        ),
        case(
            "a cylinder at 1e6 rad/s for 1e9 s",
            &cyl(&[
                "--set",
                "cylinder.omega=1e6",
                "--set",
                "run.end_time=1e9",
                "--set",
                "output.interval=1e4",
            ]),
            &["run.step_limit", "sound speed"],
        ),
        case(
            "a sweep of a million points without --yes",
            &[
                "sweep",
                "scene.toml",
                "-o",
                "sw",
                "--grid",
                &format!("cavity.reynolds={}", (1..=100).map(|k| k.to_string()).collect::<Vec<_>>().join(",")),
                "--grid",
                &format!("run.end_time={}", (1..=100).map(|k| format!("{}e-4", k)).collect::<Vec<_>>().join(",")),
                "--grid",
                &format!("cavity.lid_speed={}", (1..=100).map(|k| k.to_string()).collect::<Vec<_>>().join(",")),
            ],
            &["1000000 points", "--yes", "--max-points 64"],
        ),
        case(
            "a sweep of 65 points without --yes",
            &[
                "sweep",
                "scene.toml",
                "-o",
                "sw",
                "--grid",
                &format!("cavity.reynolds={}", (1..=65).map(|k| k.to_string()).collect::<Vec<_>>().join(",")),
            ],
            &["65 points", "65 values of cavity.reynolds", "--yes"],
        ),
        case(
            "sweep --force over a directory that holds no sweep",
            &["sweep", "scene.toml", "-o", "notrun", "--force", "--grid", "cavity.reynolds=10,20"],
            &["notrun", "thesis.tex", "did not write"],
        ),
        case(
            "sweep --force over a run holding a user's file",
            &["sweep", "scene.toml", "-o", "Rplus", "--force", "--grid", "cavity.reynolds=10,20"],
            &["Rplus", "thesis.tex"],
        ),
        case(
            "calibrate --force over a directory that holds no run",
            &["calibrate", "cyl.toml", "--c-omega", "0.01,0.02", "-o", "notrun", "--force", "--set", "vortex.enabled=true"],
            &["notrun", "thesis.tex", "did not write"],
        ),
        case("resume --until nan", &["resume", "R", "--until", "nan"], &["run.end_time"]),
        case("resume --until inf", &["resume", "R", "--until", "inf"], &["run.end_time"]),
        case(
            "resume --threads past the limit",
            &["resume", "R", "--until", "1", "--threads", "100000"],
            &["run.threads", "100000"],
        ),
        case(
            "resume with a Rerun recording onto the run's metrics",
            &["resume", "R", "--until", "1", "--rerun-save", "R/metrics.csv"],
            &["--rerun-save"],
        ),
        case(
            "run --threads past the limit",
            &r(&["--threads", "100000"]),
            &["run.threads", "100000"],
        ),
        case(
            "run.step_limit negative",
            &r(&["--set", "run.step_limit=-1"]),
            &["run.step_limit", "-1"],
        ),
        case(
            "output.row_limit not an integer",
            &r(&["--set", "output.row_limit=1.5"]),
            &["output.row_limit"],
        ),
        case(
            "output.interval of 0",
            &r(&["--set", "output.interval=0"]),
            &["output.interval", "0"],
        ),
        case(
            "run --force -o a run's frames folder",
            &["run", "scene.toml", "-o", "R/frames", "--force", "--quiet"],
            &["R/frames", "species_00000000.png", "did not write"],
        ),
        case(
            "run --force -o a run's checkpoints folder",
            &["run", "scene.toml", "-o", "R/checkpoints", "--force", "--quiet"],
            &["R/checkpoints", "checkpoint_", "did not write"],
        ),
        case(
            "sweep --max-points 0",
            &["sweep", "scene.toml", "-o", "sw", "--max-points", "0", "--grid", "cavity.reynolds=10"],
            &["1 points", "--max-points 0", "--yes"],
        ),
        case(
            "sweep of 4 points past --max-points 3",
            &[
                "sweep", "scene.toml", "-o", "sw", "--max-points", "3", "--grid",
                "cavity.reynolds=10,20", "--grid", "cavity.lid_speed=1,2",
            ],
            &["4 points", "2 values of cavity.reynolds × 2 values of cavity.lid_speed"],
        ),
        case(
            "sweep -o an existing run without --force",
            &["sweep", "scene.toml", "-o", "R", "--grid", "cavity.reynolds=10,20"],
            &["R", "already exists", "--force"],
        ),
        case(
            "sweep with scene.name = \"..\"",
            &["sweep", "scene.toml", "--grid", "cavity.reynolds=10", "--set", "scene.name=\"..\""],
            &["scene.name", "directory reference"],
        ),
        case(
            "sweep of an endless point",
            &["sweep", "scene.toml", "-o", "sw", "--grid", "run.safety=1,1e-12"],
            &["run.step_limit"],
        ),
        case(
            "count --results onto a run's timing.csv",
            &["count", "real.png", "--results", "R/timing.csv"],
            &["--results", "timing.csv"],
        ),
        case(
            "count --summary into a run's checkpoints",
            &["count", "real.png", "--summary", "R/checkpoints/s.csv"],
            &["--summary", "checkpoints"],
        ),
        case(
            "count --results onto the circulation frame",
            &["count", "real.png", "--circulation", "real.png", "--results", "real.png"],
            &["one of the images"],
        ),
        case(
            "video -o onto the run's scene.toml",
            &["video", "R", "-o", "R/scene.toml"],
            &["lands on the run's own", "scene.toml"],
        ),
        case(
            "video -o onto the run's lock file",
            &["video", "R", "-o", "R/he4sph.lock"],
            &["lands on the run's own", "he4sph.lock"],
        ),
        case(
            "video -o onto one of its frames",
            &["video", "R", "-o", "R/frames/species_00000000.png"],
            &["lands on the run's own", "frames"],
        ),
        case(
            "analyze -o onto the run's metrics.csv",
            &["analyze", "R", "-o", "R/metrics.csv"],
            &["R/metrics.csv", "not a directory"],
        ),
        case(
            "bench -o into a run's frames",
            &["bench", "--sizes", "1000", "-o", "R/frames/b.json"],
            &["lands on the run's own", "frames"],
        ),
        case(
            "bench --threads 2000",
            &["bench", "--threads", "2000", "-o", "b.json"],
            &["--threads 2000"],
        ),
        case(
            "calibrate with scene.name = \".\"",
            &["calibrate", "cyl.toml", "--c-omega", "0.01,0.02", "--set", "vortex.enabled=true", "--set", "scene.name=\".\""],
            &["scene.name", "directory reference"],
        ),
        case(
            "calibrate -o a run holding a user's file",
            &["calibrate", "cyl.toml", "--c-omega", "0.01,0.02", "-o", "Rplus", "--force", "--set", "vortex.enabled=true"],
            &["Rplus", "thesis.tex"],
        ),
        case(
            "scenes over a directory with invalid scenes (the CI step could not fail)",
            &["scenes", "--dir", "."],
            &["are invalid"],
        ),
    ]
}

fn other_cases() -> Vec<Case> {
    let sweep = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["sweep", "scene.toml", "-o", "sw"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    vec![
        // resume
        case(
            "resume of a missing directory",
            &["resume", "nowhere"],
            &["nowhere", "not a run directory"],
        ),
        case(
            "resume of a file",
            &["resume", "notes.txt"],
            &["notes.txt", "not a run directory"],
        ),
        case(
            "resume --until NaN",
            &["resume", "R", "--until", "nan"],
            &["R/scene.toml", "run.end_time", "NaN"],
        ),
        case(
            "resume --until not a number",
            &["resume", "R", "--until", "abc"],
            &["--until", "'abc'"],
        ),
        case(
            "resume --threads too many",
            &["resume", "R", "--threads", "5000"],
            &["run.threads", "5000"],
        ),
        case(
            "resume --steps negative",
            &["resume", "R", "--steps=-5"],
            &["--steps", "'-5'"],
        ),
        case(
            "resume of a checkpoint of another format version (issue 15)",
            &["resume", "oldver"],
            &[
                "oldver/checkpoints/checkpoint_",
                &format!("format version {}", he4sph::output::checkpoint::VERSION + 1),
                &format!("reads version {}", he4sph::output::checkpoint::VERSION),
                "the he4sph that wrote it",
                "--force",
            ],
        ),
        case(
            "resume with a malformed scene.toml",
            &["resume", "badscene"],
            &["badscene/scene.toml", "malformed TOML"],
        ),
        case(
            "resume of a run whose scene.toml was edited",
            &["resume", "resized"],
            &["resized/checkpoints", "particles", "resized/scene.toml"],
        ),
        // sweep
        case("sweep without --grid", &sweep(&[]), &["--grid"]),
        case(
            "sweep --grid with an empty key",
            &sweep(&["--grid", "=1,2"]),
            &["=1", "empty key"],
        ),
        case(
            "sweep --grid value out of range",
            &sweep(&["--grid", "cavity.reynolds=100,-1"]),
            &["cavity.reynolds", "-1", "allowed"],
        ),
        case(
            "sweep --grid unknown key",
            &sweep(&["--grid", "cavity.reynols=1"]),
            &["cavity.reynols", "did you mean `cavity.reynolds`"],
        ),
        case(
            "sweep -o under a missing parent",
            &[
                "sweep",
                "scene.toml",
                "--grid",
                "cavity.resolution=8",
                "-o",
                "missing/sw",
            ],
            &["missing/sw", "its parent missing does not exist"],
        ),
        case(
            "sweep -o an existing directory",
            &[
                "sweep",
                "scene.toml",
                "--grid",
                "cavity.resolution=8",
                "-o",
                "R",
            ],
            &["R", "already exists", "--force"],
        ),
        case(
            "sweep of a missing scene file",
            &[
                "sweep",
                "nope.toml",
                "--grid",
                "cavity.resolution=8",
                "-o",
                "sw",
            ],
            &["nope.toml"],
        ),
        case(
            "sweep --precision f16",
            &sweep(&["--grid", "cavity.resolution=8", "--precision", "f16"]),
            &["--precision", "'f16'"],
        ),
        case(
            "sweep --set a bad enum",
            &sweep(&[
                "--grid",
                "cavity.resolution=8",
                "--set",
                "run.precision=\"f16\"",
            ]),
            &["run.precision", "f16"],
        ),
        // count
        case(
            "count --min-area negative",
            &["count", "real.png", "--min-area=-1"],
            &["--min-area", "'-1'"],
        ),
        case(
            "count --circularity above 1",
            &["count", "real.png", "--circularity", "0.5-2"],
            &["0.5-2", "<= 1"],
        ),
        case(
            "count --circularity not a range",
            &["count", "real.png", "--circularity", "abc"],
            &["abc", "MIN-MAX"],
        ),
        case(
            "count --threshold negative",
            &["count", "real.png", "--threshold=-1"],
            &["--threshold", "-1", "expected default"],
        ),
        case(
            "count an empty file",
            &["count", "empty.png"],
            &["empty.png"],
        ),
        case(
            "count a truncated PNG",
            &["count", "trunc.png"],
            &["trunc.png"],
        ),
        case(
            "count a GIF",
            &["count", "fake.png"],
            &["fake.png", "not a readable PNG", "looks like GIF"],
        ),
        case(
            "count a truncated TIFF stack (issue 18)",
            &["count", "trunc.tif"],
            &["trunc.tif", "TIFF"],
        ),
        case(
            "count a TIFF bomb (issue 18)",
            &["count", "bomb.tif"],
            &["bomb.tif", "65535×65535", "more than the counter takes"],
        ),
        case(
            "count a truncated JPEG (issue 18)",
            &["count", "trunc.jpg"],
            &["trunc.jpg"],
        ),
        case(
            "count text named .bmp (issue 18)",
            &["count", "text.bmp"],
            &["text.bmp", "not a readable BMP"],
        ),
        case(
            "count a file of no image format (issue 18)",
            &["count", "notes.txt"],
            &["notes.txt", "PNG, TIFF, JPEG, BMP or GIF"],
        ),
        case("count a directory", &["count", "R"], &["R"]),
        case("count no image", &["count"], &["<IMAGES>"]),
        case(
            "count --results under a missing directory (was exit 1 after counting)",
            &["count", "real.png", "--results", "nowhere/r.csv"],
            &["--results", "nowhere/r.csv", "nowhere does not exist"],
        ),
        case(
            "count --summary a directory",
            &["count", "real.png", "--summary", "R"],
            &["--summary", "R", "is a directory"],
        ),
        case(
            "count --results and --summary the same file",
            &[
                "count",
                "real.png",
                "--results",
                "t.csv",
                "--summary",
                "t.csv",
            ],
            &["--results", "--summary", "t.csv"],
        ),
        // video
        case(
            "video --fps 0",
            &["video", "R", "--fps", "0"],
            &["--fps 0", "1 to 240"],
        ),
        case(
            "video --fps 1000",
            &["video", "R", "--fps", "1000"],
            &["--fps 1000", "1 to 240"],
        ),
        case(
            "video --fps not a number",
            &["video", "R", "--fps", "fast"],
            &["--fps", "'fast'"],
        ),
        case(
            "video of a run without frames",
            &["video", "nock"],
            &["nock/frames", "output.frame_every"],
        ),
        case(
            "video of a field without frames",
            &["video", "R", "--field", "speed"],
            &["R/frames", "speed_STEP.png"],
        ),
        case(
            "video -o under a missing directory",
            &["video", "R", "-o", "nowhere/m.mp4"],
            &["nowhere/m.mp4", "nowhere does not exist"],
        ),
        case(
            "video -o a directory",
            &["video", "R", "-o", "nock"],
            &["-o nock", "is a directory"],
        ),
        case(
            "video of a missing directory",
            &["video", "nowhere"],
            &["nowhere/frames"],
        ),
        // render
        case(
            "render of a run without checkpoints (issue 15)",
            &["render", "nock"],
            &[
                "nock: no checkpoint to draw",
                "`render` draws a run's newest checkpoint",
                "output.checkpoint_every",
            ],
        ),
        case(
            "render of a missing directory",
            &["render", "nowhere"],
            &["nowhere", "not a run directory"],
        ),
        case(
            "render --field unknown",
            &["render", "R", "--field", "vorticty"],
            &["R/scene.toml", "output.fields", "vorticty", "choose from"],
        ),
        case(
            "render --width too small",
            &["render", "R", "--width", "5"],
            &["output.frame_width", "5", "[16, 8192]"],
        ),
        case(
            "render --width negative",
            &["render", "R", "--width=-3"],
            &["--width", "'-3'"],
        ),
        case(
            "render a two-fluid field of a cavity",
            &["render", "R", "--field", "circulation"],
            &["circulation", "rotating_cylinder"],
        ),
        case(
            "render --set of a physics key",
            &["render", "R", "--set", "physics.magnus=false"],
            &["--set physics.magnus=false", "only `output.` keys"],
        ),
        case(
            "render --set of an unknown background",
            &["render", "R", "--set", "output.background=\"grey\""],
            &["output.background", "grey", "black"],
        ),
        case(
            "render --set output.annotate=false with a scale bar",
            &[
                "render",
                "R",
                "--set",
                "output.annotate=false",
                "--set",
                "output.scale_bar=true",
            ],
            &["output.scale_bar", "output.annotate"],
        ),
        case(
            "render --field twice",
            &["render", "R", "--field", "speed", "--field", "speed"],
            &["output.fields", "speed", "twice"],
        ),
        case(
            "render of a checkpoint of another format version",
            &["render", "oldver"],
            &[
                "oldver/checkpoints/checkpoint_",
                &format!("format version {}", he4sph::output::checkpoint::VERSION + 1),
                &format!("reads version {}", he4sph::output::checkpoint::VERSION),
            ],
        ),
        case(
            "render of a run whose scene.toml was edited",
            &["render", "resized"],
            &["resized/checkpoints", "particles", "resized/scene.toml"],
        ),
    ]
}

#[test]
fn bad_input_exits_2_names_the_problem_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fixture(dir);
    let cases = run_cases(&dir.display().to_string());
    let commands = ["run", "resume", "sweep", "count", "video", "render"];
    for c in commands {
        assert!(
            cases.iter().filter(|k| k.args[0] == c).count() >= 5,
            "fewer than 5 cases of `{c}`"
        );
    }
    assert!(cases.len() >= 150, "{} cases", cases.len());
    let mut failures = vec![];
    for c in &cases {
        let before = tree(dir);
        let out = he4sph()
            .current_dir(dir)
            .args(&c.args)
            .env_remove("HE4SPH_ABORT_IN_CHECKPOINT")
            .output()
            .expect("start he4sph");
        let err = String::from_utf8_lossy(&out.stderr);
        let mut wrong = vec![];
        if out.status.code() != Some(2) {
            wrong.push(format!("exit {:?}", out.status.code()));
        }
        for w in &c.want {
            if !err.contains(w.as_str()) {
                wrong.push(format!("no `{w}`"));
            }
        }
        for bad in ["panicked", " ()"] {
            if err.contains(bad) {
                wrong.push(format!("`{bad}` in the message"));
            }
        }
        let after = tree(dir);
        if after != before {
            let b: Vec<_> = before.iter().map(|(n, _)| n.clone()).collect();
            let changed: Vec<_> = after
                .iter()
                .filter(|e| !before.contains(e))
                .map(|(n, _)| n.clone())
                .chain(b.into_iter().filter(|n| !after.iter().any(|(m, _)| m == n)))
                .collect();
            wrong.push(format!("changed files: {changed:?}"));
            // start the next case from the fixture again
            for e in std::fs::read_dir(dir).unwrap().flatten() {
                let p = e.path();
                if p.is_dir() {
                    std::fs::remove_dir_all(&p).unwrap();
                } else {
                    std::fs::remove_file(&p).unwrap();
                }
            }
            fixture(dir);
        }
        if !wrong.is_empty() {
            failures.push(format!(
                "{}: {:?}: {}\n    stderr: {}",
                c.name,
                c.args,
                wrong.join("; "),
                err.trim().replace('\n', "\n    ")
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
