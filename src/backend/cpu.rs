//! CPU backend on rayon. Every pass is a gather over each particle's neighbour list, so results do not
//! depend on the number of threads.

use rayon::prelude::*;

use super::{Backend, BlowUp, StageTimers};
use crate::sph::grid::{Grid, Neighbours};
use crate::sph::kernel::CubicSpline;
use crate::sph::params::{SolverParams, WallMotion};
use crate::sph::passes::colour::Colour;
use crate::sph::passes::density::{Density, DensityOut};
use crate::sph::passes::forces::{Accel, Forces, ViscousSubstep};
use crate::sph::passes::pressure::{Pressure, PressureOut};
use crate::sph::passes::walls::{WallOut, Walls};
use crate::sph::passes::{lanes, rest_densities, Gather, View};
use crate::sph::real::Real;
use crate::sph::share;
use crate::sph::state::{Kind, Particles, Snapshot};
use crate::sph::task_grain;
use crate::sph::terms::mutual_friction_tsuzuki2021::friction_coefficient;
use crate::sph::terms::pressure_interpolant_imoto2019::pressure_interpolant_term;
use crate::sph::terms::surface_tension_hu_adams2006::Stress;
use crate::sph::terms::tait::Tait;
use crate::vortex::sample::{Sample, SamplePass};
use crate::vortex::{Dynamics, VortexState};

/// Per-pass outputs, kept between steps so that no step allocates.
#[derive(Default)]
struct Buffers<T> {
    density: Vec<DensityOut<T>>,
    p_tait: Vec<T>,
    /// With the lanes and the pressure interpolant: each particle's pⱼVⱼ (the Tait pressure) and
    /// Vⱼ for the interpolant's lanes, +0 for a wall (the interpolant sums over fluid
    /// neighbours).
    pv: Vec<T>,
    vf: Vec<T>,
    pressure: Vec<PressureOut<T>>,
    walls: Vec<WallOut<T>>,
    /// Ghost velocity of wall particles from the normal fluid only, for the normal fluid's
    /// viscosity (`two_fluid.ghost_velocity = "normal"`).
    ghost_n: Vec<(T, T)>,
    /// The velocity each particle shows its neighbours (`Forces::shown`), x and y.
    ux: Vec<T>,
    uy: Vec<T>,
    stress: Vec<Stress<T>>,
    accel: Vec<Accel<T>>,
    /// The viscous sub-steps' rows (`sph.viscous_substeps` > 1).
    rows: ViscousRows<T>,
    /// The kinds as i32, for the SIMD lanes.
    kind32: Vec<i32>,
    /// Pass 1's kernel values for pass 2 ([`lanes::WCache`]), and whether this step's pass 1
    /// wrote them (a small scene's only: [`lanes::fits_w_cache`]).
    w_cache: Vec<T>,
    w_cached: bool,
    /// Vortex stage: particle id → internal index, and the members' samples.
    id_index: Vec<u32>,
    samples: Vec<Sample>,
}

/// The viscous pairs of the normal particles for the sub-steps of one step
/// ([`ViscousSubstep::row`]): the particles' indices, each row's pair count, `stride` slots of
/// neighbour and coefficient per row, and the rows' accelerations of one sub-step.
#[derive(Default)]
struct ViscousRows<T> {
    index: Vec<u32>,
    count: Vec<u32>,
    j: Vec<u32>,
    s: Vec<T>,
    accel: Vec<(T, T)>,
}

/// Bytes the CPU backend holds per particle with about `candidates` neighbour candidates each:
/// the state, the candidate lists, the pass buffers (the lanes' kinds included) and the rotating
/// wall's reference positions
/// (the surface-stress buffer of `hu_adams_csf` scenes, 3 T more, left out).
pub fn bytes_per_particle<T: Real>(candidates: usize) -> usize {
    use std::mem::size_of;
    Particles::<T>::bytes_per_particle()
        + Neighbours::<T>::bytes_estimate(1, candidates)
        + size_of::<DensityOut<T>>()
        + size_of::<T>()
        + size_of::<PressureOut<T>>()
        + size_of::<WallOut<T>>()
        + size_of::<(T, T)>()
        + 2 * size_of::<T>()
        + size_of::<Accel<T>>()
        + size_of::<(f64, f64)>()
        + size_of::<i32>()
}

/// Maps a pass over every particle with rayon, into `out` (one entry per particle).
fn gather_into<T: Real, G: Gather<T>>(pass: &G, v: &View<'_, T>, out: &mut Vec<G::Out>) {
    out.resize(v.p.len(), G::Out::default());
    let kind = &v.p.kind;
    out.par_iter_mut()
        .with_min_len(256)
        .enumerate()
        .for_each(|(i, o)| {
            *o = if pass.gathers(kind[i]) {
                pass.gather(v, i)
            } else {
                G::Out::default()
            }
        });
}

