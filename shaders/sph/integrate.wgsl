// The integrator of src/backend/cpu.rs on the device: velocity Verlet's kicks and drift, the
// rotating wall's prescribed motion, the collision correction of pass 1, and the scan that gives
// the next time step and the first unphysical particle.

@group(0) @binding(1) var<storage, read_write> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> acc: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read> origin: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read> dv: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> pres: array<f32>;
// max v² (f32 bits), max a² (f32 bits), n − (first bad index) (0: none), unused
@group(0) @binding(8) var<storage, read_write> reduce: array<atomic<u32>, 4>;

fn wrap(v: f32, lo: f32, len: f32) -> f32 {
    if (v < lo) {
        return v + len;
    }
    if (v >= lo + len) {
        return v - len;
    }
    return v;
}

// Half kick v += a dt/2, then drift x += (v + b dt/2) dt, on fluid particles.
@compute @workgroup_size(64)
fn kick_drift(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n || attr[i].y == WALL) {
        return;
    }
    var s = pv[i];
    let a = acc[i];
    s.z += a.x * P.half_dt;
    s.w += a.y * P.half_dt;
    s.x += (s.z + a.z * P.half_dt) * P.dt;
    s.y += (s.w + a.w * P.half_dt) * P.dt;
    if (on(F_PX)) {
        s.x = wrap(s.x, P.x0, P.lx);
    }
    if (on(F_PY)) {
        s.y = wrap(s.y, P.y0, P.ly);
    }
    pv[i] = s;
}

// The rotating wall at the step's time: rot_s, rot_c = sin, cos of Ω t (from the host, in f64).
@compute @workgroup_size(64)
fn move_walls(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n || attr[i].y != WALL || !on(F_ROTATING)) {
        return;
    }
    let o = origin[attr[i].z];
    let x = P.rot_c * o.x - P.rot_s * o.y;
    let y = P.rot_s * o.x + P.rot_c * o.y;
    pv[i] = vec4<f32>(P.rcx + x, P.rcy + y, -P.omega * y, P.omega * x);
    let w2 = P.omega * P.omega;
    acc[i] = vec4<f32>(-w2 * x, -w2 * y, acc[i].zw);
}

// Pass 1's collision correction, added once every particle's has been gathered.
@compute @workgroup_size(64)
fn apply_collisions(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    let d = dv[i];
    pv[i] = vec4<f32>(pv[i].xy, pv[i].z + d.x, pv[i].w + d.y);
}

// Half kick v += a dt/2 on fluid particles.
@compute @workgroup_size(64)
fn kick(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n || attr[i].y == WALL) {
        return;
    }
    let a = acc[i];
    pv[i] = vec4<f32>(pv[i].xy, pv[i].z + a.x * P.half_dt, pv[i].w + a.y * P.half_dt);
}

fn finite(v: f32) -> bool {
    return (bitcast<u32>(v) & 0x7f800000u) != 0x7f800000u;
}

var<workgroup> wg_v: atomic<u32>;
var<workgroup> wg_a: atomic<u32>;
var<workgroup> wg_bad: atomic<u32>;

// max |v|², max |a|² over fluid particles and the lowest index of an unphysical one: non-finite
// values, outside a closed side by more than 2h, or faster than the sound speed. Maxima of
// non-negative floats are maxima of their bits, so the result does not depend on the order.
@compute @workgroup_size(64)
fn scan(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    if (li == 0u) {
        atomicStore(&wg_v, 0u);
        atomicStore(&wg_a, 0u);
        atomicStore(&wg_bad, 0u);
    }
    workgroupBarrier();
    let i = index_of(gid, groups);
    if (i < P.n && attr[i].y != WALL) {
        let s = pv[i];
        let a = acc[i];
        let v2 = s.z * s.z + s.w * s.w;
        let a2 = a.x * a.x + a.y * a.y;
        atomicMax(&wg_v, bitcast<u32>(v2));
        atomicMax(&wg_a, bitcast<u32>(a2));
        let d = dens[i];
        var bad = !(finite(s.x) && finite(s.y) && finite(s.z) && finite(s.w) && finite(d.x) && finite(pres[i]) && finite(a.x) && finite(a.y));
        if (!on(F_PX) && (s.x < P.x0 - P.margin || s.x > P.x1 + P.margin)) {
            bad = true;
        }
        if (!on(F_PY) && (s.y < P.y0 - P.margin || s.y > P.y1 + P.margin)) {
            bad = true;
        }
        if (v2 > P.c_max2) {
            bad = true;
        }
        if (bad) {
            atomicMax(&wg_bad, P.n - i);
        }
    }
    workgroupBarrier();
    if (li == 0u) {
        atomicMax(&reduce[0], atomicLoad(&wg_v));
        atomicMax(&reduce[1], atomicLoad(&wg_a));
        atomicMax(&reduce[2], atomicLoad(&wg_bad));
    }
}
