//! The GPU backend (wgpu compute, f32) against the CPU backend in f32 on the same scenes: positions
//! and velocities after a fixed number of steps, momentum, determinism from run to run, and a
//! bit-exact resume. On a real adapter (Mesa lavapipe here); skipped with a message where no
//! adapter exists, unless CI is set.

mod common;
use common::*;

use he4sph::backend::cpu::CpuBackend;
use he4sph::backend::gpu::GpuBackend;
use he4sph::backend::Backend;
use he4sph::config::Scene;
use he4sph::scenes;
use he4sph::sph::state::{Particles, Snapshot};

fn gpu(sc: &Scene) -> Option<GpuBackend> {
    gpu_of(scenes::build::<f32>(sc))
}

/// The GPU backend over `setup`, or None (with the peer message) where no adapter serves.
fn gpu_of(setup: scenes::Setup<f32>) -> Option<GpuBackend> {
    match GpuBackend::new(setup.params, setup.particles) {
        Ok(b) => Some(b),
        Err(e) => {
            peer(false, &format!("a wgpu adapter for the GPU solver ({e})"));
            None
        }
    }
}

fn cpu(sc: &Scene) -> CpuBackend<f32> {
    let setup = scenes::build::<f32>(sc);
    CpuBackend::new(setup.params, setup.particles).expect("cpu backend")
}

/// Differences between two states (original order) over the fluid particles: positions over dp,
/// velocities over `v_ref`, as the largest (`quantile` = 1) or the given quantile of the
/// particles' differences.
fn differences_q(a: &Snapshot, b: &Snapshot, dp: f64, v_ref: f64, quantile: f64) -> (f64, f64) {
    let (mut dx, mut dv) = (vec![], vec![]);
    for k in 0..a.x.len() {
        if !a.kind[k].is_fluid() {
            continue;
        }
        dx.push((a.x[k] - b.x[k]).hypot(a.y[k] - b.y[k]) / dp);
        dv.push((a.vx[k] - b.vx[k]).hypot(a.vy[k] - b.vy[k]) / v_ref);
    }
    let at = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * quantile).round() as usize]
    };
    (at(dx), at(dv))
}

/// The largest differences (see [`differences_q`]).
fn differences(a: &Snapshot, b: &Snapshot, dp: f64, v_ref: f64) -> (f64, f64) {
    differences_q(a, b, dp, v_ref, 1.0)
}

/// Steps the GPU backend, the CPU backend in f32 and the CPU backend in f64 and checks, after 20
/// steps and after `steps`, that the GPU state differs from the CPU f32 one by no more than twice
/// what f32 round-off alone makes of the same steps (the CPU's own f64 against f32), with a floor
/// of 1e-5 dp and 1e-5 v_ref where both are near zero. After 20 steps the largest difference over
/// the particles is compared; at the end the 99th percentile, because by then a pair collision
/// (Δv set by the sign of the approach speed) may fire on one side of a rounding and not the
/// other, for a particle or two, in any pair of runs (measured: without collisions the GPU stays
/// within the f64 gap over 300 steps of the rotating scene, with them one particle jumps at step
/// 100 and another at 280).
///
/// Why this tolerance: the two f32 backends sum the same terms in another order (cells against
/// candidate lists) with the device's own square root, division and pow, so they differ by
/// round-off, and a flow amplifies round-off the same way whichever code makes it. A fixed bound
/// would either hide a wrong term in a short run or fail on a chaotic one; the f64 run measures
/// the amplification of this scene over these steps. A wrong factor in any term moves every
/// particle by orders of magnitude more, from the first steps.
fn parity(sc: &Scene, steps: usize, v_ref: f64) {
    let Some(mut g) = gpu(sc) else { return };
    let mut c = cpu(sc);
    let setup = scenes::build::<f64>(sc);
    let mut d = CpuBackend::new(setup.params, setup.particles).expect("cpu f64");
    let dp = c.params().dp;
    let (x0, v0) = differences(&c.snapshot(), &g.snapshot(), dp, v_ref);
    assert!(x0 == 0.0 && v0 < 1e-5, "initial state: {x0} {v0}");
    // early (before chaotic growth can hide a wrong term) and at the end
    for (from, to, q) in [(0, 20, 1.0), (20, steps, 0.99)] {
        for _ in from..to {
            c.step().expect("cpu step");
            g.step().expect("gpu step");
            d.step().expect("cpu f64 step");
        }
        let cs = c.snapshot();
        let (dx, dv) = differences_q(&cs, &g.snapshot(), dp, v_ref, q);
        let (rx, rv) = differences_q(&cs, &d.snapshot(), dp, v_ref, q);
        let dt = (c.time() - g.time()).abs() / c.time();
        eprintln!(
            "{to} steps (quantile {q}): GPU against CPU f32 |Δx|/dp {dx:.2e}, |Δv|/v_ref {dv:.2e}, Δt/t {dt:.2e}; CPU f64 against f32 {rx:.2e}, {rv:.2e}"
        );
        assert!(
            dx <= 2.0 * rx.max(1e-5),
            "{to} steps, positions: {dx:e} against {rx:e}"
        );
        assert!(
            dv <= 2.0 * rv.max(1e-5),
            "{to} steps, velocities: {dv:e} against {rv:e}"
        );
        assert!(dt < 1e-4, "time: {dt:e}");
    }
}

