//! The events of a flight, for `/eddy/events`: failsafe and fallback periods, observer
//! generations taking charge (restarts and swaps), swaps announced and abandoned, MPC cold
//! starts, process restarts. Each is a `foxglove.Log` message, so Foxglove's Log panel lists
//! them; `kind`, `cycle` and `t` are eddy's own fields beside Foxglove's.

use eddy_shared_types::{Command, Estimate};
use eddy_stack::swap::SwapEvent;
use eddy_stack::TelemetryRow;
use serde::Serialize;
use serde_json::json;

/// Telemetry flag of a period flown without a fresh command (the simulator's failsafe).
const FLAG_FAILSAFE: u32 = 1;
/// Telemetry flag of a period whose command was computed without an observer.
const FLAG_FALLBACK: u32 = 2;

/// What happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    FailsafeBegin,
    FailsafeEnd,
    FallbackBegin,
    FallbackEnd,
    /// An observer generation is in charge from this cycle (after a restart or a swap).
    Generation,
    SwapAnnounced,
    SwapAbandoned,
    ColdStart,
    /// A process of the stack died and was restarted (or is down).
    Restart,
}

impl EventKind {
    /// foxglove.Log's level: 2 info, 3 warning, 4 error.
    fn level(self) -> u8 {
        match self {
            Self::FailsafeBegin | Self::FallbackBegin | Self::ColdStart | Self::SwapAbandoned => 3,
            Self::Restart => 4,
            _ => 2,
        }
    }
}

/// One event of cycle `cycle` at simulated time `t`.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    pub cycle: u64,
    pub t: f64,
    pub kind: EventKind,
    pub message: String,
}

impl Event {
    /// The `foxglove.Log` message, its timestamp the simulated time.
    pub fn encode(&self) -> Vec<u8> {
        let ns = (self.t.max(0.0) * 1e9).round() as u64;
        let message = json!({
            "timestamp": { "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 },
            "level": self.kind.level(),
            "message": self.message,
            "name": "eddy",
            "file": "",
            "line": 0,
            "kind": self.kind,
            "cycle": self.cycle,
            "t": self.t,
        });
        serde_json::to_vec(&message).expect("an event is plain data")
    }

    /// The schema of [`Event::encode`]: Foxglove's `foxglove.Log` with eddy's fields.
    pub fn schema() -> Vec<u8> {
        let schema = json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "foxglove.Log",
            "description": "an event of the flight: failsafe and fallback periods, observer generations, swaps, MPC cold starts, restarts",
            "type": "object",
            "properties": {
                "timestamp": {
                    "type": "object",
                    "description": "simulated time",
                    "properties": { "sec": { "type": "integer", "minimum": 0 }, "nsec": { "type": "integer", "minimum": 0 } }
                },
                "level": { "type": "integer", "description": "2 info, 3 warning, 4 error" },
                "message": { "type": "string" },
                "name": { "type": "string" },
                "file": { "type": "string" },
                "line": { "type": "integer", "minimum": 0 },
                "kind": { "type": "string", "description": "failsafe-begin, failsafe-end, fallback-begin, fallback-end, generation, swap-announced, swap-abandoned, cold-start, restart" },
                "cycle": { "type": "integer", "minimum": 0 },
                "t": { "type": "number", "description": "simulated time (s)" }
            },
            "required": ["timestamp", "level", "message", "name", "file", "line", "kind", "cycle", "t"]
        });
        serde_json::to_vec_pretty(&schema).expect("a schema is plain data")
    }
}

/// Finds the events in the flight's rows, commands and estimates.
#[derive(Default)]
pub struct Events {
    /// The flags and generation of the last row, with its cycle and time.
    last: Option<(u64, f64, u32, u32)>,
    failsafe_since: Option<u64>,
    fallback_since: Option<u64>,
}

