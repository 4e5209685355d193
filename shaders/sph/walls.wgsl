// Pass 3, src/sph/passes/walls.rs: the ghost state of each wall particle from its fluid neighbours
// (Adami, Hu & Adams 2012; src/sph/terms/walls_adami2012.rs): pressure extrapolated with the
// wall's acceleration, the density it gives, the no-slip ghost velocity 2v_w − ṽ, and a ghost
// velocity from the normal fluid alone.

@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read> nbr0: array<u32>;
@group(0) @binding(5) var<storage, read> nbr1: array<u32>;
@group(0) @binding(6) var<storage, read> nbr2: array<u32>;
@group(0) @binding(7) var<storage, read> nbr3: array<u32>;
@group(0) @binding(8) var<storage, read_write> dens: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> pres: array<f32>;
// (gx, gy, gnx, gny): wall entries of the buffer whose fluid entries hold the friction
@group(0) @binding(10) var<storage, read_write> aux: array<vec4<f32>>;

@compute @workgroup_size(64)
fn walls(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    let ai = attr[i];
    if (ai.y != WALL) {
        return;
    }
    let xi = pv[i];
    // Σw, Σv w, Σp w, Σρ (xw − xf) w over fluid neighbours; Σw, Σv w over normal ones
    var sw = 0.0;
    var sv = vec2<f32>(0.0, 0.0);
    var sp = 0.0;
    var sr = vec2<f32>(0.0, 0.0);
    var nw = 0.0;
    var nv = vec2<f32>(0.0, 0.0);
    let normal_ghost = on(F_NORMAL_GHOST);
    let listed = neighbour(0u, i);
    for (var k = 1u; k <= listed; k++) {
        let j = neighbour(k, i);
        let kj = attr[j].y;
        if (kj == WALL) {
            continue;
        }
        let xj = pv[j];
        let d = separation(xi.xy, xj.xy);
        let r2 = d.x * d.x + d.y * d.y;
        let w = kernel_w(sqrt(r2));
        let rho = dens[j].x;
        sw += w;
        sv += vec2<f32>(xj.z * w, xj.w * w);
        sp += pres[j] * w;
        sr += vec2<f32>(rho * d.x * w, rho * d.y * w);
        if (normal_ghost && kj == NORMAL) {
            nw += w;
            nv += vec2<f32>(xj.z * w, xj.w * w);
        }
    }
    let vw = xi.zw;
    let aw = acc[i].xy;
    var pw = P.pb;
    var g = vw;
    if (sw > 0.0) {
        pw = (sp - (aw.x * sr.x + aw.y * sr.y)) / sw;
        g = vec2<f32>(2.0 * vw.x - sv.x / sw, 2.0 * vw.y - sv.y / sw);
    }
    var gn = g;
    if (normal_ghost) {
        gn = vw;
        if (nw > 0.0) {
            gn = vec2<f32>(2.0 * vw.x - nv.x / nw, 2.0 * vw.y - nv.y / nw);
        }
    }
    let rho = tait_density_rest(pw, P.rest2);
    pres[i] = pw;
    dens[i] = vec4<f32>(rho, bitcast<f32>(ai.x) / rho, 0.0, 0.0);
    aux[i] = vec4<f32>(g, gn);
}
