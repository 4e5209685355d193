// Shared by every solver pass (prepended to each pass's file): the parameters, the cubic-spline
// kernel (src/sph/kernel.rs), the pair terms of src/sph/terms/ and the neighbour cells. Mirrors:
// `Params` is src/backend/gpu/params.rs (checked by a naga test).

struct Params {
    n: u32,
    ncx: u32,
    ncy: u32,
    flags: u32,
    x0: f32,
    y0: f32,
    inv_cw: f32,
    inv_ch: f32,
    lx: f32,
    ly: f32,
    inv_h: f32,
    sigma: f32,
    support2: f32,
    w0: f32,
    p0: f32,
    pb: f32,
    rest0: f32,
    rest1: f32,
    rest2: f32,
    collide2: f32,
    restitution: f32,
    cl_s: f32,
    c0: f32,
    c1: f32,
    c2: f32,
    dp: f32,
    tiny: f32,
    interface_p: f32,
    eta_sum: f32,
    nu: f32,
    share: f32,
    eps: f32,
    p_t: f32,
    rot_coef: f32,
    spin: f32,
    thermo_g: f32,
    thermo_ss: f32,
    thermo_sn: f32,
    dt: f32,
    half_dt: f32,
    rot_s: f32,
    rot_c: f32,
    omega: f32,
    rcx: f32,
    rcy: f32,
    c_max2: f32,
    margin: f32,
    x1: f32,
    y1: f32,
    list_width: u32,
    alpha: f32,
    part_slots: u32,
    // dt/n of the viscous sub-steps (`sph.viscous_substeps` = n), then padding to 16 bytes
    sub_dt: f32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

const NORMAL: u32 = 0u;
const SUPERFLUID: u32 = 1u;
const WALL: u32 = 2u;

const F_PX: u32 = 1u;
const F_PY: u32 = 2u;
const F_COLLIDE: u32 = 4u;
const F_SHEPARD: u32 = 8u;
const F_RIEMANN: u32 = 16u;
const F_FRICTION: u32 = 32u;
const F_FRIC_WALLS: u32 = 64u;
const F_NORMAL_GHOST: u32 = 128u;
const F_ROT: u32 = 256u;
const F_THERMO: u32 = 512u;
const F_TRANSPORT: u32 = 1024u;
const F_VISC_ALL: u32 = 2048u;
const F_VISC_SPECIES: u32 = 4096u;
const F_ROTATING: u32 = 8192u;
const F_SURFACE: u32 = 16384u;
const F_VISC_SPLIT: u32 = 32768u;

@group(0) @binding(0) var<uniform> P: Params;

fn on(flag: u32) -> bool {
    return (P.flags & flag) != 0u;
}

// The item of this invocation: dispatches of 64-wide work groups are two-dimensional past
// 65 535 groups.
fn index_of(gid: vec3<u32>, groups: vec3<u32>) -> u32 {
    return gid.y * groups.x * 64u + gid.x;
}

// W(r), src/sph/kernel.rs `w`, in the same order of operations.
fn kernel_w(r: f32) -> f32 {
    let q = r * P.inv_h;
    let a = max(2.0 - q, 0.0);
    let b = max(1.0 - q, 0.0);
    return P.sigma * 0.25 * (a * a * a - 4.0 * b * b * b);
}

// ∇W = grad_factor · (xi − xj), src/sph/kernel.rs `grad_factor`.
fn grad_factor(r: f32) -> f32 {
    let q = r * P.inv_h;
    let a = max(2.0 - q, 0.0);
    let b = max(1.0 - q, 0.0);
    let num = 12.0 * b * b - 3.0 * a * a;
    return P.sigma * 0.25 * P.inv_h * P.inv_h * num / max(q, 1e-12);
}

fn rest_of(k: u32) -> f32 {
    return select(select(P.rest2, P.rest1, k == SUPERFLUID), P.rest0, k == NORMAL);
}

fn speed_of(k: u32) -> f32 {
    return select(select(P.c2, P.c1, k == SUPERFLUID), P.c0, k == NORMAL);
}

// src/sph/terms/tait.rs
fn tait_pressure_rest(rho: f32, rest: f32) -> f32 {
    let r = rho / rest;
    let r2 = r * r;
    return P.p0 * (r2 * r2 * r2 * r) - P.p0 + P.pb;
}

fn tait_density_rest(p: f32, rest: f32) -> f32 {
    let arg = max((p - P.pb) / P.p0 + 1.0, 1e-21);
    return max(rest * pow(arg, 1.0 / 7.0), 1e-3 * rest);
}

// The cell of a position (row-major), clamped to the grid as src/sph/grid.rs `cell_of` does.
fn cell_xy(x: vec2<f32>) -> vec2<i32> {
    let c = floor(vec2<f32>((x.x - P.x0) * P.inv_cw, (x.y - P.y0) * P.inv_ch));
    let cx = i32(clamp(c.x, 0.0, f32(P.ncx - 1u)));
    let cy = i32(clamp(c.y, 0.0, f32(P.ncy - 1u)));
    return vec2<i32>(cx, cy);
}

fn min_image(d: f32, l: f32, periodic: bool) -> f32 {
    if (!periodic) {
        return d;
    }
    if (d > 0.5 * l) {
        return d - l;
    }
    if (d < -0.5 * l) {
        return d + l;
    }
    return d;
}

// xi − xj with the minimum image.
fn separation(xi: vec2<f32>, xj: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(min_image(xi.x - xj.x, P.lx, on(F_PX)), min_image(xi.y - xj.y, P.ly, on(F_PY)));
}

// The Morris coefficient s of normal particle i's viscous pair with j, the acceleration being
// s (vi − u) with u from `viscous_shown` (src/sph/passes/forces.rs `viscous_pair` and
// `morris_acceleration`): over all pairs with the η sum, or (`species`) the normal fluid's own
// pairs with species densities, a wall at the full density and no superfluid pair.
fn viscous_coefficient(species: bool, rho_i: f32, rho_hat_i: f32, kj: u32, rho_j: f32, m_j: f32, fr: f32, r: f32) -> f32 {
    var es = P.eta_sum;
    var ri = rho_i;
    var rj = rho_j;
    if (species) {
        let wall = kj == WALL;
        let rjh = rho_j * P.share;
        es = select(select(P.nu * (rho_hat_i + rjh), (P.nu + P.nu) * rho_j, wall), 0.0, kj == SUPERFLUID);
        ri = select(rho_hat_i, rho_j, wall);
        rj = select(rjh, rho_j, wall);
    }
    let rr = r * r;
    return m_j * es / (ri * rj) * fr * rr / (rr + P.eps);
}

// The velocity j shows in the viscous sum: a fluid particle's own, a wall's ghost velocity
// (gx, gy), or its normal-only one (gnx, gny) in the species' viscosity; `g` is j's aux entry.
fn viscous_shown(species: bool, kj: u32, v_own: vec2<f32>, g: vec4<f32>) -> vec2<f32> {
    if (kj != WALL) {
        return v_own;
    }
    return select(g.xy, g.zw, species);
}
