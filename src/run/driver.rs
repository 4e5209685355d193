//! The step loop: step the backend, and at each output step take one snapshot and hand it, with
//! its diagnostics, to the metrics row, the VTK snapshot and the observers; checkpoints on their
//! schedule, at the end and on a signal; the scene's validation at the end.

use std::path::Path;
use std::time::Instant;

use super::manifest::manifest;
use super::observers::{Moment, Observer};
use super::schedule::Schedule;
use super::{metrics_columns, RunSummary};
use crate::analysis::diagnostics::{self, Diagnostics};
use crate::backend::Backend;
use crate::config::Scene;
use crate::error::{Error, Result};
use crate::output::checkpoint;
use crate::output::metrics::{CsvWriter, Row};
use crate::output::{vtk, write_json};
use crate::signals;
use crate::sph::state::Snapshot;
use crate::telemetry::progress::Progress;
use crate::validation::Validation;

/// What a run carries from one session to the next (in its checkpoints).
#[derive(Clone, Debug, Default)]
pub struct Carried {
    /// Simulated time of the next metrics row (s).
    pub next_output: f64,
    /// Step of the last metrics row.
    pub last_row_step: u64,
    /// (time, kinetic energy) of every row so far, for the steady-state test.
    pub history: Vec<(f64, f64)>,
    /// Wall seconds of the earlier sessions.
    pub wall_before: f64,
    /// The earlier sessions' `stage_seconds` and `setup_seconds` (manifest.json), which the
    /// manifest adds to this session's, as `wall_seconds` adds `wall_before`: Σ stages / steps
    /// stays the cost of a step after a resume.
    pub stages_before: serde_json::Map<String, serde_json::Value>,
    pub setup_before: f64,
    /// The vortex tracking events at the last metrics row, for the next row's rates.
    pub events_mark: Option<crate::vortex::report::RowMark>,
    /// The run this one branched from (`run --from`), kept in the manifest as `branched_from`.
    pub origin: Option<serde_json::Value>,
}

/// The step loop with its outputs.
pub struct Driver<'a> {
    pub scene: &'a Scene,
    pub validation: &'static dyn Validation,
    pub schedule: Schedule,
    pub dir: &'a Path,
    pub threads: usize,
    pub b: Box<dyn Backend>,
    pub metrics: CsvWriter,
    pub timing: CsvWriter,
    /// `vortices.csv`, for scenes with vortex dynamics.
    pub vortices: Option<CsvWriter>,
    pub carried: Carried,
    pub observers: Vec<Box<dyn Observer>>,
    pub start: Instant,
    /// One scene over several MPI ranks: every rank's driver reads the state at the same steps
    /// (the reads are collective), whatever its own observers want.
    pub lockstep: bool,
}

/// The outputs due at one step.
#[derive(Clone, Copy, Debug, Default)]
struct Due {
    row: bool,
    vtk: bool,
    frames: bool,
}