/// The lid-driven cavity: fixed walls and a moving lid (Adami ghosts), viscosity over all pairs,
/// Riemann pressure for close pairs.
#[test]
fn cavity_matches_the_cpu_backend() {
    let sc = scene(CAVITY, &["cavity.resolution=30", "sph.riemann=true"]);
    parity(&sc, 300, 1.0);
}

/// Taylor–Green: periodic in both directions, transport velocity, collisions, Riemann pressure.
#[test]
fn taylor_green_matches_the_cpu_backend() {
    let sc = scene(
        TG,
        &[
            "taylor_green.resolution=30",
            "sph.collision=true",
            "sph.riemann=true",
        ],
    );
    parity(&sc, 200, 1.0);
}

/// The small rotating scene: two fluids, the rotating wall, mutual friction with L(t), the
/// rotational force, the interface pressure, the normal fluid's own viscosity. Velocities against
/// the wall speed ΩR.
#[test]
fn rotating_cylinder_matches_the_cpu_backend() {
    let sc = Scene::load(
        &root("configs/rotating_cylinder_small.toml"),
        &["cylinder.resolution=40".into()],
    )
    .expect("scene");
    parity(&sc, 300, 5.0 * 0.1);
}

/// The two-fluid options that the shipped scenes leave at their defaults, on the device as on
/// the CPU: partial species densities (per-species rest density and sound speed) with the
/// thermomechanical term of a temperature gradient, and the normal fluid's viscosity over every
/// fluid neighbour with the all-fluid ghost velocity and no wall friction.
#[test]
fn two_fluid_options_match_the_cpu_backend() {
    let cases: [&[&str]; 2] = [
        &[
            "two_fluid.species_density=\"partial\"",
            "cylinder.temperature_gradient=2.0",
        ],
        &[
            "two_fluid.viscosity_pairs=\"all\"",
            "two_fluid.ghost_velocity=\"all_fluid\"",
            "two_fluid.wall_friction=false",
        ],
    ];
    for sets in cases {
        let mut all = vec!["cylinder.resolution=40".to_string()];
        all.extend(sets.iter().map(|s| s.to_string()));
        let sc = Scene::load(&root("configs/rotating_cylinder_small.toml"), &all).expect("scene");
        let tf = scenes::build::<f32>(&sc)
            .params
            .two_fluid
            .expect("two fluids");
        if sets[0].contains("partial") {
            assert!(tf.thermomechanical.is_some() && tf.rest_density[0] < tf.rest_density[1]);
        } else {
            assert!(tf.viscosity_all_pairs && !tf.ghost_normal_only && !tf.wall_friction);
        }
        eprintln!("{sets:?}");
        // partial densities are unstable without extra damping (SPEC §2): the CPU reference
        // itself stops after about 35 steps, so that case is compared over the first 30
        let steps = if sets[0].contains("partial") { 30 } else { 300 };
        parity(&sc, steps, 5.0 * 0.1);
    }
}

