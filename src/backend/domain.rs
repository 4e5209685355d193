//! One scene over several MPI ranks: domain decomposition of the CPU backend (issue 13).
//!
//! Each rank owns the particles of a slab of the domain (cuts along x at the quantiles of the
//! particles' x, so every rank owns about as many particles) and holds, besides them, a halo of
//! every particle within `HALO_H` smoothing lengths of its slab. A step runs the CPU backend's own
//! code (`backend::cpu`) over the rank's local particles; the halo is deep enough that every
//! owned particle's step reads only exact values (each pass reads its neighbours within 2h, and
//! the five gathers of a step chain 10h deep, plus what particles move between decompositions),
//! so the halo particles' own results, wrong at the halo's edge, are simply overwritten: after
//! each step every rank sends its owned particles that lie in another rank's halo (`exchange`).
//!
//! Pair sums run in the order of one process's, bit for bit: the local particles are kept in the
//! global internal order (`g`, the index each particle has in a one-process run, which re-sorts
//! the particles by Morton cell every `sph.resort_every` steps; at those steps every rank gathers
//! the state, sorts it as the one process does, and renumbers). So `final_state_sha256` does not
//! depend on the number of ranks, and a checkpoint (the global state in `g` order, exactly the
//! one process's) resumes on any number of ranks.
//!
//! The decomposition is redone at every re-sort and whenever a particle has moved half a
//! smoothing length since the last one (`migrate`), without gathering the state: new cuts from a
//! histogram of x summed over the ranks (the rebalancing), at a re-sort the new internal order by
//! a counting sort over the ranks (cell counts summed; only the cells a cut passes through share
//! their particles' order), then each rank sends its owned particles within the halo of another
//! rank's new slab (those that change owner among them) and takes its particles from its own and
//! those. Reductions (the time step, the blow-up check, the interrupt) are collective every step;
//! snapshots, hashes and checkpoints gather the global state on every rank (at output steps), so
//! every rank's driver takes the same path and only rank 0 writes.
//!
//! Vortex dynamics: at a detection step the ranks gather the normal particles and every rank
//! detects on them (so all hold the same clusters); every step the members' records are gathered
//! and every rank computes the same forces (`vortex_stage`). Not yet over ranks: the `contour`
//! reading of Γ (it needs the superfluid's whole field) and the GPU backend; both are refused.

use std::time::Instant;

use super::cpu::CpuBackend;
use super::{Backend, BlowUp, StageTimers};
use crate::ranks::Ranks;
use crate::sph::params::SolverParams;
use crate::sph::real::Real;
use crate::sph::state::{Kind, Particles, Snapshot};

/// Halo depth in smoothing lengths: five gathers a step (density with collisions, pressure with
/// friction, walls, surface stress, forces), each 2h, and a margin for what particles move
/// between decompositions.
pub const HALO_H: f64 = 12.0;

/// A new decomposition once some particle has moved this many smoothing lengths since the last.
const MOVE_H: f64 = 0.5;

/// Values a particle's record carries across ranks: g, id, kind, then the state.
const RECORD: usize = 17;

/// The CPU backend with its particles split over ranks.
pub struct DomainBackend<T: Real> {
    ranks: &'static Ranks,
    /// The scene's parameters (the local backend runs with re-sorting off: this type re-sorts).
    params: SolverParams,
    /// The scene's initial state (the rotating wall's reference positions, by id).
    initial: Particles<T>,
    local: CpuBackend<T>,
    /// Global internal index of each local particle (ascending).
    g: Vec<u32>,
    /// Whether this rank owns each local particle.
    owned: Vec<bool>,
    /// Local index of each global index held here (u32::MAX where not).
    local_of: Vec<u32>,
    /// Local index of each particle id held here (u32::MAX where not).
    local_of_id: Vec<u32>,
    /// Local indices of owned particles in another rank's halo (sent after every step).
    boundary: Vec<u32>,
    /// Owned particles' positions at the last decomposition.
    x_ref: Vec<f64>,
    y_ref: Vec<f64>,
    /// A particle moved far enough that the next step decomposes anew.
    redo: bool,
    /// The clusters and their forces (vortex dynamics), the same on every rank.
    vortex: Option<crate::vortex::VortexState>,
    n: usize,
    fluid: usize,
    /// Particles this rank held (owned, halo) at the last decomposition, and decompositions done.
    pub counts: (usize, usize),
    pub decompositions: u64,
    /// Bytes this rank sent in halo exchanges and in the migrations of decompositions, and the
    /// halo exchanges done.
    sent_halo: u64,
    sent_gather: u64,
    exchanges: u64,
    /// The largest rank's local particles over the mean, at the last decomposition.
    imbalance: f64,
}

