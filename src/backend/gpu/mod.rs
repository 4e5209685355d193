//! The GPU backend: every pass of the step as a wgpu compute shader (`shaders/sph/`, one WGSL file
//! per pass of `sph::passes`, same stem), in f32, on the adapter `crate::device` opens.
//!
//! Each step is one submission: kick and drift, the rotating wall, the neighbour cells (binning
//! with u32 atomic counts, a work-group prefix sum, a scatter, particles in id order within each
//! cell, the reorder of the particle arrays into cell order), density with collisions, pressure
//! with the superfluid's friction, the walls' ghost state, every force, the second kick, the
//! viscous sub-steps where a scene asks for them (`shaders/sph/viscous.wgsl`), and the scan for
//! the next time step. Only that scan's 16 bytes come back each step; the state is read
//! back on demand (snapshots, checkpoints, hashes). Every kernel is a gather, so no float atomics
//! are needed and a run is deterministic on a given adapter.
//!
//! Vortex dynamics: the detection stays on the CPU. At a detection step the device compacts the
//! normal particles' ids, positions and masses (`shaders/vortex/normals.wgsl`), only those come
//! back, and the clusters are found by the CPU backend's code; their member ids go to the device. Every step
//! the device gathers each member's record (`shaders/vortex/sample.wgsl`: position, velocity,
//! mass, density, its superfluid neighbours' velocity sum and count, the curl), only those records
//! come back, the host computes Γ, the centres and the forces (`vortex::Dynamics::forces`, the
//! CPU backend's code) and uploads one acceleration per member, which the device adds before the
//! kick and the time-step scan.
//!
//! The `contour` reading of Γ needs the superfluid's velocity field around each cluster: with it
//! the whole state is read back every step.
//!
//! Frames are splatted from the solver's buffers (`frames.rs`, `shaders/sph/frames.wgsl`) by the
//! renderer on the same device; the state is read back only for rows, VTK, checkpoints, the
//! hash, and the frames whose diagnostics the host computes (clusters, velocity arrows, the
//! rotational force).

mod frames;
mod params;

pub use params::Params;

use std::sync::mpsc;
use std::time::Instant;

use super::{Backend, BlowUp, StageTimers};
use crate::sph::params::SolverParams;
use crate::sph::state::{Kind, Particles, Snapshot};
use crate::vortex::{Dynamics, Members, VortexState};

/// The shared part of every pass (prepended to each file below).
pub const COMMON: &str = include_str!("../../../shaders/sph/common.wgsl");

/// The neighbour-cell ranges the gathering passes share (after the common part).
pub const CELLS: &str = include_str!("../../../shaders/sph/cells.wgsl");

/// The neighbour-list accessors the gathering passes share (after the pass).
pub const LISTS: &str = include_str!("../../../shaders/sph/lists.wgsl");

/// The passes that read the neighbour lists.
const LIST_READERS: &[&str] = &[
    "density",
    "pressure",
    "walls",
    "colour",
    "forces",
    "viscous",
    "vortex/sample",
];

/// Buffers the neighbour lists are split over (nbr0 … nbr3 in the shaders).
const NBR_PARTS: usize = 4;

/// (stem, source) of each solver shader, without the common part.
pub const SHADERS: &[(&str, &str)] = &[
    ("density", include_str!("../../../shaders/sph/density.wgsl")),
    (
        "pressure",
        include_str!("../../../shaders/sph/pressure.wgsl"),
    ),
    ("walls", include_str!("../../../shaders/sph/walls.wgsl")),
    ("colour", include_str!("../../../shaders/sph/colour.wgsl")),
    ("forces", include_str!("../../../shaders/sph/forces.wgsl")),
    ("viscous", include_str!("../../../shaders/sph/viscous.wgsl")),
    (
        "integrate",
        include_str!("../../../shaders/sph/integrate.wgsl"),
    ),
    ("grid", include_str!("../../../shaders/sph/grid.wgsl")),
    ("reorder", include_str!("../../../shaders/sph/reorder.wgsl")),
    (
        "vortex/sample",
        include_str!("../../../shaders/vortex/sample.wgsl"),
    ),
    (
        "vortex/apply",
        include_str!("../../../shaders/vortex/apply.wgsl"),
    ),
    (
        "vortex/normals",
        include_str!("../../../shaders/vortex/normals.wgsl"),
    ),
];

/// The prefix sum (its own uniform; no common part).
pub const SCAN: &str = include_str!("../../../shaders/sph/scan.wgsl");

/// The full source of a solver shader (the common part, then the pass).
pub fn source(stem: &str) -> String {
    let (_, body) = SHADERS
        .iter()
        .find(|(s, _)| *s == stem)
        .unwrap_or_else(|| panic!("no solver shader {stem}"));
    if stem == "grid" {
        format!("{COMMON}\n{body}\n{CELLS}")
    } else if LIST_READERS.contains(&stem) {
        format!("{COMMON}\n{body}\n{LISTS}")
    } else {
        format!("{COMMON}\n{body}")
    }
}

const WG: u32 = 64;
/// Values one work group of the prefix sum scans.
const SCAN_BLOCK: u32 = 1024;

/// Work groups for `items` items of `per` each: (x, y), two-dimensional past 65 535.
fn groups(items: u32, per: u32) -> (u32, u32) {
    let g = items.div_ceil(per).max(1);
    if g <= 65_535 {
        (g, 1)
    } else {
        (65_535, g.div_ceil(65_535))
    }
}

#[derive(Clone, Copy)]
enum Access {
    Uniform,
    Read,
    Write,
}

/// A pipeline and its bind group.
struct Kernel {
    pipeline: wgpu::ComputePipeline,
    bind: wgpu::BindGroup,
}

/// One kernel per entry of `entries` of a module whose bindings are `binds` in order (binding k
/// is `binds[k]`); the entries share one bind group.
fn kernels<const N: usize>(
    d: &wgpu::Device,
    label: &str,
    src: &str,
    binds: &[(&wgpu::Buffer, Access)],
    entries: [&str; N],
) -> [Kernel; N] {
    let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let types: Vec<wgpu::BufferBindingType> = binds
        .iter()
        .map(|(_, a)| match a {
            Access::Uniform => wgpu::BufferBindingType::Uniform,
            Access::Read => wgpu::BufferBindingType::Storage { read_only: true },
            Access::Write => wgpu::BufferBindingType::Storage { read_only: false },
        })
        .collect();
    let (layout, pl) = crate::device::compute_layout(d, label, &types);
    let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout: &layout,
        entries: &binds
            .iter()
            .enumerate()
            .map(|(k, (b, _))| wgpu::BindGroupEntry {
                binding: k as u32,
                resource: b.as_entire_binding(),
            })
            .collect::<Vec<_>>(),
    });
    entries.map(|entry| Kernel {
        pipeline: crate::device::compute_pipeline(d, &pl, &module, entry),
        bind: bind.clone(),
    })
}

