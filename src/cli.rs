//! Command-line interface (clap derive). Raw flags live here; `app` resolves them.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

#[derive(Parser, Debug)]
#[command(name = "he4sph", version, about = "SPH simulation of rotating superfluid helium-4", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scene and write its run directory.
    Run(RunArgs),
    /// Continue a run from its newest valid checkpoint.
    Resume(ResumeArgs),
    /// List the scenes in configs/ with a one-line description each.
    Scenes {
        /// Directory holding scene files.
        #[arg(long, default_value = "configs")]
        dir: PathBuf,
    },
    /// Run a scene over a grid of parameter values and tabulate cost against error.
    Sweep(SweepArgs),
    /// Count particles (vortices) in images the way ImageJ's "Analyze Particles" does.
    Count(CountCliArgs),
    /// Encode a run's frames of one field into an mp4 movie (needs ffmpeg).
    Video(VideoArgs),
    /// Render frames of a run's newest checkpoint (other fields or sizes, after the run).
    Render(RenderArgs),
    /// Calibrate Cω to Feynman's vortex count (the paper's procedure): run two values, take the
    /// plateau counts, extrapolate linearly, check with a third run.
    Calibrate(CalibrateArgs),
    /// Figures (PNG and SVG) and a self-contained report.html and report.md from run directories.
    Analyze(AnalyzeArgs),
    /// Particle-steps per second and per-pass times of each backend at several cavity sizes (or
    /// one scene), on this machine and adapter; writes a JSON report.
    Bench(BenchArgs),
    /// Relax a run's vortex centres in place under the point-vortex model and read the forces
    /// the vortex model leaves on them: is the lattice a glass of its force law, or held by the
    /// fluid?
    Lattice(LatticeArgs),
}

/// `he4sph lattice`.
#[derive(Args, Debug)]
pub struct LatticeArgs {
    /// Run directory with vortex dynamics (its scene.toml and vortices.csv).
    pub dir: PathBuf,
    /// The vortices.csv row nearest to this time (s); default: the last row.
    #[arg(long)]
    pub time: Option<f64>,
    /// Seconds of rows before it over which the forces' persistence is read.
    #[arg(long, default_value_t = 3.0)]
    pub window: f64,
    /// Overdamped relaxation steps.
    #[arg(long, default_value_t = crate::vortex::equilibrium::STEPS)]
    pub steps: usize,
}

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// Run directories (several of one scene kind are overlaid, labelled by the keys that differ).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the figures and reports go (default: RUN_DIR/report for one run).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Scene file (TOML) with vortex dynamics.
    pub scene: PathBuf,
    /// The two values of Cω to start from, e.g. --c-omega 0.05,0.09.
    #[arg(
        long = "c-omega",
        value_name = "A,B",
        value_delimiter = ',',
        required = true
    )]
    pub c_omega: Vec<f64>,
    /// Calibration directory (default runs/calibrate-<scene name>).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub overrides: Overrides,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum PrecisionArg {
    F32,
    F64,
}

/// `he4sph bench`.
#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// Backends to measure: cpu, gpu, or both (comma-separated).
    #[arg(long, value_name = "LIST", default_value = "cpu,gpu")]
    pub backend: String,
    /// Particle counts of the cavity (comma-separated).
    #[arg(long, value_name = "LIST", default_value = "10000,50000,200000")]
    pub sizes: String,
    /// Measure this scene as it is instead of the cavity sizes.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Wall seconds of timed steps per measurement.
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// Worker threads of the CPU backend (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: u64,
    /// The JSON report.
    #[arg(short, long, default_value = "bench.json")]
    pub out: PathBuf,
    /// Set a scene key (dotted TOML key). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// Overrides shared by `run` and `sweep`.
