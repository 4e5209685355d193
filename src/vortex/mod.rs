//! Vortex dynamics of Tsuzuki (2021) §3–4 (SPEC §4–5): clusters of normal particles found by
//! [`detect`], their circulation Γ, the Magnus force ([`magnus_tsuzuki2021`]) and the gated
//! repulsion ([`interaction_tsuzuki2021`]) between them, spread as accelerations over each
//! cluster's members inside the force evaluation; [`track`] keeps ids across detections and
//! [`lattice`] measures the order of the vortex centres.
//!
//! A backend calls [`Dynamics::members`] for the member list, maps [`sample::SamplePass`] over
//! it, and hands the samples to [`Dynamics::forces`], which returns one acceleration per cluster.
//! Between detections (`detect_every` > 1) the membership is kept by particle id; Γ, the centres
//! and the forces are recomputed every step from it.

pub mod buckets;
pub mod contour;
pub mod detect;
pub mod drag_hvbk;
pub mod equilibrium;
pub mod interaction_tsuzuki2021;
pub mod lattice;
pub mod magnus_tsuzuki2021;
pub mod report;
pub mod sample;
pub mod track;

use serde::{Deserialize, Serialize};

pub use crate::sph::params::{Circulation, Gate, VortexParams};
use crate::sph::real::Real;
use crate::sph::state::{Kind, Particles};
use interaction_tsuzuki2021::Interaction;
use sample::Sample;

/// The repulsion's constants for a scene.
fn interaction(vp: &VortexParams) -> Interaction {
    Interaction {
        rho_s: vp.rho_s,
        q_kappa: vp.q_kappa(),
        xi_h: vp.xi_h,
        min_gap: vp.dp,
        capped: vp.interaction_capped,
        gate: vp.gate,
    }
}

/// One cluster as the last evaluation left it.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Cluster {
    /// Tracking id, kept across detections while the cluster is matched.
    pub id: u64,
    /// Member particle ids, ascending.
    pub ids: Vec<u32>,
    /// Σ m of the members (g/cm).
    pub mass: f64,
    /// Σ m/ρ of the members (cm²).
    pub area: f64,
    /// Mass-weighted centre (cm).
    pub centre: (f64, f64),
    /// Γ (cm²/s).
    pub gamma: f64,
    /// V: the mean superfluid velocity around the cluster (cm/s); zero when no member has a
    /// superfluid neighbour.
    pub velocity: (f64, f64),
    /// Magnus force and repulsion on the cluster (dyn/cm).
    pub magnus: (f64, f64),
    pub interaction: (f64, f64),
    /// The mutual-friction drag on the cluster's motion relative to the superfluid around it
    /// (dyn/cm; zero unless `vortex.damping = "mutual_friction"`).
    #[serde(default)]
    pub damping: (f64, f64),
    /// The members' mass-weighted mean velocity (cm/s): the cluster's own motion.
    #[serde(default)]
    pub motion: (f64, f64),
    /// Γ/κ at the first evaluation at which this tracked cluster was a vortex (None before).
    #[serde(default)]
    pub born_gamma: Option<f64>,
    /// How fast the members turn about the centre, relative to the cluster's mean motion:
    /// Σ m (r × (v − ū)) / Σ m r² (rad/s, counter-clockwise positive).
    #[serde(default)]
    pub spin_rate: f64,
    /// The boundary of its Voronoi cell, for the `contour` reading of Γ (empty otherwise).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub edges: Vec<contour::Edge>,
}

