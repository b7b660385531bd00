//! `eddy compare --suite robust`: the paper's 9 missions under model mismatch, actuator
//! dynamics and the REMUS 100's sensors (issue 17), each condition a scenario-file fragment laid
//! over the built-in scenarios, set against the nominal runs flown alongside.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::anyhow;
use clap::ValueEnum as _;
use eddy_stack::{ControllerKind, MissionConfig, Scenario};
use serde::Serialize;

use super::tables::{self, Reference};
use super::{builtin, duration_flag, figures, fly_all, heading, refresh_results, CompareArgs};
use crate::exit::Failure;
use crate::output;
use crate::report::{MetricsFile, MissionLog};

/// A condition of `--conditions`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ConditionId {
    A,
    B,
    C,
    D,
    E,
}

/// One condition: its id (its folder under --out), its label in the figures, what it is, and
/// the scenario-file fragment laid over each scenario.
pub struct Condition {
    pub id: &'static str,
    pub label: &'static str,
    pub title: &'static str,
    pub overlay: &'static str,
}

/// The reference of every ratio: the scenarios as they are.
const NOMINAL: Condition = Condition {
    id: "nominal",
    label: "nominal",
    title: "the paper's missions as `eddy compare` flies them",
    overlay: "",
};

/// Issue 17's conditions (a)–(d), and (e) its white-noise levels. Under (b) and (c) Eq. (17)
/// prices the plant's own drag, so that energies compare across conditions.
const CONDITIONS: [Condition; 5] = [
    Condition {
        id: "a",
        label: "a: REMUS 100 sensors",
        title: "the REMUS 100 sensor suite",
        overlay: "[sensors]\nprofile = \"remus100\"\n",
    },
    Condition {
        id: "b",
        label: "b: plant × 1.2",
        title: "the plant's added mass, damping and lift × 1.2",
        overlay: "[plant]\nadded_mass = 1.2\ndamping = 1.2\nlift = 1.2\n[energy]\nx_uu = 1.944  # 1.2 × 1.62\n",
    },
    Condition {
        id: "c",
        label: "c: plant × 0.8",
        title: "the plant's added mass, damping and lift × 0.8",
        overlay: "[plant]\nadded_mass = 0.8\ndamping = 0.8\nlift = 0.8\n[energy]\nx_uu = 1.296  # 0.8 × 1.62\n",
    },
    Condition {
        id: "d",
        label: "d: thrust lag, fin delay",
        title: "a thrust lag of 1 s, the fins one control period late",
        overlay: "[actuators]\nthrust_tau_s = 1.0\nfin_delay_cycles = 1\n",
    },
    Condition {
        id: "e",
        label: "e: white noise",
        title: "white noise on every measured state: σ_η = (0.1 m × 3, 2 mrad × 3), σ_ν = (0.02 m/s × 3, 2 mrad/s × 3)",
        overlay: "[noise]\nsigma_eta = [0.1, 0.1, 0.1, 0.002, 0.002, 0.002]\nsigma_nu = [0.02, 0.02, 0.02, 0.002, 0.002, 0.002]\n",
    },
];

impl ConditionId {
    fn condition(self) -> &'static Condition {
        &CONDITIONS[self as usize]
    }
}

/// A run of the suite as `summary.json` lists it: its condition and its metrics, or why it
/// has none.
#[derive(Serialize)]
struct SuiteRun {
    condition: &'static str,
    #[serde(flatten)]
    result: RunResult,
}

#[derive(Serialize)]
#[serde(untagged)]
enum RunResult {
    Flown(Box<MetricsFile>),
    Failed { scenario: String, controller: String, completed: bool, error: String },
}

impl SuiteRun {
    fn metrics(&self) -> Option<&MetricsFile> {
        match &self.result {
            RunResult::Flown(m) => Some(m),
            RunResult::Failed { .. } => None,
        }
    }
}

