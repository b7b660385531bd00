//! The progress line of `eddy up` on a terminal: simulated time against the limit, cycles per
//! second and the time left, from the cycles the supervisor counts. Hidden when stderr is not
//! a terminal or with --quiet, so logs and pipes get nothing extra.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::Plan;

/// Redraws per second at most (indicatif's own limit on a terminal).
const REFRESH_HZ: u8 = 4;

pub struct Progress {
    bar: ProgressBar,
    ts: f64,
    limit_s: f64,
}

impl Progress {
    pub fn new(plan: &Plan) -> Self {
        let cycles = plan.mission.max_steps();
        let bar = if plan.progress {
            let bar = ProgressBar::with_draw_target(Some(cycles), ProgressDrawTarget::stderr_with_hz(REFRESH_HZ));
            bar.set_style(
                ProgressStyle::with_template("{prefix} [{bar:30}] sim {msg}, {per_sec:.0}, {eta} left")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            bar.set_prefix(format!("{} {}", plan.run, plan.mode.name()));
            bar
        } else {
            ProgressBar::hidden()
        };
        Self { bar, ts: plan.mission.plant.ts, limit_s: cycles as f64 * plan.mission.plant.ts }
    }

    /// The newest measurement's cycle (none before the first).
    pub fn update(&self, cycle: Option<u64>) {
        if self.bar.is_hidden() {
            return;
        }
        let done = cycle.map_or(0, |c| c + 1);
        if done != self.bar.position() {
            self.bar.set_position(done);
            self.bar.set_message(format!("{:.1} / {:.0} s", done as f64 * self.ts, self.limit_s));
        }
    }

    /// Clears the line before the run's own output.
    pub fn finish(self) {
        self.bar.finish_and_clear();
    }
}