impl Cluster {
    /// A vortex: Γ ≥ qκ.
    pub fn is_vortex(&self, q_kappa: f64) -> bool {
        self.gamma >= q_kappa
    }
    /// The drift of a vortex's members relative to the fluid at time `t` under `vortex.mobility`
    /// (or its schedule) μ: μ (F_Magnus + F_interaction) / (ρs qκ) (cm/s), the speed at which
    /// the vortex forces move a line of one quantum that slips through the fluid; zero for a
    /// cluster below qκ, and when μ or ρs is zero.
    pub fn drift(&self, vp: &VortexParams, t: f64) -> (f64, f64) {
        let qk = vp.q_kappa();
        let mu = vp.mobility_at(t);
        if mu <= 0.0 || vp.rho_s <= 0.0 || !self.is_vortex(qk) {
            return (0.0, 0.0);
        }
        let s = mu / (vp.rho_s * qk);
        (
            s * (self.magnus.0 + self.interaction.0),
            s * (self.magnus.1 + self.interaction.1),
        )
    }
    /// The acceleration of every member (cm/s²).
    pub fn acceleration(&self) -> (f64, f64) {
        if self.mass > 0.0 {
            (
                (self.magnus.0 + self.interaction.0 + self.damping.0) / self.mass,
                (self.magnus.1 + self.interaction.1 + self.damping.1) / self.mass,
            )
        } else {
            (0.0, 0.0)
        }
    }
}

/// The vortex state a run carries (into its checkpoints).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct VortexState {
    /// ξh in use (cm).
    pub xi_h: f64,
    /// The clusters of the last detection, with the last evaluation's quantities.
    pub clusters: Vec<Cluster>,
    /// Step of the last detection.
    pub detected_at: u64,
    /// Detections so far.
    pub detections: u64,
    /// The next tracking id.
    pub next_id: u64,
    /// Tracking events since the start of the run ([`track::Events`]).
    #[serde(default)]
    pub events: track::Events,
}

impl VortexState {
    /// Number of vortices (Γ ≥ qκ).
    pub fn vortex_count(&self, q_kappa: f64) -> usize {
        self.clusters
            .iter()
            .filter(|c| c.is_vortex(q_kappa))
            .count()
    }

    /// The largest Magnus force or repulsion on any cluster (dyn/cm), the scale of the arrows
    /// that frames and Rerun draw.
    pub fn largest_force(&self) -> f64 {
        self.clusters
            .iter()
            .flat_map(|c| {
                [
                    c.magnus.0.hypot(c.magnus.1),
                    c.interaction.0.hypot(c.interaction.1),
                ]
            })
            .fold(0.0, f64::max)
    }

    /// Bytes for a checkpoint (JSON: f64 values round-trip exactly).
    pub fn encode(&self) -> Vec<u8> {
        serde_json::to_vec(self).unwrap_or_default()
    }

    pub fn decode(bytes: &[u8]) -> Result<VortexState, String> {
        serde_json::from_slice(bytes).map_err(|e| format!("vortex state: {e}"))
    }
}

/// The members of every cluster as internal particle indices, flattened, in id order within
/// each cluster: `index[offset[k]..offset[k + 1]]` are cluster k's.
#[derive(Clone, Debug, Default)]
pub struct Members {
    pub index: Vec<usize>,
    pub offset: Vec<usize>,
}

impl Members {
    /// The members of `state`'s clusters as the indices of a state that holds them alone, in
    /// cluster order (`members_alone`): index k is the k-th member.
    pub fn in_cluster_order(state: &VortexState) -> Members {
        let mut offset = Vec::with_capacity(state.clusters.len() + 1);
        offset.push(0);
        for c in &state.clusters {
            offset.push(offset[offset.len() - 1] + c.ids.len());
        }
        Members {
            index: (0..offset[offset.len() - 1]).collect(),
            offset,
        }
    }
}

/// The members alone as a particle state and their samples, from their records in cluster order
/// (x, y, vx, vy, mass, ρ, then the sample's Σvx, Σvy, count, curl), for
/// [`Dynamics::forces`] with [`Members::in_cluster_order`]: what a backend that gathers the
/// members' records (the GPU's read-back, the MPI ranks') computes the forces from.
pub fn members_alone<T: Real>(
    records: impl Iterator<Item = [f64; 10]>,
) -> (Particles<T>, Vec<sample::Sample>) {
    let mut p = Particles::<T>::default();
    let mut samples = vec![];
    for r in records {
        p.push(Kind::Normal, r[0], r[1], r[2], r[3], r[4], r[5]);
        samples.push(sample::Sample {
            svx: r[6],
            svy: r[7],
            count: r[8] as u32,
            curl: r[9],
        });
    }
    (p, samples)
}