/// The conditions flown: the nominal one, then those of `ids` (all when empty) in their order.
fn conditions(ids: &[ConditionId]) -> Vec<&'static Condition> {
    let mut picked: Vec<ConditionId> =
        if ids.is_empty() { ConditionId::value_variants().to_vec() } else { ids.to_vec() };
    picked.sort_by_key(|id| *id as usize);
    picked.dedup();
    std::iter::once(&NOMINAL).chain(picked.into_iter().map(ConditionId::condition)).collect()
}

/// The suite's scenarios, per condition the three built-in ones with its fragment laid over
/// them; a fragment the scenarios refuse is a usage error, before anything is created.
fn scenarios(conditions: &[&'static Condition], duration: Option<f64>) -> Result<Vec<Vec<Scenario>>, Failure> {
    conditions
        .iter()
        .map(|c| {
            Scenario::BUILTIN
                .iter()
                .map(|name| {
                    builtin(name, duration)?.overlaid(c.overlay).map_err(|e| {
                        Failure::usage(anyhow!("--conditions {}: {} does not apply here: {e}", c.id, c.title))
                    })
                })
                .collect()
        })
        .collect()
}

/// Every 4th cycle (5 Hz) of a run is kept for the condition's overlays, which hold the 9 runs
/// of a condition in memory at once.
const OVERLAY_STRIDE: usize = 4;

pub fn run(args: &CompareArgs) -> Result<(), Failure> {
    let started = std::time::Instant::now();
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("out/compare-robust"));
    let conditions = conditions(&args.conditions);
    let scenarios = scenarios(&conditions, args.duration)?;
    output::prepare_dir(&out, "summary.json", args.force)?;
    let (mut jobs, mut keys) = (Vec::new(), Vec::new());
    for (c, scenarios) in conditions.iter().zip(&scenarios) {
        for scenario in scenarios {
            for controller in ControllerKind::ALL {
                let dir = out.join(c.id).join(format!("{}-{controller}", scenario.name));
                output::prepare_dir(&dir, "timeseries.csv", args.force)?;
                jobs.push((MissionConfig::new(scenario.clone(), controller), dir));
                keys.push((c, scenario.name.clone(), controller));
            }
        }
    }
    let outcomes = fly_all(jobs, args.quiet);
    let (mut runs, mut logs) = (Vec::new(), Vec::new());
    for ((c, scenario, controller), outcome) in keys.into_iter().zip(outcomes) {
        let result = match outcome {
            Ok(mut log) => {
                let metrics = log.metrics_file();
                log.rows = log.rows.into_iter().step_by(OVERLAY_STRIDE).collect();
                logs.push((c.id, log));
                RunResult::Flown(Box::new(metrics))
            }
            Err(e) => {
                let controller = controller.to_string();
                RunResult::Failed { scenario, controller, completed: false, error: format!("{e}") }
            }
        };
        runs.push(SuiteRun { condition: c.id, result });
    }
    output::write_json(&out.join("summary.json"), &runs)?;
    let summary = summary(&conditions, &runs);
    std::fs::write(out.join("summary.md"), &summary).map_err(anyhow::Error::from)?;
    write_figures(&out, &conditions, &runs, &logs)?;
    print!("{summary}");
    if let Some(file) = &args.results {
        let ids: Vec<&str> = conditions.iter().skip(1).map(|c| c.id).collect();
        let command =
            format!("eddy compare --suite robust --conditions {}{}", ids.join(","), duration_flag(args.duration));
        refresh_results(file, "compare-robust", &heading(&command, started), &summary)?;
    }
    Ok(())
}

/// The run of `condition`, `scenario` and `controller`, if it was flown.
fn find<'a>(runs: &'a [SuiteRun], condition: &str, scenario: &str, c: ControllerKind) -> Option<&'a MetricsFile> {
    runs.iter()
        .filter(|r| r.condition == condition)
        .filter_map(SuiteRun::metrics)
        .find(|m| m.scenario == scenario && m.controller == c.name())
}

