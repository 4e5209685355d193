//! The two-fluid model in the rotating cylinder: conservation, exact solutions, extremes.

mod common;
use common::*;

use he4sph::analysis::rotation::{angular_momentum, omega_fit};
use he4sph::backend::cpu::CpuBackend;
use he4sph::backend::Backend;
use he4sph::run::make_backend;
use he4sph::scenes;
use he4sph::sph::state::Kind;

const CYL: &str = "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 24\n[helium]\nrho_s_fraction = 0.834\nkappa = 0.001\n";

/// With the wall stopped and no viscosity, spin force or the dissipative pair terms that couple the
/// fluid to the no-slip wall (Riemann dissipation and inelastic collisions), a rigidly rotating
/// fluid keeps its angular momentum: pressure forces are central and the ring wall is smooth
/// (measured: +0.15 % in 0.3 s; with Riemann and collisions on, −20 %, a wall friction).
#[test]
fn angular_momentum_conserved_without_wall_torque() {
    let sc = scene(
        CYL,
        &[
            "cylinder.initial_state=\"rigid\"",
            "cylinder.wall_omega=0",
            "physics.viscosity=false",
            "physics.rotational_force=false",
            "physics.mutual_friction=false",
            "sph.riemann=false",
            "sph.collision=false",
        ],
    );
    let mut b = make_backend(&sc).unwrap();
    let l0 = angular_momentum(&b.snapshot());
    while b.time() < 0.3 {
        b.step().unwrap();
    }
    let l = angular_momentum(&b.snapshot());
    assert!(l0 > 0.0 && ((l - l0) / l0).abs() < 0.01, "L {l0:e} → {l:e}");
}

/// Rigid rotation as the initial state, with the wall at the same Ω, stays rigid: both fits within
/// 3 % of Ω after 0.5 s with every term on.
#[test]
fn rigid_rotation_stays_rigid() {
    let sc = scene(CYL, &["cylinder.initial_state=\"rigid\""]);
    let mut b = make_backend(&sc).unwrap();
    while b.time() < 0.5 {
        b.step().unwrap();
    }
    let s = b.snapshot();
    for k in [Kind::Superfluid, Kind::Normal] {
        let w = omega_fit(&s, k);
        assert!((w / 5.0 - 1.0).abs() < 0.03, "{k:?}: ω = {w}");
    }
}

/// Cω = 0 means ω0 = 0, so the rotational force adds nothing: the same state as with the term off.
#[test]
fn zero_c_omega_gives_no_rotational_force() {
    let run = |sets: &[&str]| {
        let mut b = make_backend(&scene(CYL, sets)).unwrap();
        for _ in 0..100 {
            b.step().unwrap();
        }
        b.state_hash()
    };
    assert_eq!(
        run(&["spin.c_omega=0"]),
        run(&["spin.c_omega=0.5", "physics.rotational_force=false"])
    );
    assert_ne!(
        run(&["spin.c_omega=0.5"]),
        run(&["spin.c_omega=0.5", "physics.rotational_force=false"])
    );
}

/// Ω = 0 with no interfacial force stays at rest up to the relaxation of the initial ring layout:
/// the largest speed stays below 2 % of the sound speed (0.1 cm/s; measured 0.054 after 300 steps,
/// decaying to 0.015 by 3 s) and no particle is driven anywhere.
#[test]
fn zero_omega_stays_at_rest() {
    let sc = scene(
        CYL,
        &["cylinder.omega=0", "two_fluid.interface_model=\"none\""],
    );
    let mut b = make_backend(&sc).unwrap();
    for _ in 0..300 {
        b.step().unwrap();
    }
    let v = b.snapshot().max_speed();
    assert!(v < 0.1, "max speed {v}");
    let l = angular_momentum(&b.snapshot());
    // the rigid rotation at Ω = 5 rad/s carries L ≈ 1.1e-4; relaxation leaves ~5e-9
    assert!(l.abs() < 2e-8, "angular momentum {l:e}");
}

