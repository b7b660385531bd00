//! `eddy sweep merge`: the union of shard outputs, and its summary.

use std::path::{Path, PathBuf};

use anyhow::Context;

use super::run::{write_run_list, Done};
use super::spec::{RunSpec, Sweep};
use super::summary;
use crate::exit::Failure;

/// Merge the outputs of a sweep's shards into one, and summarize it.
///
/// Reads each DIR written by `eddy sweep run` (all of the same sweep: the same runs.jsonl),
/// copies every complete run into --out/runs/ (a run present in several directories with the
/// same config hash is counted once; the same run with different results is a conflict, an
/// error), and writes the summary of the whole sweep, byte for byte what the unsharded
/// `eddy sweep run` writes:
///   summary.csv    one row per run in index order: index, run folder, controller, each
///                  axis's value, status (ok, failed) and reason, the metrics of metrics.json
///                  (completion, mission time, RMSE, IAE, max cross-track, depth RMSE, energy,
///                  SQP iterations, MPC failures, the flight quality on straight legs
///                  steady.*) with floats to 6 decimals, and the config hash; no wall times
///   summary.json   the same rows with metrics.json's full values (its wall-clock solve_ms
///                  left out), and the indices of the runs missing
///   summary.md     counts, per controller statistics, the spread over a seed axis, the failed
///                  and missing runs
///   polar-rmse.png, polar-energy.png, polar-completion.png   with a current direction axis:
///                  the metric against the direction, one curve per speed, one panel per
///                  controller (means over the other axes)
///   spread.png     with a seed axis: the CDF of RMSE, max cross-track, energy and mission
///                  time, one line per controller
/// --out may be one of the DIRs. Runs still missing are listed (exit code 0).
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = crate::exit::help())]
pub struct MergeArgs {
    /// Output directories of `eddy sweep run` (shards of one sweep)
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// Where the merged sweep and its summary go
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// A run's files without their wall-clock figures, to compare two copies of it.
fn results(dir: &Path) -> anyhow::Result<(Option<serde_json::Value>, serde_json::Value)> {
    let read = |name: &str| -> anyhow::Result<Option<serde_json::Value>> {
        match std::fs::read_to_string(dir.join(name)) {
            Ok(text) => Ok(Some(serde_json::from_str(&text).with_context(|| format!("{}/{name}", dir.display()))?)),
            Err(_) => Ok(None),
        }
    };
    let mut metrics = read("metrics.json")?;
    if let Some(m) = metrics.as_mut().and_then(|m| m.as_object_mut()) {
        m.remove("solve_ms");
    }
    let mut done = read("done.json")?.unwrap_or_default();
    if let Some(d) = done.as_object_mut() {
        d.remove("wall_s");
    }
    Ok((metrics, done))
}

/// Copies a run's folder into `runs_dir` under a hidden name, then renames it into place.
fn copy_run(from: &Path, runs_dir: &Path, run: &RunSpec) -> anyhow::Result<()> {
    let tmp = runs_dir.join(format!(".{}.tmp", run.name));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        if entry.file_type()?.is_file() {
            std::fs::copy(entry.path(), tmp.join(entry.file_name()))
                .with_context(|| format!("cannot copy {}", entry.path().display()))?;
        }
    }
    let dest = runs_dir.join(&run.name);
    if dest.exists() {
        std::fs::remove_dir_all(&dest)?;
    }
    std::fs::rename(&tmp, &dest).with_context(|| format!("cannot rename {} into place", tmp.display()))
}

pub fn run(args: &MergeArgs) -> Result<(), Failure> {
    let mut list: Option<(String, PathBuf)> = None;
    for dir in &args.dirs {
        let path = dir.join("runs.jsonl");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            Failure::usage(anyhow::anyhow!("{}: not a sweep's output ({}: {e})", dir.display(), path.display()))
        })?;
        match &list {
            None => list = Some((text, dir.clone())),
            Some((first, first_dir)) if *first != text => {
                return Err(Failure::usage(anyhow::anyhow!(
                    "{} and {} hold different sweeps (their runs.jsonl differ)",
                    first_dir.display(),
                    dir.display()
                )))
            }
            Some(_) => {}
        }
    }
    let (text, _) = list.expect("clap requires one DIR at least");
    let runs = Sweep::from_jsonl(&text).map_err(|e| Failure::usage(anyhow::anyhow!("runs.jsonl: {e}")))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("--out {}: cannot create it", args.out.display()))
        .map_err(Failure::output_dir)?;
    write_run_list(&args.out, &text)?;
    let runs_dir = args.out.join("runs");
    std::fs::create_dir_all(&runs_dir).with_context(|| format!("cannot create {}", runs_dir.display()))?;
    let (mut merged, mut duplicates) = (0usize, 0usize);
    for run in &runs {
        let mut chosen: Option<(PathBuf, _)> = None;
        for dir in &args.dirs {
            let src_runs = dir.join("runs");
            if Done::read(&src_runs, run).is_none() {
                continue;
            }
            let src = src_runs.join(&run.name);
            let got = results(&src)?;
            match &chosen {
                None => chosen = Some((src, got)),
                Some((first, theirs)) => {
                    if *theirs != got {
                        return Err(anyhow::anyhow!(
                            "run {} conflicts: {} and {} hold different results for the same config hash {}",
                            run.name,
                            first.display(),
                            src.display(),
                            run.hash
                        )
                        .into());
                    }
                    duplicates += 1;
                }
            }
        }
        if let Some((src, _)) = chosen {
            merged += 1;
            let same = std::fs::canonicalize(&src).ok() == std::fs::canonicalize(runs_dir.join(&run.name)).ok();
            if !same {
                copy_run(&src, &runs_dir, run)?;
            }
        }
    }
    let name = runs.first().map_or_else(String::new, |r| r.sweep.clone());
    let counts = summary::write(&args.out, &name, &runs)?;
    println!(
        "eddy sweep merge {name}: {merged} of {} runs from {} directories ({duplicates} duplicates counted once); \
         {} failed, {} missing; summary in {}",
        runs.len(),
        args.dirs.len(),
        counts.failed,
        counts.missing,
        args.out.join("summary.md").display()
    );
    Ok(())
}
