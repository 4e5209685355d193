//! Frames on a real wgpu adapter (lavapipe or llvmpipe here): golden frames compared with a
//! tolerance, discs of their true size at any width, circulation frames that integrate to the
//! solver's Σ 2ωm/ρ, and counts of rendered species frames against the solver's own clusters.
//! Skipped with a message where no adapter exists, unless CI is set.

mod common;

use std::path::Path;

use he4sph::analysis::count::{analyze, image::GreyImage, CountOptions, Method};
use he4sph::analysis::diagnostics::{cluster_ids, particle_circulation};
use he4sph::render::frame::{self, Field, FrameContext, FrameSettings, Image, View};
use he4sph::render::Gpu;
use he4sph::sph::state::{Kind, Snapshot};

fn gpu() -> Option<Gpu> {
    match Gpu::new() {
        Ok(g) => Some(g),
        Err(e) => {
            common::peer(false, &format!("a wgpu adapter ({e})"));
            None
        }
    }
}

/// The small rotating scene at step 0, set turning rigidly (speed Ωr) with a radial pressure.
fn scene_state(sets: &[&str]) -> (he4sph::config::Scene, Snapshot) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let scene =
        he4sph::config::Scene::load(&common::root("configs/rotating_cylinder_small.toml"), &sets)
            .unwrap();
    let setup = he4sph::scenes::build::<f64>(&scene);
    let mut s = Snapshot::from_particles(&setup.particles);
    let omega = scene.cylinder.omega;
    for k in 0..s.x.len() {
        if s.kind[k].is_fluid() {
            s.vx[k] = -omega * s.y[k];
            s.vy[k] = omega * s.x[k];
            s.p[k] = 100.0 * (s.x[k] * s.x[k] + s.y[k] * s.y[k]) / 0.01 - 20.0;
        }
    }
    (scene, s)
}

fn context<'a>(scene: &'a he4sph::config::Scene, s: &'a Snapshot) -> FrameContext<'a> {
    let c = &scene.cylinder;
    FrameContext {
        scene: &scene.name,
        step: 0,
        time: 0.0,
        snapshot: Some(s),
        device: None,
        particles: s.x.len(),
        vortices: None,
        dp: c.dp(),
        h: scene.sph.h_over_dp * c.dp(),
        spin: c.spin(),
        kappa: Some(c.kappa),
        reference_speed: c.wall_speed(),
        rotational: Some(1.0),
    }
}

fn rgb(img: &Image) -> (u32, u32, Vec<u8>) {
    match img {
        Image::Rgb(c) => (c.width, c.height, c.rgb.clone()),
        Image::Grey16 {
            width,
            height,
            data,
        } => (
            *width,
            *height,
            data.iter().flat_map(|&v| [(v >> 8) as u8; 3]).collect(),
        ),
    }
}

/// Compares with tests/golden/NAME.png (`common::golden_rgb`).
fn golden(name: &str, img: &Image) {
    let (w, h, actual) = rgb(img);
    common::golden_rgb(name, w, h, &actual);
}

#[test]
fn golden_frames() {
    let Some(gpu) = gpu() else { return };
    let (scene, s) = scene_state(&[]);
    let ctx = context(&scene, &s);
    let settings = FrameSettings {
        width: 256,
        arrows_across: 12,
        ..Default::default()
    };
    let view = View::fit(&s, ctx.dp, settings.width);
    for field in [
        Field::Species,
        Field::Speed,
        Field::Pressure,
        Field::Cluster,
        Field::Velocity,
        Field::Forces,
        Field::Circulation,
    ] {
        let f = frame::render(&gpu, &ctx, &view, &settings, field).unwrap();
        assert_eq!(f.meta.field, field.name());
        sidecar_matches_state(&f.meta, &scene, &s);
        golden(field.name(), &f.image);
        // the annotations lie outside the field: its pixels are those of a bare frame
        let bare = frame::render(
            &gpu,
            &ctx,
            &view,
            &FrameSettings {
                annotate: false,
                ..settings.clone()
            },
            field,
        )
        .unwrap();
        assert_eq!(bare.meta.margin_px, Default::default());
        assert_eq!(
            (bare.meta.width, bare.meta.height),
            (view.width, view.height)
        );
        assert!(
            rgb(&f.field_of_view()) == rgb(&bare.image),
            "{}: the annotated frame's field of view differs from the bare frame",
            field.name()
        );
        let m = f.meta.margin_px;
        assert!(m.top > 0 && m.right > 0, "{m:?}");
        assert_eq!(
            f.meta.field_rect(),
            (m.left, m.top, view.width, view.height)
        );
        // the sidecar's origin is the image's corner: the field's corner sits m.top pixels down
        assert!(
            (f.meta.origin_y_cm - m.top as f64 * view.cm_per_pixel - view.origin_y).abs() < 1e-12
        );
        assert!(
            (f.meta.origin_x_cm + m.left as f64 * view.cm_per_pixel - view.origin_x).abs() < 1e-12
        );
    }
    // the same frames on white, for print, with a scale bar
    let white = FrameSettings {
        background: he4sph::colour::Background::White,
        scale_bar: true,
        ..settings.clone()
    };
    for field in [Field::Speed, Field::Species] {
        let f = frame::render(&gpu, &ctx, &view, &white, field).unwrap();
        assert_eq!(f.meta.background, "white");
        golden(&format!("{}-white", field.name()), &f.image);
    }
}

