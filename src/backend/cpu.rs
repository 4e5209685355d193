//! CPU backend on rayon. Every pass is a gather over each particle's neighbour list, so results do not
//! depend on the number of threads.

use rayon::prelude::*;
use sha2::{Digest, Sha256};

use super::{Backend, BlowUp, StageTimers};
use crate::sph::grid::{Grid, Neighbours};
use crate::sph::kernel::CubicSpline;
use crate::sph::params::{SolverParams, TwoFluid, WallMotion};
use crate::sph::real::Real;
use crate::sph::state::{Kind, Particles, Snapshot};
use crate::sph::terms::collision_shakibaeinia2012::collision_dv;
use crate::sph::terms::mutual_friction::{friction_coefficient, mutual_friction_superfluid};
use crate::sph::terms::pressure_hu_adams2006::{inter_particle_pressure, pressure_force_pair};
use crate::sph::terms::pressure_interpolant_imoto2019::pressure_interpolant_term;
use crate::sph::terms::riemann_zhang2017::riemann_pressure;
use crate::sph::terms::rotational_viscosity::curl_pair;
use crate::sph::terms::surface_tension_hu_adams2006::{
    colour_gradient_pair, surface_force_pair, surface_stress, Stress,
};
use crate::sph::terms::tait::Tait;
use crate::sph::terms::thermomechanical::temperature_gradient_pair;
use crate::sph::terms::transport_velocity_adami2013::transport_velocity_pair;
use crate::sph::terms::viscosity_morris1997::{morris_acceleration, species_density};
use crate::sph::terms::walls_adami2012::WallSums;

/// The rayon backend, generic over the precision.
pub struct CpuBackend<T: Real> {
    params: SolverParams,
    kernel: CubicSpline<T>,
    eos: Tait<T>,
    grid: Grid,
    /// The particle state (public for tests and analysis).
    pub particles: Particles<T>,
    nb: Neighbours<T>,
    /// Wall particles' initial positions (original order by id), for rotating walls.
    wall_origin: Vec<(f64, f64)>,
    scratch_a: Vec<T>,
    scratch_b: Vec<T>,
    /// Ghost velocity of wall particles from the normal fluid only, for the normal fluid's
    /// viscosity (`two_fluid.ghost_velocity = "normal"`).
    ghost_n: Vec<(T, T)>,
    time: f64,
    steps: u64,
    dt: f64,
    timers: StageTimers,
}

impl<T: Real> CpuBackend<T> {
    /// Sets up the state, evaluates the first accelerations and the first time step.
    pub fn new(params: SolverParams, particles: Particles<T>) -> Result<Self, BlowUp> {
        let kernel = CubicSpline::new(params.h);
        let eos = Tait::new(params.rho0, params.c0, params.pb);
        let grid = Grid::new(params.domain, (2.0 + params.neighbour_skin) * params.h);
        let wall_origin = (0..particles.len())
            .map(|k| (particles.x[k].f64(), particles.y[k].f64()))
            .collect();
        let mut b = CpuBackend {
            params,
            kernel,
            eos,
            grid,
            particles,
            nb: Neighbours::default(),
            wall_origin,
            scratch_a: vec![],
            scratch_b: vec![],
            ghost_n: vec![],
            time: 0.0,
            steps: 0,
            dt: 0.0,
            timers: StageTimers::default(),
        };
        b.resort();
        b.evaluate();
        b.check()?;
        b.dt = b.next_dt();
        Ok(b)
    }

    /// Continues from a checkpointed state (internal order, accelerations of the step that wrote it)
    /// without re-sorting or re-evaluating, so the next step is the one the original run would
    /// have taken. `initial` is the scene's initial state, for the rotating wall's reference
    /// positions.
    pub fn restore(
        params: SolverParams,
        initial: &Particles<T>,
        saved: Particles<T>,
        time: f64,
        steps: u64,
        dt: f64,
    ) -> Self {
        let mut origin = vec![(0.0, 0.0); initial.len()];
        for k in 0..initial.len() {
            origin[initial.id[k] as usize] = (initial.x[k].f64(), initial.y[k].f64());
        }
        CpuBackend {
            kernel: CubicSpline::new(params.h),
            eos: Tait::new(params.rho0, params.c0, params.pb),
            grid: Grid::new(params.domain, (2.0 + params.neighbour_skin) * params.h),
            params,
            particles: saved,
            nb: Neighbours::default(),
            wall_origin: origin,
            scratch_a: vec![],
            scratch_b: vec![],
            ghost_n: vec![],
            time,
            steps,
            dt,
            timers: StageTimers::default(),
        }
    }