fn write_figures(
    out: &std::path::Path,
    conditions: &[&Condition],
    runs: &[SuiteRun],
    logs: &[(&str, MissionLog)],
) -> anyhow::Result<()> {
    let ids: Vec<&str> = conditions.iter().map(|c| c.id).collect();
    let labels: Vec<&str> = conditions.iter().map(|c| c.label).collect();
    figures::suite_bars(out, &labels, |k, scenario, c| find(runs, ids[k], scenario, c))?;
    for id in &ids {
        for scenario in Scenario::BUILTIN {
            let of: Vec<&MissionLog> =
                logs.iter().filter(|(c, l)| c == id && l.scenario == scenario).map(|(_, l)| l).collect();
            figures::overlay(&out.join(id), scenario, &of)?;
        }
    }
    Ok(())
}

/// `summary.md` of the suite: the overview of every run against the nominal one, then per
/// condition its fragment and the tables of the three scenarios.
fn summary(conditions: &[&Condition], runs: &[SuiteRun]) -> String {
    let mut md = String::from(
        "# eddy compare --suite robust: the paper's missions under model mismatch, actuator dynamics and sensors\n\n",
    );
    let first = runs.iter().find_map(SuiteRun::metrics);
    tables::energy_constants(&mut md, first, "Each condition is a scenario-file fragment laid over the three built-in scenarios; `nominal` is the scenarios as they are, the runs of `eddy compare`. × nominal is a run's cross-track RMSE over the nominal run's of the same scenario and controller.");
    overview(&mut md, conditions, runs);
    for c in conditions {
        let _ = writeln!(md, "## Condition {}: {}\n", c.id, c.title);
        if !c.overlay.is_empty() {
            let _ = writeln!(md, "```toml\n{}```\n", c.overlay);
        }
        for scenario in Scenario::BUILTIN {
            let _ = writeln!(md, "### {} — {scenario}\n", c.id);
            let of = |k| find(runs, c.id, scenario, k);
            if c.id == NOMINAL.id {
                tables::scenario_table(&mut md, of, &tables::paper_reference(scenario));
            } else {
                let m = |k| find(runs, NOMINAL.id, scenario, k);
                let row = |k| m(k).map(|m| (m.metrics.rmse_m, m.metrics.iae_ms, m.metrics.e_total_j));
                tables::scenario_table(&mut md, of, &Reference { name: "nominal", energy_digits: 3, row });
            }
            failures(&mut md, runs, c.id, scenario);
            md.push('\n');
        }
    }
    md
}

/// The table of every run's RMSE, its ratio to the nominal run's and its completion, and under
/// it per condition how many completed and the largest ratio.
fn overview(md: &mut String, conditions: &[&Condition], runs: &[SuiteRun]) {
    let _ = writeln!(md, "## Overview: cross-track RMSE (m), × nominal\n");
    let _ = writeln!(md, "| condition | scenario | FTESO-MPC | LESO-MPC | MPC |\n|---|---|---|---|---|");
    let mut verdicts = String::new();
    for c in conditions {
        let (mut complete, mut total, mut worst) = (0, 0, None::<(f64, &str, ControllerKind)>);
        for scenario in Scenario::BUILTIN {
            let mut line = format!("| {} | {scenario} |", c.id);
            for k in ControllerKind::ALL {
                total += 1;
                let Some(m) = find(runs, c.id, scenario, k) else {
                    line.push_str(" **failed** |");
                    continue;
                };
                complete += usize::from(m.completed);
                let _ = write!(line, " {:.2}", m.metrics.rmse_m);
                if let Some(n) = find(runs, NOMINAL.id, scenario, k).filter(|_| c.id != NOMINAL.id) {
                    let ratio = m.metrics.rmse_m / n.metrics.rmse_m;
                    let _ = write!(line, " ({ratio:.2}×)");
                    worst = Some(worst.filter(|w| w.0 >= ratio).unwrap_or((ratio, scenario, k)));
                }
                line.push_str(if m.completed { " |" } else { " **not completed** |" });
            }
            let _ = writeln!(md, "{line}");
        }
        let _ = write!(verdicts, "- {}: {complete} of {total} runs complete", c.id);
        if let Some((ratio, scenario, k)) = worst {
            let _ = write!(verdicts, "; largest RMSE {ratio:.2}× nominal ({scenario}, {})", k.name().to_uppercase());
        }
        verdicts.push_str(".\n");
    }
    let _ = writeln!(md, "\n{verdicts}");
}