/// The golden images normalise continuous fields to their own range, so they cannot see a value
/// off in magnitude: the sidecar's range and scale are checked against what the state implies.
fn sidecar_matches_state(
    m: &he4sph::output::frame_meta::FrameMeta,
    scene: &he4sph::config::Scene,
    s: &Snapshot,
) {
    let fluid: Vec<usize> = (0..s.x.len()).filter(|&k| s.kind[k].is_fluid()).collect();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1e-30);
    match m.field.as_str() {
        "pressure" => {
            let lo = fluid.iter().map(|&k| s.p[k]).fold(f64::MAX, f64::min);
            let hi = fluid.iter().map(|&k| s.p[k]).fold(f64::MIN, f64::max);
            assert!(close(m.value_min, lo) && close(m.value_max, hi), "{m:?}");
            assert_eq!(m.units, "Ba");
        }
        "speed" => {
            // the default top of the scale: 1.2 ΩR
            assert!(
                m.value_min == 0.0 && close(m.value_max, 1.2 * scene.cylinder.wall_speed()),
                "{m:?}"
            );
            assert_eq!(m.units, "cm/s");
        }
        "circulation" => {
            // 16 bits span [0, value_max]; a normal particle's circulation 2ω0 m/ρ spread over
            // about its own area V = m/ρ gives a density near 2ω0
            let (scale, offset) = (m.scale.unwrap(), m.offset.unwrap());
            assert!(
                offset == 0.0 && close(scale * 65535.0, m.value_max),
                "{m:?}"
            );
            let two_omega = 2.0 * scene.cylinder.spin();
            let ratio = m.value_max / two_omega;
            assert!(
                (0.9..2.5).contains(&ratio),
                "top of the circulation scale {} against 2ω0 = {two_omega}: {ratio}",
                m.value_max
            );
            assert_eq!(m.units, "1/s");
            assert_eq!(m.kappa, Some(scene.cylinder.kappa));
        }
        _ => {}
    }
    assert!(close(m.radius_factor, 1.0), "{m:?}");
    assert_eq!(m.particles as usize, s.x.len());
}

fn grey_of(img: &Image) -> GreyImage {
    let (w, h, data) = rgb(img);
    GreyImage {
        width: w as usize,
        height: h as usize,
        grey: data
            .chunks(3)
            .map(|c| he4sph::analysis::count::image::rgb_to_grey(c[0], c[1], c[2]))
            .collect(),
        raw16: None,
    }
}