/// The kernels of the solver shader `stem` (see [`source`]), its bindings given in parts.
fn pass_kernels<const N: usize>(
    d: &wgpu::Device,
    stem: &str,
    binds: &[&[(&wgpu::Buffer, Access)]],
    entries: [&str; N],
) -> [Kernel; N] {
    kernels(
        d,
        &format!("{stem}.wgsl"),
        &source(stem),
        &binds.concat(),
        entries,
    )
}

/// Every solver kernel, by pass.
struct Kernels {
    density: Kernel,
    pressure: Kernel,
    walls: Kernel,
    colour: Kernel,
    forces: Kernel,
    viscous_rates: Kernel,
    viscous_kick: Kernel,
    kick_drift: Kernel,
    move_walls: Kernel,
    collide: Kernel,
    kick: Kernel,
    scan: Kernel,
    bin: Kernel,
    scatter: Kernel,
    sort: Kernel,
    list: Kernel,
    reorder: Kernel,
    index_ids: Kernel,
    sample: Kernel,
    apply: Kernel,
    normals: Kernel,
}

/// The device buffers.
struct Buffers {
    params: wgpu::Buffer,
    /// (x, y, vx, vy), (ax, ay, bx, by), (mass bits, kind, id, 0), and their reorder copies.
    pv: wgpu::Buffer,
    acc: wgpu::Buffer,
    attr: wgpu::Buffer,
    pv2: wgpu::Buffer,
    acc2: wgpu::Buffer,
    attr2: wgpu::Buffer,
    /// Wall particles' positions relative to the rotation centre at t = 0, by id.
    origin: wgpu::Buffer,
    /// (ρ, V, Tait pressure, 0).
    dens: wgpu::Buffer,
    pres: wgpu::Buffer,
    dv: wgpu::Buffer,
    /// Walls: the ghost velocities (gx, gy, gnx, gny); fluid particles: the superfluid's
    /// friction (fax, fay, share x, share y), zero on normal particles.
    aux: wgpu::Buffer,
    /// The Hu–Adams surface stress (sxx, sxy, syy, 0), when surface tension is on.
    stress: wgpu::Buffer,
    /// The normal particles' viscous accelerations of one viscous sub-step.
    vsub: wgpu::Buffer,
    sorted: wgpu::Buffer,
    /// Neighbour lists: per particle a count and `list_width` indices, slot-major, split by slot
    /// over up to four buffers (the unused ones 16 bytes).
    nbr: [wgpu::Buffer; NBR_PARTS],
    counts: wgpu::Buffer,
    fill: wgpu::Buffer,
    starts: wgpu::Buffer,
    reduce: wgpu::Buffer,
    reduce_read: wgpu::Buffer,
    /// The prefix sum's levels: (uniform with n, block sums).
    levels: Vec<(wgpu::Buffer, wgpu::Buffer, u32)>,
    /// Vortex stage: [member count, member ids...], id → index, the members' records (and their
    /// read-back copy), one acceleration per member.
    members: wgpu::Buffer,
    id_index: wgpu::Buffer,
    vrec: wgpu::Buffer,
    vrec_read: wgpu::Buffer,
    vacc: wgpu::Buffer,
    /// Detection steps: the normal particles' (id, x, y, mass) and their count, with read-back
    /// copies.
    normals: wgpu::Buffer,
    normals_read: wgpu::Buffer,
    normals_count: wgpu::Buffer,
    normals_count_read: wgpu::Buffer,
    /// Bytes of all of them.
    bytes: u64,
}

/// Device memory (bytes) the solver's buffers take for `n` particles in `ncells` cells with
/// `member_cap` possible vortex members and lists `list_width` wide: the sum of what
/// `GpuBackend::buffers` and the frames' splatter allocate (a test checks the two agree), known
/// before anything is allocated.
fn device_bytes(n: usize, ncells: u32, member_cap: usize, list_width: u32, part_slots: u32) -> u64 {
    let r = |b: u64| b.max(16).next_multiple_of(16);
    let n = n as u64;
    let cells = ncells as u64 + 1;
    let m = member_cap as u64;
    let mut scan = 0;
    let mut len = cells as u32;
    loop {
        let blocks = len.div_ceil(SCAN_BLOCK);
        scan += 16 + r(blocks as u64 * 4);
        if blocks <= 1 {
            break;
        }
        len = blocks;
    }
    let lists: u64 = (0..NBR_PARTS as u64)
        .map(|k| {
            let slots = (list_width as u64 + 1).saturating_sub(k * part_slots as u64);
            r(n * slots.min(part_slots as u64) * 4)
        })
        .sum();
    r(std::mem::size_of::<Params>() as u64)
        + 9 * r(n * 16)
        + 3 * r(n * 8)
        + 3 * r(n * 4)
        + lists
        + 3 * r(cells * 4)
        + 2 * r(16)
        + scan
        + r((m + 1) * 4)
        + 2 * r(m * MEMBER_BYTES)
        + 3 * r(m * 16)
        + 2 * 16
        + frames::Splatter::bytes(n as usize)
}

/// Bytes of one member record (`Member` in shaders/vortex/sample.wgsl).
const MEMBER_BYTES: u64 = 48;

/// The stages of a step, each timed on its own when profiling.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Stage {
    Drift,
    Neighbours,
    Density,
    Pressure,
    Walls,
    Forces,
    Kick,
    /// The viscous sub-steps after the kick (`sph.viscous_substeps` > 1).
    Viscous,
    Scan,
    /// F/M of the clusters added to their members.
    VortexApply,
}

impl Stage {
    fn name(self) -> &'static str {
        match self {
            Stage::Drift => "integrate",
            Stage::Neighbours => "neighbours",
            Stage::Density => "density",
            Stage::Pressure => "pressure",
            Stage::Walls => "walls",
            Stage::Forces => "forces",
            Stage::Kick => "integrate",
            Stage::Viscous => "viscous_substeps",
            Stage::Scan => "check",
            Stage::VortexApply => "vortex_forces",
        }
    }
}

/// Every stage up to the forces, of a step (with the drift) and of the first evaluation.
const STEP_HEAD: [Stage; 6] = [
    Stage::Drift,
    Stage::Neighbours,
    Stage::Density,
    Stage::Pressure,
    Stage::Walls,
    Stage::Forces,
];

/// Why a scene cannot run on the GPU backend, if it cannot (a guard: scene files already need three
/// kernel supports across a periodic side, which is five cells of h).
fn unsupported(params: &SolverParams) -> Option<String> {
    let grid = params::grid(params);
    let d = params.domain;
    let least = 2 * params::REACH + 1;
    if (d.periodic_x && grid.ncx < least) || (d.periodic_y && grid.ncy < least) {
        return Some(format!(
            "a periodic side of the domain holds fewer than {least} cells of h ({} × {}); the GPU backend needs at least {least} (lower `sph.h_over_dp` or enlarge the domain)",
            grid.ncx, grid.ncy
        ));
    }
    None
}