/// The runs of a condition and scenario that were not flown to the end, with the reason.
fn failures(md: &mut String, runs: &[SuiteRun], condition: &str, scenario: &str) {
    for r in runs.iter().filter(|r| r.condition == condition) {
        if let RunResult::Failed { scenario: s, controller, error, .. } = &r.result {
            if s == scenario {
                let _ = writeln!(md, "\n{}: **failed**: {error}", controller.to_uppercase());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_conditions_are_the_nominal_one_then_those_asked_for_in_order() {
        let ids = |c: &[&Condition]| c.iter().map(|c| c.id).collect::<Vec<_>>();
        assert_eq!(ids(&conditions(&[])), ["nominal", "a", "b", "c", "d", "e"]);
        assert_eq!(ids(&conditions(&[ConditionId::D, ConditionId::B, ConditionId::D])), ["nominal", "b", "d"]);
    }

    #[test]
    fn the_fragments_set_the_plant_its_actuators_and_the_noise_alone() {
        let picked = conditions(&[ConditionId::B, ConditionId::C, ConditionId::D, ConditionId::E]);
        let s = scenarios(&picked, Some(60.0)).unwrap();
        assert_eq!(s.len(), 5);
        for (name, nominal) in Scenario::BUILTIN.iter().zip(&s[0]) {
            let builtin = Scenario { duration_s: 60.0, ..Scenario::builtin(name).unwrap() };
            assert_eq!(nominal, &builtin);
        }
        let (b, c, d) = (&s[1][0], &s[2][1], &s[3][2]);
        assert_eq!((b.plant.added_mass, b.plant.damping, b.plant.lift, b.energy.x_uu), (1.2, 1.2, 1.2, 1.944));
        assert_eq!((c.plant.added_mass, c.plant.damping, c.plant.lift, c.energy.x_uu), (0.8, 0.8, 0.8, 1.296));
        assert!((c.energy.x_uu - 0.8 * s[0][1].energy.x_uu).abs() < 1e-12);
        assert_eq!((d.actuators.thrust_tau_s, d.actuators.fin_delay_cycles), (1.0, 1));
        let e = &s[4][2];
        assert_eq!(
            (e.noise.sigma_eta, e.noise.sigma_nu[0], e.noise.sigma_nu[5]),
            ([0.1, 0.1, 0.1, 0.002, 0.002, 0.002], 0.02, 0.002)
        );
        assert_eq!(b.noise, s[0][0].noise, "the noise is (e)'s alone");
        for scenario in [b, c, d, e] {
            assert_eq!((&scenario.mpc, &scenario.observer), (&s[0][0].mpc, &s[0][0].observer));
        }
    }

    #[test]
    fn a_fragment_the_scenarios_refuse_is_a_usage_error() {
        static BAD: Condition =
            Condition { id: "x", label: "x", title: "a lift of zero", overlay: "[plant]\nlift = 0\n" };
        let e = scenarios(&[&NOMINAL, &BAD], None).unwrap_err();
        assert_eq!(e.code, eddy_runtime::exit::USAGE);
        let e = e.to_string();
        assert!(e.starts_with("--conditions x: a lift of zero does not apply here: plant.lift = 0.0"), "{e}");
        assert!(e.ends_with("must be greater than 0, at most 5"), "{e}");
    }
}