/// The normal fluid's viscosity in sub-steps after the kick (`sph.viscous_substeps`), on the
/// device as on the CPU: all pairs with fixed walls and a moving lid (the cavity, three
/// sub-steps), across periodic sides (Taylor–Green, two), and the normal fluid's own pairs with
/// the rotating wall's normal-only ghost velocity (the small rotating scene, two). Each case
/// first checks, on the CPU, that the sub-steps move the state away from the same scene in one
/// step by more than ten times f32's round-off, so that the comparison can tell them apart.
#[test]
fn viscous_substeps_match_the_cpu_backend() {
    // (name, scene text or file, keys set, sub-steps, steps, velocity scale)
    type Case<'a> = (&'a str, &'a str, Vec<&'a str>, &'a str, usize, f64);
    let cases: [Case; 3] = [
        (
            "cavity",
            CAVITY,
            vec!["cavity.resolution=30"],
            "3",
            200,
            1.0,
        ),
        (
            "Taylor–Green",
            TG,
            vec!["taylor_green.resolution=30"],
            "2",
            200,
            1.0,
        ),
        (
            "rotating_cylinder_small",
            "configs/rotating_cylinder_small.toml",
            vec!["cylinder.resolution=40"],
            "2",
            300,
            5.0 * 0.1,
        ),
    ];
    for (name, file, sets, n, steps, v_ref) in cases {
        let load = |n: &str| {
            let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            all.push(format!("sph.viscous_substeps={n}"));
            if file.starts_with("configs/") {
                Scene::load(&root(file), &all).expect("scene")
            } else {
                let refs: Vec<&str> = all.iter().map(|s| s.as_str()).collect();
                scene(file, &refs)
            }
        };
        let (split, one) = (load(n), load("1"));
        assert_eq!(
            scenes::build::<f32>(&split).params.viscous_substeps,
            n.parse::<u32>().unwrap()
        );
        let (mut a, mut b) = (cpu(&split), cpu(&one));
        let setup = scenes::build::<f64>(&split);
        let mut d = CpuBackend::new(setup.params, setup.particles).expect("cpu f64");
        for _ in 0..20 {
            a.step().expect("cpu step");
            b.step().expect("cpu step");
            d.step().expect("cpu f64 step");
        }
        let dp = a.params().dp;
        let (_, dv) = differences(&a.snapshot(), &b.snapshot(), dp, v_ref);
        let (_, rv) = differences(&a.snapshot(), &d.snapshot(), dp, v_ref);
        eprintln!(
            "{name} with {n} sub-steps against one step, 20 steps: |Δv|/v_ref {dv:.2e} (f32 round-off {rv:.2e})"
        );
        assert!(
            dv > 10.0 * rv.max(1e-5),
            "the sub-steps are not told apart from one step: {dv:e} against {rv:e}"
        );
        parity(&split, steps, v_ref);
    }
}

/// The small rotating scene with the Hu–Adams surface stress instead of the pair pressure: the
/// colour pass and the surface force on the device.
#[test]
fn surface_stress_matches_the_cpu_backend() {
    let sc = Scene::load(
        &root("configs/rotating_cylinder_small.toml"),
        &[
            "cylinder.resolution=40".into(),
            "two_fluid.interface_model=\"hu_adams_csf\"".into(),
        ],
    )
    .expect("scene");
    assert!(scenes::build::<f32>(&sc)
        .params
        .two_fluid
        .is_some_and(|t| t.surface_tension > 0.0));
    parity(&sc, 300, 5.0 * 0.1);
}

/// The vortex stage (detection on the host every 5 steps, each member's sample gathered on the
/// device, Γ and the Magnus force and repulsion on the host, F/M added on the device) against the
/// CPU backend in f32, from a state with four discs of normal fluid in a turning superfluid: the
/// same clusters with the same members, Γ and forces within f32 round-off, and the state within
/// 1e-3 dp and 1e-3 ΩR after 60 steps (the bound of the other scenes over so few steps).
#[test]
fn vortex_dynamics_match_the_cpu_backend() {
    for circulation in ["spin", "vorticity", "contour"] {
        vortex_parity(circulation, false);
    }
    // the mutual-friction drag on the clusters (host-side, from the members' velocities)
    vortex_parity("spin", true);
    // `vortex.mobility`: the vortices' members moved by their drift on the device
    vortex_parity_with("spin", false, "vortex.mobility=1");
    // its schedule: a spell over the first 30 steps, then none; the device must end it at the
    // same step (one step's drift more is ≈ 7e-3 dp, above the bound)
    let t30 = {
        let s = four_discs::<f32>(&[]);
        let mut c = CpuBackend::new(s.params, s.particles).unwrap();
        for _ in 0..30 {
            c.step().unwrap();
        }
        c.time()
    };
    vortex_parity_with(
        "spin",
        false,
        &format!(
            "vortex.mobility_schedule=[[{t30}, 1.0], [{}, 0.0]]",
            1.01 * t30
        ),
    );
}

