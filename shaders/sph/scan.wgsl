// Exclusive prefix sum of u32 in place, by levels: each 256-wide work group scans 1024 values
// (four a thread, then a Hillis–Steele scan of the thread totals in shared memory) and writes its
// total to `sums`; the host scans `sums` the same way, and `add` adds each group's offset back.
// No loop runs longer than four iterations or eight steps.

struct Level {
    n: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

@group(0) @binding(0) var<uniform> L: Level;
@group(0) @binding(1) var<storage, read_write> data: array<u32>;
@group(0) @binding(2) var<storage, read_write> sums: array<u32>;

var<workgroup> part: array<u32, 256>;

@compute @workgroup_size(256)
fn scan_block(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) li: u32, @builtin(num_workgroups) groups: vec3<u32>) {
    let block = wid.y * groups.x + wid.x;
    let base = block * 1024u + li * 4u;
    var v = array<u32, 4>(0u, 0u, 0u, 0u);
    var total = 0u;
    for (var k = 0u; k < 4u; k++) {
        if (base + k < L.n) {
            v[k] = data[base + k];
        }
        total += v[k];
    }
    part[li] = total;
    workgroupBarrier();
    for (var off = 1u; off < 256u; off *= 2u) {
        var add = 0u;
        if (li >= off) {
            add = part[li - off];
        }
        workgroupBarrier();
        part[li] += add;
        workgroupBarrier();
    }
    var run = part[li] - total;
    for (var k = 0u; k < 4u; k++) {
        if (base + k < L.n) {
            data[base + k] = run;
        }
        run += v[k];
    }
    if (li == 255u && block * 1024u < L.n) {
        sums[block] = part[255];
    }
}

@compute @workgroup_size(256)
fn add(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) li: u32, @builtin(num_workgroups) groups: vec3<u32>) {
    let block = wid.y * groups.x + wid.x;
    let base = block * 1024u + li * 4u;
    if (block * 1024u >= L.n) {
        return;
    }
    let off = sums[block];
    for (var k = 0u; k < 4u; k++) {
        if (base + k < L.n) {
            data[base + k] += off;
        }
    }
}
