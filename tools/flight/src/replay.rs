//! One stage of the stack flown again on a recorded flight (`eddy replay`): the recorded
//! inputs of the observer (the measurements) or of the MPC (the measurements with the estimate
//! each command was computed from) fed to that stage in one process, in the recorded order,
//! under the recorded sequence numbers, simulated times and generations. Its outputs are
//! compared with the recorded ones field by field, to the bit; the stage stamps and the MPC's
//! solve time are wall-clock and not compared.
//!
//! Where the recorded observer's generation changes (a restart or a swap) the replay resumes a
//! new observer of that generation from the recorded estimate of the cycle before, as the stack
//! did. A command flagged as computed without the observer gets the MPC's fallback estimate
//! (the measured state with d̂ = 0). An MPC process restarted during the flight started cold,
//! which a replay in one process does not: its commands differ from the restart on.

use std::collections::BTreeMap;

use eddy_shared_types::{Command, Estimate, Measurement};
use eddy_stack::stage::controller::measured_state;
use eddy_stack::stage::ObserverStage;
use eddy_stack::MissionConfig;

use crate::reader::Flight;

/// The stage replayed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Service {
    Observer,
    Mpc,
}

impl Service {
    pub fn name(self) -> &'static str {
        match self {
            Self::Observer => "observer",
            Self::Mpc => "mpc",
        }
    }
}

/// The first output that differs from the recorded one.
#[derive(Clone, Debug, PartialEq)]
pub struct Difference {
    pub seq: u64,
    pub t: f64,
    pub field: String,
    pub recorded: f64,
    pub replayed: f64,
}

/// What the replay made of the flight.
#[derive(Debug, Default)]
pub struct Replay {
    /// Outputs compared with a recorded one.
    pub compared: u64,
    /// Outputs equal to the recorded ones in every compared field.
    pub identical: u64,
    pub first_difference: Option<Difference>,
    /// Cycles whose recorded input or output is missing (not replayed, or not compared).
    pub missing: u64,
    /// Cycles where a new observer generation was resumed from the recorded estimate.
    pub resumed: Vec<u64>,
    /// The replayed observer's estimates (an observer replay).
    pub estimates: Vec<Estimate>,
    /// The replayed MPC's commands (an MPC replay).
    pub commands: Vec<Command>,
    /// Per compared cycle: seq, simulated time, the recorded and the replayed output values
    /// ([`Replay::columns`]).
    pub rows: Vec<(u64, f64, Vec<f64>, Vec<f64>)>,
    /// The names of the values in `rows`.
    pub columns: Vec<&'static str>,
}

impl Replay {
    /// Whether every recorded output was replayed and equal to the bit.
    pub fn bit_identical(&self) -> bool {
        self.compared > 0 && self.identical == self.compared && self.missing == 0
    }

    fn compare(&mut self, seq: u64, t: f64, recorded: &[(String, f64)], replayed: &[(String, f64)]) {
        self.compared += 1;
        let differs = recorded.iter().zip(replayed).find(|(a, b)| a.1.to_bits() != b.1.to_bits());
        match differs {
            None => self.identical += 1,
            Some((a, b)) => {
                if self.first_difference.is_none() {
                    self.first_difference =
                        Some(Difference { seq, t, field: a.0.clone(), recorded: a.1, replayed: b.1 });
                }
            }
        }
    }
}

/// Fields compared, as (name, value): header, then the payload; integers as f64 (exact).
fn header_fields(seq: u64, t: f64, generation: u32) -> Vec<(String, f64)> {
    vec![("seq".into(), seq as f64), ("sim_time_s".into(), t), ("generation".into(), f64::from(generation))]
}

fn array(out: &mut Vec<(String, f64)>, name: &str, values: &[f64]) {
    out.extend(values.iter().enumerate().map(|(i, v)| (format!("{name}[{i}]"), *v)));
}

fn estimate_fields(e: &Estimate) -> Vec<(String, f64)> {
    let mut f = header_fields(e.header.seq, e.header.sim_time_s, e.header.generation);
    f.push(("kind".into(), f64::from(e.kind)));
    f.push(("flags".into(), f64::from(e.flags)));
    array(&mut f, "z1", &e.z1);
    array(&mut f, "z2", &e.z2);
    array(&mut f, "z3", &e.z3);
    array(&mut f, "d_hat", &e.d_hat);
    f.push(("rejected_inputs".into(), e.rejected_inputs as f64));
    f
}

fn command_fields(c: &Command) -> Vec<(String, f64)> {
    let mut f = header_fields(c.header.seq, c.header.sim_time_s, c.header.generation);
    array(&mut f, "u_c", &c.u_c);
    f.push(("status".into(), f64::from(c.status)));
    f.push(("flags".into(), f64::from(c.flags)));
    f.push(("sqp_iterations".into(), f64::from(c.sqp_iterations)));
    array(&mut f, "q_v", &c.q_v);
    array(&mut f, "r_weight", &c.r_weight);
    array(&mut f, "d_hat_used", &c.d_hat_used);
    f
}

/// The recorded measurements by cycle (the first of a cycle, should one be there twice).
fn measurements(flight: &Flight) -> BTreeMap<u64, Measurement> {
    let mut by_seq = BTreeMap::new();
    for m in &flight.measurements {
        by_seq.entry(m.header.seq).or_insert(*m);
    }
    by_seq
}

/// The recorded estimates in charge, by cycle and generation.
fn estimates_in_charge(flight: &Flight) -> BTreeMap<(u64, u32), Estimate> {
    let mut by_seq = BTreeMap::new();
    for e in flight.estimates.iter().filter(|e| e.in_charge()) {
        by_seq.entry((e.header.seq, e.header.generation)).or_insert(*e);
    }
    by_seq
}