/// As [`gather_into`] for a pass that few particles take part in (the walls): only their entries
/// are written, and the others keep whatever they held, so the caller must read the entries of
/// taking particles only (`apply_walls` does). In shares of [`task_grain`] handed out by
/// [`share`], like the other big passes.
fn gather_some_into<T: Real, G: Gather<T>>(pass: &G, v: &View<'_, T>, out: &mut Vec<G::Out>) {
    out.resize(v.p.len(), G::Out::default());
    let kind = &v.p.kind;
    let grain = task_grain(kind.len());
    share::for_each_chunk(out, grain, |c, o| {
        for (l, o) in o.iter_mut().enumerate() {
            let i = c * grain + l;
            if pass.gathers(kind[i]) {
                *o = pass.gather(v, i);
            }
        }
    });
}

/// As [`gather_into`], with the particles in groups of N = [`lanes::width`] consecutive ones,
/// each group by `lanes` (the pass's SIMD lanes, equal to its gathers bit for bit, writing the
/// group's N outputs) and the last few by the gather. With `side` = (buffer, its length per
/// group), `lanes` also gets its group's part of the buffer to write (pass 1's
/// [`lanes::WCache`]).
fn gather_lanes_into<T: Real, G: Gather<T>>(
    pass: &G,
    v: &View<'_, T>,
    out: &mut Vec<G::Out>,
    side: Option<(&mut [T], usize)>,
    lanes: impl Fn(usize, Option<&mut [T]>, &mut [G::Out]) + Sync,
) {
    out.resize(v.p.len(), G::Out::default());
    let kind = &v.p.kind;
    let n = lanes::width::<T>();
    let group = |c: usize, o: &mut [G::Out], w: Option<&mut [T]>| {
        let i0 = n * c;
        if o.len() == n {
            lanes(i0, w, o);
        } else {
            for (l, o) in o.iter_mut().enumerate() {
                *o = if pass.gathers(kind[i0 + l]) {
                    pass.gather(v, i0 + l)
                } else {
                    G::Out::default()
                };
            }
        }
    };
    // chunks of whole groups, shared out by `share` (groups per chunk)
    let gc = (task_grain(kind.len()) / n).max(16);
    match side {
        Some((buf, per)) => share::for_each_chunk2(out, n * gc, buf, gc * per, |c, o, w| {
            for (g, o) in o.chunks_mut(n).enumerate() {
                group(c * gc + g, o, Some(&mut w[g * per..(g + 1) * per]));
            }
        }),
        None => share::for_each_chunk(out, n * gc, |c, o| {
            for (g, o) in o.chunks_mut(n).enumerate() {
                group(c * gc + g, o, None);
            }
        }),
    }
}

/// The force pass with the fluid particles that [`Forces::lanes_serve`] N = [`lanes::width`] at
/// a time in SIMD lanes ([`Forces::gather_lanes`], equal to the gather bit for bit), taken kind
/// by kind in ascending index within blocks of consecutive particles, and the others (and each
/// block's last few of each kind) by the gather.
fn forces_into<T: Real>(
    pass: &Forces<'_, T>,
    v: &View<'_, T>,
    kind32: &[i32],
    out: &mut Vec<Accel<T>>,
) {
    let n = lanes::width::<T>();
    let block = task_grain(v.p.len()).next_multiple_of(n);
    out.resize(v.p.len(), Accel::default());
    let kind = &v.p.kind;
    let serve = [Kind::Normal, Kind::Superfluid, Kind::Wall].map(|k| pass.lanes_serve(k));
    share::for_each_chunk(out, block, |c, o| {
        let a = c * block;
        let mut group = [[0usize; 8]; 3];
        let mut g = [0usize; 3];
        let mut res = [Accel::default(); 8];
        for l in 0..o.len() {
            let i = a + l;
            let k = kind[i];
            let ku = k as usize;
            if serve[ku] {
                group[ku][g[ku]] = i;
                g[ku] += 1;
                if g[ku] == n {
                    pass.gather_lanes(v, kind32, k, &group[ku][..n], &mut res[..n]);
                    for (&i, r) in group[ku][..n].iter().zip(&res) {
                        o[i - a] = *r;
                    }
                    g[ku] = 0;
                }
            } else {
                o[l] = if pass.gathers(k) {
                    pass.gather(v, i)
                } else {
                    Accel::default()
                };
            }
        }
        for (group, &g) in group.iter().zip(&g) {
            for &i in &group[..g] {
                o[i - a] = pass.gather(v, i);
            }
        }
    });
}

/// The step's scan of one fluid particle: |v|², |a|², and its index when its state is
/// unphysical (a non-finite value, outside the domain by more than 2h, faster than the sound
/// speed), else `usize::MAX`; maxima and the lowest bad index over many by [`Probe::merge`].
struct Probe {
    domain: crate::sph::grid::Domain,
    margin: f64,
    c0: f64,
}

impl Probe {
    fn of(params: &SolverParams) -> Self {
        Probe {
            domain: params.domain,
            margin: 2.0 * params.h,
            c0: params.c_max,
        }
    }

