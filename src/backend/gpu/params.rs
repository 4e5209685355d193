//! The uniform every solver pass reads (`Params` in `shaders/sph/common.wgsl`, field for field,
//! checked by a naga test), and how a scene's `SolverParams` fill it.

use crate::sph::grid::Grid;
use crate::sph::kernel::CubicSpline;
use crate::sph::params::{SolverParams, WallMotion};
use crate::sph::passes::rest_densities;
use crate::sph::state::Kind;

pub const F_PX: u32 = 1;
pub const F_PY: u32 = 2;
pub const F_COLLIDE: u32 = 4;
pub const F_SHEPARD: u32 = 8;
pub const F_RIEMANN: u32 = 16;
pub const F_FRICTION: u32 = 32;
pub const F_FRIC_WALLS: u32 = 64;
pub const F_NORMAL_GHOST: u32 = 128;
pub const F_ROT: u32 = 256;
pub const F_THERMO: u32 = 512;
pub const F_TRANSPORT: u32 = 1024;
pub const F_VISC_ALL: u32 = 2048;
pub const F_VISC_SPECIES: u32 = 4096;
pub const F_ROTATING: u32 = 8192;
pub const F_SURFACE: u32 = 16384;
pub const F_VISC_SPLIT: u32 = 32768;

/// Mirror of the WGSL `Params` (all 4-byte members, so no padding between them).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n: u32,
    pub ncx: u32,
    pub ncy: u32,
    pub flags: u32,
    pub x0: f32,
    pub y0: f32,
    pub inv_cw: f32,
    pub inv_ch: f32,
    pub lx: f32,
    pub ly: f32,
    pub inv_h: f32,
    pub sigma: f32,
    pub support2: f32,
    pub w0: f32,
    pub p0: f32,
    pub pb: f32,
    pub rest0: f32,
    pub rest1: f32,
    pub rest2: f32,
    pub collide2: f32,
    pub restitution: f32,
    pub cl_s: f32,
    pub c0: f32,
    pub c1: f32,
    pub c2: f32,
    pub dp: f32,
    pub tiny: f32,
    pub interface_p: f32,
    pub eta_sum: f32,
    pub nu: f32,
    pub share: f32,
    pub eps: f32,
    pub p_t: f32,
    pub rot_coef: f32,
    pub spin: f32,
    pub thermo_g: f32,
    pub thermo_ss: f32,
    pub thermo_sn: f32,
    pub dt: f32,
    pub half_dt: f32,
    pub rot_s: f32,
    pub rot_c: f32,
    pub omega: f32,
    pub rcx: f32,
    pub rcy: f32,
    pub c_max2: f32,
    pub margin: f32,
    pub x1: f32,
    pub y1: f32,
    /// Slots of each particle's neighbour list (grid.wgsl `list`).
    pub list_width: u32,
    /// The Hu–Adams surface-stress coefficient α (dyn/cm), when surface tension is on.
    pub alpha: f32,
    /// Slots of the neighbour list in each of its buffers (shaders/sph/lists.wgsl).
    pub part_slots: u32,
    /// dt/n of the viscous sub-steps (`sph.viscous_substeps` = n; 0 with one step).
    pub sub_dt: f32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
}

/// Cells a neighbour within 2h can be away (`REACH` in shaders/sph/cells.wgsl).
pub const REACH: u32 = 2;

/// The cell grid of the device's neighbour search: cells of at least 2h / REACH (a hair more, so
/// that a position rounded in f32 never puts a neighbour within 2h a cell farther away).
pub fn grid(params: &SolverParams) -> Grid {
    Grid::new(params.domain, 2.0 * params.h / REACH as f64 * (1.0 + 1e-4))
}

/// Slots of a neighbour list: 2.5 times the neighbours within 2h at the rest spacing, so that only
/// a fluid compressed far beyond its rest density fills it (the host then stops the run).
pub fn list_width(params: &SolverParams) -> u32 {
    let support = 2.0 * params.h / params.dp;
    (2.5 * std::f64::consts::PI * support * support).ceil() as u32 + 8
}

