//! Uniform cell grid of cell size ≥ 2h with cells numbered along the Morton (z-order) curve, and
//! per-particle neighbour lists built from it. Sorting particles by cell key gives the memory layout
//! that the CPU and GPU backends share.

use rayon::prelude::*;

use super::kernel::CubicSpline;
use super::real::Real;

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

/// Writes every particle j ≠ i within `support2` of i into `out`, cell by cell in ascending key,
/// and returns how many there are. Only the first `out.len() − 1` are kept: the last slot takes
/// the writes of the visits beyond them, so a count ≥ `out.len()` means `out` was too short.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn collect_candidates<T: Real, const PX: bool, const PY: bool>(
    grid: &Grid,
    keys: &[u32],
    cell_start: &[u32],
    sorted: &[u32],
    x: &[T],
    y: &[T],
    i: usize,
    support2: T,
    out: &mut [u32],
) -> usize {
    let (px, py) = (PX, PY);
    let lx = T::c(grid.domain.width());
    let ly = T::c(grid.domain.height());
    let (cx, cy) = demorton(keys[i]);
    let (xi, yi) = (x[i], y[i]);
    let last = out.len() - 1;
    // the cells in ascending key: particles are numbered in key order at each re-sort, so the
    // candidates then come out (nearly) ascending and the sort that follows is (nearly) free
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
    let cells = &mut cells[..nc];
    cells.sort_unstable();
    let mut k = 0usize;
    for &key in cells.iter() {
        // Every visited j is written and kept only when it is a candidate: no branch on the
        // distance, which is true for about a third of the visits and unpredictable.
        for &j in &sorted[cell_start[key] as usize..cell_start[key + 1] as usize] {
            let dx = min_image(xi - x[j as usize], lx, px);
            let dy = min_image(yi - y[j as usize], ly, py);
            let r2 = dx * dx + dy * dy;
            out[k.min(last)] = j;
            k += ((r2 < support2) & (j as usize != i)) as usize;
        }
    }
    k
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
}

impl<T: Real> Neighbours<T> {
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
        let n = x.len();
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
        loop {
            let stride = self.stride;
            self.cand.resize(n * stride, 0);
            let (keys, cell_start, sorted) = (&self.keys, &self.cell_start, &self.sorted);
            let max = self
                .cand
                .par_chunks_mut(stride)
                .zip(self.cand_count.par_iter_mut())
                .enumerate()
                .map_init(
                    || vec![0u32; stride + 1],
                    |buf, (i, (out, count))| {
                        // the periodic flags as constants: no test of them per visit
                        let k = match (self.periodic_x, self.periodic_y) {
                            (false, false) => collect_candidates::<T, false, false>(
                                grid, keys, cell_start, sorted, x, y, i, reach2, buf,
                            ),
                            (true, false) => collect_candidates::<T, true, false>(
                                grid, keys, cell_start, sorted, x, y, i, reach2, buf,
                            ),
                            (false, true) => collect_candidates::<T, false, true>(
                                grid, keys, cell_start, sorted, x, y, i, reach2, buf,
                            ),
                            (true, true) => collect_candidates::<T, true, true>(
                                grid, keys, cell_start, sorted, x, y, i, reach2, buf,
                            ),
                        };
                        let kept = k.min(stride);
                        out[..kept].copy_from_slice(&buf[..kept]);
                        out[..kept].sort_unstable();
                        *count = kept as u32;
                        k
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

    /// True when the candidate lists still hold every neighbour at the new positions; false when
    /// some particle moved more than half the skin since the last build (the lists must then be
    /// rebuilt).
    pub fn refresh(&mut self, x: &[T], y: &[T]) -> bool {
        self.x_ref.len() == x.len()
            && self.skin > T::zero()
            && self.max_displacement(x, y) * T::c(2.0) < self.skin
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