/// The observer flown again on the recorded measurements with `config`'s observer.
pub fn observer(flight: &Flight, config: &MissionConfig) -> Result<Replay, String> {
    let mut recorded: BTreeMap<u64, Estimate> = BTreeMap::new();
    for ((seq, _), e) in estimates_in_charge(flight) {
        recorded.insert(seq, e); // the newest generation of a cycle: the one the MPC used
    }
    let first = recorded.values().next().ok_or("the recording has no estimate in charge")?;
    let mut stage = config.observer_stage(first.header.generation).map_err(|e| e.to_string())?;
    let mut replay = Replay { columns: D_HAT.to_vec(), ..Replay::default() };
    let mut before: Option<(Estimate, Measurement)> = None;
    for (seq, m) in measurements(flight) {
        let rec = recorded.get(&seq);
        if let Some(r) = rec.filter(|r| r.header.generation != stage.generation()) {
            if let Some((e, at)) = &before {
                stage = ObserverStage::resume(config.observer.clone(), r.header.generation, e, at)
                    .map_err(|e| e.to_string())?;
                replay.resumed.push(seq);
            }
        }
        let out = stage.process(&m);
        match rec {
            Some(r) => {
                replay.compare(seq, m.header.sim_time_s, &estimate_fields(r), &estimate_fields(&out));
                replay.rows.push((seq, m.header.sim_time_s, r.d_hat.to_vec(), out.d_hat.to_vec()));
                before = Some((*r, m));
            }
            None => replay.missing += 1,
        }
        replay.estimates.push(out);
    }
    Ok(replay)
}

const D_HAT: [&str; 6] = ["d_hat_1", "d_hat_2", "d_hat_3", "d_hat_4", "d_hat_5", "d_hat_6"];
const U_C: [&str; 3] = ["cmd_thrust", "cmd_delta_s", "cmd_delta_r"];

/// The MPC flown again with `config`'s controller on the recorded measurement and estimate of
/// every recorded command.
pub fn mpc(flight: &Flight, config: &MissionConfig) -> Result<Replay, String> {
    let measurements = measurements(flight);
    let estimates = estimates_in_charge(flight);
    let mut stage = config.controller_stage().map_err(|e| e.to_string())?;
    let mut replay = Replay { columns: U_C.to_vec(), ..Replay::default() };
    let mut seen = std::collections::BTreeSet::new();
    for c in flight.commands.iter().filter(|c| seen.insert(c.header.seq)) {
        let (seq, generation) = (c.header.seq, c.header.generation);
        let fallback = c.flags & Command::FALLBACK_NO_OBSERVER != 0;
        let Some(m) = measurements.get(&seq) else {
            replay.missing += 1;
            continue;
        };
        let e = if fallback { Some(measured_state(m, generation)) } else { estimates.get(&(seq, generation)).copied() };
        let Some(e) = e else {
            replay.missing += 1;
            continue;
        };
        let mut out = stage.process(m, &e).command;
        if fallback {
            out.flags |= Command::FALLBACK_NO_OBSERVER;
        }
        replay.compare(seq, m.header.sim_time_s, &command_fields(c), &command_fields(&out));
        replay.rows.push((seq, m.header.sim_time_s, c.u_c.to_vec(), out.u_c.to_vec()));
        replay.commands.push(out);
    }
    if replay.compared == 0 {
        return Err("the recording has no command with its inputs".into());
    }
    Ok(replay)
}

#[cfg(test)]
mod tests {
    use super::*;
    use eddy_stack::{ControllerKind, Mission, Scenario};

    /// A short in-process mission's samples, as a recording holds them.
    fn flown(steps: u64) -> (Flight, MissionConfig) {
        let mut scenario = Scenario::builtin("vortex").unwrap();
        scenario.duration_s = steps as f64 * 0.05;
        let config = MissionConfig::new(scenario, ControllerKind::FtesoMpc);
        let mut mission = Mission::new(config.clone()).unwrap();
        let mut flight = Flight::default();
        while let Some(record) = mission.step() {
            flight.measurements.push(record.measurement);
            flight.estimates.push(record.estimate);
            flight.commands.push(record.command);
        }
        (flight, config)
    }

    #[test]
    fn a_replay_on_the_recorded_settings_is_bit_identical_and_a_changed_input_is_found() {
        let (mut flight, config) = flown(60);
        assert_eq!(flight.commands.len(), 60);
        for replay in [observer(&flight, &config).unwrap(), mpc(&flight, &config).unwrap()] {
            assert!(replay.bit_identical(), "{:?}", replay.first_difference);
            assert_eq!(replay.compared, 60);
        }
        flight.estimates[40].d_hat[1] += 1e-9;
        let observer = observer(&flight, &config).unwrap();
        let d = observer.first_difference.expect("the changed estimate differs from the replayed one");
        assert_eq!((d.seq, d.field.as_str()), (40, "d_hat[1]"));
        let mpc = mpc(&flight, &config).unwrap();
        let d = mpc.first_difference.expect("the MPC was fed the changed estimate");
        assert_eq!(d.seq, 40);
        assert_eq!(mpc.identical, 40);
    }

    #[test]
    fn a_changed_weight_changes_the_commands() {
        let (flight, config) = flown(40);
        let mut scenario = config.scenario.clone();
        scenario.mpc.weights.r0 = [300.0; 3];
        let changed = MissionConfig::new(scenario, config.controller);
        let replay = mpc(&flight, &changed).unwrap();
        assert!(!replay.bit_identical());
        assert_eq!(replay.rows.len(), 40);
        assert!(replay.rows.iter().any(|(_, _, a, b)| a != b));
    }
}