const PAPER: &str = "vortex.mobility=0";

fn vortex_parity(circulation: &str, damping: bool) {
    vortex_parity_with(circulation, damping, PAPER);
}

fn vortex_parity_with(circulation: &str, damping: bool, mobility: &str) {
    let damping = if damping { "mutual_friction" } else { "none" };
    let setup = four_discs(&[
        format!("vortex.circulation=\"{circulation}\""),
        format!("vortex.damping=\"{damping}\""),
        mobility.to_string(),
    ]);
    let dp = setup.params.dp;
    let mut c = CpuBackend::new(setup.params.clone(), setup.particles.clone()).unwrap();
    let Some(mut g) = gpu_of(setup) else {
        return;
    };
    for _ in 0..60 {
        c.step().unwrap();
        g.step().unwrap();
    }
    // detections read only the normal particles' records back; the contour reading needs the
    // superfluid's field, so the whole state, every step
    let reads = g.state_reads().unwrap();
    if circulation == "contour" {
        assert!(reads >= 60, "{reads}");
    } else {
        assert_eq!(reads, 0, "{circulation}: the whole state was read back");
    }
    let (vc, vg) = (c.vortices().unwrap(), g.vortices().unwrap());
    eprintln!(
        "{circulation}: clusters: CPU {} GPU {}; detections {} {}",
        vc.clusters.len(),
        vg.clusters.len(),
        vc.detections,
        vg.detections
    );
    assert_eq!(vc.clusters.len(), 4);
    assert_eq!(vc.detections, vg.detections);
    assert_eq!(vc.clusters.len(), vg.clusters.len());
    let force = |c: &he4sph::vortex::Cluster| {
        (c.magnus.0 + c.interaction.0 + c.damping.0)
            .hypot(c.magnus.1 + c.interaction.1 + c.damping.1)
    };
    for (a, b) in vc.clusters.iter().zip(&vg.clusters) {
        if damping == "mutual_friction" {
            let (da, db) = (
                a.damping.0.hypot(a.damping.1),
                b.damping.0.hypot(b.damping.1),
            );
            assert!(da > 0.0, "no drag on {a:?}");
            assert!((da - db).abs() <= 1e-2 * da, "drag {da} against {db}");
        }
        assert_eq!(a.ids, b.ids, "cluster {} members", a.id);
        assert!(a.gamma > 0.0 && force(a) > 0.0, "{a:?}");
        // the `spin` reading is exact; the curl and the contour sum f32 velocities
        let tol = if circulation == "spin" { 1e-5 } else { 1e-3 };
        assert!(
            (a.gamma - b.gamma).abs() <= tol * a.gamma,
            "Γ {} against {}",
            a.gamma,
            b.gamma
        );
        assert!(
            (force(a) - force(b)).abs() <= 1e-3 * force(a),
            "force {} against {}",
            force(a),
            force(b)
        );
    }
    let (dx, dv) = differences(&c.snapshot(), &g.snapshot(), dp, 0.5);
    eprintln!("{circulation}: 60 steps with vortex forces: |Δx|/dp {dx:.2e}, |Δv|/ΩR {dv:.2e}");
    assert!(dx < 1e-3 && dv < 1e-3, "{dx} {dv}");
    if mobility != PAPER {
        // the drift moved the state far more than the backends differ
        let paper = vortex_parity_cpu(circulation, damping, PAPER);
        let (mx, _) = differences(&c.snapshot(), &paper.snapshot(), dp, 0.5);
        eprintln!("{mobility}: |Δx|/dp {mx:.2e} from the paper's model on the CPU");
        assert!(mx > 100.0 * dx, "{mx} against {dx}");
    }
}

fn vortex_parity_cpu(circulation: &str, damping: &str, mobility: &str) -> CpuBackend<f32> {
    let setup = four_discs(&[
        format!("vortex.circulation=\"{circulation}\""),
        format!("vortex.damping=\"{damping}\""),
        mobility.to_string(),
    ]);
    let mut c = CpuBackend::new(setup.params, setup.particles).unwrap();
    for _ in 0..60 {
        c.step().unwrap();
    }
    c
}

