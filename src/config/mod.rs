//! Scene files: TOML → a validated [`Scene`]. Every field documents its unit and default; unknown
//! keys, wrong types and out-of-range values are [`ConfigError`]s naming file, key, value and the
//! allowed range.

pub mod cylinder;
pub mod frames;
pub mod reader;
pub mod vortex;

use std::path::Path;

use serde::Serialize;

use crate::colour::{Background, ColourMap};
pub use frames::Field;
use reader::{set_dotted, Reader};
pub use reader::{ConfigError, Range};

/// Which benchmark or physical setup a scene describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneKind {
    /// Lid-driven square cavity (Ghia et al. 1982).
    Cavity,
    /// Periodic Taylor–Green vortices.
    TaylorGreen,
    /// Superfluid and normal particles in a cylinder turning at Ω (two-fluid model).
    RotatingCylinder,
}

/// Floating-point precision of the solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    F32,
    F64,
}

/// Which solver advances the particles (`[run] backend`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// `backend::cpu`, rayon over the particles.
    Cpu,
    /// `backend::gpu`, wgpu compute shaders in f32 on any adapter, software ones included.
    Gpu,
    /// The GPU backend on a hardware adapter, else the CPU backend (with a warning): resolved
    /// once, before a run starts (`run::resolve_backend`).
    Auto,
}

impl BackendKind {
    /// The values `[run] backend` and `--backend` accept.
    pub const NAMES: &'static [&'static str] = &["cpu", "gpu", "auto"];

    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Cpu => "cpu",
            BackendKind::Gpu => "gpu",
            BackendKind::Auto => "auto",
        }
    }
}

/// `[run]`: how long and how the solver runs.
#[derive(Clone, Debug, Serialize)]
pub struct RunSection {
    /// Simulated time to stop at (s). Default 10.
    pub end_time: f64,
    /// Stop after this many steps; 0 = no limit. Default 0.
    pub max_steps: u64,
    /// Safety factor on the three time-step bounds of SPEC §3 (1 = at the bound). Default 1.
    pub safety: f64,
    /// Most steps a run may be estimated to need before it starts (from `run.end_time`, the time
    /// step at the scene's reference speed with `run.safety` and every bound of SPEC §3, or
    /// `run.max_steps` where lower): a scene past it is refused, naming the bound that governs.
    /// Raise it for a run that is meant to be that long. Default 1e9.
    pub step_limit: f64,
    /// `"f64"` or `"f32"`. Default `"f64"`.
    pub precision: Precision,
    /// Worker threads; 0 = one per core. Default 0.
    pub threads: u64,
    /// Run the CPU passes' sums several particles at a time in SIMD lanes where the CPU has
    /// AVX2 (four in f64, eight in f32: the density and pressure passes, and the force pass of
    /// the fluid kinds); `false` runs them one particle at a time. The results are the same bit for
    /// bit either way (the manifest's `simd` says which ran: `avx2`, `avx2+avx512vl` where the
    /// CPU also has AVX-512F and VL, or `off`). Default `true`.
    pub simd: bool,
    /// `"cpu"`, `"gpu"` (wgpu compute in f32, on any adapter) or `"auto"` (the GPU backend on a
    /// hardware adapter, else the CPU; an explicit `run.precision = "f64"` keeps it on the CPU);
    /// `--backend` sets it. Default `"cpu"`. The manifest
    /// records the backend that ran as its `backend` entry, so the scene's copy is not repeated
    /// there.
    #[serde(skip)]
    pub backend: BackendKind,
    /// Whether the scene set `run.precision` itself (`auto` then keeps an f64 request on the CPU).
    #[serde(skip)]
    pub precision_set: bool,
}

impl Default for RunSection {
    fn default() -> Self {
        RunSection {
            end_time: 10.0,
            max_steps: 0,
            safety: 1.0,
            step_limit: 1e9,
            precision: Precision::F64,
            threads: 0,
            simd: true,
            backend: BackendKind::Cpu,
            precision_set: false,
        }
    }
}