fn record<T: Real>(p: &Particles<T>, k: usize, g: u32, out: &mut Vec<f64>) {
    out.extend_from_slice(&[
        g as f64,
        p.id[k] as f64,
        p.kind[k] as u8 as f64,
        p.x[k].f64(),
        p.y[k].f64(),
        p.vx[k].f64(),
        p.vy[k].f64(),
        p.ax[k].f64(),
        p.ay[k].f64(),
        p.mass[k].f64(),
        p.rho[k].f64(),
        p.p[k].f64(),
        p.vol[k].f64(),
        p.gx[k].f64(),
        p.gy[k].f64(),
        p.bx[k].f64(),
        p.by[k].f64(),
    ]);
}

/// Writes record `r` into slot k of `p` (T from f64: exact, since the record came from a T).
fn put<T: Real>(p: &mut Particles<T>, k: usize, r: &[f64]) {
    p.id[k] = r[1] as u32;
    p.kind[k] = match r[2] as u8 {
        0 => Kind::Normal,
        1 => Kind::Superfluid,
        _ => Kind::Wall,
    };
    let c = T::c;
    p.x[k] = c(r[3]);
    p.y[k] = c(r[4]);
    p.vx[k] = c(r[5]);
    p.vy[k] = c(r[6]);
    p.ax[k] = c(r[7]);
    p.ay[k] = c(r[8]);
    p.mass[k] = c(r[9]);
    p.rho[k] = c(r[10]);
    p.p[k] = c(r[11]);
    p.vol[k] = c(r[12]);
    p.gx[k] = c(r[13]);
    p.gy[k] = c(r[14]);
    p.bx[k] = c(r[15]);
    p.by[k] = c(r[16]);
}

fn with_len<T: Real>(n: usize) -> Particles<T> {
    let z = T::zero();
    Particles {
        id: vec![0; n],
        kind: vec![Kind::Normal; n],
        x: vec![z; n],
        y: vec![z; n],
        vx: vec![z; n],
        vy: vec![z; n],
        ax: vec![z; n],
        ay: vec![z; n],
        mass: vec![z; n],
        rho: vec![z; n],
        p: vec![z; n],
        vol: vec![z; n],
        gx: vec![z; n],
        gy: vec![z; n],
        bx: vec![z; n],
        by: vec![z; n],
    }
}

/// Why a scene cannot run over ranks, if it cannot.
pub fn unsupported(params: &SolverParams, n: usize, size: usize) -> Option<String> {
    if params.viscous_substeps > 1 {
        return Some(format!(
            "`sph.viscous_substeps` = {} over several MPI ranks is not built (each sub-step would need the halo's velocities); set it to 1, or run the scene as one process",
            params.viscous_substeps
        ));
    }
    if params.vortex.as_ref().is_some_and(|v| v.mobile()) {
        return Some(
            "`vortex.mobility` > 0 (or a `vortex.mobility_schedule` with a mobility > 0) over several MPI ranks is not built; set it to 0, or run the scene as one process"
                .into(),
        );
    }
    if params
        .vortex
        .as_ref()
        .is_some_and(|v| v.circulation == crate::vortex::Circulation::Contour)
    {
        return Some(
            "the `contour` reading of Γ over several MPI ranks is not built (it integrates the superfluid's whole velocity field around every cluster); use `vortex.circulation = \"spin\"` or `\"vorticity\"`, or run the scene as one process".into(),
        );
    }
    let cells = crate::sph::grid::Grid::new(params.domain, (2.0 + params.neighbour_skin) * params.h)
        .ncx as usize;
    if size > cells || n < 2 * size {
        return Some(format!(
            "{size} MPI ranks for a domain {cells} neighbour cells across ({n} particles): each rank owns a slab of the domain along x, so at most {} ranks; use fewer ranks or a finer resolution",
            cells.min(n / 2)
        ));
    }
    let width = params.domain.width();
    let halo = HALO_H * params.h;
    if params.domain.periodic_x && width < 2.0 * halo + 1e-12 {
        return Some(format!(
            "the periodic domain is {width:.4e} cm across, less than twice the ranks' halo of {halo:.4e} cm ({HALO_H} h); run it as one process"
        ));
    }
    None
}