/// Σ m v of the fluid in a periodic box stays at its initial value to f32 round-off on the
/// device, as on the CPU.
#[test]
fn momentum_is_conserved_on_the_device() {
    let sc = scene(
        TG,
        &[
            "taylor_green.resolution=20",
            "sph.collision=true",
            "sph.riemann=true",
            "taylor_green.perturbation=0.3",
        ],
    );
    let Some(mut g) = gpu(&sc) else { return };
    let momentum = fluid_momentum;
    let (px0, py0, scale) = momentum(&g.snapshot());
    for _ in 0..200 {
        g.step().unwrap();
    }
    let (px, py, _) = momentum(&g.snapshot());
    let drift = (px - px0).hypot(py - py0) / scale;
    eprintln!("momentum drift {drift:.2e} of Σ m|v|");
    assert!(drift < 1e-5, "{drift}");
}

/// Two runs of the same scene on the device give the same state, bit for bit, and a run
/// restored from a state read back mid-run continues to the uninterrupted run's state.
#[test]
fn deterministic_and_resumes_bit_for_bit() {
    let sc = Scene::load(
        &root("configs/rotating_cylinder_small.toml"),
        &["cylinder.resolution=40".into()],
    )
    .expect("scene");
    let Some(mut a) = gpu(&sc) else { return };
    let mut b = gpu(&sc).expect("second device");
    for _ in 0..100 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.state_hash(), b.state_hash(), "two runs");
    let saved = Particles::<f32>::decode(&a.encode_state(), a.len()).expect("decode");
    let setup = scenes::build::<f32>(&sc);
    let mut r = GpuBackend::restore(
        setup.params,
        &setup.particles,
        saved,
        None,
        a.time(),
        a.steps(),
        a.dt(),
    )
    .expect("restore");
    for _ in 0..100 {
        a.step().unwrap();
        r.step().unwrap();
    }
    assert_eq!(a.state_hash(), r.state_hash(), "resumed");
    assert_eq!(a.time(), r.time());
}

/// Whether the GPU solver has an adapter here (skips the caller with a message if not; CI must
/// have one).
fn adapter_here() -> bool {
    let ok = he4sph::device::open("test probe", wgpu::Features::empty()).is_ok();
    peer(ok, "a wgpu adapter for the GPU solver")
}

/// `he4sph run --backend gpu` end to end: frames drawn, checkpoints written, the adapter in the
/// manifest, and a run resumed from its middle checkpoint ends on the uninterrupted run's state.
#[test]
fn gpu_run_writes_frames_checkpoints_and_resumes_bit_for_bit() {
    if !adapter_here() {
        return;
    }
    for scene in [
        "configs/rotating_cylinder_small.toml",
        "configs/vortex_lattice_small.toml",
    ] {
        run_and_resume(scene);
    }
}

fn run_and_resume(scene: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let args = [
        "--quiet",
        "--backend",
        "gpu",
        "--set",
        "cylinder.resolution=40",
        "--steps",
        "60",
        "--set",
        "output.checkpoint_every=30",
        "--set",
        "output.frame_every=30",
        "--set",
        "output.frame_width=256",
        "--set",
        "output.fields=[\"species\"]",
    ];
    assert_success(&run_scene(scene, &a, &args));
    let m = json(a.join("manifest.json"));
    assert_eq!(m["backend"], "gpu-wgpu f32", "{m}");
    assert_eq!(m["precision"], "f32");
    assert!(m["adapter"].as_str().is_some_and(|s| !s.is_empty()), "{m}");
    assert_eq!(m["steps"], 60);
    assert_eq!(m["frames_from"], "device", "{m}");
    for step in [0, 30, 60] {
        let f = a.join(format!("frames/species_{step:08}.png"));
        assert!(f.exists(), "{}", f.display());
    }
    let reference = m["final_state_sha256"].clone();
    let vortices = std::fs::read_to_string(a.join("vortices.csv")).ok();
    std::fs::remove_file(a.join("checkpoints/checkpoint_000000000060.bin")).unwrap();
    let out = he4sph()
        .arg("resume")
        .arg(&a)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_success(&out);
    let m = json(a.join("manifest.json"));
    assert_eq!(m["steps"], 60);
    assert_eq!(
        m["final_state_sha256"], reference,
        "{scene}: resumed from 30 to 60"
    );
    assert_eq!(
        std::fs::read_to_string(a.join("vortices.csv")).ok(),
        vortices,
        "{scene}: vortices.csv"
    );
}

