// The neighbour cells of the list pass (appended after common.wgsl to grid.wgsl, which declares
// `starts`, the first particle of each cell in cell order). Cells are at least h wide, so the
// neighbours within 2h of a particle lie in the 5 × 5 block of cells around its own (REACH = 2):
// about 30 % fewer candidates than the 3 × 3 block of 2h cells.

const REACH: i32 = 2;

// Particle index ranges of the 2 REACH + 1 cells of row cy + oy around column cx: (lo0, hi0, lo1,
// hi1), the second one empty unless the row wraps a periodic side. Cells of a row are contiguous
// in row-major order, so the block is one or two ranges a row.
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
    var a = c.x - REACH;
    var b = c.x + REACH;
    var wrap = vec2<u32>(0u, 0u);
    if (on(F_PX)) {
        if (a < 0) {
            // cells ncx + a … ncx − 1 of the row, then 0 … b
            wrap = vec2<u32>(starts[row + u32(ncx + a)], starts[row + u32(ncx)]);
            a = 0;
        } else if (b >= ncx) {
            // cells a … ncx − 1, then 0 … b − ncx
            wrap = vec2<u32>(starts[row], starts[row + u32(b - ncx) + 1u]);
            b = ncx - 1;
        }
    } else {
        a = max(a, 0);
        b = min(b, ncx - 1);
    }
    return vec4<u32>(starts[row + u32(a)], starts[row + u32(b) + 1u], wrap.x, wrap.y);
}
