// The neighbour cells of a gathering pass (appended after common.wgsl to the passes that declare
// `starts`, the first particle of each cell in cell order).

// Particle index ranges of the three cells of row cy + oy around column cx: (lo0, hi0, lo1, hi1),
// the second one empty unless the row wraps a periodic side. Cells of a row are contiguous in
// row-major order, so the 3 × 3 block is three ranges, not nine.
fn row_ranges(c: vec2<i32>, oy: i32) -> vec4<u32> {
    let ncx = i32(P.ncx);
    let ncy = i32(P.ncy);
    var ny = c.y + oy;
    if (ny < 0 || ny >= ncy) {
        if (!on(F_PY)) {
            return vec4<u32>(0u, 0u, 0u, 0u);
        }
        ny = (ny + ncy) % ncy;
    }
    let row = u32(ny * ncx);
    var a = c.x - 1;
    var b = c.x + 1;
    var wrap = vec2<u32>(0u, 0u);
    if (on(F_PX) && ncx >= 3) {
        if (a < 0) {
            // the row's last cell, then cells 0..b
            wrap = vec2<u32>(starts[row + u32(ncx - 1)], starts[row + u32(ncx)]);
            a = 0;
        } else if (b >= ncx) {
            // cells a..ncx−1, then cell 0
            wrap = vec2<u32>(starts[row], starts[row + 1u]);
            b = ncx - 1;
        }
    } else {
        a = max(a, 0);
        b = min(b, ncx - 1);
    }
    return vec4<u32>(starts[row + u32(a)], starts[row + u32(b) + 1u], wrap.x, wrap.y);
}
