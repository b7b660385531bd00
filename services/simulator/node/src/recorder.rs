//! The stack's recorder: every period into `timeseries.csv` (flushed as it goes, so a killed run
//! leaves a readable file), the wall-clock figures into `timing.csv`, and `run.json` at the end.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use eddy_runtime::service::Screen;
use eddy_runtime::{ClockMode, Fault};
use eddy_shared_types::{Command, MpcStatus};
use eddy_stack::telemetry::{self, TelemetryRow};
use eddy_stack::MetricsSummary;
use serde::Serialize;

/// Rows between flushes of the telemetry files in lockstep; in realtime every row is flushed
/// (one write per 50 ms), so a SIGKILLed simulator loses no flown period.
const FLUSH_EVERY: u64 = 20;

/// What a stack run reports at its end, beside the metrics.
#[derive(Serialize, Clone, Debug, Default)]
pub struct RunSummary {
    pub completed: bool,
    pub steps: u64,
    pub mode: &'static str,
    /// Periods flown without a fresh command (failsafe).
    pub failsafe_cycles: u64,
    /// Realtime cycles whose command missed its deadline.
    pub missed_deadlines: u64,
    /// Commands computed without an observer (fallback).
    pub fallback_cycles: u64,
    /// Commands rejected as invalid (NaN, out of range, foreign layout).
    pub rejected_commands: u64,
    /// Commands of a cycle other than the current one (late or repeated).
    pub stale_commands: u64,
    /// Cycles the MPC reported as failed (it then sent its shifted previous plan).
    pub mpc_failures: u64,
    /// Cycles the MPC started again from holding the actuators ([`Command::COLD_START`]).
    pub mpc_cold_starts: u64,
    pub metrics: MetricsSummary,
}

pub struct Recorder {
    dir: PathBuf,
    timeseries: BufWriter<File>,
    timing: BufWriter<File>,
    mode: ClockMode,
    counts: RunSummary,
    /// The commands' screen; its floor is the cycle before the one flown.
    commands: Screen,
    /// Usable commands of a cycle not flown yet (counted as stale).
    early: u64,
    rows: u64,
}

fn create(path: &Path) -> Result<BufWriter<File>, Fault> {
    File::create(path).map(BufWriter::new).map_err(|e| Fault::Output(format!("{}: {e}", path.display())))
}

fn io(e: std::io::Error) -> Fault {
    Fault::Output(e.to_string())
}

impl Recorder {
    pub fn create(dir: &Path, mode: ClockMode) -> Result<Self, Fault> {
        fs::create_dir_all(dir).map_err(|e| Fault::Output(format!("{}: {e}", dir.display())))?;
        let mut timeseries = create(&dir.join("timeseries.csv"))?;
        writeln!(timeseries, "{}", telemetry::header()).map_err(io)?;
        let mut timing = create(&dir.join("timing.csv"))?;
        writeln!(timing, "step,solve_us,cycle_us").map_err(io)?;
        let (counts, commands) = (RunSummary::default(), Screen::clock_owner());
        Ok(Self { dir: dir.to_owned(), timeseries, timing, mode, counts, commands, early: 0, rows: 0 })
    }

    /// Sorts an arriving command: the valid one of cycle `k` goes to `found`, the rest is
    /// counted (invalid: rejected; another cycle's: stale).
    pub fn screen(&mut self, c: &Command, k: u64, found: &mut Option<Command>) {
        if let Some(before) = k.checked_sub(1) {
            self.commands.done(before);
        }
        if !self.commands.pass(c) {
            return;
        }
        if c.header.seq == k {
            *found = Some(*c);
        } else {
            self.early += 1;
        }
    }

    /// Records one period; `received` is the command of the cycle, if it came in time;
    /// `missed` whether its record says it missed its deadline (`Cycle::missed`).
    pub fn record(&mut self, row: &TelemetryRow, received: Option<&Command>, missed: bool) -> Result<(), Fault> {
        let mut line = String::with_capacity(1024);
        row.write(&mut line);
        writeln!(self.timeseries, "{line}").map_err(io)?;
        if let Some(c) = received {
            let s = &c.header.stamps;
            let cycle_us = s.command_received_ns.saturating_sub(s.measurement_published_ns) as f64 / 1e3;
            writeln!(self.timing, "{},{},{}", c.header.seq, c.solve_ns as f64 / 1e3, cycle_us).map_err(io)?;
            self.counts.fallback_cycles += u64::from(c.flags & Command::FALLBACK_NO_OBSERVER != 0);
            self.counts.mpc_failures += u64::from(c.status == MpcStatus::Failed as u32);
            self.counts.mpc_cold_starts += u64::from(c.flags & Command::COLD_START != 0);
        }
        self.counts.missed_deadlines += u64::from(missed);
        self.rows += 1;
        if self.mode == ClockMode::Realtime || self.rows.is_multiple_of(FLUSH_EVERY) {
            self.flush()?;
        }
        Ok(())
    }

    pub fn summary(&self) -> RunSummary {
        RunSummary {
            rejected_commands: self.commands.invalid,
            stale_commands: self.commands.old + self.commands.ahead + self.early,
            ..self.counts.clone()
        }
    }

    fn flush(&mut self) -> Result<(), Fault> {
        self.timeseries.flush().map_err(io)?;
        self.timing.flush().map_err(io)
    }

    /// Flushes the telemetry and writes `run.json`.
    pub fn finish(mut self, summary: &RunSummary) -> Result<(), Fault> {
        self.flush()?;
        let text = serde_json::to_string_pretty(summary).map_err(|e| Fault::Output(e.to_string()))?;
        fs::write(self.dir.join("run.json"), text + "\n").map_err(io)
    }
}

impl Drop for Recorder {
    /// A run stopped by a fault or a signal still leaves complete rows on disk.
    fn drop(&mut self) {
        let _ = self.flush();
    }
}