/// The wgpu backend (f32).
pub struct GpuBackend {
    params: SolverParams,
    base: Params,
    n: usize,
    fluid: usize,
    ncells: u32,
    dev: crate::device::Device,
    b: Buffers,
    k: Kernels,
    /// scan_block and add per level.
    scan: Vec<(Kernel, Kernel)>,
    time: f64,
    steps: u64,
    dt: f64,
    timers: StageTimers,
    /// Submit and time each stage on its own (for `he4sph bench`); else one submission a step.
    pub profile: bool,
    /// The clusters and their forces, when the scene has vortex dynamics.
    vortex: Option<VortexState>,
    /// Members on the device (of the last detection).
    members: u32,
    /// Timestamp queries, where the adapter has them (profiling only).
    stamps: Option<Stamps>,
    /// Frames' splat inputs written from the solver's buffers.
    splatter: frames::Splatter,
    /// Device bytes estimated before allocating (`device_bytes`).
    estimate: u64,
    /// Reads of the whole state back to the host (snapshots, checkpoints, hashes, detections).
    state_reads: std::sync::atomic::AtomicU64,
}

/// Timestamps at the start and end of every compute pass of a profiled step, by stage.
struct Stamps {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    /// Pairs of slots.
    cap: u32,
    /// The stage of each pair written so far this step.
    owners: std::cell::RefCell<Vec<&'static str>>,
    /// Nanoseconds per tick.
    period: f64,
}

impl Stamps {
    fn new(d: &crate::device::Device) -> Option<Stamps> {
        if !d.features.contains(wgpu::Features::TIMESTAMP_QUERY) {
            return None;
        }
        let cap = 64u32;
        let buf = |label: &str, usage: wgpu::BufferUsages| {
            d.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: cap as u64 * 16,
                usage,
                mapped_at_creation: false,
            })
        };
        Some(Stamps {
            set: d.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("pass timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2 * cap,
            }),
            resolve: buf(
                "timestamps",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            read: buf(
                "timestamps read",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            cap,
            owners: std::cell::RefCell::new(vec![]),
            period: d.queue.get_timestamp_period() as f64,
        })
    }
}

impl GpuBackend {
    /// Opens the device, uploads the state, sorts it into cells, evaluates the first
    /// accelerations and the first time step.
    pub fn new(params: SolverParams, particles: Particles<f32>) -> Result<Self, crate::Error> {
        Self::new_with_binding_limit(params, particles, None)
    }

    /// As [`GpuBackend::new`], with storage bindings of at most `binding_limit` bytes (None: the
    /// adapter's limit), so that the split of the neighbour lists can be tested on small scenes.
    pub fn new_with_binding_limit(
        params: SolverParams,
        particles: Particles<f32>,
        binding_limit: Option<u64>,
    ) -> Result<Self, crate::Error> {
        let mut b = Self::open(params, &particles, binding_limit)?;
        b.vortex = b.params.vortex.as_ref().map(|v| VortexState {
            xi_h: v.xi_h,
            ..Default::default()
        });
        b.upload(&particles);
        let p = b.base.at(&b.params, 0.0, 0.0);
        b.dev
            .queue
            .write_buffer(&b.b.params, 0, bytemuck::bytes_of(&p));
        let (vmax2, amax2, bad) = b.evaluate(&STEP_HEAD[1..], false)?;
        b.check(bad)?;
        b.dt = b.params.time_step(vmax2.sqrt(), amax2.sqrt());
        Ok(b)
    }

    /// Continues from a checkpointed state (internal order, accelerations of the step that wrote
    /// it), so the next step is the one the original run would have taken. `initial` is the
    /// scene's initial state, for the rotating wall's reference positions; `vortex` the
    /// checkpoint's vortex state (a fresh one if it has none).
    pub fn restore(
        params: SolverParams,
        initial: &Particles<f32>,
        saved: Particles<f32>,
        vortex: Option<VortexState>,
        time: f64,
        steps: u64,
        dt: f64,
    ) -> Result<Self, crate::Error> {
        let mut b = Self::open(params, initial, None)?;
        b.vortex = b.params.vortex.as_ref().map(|v| {
            vortex.unwrap_or(VortexState {
                xi_h: v.xi_h,
                ..Default::default()
            })
        });
        b.upload_members();
        b.upload(&saved);
        b.time = time;
        b.steps = steps;
        b.dt = dt;
        Ok(b)
    }

    /// Device bytes the buffers were estimated to take before they were allocated (a test
    /// checks it against what was allocated, `Backend::device_bytes`).
    pub fn memory_estimate(&self) -> u64 {
        self.estimate
    }

    /// Whether the adapter is a software one (lavapipe, llvmpipe, WARP).
    pub fn is_software(&self) -> bool {
        self.dev.is_software()
    }

