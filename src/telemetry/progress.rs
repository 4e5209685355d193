//! Progress bar with step, simulated time, ETA and particle-steps/s; silent when stderr is not a
//! terminal or with `--quiet`.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Progress of a run towards its end time.
pub struct Progress {
    bar: ProgressBar,
    end_time: f64,
    /// Where the step runs, e.g. "gpu: NAME (Vulkan, DiscreteGpu)"; empty on the CPU.
    label: String,
}

const TICKS: u64 = 10_000;

impl Progress {
    pub fn new(end_time: f64, quiet: bool, label: String) -> Self {
        let target = if quiet {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        let bar = ProgressBar::with_draw_target(Some(TICKS), target);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {percent:>3}% ETA {eta} | {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Progress {
            bar,
            end_time,
            label,
        }
    }

    pub fn update(&self, step: u64, time: f64, particle_steps_per_s: f64) {
        let frac = (time / self.end_time).clamp(0.0, 1.0);
        self.bar.set_position((frac * TICKS as f64) as u64);
        let at = if self.label.is_empty() {
            String::new()
        } else {
            format!("  [{}]", self.label)
        };
        self.bar.set_message(format!(
            "step {step}  t = {time:.4} s  {particle_steps_per_s:.3e} particle-steps/s{at}"
        ));
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