/// Near the ends of the table (ρs/ρ = 0.13 at 2.15 K, ρn/ρ = 0.07 at 1.4 K) the model runs
/// without NaN.
#[test]
fn extreme_temperatures_run() {
    for t in ["2.15", "1.4"] {
        let sc = scene(
            "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 20\n",
            &[&format!("cylinder.temperature={t}")],
        );
        let mut b = make_backend(&sc).unwrap();
        for _ in 0..400 {
            b.step().unwrap_or_else(|e| panic!("T = {t}: {e}"));
        }
        let s = b.snapshot();
        assert!(
            s.vx.iter().chain(&s.vy).chain(&s.p).all(|v| v.is_finite()),
            "T = {t}"
        );
    }
}

/// The partial-density reading: species masses in the ratio ρn/ρs, a time step bounded by the light
/// species' larger sound speed, and a spin-up that stays weakly compressible in each species: no
/// particle's density leaves its species' rest density by more than 5 % in 600 steps (measured:
/// 2.2 % normal, 3.5 % superfluid; density errors scale as 1/c², so a species run at the other's
/// sound speed would be off by about five times as much). The mean density is not checked: with
/// summation density it is the rest density by construction.
#[test]
fn partial_densities_run() {
    let sc = scene(CYL, &["two_fluid.species_density=\"partial\""]);
    let setup = scenes::build::<f64>(&sc);
    let tf = setup.params.two_fluid.clone().unwrap();
    let rest = tf.rest_density;
    let p = &setup.particles;
    let mass = |k: Kind| p.mass[p.kind.iter().position(|&q| q == k).unwrap()];
    let want = sc.cylinder.rho_n() / sc.cylinder.rho_s();
    assert!((mass(Kind::Normal) / mass(Kind::Superfluid) / want - 1.0).abs() < 1e-12);
    let c_light = tf.sound_speed[Kind::Normal as usize];
    assert!(c_light > tf.sound_speed[Kind::Superfluid as usize]);
    let h = setup.params.h;
    let mut b = CpuBackend::new(setup.params, setup.particles).unwrap();
    let mut worst = [0.0f64; 2];
    for _ in 0..600 {
        b.step().unwrap();
        assert!(
            b.dt() <= 0.25 * h / c_light * (1.0 + 1e-12),
            "dt {}",
            b.dt()
        );
        let s = b.snapshot();
        for i in 0..s.x.len() {
            let k = s.kind[i];
            if k.is_fluid() {
                let e = (s.rho[i] / rest[k as usize] - 1.0).abs();
                worst[k as usize] = worst[k as usize].max(e);
            }
        }
    }
    eprintln!(
        "largest density deviation: normal {:.4}, superfluid {:.4}",
        worst[0], worst[1]
    );
    assert!(worst[0] < 0.05 && worst[1] < 0.05, "{worst:?}");
}

/// Temperatures at the lambda point or outside the table, fractions that do not sum to 1, and an
/// Ω whose time step is absurdly small are refused before any output, with exit 2.
#[test]
fn bad_two_fluid_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("c.toml"), CYL).unwrap();
    for (set, want) in [
        ("cylinder.temperature=2.1768", "lambda point"),
        ("cylinder.temperature=2.5", "lambda point"),
        ("cylinder.temperature=1.2", "outside the helium table"),
        ("helium.rho_n_fraction=0.3", "must be 1"),
        ("cylinder.omega=1e6", "time step"),
        ("two_fluid.species_density=\"half\"", "equal, partial"),
        ("two_fluid.ghost_velocity=\"wall\"", "normal, all_fluid"),
        ("two_fluid.wall_friction=1", "wall_friction"),
    ] {
        let mut args = vec!["run", "c.toml", "-o", "out", "--set", set];
        if set.starts_with("helium.rho_n") {
            args.extend(["--set", "helium.rho_s_fraction=0.8"]);
        }
        let out = run_in(dir.path(), &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(want), "{set}: {err}");
        assert!(!dir.path().join("out").exists());
    }
}

