//! The repulsion between clusters (Tsuzuki 2021 Eqs. 24–26, SPEC §4): f = Γk Γl ρs / (2π (d − ξh))
//! along the line between the real centres, equal and opposite, zero where both circulations are
//! below qκ (the quantisation gate, Eq. 25), with no cut-off; the guard keeps d − ξh ≥ dp.
//! `vortex.gate` selects other readings of the gate ([`Gate`]).

pub use crate::sph::params::Gate;

/// The constants of the repulsion.
#[derive(Clone, Copy, Debug)]
pub struct Interaction {
    /// ρs (g/cm³).
    pub rho_s: f64,
    /// qκ (cm²/s): the gate.
    pub q_kappa: f64,
    /// ξh (cm).
    pub xi_h: f64,
    /// The guard: d − ξh is held at dp or more (cm).
    pub min_gap: f64,
    /// `vortex.interaction_circulation = "capped"`: min(Γ, qκ) in the force, as Eq. 20 caps the
    /// Magnus force (the gate still reads the full Γ). Off: Γk Γl as Eq. 24 prints it.
    pub capped: bool,
    /// Which pairs the gate lets interact.
    pub gate: Gate,
}

impl Interaction {
    /// The force per unit length (dyn/cm) on cluster k at `ck` from cluster l at `cl`, with
    /// circulations `gk`, `gl` (cm²/s): repulsive; zero when both are below qκ (the paper's
    /// gate), when either is (`Gate::Vortices`), never (`Gate::None`).
    pub fn pair(&self, ck: (f64, f64), gk: f64, cl: (f64, f64), gl: f64) -> (f64, f64) {
        let (vk, vl) = (gk >= self.q_kappa, gl >= self.q_kappa);
        let gated = match self.gate {
            Gate::Pair => !vk && !vl,
            Gate::Vortices => !vk || !vl,
            Gate::None => false,
        };
        if gated {
            return (0.0, 0.0);
        }
        let (dx, dy) = (ck.0 - cl.0, ck.1 - cl.1);
        let d = (dx * dx + dy * dy).sqrt();
        if d <= 0.0 {
            return (0.0, 0.0); // coincident centres: no direction
        }
        let gap = (d - self.xi_h).max(self.min_gap);
        let (gk, gl) = if self.capped {
            (gk.min(self.q_kappa), gl.min(self.q_kappa))
        } else {
            (gk, gl)
        };
        let f = gk * gl * self.rho_s / (2.0 * std::f64::consts::PI * gap);
        (f * dx / d, f * dy / d)
    }

    /// The total repulsion (Eq. 26) on every cluster from every other, summed in index order.
    ///
    /// A pair that the gate silences adds an exact zero, so each sum visits only the clusters
    /// that can act on its cluster, in the same ascending order: a cluster that acts on every
    /// other visits all of them, any other cluster visits the vortices alone. The sums are those
    /// of the full double loop bit for bit (a sum that starts at +0 never becomes −0, and +0
    /// added to it changes nothing); most clusters are sub-quantum, so the cost falls from n² to
    /// about n × the vortices.
    pub fn forces(&self, centres: &[(f64, f64)], gammas: &[f64]) -> Vec<(f64, f64)> {
        let n = centres.len();
        let vortices: Vec<usize> = (0..n).filter(|&l| gammas[l] >= self.q_kappa).collect();
        let all: Vec<usize> = (0..n).collect();
        (0..n)
            .map(|k| {
                let sources = match (self.gate, gammas[k] >= self.q_kappa) {
                    (Gate::None, _) | (Gate::Pair, true) => &all,
                    (Gate::Pair, false) | (Gate::Vortices, true) => &vortices,
                    (Gate::Vortices, false) => return (0.0, 0.0),
                };
                let (mut fx, mut fy) = (0.0, 0.0);
                for &l in sources {
                    if l != k {
                        let (a, b) = self.pair(centres[k], gammas[k], centres[l], gammas[l]);
                        fx += a;
                        fy += b;
                    }
                }
                (fx, fy)
            })
            .collect()
    }