impl<T: Real> DomainBackend<T> {
    /// Splits a fresh scene's state over the ranks, sorts it as one process does and evaluates
    /// the first accelerations and time step.
    pub fn new(
        ranks: &'static Ranks,
        params: SolverParams,
        particles: Particles<T>,
    ) -> Result<Self, crate::Error> {
        let n = particles.len();
        if let Some(why) = unsupported(&params, n, ranks.size) {
            return Err(crate::Error::Refused(why));
        }
        let mut b = Self::empty(ranks, params, particles.clone());
        b.vortex = b
            .params
            .vortex
            .as_ref()
            .map(|v| crate::vortex::VortexState {
                xi_h: v.xi_h,
                ..Default::default()
            });
        // one process re-sorts at the start, then evaluates
        b.decompose(particles, true, 0.0, 0, 0.0);
        b.local.evaluate();
        b.vortex_stage();
        let (dt, bad) = b.reduce();
        b.fail(bad)?;
        b.local.dt = dt;
        b.exchange();
        b.local.timers.close_setup();
        Ok(b)
    }

    /// Continues from a checkpoint's global state (one process's internal order).
    #[allow(clippy::too_many_arguments)]
    pub fn restore(
        ranks: &'static Ranks,
        params: SolverParams,
        initial: &Particles<T>,
        saved: Particles<T>,
        vortex: Option<crate::vortex::VortexState>,
        time: f64,
        steps: u64,
        dt: f64,
    ) -> Result<Self, crate::Error> {
        if let Some(why) = unsupported(&params, saved.len(), ranks.size) {
            return Err(crate::Error::Refused(why));
        }
        let mut b = Self::empty(ranks, params, initial.clone());
        b.vortex = b.params.vortex.as_ref().map(|v| {
            vortex.unwrap_or(crate::vortex::VortexState {
                xi_h: v.xi_h,
                ..Default::default()
            })
        });
        b.decompose(saved, false, time, steps, dt);
        Ok(b)
    }

    fn empty(ranks: &'static Ranks, params: SolverParams, initial: Particles<T>) -> Self {
        let n = initial.len();
        let fluid = initial.kind.iter().filter(|k| k.is_fluid()).count();
        let mut local_params = params.clone();
        local_params.resort_every = u64::MAX;
        local_params.vortex = None;
        DomainBackend {
            ranks,
            local: CpuBackend::restore(
                local_params,
                &initial,
                Particles::default(),
                None,
                0.0,
                0,
                0.0,
            ),
            params,
            initial,
            g: vec![],
            owned: vec![],
            local_of: vec![u32::MAX; n],
            local_of_id: vec![u32::MAX; n],
            boundary: vec![],
            x_ref: vec![],
            y_ref: vec![],
            redo: false,
            vortex: None,
            n,
            fluid,
            counts: (0, 0),
            decompositions: 0,
            sent_halo: 0,
            sent_gather: 0,
            exchanges: 0,
            imbalance: 1.0,
        }
    }

    /// The global state (internal order), gathered from every rank's owned particles.
    fn gather(&self) -> Particles<T> {
        let p = &self.local.particles;
        let mut mine = Vec::with_capacity(self.owned.len() * RECORD);
        for k in 0..p.len() {
            if self.owned[k] {
                record(p, k, self.g[k], &mut mine);
            }
        }
        let all = self.ranks.all_gather_f64(&mine);
        let mut out = with_len::<T>(self.n);
        for r in all.chunks_exact(RECORD) {
            put(&mut out, r[0] as usize, r);
        }
        out
    }