    fn resort(&mut self) {
        let p = &mut self.particles;
        self.nb.bin(&self.grid, &p.x, &p.y);
        let perm = self.nb.sorted.clone();
        p.permute(&perm);
        // indices changed: the lists must be rebuilt
        self.nb = Neighbours::default();
    }

    /// Neighbours, density, pressure, walls and forces at the current positions and velocities.
    fn evaluate(&mut self) {
        let grid = &self.grid;
        let kernel = &self.kernel;
        let p = &self.particles;
        let nb = &mut self.nb;
        let skin = T::c(self.params.neighbour_skin * self.params.h);
        self.timers.time("neighbours", || {
            if !nb.refresh(grid, kernel, &p.x, &p.y) {
                nb.bin(grid, &p.x, &p.y);
                nb.build_with_skin(grid, kernel, &p.x, &p.y, skin);
            }
        });
        if self.params.collision {
            self.timers.time("collision", || {
                collide(&self.params, &self.nb, &mut self.particles)
            });
        }
        self.timers.time("density", || {
            density(&self.kernel, &self.nb, &mut self.particles)
        });
        self.timers.time("pressure", || {
            pressure(
                &self.params,
                &self.eos,
                &self.kernel,
                &self.nb,
                &mut self.particles,
                &mut self.scratch_a,
            )
        });
        self.timers.time("walls", || {
            walls(
                &self.params,
                &self.eos,
                &self.nb,
                &mut self.particles,
                &mut self.ghost_n,
            )
        });
        self.timers.time("forces", || {
            forces(
                &self.params,
                &self.nb,
                &mut self.particles,
                &self.ghost_n,
                &mut self.scratch_a,
                &mut self.scratch_b,
            )
        });
        if let Some(tf) = &self.params.two_fluid {
            if let Some(coef) = tf.rotational {
                self.timers.time("rotational_force", || {
                    rotational_force(coef, tf.spin, &self.nb, &mut self.particles)
                });
            }
            if let Some((grad, sigma)) = tf.thermomechanical {
                self.timers.time("thermomechanical", || {
                    thermomechanical_force(
                        grad,
                        sigma,
                        tf.rho_s / tf.rho_n,
                        &self.nb,
                        &mut self.particles,
                    )
                });
            }
            if tf.surface_tension > 0.0 {
                self.timers.time("surface_tension", || {
                    surface_tension(tf.surface_tension, &self.nb, &mut self.particles)
                });
            }
            if let Some(mf) = tf.mutual_friction {
                let cl = friction_coefficient(
                    tf.rho_s,
                    mf.alpha,
                    mf.kappa,
                    mf.line_density_at(self.time),
                );
                self.timers.time("mutual_friction", || {
                    mutual_friction(cl, tf, &self.nb, &mut self.particles)
                });
            }
        }
    }

