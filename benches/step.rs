//! One solver step of the validation cavity at about 10k and 100k particles (CPU backend, f64 and
//! f32). Report particle-steps/s = particles / (time per step).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use he4sph::backend::Backend;
use he4sph::config::Scene;

fn cavity(resolution: u64, precision: &str) -> Box<dyn Backend> {
    let text = "[scene]\nkind = \"cavity\"\n[sph]\ncollision = false\nh_over_dp = 1.5\ntransport_velocity = 7.0\nbackground_pressure = 0.0\n";
    let sets = vec![
        format!("cavity.resolution={resolution}"),
        format!("run.precision=\"{precision}\""),
    ];
    let scene = Scene::parse("bench.toml", text, &sets).expect("bench scene");
    let mut b = he4sph::run::make_backend(&scene).expect("backend");
    // leave the start-up transient behind
    for _ in 0..20 {
        b.step().expect("step");
    }
    b
}

fn bench_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("cavity_step");
    g.sample_size(10);
    for (res, label) in [(100, "10k"), (310, "100k")] {
        for precision in ["f64", "f32"] {
            let mut b = cavity(res, precision);
            g.throughput(Throughput::Elements(b.len() as u64));
            g.bench_function(format!("{label}_{precision}"), |bench| {
                bench.iter(|| b.step().expect("step"))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