    /// Takes this rank's particles and halo from the global state `global` (internal order, held
    /// by every rank: a fresh scene or a checkpoint), after sorting it as one process does when
    /// `resort`; the local backend continues from them at `time`, `steps`, `dt`.
    fn decompose(&mut self, global: Particles<T>, resort: bool, time: f64, steps: u64, dt: f64) {
        let mut global = global;
        if resort {
            let mut nb = crate::sph::grid::Neighbours::<T>::default();
            nb.bin(&self.local.grid, &global.x, &global.y);
            global.permute(&nb.sorted);
        }
        let xs: Vec<f64> = global.x.iter().map(|v| v.f64()).collect();
        let cuts = self.cuts(&xs, false);
        let mut pool = Vec::with_capacity(global.len() * RECORD);
        for k in 0..global.len() {
            record(&global, k, k as u32, &mut pool);
        }
        self.install(&pool, &cuts, time, steps, dt);
    }

    /// A new decomposition in the middle of a step (after the drift, when every particle held
    /// here is exact), without gathering the state: new cuts from a histogram of the owned
    /// particles' x over all ranks; at a re-sort step the new internal order by a counting sort
    /// over the ranks (`resort_ids`); then every rank sends its owned particles that lie within
    /// the halo of another rank's new slab (the particles that change owner among them), and
    /// takes its own particles and those records.
    fn migrate(&mut self, resort: bool) {
        let t0 = Instant::now();
        let g = if resort {
            self.resort_ids()
        } else {
            self.g.clone()
        };
        let p = &self.local.particles;
        let owned_x: Vec<f64> = (0..p.len())
            .filter(|&k| self.owned[k])
            .map(|k| p.x[k].f64())
            .collect();
        let cuts = self.cuts(&owned_x, true);
        let slabs = self.slabs(&cuts);
        let (mut keep, mut send) = (vec![], vec![]);
        for (k, &gk) in g.iter().enumerate() {
            if !self.owned[k] {
                continue;
            }
            let x = p.x[k].f64();
            record(p, k, gk, &mut keep);
            if slabs
                .iter()
                .enumerate()
                .any(|(r, &(a, b))| r != self.ranks.rank && self.gap(x, a, b) < self.halo())
            {
                record(p, k, gk, &mut send);
            }
        }
        let recv = self.ranks.all_gather_f64(&send);
        self.sent_gather += send.len() as u64 * 8;
        keep.extend_from_slice(&recv);
        let (time, steps, dt) = (self.local.time, self.local.steps, self.local.dt);
        self.install(&keep, &cuts, time, steps, dt);
        *self.local.timers.stages.entry("decomposition").or_default() += t0.elapsed();
    }

    /// The internal order after one process's re-sort (a stable counting sort of the particles by
    /// Morton cell, `CpuBackend::resort`), for the particles this rank owns (u32::MAX for the
    /// others): the global count of every cell summed over the ranks gives each cell's first
    /// index; within a cell the particles keep their order, which only the cells cut by a slab
    /// boundary need to share (their owned particles' cell and index are gathered).
    fn resort_ids(&mut self) -> Vec<u32> {
        let grid = &self.local.grid;
        let p = &self.local.particles;
        let key = |k: usize| {
            let (cx, cy) = grid.cell_of(p.x[k].f64(), p.y[k].f64());
            crate::sph::grid::morton(cx, cy) as usize
        };
        let owned: Vec<usize> = (0..p.len()).filter(|&k| self.owned[k]).collect();
        let keys: Vec<usize> = owned.iter().map(|&k| key(k)).collect();
        let mut mine = vec![0.0f64; grid.nkeys];
        for &c in &keys {
            mine[c] += 1.0;
        }
        let mut all = mine.clone();
        self.ranks.sum_f64(&mut all);
        // first index of each cell
        let mut base = vec![0u64; grid.nkeys];
        let mut at = 0u64;
        for c in 0..grid.nkeys {
            base[c] = at;
            at += all[c] as u64;
        }
        // cells with particles on other ranks: their owned particles' (cell, index) shared
        let mut shared = vec![];
        for (&k, &c) in owned.iter().zip(&keys) {
            if mine[c] != all[c] {
                shared.extend_from_slice(&[c as f64, self.g[k] as f64]);
            }
        }
        let shared = self.ranks.all_gather_f64(&shared);
        let mut in_cell: std::collections::HashMap<usize, Vec<u32>> = Default::default();
        for r in shared.chunks_exact(2) {
            in_cell.entry(r[0] as usize).or_default().push(r[1] as u32);
        }
        in_cell.values_mut().for_each(|v| v.sort_unstable());
        // this rank's own particles in each cell, by their old index
        let mut order: Vec<usize> = (0..owned.len()).collect();
        order.sort_unstable_by_key(|&j| (keys[j], self.g[owned[j]]));
        let mut out = vec![u32::MAX; p.len()];
        let mut j = 0;
        while j < order.len() {
            let c = keys[order[j]];
            let mut e = j;
            while e < order.len() && keys[order[e]] == c {
                e += 1;
            }
            for (pos, &o) in order[j..e].iter().enumerate() {
                let k = owned[o];
                let within = match in_cell.get(&c) {
                    Some(v) => v.partition_point(|&x| x < self.g[k]) as u64,
                    None => pos as u64,
                };
                out[k] = (base[c] + within) as u32;
            }
            j = e;
        }
        out
    }