    fn next_dt(&self) -> f64 {
        let p = &self.particles;
        let (vmax2, amax2) = (0..p.len())
            .into_par_iter()
            .filter(|&i| p.kind[i].is_fluid())
            .map(|i| {
                let v2 = p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i];
                let a2 = p.ax[i] * p.ax[i] + p.ay[i] * p.ay[i];
                (v2.f64(), a2.f64())
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        self.params.time_step(vmax2.sqrt(), amax2.sqrt())
    }

    /// Stops the run on non-finite values, a fluid particle outside the domain, or a fluid speed above
    /// the sound speed (the weakly compressible model no longer holds).
    fn check(&self) -> Result<(), BlowUp> {
        let p = &self.particles;
        let d = self.params.domain;
        let margin = 2.0 * self.params.h;
        let c0 = self.params.c_max;
        let bad = (0..p.len()).into_par_iter().find_first(|&i| {
            if !p.kind[i].is_fluid() {
                return false;
            }
            let vals = [
                p.x[i], p.y[i], p.vx[i], p.vy[i], p.rho[i], p.p[i], p.ax[i], p.ay[i],
            ];
            if vals.iter().any(|v| !v.is_finite()) {
                return true;
            }
            let (x, y) = (p.x[i].f64(), p.y[i].f64());
            if (!d.periodic_x && (x < d.x0 - margin || x > d.x1 + margin))
                || (!d.periodic_y && (y < d.y0 - margin || y > d.y1 + margin))
            {
                return true;
            }
            (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]).f64() > c0 * c0
        });
        let Some(i) = bad else { return Ok(()) };
        let names = ["x", "y", "vx", "vy", "density", "pressure", "ax", "ay"];
        let vals = [
            p.x[i], p.y[i], p.vx[i], p.vy[i], p.rho[i], p.p[i], p.ax[i], p.ay[i],
        ];
        let what = if let Some(k) = vals.iter().position(|v| !v.is_finite()) {
            format!("has non-finite {} = {:?}", names[k], vals[k].f64())
        } else {
            let speed = (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]).sqrt().f64();
            if speed > c0 {
                format!(
                    "moves at {speed:.4e} cm/s, above the sound speed c0 = {c0:.4e} cm/s (time step too large or flow too fast for this c0)"
                )
            } else {
                format!(
                    "left the domain at ({:.4e}, {:.4e}) cm",
                    p.x[i].f64(),
                    p.y[i].f64()
                )
            }
        };
        Err(BlowUp {
            step: self.steps,
            time: self.time,
            particle: p.id[i],
            what,
        })
    }

    /// Moves the wall particles for the wall motion at the current time.
    fn move_walls(&mut self) {
        if let WallMotion::Rotating { omega, cx, cy } = self.params.wall_motion {
            let (s, c) = (omega * self.time).sin_cos();
            let p = &mut self.particles;
            for i in 0..p.len() {
                if p.kind[i] != Kind::Wall {
                    continue;
                }
                let (x0, y0) = self.wall_origin[p.id[i] as usize];
                let (rx, ry) = (x0 - cx, y0 - cy);
                let (x, y) = (c * rx - s * ry, s * rx + c * ry);
                p.x[i] = T::c(cx + x);
                p.y[i] = T::c(cy + y);
                p.vx[i] = T::c(-omega * y);
                p.vy[i] = T::c(omega * x);
                p.ax[i] = T::c(-omega * omega * x);
                p.ay[i] = T::c(-omega * omega * y);
            }
        }
    }
}

/// Half kick v += a dt/2 on fluid particles.
fn kick<T: Real>(p: &mut Particles<T>, half_dt: T) {
    let kind = &p.kind;
    let (ax, ay) = (&p.ax, &p.ay);
    p.vx.par_iter_mut()
        .zip(p.vy.par_iter_mut())
        .enumerate()
        .for_each(|(i, (vx, vy))| {
            if kind[i].is_fluid() {
                *vx += ax[i] * half_dt;
                *vy += ay[i] * half_dt;
            }
        });
}

/// Drift x += (v + b dt/2) dt on fluid particles (b the transport-velocity term, zero when off),
/// wrapped into periodic directions.
fn drift<T: Real>(p: &mut Particles<T>, dt: T, params: &SolverParams) {
    let d = params.domain;
    let kind = &p.kind;
    let (vx, vy) = (&p.vx, &p.vy);
    let (bx, by) = (&p.bx, &p.by);
    let half_dt = T::c(0.5) * dt;
    let wrap = |v: T, lo: f64, len: f64| {
        let (lo, len) = (T::c(lo), T::c(len));
        if v < lo {
            v + len
        } else if v >= lo + len {
            v - len
        } else {
            v
        }
    };
    p.x.par_iter_mut()
        .zip(p.y.par_iter_mut())
        .enumerate()
        .for_each(|(i, (x, y))| {
            if kind[i].is_fluid() {
                *x += (vx[i] + bx[i] * half_dt) * dt;
                *y += (vy[i] + by[i] * half_dt) * dt;
                if d.periodic_x {
                    *x = wrap(*x, d.x0, d.width());
                }
                if d.periodic_y {
                    *y = wrap(*y, d.y0, d.height());
                }
            }
        });
}

