//! The point-vortex equilibrium a run's lattice is measured against (SPEC §4, "Why the model can
//! give Feynman's rule"): N point vortices of Γ = κ under the Magnus force of the rigid rotation
//! V = Ω × r and the repulsion of Eq. 24 with the scene's ξh, relaxed overdamped. Its ψ6 is the
//! order attainable at that N, κ, Ω and ξh (metrics.csv `psi6_equilibrium`): at N ≈ 30 most
//! vortices sit on the hull or the first ring, so even the equilibrium is far from ψ6 = 1.

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

use super::interaction_tsuzuki2021::Interaction;
use super::lattice;
use super::magnus_tsuzuki2021::magnus_force;

/// Relaxes point vortices of Γ = κ under the Magnus force of V = Ω × r and their repulsion,
/// overdamped: each moves along its force, the one under the largest force by 2 % of the
/// spacing `b` per step at first and 0.2 % at the end.
pub fn relax(
    x: &mut [(f64, f64)],
    inter: &Interaction,
    (kappa, omega, rho_s): (f64, f64, f64),
    b: f64,
    steps: usize,
) {
    let gammas = vec![kappa; x.len()];
    for step in 0..steps {
        let rep = inter.forces(x, &gammas);
        let f: Vec<(f64, f64)> = x
            .iter()
            .zip(&rep)
            .map(|(&(px, py), r)| {
                let m = magnus_force(rho_s, (-omega * py, omega * px), kappa, kappa);
                (m.0 + r.0, m.1 + r.1)
            })
            .collect();
        let fmax = f.iter().map(|f| f.0.hypot(f.1)).fold(0.0, f64::max);
        let frac = 0.02 * (1.0 - 0.9 * step as f64 / steps as f64);
        let s = frac * b / fmax.max(1e-300);
        for (p, f) in x.iter_mut().zip(&f) {
            p.0 += s * f.0;
            p.1 += s * f.1;
        }
    }
}

/// The repulsion between the model's point vortices: every one of Γ = κ, so the cap and the gate
/// change nothing (Eq. 24 with ξh and the guard `min_gap`).
pub fn interaction(kappa: f64, rho_s: f64, xi_h: f64, min_gap: f64) -> Interaction {
    Interaction {
        rho_s,
        q_kappa: kappa,
        xi_h,
        min_gap,
        capped: true,
        gate: crate::vortex::interaction_tsuzuki2021::Gate::Pair,
    }
}

/// `n` points uniformly in a disc of 0.8 × the radius that holds them at Feynman's density
/// (seeded): the start of a relaxation.
pub fn start(n: usize, kappa: f64, omega: f64, seed: u64) -> Vec<(f64, f64)> {
    let radius = (n as f64 * kappa / (2.0 * omega.abs() * std::f64::consts::PI)).sqrt();
    lattice::random_disc(n, 0.8 * radius, seed)
}

/// Relaxation steps for the metrics' reference (the tests relax longer, 20 000).
pub const STEPS: usize = 6000;

/// The random starts the reference averages over: a few dozen vortices relax into one of several
/// ring arrangements, whose ψ6 differ by ±0.1. Above [`ONE_START_ABOVE`] vortices one start
/// serves (the arrangements differ less, and three starts cost 14.8 s at N = 300 here).
pub const SEEDS: [u64; 3] = [11, 12, 13];
pub const ONE_START_ABOVE: usize = 100;

/// ψ6 of the relaxed equilibrium of `n` vortices (the mean over [`SEEDS`], [`STEPS`] each; the
/// first start alone above [`ONE_START_ABOVE`]),
/// measured as the runs measure their centres ([`lattice::measure`]); 0 below 3 vortices or
/// without rotation.
/// Remembered per (n, κ, Ω, ρs, ξh, guard) for the process: a run meets each N many times.
pub fn psi6(n: usize, kappa: f64, omega: f64, rho_s: f64, xi_h: f64, min_gap: f64) -> f64 {
    if n < 3 || omega == 0.0 || kappa <= 0.0 {
        return 0.0;
    }
    type Key = (usize, [u64; 5]);
    static SEEN: OnceLock<Mutex<HashMap<Key, f64>>> = OnceLock::new();
    let key = (n, [kappa, omega, rho_s, xi_h, min_gap].map(f64::to_bits));
    let seen = SEEN.get_or_init(Default::default);
    if let Some(v) = seen.lock().ok().and_then(|m| m.get(&key).copied()) {
        return v;
    }
    let inter = interaction(kappa, rho_s, xi_h, min_gap);
    let b = lattice::triangular_spacing(omega, kappa);
    let seeds = if n > ONE_START_ABOVE {
        &SEEDS[..1]
    } else {
        &SEEDS[..]
    };
    let v = seeds
        .iter()
        .map(|&seed| {
            let mut x = start(n, kappa, omega.abs(), seed);
            relax(&mut x, &inter, (kappa, omega.abs(), rho_s), b, STEPS);
            lattice::measure(&x).psi6
        })
        .sum::<f64>()
        / seeds.len() as f64;
    if let Ok(mut m) = seen.lock() {
        m.insert(key, v);
    }
    v
}

#[cfg(test)]
mod tests {
    /// The metrics' shorter relaxation gives the tests' order within a few hundredths, and more
    /// vortices order better (fewer of them on the hull).
    #[test]
    fn the_reference_is_relaxed_and_grows_with_n() {
        let (kappa, omega, rho_s, xi_h) = (0.003, 5.0, 0.1216, 0.003);
        let short = super::psi6(100, kappa, omega, rho_s, xi_h, 1e-4);
        let inter = super::interaction(kappa, rho_s, xi_h, 1e-4);
        let mut x = super::start(100, kappa, omega, 11);
        let b = super::lattice::triangular_spacing(omega, kappa);
        super::relax(&mut x, &inter, (kappa, omega, rho_s), b, 20000);
        let long = super::lattice::measure(&x).psi6;
        assert!((short - long).abs() < 0.05, "{short} against {long}");
        let small = super::psi6(30, kappa, omega, rho_s, xi_h, 1e-4);
        assert!(
            short > small && short > 0.6,
            "{short} at 100, {small} at 30"
        );
        assert_eq!(super::psi6(2, kappa, omega, rho_s, xi_h, 1e-4), 0.0);
    }
}
