//! Lid-driven square cavity: fluid on an n×n lattice, `wall_layers` layers of fixed ghost particles
//! around it, the top layers (corners included) moving at the lid speed.

use super::{base_params, Setup};
use crate::config::Scene;
use crate::sph::grid::Domain;
use crate::sph::real::Real;
use crate::sph::state::{Kind, Particles};

pub fn particle_count(scene: &Scene) -> usize {
    let n = scene.cavity.resolution as usize;
    let l = scene.sph.wall_layers as usize;
    (n + 2 * l) * (n + 2 * l)
}

pub fn build<T: Real>(scene: &Scene) -> Setup<T> {
    let c = &scene.cavity;
    let n = c.resolution as i64;
    let nl = scene.sph.wall_layers as i64;
    let dp = c.size / n as f64;
    let rho0 = scene.fluid.density;
    let m = rho0 * dp * dp;
    let mut p = Particles::default();
    for j in -nl..n + nl {
        for i in -nl..n + nl {
            let x = (i as f64 + 0.5) * dp;
            let y = (j as f64 + 0.5) * dp;
            let fluid = (0..n).contains(&i) && (0..n).contains(&j);
            if fluid {
                p.push(Kind::Normal, x, y, 0.0, 0.0, m, rho0);
            } else {
                let u = if j >= n { c.lid_speed } else { 0.0 };
                p.push(Kind::Wall, x, y, u, 0.0, m, rho0);
            }
        }
    }
    let pad = nl as f64 * dp;
    let domain = Domain {
        x0: -pad,
        y0: -pad,
        x1: c.size + pad,
        y1: c.size + pad,
        periodic_x: false,
        periodic_y: false,
    };
    Setup {
        params: base_params(scene, dp, c.lid_speed, domain),
        particles: p,
    }
}
