//! Vortex detection of Tsuzuki (2021) §4 (SPEC §5): a quadtree over the normal particles whose
//! deepest leaves are exactly dp, one-layer thinning of the deepest leaves that touch a shallower
//! leaf, 8-connected bundles of what remains, temporary centres, Voronoi regions on the dp mesh
//! and membership.
//!
//! Two ways give the leaves, tested equal on the same states:
//! - [`Method::Quadtree`], the paper's: an explicit tree, split while a leaf holds more than one
//!   normal particle, down to the depth where leaves are dp (iteratively, with a stack);
//! - [`Method::Mesh`] (the default, faster): a node is split exactly when it holds two or more
//!   normal particles, so a dp cell is a deepest leaf exactly when its 2 dp parent holds two or
//!   more; one count per dp cell decides every leaf without building the tree.
//!
//! Everything after the leaves runs on the dp mesh in Morton order, sequentially: the clusters,
//! their numbering and their members depend on the positions only, not on the thread count.

use std::collections::VecDeque;

use super::buckets::Buckets;

pub use crate::sph::params::LeafMethod as Method;

/// The detection's input: normal (non-wall) particles and the mesh they are binned on.
#[derive(Clone, Debug)]
pub struct Input<'a> {
    /// Positions of the normal fluid particles (cm).
    pub points: &'a [(f64, f64)],
    /// Leaf size at the deepest level, dp (cm).
    pub dp: f64,
    /// Lower-left corner of the root square (cm).
    pub origin: (f64, f64),
    /// Side of the domain to cover (cm): the root square is the smallest 2ⁿ dp ≥ it.
    pub extent: f64,
}

/// One bundle of deepest leaves after thinning, with its members.
#[derive(Clone, Debug, PartialEq)]
pub struct Bundle {
    /// Mesh cells (Morton keys) of the thinned bundle.
    pub leaves: Vec<u32>,
    /// Temporary centre: the mean of the thinned leaves' centres (cm).
    pub centre: (f64, f64),
    /// Mesh cells of the membership region (the bundle grown by one leaf within the deepest
    /// leaves, clipped by its Voronoi region).
    pub region: Vec<u32>,
    /// Indices (into `Input::points`) of the normal particles in the region, ascending.
    pub members: Vec<usize>,
}

/// What the detection found.
#[derive(Clone, Debug, Default)]
pub struct Detection {
    /// Mesh side in cells (2ⁿ).
    pub side: u32,
    /// Bundles in the order of their first leaf along the Morton curve.
    pub bundles: Vec<Bundle>,
    /// Number of deepest leaves before thinning.
    pub deepest_leaves: usize,
    /// Number of deepest leaves that the thinning removed.
    pub thinned: usize,
}

/// The mesh of dp cells over the root square.
struct Mesh {
    level: u32,
    side: u32,
    dp: f64,
    origin: (f64, f64),
}

impl Mesh {
    fn new(input: &Input) -> Mesh {
        let cells = (input.extent / input.dp).ceil().max(1.0) as u64;
        let level = 64 - (cells - 1).max(1).leading_zeros();
        let level = level.min(15);
        Mesh {
            level,
            side: 1 << level,
            dp: input.dp,
            origin: input.origin,
        }
    }

    /// Cell of a point, clamped into the root square.
    fn cell(&self, (x, y): (f64, f64)) -> (u32, u32) {
        let f = |v: f64, o: f64| {
            let c = ((v - o) / self.dp).floor();
            c.clamp(0.0, (self.side - 1) as f64) as u32
        };
        (f(x, self.origin.0), f(y, self.origin.1))
    }

    fn centre(&self, key: u32) -> (f64, f64) {
        let (cx, cy) = crate::sph::grid::demorton(key);
        (
            self.origin.0 + (cx as f64 + 0.5) * self.dp,
            self.origin.1 + (cy as f64 + 0.5) * self.dp,
        )
    }

    fn len(&self) -> usize {
        (self.side as usize) * (self.side as usize)
    }

    /// The 8 neighbours of a cell inside the square (fewer at the edges), as Morton keys.
    fn neighbours(&self, key: u32, mut f: impl FnMut(u32)) {
        let (cx, cy) = crate::sph::grid::demorton(key);
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                if dx == 0 && dy == 0 {
                    continue;
                }
                let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                if x < 0 || y < 0 || x >= self.side as i64 || y >= self.side as i64 {
                    continue;
                }
                f(crate::sph::grid::morton(x as u32, y as u32));
            }
        }
    }

    /// True where the cell has all 8 neighbours inside the square.
    fn interior(&self, key: u32) -> bool {
        let (cx, cy) = crate::sph::grid::demorton(key);
        cx > 0 && cy > 0 && cx + 1 < self.side && cy + 1 < self.side
    }
}

