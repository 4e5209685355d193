// A frame's splat inputs from the solver's own buffers (src/backend/gpu/frames.rs mirrors
// `Frame`): one record (x, y, r in pixels, value) per particle, written at the particle's id, so
// that shaders/splat.wgsl draws it exactly as it draws the host's snapshot (in id order), and the
// state never leaves the device. The host path is src/render/frame.rs; the values are those of
// `device::SplatValue`.
//
// stats[0]: the largest disc radius (bits of a non-negative f32, so u32 order is float order);
// stats[1], stats[2]: the smallest and largest value over fluid particles, as order-preserving
// keys of their bits.

struct Frame {
    n: u32,
    mode: u32,        // 0 species, 1 speed, 2 spin, 3 pressure, 4 circulation, 5 slots
    sentinel: f32,    // the value of walls in continuous fields
    radius_factor: f32,
    ox: f32,          // the view's top-left corner (cm)
    oy: f32,
    inv_cpp: f32,     // pixels per cm
    spin: f32,
}

struct Splat {
    x: f32,
    y: f32,
    r: f32,
    value: f32,
}

const NORMAL: u32 = 0u;
const SUPERFLUID: u32 = 1u;
const WALL: u32 = 2u;
const PI: f32 = 3.14159265358979;

@group(0) @binding(0) var<uniform> F: Frame;
@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> pres: array<f32>;
@group(0) @binding(5) var<storage, read> slots: array<u32>;
@group(0) @binding(6) var<storage, read_write> out: array<Splat>;
@group(0) @binding(7) var<storage, read_write> stats: array<atomic<u32>, 4>;

// u32 keys in the order of the floats they encode.
fn order_key(f: f32) -> u32 {
    let b = bitcast<u32>(f);
    if ((b & 0x80000000u) != 0u) {
        return ~b;
    }
    return b | 0x80000000u;
}

// The group's share of `stats`, reduced in work-group memory first so that the device-wide
// atomics see one update a group, not one a particle.
var<workgroup> local: array<atomic<u32>, 3>;

@compute @workgroup_size(64)
fn particles(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    if (lid == 0u) {
        atomicStore(&local[0], 0u);
        atomicStore(&local[1], 0xFFFFFFFFu);
        atomicStore(&local[2], 0u);
    }
    workgroupBarrier();
    let i = gid.y * groups.x * 64u + gid.x;
    if (i < F.n) {
        splat_one(i);
    }
    workgroupBarrier();
    if (lid == 0u) {
        atomicMax(&stats[0], atomicLoad(&local[0]));
        atomicMin(&stats[1], atomicLoad(&local[1]));
        atomicMax(&stats[2], atomicLoad(&local[2]));
    }
}

fn splat_one(i: u32) {
    let p = pv[i];
    let a = attr[i];
    let kind = a.y;
    let mass = bitcast<f32>(a.x);
    let rho = dens[i].x;
    var value = 0.0;
    switch F.mode {
        case 0u: {
            value = f32(kind);
        }
        case 1u: {
            value = sqrt(p.z * p.z + p.w * p.w);
        }
        case 2u: {
            value = select(F.spin, 0.0, kind == SUPERFLUID);
        }
        case 3u: {
            value = pres[i];
        }
        case 4u: {
            value = select(0.0, 2.0 * F.spin * mass / rho, kind == NORMAL);
        }
        default: {
            value = select(select(0.0, 1.0, kind == WALL), f32(slots[a.z]), kind == NORMAL);
        }
    }
    if (kind == WALL && (F.mode >= 1u && F.mode <= 3u)) {
        value = F.sentinel;
    }
    let r = F.radius_factor * sqrt(mass / rho / PI) * F.inv_cpp;
    out[a.z] = Splat((p.x - F.ox) * F.inv_cpp, (F.oy - p.y) * F.inv_cpp, r, value);
    atomicMax(&local[0], bitcast<u32>(max(r, 0.0)));
    if (kind != WALL) {
        atomicMin(&local[1], order_key(value));
        atomicMax(&local[2], order_key(value));
    }
}
