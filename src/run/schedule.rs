//! "Every N steps": when a run writes frames, VTK snapshots and checkpoints, and which of them a
//! resumed run keeps. One rule for all three: due on every multiple of N (the initial state at
//! step 0 included, for the outputs written at the start); frames and VTK also at the last step
//! when it is off the schedule, and a run resumed from a checkpoint at step S keeps what was
//! written before S and, at S, only what is on the schedule, so that it ends with exactly the
//! files of one uninterrupted run. Checkpoints keep their own count instead
//! (`output.checkpoint_keep`): they are not cut back on resume.

use std::path::Path;

use crate::config::OutputSection;
use crate::error::Result;

/// Every N steps; N = 0 is never.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Every(u64);

impl Every {
    pub fn new(n: u64) -> Every {
        Every(n)
    }

    /// Whether the output is written at all.
    pub fn is_on(self) -> bool {
        self.0 > 0
    }

    /// Due at `step` of the schedule: a multiple of N.
    pub fn due(self, step: u64) -> bool {
        self.0 > 0 && step.is_multiple_of(self.0)
    }

    /// Due at the last step of a run, `step`: written again unless the schedule already did.
    pub fn due_at_end(self, step: u64) -> bool {
        self.0 > 0 && !step.is_multiple_of(self.0)
    }

    /// Whether a file written at step `written` stays when the run resumes from a checkpoint at
    /// step `from`: the continued run writes everything after `from` again, and at `from` the
    /// end-of-run file of an earlier session is one that a longer run would not have written.
    pub fn kept_on_resume(self, written: u64, from: u64) -> bool {
        written < from || (written == from && self.due(written))
    }
}

/// The step schedules of a run's outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Schedule {
    /// `output.frame_every`: frames (and the Rerun state that goes with them).
    pub frames: Every,
    /// `output.vtk_every`: VTK particle snapshots.
    pub vtk: Every,
    /// `output.checkpoint_every`: checkpoints, besides the one at the end and on a signal.
    pub checkpoints: Every,
}

impl Schedule {
    pub fn of(o: &OutputSection) -> Schedule {
        Schedule {
            frames: Every::new(o.frame_every),
            vtk: Every::new(o.vtk_every),
            checkpoints: Every::new(o.checkpoint_every),
        }
    }

    /// Removes the frames and VTK snapshots of `dir` that a run resumed from step `from` would
    /// not keep.
    pub fn cut_back(&self, dir: &Path, from: u64) -> Result<()> {
        crate::output::vtk::retain(dir, |s| self.vtk.kept_on_resume(s, from))?;
        crate::render::retain_frames(dir, |s| self.frames.kept_on_resume(s, from))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The steps at which a run of `steps` steps writes an output on schedule `e`: at the start,
    /// after each step as due, and at the end when off the schedule.
    fn written(e: Every, first: u64, steps: u64) -> Vec<u64> {
        let mut v: Vec<u64> = (first == 0 && e.due(0)).then_some(0).into_iter().collect();
        v.extend((first + 1..=steps).filter(|&s| e.due(s)));
        if e.due_at_end(steps) {
            v.push(steps);
        }
        v
    }

    #[test]
    fn first_step_every_n_and_the_final_step() {
        let e = Every::new(40);
        assert_eq!(written(e, 0, 130), vec![0, 40, 80, 120, 130]);
        // a last step on the schedule is written once
        assert_eq!(written(e, 0, 120), vec![0, 40, 80, 120]);
        assert_eq!(written(Every::new(1), 0, 3), vec![0, 1, 2, 3]);
        assert_eq!(written(Every::new(0), 0, 130), Vec::<u64>::new());
        assert!(!Every::new(0).is_on() && Every::new(7).is_on());
    }

    /// A run of 70 steps resumed to 130 ends with the files of one run of 130 steps.
    #[test]
    fn a_resumed_run_equals_one_longer_run() {
        let e = Every::new(40);
        let first = written(e, 0, 70);
        assert_eq!(first, vec![0, 40, 70]);
        let mut kept: Vec<u64> = first
            .into_iter()
            .filter(|&s| e.kept_on_resume(s, 70))
            .collect();
        assert_eq!(kept, vec![0, 40]);
        kept.extend(written(e, 70, 130));
        assert_eq!(kept, written(e, 0, 130));
    }

    /// Resumed from an earlier checkpoint than the newest (a corrupt newest one): later files go,
    /// an on-schedule file at the checkpoint's own step stays.
    #[test]
    fn resume_from_an_older_checkpoint() {
        let e = Every::new(40);
        let keep: Vec<u64> = [0, 40, 80, 120, 130]
            .into_iter()
            .filter(|&s| e.kept_on_resume(s, 80))
            .collect();
        assert_eq!(keep, vec![0, 40, 80]);
        // frames drawn by `he4sph render` before the checkpoint, off the schedule, stay
        assert!(Every::new(0).kept_on_resume(50, 80));
        assert!(!Every::new(0).kept_on_resume(80, 80));
    }
}