/// A lone particle covers π r² of the picture whatever the frame width.
#[test]
fn discs_have_their_true_size_at_any_width() {
    let Some(gpu) = gpu() else { return };
    let mut s = Snapshot::default();
    let dp = 0.01;
    let pts = [
        (Kind::Normal, 0.0, 0.0),
        (Kind::Superfluid, 0.5, 0.5),
        (Kind::Wall, -0.5, 0.4),
    ];
    for (kind, x, y) in pts {
        s.kind.push(kind);
        s.x.push(x);
        s.y.push(y);
        s.vx.push(0.0);
        s.vy.push(0.0);
        s.mass.push(0.145 * dp * dp);
        s.rho.push(0.145);
        s.p.push(0.0);
    }
    let scene =
        he4sph::config::Scene::load(&common::root("configs/rotating_cylinder_small.toml"), &[])
            .unwrap();
    let mut ctx = context(&scene, &s);
    ctx.dp = dp;
    for width in [200u32, 800, 2000] {
        let view = View::fit(&s, dp, width);
        let f = frame::render(
            &gpu,
            &ctx,
            &view,
            &FrameSettings {
                width,
                ..Default::default()
            },
            Field::Species,
        )
        .unwrap();
        let a = analyze(
            &grey_of(&f.field_of_view()),
            &CountOptions {
                method: Method::Level(150),
                dark: true,
                ..Default::default()
            },
        );
        assert_eq!(a.blobs.len(), 1, "width {width}");
        let area_cm2 = a.blobs[0].area as f64 * view.cm_per_pixel.powi(2);
        let want = dp * dp; // π r² with r = √(V/π)
        let px = dp / view.cm_per_pixel;
        let tol = if px > 10.0 { 0.05 } else { 0.35 };
        assert!(
            (area_cm2 / want - 1.0).abs() < tol,
            "width {width}: {area_cm2} vs {want} ({px:.1} px per dp)"
        );
        let (cx, cy) = view.to_px(0.0, 0.0).into();
        assert!(
            (a.blobs[0].x - cx).abs() < 0.75 && (a.blobs[0].y - cy).abs() < 0.75,
            "width {width}: centroid"
        );
    }
}

/// The circulation frame integrates to Σ 2ωm/ρ: over the whole frame, and over each blob of
/// the species frame for the normal particles whose centres fall in it.
#[test]
fn circulation_frame_integrates_to_the_solver_sum() {
    let Some(gpu) = gpu() else { return };
    let (scene, s) = scene_state(&[]);
    let ctx = context(&scene, &s);
    let settings = FrameSettings {
        width: 700,
        ..Default::default()
    };
    let view = View::fit(&s, ctx.dp, settings.width);
    let species = frame::render(&gpu, &ctx, &view, &settings, Field::Species).unwrap();
    let circ = frame::render(&gpu, &ctx, &view, &settings, Field::Circulation).unwrap();
    let circ_field = circ.field_of_view();
    let Image::Grey16 { data, .. } = &circ_field else {
        panic!("grey16 expected")
    };
    let scale = circ.meta.scale.unwrap();
    let pa = view.cm_per_pixel.powi(2);
    let gamma = particle_circulation(&s, ctx.spin);
    let total: f64 = gamma.iter().sum();
    let image_total: f64 = data.iter().map(|&v| v as f64 * scale * pa).sum();
    assert!(total > 0.0);
    assert!(
        (image_total / total - 1.0).abs() < 1e-3,
        "{image_total} vs {total}"
    );
    let a = analyze(
        &grey_of(&species.field_of_view()),
        &CountOptions {
            dark: true,
            ..Default::default()
        },
    );
    assert!(a.blobs.len() > 100, "{} blobs", a.blobs.len());
    let mut owner = vec![usize::MAX; (view.width * view.height) as usize];
    for (b, blob) in a.blobs.iter().enumerate() {
        for &p in &blob.pixels {
            owner[p as usize] = b;
        }
    }
    let mut solver = vec![0.0; a.blobs.len()];
    for (k, g) in gamma.iter().enumerate() {
        if s.kind[k] != Kind::Normal {
            continue;
        }
        let (px, py) = view.to_px(s.x[k], s.y[k]).into();
        let b = owner[(py as u32 * view.width + px as u32) as usize];
        assert!(b != usize::MAX, "normal particle {k} is not in any blob");
        solver[b] += g;
    }
    for (b, blob) in a.blobs.iter().enumerate() {
        let image: f64 = blob
            .pixels
            .iter()
            .map(|&p| data[p as usize] as f64 * scale * pa)
            .sum();
        assert!(
            (image / solver[b] - 1.0).abs() < 2e-3,
            "blob {}: {image} vs {}",
            b + 1,
            solver[b]
        );
    }
}

