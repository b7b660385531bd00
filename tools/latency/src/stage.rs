//! The stages of a control cycle, each the span between two of the header's stamps.

use eddy_shared_types::StageStamps;
use serde::{Deserialize, Serialize};

/// One measured stretch of the pipeline. The order is the pipeline's, and the report's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Measurement published → observer received it.
    SimToObserver,
    /// Observer received the measurement → published the estimate.
    ObserverCompute,
    /// Estimate published → the MPC had both inputs of the cycle.
    ObserverToMpc,
    /// MPC had both inputs → published the command.
    MpcCompute,
    /// Command published → simulator received it.
    MpcToSim,
    /// The full cycle: measurement published → command received by the simulator.
    Cycle,
}

impl Stage {
    pub const ALL: [Stage; 6] = [
        Stage::SimToObserver,
        Stage::ObserverCompute,
        Stage::ObserverToMpc,
        Stage::MpcCompute,
        Stage::MpcToSim,
        Stage::Cycle,
    ];

    /// The name used in `latency.json` and in `latency-<name>.hgrm`.
    pub fn name(self) -> &'static str {
        match self {
            Stage::SimToObserver => "sim_to_observer",
            Stage::ObserverCompute => "observer_compute",
            Stage::ObserverToMpc => "observer_to_mpc",
            Stage::MpcCompute => "mpc_compute",
            Stage::MpcToSim => "mpc_to_sim",
            Stage::Cycle => "cycle",
        }
    }

    /// The stamps this stage starts and ends at.
    fn ends(self, s: &StageStamps) -> (u64, u64) {
        match self {
            Stage::SimToObserver => (s.measurement_published_ns, s.observer_received_ns),
            Stage::ObserverCompute => (s.observer_received_ns, s.estimate_published_ns),
            Stage::ObserverToMpc => (s.estimate_published_ns, s.mpc_received_ns),
            Stage::MpcCompute => (s.mpc_received_ns, s.command_published_ns),
            Stage::MpcToSim => (s.command_published_ns, s.command_received_ns),
            Stage::Cycle => (s.measurement_published_ns, s.command_received_ns),
        }
    }

    /// How long the cycle of `stamps` spent in this stage (ns), or `None` if it did not pass
    /// it: either stamp is 0 (e.g. no observer, or no command in time), or they run backwards.
    pub fn span(self, stamps: &StageStamps) -> Option<u64> {
        match self.ends(stamps) {
            (0, _) | (_, 0) => None,
            (from, to) => to.checked_sub(from),
        }
    }
}

/// How far the cycle of `stamps` got: from the measurement's publication to the latest stamp
/// of a stage it passed (ns), and the stage that took longest on the way (a single stage, not
/// the full cycle, unless no single one was passed). `None` if it passed no stage.
pub fn reach(stamps: &StageStamps) -> Option<(u64, Stage)> {
    let passed: Vec<(u64, Stage)> = Stage::ALL.iter().filter_map(|&s| Some((s.span(stamps)?, s))).collect();
    let end = passed.iter().map(|&(_, s)| s.ends(stamps).1).max()?;
    let single = passed.iter().filter(|&&(_, s)| s != Stage::Cycle);
    let longest = single.max_by_key(|&&(ns, _)| ns).map_or(Stage::Cycle, |&(_, s)| s);
    Some((end.checked_sub(stamps.measurement_published_ns)?, longest))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stamps(ns: [u64; 6]) -> StageStamps {
        StageStamps {
            measurement_published_ns: ns[0],
            observer_received_ns: ns[1],
            estimate_published_ns: ns[2],
            mpc_received_ns: ns[3],
            command_published_ns: ns[4],
            command_received_ns: ns[5],
        }
    }

    #[test]
    fn spans_are_differences_of_their_stamps() {
        let s = stamps([1_000, 1_010, 1_110, 1_130, 2_130, 2_150]);
        let spans = Stage::ALL.map(|stage| stage.span(&s));
        assert_eq!(spans, [Some(10), Some(100), Some(20), Some(1_000), Some(20), Some(1_150)]);
        assert_eq!(reach(&s), Some((1_150, Stage::MpcCompute)));
    }

    #[test]
    fn unpassed_stages_have_no_span() {
        // Fallback without observer, and the command never arrived.
        let s = stamps([1_000, 0, 0, 1_020, 5_020, 0]);
        let spans = Stage::ALL.map(|stage| stage.span(&s));
        assert_eq!(spans, [None, None, None, Some(4_000), None, None]);
        assert_eq!(reach(&s), Some((4_020, Stage::MpcCompute)));
        assert_eq!(reach(&stamps([1_000, 0, 0, 0, 0, 0])), None);
        assert_eq!(reach(&stamps([1_000, 0, 0, 0, 0, 3_000])), Some((2_000, Stage::Cycle)));
        assert_eq!(Stage::MpcToSim.span(&stamps([0, 0, 0, 0, 9, 5])), None);
    }

    #[test]
    fn names_match_serde() {
        for stage in Stage::ALL {
            let json = serde_json::to_string(&stage).unwrap();
            assert_eq!(json, format!("\"{}\"", stage.name()));
        }
    }
}
