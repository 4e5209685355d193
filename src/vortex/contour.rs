//! The `contour` reading of Γ (SPEC §2, Eq. 16): the line integral of the superfluid velocity
//! around each cluster's Voronoi cell on the dp mesh, so that by Stokes the cells' circulations
//! add up to the circulation around the fluid (2Ω times its area in rigid rotation).
//!
//! At a detection, each cluster's cell is the set of dp cells of the fluid (cells with a fluid
//! particle) nearest to its temporary centre; its boundary is stored as edges (midpoint and
//! counter-clockwise tangent). Every step, Γ = Σ v_s(m)·t dp over the edges, with v_s the
//! Shepard-interpolated velocity of the superfluid particles within 2h of the midpoint.

use serde::{Deserialize, Serialize};

use super::buckets::Buckets;
use crate::sph::kernel::CubicSpline;

/// One edge of a cell boundary: midpoint (cm) and unit tangent along the counter-clockwise
/// traversal.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Edge {
    pub x: f64,
    pub y: f64,
    pub tx: f64,
    pub ty: f64,
}

/// The boundary edges of every site's Voronoi cell, clipped to the fluid cells. `owner` is the
/// nearest site of every dp cell (row-major, `side` × `side`, from `detect::voronoi`), `fluid`
/// whether the cell holds a fluid particle.
pub fn cell_edges(
    side: u32,
    owner: &[u32],
    fluid: &[bool],
    origin: (f64, f64),
    dp: f64,
    sites: usize,
) -> Vec<Vec<Edge>> {
    let mut out = vec![vec![]; sites];
    let n = side as i64;
    let at = |x: i64, y: i64| -> Option<u32> {
        if x < 0 || y < 0 || x >= n || y >= n {
            return None;
        }
        let k = (y * n + x) as usize;
        fluid[k].then_some(owner[k])
    };
    for y in 0..n {
        for x in 0..n {
            let Some(o) = at(x, y) else { continue };
            if o as usize >= sites {
                continue;
            }
            let (cx, cy) = (
                origin.0 + (x as f64 + 0.5) * dp,
                origin.1 + (y as f64 + 0.5) * dp,
            );
            // (neighbour offset, tangent of the shared edge traversed counter-clockwise)
            for (dx, dy, tx, ty) in [
                (1, 0, 0.0, 1.0),
                (-1, 0, 0.0, -1.0),
                (0, 1, -1.0, 0.0),
                (0, -1, 1.0, 0.0),
            ] {
                if at(x + dx, y + dy) != Some(o) {
                    out[o as usize].push(Edge {
                        x: cx + 0.5 * dx as f64 * dp,
                        y: cy + 0.5 * dy as f64 * dp,
                        tx,
                        ty,
                    });
                }
            }
        }
    }
    out
}

/// Superfluid particles binned for point interpolation.
pub struct Superfluid<'a> {
    x: &'a [f64],
    y: &'a [f64],
    vx: &'a [f64],
    vy: &'a [f64],
    vol: &'a [f64],
    grid: Buckets,
    kernel: CubicSpline<f64>,
}

impl<'a> Superfluid<'a> {
    /// Bins the superfluid particles (positions, velocities, volumes) into cells of 2h.
    pub fn new(
        x: &'a [f64],
        y: &'a [f64],
        vx: &'a [f64],
        vy: &'a [f64],
        vol: &'a [f64],
        h: f64,
    ) -> Self {
        Superfluid {
            x,
            y,
            vx,
            vy,
            vol,
            grid: Buckets::new(x.len(), |k| (x[k], y[k]), |_| 2.0 * h),
            kernel: CubicSpline::new(h),
        }
    }

    /// The Shepard-interpolated superfluid velocity at (px, py); zero where no superfluid
    /// particle lies within 2h.
    pub fn velocity(&self, px: f64, py: f64) -> (f64, f64) {
        let g = &self.grid;
        let (bx, by) = g.of(px, py);
        let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for y in (by - 1).max(0)..=(by + 1).min(g.ny - 1) {
            for x in (bx - 1).max(0)..=(bx + 1).min(g.nx - 1) {
                for &k in g.items(x, y) {
                    let k = k as usize;
                    let r = (self.x[k] - px).hypot(self.y[k] - py);
                    let w = self.kernel.w(r) * self.vol[k];
                    sw += w;
                    sx += w * self.vx[k];
                    sy += w * self.vy[k];
                }
            }
        }
        if sw > 0.0 {
            (sx / sw, sy / sw)
        } else {
            (0.0, 0.0)
        }
    }

    /// ∮ v_s · dl over a cell's edges (cm²/s).
    pub fn circulation(&self, edges: &[Edge], dp: f64) -> f64 {
        edges
            .iter()
            .map(|e| {
                let (vx, vy) = self.velocity(e.x, e.y);
                (vx * e.tx + vy * e.ty) * dp
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// In a rigidly rotating superfluid the cells' circulations are 2Ω times their areas, and
    /// they add up to 2Ω times the fluid's area.
    #[test]
    fn rigid_rotation_gives_two_omega_times_the_area() {
        let (dp, omega, side) = (0.01, 3.0, 64u32);
        let origin = (-0.32, -0.32);
        let (mut x, mut y, mut vx, mut vy, mut vol) = (vec![], vec![], vec![], vec![], vec![]);
        let mut fluid = vec![false; (side * side) as usize];
        for j in 0..side {
            for i in 0..side {
                let (px, py) = (
                    origin.0 + (i as f64 + 0.5) * dp,
                    origin.1 + (j as f64 + 0.5) * dp,
                );
                if px.hypot(py) < 0.25 {
                    x.push(px);
                    y.push(py);
                    vx.push(-omega * py);
                    vy.push(omega * px);
                    vol.push(dp * dp);
                    fluid[(j * side + i) as usize] = true;
                }
            }
        }
        let sites = [(-0.1, 0.0), (0.1, 0.05), (0.0, -0.12)];
        let owner: Vec<u32> = (0..side * side)
            .map(|k| {
                let (i, j) = (k % side, k / side);
                let (px, py) = (
                    origin.0 + (i as f64 + 0.5) * dp,
                    origin.1 + (j as f64 + 0.5) * dp,
                );
                (0..3)
                    .min_by(|&a, &b| {
                        let d = |s: (f64, f64)| (s.0 - px).powi(2) + (s.1 - py).powi(2);
                        d(sites[a]).total_cmp(&d(sites[b]))
                    })
                    .unwrap() as u32
            })
            .collect();
        let edges = cell_edges(side, &owner, &fluid, origin, dp, 3);
        let sf = Superfluid::new(&x, &y, &vx, &vy, &vol, 1.2 * dp);
        let mut total = 0.0;
        for (k, e) in edges.iter().enumerate() {
            let area = owner
                .iter()
                .zip(&fluid)
                .filter(|(o, f)| **f && **o == k as u32)
                .count() as f64
                * dp
                * dp;
            let g = sf.circulation(e, dp);
            total += g;
            // interior edges sample the exact field; the outer edge Shepard-averages the rim
            assert!(
                (g / (2.0 * omega * area) - 1.0).abs() < 0.08,
                "cell {k}: {g} vs {}",
                2.0 * omega * area
            );
        }
        let area = fluid.iter().filter(|&&f| f).count() as f64 * dp * dp;
        assert!((total / (2.0 * omega * area) - 1.0).abs() < 0.08, "{total}");
    }
}
