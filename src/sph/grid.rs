//! Uniform cell grid of cell size ≥ 2h with cells numbered along the Morton (z-order) curve, and
//! per-particle neighbour lists built from it. Sorting particles by cell key gives the memory layout
//! that the CPU and GPU backends share.

use rayon::prelude::*;

use super::kernel::CubicSpline;
use super::real::Real;
use super::share::Parts;
use super::state::Kind;

/// The rectangle the particles live in, with optional periodicity per axis.
#[derive(Clone, Copy, Debug)]
pub struct Domain {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
    pub periodic_x: bool,
    pub periodic_y: bool,
}

impl Domain {
    pub fn width(&self) -> f64 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> f64 {
        self.y1 - self.y0
    }
}

/// Spreads the low 16 bits of `v` to the even bits.
fn spread(v: u32) -> u32 {
    let mut x = v & 0x0000_ffff;
    x = (x | (x << 8)) & 0x00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333;
    x = (x | (x << 1)) & 0x5555_5555;
    x
}

/// Morton key of cell (cx, cy).
pub fn morton(cx: u32, cy: u32) -> u32 {
    spread(cx) | (spread(cy) << 1)
}

/// The cell grid over a domain.
#[derive(Clone, Debug)]
pub struct Grid {
    pub domain: Domain,
    pub ncx: u32,
    pub ncy: u32,
    cell_w: f64,
    cell_h: f64,
    /// Number of Morton keys (side², side the next power of two ≥ max(ncx, ncy)).
    pub nkeys: usize,
}

impl Grid {
    /// Builds a grid with cells no smaller than `min_cell`.
    pub fn new(domain: Domain, min_cell: f64) -> Self {
        let ncx = ((domain.width() / min_cell).floor() as u32).max(1);
        let ncy = ((domain.height() / min_cell).floor() as u32).max(1);
        let side = ncx.max(ncy).next_power_of_two() as usize;
        Grid {
            domain,
            ncx,
            ncy,
            cell_w: domain.width() / ncx as f64,
            cell_h: domain.height() / ncy as f64,
            nkeys: side * side,
        }
    }

    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> (u32, u32) {
        let cx = ((x - self.domain.x0) / self.cell_w).floor();
        let cy = ((y - self.domain.y0) / self.cell_h).floor();
        let clamp = |c: f64, n: u32| {
            if c.is_nan() || c < 0.0 {
                0
            } else if c >= n as f64 {
                n - 1
            } else {
                c as u32
            }
        };
        (clamp(cx, self.ncx), clamp(cy, self.ncy))
    }
}

/// The keys of the cells around (and including) the cell `key`, in ascending key: the cells a
/// particle of `key` finds its candidates in, within reach when the cells are at least the reach.
fn cells_around(grid: &Grid, key: u32, px: bool, py: bool) -> ([usize; 9], usize) {
    let (cx, cy) = demorton(key);
    let mut cells = [0usize; 9];
    let mut nc = 0;
    for oy in -1i64..=1 {
        let mut ny = cy as i64 + oy;
        if ny < 0 || ny >= grid.ncy as i64 {
            if !py {
                continue;
            }
            ny = ny.rem_euclid(grid.ncy as i64);
        }
        for ox in -1i64..=1 {
            let mut nx = cx as i64 + ox;
            if nx < 0 || nx >= grid.ncx as i64 {
                if !px {
                    continue;
                }
                nx = nx.rem_euclid(grid.ncx as i64);
            }
            cells[nc] = morton(nx as u32, ny as u32) as usize;
            nc += 1;
        }
    }
    cells[..nc].sort_unstable();
    (cells, nc)
}

/// One cell's visits: the particles of the cells around it, cell by cell in ascending key (the
/// order in which particles are numbered at each re-sort, so that the candidates come out nearly
/// ascending), with their positions side by side. Every particle of the cell scans this one
/// buffer, so the cells' ranges are looked up once a cell and not once a particle.
#[derive(Default)]
struct Visits<T> {
    j: Vec<u32>,
    x: Vec<T>,
    y: Vec<T>,
    /// A particle's candidates before they go to its row (its stride + 9 slots).
    out: Vec<u32>,
}

impl<T: Real> Visits<T> {
    /// The visits of `cells`; with `fluid_only`, the fluid particles' alone.
    fn fill(
        &mut self,
        cells: &[usize],
        (cell_start, sorted): (&[u32], &[u32]),
        x: &[T],
        y: &[T],
        fluid_only: Option<&[Kind]>,
    ) {
        self.j.clear();
        self.x.clear();
        self.y.clear();
        for &key in cells {
            for &j in &sorted[cell_start[key] as usize..cell_start[key + 1] as usize] {
                if fluid_only.is_some_and(|k| k[j as usize] == Kind::Wall) {
                    continue;
                }
                self.j.push(j);
                self.x.push(x[j as usize]);
                self.y.push(y[j as usize]);
            }
        }
        // to a multiple of eight with visits out of every reach (r² = ∞), so that the wide
        // scan has no partial step: its masked loads cost several times a whole step's here
        while !self.j.len().is_multiple_of(8) {
            self.j.push(u32::MAX);
            self.x.push(T::c(f64::INFINITY));
            self.y.push(T::c(f64::INFINITY));
        }
    }

