// The particle arrays into cell order (grid.wgsl's `sorted`: new index k holds old particle
// sorted[k]), written to a second set that the host copies back.

@group(0) @binding(1) var<storage, read> sorted: array<u32>;
@group(0) @binding(2) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(5) var<storage, read_write> pv_out: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> acc_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> attr_out: array<vec4<u32>>;

@compute @workgroup_size(64)
fn reorder(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = index_of(gid, groups);
    if (k >= P.n) {
        return;
    }
    let old = sorted[k];
    pv_out[k] = pv[old];
    acc_out[k] = acc[old];
    attr_out[k] = attr[old];
}
