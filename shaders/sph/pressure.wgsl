// Pass 2, src/sph/passes/pressure.rs: the Shepard-like interpolant of the Tait pressure over fluid
// neighbours (Imoto, Tsuzuki & Nishiura 2019), and the superfluid's mutual friction with the share
// of its reaction each normal neighbour gathers in pass 5
// (src/sph/terms/mutual_friction_tsuzuki2021.rs).

@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> nbr0: array<u32>;
@group(0) @binding(4) var<storage, read> nbr1: array<u32>;
@group(0) @binding(5) var<storage, read> nbr2: array<u32>;
@group(0) @binding(6) var<storage, read> nbr3: array<u32>;
@group(0) @binding(7) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> pres: array<f32>;
// the superfluid's friction and reaction share (fluid entries of the buffer the walls pass fills
// with ghost velocities)
@group(0) @binding(9) var<storage, read_write> aux: array<vec4<f32>>;

@compute @workgroup_size(64)
fn pressure(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    let ai = attr[i];
    if (ai.y == WALL) {
        return;
    }
    let di = dens[i];
    let interpolate = on(F_SHEPARD);
    let friction = on(F_FRICTION) && ai.y == SUPERFLUID;
    if (!interpolate && !friction) {
        pres[i] = di.z;
        aux[i] = vec4<f32>(0.0);
        return;
    }
    let walls = on(F_FRIC_WALLS);
    let xi = pv[i];
    var num = di.z * di.y * P.w0;
    var den = di.y * P.w0;
    var s = vec2<f32>(0.0, 0.0);
    var sw = 0.0;
    let listed = neighbour(0u, i);
    for (var k = 1u; k <= listed; k++) {
        let j = neighbour(k, i);
        let xj = pv[j];
        let d = separation(xi.xy, xj.xy);
        let r2 = d.x * d.x + d.y * d.y;
        let w = kernel_w(sqrt(r2));
        let kj = attr[j].y;
        if (interpolate && kj != WALL) {
            let dj = dens[j];
            num += dj.z * dj.y * w;
            den += dj.y * w;
        }
        if (friction) {
            let wc = select(0.0, w, kj == NORMAL || (walls && kj == WALL));
            s += vec2<f32>(wc * (xi.z - xj.z), wc * (xi.w - xj.w));
            sw += wc;
        }
    }
    var out = vec4<f32>(0.0);
    if (friction && sw > 0.0) {
        let f = vec2<f32>(P.cl_s * s.x / sw, P.cl_s * s.y / sw);
        let mi = bitcast<f32>(ai.x);
        out = vec4<f32>(-f.x, -f.y, f.x * mi / sw, f.y * mi / sw);
    }
    pres[i] = select(di.z, num / den, interpolate);
    aux[i] = out;
}