    /// `binding_limit`: bytes one storage binding may hold (the adapter's own limit when None; a
    /// test sets less to split the neighbour lists on small scenes).
    fn open(
        params: SolverParams,
        initial: &Particles<f32>,
        binding_limit: Option<u64>,
    ) -> Result<Self, crate::Error> {
        if let Some(why) = unsupported(&params) {
            return Err(crate::Error::Refused(why));
        }
        let dev = crate::device::open_explaining(
            "he4sph solver",
            wgpu::Features::empty(),
            wgpu::Features::TIMESTAMP_QUERY,
            crate::device::no_solver_adapter_help,
        )
        .map_err(|e| crate::Error::Refused(format!("`--backend gpu`: {e}")))?;
        let n = initial.len();
        let grid = params::grid(&params);
        let ncells = grid.ncx * grid.ncy;
        let need_binding = (n as u64 * 16).max(ncells as u64 * 4 + 4);
        let binding_limit = binding_limit.unwrap_or(dev.max_storage_buffer());
        // the neighbour lists: as many slots a buffer as one binding holds, over up to four
        let list_width = params::list_width(&params);
        let part_slots = ((binding_limit / 4) / (n as u64).max(1)).min(u32::MAX as u64) as u32;
        let parts = (list_width as u64 + 1).div_ceil(part_slots.max(1) as u64);
        if part_slots == 0 || parts > NBR_PARTS as u64 {
            return Err(crate::Error::Refused(format!(
                "{n} particles need neighbour lists of {} bytes, more than {NBR_PARTS} bindings of the {binding_limit} bytes the adapter {} allows; lower the resolution",
                n as u64 * (list_width as u64 + 1) * 4,
                dev.describe()
            )));
        }
        let lim = &dev.limits;
        if lim.max_storage_buffers_per_shader_stage < 11 {
            return Err(crate::Error::Refused(format!(
                "the adapter {} allows {} storage buffers per shader stage; the GPU solver needs 11",
                dev.describe(),
                lim.max_storage_buffers_per_shader_stage
            )));
        }
        if need_binding > binding_limit {
            return Err(crate::Error::Refused(format!(
                "{n} particles need storage buffers of {need_binding} bytes, but the adapter {} allows {} bytes per binding; lower the resolution",
                dev.describe(),
                dev.max_storage_buffer()
            )));
        }
        if lim.max_compute_workgroup_size_x < 256 || lim.max_compute_invocations_per_workgroup < 256
        {
            return Err(crate::Error::Refused(format!(
                "the adapter {} allows work groups of {} invocations; the GPU solver needs 256",
                dev.describe(),
                lim.max_compute_invocations_per_workgroup
            )));
        }
        let mut base = Params::new(&params, n, &grid);
        base.part_slots = part_slots;
        let fluid = initial.kind.iter().filter(|k| k.is_fluid()).count();
        // members are normal particles: at most all of them, only with vortex dynamics
        let member_cap = if params.vortex.is_some() {
            initial.kind.iter().filter(|&&k| k == Kind::Normal).count()
        } else {
            0
        };
        // what the buffers take, known before they are allocated; an adapter that cannot hold
        // them refuses the run here (wgpu reports no device-memory size to check against)
        let bytes = device_bytes(n, ncells, member_cap, list_width, part_slots);
        let scope = dev.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let b = Self::buffers(&dev.device, n, ncells, member_cap, list_width, part_slots);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(crate::Error::Refused(format!(
                "{n} particles need {:.1} MiB of device memory for the GPU solver, which the adapter {} could not allocate ({e}); lower the resolution or use `--backend cpu`",
                bytes as f64 / 1048576.0,
                dev.describe()
            )));
        }
        // wall reference positions relative to the rotation centre, by id (f64 → f32 once)
        let (cx, cy) = match params.wall_motion {
            crate::sph::params::WallMotion::Rotating { cx, cy, .. } => (cx, cy),
            crate::sph::params::WallMotion::Fixed => (0.0, 0.0),
        };
        let mut origin = vec![[0f32; 2]; n];
        for k in 0..n {
            origin[initial.id[k] as usize] = [
                (initial.x[k] as f64 - cx) as f32,
                (initial.y[k] as f64 - cy) as f32,
            ];
        }
        dev.queue
            .write_buffer(&b.origin, 0, bytemuck::cast_slice(&origin));
        let d = &dev.device;
        use Access::{Read as R, Uniform as U, Write as W};
        // the neighbour lists' four buffers, bound together by every pass that reads them
        let lists = |a: Access| -> [(&wgpu::Buffer, Access); NBR_PARTS] {
            std::array::from_fn(|p| (&b.nbr[p], a))
        };
        let [density] = pass_kernels(
            d,
            "density",
            &[
                &[(&b.params, U), (&b.pv, R), (&b.attr, R)],
                &lists(R),
                &[(&b.dens, W), (&b.dv, W)],
            ],
            ["density"],
        );
        let [pressure] = pass_kernels(
            d,
            "pressure",
            &[
                &[(&b.params, U), (&b.pv, R), (&b.attr, R)],
                &lists(R),
                &[(&b.dens, R), (&b.pres, W), (&b.aux, W)],
            ],
            ["pressure"],
        );
        let [walls] = pass_kernels(
            d,
            "walls",
            &[
                &[(&b.params, U), (&b.pv, R), (&b.acc, R), (&b.attr, R)],
                &lists(R),
                &[(&b.dens, W), (&b.pres, W), (&b.aux, W)],
            ],
            ["walls"],
        );
        let [colour] = pass_kernels(
            d,
            "colour",
            &[
                &[(&b.params, U), (&b.pv, R), (&b.attr, R)],
                &lists(R),
                &[(&b.dens, R), (&b.stress, W)],
            ],
            ["colour"],
        );
        let [forces] = pass_kernels(
            d,
            "forces",
            &[
                &[(&b.params, U), (&b.pv, R), (&b.attr, R)],
                &lists(R),
                &[
                    (&b.dens, R),
                    (&b.pres, R),
                    (&b.aux, R),
                    (&b.stress, R),
                    (&b.acc, W),
                ],
            ],
            ["forces"],
        );
        let [viscous_rates, viscous_kick] = pass_kernels(
            d,
            "viscous",
            &[
                &[(&b.params, U), (&b.pv, W), (&b.attr, R)],
                &lists(R),
                &[(&b.dens, R), (&b.aux, R), (&b.vsub, W)],
            ],
            ["viscous_rates", "viscous_kick"],
        );
        let [kick_drift, move_walls, collide, kick, scan_dt] = pass_kernels(
            d,
            "integrate",
            &[&[
                (&b.params, U),
                (&b.pv, W),
                (&b.acc, W),
                (&b.attr, R),
                (&b.origin, R),
                (&b.dv, R),
                (&b.dens, R),
                (&b.pres, R),
                (&b.reduce, W),
            ]],
            [
                "kick_drift",
                "move_walls",
                "apply_collisions",
                "kick",
                "scan",
            ],
        );
        let [bin, scatter, sort, list] = pass_kernels(
            d,
            "grid",
            &[
                &[
                    (&b.params, U),
                    (&b.pv, R),
                    (&b.attr, R),
                    (&b.counts, W),
                    (&b.fill, W),
                    (&b.starts, R),
                    (&b.sorted, W),
                ],
                &lists(W),
                &[(&b.reduce, W)],
            ],
            ["bin", "scatter", "sort_cells", "list"],
        );
        let [reorder] = pass_kernels(
            d,
            "reorder",
            &[&[
                (&b.params, U),
                (&b.sorted, R),
                (&b.pv, R),
                (&b.acc, R),
                (&b.attr, R),
                (&b.pv2, W),
                (&b.acc2, W),
                (&b.attr2, W),
            ]],
            ["reorder"],
        );
        let [index_ids, sample] = pass_kernels(
            d,
            "vortex/sample",
            &[
                &[(&b.params, U), (&b.pv, R), (&b.attr, R)],
                &lists(R),
                &[
                    (&b.dens, R),
                    (&b.members, R),
                    (&b.id_index, W),
                    (&b.vrec, W),
                ],
            ],
            ["index_ids", "sample"],
        );
        let [apply] = pass_kernels(
            d,
            "vortex/apply",
            &[&[
                (&b.params, U),
                (&b.members, R),
                (&b.id_index, R),
                (&b.vacc, R),
                (&b.acc, W),
                (&b.pv, W),
            ]],
            ["apply"],
        );
        let [normals] = pass_kernels(
            d,
            "vortex/normals",
            &[&[
                (&b.params, U),
                (&b.pv, R),
                (&b.attr, R),
                (&b.normals_count, W),
                (&b.normals, W),
            ]],
            ["gather_normals"],
        );
        let k = Kernels {
            normals,
            density,
            pressure,
            walls,
            colour,
            forces,
            viscous_rates,
            viscous_kick,
            kick_drift,
            move_walls,
            collide,
            kick,
            scan: scan_dt,
            bin,
            scatter,
            sort,
            list,
            reorder,
            index_ids,
            sample,
            apply,
        };
        let mut scan = vec![];
        let mut data = &b.starts;
        for (uniform, sums, _) in &b.levels {
            let [block, add] = kernels(
                d,
                "scan.wgsl",
                SCAN,
                &[(uniform, U), (data, W), (sums, W)],
                ["scan_block", "add"],
            );
            scan.push((block, add));
            data = sums;
        }
        let splatter = frames::Splatter::new(&dev.device, &b, n);
        Ok(GpuBackend {
            params,
            base,
            n,
            fluid,
            ncells,
            dev,
            b,
            k,
            scan,
            time: 0.0,
            steps: 0,
            dt: 0.0,
            timers: StageTimers::default(),
            profile: false,
            vortex: None,
            members: 0,
            stamps: None,
            splatter,
            estimate: bytes,
            state_reads: Default::default(),
        })
    }

    fn buffers(
        d: &wgpu::Device,
        n: usize,
        ncells: u32,
        member_cap: usize,
        list_width: u32,
        part_slots: u32,
    ) -> Buffers {
        use wgpu::BufferUsages as U;
        let total = std::cell::Cell::new(0u64);
        let buf = |label: &str, size: u64, usage: U| {
            let size = size.max(16).next_multiple_of(16);
            total.set(total.get() + size);
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let st = U::STORAGE | U::COPY_DST | U::COPY_SRC;
        let n = n as u64;
        let cells = ncells as u64 + 1;
        // prefix-sum levels: level k scans len_k values into ceil(len_k / 1024) block sums
        let mut levels = vec![];
        let mut len = cells as u32;
        loop {
            let blocks = len.div_ceil(SCAN_BLOCK);
            let uniform = wgpu::util::DeviceExt::create_buffer_init(
                d,
                &wgpu::util::BufferInitDescriptor {
                    label: Some("scan level"),
                    contents: bytemuck::cast_slice(&[len, 0u32, 0, 0]),
                    usage: U::UNIFORM,
                },
            );
            total.set(total.get() + 16);
            levels.push((uniform, buf("scan sums", blocks as u64 * 4, st), len));
            if blocks <= 1 {
                break;
            }
            len = blocks;
        }
        let b = Buffers {
            params: buf(
                "params",
                std::mem::size_of::<Params>() as u64,
                U::UNIFORM | U::COPY_DST,
            ),
            pv: buf("pv", n * 16, st),
            acc: buf("acc", n * 16, st),
            attr: buf("attr", n * 16, st),
            pv2: buf("pv2", n * 16, st),
            acc2: buf("acc2", n * 16, st),
            attr2: buf("attr2", n * 16, st),
            origin: buf("origin", n * 8, st),
            dens: buf("dens", n * 16, st),
            pres: buf("pres", n * 4, st),
            dv: buf("dv", n * 8, st),
            aux: buf("ghost velocities and friction", n * 16, st),
            stress: buf("surface stress", n * 16, st),
            vsub: buf("viscous sub-step accelerations", n * 8, st),
            sorted: buf("sorted", n * 4, st),
            nbr: std::array::from_fn(|k| {
                let slots = (list_width as u64 + 1).saturating_sub(k as u64 * part_slots as u64);
                buf("neighbour lists", n * slots.min(part_slots as u64) * 4, st)
            }),
            counts: buf("counts", cells * 4, st),
            fill: buf("fill", cells * 4, st),
            starts: buf("starts", cells * 4, st),
            reduce: buf("reduce", 16, st),
            reduce_read: buf("reduce read", 16, U::MAP_READ | U::COPY_DST),
            levels,
            members: buf("members", (member_cap as u64 + 1) * 4, st),
            id_index: buf("id index", n * 4, st),
            vrec: buf("member records", member_cap as u64 * MEMBER_BYTES, st),
            vrec_read: buf(
                "member records read",
                member_cap as u64 * MEMBER_BYTES,
                U::MAP_READ | U::COPY_DST,
            ),
            vacc: buf(
                "member accelerations and drifts",
                member_cap as u64 * 16,
                st,
            ),
            normals: buf("normal particles", member_cap as u64 * 16, st),
            normals_read: buf(
                "normal particles read",
                member_cap as u64 * 16,
                U::MAP_READ | U::COPY_DST,
            ),
            normals_count: buf("normal count", 16, st),
            normals_count_read: buf("normal count read", 16, U::MAP_READ | U::COPY_DST),
            bytes: 0,
        };
        Buffers {
            bytes: total.get(),
            ..b
        }
    }

    /// Writes a state (in its own order) to the device.
    fn upload(&mut self, p: &Particles<f32>) {
        let n = p.len();
        let mut pv = Vec::with_capacity(n);
        let mut acc = Vec::with_capacity(n);
        let mut attr = Vec::with_capacity(n);
        let mut dens = Vec::with_capacity(n);
        let mut aux = Vec::with_capacity(n);
        for k in 0..n {
            pv.push([p.x[k], p.y[k], p.vx[k], p.vy[k]]);
            acc.push([p.ax[k], p.ay[k], p.bx[k], p.by[k]]);
            attr.push([p.mass[k].to_bits(), p.kind[k] as u32, p.id[k], 0]);
            dens.push([p.rho[k], p.vol[k], p.p[k], 0.0]);
            aux.push(if p.kind[k] == Kind::Wall {
                [p.gx[k], p.gy[k], p.gx[k], p.gy[k]]
            } else {
                [0.0; 4]
            });
        }
        let q = &self.dev.queue;
        q.write_buffer(&self.b.pv, 0, bytemuck::cast_slice(&pv));
        q.write_buffer(&self.b.acc, 0, bytemuck::cast_slice(&acc));
        q.write_buffer(&self.b.attr, 0, bytemuck::cast_slice(&attr));
        q.write_buffer(&self.b.dens, 0, bytemuck::cast_slice(&dens));
        q.write_buffer(&self.b.pres, 0, bytemuck::cast_slice(&p.p));
        q.write_buffer(&self.b.aux, 0, bytemuck::cast_slice(&aux));
    }

    /// Reads the state back (internal order).
    pub fn download(&self) -> Particles<f32> {
        self.state_reads
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let n = self.n as u64;
        let parts: [(&wgpu::Buffer, u64); 6] = [
            (&self.b.pv, n * 16),
            (&self.b.acc, n * 16),
            (&self.b.attr, n * 16),
            (&self.b.dens, n * 16),
            (&self.b.pres, n * 4),
            (&self.b.aux, n * 16),
        ];
        let words = self.read(&parts);
        let [pv, acc, attr, dens, pres, aux] = words;
        let f = |w: u32| f32::from_bits(w);
        let mut p = Particles::<f32>::default();
        for k in 0..self.n {
            p.id.push(attr[4 * k + 2]);
            p.kind.push(match attr[4 * k + 1] {
                0 => Kind::Normal,
                1 => Kind::Superfluid,
                _ => Kind::Wall,
            });
            p.x.push(f(pv[4 * k]));
            p.y.push(f(pv[4 * k + 1]));
            p.vx.push(f(pv[4 * k + 2]));
            p.vy.push(f(pv[4 * k + 3]));
            p.ax.push(f(acc[4 * k]));
            p.ay.push(f(acc[4 * k + 1]));
            p.bx.push(f(acc[4 * k + 2]));
            p.by.push(f(acc[4 * k + 3]));
            p.mass.push(f(attr[4 * k]));
            p.rho.push(f(dens[4 * k]));
            p.vol.push(f(dens[4 * k + 1]));
            p.p.push(f(pres[k]));
            // ghost velocities are the walls'; a fluid particle's entry holds its friction
            let wall = attr[4 * k + 1] == Kind::Wall as u32;
            p.gx.push(if wall { f(aux[4 * k]) } else { 0.0 });
            p.gy.push(if wall { f(aux[4 * k + 1]) } else { 0.0 });
        }
        p
    }

    /// Copies buffers to one mapped buffer and returns their words.
    fn read<const N: usize>(&self, parts: &[(&wgpu::Buffer, u64); N]) -> [Vec<u32>; N] {
        let d = &self.dev.device;
        let total: u64 = parts.iter().map(|(_, s)| s.next_multiple_of(16)).sum();
        let staging = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("state read"),
            size: total.max(16),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = d.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let mut at = 0;
        let mut offsets = [0u64; N];
        for (k, (b, s)) in parts.iter().enumerate() {
            offsets[k] = at;
            if *s > 0 {
                enc.copy_buffer_to_buffer(b, 0, &staging, at, *s);
            }
            at += s.next_multiple_of(16);
        }
        self.dev.queue.submit([enc.finish()]);
        let words = map_words(d, &staging).unwrap_or_else(|e| panic!("{e}"));
        std::array::from_fn(|k| {
            let lo = (offsets[k] / 4) as usize;
            words[lo..lo + (parts[k].1 / 4) as usize].to_vec()
        })
    }

    fn dispatch(pass: &mut wgpu::ComputePass, k: &Kernel, items: u32) {
        pass.set_pipeline(&k.pipeline);
        pass.set_bind_group(0, &k.bind, &[]);
        let (x, y) = groups(items, WG);
        pass.dispatch_workgroups(x, y, 1);
    }

    fn encode(&self, enc: &mut wgpu::CommandEncoder, s: Stage) {
        let n = self.n as u32;
        let b = &self.b;
        // with timestamps (profiling on an adapter that has them), each pass writes a pair
        let stamps = self.stamps.as_ref().filter(|_| self.profile);
        let pass = |enc: &mut wgpu::CommandEncoder, f: &dyn Fn(&mut wgpu::ComputePass)| {
            let slot = stamps.and_then(|t| {
                let mut o = t.owners.borrow_mut();
                (o.len() < t.cap as usize).then(|| {
                    o.push(s.name());
                    (o.len() - 1) as u32
                })
            });
            let writes = stamps
                .zip(slot)
                .map(|(t, k)| wgpu::ComputePassTimestampWrites {
                    query_set: &t.set,
                    beginning_of_pass_write_index: Some(2 * k),
                    end_of_pass_write_index: Some(2 * k + 1),
                });
            let mut p = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: None,
                timestamp_writes: writes,
            });
            f(&mut p);
        };
        let k = &self.k;
        match s {
            Stage::Drift => pass(enc, &|p| {
                Self::dispatch(p, &k.kick_drift, n);
                if self.base.flags & params::F_ROTATING != 0 {
                    Self::dispatch(p, &k.move_walls, n);
                }
            }),
            Stage::Neighbours => {
                // reduce[3]: the largest neighbour count, kept to the end of the step
                enc.clear_buffer(&b.reduce, 12, Some(4));
                enc.clear_buffer(&b.counts, 0, None);
                enc.clear_buffer(&b.fill, 0, None);
                pass(enc, &|p| Self::dispatch(p, &k.bin, n));
                enc.copy_buffer_to_buffer(&b.counts, 0, &b.starts, 0, (self.ncells as u64 + 1) * 4);
                pass(enc, &|p| {
                    for ((block, _), (_, _, len)) in self.scan.iter().zip(&b.levels) {
                        p.set_pipeline(&block.pipeline);
                        p.set_bind_group(0, &block.bind, &[]);
                        let (x, y) = groups(*len, SCAN_BLOCK);
                        p.dispatch_workgroups(x, y, 1);
                    }
                    for ((_, add), (_, _, len)) in self.scan.iter().zip(&b.levels).rev().skip(1) {
                        p.set_pipeline(&add.pipeline);
                        p.set_bind_group(0, &add.bind, &[]);
                        let (x, y) = groups(*len, SCAN_BLOCK);
                        p.dispatch_workgroups(x, y, 1);
                    }
                    Self::dispatch(p, &k.scatter, n);
                    Self::dispatch(p, &k.sort, self.ncells);
                    Self::dispatch(p, &k.reorder, n);
                });
                for (src, dst) in [(&b.pv2, &b.pv), (&b.acc2, &b.acc), (&b.attr2, &b.attr)] {
                    enc.copy_buffer_to_buffer(src, 0, dst, 0, n as u64 * 16);
                }
                pass(enc, &|p| Self::dispatch(p, &k.list, n));
            }
            Stage::Density => pass(enc, &|p| {
                Self::dispatch(p, &k.density, n);
                if self.base.flags & params::F_COLLIDE != 0 {
                    Self::dispatch(p, &k.collide, n);
                }
            }),
            Stage::Pressure => pass(enc, &|p| Self::dispatch(p, &k.pressure, n)),
            Stage::Walls => pass(enc, &|p| {
                Self::dispatch(p, &k.walls, n);
                if self.base.flags & params::F_SURFACE != 0 {
                    Self::dispatch(p, &k.colour, n);
                }
            }),
            Stage::Forces => pass(enc, &|p| Self::dispatch(p, &k.forces, n)),
            Stage::Kick => pass(enc, &|p| Self::dispatch(p, &k.kick, n)),
            Stage::Viscous => pass(enc, &|p| {
                for _ in 0..self.params.viscous_substeps {
                    Self::dispatch(p, &k.viscous_rates, n);
                    Self::dispatch(p, &k.viscous_kick, n);
                }
            }),
            Stage::Scan => {
                enc.clear_buffer(&b.reduce, 0, Some(12));
                pass(enc, &|p| Self::dispatch(p, &k.scan, n));
                enc.copy_buffer_to_buffer(&b.reduce, 0, &b.reduce_read, 0, 16);
            }
            Stage::VortexApply => {
                if self.members > 0 {
                    pass(enc, &|p| Self::dispatch(p, &k.apply, self.members))
                }
            }
        }
    }

    /// Encodes and submits `stages` and waits for them: in one submission, or with `profile` one
    /// each, timed per stage.
    fn run_stages(&mut self, stages: &[Stage]) -> Result<(), crate::Error> {
        let d = &self.dev.device;
        let new_enc = || d.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let wait = || {
            d.poll(wgpu::PollType::wait_indefinitely())
                .map(|_| ())
                .map_err(|e| crate::Error::Other(format!("the GPU did not finish: {e}")))
        };
        if let Some(t) = self.stamps.as_ref().filter(|_| self.profile) {
            // one submission; each pass's time from its timestamps
            t.owners.borrow_mut().clear();
            let mut enc = new_enc();
            for &s in stages {
                self.encode(&mut enc, s);
            }
            let used = t.owners.borrow().len() as u32;
            if used > 0 {
                enc.resolve_query_set(&t.set, 0..2 * used, &t.resolve, 0);
                enc.copy_buffer_to_buffer(&t.resolve, 0, &t.read, 0, used as u64 * 16);
            }
            self.dev.queue.submit([enc.finish()]);
            wait()?;
            let words = map_words(d, &t.read).map_err(crate::Error::Other)?;
            let owners = t.owners.borrow().clone();
            for (k, name) in owners.iter().enumerate() {
                let tick = |w: usize| words[2 * w] as u64 | (words[2 * w + 1] as u64) << 32;
                let ns = tick(2 * k + 1).saturating_sub(tick(2 * k)) as f64 * t.period;
                *self.timers.stages.entry(name).or_default() +=
                    std::time::Duration::from_nanos(ns as u64);
            }
        } else if self.profile {
            for &s in stages {
                let t0 = Instant::now();
                let mut enc = new_enc();
                self.encode(&mut enc, s);
                self.dev.queue.submit([enc.finish()]);
                wait()?;
                *self.timers.stages.entry(s.name()).or_default() += t0.elapsed();
            }
        } else {
            let t0 = Instant::now();
            let mut enc = new_enc();
            for &s in stages {
                self.encode(&mut enc, s);
            }
            self.dev.queue.submit([enc.finish()]);
            wait()?;
            *self.timers.stages.entry("gpu_step").or_default() += t0.elapsed();
        }
        Ok(())
    }

    /// The stages `head` (up to the forces), the vortex stage when the scene has one, then the
    /// members' accelerations, the second kick and the viscous sub-steps when `kick`, and the
    /// scan: (max v², max a², first bad index).
    fn evaluate(
        &mut self,
        head: &[Stage],
        kick: bool,
    ) -> Result<(f64, f64, Option<usize>), crate::Error> {
        let mut tail = vec![];
        if self.vortex.is_some() {
            tail.push(Stage::VortexApply);
        }
        if kick {
            tail.push(Stage::Kick);
            if self.base.flags & params::F_VISC_SPLIT != 0 {
                tail.push(Stage::Viscous);
            }
        }
        tail.push(Stage::Scan);
        if self.vortex.is_some() {
            self.run_stages(head)?;
            self.vortex_stage()?;
            self.run_stages(&tail)?;
        } else {
            let all: Vec<Stage> = head.iter().chain(&tail).copied().collect();
            self.run_stages(&all)?;
        }
        let w = map_words(&self.dev.device, &self.b.reduce_read).map_err(crate::Error::Other)?;
        let v2 = f32::from_bits(w[0]) as f64;
        let a2 = f32::from_bits(w[1]) as f64;
        let bad = (w[2] != 0).then(|| self.n - w[2] as usize);
        if w[3] > self.base.list_width {
            return Err(crate::Error::Other(format!(
                "a particle has {} neighbours within 2h, more than the {} its list holds (about 2.5 times the rest count): the fluid is compressed far beyond its rest density",
                w[3], self.base.list_width
            )));
        }
        Ok((v2, a2, bad))
    }

    /// The normal particles alone (ids, positions, masses, in id order), gathered on the device:
    /// what the detection reads, a sixth of the fluid's records and a fifth of their bytes.
    fn normal_particles(&self) -> Result<Particles<f32>, crate::Error> {
        let dev = &self.dev;
        dev.queue
            .write_buffer(&self.b.normals_count, 0, bytemuck::cast_slice(&[0u32; 4]));
        let mut enc = dev
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("normal particles"),
                timestamp_writes: None,
            });
            Self::dispatch(&mut pass, &self.k.normals, self.n as u32);
        }
        enc.copy_buffer_to_buffer(&self.b.normals_count, 0, &self.b.normals_count_read, 0, 16);
        dev.queue.submit([enc.finish()]);
        let count = map_words(&dev.device, &self.b.normals_count_read)
            .map_err(crate::Error::Other)?[0] as u64;
        let words = if count > 0 {
            let mut enc = dev
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            enc.copy_buffer_to_buffer(&self.b.normals, 0, &self.b.normals_read, 0, count * 16);
            dev.queue.submit([enc.finish()]);
            map_words(&dev.device, &self.b.normals_read).map_err(crate::Error::Other)?
        } else {
            vec![]
        };
        let mut recs: Vec<[u32; 4]> = words[..count as usize * 4]
            .chunks_exact(4)
            .map(|w| [w[0], w[1], w[2], w[3]])
            .collect();
        recs.sort_unstable_by_key(|r| r[0]);
        let f = |w: u32| f32::from_bits(w) as f64;
        let p = crate::vortex::normals_alone(
            recs.iter()
                .map(|r| [r[0] as f64, f(r[1]), f(r[2]), f(r[3])]),
        );
        Ok(p)
    }

    /// Writes the member ids of the clusters (in cluster order) to the device.
    fn upload_members(&mut self) {
        let Some(state) = &self.vortex else { return };
        let mut words: Vec<u32> = vec![0];
        for c in &state.clusters {
            words.extend_from_slice(&c.ids);
        }
        words[0] = (words.len() - 1) as u32;
        self.members = words[0];
        self.dev
            .queue
            .write_buffer(&self.b.members, 0, bytemuck::cast_slice(&words));
    }

    /// The vortex stage after the force pass: detection on the host at a detection step, then
    /// the members' records gathered on the device and read back, Γ, centres and forces on the
    /// host, and one acceleration per member uploaded for `Stage::VortexApply`.
    fn vortex_stage(&mut self) -> Result<(), crate::Error> {
        let (Some(vp), Some(mut state)) = (self.params.vortex.clone(), self.vortex.take()) else {
            return Ok(());
        };
        let d = Dynamics { params: &vp };
        // the whole state, when this step reads it (a detection; the `contour` reading)
        let mut full = None;
        let detected = d.detects_at(self.steps);
        let contour = vp.circulation == crate::sph::params::Circulation::Contour;
        if detected {
            let t0 = Instant::now();
            if contour {
                // the Voronoi cells' edges need every fluid particle
                let p = self.download();
                d.detect(&p, self.steps, &mut state);
                full = Some(p);
            } else {
                let p = self.normal_particles()?;
                d.detect(&p, self.steps, &mut state);
            }
            *self.timers.stages.entry("vortex_detect").or_default() += t0.elapsed();
        }
        let t0 = Instant::now();
        self.vortex = Some(state);
        // between detections the members stay on the device
        if detected {
            self.upload_members();
        }
        let m = self.members as usize;
        let mut recs: Vec<f32> = vec![];
        {
            let dev = &self.dev.device;
            let mut enc =
                dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("vortex sample"),
                    timestamp_writes: None,
                });
                Self::dispatch(&mut pass, &self.k.index_ids, self.n as u32);
                if m > 0 {
                    Self::dispatch(&mut pass, &self.k.sample, m as u32);
                }
            }
            if m > 0 {
                enc.copy_buffer_to_buffer(
                    &self.b.vrec,
                    0,
                    &self.b.vrec_read,
                    0,
                    m as u64 * MEMBER_BYTES,
                );
            }
            self.dev.queue.submit([enc.finish()]);
            if m > 0 {
                let words = map_words(dev, &self.b.vrec_read).map_err(crate::Error::Other)?;
                recs = words[..m * 12].iter().map(|&w| f32::from_bits(w)).collect();
            } else {
                dev.poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| crate::Error::Other(format!("the GPU did not finish: {e}")))?;
            }
        }
        // the members alone as a particle state, in cluster order, for the CPU's own code
        let (p, samples) = crate::vortex::members_alone::<f32>(
            recs.chunks_exact(12)
                .map(|r| std::array::from_fn(|k| r[k] as f64)),
        );
        // the `contour` reading needs the superfluid's velocity field: the whole state then
        let full = contour.then(|| full.unwrap_or_else(|| self.download()));
        let state = self.vortex.as_mut().expect("vortex state");
        match full {
            Some(full) => {
                let mut id_index = vec![0u32; full.len()];
                for (i, &id) in full.id.iter().enumerate() {
                    id_index[id as usize] = i as u32;
                }
                let members = d.members(state, &id_index);
                d.forces(&full, &members, &samples, state);
            }
            None => {
                let members = Members::in_cluster_order(state);
                d.forces(&p, &members, &samples, state);
            }
        }
        let mut vacc: Vec<[f32; 4]> = Vec::with_capacity(m);
        for c in &state.clusters {
            let (ax, ay) = c.acceleration();
            let (ux, uy) = c.drift(&vp, self.time);
            vacc.extend(std::iter::repeat_n(
                [ax as f32, ay as f32, ux as f32, uy as f32],
                c.ids.len(),
            ));
        }
        if !vacc.is_empty() {
            self.dev
                .queue
                .write_buffer(&self.b.vacc, 0, bytemuck::cast_slice(&vacc));
        }
        *self.timers.stages.entry("vortex_forces").or_default() += t0.elapsed();
        Ok(())
    }

    fn check(&self, bad: Option<usize>) -> Result<(), BlowUp> {
        let Some(i) = bad else { return Ok(()) };
        let p = self.download();
        Err(BlowUp {
            step: self.steps,
            time: self.time,
            particle: p.id[i],
            what: super::describe_bad(&p, i, self.params.c_max),
        })
    }
}