/// Pair collisions (Jacobi: every correction from the pre-collision velocities).
fn collide<T: Real>(params: &SolverParams, nb: &Neighbours<T>, p: &mut Particles<T>) {
    let dc = T::c(params.collision_distance * params.dp);
    let dc2 = dc * dc;
    let e = T::c(params.restitution);
    let dv: Vec<(T, T)> = (0..p.len())
        .into_par_iter()
        .map(|i| {
            if !p.kind[i].is_fluid() {
                return (T::zero(), T::zero());
            }
            let (mut sx, mut sy) = (T::zero(), T::zero());
            for q in nb.of(i) {
                let r2 = q.r * q.r;
                if r2 >= dc2 {
                    continue;
                }
                let j = q.j as usize;
                let ratio = if p.kind[j] == Kind::Wall {
                    T::one()
                } else {
                    p.mass[j] / (p.mass[i] + p.mass[j])
                };
                let (a, b) = collision_dv(
                    p.vx[i] - p.vx[j],
                    p.vy[i] - p.vy[j],
                    q.dx,
                    q.dy,
                    r2,
                    e,
                    ratio,
                );
                sx += a;
                sy += b;
            }
            (sx, sy)
        })
        .collect();
    for (i, (a, b)) in dv.into_iter().enumerate() {
        p.vx[i] += a;
        p.vy[i] += b;
    }
}

/// Rest density by particle kind (all ρ0 for a single fluid).
fn rest_densities<T: Real>(params: &SolverParams) -> [T; 3] {
    match &params.two_fluid {
        Some(tf) => tf.rest_density.map(T::c),
        None => [T::c(params.rho0); 3],
    }
}

/// Summation density ρᵢ = mᵢ Σⱼ Wᵢⱼ (self and walls included) for fluid particles.
fn density<T: Real>(kernel: &CubicSpline<T>, nb: &Neighbours<T>, p: &mut Particles<T>) {
    let w0 = kernel.w(T::zero());
    let kind = &p.kind;
    let mass = &p.mass;
    p.rho
        .par_iter_mut()
        .zip(p.vol.par_iter_mut())
        .enumerate()
        .for_each(|(i, (rho, vol))| {
            if kind[i].is_fluid() {
                *rho = mass[i] * (w0 + nb.wsum[i]);
                *vol = mass[i] / *rho;
            }
        });
}

/// Tait pressure of fluid particles, then the Shepard-like interpolant over fluid neighbours.
fn pressure<T: Real>(
    params: &SolverParams,
    eos: &Tait<T>,
    kernel: &CubicSpline<T>,
    nb: &Neighbours<T>,
    p: &mut Particles<T>,
    raw: &mut Vec<T>,
) {
    raw.resize(p.len(), T::zero());
    {
        let (kind, rho) = (&p.kind, &p.rho);
        let rest = rest_densities::<T>(params);
        raw.par_iter_mut().enumerate().for_each(|(i, r)| {
            if kind[i].is_fluid() {
                *r = eos.tait_pressure_rest(rho[i], rest[kind[i] as usize]);
            }
        });
    }
    if !params.shepard_pressure {
        let kind = &p.kind;
        p.p.par_iter_mut().enumerate().for_each(|(i, pi)| {
            if kind[i].is_fluid() {
                *pi = raw[i];
            }
        });
        return;
    }
    let w0 = kernel.w(T::zero());
    let (kind, vol) = (&p.kind, &p.vol);
    let raw = &*raw;
    p.p.par_iter_mut().enumerate().for_each(|(i, pi)| {
        if !kind[i].is_fluid() {
            return;
        }
        let (mut num, mut den) = pressure_interpolant_term(raw[i], vol[i], w0);
        for q in nb.of(i) {
            let j = q.j as usize;
            if kind[j].is_fluid() {
                let (a, b) = pressure_interpolant_term(raw[j], vol[j], q.w);
                num += a;
                den += b;
            }
        }
        *pi = num / den;
    });
}

