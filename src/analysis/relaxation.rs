//! Is a run's lattice a glass of its own force law, or is it held where it is by the fluid?
//! (`he4sph lattice RUN_DIR`.) The vortex centres of one vortices.csv row are relaxed in place
//! under the point-vortex model of [`crate::vortex::equilibrium`] (Γ = qκ, the Magnus force of
//! V = Ω × r and the repulsion of Eq. 24 with the run's ξh and guard, overdamped) and measured
//! before and after as the runs measure their lattices. If the relaxation orders them from where
//! they are, the force law has no local minimum there, and what keeps the run's vortices
//! disordered is outside it. Beside it, the force that the vortex model leaves on each vortex
//! (|F_Magnus + F_interaction|, vortices.csv) and how much of it persists over a window of rows:
//! a force that persists while the vortex does not move is held by the fluid.

use crate::error::{Error, Result};
use crate::output::table::Table;
use crate::vortex::equilibrium;
use crate::vortex::lattice::{self, Lattice};

/// The run's constants the relaxation needs.
#[derive(Clone, Copy, Debug)]
pub struct Law {
    /// qκ (cm²/s).
    pub q_kappa: f64,
    /// Ω (rad/s).
    pub omega: f64,
    /// ρs (g/cm³).
    pub rho_s: f64,
    /// ξh (cm).
    pub xi_h: f64,
    /// The repulsion's guard d − ξh ≥ dp (cm).
    pub min_gap: f64,
}

/// What [`relax_row`] finds.
#[derive(Clone, Debug)]
pub struct Relaxation {
    /// The row's time (s) and its vortices.
    pub time: f64,
    pub vortices: usize,
    /// The lattice as run, relaxed in place, and relaxed from uniformly random points (seed 11).
    pub before: Lattice,
    pub after: Lattice,
    pub random: Lattice,
    /// Mean displacement of the relaxation, over the triangular spacing b, for all vortices and
    /// for those inside half the outermost radius.
    pub displacement: f64,
    pub inner_displacement: f64,
    /// rms radius of the vortices (cm) before and after.
    pub rms_radius: (f64, f64),
    /// Median over the row's vortices of |F_Magnus + F_interaction| / |F_Magnus|.
    pub residual: f64,
    /// Over the rows of the window: the median over the vortices present in every row of
    /// |mean of F_Magnus + F_interaction| / median of |F_Magnus + F_interaction|, the force in
    /// the vortex's polar frame (radial, azimuthal), which turns with the lattice (1: the same
    /// force all along; ≈ 1/√rows: noise), and how many vortices and rows that is.
    pub persistence: f64,
    pub tracked: usize,
    pub window_rows: usize,
}

fn column(t: &Table, name: &str, path: &str) -> Result<Vec<f64>> {
    if !t.has(name) {
        return Err(Error::Refused(format!(
            "{path}: no column `{name}`; the table was written by another version of he4sph"
        )));
    }
    Ok(t.col(name))
}