    /// Particle i with velocity (vx, vy) (the state's, or the one just kicked).
    #[inline]
    fn particle<T: Real>(&self, p: &Particles<T>, i: usize, vx: T, vy: T) -> (f64, f64, usize) {
        let (d, margin) = (self.domain, self.margin);
        let v2 = (vx * vx + vy * vy).f64();
        let a2 = (p.ax[i] * p.ax[i] + p.ay[i] * p.ay[i]).f64();
        let vals = [p.x[i], p.y[i], vx, vy, p.rho[i], p.p[i], p.ax[i], p.ay[i]];
        let (x, y) = (p.x[i].f64(), p.y[i].f64());
        let bad = vals.iter().any(|v| !v.is_finite())
            || (!d.periodic_x && (x < d.x0 - margin || x > d.x1 + margin))
            || (!d.periodic_y && (y < d.y0 - margin || y > d.y1 + margin))
            || v2 > self.c0 * self.c0;
        (v2, a2, if bad { i } else { usize::MAX })
    }

    fn none() -> (f64, f64, usize) {
        (0.0, 0.0, usize::MAX)
    }

    fn merge(a: (f64, f64, usize), b: (f64, f64, usize)) -> (f64, f64, usize) {
        (a.0.max(b.0), a.1.max(b.1), a.2.min(b.2))
    }

    fn result((vmax2, amax2, bad): (f64, f64, usize)) -> (f64, f64, Option<usize>) {
        (vmax2, amax2, (bad != usize::MAX).then_some(bad))
    }
}

