//! `flight.mcap` rebuilt from an older run's `timeseries.csv` (`eddy export --mcap`): every
//! row on `/eddy/telemetry` as it stands, its events on `/eddy/events`, and the four samples
//! of its cycle rebuilt from the row's columns. A row has the true pose and velocity, the
//! actuators, d̂, the weights and the command, but no stage stamps, no ESO states z₁ … z₃ and
//! no ν_r: those fields are 0 in the rebuilt samples, and the file's `export` metadata record
//! says so. Log and publish times are both the simulated time.

use eddy_shared_types::{Command, Cycle, Estimate, Header, Measurement};
use eddy_stack::TelemetryRow;

use crate::events::{Event, Events};
use crate::writer::Entry;

/// Telemetry flag of a period flown without a fresh command (the simulator's failsafe).
const FLAG_FAILSAFE: u32 = 1;
/// Telemetry flag of a period whose command was computed without an observer.
const FLAG_FALLBACK: u32 = 2;

/// What the `export` metadata record says of the rebuilt samples.
pub const NOTE: &str = "rebuilt from timeseries.csv: measurement eta, nu and actuators are the row's true state; \
     estimate d_hat and generation, command u_c, status, SQP iterations, weights and d_hat_used are the row's; \
     stage stamps, z1..z3, nu_r and solve_ns are 0";

/// The entries of row `k` (its samples, the row, its events), each with its log time (ns).
pub struct Rows {
    events: Events,
    found: Vec<Event>,
}

impl Default for Rows {
    fn default() -> Self {
        Self::new()
    }
}

impl Rows {
    pub fn new() -> Self {
        Self { events: Events::default(), found: Vec::new() }
    }

    /// Row `k` (`line` is its text in the file) as entries with their log times.
    pub fn row(&mut self, k: u64, row: &TelemetryRow, line: &str) -> Vec<(Entry, u64)> {
        let ns = (row.t.max(0.0) * 1e9).round() as u64;
        let mut entries: Vec<Entry> = samples(k, row).into();
        entries.push(Entry::Telemetry { t: row.t, line: line.to_owned() });
        self.events.row(k, row, &mut self.found);
        entries.extend(self.found.drain(..).map(Entry::Event));
        entries.into_iter().map(|e| (e, ns)).collect()
    }

    /// The events still open at the end (a failsafe period that never ended).
    pub fn finish(mut self, t: f64) -> Vec<(Entry, u64)> {
        self.events.finish(&mut self.found);
        let ns = (t.max(0.0) * 1e9).round() as u64;
        self.found.drain(..).map(|e| (Entry::Event(e), ns)).collect()
    }
}

/// The measurement, estimate, command and cycle record of row `k`, as far as the row tells.
pub fn samples(k: u64, row: &TelemetryRow) -> [Entry; 4] {
    let header = Header { seq: k, sim_time_s: row.t, generation: row.generation, ..Header::default() };
    let measurement = Measurement {
        header: Header { generation: 0, ..header },
        eta: row.eta,
        nu: row.nu,
        actuators: [row.thrust, row.delta_s, row.delta_r],
        flags: if row.flags & FLAG_FAILSAFE != 0 { Measurement::FAILSAFE } else { 0 },
        ..Measurement::default()
    };
    let estimate = Estimate { header, d_hat: row.d_hat, ..Estimate::default() };
    let command = Command {
        header,
        u_c: row.command,
        status: row.mpc_status,
        flags: if row.flags & FLAG_FALLBACK != 0 { Command::FALLBACK_NO_OBSERVER } else { 0 },
        sqp_iterations: row.sqp_iterations,
        q_v: row.q_v,
        r_weight: row.r_weight,
        d_hat_used: row.d_hat,
        ..Command::default()
    };
    let cycle = Cycle { header, flags: 0, reserved: 0 };
    [Entry::Measurement(measurement), Entry::Estimate(estimate), Entry::Command(command), Entry::Cycle(cycle)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_gives_its_samples_and_a_failsafe_row_its_events() {
        let mut row = TelemetryRow { t: 1.5, generation: 2, flags: FLAG_FAILSAFE, ..TelemetryRow::default() };
        row.command = [10.0, 0.1, -0.2];
        row.d_hat[3] = 0.25;
        let mut rows = Rows::new();
        let entries = rows.row(30, &row, "line");
        let Entry::Command(c) = &entries[2].0 else { panic!("the third entry is the command") };
        assert_eq!((c.header.seq, c.header.generation, c.u_c, c.d_hat_used[3]), (30, 2, row.command, 0.25));
        let Entry::Measurement(m) = &entries[0].0 else { panic!("the first entry is the measurement") };
        assert_eq!(m.flags, Measurement::FAILSAFE);
        assert!(entries.iter().all(|(_, ns)| *ns == 1_500_000_000));
        assert!(entries.iter().any(|(e, _)| matches!(e, Entry::Event(_))), "the failsafe period begins");
        assert!(!rows.finish(2.0).is_empty(), "and is closed at the end");
    }
}
