//! Diagnostics of a snapshot that the frames, the Rerun recording and the metrics read: the
//! normal-particle clusters, each particle's circulation, the rotational force of Tsuzuki (2021)
//! Eq. (8) on the normal particles, and coarse-grid mean velocities. One function per quantity;
//! [`Diagnostics`] holds one output step's snapshot and computes each quantity at most once, on
//! first use, for every reader of that step.

use std::cell::OnceCell;
use std::collections::HashMap;

use crate::analysis::clustering::{components, sizes};
use crate::sph::kernel::CubicSpline;
use crate::sph::state::{Kind, Snapshot};
use crate::sph::terms::rotational_viscosity_tsuzuki2021::curl_pair;

/// What the diagnostics of a scene are computed with (CGS).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Particle spacing dp (cm).
    pub dp: f64,
    /// Smoothing length h (cm).
    pub h: f64,
    /// Spin ω0 of normal and wall particles (rad/s); 0 without two-fluid physics.
    pub spin: f64,
    /// Quantum of circulation κ (cm²/s) of a two-fluid scene, the unit of cluster circulations.
    pub kappa: Option<f64>,
    /// 2ηr/ρn (cm²/s) of the rotational force, when the scene turns that term on.
    pub rotational: Option<f64>,
    /// Speed that scales speed colours and arrows (cm/s).
    pub reference_speed: f64,
    /// Normal particles closer than this form one cluster (cm).
    pub cluster_link: f64,
    /// Smallest cluster (particles) that gets an id.
    pub cluster_min: usize,
}

/// One output step's snapshot with its diagnostics, each computed once, when first asked for.
pub struct Diagnostics<'a> {
    pub snapshot: &'a Snapshot,
    pub params: Params,
    /// The solver's own clusters and their forces with qκ (scenes with vortex dynamics); the
    /// snapshot is in id order, so a member id is its snapshot index.
    pub vortices: Option<(&'a crate::vortex::VortexState, f64)>,
    clusters: OnceCell<Vec<usize>>,
    circulation: OnceCell<Vec<f64>>,
    rotational: OnceCell<Option<Vec<(f64, f64)>>>,
}

impl<'a> Diagnostics<'a> {
    pub fn new(snapshot: &'a Snapshot, params: Params) -> Self {
        Diagnostics {
            snapshot,
            params,
            vortices: None,
            clusters: OnceCell::new(),
            circulation: OnceCell::new(),
            rotational: OnceCell::new(),
        }
    }

