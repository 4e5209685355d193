// F/M of each cluster (from the host, one per member in cluster order) added to its members'
// accelerations inside the force evaluation, before the kick and the time-step scan, and the
// members moved by the cluster's drift under `vortex.mobility` over the step's dt (zero unless
// set; src/backend/cpu.rs does the same after its force pass).

@group(0) @binding(1) var<storage, read> members: array<u32>;
@group(0) @binding(2) var<storage, read> id_index: array<u32>;
// (ax, ay, drift x, drift y)
@group(0) @binding(3) var<storage, read> vacc: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> acc: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> pv: array<vec4<f32>>;

@compute @workgroup_size(64)
fn apply(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let m = index_of(gid, groups);
    if (m >= members[0]) {
        return;
    }
    let i = id_index[members[m + 1u]];
    let a = acc[i];
    let f = vacc[m];
    acc[i] = vec4<f32>(a.x + f.x, a.y + f.y, a.z, a.w);
    if (f.z != 0.0 || f.w != 0.0) {
        let s = pv[i];
        pv[i] = vec4<f32>(s.x + f.z * P.dt, s.y + f.w * P.dt, s.z, s.w);
    }
}