/// Without an adapter `--backend gpu` exits 2 saying why and how to get one, and `auto` falls
/// back to the CPU with a warning. An f64 request with the GPU backend is refused with exit 2
/// before a run directory is made.
#[test]
fn gpu_backend_refusals_and_auto_fallback() {
    let tmp = tempfile::tempdir().unwrap();
    let no_adapter = |backend: &str, out: &str| {
        he4sph()
            .env("WGPU_BACKEND", "metal")
            .arg("run")
            .arg(root("configs/taylor_green.toml"))
            .arg("-o")
            .arg(tmp.path().join(out))
            .args(["--backend", backend, "--steps", "5", "--quiet"])
            .output()
            .unwrap()
    };
    let out = no_adapter("gpu", "g");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--backend gpu") && err.contains("mesa-vulkan-drivers"),
        "{err}"
    );
    // refused before the run directory is made, and pointing at the CPU backend
    assert!(!tmp.path().join("g").exists());
    assert!(
        err.contains("--backend cpu") && !err.contains("frame_every"),
        "{err}"
    );
    let out = no_adapter("auto", "a");
    assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("backend auto: running on the CPU backend"),
        "{err}"
    );
    assert!(json(tmp.path().join("a/manifest.json"))["backend"]
        .as_str()
        .unwrap()
        .starts_with("cpu"));

    let refused = |scene: &str, extra: &[&str], want: &str| {
        let dir = tmp.path().join("r");
        let out = he4sph()
            .arg("run")
            .arg(root(scene))
            .arg("-o")
            .arg(&dir)
            .args(["--backend", "gpu", "--steps", "5", "--quiet", "--force"])
            .args(extra)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{scene} {extra:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{err}");
    };
    refused(
        "configs/taylor_green.toml",
        &["--precision", "f64"],
        "run.precision",
    );
    assert!(!tmp.path().join("r").exists());
}

/// `he4sph bench` measures each backend at each size and writes its JSON report: particle-steps
/// per second, per-pass times, the machine and the adapter; bad lists exit 2.
#[test]
fn bench_writes_a_report_per_backend_and_size() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("bench.json");
    let gpu_here = adapter_here();
    let o = he4sph()
        .args([
            "bench",
            "--sizes",
            "1500,3000",
            "--seconds",
            "0.2",
            "--threads",
            "1",
        ])
        .args(["--backend", if gpu_here { "cpu,gpu" } else { "cpu" }])
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert_success(&o);
    let r = json(&out);
    let results = r["results"].as_array().unwrap();
    assert_eq!(results.len(), if gpu_here { 4 } else { 2 }, "{r}");
    for m in results {
        assert!(m["particles"].as_u64().unwrap() >= 1500, "{m}");
        assert!(
            m["particle_steps_per_second"].as_f64().unwrap() > 0.0,
            "{m}"
        );
        let stages = m["stages_ms_per_step"].as_object().unwrap();
        for s in ["neighbours", "density", "forces"] {
            assert!(stages[s].as_f64().unwrap() > 0.0, "{s}: {m}");
        }
    }
    assert!(r["machine"]["cores"].as_u64().unwrap() >= 1);
    if gpu_here {
        assert!(results[1]["backend"].as_str().unwrap().starts_with("gpu"));
    }
    for bad in [
        ["--sizes", "ten"],
        ["--backend", "quantum"],
        ["--seconds", "0"],
    ] {
        let o = he4sph()
            .arg("bench")
            .args(bad)
            .arg("-o")
            .arg(tmp.path().join("x.json"))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        assert!(!tmp.path().join("x.json").exists());
    }
}