/// Counts the species frame of a spun-up state like ImageJ would and compares with the solver's
/// normal-particle clusters of at least two particles linked within 1.13 dp (the distance at
/// which two discs of radius √(V/π) touch).
#[test]
fn species_frame_count_matches_solver_clusters() {
    let Some(gpu) = gpu() else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    if !common::run_with_frames(&run, 1500, 1500, 1024, &["species", "circulation"], &[]) {
        return;
    }
    let frame = run.join("frames/species_00001500.png");
    let meta = he4sph::output::frame_meta::FrameMeta::for_image(&frame)
        .unwrap()
        .unwrap();
    // the field of view, as `count` reads it
    let (img, _) = he4sph::analysis::count::field_of_view(
        &he4sph::analysis::count::load_png(&frame).unwrap(),
        Some(&meta),
        false,
    );
    let dp = 0.2 / 80.0;
    let single = dp * dp / meta.pixel_area();
    let a = analyze(
        &img,
        &CountOptions {
            dark: true,
            min_area: (1.2 * single) as u64,
            ..Default::default()
        },
    );
    // The solver's state at that step, from the final checkpoint.
    let resumed = he4sph::run::load_snapshot(&run).unwrap();
    let ids = cluster_ids(&resumed, 1.13 * dp, 2);
    let solver = ids.iter().copied().max().unwrap_or(0);
    let image = a.blobs.len();
    eprintln!("blobs {image}, solver clusters {solver}");
    assert!(solver > 50, "{solver}");
    let rel = (image as f64 - solver as f64).abs() / solver as f64;
    assert!(rel <= 0.05, "image {image} vs solver {solver}");
    let _ = Path::new(&run);
    let _ = gpu;
}

/// A run stopped at step 450 (an off-schedule end frame) and resumed to 900 leaves what one run to
/// 900 leaves: the same frames byte for byte, the same sidecars, the same metrics.csv and the same
/// final state hash.
#[test]
fn resumed_run_has_the_frames_of_one_run() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let fields = ["species", "circulation"];
    if !common::run_with_frames(&a, 900, 300, 200, &fields, &[]) {
        return;
    }
    assert!(common::run_with_frames(&b, 450, 300, 200, &fields, &[]));
    assert!(b.join("frames/species_00000450.png").is_file());
    let out = common::he4sph()
        .arg("resume")
        .arg(&b)
        .args(["--steps", "900", "--quiet"])
        .output()
        .unwrap();
    common::assert_success(&out);
    let list = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d.join("frames"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(list(&a), list(&b));
    assert!(!list(&b).iter().any(|f| f.contains("450")));
    // every frame and every sidecar (.png and .json alike)
    for f in list(&a) {
        let (x, y) = (
            std::fs::read(a.join("frames").join(f.as_str())).unwrap(),
            std::fs::read(b.join("frames").join(f.as_str())).unwrap(),
        );
        assert!(x == y, "{f} differs");
    }
    assert!(list(&a).iter().filter(|f| f.ends_with(".json")).count() >= 8);
    let read = |d: &Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    assert_eq!(read(&a, "metrics.csv"), read(&b, "metrics.csv"));
    let hash = |d: &Path| common::json(d.join("manifest.json"))["final_state_sha256"].clone();
    assert!(hash(&a).is_string());
    assert_eq!(hash(&a), hash(&b));
}

/// Without any adapter the run warns how to get one, records why in the manifest, and still
/// runs to the end.
#[test]
fn no_adapter_warns_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = common::he4sph()
        .env("WGPU_BACKEND", "metal")
        .arg("run")
        .arg(common::root("configs/rotating_cylinder_small.toml"))
        .arg("-o")
        .arg(&run)
        .args(["--steps", "20", "--quiet"])
        .output()
        .unwrap();
    common::assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no GPU adapter") && err.contains("mesa-vulkan-drivers"),
        "{err}"
    );
    let m = common::json(run.join("manifest.json"));
    assert_eq!(m["status"], "completed");
    assert!(m["frames"]["error"].is_null(), "{}", m["frames"]);
    assert!(m["frames"]["no_adapter"]
        .as_str()
        .unwrap()
        .contains("output.frame_every = 0"));
    assert!(!run.join("frames").exists());
}

/// On a headless machine without `XDG_RUNTIME_DIR`, Mesa's "XDG_RUNTIME_DIR is invalid or not
/// set" does not reach the user: he4sph points the variable at a private directory first.
#[test]
fn no_runtime_dir_warning_on_a_headless_machine() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = common::he4sph()
        .env_remove("XDG_RUNTIME_DIR")
        .arg("run")
        .arg(common::root("configs/rotating_cylinder_small.toml"))
        .arg("-o")
        .arg(&run)
        .args(["--steps", "5", "--quiet"])
        .output()
        .unwrap();
    common::assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
}