/// The rayon backend, generic over the precision.
pub struct CpuBackend<T: Real> {
    pub(crate) params: SolverParams,
    kernel: CubicSpline<T>,
    eos: Tait<T>,
    pub(crate) grid: Grid,
    /// The particle state (public for tests and analysis).
    pub particles: Particles<T>,
    nb: Neighbours<T>,
    /// Wall particles' initial positions (original order by id), for rotating walls.
    wall_origin: Vec<(f64, f64)>,
    buf: Buffers<T>,
    /// The clusters and their forces, when the scene has vortex dynamics.
    vortex: Option<VortexState>,
    pub(crate) time: f64,
    pub(crate) steps: u64,
    pub(crate) dt: f64,
    pub(crate) timers: StageTimers,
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
        let vortex = params.vortex.as_ref().map(|v| VortexState {
            xi_h: v.xi_h,
            ..Default::default()
        });
        let nb = Neighbours::following(&params.wall_motion);
        let mut b = CpuBackend {
            params,
            kernel,
            eos,
            grid,
            particles,
            nb,
            wall_origin,
            buf: Buffers::default(),
            vortex,
            time: 0.0,
            steps: 0,
            dt: 0.0,
            timers: StageTimers::default(),
        };
        b.resort();
        b.evaluate();
        let (dt, bad) = b.scan();
        b.check(bad)?;
        b.dt = dt;
        b.timers.close_setup();
        Ok(b)
    }

    /// Continues from a checkpointed state (internal order, accelerations of the step that wrote it)
    /// without re-sorting or re-evaluating, so the next step is the one the original run would
    /// have taken. `initial` is the scene's initial state, for the rotating wall's reference
    /// positions; `vortex` the checkpoint's vortex state (a fresh one if it has none).
    #[allow(clippy::too_many_arguments)]
    pub fn restore(
        params: SolverParams,
        initial: &Particles<T>,
        saved: Particles<T>,
        vortex: Option<VortexState>,
        time: f64,
        steps: u64,
        dt: f64,
    ) -> Self {
        let vortex = params.vortex.as_ref().map(|v| {
            vortex.unwrap_or(VortexState {
                xi_h: v.xi_h,
                ..Default::default()
            })
        });
        let mut origin = vec![(0.0, 0.0); initial.len()];
        for k in 0..initial.len() {
            origin[initial.id[k] as usize] = (initial.x[k].f64(), initial.y[k].f64());
        }
        CpuBackend {
            nb: Neighbours::following(&params.wall_motion),
            kernel: CubicSpline::new(params.h),
            eos: Tait::new(params.rho0, params.c0, params.pb),
            grid: Grid::new(params.domain, (2.0 + params.neighbour_skin) * params.h),
            params,
            particles: saved,
            vortex,
            wall_origin: origin,
            buf: Buffers::default(),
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
        self.nb.invalidate();
    }

    /// The passes of `sph::passes` at the current positions and velocities: neighbours, density
    /// (with collisions), pressure (with the superfluid's friction), walls, surface stress,
    /// forces (with the friction's reaction).
    pub(crate) fn evaluate(&mut self) {
        let grid = &self.grid;
        let kernel = &self.kernel;
        let p = &self.particles;
        let nb = &mut self.nb;
        let skin = T::c(self.params.neighbour_skin * self.params.h);
        self.timers.time("neighbours", || {
            if !nb.refresh(&p.x, &p.y) {
                nb.bin(grid, &p.x, &p.y);
                nb.build_rows(grid, kernel, &p.x, &p.y, skin, Some(&p.kind));
            }
        });
        let params = &self.params;
        let w0 = kernel.w(T::zero());
        let b = &mut self.buf;
        let t = &mut self.timers;
        let lanes = params.simd && lanes::available::<T>();
        if lanes {
            let kind = &self.particles.kind;
            b.kind32.resize(kind.len(), 0);
            b.kind32
                .par_iter_mut()
                .zip(kind.par_iter())
                .for_each(|(d, &k)| *d = k as i32);
        }
        t.time("density", || {
            let pass = Density::new(params, self.eos, w0);
            let v = View {
                p: &self.particles,
                nb: &self.nb,
                kernel,
            };
            if lanes {
                let stride = self.nb.stride;
                let n = lanes::width::<T>();
                b.w_cached = lanes::fits_w_cache::<T>(v.p.len(), stride);
                let side = b.w_cached.then(|| {
                    b.w_cache
                        .resize(v.p.len().next_multiple_of(n) * stride, T::zero());
                    (&mut b.w_cache[..], n * stride)
                });
                gather_lanes_into(&pass, &v, &mut b.density, side, |i0, w, o| {
                    pass.gather_lanes(&v, i0, w, o)
                });
            } else {
                b.w_cached = false;
                gather_into(&pass, &v, &mut b.density);
            }
            apply_density(
                &mut self.particles,
                &b.density,
                &mut b.p_tait,
                (lanes && params.shepard_pressure).then_some((&mut b.pv, &mut b.vf)),
                params.collision,
            );
        });
        let tf = params.two_fluid.as_ref();
        let friction = tf.and_then(|t| {
            t.mutual_friction.map(|mf| {
                let cl = friction_coefficient(
                    t.rho_s,
                    mf.alpha,
                    mf.kappa,
                    mf.line_density_at(self.time),
                );
                (T::c(cl / t.rho_s), t.wall_friction)
            })
        });
        t.time("pressure", || {
            let p = &mut self.particles;
            if params.shepard_pressure || friction.is_some() {
                let pass = Pressure {
                    p_tait: &b.p_tait,
                    w0,
                    interpolate: params.shepard_pressure,
                    friction,
                };
                let v = View {
                    p,
                    nb: &self.nb,
                    kernel,
                };
                if lanes {
                    let kind32 = &b.kind32;
                    let stride = self.nb.stride;
                    let cache = b.w_cached.then_some(&b.w_cache[..]);
                    let n = lanes::width::<T>();
                    let group = |i0: usize, _: Option<&mut [T]>, o: &mut [PressureOut<T>]| {
                        let w = cache.map(|c| &c[i0 * stride..(i0 + n) * stride]);
                        pass.gather_lanes(&v, kind32, (&b.pv, &b.vf), i0, w, o)
                    };
                    gather_lanes_into(&pass, &v, &mut b.pressure, None, group);
                } else {
                    gather_into(&pass, &v, &mut b.pressure);
                }
                apply_pressure(&p.kind, &b.pressure, &mut p.p);
            } else {
                copy_fluid(&p.kind, &b.p_tait, &mut p.p);
            }
        });
        t.time("walls", || {
            let tf = params.two_fluid.as_ref();
            let pass = Walls {
                eos: self.eos,
                rest: rest_densities::<T>(params)[Kind::Wall as usize],
                normal_ghost: tf.is_some_and(|t| t.ghost_normal_only),
            };
            let v = View {
                p: &self.particles,
                nb: &self.nb,
                kernel,
            };
            gather_some_into(&pass, &v, &mut b.walls);
            apply_walls(
                &mut self.particles,
                &b.walls,
                &mut b.ghost_n,
                (&mut b.ux, &mut b.uy),
            );
        });
        let surface = tf.is_some_and(|t| t.surface_tension > 0.0);
        if surface {
            t.time("surface_stress", || {
                let pass = Colour {
                    alpha: T::c(tf.map_or(0.0, |t| t.surface_tension)),
                };
                let v = View {
                    p: &self.particles,
                    nb: &self.nb,
                    kernel,
                };
                gather_into(&pass, &v, &mut b.stress);
            });
        }
        t.time("forces", || {
            let mut pass = Forces::new(
                params,
                friction.is_some().then_some(&b.pressure[..]),
                &b.ghost_n,
                surface.then_some(&b.stress[..]),
            );
            pass.shown = Some((&b.ux[..], &b.uy[..]));
            let v = View {
                p: &self.particles,
                nb: &self.nb,
                kernel,
            };
            if lanes
                && [Kind::Normal, Kind::Superfluid]
                    .iter()
                    .any(|&k| pass.lanes_serve(k))
            {
                forces_into(&pass, &v, &b.kind32, &mut b.accel);
            } else {
                gather_into(&pass, &v, &mut b.accel);
            }
            apply_accel(
                &mut self.particles,
                &b.accel,
                params.transport_pressure > 0.0,
            );
        });
        if let (Some(vp), Some(state)) = (params.vortex.as_ref(), self.vortex.as_mut()) {
            let d = Dynamics { params: vp };
            let dt = self.dt;
            let now = self.time;
            let p = &mut self.particles;
            if d.detects_at(self.steps) {
                t.time("vortex_detect", || d.detect(p, self.steps, state));
            }
            t.time("vortex_forces", || {
                b.id_index.resize(p.len(), 0);
                for (i, &id) in p.id.iter().enumerate() {
                    b.id_index[id as usize] = i as u32;
                }
                let members = d.members(state, &b.id_index);
                let pass = SamplePass {
                    curl: vp.circulation == crate::vortex::Circulation::Vorticity,
                };
                let v = View {
                    p,
                    nb: &self.nb,
                    kernel,
                };
                b.samples.clear();
                members
                    .index
                    .par_iter()
                    .with_min_len(64)
                    .map(|&i| pass.gather(&v, i))
                    .collect_into_vec(&mut b.samples);
                d.forces(p, &members, &b.samples, state);
                // F/M spread evenly over each cluster's members, inside the force evaluation;
                // `vortex.mobility`: each vortex's members moved by its drift over the step's dt
                // (a kinematic move: their velocities, and Σ m v, are kept; zero at the setup's
                // evaluation, dt = 0)
                for (k, c) in state.clusters.iter().enumerate() {
                    let (ax, ay) = c.acceleration();
                    let (ax, ay) = (T::c(ax), T::c(ay));
                    let (ux, uy) = c.drift(vp, now);
                    let moves = ux != 0.0 || uy != 0.0;
                    let (dx, dy) = (T::c(ux * dt), T::c(uy * dt));
                    for &i in &members.index[members.offset[k]..members.offset[k + 1]] {
                        p.ax[i] += ax;
                        p.ay[i] += ay;
                        if moves {
                            p.x[i] += dx;
                            p.y[i] += dy;
                        }
                    }
                }
            });
        }
    }

    /// The vortex stage's sample (superfluid neighbours' velocity sum and count, the curl when
    /// `curl`) of the particles at internal indices `index`, as the step computes it.
    pub(crate) fn samples(&self, index: &[usize], curl: bool) -> Vec<Sample> {
        let pass = SamplePass { curl };
        let v = View {
            p: &self.particles,
            nb: &self.nb,
            kernel: &self.kernel,
        };
        index
            .par_iter()
            .with_min_len(64)
            .map(|&i| pass.gather(&v, i))
            .collect()
    }

    /// The time step from the fluid's largest speed and acceleration, and the first fluid
    /// particle (lowest index) whose state is unphysical, in one pass over the particles.
    fn scan(&self) -> (f64, Option<usize>) {
        let (vmax2, amax2, bad) = self.scan_raw(None);
        (self.params.time_step(vmax2.sqrt(), amax2.sqrt()), bad)
    }

    /// The largest |v|² and |a|² of the fluid particles (those `owned` marks, when given) and the
    /// first of them whose state is unphysical.
    pub(crate) fn scan_raw(&self, owned: Option<&[bool]>) -> (f64, f64, Option<usize>) {
        let p = &self.particles;
        let probe = Probe::of(&self.params);
        let found = (0..p.len())
            .into_par_iter()
            .with_min_len(task_grain(p.len()))
            .filter(|&i| p.kind[i].is_fluid() && owned.is_none_or(|o| o[i]))
            .map(|i| probe.particle(p, i, p.vx[i], p.vy[i]))
            .reduce(Probe::none, Probe::merge);
        Probe::result(found)
    }

    /// [`kick`] then [`CpuBackend::scan_raw`] over every fluid particle, in one pass: the same
    /// velocities and the same maxima and first bad particle.
    fn kick_scan(&mut self, half_dt: T) -> (f64, f64, Option<usize>) {
        let probe = Probe::of(&self.params);
        let p = &mut self.particles;
        let (mut vx, mut vy) = (std::mem::take(&mut p.vx), std::mem::take(&mut p.vy));
        let q = &*p;
        let found = (vx.par_iter_mut(), vy.par_iter_mut())
            .into_par_iter()
            .enumerate()
            .with_min_len(task_grain(q.len()))
            .map(|(i, (vx, vy))| {
                if !q.kind[i].is_fluid() {
                    return Probe::none();
                }
                *vx += q.ax[i] * half_dt;
                *vy += q.ay[i] * half_dt;
                probe.particle(q, i, *vx, *vy)
            })
            .reduce(Probe::none, Probe::merge);
        (p.vx, p.vy) = (vx, vy);
        Probe::result(found)
    }

    /// Stops the run on non-finite values, a fluid particle outside the domain, or a fluid speed
    /// above the sound speed (the weakly compressible model no longer holds); `bad` from
    /// [`CpuBackend::scan`].
    pub(crate) fn check(&self, bad: Option<usize>) -> Result<(), BlowUp> {
        let p = &self.particles;
        let Some(i) = bad else { return Ok(()) };
        let what = super::describe_bad(p, i, self.params.c_max);
        let mut what = what;
        if let (Some(v), Some(vp)) = (&self.vortex, &self.params.vortex) {
            let id = p.id[i];
            if let Some(c) = v.clusters.iter().find(|c| c.ids.binary_search(&id).is_ok()) {
                let (ax, ay) = c.acceleration();
                what.push_str(&format!(
                    "; it belongs to cluster {} (Γ = {:.3} κ, {} members), whose Magnus force and repulsion give each member {:.3e} cm/s²: the vortex forces grow as Γ² (lower `spin.c_omega`, or raise `vortex.xi_h` = {:.3e} cm)",
                    c.id,
                    c.gamma / vp.kappa,
                    c.ids.len(),
                    ax.hypot(ay),
                    vp.xi_h
                ));
            }
        }
        Err(BlowUp {
            step: self.steps,
            time: self.time,
            particle: p.id[i],
            what,
        })
    }

    /// Moves the wall particles for the wall motion at the current time.
    pub(crate) fn move_walls(&mut self) {
        if let WallMotion::Rotating { omega, cx, cy } = self.params.wall_motion {
            let (s, c) = (omega * self.time).sin_cos();
            let p = &mut self.particles;
            let (kind, id, origin) = (&p.kind, &p.id, &self.wall_origin);
            (
                p.x.par_iter_mut(),
                p.y.par_iter_mut(),
                p.vx.par_iter_mut(),
                p.vy.par_iter_mut(),
                p.ax.par_iter_mut(),
                p.ay.par_iter_mut(),
                kind.par_iter(),
                id.par_iter(),
            )
                .into_par_iter()
                .with_min_len(task_grain(kind.len()))
                .for_each(|(px, py, vx, vy, ax, ay, k, id)| {
                    if *k != Kind::Wall {
                        return;
                    }
                    let (x0, y0) = origin[*id as usize];
                    let (rx, ry) = (x0 - cx, y0 - cy);
                    let (x, y) = (c * rx - s * ry, s * rx + c * ry);
                    *px = T::c(cx + x);
                    *py = T::c(cy + y);
                    *vx = T::c(-omega * y);
                    *vy = T::c(omega * x);
                    *ax = T::c(-omega * omega * x);
                    *ay = T::c(-omega * omega * y);
                });
        }
    }
}