/// Deepest leaves by counts per dp cell: a cell is a deepest leaf when its 2 dp parent holds two
/// or more normal particles (indexed by Morton key).
fn deepest_by_mesh(mesh: &Mesh, cells: &[u32]) -> Vec<bool> {
    let mut count = vec![0u32; mesh.len()];
    for &c in cells {
        count[c as usize] += 1;
    }
    let mut deep = vec![false; mesh.len()];
    if mesh.level == 0 {
        return deep;
    }
    // the four children of a parent are consecutive Morton keys
    for parent in 0..mesh.len() / 4 {
        let s: u32 = count[4 * parent..4 * parent + 4].iter().sum();
        if s >= 2 {
            deep[4 * parent..4 * parent + 4].fill(true);
        }
    }
    deep
}

/// Deepest leaves by the paper's explicit quadtree: split a node while it holds more than one
/// normal particle, down to the dp level; mark the leaves of that level.
fn deepest_by_quadtree(mesh: &Mesh, cells: &[u32]) -> Vec<bool> {
    let mut deep = vec![false; mesh.len()];
    // a node: (level, Morton key prefix at that level, the points it holds)
    let mut stack: Vec<(u32, u32, Vec<u32>)> = vec![(0, 0, cells.to_vec())];
    while let Some((level, prefix, pts)) = stack.pop() {
        if pts.len() <= 1 {
            continue; // a leaf shallower than the deepest level (or an empty one)
        }
        if level == mesh.level {
            continue; // cannot happen: the parent marked it
        }
        let shift = 2 * (mesh.level - level - 1);
        let mut children: [Vec<u32>; 4] = Default::default();
        for &c in &pts {
            children[((c >> shift) & 3) as usize].push(c);
        }
        for (q, child) in children.into_iter().enumerate() {
            let key = (prefix << 2) | q as u32;
            if level + 1 == mesh.level {
                deep[key as usize] = true; // a leaf of the deepest level, whatever it holds
            } else {
                stack.push((level + 1, key, child));
            }
        }
    }
    deep
}

/// Runs the detection.
pub fn detect(input: &Input, method: Method) -> Detection {
    let mesh = Mesh::new(input);
    let cell_of: Vec<u32> = input
        .points
        .iter()
        .map(|&p| {
            let (cx, cy) = mesh.cell(p);
            crate::sph::grid::morton(cx, cy)
        })
        .collect();
    let deep = match method {
        Method::Mesh => deepest_by_mesh(&mesh, &cell_of),
        Method::Quadtree => deepest_by_quadtree(&mesh, &cell_of),
    };
    let deepest_leaves = deep.iter().filter(|&&d| d).count();
    // thinning: drop every deepest leaf with a neighbour that is not a deepest leaf (a
    // shallower leaf, or outside the root square), all at once
    let keep: Vec<bool> = (0..mesh.len() as u32)
        .map(|k| {
            if !deep[k as usize] || !mesh.interior(k) {
                return false;
            }
            let mut all = true;
            mesh.neighbours(k, |n| all &= deep[n as usize]);
            all
        })
        .collect();
    let kept = keep.iter().filter(|&&d| d).count();
    // bundles: 8-connected components in Morton order, by an iterative flood fill
    const NONE: u32 = u32::MAX;
    let mut label = vec![NONE; mesh.len()];
    let mut bundles: Vec<Bundle> = vec![];
    let mut queue = VecDeque::new();
    for k in 0..mesh.len() as u32 {
        if !keep[k as usize] || label[k as usize] != NONE {
            continue;
        }
        let id = bundles.len() as u32;
        let mut leaves = vec![];
        label[k as usize] = id;
        queue.push_back(k);
        while let Some(c) = queue.pop_front() {
            leaves.push(c);
            mesh.neighbours(c, |n| {
                if keep[n as usize] && label[n as usize] == NONE {
                    label[n as usize] = id;
                    queue.push_back(n);
                }
            });
        }
        leaves.sort_unstable();
        let (mut sx, mut sy) = (0.0, 0.0);
        for &l in &leaves {
            let (x, y) = mesh.centre(l);
            sx += x;
            sy += y;
        }
        let n = leaves.len() as f64;
        bundles.push(Bundle {
            leaves,
            centre: (sx / n, sy / n),
            region: vec![],
            members: vec![],
        });
    }
    // membership: each thinned bundle grown by one leaf within the deepest leaves, clipped by
    // its Voronoi region on the dp mesh (the cell goes to its nearest temporary centre)
    let centres: Vec<(f64, f64)> = bundles.iter().map(|b| b.centre).collect();
    let sites = Sites::new(&centres, input.dp);
    let mut owner = vec![NONE; mesh.len()];
    for (b, bundle) in bundles.iter().enumerate() {
        let mut claim = |c: u32| {
            if !deep[c as usize] || owner[c as usize] != NONE {
                return;
            }
            // a cell claimed by two grown bundles goes to the nearer site; one claimed by a
            // bundle whose site is not its nearest is clipped
            let nearest = sites.nearest(mesh.centre(c));
            let grown_from = |n: usize| {
                label[c as usize] == n as u32 || {
                    let mut t = false;
                    mesh.neighbours(c, |m| t |= label[m as usize] == n as u32);
                    t
                }
            };
            if nearest == b || grown_from(nearest) {
                owner[c as usize] = nearest as u32;
            }
        };
        for &l in &bundle.leaves {
            claim(l);
            mesh.neighbours(l, &mut claim);
        }
    }
    for k in 0..mesh.len() as u32 {
        let o = owner[k as usize];
        if o != NONE {
            bundles[o as usize].region.push(k);
        }
    }
    for (i, &c) in cell_of.iter().enumerate() {
        let o = owner[c as usize];
        if o != NONE {
            bundles[o as usize].members.push(i);
        }
    }
    Detection {
        side: mesh.side,
        bundles,
        deepest_leaves,
        thinned: deepest_leaves - kept,
    }
}

