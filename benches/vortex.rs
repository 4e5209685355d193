//! Vortex detection at the paper's size (issue: ≤ 10 ms at 200k particles on two cores): the
//! paper's scene (configs/rotating_cylinder.toml, 500 across, ≈ 201k particles of which ≈ 33k
//! normal) at its initial state, where the normal fluid is scattered at random (the most deepest
//! leaves and bundles the thinning must handle), with both leaf methods; and the vortex forces
//! of one step over the detected clusters.

use criterion::{criterion_group, criterion_main, Criterion};
use he4sph::config::Scene;
use he4sph::sph::state::Kind;
use he4sph::vortex::detect::{detect, Input, Method};

fn bench_detect(c: &mut Criterion) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/rotating_cylinder.toml");
    let scene = Scene::load(&path, &[]).expect("paper scene");
    let setup = he4sph::scenes::build::<f64>(&scene);
    let p = &setup.particles;
    let vp = setup.params.vortex.clone().expect("vortex dynamics on");
    let pts: Vec<(f64, f64)> = (0..p.len())
        .filter(|&i| p.kind[i] == Kind::Normal)
        .map(|i| (p.x[i], p.y[i]))
        .collect();
    let input = Input {
        points: &pts,
        dp: vp.dp,
        origin: vp.origin,
        extent: vp.extent,
    };
    let mut g = c.benchmark_group(format!("detect_{}k_particles", p.len() / 1000));
    g.sample_size(20);
    for (name, m) in [("mesh", Method::Mesh), ("quadtree", Method::Quadtree)] {
        g.bench_function(name, |b| b.iter(|| detect(&input, m)));
    }
    g.finish();
}

criterion_group!(benches, bench_detect);
criterion_main!(benches);
