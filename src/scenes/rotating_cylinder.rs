//! The rotating cylinder of the paper (§5): lattice particles inside radius R are fluid, drawn
//! superfluid or normal at random with probabilities ρs/ρ and ρn/ρ (seeded); a ring of
//! `wall_layers` lattice layers beyond R is the wall, turning rigidly at Ω. The fluid starts at
//! rest (spin-up) or in solid-body rotation.

use super::{base_params, Setup};
use crate::config::cylinder::{
    GhostVelocity, InitialState, InterfaceModel, Layout, SpeciesDensity, ViscosityPairs,
};
use crate::config::Scene;
use crate::sph::grid::Domain;
use crate::sph::params::{MutualFriction, TwoFluid, WallMotion};
use crate::sph::real::Real;
use crate::sph::rng::SplitMix64;
use crate::sph::state::{Kind, Particles};
use crate::vortex::VortexParams;

/// Fluid sites: the lattice points of the bounding square inside R (`layout = "lattice"`, the
/// paper's), or concentric rings at (k + ½) dp, each evenly spaced at about dp (`"rings"`, which
/// meets the ring wall without a mismatch, so a fluid at rest stays at rest).
fn fluid_sites(scene: &Scene) -> Vec<(f64, f64)> {
    let c = &scene.cylinder;
    let dp = c.dp();
    let radius = 0.5 * c.diameter;
    if c.layout == Layout::Rings {
        let rings = (radius / dp).round() as usize;
        return (0..rings)
            .flat_map(|k| ring((k as f64 + 0.5) * dp, dp, k))
            .collect();
    }
    let n = (radius / dp).ceil() as i64 + 1;
    (-n..n)
        .flat_map(move |j| {
            (-n..n).filter_map(move |i| {
                let (x, y) = ((i as f64 + 0.5) * dp, (j as f64 + 0.5) * dp);
                (x.hypot(y) < radius).then_some((x, y))
            })
        })
        .collect()
}

/// Points evenly spaced at about `dp` on a circle of radius `r`, every other ring offset by half a
/// spacing.
fn ring(r: f64, dp: f64, k: usize) -> impl Iterator<Item = (f64, f64)> {
    let n = (2.0 * std::f64::consts::PI * r / dp).round().max(3.0) as usize;
    let offset = 0.5 * (k % 2) as f64;
    (0..n).map(move |m| {
        let th = 2.0 * std::f64::consts::PI * (m as f64 + offset) / n as f64;
        (r * th.cos(), r * th.sin())
    })
}

/// Wall sites: `wall_layers` concentric rings at R + (k + ½) dp, each evenly spaced at about dp,
/// so the wall is smooth (a lattice staircase would exert tangential forces on the fluid).
fn wall_sites(scene: &Scene) -> impl Iterator<Item = (f64, f64)> {
    let c = &scene.cylinder;
    let dp = c.dp();
    let radius = 0.5 * c.diameter;
    let rings = (radius / dp).round() as usize;
    (0..scene.sph.wall_layers as usize)
        .flat_map(move |k| ring(radius + (k as f64 + 0.5) * dp, dp, rings + k))
}

pub fn particle_count(scene: &Scene) -> usize {
    fluid_sites(scene).len() + wall_sites(scene).count()
}

/// Reference speed: the wall speed ΩR, or the paper's 0.5 cm/s when Ω = 0 (a fluid at rest still
/// needs a sound speed).
pub fn reference_speed(scene: &Scene) -> f64 {
    let v = scene.cylinder.wall_speed();
    if v > 0.0 {
        v
    } else {
        0.5
    }
}