/// Adami ghost pressure, density and velocity of every wall particle; with
/// `ghost_velocity = "normal"` also the ghost velocity from the normal fluid alone, into `ghost_n`,
/// for the normal fluid's viscosity.
fn walls<T: Real>(
    params: &SolverParams,
    eos: &Tait<T>,
    nb: &Neighbours<T>,
    p: &mut Particles<T>,
    ghost_n: &mut Vec<(T, T)>,
) {
    let n = p.len();
    let rest = rest_densities::<T>(params)[Kind::Wall as usize];
    let normal_ghost = params
        .two_fluid
        .as_ref()
        .is_some_and(|t| t.ghost_normal_only);
    type Out<T> = Option<(T, T, T, T, (T, T))>;
    let out: Vec<Out<T>> = (0..n)
        .into_par_iter()
        .map(|w| {
            if p.kind[w] != Kind::Wall {
                return None;
            }
            let mut s = WallSums::default();
            let mut sn = WallSums::default();
            for q in nb.of(w) {
                let f = q.j as usize;
                if p.kind[f].is_fluid() {
                    s.add(q.w, p.vx[f], p.vy[f], p.p[f], p.rho[f], q.dx, q.dy);
                    if normal_ghost && p.kind[f] == Kind::Normal {
                        sn.add_velocity(q.w, p.vx[f], p.vy[f]);
                    }
                }
            }
            let (vwx, vwy, awx, awy) = (p.vx[w], p.vy[w], p.ax[w], p.ay[w]);
            let (pw, gx, gy) = s.adami_wall_state(vwx, vwy, awx, awy, eos.pb);
            let g_n = if normal_ghost {
                sn.ghost_velocity(vwx, vwy)
            } else {
                (gx, gy)
            };
            Some((pw, eos.tait_density_rest(pw, rest), gx, gy, g_n))
        })
        .collect();
    ghost_n.resize(n, (T::zero(), T::zero()));
    for (w, o) in out.into_iter().enumerate() {
        if let Some((pw, rw, gx, gy, g_n)) = o {
            p.p[w] = pw;
            p.rho[w] = rw;
            p.vol[w] = p.mass[w] / rw;
            p.gx[w] = gx;
            p.gy[w] = gy;
            ghost_n[w] = g_n;
        }
    }
}