/// Neighbour lists split over four buffers (as where one binding would pass the adapter's
/// `max_storage_buffer_binding_size`: lavapipe allows 128 MiB, the lists of 1M particles need
/// 320 MB) give the same state, bit for bit, as one buffer; a split that four buffers cannot hold
/// is refused naming the sizes.
#[test]
fn split_neighbour_lists_give_the_same_state() {
    let sc = Scene::load(
        &root("configs/rotating_cylinder_small.toml"),
        &["cylinder.resolution=40".into()],
    )
    .expect("scene");
    let Some(mut whole) = gpu(&sc) else { return };
    let setup = scenes::build::<f32>(&sc);
    let n = setup.particles.len() as u64;
    // 25 slots a buffer: the 80 slots of h = 1.5 dp take four buffers
    let mut split =
        GpuBackend::new_with_binding_limit(setup.params, setup.particles, Some(25 * 4 * n))
            .expect("split lists");
    for _ in 0..100 {
        whole.step().unwrap();
        split.step().unwrap();
    }
    assert_eq!(whole.state_hash(), split.state_hash());
    let setup = scenes::build::<f32>(&sc);
    let err = GpuBackend::new_with_binding_limit(setup.params, setup.particles, Some(10 * 4 * n))
        .err()
        .expect("refused");
    assert!(
        err.to_string().contains("neighbour lists") && err.to_string().contains("bindings"),
        "{err}"
    );
}

/// Frames splatted from the solver's buffers on the device match the frames of the same step
/// drawn from its snapshot (the host path) field by field, and drawing them reads nothing of the
/// state back.
#[test]
fn frames_from_the_device_match_frames_from_the_snapshot() {
    use he4sph::render::frame::{self, Field, FrameContext, FrameSettings, Image, View};
    let setup = four_discs(&["vortex.circulation=\"spin\"".into()]);
    let (dp, h) = (setup.params.dp, setup.params.h);
    let spin = setup.params.two_fluid.as_ref().map(|t| t.spin).unwrap();
    let Some(mut g) = gpu_of(setup) else {
        return;
    };
    for _ in 0..12 {
        g.step().unwrap();
    }
    let s = g.snapshot();
    let gpu = he4sph::render::Gpu::on(g.device().unwrap());
    let settings = FrameSettings {
        width: 400,
        ..Default::default()
    };
    let view = View::fit(&s, dp, settings.width);
    let qk = g.params().vortex.as_ref().map(|v| v.q_kappa()).unwrap();
    let ctx = |host: bool| FrameContext {
        scene: "four discs",
        step: g.steps(),
        time: g.time(),
        snapshot: host.then_some(&s),
        device: (!host).then_some(&g as &dyn he4sph::device::DeviceFrames),
        particles: g.len(),
        vortices: g.vortices().map(|v| (v, qk)),
        dp,
        h,
        spin,
        kappa: Some(0.01),
        reference_speed: 1.0,
        rotational: None,
    };
    let reads = g.state_reads().unwrap();
    for field in [
        Field::Species,
        Field::Speed,
        Field::Spin,
        Field::Pressure,
        Field::Circulation,
        Field::Vortex,
    ] {
        let a = frame::render(&gpu, &ctx(true), &view, &settings, field).unwrap();
        let b = frame::render(&gpu, &ctx(false), &view, &settings, field).unwrap();
        let words = |i: &Image| -> Vec<u32> {
            match i {
                Image::Rgb(c) => c
                    .rgb
                    .chunks(3)
                    .map(|p| u32::from_le_bytes([p[0], p[1], p[2], 0]))
                    .collect(),
                Image::Grey16 { data, .. } => data.iter().map(|&v| v as u32).collect(),
            }
        };
        let (wa, wb) = (words(&a.image), words(&b.image));
        assert_eq!(wa.len(), wb.len(), "{field:?}");
        let differ = wa.iter().zip(&wb).filter(|(x, y)| x != y).count();
        let share = differ as f64 / wa.len() as f64;
        eprintln!(
            "{field:?}: {differ} of {} pixels differ ({share:.2e})",
            wa.len()
        );
        // the same values in f32; pixel positions differ by f32 rounding of the view transform,
        // which moves a disc's edge across a pixel centre now and then
        assert!(share < 1e-4, "{field:?}: {share}");
        // the colour-bar range: the same to a few f32 roundings (the device forms 2ω m/ρ in
        // another order than the host)
        let close = |x: f64, y: f64| (x - y).abs() <= 5e-7 * x.abs().max(y.abs());
        assert!(
            close(a.meta.value_min, b.meta.value_min),
            "{field:?}: {} against {}",
            a.meta.value_min,
            b.meta.value_min
        );
        assert!(
            close(a.meta.value_max, b.meta.value_max),
            "{field:?}: {} against {}",
            a.meta.value_max,
            b.meta.value_max
        );
        assert_eq!(a.meta.particles, b.meta.particles);
    }
    assert_eq!(
        g.state_reads().unwrap(),
        reads,
        "device frames read the state back"
    );
    // the fields whose diagnostics the host computes say so without a snapshot
    let e = frame::render(&gpu, &ctx(false), &view, &settings, Field::Cluster)
        .err()
        .expect("cluster frame without a snapshot");
    assert!(e.contains("snapshot"), "{e}");
}