/// `[output]`: what the run directory receives.
#[derive(Clone, Debug, Serialize)]
pub struct OutputSection {
    /// Simulated time between rows of metrics.csv (s). Default 0.1.
    pub interval: f64,
    /// Most rows of metrics.csv a run may ask for (`run.end_time` / `output.interval`): more is
    /// refused before the run starts. Default 1e6.
    pub row_limit: u64,
    /// Steps between checkpoints (one is also written at the end and on SIGINT/SIGTERM);
    /// 0 = only those. Default 2000.
    pub checkpoint_every: u64,
    /// Checkpoints kept (the newest). Default 3.
    pub checkpoint_keep: u64,
    /// Steps between VTK particle snapshots (`vtk/*.vtu` + `particles.pvd`); 0 = none. Default 0.
    pub vtk_every: u64,
    /// Steps between rendered frames (`frames/FIELD_STEP.png` + `.json`), also at the first and
    /// last step; 0 = none. Needs a wgpu adapter (a software one serves). Default 0.
    pub frame_every: u64,
    /// Frame width of the field of view (px); the height follows the domain. Default 1024.
    pub frame_width: u64,
    /// Fields drawn: species, speed, spin, pressure, cluster, circulation, velocity, forces.
    /// Default ["species"].
    pub fields: Vec<Field>,
    /// Colour map of all continuous fields; `None` is "auto" (speed viridis, spin cividis,
    /// pressure coolwarm). The scene names viridis, magma, cividis, coolwarm or auto. Default
    /// "auto".
    #[serde(serialize_with = "auto_or_name")]
    pub colormap: Option<ColourMap>,
    /// Top of the speed scale (cm/s); 0 = 1.2 × the scene's reference speed. Default 0.
    pub speed_max: f64,
    /// Disc radius over the true radius √(V/π). Default 1.
    pub frame_radius_factor: f64,
    /// Velocity arrows across the view in the `velocity` field. Default 24.
    pub arrows_across: u64,
    /// Normal particles closer than this many dp form one cluster (`cluster`, `forces`). Default 1.2.
    pub cluster_link: f64,
    /// Smallest cluster (particles) drawn as one in `cluster` and `forces`. Default 5.
    pub cluster_min: u64,
    /// A title line (field, time, step, scene) above each frame and a key on its right (colour
    /// bar with quantity, unit and ticks; legend arrows; swatches), in margins outside the field
    /// of view that `count` leaves out. Default true.
    pub annotate: bool,
    /// Colour outside the particles and of the margins: "black" or "white" (for print). Count
    /// species frames on black. Default "black".
    pub background: Background,
    /// A length bar (µm or mm) in the key; needs `annotate`. Default false.
    pub scale_bar: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            interval: 0.1,
            row_limit: 1_000_000,
            checkpoint_every: 2000,
            checkpoint_keep: 3,
            vtk_every: 0,
            frame_every: 0,
            frame_width: 1024,
            fields: vec![Field::Species],
            colormap: None,
            speed_max: 0.0,
            frame_radius_factor: 1.0,
            arrows_across: 24,
            cluster_link: 1.2,
            cluster_min: 5,
            annotate: true,
            background: Background::Black,
            scale_bar: false,
        }
    }
}

/// `[sph]`: discretisation choices of SPEC §3.
#[derive(Clone, Debug, Serialize)]
pub struct SphSection {
    /// h/dp, smoothing length over particle spacing. Default 1.2.
    pub h_over_dp: f64,
    /// c0/vmax, artificial sound speed over the reference speed. Default 10.
    pub sound_speed_factor: f64,
    /// Background pressure pb as a fraction of p0 = ρ0c0²/7. Default 0.05.
    pub background_pressure: f64,
    /// Riemann-solver pressure for pairs closer than dp. Default true.
    pub riemann: bool,
    /// Pair-collision velocity correction. Default true.
    pub collision: bool,
    /// Collision distance αc as a fraction of dp. Default 0.9.
    pub collision_distance: f64,
    /// Restitution coefficient of the pair collision. Default 0.2.
    pub restitution: f64,
    /// Shepard-like pressure interpolant. Default true.
    pub shepard_pressure: bool,
    /// Morton re-sort interval (steps). Default 50.
    pub resort_every: u64,
    /// Verlet skin of the neighbour lists as a fraction of h (lists are reused until a particle
    /// has moved half of it); 0 rebuilds every step. Default 0.3.
    pub neighbour_skin: f64,
    /// Transport-velocity background pressure (Adami 2013) as a fraction of p0; 0 = off.
    /// Default 0.
    pub transport_velocity: f64,
    /// Layers of wall particles; must cover 2h. Default 3.
    pub wall_layers: u64,
    /// The normal fluid's viscosity in this many sub-steps of each step (SPEC §3): 1 sums it with
    /// the other forces; n > 1 lifts the viscous time-step bounds n times (CPU and GPU backends,
    /// one rank). Default 1.
    pub viscous_substeps: u64,
}