impl crate::device::DeviceFrames for GpuBackend {
    fn splat(
        &self,
        request: &crate::device::SplatRequest,
    ) -> Result<crate::device::DeviceSplat, String> {
        self.splatter.splat(&self.dev, self.n, request)
    }
}

/// Maps a MAP_READ buffer and returns its words (then unmaps it).
fn map_words(d: &wgpu::Device, buf: &wgpu::Buffer) -> Result<Vec<u32>, String> {
    let (tx, rx) = mpsc::channel();
    buf.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    d.poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| format!("the GPU did not finish: {e}"))?;
    rx.recv()
        .map_err(|e| e.to_string())?
        .map_err(|e| format!("reading the GPU state back failed: {e}"))?;
    let words = {
        let view = buf
            .get_mapped_range(..)
            .map_err(|e| format!("reading the GPU state back failed: {e}"))?;
        bytemuck::cast_slice::<u8, u32>(&view).to_vec()
    };
    buf.unmap();
    Ok(words)
}

impl Backend for GpuBackend {
    fn name(&self) -> String {
        "gpu-wgpu f32".into()
    }

    fn params(&self) -> &SolverParams {
        &self.params
    }

    fn len(&self) -> usize {
        self.n
    }

    fn fluid_len(&self) -> usize {
        self.fluid
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn steps(&self) -> u64 {
        self.steps
    }

    fn dt(&self) -> f64 {
        self.dt
    }

    fn step(&mut self) -> Result<(), BlowUp> {
        let dt = self.dt;
        let p = self.base.at(&self.params, dt, self.time + dt);
        self.dev
            .queue
            .write_buffer(&self.b.params, 0, bytemuck::bytes_of(&p));
        self.time += dt;
        self.steps += 1;
        let (vmax2, amax2, bad) = self.evaluate(&STEP_HEAD, true).map_err(|e| BlowUp {
            step: self.steps,
            time: self.time,
            particle: 0,
            what: e.to_string(),
        })?;
        self.check(bad)?;
        self.dt = self.params.time_step(vmax2.sqrt(), amax2.sqrt());
        Ok(())
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot::from_particles(&self.download())
    }

    fn state_hash(&self) -> String {
        super::state_hash(&self.download())
    }

    fn timers(&self) -> &StageTimers {
        &self.timers
    }

    fn precision(&self) -> &'static str {
        "f32"
    }