/// A short rotating run writes the rotating columns, profile.csv and the entropy in the manifest.
#[test]
fn rotating_run_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    assert_success(&run_scene(
        "configs/rotating_cylinder_small.toml",
        &run,
        &[
            "--quiet",
            "--set",
            "cylinder.resolution=20",
            "--until",
            "0.2",
        ],
    ));
    let m = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let header = m.lines().next().unwrap();
    for c in [
        "omega_fit_superfluid",
        "omega_fit_normal",
        "angular_momentum",
        "cluster_size_rings",
    ] {
        assert!(header.contains(c), "{header}");
    }
    let p = std::fs::read_to_string(run.join("profile.csv")).unwrap();
    assert_eq!(p.lines().count(), 21);
    let man = json(run.join("manifest.json"));
    let sigma = man["two_fluid"]["entropy_sigma"].as_f64().unwrap();
    assert!(
        (sigma / (1.428e-3 * 1.2276e6) - 1.0).abs() < 1e-3,
        "σ = {sigma}"
    );
    assert!(man["terms"]
        .as_array()
        .unwrap()
        .iter()
        .any(|t| t == "mutual_friction"));
}

/// A rotating run resumed from a checkpoint (rotating wall, species, mutual friction with its L(t))
/// ends in the state and metrics of one uninterrupted run.
#[test]
fn rotating_run_resumes_bit_for_bit() {
    let tmp = tempfile::tempdir().unwrap();
    let base = [
        "--quiet",
        "--set",
        "cylinder.resolution=20",
        "--set",
        "output.interval=0.02",
        "--set",
        "output.checkpoint_every=70",
    ];
    let a = tmp.path().join("a");
    let mut args = base.to_vec();
    args.extend(["--steps", "300"]);
    assert_success(&run_scene(
        "configs/rotating_cylinder_small.toml",
        &a,
        &args,
    ));
    let b = tmp.path().join("b");
    let mut args = base.to_vec();
    args.extend(["--steps", "170"]);
    assert_success(&run_scene(
        "configs/rotating_cylinder_small.toml",
        &b,
        &args,
    ));
    assert_success(
        &he4sph()
            .arg("resume")
            .arg(&b)
            .args(["--steps", "300", "--quiet"])
            .output()
            .unwrap(),
    );
    let read = |d: &std::path::Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    let hash = |d: &std::path::Path| json(d.join("manifest.json"))["final_state_sha256"].clone();
    assert_eq!(hash(&a), hash(&b));
    assert_eq!(read(&a, "metrics.csv"), read(&b, "metrics.csv"));
}

