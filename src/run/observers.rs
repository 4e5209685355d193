//! What watches a run: frames and the Rerun recording, each an [`Observer`] the driver calls at
//! its metrics rows and frame steps with that step's one snapshot and its diagnostics. A new
//! observer is a type here and a line in [`open`].

use std::path::Path;

use serde_json::json;

use super::schedule::Schedule;
use crate::analysis::diagnostics::{self, Diagnostics};
use crate::config::Scene;
use crate::device::DeviceFrames;
use crate::error::{Error, Result};
use crate::output::metrics::Row;
use crate::render::{FrameContext, FrameSettings, Renderer, View, Written};
use crate::scenes;
use crate::sph::state::Snapshot;
use crate::telemetry::rerun_sink::{Sink, Target as RerunTarget};
use crate::vortex::VortexState;

/// One output step as the observers see it.
pub struct Moment<'a> {
    pub scene: &'a Scene,
    pub dir: &'a Path,
    pub step: u64,
    pub time: f64,
    /// The step's snapshot and its diagnostics, shared by every observer, when one was read: at
    /// every row, and at frame steps where an observer needs it or the state is on the host.
    pub diagnostics: Option<&'a Diagnostics<'a>>,
    /// What diagnostics are computed with (with a snapshot or not).
    pub params: diagnostics::Params,
    /// The solver's device, when its state lives there (frames are splatted from it).
    pub device: Option<&'a dyn DeviceFrames>,
    /// The solver's clusters and their forces with qκ, with vortex dynamics.
    pub vortices: Option<(&'a VortexState, f64)>,
    /// Particles (fluid and wall).
    pub particles: usize,
    /// The frames drawn at this step, for observers after the renderer.
    pub frames: Vec<Written>,
}

/// Something that watches the run.
pub trait Observer {
    /// Whether it has anything to do at frame steps (a renderer that stopped has not).
    fn wants_frames(&self) -> bool;
    /// Whether it needs the step's snapshot at frame steps even where the state is on a device.
    fn needs_snapshot_at_frames(&self) -> bool;
    /// A row of metrics.csv was written; `columns` names its values.
    fn row(&mut self, _at: &Moment, _row: &Row, _columns: &[&str]) {}
    /// A frame step (`output.frame_every`). A write error stops the run; a device error should
    /// only stop the observer.
    fn frame(&mut self, at: &mut Moment) -> Result<()>;
    /// Its entry in manifest.json, if it has one.
    fn manifest(&self) -> Option<(&'static str, serde_json::Value)> {
        None
    }
    /// The run ends, normally or not.
    fn finish(&mut self) {}
}

/// The observers of a run, in the order they are called: the renderer first, so that those after
/// it find the frames it drew.
/// `device`: the backend's own device, when it has one (frames are then drawn on it).
/// `render`: false on the MPI ranks other than 0, which write nothing.
pub fn open(
    scene: &Scene,
    schedule: &Schedule,
    rerun: Option<Sink>,
    device: Option<crate::device::Device>,
    render: bool,
) -> Vec<Box<dyn Observer>> {
    let frames = if render {
        Frames::open(scene, schedule, device)
    } else {
        Frames::Off
    };
    let mut v: Vec<Box<dyn Observer>> = vec![Box::new(frames)];
    if let Some(sink) = rerun {
        v.push(Box::new(Rerun {
            sink,
            state_at_frames: schedule.frames.is_on(),
        }));
    }
    v
}

/// Opens the Rerun sink a run asked for (exit 2 when it cannot be opened).
pub fn open_rerun(target: &RerunTarget, scene: &Scene) -> Result<Option<Sink>> {
    if !target.is_some() {
        return Ok(None);
    }
    Sink::open(target, &scene.name)
        .map(Some)
        .map_err(Error::Refused)
}

/// The field of view of a scene's frames: fitted to its initial state, so that a resumed run or
/// a later `render` draws in the same pixels as the run did.
pub fn initial_view(scene: &Scene) -> View {
    let setup = scenes::build::<f64>(scene);
    let s = Snapshot::from_particles(&setup.particles);
    View::fit(&s, setup.params.dp, scene.output.frame_width as u32)
}