    /// Cuts along x giving every rank about as many particles: the bin edges of a histogram of
    /// `xs` (over all ranks when `reduce`; the same on every rank either way).
    fn cuts(&self, xs: &[f64], reduce: bool) -> Vec<f64> {
        const BINS: usize = 8192;
        let d = self.params.domain;
        let pad = 4.0 * self.params.h;
        let (lo, hi) = (d.x0 - pad, d.x1 + pad);
        let w = (hi - lo) / BINS as f64;
        let mut hist = vec![0.0f64; BINS];
        for &x in xs {
            hist[(((x - lo) / w).floor().max(0.0) as usize).min(BINS - 1)] += 1.0;
        }
        if reduce {
            self.ranks.sum_f64(&mut hist);
        }
        let n: f64 = hist.iter().sum();
        let size = self.ranks.size;
        let mut cuts = Vec::with_capacity(size - 1);
        let mut cum = 0.0;
        let mut b = 0;
        for r in 1..size {
            let want = (r as f64 * n / size as f64).floor();
            while b < BINS && cum + hist[b] <= want {
                cum += hist[b];
                b += 1;
            }
            cuts.push(lo + b as f64 * w);
        }
        cuts
    }

    fn halo(&self) -> f64 {
        HALO_H * self.params.h
    }

    /// Every rank's slab [a, b) under `cuts`.
    fn slabs(&self, cuts: &[f64]) -> Vec<(f64, f64)> {
        let size = self.ranks.size;
        (0..size)
            .map(|r| {
                (
                    if r == 0 { f64::MIN } else { cuts[r - 1] },
                    if r + 1 == size { f64::MAX } else { cuts[r] },
                )
            })
            .collect()
    }

    /// Distance from x to the slab [a, b) (minimum image across a periodic x).
    fn gap(&self, x: f64, a: f64, b: f64) -> f64 {
        let d = self.params.domain;
        let plain = |x: f64| {
            if x < a {
                a - x
            } else if x >= b {
                x - b
            } else {
                0.0
            }
        };
        if d.periodic_x {
            let width = d.width();
            plain(x).min(plain(x - width)).min(plain(x + width))
        } else {
            plain(x)
        }
    }

