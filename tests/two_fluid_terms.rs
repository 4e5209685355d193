//! Each two-fluid term against what the equations say it must do, per species: mutual friction
//! conserves Σ m v and gives the normal fluid Fsn/ρn on average; the normal fluid diffuses momentum
//! at its own ν = (η + ηr)/ρn; the superfluid rubs against the wall at the rate CL/ρs.

mod common;
use common::*;

use he4sph::analysis::rotation::angular_momentum;
use he4sph::backend::cpu::{mutual_friction, CpuBackend};
use he4sph::backend::Backend;
use he4sph::run::make_backend;
use he4sph::scenes;
use he4sph::sph::grid::{Grid, Neighbours};
use he4sph::sph::kernel::CubicSpline;
use he4sph::sph::params::TwoFluid;
use he4sph::sph::passes::forces::ViscousSubstep;
use he4sph::sph::passes::{Gather, View};
use he4sph::sph::rng::SplitMix64;
use he4sph::sph::state::{Kind, Particles};

const CYL: &str = "[scene]\nkind = \"rotating_cylinder\"\n[cylinder]\nresolution = 24\n[helium]\nrho_s_fraction = 0.834\nkappa = 0.001\n";

/// Neighbour lists of a state, as the backend builds them (skin 0).
fn neighbours(p: &Particles<f64>, params: &he4sph::sph::params::SolverParams) -> Neighbours<f64> {
    let kernel = CubicSpline::<f64>::new(params.h);
    let grid = Grid::new(params.domain, 2.0 * params.h);
    let mut nb = Neighbours::default();
    nb.bin(&grid, &p.x, &p.y);
    nb.build(&grid, &kernel, &p.x, &p.y);
    nb
}

/// Mutual friction alone changes the momentum Σ m v by zero to round-off, in both density
/// readings (the first implementation conserved Σ ρₖ V v instead, which is Σ m v in neither: in
/// `equal` the normal fluid got ρs/ρn ≈ 5 times the reaction).
#[test]
fn mutual_friction_conserves_momentum_in_both_readings() {
    for reading in ["equal", "partial"] {
        let sc = scene(
            CYL,
            &[
                &format!("two_fluid.species_density=\"{reading}\""),
                "two_fluid.wall_friction=false",
            ],
        );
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
        let nb = neighbours(p, &setup.params);
        mutual_friction(0.0785, &setup.params, &nb, p);
        let (mut sx, mut sy, mut scale) = (0.0, 0.0, 0.0);
        let mut moved = [0usize; 2];
        for i in 0..p.len() {
            if !p.kind[i].is_fluid() {
                continue;
            }
            sx += p.mass[i] * p.ax[i];
            sy += p.mass[i] * p.ay[i];
            scale += p.mass[i] * p.ax[i].hypot(p.ay[i]);
            moved[p.kind[i] as usize] += usize::from(p.ax[i] != 0.0);
        }
        assert!(moved[0] > 30 && moved[1] > 100, "{reading}: {moved:?}");
        assert!(
            sx.abs() < 1e-13 * scale && sy.abs() < 1e-13 * scale,
            "{reading}: Σ m a = ({sx:e}, {sy:e}) of Σ m |a| = {scale:e}"
        );
    }
}

