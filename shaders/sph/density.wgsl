// Pass 1, src/sph/passes/density.rs: ρᵢ = mᵢ (W(0) + Σⱼ Wᵢⱼ), the volume, the Tait pressure, and the
// pair-collision correction (src/sph/terms/collision_shakibaeinia2012.rs) from the same pairs.

@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> nbr0: array<u32>;
@group(0) @binding(4) var<storage, read> nbr1: array<u32>;
@group(0) @binding(5) var<storage, read> nbr2: array<u32>;
@group(0) @binding(6) var<storage, read> nbr3: array<u32>;
@group(0) @binding(7) var<storage, read_write> dens: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> dv: array<vec2<f32>>;

fn collision_dv(dvx: f32, dvy: f32, dx: f32, dy: f32, r2: f32, e: f32, ratio: f32) -> vec2<f32> {
    let approach = -(dvx * dx + dvy * dy);
    if (approach <= 0.0 || r2 <= 0.0) {
        return vec2<f32>(0.0, 0.0);
    }
    let s = -(1.0 + e) * ratio * approach / r2;
    return vec2<f32>(-s * dx, -s * dy);
}

@compute @workgroup_size(64)
fn density(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    let ai = attr[i];
    if (ai.y == WALL) {
        dv[i] = vec2<f32>(0.0, 0.0);
        return;
    }
    let xi = pv[i];
    let mi = bitcast<f32>(ai.x);
    var wsum = 0.0;
    var s = vec2<f32>(0.0, 0.0);
    let listed = neighbour(0u, i);
    for (var k = 1u; k <= listed; k++) {
        let j = neighbour(k, i);
        let xj = pv[j];
        let d = separation(xi.xy, xj.xy);
        let r2 = d.x * d.x + d.y * d.y;
        let r = sqrt(r2);
        wsum += kernel_w(r);
        if (on(F_COLLIDE)) {
            let rr = r * r;
            if (rr < P.collide2) {
                let aj = attr[j];
                let mj = bitcast<f32>(aj.x);
                let ratio = select(mj / (mi + mj), 1.0, aj.y == WALL);
                s += collision_dv(xi.z - xj.z, xi.w - xj.w, d.x, d.y, rr, P.restitution, ratio);
            }
        }
    }
    let rho = mi * (P.w0 + wsum);
    dens[i] = vec4<f32>(rho, mi / rho, tait_pressure_rest(rho, rest_of(ai.y)), 0.0);
    dv[i] = s;
}
