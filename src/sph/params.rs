//! Resolved solver parameters: what a backend needs to advance a scene, in CGS units.

use serde::{Deserialize, Serialize};

use super::grid::Domain;

/// How wall particles move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WallMotion {
    /// Positions fixed; each wall particle keeps its prescribed (tangential) velocity, as a lid.
    Fixed,
    /// The wall turns rigidly at Ω (rad/s, counter-clockwise) about (cx, cy).
    Rotating { omega: f64, cx: f64, cy: f64 },
}

/// Mutual friction of SPEC §3 (Eqs. 9–10) with the Vinen decay of the line density.
#[derive(Clone, Copy, Debug)]
pub struct MutualFriction {
    /// α.
    pub alpha: f64,
    /// κ (cm²/s).
    pub kappa: f64,
    /// L(0) (cm⁻²).
    pub line_density: f64,
    /// βv (cm²/s): 1/L(t) = 1/L(0) + βv t.
    pub beta_v: f64,
}

impl MutualFriction {
    /// L(t) (cm⁻²).
    pub fn line_density_at(&self, t: f64) -> f64 {
        if self.line_density <= 0.0 {
            return 0.0;
        }
        1.0 / (1.0 / self.line_density + self.beta_v * t)
    }
}

/// The two-fluid model's parameters (SPEC §2–3); absent for single-fluid scenes.
#[derive(Clone, Debug)]
pub struct TwoFluid {
    /// Rest density by particle kind (normal, superfluid, wall) (g/cm³).
    pub rest_density: [f64; 3],
    /// Sound speed by kind (cm/s).
    pub sound_speed: [f64; 3],
    /// ρs, ρn: the coefficients of the equations (g/cm³).
    pub rho_s: f64,
    pub rho_n: f64,
    /// Mutual friction, when enabled.
    pub mutual_friction: Option<MutualFriction>,
    /// 2ηr/ρn (cm²/s) of the rotational force 2ηr∇×ω, when enabled.
    pub rotational: Option<f64>,
    /// Fixed spin ω0 of normal and wall particles (rad/s).
    pub spin: f64,
    /// Extra pressure k·p0 of unlike fluid pairs (dyn/cm²); 0 = none.
    pub interface_pressure: f64,
    /// Hu–Adams surface-stress coefficient α (dyn/cm); 0 = none.
    pub surface_tension: f64,
    /// Viscosity of a normal particle over every neighbour (else normal and wall ones only).
    pub viscosity_all_pairs: bool,
    /// Thermomechanical term: (dT/dx (K/cm), σ (erg/(g K))), when the scene sets a gradient.
    pub thermomechanical: Option<(f64, f64)>,
    /// The superfluid's mutual friction also sums over wall neighbours (the walls are normal
    /// fluid, paper §5.1), at the wall's velocity.
    pub wall_friction: bool,
    /// The wall's ghost velocity in the normal fluid's viscous sum averages the normal fluid only
    /// (else every fluid neighbour, the first implementation).
    pub ghost_normal_only: bool,
}

