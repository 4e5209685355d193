// Pass 4 (only with surface tension), src/sph/passes/colour.rs: the Hu–Adams colour gradient of
// each fluid particle over its unlike fluid neighbours and the surface stress it gives
// (src/sph/terms/surface_tension_hu_adams2006.rs).

@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> nbr0: array<u32>;
@group(0) @binding(4) var<storage, read> nbr1: array<u32>;
@group(0) @binding(5) var<storage, read> nbr2: array<u32>;
@group(0) @binding(6) var<storage, read> nbr3: array<u32>;
@group(0) @binding(7) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> stress: array<vec4<f32>>;

@compute @workgroup_size(64)
fn colour(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    let ki = attr[i].y;
    if (ki == WALL) {
        stress[i] = vec4<f32>(0.0);
        return;
    }
    let xi = pv[i];
    let di = dens[i];
    let vol_i = di.y;
    let rho_i = di.x;
    var nx = 0.0;
    var ny = 0.0;
    let listed = neighbour(0u, i);
    for (var k = 1u; k <= listed; k++) {
        let j = neighbour(k, i);
        let kj = attr[j].y;
        if (kj == WALL || kj == ki) {
            continue;
        }
        let d = separation(xi.xy, pv[j].xy);
        let f = grad_factor(sqrt(d.x * d.x + d.y * d.y));
        let dj = dens[j];
        let s = (vol_i * vol_i + dj.y * dj.y) * rho_i / (rho_i + dj.x) * f;
        nx += s * d.x;
        ny += s * d.y;
    }
    let gx = nx / vol_i;
    let gy = ny / vol_i;
    let m = sqrt(gx * gx + gy * gy);
    if (m <= 0.0) {
        stress[i] = vec4<f32>(0.0);
        return;
    }
    stress[i] = vec4<f32>(P.alpha * (0.5 * m - gx * gx / m), -P.alpha * gx * gy / m, P.alpha * (0.5 * m - gy * gy / m), 0.0);
}