    /// Writes every visited j ≠ i within `reach2` of (xi, yi) into `out`, in the visits' order,
    /// and returns how many there are. Only the first `out.len() − 9` are exact: the last slots
    /// take the writes beyond them, so a count above that means `out` was too short. `wide` scans
    /// eight visits at a time in AVX-512 (f64 or f32, no periodic axis; [`wide_scan`]), with the same
    /// tests, so the same list.
    #[inline(always)]
    fn scan<const PX: bool, const PY: bool>(
        &mut self,
        (xi, yi): (T, T),
        (lx, ly): (T, T),
        reach2: T,
        i: usize,
        wide: bool,
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if wide && !PX && !PY {
            if let (Some(xs), Some(ys)) = (T::as_f64s(&self.x), T::as_f64s(&self.y)) {
                let c = (xi.f64(), yi.f64());
                // SAFETY: `wide` only where the CPU has AVX-512F and VL (`wide_scan`)
                return unsafe {
                    scan_wide((&self.j, xs, ys), c, reach2.f64(), i as u32, &mut self.out)
                };
            }
            if let (Some(xs), Some(ys)) = (T::as_f32s(&self.x), T::as_f32s(&self.y)) {
                // exact: T is f32
                let c = (xi.f64() as f32, yi.f64() as f32);
                // SAFETY: as above
                return unsafe {
                    scan_wide(
                        (&self.j, xs, ys),
                        c,
                        reach2.f64() as f32,
                        i as u32,
                        &mut self.out,
                    )
                };
            }
        }
        let _ = wide;
        let out = &mut self.out;
        let last = out.len() - 1;
        let mut k = 0usize;
        for ((&j, &xj), &yj) in self.j.iter().zip(&self.x).zip(&self.y) {
            // Every visited j is written and kept only when it is a candidate: no branch on
            // the distance, which is true for about a third of the visits and unpredictable.
            let dx = min_image(xi - xj, lx, PX);
            let dy = min_image(yi - yj, ly, PY);
            let r2 = dx * dx + dy * dy;
            out[k.min(last)] = j;
            k += ((r2 < reach2) & (j as usize != i)) as usize;
        }
        k
    }
}

/// Eight coordinates of visits at a time, for [`scan_wide`]: the mask of r² < reach², each r²
/// as the scalar scan computes it.
#[cfg(target_arch = "x86_64")]
trait Wide: Copy {
    /// Visits s..s + 8 of `xs`, `ys` (in bounds, checked by the caller) against (xi, yi).
    unsafe fn near8(xs: &[Self], ys: &[Self], s: usize, c: (Self, Self), reach2: Self) -> u8;
}

// `#[inline(always)]` without `#[target_feature]`: inlined into `scan_wide`, which has AVX-512
#[cfg(target_arch = "x86_64")]
impl Wide for f64 {
    #[inline(always)]
    unsafe fn near8(xs: &[f64], ys: &[f64], s: usize, (xi, yi): (f64, f64), reach2: f64) -> u8 {
        use std::arch::x86_64::*;
        let dx = _mm512_sub_pd(_mm512_set1_pd(xi), _mm512_loadu_pd(xs.as_ptr().add(s)));
        let dy = _mm512_sub_pd(_mm512_set1_pd(yi), _mm512_loadu_pd(ys.as_ptr().add(s)));
        let r2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
        _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r2, _mm512_set1_pd(reach2))
    }
}

#[cfg(target_arch = "x86_64")]
impl Wide for f32 {
    #[inline(always)]
    unsafe fn near8(xs: &[f32], ys: &[f32], s: usize, (xi, yi): (f32, f32), reach2: f32) -> u8 {
        use std::arch::x86_64::*;
        let dx = _mm256_sub_ps(_mm256_set1_ps(xi), _mm256_loadu_ps(xs.as_ptr().add(s)));
        let dy = _mm256_sub_ps(_mm256_set1_ps(yi), _mm256_loadu_ps(ys.as_ptr().add(s)));
        let r2 = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
        _mm256_cmp_ps_mask::<_CMP_LT_OQ>(r2, _mm256_set1_ps(reach2))
    }
}