/// Everything a backend needs besides the particles.
#[derive(Clone, Debug)]
pub struct SolverParams {
    /// Initial particle spacing dp (cm).
    pub dp: f64,
    /// Smoothing length h (cm).
    pub h: f64,
    /// Rest density ρ0 (g/cm³).
    pub rho0: f64,
    /// Artificial sound speed c0 (cm/s).
    pub c0: f64,
    /// Background pressure pb (dyn/cm²).
    pub pb: f64,
    /// Kinematic viscosity ν (cm²/s); 0 for an inviscid run.
    pub nu: f64,
    /// Use the Riemann-solver pressure for pairs closer than dp.
    pub riemann: bool,
    /// Apply the pair-collision velocity correction.
    pub collision: bool,
    /// Collision distance as a fraction αc of dp.
    pub collision_distance: f64,
    /// Restitution coefficient e of the pair collision.
    pub restitution: f64,
    /// Apply the Shepard-like pressure interpolant.
    pub shepard_pressure: bool,
    /// Transport-velocity background pressure p_t (dyn/cm²); 0 = particles move with v.
    pub transport_pressure: f64,
    /// Verlet skin of the neighbour lists, as a fraction of h: lists hold pairs within (2 + skin)h
    /// and are rebuilt once a particle has moved skin·h/2; 0 rebuilds every step.
    pub neighbour_skin: f64,
    /// Re-sort particles along the Morton curve every this many steps.
    pub resort_every: u64,
    /// Run the passes' SIMD lanes where the CPU has them (`run.simd`); the results are the
    /// same bit for bit either way.
    pub simd: bool,
    /// Safety factor multiplying all three time-step bounds.
    pub safety: f64,
    /// The normal fluid's viscosity in this many sub-steps of dt/n within each step
    /// (`sph.viscous_substeps`, SPEC §3): 1 sums it with every other term; n > 1 leaves it out of
    /// the force pass and applies it after the closing half kick, n times over the same neighbour
    /// lists with the velocities each sub-step leaves, so the viscous bounds widen n times.
    pub viscous_substeps: u32,
    /// The domain (bounding box, periodicity).
    pub domain: Domain,
    /// Motion of the wall particles.
    pub wall_motion: WallMotion,
    /// Largest sound speed of any species (cm/s), for the time step and the blow-up check.
    pub c_max: f64,
    /// The two-fluid model, for the rotating cylinder.
    pub two_fluid: Option<TwoFluid>,
    /// Vortex dynamics (Tsuzuki 2021 §3–4), when the scene turns it on.
    pub vortex: Option<VortexParams>,
}

impl SolverParams {
    /// p0 = ρ0 c0²/7 (dyn/cm²).
    pub fn p0(&self) -> f64 {
        self.rho0 * self.c0 * self.c0 / 7.0
    }

    /// The stable time step for the given largest speed and acceleration (SPEC §3).
    pub fn time_step(&self, vmax: f64, amax: f64) -> f64 {
        let mut dt = self
            .time_step_bounds(vmax)
            .fold(f64::INFINITY, |dt, (_, b)| dt.min(b));
        if amax > 0.0 {
            dt = dt.min(0.25 * (self.h / amax).sqrt());
        }
        self.safety * dt
    }