/// A temperature gradient drives the superfluid towards the warm side and the normal fluid away
/// from it (the fountain effect's counterflow); with a uniform T the term is absent. (σ = 1.75e3
/// erg/(g K), so 1e-3 K/cm already gives 1.75 cm/s²; 0.5 K/cm blows this scene up at once.)
#[test]
fn thermomechanical_counterflow() {
    let sc = scene(
        CYL,
        &[
            "cylinder.omega=0",
            "two_fluid.interface_model=\"none\"",
            "cylinder.temperature_gradient=0.001",
            "physics.mutual_friction=false",
        ],
    );
    let mut b = make_backend(&sc).unwrap();
    for _ in 0..100 {
        b.step().unwrap();
    }
    let s = b.snapshot();
    let mean_vx = |k: Kind| {
        let v: Vec<f64> = (0..s.x.len())
            .filter(|&i| s.kind[i] == k)
            .map(|i| s.vx[i])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (vs, vn) = (mean_vx(Kind::Superfluid), mean_vx(Kind::Normal));
    assert!(vs > 0.0 && vn < 0.0, "superfluid {vs:e}, normal {vn:e}");
    assert!(b.terms().contains(&"thermomechanical"));
    let uniform = make_backend(&scene(CYL, &["cylinder.omega=0"])).unwrap();
    assert!(!uniform.terms().contains(&"thermomechanical"));
}

/// The passes' SIMD lanes give the scalar passes' state bit for bit on the two-fluid cylinder:
/// as it is (the superfluid's force sums in lanes, with Riemann and the interface pressure), and
/// with every term on (the force lanes then stand aside; density and pressure still run in
/// lanes, the friction sums included).
#[test]
fn simd_lanes_equal_the_scalar_passes_on_the_cylinder() {
    for sets in [
        &["two_fluid.interface_tension=0.05"][..],
        &["two_fluid.interface_tension=0.05", "run.precision=\"f32\""][..],
        &[
            "two_fluid.interface_model=\"hu_adams_csf\"",
            "two_fluid.interface_tension=0.03",
            "cylinder.temperature_gradient=0.001",
            "spin.c_omega=0.05",
        ][..],
    ] {
        let (on, off, lanes) = hashes_with_and_without_lanes(&scene(CYL, sets), 120);
        assert_eq!(on, off, "lanes and scalar passes differ with {sets:?}");
        if !lanes {
            eprintln!("no AVX2 here: both runs were scalar");
        }
    }
}

/// Same seed, 1 and 2 threads, every two-fluid term on (mutual friction against fluid and wall,
/// rotational force, the thermomechanical term of a gradient, the Hu–Adams interface stress,
/// Riemann and collisions): identical state hash.
#[test]
fn rotating_cylinder_deterministic_across_thread_counts() {
    let sc = scene(
        CYL,
        &[
            "two_fluid.interface_model=\"hu_adams_csf\"",
            "two_fluid.interface_tension=0.03",
            "cylinder.temperature_gradient=0.001",
            "spin.c_omega=0.05",
        ],
    );
    let hash = |threads: u64| {
        he4sph::run::thread_pool(threads).unwrap().install(|| {
            let mut b = make_backend(&sc).unwrap();
            for _ in 0..150 {
                b.step().unwrap();
            }
            let terms = b.terms();
            for s in [
                "mutual_friction",
                "rotational_force",
                "thermomechanical",
                "surface_tension",
                "collision",
                "riemann",
            ] {
                assert!(terms.contains(&s), "{s} is not summed: {terms:?}");
            }
            b.state_hash()
        })
    };
    assert_eq!(hash(1), hash(2));
}

/// The thermomechanical acceleration has the size the equations give: +σ∇T on the superfluid and
/// −(ρs/ρn) σ∇T on the normal fluid (Eqs. 1–2 divided by ρs and ρn), measured as the difference
/// the gradient makes to the first accelerations of the same state, averaged over the particles
/// at least 3h inside the wall (the difference-form gradient is exact for a linear T on a full
/// neighbourhood).
#[test]
fn thermomechanical_force_has_the_equations_magnitude() {
    let base = [
        "cylinder.omega=0",
        "two_fluid.interface_model=\"none\"",
        "physics.mutual_friction=false",
    ];
    let grad = 0.001;
    let g = format!("cylinder.temperature_gradient={grad}");
    let mut with = base.to_vec();
    with.push(&g);
    let sc = scene(CYL, &with);
    let accel = |sc: &he4sph::config::Scene| {
        let setup = scenes::build::<f64>(sc);
        let b = CpuBackend::new(setup.params, setup.particles).unwrap();
        let p = &b.particles;
        let mut a = vec![(0.0, 0.0); p.len()];
        for i in 0..p.len() {
            a[p.id[i] as usize] = (p.ax[i], p.ay[i]);
        }
        a
    };
    let (a1, a0) = (accel(&sc), accel(&scene(CYL, &base)));
    let setup = scenes::build::<f64>(&sc);
    let p = &setup.particles;
    let sigma = sc.cylinder.entropy();
    let ratio = sc.cylinder.rho_s() / sc.cylinder.rho_n();
    let inner = 0.5 * sc.cylinder.diameter - 3.0 * sc.sph.h_over_dp * sc.cylinder.dp();
    for (kind, want) in [
        (Kind::Superfluid, sigma * grad),
        (Kind::Normal, -ratio * sigma * grad),
    ] {
        let d: Vec<(f64, f64)> = (0..p.len())
            .filter(|&k| p.kind[k] == kind && p.x[k].hypot(p.y[k]) < inner)
            .map(|k| (a1[k].0 - a0[k].0, a1[k].1 - a0[k].1))
            .collect();
        let mx = d.iter().map(|v| v.0).sum::<f64>() / d.len() as f64;
        let my = d.iter().map(|v| v.1).sum::<f64>() / d.len() as f64;
        assert!(d.len() > 20, "{kind:?}: {}", d.len());
        assert!(
            (mx / want - 1.0).abs() < 0.02 && my.abs() < 0.02 * want.abs(),
            "{kind:?}: mean ({mx:e}, {my:e}), want ({want:e}, 0)"
        );
    }
}

/// The paper's square lattice (`cylinder.layout = "lattice"`) and `viscosity_pairs = "all"` run
/// from rigid rotation for 0.3 s without NaN, both species staying within 5 % of Ω; the lattice
/// fills the disc (π R²/dp² sites within 1 %).
#[test]
fn lattice_layout_and_all_pair_viscosity_run() {
    for sets in [
        vec![
            "cylinder.layout=\"lattice\"",
            "cylinder.initial_state=\"rigid\"",
        ],
        vec![
            "two_fluid.viscosity_pairs=\"all\"",
            "cylinder.initial_state=\"rigid\"",
        ],
    ] {
        let sc = scene(CYL, &sets);
        let mut b = make_backend(&sc).unwrap();
        let fluid = b.fluid_len() as f64;
        let disc = std::f64::consts::PI * 0.25 * 24.0 * 24.0;
        assert!(
            (fluid / disc - 1.0).abs() < 0.01,
            "{sets:?}: {fluid} sites against {disc}"
        );
        while b.time() < 0.3 {
            b.step().unwrap_or_else(|e| panic!("{sets:?}: {e}"));
        }
        let s = b.snapshot();
        for k in [Kind::Superfluid, Kind::Normal] {
            let w = omega_fit(&s, k);
            assert!((w / 5.0 - 1.0).abs() < 0.05, "{sets:?} {k:?}: ω = {w}");
        }
    }
}

/// The rows of a run's metrics.csv, with the columns of time and of the two species' fitted ω.
fn omega_fits(dir: &std::path::Path) -> (Vec<Vec<f64>>, [usize; 3]) {
    let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let cols = [
        col("time"),
        col("omega_fit_superfluid"),
        col("omega_fit_normal"),
    ];
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (rows, cols)
}

/// The default job's spin-up from rest (the wall starts at Ω, the fluid at rest), which every
/// other rigid-rotation test skips by starting rigid: at 40 across both species start at rest,
/// rise monotonically over the first 3 s and turn at Ω within 5 % by t = 4 s (measured 5.02 and
/// 5.01 rad/s; 5.28 / 5.31 by 8 s at this coarse resolution, 5.10 / 5.09 at the scene's 80).
#[test]
fn spin_up_from_rest_reaches_omega() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("spin-up");
    assert_success(&run_scene(
        "configs/rotating_cylinder_small.toml",
        &dir,
        &[
            "--quiet",
            "--threads",
            "2",
            "--set",
            "cylinder.resolution=40",
            "--set",
            "output.frame_every=0",
            "--set",
            "run.end_time=4.0",
            "--set",
            "output.interval=0.5",
        ],
    ));
    let (rows, [t, s, n]) = omega_fits(&dir);
    assert_eq!((rows[0][s], rows[0][n]), (0.0, 0.0), "starts at rest");
    let early: Vec<&Vec<f64>> = rows.iter().filter(|r| r[t] <= 3.01).collect();
    for w in early.windows(2) {
        assert!(
            w[1][s] > w[0][s] && w[1][n] > w[0][n],
            "the spin-up is not monotonic at t = {}",
            w[1][t]
        );
    }
    let last = rows.last().unwrap();
    assert!((last[t] - 4.0).abs() < 1e-3, "{}", last[t]);
    for (what, k) in [("superfluid", s), ("normal", n)] {
        assert!(
            (last[k] / 5.0 - 1.0).abs() < 0.05,
            "{what}: {} rad/s at t = 4 s against Ω = 5",
            last[k]
        );
    }
}