impl Driver<'_> {
    fn wall(&self) -> f64 {
        self.carried.wall_before + self.start.elapsed().as_secs_f64()
    }

    fn rate(&self) -> f64 {
        let session = self.start.elapsed().as_secs_f64().max(1e-12);
        self.b.len() as f64 * self.b.steps() as f64 / (self.carried.wall_before + session)
    }

    fn wants_frames(&self) -> bool {
        self.lockstep || self.observers.iter().any(|o| o.wants_frames())
    }

    /// What the diagnostics of this run are computed with.
    fn diagnostics_params(&self) -> diagnostics::Params {
        diagnostics_params(self.scene, self.validation, self.b.as_ref())
    }

    /// The outputs of a fresh run's initial state: the first row, and VTK and frames at step 0.
    pub fn write_initial(&mut self) -> Result<()> {
        let step = self.b.steps();
        let due = Due {
            row: true,
            vtk: self.schedule.vtk.due(step),
            frames: self.schedule.frames.due(step) && self.wants_frames(),
        };
        self.write(due, false).map(|_| ())
    }

    /// Writes what is due at the current step from one snapshot; with `steady_test`, returns the
    /// time at which the scene became steady, after the row and before anything else is written.
    fn write(&mut self, due: Due, steady_test: bool) -> Result<Option<f64>> {
        if !(due.row || due.vtk || due.frames) {
            return Ok(None);
        }
        // a state on a device is read back only for what needs it: frames are splatted there
        let read = due.row
            || due.vtk
            || (due.frames
                && (self.b.frames().is_none()
                    || self.observers.iter().any(|o| o.needs_snapshot_at_frames())));
        let s = read.then(|| self.b.snapshot());
        let qk = self.b.params().vortex.as_ref().map(|v| v.q_kappa());
        // a copy: the observers borrow the driver mutably
        let vortices = self.b.vortices().cloned();
        let params = self.diagnostics_params();
        let diag = s
            .as_ref()
            .map(|s| Diagnostics::new(s, params).with_vortices(vortices.as_ref().zip(qk)));
        if let Some(diag) = &diag {
            if due.row {
                self.write_row(diag)?;
                if steady_test {
                    if let Some(t) = self.validation.steady(self.scene, &self.carried.history) {
                        return Ok(Some(t));
                    }
                }
            }
            if due.vtk {
                vtk::write(self.dir, self.b.steps(), self.b.time(), diag.snapshot)?;
            }
        }
        if due.frames {
            let mut at = Moment {
                scene: self.scene,
                dir: self.dir,
                step: self.b.steps(),
                time: self.b.time(),
                diagnostics: diag.as_ref(),
                params,
                device: self.b.frames(),
                vortices: vortices.as_ref().zip(qk),
                particles: self.b.len(),
                frames: vec![],
            };
            for o in &mut self.observers {
                o.frame(&mut at)?;
            }
        }
        Ok(None)
    }

    fn write_row(&mut self, diag: &Diagnostics) -> Result<()> {
        let s = diag.snapshot;
        let ke = s.kinetic_energy();
        let row = Row {
            step: self.b.steps(),
            time: self.b.time(),
            dt: self.b.dt(),
            kinetic_energy: ke,
            max_speed: s.max_speed(),
            max_density_error: density_error(s, self.validation.rest_density(self.scene)),
            extra: self.validation.row_values(self.scene, s, self.b.steps()),
        };
        let mut row = row;
        if let (Some(vp), Some(state)) = (self.b.params().vortex.as_ref(), self.b.vortices()) {
            row.extra.extend(crate::vortex::report::values(
                state,
                vp,
                s,
                self.scene.cylinder.omega,
                row.time,
                self.carried.events_mark.as_ref(),
            ));
            self.carried.events_mark = Some(crate::vortex::report::RowMark::of(state, row.time));
            if let Some(w) = self.vortices.as_mut() {
                w.write_line(&crate::vortex::report::table_lines(
                    state, vp, row.step, row.time,
                ))?;
            }
        }
        self.metrics.write_line(&row.line())?;
        let columns = metrics_columns(self.scene);
        let at = Moment {
            scene: self.scene,
            dir: self.dir,
            step: row.step,
            time: row.time,
            diagnostics: Some(diag),
            params: diag.params,
            device: self.b.frames(),
            vortices: diag.vortices,
            particles: self.b.len(),
            frames: vec![],
        };
        for o in &mut self.observers {
            o.row(&at, &row, &columns);
        }
        let timing = format!("{},{:.3},{:.4e}\n", row.step, self.wall(), self.rate());
        self.timing.write_line(&timing)?;
        self.carried.last_row_step = row.step;
        self.carried.history.push((row.time, ke));
        Ok(())
    }

    pub(crate) fn checkpoint(&self) -> Result<()> {
        let c = &self.carried;
        let h = checkpoint::Header {
            version: checkpoint::VERSION,
            he4sph_version: env!("CARGO_PKG_VERSION").into(),
            scene_name: self.scene.name.clone(),
            seed: self.scene.seed,
            precision: self.b.precision().into(),
            particles: self.b.len() as u64,
            step: self.b.steps(),
            time: self.b.time(),
            dt: self.b.dt(),
            metrics_rows: self.metrics.rows,
            timing_rows: self.timing.rows,
            vortex_rows: self.vortices.as_ref().map_or(0, |w| w.rows),
            next_output: c.next_output,
            last_row_step: c.last_row_step,
            history: c.history.clone(),
            vortex_row: c.events_mark.clone(),
        };
        checkpoint::write(
            self.dir,
            &h,
            &self.b.encode_state(),
            self.scene.output.checkpoint_keep as usize,
        )
        .map(|_| ())
    }

    fn write_manifest(&self, status: &str, message: Option<&str>) -> Result<()> {
        let mut m = manifest(
            self.scene,
            self.validation,
            self.b.as_ref(),
            self.threads,
            self.wall(),
            status,
            message,
        );
        let c = &self.carried;
        for (stage, before) in &c.stages_before {
            let now = m["stage_seconds"][stage].as_f64().unwrap_or(0.0);
            m["stage_seconds"][stage] = (now + before.as_f64().unwrap_or(0.0)).into();
        }
        m["setup_seconds"] = (m["setup_seconds"].as_f64().unwrap_or(0.0) + c.setup_before).into();
        if let Some(o) = &c.origin {
            m["branched_from"] = o.clone();
        }
        for o in &self.observers {
            if let Some((key, value)) = o.manifest() {
                m[key] = value;
            }
        }
        write_json(&self.dir.join("manifest.json"), &m)
    }

    /// Steps to the end, writing rows, checkpoints and snapshots; on a write error the run stops
    /// with the error and the last good checkpoint stays in place.
    pub fn run(&mut self, quiet: bool) -> Result<RunSummary> {
        let result = self.step_loop(quiet);
        for o in &mut self.observers {
            o.finish();
        }
        if let Err(e) = &result {
            if !matches!(e, Error::BlowUp(_) | Error::Interrupted { .. }) {
                if self.lockstep {
                    // this rank's error alone (a write, say): the full manifest gathers the state
                    // from ranks that are waiting in the step's collectives, so it would never
                    // be written; the job is aborted next (`ranks::abort`)
                    if crate::ranks::is_root() {
                        let m = super::manifest::failed_to_start(self.scene, &e.to_string());
                        let _ = write_json(&self.dir.join("manifest.json"), &m);
                    }
                } else {
                    let _ = self.write_manifest("failed", Some(&e.to_string()));
                }
            }
        }
        result
    }

    fn step_loop(&mut self, quiet: bool) -> Result<RunSummary> {
        let scene = self.scene;
        self.write_manifest("running", None)?;
        let end = scene.run.end_time;
        let interval = scene.output.interval;
        let label = self
            .b
            .adapter()
            .map(|a| format!("gpu: {a}"))
            .unwrap_or_default();
        let progress = Progress::new(end, quiet, label);
        let mut steady_at: Option<f64> = None;
        loop {
            if let Some(signal) = signals::take() {
                progress.finish();
                self.checkpoint()?;
                let e = Error::Interrupted {
                    signal,
                    step: self.b.steps(),
                    time: self.b.time(),
                    dir: self.dir.display().to_string(),
                };
                self.write_manifest("interrupted", Some(&e.to_string()))?;
                return Err(e);
            }
            if self.b.time() >= end * (1.0 - 1e-12) {
                break;
            }
            if scene.run.max_steps > 0 && self.b.steps() >= scene.run.max_steps {
                break;
            }
            if let Err(e) = self.b.step() {
                progress.finish();
                self.write_manifest("blow-up", Some(&e.to_string()))?;
                return Err(e.into());
            }
            let steps = self.b.steps();
            if steps.is_multiple_of(25) {
                progress.update(steps, self.b.time(), self.rate());
            }
            let row = self.b.time() >= self.carried.next_output * (1.0 - 1e-9);
            if row {
                while self.carried.next_output <= self.b.time() * (1.0 + 1e-9) {
                    let next = self.carried.next_output + interval;
                    if next <= self.carried.next_output {
                        // refused by the scene check (`output.row_limit`); kept as a guard
                        return Err(Error::Other(format!(
                            "output.interval = {interval} s no longer advances the row time at t = {} s",
                            self.carried.next_output
                        )));
                    }
                    self.carried.next_output = next;
                }
            }
            let due = Due {
                row,
                vtk: self.schedule.vtk.due(steps),
                frames: self.schedule.frames.due(steps) && self.wants_frames(),
            };
            if let Some(t) = self.write(due, true)? {
                steady_at = Some(t);
                break;
            }
            if self.schedule.checkpoints.due(steps) {
                self.checkpoint()?;
            }
        }
        // The final checkpoint is taken before the off-schedule last row and snapshot, so that a
        // run extended with `resume --until` writes exactly the rows of one longer run.
        self.checkpoint()?;
        let steps = self.b.steps();
        let due = Due {
            row: self.carried.last_row_step != steps,
            vtk: self.schedule.vtk.due_at_end(steps),
            frames: self.schedule.frames.due_at_end(steps) && self.wants_frames(),
        };
        self.write(due, false)?;
        progress.finish();
        let b = self.b.as_ref();
        let validation =
            self.validation
                .results(scene, &b.snapshot(), b.time(), self.dir, steady_at)?;
        let status = if steady_at.is_some() {
            "steady"
        } else {
            "completed"
        };
        self.write_manifest(status, None)?;
        let b = self.b.as_ref();
        Ok(RunSummary {
            dir: self.dir.to_path_buf(),
            steps: b.steps(),
            time: b.time(),
            wall_seconds: self.wall(),
            particles: b.len(),
            particle_steps_per_second: self.rate(),
            state_hash: b.state_hash(),
            validation: Some(validation),
            status: status.into(),
        })
    }
}

/// What the diagnostics of a scene's snapshots are computed with: the backend's spacing,
/// smoothing length and two-fluid terms, the scene kind's κ and reference speed, and the cluster
/// settings of `[output]`.
pub fn diagnostics_params(
    scene: &Scene,
    validation: &dyn Validation,
    b: &dyn Backend,
) -> diagnostics::Params {
    let p = b.params();
    let tf = p.two_fluid.as_ref();
    diagnostics::Params {
        dp: p.dp,
        h: p.h,
        spin: tf.map(|t| t.spin).unwrap_or(0.0),
        kappa: validation.kappa(scene),
        rotational: tf.and_then(|t| t.rotational),
        reference_speed: validation.reference_speed(scene),
        cluster_link: scene.output.cluster_link * p.dp,
        cluster_min: scene.output.cluster_min as usize,
    }
}

fn density_error(s: &Snapshot, rho0: f64) -> f64 {
    (0..s.x.len())
        .filter(|&k| s.kind[k].is_fluid())
        .map(|k| (s.rho[k] / rho0 - 1.0).abs())
        .fold(0.0, f64::max)
}
