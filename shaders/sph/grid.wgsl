// The neighbour cells and lists on the device (src/sph/grid.rs bins the same way on the CPU): the
// cell of each particle with u32 atomic counts per cell, (scan.wgsl: their exclusive prefix sum), a
// scatter, particles in id order within each cell, (reorder.wgsl: the particle arrays into cell
// order), then each particle's list of neighbours within 2h, in cell order, which every gathering
// pass reads, slot-major so that neighbouring invocations touch neighbouring words: slot 0 of
// particle i holds its count, slot k its k-th neighbour (k = 1 … W, W = `list_width`), split over
// four buffers by slot (`set_neighbour`, lists.wgsl). A run is deterministic: the order within a
// cell is the id order.

@group(0) @binding(1) var<storage, read> pv: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> attr: array<vec4<u32>>;
@group(0) @binding(3) var<storage, read_write> counts: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> fill: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read> starts: array<u32>;
@group(0) @binding(6) var<storage, read_write> sorted: array<u32>;
@group(0) @binding(7) var<storage, read_write> nbr0: array<u32>;
@group(0) @binding(8) var<storage, read_write> nbr1: array<u32>;
@group(0) @binding(9) var<storage, read_write> nbr2: array<u32>;
@group(0) @binding(10) var<storage, read_write> nbr3: array<u32>;
// [3]: the largest neighbour count of the step, for the host's overflow check
@group(0) @binding(11) var<storage, read_write> reduce: array<atomic<u32>, 4>;

// Slot k of particle i (see lists.wgsl for the layout).
fn set_neighbour(k: u32, i: u32, v: u32) {
    let part = k / P.part_slots;
    let at = (k - part * P.part_slots) * P.n + i;
    if (part == 0u) {
        nbr0[at] = v;
    } else if (part == 1u) {
        nbr1[at] = v;
    } else if (part == 2u) {
        nbr2[at] = v;
    } else {
        nbr3[at] = v;
    }
}

fn key_of(i: u32) -> u32 {
    let c = cell_xy(pv[i].xy);
    return u32(c.y) * P.ncx + u32(c.x);
}

@compute @workgroup_size(64)
fn bin(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    atomicAdd(&counts[key_of(i)], 1u);
}

@compute @workgroup_size(64)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = index_of(gid, groups);
    if (i >= P.n) {
        return;
    }
    let key = key_of(i);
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

var<workgroup> wg_most: atomic<u32>;

// The neighbours within 2h of each particle (after the reorder: indices are cell order), and the
// largest count (one atomic per work group).
@compute @workgroup_size(64)
fn list(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    if (li == 0u) {
        atomicStore(&wg_most, 0u);
    }
    workgroupBarrier();
    let i = index_of(gid, groups);
    if (i < P.n) {
        let xi = pv[i].xy;
        let c = cell_xy(xi);
        var count = 0u;
        for (var oy = -REACH; oy <= REACH; oy++) {
            let rg = row_ranges(c, oy);
            for (var part = 0u; part < 2u; part++) {
                let lo = select(rg.x, rg.z, part == 1u);
                let end = select(rg.y, rg.w, part == 1u);
                for (var j = lo; j < end; j++) {
                    if (j == i) {
                        continue;
                    }
                    let d = separation(xi, pv[j].xy);
                    if (d.x * d.x + d.y * d.y >= P.support2) {
                        continue;
                    }
                    count++;
                    if (count <= P.list_width) {
                        set_neighbour(count, i, j);
                    }
                }
            }
        }
        set_neighbour(0u, i, min(count, P.list_width));
        atomicMax(&wg_most, count);
    }
    workgroupBarrier();
    if (li == 0u) {
        atomicMax(&reduce[3], atomicLoad(&wg_most));
    }
}