    /// Takes as this rank's particles those of the records `pool` (each with its internal index;
    /// a particle may come twice) that it owns under `cuts` or that lie within its halo, in
    /// internal order, and continues the local backend from them.
    fn install(&mut self, pool: &[f64], cuts: &[f64], time: f64, steps: u64, dt: f64) {
        let rank = self.ranks.rank;
        let slabs = self.slabs(cuts);
        let (lo, hi) = slabs[rank];
        let halo = self.halo();
        let owner = |x: f64| cuts.iter().filter(|&&c| x >= c).count();
        let mut take: Vec<&[f64]> = pool
            .chunks_exact(RECORD)
            .filter(|r| owner(r[3]) == rank || self.gap(r[3], lo, hi) < halo)
            .collect();
        take.sort_by(|a, b| a[0].total_cmp(&b[0]));
        take.dedup_by(|a, b| a[0] == b[0]);
        let mut local = with_len::<T>(take.len());
        let mut owned = Vec::with_capacity(take.len());
        let mut boundary = vec![];
        self.local_of.iter_mut().for_each(|v| *v = u32::MAX);
        self.local_of_id.iter_mut().for_each(|v| *v = u32::MAX);
        for (l, r) in take.iter().enumerate() {
            put(&mut local, l, r);
            let mine = owner(r[3]) == rank;
            if mine
                && slabs
                    .iter()
                    .enumerate()
                    .any(|(q, &(a, b))| q != rank && self.gap(r[3], a, b) < halo)
            {
                boundary.push(l as u32);
            }
            owned.push(mine);
            self.local_of[r[0] as usize] = l as u32;
            self.local_of_id[r[1] as usize] = l as u32;
        }
        self.x_ref = local.x.iter().map(|v| v.f64()).collect();
        self.y_ref = local.y.iter().map(|v| v.f64()).collect();
        self.counts = (
            owned.iter().filter(|&&o| o).count(),
            owned.iter().filter(|&&o| !o).count(),
        );
        // the load: the largest rank's local particles (owned and halo: what a step costs) over
        // the mean
        let mut load = [(self.counts.0 + self.counts.1) as f64, 0.0];
        load[1] = load[0];
        self.ranks.max_f64(&mut load[..1]);
        self.ranks.sum_f64(&mut load[1..]);
        self.imbalance = load[0] / (load[1] / self.ranks.size as f64).max(1.0);
        self.g = take.iter().map(|r| r[0] as u32).collect();
        self.owned = owned;
        self.boundary = boundary;
        let timers = std::mem::take(&mut self.local.timers);
        let mut local_params = self.params.clone();
        local_params.resort_every = u64::MAX;
        // this type runs the vortex stage, over every rank's members
        local_params.vortex = None;
        self.local = CpuBackend::restore(local_params, &self.initial, local, None, time, steps, dt);
        self.local.timers = timers;
        self.redo = false;
        self.decompositions += 1;
    }

    /// Sends every owned particle in another rank's halo to the ranks, and takes the records of
    /// this rank's halo particles.
    fn exchange(&mut self) {
        let t0 = Instant::now();
        let p = &self.local.particles;
        let mut mine = Vec::with_capacity(self.boundary.len() * RECORD);
        for &k in &self.boundary {
            record(p, k as usize, self.g[k as usize], &mut mine);
        }
        self.sent_halo += mine.len() as u64 * 8;
        self.exchanges += 1;
        let all = self.ranks.all_gather_f64(&mine);
        let p = &mut self.local.particles;
        for r in all.chunks_exact(RECORD) {
            let l = self.local_of[r[0] as usize];
            if l != u32::MAX && !self.owned[l as usize] {
                put(p, l as usize, r);
            }
        }
        *self.local.timers.stages.entry("halo_exchange").or_default() += t0.elapsed();
    }

    /// The time step over every rank's owned particles, the first unphysical particle (its
    /// global index), and whether some particle moved far enough for a new decomposition; an
    /// interrupt on any rank is raised on all.
    fn reduce(&mut self) -> (f64, Option<usize>) {
        let (v2, a2, bad) = self.local.scan_raw(Some(&self.owned));
        let p = &self.local.particles;
        let mut moved = 0.0f64;
        for k in 0..p.len() {
            if self.owned[k] {
                let dx = p.x[k].f64() - self.x_ref[k];
                let dy = p.y[k].f64() - self.y_ref[k];
                moved = moved.max(dx * dx + dy * dy);
            }
        }
        // maxima: a bad particle as −g so that the lowest global index wins
        let mut v = [
            v2,
            a2,
            bad.map_or(f64::MIN, |k| -(self.g[k] as f64)),
            moved,
            crate::signals::pending() as f64,
        ];
        self.ranks.max_f64(&mut v);
        crate::signals::agree(v[4] as u8);
        let limit = MOVE_H * self.params.h;
        self.redo = v[3] > limit * limit;
        let bad = (v[2] > f64::MIN).then(|| (-v[2]) as usize);
        (self.params.time_step(v[0].sqrt(), v[1].sqrt()), bad)
    }