    fn encode_state(&self) -> Vec<u8> {
        let mut out = self.download().encode();
        if let Some(v) = &self.vortex {
            out.extend_from_slice(&v.encode());
        }
        out
    }

    fn vortices(&self) -> Option<&VortexState> {
        self.vortex.as_ref()
    }

    fn adapter(&self) -> Option<String> {
        Some(self.dev.describe())
    }

    fn device(&self) -> Option<crate::device::Device> {
        Some(self.dev.clone())
    }

    fn frames(&self) -> Option<&dyn crate::device::DeviceFrames> {
        Some(self)
    }

    fn device_bytes(&self) -> Option<u64> {
        Some(self.b.bytes + frames::Splatter::bytes(self.n))
    }

    fn state_reads(&self) -> Option<u64> {
        Some(self.state_reads.load(std::sync::atomic::Ordering::Relaxed))
    }

    fn set_profile(&mut self, on: bool) -> bool {
        self.profile = on;
        if on && self.stamps.is_none() {
            self.stamps = Stamps::new(&self.dev);
        }
        true
    }

    fn timing_method(&self) -> &'static str {
        if self.stamps.is_some() {
            "timestamp queries"
        } else {
            "host timing of each pass's submission"
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wgpu::naga;

    fn parse(src: &str, name: &str) -> naga::Module {
        let module = naga::front::wgsl::parse_str(src)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name} validates: {e:?}"));
        module
    }

