//! Solver properties that can fail: conservation, decay rates, determinism, stability at the
//! extremes, precision cross-check, and a regression against a stored cavity reference.

#![allow(clippy::needless_range_loop)]

mod common;
use common::*;

use he4sph::backend::cpu::CpuBackend;
use he4sph::backend::Backend;
use he4sph::run::{make_backend, thread_pool};
use he4sph::scenes;
use he4sph::sph::state::Kind;

fn momentum(b: &dyn Backend) -> (f64, f64, f64) {
    fluid_momentum(&b.snapshot())
}

/// In a periodic box every pair term (pressure, Riemann, viscosity, collision) is equal and
/// opposite, so total momentum stays at its initial value to round-off.
#[test]
fn pair_terms_conserve_momentum() {
    let sc = scene(
        TG,
        &[
            "taylor_green.resolution=20",
            "sph.collision=true",
            "taylor_green.perturbation=0.3",
        ],
    );
    let mut b = make_backend(&sc).unwrap();
    let (px0, py0, scale) = momentum(b.as_ref());
    for _ in 0..100 {
        b.step().unwrap();
    }
    let (px, py, _) = momentum(b.as_ref());
    assert!(
        (px - px0).abs() < 1e-13 * scale.max(1.0) * 100.0,
        "Δpx = {}",
        px - px0
    );
    assert!(
        (py - py0).abs() < 1e-13 * scale.max(1.0) * 100.0,
        "Δpy = {}",
        py - py0
    );
}

/// A coarse (30×30) Taylor–Green run decays at the analytic rate exp(−16π²νt) within 5 % (3.2 %
/// measured; 1.0 % at the scene's 50×50).
#[test]
fn taylor_green_decays_at_analytic_rate() {
    let sc = scene(TG, &["taylor_green.resolution=30"]);
    let mut b = make_backend(&sc).unwrap();
    let (mut t, mut lk) = (vec![], vec![]);
    while b.time() < 1.0 {
        b.step().unwrap();
        if b.steps().is_multiple_of(20) && b.time() > 0.1 {
            t.push(b.time());
            lk.push(b.snapshot().kinetic_energy().ln());
        }
    }
    let (_, slope) = he4sph::analysis::fit::linear_fit(&t, &lk).unwrap();
    let analytic = scenes::taylor_green::energy_decay_rate(&sc);
    let err = (-slope - analytic).abs() / analytic;
    assert!(
        err < 0.05,
        "decay rate {} vs {analytic} ({:.1} %)",
        -slope,
        100.0 * err
    );
}

/// Taylor–Green at Re = 4, where the viscous bound 0.125 h²/ν governs the step: with the
/// viscosity in two sub-steps (`sph.viscous_substeps` = 2) the run takes at most 0.6 of the
/// steps (the sound speed's bound then governs, 1.9× the viscous one) and still decays at the
/// analytic rate within 4 % (`he4sph run configs/taylor_green.toml --set
/// taylor_green.reynolds=4 ...` at 50 across: 2.6 % in one step, 2.2 % in two sub-steps).
#[test]
fn viscous_substeps_lift_the_viscous_bound_and_keep_the_decay() {
    let run = |n: u32| {
        let sc = scene(
            TG,
            &[
                "taylor_green.resolution=50",
                "taylor_green.reynolds=4",
                &format!("sph.viscous_substeps={n}"),
            ],
        );
        let mut b = make_backend(&sc).unwrap();
        let (mut t, mut lk) = (vec![], vec![]);
        while b.time() < 0.12 {
            b.step().unwrap();
            if b.time() > 0.02 {
                t.push(b.time());
                lk.push(b.snapshot().kinetic_energy().ln());
            }
        }
        let (_, slope) = he4sph::analysis::fit::linear_fit(&t, &lk).unwrap();
        let analytic = scenes::taylor_green::energy_decay_rate(&sc);
        (b.steps(), (-slope - analytic).abs() / analytic)
    };
    let (steps1, err1) = run(1);
    let (steps2, err2) = run(2);
    eprintln!(
        "one step: {steps1} steps, decay error {err1:.4}; two sub-steps: {steps2} steps, {err2:.4}"
    );
    assert!(err1 < 0.04 && err2 < 0.04, "{err1} {err2}");
    assert!(
        (steps2 as f64) < 0.6 * steps1 as f64,
        "{steps2} against {steps1}"
    );
}

