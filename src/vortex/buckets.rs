//! A uniform bucket grid over a set of points' bounding box (counting sort by bucket, points in
//! index order within a bucket), for the nearest-site search of the detection's Voronoi regions
//! and the contour reading's point interpolation.

/// Points binned into square buckets of side `cell` from the box's lower-left corner.
pub struct Buckets {
    pub cell: f64,
    pub x0: f64,
    pub y0: f64,
    pub nx: i64,
    pub ny: i64,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Buckets {
    /// Bins the `n` points `at(k)`; `cell` chooses the bucket side from the bounding box
    /// (x0, y0, x1, y1), which is all zeros without points.
    pub fn new(
        n: usize,
        at: impl Fn(usize) -> (f64, f64),
        cell: impl FnOnce((f64, f64, f64, f64)) -> f64,
    ) -> Self {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for k in 0..n {
            let (x, y) = at(k);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        if n == 0 {
            (x0, y0, x1, y1) = (0.0, 0.0, 0.0, 0.0);
        }
        let cell = cell((x0, y0, x1, y1));
        let nx = ((x1 - x0) / cell).floor() as i64 + 1;
        let ny = ((y1 - y0) / cell).floor() as i64 + 1;
        let bucket = |k: usize| {
            let (x, y) = at(k);
            let bx = (((x - x0) / cell).floor() as i64).clamp(0, nx - 1);
            let by = (((y - y0) / cell).floor() as i64).clamp(0, ny - 1);
            (by * nx + bx) as usize
        };
        let mut start = vec![0u32; (nx * ny) as usize + 1];
        for k in 0..n {
            start[bucket(k) + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; n];
        for k in 0..n {
            let b = bucket(k);
            items[fill[b] as usize] = k as u32;
            fill[b] += 1;
        }
        Buckets {
            cell,
            x0,
            y0,
            nx,
            ny,
            start,
            items,
        }
    }

    /// The bucket (column, row) a point falls in, unclamped (outside the grid for a point
    /// outside the box).
    pub fn of(&self, x: f64, y: f64) -> (i64, i64) {
        (
            ((x - self.x0) / self.cell).floor() as i64,
            ((y - self.y0) / self.cell).floor() as i64,
        )
    }

    /// The points of bucket (bx, by), which must lie inside the grid.
    pub fn items(&self, bx: i64, by: i64) -> &[u32] {
        let b = (by * self.nx + bx) as usize;
        &self.items[self.start[b] as usize..self.start[b + 1] as usize]
    }
}