    /// Every solver shader parses and validates without a device, and `Params` has the layout of
    /// its Rust mirror, member by member.
    #[test]
    fn shaders_validate_and_params_mirror_matches() {
        for (stem, _) in SHADERS {
            let module = parse(&source(stem), stem);
            let (_, ty) = module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some("Params"))
                .expect("Params");
            let naga::TypeInner::Struct { members, span } = &ty.inner else {
                panic!("Params is a struct")
            };
            assert_eq!(*span as usize, std::mem::size_of::<Params>(), "{stem}");
            // every member 4 bytes, in declaration order: offset = 4 × index, the Rust layout
            for (k, m) in members.iter().enumerate() {
                assert_eq!(m.offset as usize, 4 * k, "{stem}: {:?}", m.name);
            }
            assert_eq!(members.len() * 4, std::mem::size_of::<Params>());
        }
        parse(SCAN, "scan");
    }

    #[test]
    fn two_dimensional_dispatch_covers_every_item() {
        for items in [1u32, 64, 65, 4_194_240, 4_194_305, 20_000_000] {
            let (x, y) = groups(items, WG);
            assert!(x <= 65_535 && y <= 65_535);
            assert!(x as u64 * y as u64 * WG as u64 >= items as u64, "{items}");
        }
    }
}