/// Pressure (Hu–Adams, Riemann for close pairs) and Morris viscosity accelerations of fluid
/// particles.
fn forces<T: Real>(
    params: &SolverParams,
    nb: &Neighbours<T>,
    p: &mut Particles<T>,
    ghost_n: &[(T, T)],
    out_x: &mut Vec<T>,
    out_y: &mut Vec<T>,
) {
    let n = p.len();
    out_x.resize(n, T::zero());
    out_y.resize(n, T::zero());
    let transport = params.transport_pressure > 0.0;
    let p_t = T::c(params.transport_pressure);
    let mut tb: Vec<(T, T)> = if transport {
        vec![(T::zero(), T::zero()); n]
    } else {
        vec![]
    };
    let dp = T::c(params.dp);
    let tiny = T::c(1e-9 * params.dp);
    let tf = params.two_fluid.as_ref();
    // sound speed by kind; the viscosity μ = ρ ν with ρ the normal fluid's rest density
    let speed: [T; 3] = match tf {
        Some(t) => t.sound_speed.map(T::c),
        None => [T::c(params.c0); 3],
    };
    let eta = T::c(rest_densities::<f64>(params)[Kind::Normal as usize] * params.nu);
    let eta_sum = eta + eta;
    let viscous = params.nu > 0.0;
    let interface = T::c(tf.map_or(0.0, |t| t.interface_pressure));
    let has_interface = interface > T::zero();
    let all_pairs = tf.is_none_or(|t| t.viscosity_all_pairs);
    let two_fluid = tf.is_some();
    // the normal fluid's own viscosity over its own neighbours (SPEC §3): mⱼ ν (1/ρ̂ᵢ + 1/ρ̂ⱼ)
    // with the normal fluid's densities ρ̂ = ρ ρn/ρ samples the Laplacian with the normal fluid's
    // volumes; against a wall particle, 2ν Vw with the wall's own volume
    let species_viscosity = two_fluid && !all_pairs;
    let nu = T::c(params.nu);
    let normal_share = T::c(tf.map_or(1.0, |t| t.rho_n / (t.rho_s + t.rho_n)));
    let eps = T::c(0.01 * params.h * params.h);
    let riemann = params.riemann;
    {
        let p = &*p;
        let tb_ptr = &mut tb;
        let body = |i: usize, oax: &mut T, oay: &mut T, otb: Option<&mut (T, T)>| {
            if !p.kind[i].is_fluid() {
                return;
            }
            let (rho_i, p_i, m_i) = (p.rho[i], p.p[i], p.mass[i]);
            let vol_i = p.vol[i];
            let ki = p.kind[i];
            // superfluid particles are inviscid; a normal particle's viscosity sums over normal
            // and wall neighbours (or all, `viscosity_pairs = "all"`)
            let viscous_i = viscous && (!two_fluid || ki == Kind::Normal);
            let rho_hat_i = species_density(rho_i, normal_share);
            let (vxi, vyi) = (p.vx[i], p.vy[i]);
            let (mut fx, mut fy) = (T::zero(), T::zero());
            let (mut avx, mut avy) = (T::zero(), T::zero());
            let (mut tbx, mut tby) = (T::zero(), T::zero());
            for q in nb.of(i) {
                let j = q.j as usize;
                let (rho_j, p_j, m_j) = (p.rho[j], p.p[j], p.mass[j]);
                let vol_j = p.vol[j];
                let kj = p.kind[j];
                let (vxj, vyj) = if kj == Kind::Wall {
                    (p.gx[j], p.gy[j])
                } else {
                    (p.vx[j], p.vy[j])
                };
                let mut pt = if riemann && q.r < dp && q.r > tiny {
                    let c = T::c(0.5) * (speed[ki as usize] + speed[kj as usize]);
                    riemann_pressure(
                        rho_i, p_i, vxi, vyi, rho_j, p_j, vxj, vyj, q.dx, q.dy, q.r, c,
                    )
                } else {
                    inter_particle_pressure(rho_i, p_i, rho_j, p_j)
                };
                if has_interface && kj != ki && kj != Kind::Wall {
                    pt += interface;
                }
                let (a, b) = pressure_force_pair(vol_i, vol_j, pt, q.f, q.dx, q.dy);
                fx += a;
                fy += b;
                if transport {
                    let (a, b) = transport_velocity_pair(vol_i, vol_j, p_t, q.f, q.dx, q.dy);
                    tbx += a;
                    tby += b;
                }
                // (η sum, ρi, ρj, velocity of j) of a viscous pair, as SPEC §3 picks them
                let viscous_pair = if !viscous_i {
                    None
                } else if species_viscosity {
                    match kj {
                        Kind::Superfluid => None,
                        Kind::Wall => {
                            let (gx, gy) = ghost_n[j];
                            Some(((nu + nu) * rho_j, rho_j, rho_j, gx, gy))
                        }
                        Kind::Normal => {
                            let rj = species_density(rho_j, normal_share);
                            Some((nu * (rho_hat_i + rj), rho_hat_i, rj, vxj, vyj))
                        }
                    }
                } else if all_pairs || kj != Kind::Superfluid {
                    Some((eta_sum, rho_i, rho_j, vxj, vyj))
                } else {
                    None
                };
                if let Some((es, ri, rj, ux, uy)) = viscous_pair {
                    let (a, b) = morris_acceleration(
                        m_j,
                        es,
                        ri,
                        rj,
                        q.f,
                        q.r * q.r,
                        eps,
                        vxi - ux,
                        vyi - uy,
                    );
                    avx += a;
                    avy += b;
                }
            }
            *oax = fx / m_i + avx;
            *oay = fy / m_i + avy;
            if let Some(t) = otb {
                *t = (tbx / m_i, tby / m_i);
            }
        };
        if transport {
            out_x
                .par_iter_mut()
                .zip(out_y.par_iter_mut())
                .zip(tb_ptr.par_iter_mut())
                .enumerate()
                .for_each(|(i, ((a, b), t))| body(i, a, b, Some(t)));
        } else {
            out_x
                .par_iter_mut()
                .zip(out_y.par_iter_mut())
                .enumerate()
                .for_each(|(i, (a, b))| body(i, a, b, None));
        }
    }
    if transport {
        for (i, (a, b)) in tb.into_iter().enumerate() {
            p.bx[i] = a;
            p.by[i] = b;
        }
    }
    for i in 0..n {
        if p.kind[i].is_fluid() {
            p.ax[i] = out_x[i];
            p.ay[i] = out_y[i];
        }
    }
}

