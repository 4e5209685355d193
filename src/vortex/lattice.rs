//! Order of the vortex centres: the hexatic order ψ6 = ⟨|(1/nᵢ) Σⱼ e^{6iθᵢⱼ}|⟩ over the Delaunay
//! neighbours of interior points (not on the convex hull), the number of interior points with a
//! coordination other than 6 (defects), and the mean nearest-neighbour spacing of interior
//! points; with the references of a triangular lattice at Feynman's density and of uniformly
//! random points in the same disc.

use serde::Serialize;

/// Lattice measures of a set of points.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Lattice {
    /// Points measured.
    pub points: usize,
    /// Interior points (not on the hull).
    pub interior: usize,
    /// Mean local |ψ6| over interior points (0 with fewer than 3 points).
    pub psi6: f64,
    /// Interior points with a coordination other than 6.
    pub defects: usize,
    /// Mean nearest-neighbour distance of interior points (cm).
    pub spacing: f64,
}

/// The Delaunay neighbours of every point (empty when the points are fewer than 3 or
/// collinear), and which points lie on the hull.
pub fn delaunay_neighbours(points: &[(f64, f64)]) -> (Vec<Vec<usize>>, Vec<bool>) {
    let n = points.len();
    let mut nb = vec![vec![]; n];
    let mut hull = vec![true; n];
    if n < 3 {
        return (nb, hull);
    }
    let pts: Vec<delaunator::Point> = points
        .iter()
        .map(|&(x, y)| delaunator::Point { x, y })
        .collect();
    let t = delaunator::triangulate(&pts);
    if t.triangles.is_empty() {
        return (nb, hull);
    }
    hull.fill(false);
    for &h in &t.hull {
        hull[h] = true;
    }
    for tri in t.triangles.chunks(3) {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            nb[a].push(b);
            nb[b].push(a);
        }
    }
    for l in &mut nb {
        l.sort_unstable();
        l.dedup();
    }
    (nb, hull)
}

/// Measures a set of points.
pub fn measure(points: &[(f64, f64)]) -> Lattice {
    measure_within(points, (0.0, 0.0), f64::INFINITY)
}

/// Measures a set of points, averaging over the interior points within `radius` of `centre`
/// only (the neighbours come from all points): the order away from a vessel's wall, where a
/// finite lattice turns into rings.
pub fn measure_within(points: &[(f64, f64)], centre: (f64, f64), radius: f64) -> Lattice {
    let (nb, hull) = delaunay_neighbours(points);
    let mut l = Lattice {
        points: points.len(),
        ..Default::default()
    };
    let (mut psi, mut spacing) = (0.0, 0.0);
    for i in 0..points.len() {
        let far = (points[i].0 - centre.0).hypot(points[i].1 - centre.1) > radius;
        if hull[i] || nb[i].is_empty() || far {
            continue;
        }
        l.interior += 1;
        let (xi, yi) = points[i];
        let (mut re, mut im, mut dmin) = (0.0, 0.0, f64::MAX);
        for &j in &nb[i] {
            let (dx, dy) = (points[j].0 - xi, points[j].1 - yi);
            let th = 6.0 * dy.atan2(dx);
            re += th.cos();
            im += th.sin();
            dmin = dmin.min((dx * dx + dy * dy).sqrt());
        }
        let k = nb[i].len() as f64;
        psi += (re * re + im * im).sqrt() / k;
        spacing += dmin;
        if nb[i].len() != 6 {
            l.defects += 1;
        }
    }
    if l.interior > 0 {
        l.psi6 = psi / l.interior as f64;
        l.spacing = spacing / l.interior as f64;
    }
    l
}

/// The spacing of a triangular lattice of density n = 2Ω/κ: b = (2/(√3 n))^½ = (κ/(√3 Ω))^½.
pub fn triangular_spacing(omega: f64, kappa: f64) -> f64 {
    (kappa / (3f64.sqrt() * omega.abs())).sqrt()
}

/// `n` points uniformly random in a disc of radius `r` about the origin (seeded).
pub fn random_disc(n: usize, r: f64, seed: u64) -> Vec<(f64, f64)> {
    let mut rng = crate::sph::rng::SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let (a, b) = (rng.next_f64(), rng.next_f64());
            let (rr, th) = (r * a.sqrt(), 2.0 * std::f64::consts::PI * b);
            (rr * th.cos(), rr * th.sin())
        })
        .collect()
}

/// The measures of `n` uniformly random points in a disc of radius `r` (seeded), the baseline
/// that no order gives.
pub fn random_reference(n: usize, r: f64, seed: u64) -> Lattice {
    measure(&random_disc(n, r, seed))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn triangular(n: i64, b: f64) -> Vec<(f64, f64)> {
        let mut v = vec![];
        for j in -n..=n {
            for i in -n..=n {
                let x = b * (i as f64 + 0.5 * (j.rem_euclid(2)) as f64);
                let y = b * 3f64.sqrt() / 2.0 * j as f64;
                // a tiny shear so that no four points are cocircular
                v.push((x + 1e-9 * y, y));
            }
        }
        v
    }

    #[test]
    fn triangular_lattice_is_ordered() {
        let pts = triangular(6, 0.01);
        let l = measure(&pts);
        // the patch's jagged rows give the points next to the hull sliver triangles
        assert!(l.psi6 > 0.97, "{l:?}");
        assert!((l.spacing - 0.01).abs() < 1e-6, "{l:?}");
        let (nb, _) = delaunay_neighbours(&pts);
        for (i, p) in pts.iter().enumerate() {
            if p.0.hypot(p.1) < 0.04 {
                assert_eq!(nb[i].len(), 6, "point {p:?}");
            }
        }
    }

    #[test]
    fn random_points_are_not() {
        let l = random_reference(300, 0.1, 3);
        assert!(l.psi6 < 0.6, "{l:?}");
        assert!(l.defects > l.interior / 3, "{l:?}");
    }
}