/// The normal particles alone, from (id, x, y, mass): what [`Dynamics::detect`] reads, for a
/// backend that gathers them (the GPU's compacted read-back, the MPI ranks').
pub fn normals_alone<T: Real>(records: impl Iterator<Item = [f64; 4]>) -> Particles<T> {
    let mut p = Particles::<T>::default();
    for [id, x, y, mass] in records {
        p.push(Kind::Normal, x, y, 0.0, 0.0, mass, 1.0);
        *p.id.last_mut().expect("pushed") = id as u32;
    }
    p
}

/// The vortex stage of a step, over one backend's particle state.
pub struct Dynamics<'a> {
    pub params: &'a VortexParams,
}

impl Dynamics<'_> {
    /// Whether the step `step` detects.
    pub fn detects_at(&self, step: u64) -> bool {
        step.is_multiple_of(self.params.detect_every.max(1))
    }

    /// Detects the clusters of the current state and replaces the membership, keeping tracking
    /// ids of clusters whose centre moved less than the tracking reach.
    pub fn detect<T: Real>(&self, p: &Particles<T>, step: u64, state: &mut VortexState) {
        let vp = self.params;
        let normal: Vec<usize> = (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Normal)
            .collect();
        // points in id order, so that the detection does not depend on the particle layout
        let mut normal = normal;
        normal.sort_unstable_by_key(|&i| p.id[i]);
        let points: Vec<(f64, f64)> = normal
            .iter()
            .map(|&i| (p.x[i].f64(), p.y[i].f64()))
            .collect();
        let det = detect::detect(
            &detect::Input {
                points: &points,
                dp: vp.dp,
                origin: vp.origin,
                extent: vp.extent,
            },
            vp.method,
        );
        let kept: Vec<&detect::Bundle> = det
            .bundles
            .iter()
            .filter(|b| !b.members.is_empty())
            .collect();
        let mut edges = if vp.circulation == Circulation::Contour {
            let fluid: Vec<(f64, f64)> = (0..p.len())
                .filter(|&i| p.kind[i].is_fluid())
                .map(|i| (p.x[i].f64(), p.y[i].f64()))
                .collect();
            let input = detect::Input {
                points: &fluid,
                dp: vp.dp,
                origin: vp.origin,
                extent: vp.extent,
            };
            let centres: Vec<(f64, f64)> = kept.iter().map(|b| b.centre).collect();
            let (side, owner) = detect::voronoi(&input, &centres);
            let (_, mask) = detect::occupied(&input);
            contour::cell_edges(side, &owner, &mask, vp.origin, vp.dp, centres.len())
        } else {
            vec![vec![]; kept.len()]
        };
        // `vortex.split`: a bundle of n ≥ 2 quanta becomes n groups (the contour reading, which
        // needs each group's Voronoi cell, is refused with it)
        use std::borrow::Cow;
        let groups: Vec<(Vec<contour::Edge>, Cow<[usize]>)> = kept
            .into_iter()
            .enumerate()
            .flat_map(|(k, b)| {
                let parts = if vp.split {
                    split(vp, p, &normal, &b.members)
                } else {
                    vec![]
                };
                if parts.len() > 1 {
                    parts.into_iter().map(|g| (vec![], Cow::Owned(g))).collect()
                } else {
                    vec![(std::mem::take(&mut edges[k]), Cow::Borrowed(&b.members[..]))]
                }
            })
            .collect();
        let mut clusters: Vec<Cluster> = groups
            .into_iter()
            .map(|(edges, members)| {
                let mut ids: Vec<u32> = members.iter().map(|&m| p.id[normal[m]]).collect();
                ids.sort_unstable();
                let (mut m, mut sx, mut sy) = (0.0, 0.0, 0.0);
                for &k in members.iter() {
                    let i = normal[k];
                    let mi = p.mass[i].f64();
                    m += mi;
                    sx += mi * p.x[i].f64();
                    sy += mi * p.y[i].f64();
                }
                Cluster {
                    ids,
                    mass: m,
                    centre: (sx / m, sy / m),
                    edges,
                    ..Default::default()
                }
            })
            .collect();
        let reach = vp.xi_h.max(3.0 * vp.dp);
        let events = track::assign(&state.clusters, &mut clusters, reach, &mut state.next_id);
        if vp.capture > 0.0 {
            let mut held = vec![false; normal.len()];
            for b in det.bundles.iter() {
                for &m in &b.members {
                    held[m] = true;
                }
            }
            let loose: Vec<usize> = (0..normal.len()).filter(|&k| !held[k]).collect();
            capture(vp, p, &normal, &loose, &state.clusters, &mut clusters);
        }
        // the first detection has nothing to follow: its clusters are not births
        if state.detections > 0 {
            state.events.add(&events);
        }
        state.clusters = clusters;
        state.detected_at = step;
        state.detections += 1;
    }

    /// The members of every cluster as internal indices (`id_to_index` maps particle ids).
    pub fn members(&self, state: &VortexState, id_to_index: &[u32]) -> Members {
        let mut m = Members {
            index: Vec::with_capacity(state.clusters.iter().map(|c| c.ids.len()).sum()),
            offset: Vec::with_capacity(state.clusters.len() + 1),
        };
        m.offset.push(0);
        for c in &state.clusters {
            m.index
                .extend(c.ids.iter().map(|&id| id_to_index[id as usize] as usize));
            m.offset.push(m.index.len());
        }
        m
    }

    /// Γ, V, the centres and the forces of every cluster from its members' state and samples
    /// (`samples[k]` belongs to `members.index[k]`), stored in `state`.
    pub fn forces<T: Real>(
        &self,
        p: &Particles<T>,
        members: &Members,
        samples: &[Sample],
        state: &mut VortexState,
    ) {
        let vp = self.params;
        // the `contour` reading: the superfluid's velocity field, interpolated at cell edges
        let superfluid: Vec<usize> = if vp.circulation == Circulation::Contour {
            (0..p.len())
                .filter(|&i| p.kind[i] == Kind::Superfluid)
                .collect()
        } else {
            vec![]
        };
        let col = |a: &[T]| superfluid.iter().map(|&i| a[i].f64()).collect::<Vec<f64>>();
        let (sx_, sy_, svx, svy) = (col(&p.x), col(&p.y), col(&p.vx), col(&p.vy));
        let svol: Vec<f64> = superfluid
            .iter()
            .map(|&i| p.mass[i].f64() / p.rho[i].f64())
            .collect();
        let field = contour::Superfluid::new(&sx_, &sy_, &svx, &svy, &svol, vp.h);
        for (k, c) in state.clusters.iter_mut().enumerate() {
            let range = members.offset[k]..members.offset[k + 1];
            let (mut m, mut area, mut sx, mut sy, mut gamma) = (0.0, 0.0, 0.0, 0.0, 0.0);
            let (mut vx, mut vy, mut sampled) = (0.0, 0.0, 0usize);
            for a in range {
                let i = members.index[a];
                let (mi, vol) = (p.mass[i].f64(), p.mass[i].f64() / p.rho[i].f64());
                m += mi;
                area += vol;
                sx += mi * p.x[i].f64();
                sy += mi * p.y[i].f64();
                gamma += match vp.circulation {
                    Circulation::Spin => 2.0 * vp.spin.abs() * vol,
                    Circulation::Vorticity => samples[a].curl * vol,
                    Circulation::Contour => 0.0,
                };
                let s = &samples[a];
                if s.count > 0 {
                    vx += s.svx / s.count as f64;
                    vy += s.svy / s.count as f64;
                    sampled += 1;
                }
            }
            c.mass = m;
            c.area = area;
            c.centre = if m > 0.0 { (sx / m, sy / m) } else { c.centre };
            let (mut px, mut py) = (0.0, 0.0);
            for &i in &members.index[members.offset[k]..members.offset[k + 1]] {
                px += p.mass[i].f64() * p.vx[i].f64();
                py += p.mass[i].f64() * p.vy[i].f64();
            }
            let (ux, uy) = if m > 0.0 {
                (px / m, py / m)
            } else {
                (0.0, 0.0)
            };
            c.motion = (ux, uy);
            let (mut l, mut i2) = (0.0, 0.0);
            for &i in &members.index[members.offset[k]..members.offset[k + 1]] {
                let (rx, ry) = (p.x[i].f64() - c.centre.0, p.y[i].f64() - c.centre.1);
                let (wx, wy) = (p.vx[i].f64() - ux, p.vy[i].f64() - uy);
                let mi = p.mass[i].f64();
                l += mi * (rx * wy - ry * wx);
                i2 += mi * (rx * rx + ry * ry);
            }
            c.spin_rate = if i2 > 0.0 { l / i2 } else { 0.0 };
            c.gamma = if vp.circulation == Circulation::Contour {
                field.circulation(&c.edges, vp.dp)
            } else {
                gamma
            };
            c.velocity = if sampled > 0 {
                (vx / sampled as f64, vy / sampled as f64)
            } else {
                (0.0, 0.0)
            };
            // `vortex.gate = "vortices"`: a cluster below qκ is plain normal fluid
            let acts = vp.gate != Gate::Vortices || c.is_vortex(vp.q_kappa());
            c.magnus = if vp.magnus && acts {
                magnus_tsuzuki2021::magnus_force(vp.rho_s, c.velocity, c.gamma, vp.q_kappa())
            } else {
                (0.0, 0.0)
            };
            c.damping = match (&vp.damping, sampled > 0 && acts) {
                (Some(d), true) => {
                    d.force(vp.rho_s, c.motion, c.velocity, c.gamma.min(vp.q_kappa()))
                }
                _ => (0.0, 0.0),
            };
            if c.born_gamma.is_none() && c.is_vortex(vp.q_kappa()) {
                c.born_gamma = Some(c.gamma / vp.kappa);
            }
        }
        let f = if vp.interaction {
            let centres: Vec<(f64, f64)> = state.clusters.iter().map(|c| c.centre).collect();
            let gammas: Vec<f64> = state.clusters.iter().map(|c| c.gamma).collect();
            interaction(vp).forces(&centres, &gammas)
        } else {
            vec![(0.0, 0.0); state.clusters.len()]
        };
        for (c, f) in state.clusters.iter_mut().zip(f) {
            c.interaction = f;
        }
    }
}