/// In a uniform counterflow (superfluid at vs, normal fluid and wall at rest) every superfluid
/// particle with a normal neighbour feels −CL vs/ρs, and the normal particles, on average,
/// Fsn/ρn = CL vs/ρn: the force density of Eq. (2) divided by the normal fluid's density.
#[test]
fn uniform_counterflow_gives_fsn_over_rho_n() {
    let sc = scene(
        CYL,
        &[
            "cylinder.resolution=100",
            "cylinder.wall_omega=0",
            "two_fluid.wall_friction=false",
        ],
    );
    let mut setup = scenes::build::<f64>(&sc);
    let p = &mut setup.particles;
    let vs = 0.3;
    for i in 0..p.len() {
        p.vx[i] = if p.kind[i] == Kind::Superfluid {
            vs
        } else {
            0.0
        };
        p.vy[i] = 0.0;
        p.ax[i] = 0.0;
        p.ay[i] = 0.0;
    }
    let nb = neighbours(p, &setup.params);
    let tf = setup.params.two_fluid.as_ref().unwrap();
    let cl = 0.0785;
    mutual_friction(cl, &setup.params, &nb, p);
    let (mut sum_n, mut count_n, mut coupled_s) = (0.0, 0usize, 0usize);
    for i in 0..p.len() {
        match p.kind[i] {
            Kind::Normal => {
                sum_n += p.ax[i];
                count_n += 1;
            }
            Kind::Superfluid if p.ax[i] != 0.0 => {
                let want = -cl * vs / tf.rho_s;
                assert!((p.ax[i] / want - 1.0).abs() < 1e-12, "a_s = {}", p.ax[i]);
                coupled_s += 1;
            }
            _ => {}
        }
    }
    let mean = sum_n / count_n as f64;
    let count_s = (0..p.len())
        .filter(|&i| p.kind[i] == Kind::Superfluid)
        .count();
    // what the normal fluid gains is what the coupled superfluid loses, to round-off (equal
    // masses)
    let lost = coupled_s as f64 * cl * vs / tf.rho_s;
    assert!(
        (sum_n / lost - 1.0).abs() < 1e-12,
        "normal gain {sum_n:e} against superfluid loss {lost:e}"
    );
    // per normal particle that is Fsn/ρn = CL vs/ρn, up to this layout's draw of the species (its
    // superfluid/normal ratio against ρs/ρn) and the few superfluid particles without a normal
    // neighbour (3.6 % here, which feel no friction)
    let drawn = (count_s as f64 / count_n as f64) / (tf.rho_s / tf.rho_n);
    let want = cl * vs / tf.rho_n * drawn;
    eprintln!(
        "superfluid {count_s} ({coupled_s} with a normal neighbour), normal {count_n}: mean normal acceleration {mean:e}, Fsn/ρn {:e}, with the drawn ratio {want:e}",
        cl * vs / tf.rho_n
    );
    assert!(
        coupled_s as f64 > 0.9 * count_s as f64,
        "{coupled_s} of {count_s}"
    );
    assert!(
        (mean / want - 1.0).abs() < 0.05,
        "mean normal acceleration {mean:e}, Fsn/ρn at the drawn ratio = {want:e}"
    );
}

/// A periodic n×n lattice of two-fluid particles (ρs/ρ = 0.834 drawn at random with `seed`,
/// `equal` masses, friction and every other two-fluid term off) in one shear wave
/// v_x = U sin(ky) in both species, with the normal fluid's ν = 0.01 cm²/s, its accelerations
/// evaluated. Returns the backend, k and U.
fn shear_wave_box(n: usize, all_pairs: bool, seed: u64) -> (CpuBackend<f64>, f64, f64) {
    shear_wave_box_in(n, all_pairs, seed, 1)
}

/// [`shear_wave_box`] with the viscosity in `substeps` sub-steps (`sph.viscous_substeps`).
fn shear_wave_box_in(
    n: usize,
    all_pairs: bool,
    seed: u64,
    substeps: u32,
) -> (CpuBackend<f64>, f64, f64) {
    let sc = scene(
        "[scene]\nkind = \"taylor_green\"\n[sph]\ncollision = false\nriemann = false\ntransport_velocity = 0.0\nsound_speed_factor = 1.0\n",
        &[&format!("taylor_green.resolution={n}")],
    );
    let mut params = scenes::build::<f64>(&sc).params;
    let (rho0, dp, fs) = (params.rho0, 1.0 / n as f64, 0.834);
    params.nu = SHEAR_NU;
    params.viscous_substeps = substeps;
    params.two_fluid = Some(TwoFluid {
        rest_density: [rho0; 3],
        sound_speed: [params.c0; 3],
        rho_s: fs * rho0,
        rho_n: (1.0 - fs) * rho0,
        mutual_friction: None,
        rotational: None,
        spin: 0.0,
        interface_pressure: 0.0,
        surface_tension: 0.0,
        viscosity_all_pairs: all_pairs,
        thermomechanical: None,
        wall_friction: true,
        ghost_normal_only: true,
    });
    let (u, k) = (1e-3, 2.0 * std::f64::consts::PI);
    let mut rng = SplitMix64::new(seed);
    let mut p = Particles::<f64>::default();
    for j in 0..n {
        for i in 0..n {
            let (x, y) = ((i as f64 + 0.5) * dp, (j as f64 + 0.5) * dp);
            let kind = if rng.next_f64() < fs {
                Kind::Superfluid
            } else {
                Kind::Normal
            };
            p.push(kind, x, y, u * (k * y).sin(), 0.0, rho0 * dp * dp, rho0);
        }
    }
    (CpuBackend::new(params, p).unwrap(), k, u)
}