impl Params {
    /// The constant part for a scene (time-dependent members are set by [`Params::at`]).
    pub fn new(params: &SolverParams, n: usize, grid: &Grid) -> Params {
        let d = params.domain;
        let tf = params.two_fluid.as_ref();
        let rest = rest_densities::<f64>(params);
        let speed = match tf {
            Some(t) => t.sound_speed,
            None => [params.c0; 3],
        };
        let mut flags = 0;
        let mut set = |on: bool, f: u32| {
            if on {
                flags |= f
            }
        };
        set(d.periodic_x, F_PX);
        set(d.periodic_y, F_PY);
        set(params.collision, F_COLLIDE);
        set(params.shepard_pressure, F_SHEPARD);
        set(params.riemann, F_RIEMANN);
        set(tf.is_some_and(|t| t.mutual_friction.is_some()), F_FRICTION);
        set(tf.is_some_and(|t| t.wall_friction), F_FRIC_WALLS);
        set(tf.is_some_and(|t| t.ghost_normal_only), F_NORMAL_GHOST);
        set(tf.is_some_and(|t| t.rotational.is_some()), F_ROT);
        set(tf.is_some_and(|t| t.thermomechanical.is_some()), F_THERMO);
        set(params.transport_pressure > 0.0, F_TRANSPORT);
        set(tf.is_some_and(|t| t.surface_tension > 0.0), F_SURFACE);
        let all_pairs = tf.is_none_or(|t| t.viscosity_all_pairs);
        set(params.nu > 0.0 && all_pairs, F_VISC_ALL);
        set(params.nu > 0.0 && !all_pairs, F_VISC_SPECIES);
        set(params.nu > 0.0 && params.viscous_substeps > 1, F_VISC_SPLIT);
        let (omega, rcx, rcy) = match params.wall_motion {
            WallMotion::Rotating { omega, cx, cy } => {
                set(true, F_ROTATING);
                (omega, cx, cy)
            }
            WallMotion::Fixed => (0.0, 0.0, 0.0),
        };
        let eta = rest[Kind::Normal as usize] * params.nu;
        let dc = params.collision_distance * params.dp;
        let f = |v: f64| v as f32;
        Params {
            n: n as u32,
            ncx: grid.ncx,
            ncy: grid.ncy,
            flags,
            x0: f(d.x0),
            y0: f(d.y0),
            inv_cw: f(grid.ncx as f64 / d.width()),
            inv_ch: f(grid.ncy as f64 / d.height()),
            lx: f(d.width()),
            ly: f(d.height()),
            inv_h: f(1.0 / params.h),
            sigma: f(10.0 / (7.0 * std::f64::consts::PI * params.h * params.h)),
            support2: f(4.0 * params.h * params.h),
            w0: CubicSpline::<f32>::new(params.h).w(0.0),
            p0: f(params.p0()),
            pb: f(params.pb),
            rest0: f(rest[0]),
            rest1: f(rest[1]),
            rest2: f(rest[2]),
            collide2: (dc as f32) * (dc as f32),
            restitution: f(params.restitution),
            cl_s: 0.0,
            c0: f(speed[0]),
            c1: f(speed[1]),
            c2: f(speed[2]),
            dp: f(params.dp),
            tiny: f(1e-9 * params.dp),
            interface_p: f(tf.map_or(0.0, |t| t.interface_pressure)),
            eta_sum: (eta as f32) + (eta as f32),
            nu: f(params.nu),
            share: f(tf.map_or(1.0, |t| t.rho_n / (t.rho_s + t.rho_n))),
            eps: f(0.01 * params.h * params.h),
            p_t: f(params.transport_pressure),
            rot_coef: f(tf.and_then(|t| t.rotational).unwrap_or(0.0)),
            spin: f(tf.map_or(0.0, |t| t.spin)),
            thermo_g: f(tf.and_then(|t| t.thermomechanical).map_or(0.0, |t| t.0)),
            thermo_ss: f(tf.and_then(|t| t.thermomechanical).map_or(0.0, |t| t.1)),
            thermo_sn: tf
                .and_then(|t| t.thermomechanical.map(|(_, s)| -f(s * (t.rho_s / t.rho_n))))
                .unwrap_or(0.0),
            dt: 0.0,
            half_dt: 0.0,
            rot_s: 0.0,
            rot_c: 1.0,
            omega: f(omega),
            rcx: f(rcx),
            rcy: f(rcy),
            c_max2: (params.c_max * params.c_max) as f32,
            margin: f(2.0 * params.h),
            x1: f(d.x1),
            y1: f(d.y1),
            list_width: list_width(params),
            alpha: f(tf.map_or(0.0, |t| t.surface_tension)),
            part_slots: u32::MAX,
            sub_dt: 0.0,
            pad0: 0,
            pad1: 0,
            pad2: 0,
        }
    }

    /// The members that change with the step: its time step `dt` (the drift) and the time `t`
    /// after it (the rotating wall's angle and the mutual friction's line density L(t)).
    pub fn at(mut self, params: &SolverParams, dt: f64, t: f64) -> Params {
        self.dt = dt as f32;
        self.half_dt = (0.5 * dt) as f32;
        if params.viscous_substeps > 1 {
            self.sub_dt = (dt / f64::from(params.viscous_substeps)) as f32;
        }
        if let WallMotion::Rotating { omega, .. } = params.wall_motion {
            let (s, c) = (omega * t).sin_cos();
            self.rot_s = s as f32;
            self.rot_c = c as f32;
        }
        if let Some(t2) = params.two_fluid.as_ref() {
            if let Some(mf) = t2.mutual_friction {
                let cl = crate::sph::terms::mutual_friction_tsuzuki2021::friction_coefficient(
                    t2.rho_s,
                    mf.alpha,
                    mf.kappa,
                    mf.line_density_at(t),
                );
                self.cl_s = (cl / t2.rho_s) as f32;
            }
        }
        self
    }
}
