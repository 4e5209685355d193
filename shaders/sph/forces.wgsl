// Pass 5, src/sph/passes/forces.rs: every acceleration of a fluid particle in one sum over its
// neighbours, each term in its own accumulator, added in the CPU pass's order: pressure (Hu & Adams
// 2006, or the Riemann solver of Zhang, Hu & Adams 2017 for pairs closer than dp) with the
// interface pressure; Morris viscosity (all pairs, or the normal fluid's own pairs; in sub-steps
// after the kick, viscous.wgsl, with `sph.viscous_substeps` > 1); the transport velocity; the
// rotational force; the thermomechanical force; the mutual-friction reaction.

@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> nbr0: array<u32>;
@group(0) @binding(4) var<storage, read> nbr1: array<u32>;
@group(0) @binding(5) var<storage, read> nbr2: array<u32>;
@group(0) @binding(6) var<storage, read> nbr3: array<u32>;
@group(0) @binding(7) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> pres: array<f32>;
// a wall's ghost velocities (gx, gy, gnx, gny); a fluid particle's friction (fax, fay, share)
@group(0) @binding(9) var<storage, read> aux: array<vec4<f32>>;
// the Hu–Adams surface stress (sxx, sxy, syy, 0) of pass 4, when surface tension is on
@group(0) @binding(10) var<storage, read> stress: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> acc: array<vec4<f32>>;

// src/sph/terms/riemann_zhang2017.rs
fn riemann_pressure(rho_i: f32, p_i: f32, vi: vec2<f32>, rho_j: f32, p_j: f32, vj: vec2<f32>, d: vec2<f32>, r: f32, c: f32) -> f32 {
    let ex = d.x / r;
    let ey = d.y / r;
    let ul = -(ex * vi.x + ey * vi.y);
    let ur = -(ex * vj.x + ey * vj.y);
    let zl = rho_i * c;
    let zr = rho_j * c;
    let beta = min(3.0 * max((ul - ur) / c, 0.0), 1.0);
    return (zl * p_j + zr * p_i + zl * zr * (ul - ur) * beta) / (zl + zr);
}

@compute @workgroup_size(64)
fn forces(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    let ai = attr[i];
    let ki = ai.y;
    let transport = on(F_TRANSPORT);
    if (ki == WALL) {
        if (transport) {
            acc[i] = vec4<f32>(acc[i].xy, 0.0, 0.0);
        }
        return;
    }
    let normal = ki == NORMAL;
    let species = on(F_VISC_SPECIES);
    // with the viscous sub-steps (F_VISC_SPLIT) the viscosity is viscous.wgsl's, after the kick
    let visc = normal && (on(F_VISC_ALL) || species) && !on(F_VISC_SPLIT);
    let rot = normal && on(F_ROT);
    let reaction = normal && on(F_FRICTION);
    let thermo = on(F_THERMO);
    let xi = pv[i];
    let vi = xi.zw;
    let di = dens[i];
    let rho_i = di.x;
    let vol_i = di.y;
    let p_i = pres[i];
    let m_i = bitcast<f32>(ai.x);
    let rho_hat_i = select(rho_i, rho_i * P.share, species);
    let has_interface = P.interface_p > 0.0;
    var f = vec2<f32>(0.0, 0.0);
    var av = vec2<f32>(0.0, 0.0);
    var tb = vec2<f32>(0.0, 0.0);
    var cu = vec2<f32>(0.0, 0.0);
    var tt = vec2<f32>(0.0, 0.0);
    var sf = vec2<f32>(0.0, 0.0);
    var gr = vec2<f32>(0.0, 0.0);
    let surface = on(F_SURFACE);
    let si = stress[i];
    let listed = neighbour(0u, i);
    for (var k = 1u; k <= listed; k++) {
        let j = neighbour(k, i);
        let xj = pv[j];
        let d = separation(xi.xy, xj.xy);
        let r2 = d.x * d.x + d.y * d.y;
        let r = sqrt(r2);
        let fr = grad_factor(r);
        let aj = attr[j];
        let kj = aj.y;
        let dj = dens[j];
        let rho_j = dj.x;
        let vol_j = dj.y;
        let p_j = pres[j];
        let m_j = bitcast<f32>(aj.x);
        let wall = kj == WALL;
        let gj = aux[j];
        let vj = select(xj.zw, gj.xy, wall);
        var pt = 0.0;
        if (on(F_RIEMANN) && r < P.dp && r > P.tiny) {
            let cs = 0.5 * (speed_of(ki) + speed_of(kj));
            pt = riemann_pressure(rho_i, p_i, vi, rho_j, p_j, vj, d, r, cs);
        } else {
            pt = (rho_j * p_i + rho_i * p_j) / (rho_i + rho_j);
        }
        if (has_interface) {
            pt += select(0.0, P.interface_p, kj != ki && !wall);
        }
        let sp = -(vol_i * vol_i + vol_j * vol_j) * pt * fr;
        f += vec2<f32>(sp * d.x, sp * d.y);
        if (transport) {
            let st = -(vol_i * vol_i + vol_j * vol_j) * P.p_t * fr;
            tb += vec2<f32>(st * d.x, st * d.y);
        }
        if (visc) {
            let s = viscous_coefficient(species, rho_i, rho_hat_i, kj, rho_j, m_j, fr, r);
            let u = viscous_shown(species, kj, xj.zw, gj);
            av += vec2<f32>(s * (vi.x - u.x), s * (vi.y - u.y));
        }
        if (rot) {
            let spin_j = select(P.spin, 0.0, kj == SUPERFLUID);
            let s = vol_j * fr * (P.spin + spin_j);
            cu += vec2<f32>(s * d.y, -s * d.x);
        }
        if (thermo) {
            let s = vol_j * (-P.thermo_g * d.x) * fr;
            tt += vec2<f32>(s * d.x, s * d.y);
        }
        if (surface && !wall) {
            // src/sph/terms/surface_tension_hu_adams2006.rs `surface_force_pair`
            let sj = stress[j];
            let a2 = vol_i * vol_i;
            let b2 = vol_j * vol_j;
            let sxx = a2 * si.x + b2 * sj.x;
            let sxy = a2 * si.y + b2 * sj.y;
            let syy = a2 * si.z + b2 * sj.z;
            let gx = fr * d.x;
            let gy = fr * d.y;
            sf += vec2<f32>(sxx * gx + sxy * gy, sxy * gx + syy * gy);
        }
        if (reaction) {
            let w = select(0.0, kernel_w(r), kj == SUPERFLUID);
            gr += vec2<f32>(gj.z * w, gj.w * w);
        }
    }
    var a = vec2<f32>(f.x / m_i + av.x, f.y / m_i + av.y);
    if (on(F_ROT)) {
        a += vec2<f32>(P.rot_coef * cu.x, P.rot_coef * cu.y);
    }
    if (thermo) {
        let s = select(P.thermo_sn, P.thermo_ss, ki == SUPERFLUID);
        a += vec2<f32>(s * tt.x, s * tt.y);
    }
    if (surface) {
        a += vec2<f32>(sf.x / m_i, sf.y / m_i);
    }
    if (on(F_FRICTION)) {
        var rx = vec2<f32>(0.0, 0.0);
        if (reaction) {
            rx = vec2<f32>(gr.x / m_i, gr.y / m_i);
        }
        let own = aux[i];
        a += vec2<f32>(rx.x + own.x, rx.y + own.y);
    }
    var b = acc[i].zw;
    if (transport) {
        b = vec2<f32>(tb.x / m_i, tb.y / m_i);
    }
    acc[i] = vec4<f32>(a, b);
}