const SHEAR_NU: f64 = 0.01;

/// The acceleration of one species projected on sin(ky), and the largest |a| of that species.
fn projected(b: &CpuBackend<f64>, k: f64, kind: Kind) -> (f64, f64) {
    let p = &b.particles;
    let (mut num, mut den, mut worst) = (0.0, 0.0, 0.0f64);
    for i in 0..p.len() {
        if p.kind[i] == kind {
            let s = (k * p.y[i]).sin();
            num += p.ax[i] * s;
            den += s * s;
            worst = worst.max(p.ax[i].abs());
        }
    }
    (num / den, worst)
}

/// A periodic lattice of two-fluid particles (ρs/ρ = 0.834 drawn at random, `equal` masses) in
/// one shear wave v_x = U sin(ky), friction off: the normal fluid's viscous acceleration,
/// projected on the wave, is −ν k² U with its own ν = (η + ηr)/ρn (within 5 %; the single-fluid
/// lattice gives 0.98 ν at this resolution), and nothing accelerates the inviscid superfluid.
/// Summing over the normal neighbours with all-species volumes gave about ρn/ρ of ν; the
/// species' kernel number density 0.36 ν (see `viscosity_morris1997::species_density`).
///
/// The acceleration is what is compared, not a decay in time: in `equal` the species share one
/// pressure field, which locks the normal particles to their superfluid neighbours long before
/// the wave decays, so the wave decays as a mixture.
#[test]
fn shear_wave_accelerates_the_normal_fluid_at_its_own_viscosity() {
    let (b, k, u) = shear_wave_box(60, false, 11);
    let (an, _) = projected(&b, k, Kind::Normal);
    let (_, worst_s) = projected(&b, k, Kind::Superfluid);
    let nu_fit = -an / (k * k * u);
    eprintln!("normal-fluid ν from its acceleration {nu_fit:.5e} against {SHEAR_NU:.5e}; largest superfluid acceleration {worst_s:e}");
    assert!(
        (nu_fit / SHEAR_NU - 1.0).abs() < 0.05,
        "normal-fluid ν {nu_fit:e}, want {SHEAR_NU:e}"
    );
    // the superfluid is inviscid: on the uniform lattice nothing accelerates it
    assert!(
        worst_s < 1e-6 * SHEAR_NU * k * k * u,
        "superfluid acceleration {worst_s:e}"
    );
}

/// With the viscosity in sub-steps (`sph.viscous_substeps` = 2) the force pass leaves it out and
/// the sub-step pass gives it alone: the difference of the two force passes' accelerations on
/// every normal particle, to round-off, in both viscosity readings; projected on the wave it is
/// the normal fluid's own −ν k² U (within 5 %, as the force pass's).
#[test]
fn the_viscous_substep_is_the_force_pass_viscosity() {
    for all_pairs in [false, true] {
        let (whole, k, u) = shear_wave_box_in(40, all_pairs, 5, 1);
        let (split, _, _) = shear_wave_box_in(40, all_pairs, 5, 2);
        let p = &split.particles;
        let params = split.params();
        let nb = neighbours(p, params);
        let kernel = CubicSpline::<f64>::new(params.h);
        let view = View {
            p,
            nb: &nb,
            kernel: &kernel,
        };
        let ghost = vec![(0.0, 0.0); p.len()];
        let pass = ViscousSubstep::new(params, &ghost);
        let (mut num, mut den, mut worst, mut scale) = (0.0, 0.0, 0.0f64, 0.0f64);
        let mut normals = 0;
        for i in 0..p.len() {
            assert_eq!(p.id[i], whole.particles.id[i], "the same order");
            assert_eq!(pass.gathers(p.kind[i]), p.kind[i] == Kind::Normal);
            if p.kind[i] != Kind::Normal {
                continue;
            }
            normals += 1;
            let (ax, ay) = pass.gather(&view, i);
            let (dx, dy) = (
                whole.particles.ax[i] - p.ax[i],
                whole.particles.ay[i] - p.ay[i],
            );
            worst = worst.max((dx - ax).abs()).max((dy - ay).abs());
            scale = scale.max(ax.abs());
            let s = (k * p.y[i]).sin();
            num += ax * s;
            den += s * s;
        }
        let nu_fit = -num / den / (k * k * u);
        eprintln!("all pairs {all_pairs}: {normals} normal particles, sub-step ν {nu_fit:.5e}, largest difference from the force pass {worst:.2e} of {scale:.2e}");
        assert!(normals > 100);
        assert!(worst <= 1e-9 * scale, "{worst:e} against {scale:e}");
        if !all_pairs {
            assert!(
                (nu_fit / SHEAR_NU - 1.0).abs() < 0.05,
                "sub-step ν {nu_fit:e}, want {SHEAR_NU:e}"
            );
        }
    }
}