/// The normal fluid's viscosity over `dt` in `n` sub-steps of dt/n (`sph.viscous_substeps`,
/// SPEC §3): the viscous pairs of every normal particle and their Morris coefficients once
/// ([`ViscousSubstep::row`], over the step's neighbour lists, densities and ghost velocities),
/// then n times: each row's acceleration at the velocities the previous sub-step left, added
/// times dt/n to the normal particles' velocities (explicit, stable while dt/n is within the
/// viscous bounds).
fn viscous_substeps<T: Real>(b: &mut CpuBackend<T>, dt: f64, n: u32) {
    let pass = ViscousSubstep::new(&b.params, &b.buf.ghost_n);
    let p = &b.particles;
    let r = &mut b.buf.rows;
    r.index.clear();
    r.index.extend(
        (0..p.len())
            .filter(|&i| pass.gathers(p.kind[i]))
            .map(|i| i as u32),
    );
    let rows = r.index.len();
    let stride = b.nb.stride.max(1);
    r.count.resize(rows, 0);
    r.j.resize(rows * stride, 0);
    r.s.resize(rows * stride, T::zero());
    let view = View {
        p,
        nb: &b.nb,
        kernel: &b.kernel,
    };
    (
        r.count.par_iter_mut(),
        r.j.par_chunks_mut(stride),
        r.s.par_chunks_mut(stride),
        r.index.par_iter(),
    )
        .into_par_iter()
        .with_min_len(64)
        .for_each(|(c, js, ss, &i)| *c = pass.row(&view, i as usize, js, ss) as u32);
    let h = T::c(dt / f64::from(n));
    for _ in 0..n {
        let p = &b.particles;
        r.accel.clear();
        r.index
            .par_iter()
            .enumerate()
            .with_min_len(256)
            .map(|(k, &i)| {
                let c = r.count[k] as usize;
                let at = k * stride;
                pass.apply_row(p, i as usize, &r.j[at..at + c], &r.s[at..at + c])
            })
            .collect_into_vec(&mut r.accel);
        let p = &mut b.particles;
        for (&i, &(ax, ay)) in r.index.iter().zip(&r.accel) {
            p.vx[i as usize] += ax * h;
            p.vy[i as usize] += ay * h;
        }
    }
}

