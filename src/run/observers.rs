//! What watches a run: frames and the Rerun recording, each an [`Observer`] the driver calls at
//! its metrics rows and frame steps with that step's one snapshot and its diagnostics. A new
//! observer is a type here and a line in [`open`].

use std::path::Path;

use serde_json::json;

use super::schedule::Schedule;
use crate::analysis::diagnostics::Diagnostics;
use crate::config::Scene;
use crate::error::{Error, Result};
use crate::output::metrics::Row;
use crate::render::{FrameContext, FrameSettings, Renderer, View, Written};
use crate::scenes;
use crate::sph::state::Snapshot;
use crate::telemetry::rerun_sink::{Sink, Target as RerunTarget};

/// One output step as the observers see it.
pub struct Moment<'a> {
    pub scene: &'a Scene,
    pub dir: &'a Path,
    pub step: u64,
    pub time: f64,
    /// The step's snapshot and its diagnostics, shared by every observer.
    pub diagnostics: &'a Diagnostics<'a>,
    /// The frames drawn at this step, for observers after the renderer.
    pub frames: Vec<Written>,
}

/// Something that watches the run.
pub trait Observer {
    /// Whether it has anything to do at frame steps (a renderer that stopped has not).
    fn wants_frames(&self) -> bool;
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
pub fn open(
    scene: &Scene,
    schedule: &Schedule,
    rerun: Option<Sink>,
    device: Option<crate::device::Device>,
) -> Vec<Box<dyn Observer>> {
    let mut v: Vec<Box<dyn Observer>> = vec![Box::new(Frames::open(scene, schedule, device))];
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

/// What a frame of `diag`'s snapshot is drawn with.
pub fn frame_context<'a>(
    scene: &'a Scene,
    diag: &Diagnostics<'a>,
    step: u64,
    time: f64,
) -> FrameContext<'a> {
    let p = &diag.params;
    FrameContext {
        scene: &scene.name,
        step,
        time,
        snapshot: diag.snapshot,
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

    /// Renders the scene's fields; a device failure turns frames off with a warning.
    fn frame(&mut self, at: &mut Moment) -> Result<()> {
        let Frames::On(r) = self else {
            return Ok(());
        };
        let ctx = frame_context(at.scene, at.diagnostics, at.step, at.time);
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
        if !self.state_at_frames {
            self.sink.state(at.diagnostics);
        }
    }

    fn frame(&mut self, at: &mut Moment) -> Result<()> {
        self.sink.time(at.step, at.time);
        self.sink.state(at.diagnostics);
        for w in &at.frames {
            self.sink.frame(w.field.name(), w.png.clone());
        }
        Ok(())
    }

    fn finish(&mut self) {
        self.sink.flush();
    }
}
