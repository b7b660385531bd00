//! `eddy compare`: the paper's comparison (3 scenarios × 3 controllers), and the robustness
//! suite that flies it again under each of a list of conditions.

mod figures;
mod robust;
mod tables;

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::Context as _;
use eddy_stack::swap::SwapPlan;
use eddy_stack::{ControllerKind, MissionConfig, Scenario};
use indicatif::MultiProgress;

use crate::command::latency::GIT_COMMIT;
use crate::command::mission::{fly, progress_bar};
use crate::exit::{self, Failure};
use crate::output;
use crate::report::{MetricsFile, MissionLog};
use robust::ConditionId;

/// Run the paper's comparison: 3 scenarios × 3 controllers, in parallel; or, with --suite
/// robust, the same 9 missions under each condition of --conditions.
///
/// Flies current30, current120 and vortex with fteso-mpc, leso-mpc and mpc (9 missions, as
/// many at once as there are cores), each into --out/<scenario>-<controller>/ with the files
/// of `eddy mission`, then writes:
///   summary.md    Tables 3–5 in the paper's layout, our numbers beside the paper's, with
///                 the η_prop and k_s used, and under each table whether FTESO beats LESO
///                 and whether each observer beats the observer-less MPC, and the flight
///                 quality on straight legs (heading, pitch, fin and thrust spread, fin rate
///                 and reversals)
///   summary.json  the 9 metrics.json objects
///   <scenario>-track.png, <scenario>-cross_track.png, <scenario>-steadiness.png (rudder
///                 and yaw rate)   the three controllers overlaid
///
/// --suite robust flies the 9 missions nominal and under each condition, a scenario-file
/// fragment laid over each scenario (the fragments are in summary.md and in
/// docs/results.md):
///   a  the REMUS 100 sensor suite, [sensors] profile = "remus100"
///   b  the plant's added mass, damping and lift × 1.2 ([plant]; Eq. 17 with its drag)
///   c  the same × 0.8
///   d  a thrust lag of 1 s and the fins one control period late ([actuators])
///   e  white noise on every measured state ([noise]: σ_η 0.1 m, 2 mrad; σ_ν 0.02 m/s,
///      2 mrad/s)
/// into --out/<condition>/<scenario>-<controller>/ (default out/compare-robust), then
/// summary.md (an overview of every run's RMSE against the nominal run's, then per condition
/// the tables above with the nominal runs beside them), summary.json (every run's metrics
/// with its `condition`), the bars robust-rmse.png, robust-energy.png,
/// robust-heading_sd.png and robust-rudder_sd.png (per scenario, condition and controller)
/// and each condition's overlays in its folder. A run that diverges is reported and the
/// suite goes on.
///
/// With --results FILE it also replaces the section of FILE between the lines
/// `<!-- compare:begin -->` and `<!-- compare:end -->` (`compare-robust:` for the robust
/// suite; docs/results.md) with summary.md, headed by the git revision eddy was built from
/// and the command.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct CompareArgs {
    /// Output directory [default: out/compare, out/compare-robust with --suite robust]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Mission time limit (s) for every run, overriding the scenarios'; > 0
    #[arg(long, value_name = "S", value_parser = crate::parse::positive("s"))]
    duration: Option<f64>,
    /// Overwrite results already in --out
    #[arg(long)]
    force: bool,
    /// No progress bars
    #[arg(long)]
    quiet: bool,
    /// Also refresh the compare section of this Markdown file (docs/results.md)
    #[arg(long, value_name = "FILE")]
    results: Option<PathBuf>,
    /// paper: the 9 missions; robust: the 9 nominal and under each of --conditions
    #[arg(long, value_enum, default_value_t = Suite::Paper)]
    suite: Suite,
    /// With --suite robust, the conditions flown, comma-separated [default: a,b,c,d,e]
    #[arg(long, value_enum, value_delimiter = ',', value_name = "LIST")]
    conditions: Vec<ConditionId>,
}

/// Which runs `eddy compare` flies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Suite {
    Paper,
    Robust,
}

pub fn run(args: &CompareArgs) -> Result<(), Failure> {
    match args.suite {
        Suite::Paper if !args.conditions.is_empty() => {
            Err(Failure::usage(anyhow::anyhow!("--conditions: only with --suite robust")))
        }
        Suite::Paper => run_paper(args),
        Suite::Robust => robust::run(args),
    }
}