/// Over several MPI ranks the viscous sub-steps are refused with the key named (each sub-step
/// would need the halo's velocities).
#[test]
fn viscous_substeps_over_ranks_are_refused() {
    const CAVITY: &str = "[scene]\nkind = \"cavity\"\n[cavity]\nresolution = 24\n";
    let sc = scene(CAVITY, &["sph.viscous_substeps=2"]);
    let setup = scenes::build::<f64>(&sc);
    let why = he4sph::backend::domain::unsupported(&setup.params, setup.particles.len(), 2);
    assert!(
        why.as_deref()
            .is_some_and(|w| w.contains("sph.viscous_substeps")),
        "{why:?}"
    );
    let sc = scene(CAVITY, &[]);
    let setup = scenes::build::<f64>(&sc);
    assert_eq!(
        he4sph::backend::domain::unsupported(&setup.params, setup.particles.len(), 2),
        None
    );
}

/// Same seed, 1 and 2 threads: identical state hash.
#[test]
fn deterministic_across_thread_counts() {
    let sc = scene(TG, &["taylor_green.resolution=24", "sph.collision=true"]);
    let hash = |threads: u64| {
        thread_pool(threads).unwrap().install(|| {
            let mut b = make_backend(&sc).unwrap();
            for _ in 0..60 {
                b.step().unwrap();
            }
            b.state_hash()
        })
    };
    let h1 = hash(1);
    assert_eq!(h1, hash(2));
    let other = scene(
        TG,
        &[
            "taylor_green.resolution=24",
            "sph.collision=true",
            "scene.seed=2",
        ],
    );
    let mut b = make_backend(&other).unwrap();
    for _ in 0..60 {
        b.step().unwrap();
    }
    assert_ne!(h1, b.state_hash(), "the seed must matter");
}

/// The passes' SIMD lanes (`run.simd`: AVX2, four f64 or eight f32 lanes) give the scalar
/// passes' state bit for bit in both precisions: Taylor–Green (periodic images) with collisions,
/// and the cavity (walls, viscosity, transport velocity). Where the CPU has no AVX2 both runs are
/// scalar and the test says so.
#[test]
fn simd_lanes_equal_the_scalar_passes_bit_for_bit() {
    for (text, sets) in [
        (
            TG,
            &["taylor_green.resolution=24", "sph.collision=true"][..],
        ),
        (CAVITY, &["cavity.resolution=24"][..]),
        (
            TG,
            &[
                "taylor_green.resolution=24",
                "sph.collision=true",
                "run.precision=\"f32\"",
            ][..],
        ),
        (
            CAVITY,
            &["cavity.resolution=24", "run.precision=\"f32\""][..],
        ),
    ] {
        let (on, off, lanes) = hashes_with_and_without_lanes(&scene(text, sets), 60);
        assert_eq!(on, off, "lanes and scalar passes differ on {sets:?}");
        if !lanes {
            eprintln!("no AVX2 here: both runs were scalar");
        }
    }
}