/// The superfluid next to a still wall, with friction on, loses momentum at the rate CL/ρs: with
/// (almost) no normal particles, a superfluid particle whose friction neighbourhood is all wall
/// decelerates at −(CL/ρs) v, and the angular momentum of the whole fluid falls at the rate that
/// the particles in reach of the wall give.
#[test]
fn superfluid_rubs_against_a_still_wall_at_the_rate_cl_over_rho_s() {
    let sets = [
        "helium.rho_s_fraction=0.9999",
        "cylinder.initial_state=\"rigid\"",
        "cylinder.wall_omega=0",
        "two_fluid.interface_model=\"none\"",
        "sph.riemann=false",
        "sph.collision=false",
    ];
    let sc = scene(CYL, &sets);
    let setup = scenes::build::<f64>(&sc);
    let tf = setup.params.two_fluid.clone().unwrap();
    let mf = tf.mutual_friction.unwrap();
    let rate = he4sph::sph::terms::mutual_friction_tsuzuki2021::friction_coefficient(
        tf.rho_s,
        mf.alpha,
        mf.kappa,
        mf.line_density,
    ) / tf.rho_s;
    // the predicted rate of the angular momentum: −rate × the part carried by particles in reach
    // of the wall (all fluid particles here are superfluid)
    let p = &setup.particles;
    let nb = neighbours(p, &setup.params);
    let mut in_reach = 0.0;
    for i in 0..p.len() {
        if p.kind[i] == Kind::Superfluid
            && nb
                .of(i, &p.x, &p.y)
                .iter()
                .any(|q| p.kind[q.j] == Kind::Wall)
        {
            in_reach += p.mass[i] * (p.x[i] * p.vy[i] - p.y[i] * p.vx[i]);
        }
    }
    let mut b = make_backend(&sc).unwrap();
    let l0 = angular_momentum(&b.snapshot());
    let dt_total = 0.02;
    while b.time() < dt_total {
        b.step().unwrap();
    }
    let dl = angular_momentum(&b.snapshot()) - l0;
    let want = -rate * in_reach * b.time();
    eprintln!("ΔL {dl:e}, predicted {want:e} (rate {rate:e}/s)");
    assert!(
        (dl / want - 1.0).abs() < 0.05,
        "ΔL = {dl:e}, CL/ρs predicts {want:e}"
    );
}

