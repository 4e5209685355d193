//! The two-fluid model in the rotating cylinder: conservation, exact solutions, extremes.

mod common;
use common::*;

use he4sph::analysis::rotation::{angular_momentum, omega_fit};
use he4sph::backend::cpu::{mutual_friction, CpuBackend};
use he4sph::backend::Backend;
use he4sph::run::make_backend;
use he4sph::scenes;
use he4sph::sph::grid::{Grid, Neighbours};
use he4sph::sph::kernel::CubicSpline;
use he4sph::sph::rng::SplitMix64;
use he4sph::sph::state::Kind;

const CYL: &str = "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 24\n[helium]\nrho_s_fraction = 0.834\nkappa = 0.001\n";

/// Mutual friction alone changes the two-fluid momentum Σ ρₖ V v by zero to round-off.
#[test]
fn mutual_friction_conserves_momentum() {
    let sc = scene(CYL, &[]);
    let mut setup = scenes::build::<f64>(&sc);
    let p = &mut setup.particles;
    let mut rng = SplitMix64::new(7);
    for i in 0..p.len() {
        if p.kind[i].is_fluid() {
            p.vx[i] = rng.next_f64() - 0.5;
            p.vy[i] = rng.next_f64() - 0.5;
        }
        p.ax[i] = 0.0;
        p.ay[i] = 0.0;
    }
    let params = &setup.params;
    let kernel = CubicSpline::<f64>::new(params.h);
    let grid = Grid::new(params.domain, 2.0 * params.h);
    let mut nb = Neighbours::default();
    nb.bin(&grid, &p.x, &p.y);
    nb.build(&grid, &kernel, &p.x, &p.y);
    let tf = params.two_fluid.as_ref().unwrap();
    mutual_friction(0.0785, tf, &nb, p);
    let (mut sx, mut sy, mut scale) = (0.0, 0.0, 0.0);
    let mut moved = 0;
    for i in 0..p.len() {
        let rho = match p.kind[i] {
            Kind::Superfluid => tf.rho_s,
            Kind::Normal => tf.rho_n,
            Kind::Wall => continue,
        };
        sx += rho * p.vol[i] * p.ax[i];
        sy += rho * p.vol[i] * p.ay[i];
        scale += rho * p.vol[i] * p.ax[i].hypot(p.ay[i]);
        moved += usize::from(p.ax[i] != 0.0);
    }
    assert!(moved > 100);
    assert!(
        sx.abs() < 1e-13 * scale && sy.abs() < 1e-13 * scale,
        "Σ = ({sx:e}, {sy:e}) of {scale:e}"
    );
}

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

/// The partial-density reading runs and keeps both species' densities near their rest values.
#[test]
fn partial_densities_run() {
    let sc = scene(CYL, &["two_fluid.species_density=\"partial\""]);
    let setup = scenes::build::<f64>(&sc);
    let rest = setup.params.two_fluid.as_ref().unwrap().rest_density;
    let mut b = CpuBackend::new(setup.params, setup.particles).unwrap();
    for _ in 0..300 {
        b.step().unwrap();
    }
    let s = b.snapshot();
    for k in [Kind::Superfluid, Kind::Normal] {
        let (mut sum, mut n) = (0.0, 0);
        for i in 0..s.x.len() {
            if s.kind[i] == k {
                sum += s.rho[i];
                n += 1;
            }
        }
        let mean = sum / n as f64;
        assert!(
            (mean / rest[k as usize] - 1.0).abs() < 0.05,
            "{k:?}: ρ {mean} vs {}",
            rest[k as usize]
        );
    }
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
    let man: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("manifest.json")).unwrap()).unwrap();
    let sigma = man["two_fluid"]["entropy_sigma"].as_f64().unwrap();
    assert!(
        (sigma / (1.428e-3 * 1.2276e6) - 1.0).abs() < 1e-3,
        "σ = {sigma}"
    );
    assert!(man["stage_seconds"]["mutual_friction"].as_f64().is_some());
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
    let hash = |d: &std::path::Path| {
        serde_json::from_str::<serde_json::Value>(&read(d, "manifest.json")).unwrap()
            ["final_state_sha256"]
            .clone()
    };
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
    let m: serde_json::Value = serde_json::to_value(b.timers().seconds()).unwrap();
    assert!(m.get("thermomechanical").is_some());
    let mut uniform = make_backend(&scene(CYL, &["cylinder.omega=0"])).unwrap();
    uniform.step().unwrap();
    assert!(!uniform.timers().seconds().contains_key("thermomechanical"));
}