/// Adds per-particle accelerations gathered by one of the passes below.
fn add_accelerations<T: Real>(p: &mut Particles<T>, add: Vec<(T, T)>) {
    for (i, (a, b)) in add.into_iter().enumerate() {
        p.ax[i] += a;
        p.ay[i] += b;
    }
}

/// Adds 2ηr/ρn (∇×ω) to every normal particle (`coef` = 2ηr/ρn, spin ω0 on normal and wall
/// particles).
fn rotational_force<T: Real>(coef: f64, spin: f64, nb: &Neighbours<T>, p: &mut Particles<T>) {
    let spin_of = |k: Kind| {
        if k == Kind::Superfluid {
            T::zero()
        } else {
            T::c(spin)
        }
    };
    let coef = T::c(coef);
    let add: Vec<(T, T)> = (0..p.len())
        .into_par_iter()
        .map(|i| {
            if p.kind[i] != Kind::Normal {
                return (T::zero(), T::zero());
            }
            let wi = spin_of(p.kind[i]);
            let (mut cx, mut cy) = (T::zero(), T::zero());
            for q in nb.of(i) {
                let j = q.j as usize;
                let (a, b) = curl_pair(p.vol[j], q.f, q.dx, q.dy, wi + spin_of(p.kind[j]));
                cx += a;
                cy += b;
            }
            (coef * cx, coef * cy)
        })
        .collect();
    add_accelerations(p, add);
}

/// Adds the thermomechanical accelerations for T = T0 + (dT/dx) x.
fn thermomechanical_force<T: Real>(
    grad: f64,
    sigma: f64,
    s_over_n: f64,
    nb: &Neighbours<T>,
    p: &mut Particles<T>,
) {
    let g = T::c(grad);
    let add: Vec<(T, T)> = (0..p.len())
        .into_par_iter()
        .map(|i| {
            let k = p.kind[i];
            if !k.is_fluid() {
                return (T::zero(), T::zero());
            }
            let (mut tx, mut ty) = (T::zero(), T::zero());
            for q in nb.of(i) {
                // Tⱼ − Tᵢ = g (xⱼ − xᵢ) = −g dx
                let (a, b) =
                    temperature_gradient_pair(p.vol[q.j as usize], -g * q.dx, q.f, q.dx, q.dy);
                tx += a;
                ty += b;
            }
            let s = if k == Kind::Superfluid {
                T::c(sigma)
            } else {
                -T::c(sigma * s_over_n)
            };
            (s * tx, s * ty)
        })
        .collect();
    add_accelerations(p, add);
}

/// Hu–Adams surface stress between the species: colour gradients and stresses first, then the
/// divergence of the stress.
fn surface_tension<T: Real>(alpha: f64, nb: &Neighbours<T>, p: &mut Particles<T>) {
    let alpha = T::c(alpha);
    let n = p.len();
    let stress: Vec<Stress<T>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let ki = p.kind[i];
            if !ki.is_fluid() {
                return (T::zero(), T::zero(), T::zero());
            }
            let (mut nx, mut ny) = (T::zero(), T::zero());
            for q in nb.of(i) {
                let j = q.j as usize;
                let kj = p.kind[j];
                if kj.is_fluid() && kj != ki {
                    let (a, b) = colour_gradient_pair(
                        p.vol[i], p.vol[j], p.rho[i], p.rho[j], q.f, q.dx, q.dy,
                    );
                    nx += a;
                    ny += b;
                }
            }
            surface_stress(alpha, nx / p.vol[i], ny / p.vol[i])
        })
        .collect();
    let add: Vec<(T, T)> = (0..n)
        .into_par_iter()
        .map(|i| {
            if !p.kind[i].is_fluid() {
                return (T::zero(), T::zero());
            }
            let (mut fx, mut fy) = (T::zero(), T::zero());
            for q in nb.of(i) {
                let j = q.j as usize;
                if p.kind[j].is_fluid() {
                    let (a, b) = surface_force_pair(
                        p.vol[i], stress[i], p.vol[j], stress[j], q.f, q.dx, q.dy,
                    );
                    fx += a;
                    fy += b;
                }
            }
            (fx / p.mass[i], fy / p.mass[i])
        })
        .collect();
    add_accelerations(p, add);
}