fn run_paper(args: &CompareArgs) -> Result<(), Failure> {
    let started = std::time::Instant::now();
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("out/compare"));
    output::prepare_dir(&out, "summary.json", args.force)?;
    let mut jobs = Vec::new();
    for name in Scenario::BUILTIN {
        let scenario = builtin(name, args.duration)?;
        for controller in ControllerKind::ALL {
            let dir = out.join(format!("{name}-{controller}"));
            output::prepare_dir(&dir, "timeseries.csv", args.force)?;
            jobs.push((MissionConfig::new(scenario.clone(), controller), dir));
        }
    }
    let logs = fly_all(jobs, args.quiet).into_iter().collect::<Result<Vec<_>, _>>()?;
    let metrics: Vec<MetricsFile> = logs.iter().map(MissionLog::metrics_file).collect();
    output::write_json(&out.join("summary.json"), &serde_json::to_value(&metrics).map_err(anyhow::Error::from)?)?;
    let summary = tables::paper(&metrics);
    std::fs::write(out.join("summary.md"), &summary).map_err(anyhow::Error::from)?;
    for name in Scenario::BUILTIN {
        let runs: Vec<&MissionLog> = logs.iter().filter(|l| l.scenario == name).collect();
        figures::overlay(&out, name, &runs)?;
    }
    print!("{summary}");
    if let Some(file) = &args.results {
        let command = format!("eddy compare{}", duration_flag(args.duration));
        refresh_results(file, "compare", &heading(&command, started), &summary)?;
    }
    Ok(())
}

/// The built-in scenario `name`, its time limit overridden by `duration`.
fn builtin(name: &str, duration: Option<f64>) -> Result<Scenario, Failure> {
    let mut scenario = Scenario::builtin(name).map_err(|e| Failure::usage(e.into()))?;
    if let Some(d) = duration {
        scenario.duration_s = d;
    }
    Ok(scenario)
}

fn duration_flag(duration: Option<f64>) -> String {
    duration.map_or(String::new(), |d| format!(" --duration {d}"))
}

/// The line that heads a refreshed results section: the revision, the command, the wall time.
fn heading(command: &str, started: std::time::Instant) -> String {
    format!(
        "Measured at {} with `{command}` ({:.0} s wall on {} cores).",
        &GIT_COMMIT[..GIT_COMMIT.len().min(7)],
        started.elapsed().as_secs_f64(),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
    )
}

/// Replaces the lines between `<!-- {marker}:begin -->` and `<!-- {marker}:end -->` of the
/// Markdown file with `heading` and the summary (its title dropped, its headings one level
/// down).
fn refresh_results(file: &Path, marker: &str, heading: &str, summary: &str) -> anyhow::Result<()> {
    let (begin_line, end_line) = (format!("<!-- {marker}:begin -->"), format!("<!-- {marker}:end -->"));
    let text = std::fs::read_to_string(file).with_context(|| format!("--results {}", file.display()))?;
    let section = |marker: &str| text.lines().position(|l| l == marker);
    let (Some(begin), Some(end)) = (section(&begin_line), section(&end_line)) else {
        anyhow::bail!("--results {}: no `{begin_line}` … `{end_line}` section", file.display());
    };
    anyhow::ensure!(begin < end, "--results {}: `{end_line}` before `{begin_line}`", file.display());
    let lines: Vec<&str> = text.lines().collect();
    let mut out: Vec<String> = lines[..=begin].iter().map(|l| l.to_string()).collect();
    out.extend(["".to_owned(), heading.to_owned()]);
    let deeper = |l: &str| l.starts_with("## ") || l.starts_with("### ");
    out.extend(summary.lines().skip(1).map(|l| if deeper(l) { format!("#{l}") } else { l.to_owned() }));
    out.extend(lines[end..].iter().map(|l| l.to_string()));
    std::fs::write(file, out.join("\n") + "\n").with_context(|| format!("--results {}", file.display()))
}

/// Flies every job on a pool of one worker per core; results come back in job order.
fn fly_all(jobs: Vec<(MissionConfig, PathBuf)>, quiet: bool) -> Vec<Result<MissionLog, Failure>> {
    let bars = MultiProgress::new();
    let queue = Mutex::new(jobs.into_iter().enumerate().collect::<Vec<_>>());
    let results = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let Some((i, (config, dir))) = queue.lock().expect("queue").pop() else { break };
                let label = format!("{} {}", config.scenario.name, config.controller);
                let bar = bars.add(progress_bar(&label, quiet));
                let outcome = fly(config, &SwapPlan::default(), &bar)
                    .and_then(|log| log.write(&dir).map(|()| log).map_err(Failure::from));
                results.lock().expect("results").push((i, outcome));
            });
        }
    });
    let mut results = results.into_inner().expect("results");
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_results_section_is_replaced_and_the_rest_kept() {
        let dir = std::env::temp_dir().join(format!("eddy-results-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("results.md");
        let (begin, end) = ("<!-- compare:begin -->", "<!-- compare:end -->");
        std::fs::write(&file, format!("# R\n\nbefore\n{begin}\nold table\n{end}\nafter\n")).unwrap();
        refresh_results(&file, "compare", "Measured at abc.", "# title\n\n## Table 3\n### b\n| a |\n").unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        let want = format!("# R\n\nbefore\n{begin}\n\nMeasured at abc.\n\n### Table 3\n#### b\n| a |\n{end}\nafter\n");
        assert_eq!(text, want);
        assert!(refresh_results(&file, "compare-robust", "h", "s").is_err());
        std::fs::write(&file, "no markers\n").unwrap();
        assert!(refresh_results(&file, "compare", "h", "s").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
