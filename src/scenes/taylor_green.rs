//! Taylor–Green vortices in a periodic box of side L: u = −U cos(kx) sin(ky), v = U sin(kx) cos(ky),
//! k = 2π/L; the kinetic energy decays as exp(−4νk²t) = exp(−16π²νt/L²).

use super::{base_params, Setup};
use crate::config::Scene;
use crate::sph::grid::{Domain, Grid, Neighbours};
use crate::sph::kernel::CubicSpline;
use crate::sph::real::Real;
use crate::sph::rng::SplitMix64;
use crate::sph::state::{Kind, Particles};
use crate::sph::terms::tait::Tait;

pub fn particle_count(scene: &Scene) -> usize {
    let n = scene.taylor_green.resolution as usize;
    n * n
}

/// Analytic decay rate of the kinetic energy (1/s).
pub fn energy_decay_rate(scene: &Scene) -> f64 {
    let k = 2.0 * std::f64::consts::PI / scene.taylor_green.size;
    4.0 * scene.viscosity() * k * k
}

pub fn build<T: Real>(scene: &Scene) -> Setup<T> {
    let tg = &scene.taylor_green;
    let n = tg.resolution as usize;
    let dp = tg.size / n as f64;
    let k = 2.0 * std::f64::consts::PI / tg.size;
    let rho0 = scene.fluid.density;
    let params = base_params(
        scene,
        dp,
        tg.speed,
        Domain {
            x0: 0.0,
            y0: 0.0,
            x1: tg.size,
            y1: tg.size,
            periodic_x: true,
            periodic_y: true,
        },
    );
    // The analytic pressure p = −ρU²/4 (cos 2kx + cos 2ky) is put into the initial state through
    // the particle masses (summation density then reproduces ρ(p) on the lattice), so the run does
    // not start with the acoustic transient of a missing pressure field.
    let eos = Tait::<f64>::new(rho0, params.c0, params.pb);
    let mut rng = SplitMix64::new(scene.seed);
    let jitter = tg.perturbation * dp;
    let mut p = Particles::default();
    for j in 0..n {
        for i in 0..n {
            let x =
                ((i as f64 + 0.5) * dp + jitter * (2.0 * rng.next_f64() - 1.0)).rem_euclid(tg.size);
            let y =
                ((j as f64 + 0.5) * dp + jitter * (2.0 * rng.next_f64() - 1.0)).rem_euclid(tg.size);
            let u = -tg.speed * (k * x).cos() * (k * y).sin();
            let v = tg.speed * (k * x).sin() * (k * y).cos();
            let pressure = params.pb
                - 0.25 * rho0 * tg.speed * tg.speed * ((2.0 * k * x).cos() + (2.0 * k * y).cos());
            let rho = eos.tait_density(pressure);
            p.push(Kind::Normal, x, y, u, v, 0.0, rho);
        }
    }
    // masses from the kernel sums at the actual (perturbed) positions
    let kernel = CubicSpline::<T>::new(params.h);
    let grid = Grid::new(params.domain, 2.0 * params.h);
    let mut nb = Neighbours::<T>::default();
    nb.bin(&grid, &p.x, &p.y);
    nb.build(&grid, &kernel, &p.x, &p.y);
    let w0 = kernel.w(T::zero());
    for i in 0..p.len() {
        let mut s = T::zero();
        nb.for_each(i, &p.x, &p.y, |q| s += kernel.w(q.r2.sqrt()));
        p.mass[i] = p.rho[i] / (w0 + s);
    }
    Setup {
        params,
        particles: p,
    }
}
