// The vortex stage's gather on the device, src/vortex/sample.rs: for each member of a cluster (the
// host's list of particle ids, in cluster order), its state and the sum and number of its
// superfluid neighbours' velocities within 2h (Eq. 20's inner mean), and the SPH curl of the
// velocity (Eq. 17's reading of Γ). Only these records cross the bus each step.

struct Member {
    x: f32,
    y: f32,
    vx: f32,
    vy: f32,
    mass: f32,
    rho: f32,
    svx: f32,
    svy: f32,
    count: f32,
    curl: f32,
    pad0: f32,
    pad1: f32,
}

@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> nbr0: array<u32>;
@group(0) @binding(4) var<storage, read> nbr1: array<u32>;
@group(0) @binding(5) var<storage, read> nbr2: array<u32>;
@group(0) @binding(6) var<storage, read> nbr3: array<u32>;
@group(0) @binding(7) var<storage, read> dens: array<vec4<f32>>;
// [0] the member count, then the members' particle ids
@group(0) @binding(8) var<storage, read> members: array<u32>;
@group(0) @binding(9) var<storage, read_write> id_index: array<u32>;
@group(0) @binding(10) var<storage, read_write> out: array<Member>;

// Particle id → index in the current (cell) order.
@compute @workgroup_size(64)
fn index_ids(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = index_of(gid, groups);
    if (k >= P.n) {
        return;
    }
    id_index[attr[k].z] = k;
}

@compute @workgroup_size(64)
fn sample(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let m = index_of(gid, groups);
    if (m >= members[0]) {
        return;
    }
    let i = id_index[members[m + 1u]];
    let xi = pv[i];
    var sv = vec2<f32>(0.0, 0.0);
    var count = 0.0;
    var curl = 0.0;
    let listed = neighbour(0u, i);
    for (var k = 1u; k <= listed; k++) {
        let j = neighbour(k, i);
        let xj = pv[j];
        let d = separation(xi.xy, xj.xy);
        let r2 = d.x * d.x + d.y * d.y;
        if (attr[j].y == SUPERFLUID) {
            sv += xj.zw;
            count += 1.0;
        }
        // ∂x vy − ∂y vx with ∇ᵢWᵢⱼ = f (rᵢ − rⱼ)
        let f = grad_factor(sqrt(r2)) * dens[j].y;
        curl += f * ((xj.w - xi.w) * d.x - (xj.z - xi.z) * d.y);
    }
    let di = dens[i];
    out[m] = Member(xi.x, xi.y, xi.z, xi.w, bitcast<f32>(attr[i].x), di.x, sv.x, sv.y, count, curl, 0.0, 0.0);
}
