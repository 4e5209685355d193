// Particle splatting for offscreen frames (src/render/splat.rs mirrors these structs).
//
// Pass `splat`: every particle claims the pixels whose centres lie inside its disc; a pixel keeps
// the particle nearest to it relative to the disc radius (ties: the lower index), through an
// atomic max on a packed key, so the result does not depend on execution order.
// Pass `count`: pixels per particle (for densities that integrate exactly to the particle value).
// Pass `shade`: a pixel's colour (categorical palette or colour map) or its density value.

struct Params {
    width: u32,
    height: u32,
    n: u32,
    mode: u32,          // 0 categorical, 1 colour map, 2 density
    vmin: f32,
    vmax: f32,
    background: u32,    // packed RGBA8
    tiles_per_side: u32,
    pixel_area: f32,
    groups_x: u32,      // workgroups along x in the particle dispatch
    pixel_groups_x: u32,
    wall: u32,          // packed RGBA8 of wall particles in colour-map mode
}

struct Particle {
    x: f32,      // pixel units, x to the right
    y: f32,      // pixel units, y down
    r: f32,      // disc radius (px)
    value: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> particles: array<Particle>;
@group(0) @binding(2) var<storage, read_write> keys: array<atomic<u32>>;
@group(0) @binding(3) var<storage, read_write> counts: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> out: array<u32>;
@group(0) @binding(5) var<storage, read> lut: array<u32, 256>;

const TILE: i32 = 32;

@compute @workgroup_size(64)
fn splat(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = (wid.y * params.groups_x + wid.x) * 64u + lid.x;
    if (i >= params.n) {
        return;
    }
    let p = particles[i];
    let r = max(p.r, 1e-6);
    let tile = i32(wid.z);
    let tps = i32(params.tiles_per_side);
    // The disc's pixel box, and this invocation's 32×32 tile of it.
    let bx0 = i32(floor(p.x - r));
    let by0 = i32(floor(p.y - r));
    let x0 = bx0 + (tile % tps) * TILE;
    let y0 = by0 + (tile / tps) * TILE;
    let bx1 = i32(floor(p.x + r));
    let by1 = i32(floor(p.y + r));
    // The pixel holding the centre is always claimed, so that no particle goes unseen.
    let cx = i32(floor(p.x));
    let cy = i32(floor(p.y));
    let r2 = r * r;
    for (var y = y0; y < min(y0 + TILE, by1 + 1); y++) {
        if (y < 0 || y >= i32(params.height)) {
            continue;
        }
        for (var x = x0; x < min(x0 + TILE, bx1 + 1); x++) {
            if (x < 0 || x >= i32(params.width)) {
                continue;
            }
            let dx = f32(x) + 0.5 - p.x;
            let dy = f32(y) + 0.5 - p.y;
            let d2 = dx * dx + dy * dy;
            if (d2 < r2 || (x == cx && y == cy)) {
                let q = u32(min(d2 / r2, 1.0) * 254.0);
                let key = ((255u - q) << 24u) | (0xFFFFFFu - i);
                atomicMax(&keys[u32(y) * params.width + u32(x)], key);
            }
        }
    }
}

fn pixel_index(wid: vec3<u32>, lid: vec3<u32>) -> u32 {
    return (wid.y * params.pixel_groups_x + wid.x) * 256u + lid.x;
}

@compute @workgroup_size(256)
fn count(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let k = pixel_index(wid, lid);
    if (k >= params.width * params.height) {
        return;
    }
    let key = atomicLoad(&keys[k]);
    if (key != 0u) {
        atomicAdd(&counts[0xFFFFFFu - (key & 0xFFFFFFu)], 1u);
    }
}

@compute @workgroup_size(256)
fn shade(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let k = pixel_index(wid, lid);
    if (k >= params.width * params.height) {
        return;
    }
    let key = atomicLoad(&keys[k]);
    if (key == 0u) {
        if (params.mode == 2u) {
            out[k] = bitcast<u32>(0.0);
        } else {
            out[k] = params.background;
        }
        return;
    }
    let idx = 0xFFFFFFu - (key & 0xFFFFFFu);
    let v = particles[idx].value;
    if (params.mode == 0u) {
        out[k] = lut[min(u32(max(v, 0.0)), 255u)];
    } else if (params.mode == 1u) {
        if (v < -1e38) {
            out[k] = params.wall;
            return;
        }
        let t = clamp((v - params.vmin) / max(params.vmax - params.vmin, 1e-30), 0.0, 1.0);
        out[k] = lut[u32(t * 255.0 + 0.5)];
    } else {
        let c = max(f32(atomicLoad(&counts[idx])), 1.0);
        out[k] = bitcast<u32>(v / (c * params.pixel_area));
    }
}
