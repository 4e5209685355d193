// What the host's detection reads at a detection step (src/vortex/mod.rs `Dynamics::detect`): the
// normal particles' ids, positions and masses, compacted through an atomic counter. Their order
// depends on the atomics, so the host sorts them by id (as the detection does anyway); only
// these records cross the bus, not the whole state.

@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
// [0] the count of records written
@group(0) @binding(3) var<storage, read_write> count: array<atomic<u32>, 4>;
// (id bits, x, y, mass)
@group(0) @binding(4) var<storage, read_write> out: array<vec4<f32>>;

@compute @workgroup_size(64)
fn gather_normals(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = index_of(gid, groups);
    if (k >= P.n) {
        return;
    }
    let a = attr[k];
    if (a.y != NORMAL) {
        return;
    }
    let slot = atomicAdd(&count[0], 1u);
    let p = pv[k];
    out[slot] = vec4<f32>(bitcast<f32>(a.z), p.x, p.y, bitcast<f32>(a.x));
}