#[derive(Args, Debug, Clone)]
pub struct Overrides {
    /// Set a scene key (dotted TOML key), e.g. --set cavity.reynolds=400. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Stop at this simulated time (s); sets run.end_time.
    #[arg(long, value_name = "SECONDS")]
    pub until: Option<f64>,
    /// Stop after N steps (N ≥ 1); sets run.max_steps.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: Option<u64>,
    /// Worker threads (0 = one per core); sets run.threads.
    #[arg(long, value_name = "N")]
    pub threads: Option<u64>,
    /// Floating-point precision; sets run.precision.
    #[arg(long, value_enum)]
    pub precision: Option<PrecisionArg>,
    /// RNG seed; sets scene.seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Solver backend: cpu or gpu (wgpu compute, f32); sets run.backend.
    #[arg(long, value_name = "NAME")]
    pub backend: Option<String>,
    /// Overwrite an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

impl Overrides {
    /// The flags as `--set` assignments, after the explicit ones.
    pub fn assignments(&self) -> Vec<String> {
        let mut v = self.sets.clone();
        if let Some(t) = self.until {
            v.push(format!("run.end_time={t:?}"));
        }
        if let Some(n) = self.steps {
            v.push(format!("run.max_steps={n}"));
        }
        if let Some(n) = self.threads {
            v.push(format!("run.threads={n}"));
        }
        if let Some(p) = self.precision {
            let p = match p {
                PrecisionArg::F32 => "f32",
                PrecisionArg::F64 => "f64",
            };
            v.push(format!("run.precision=\"{p}\""));
        }
        if let Some(s) = self.seed {
            v.push(format!("scene.seed={s}"));
        }
        if let Some(b) = &self.backend {
            v.push(format!("run.backend={b:?}"));
        }
        v
    }
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Run directory (default runs/<scene name>).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Start from this run directory's newest valid checkpoint instead of the scene's initial
    /// state (a branch: the same scene kind and particles, any other key changed, f32 and f64
    /// either way); the new run holds the source's tables up to there and continues them, and
    /// the source is only read.
    #[arg(long, value_name = "RUN_DIR")]
    pub from: Option<PathBuf>,
    #[command(flatten)]
    pub overrides: Overrides,
    #[command(flatten)]
    pub rerun: RerunArgs,
}

/// Rerun streaming (needs a build with `--features rerun`).
#[derive(Args, Debug, Clone, Default)]
pub struct RerunArgs {
    /// Record particles, clusters, forces, scalars and frames to this .rrd file.
    #[arg(long, value_name = "FILE.rrd", conflicts_with = "rerun_connect")]
    pub rerun_save: Option<PathBuf>,
    /// Stream to a running Rerun viewer: HOST:PORT (e.g. 127.0.0.1:9876) or a rerun+http:// URL.
    #[arg(long, value_name = "ADDR")]
    pub rerun_connect: Option<String>,
}

#[derive(Args, Debug)]
pub struct ResumeArgs {
    /// Run directory written by `he4sph run`.
    pub dir: PathBuf,
    /// New end time (s); default: the run's run.end_time.
    #[arg(long, value_name = "SECONDS")]
    pub until: Option<f64>,
    /// New step limit (N ≥ 1); sets run.max_steps.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: Option<u64>,
    /// Worker threads (0 = one per core).
    #[arg(long, value_name = "N")]
    pub threads: Option<u64>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub rerun: RerunArgs,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// A swept key and its values, e.g. --grid cavity.resolution=25,50,100. Repeatable; the sweep
    /// runs every combination.
    #[arg(long = "grid", value_name = "KEY=V1,V2,...", required = true)]
    pub grid: Vec<String>,
    /// Sweep directory (default runs/sweep-<scene name>).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Most points a sweep runs without --yes.
    #[arg(long, value_name = "N", default_value_t = 64)]
    pub max_points: u64,
    /// Run a sweep of more than --max-points points.
    #[arg(long)]
    pub yes: bool,
    #[command(flatten)]
    pub overrides: Overrides,
}

fn parse_threshold(s: &str) -> Result<crate::analysis::count::Method, String> {
    crate::analysis::count::Method::parse(s)
        .ok_or_else(|| format!("`{s}`: expected default, otsu, isodata or a level 0-255"))
}

fn parse_range(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once('-')
        .ok_or_else(|| format!("`{s}`: expected MIN-MAX, e.g. 0.5-1.0"))?;
    let a: f64 = a
        .trim()
        .parse()
        .map_err(|_| format!("`{a}` is not a number"))?;
    let b: f64 = b
        .trim()
        .parse()
        .map_err(|_| format!("`{b}` is not a number"))?;
    if !(0.0..=1.0).contains(&a) || !(0.0..=1.0).contains(&b) || a > b {
        return Err(format!(
            "`{s}`: circularity bounds must satisfy 0 <= MIN <= MAX <= 1"
        ));
    }
    Ok((a, b))
}

#[derive(Args, Debug)]
pub struct CountCliArgs {
    /// PNG images (any PNG: grey, RGB(A), palette, 8 or 16 bits).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Threshold: default (ImageJ's IsoData variant), otsu, isodata, or a level 0-255.
    #[arg(long, default_value = "default", value_parser = parse_threshold)]
    pub threshold: crate::analysis::count::Method,
    /// Bright objects on a dark background (objects are the pixels above the level).
    #[arg(long)]
    pub dark: bool,
    /// Smallest particle kept (pixels).
    #[arg(long, value_name = "PX", default_value_t = 0)]
    pub min_area: u64,
    /// Largest particle kept (pixels).
    #[arg(long, value_name = "PX")]
    pub max_area: Option<u64>,
    /// Circularity range kept, e.g. 0.5-1.0.
    #[arg(long, value_name = "MIN-MAX", value_parser = parse_range)]
    pub circularity: Option<(f64, f64)>,
    /// Write the per-particle table here (default: standard output).
    #[arg(long, value_name = "FILE.csv")]
    pub results: Option<PathBuf>,
    /// Write the per-image summary here (default: standard output after --results, else stderr).
    #[arg(long, value_name = "FILE.csv")]
    pub summary: Option<PathBuf>,
    /// A 16-bit circulation-density frame (with its sidecar) to integrate over each particle.
    #[arg(long, value_name = "FRAME.png")]
    pub circulation: Option<PathBuf>,
    /// Count the whole image. By default a he4sph frame is counted within its field of view,
    /// the title and key margins its sidecar names left out (centroids stay in image pixels).
    #[arg(long)]
    pub whole_image: bool,
}

#[derive(Args, Debug)]
pub struct VideoArgs {
    /// Run directory with frames/ written by `he4sph run`.
    pub dir: PathBuf,
    /// Field whose frames are encoded.
    #[arg(long, default_value = "species")]
    pub field: String,
    /// Frames per second.
    #[arg(long, default_value_t = 15)]
    pub fps: u32,
    /// Output file (default RUN_DIR/FIELD.mp4).
    #[arg(short, long, value_name = "FILE.mp4")]
    pub out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Run directory written by `he4sph run`.
    pub dir: PathBuf,
    /// Field to draw (repeatable); default: the scene's `output.fields`.
    #[arg(long = "field", value_name = "FIELD")]
    pub fields: Vec<String>,
    /// Frame width (px); default: the scene's `output.frame_width`.
    #[arg(long, value_name = "PX")]
    pub width: Option<u64>,
    /// An `[output]` key for these frames, e.g. output.background="white" or
    /// output.scale_bar=true (repeatable; other sections are the checkpoint's and stay).
    #[arg(long = "set", value_name = "output.KEY=VALUE")]
    pub sets: Vec<String>,
}