    /// With the solver's vortex state and qκ.
    pub fn with_vortices(mut self, v: Option<(&'a crate::vortex::VortexState, f64)>) -> Self {
        self.vortices = v;
        self
    }

    /// [`cluster_ids`] with the scene's link and smallest size.
    pub fn cluster_ids(&self) -> &[usize] {
        self.clusters.get_or_init(|| {
            cluster_ids(
                self.snapshot,
                self.params.cluster_link,
                self.params.cluster_min,
            )
        })
    }

    /// Number of clusters (the largest id).
    pub fn cluster_count(&self) -> usize {
        self.cluster_ids().iter().copied().max().unwrap_or(0)
    }

    /// [`particle_circulation`] at the scene's spin.
    pub fn circulation(&self) -> &[f64] {
        self.circulation
            .get_or_init(|| particle_circulation(self.snapshot, self.params.spin))
    }

    /// [`rotational_force`], when the scene turns the rotational force on.
    pub fn rotational_force(&self) -> Option<&[(f64, f64)]> {
        self.rotational
            .get_or_init(|| {
                let p = &self.params;
                p.rotational
                    .map(|coef| rotational_force(self.snapshot, p.h, p.spin, coef))
            })
            .as_deref()
    }
}

/// Normal-particle clusters: an id per particle (0 = none) for groups of at least `min`
/// particles linked within `link` (cm), numbered from 1 in order of their first particle.
pub fn cluster_ids(s: &Snapshot, link: f64, min: usize) -> Vec<usize> {
    let idx: Vec<usize> = (0..s.x.len())
        .filter(|&k| s.kind[k] == Kind::Normal)
        .collect();
    let pts: Vec<(f64, f64)> = idx.iter().map(|&k| (s.x[k], s.y[k])).collect();
    let comp = components(&pts, link);
    let size = sizes(&comp);
    let mut renumber = vec![0usize; size.len()];
    let mut next = 0;
    for &c in &comp {
        if size[c as usize] >= min && renumber[c as usize] == 0 {
            next += 1;
            renumber[c as usize] = next;
        }
    }
    let mut ids = vec![0usize; s.x.len()];
    for (j, &k) in idx.iter().enumerate() {
        ids[k] = renumber[comp[j] as usize];
    }
    ids
}

/// Circulation 2ωm/ρ of each particle (cm²/s): ω0 on normal particles, 0 elsewhere.
pub fn particle_circulation(s: &Snapshot, spin: f64) -> Vec<f64> {
    (0..s.x.len())
        .map(|k| {
            if s.kind[k] == Kind::Normal {
                2.0 * spin * s.mass[k] / s.rho[k]
            } else {
                0.0
            }
        })
        .collect()
}

/// The rotational force per unit mass, 2ηr/ρn ∇×ω (cm/s²), on every normal particle (0 on the
/// others): the solver's pair term (`sph::terms::rotational_viscosity`) summed over each normal
/// particle's neighbours within 2h, found on a cell grid of the snapshot; `coef` is 2ηr/ρn.
pub fn rotational_force(s: &Snapshot, h: f64, spin: f64, coef: f64) -> Vec<(f64, f64)> {
    let k = CubicSpline::<f64>::new(h);
    let cell = 2.0 * h;
    let key = |x: f64, y: f64| ((x / cell).floor() as i64, (y / cell).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for j in 0..s.x.len() {
        grid.entry(key(s.x[j], s.y[j])).or_default().push(j);
    }
    let spin_of = |kind: Kind| if kind == Kind::Superfluid { 0.0 } else { spin };
    (0..s.x.len())
        .map(|i| {
            if s.kind[i] != Kind::Normal {
                return (0.0, 0.0);
            }
            let (cx, cy) = key(s.x[i], s.y[i]);
            let (mut ax, mut ay) = (0.0, 0.0);
            for oy in -1..=1 {
                for ox in -1..=1 {
                    for &j in grid
                        .get(&(cx + ox, cy + oy))
                        .map(Vec::as_slice)
                        .unwrap_or(&[])
                    {
                        let (dx, dy) = (s.x[i] - s.x[j], s.y[i] - s.y[j]);
                        let r = dx.hypot(dy);
                        if j == i || r >= 2.0 * h {
                            continue;
                        }
                        let vol = s.mass[j] / s.rho[j];
                        let (a, b) =
                            curl_pair(vol, k.grad_factor(r), dx, dy, spin + spin_of(s.kind[j]));
                        ax += a;
                        ay += b;
                    }
                }
            }
            (coef * ax, coef * ay)
        })
        .collect()
}

/// A grid of square cells whose top-left corner is `origin` (x, y_top in cm), `nx` × `ny` cells
/// of `cell` cm, rows counted downwards (as pixels are).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellGrid {
    pub origin: (f64, f64),
    pub cell: f64,
    pub nx: usize,
    pub ny: usize,
}

impl CellGrid {
    /// The bounding box of all particles padded by `pad` cm on each side, `nx` cells across; as
    /// many rows as the box needs (at least one). A snapshot without particles gets the unit box.
    pub fn fit(s: &Snapshot, pad: f64, nx: usize) -> CellGrid {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for k in 0..s.x.len() {
            x0 = x0.min(s.x[k]);
            x1 = x1.max(s.x[k]);
            y0 = y0.min(s.y[k]);
            y1 = y1.max(s.y[k]);
        }
        if s.x.is_empty() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
        let cell = (x1 - x0) / nx as f64;
        let ny = ((y1 - y0) / cell).ceil().max(1.0) as usize;
        CellGrid {
            origin: (x0, y1),
            cell,
            nx,
            ny,
        }
    }
}

/// Mean velocity of the fluid particles in each cell of `grid`; cells with fewer than 3
/// particles are left out. Returns (centre x, centre y, vx, vy) in cm and cm/s, row by row.
pub fn velocity_grid(s: &Snapshot, grid: &CellGrid) -> Vec<(f64, f64, f64, f64)> {
    let (nx, ny) = (grid.nx, grid.ny);
    let ((x0, y_top), cell) = (grid.origin, grid.cell);
    let mut acc = vec![(0.0, 0.0, 0u32); nx * ny];
    for k in 0..s.x.len() {
        if !s.kind[k].is_fluid() {
            continue;
        }
        let (i, j) = ((s.x[k] - x0) / cell, (y_top - s.y[k]) / cell);
        if i < 0.0 || j < 0.0 || i >= nx as f64 || j >= ny as f64 {
            continue;
        }
        let a = &mut acc[j as usize * nx + i as usize];
        a.0 += s.vx[k];
        a.1 += s.vy[k];
        a.2 += 1;
    }
    let mut out = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (sx, sy, m) = acc[j * nx + i];
            if m >= 3 {
                let centre = (
                    x0 + (i as f64 + 0.5) * cell,
                    y_top - (j as f64 + 0.5) * cell,
                );
                out.push((centre.0, centre.1, sx / m as f64, sy / m as f64));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A snapshot of the given particles: (kind, x, y, vx, vy), mass 2 g/cm, density 4 g/cm³.
    fn snapshot(parts: &[(Kind, f64, f64, f64, f64)]) -> Snapshot {
        let n = parts.len();
        Snapshot {
            kind: parts.iter().map(|p| p.0).collect(),
            x: parts.iter().map(|p| p.1).collect(),
            y: parts.iter().map(|p| p.2).collect(),
            vx: parts.iter().map(|p| p.3).collect(),
            vy: parts.iter().map(|p| p.4).collect(),
            mass: vec![2.0; n],
            rho: vec![4.0; n],
            p: vec![0.0; n],
            interp_vx: parts.iter().map(|p| p.3).collect(),
            interp_vy: parts.iter().map(|p| p.4).collect(),
        }
    }

    const N: Kind = Kind::Normal;
    const S: Kind = Kind::Superfluid;

    /// Two normal particles 1 cm apart on x with a superfluid one 1 cm above the first, h = 1 cm,
    /// V = m/ρ = 1/2: each pair gives V f (ωᵢ + ωⱼ) (dy, −dx) with f = (dW/dr)/r of the cubic
    /// spline (at r = 1, q = 1: σ/(4h²)·(−3)), worked out by hand.
    #[test]
    fn rotational_force_by_hand() {
        let s = snapshot(&[
            (N, 0.0, 0.0, 0.0, 0.0),
            (N, 1.0, 0.0, 0.0, 0.0),
            (S, 0.0, 1.0, 0.0, 0.0),
        ]);
        let (h, spin, coef) = (1.0, 3.0, 0.5);
        let a = rotational_force(&s, h, spin, coef);
        let sigma = 10.0 / (7.0 * std::f64::consts::PI * h * h);
        let f = sigma * 0.25 * (-3.0);
        let vol = 0.5;
        // from particle 1: dx = −1, dy = 0, spin sum 2ω0 → (0, +2ω0 V f); from the superfluid
        // particle 2: dx = 0, dy = −1, spin sum ω0 → (−ω0 V f, 0)
        let want = (coef * -spin * vol * f, coef * 2.0 * spin * vol * f);
        assert!((a[0].0 - want.0).abs() < 1e-12, "{:?} vs {want:?}", a[0]);
        assert!((a[0].1 - want.1).abs() < 1e-12, "{:?} vs {want:?}", a[0]);
        // the second normal particle: −(0, 2ω0 V f) from the first, and from the superfluid one at
        // r = √2 (dx = 1, dy = −1, q = √2: f' = σ/(4h²)·(−3)(2 − √2)²/√2) ω0 V f' (−1, −1)
        let r2 = std::f64::consts::SQRT_2;
        let f2 = sigma * 0.25 * (-3.0) * (2.0 - r2).powi(2) / r2;
        let want = (
            -coef * spin * vol * f2,
            coef * (-2.0 * spin * vol * f - spin * vol * f2),
        );
        assert!((a[1].0 - want.0).abs() < 1e-12, "{:?} vs {want:?}", a[1]);
        assert!((a[1].1 - want.1).abs() < 1e-12, "{:?} vs {want:?}", a[1]);
        // superfluid particles feel none
        assert_eq!(a[2], (0.0, 0.0));
    }

    #[test]
    fn clusters_are_numbered_by_their_first_particle_and_small_ones_dropped() {
        let s = snapshot(&[
            (N, 5.0, 0.0, 0.0, 0.0),
            (N, 0.0, 0.0, 0.0, 0.0),
            (N, 0.9, 0.0, 0.0, 0.0),
            (S, 1.8, 0.0, 0.0, 0.0),
            (N, 5.5, 0.0, 0.0, 0.0),
            (N, 20.0, 0.0, 0.0, 0.0),
        ]);
        // link 1: {0, 4} and {1, 2} are pairs (the superfluid particle links nothing), 5 is alone
        assert_eq!(cluster_ids(&s, 1.0, 2), vec![1, 2, 2, 0, 1, 0]);
        assert_eq!(cluster_ids(&s, 1.0, 3), vec![0; 6]);
    }

    #[test]
    fn circulation_and_the_cached_diagnostics_agree() {
        let s = snapshot(&[(N, 0.0, 0.0, 0.0, 0.0), (S, 1.0, 0.0, 0.0, 0.0)]);
        // 2 ω0 m/ρ = 2 · 3 · 2/4
        assert_eq!(particle_circulation(&s, 3.0), vec![3.0, 0.0]);
        let d = Diagnostics::new(
            &s,
            Params {
                dp: 1.0,
                h: 1.0,
                spin: 3.0,
                kappa: Some(1.0),
                rotational: None,
                reference_speed: 1.0,
                cluster_link: 1.5,
                cluster_min: 1,
            },
        );
        assert_eq!(d.circulation(), &[3.0, 0.0]);
        assert_eq!(d.cluster_count(), 1);
        assert!(d.rotational_force().is_none());
    }

    #[test]
    fn velocity_grid_averages_cells_of_three_or_more() {
        let s = snapshot(&[
            (N, 0.1, 0.9, 1.0, 0.0),
            (S, 0.2, 0.8, 2.0, 0.0),
            (N, 0.3, 0.7, 3.0, 6.0),
            (N, 1.5, 0.5, 9.0, 9.0),
        ]);
        let g = CellGrid {
            origin: (0.0, 1.0),
            cell: 1.0,
            nx: 2,
            ny: 1,
        };
        assert_eq!(velocity_grid(&s, &g), vec![(0.5, 0.5, 2.0, 2.0)]);
        let fit = CellGrid::fit(&s, 0.1, 4);
        // x in [0, 1.6], y in [0.4, 1.0] after padding: 0.4 cm cells, two rows
        assert!(fit.origin.0.abs() < 1e-15 && (fit.origin.1 - 1.0).abs() < 1e-15);
        assert!((fit.cell - 0.4).abs() < 1e-15);
        assert_eq!((fit.nx, fit.ny), (4, 2));
    }
}