/// `vortex.split`: the members of one bundle (`members`, indices into `normal`, ascending) in
/// n groups when they hold n ≥ 2 quanta by their area at rest density, 2 ω0 Σ m / ρn0 ≥ n qκ;
/// else none. The groups are k-means clusters of the members' positions: seeds at the member
/// farthest from the mean, then each next at the member farthest from the seeds so far (lowest
/// index on ties), then Lloyd's iterations until no member changes group (at most 50). Each
/// group keeps the ascending order; empty groups are dropped.
fn split<T: Real>(
    vp: &VortexParams,
    p: &Particles<T>,
    normal: &[usize],
    members: &[usize],
) -> Vec<Vec<usize>> {
    let qk = vp.q_kappa();
    if qk <= 0.0 || vp.rest_density_normal <= 0.0 {
        return vec![];
    }
    let mass: f64 = members.iter().map(|&k| p.mass[normal[k]].f64()).sum();
    let quanta = 2.0 * vp.spin.abs() * mass / vp.rest_density_normal / qk;
    let n = quanta.floor();
    if !(2.0..=members.len() as f64).contains(&n) {
        return vec![];
    }
    let n = n as usize;
    let pts: Vec<(f64, f64)> = members
        .iter()
        .map(|&k| (p.x[normal[k]].f64(), p.y[normal[k]].f64()))
        .collect();
    let d2 = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).powi(2) + (a.1 - b.1).powi(2);
    let mean = |idx: &mut dyn Iterator<Item = usize>| {
        let (mut sx, mut sy, mut c) = (0.0, 0.0, 0usize);
        for i in idx {
            sx += pts[i].0;
            sy += pts[i].1;
            c += 1;
        }
        (c > 0).then(|| (sx / c as f64, sy / c as f64))
    };
    let centre = mean(&mut (0..pts.len())).expect("members");
    let farthest = |d: &[f64]| {
        let mut best = 0;
        for (i, &x) in d.iter().enumerate() {
            if x > d[best] {
                best = i;
            }
        }
        best
    };
    let mut dist: Vec<f64> = pts.iter().map(|&q| d2(q, centre)).collect();
    let mut seeds = vec![pts[farthest(&dist)]];
    dist = pts.iter().map(|&q| d2(q, seeds[0])).collect();
    while seeds.len() < n {
        let s = pts[farthest(&dist)];
        seeds.push(s);
        for (i, d) in dist.iter_mut().enumerate() {
            *d = d.min(d2(pts[i], s));
        }
    }
    let nearest = |q: (f64, f64), seeds: &[(f64, f64)]| {
        let mut best = 0;
        for (j, &s) in seeds.iter().enumerate() {
            if d2(q, s) < d2(q, seeds[best]) {
                best = j;
            }
        }
        best
    };
    let mut label: Vec<usize> = pts.iter().map(|&q| nearest(q, &seeds)).collect();
    for _ in 0..50 {
        for (j, s) in seeds.iter_mut().enumerate() {
            if let Some(c) = mean(&mut (0..pts.len()).filter(|&i| label[i] == j)) {
                *s = c;
            }
        }
        let next: Vec<usize> = pts.iter().map(|&q| nearest(q, &seeds)).collect();
        if next == label {
            break;
        }
        label = next;
    }
    (0..n)
        .map(|j| {
            (0..pts.len())
                .filter(|&i| label[i] == j)
                .map(|i| members[i])
                .collect::<Vec<usize>>()
        })
        .filter(|g| !g.is_empty())
        .collect()
}

