//! What a run records of its vortices: the metrics columns (counts, the circulation budget
//! against Feynman's count, the lattice order of the vortex centres) and `vortices.csv`, one
//! line per cluster at every metrics row.

use super::{lattice, VortexParams, VortexState};
use crate::sph::state::{Kind, Snapshot};

/// The plateau of a run starts at this fraction of its end time: the last quarter, over which
/// `calibrate` and the report take the vortex count.
pub const PLATEAU_FROM: f64 = 0.75;

/// The mean of the values whose times lie on the plateau of a run ending at `end`; `None` when
/// none does.
pub fn plateau_mean(rows: impl Iterator<Item = (f64, f64)>, end: f64) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (t, v) in rows {
        if t >= PLATEAU_FROM * end {
            sum += v;
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// The metrics columns a scene with vortex dynamics adds.
pub const COLUMNS: &[&str] = &[
    "n_vortices",
    "n_clusters",
    "circulation_budget",
    "feynman_target",
    "psi6",
    "psi6_random",
    "lattice_defects",
    "lattice_spacing",
    "vortex_spin_rate",
    "feynman_finite",
    "births",
    "deaths",
    "mergers",
    "splits",
    "vortex_noise",
    "vortex_rotation",
    "stokes_ratio",
    "psi6_equilibrium",
    "detection_events",
];

/// Columns of `vortices.csv`.
pub const TABLE_COLUMNS: &[&str] = &[
    "step",
    "time",
    "id",
    "x",
    "y",
    "gamma_over_kappa",
    "vortex",
    "members",
    "area",
    "vx",
    "vy",
    "magnus_x",
    "magnus_y",
    "interaction_x",
    "interaction_y",
    "spin_rate",
    "gamma_at_birth",
    "motion_x",
    "motion_y",
    "damping_x",
    "damping_y",
];

/// ΣΓ/κ over every normal (non-wall) particle under Eq. 18 (SPEC §2), from a snapshot.
pub fn budget(s: &Snapshot, spin: f64, kappa: f64) -> f64 {
    let mut b = 0.0;
    for k in 0..s.kind.len() {
        if s.kind[k] == Kind::Normal {
            b += 2.0 * spin.abs() * s.mass[k] / s.rho[k];
        }
    }
    b / kappa
}

/// The fluid area N_fluid dp² (cm²).
pub fn fluid_area(s: &Snapshot, dp: f64) -> f64 {
    s.kind.iter().filter(|k| k.is_fluid()).count() as f64 * dp * dp
}

/// The lattice of the vortex centres (clusters with Γ ≥ qκ).
pub fn vortex_lattice(state: &VortexState, q_kappa: f64) -> lattice::Lattice {
    let pts: Vec<(f64, f64)> = state
        .clusters
        .iter()
        .filter(|c| c.is_vortex(q_kappa))
        .map(|c| c.centre)
        .collect();
    lattice::measure(&pts)
}

/// The mass-weighted mean spin rate of the vortices about their centres (rad/s); 0 without any.
pub fn mean_spin_rate(state: &VortexState, q_kappa: f64) -> f64 {
    let (mut s, mut m) = (0.0, 0.0);
    for c in state.clusters.iter().filter(|c| c.is_vortex(q_kappa)) {
        s += c.mass * c.spin_rate;
        m += c.mass;
    }
    if m > 0.0 {
        s / m
    } else {
        0.0
    }
}

/// The rigid rotation that fits the vortices' own motion about the axis (the origin) and the
/// rms of their motion about it: (Ω_fit = Σ r × u / Σ r², √⟨|u − Ω_fit ẑ × r|²⟩), in rad/s and
/// cm/s; (0, 0) without vortices.
pub fn vortex_motion(state: &VortexState, q_kappa: f64) -> (f64, f64) {
    let v: Vec<&super::Cluster> = state
        .clusters
        .iter()
        .filter(|c| c.is_vortex(q_kappa))
        .collect();
    if v.iter().all(|c| c.centre == (0.0, 0.0)) {
        return (0.0, 0.0);
    }
    let om = crate::sph::rotation::omega_fit(v.iter().map(|c| (c.centre, c.motion)));
    let s: f64 = v
        .iter()
        .map(|c| {
            let ((x, y), (u, w)) = (c.centre, c.motion);
            (u + om * y).powi(2) + (w - om * x).powi(2)
        })
        .sum();
    (om, (s / v.len() as f64).sqrt())
}

/// ΣΓ of the vortices over 2Ω A, the circulation Stokes' theorem asks of a fluid in rigid
/// rotation (Eq. 15): 1 when the vortices carry it all; NaN without rotation.
pub fn stokes_ratio(state: &VortexState, q_kappa: f64, omega: f64, area: f64) -> f64 {
    let g: f64 = state
        .clusters
        .iter()
        .filter(|c| c.is_vortex(q_kappa))
        .map(|c| c.gamma)
        .sum();
    g / (2.0 * omega.abs() * area)
}

/// What the last metrics row saw of the clusters, for the next row's events (carried into
/// checkpoints): its time, the detections' event counts then, and every cluster's members.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RowMark {
    pub time: f64,
    pub counts: [u64; 4],
    pub members: Vec<Vec<u32>>,
}

impl RowMark {
    pub fn of(state: &VortexState, time: f64) -> RowMark {
        RowMark {
            time,
            counts: state.events.counts(),
            members: state.clusters.iter().map(|c| c.ids.clone()).collect(),
        }
    }
}

/// The metrics values of [`COLUMNS`] at `time`, with the events per second since `mark`.
pub fn values(
    state: &VortexState,
    vp: &VortexParams,
    s: &Snapshot,
    omega: f64,
    time: f64,
    mark: Option<&RowMark>,
) -> Vec<f64> {
    let qk = vp.q_kappa();
    let l = vortex_lattice(state, qk);
    let n = state.vortex_count(qk);
    let area = fluid_area(s, vp.dp);
    // events between this row's clusters and the last row's (what came and went between two
    // rows is left out), and every detection's events together
    let counts = state.events.counts();
    let (rates, flicker) = match mark {
        Some(m) if time > m.time => {
            let now: Vec<&[u32]> = state.clusters.iter().map(|c| c.ids.as_slice()).collect();
            let ev = super::track::between(&m.members, &now).counts();
            let dt = time - m.time;
            let all: u64 = (0..4).map(|k| counts[k].saturating_sub(m.counts[k])).sum();
            (ev.map(|e| e as f64 / dt), all as f64 / dt)
        }
        _ => ([0.0; 4], 0.0),
    };
    let (rotation, noise) = vortex_motion(state, qk);
    let mut v = vec![
        n as f64,
        state.clusters.len() as f64,
        budget(s, vp.spin, vp.kappa),
        super::feynman_target(omega, vp.kappa, area),
        l.psi6,
        // the baseline: as many uniformly random points in a disc of the fluid's area
        lattice::random_reference(n, (area / std::f64::consts::PI).sqrt(), state.detections).psi6,
        l.defects as f64,
        l.spacing,
        mean_spin_rate(state, qk),
        super::feynman_finite(omega, vp.kappa, area),
    ];
    v.extend(rates);
    v.extend([
        noise,
        rotation,
        stokes_ratio(state, qk, omega, area),
        super::equilibrium::psi6(n, qk, omega, vp.rho_s, vp.xi_h, vp.dp),
        flicker,
    ]);
    v
}

/// The `vortices.csv` lines of one step.
pub fn table_lines(state: &VortexState, vp: &VortexParams, step: u64, time: f64) -> String {
    let qk = vp.q_kappa();
    let mut s = String::new();
    for c in &state.clusters {
        s.push_str(&format!(
            "{step},{time:.9e},{},{:.9e},{:.9e},{:.6e},{},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{},{:.6e},{:.6e},{:.6e},{:.6e}\n",
            c.id,
            c.centre.0,
            c.centre.1,
            c.gamma / vp.kappa,
            u8::from(c.is_vortex(qk)),
            c.ids.len(),
            c.area,
            c.velocity.0,
            c.velocity.1,
            c.magnus.0,
            c.magnus.1,
            c.interaction.0,
            c.interaction.1,
            c.spin_rate,
            c.born_gamma.map_or(String::new(), |g| format!("{g:.6e}")),
            c.motion.0,
            c.motion.1,
            c.damping.0,
            c.damping.1,
        ));
    }
    s
}