/// With the wall stopped, no wall friction and every term that couples the fluid to the wall off,
/// a counterflow (superfluid turning, normal fluid at rest) keeps its total angular momentum
/// Σ m (r × v) while mutual friction moves it from one species to the other.
#[test]
fn friction_moves_angular_momentum_between_species_and_keeps_the_sum() {
    let sets = [
        "cylinder.initial_state=\"rigid\"",
        "cylinder.wall_omega=0",
        "two_fluid.wall_friction=false",
        "two_fluid.interface_model=\"none\"",
        "physics.viscosity=false",
        "physics.rotational_force=false",
        "sph.riemann=false",
        "sph.collision=false",
    ];
    let sc = scene(CYL, &sets);
    let mut setup = scenes::build::<f64>(&sc);
    for i in 0..setup.particles.len() {
        if setup.particles.kind[i] == Kind::Normal {
            setup.particles.vx[i] = 0.0;
            setup.particles.vy[i] = 0.0;
        }
    }
    let mut b = CpuBackend::new(setup.params, setup.particles).unwrap();
    let species_l = |b: &CpuBackend<f64>, kind: Kind| {
        let p = &b.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == kind)
            .map(|i| p.mass[i] * (p.x[i] * p.vy[i] - p.y[i] * p.vx[i]))
            .sum::<f64>()
    };
    let l0 = angular_momentum(&b.snapshot());
    let n0 = species_l(&b, Kind::Normal);
    while b.time() < 0.2 {
        b.step().unwrap();
    }
    let l = angular_momentum(&b.snapshot());
    let n = species_l(&b, Kind::Normal);
    eprintln!("L {l0:e} → {l:e}; normal {n0:e} → {n:e}");
    assert!(n > 0.05 * l0, "friction moved too little: {n:e} of {l0:e}");
    assert!(((l - l0) / l0).abs() < 0.01, "L {l0:e} → {l:e}");
}

/// Vinen's decay of the line density, 1/L(t) = 1/L(0) + βv t, is what the step applies: the
/// friction part of the superfluid's acceleration in a counterflow, evaluated on the same
/// positions at t = 0 and at t = 10 s (βv = 3e-4 cm²/s, L(0) = 1e4 cm⁻²), scales by
/// L(10)/L(0) = 1/(1 + βv L(0) · 10) ≈ 0.032 for every particle.
#[test]
fn friction_follows_vinens_line_density_in_time() {
    let sets = [
        "cylinder.wall_omega=0",
        "two_fluid.line_density=1e4",
        "two_fluid.beta_v=3e-4",
    ];
    let accel = |extra: &[&str], time: f64| {
        let mut all = sets.to_vec();
        all.extend_from_slice(extra);
        let sc = scene(CYL, &all);
        let initial = scenes::build::<f64>(&sc);
        let mut saved = initial.particles.clone();
        for i in 0..saved.len() {
            if saved.kind[i] == Kind::Superfluid {
                saved.vx[i] = 0.2;
            }
            saved.ax[i] = 0.0;
            saved.ay[i] = 0.0;
        }
        let mut b = CpuBackend::restore(
            initial.params.clone(),
            &initial.particles,
            saved,
            None,
            time,
            0,
            1e-12,
        );
        b.step().unwrap();
        let p = &b.particles;
        let mut a = vec![(0.0, Kind::Wall); p.len()];
        for i in 0..p.len() {
            a[p.id[i] as usize] = (p.ax[i], p.kind[i]);
        }
        a
    };
    let part = |t: f64| {
        let (on, off) = (accel(&[], t), accel(&["physics.mutual_friction=false"], t));
        on.iter()
            .zip(&off)
            .map(|(a, b)| (a.0 - b.0, a.1))
            .collect::<Vec<_>>()
    };
    let (f0, f10) = (part(0.0), part(10.0));
    let want = 1.0 / (1.0 + 3e-4 * 1e4 * 10.0);
    let mut checked = 0;
    for (a, b) in f0.iter().zip(&f10) {
        if a.1 == Kind::Superfluid && a.0.abs() > 1e-6 {
            assert!(
                (b.0 / a.0 / want - 1.0).abs() < 1e-6,
                "{} / {} against {want}",
                b.0,
                a.0
            );
            checked += 1;
        }
    }
    assert!(checked > 300, "{checked}");
}

/// `viscosity_pairs = "all"` sums a normal particle's viscosity over every fluid neighbour with
/// the all-species volumes: in the same shear wave that gives ν as well (the sum then samples the
/// whole lattice, superfluid neighbours included), while the default needs the normal fluid's own
/// volumes to get there.
#[test]
fn viscosity_over_all_pairs_has_the_same_coefficient() {
    let (b, k, u) = shear_wave_box(40, true, 5);
    let nu_fit = -projected(&b, k, Kind::Normal).0 / (k * k * u);
    assert!(
        (nu_fit / SHEAR_NU - 1.0).abs() < 0.05,
        "ν {nu_fit:e} against {SHEAR_NU:e}"
    );
}
