//! One 1024×1024-class species frame of the paper-size scene (≈ 200k particles, the initial state
//! of configs/rotating_cylinder_previous_model.toml) on the first wgpu adapter: the device part
//! (upload, splat, shade, read-back), the whole frame as `render` makes it (annotated, and bare
//! with `output.annotate = false`), and its PNG encoding.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use he4sph::config::Scene;
use he4sph::render::annotate;
use he4sph::render::draw::Canvas;
use he4sph::render::frame::{self, Field, FrameContext, FrameSettings, View};
use he4sph::render::Gpu;
use he4sph::sph::state::Snapshot;

fn bench_frame(c: &mut Criterion) {
    let gpu = match Gpu::new() {
        Ok(g) => g,
        Err(e) => {
            eprintln!("SKIPPED: {e}");
            return;
        }
    };
    eprintln!("adapter: {}", gpu.adapter);
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/rotating_cylinder_previous_model.toml"
    );
    let scene = Scene::load(std::path::Path::new(path), &[]).expect("scene");
    let setup = he4sph::scenes::build::<f64>(&scene);
    let s = Snapshot::from_particles(&setup.particles);
    let cyl = &scene.cylinder;
    let ctx = FrameContext {
        scene: &scene.name,
        step: 0,
        time: 0.0,
        snapshot: Some(&s),
        device: None,
        particles: s.x.len(),
        vortices: None,
        dp: cyl.dp(),
        h: scene.sph.h_over_dp * cyl.dp(),
        spin: cyl.spin(),
        kappa: Some(cyl.kappa),
        reference_speed: cyl.wall_speed(),
        rotational: None,
    };
    let settings = FrameSettings {
        width: 1024,
        ..Default::default()
    };
    let view = View::fit(&s, ctx.dp, settings.width);
    let mut g = c.benchmark_group("frame_200k_1024");
    g.sample_size(10);
    g.throughput(Throughput::Elements(s.x.len() as u64));
    g.bench_function("species_render", |b| {
        b.iter(|| frame::render(&gpu, &ctx, &view, &settings, Field::Species).expect("frame"))
    });
    // the same frame without its title and key: what annotations cost
    let bare = FrameSettings {
        annotate: false,
        ..settings.clone()
    };
    g.bench_function("species_render_bare", |b| {
        b.iter(|| frame::render(&gpu, &ctx, &view, &bare, Field::Species).expect("frame"))
    });
    // the annotation alone: the margins' canvas, the blit of the field and the key drawn
    let f = frame::render(&gpu, &ctx, &view, &bare, Field::Speed).expect("frame");
    let field = match &f.image {
        frame::Image::Rgb(c) => c.clone(),
        _ => unreachable!("speed frames are RGB"),
    };
    let m = annotate::margins(view.width, view.height);
    let note = annotate::Annotation {
        title: annotate::title("speed", 1.2345, 123_456, &scene.name),
        keys: vec![annotate::Key::Bar {
            quantity: "speed |v|".into(),
            unit: "cm/s".into(),
            ramp: annotate::Ramp::Map(he4sph::colour::ColourMap::Viridis),
            lo: 0.0,
            hi: 0.6,
        }],
        scale_bar: Some(view.cm_per_pixel),
    };
    g.bench_function("annotation_only", |b| {
        b.iter(|| {
            let mut full = Canvas::new(
                view.width + m.right,
                view.height + m.top,
                he4sph::colour::BACKGROUND,
            );
            full.blit(&field, 0, m.top);
            annotate::draw(
                &mut full,
                &m,
                view.width,
                view.height,
                he4sph::colour::Background::Black,
                &note,
            );
            full
        })
    });
    g.bench_function("speed_render", |b| {
        b.iter(|| frame::render(&gpu, &ctx, &view, &settings, Field::Speed).expect("frame"))
    });
    g.bench_function("circulation_render", |b| {
        b.iter(|| frame::render(&gpu, &ctx, &view, &settings, Field::Circulation).expect("frame"))
    });
    let f = frame::render(&gpu, &ctx, &view, &settings, Field::Species).expect("frame");
    g.bench_function("species_png_encode", |b| {
        b.iter(|| frame::encode_png(&f.image).expect("png"))
    });
    g.finish();
}

criterion_group!(benches, bench_frame);
criterion_main!(benches);