    /// The tightest bound of the two terms linear in velocity (SPEC §3), before the safety
    /// factor, with its name: the normal fluid's viscosity with species volumes and the mutual
    /// friction. Kick–drift–kick is stable for dt·λmax < 2 on each; the bounds take 0.8 of it.
    ///
    /// - Viscosity over normal (and wall) neighbours with the species volume m/(ρ ρn/ρ): the
    ///   largest eigenvalue of the operator is λ1/(ρn/ρ), λ1 = 5.68 ν/h² the one-fluid value (at
    ///   h = 1.2 dp), reached inside pure normal groups and an upper bound for any mix (33.8 ν/h²
    ///   at ρn/ρ = 0.166; random mixes 22–25), so dt ≤ 1.6/5.68 · (ρn/ρ) h²/ν = 0.28 (ρn/ρ) h²/ν.
    /// - Mutual friction: an isolated normal particle's relative velocity decays at (1 + Ns) r,
    ///   r = (2/3) α κ L, with Ns ≈ 20 superfluid neighbours, the largest rate of the operator:
    ///   dt ≤ 1.6/21 / r = 0.076 / r, at L(0) (L only decays).
    ///
    /// BENCHMARKS.md, "The time step's linear terms", has the eigenvalues.
    pub fn linear_bound(&self) -> Option<(&'static str, f64)> {
        let tf = self.two_fluid.as_ref()?;
        let mut best: Option<(&'static str, f64)> = None;
        let mut take = |name, dt: f64| {
            if dt.is_finite() && dt > 0.0 && best.is_none_or(|(_, b)| dt < b) {
                best = Some((name, dt));
            }
        };
        let share = tf.rho_n / (tf.rho_s + tf.rho_n);
        if self.nu > 0.0 && !tf.viscosity_all_pairs && share > 0.0 {
            let n = f64::from(self.viscous_substeps.max(1));
            take(
                if n > 1.0 {
                    "the normal fluid's viscosity with species volumes in sub-steps, n · 0.28 (ρn/ρ) h²/ν"
                } else {
                    "the normal fluid's viscosity with species volumes, 0.28 (ρn/ρ) h²/ν"
                },
                n * VISCOUS_SPECIES * share * self.h * self.h / self.nu,
            );
        }
        if let Some(mf) = tf.mutual_friction {
            let rate = 2.0 / 3.0 * mf.alpha * mf.kappa * mf.line_density;
            if rate > 0.0 {
                take(
                    "the mutual friction, 0.076 / ((2/3) α κ L)",
                    MUTUAL_FRICTION / rate,
                );
            }
        }
        best
    }

    /// Every bound of the time step but the acceleration's, at the largest speed `vmax`, before
    /// the safety factor, each with its name (the step takes their minimum; the estimate of a
    /// run's length names the one that governs).
    pub fn time_step_bounds(&self, vmax: f64) -> impl Iterator<Item = (&'static str, f64)> {
        let sound = (
            "the sound speed, 0.25 h/(c0 + |v|)",
            0.25 * self.h / (self.c_max + vmax),
        );
        let n = self.viscous_substeps.max(1);
        let viscosity = (self.nu > 0.0).then(|| {
            (
                if n > 1 {
                    "the viscosity in sub-steps, n · 0.125 h²/ν"
                } else {
                    "the viscosity, 0.125 h²/ν"
                },
                f64::from(n) * 0.125 * self.h * self.h / self.nu,
            )
        });
        std::iter::once(sound)
            .chain(viscosity)
            .chain(self.linear_bound())
    }
}

/// dt ≤ this · (ρn/ρ) h²/ν for the normal fluid's viscosity with species volumes
/// ([`SolverParams::linear_bound`]).
pub const VISCOUS_SPECIES: f64 = 0.28;

/// dt ≤ this / ((2/3) α κ L) for the mutual friction ([`SolverParams::linear_bound`]).
pub const MUTUAL_FRICTION: f64 = 0.076;

/// How the vortex detection finds the quadtree's deepest leaves (SPEC §5; `vortex::detect`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LeafMethod {
    /// The paper's explicit quadtree.
    Quadtree,
    /// Counts per dp cell (same leaves).
    Mesh,
}

/// How clusters below qκ (sub-quantum) take part in the vortex forces (`vortex.gate`, SPEC §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gate {
    /// Eq. 25 as printed: the repulsion between two clusters is zero when both are below qκ; a
    /// sub-quantum cluster feels the Magnus force (with its own Γ) and a vortex's repulsion.
    Pair,
    /// Only vortices feel and exert vortex forces: a cluster below qκ is plain normal fluid (no
    /// Magnus force, no repulsion, no drag).
    Vortices,
    /// No gate: every pair of clusters repels, whatever their Γ.
    None,
}

impl Gate {
    /// The scene's names, as serde writes them.
    pub const NAMES: &'static [&'static str] = &["pair", "vortices", "none"];
}

/// Which reading of Γ (SPEC §2 `vortex.circulation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Circulation {
    /// Eq. 18 as printed: Σ 2|ω| m/ρ over the members.
    Spin,
    /// Eq. 17 with the SPH curl of the velocity at each member: Σ (∇×v) m/ρ.
    Vorticity,
    /// Eq. 16: ∮ v_s · dl around the cluster's Voronoi cell (see [`contour`]).
    Contour,
}

impl Circulation {
    pub const NAMES: &'static [&'static str] = &["spin", "vorticity", "contour"];
    pub fn name(self) -> &'static str {
        match self {
            Circulation::Spin => "spin",
            Circulation::Vorticity => "vorticity",
            Circulation::Contour => "contour",
        }
    }
}