/// A GPU run's frames come from the device: frames every 5 steps read the state back no more
/// often than a run without frames does (rows, checkpoints and the hash read it).
#[test]
fn gpu_frames_read_nothing_back() {
    if !adapter_here() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let mut reads = vec![];
    for (name, every) in [("off", "0"), ("on", "5")] {
        let dir = tmp.path().join(name);
        let out = run_scene(
            "configs/rotating_cylinder_small.toml",
            &dir,
            &[
                "--quiet",
                "--backend",
                "gpu",
                "--steps",
                "40",
                "--set",
                "cylinder.resolution=40",
                "--set",
                &format!("output.frame_every={every}"),
                "--set",
                "output.frame_width=200",
                "--set",
                "output.fields=[\"species\", \"speed\", \"pressure\"]",
            ],
        );
        assert_success(&out);
        let m = json(dir.join("manifest.json"));
        reads.push(
            m["device_state_reads"]
                .as_u64()
                .expect("device_state_reads"),
        );
        if every != "0" {
            assert_eq!(m["frames"]["frames_written"], 27, "{m}");
        }
    }
    eprintln!(
        "state reads without frames {}, with frames every 5 steps {}",
        reads[0], reads[1]
    );
    assert_eq!(reads[0], reads[1]);
}

/// Two-fluid conservation on the device: with the wall stopped and every term that couples the
/// fluid to the wall off, a counterflow (superfluid turning, normal fluid at rest) keeps its total
/// angular momentum Σ m (r × v) while mutual friction moves it from one species to the other, as
/// on the CPU (`tests/two_fluid_terms.rs`), and the normal fluid gains what the CPU's f32 run
/// gives it.
#[test]
fn friction_moves_angular_momentum_between_species_on_the_device() {
    const CYL: &str = "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 24\n[helium]\nrho_s_fraction = 0.834\nkappa = 0.001\n";
    let sc = scene(
        CYL,
        &[
            "cylinder.initial_state=\"rigid\"",
            "cylinder.wall_omega=0",
            "two_fluid.wall_friction=false",
            "two_fluid.interface_model=\"none\"",
            "physics.viscosity=false",
            "physics.rotational_force=false",
            "sph.riemann=false",
            "sph.collision=false",
        ],
    );
    let mut setup = scenes::build::<f32>(&sc);
    for i in 0..setup.particles.len() {
        if setup.particles.kind[i] == he4sph::sph::state::Kind::Normal {
            setup.particles.vx[i] = 0.0;
            setup.particles.vy[i] = 0.0;
        }
    }
    let mut c = CpuBackend::new(setup.params.clone(), setup.particles.clone()).unwrap();
    let Some(mut g) = gpu_of(setup) else {
        return;
    };
    let species = |s: &Snapshot, kind: Option<he4sph::sph::state::Kind>| {
        (0..s.x.len())
            .filter(|&i| s.kind[i].is_fluid() && kind.is_none_or(|k| s.kind[i] == k))
            .map(|i| s.mass[i] * (s.x[i] * s.vy[i] - s.y[i] * s.vx[i]))
            .sum::<f64>()
    };
    let normal = Some(he4sph::sph::state::Kind::Normal);
    let s0 = g.snapshot();
    let (l0, n0) = (species(&s0, None), species(&s0, normal));
    while g.time() < 0.2 {
        g.step().unwrap();
        c.step().unwrap();
    }
    let (sg, sc) = (g.snapshot(), c.snapshot());
    let (l, n) = (species(&sg, None), species(&sg, normal));
    let n_cpu = species(&sc, normal);
    eprintln!("GPU: L {l0:e} → {l:e}; normal {n0:e} → {n:e} (CPU f32 {n_cpu:e})");
    assert!(n > 0.05 * l0, "friction moved too little: {n:e} of {l0:e}");
    assert!(((l - l0) / l0).abs() < 0.01, "L {l0:e} → {l:e}");
    assert!(
        ((n - n_cpu) / n_cpu).abs() < 1e-3,
        "normal fluid's L {n:e} against the CPU's {n_cpu:e}"
    );
}
