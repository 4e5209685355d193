//! Clustering of the normal particles as a number (SPEC §2): the size-weighted mean size
//! Σ s² / Σ s of the groups connected within 1.5 dp, against the same measure after shuffling the
//! species labels over the same positions, and after shuffling them only within radial rings
//! (which keeps any radial segregation). A lattice is no baseline: its diagonal neighbours at
//! 1.41 dp inflate any 1.5 dp linking.

use std::collections::HashMap;

use crate::sph::rng::SplitMix64;
use crate::sph::state::{Kind, Snapshot};

/// The measure and its two baselines.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Clustering {
    pub measure: f64,
    pub shuffled: f64,
    pub rings: f64,
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// The groups of `points` linked within `link` (union–find over a cell grid): a group id per
/// point, numbered 0, 1, ... in the order of each group's first point.
pub fn components(points: &[(f64, f64)], link: f64) -> Vec<u32> {
    let cell = |x: f64| (x / link).floor() as i64;
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (k, &(x, y)) in points.iter().enumerate() {
        grid.entry((cell(x), cell(y))).or_default().push(k);
    }
    let mut parent: Vec<usize> = (0..points.len()).collect();
    let l2 = link * link;
    for (k, &(x, y)) in points.iter().enumerate() {
        let (cx, cy) = (cell(x), cell(y));
        for oy in -1..=1 {
            for ox in -1..=1 {
                if let Some(list) = grid.get(&(cx + ox, cy + oy)) {
                    for &j in list {
                        if j > k {
                            let (dx, dy) = (points[j].0 - x, points[j].1 - y);
                            if dx * dx + dy * dy < l2 {
                                let (a, b) = (find(&mut parent, k), find(&mut parent, j));
                                if a != b {
                                    parent[a.max(b)] = a.min(b);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    let mut id: HashMap<usize, u32> = HashMap::new();
    (0..points.len())
        .map(|k| {
            let root = find(&mut parent, k);
            let next = id.len() as u32;
            *id.entry(root).or_insert(next)
        })
        .collect()
}

/// Group sizes from `components` ids.
pub fn sizes(ids: &[u32]) -> Vec<usize> {
    let mut v = vec![0usize; ids.iter().map(|&i| i as usize + 1).max().unwrap_or(0)];
    for &i in ids {
        v[i as usize] += 1;
    }
    v
}

/// Σ s²/Σ s of the groups of `points` linked within `link`.
pub fn size_weighted_mean_size(points: &[(f64, f64)], link: f64) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    let (s1, s2) = sizes(&components(points, link))
        .iter()
        .fold((0.0, 0.0), |(a, b), &s| (a + s as f64, b + (s * s) as f64));
    s2 / s1
}

fn shuffle(v: &mut [bool], rng: &mut SplitMix64) {
    for i in (1..v.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
}

fn measure_of(pos: &[(f64, f64)], normal: &[bool], link: f64) -> f64 {
    let pts: Vec<(f64, f64)> = pos
        .iter()
        .zip(normal)
        .filter(|(_, n)| **n)
        .map(|(p, _)| *p)
        .collect();
    size_weighted_mean_size(&pts, link)
}

/// The measure of the normal fluid particles and its baselines (means over `shuffles` draws
/// from a generator seeded with `seed`); rings are `ring_width` wide about the origin.
pub fn clustering(
    s: &Snapshot,
    dp: f64,
    ring_width: f64,
    shuffles: usize,
    seed: u64,
) -> Clustering {
    let link = 1.5 * dp;
    let idx: Vec<usize> = (0..s.x.len()).filter(|&k| s.kind[k].is_fluid()).collect();
    let pos: Vec<(f64, f64)> = idx.iter().map(|&k| (s.x[k], s.y[k])).collect();
    let normal: Vec<bool> = idx.iter().map(|&k| s.kind[k] == Kind::Normal).collect();
    let measure = measure_of(&pos, &normal, link);
    let mut rng = SplitMix64::new(seed ^ 0x5eed_c1a5);
    let mut shuffled = 0.0;
    let mut rings = 0.0;
    let ring_of: Vec<usize> = pos
        .iter()
        .map(|(x, y)| (x.hypot(*y) / ring_width) as usize)
        .collect();
    let nrings = ring_of.iter().copied().max().unwrap_or(0) + 1;
    let mut members: Vec<Vec<usize>> = vec![vec![]; nrings];
    for (k, &r) in ring_of.iter().enumerate() {
        members[r].push(k);
    }
    for _ in 0..shuffles {
        let mut lab = normal.clone();
        shuffle(&mut lab, &mut rng);
        shuffled += measure_of(&pos, &lab, link);
        let mut lab = normal.clone();
        for m in &members {
            let mut sub: Vec<bool> = m.iter().map(|&k| normal[k]).collect();
            shuffle(&mut sub, &mut rng);
            for (&k, v) in m.iter().zip(sub) {
                lab[k] = v;
            }
        }
        rings += measure_of(&pos, &lab, link);
    }
    let n = shuffles.max(1) as f64;
    Clustering {
        measure,
        shuffled: shuffled / n,
        rings: rings / n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_and_weighting() {
        // a pair and a triple, far apart: (4 + 9)/5
        let pts = [
            (0.0, 0.0),
            (1.0, 0.0),
            (10.0, 0.0),
            (11.0, 0.0),
            (11.0, 1.4),
        ];
        assert!((size_weighted_mean_size(&pts, 1.5) - 13.0 / 5.0).abs() < 1e-12);
        // diagonal lattice neighbours (1.41) link at 1.5
        assert_eq!(size_weighted_mean_size(&[(0.0, 0.0), (1.0, 1.0)], 1.5), 2.0);
    }

    /// A compact blob of normal particles on a lattice of superfluid ones clusters well above
    /// both baselines; randomly placed labels do not.
    #[test]
    fn compact_blob_beats_baselines() {
        let mut s = Snapshot::default();
        let mut rng = SplitMix64::new(3);
        for j in -30..30 {
            for i in -30..30 {
                let (x, y) = (i as f64, j as f64);
                let blob = ((x - 10.0).powi(2) + y * y).sqrt() < 4.0
                    || ((x + 12.0).powi(2) + (y - 5.0).powi(2)).sqrt() < 4.0;
                let normal = blob || rng.next_f64() < 0.02;
                s.kind.push(if normal {
                    Kind::Normal
                } else {
                    Kind::Superfluid
                });
                s.x.push(x);
                s.y.push(y);
            }
        }
        let c = clustering(&s, 1.0, 3.0, 3, 1);
        assert!(
            c.measure > 5.0 * c.shuffled && c.measure > 5.0 * c.rings,
            "{c:?}"
        );
    }
}