/// The vortex model's constants, resolved from a scene.
#[derive(Clone, Debug)]
pub struct VortexParams {
    /// q: Γ ≥ qκ makes a cluster a vortex.
    pub q: f64,
    /// κ (cm²/s).
    pub kappa: f64,
    /// ξh (cm).
    pub xi_h: f64,
    /// Detect every this many steps (≥ 1).
    pub detect_every: u64,
    pub circulation: Circulation,
    /// Apply the Magnus force.
    pub magnus: bool,
    /// Apply the repulsion.
    pub interaction: bool,
    /// Cap each circulation at qκ in the repulsion (`vortex.interaction_circulation = "capped"`).
    pub interaction_capped: bool,
    /// Which clusters below qκ take part in the vortex forces (`vortex.gate`).
    pub gate: Gate,
    /// Loose normal particles within this distance of a vortex's centre join it at each
    /// detection (`vortex.capture` × ξh, cm); 0: the paper's membership alone.
    pub capture: f64,
    /// μ of `vortex.mobility`: each vortex's members drift at μ (F_Magnus + F_interaction) /
    /// (ρs qκ) on top of their velocity; 0: the paper's forces alone.
    pub mobility: f64,
    /// `vortex.mobility_schedule`: μ against time, `(t, μ)` with t rising, linear between the
    /// points and held beyond them; empty: `mobility` throughout.
    pub mobility_schedule: Vec<(f64, f64)>,
    /// `vortex.split`: divide a cluster of n ≥ 2 quanta into n at each detection.
    pub split: bool,
    /// ρn0, the normal fluid's rest density (g/cm³): a detection's measure of a cluster's
    /// quanta, 2 ω0 Σ m / ρn0, for `split`.
    pub rest_density_normal: f64,
    /// ρs (g/cm³).
    pub rho_s: f64,
    /// Spin ω0 of normal particles (rad/s).
    pub spin: f64,
    /// dp (cm).
    pub dp: f64,
    /// h (cm), for the `contour` reading's interpolation.
    pub h: f64,
    /// Lower-left corner and side of the region the quadtree's root square covers (cm).
    pub origin: (f64, f64),
    pub extent: f64,
    /// How the deepest leaves are found.
    pub method: LeafMethod,
    /// The mutual-friction drag on a cluster's motion relative to the superfluid
    /// (`vortex.damping = "mutual_friction"`); None: the paper's forces alone.
    pub damping: Option<crate::vortex::drag_hvbk::Drag>,
}

impl VortexParams {
    /// ξh = √(qκ/(2π ω0)): the radius of a disc whose Eq. 18 circulation is qκ (SPEC §4).
    pub fn default_xi_h(q: f64, kappa: f64, spin: f64) -> f64 {
        if spin > 0.0 {
            (q * kappa / (2.0 * std::f64::consts::PI * spin)).sqrt()
        } else {
            0.0
        }
    }

    pub fn q_kappa(&self) -> f64 {
        self.q * self.kappa
    }

    /// μ at simulated time `t`: the schedule's, linear between its points and held beyond
    /// them, or `mobility` when there is no schedule.
    pub fn mobility_at(&self, t: f64) -> f64 {
        let s = &self.mobility_schedule;
        let (Some(first), Some(last)) = (s.first(), s.last()) else {
            return self.mobility;
        };
        if t <= first.0 {
            return first.1;
        }
        if t >= last.0 {
            return last.1;
        }
        let k = s.partition_point(|p| p.0 <= t);
        let ((t0, m0), (t1, m1)) = (s[k - 1], s[k]);
        m0 + (m1 - m0) * (t - t0) / (t1 - t0)
    }

    /// Whether any vortex ever drifts under the mobility (a constant μ > 0, or a schedule
    /// with a μ > 0 in it).
    pub fn mobile(&self) -> bool {
        self.mobility > 0.0 || self.mobility_schedule.iter().any(|p| p.1 > 0.0)
    }
}