/// [`Visits::scan`] eight visits at a time (f64 or f32): the same separations and the same test
/// (r² < reach², j ≠ i), the candidates kept in the visits' order (a compress of the indices).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,popcnt")]
unsafe fn scan_wide<W: Wide>(
    (js, xs, ys): (&[u32], &[W], &[W]),
    c: (W, W),
    reach2: W,
    i: u32,
    out: &mut [u32],
) -> usize {
    use std::arch::x86_64::*;
    let n = js.len();
    assert!(xs.len() == n && ys.len() == n && out.len() >= 9);
    let last = out.len() - 1;
    let vi = _mm256_set1_epi32(i as i32);
    assert!(
        n.is_multiple_of(8),
        "visits padded to eights (Visits::fill)"
    );
    let mut k = 0;
    for s in (0..n).step_by(8) {
        let j = _mm256_loadu_si256(js.as_ptr().add(s) as *const __m256i);
        let m = W::near8(xs, ys, s, c, reach2) & !_mm256_cmpeq_epi32_mask(j, vi);
        let kept = _mm256_maskz_compress_epi32(m, j);
        if k + 8 <= last {
            // eight slots written, the first popcount(m) kept
            _mm256_storeu_si256(out.as_mut_ptr().add(k) as *mut __m256i, kept);
            k += m.count_ones() as usize;
        } else {
            let mut v = [0u32; 8];
            _mm256_storeu_si256(v.as_mut_ptr() as *mut __m256i, kept);
            for &j in &v[..m.count_ones() as usize] {
                out[k.min(last)] = j;
                k += 1;
            }
        }
    }
    k
}

