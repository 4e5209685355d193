#![allow(dead_code)]
//! Helpers shared by the integration tests.

use std::path::PathBuf;
use std::process::{Command, Output};

/// The he4sph binary built for these tests.
pub fn he4sph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_he4sph"))
}

/// Path of a file under the crate root.
pub fn root(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Runs the binary with arguments in `dir`.
pub fn run_in(dir: &std::path::Path, args: &[&str]) -> Output {
    he4sph()
        .current_dir(dir)
        .args(args)
        .output()
        .expect("start he4sph")
}

/// A JSON file (manifest, validation, sidecar) parsed; panics naming the file.
pub fn json(path: impl AsRef<std::path::Path>) -> serde_json::Value {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A scene parsed from text with overrides.
pub fn scene(text: &str, sets: &[&str]) -> he4sph::config::Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    he4sph::config::Scene::parse("test.toml", text, &sets).expect("valid scene")
}

pub const TG: &str = "[scene]\nkind = \"taylor_green\"\n[sph]\ncollision = false\ntransport_velocity = 7.0\nbackground_pressure = 0.0\n[taylor_green]\nperturbation = 0.1\n";
pub const CAVITY: &str = "[scene]\nkind = \"cavity\"\n[sph]\ncollision = false\nh_over_dp = 1.5\ntransport_velocity = 7.0\nbackground_pressure = 0.0\n";

/// Runs `he4sph run <crate>/<config> -o <out> <extra>...`.
pub fn run_scene(config: &str, out: &std::path::Path, extra: &[&str]) -> Output {
    he4sph()
        .arg("run")
        .arg(root(config))
        .arg("-o")
        .arg(out)
        .args(extra)
        .output()
        .expect("start he4sph")
}

/// Panics with the command's stderr unless it succeeded.
pub fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Fails when `var` (a switch that rewrites or prints a reference instead of comparing with it) is
/// set under `CI`: a reference the suite regenerates itself cannot catch anything.
pub fn refuse_under_ci(var: &str) {
    assert!(
        std::env::var("CI").is_err(),
        "{var} is set under CI: CI compares with the stored references and never rewrites them"
    );
}

/// Whether an external peer a test needs is there. Where it is missing the test is skipped with a
/// message, except under `CI`, which installs every peer, where it fails.
pub fn peer(available: bool, what: &str) -> bool {
    if !available {
        assert!(std::env::var("CI").is_err(), "CI must provide {what}");
        eprintln!("SKIPPED: missing {what}");
    }
    available
}

/// Runs the small rotating scene into `out` for `steps` steps with frames every `every` steps of
/// `fields` at `width` px, plus `extra` flags. Returns false (the caller skips) when the run found
/// no wgpu adapter, which CI does not allow.
pub fn run_with_frames(
    out: &std::path::Path,
    steps: u64,
    every: u64,
    width: u32,
    fields: &[&str],
    extra: &[&str],
) -> bool {
    let list: Vec<String> = fields.iter().map(|f| format!("\"{f}\"")).collect();
    let mut args = vec![
        "--steps".to_string(),
        steps.to_string(),
        "--quiet".into(),
        "--set".into(),
        format!("output.frame_every={every}"),
        "--set".into(),
        format!("output.frame_width={width}"),
        "--set".into(),
        format!("output.fields=[{}]", list.join(",")),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run_scene("configs/rotating_cylinder_small.toml", out, &args);
    assert_success(&o);
    let m = json(out.join("manifest.json"));
    // a device that fails after frames started is a failure, not a missing peer
    assert!(
        !m["frames"]["error"].is_string(),
        "rendering failed during the run: {}",
        m["frames"]
    );
    peer(
        !m["frames"]["no_adapter"].is_string(),
        &format!("a wgpu adapter ({})", m["frames"]["no_adapter"]),
    )
}

/// Every file and directory under `dir` with its bytes (directories with none), sorted: a
/// directory before and after a command that must write nothing.
pub fn tree(dir: &std::path::Path) -> Vec<(String, Option<Vec<u8>>)> {
    let mut v = vec![];
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let name = p.display().to_string();
        if p.is_dir() {
            v.push((name, None));
            v.extend(tree(&p));
        } else {
            v.push((name, Some(std::fs::read(&p).unwrap())));
        }
    }
    v.sort();
    v
}

pub fn write_rgb(path: &std::path::Path, w: u32, h: u32, data: &[u8]) {
    let f = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(data).unwrap();
}

pub fn read_rgb(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let mut dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Compares with tests/golden/NAME.png: at most 0.3 % of pixels may differ by more than 24 in
/// a channel and the mean difference must stay below 1.5. On failure NAME-actual.png and
/// NAME-difference.png (×4) are written to target/golden-failures. `HE4SPH_BLESS=1` rewrites
/// the golden image, except under `CI`, where it fails: CI compares, it never blesses.
pub fn golden_rgb(name: &str, w: u32, h: u32, actual: &[u8]) {
    let path = root(&format!("tests/golden/{name}.png"));
    if std::env::var("HE4SPH_BLESS").is_ok() {
        refuse_under_ci("HE4SPH_BLESS");
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        write_rgb(&path, w, h, actual);
        return;
    }
    assert!(
        path.is_file(),
        "{} missing; create it with HE4SPH_BLESS=1",
        path.display()
    );
    let (gw, gh, want) = read_rgb(&path);
    let fail_dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("golden-failures");
    let report = |why: String| {
        std::fs::create_dir_all(&fail_dir).unwrap();
        write_rgb(&fail_dir.join(format!("{name}-actual.png")), w, h, actual);
        if (gw, gh) == (w, h) {
            let diff: Vec<u8> = actual
                .iter()
                .zip(&want)
                .map(|(a, b)| ((*a as i32 - *b as i32).unsigned_abs() * 4).min(255) as u8)
                .collect();
            write_rgb(
                &fail_dir.join(format!("{name}-difference.png")),
                w,
                h,
                &diff,
            );
        }
        panic!("golden frame {name}: {why}; see {}", fail_dir.display());
    };
    if (gw, gh) != (w, h) {
        report(format!("size {w}×{h}, golden {gw}×{gh}"));
    }
    let mut bad = 0usize;
    let mut total = 0u64;
    for (a, b) in actual.chunks(3).zip(want.chunks(3)) {
        let d = (0..3)
            .map(|c| (a[c] as i32 - b[c] as i32).unsigned_abs())
            .max()
            .unwrap();
        total += d as u64;
        if d > 24 {
            bad += 1;
        }
    }
    let n = (w * h) as usize;
    let mean = total as f64 / n as f64;
    if bad as f64 > 0.003 * n as f64 || mean > 1.5 {
        report(format!(
            "{bad} of {n} pixels differ by more than 24, mean difference {mean:.3}"
        ));
    }
}

/// Σ m vx, Σ m vy and Σ m |v| of the fluid particles of a state.
pub fn fluid_momentum(s: &he4sph::sph::state::Snapshot) -> (f64, f64, f64) {
    let (mut px, mut py, mut scale) = (0.0, 0.0, 0.0);
    for k in 0..s.x.len() {
        if s.kind[k].is_fluid() {
            px += s.mass[k] * s.vx[k];
            py += s.mass[k] * s.vy[k];
            scale += s.mass[k] * s.vx[k].hypot(s.vy[k]);
        }
    }
    (px, py, scale)
}

/// The state hash of `sc` after `steps` steps with the passes' SIMD lanes on and off, and
/// whether the lanes ran (this CPU and precision have them).
pub fn hashes_with_and_without_lanes(
    sc: &he4sph::config::Scene,
    steps: u64,
) -> (String, String, bool) {
    let run = |simd: bool| {
        let mut sc = sc.clone();
        sc.run.simd = simd;
        let mut b = he4sph::run::make_backend(&sc).unwrap();
        for _ in 0..steps {
            b.step().unwrap();
        }
        (b.state_hash(), b.simd())
    };
    // the lanes in both encodings (the AVX-512VL one where the CPU has it; the choice is per
    // process, and a test beside this one may switch it: both give the same sums)
    let lanes = he4sph::sph::passes::lanes::set_evex;
    lanes(false);
    let (avx2, _) = run(true);
    lanes(true);
    let (on, kind) = run(true);
    let (off, none) = run(false);
    assert_eq!(none, "off");
    assert_eq!(avx2, on, "the lanes' AVX2 and AVX-512VL encodings differ");
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        assert!(
            kind.starts_with("avx2"),
            "the lanes did not run on a CPU with AVX2"
        );
    }
    (on, off, kind.starts_with("avx2"))
}

/// Waits for `child` at most `secs` seconds (killing it and panicking with `why` past them) and
/// returns its status with what it wrote on its (piped) standard error.
pub fn wait_within(
    child: &mut std::process::Child,
    secs: u64,
    why: &str,
) -> (std::process::ExitStatus, String) {
    use std::io::Read;
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed().as_secs() >= secs {
            let _ = child.kill();
            panic!("{why} (still running after {secs} s)");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        e.read_to_string(&mut err).unwrap();
    }
    (status, err)
}

/// The small vortex scene at 60 across from rigid rotation with four discs of normal fluid in
/// the superfluid, with `keys` set (`--set` form).
pub fn four_discs<T: he4sph::sph::real::Real>(keys: &[String]) -> he4sph::scenes::Setup<T> {
    let mut set = vec![
        "cylinder.resolution=60".to_string(),
        "vortex.detect_every=5".into(),
        "cylinder.initial_state=\"rigid\"".into(),
    ];
    set.extend_from_slice(keys);
    let sc = he4sph::config::Scene::load(&root("configs/vortex_lattice_small.toml"), &set)
        .expect("scene");
    let mut setup = he4sph::scenes::build::<T>(&sc);
    let dp = setup.params.dp;
    let p = &mut setup.particles;
    let centres = [(-0.05, 0.0), (0.05, 0.0), (0.0, 0.05), (0.0, -0.05)];
    for k in 0..p.len() {
        if !p.kind[k].is_fluid() {
            continue;
        }
        let (x, y) = (p.x[k].f64(), p.y[k].f64());
        let inside = centres
            .iter()
            .any(|&(cx, cy)| (x - cx).hypot(y - cy) < 3.2 * dp);
        p.kind[k] = if inside {
            he4sph::sph::state::Kind::Normal
        } else {
            he4sph::sph::state::Kind::Superfluid
        };
    }
    setup
}