/// Mutual friction: superfluid particles gather Fs from their normal (and, with
/// `wall_friction`, wall) neighbours, then normal particles gather the reaction (two gathers, so
/// the result does not depend on threads).
pub fn mutual_friction<T: Real>(cl: f64, tf: &TwoFluid, nb: &Neighbours<T>, p: &mut Particles<T>) {
    let cl_s = T::c(cl / tf.rho_s);
    let walls = tf.wall_friction;
    let n = p.len();
    let pass1: Vec<((T, T), (T, T))> = (0..n)
        .into_par_iter()
        .map(|i| {
            let zero = ((T::zero(), T::zero()), (T::zero(), T::zero()));
            if p.kind[i] != Kind::Superfluid {
                return zero;
            }
            let (mut sx, mut sy, mut sw) = (T::zero(), T::zero(), T::zero());
            for q in nb.of(i) {
                let j = q.j as usize;
                let kj = p.kind[j];
                if kj == Kind::Normal || (walls && kj == Kind::Wall) {
                    sx += q.w * (p.vx[i] - p.vx[j]);
                    sy += q.w * (p.vy[i] - p.vy[j]);
                    sw += q.w;
                }
            }
            mutual_friction_superfluid(cl_s, (sx, sy), sw, p.mass[i])
        })
        .collect();
    let reaction: Vec<(T, T)> = (0..n)
        .into_par_iter()
        .map(|j| {
            if p.kind[j] != Kind::Normal {
                return (T::zero(), T::zero());
            }
            let (mut gx, mut gy) = (T::zero(), T::zero());
            for q in nb.of(j) {
                let i = q.j as usize;
                if p.kind[i] == Kind::Superfluid {
                    let g = pass1[i].1;
                    gx += g.0 * q.w;
                    gy += g.1 * q.w;
                }
            }
            (gx / p.mass[j], gy / p.mass[j])
        })
        .collect();
    for i in 0..n {
        let (a, _) = pass1[i];
        p.ax[i] += reaction[i].0 + a.0;
        p.ay[i] += reaction[i].1 + a.1;
    }
}

impl<T: Real> Backend for CpuBackend<T> {
    fn name(&self) -> String {
        format!("cpu-rayon {}", T::NAME)
    }

    fn params(&self) -> &SolverParams {
        &self.params
    }

    fn len(&self) -> usize {
        self.particles.len()
    }

    fn fluid_len(&self) -> usize {
        self.particles.kind.iter().filter(|k| k.is_fluid()).count()
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn steps(&self) -> u64 {
        self.steps
    }

    fn dt(&self) -> f64 {
        self.dt
    }

    fn step(&mut self) -> Result<(), BlowUp> {
        let dt = self.dt;
        let half = T::c(0.5 * dt);
        self.timers.time("integrate", || {
            kick(&mut self.particles, half);
            drift(&mut self.particles, T::c(dt), &self.params);
        });
        self.time += dt;
        self.steps += 1;
        self.move_walls();
        if self.steps % self.params.resort_every == 0 {
            let t0 = std::time::Instant::now();
            self.resort();
            *self.timers.stages.entry("neighbours").or_default() += t0.elapsed();
        }
        self.evaluate();
        self.timers
            .time("integrate", || kick(&mut self.particles, half));
        let t0 = std::time::Instant::now();
        let checked = self.check();
        let dt = self.next_dt();
        *self.timers.stages.entry("check").or_default() += t0.elapsed();
        checked?;
        self.dt = dt;
        Ok(())
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot::from_particles(&self.particles)
    }

    fn state_hash(&self) -> String {
        let p = &self.particles;
        let mut order: Vec<usize> = (0..p.len()).collect();
        order.sort_unstable_by_key(|&k| p.id[k]);
        let mut h = Sha256::new();
        for k in order {
            for v in [p.x[k], p.y[k], p.vx[k], p.vy[k]] {
                h.update(v.f64().to_le_bytes());
            }
        }
        format!("{:x}", h.finalize())
    }

    fn timers(&self) -> &StageTimers {
        &self.timers
    }

    fn precision(&self) -> &'static str {
        T::NAME
    }

    fn encode_state(&self) -> Vec<u8> {
        crate::output::checkpoint::encode(&self.particles)
    }
}