    /// [`Interaction::forces`] by the plain double loop over every pair, for the tests.
    #[cfg(test)]
    fn forces_all_pairs(&self, centres: &[(f64, f64)], gammas: &[f64]) -> Vec<(f64, f64)> {
        let n = centres.len();
        let mut out = vec![(0.0, 0.0); n];
        for k in 0..n {
            let (mut fx, mut fy) = (0.0, 0.0);
            for l in 0..n {
                if l != k {
                    let (a, b) = self.pair(centres[k], gammas[k], centres[l], gammas[l]);
                    fx += a;
                    fy += b;
                }
            }
            out[k] = (fx, fy);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Interaction {
        Interaction {
            rho_s: 0.12,
            q_kappa: 1e-3,
            xi_h: 0.004,
            min_gap: 0.0004,
            capped: false,
            gate: Gate::Pair,
        }
    }

    /// The sums over the clusters that can act equal the full double loop bit for bit, for
    /// every gate and both readings, on a mix of vortices and sub-quantum clusters.
    #[test]
    fn forces_skip_only_silenced_pairs() {
        let mut rng = crate::sph::rng::SplitMix64::new(5);
        let (mut c, mut g) = (vec![], vec![]);
        for _ in 0..80 {
            c.push((rng.next_f64() * 0.1, rng.next_f64() * 0.1));
            // a third are vortices (1–2.5 quanta), the rest 0.1–0.9 of a quantum
            let u = rng.next_f64();
            g.push(if u < 0.33 {
                1e-3 * (1.0 + 4.5 * u)
            } else {
                1e-3 * (0.1 + 0.8 * u)
            });
        }
        for gate in [Gate::Pair, Gate::Vortices, Gate::None] {
            for capped in [false, true] {
                let m = Interaction {
                    gate,
                    capped,
                    ..model()
                };
                let (fast, slow) = (m.forces(&c, &g), m.forces_all_pairs(&c, &g));
                for k in 0..c.len() {
                    assert_eq!(fast[k].0.to_bits(), slow[k].0.to_bits(), "{gate:?} {k}");
                    assert_eq!(fast[k].1.to_bits(), slow[k].1.to_bits(), "{gate:?} {k}");
                }
                assert!(fast.iter().any(|f| f.0 != 0.0));
            }
        }
    }

    #[test]
    fn the_gate_readings() {
        let (a, b) = ((0.0, 0.0), (0.01, 0.0));
        let with = |gate| Interaction { gate, ..model() };
        // a vortex and a sub-quantum cluster
        let (v, s) = (1.5e-3, 0.6e-3);
        // the paper's: vortex–sub interacts, sub–sub does not
        assert_ne!(with(Gate::Pair).pair(a, v, b, s), (0.0, 0.0));
        assert_eq!(with(Gate::Pair).pair(a, s, b, s), (0.0, 0.0));
        // only vortices: vortex–sub does not
        assert_eq!(with(Gate::Vortices).pair(a, v, b, s), (0.0, 0.0));
        assert_ne!(with(Gate::Vortices).pair(a, v, b, v), (0.0, 0.0));
        // no gate: sub–sub repels with the product of its circulations
        let f = with(Gate::None).pair(a, s, b, s);
        let g = with(Gate::None).pair(a, v, b, v);
        assert!((f.0 / g.0 - (s * s) / (v * v)).abs() < 1e-12);
        assert!(f.0 < 0.0, "a at the origin is pushed away from b at +x");
    }

    #[test]
    fn the_capped_reading_holds_each_circulation_at_one_quantum() {
        let full = model();
        let capped = Interaction {
            capped: true,
            ..model()
        };
        let (a, b) = ((0.0, 0.0), (0.02, 0.0));
        // three quanta against one: 3× the force in full, one quantum's when capped
        let f3 = full.pair(a, 3e-3, b, 1e-3).0;
        let f1 = full.pair(a, 1e-3, b, 1e-3).0;
        assert!((f3 / f1 - 3.0).abs() < 1e-12);
        assert!((capped.pair(a, 3e-3, b, 1e-3).0 - f1).abs() < 1e-18);
        // below the gate, both stay zero
        assert_eq!(capped.pair(a, 5e-4, b, 5e-4), (0.0, 0.0));
        // a sub-quantum cluster keeps its own circulation in the capped reading
        assert!((capped.pair(a, 3e-3, b, 5e-4).0 - full.pair(a, 1e-3, b, 5e-4).0).abs() < 1e-18);
    }

    #[test]
    fn antisymmetric_and_repulsive() {
        let m = model();
        let (a, b) = ((0.01, 0.02), (0.03, -0.01));
        let f = m.pair(a, 1.2e-3, b, 0.7e-3);
        let g = m.pair(b, 0.7e-3, a, 1.2e-3);
        assert_eq!((f.0, f.1), (-g.0, -g.1));
        // along a − b
        assert!(f.0 * (a.0 - b.0) + f.1 * (a.1 - b.1) > 0.0);
    }

    #[test]
    fn falls_as_one_over_d_minus_xi() {
        let m = model();
        let mag = |d: f64| {
            let f = m.pair((0.0, 0.0), 1e-3, (d, 0.0), 1e-3);
            (f.0 * f.0 + f.1 * f.1).sqrt()
        };
        for &d in &[0.006, 0.01, 0.02, 0.05] {
            let expect = 1e-6 * 0.12 / (2.0 * std::f64::consts::PI * (d - 0.004));
            assert!((mag(d) - expect).abs() < 1e-12 * expect);
        }
        // the guard: closer than ξh + dp gives the force at ξh + dp
        let guard = 1e-6 * 0.12 / (2.0 * std::f64::consts::PI * 0.0004);
        assert!((mag(0.0041) - guard).abs() < 1e-12 * guard);
        assert!((mag(0.0044) - guard).abs() < 1e-12 * guard);
    }

    #[test]
    fn gate_zero_between_two_sub_quantum_clusters() {
        let m = model();
        assert_eq!(m.pair((0.0, 0.0), 0.9e-3, (0.01, 0.0), 0.99e-3), (0.0, 0.0));
        // one vortex is enough
        assert_ne!(m.pair((0.0, 0.0), 0.9e-3, (0.01, 0.0), 1e-3), (0.0, 0.0));
        let f = m.forces(
            &[(0.0, 0.0), (0.01, 0.0), (0.0, 0.01)],
            &[2e-3, 0.5e-3, 0.5e-3],
        );
        // momentum: the forces sum to zero
        assert!((f[0].0 + f[1].0 + f[2].0).abs() < 1e-15);
        assert!((f[0].1 + f[1].1 + f[2].1).abs() < 1e-15);
    }
}