/// The species lock at the particle scale (SPEC §3, a property of this discretisation, README
/// "Limits of the model"): with every coupling between the species off (mutual friction, the
/// superfluid's friction against the wall, the rotational force, the interface pressure), the
/// continuum two-fluid model leaves the inviscid superfluid at rest while the wall spins the
/// normal fluid up. Here the species share one pressure and the pair terms act across species, so
/// the superfluid turns with the normal fluid: at 20 across, with the viscosity ×100 so that the
/// spin-up takes a tenth of a second, its fitted ω is 78 % of the normal fluid's at 0.05 s and
/// 88–102 % from 0.1 s (measured). A change that unlocks the species fails here.
#[test]
fn the_species_lock_at_the_particle_scale() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("lock");
    let sets = [
        "cylinder.resolution=20",
        "two_fluid.eta=1.364e-3",
        "physics.mutual_friction=false",
        "two_fluid.wall_friction=false",
        "physics.rotational_force=false",
        "two_fluid.interface_model=\"none\"",
        "output.frame_every=0",
        "output.interval=0.05",
        "run.end_time=0.3",
    ];
    let mut args = vec!["--quiet", "--threads", "2"];
    for s in &sets {
        args.extend(["--set", s]);
    }
    assert_success(&run_scene(
        "configs/rotating_cylinder_small.toml",
        &dir,
        &args,
    ));
    let (rows, [t, s, n]) = omega_fits(&dir);
    assert!(rows.len() >= 7, "{} rows", rows.len());
    for r in &rows[1..] {
        let ratio = r[s] / r[n];
        let floor = if r[t] < 0.075 { 0.65 } else { 0.85 };
        eprintln!(
            "t = {:.2} s: ω_s {:.3}, ω_n {:.3} ({ratio:.3})",
            r[t], r[s], r[n]
        );
        assert!(
            r[n] > 1.0 && ratio > floor && ratio < 1.15,
            "t = {} s: ω_s {} against ω_n {}: the species no longer lock",
            r[t],
            r[s],
            r[n]
        );
    }
}