/// Whether the build can scan its cells eight particles at a time: AVX-512F and VL.
pub fn wide_scan() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Sorts a list that is ascending but for a few entries (the candidates come out of the cells in
/// the order of the last re-sort, but for the particles that changed cells since): an insertion
/// sort, whose cost grows with the entries out of place and not with the list.
fn sort_nearly_ascending(a: &mut [u32]) {
    for i in 1..a.len() {
        let v = a[i];
        let mut j = i;
        while j > 0 && a[j - 1] > v {
            a[j] = a[j - 1];
            j -= 1;
        }
        a[j] = v;
    }
}

/// The minimum-image separation along a periodic axis of length `l` (unchanged when not periodic).
#[inline(always)]
fn min_image<T: Real>(d: T, l: T, periodic: bool) -> T {
    if !periodic {
        d
    } else if d > T::c(0.5) * l {
        d - l
    } else if d < -T::c(0.5) * l {
        d + l
    } else {
        d
    }
}

/// Inverse of [`morton`].
pub fn demorton(key: u32) -> (u32, u32) {
    fn compact(v: u32) -> u32 {
        let mut x = v & 0x5555_5555;
        x = (x | (x >> 1)) & 0x3333_3333;
        x = (x | (x >> 2)) & 0x0f0f_0f0f;
        x = (x | (x >> 4)) & 0x00ff_00ff;
        x = (x | (x >> 8)) & 0x0000_ffff;
        x
    }
    (compact(key), compact(key >> 1))
}

/// One neighbour j of a particle i within the kernel support, as a pass sees it: the geometry is
/// recomputed from the positions in every pass (a stored pair list costs more memory traffic
/// than the arithmetic it saves).
#[derive(Clone, Copy, Debug, Default)]
pub struct Pair<T> {
    pub j: usize,
    /// rᵢ − rⱼ (minimum image in periodic directions).
    pub dx: T,
    pub dy: T,
    /// |rᵢ − rⱼ|².
    pub r2: T,
}

/// Verlet candidate lists: for each particle, every j within 2h + skin, in ascending j, rebuilt
/// from the cell grid only when some particle has moved half the skin. Passes visit the active
/// pairs (within 2h) of a list with [`Neighbours::for_each`]. Fixed stride per particle, self
/// excluded.
#[derive(Clone, Debug, Default)]
pub struct Neighbours<T> {
    /// Stride of `cand` (the largest candidate count of the last build, with headroom).
    pub stride: usize,
    cand_count: Vec<u32>,
    cand: Vec<u32>,
    keys: Vec<u32>,
    cell_start: Vec<u32>,
    fill: Vec<u32>,
    skin: T,
    support2: T,
    lx: T,
    ly: T,
    periodic_x: bool,
    periodic_y: bool,
    x_ref: Vec<T>,
    y_ref: Vec<T>,
    /// Particle indices sorted by cell key.
    pub sorted: Vec<u32>,
    /// Scan the cells one candidate at a time even where the CPU has AVX-512 (the two scans
    /// give the same lists; the tests compare them).
    pub scalar_scan: bool,
    /// The centre of the rotation that the particles follow as a whole (the rotating cylinder's
    /// axis), if any: [`Neighbours::refresh`] then measures each particle's displacement from
    /// the best-fitting rigid rotation of the positions of the last build about it, not from
    /// those positions themselves, so that turning with the wall does not wear the skin out.
    pub pivot: Option<(f64, f64)>,
}

impl<T: Real> Neighbours<T> {
    /// Empty lists whose refresh follows the rotation of a rotating wall's scene
    /// ([`Neighbours::pivot`]).
    pub fn following(wall: &super::params::WallMotion) -> Self {
        let pivot = match *wall {
            super::params::WallMotion::Rotating { cx, cy, .. } => Some((cx, cy)),
            super::params::WallMotion::Fixed => None,
        };
        Neighbours {
            pivot,
            ..Default::default()
        }
    }

    /// Calls `f` for every neighbour j of particle i within the kernel support, in ascending j:
    /// the order of every sum depends on the positions only, not on when the lists were built
    /// (a resumed run matches bit for bit).
    #[inline(always)]
    pub fn for_each(&self, i: usize, x: &[T], y: &[T], mut f: impl FnMut(Pair<T>)) {
        let support2 = self.support2;
        self.for_each_candidate(i, x, y, |q| {
            if q.r2 < support2 {
                f(q)
            }
        });
    }

    /// Calls `f` for every candidate j of particle i (within 2h + skin), in ascending j, without
    /// the support test: for sums weighted by W or ∇W, which vanish beyond 2h, so the far
    /// candidates add exact zeros and the loop has no unpredictable branch.
    #[inline(always)]
    pub fn for_each_candidate(&self, i: usize, x: &[T], y: &[T], mut f: impl FnMut(Pair<T>)) {
        let s = i * self.stride;
        let (xi, yi) = (x[i], y[i]);
        let (px, py) = (self.periodic_x, self.periodic_y);
        for &j in &self.cand[s..s + self.cand_count[i] as usize] {
            let j = j as usize;
            let dx = min_image(xi - x[j], self.lx, px);
            let dy = min_image(yi - y[j], self.ly, py);
            f(Pair {
                j,
                dx,
                dy,
                r2: dx * dx + dy * dy,
            });
        }
    }

    /// The raw lists: (candidates, counts, stride), row i at `i * stride`.
    pub fn raw(&self) -> (&[u32], &[u32], usize) {
        (&self.cand, &self.cand_count, self.stride)
    }

    /// (lx, ly, periodic in x, periodic in y) of the minimum image.
    pub fn images(&self) -> (T, T, bool, bool) {
        (self.lx, self.ly, self.periodic_x, self.periodic_y)
    }

    /// The neighbours of particle i within the kernel support, collected (for tests and analysis;
    /// passes use [`Neighbours::for_each`]).
    pub fn of(&self, i: usize, x: &[T], y: &[T]) -> Vec<Pair<T>> {
        let mut v = vec![];
        self.for_each(i, x, y, |q| v.push(q));
        v
    }

    /// Sorts particles into cells (counting sort by Morton key; stable, so deterministic).
    pub fn bin(&mut self, grid: &Grid, x: &[T], y: &[T]) {
        let n = x.len();
        self.keys.resize(n, 0);
        self.keys.par_iter_mut().enumerate().for_each(|(i, k)| {
            let (cx, cy) = grid.cell_of(x[i].f64(), y[i].f64());
            *k = morton(cx, cy);
        });
        self.cell_start.clear();
        self.cell_start.resize(grid.nkeys + 1, 0);
        for &k in &self.keys {
            self.cell_start[k as usize + 1] += 1;
        }
        for c in 0..grid.nkeys {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.fill.clear();
        self.fill.extend_from_slice(&self.cell_start);
        self.sorted.resize(n, 0);
        for (i, &k) in self.keys.iter().enumerate() {
            let slot = &mut self.fill[k as usize];
            self.sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    /// Builds the candidate lists of all particles from positions, after [`Neighbours::bin`],
    /// reaching exactly the kernel support (no skin).
    pub fn build(&mut self, grid: &Grid, kernel: &CubicSpline<T>, x: &[T], y: &[T]) {
        self.build_with_skin(grid, kernel, x, y, T::zero());
    }

    /// As [`Neighbours::build`], with candidate lists reaching 2h + `skin` so that
    /// [`Neighbours::refresh`] can reuse them. One pass with the previous stride; a second only when
    /// some particle gained candidates beyond it.
    pub fn build_with_skin(
        &mut self,
        grid: &Grid,
        kernel: &CubicSpline<T>,
        x: &[T],
        y: &[T],
        skin: T,
    ) {
        self.build_rows(grid, kernel, x, y, skin, None)
    }

    /// As [`Neighbours::build_with_skin`], and with `kind`, the rows of wall particles keep
    /// their fluid candidates only. A wall particle's row is read by the wall pass alone, which sums
    /// over fluid neighbours only and skips the others: the same sums from half the visits, and
    /// the density and pressure lanes of a group of walls end their walk sooner. Every fluid row is
    /// as without `kind`.
    pub fn build_rows(
        &mut self,
        grid: &Grid,
        kernel: &CubicSpline<T>,
        x: &[T],
        y: &[T],
        skin: T,
        kind: Option<&[Kind]>,
    ) {
        let n = x.len();
        assert!(kind.is_none_or(|k| k.len() == n));
        let is_wall = |i: usize| kind.is_some_and(|k| k[i] == Kind::Wall);
        let reach = kernel.support() + skin;
        let reach2 = reach * reach;
        self.skin = skin;
        self.support2 = kernel.support2;
        self.lx = T::c(grid.domain.width());
        self.ly = T::c(grid.domain.height());
        self.periodic_x = grid.domain.periodic_x;
        self.periodic_y = grid.domain.periodic_y;
        self.x_ref.clear();
        self.x_ref.extend_from_slice(x);
        self.y_ref.clear();
        self.y_ref.extend_from_slice(y);
        if self.stride == 0 {
            self.stride = 24;
        }
        self.cand_count.resize(n, 0);
        let wide = !self.scalar_scan && wide_scan();
        let (cell_start, sorted) = (&self.cell_start, &self.sorted);
        let (px, py) = (self.periodic_x, self.periodic_y);
        let images = (self.lx, self.ly);
        // the cells that hold particles, in ascending key
        let occupied: Vec<u32> = (0..grid.nkeys as u32)
            .filter(|&c| cell_start[c as usize + 1] > cell_start[c as usize])
            .collect();
        loop {
            let stride = self.stride;
            self.cand.resize(n * stride, 0);
            // the rows, written cell by cell: each particle is in one cell, so each row is written
            // by one task
            let (rows, counts) = (Parts::new(&mut self.cand), Parts::new(&mut self.cand_count));
            let grain = (crate::sph::task_grain(n) / 8).max(4);
            let max = occupied
                .par_iter()
                .with_min_len(grain)
                .map_init(
                    || (Visits::default(), Visits::default()),
                    |(all, fluid), &key| {
                        let (cells, nc) = cells_around(grid, key, px, py);
                        let range = cell_start[key as usize] as usize
                            ..cell_start[key as usize + 1] as usize;
                        let cells = &cells[..nc];
                        all.fill(cells, (cell_start, sorted), x, y, None);
                        all.out.resize(stride + 9, 0);
                        // the walls of this cell scan the fluid visits alone
                        if sorted[range.clone()].iter().any(|&i| is_wall(i as usize)) {
                            fluid.fill(cells, (cell_start, sorted), x, y, kind);
                            fluid.out.resize(stride + 9, 0);
                        }
                        let mut max = 0;
                        for &i in &sorted[range] {
                            let i = i as usize;
                            let v = if is_wall(i) { &mut *fluid } else { &mut *all };
                            let c = (x[i], y[i]);
                            // the periodic flags as constants: no test of them per visit
                            let k = match (px, py) {
                                (false, false) => {
                                    v.scan::<false, false>(c, images, reach2, i, wide)
                                }
                                (true, false) => v.scan::<true, false>(c, images, reach2, i, wide),
                                (false, true) => v.scan::<false, true>(c, images, reach2, i, wide),
                                (true, true) => v.scan::<true, true>(c, images, reach2, i, wide),
                            };
                            let kept = k.min(stride);
                            sort_nearly_ascending(&mut v.out[..kept]);
                            // SAFETY: particle i is in this cell alone, so no other task writes row i
                            unsafe {
                                rows.range(i * stride..i * stride + kept)
                                    .copy_from_slice(&v.out[..kept]);
                                counts.range(i..i + 1)[0] = kept as u32;
                            }
                            max = max.max(k);
                        }
                        max
                    },
                )
                .max()
                .unwrap_or(0);
            if max <= stride {
                break;
            }
            self.stride = max + max / 4 + 1;
        }
    }

    /// Largest displacement since the last build, in the minimum image. In shares of
    /// [`task_grain`](crate::sph::task_grain), so that a small scene's reduction runs on every
    /// thread too: run on one (shares of 4096 at 3 136 particles), it left the other idle long
    /// enough to fall asleep, and the next passes paid for its wake-up (the cavity at 50 across:
    /// 0.82 → 0.71 ms a step).
    fn max_displacement(&self, x: &[T], y: &[T]) -> T {
        let (px, py) = (self.periodic_x, self.periodic_y);
        (0..x.len())
            .into_par_iter()
            .with_min_len(crate::sph::task_grain(x.len()))
            .map(|i| {
                let dx = min_image(x[i] - self.x_ref[i], self.lx, px);
                let dy = min_image(y[i] - self.y_ref[i], self.ly, py);
                dx * dx + dy * dy
            })
            .reduce(|| T::zero(), |a, b| a.max(b))
            .sqrt()
    }

    /// Marks the lists stale (the particles were renumbered): the next [`Neighbours::refresh`]
    /// fails, and the rebuild reuses the buffers and the stride of the last build.
    pub fn invalidate(&mut self) {
        self.x_ref.clear();
        self.y_ref.clear();
    }

    /// The angle θ of the rigid rotation about `(cx, cy)` that takes the positions of the last
    /// build closest to `x, y` in the least-squares sense (2-D Procrustes:
    /// tan θ = Σ r_ref × r / Σ r_ref · r). Summed in fixed shares, then in order, so that θ does
    /// not depend on the thread count.
    fn fitted_angle(&self, x: &[T], y: &[T], (cx, cy): (f64, f64)) -> f64 {
        const SHARE: usize = 4096;
        let n = x.len();
        let parts: Vec<(f64, f64)> = (0..n.div_ceil(SHARE))
            .into_par_iter()
            .map(|k| {
                (k * SHARE..n.min((k + 1) * SHARE)).fold((0.0, 0.0), |(cross, dot), i| {
                    let (ax, ay) = (self.x_ref[i].f64() - cx, self.y_ref[i].f64() - cy);
                    let (bx, by) = (x[i].f64() - cx, y[i].f64() - cy);
                    (cross + (ax * by - ay * bx), dot + (ax * bx + ay * by))
                })
            })
            .collect();
        let (cross, dot) = parts
            .iter()
            .fold((0.0, 0.0), |(c, d), &(a, b)| (c + a, d + b));
        if dot > 0.0 {
            cross.atan2(dot)
        } else {
            0.0
        }
    }

    /// Largest distance from a position to its position of the last build turned by θ about
    /// `(cx, cy)`, in f64.
    fn max_displacement_turned(&self, x: &[T], y: &[T], (cx, cy): (f64, f64), theta: f64) -> f64 {
        let (s, c) = theta.sin_cos();
        (0..x.len())
            .into_par_iter()
            .with_min_len(crate::sph::task_grain(x.len()))
            .map(|i| {
                let (ax, ay) = (self.x_ref[i].f64() - cx, self.y_ref[i].f64() - cy);
                let dx = x[i].f64() - cx - (c * ax - s * ay);
                let dy = y[i].f64() - cy - (s * ax + c * ay);
                dx * dx + dy * dy
            })
            .reduce(|| 0.0, f64::max)
            .sqrt()
    }

    /// True when the candidate lists still hold every neighbour at the new positions; false when
    /// some particle moved more than half the skin since the last build (the lists must then be
    /// rebuilt).
    ///
    /// With a [`pivot`](Neighbours::pivot) the displacement is measured from the last build's
    /// positions turned by the fitted angle θ. The test stays exact: a rotation keeps every
    /// distance, so |r_ij| at the build is at most |r_ij| now plus the two displacements, and
    /// a pair within 2h now was within 2h + skin at the build. The lists are the same sets in
    /// the same ascending order whenever they were built, so the sums, and the run, are the same
    /// bit for bit; only the rebuilds are fewer.
    pub fn refresh(&mut self, x: &[T], y: &[T]) -> bool {
        if self.x_ref.len() != x.len() || self.skin <= T::zero() {
            return false;
        }
        match self.pivot {
            None => self.max_displacement(x, y) * T::c(2.0) < self.skin,
            Some(pivot) => {
                let theta = self.fitted_angle(x, y, pivot);
                // the rounding of the turned positions, far below the skin, kept on the safe side
                2.0 * self.max_displacement_turned(x, y, pivot, theta) < 0.999 * self.skin.f64()
            }
        }
    }

    /// Bytes held for `n` particles with about `per` candidates each (lists, counts, reference
    /// positions, keys).
    pub fn bytes_estimate(n: usize, per: usize) -> usize {
        n * (per * 4 + 16 + 2 * std::mem::size_of::<T>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_round_trip() {
        for (x, y) in [(0, 0), (5, 9), (1023, 77)] {
            assert_eq!(demorton(morton(x, y)), (x, y));
        }
    }

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(0, 0), 0);
        assert_eq!(morton(1, 0), 1);
        assert_eq!(morton(0, 1), 2);
        assert_eq!(morton(3, 3), 15);
        assert_eq!(morton(4, 0), 16);
    }

    /// The periodic unit square.
    fn unit_box() -> Domain {
        Domain {
            x0: 0.0,
            y0: 0.0,
            x1: 1.0,
            y1: 1.0,
            periodic_x: true,
            periodic_y: true,
        }
    }

    /// Neighbours of i within 2h in the periodic unit square, by checking every particle.
    fn brute_force(x: &[f64], y: &[f64], i: usize, h: f64) -> Vec<u32> {
        let mut want = vec![];
        for j in 0..x.len() {
            let mut dx = (x[i] - x[j]).abs();
            let mut dy = (y[i] - y[j]).abs();
            dx = dx.min(1.0 - dx);
            dy = dy.min(1.0 - dy);
            if i != j && dx * dx + dy * dy < 4.0 * h * h {
                want.push(j as u32);
            }
        }
        want
    }

    /// The build's two scans of a cell (eight at a time where the CPU has AVX-512, one at a
    /// time) give the same lists, including the candidates in the skin, in the same order; with
    /// particles that left their cells since the numbering, as between re-sorts; in f64 and f32.
    #[test]
    fn wide_and_scalar_scans_give_the_same_lists() {
        wide_and_scalar_lists::<f64>();
        wide_and_scalar_lists::<f32>();
    }

    fn wide_and_scalar_lists<T: Real>() {
        let domain = unit_box();
        let h = 0.02;
        let skin = T::c(0.3 * h);
        let kernel = CubicSpline::<T>::new(h);
        let grid = Grid::new(domain, 2.0 * h + 0.3 * h);
        let mut rng = crate::sph::rng::SplitMix64::new(4242);
        let mut rnd = || rng.next_f64();
        let n = 3000;
        let (x, y): (Vec<f64>, Vec<f64>) = (0..n).map(|_| (rnd(), rnd())).unzip();
        let mut nb = Neighbours::<T>::default();
        let t = |a: &[f64]| -> Vec<T> { a.iter().map(|&v| T::c(v)).collect() };
        // number the particles in cell order, then move them (some change cells)
        nb.bin(&grid, &t(&x), &t(&y));
        let order = nb.sorted.clone();
        let moved = |a: &[f64], s: f64| -> Vec<T> {
            let mut k = 0.0;
            order
                .iter()
                .map(|&i| {
                    k += 1.0;
                    T::c((a[i as usize] + s * (k * 0.618_034f64).fract() * h).clamp(0.0, 0.999_999))
                })
                .collect()
        };
        let (x, y) = (moved(&x, 0.4), moved(&y, -0.3));
        let mut lists = vec![];
        for scalar in [true, false] {
            nb.scalar_scan = scalar;
            nb.bin(&grid, &x, &y);
            nb.build_with_skin(&grid, &kernel, &x, &y, skin);
            let (c, k, stride) = nb.raw();
            let rows: Vec<Vec<u32>> = (0..n)
                .map(|i| c[i * stride..i * stride + k[i] as usize].to_vec())
                .collect();
            assert!(rows.iter().all(|r| r.windows(2).all(|w| w[0] < w[1])));
            lists.push(rows);
        }
        assert_eq!(lists[0], lists[1], "{}", T::NAME);
        assert!(lists[0].iter().map(Vec::len).sum::<usize>() > 15 * n);
    }

    /// With the kinds, a wall particle's row keeps its fluid candidates only, in the same order,
    /// and every fluid particle's row is as without them.
    #[test]
    fn wall_rows_keep_their_fluid_candidates() {
        let domain = unit_box();
        let h = 0.02;
        let skin = 0.3 * h;
        let kernel = CubicSpline::<f64>::new(h);
        let grid = Grid::new(domain, 2.0 * h + skin);
        let mut rng = crate::sph::rng::SplitMix64::new(77);
        let n = 2000;
        let (x, y): (Vec<f64>, Vec<f64>) = (0..n).map(|_| (rng.next_f64(), rng.next_f64())).unzip();
        // walls below y = 0.2
        let kind: Vec<Kind> = y
            .iter()
            .map(|&y| if y < 0.2 { Kind::Wall } else { Kind::Normal })
            .collect();
        let rows = |kind: Option<&[Kind]>| {
            let mut nb = Neighbours::<f64>::default();
            nb.bin(&grid, &x, &y);
            nb.build_rows(&grid, &kernel, &x, &y, skin, kind);
            let (c, k, stride) = nb.raw();
            (0..n)
                .map(|i| c[i * stride..i * stride + k[i] as usize].to_vec())
                .collect::<Vec<Vec<u32>>>()
        };
        let (all, kept) = (rows(None), rows(Some(&kind)));
        let mut dropped = 0;
        for i in 0..n {
            if kind[i] == Kind::Wall {
                let fluid: Vec<u32> = all[i]
                    .iter()
                    .copied()
                    .filter(|&j| kind[j as usize] != Kind::Wall)
                    .collect();
                dropped += all[i].len() - fluid.len();
                assert_eq!(kept[i], fluid, "wall {i}");
            } else {
                assert_eq!(kept[i], all[i], "fluid {i}");
            }
        }
        assert!(dropped > 1000, "{dropped} wall candidates dropped");
    }

    /// The Verlet-skin lists the backend uses in production (skin 0.3h, refreshed from the
    /// candidates while no particle has moved half the skin, rebuilt otherwise) hold exactly the
    /// brute-force neighbours, in ascending j, after each of 200 drift steps of random
    /// velocities, periodic images included; most steps are refreshes, so the reuse is what is
    /// tested.
    #[test]
    fn skin_lists_match_brute_force_over_many_drifts() {
        let domain = unit_box();
        let h = 0.05;
        let skin = 0.3 * h;
        let kernel = CubicSpline::<f64>::new(h);
        let grid = Grid::new(domain, 2.0 * h + skin);
        let mut rng = crate::sph::rng::SplitMix64::new(987);
        let mut rnd = || rng.next_f64();
        let n = 500;
        let (mut x, mut y): (Vec<f64>, Vec<f64>) = (0..n).map(|_| (rnd(), rnd())).unzip();
        let v: Vec<(f64, f64)> = (0..n).map(|_| (rnd() - 0.5, rnd() - 0.5)).collect();
        let mut nb = Neighbours::default();
        nb.bin(&grid, &x, &y);
        nb.build_with_skin(&grid, &kernel, &x, &y, skin);
        let (mut refreshed, mut rebuilt) = (0, 0);
        let step = 0.02 * h;
        for _ in 0..200 {
            for i in 0..n {
                x[i] = (x[i] + v[i].0 * step).rem_euclid(1.0);
                y[i] = (y[i] + v[i].1 * step).rem_euclid(1.0);
            }
            if nb.refresh(&x, &y) {
                refreshed += 1;
            } else {
                nb.bin(&grid, &x, &y);
                nb.build_with_skin(&grid, &kernel, &x, &y, skin);
                rebuilt += 1;
            }
            for i in 0..n {
                let got: Vec<u32> = nb.of(i, &x, &y).iter().map(|p| p.j as u32).collect();
                assert!(got.windows(2).all(|w| w[0] < w[1]), "ascending j");
                assert_eq!(got, brute_force(&x, &y, i, h), "particle {i}");
            }
        }
        assert!(
            refreshed > 3 * rebuilt && rebuilt > 5,
            "{refreshed} refreshes, {rebuilt} builds"
        );
    }

    /// A disc turning nearly rigidly (a slight shear and a jitter on top): with the pivot the
    /// lists are rebuilt far less often than without, and at every step both hold exactly the
    /// brute-force neighbours, in ascending j.
    #[test]
    fn lists_that_follow_a_rotation_stay_exact_and_last() {
        let domain = Domain {
            x0: 0.0,
            y0: 0.0,
            x1: 1.0,
            y1: 1.0,
            periodic_x: false,
            periodic_y: false,
        };
        let h = 0.03;
        let skin = 0.3 * h;
        let kernel = CubicSpline::<f64>::new(h);
        let grid = Grid::new(domain, 2.0 * h + skin);
        let mut rng = crate::sph::rng::SplitMix64::new(31);
        let (mut x0, mut y0) = (vec![], vec![]);
        while x0.len() < 700 {
            let (a, b) = (rng.next_f64() - 0.5, rng.next_f64() - 0.5);
            if a * a + b * b < 0.16 {
                x0.push(0.5 + a);
                y0.push(0.5 + b);
            }
        }
        let brute = |x: &[f64], y: &[f64], i: usize| -> Vec<u32> {
            (0..x.len())
                .filter(|&j| j != i && (x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2) < 4.0 * h * h)
                .map(|j| j as u32)
                .collect()
        };
        let mut builds = [0; 2];
        for (run, pivot) in [None, Some((0.5, 0.5))].into_iter().enumerate() {
            let (mut x, mut y) = (x0.clone(), y0.clone());
            let mut jitter = crate::sph::rng::SplitMix64::new(77);
            let mut nb = Neighbours::<f64> {
                pivot,
                ..Default::default()
            };
            nb.bin(&grid, &x, &y);
            nb.build_with_skin(&grid, &kernel, &x, &y, skin);
            for _ in 0..150 {
                for i in 0..x.len() {
                    let (a, b) = (x[i] - 0.5, y[i] - 0.5);
                    // 0.02 rad a step, 2 % faster at the rim than at the centre
                    let turn = 0.02 * (1.0 + 0.05 * (a * a + b * b).sqrt() / 0.4);
                    let (s, c) = f64::sin_cos(turn);
                    x[i] = 0.5 + c * a - s * b + 1e-4 * (jitter.next_f64() - 0.5);
                    y[i] = 0.5 + s * a + c * b + 1e-4 * (jitter.next_f64() - 0.5);
                }
                if !nb.refresh(&x, &y) {
                    nb.bin(&grid, &x, &y);
                    nb.build_with_skin(&grid, &kernel, &x, &y, skin);
                    builds[run] += 1;
                }
                for i in 0..x.len() {
                    let got: Vec<u32> = nb.of(i, &x, &y).iter().map(|p| p.j as u32).collect();
                    assert_eq!(got, brute(&x, &y, i), "particle {i}, pivot {pivot:?}");
                }
            }
        }
        let [plain, turned] = builds;
        assert!(
            plain >= 50 && turned * 5 <= plain && turned >= 1,
            "{plain} builds without the pivot, {turned} with it"
        );
    }

    /// Grid neighbours equal brute-force neighbours, periodic images included.
    #[test]
    fn matches_brute_force_periodic() {
        let domain = unit_box();
        let h = 0.06;
        let kernel = CubicSpline::<f64>::new(h);
        let grid = Grid::new(domain, 2.0 * h);
        let mut rng = crate::sph::rng::SplitMix64::new(12345);
        let mut rnd = || rng.next_f64();
        let (x, y): (Vec<f64>, Vec<f64>) = (0..600).map(|_| (rnd(), rnd())).unzip();
        let mut nb = Neighbours::default();
        nb.bin(&grid, &x, &y);
        nb.build(&grid, &kernel, &x, &y);
        for i in 0..x.len() {
            let got: Vec<u32> = nb.of(i, &x, &y).iter().map(|p| p.j as u32).collect();
            assert_eq!(got, brute_force(&x, &y, i, h), "particle {i}");
        }
    }
}