/// `vortex.capture`: every loose normal particle (`loose`, indices into `normal`, held by no
/// cluster) within `vp.capture` of the centre of a cluster that was a vortex at the last
/// evaluation (by tracking id) joins the nearest such cluster (lowest index on ties). A cluster
/// born at this detection has no Γ yet and captures nothing. Only the member ids change here
/// (kept ascending): [`Dynamics::forces`] takes the mass and the centre from the members.
fn capture<T: Real>(
    vp: &VortexParams,
    p: &Particles<T>,
    normal: &[usize],
    loose: &[usize],
    previous: &[Cluster],
    clusters: &mut [Cluster],
) {
    let was_vortex: std::collections::HashMap<u64, bool> = previous
        .iter()
        .map(|c| (c.id, c.is_vortex(vp.q_kappa())))
        .collect();
    let vortices: Vec<usize> = (0..clusters.len())
        .filter(|&k| was_vortex.get(&clusters[k].id) == Some(&true))
        .collect();
    if vortices.is_empty() || loose.is_empty() {
        return;
    }
    let r = vp.capture;
    let centres: Vec<(f64, f64)> = vortices.iter().map(|&k| clusters[k].centre).collect();
    let grid = buckets::Buckets::new(centres.len(), |k| centres[k], |_| r);
    let mut grew = vec![false; vortices.len()];
    for &k in loose {
        let i = normal[k];
        let (x, y) = (p.x[i].f64(), p.y[i].f64());
        let (bx, by) = grid.of(x, y);
        let mut best = (r * r, usize::MAX);
        for cy in (by - 1).max(0)..=(by + 1).min(grid.ny - 1) {
            for cx in (bx - 1).max(0)..=(bx + 1).min(grid.nx - 1) {
                for &v in grid.items(cx, cy) {
                    let (vx, vy) = centres[v as usize];
                    let d = (x - vx).powi(2) + (y - vy).powi(2);
                    let v = v as usize;
                    if d < best.0 || (d == best.0 && v < best.1) {
                        best = (d, v);
                    }
                }
            }
        }
        if best.1 != usize::MAX {
            clusters[vortices[best.1]].ids.push(p.id[i]);
            grew[best.1] = true;
        }
    }
    for (v, &k) in vortices.iter().enumerate() {
        if grew[v] {
            clusters[k].ids.sort_unstable();
        }
    }
}