pub fn build<T: Real>(scene: &Scene) -> Setup<T> {
    let c = &scene.cylinder;
    let dp = c.dp();
    let radius = 0.5 * c.diameter;
    let rho0: f64 = c.helium.density;
    let vref = reference_speed(scene);
    let pad = (scene.sph.wall_layers as f64 + 2.0) * dp;
    let domain = Domain {
        x0: -radius - pad,
        y0: -radius - pad,
        x1: radius + pad,
        y1: radius + pad,
        periodic_x: false,
        periodic_y: false,
    };
    let mut params = base_params(scene, dp, vref, domain);
    params.rho0 = rho0;
    let p0 = rho0 * params.c0 * params.c0 / 7.0;
    params.pb = (rho0 * (c.omega * radius).powi(2)).max(scene.sph.background_pressure * p0);
    params.transport_pressure = scene.sph.transport_velocity * p0;
    params.wall_motion = WallMotion::Rotating {
        omega: c.wall_omega,
        cx: 0.0,
        cy: 0.0,
    };
    let (fs, fn_) = (c.helium.rho_s_fraction, c.helium.rho_n_fraction);
    let rest = match c.species_density {
        SpeciesDensity::Equal => [rho0, rho0, rho0],
        SpeciesDensity::Partial => [fn_ * rho0, fs * rho0, fn_ * rho0],
    };
    // common p0 = ρ0c0²/7: species k has c_k = c0 √(ρ0/ρk)
    let speed = rest.map(|r| params.c0 * (rho0 / r).sqrt());
    params.c_max = speed.iter().copied().fold(0.0, f64::max);
    let eta = c.eta();
    params.two_fluid = Some(TwoFluid {
        rest_density: rest,
        sound_speed: speed,
        rho_s: c.rho_s(),
        rho_n: c.rho_n(),
        mutual_friction: c.mutual_friction.then_some(MutualFriction {
            alpha: c.helium.alpha,
            kappa: c.kappa,
            line_density: c.line_density,
            beta_v: c.beta_v,
        }),
        rotational: c.rotational_force.then_some(2.0 * eta / c.rho_n()),
        spin: c.spin(),
        interface_pressure: match c.interface_model {
            InterfaceModel::PairPressure => {
                c.interface_pressure.unwrap_or(c.interface_tension * p0)
            }
            _ => 0.0,
        },
        surface_tension: match c.interface_model {
            InterfaceModel::HuAdamsCsf => c.interface_tension * p0 * dp,
            _ => 0.0,
        },
        viscosity_all_pairs: c.viscosity_pairs == ViscosityPairs::All,
        thermomechanical: (c.temperature_gradient != 0.0)
            .then(|| (c.temperature_gradient, c.entropy())),
        wall_friction: c.wall_friction,
        ghost_normal_only: c.ghost_velocity == GhostVelocity::Normal,
    });
    if !c.viscosity {
        params.nu = 0.0;
    }
    let v = &scene.vortex;
    if v.enabled {
        let spin = c.spin();
        let d = params.domain;
        let xi_h = v
            .xi_h
            .unwrap_or_else(|| VortexParams::default_xi_h(v.q, c.kappa, spin));
        params.vortex = Some(VortexParams {
            q: v.q,
            kappa: c.kappa,
            xi_h,
            detect_every: v.detect_every,
            circulation: v.circulation,
            magnus: v.magnus,
            interaction: v.interaction,
            interaction_capped: v.interaction_capped,
            gate: v.gate,
            capture: v.capture * xi_h,
            mobility: v.mobility,
            mobility_schedule: v.mobility_schedule.clone(),
            split: v.split,
            rest_density_normal: rest[0],
            rho_s: c.rho_s(),
            spin,
            dp,
            h: params.h,
            origin: (d.x0, d.y0),
            extent: d.width().max(d.height()),
            method: v.method,
            damping: v.damping.then_some(crate::vortex::drag_hvbk::Drag {
                alpha: c.helium.alpha,
                alpha_prime: c.helium.alpha_prime,
                factor: v.damping_factor,
            }),
        });
    }
    let mut rng = SplitMix64::new(scene.seed);
    let mut p = Particles::<T>::default();
    for (x, y) in fluid_sites(scene) {
        {
            let kind = if rng.next_f64() < fn_ {
                Kind::Normal
            } else {
                Kind::Superfluid
            };
            let (vx, vy) = match c.initial_state {
                InitialState::Rest => (0.0, 0.0),
                InitialState::Rigid => (-c.omega * y, c.omega * x),
            };
            let rk = rest[kind as usize];
            p.push(kind, x, y, vx, vy, rk * dp * dp, rk);
        }
    }
    for (x, y) in wall_sites(scene) {
        let rk = rest[Kind::Wall as usize];
        let w = c.wall_omega;
        p.push(Kind::Wall, x, y, -w * y, w * x, rk * dp * dp, rk);
    }
    for k in 0..p.len() {
        if p.kind[k] == Kind::Wall {
            p.ax[k] = T::c(-c.wall_omega * c.wall_omega * p.x[k].f64());
            p.ay[k] = T::c(-c.wall_omega * c.wall_omega * p.y[k].f64());
        }
    }
    Setup {
        params,
        particles: p,
    }
}