    /// One process's vortex stage (`CpuBackend::evaluate`, after the forces) over the ranks: at a
    /// detection step every rank gathers the normal particles (id, position, mass: a sixth of the
    /// fluid, 4 values each) and detects on them, so every rank holds the same clusters; every
    /// step each rank samples the members it owns, the members' records are gathered in cluster
    /// order, every rank computes the same Γ, centres and forces from them, and adds each
    /// cluster's F/M to the members it holds.
    fn vortex_stage(&mut self) {
        let (Some(vp), Some(mut state)) = (self.params.vortex.clone(), self.vortex.take()) else {
            return;
        };
        let d = crate::vortex::Dynamics { params: &vp };
        let steps = self.local.steps;
        if d.detects_at(steps) {
            let t0 = Instant::now();
            // what the detection reads: id, position, mass (exact in f64)
            let p = &self.local.particles;
            let mut mine = vec![];
            for k in 0..p.len() {
                if self.owned[k] && p.kind[k] == Kind::Normal {
                    mine.extend_from_slice(&[
                        p.id[k] as f64,
                        p.x[k].f64(),
                        p.y[k].f64(),
                        p.mass[k].f64(),
                    ]);
                }
            }
            let all = self.ranks.all_gather_f64(&mine);
            let normals: Particles<T> =
                crate::vortex::normals_alone(all.chunks_exact(4).map(|r| [r[0], r[1], r[2], r[3]]));
            d.detect(&normals, steps, &mut state);
            *self.local.timers.stages.entry("vortex_detect").or_default() += t0.elapsed();
        }
        let t0 = Instant::now();
        // the members this rank owns, by their place in cluster order
        let p = &self.local.particles;
        let members = crate::vortex::Members::in_cluster_order(&state);
        let ids = state.clusters.iter().flat_map(|c| &c.ids);
        let (mut at, mut index) = (vec![], vec![]);
        for (a, &id) in ids.enumerate() {
            let k = self.local_of_id[id as usize];
            if k != u32::MAX && self.owned[k as usize] {
                at.push(a);
                index.push(k as usize);
            }
        }
        let m = members.index.len();
        let curl = vp.circulation == crate::vortex::Circulation::Vorticity;
        let samples = self.local.samples(&index, curl);
        let mut mine = Vec::with_capacity(index.len() * 11);
        for ((&a, &k), s) in at.iter().zip(&index).zip(&samples) {
            mine.extend_from_slice(&[
                a as f64,
                p.x[k].f64(),
                p.y[k].f64(),
                p.vx[k].f64(),
                p.vy[k].f64(),
                p.mass[k].f64(),
                p.rho[k].f64(),
                s.svx,
                s.svy,
                s.count as f64,
                s.curl,
            ]);
        }
        let all = self.ranks.all_gather_f64(&mine);
        let mut recs = vec![[0.0f64; 11]; m];
        for r in all.chunks_exact(11) {
            recs[r[0] as usize].copy_from_slice(r);
        }
        // the members alone as a particle state, in cluster order (their values exact in T)
        let (members_p, all_samples) = crate::vortex::members_alone::<T>(
            recs.iter().map(|r| std::array::from_fn(|k| r[k + 1])),
        );
        d.forces(&members_p, &members, &all_samples, &mut state);
        // F/M on the members held here (halo copies too: the exchange overwrites them)
        let p = &mut self.local.particles;
        for c in &state.clusters {
            let (ax, ay) = c.acceleration();
            let (ax, ay) = (T::c(ax), T::c(ay));
            for &id in &c.ids {
                let k = self.local_of_id[id as usize];
                if k != u32::MAX {
                    p.ax[k as usize] += ax;
                    p.ay[k as usize] += ay;
                }
            }
        }
        self.vortex = Some(state);
        *self.local.timers.stages.entry("vortex_forces").or_default() += t0.elapsed();
    }

