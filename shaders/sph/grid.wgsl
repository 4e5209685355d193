// The neighbour cells on the device (src/sph/grid.rs bins the same way on the CPU): the cell of
// each particle, u32 atomic counts per cell, (scan.wgsl: their exclusive prefix sum), a scatter,
// particles in id order within each cell, and the reorder of the particle arrays into cell order,
// so that every pass reads cell c's particles at starts[c]..starts[c + 1] and a run is
// deterministic.

@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read_write> keys: array<u32>;
@group(0) @binding(4) var<storage, read_write> counts: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read_write> fill: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read> starts: array<u32>;
@group(0) @binding(7) var<storage, read_write> sorted: array<u32>;

@compute @workgroup_size(64)
fn bin(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    let c = cell_xy(pv[i].xy);
    let key = u32(c.y) * P.ncx + u32(c.x);
    keys[i] = key;
    atomicAdd(&counts[key], 1u);
}

@compute @workgroup_size(64)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    let key = keys[i];
    sorted[starts[key] + atomicAdd(&fill[key], 1u)] = i;
}

// One invocation per cell: insertion sort of its slots by particle id (a cell holds a few tens).
@compute @workgroup_size(64)
fn sort_cells(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let c = index_of(gid, groups);
    if (c >= P.ncx * P.ncy) {
        return;
    }
    let lo = starts[c];
    let hi = starts[c + 1u];
    for (var a = lo + 1u; a < hi; a++) {
        let v = sorted[a];
        let id = attr[v].z;
        var b = a;
        while (b > lo && attr[sorted[b - 1u]].z > id) {
            sorted[b] = sorted[b - 1u];
            b--;
        }
        sorted[b] = v;
    }
}