impl Default for SphSection {
    fn default() -> Self {
        SphSection {
            h_over_dp: 1.2,
            sound_speed_factor: 10.0,
            background_pressure: 0.05,
            riemann: true,
            collision: true,
            collision_distance: 0.9,
            restitution: 0.2,
            shepard_pressure: true,
            resort_every: 50,
            neighbour_skin: 0.3,
            transport_velocity: 0.0,
            wall_layers: 3,
            viscous_substeps: 1,
        }
    }
}

/// `[fluid]`: the normal fluid of a single-fluid scene.
#[derive(Clone, Debug, Serialize)]
pub struct FluidSection {
    /// Rest density ρ0 (g/cm³). Default 1.
    pub density: f64,
    /// Kinematic viscosity ν (cm²/s); when absent it follows from the scene's Reynolds number.
    /// 0 gives an inviscid run.
    pub kinematic_viscosity: Option<f64>,
}

impl Default for FluidSection {
    fn default() -> Self {
        FluidSection {
            density: 1.0,
            kinematic_viscosity: None,
        }
    }
}

/// `[cavity]`: the lid-driven cavity.
#[derive(Clone, Debug, Serialize)]
pub struct CavitySection {
    /// Reynolds number U L/ν. Default 100.
    pub reynolds: f64,
    /// Fluid particles along a side. Default 100.
    pub resolution: u64,
    /// Lid speed U (cm/s). Default 1.
    pub lid_speed: f64,
    /// Side length L (cm). Default 1.
    pub size: f64,
    /// Steady when the kinetic energy changed by less than this fraction over `steady_window`;
    /// 0 disables the early stop. Default 1e-3.
    pub steady_tolerance: f64,
    /// Window of the steady-state test (s). Default 1.
    pub steady_window: f64,
    /// Earliest time the run may stop as steady (s). Default 5.
    pub steady_min_time: f64,
    /// validation.json's `u_rms_mean`/`v_rms_mean` average the metrics rows' errors over the
    /// run's last `error_window` seconds (s): the error of one state scatters by about ±30 %
    /// from row to row once steady (BENCHMARKS.md). Default 3.
    pub error_window: f64,
}

impl Default for CavitySection {
    fn default() -> Self {
        CavitySection {
            reynolds: 100.0,
            resolution: 100,
            lid_speed: 1.0,
            size: 1.0,
            steady_tolerance: 1e-3,
            steady_window: 1.0,
            steady_min_time: 5.0,
            error_window: 3.0,
        }
    }
}

/// `[taylor_green]`: periodic decaying vortices.
#[derive(Clone, Debug, Serialize)]
pub struct TaylorGreenSection {
    /// Reynolds number U L/ν. Default 100.
    pub reynolds: f64,
    /// Particles along a side. Default 50.
    pub resolution: u64,
    /// Peak speed U (cm/s). Default 1.
    pub speed: f64,
    /// Box side L (cm). Default 1.
    pub size: f64,
    /// Start of the window over which the energy decay rate is fitted (s). Default 0.1.
    pub fit_start: f64,
    /// Random displacement of the initial lattice, as a fraction of dp (seeded by `scene.seed`).
    /// Default 0.
    pub perturbation: f64,
}

impl Default for TaylorGreenSection {
    fn default() -> Self {
        TaylorGreenSection {
            reynolds: 100.0,
            resolution: 50,
            speed: 1.0,
            size: 1.0,
            fit_start: 0.1,
            perturbation: 0.0,
        }
    }
}

/// A validated scene.
#[derive(Clone, Debug, Serialize)]
pub struct Scene {
    /// Scene file it came from (as given).
    pub file: String,
    /// `[scene] name`; default: the file stem.
    pub name: String,
    /// `[scene] description`, one line for `he4sph scenes`.
    pub description: String,
    /// `[scene] kind`: `"cavity"` or `"taylor_green"`.
    pub kind: SceneKind,
    /// `[scene] seed`: RNG seed. Default 1.
    pub seed: u64,
    pub run: RunSection,
    pub output: OutputSection,
    pub sph: SphSection,
    pub fluid: FluidSection,
    pub cavity: CavitySection,
    pub taylor_green: TaylorGreenSection,
    pub cylinder: cylinder::CylinderConfig,
    pub vortex: vortex::VortexConfig,
    /// The scene as TOML after `--set`, written into the run directory so that `resume` reads
    /// exactly what the run used.
    #[serde(skip)]
    pub resolved_toml: String,
}