impl Events {
    /// The periods the row of cycle `cycle` begins or ends, and a new generation in charge.
    pub fn row(&mut self, cycle: u64, row: &TelemetryRow, out: &mut Vec<Event>) {
        let t = row.t;
        let event = |kind, message: String| Event { cycle, t, kind, message };
        if let Some((_, _, _, generation)) = self.last.filter(|l| l.3 != row.generation && row.generation > 0) {
            let message = format!("observer generation {} in charge (was {generation})", row.generation);
            out.push(event(EventKind::Generation, message));
        }
        let kinds = [
            (FLAG_FAILSAFE, &mut self.failsafe_since, EventKind::FailsafeBegin, EventKind::FailsafeEnd, "failsafe"),
            (FLAG_FALLBACK, &mut self.fallback_since, EventKind::FallbackBegin, EventKind::FallbackEnd, "fallback"),
        ];
        for (flag, since, begin, end, name) in kinds {
            match (row.flags & flag != 0, *since) {
                (true, None) => {
                    *since = Some(cycle);
                    let what = if flag == FLAG_FAILSAFE { "no command in time" } else { "no estimate" };
                    out.push(event(begin, format!("{name} from cycle {cycle}: {what}")));
                }
                (false, Some(from)) => {
                    *since = None;
                    out.push(event(end, format!("{name} ended after {} cycles", cycle - from)));
                }
                _ => {}
            }
        }
        self.last = Some((cycle, t, row.flags, row.generation));
    }

    /// An MPC cold start.
    pub fn command(&mut self, c: &Command, out: &mut Vec<Event>) {
        if c.flags & Command::COLD_START != 0 {
            let (cycle, t) = (c.header.seq, c.header.sim_time_s);
            let message = format!("MPC cold start at cycle {cycle}: its QP from the shifted plan failed");
            out.push(Event { cycle, t, kind: EventKind::ColdStart, message });
        }
    }

    /// A swap's announcement or its abandonment.
    pub fn estimate(&mut self, e: &Estimate, out: &mut Vec<Event>) {
        let (seq, t, g) = (e.header.seq, e.header.sim_time_s, e.header.generation);
        if e.flags & Estimate::TAKEOVER != 0 {
            let message = format!("observer generation {g} (kind {}) in shadow, takes over at cycle {seq}", e.kind);
            out.push(Event { cycle: seq, t, kind: EventKind::SwapAnnounced, message });
        } else if e.flags & Estimate::ABANDON != 0 {
            let message = format!("observer generation {g} abandoned its swap at cycle {seq}");
            out.push(Event { cycle: seq, t, kind: EventKind::SwapAbandoned, message });
        }
    }

    /// An in-process mission's swap that was abandoned (one that took over shows as a new
    /// generation in the rows).
    pub fn swap(&mut self, swap: &SwapEvent, ts: f64, out: &mut Vec<Event>) {
        if let SwapEvent::Abandoned { seq, kind, why } = swap {
            let message = format!("swap to {kind} abandoned: {why}");
            out.push(Event { cycle: *seq, t: *seq as f64 * ts, kind: EventKind::SwapAbandoned, message });
        }
    }

    /// Closes the periods still open at the last row.
    pub fn finish(&mut self, out: &mut Vec<Event>) {
        let Some((cycle, t, ..)) = self.last else { return };
        let open = [
            (self.failsafe_since.take(), EventKind::FailsafeEnd, "failsafe"),
            (self.fallback_since.take(), EventKind::FallbackEnd, "fallback"),
        ];
        for (since, kind, name) in open {
            if let Some(from) = since {
                let message = format!("{name} lasted to the end, {} cycles", cycle + 1 - from);
                out.push(Event { cycle, t, kind, message });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periods_and_generations_are_found() {
        let mut events = Events::default();
        let mut out = Vec::new();
        for (k, flags, generation) in [(0, 0, 1), (1, 1, 1), (2, 1, 1), (3, 0, 2), (4, 2, 2)] {
            let row = TelemetryRow { t: k as f64 * 0.05, flags, generation, ..TelemetryRow::default() };
            events.row(k, &row, &mut out);
        }
        events.finish(&mut out);
        let kinds: Vec<(u64, EventKind)> = out.iter().map(|e| (e.cycle, e.kind)).collect();
        use EventKind::*;
        assert_eq!(
            kinds,
            [(1, FailsafeBegin), (3, Generation), (3, FailsafeEnd), (4, FallbackBegin), (4, FallbackEnd)]
        );
        assert_eq!(out[2].message, "failsafe ended after 2 cycles");
        let log: serde_json::Value = serde_json::from_slice(&out[0].encode()).unwrap();
        assert_eq!((log["level"].as_u64(), log["timestamp"]["nsec"].as_u64()), (Some(3), Some(50_000_000)));
    }
}