/// Half kick v += a dt/2 on fluid particles.
pub(crate) fn kick<T: Real>(p: &mut Particles<T>, half_dt: T) {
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

/// Half kick v += a dt/2, then drift x += (v + b dt/2) dt, on fluid particles (b the
/// transport-velocity term, zero when off), wrapped into periodic directions.
pub(crate) fn kick_drift<T: Real>(p: &mut Particles<T>, dt: T, params: &SolverParams) {
    let d = params.domain;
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
    (
        p.x.par_iter_mut(),
        p.y.par_iter_mut(),
        p.vx.par_iter_mut(),
        p.vy.par_iter_mut(),
        p.ax.par_iter(),
        p.ay.par_iter(),
        p.bx.par_iter(),
        p.by.par_iter(),
        p.kind.par_iter(),
    )
        .into_par_iter()
        .with_min_len(task_grain(p.kind.len()))
        .for_each(|(x, y, vx, vy, ax, ay, bx, by, k)| {
            if k.is_fluid() {
                *vx += *ax * half_dt;
                *vy += *ay * half_dt;
                *x += (*vx + *bx * half_dt) * dt;
                *y += (*vy + *by * half_dt) * dt;
                if d.periodic_x {
                    *x = wrap(*x, d.x0, d.width());
                }
                if d.periodic_y {
                    *y = wrap(*y, d.y0, d.height());
                }
            }
        });
}

/// Stores pass 1's density, volume and collision correction (collisions: every particle, walls
/// with a zero correction) and keeps the Tait pressures for pass 2; with `interpolant`, also
/// each particle's pⱼVⱼ and Vⱼ for the interpolant's lanes (+0 for walls).
fn apply_density<T: Real>(
    p: &mut Particles<T>,
    out: &[DensityOut<T>],
    p_tait: &mut Vec<T>,
    interpolant: Option<(&mut Vec<T>, &mut Vec<T>)>,
    collision: bool,
) {
    let n = out.len();
    p_tait.resize(n, T::zero());
    let kind = &p.kind;
    let apply = |(rho, vol, vx, vy, pt, o, k): (
        &mut T,
        &mut T,
        &mut T,
        &mut T,
        &mut T,
        &DensityOut<T>,
        &Kind,
    )| {
        if collision {
            *vx += o.dvx;
            *vy += o.dvy;
        }
        if k.is_fluid() {
            *rho = o.rho;
            *vol = o.vol;
            *pt = o.p_tait;
        }
    };
    let zip = (
        p.rho.par_iter_mut(),
        p.vol.par_iter_mut(),
        p.vx.par_iter_mut(),
        p.vy.par_iter_mut(),
        p_tait.par_iter_mut(),
        out.par_iter(),
        kind.par_iter(),
    );
    match interpolant {
        Some((pv, vf)) => {
            pv.resize(n, T::zero());
            vf.resize(n, T::zero());
            (zip.into_par_iter(), pv.par_iter_mut(), vf.par_iter_mut())
                .into_par_iter()
                .with_min_len(task_grain(n))
                .for_each(|(a, pv, vf)| {
                    let (o, k) = (a.5, *a.6);
                    apply(a);
                    // the interpolant's term at W = 1 (exact: pⱼVⱼ and Vⱼ as the term forms them)
                    (*pv, *vf) = if k.is_fluid() {
                        pressure_interpolant_term(o.p_tait, o.vol, T::one())
                    } else {
                        (T::zero(), T::zero())
                    };
                });
        }
        None => zip
            .into_par_iter()
            .with_min_len(task_grain(n))
            .for_each(apply),
    }
}

/// Stores pass 2's pressures of fluid particles.
fn apply_pressure<T: Real>(kind: &[Kind], out: &[PressureOut<T>], dst: &mut [T]) {
    dst.par_iter_mut()
        .with_min_len(task_grain(kind.len()))
        .zip(out.par_iter())
        .zip(kind.par_iter())
        .for_each(|((d, o), k)| {
            if k.is_fluid() {
                *d = o.p;
            }
        });
}

/// `dst[i] = src[i]` for fluid particles.
fn copy_fluid<T: Real>(kind: &[Kind], src: &[T], dst: &mut [T]) {
    dst.par_iter_mut()
        .with_min_len(task_grain(kind.len()))
        .zip(src.par_iter())
        .zip(kind.par_iter())
        .for_each(|((d, s), k)| {
            if k.is_fluid() {
                *d = *s;
            }
        });
}

/// Stores pass 3's ghost state of the wall particles, and the velocity every particle shows its
/// neighbours in pass 5 (`Forces::shown`: the ghost velocity of a wall, a fluid particle's own).
fn apply_walls<T: Real>(
    p: &mut Particles<T>,
    out: &[WallOut<T>],
    ghost_n: &mut Vec<(T, T)>,
    (ux, uy): (&mut Vec<T>, &mut Vec<T>),
) {
    let n = out.len();
    ghost_n.resize(n, (T::zero(), T::zero()));
    ux.resize(n, T::zero());
    uy.resize(n, T::zero());
    (
        p.p.par_iter_mut(),
        p.rho.par_iter_mut(),
        p.vol.par_iter_mut(),
        p.gx.par_iter_mut(),
        p.gy.par_iter_mut(),
        ghost_n.par_iter_mut(),
        ux.par_iter_mut(),
        uy.par_iter_mut(),
        out.par_iter(),
        p.kind.par_iter(),
        p.vx.par_iter(),
        p.vy.par_iter(),
    )
        .into_par_iter()
        .with_min_len(task_grain(p.kind.len()))
        .for_each(|(pw, rho, vol, gx, gy, gn, ux, uy, o, k, vx, vy)| {
            if *k == Kind::Wall {
                (*pw, *rho, *vol, *gx, *gy) = (o.p, o.rho, o.vol, o.gx, o.gy);
                *gn = (o.gnx, o.gny);
                (*ux, *uy) = (o.gx, o.gy);
            } else {
                (*ux, *uy) = (*vx, *vy);
            }
        });
}

/// Stores pass 5's accelerations of fluid particles and, with the transport velocity on, b.
fn apply_accel<T: Real>(p: &mut Particles<T>, out: &[Accel<T>], transport: bool) {
    (
        p.ax.par_iter_mut(),
        p.ay.par_iter_mut(),
        p.bx.par_iter_mut(),
        p.by.par_iter_mut(),
        out.par_iter(),
        p.kind.par_iter(),
    )
        .into_par_iter()
        .with_min_len(task_grain(p.kind.len()))
        .for_each(|(ax, ay, bx, by, o, k)| {
            if transport {
                (*bx, *by) = (o.bx, o.by);
            }
            if k.is_fluid() {
                (*ax, *ay) = (o.ax, o.ay);
            }
        });
}

/// The mutual friction of a state alone at coefficient `cl` (the superfluid's action and the
/// normal fluid's reaction), added to `p.ax`/`p.ay` of fluid particles, through the same passes
/// as a step: for tests and analysis.
pub fn mutual_friction<T: Real>(
    cl: f64,
    params: &SolverParams,
    nb: &Neighbours<T>,
    p: &mut Particles<T>,
) {
    let tf = params
        .two_fluid
        .as_ref()
        .expect("mutual friction needs the two-fluid model");
    let kernel = CubicSpline::<T>::new(params.h);
    let pass = Pressure {
        p_tait: &p.p,
        w0: kernel.w(T::zero()),
        interpolate: false,
        friction: Some((T::c(cl / tf.rho_s), tf.wall_friction)),
    };
    let mut b = Buffers::default();
    gather_into(
        &pass,
        &View {
            p,
            nb,
            kernel: &kernel,
        },
        &mut b.pressure,
    );
    let mut forces = Forces::new(params, Some(&b.pressure), &[], None);
    forces.base = false;
    forces.rotational = None;
    forces.thermomechanical = None;
    forces.transport = None;
    gather_into(
        &forces,
        &View {
            p,
            nb,
            kernel: &kernel,
        },
        &mut b.accel,
    );
    for (i, a) in b.accel.iter().enumerate() {
        if p.kind[i].is_fluid() {
            p.ax[i] += a.ax;
            p.ay[i] += a.ay;
        }
    }
}

impl<T: Real> Backend for CpuBackend<T> {
    fn name(&self) -> String {
        format!("cpu-rayon {}", T::NAME)
    }

    fn simd(&self) -> &'static str {
        if self.params.simd && lanes::available::<T>() {
            if lanes::evex() {
                "avx2+avx512vl"
            } else {
                "avx2"
            }
        } else {
            "off"
        }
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
            kick_drift(&mut self.particles, T::c(dt), &self.params);
        });
        self.time += dt;
        self.steps += 1;
        self.move_walls();
        if self.steps.is_multiple_of(self.params.resort_every) {
            let t0 = std::time::Instant::now();
            self.resort();
            *self.timers.stages.entry("neighbours").or_default() += t0.elapsed();
        }
        self.evaluate();
        // the closing half kick and the scan for the next step's bound and for blow-ups in one
        // pass over the state (charged to "check"); with viscous sub-steps, the kick, the
        // sub-steps, then the scan
        let substeps = self.params.viscous_substeps;
        if substeps > 1 {
            kick(&mut self.particles, half);
            let t0 = std::time::Instant::now();
            viscous_substeps(self, dt, substeps);
            *self.timers.stages.entry("viscous_substeps").or_default() += t0.elapsed();
        }
        let t0 = std::time::Instant::now();
        let (vmax2, amax2, bad) = if substeps > 1 {
            self.scan_raw(None)
        } else {
            self.kick_scan(half)
        };
        *self.timers.stages.entry("check").or_default() += t0.elapsed();
        self.check(bad)?;
        self.dt = self.params.time_step(vmax2.sqrt(), amax2.sqrt());
        Ok(())
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot::from_particles(&self.particles)
    }

    fn state_hash(&self) -> String {
        super::state_hash(&self.particles)
    }

    fn timers(&self) -> &StageTimers {
        &self.timers
    }

    fn precision(&self) -> &'static str {
        T::NAME
    }

    fn encode_state(&self) -> Vec<u8> {
        let mut out = self.particles.encode();
        if let Some(v) = &self.vortex {
            out.extend_from_slice(&v.encode());
        }
        out
    }

    fn vortices(&self) -> Option<&VortexState> {
        self.vortex.as_ref()
    }
}