/// At the stability bound the cavity stays bounded; at 3× the bound it is caught as a blow-up with
/// a message naming step and particle.
#[test]
fn time_step_bound_and_blow_up() {
    // Re = 1, so that the viscous bound 0.125 h²/ν sets the step
    let sc = scene(CAVITY, &["cavity.resolution=20", "cavity.reynolds=1"]);
    let mut b = make_backend(&sc).unwrap();
    for _ in 0..1500 {
        b.step().unwrap();
    }
    let vmax = b.snapshot().max_speed();
    assert!(
        vmax.is_finite() && vmax < 3.0,
        "max speed {vmax} at the bound (lid 1, c0 10)"
    );

    let sc = scene(
        CAVITY,
        &["cavity.resolution=20", "cavity.reynolds=1", "run.safety=3"],
    );
    let mut b = make_backend(&sc).unwrap();
    let mut err = None;
    for _ in 0..5000 {
        if let Err(e) = b.step() {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("3× the time-step bound must blow up");
    let msg = e.to_string();
    assert!(msg.contains("step") && msg.contains("particle"), "{msg}");
}

/// Blow-up through the binary: exit code 3 and a manifest that says so.
#[test]
fn blow_up_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_scene(
        "configs/cavity_re100.toml",
        &dir.path().join("run"),
        &[
            "--set",
            "cavity.resolution=20",
            "--set",
            "cavity.reynolds=1",
            "--set",
            "run.safety=3",
            "--until",
            "5",
            "--quiet",
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("blow-up at step"));
    let m = json(dir.path().join("run/manifest.json"));
    assert_eq!(m["status"], "blow-up", "{m}");
}

/// A two-fluid run far past the time-step bound (safety 10; 8 still runs) blows up with exit 3, a message naming
/// the step and the particle, and a manifest whose status is `blow-up`.
#[test]
fn two_fluid_blow_up_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = run_scene(
        "configs/rotating_cylinder_small.toml",
        &run,
        &[
            "--set",
            "cylinder.resolution=24",
            "--set",
            "run.safety=10",
            "--set",
            "output.frame_every=0",
            "--steps",
            "3000",
            "--quiet",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(
        err.contains("blow-up at step") && err.contains("particle"),
        "{err}"
    );
    let m = json(run.join("manifest.json"));
    assert_eq!(m["status"], "blow-up", "{m}");
    assert!(
        m["message"].as_str().unwrap_or("").contains("particle"),
        "{m}"
    );
}

/// Two particles at the same position give finite forces (∇W(0) = 0, no division by r).
#[test]
fn coincident_particles_give_no_nan() {
    let sc = scene(
        TG,
        &[
            "taylor_green.resolution=16",
            "sph.collision=true",
            "sph.riemann=true",
        ],
    );
    let mut setup = scenes::build::<f64>(&sc);
    let p = &mut setup.particles;
    p.x[1] = p.x[0];
    p.y[1] = p.y[0];
    let mut b = CpuBackend::new(setup.params, setup.particles).unwrap();
    for _ in 0..50 {
        b.step().unwrap();
    }
    let s = b.snapshot();
    assert!(s.vx.iter().chain(&s.vy).chain(&s.p).all(|v| v.is_finite()));
}

/// The stage timers count the steps alone: the evaluation before the first step (the initial
/// sort, lists and passes) is the setup, so Σ stages / steps is the cost of a step on every
/// backend (the GPU backend times its steps only).
#[test]
fn stage_timers_count_steps_not_the_setup() {
    let sc = scene(TG, &["taylor_green.resolution=16"]);
    let setup = scenes::build::<f64>(&sc);
    let mut b = CpuBackend::new(setup.params, setup.particles).unwrap();
    let t = b.timers();
    assert!(t.stages.is_empty(), "stages before a step: {:?}", t.stages);
    assert!(t.setup > std::time::Duration::ZERO);
    let setup_time = t.setup;
    b.step().unwrap();
    let t = b.timers();
    for stage in ["neighbours", "density", "forces", "integrate", "check"] {
        assert!(t.stages.contains_key(stage), "no {stage} after a step");
    }
    assert_eq!(t.setup, setup_time, "a step changed the setup time");
}

/// Zero viscosity runs: no NaN, no energy gain, and only the Riemann solver's dissipation (7 % over
/// 200 steps at 20×20 measured).
#[test]
fn zero_viscosity_runs() {
    let sc = scene(
        TG,
        &["taylor_green.resolution=20", "fluid.kinematic_viscosity=0"],
    );
    let mut b = make_backend(&sc).unwrap();
    let ke0 = b.snapshot().kinetic_energy();
    for _ in 0..200 {
        b.step().unwrap();
    }
    let ke = b.snapshot().kinetic_energy();
    assert!(ke / ke0 > 0.85 && ke / ke0 < 1.001, "KE ratio {}", ke / ke0);
}

/// The smallest cavity the config allows runs.
#[test]
fn smallest_cavity_runs() {
    let sc = scene(CAVITY, &["cavity.resolution=4"]);
    let mut b = make_backend(&sc).unwrap();
    for _ in 0..200 {
        b.step().unwrap();
    }
    assert!(b.snapshot().max_speed().is_finite());
}

/// f32 and f64 agree on a short run.
#[test]
fn precisions_agree() {
    let ke = |p: &str| {
        let sc = scene(
            TG,
            &[
                "taylor_green.resolution=20",
                &format!("run.precision=\"{p}\""),
            ],
        );
        let mut b = make_backend(&sc).unwrap();
        while b.time() < 0.1 {
            b.step().unwrap();
        }
        b.snapshot().kinetic_energy()
    };
    let (a, b) = (ke("f64"), ke("f32"));
    assert!((a / b - 1.0).abs() < 1e-3, "f64 {a} f32 {b}");
}

/// Wall particles of a lid are fixed and never move, fluid particles stay in the box.
#[test]
fn walls_stay_fixed() {
    let sc = scene(CAVITY, &["cavity.resolution=12"]);
    let setup = scenes::build::<f64>(&sc);
    let s0 = he4sph::sph::state::Snapshot::from_particles(&setup.particles);
    let mut b = CpuBackend::new(setup.params, setup.particles).unwrap();
    for _ in 0..300 {
        b.step().unwrap();
    }
    let s = b.snapshot();
    let mut walls = 0;
    for k in 0..s.x.len() {
        if s.kind[k] == Kind::Wall {
            // position and prescribed velocity (the lid's) unchanged, in both directions
            assert_eq!((s.x[k], s.y[k]), (s0.x[k], s0.y[k]), "wall {k}");
            assert_eq!((s.vx[k], s.vy[k]), (s0.vx[k], s0.vy[k]), "wall {k}");
            walls += 1;
        } else {
            assert!((0.0..=1.0).contains(&s.x[k]) && (0.0..=1.0).contains(&s.y[k]));
        }
    }
    assert!(walls > 100, "{walls}");
}

/// A short cavity run matches the stored reference centreline (regression, tolerance 2e-3).
#[test]
fn cavity_matches_stored_reference() {
    let sc = scene(CAVITY, &["cavity.resolution=20"]);
    let mut b = make_backend(&sc).unwrap();
    while b.time() < 0.5 {
        b.step().unwrap();
    }
    let s = b.snapshot();
    let h = 1.5 / 20.0;
    let text = std::fs::read_to_string(root("tests/validation/cavity_n20_t0.5.csv")).unwrap();
    let mut n = 0;
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let coord: f64 = f[1].parse().unwrap();
        let want: f64 = f[2].parse().unwrap();
        let got = he4sph::analysis::ghia::sample_line(
            &s,
            h,
            1.0,
            1.0,
            if f[0] == "u" {
                "u_vertical_centreline"
            } else {
                "v_horizontal_centreline"
            },
            coord,
        )
        .velocity;
        if std::env::var("HE4SPH_WRITE_REFERENCE").is_ok() {
            refuse_under_ci("HE4SPH_WRITE_REFERENCE");
            println!("{},{coord},{got:.6}", f[0]);
        } else {
            assert!(
                (got - want).abs() < 2e-3,
                "{} at {coord}: {got} vs stored {want}",
                f[0]
            );
        }
        n += 1;
    }
    assert_eq!(n, 18);
}
