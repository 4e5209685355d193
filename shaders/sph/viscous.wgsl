// The normal fluid's viscosity in n sub-steps of each step (`sph.viscous_substeps` = n > 1),
// src/backend/cpu.rs `viscous_substeps`: the force pass leaves the viscosity out (F_VISC_SPLIT),
// and after the closing half kick each sub-step takes every normal particle's viscous
// acceleration at the velocities the previous sub-step left (`viscous_rates`, over the step's
// neighbour lists, densities and wall ghost velocities), then adds it times dt/n
// (`viscous_kick`). The coefficients are common.wgsl's, the force pass's own.

@group(0) @binding(1) var<storage, read_write> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read> nbr0: array<u32>;
@group(0) @binding(4) var<storage, read> nbr1: array<u32>;
@group(0) @binding(5) var<storage, read> nbr2: array<u32>;
@group(0) @binding(6) var<storage, read> nbr3: array<u32>;
@group(0) @binding(7) var<storage, read> dens: array<vec4<f32>>;
// a wall's ghost velocities (gx, gy, gnx, gny)
@group(0) @binding(8) var<storage, read> aux: array<vec4<f32>>;
// each normal particle's viscous acceleration of this sub-step
@group(0) @binding(9) var<storage, read_write> vsub: array<vec2<f32>>;

@compute @workgroup_size(64)
fn viscous_rates(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    // only normal particles' entries are written, and `viscous_kick` reads only those
    if (i >= P.n || attr[i].y != NORMAL) {
        return;
    }
    let species = on(F_VISC_SPECIES);
    let xi = pv[i];
    let vi = xi.zw;
    let rho_i = dens[i].x;
    let rho_hat_i = select(rho_i, rho_i * P.share, species);
    var av = vec2<f32>(0.0, 0.0);
    let listed = neighbour(0u, i);
    for (var k = 1u; k <= listed; k++) {
        let j = neighbour(k, i);
        let xj = pv[j];
        let d = separation(xi.xy, xj.xy);
        let r = sqrt(d.x * d.x + d.y * d.y);
        let aj = attr[j];
        let kj = aj.y;
        let s = viscous_coefficient(species, rho_i, rho_hat_i, kj, dens[j].x, bitcast<f32>(aj.x), grad_factor(r), r);
        let u = viscous_shown(species, kj, xj.zw, aux[j]);
        av += vec2<f32>(s * (vi.x - u.x), s * (vi.y - u.y));
    }
    vsub[i] = av;
}

@compute @workgroup_size(64)
fn viscous_kick(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n || attr[i].y != NORMAL) {
        return;
    }
    let a = vsub[i];
    let s = pv[i];
    pv[i] = vec4<f32>(s.xy, s.z + a.x * P.sub_dt, s.w + a.y * P.sub_dt);
}