const BIG: f64 = 1e12;

impl Scene {
    /// Reads a scene file and applies `--set` assignments (dotted keys) before validating.
    pub fn load(path: &Path, sets: &[String]) -> Result<Scene, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::new(&file, "", format!("cannot read scene file: {e}")))?;
        Self::parse(&file, &text, sets)
    }

    /// Parses scene text (`file` names it in messages).
    pub fn parse(file: &str, text: &str, sets: &[String]) -> Result<Scene, ConfigError> {
        let mut root: toml::Table = toml::from_str(text).map_err(|e| {
            ConfigError::new(
                file,
                "",
                format!("malformed TOML: {}", e.to_string().trim_end()),
            )
        })?;
        for s in sets {
            set_dotted(&mut root, file, s)?;
        }
        let stem = Path::new(file)
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "scene".into());
        let mut r = Reader::new(file, &root);
        if r.opt_string("scene.kind")?.is_none() {
            return Err(ConfigError::new(
                file,
                "scene.kind",
                "missing `scene.kind`; choose one of cavity, taylor_green, rotating_cylinder",
            ));
        }
        let kind = match r
            .choice(
                "scene.kind",
                "",
                &["cavity", "taylor_green", "rotating_cylinder"],
            )?
            .as_str()
        {
            "cavity" => SceneKind::Cavity,
            "rotating_cylinder" => SceneKind::RotatingCylinder,
            _ => SceneKind::TaylorGreen,
        };
        let name = r.string("scene.name", &stem)?;
        if let Some(why) = bad_name(&name) {
            return Err(ConfigError::new(
                file,
                "scene.name",
                format!("`scene.name` = {name:?} {why}: it names the run directory `runs/NAME`"),
            ));
        }
        let resolved = resolved_toml(&root, &name);
        let description = r.string("scene.description", "")?;
        let seed = r.u64("scene.seed", 1, 0, u64::MAX >> 1)?;

        let d = RunSection::default();
        let run = RunSection {
            end_time: r.f64("run.end_time", d.end_time, Range::left_open(0.0, 1e9, "s"))?,
            max_steps: r.u64("run.max_steps", d.max_steps, 0, u64::MAX >> 1)?,
            safety: r.f64("run.safety", d.safety, Range::left_open(0.0, 10.0, ""))?,
            step_limit: r.f64(
                "run.step_limit",
                d.step_limit,
                Range::left_open(0.0, 1e15, "steps"),
            )?,
            precision: match r.choice("run.precision", "f64", &["f64", "f32"])?.as_str() {
                "f32" => Precision::F32,
                _ => Precision::F64,
            },
            threads: r.u64("run.threads", d.threads, 0, 1024)?,
            simd: r.bool("run.simd", d.simd)?,
            backend: match r.opt_string("run.backend")?.as_deref() {
                None | Some("cpu") => BackendKind::Cpu,
                Some("gpu") => BackendKind::Gpu,
                Some("auto") => BackendKind::Auto,
                Some(other) => {
                    return Err(ConfigError::new(
                        file,
                        "run.backend",
                        format!(
                            "`run.backend` = \"{other}\" is not a backend; choose one of {}",
                            BackendKind::NAMES.join(", ")
                        ),
                    ))
                }
            },
            precision_set: false,
        };
        let mut run = run;
        run.precision_set = root.get("run").and_then(|r| r.get("precision")).is_some();
        if run.backend == BackendKind::Gpu {
            // the GPU solver is f32; a scene that asks for f64 by name is refused, one that
            // leaves the default runs in f32
            if root
                .get("run")
                .and_then(|r| r.get("precision"))
                .and_then(|v| v.as_str())
                == Some("f64")
            {
                return Err(ConfigError::new(
                    file,
                    "run.precision",
                    "`run.precision` = \"f64\" with `run.backend` = \"gpu\": the GPU solver runs in f32; set `run.precision = \"f32\"` or leave it out, or run with `--backend cpu`",
                ));
            }
            run.precision = Precision::F32;
        }
        let d = OutputSection::default();
        let output = OutputSection {
            interval: r.f64(
                "output.interval",
                d.interval,
                Range::left_open(0.0, 1e9, "s"),
            )?,
            row_limit: r.u64("output.row_limit", d.row_limit, 1, 1_000_000_000)?,
            checkpoint_every: r.u64(
                "output.checkpoint_every",
                d.checkpoint_every,
                0,
                u64::MAX >> 1,
            )?,
            checkpoint_keep: r.u64("output.checkpoint_keep", d.checkpoint_keep, 1, 1000)?,
            vtk_every: r.u64("output.vtk_every", d.vtk_every, 0, u64::MAX >> 1)?,
            frame_every: r.u64("output.frame_every", d.frame_every, 0, u64::MAX >> 1)?,
            frame_width: r.u64("output.frame_width", d.frame_width, 16, 8192)?,
            fields: r
                .string_list("output.fields", &["species"], Field::NAMES)?
                .iter()
                .filter_map(|f| Field::parse(f))
                .collect(),
            colormap: {
                let mut allowed = vec!["auto"];
                allowed.extend_from_slice(ColourMap::NAMES);
                ColourMap::parse(&r.choice("output.colormap", "auto", &allowed)?)
            },
            speed_max: r.f64(
                "output.speed_max",
                d.speed_max,
                Range::closed(0.0, 1e9, "cm/s"),
            )?,
            frame_radius_factor: r.f64(
                "output.frame_radius_factor",
                d.frame_radius_factor,
                Range::closed(0.1, 10.0, ""),
            )?,
            arrows_across: r.u64("output.arrows_across", d.arrows_across, 1, 512)?,
            cluster_link: r.f64(
                "output.cluster_link",
                d.cluster_link,
                Range::closed(0.5, 5.0, "dp"),
            )?,
            cluster_min: r.u64("output.cluster_min", d.cluster_min, 1, 1 << 30)?,
            annotate: r.bool("output.annotate", d.annotate)?,
            background: Background::parse(&r.choice(
                "output.background",
                d.background.name(),
                Background::NAMES,
            )?)
            .unwrap_or_default(),
            scale_bar: r.bool("output.scale_bar", d.scale_bar)?,
        };
        let d = SphSection::default();
        let sph = SphSection {
            h_over_dp: r.f64("sph.h_over_dp", d.h_over_dp, Range::closed(1.0, 2.0, ""))?,
            sound_speed_factor: r.f64(
                "sph.sound_speed_factor",
                d.sound_speed_factor,
                Range::closed(1.0, 1000.0, ""),
            )?,
            background_pressure: r.f64(
                "sph.background_pressure",
                d.background_pressure,
                Range::closed(0.0, 10.0, "× p0"),
            )?,
            riemann: r.bool("sph.riemann", d.riemann)?,
            collision: r.bool("sph.collision", d.collision)?,
            collision_distance: r.f64(
                "sph.collision_distance",
                d.collision_distance,
                Range::left_open(0.0, 1.0, "× dp"),
            )?,
            restitution: r.f64(
                "sph.restitution",
                d.restitution,
                Range::closed(0.0, 1.0, ""),
            )?,
            shepard_pressure: r.bool("sph.shepard_pressure", d.shepard_pressure)?,
            resort_every: r.u64("sph.resort_every", d.resort_every, 1, 1_000_000)?,
            neighbour_skin: r.f64(
                "sph.neighbour_skin",
                d.neighbour_skin,
                Range::closed(0.0, 2.0, "× h"),
            )?,
            transport_velocity: r.f64(
                "sph.transport_velocity",
                d.transport_velocity,
                Range::closed(0.0, 10.0, "× p0"),
            )?,
            wall_layers: r.u64("sph.wall_layers", d.wall_layers, 1, 10)?,
            viscous_substeps: r.u64("sph.viscous_substeps", d.viscous_substeps, 1, 64)?,
        };
        let d = FluidSection::default();
        let fluid = FluidSection {
            density: r.f64(
                "fluid.density",
                d.density,
                Range::left_open(0.0, BIG, "g/cm³"),
            )?,
            kinematic_viscosity: r.opt_f64(
                "fluid.kinematic_viscosity",
                Range::closed(0.0, BIG, "cm²/s"),
            )?,
        };
        let d = CavitySection::default();
        let cavity = CavitySection {
            reynolds: r.f64(
                "cavity.reynolds",
                d.reynolds,
                Range::left_open(0.0, 1e7, ""),
            )?,
            resolution: r.u64("cavity.resolution", d.resolution, 4, 100_000)?,
            lid_speed: r.f64(
                "cavity.lid_speed",
                d.lid_speed,
                Range::left_open(0.0, BIG, "cm/s"),
            )?,
            size: r.f64("cavity.size", d.size, Range::left_open(0.0, BIG, "cm"))?,
            steady_tolerance: r.f64(
                "cavity.steady_tolerance",
                d.steady_tolerance,
                Range::closed(0.0, 1.0, ""),
            )?,
            steady_window: r.f64(
                "cavity.steady_window",
                d.steady_window,
                Range::left_open(0.0, 1e9, "s"),
            )?,
            steady_min_time: r.f64(
                "cavity.steady_min_time",
                d.steady_min_time,
                Range::closed(0.0, 1e9, "s"),
            )?,
            error_window: r.f64(
                "cavity.error_window",
                d.error_window,
                Range::closed(0.0, 1e9, "s"),
            )?,
        };
        let d = TaylorGreenSection::default();
        let taylor_green = TaylorGreenSection {
            reynolds: r.f64(
                "taylor_green.reynolds",
                d.reynolds,
                Range::left_open(0.0, 1e7, ""),
            )?,
            resolution: r.u64("taylor_green.resolution", d.resolution, 8, 100_000)?,
            speed: r.f64(
                "taylor_green.speed",
                d.speed,
                Range::left_open(0.0, BIG, "cm/s"),
            )?,
            size: r.f64(
                "taylor_green.size",
                d.size,
                Range::left_open(0.0, BIG, "cm"),
            )?,
            fit_start: r.f64(
                "taylor_green.fit_start",
                d.fit_start,
                Range::closed(0.0, 1e9, "s"),
            )?,
            perturbation: r.f64(
                "taylor_green.perturbation",
                d.perturbation,
                Range::closed(0.0, 0.5, "× dp"),
            )?,
        };
        let cylinder = cylinder::read(&mut r, kind == SceneKind::RotatingCylinder)?;
        let vortex = vortex::read(&mut r)?;
        r.finish()?;

        let scene = Scene {
            file: file.to_string(),
            name,
            description,
            kind,
            seed,
            run,
            output,
            sph,
            fluid,
            cavity,
            taylor_green,
            cylinder,
            vortex,
            resolved_toml: resolved,
        };
        scene.check_consistency()?;
        Ok(scene)
    }

    /// Checks between fields.
    fn check_consistency(&self) -> Result<(), ConfigError> {
        if self.output.scale_bar && !self.output.annotate {
            return Err(ConfigError::new(
                &self.file,
                "output.scale_bar",
                "`output.scale_bar = true` draws the bar in the frame's key, which `output.annotate = false` leaves out; set `output.annotate = true` or drop the scale bar",
            ));
        }
        if self.vortex.enabled && self.kind != SceneKind::RotatingCylinder {
            return Err(ConfigError::new(
                &self.file,
                "vortex.enabled",
                format!(
                    "`vortex.enabled` = true needs the two-fluid model of a rotating_cylinder scene (normal-fluid clusters in a superfluid); this scene is {}",
                    match self.kind { SceneKind::Cavity => "a cavity", _ => "taylor_green" }
                ),
            ));
        }
        if self.kind != SceneKind::RotatingCylinder {
            if let Some(f) = self.output.fields.iter().find(|f| f.needs_two_fluid()) {
                return Err(ConfigError::new(
                    &self.file,
                    "output.fields",
                    format!(
                        "`output.fields` holds \"{f}\", which needs the two-fluid model of a rotating_cylinder scene; this scene is {}",
                        match self.kind { SceneKind::Cavity => "a cavity", _ => "taylor_green" }
                    ),
                ));
            }
        }
        let need = (2.0 * self.sph.h_over_dp).ceil() as u64;
        if self.kind != SceneKind::TaylorGreen && self.sph.wall_layers < need {
            return Err(ConfigError::new(
                &self.file,
                "sph.wall_layers",
                format!(
                    "`sph.wall_layers` = {} does not cover the kernel support 2h = {:.2} dp; use at least {need}",
                    self.sph.wall_layers,
                    2.0 * self.sph.h_over_dp
                ),
            ));
        }
        let rows = self.run.end_time / self.output.interval;
        if rows > self.output.row_limit as f64 {
            return Err(ConfigError::new(
                &self.file,
                "output.interval",
                format!(
                    "`output.interval` = {:?} s asks for {rows:.3e} rows of metrics.csv up to run.end_time = {:?} s (limit `output.row_limit` = {}); raise the interval, or the limit if that many rows are meant",
                    self.output.interval, self.run.end_time, self.output.row_limit
                ),
            ));
        }
        if self.kind == SceneKind::TaylorGreen {
            // The periodic cell grid needs ≥ 3 cells of size 2h per side.
            let n = self.taylor_green.resolution as f64;
            let cells = (n / (2.0 * self.sph.h_over_dp)).floor();
            if cells < 3.0 {
                let min = (6.0 * self.sph.h_over_dp).ceil() as u64;
                return Err(ConfigError::new(
                    &self.file,
                    "taylor_green.resolution",
                    format!(
                        "`taylor_green.resolution` = {} is too small for a periodic box: it needs ≥ 3 kernel supports per side, so at least {min}",
                        self.taylor_green.resolution
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Kinematic viscosity ν (cm²/s) from the override or the Reynolds number.
    pub fn viscosity(&self) -> f64 {
        if let Some(nu) = self.fluid.kinematic_viscosity {
            return nu;
        }
        match self.kind {
            SceneKind::Cavity => self.cavity.lid_speed * self.cavity.size / self.cavity.reynolds,
            SceneKind::TaylorGreen => {
                self.taylor_green.speed * self.taylor_green.size / self.taylor_green.reynolds
            }
            // (η + ηr)/ρn = 2 · 0.566 κ
            SceneKind::RotatingCylinder => 2.0 * self.cylinder.eta() / self.cylinder.rho_n(),
        }
    }
}

/// Longest `scene.name`, in bytes (a directory name must fit the file system's 255).
pub const NAME_MAX_BYTES: usize = 200;

/// Why `name` cannot name a run directory, if it cannot: empty, `.` or `..`, a path separator,
/// a NUL or other control character, or longer than [`NAME_MAX_BYTES`].
pub fn bad_name(name: &str) -> Option<String> {
    if name.is_empty() {
        return Some("is empty".into());
    }
    if name == "." || name == ".." {
        return Some("is a directory reference, not a name".into());
    }
    if name.contains(['/', '\\']) {
        return Some("holds a path separator".into());
    }
    if name.chars().any(char::is_control) {
        return Some("holds a control character (NUL, newline, ...)".into());
    }
    if name.len() > NAME_MAX_BYTES {
        return Some(format!(
            "is {} bytes long; at most {NAME_MAX_BYTES} are allowed",
            name.len()
        ));
    }
    None
}

/// `output.colormap` as the scene names it: "auto" or the map's name.
fn auto_or_name<S: serde::Serializer>(map: &Option<ColourMap>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(map.map_or("auto", ColourMap::name))
}

/// The scene as run, as TOML, with the resolved `scene.name` written in: a scene without a
/// `name` takes its file's stem, and `resume` reads the copy in the run directory (`scene.toml`),
/// whose stem would otherwise rename it "scene".
fn resolved_toml(root: &toml::Table, name: &str) -> String {
    let mut root = root.clone();
    if let Some(toml::Value::Table(scene)) = root.get_mut("scene") {
        scene
            .entry("name")
            .or_insert_with(|| toml::Value::String(name.to_string()));
    }
    toml::to_string(&root).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_errors() {
        let s = Scene::parse("t.toml", "[scene]\nkind = \"cavity\"\n", &[]).unwrap();
        assert_eq!(s.cavity.resolution, 100);
        assert!((s.viscosity() - 0.01).abs() < 1e-15);
        let e = Scene::parse(
            "t.toml",
            "[scene]\nkind = \"cavity\"\n[cavity]\nreynols = 3\n",
            &[],
        )
        .unwrap_err();
        assert_eq!(e.key, "cavity.reynols");
        assert!(e.to_string().contains("cavity.reynolds"), "{e}");
        let e = Scene::parse(
            "t.toml",
            "[scene]\nkind = \"cavity\"\n",
            &["cavity.resolution=2".into()],
        )
        .unwrap_err();
        assert!(e.to_string().contains("[4, 100000]"), "{e}");
    }
}