    /// The blow-up of global particle `bad`, described by the rank that owns it.
    fn fail(&self, bad: Option<usize>) -> Result<(), BlowUp> {
        let Some(g) = bad else { return Ok(()) };
        let l = self.local_of[g];
        let mine = l != u32::MAX && self.owned[l as usize];
        let text: Vec<f64> = if mine {
            let e = self.local.check(Some(l as usize)).err();
            let what = e.map(|e| format!("{}\u{0}{}", e.particle, e.what));
            what.unwrap_or_default().bytes().map(|b| b as f64).collect()
        } else {
            vec![]
        };
        let all = self.ranks.all_gather_f64(&text);
        let bytes: Vec<u8> = all.iter().map(|&b| b as u8).collect();
        let s = String::from_utf8_lossy(&bytes);
        let (id, what) = s.split_once('\u{0}').unwrap_or(("0", "is unphysical"));
        Err(BlowUp {
            step: self.local.steps,
            time: self.local.time,
            particle: id.parse().unwrap_or(0),
            what: what.to_string(),
        })
    }
}

impl<T: Real> Backend for DomainBackend<T> {
    fn name(&self) -> String {
        format!("cpu-rayon {} × {} MPI ranks", T::NAME, self.ranks.size)
    }

    fn len(&self) -> usize {
        self.n
    }

    fn fluid_len(&self) -> usize {
        self.fluid
    }

    fn time(&self) -> f64 {
        self.local.time
    }

    fn steps(&self) -> u64 {
        self.local.steps
    }

    fn dt(&self) -> f64 {
        self.local.dt
    }

    /// One process's step (`CpuBackend::step`), over this rank's particles: kick and drift, the
    /// walls, at a re-sort step (or after large moves) a new decomposition, the passes, the
    /// second kick, the collective time step and check, and the halo exchange.
    fn step(&mut self) -> Result<(), BlowUp> {
        let dt = self.local.dt;
        let half = T::c(0.5 * dt);
        let l = &mut self.local;
        l.timers.time("integrate", || {
            super::cpu::kick_drift(&mut l.particles, T::c(dt), &l.params);
        });
        l.time += dt;
        l.steps += 1;
        l.move_walls();
        let resort = l.steps.is_multiple_of(self.params.resort_every);
        if resort || self.redo {
            self.migrate(resort);
        }
        self.local.evaluate();
        self.vortex_stage();
        let l = &mut self.local;
        l.timers
            .time("integrate", || super::cpu::kick(&mut l.particles, half));
        let t0 = Instant::now();
        let (dt, bad) = self.reduce();
        *self.local.timers.stages.entry("check").or_default() += t0.elapsed();
        self.fail(bad)?;
        self.local.dt = dt;
        self.exchange();
        Ok(())
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot::from_particles(&self.gather())
    }

    fn state_hash(&self) -> String {
        super::state_hash(&self.gather())
    }

    fn timers(&self) -> &StageTimers {
        &self.local.timers
    }

    fn precision(&self) -> &'static str {
        T::NAME
    }

    /// The global state in one process's internal order: the same bytes as a one-process
    /// checkpoint, so it resumes on any number of ranks.
    fn encode_state(&self) -> Vec<u8> {
        let mut out = self.gather().encode();
        if let Some(v) = &self.vortex {
            out.extend_from_slice(&v.encode());
        }
        out
    }

    fn vortices(&self) -> Option<&crate::vortex::VortexState> {
        self.vortex.as_ref()
    }

    fn params(&self) -> &SolverParams {
        &self.params
    }

    /// The decomposition as this rank saw it (rank 0's, in the manifest): ranks, this rank's owned
    /// and halo particles at the last decomposition, decompositions done, and bytes sent a step.
    fn decomposition(&self) -> Option<serde_json::Value> {
        let per = |b: u64| b as f64 / self.exchanges.max(1) as f64;
        Some(serde_json::json!({
            "ranks": self.ranks.size,
            "rank": self.ranks.rank,
            "owned_particles": self.counts.0,
            "halo_particles": self.counts.1,
            "halo_depth_h": HALO_H,
            "load_imbalance": self.imbalance,
            "decompositions": self.decompositions,
            "halo_bytes_sent_per_step": per(self.sent_halo),
            "migration_bytes_sent_per_step": per(self.sent_gather),
        }))
    }
}