/// The Voronoi region of every dp cell of the root square (the index of the nearest temporary
/// centre, lowest index on ties), row-major (y then x), for frames and the contour circulation.
pub fn voronoi(input: &Input, centres: &[(f64, f64)]) -> (u32, Vec<u32>) {
    let mesh = Mesh::new(input);
    let sites = Sites::new(centres, input.dp);
    let side = mesh.side;
    let mut out = vec![u32::MAX; (side as usize) * (side as usize)];
    if centres.is_empty() {
        return (side, out);
    }
    for cy in 0..side {
        for cx in 0..side {
            let c = (
                mesh.origin.0 + (cx as f64 + 0.5) * mesh.dp,
                mesh.origin.1 + (cy as f64 + 0.5) * mesh.dp,
            );
            out[(cy * side + cx) as usize] = sites.nearest(c) as u32;
        }
    }
    (side, out)
}

/// Which dp cells of the root square hold at least one of `input.points`, row-major (y then x).
pub fn occupied(input: &Input) -> (u32, Vec<bool>) {
    let mesh = Mesh::new(input);
    let side = mesh.side;
    let mut out = vec![false; (side as usize) * (side as usize)];
    for &p in input.points {
        let (cx, cy) = mesh.cell(p);
        out[(cy * side + cx) as usize] = true;
    }
    (side, out)
}

/// Nearest-site lookup on a bucket grid of about one site per bucket.
struct Sites<'a> {
    centres: &'a [(f64, f64)],
    grid: Buckets,
}

impl<'a> Sites<'a> {
    fn new(centres: &'a [(f64, f64)], dp: f64) -> Self {
        let n = centres.len();
        let grid = Buckets::new(
            n,
            |k| centres[k],
            |(x0, y0, x1, y1)| {
                let area = ((x1 - x0) * (y1 - y0)).max(dp * dp);
                (area / n.max(1) as f64).sqrt().max(dp)
            },
        );
        Sites { centres, grid }
    }

    /// Index of the site nearest to `q` (lowest index on ties); 0 when there is none. The
    /// search starts from the bucket nearest to `q` inside the grid and widens ring by ring;
    /// sites beyond ring r are at least r buckets away, so it stops once the best is nearer.
    fn nearest(&self, (qx, qy): (f64, f64)) -> usize {
        if self.centres.is_empty() {
            return 0;
        }
        let g = &self.grid;
        let (bx, by) = g.of(qx, qy);
        let (bx, by) = (bx.clamp(0, g.nx - 1), by.clamp(0, g.ny - 1));
        let mut best = (f64::MAX, usize::MAX);
        let mut ring = 0i64;
        loop {
            let (ylo, yhi) = ((by - ring).max(0), (by + ring).min(g.ny - 1));
            let (xlo, xhi) = ((bx - ring).max(0), (bx + ring).min(g.nx - 1));
            for y in ylo..=yhi {
                let mut visit = |x: i64| {
                    for &i in g.items(x, y) {
                        let (cx, cy) = self.centres[i as usize];
                        let d = (cx - qx).powi(2) + (cy - qy).powi(2);
                        let i = i as usize;
                        if d < best.0 || (d == best.0 && i < best.1) {
                            best = (d, i);
                        }
                    }
                };
                if (y - by).abs() == ring {
                    (xlo..=xhi).for_each(&mut visit);
                } else {
                    // only the ring's two ends on this row
                    if bx - ring >= xlo {
                        visit(bx - ring);
                    }
                    if ring > 0 && bx + ring <= xhi {
                        visit(bx + ring);
                    }
                }
            }
            let covered = xlo == 0 && ylo == 0 && xhi == g.nx - 1 && yhi == g.ny - 1;
            if best.1 != usize::MAX && (best.0.sqrt() <= ring as f64 * g.cell || covered) {
                return best.1;
            }
            if covered {
                return 0;
            }
            ring += 1;
        }
    }
}