/// Relaxes the vortices of the row of `vortices` (vortices.csv) nearest to `time` (the last row
/// when None) for `steps` steps under `law`, and reads the vortex forces over the rows within
/// `window` seconds before it. `path` names the table in errors.
pub fn relax_row(
    vortices: &Table,
    path: &str,
    time: Option<f64>,
    window: f64,
    law: Law,
    steps: usize,
) -> Result<Relaxation> {
    let col = |n: &str| column(vortices, n, path);
    let (t, vortex, id) = (col("time")?, col("vortex")?, col("id")?);
    let (x, y) = (col("x")?, col("y")?);
    let (mx, my) = (col("magnus_x")?, col("magnus_y")?);
    let (ix, iy) = (col("interaction_x")?, col("interaction_y")?);
    let times: Vec<f64> = {
        let mut v: Vec<f64> = t
            .iter()
            .zip(&vortex)
            .filter(|(_, &v)| v == 1.0)
            .map(|(&t, _)| t)
            .collect();
        v.dedup();
        v
    };
    let Some(&last) = times.last() else {
        return Err(Error::Refused(format!(
            "{path}: no vortex (a cluster of Γ ≥ qκ) in any row; nothing to relax"
        )));
    };
    let at = match time {
        None => last,
        Some(want) => *times
            .iter()
            .min_by(|a, b| (*a - want).abs().total_cmp(&(*b - want).abs()))
            .expect("rows"),
    };
    let (t, vortex) = (&t, &vortex);
    let rows_at = |tt: f64| (0..t.len()).filter(move |&k| t[k] == tt && vortex[k] == 1.0);
    let points: Vec<(f64, f64)> = rows_at(at).map(|k| (x[k], y[k])).collect();
    if points.len() < 3 {
        return Err(Error::Refused(format!(
            "{path}: the row at t = {at} s holds {} vortices; a lattice needs at least 3",
            points.len()
        )));
    }
    let inter = equilibrium::interaction(law.q_kappa, law.rho_s, law.xi_h, law.min_gap);
    let omega = law.omega.abs();
    let b = lattice::triangular_spacing(omega, law.q_kappa);
    let mut relaxed = points.clone();
    equilibrium::relax(
        &mut relaxed,
        &inter,
        (law.q_kappa, omega, law.rho_s),
        b,
        steps,
    );
    let mut random = equilibrium::start(points.len(), law.q_kappa, omega, 11);
    equilibrium::relax(
        &mut random,
        &inter,
        (law.q_kappa, omega, law.rho_s),
        b,
        steps,
    );
    let radius = |p: &(f64, f64)| p.0.hypot(p.1);
    let outer = points.iter().map(radius).fold(0.0, f64::max);
    let moved: Vec<(f64, bool)> = points
        .iter()
        .zip(&relaxed)
        .map(|(p, q)| ((q.0 - p.0).hypot(q.1 - p.1) / b, radius(p) < 0.5 * outer))
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let inner: Vec<f64> = moved.iter().filter(|m| m.1).map(|m| m.0).collect();
    let all: Vec<f64> = moved.iter().map(|m| m.0).collect();
    let rms = |p: &[(f64, f64)]| {
        (p.iter().map(|p| p.0 * p.0 + p.1 * p.1).sum::<f64>() / p.len() as f64).sqrt()
    };
    let residual_of = |k: usize| {
        let (fx, fy) = (mx[k] + ix[k], my[k] + iy[k]);
        (fx, fy, mx[k].hypot(my[k]))
    };
    let mut ratios: Vec<f64> = rows_at(at)
        .map(residual_of)
        .filter(|r| r.2 > 0.0)
        .map(|(fx, fy, m)| fx.hypot(fy) / m)
        .collect();
    // persistence over the window: the vortices (by id) present in every row of it
    let window_times: Vec<f64> = times
        .iter()
        .copied()
        .filter(|&tt| tt <= at && tt >= at - window)
        .collect();
    let mut by_id: std::collections::BTreeMap<u64, Vec<(f64, f64)>> = Default::default();
    for &tt in &window_times {
        for k in rows_at(tt) {
            // in the vortex's own polar frame (r̂, θ̂), which turns with the lattice: a force
            // fixed in the turning lattice stays fixed there
            let (fx, fy, _) = residual_of(k);
            let th = y[k].atan2(x[k]);
            let (c, s) = (th.cos(), th.sin());
            by_id
                .entry(id[k] as u64)
                .or_default()
                .push((fx * c + fy * s, -fx * s + fy * c));
        }
    }
    let mut persist: Vec<f64> = by_id
        .values()
        .filter(|f| f.len() == window_times.len() && f.len() > 1)
        .map(|f| {
            let n = f.len() as f64;
            let (sx, sy) = f.iter().fold((0.0, 0.0), |a, g| (a.0 + g.0, a.1 + g.1));
            let mut mags: Vec<f64> = f.iter().map(|g| g.0.hypot(g.1)).collect();
            (sx / n).hypot(sy / n) / median(&mut mags).max(1e-300)
        })
        .collect();
    Ok(Relaxation {
        time: at,
        vortices: points.len(),
        before: lattice::measure(&points),
        after: lattice::measure(&relaxed),
        random: lattice::measure(&random),
        displacement: mean(&all),
        inner_displacement: mean(&inner),
        rms_radius: (rms(&points), rms(&relaxed)),
        residual: median(&mut ratios),
        tracked: persist.len(),
        persistence: median(&mut persist),
        window_rows: window_times.len(),
    })
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

impl Relaxation {
    /// The report `he4sph lattice` prints.
    pub fn text(&self, run: &str, law: &Law, steps: usize) -> String {
        let l = |x: &Lattice| {
            format!(
                "ψ6 {:.3}, {} defects among {} interior vortices",
                x.psi6, x.defects, x.interior
            )
        };
        format!(
            "{run}: the vortices.csv row at t = {:.3} s, {} vortices (Γ ≥ qκ)\n\
             as run:                 {}\n\
             relaxed in place:       {} ({steps} overdamped steps of the point-vortex model: Γ = qκ = {:.3e} cm²/s, Ω = {} rad/s, ξh = {:.3e} cm, guard {:.3e} cm)\n\
             \x20 mean displacement {:.3} b ({:.3} b inside half the outermost radius), b = {:.3e} cm; rms radius {:.4} → {:.4} cm\n\
             relaxed from random:    {} (as many points, seed 11)\n\
             force left by the vortex model, |F_Magnus + F_interaction| / |F_Magnus|: median {:.3}\n\
             \x20 its persistence over the {} rows of the window ({} vortices in all of them): |mean| / median |F| = {:.2} (1: the same force all along; {:.2} for noise)\n",
            self.time,
            self.vortices,
            l(&self.before),
            l(&self.after),
            law.q_kappa,
            law.omega,
            law.xi_h,
            law.min_gap,
            self.displacement,
            self.inner_displacement,
            lattice::triangular_spacing(law.omega.abs(), law.q_kappa),
            self.rms_radius.0,
            self.rms_radius.1,
            l(&self.random),
            self.residual,
            self.window_rows,
            self.tracked,
            self.persistence,
            1.0 / (self.window_rows.max(1) as f64).sqrt(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A triangular lattice at Feynman's density, shaken by a third of its spacing, relaxes back
    /// to order in place (measured: ψ6 0.43 → 0.66, 40 → 18 defects; at 109 points the outer
    /// ring of the equilibrium is not triangular); a row of two vortices is refused; a force that stays the same is
    /// persistent, one that flips sign each row is not.
    #[test]
    fn a_shaken_lattice_relaxes_to_order_and_forces_read_as_persistent_or_not() {
        let (kappa, omega) = (0.003, 5.0);
        let b = lattice::triangular_spacing(omega, kappa);
        let mut rng = crate::sph::rng::SplitMix64::new(3);
        let mut pts = vec![];
        for i in -6i32..=6 {
            for j in -6i32..=6 {
                let (px, py) = (
                    (i as f64 + 0.5 * j as f64) * b,
                    j as f64 * b * 0.75f64.sqrt(),
                );
                if px.hypot(py) < 5.5 * b {
                    let (u, v) = (rng.next_f64() - 0.5, rng.next_f64() - 0.5);
                    pts.push((px + 0.66 * b * u, py + 0.66 * b * v));
                }
            }
        }
        // the forces in each vortex's polar frame: (F_r, F_θ) = (s·0.5, 0.3) at a vortex on
        // the x axis; written there as lab-frame components rotated by its angle
        let mut text =
            String::from("step,time,id,x,y,vortex,magnus_x,magnus_y,interaction_x,interaction_y\n");
        for row in 0..4 {
            for (k, p) in pts.iter().enumerate() {
                // vortex 0 keeps one force; the others flip theirs each row
                let s = if k == 0 || row % 2 == 0 { 1.0 } else { -1.0 };
                let th = p.1.atan2(p.0);
                let (fr, ft) = (s * 0.5, 0.3);
                let (fx, fy) = (fr * th.cos() - ft * th.sin(), fr * th.sin() + ft * th.cos());
                text.push_str(&format!(
                    "{row},{},{k},{},{},1,1.0,0.0,{},{}\n",
                    row as f64 * 0.1,
                    p.0,
                    p.1,
                    fx - 1.0,
                    fy
                ));
            }
        }
        let t = Table::parse(&text, std::path::Path::new("vortices.csv")).unwrap();
        let law = Law {
            q_kappa: kappa,
            omega,
            rho_s: 0.12,
            xi_h: 0.0,
            min_gap: 8e-4,
        };
        let r = relax_row(&t, "vortices.csv", None, 1.0, law, 3000).unwrap();
        assert_eq!(
            (r.vortices, r.window_rows, r.tracked),
            (pts.len(), 4, pts.len())
        );
        assert!(
            r.after.psi6 > r.before.psi6 + 0.2
                && r.after.psi6 > 0.6
                && 2 * r.after.defects < r.before.defects,
            "{:?} → {:?}",
            r.before,
            r.after
        );
        assert!(
            r.displacement > 0.1 && r.displacement < 0.6,
            "{}",
            r.displacement
        );
        // the force of vortex k is (s·0.5, 0.3): the flipping ones average to (0, 0.3)
        let flip = 0.3 / 0.5f64.hypot(0.3);
        assert!((r.persistence - flip).abs() < 1e-9, "{}", r.persistence);
        assert!(
            (r.residual - 0.5f64.hypot(0.3)).abs() < 1e-9,
            "{}",
            r.residual
        );
        let two = "step,time,id,x,y,vortex,magnus_x,magnus_y,interaction_x,interaction_y\n0,0,0,0,0,1,1,0,0,0\n0,0,1,0.01,0,1,1,0,0,0\n";
        let t2 = Table::parse(two, std::path::Path::new("v.csv")).unwrap();
        let e = relax_row(&t2, "v.csv", None, 1.0, law, 10)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at least 3"), "{e}");
    }
}