/// What a frame of the moment `at` is drawn with.
pub fn frame_context<'a>(scene: &'a Scene, at: &Moment<'a>) -> FrameContext<'a> {
    let p = &at.params;
    FrameContext {
        scene: &scene.name,
        step: at.step,
        time: at.time,
        snapshot: at.diagnostics.map(|d| d.snapshot),
        device: at.device,
        particles: at.particles,
        vortices: at.vortices,
        dp: p.dp,
        h: p.h,
        spin: p.spin,
        kappa: p.kappa,
        reference_speed: p.reference_speed,
        rotational: p.rotational,
    }
}

/// The frame renderer of a run, if frames are asked for and a device serves.
pub enum Frames {
    Off,
    On(Box<Renderer>),
    /// No device could be opened at the start (no adapter): the run goes on without frames.
    NoAdapter(String),
    /// The device failed after frames had started: recorded apart from a missing adapter.
    Failed {
        adapter: String,
        step: u64,
        frames_written: u64,
        error: String,
    },
}

impl Frames {
    pub fn open(
        scene: &Scene,
        schedule: &Schedule,
        device: Option<crate::device::Device>,
    ) -> Frames {
        if !schedule.frames.is_on() {
            return Frames::Off;
        }
        match Renderer::on(FrameSettings::from(&scene.output), device) {
            Ok(mut r) => {
                r.set_view(initial_view(scene));
                Frames::On(Box::new(r))
            }
            Err(e) => {
                eprintln!("warning: {e}; the run goes on without frames");
                Frames::NoAdapter(e)
            }
        }
    }
}

impl Observer for Frames {
    fn wants_frames(&self) -> bool {
        matches!(self, Frames::On(_))
    }

    fn needs_snapshot_at_frames(&self) -> bool {
        match self {
            Frames::On(r) => r
                .settings
                .fields
                .iter()
                .any(|&f| crate::render::frame::needs_snapshot(f)),
            _ => false,
        }
    }

    /// Renders the scene's fields; a device failure turns frames off with a warning.
    fn frame(&mut self, at: &mut Moment) -> Result<()> {
        let Frames::On(r) = self else {
            return Ok(());
        };
        let ctx = frame_context(at.scene, at);
        match r.write_all(&ctx, at.diagnostics, at.dir)? {
            Ok(written) => at.frames = written,
            Err(e) => {
                eprintln!(
                    "warning: rendering stopped at step {}: {e}; the run goes on without frames",
                    at.step
                );
                *self = Frames::Failed {
                    adapter: r.adapter().to_string(),
                    step: at.step,
                    frames_written: r.frames,
                    error: e,
                };
            }
        }
        Ok(())
    }

    fn manifest(&self) -> Option<(&'static str, serde_json::Value)> {
        let m = match self {
            Frames::Off => serde_json::Value::Null,
            Frames::On(r) => json!({
                "adapter": r.adapter(),
                "frames_written": r.frames,
                "render_seconds": r.seconds,
            }),
            Frames::NoAdapter(e) => json!({"no_adapter": e}),
            Frames::Failed {
                adapter,
                step,
                frames_written,
                error,
            } => json!({
                "adapter": adapter,
                "frames_written": frames_written,
                "error": error,
                "failed_at_step": step,
            }),
        };
        Some(("frames", m))
    }
}

/// The Rerun recording: the scalars of every row, and the particle state with the frames at
/// every frame step, or at every row where the run draws no frames.
pub struct Rerun {
    sink: Sink,
    state_at_frames: bool,
}

impl Observer for Rerun {
    fn wants_frames(&self) -> bool {
        self.state_at_frames
    }

    /// The recording logs the particle state at frame steps.
    fn needs_snapshot_at_frames(&self) -> bool {
        self.state_at_frames
    }

    fn row(&mut self, at: &Moment, row: &Row, columns: &[&str]) {
        self.sink.time(row.step, row.time);
        let common = [
            row.dt,
            row.kinetic_energy,
            row.max_speed,
            row.max_density_error,
        ];
        // the columns after step and time
        for (name, v) in columns[2..]
            .iter()
            .zip(common.iter().chain(row.extra.iter()))
        {
            self.sink.scalar(name, *v);
        }
        if let (false, Some(d)) = (self.state_at_frames, at.diagnostics) {
            self.sink.state(d);
        }
    }

    fn frame(&mut self, at: &mut Moment) -> Result<()> {
        self.sink.time(at.step, at.time);
        if let Some(d) = at.diagnostics {
            self.sink.state(d);
        }
        for w in &at.frames {
            self.sink.frame(w.field.name(), w.png.clone());
        }
        Ok(())
    }

    fn finish(&mut self) {
        self.sink.flush();
    }
}