/// The circulation budget ΣΓ/κ of all normal (non-wall) particles under Eq. 18: the most
/// vortices of Γ ≥ qκ the normal fluid can hold is this over q (SPEC §2).
pub fn circulation_budget<T: Real>(p: &Particles<T>, spin: f64, kappa: f64) -> f64 {
    let mut s = 0.0;
    for i in 0..p.len() {
        if p.kind[i] == Kind::Normal {
            s += 2.0 * spin.abs() * p.mass[i].f64() / p.rho[i].f64();
        }
    }
    s / kappa
}

/// Feynman's count 2Ω/κ times the fluid area.
pub fn feynman_target(omega: f64, kappa: f64, fluid_area: f64) -> f64 {
    2.0 * omega.abs() / kappa * fluid_area
}

/// Feynman's count in a finite container: the lattice fills the disc (area A, radius
/// R = √(A/π)) but for a vortex-free annulus along the wall whose width is of the order of the
/// Wigner–Seitz radius r_v = √(κ/(2πΩ)), so N ≈ N_F (1 − 2 r_v/R) (Ruutu et al. 1997), taken here
/// with a width of r_v. At N_F ≈ 30 the annulus takes about a third of the count; at the paper's
/// N_F ≈ 300, a tenth.
pub fn feynman_finite(omega: f64, kappa: f64, fluid_area: f64) -> f64 {
    let nf = feynman_target(omega, kappa, fluid_area);
    if omega == 0.0 || fluid_area <= 0.0 {
        return nf;
    }
    let rv = (kappa / (2.0 * std::f64::consts::PI * omega.abs())).sqrt();
    let r = (fluid_area / std::f64::consts::PI).sqrt();
    (nf * (1.0 - 2.0 * rv / r)).max(0.0)
}

#[cfg(test)]
mod tests {
    /// The small vortex scene's numbers (D = 0.2 cm, Ω = 5 rad/s, κ = 0.01 cm²/s): N_F = 31.4,
    /// r_v = 0.0178 cm, so N_F (1 − 2 r_v/R) = 20.2; at the paper's κ ≈ 1e-3 the annulus costs a
    /// tenth of the count.
    #[test]
    fn finite_container_count() {
        let a = std::f64::consts::PI * 0.1 * 0.1;
        let nf = super::feynman_target(5.0, 0.01, a);
        let nfin = super::feynman_finite(5.0, 0.01, a);
        assert!((nf - 31.416).abs() < 1e-3, "{nf}");
        assert!((nfin - 20.21).abs() < 0.01, "{nfin}");
        let ratio = super::feynman_finite(5.0, 9.97e-4, a) / super::feynman_target(5.0, 9.97e-4, a);
        assert!((ratio - 0.887).abs() < 0.002, "{ratio}");
        assert_eq!(super::feynman_finite(0.0, 0.01, a), 0.0);
    }
}