/// A sound speed factor other than 10 scales the interface pressure k·p0 with it, as (F/10)², so
/// a run says so, with the k that keeps the default's pressure; at the default it says nothing.
#[test]
fn a_moved_sound_speed_names_the_interface_pressure_it_scales() {
    let tmp = tempfile::tempdir().unwrap();
    let stderr = |name: &str, extra: &[&str]| {
        let mut args = vec![
            "--quiet",
            "--steps",
            "2",
            "--set",
            "cylinder.resolution=20",
            "--set",
            "output.frame_every=0",
        ];
        args.extend_from_slice(extra);
        let out = run_scene(
            "configs/rotating_cylinder_small.toml",
            &tmp.path().join(name),
            &args,
        );
        assert_success(&out);
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let at_default = stderr("default", &[]);
    assert!(!at_default.contains("interface pressure"), "{at_default}");
    let moved = stderr("moved", &["--set", "sph.sound_speed_factor=5"]);
    // the scene's k = 0.02 at F = 5 is the pressure of k = 0.005 at F = 10
    assert!(
        moved.contains("interface pressure")
            && moved.contains("k = 0.0050")
            && moved.contains("0.250"),
        "{moved}"
    );
}

/// The interface pressure as k·p0 follows c0² = (F Ω R)²; `two_fluid.interface_pressure` stays
/// put when Ω moves, and equals k·p0 where the two agree (the medium vortex scene gives it so, to
/// the bit).
#[test]
fn interface_pressure_holds_at_another_omega() {
    let pressure = |sets: &[&str]| {
        let s = scenes::build::<f64>(&scene(CYL, sets));
        s.params.two_fluid.unwrap().interface_pressure
    };
    let (k1, k2) = (
        pressure(&["two_fluid.interface_tension=0.04"]),
        pressure(&["two_fluid.interface_tension=0.04", "cylinder.omega=10"]),
    );
    assert!(k1 > 0.0 && (k2 / k1 - 4.0).abs() < 1e-12, "{k1} {k2}");
    let set = format!("two_fluid.interface_pressure={k1:e}");
    assert_eq!(pressure(&[&set]), k1);
    assert_eq!(pressure(&[&set, "cylinder.omega=10"]), k1);
    assert_eq!(pressure(&[&set, "sph.sound_speed_factor=5"]), k1);
    let medium = he4sph::config::Scene::load(&root("configs/vortex_lattice_medium.toml"), &[])
        .expect("scene");
    let p = scenes::build::<f32>(&medium).params;
    let p0 = p.rho0 * p.c0 * p.c0 / 7.0;
    assert_eq!(p.two_fluid.unwrap().interface_pressure, 0.04 * p0);
}
