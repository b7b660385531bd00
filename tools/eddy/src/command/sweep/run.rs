//! `eddy sweep run`: a sweep's runs (or one shard of them) on this machine, in parallel,
//! resumable; each run's results are put in place with one rename, so an interruption leaves
//! only complete runs behind.

use std::collections::VecDeque;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context;
use eddy_stack::swap::SwapPlan;
use eddy_stack::{ControllerKind, MissionConfig};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use super::spec::{RunSpec, Sweep};
use super::summary;
use crate::command::mission::fly;
use crate::exit::Failure;
use crate::output;

/// Run a sweep file's runs on this machine, in parallel, resumably.
///
/// Flies the runs of FILE (all of them, or one shard) --jobs at a time, each into
/// --out/runs/<index>-<controller>-<axis values>/ (metrics.json, then done.json: its config
/// hash, status ok or failed, and the reason). A run whose folder already holds complete
/// results with the same config hash is skipped, so running the same command again after an
/// interruption (Ctrl-C, SIGTERM, a cluster's time limit) flies only the missing runs. A run
/// that diverges or errors is recorded as failed and the sweep goes on. At the end it writes
/// the summary of its runs (see `eddy sweep merge --help`): summary.csv, summary.json,
/// summary.md and the figures.
///
/// Sharding: --shard I/N flies the I-th of N contiguous chunks of the run list. Without it,
/// under a Slurm array job the shard is SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN + 1 of
/// SLURM_ARRAY_TASK_MAX − SLURM_ARRAY_TASK_MIN + 1 (or SLURM_ARRAY_TASK_COUNT), and in a
/// Kubernetes Indexed Job JOB_COMPLETION_INDEX + 1 of --shards N. Give each shard its own
/// --out and merge them with `eddy sweep merge`.
///
/// It exits with 0 when every run of its shard is complete, also if some failed (the summary
/// says which and why), with 3 when --out holds another sweep's runs, and with 130 when
/// interrupted (SIGINT, SIGTERM; a second one exits at once).
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = crate::exit::help())]
pub struct RunArgs {
    /// The sweep file (.toml)
    file: PathBuf,
    /// Output directory
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Runs flown at once, 1 … 1024 [default: SLURM_CPUS_PER_TASK under Slurm, else one per core]
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    jobs: Option<u32>,
    /// Fly only the I-th of N contiguous chunks of the run list (1 ≤ I ≤ N)
    #[arg(long, value_name = "I/N", conflicts_with = "shards")]
    shard: Option<Shard>,
    /// The number of shards of a Kubernetes Indexed Job (the shard is JOB_COMPLETION_INDEX + 1)
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    shards: Option<u32>,
    /// No progress bar, no line per run
    #[arg(long)]
    quiet: bool,
}

/// One of N contiguous chunks of the run list; `index` counts from 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (i, n) = s.split_once('/').ok_or_else(|| format!("`{s}`: expected I/N, e.g. 2/4"))?;
        let (i, n): (usize, usize) = (
            i.trim().parse().map_err(|_| format!("`{s}`: I is not a whole number"))?,
            n.trim().parse().map_err(|_| format!("`{s}`: N is not a whole number"))?,
        );
        if n == 0 || i == 0 || i > n {
            return Err(format!("`{s}`: need 1 ≤ I ≤ N"));
        }
        Ok(Self { index: i - 1, count: n })
    }
}

impl Shard {
    /// The index range of this shard's runs out of `total`.
    pub fn range(&self, total: usize) -> std::ops::Range<usize> {
        self.index * total / self.count..(self.index + 1) * total / self.count
    }
}

/// The shard to fly: the flag, else Slurm's array variables, else a Kubernetes Indexed Job's
/// index with `--shards`; `None` for the whole list. The text says where it came from.
pub fn resolve_shard(
    flag: Option<Shard>,
    shards: Option<u32>,
    env: impl Fn(&str) -> Option<String>,
) -> Result<Option<(Shard, String)>, String> {
    if let Some(s) = flag {
        return Ok(Some((s, "--shard".into())));
    }
    let number = |name: &str| -> Result<Option<usize>, String> {
        env(name).map(|v| v.trim().parse().map_err(|_| format!("{name}={v}: not a whole number"))).transpose()
    };
    if let Some(n) = shards {
        let i = number("JOB_COMPLETION_INDEX")?
            .ok_or("--shards is for a Kubernetes Indexed Job, but JOB_COMPLETION_INDEX is not set")?;
        if i >= n as usize {
            return Err(format!("JOB_COMPLETION_INDEX={i} is not below --shards {n}"));
        }
        return Ok(Some((Shard { index: i, count: n as usize }, "JOB_COMPLETION_INDEX".into())));
    }
    let Some(id) = number("SLURM_ARRAY_TASK_ID")? else { return Ok(None) };
    let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
    let count = match (number("SLURM_ARRAY_TASK_MAX")?, number("SLURM_ARRAY_TASK_COUNT")?) {
        (Some(max), _) if max >= min => max - min + 1,
        (_, Some(count)) => count,
        _ => return Err("SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_MAX nor _COUNT".into()),
    };
    if id < min || id - min >= count {
        return Err(format!(
            "SLURM_ARRAY_TASK_ID={id} is outside {min} … {} (an array with a step is not supported: use --shard)",
            min + count - 1
        ));
    }
    Ok(Some((Shard { index: id - min, count }, "SLURM_ARRAY_TASK_ID".into())))
}

/// `done.json`: written last, inside the run's folder before it is renamed into place.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Done {
    pub hash: String,
    /// `ok` or `failed`.
    pub status: String,
    pub reason: Option<String>,
    /// Wall time of the run (s); reporting only, never in the summary.
    pub wall_s: f64,
}

impl Done {
    /// The complete results of `run` in `runs_dir`, if they are there with its config hash.
    pub fn read(runs_dir: &Path, run: &RunSpec) -> Option<Done> {
        let dir = runs_dir.join(&run.name);
        let done: Done = serde_json::from_str(&std::fs::read_to_string(dir.join("done.json")).ok()?).ok()?;
        (done.hash == run.hash && (done.status != "ok" || dir.join("metrics.json").is_file())).then_some(done)
    }
}

/// Writes `runs.jsonl` into `out`, or checks that the one there is the same sweep's.
pub fn write_run_list(out: &Path, sweep_jsonl: &str) -> Result<(), Failure> {
    let path = out.join("runs.jsonl");
    match std::fs::read_to_string(&path) {
        Ok(text) if text == sweep_jsonl => Ok(()),
        Ok(_) => Err(Failure::output_dir(anyhow::anyhow!(
            "--out {}: holds another sweep's runs ({} differs); use another directory",
            out.display(),
            path.display()
        ))),
        Err(_) => {
            let tmp = out.join(format!(".runs.jsonl.{}", std::process::id()));
            std::fs::write(&tmp, sweep_jsonl).with_context(|| format!("cannot write {}", tmp.display()))?;
            std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))?;
            Ok(())
        }
    }
}

/// Flies one run; a divergence, an error or a panic is its failure.
fn fly_one(run: &RunSpec) -> Result<serde_json::Value, String> {
    let controller: ControllerKind = run.controller.parse()?;
    let config = MissionConfig::new(run.scenario.clone(), controller);
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        fly(config, &SwapPlan::default(), &ProgressBar::hidden())
    }));
    match outcome {
        Ok(Ok(log)) => serde_json::to_value(log.metrics_file()).map_err(|e| e.to_string()),
        Ok(Err(failure)) => Err(failure.to_string()),
        Err(panic) => Err(format!(
            "panicked: {}",
            panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("(no message)")
        )),
    }
}

/// Writes a run's results into a hidden folder and renames it into place.
fn commit(
    runs_dir: &Path,
    run: &RunSpec,
    outcome: &Result<serde_json::Value, String>,
    wall_s: f64,
) -> anyhow::Result<()> {
    let tmp = runs_dir.join(format!(".{}.tmp", run.name));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    if let Ok(metrics) = outcome {
        output::write_json(&tmp.join("metrics.json"), metrics)?;
    }
    let done = Done {
        hash: run.hash.clone(),
        status: if outcome.is_ok() { "ok" } else { "failed" }.into(),
        reason: outcome.as_ref().err().cloned(),
        wall_s,
    };
    output::write_json(&tmp.join("done.json"), &done)?;
    let dir = runs_dir.join(&run.name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("cannot replace {}", dir.display()))?;
    }
    std::fs::rename(&tmp, &dir).with_context(|| format!("cannot rename {} into place", tmp.display()))
}

/// The default --jobs: the CPUs Slurm gave the task, else the cores this process may use.
fn default_jobs() -> usize {
    std::env::var("SLURM_CPUS_PER_TASK")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let started = Instant::now();
    let sweep = Sweep::load(&args.file).map_err(|e| Failure::usage(anyhow::anyhow!(e)))?;
    let shard = resolve_shard(args.shard, args.shards, |k| std::env::var(k).ok())
        .map_err(|e| Failure::usage(anyhow::anyhow!(e)))?;
    let total = sweep.runs.len();
    let range = shard.as_ref().map_or(0..total, |(s, _)| s.range(total));
    let mine = &sweep.runs[range.clone()];
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("--out {}: cannot create the output directory", args.out.display()))
        .map_err(Failure::output_dir)?;
    write_run_list(&args.out, &sweep.runs_jsonl())?;
    let runs_dir = args.out.join("runs");
    std::fs::create_dir_all(&runs_dir).with_context(|| format!("cannot create {}", runs_dir.display()))?;
    for run in mine {
        let _ = std::fs::remove_dir_all(runs_dir.join(format!(".{}.tmp", run.name)));
    }
    let pending: VecDeque<&RunSpec> = mine.iter().filter(|r| Done::read(&runs_dir, r).is_none()).collect();
    let skipped = mine.len() - pending.len();
    let jobs = args.jobs.map_or_else(default_jobs, |n| n as usize).min(pending.len().max(1));
    let what = match &shard {
        Some((s, from)) => format!(
            "shard {}/{} ({from}): runs {}–{} of {total}",
            s.index + 1,
            s.count,
            range.start,
            range.end.saturating_sub(1)
        ),
        None => format!("{total} runs"),
    };
    eprintln!(
        "eddy sweep {}: {what}; {} to fly, {skipped} complete already; {jobs} at a time",
        sweep.name,
        pending.len()
    );

    let interrupted = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // A second signal exits at once.
        signal_hook::flag::register_conditional_shutdown(signal, 130, Arc::clone(&interrupted))
            .context("installing a signal handler")?;
        signal_hook::flag::register(signal, Arc::clone(&interrupted)).context("installing a signal handler")?;
    }
    let terminal = std::io::stderr().is_terminal() && !args.quiet;
    let bar = if terminal { ProgressBar::new(pending.len() as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} runs, {msg}, {elapsed} ({eta} left)")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(sweep.name.clone());
    bar.set_message("0 failed");
    bar.enable_steady_tick(Duration::from_secs(1));

    let to_fly = pending.len();
    let queue = Mutex::new(pending);
    // Held while a run's folder is put in place, so that an interruption never cuts that short.
    let commit_lock = Mutex::new(());
    let (tx, rx) = mpsc::channel::<(String, Result<(), String>, f64)>();
    let (mut ran, mut failed) = (0usize, 0usize);
    std::thread::scope(|s| -> Result<(), Failure> {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (queue, commit_lock, runs_dir, interrupted) = (&queue, &commit_lock, &runs_dir, &interrupted);
            s.spawn(move || loop {
                if interrupted.load(Ordering::SeqCst) {
                    break;
                }
                let Some(run) = queue.lock().expect("queue").pop_front() else { break };
                let t0 = Instant::now();
                let outcome = fly_one(run);
                let wall = t0.elapsed().as_secs_f64();
                let _guard = commit_lock.lock().expect("commit lock");
                if interrupted.load(Ordering::SeqCst) {
                    break;
                }
                let committed = commit(runs_dir, run, &outcome, wall).map_err(|e| format!("{e:#}"));
                let status = match (committed, outcome) {
                    (Err(e), _) => Err(format!("cannot write its results: {e}")),
                    (Ok(()), Err(e)) => Err(e),
                    (Ok(()), Ok(_)) => Ok(()),
                };
                if tx.send((run.name.clone(), status, wall)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        loop {
            match rx.recv_timeout(Duration::from_millis(100)) {
                Ok((name, status, wall)) => {
                    ran += 1;
                    bar.inc(1);
                    if let Err(reason) = &status {
                        failed += 1;
                        bar.set_message(format!("{failed} failed"));
                        bar.suspend(|| eprintln!("run {name} failed: {reason}"));
                    } else if !terminal && !args.quiet {
                        eprintln!("run {name}: ok, {wall:.1} s ({ran}/{to_fly})");
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                // Workers that saw the interruption stop before the queue is empty: that is
                // reported below, not taken for the end of the sweep.
                Err(mpsc::RecvTimeoutError::Disconnected) if !interrupted.load(Ordering::SeqCst) => break,
                Err(mpsc::RecvTimeoutError::Disconnected) => {}
            }
            if interrupted.load(Ordering::SeqCst) {
                let _guard = commit_lock.lock().expect("commit lock");
                // Runs in flight leave nothing behind: their folders appear only once complete.
                for run in mine {
                    let _ = std::fs::remove_dir_all(runs_dir.join(format!(".{}.tmp", run.name)));
                }
                bar.abandon();
                eprintln!(
                    "eddy sweep {}: interrupted: ran {ran} (failed {failed}), {} not flown; run the same \
                     command again to fly only those",
                    sweep.name,
                    to_fly - ran
                );
                println!("ran {ran}, skipped {skipped}, failed {failed}, not flown {}", to_fly - ran);
                std::process::exit(130);
            }
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    let counts = summary::write(&args.out, &sweep.name, mine)?;
    println!(
        "eddy sweep {}: {what}: ran {ran}, skipped {skipped} (complete already), failed {failed}; {} failed in all; \
         wall time {:.1} s; summary in {}",
        sweep.name,
        counts.failed,
        started.elapsed().as_secs_f64(),
        args.out.join("summary.md").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn shards_are_contiguous_and_cover_the_list() {
        for total in [0, 1, 7, 8, 288] {
            for count in 1..6 {
                let ranges: Vec<_> = (0..count).map(|index| Shard { index, count }.range(total)).collect();
                assert_eq!(ranges[0].start, 0);
                assert_eq!(ranges[count - 1].end, total);
                assert!(ranges.windows(2).all(|w| w[0].end == w[1].start));
            }
        }
        assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 1, count: 4 }));
        assert!("0/4".parse::<Shard>().is_err() && "5/4".parse::<Shard>().is_err() && "x".parse::<Shard>().is_err());
    }

    #[test]
    fn the_shard_comes_from_the_flag_slurm_or_kubernetes() {
        let slurm = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_MAX", "4")];
        let got = resolve_shard(None, None, env(&slurm)).unwrap().unwrap().0;
        assert_eq!(got, Shard { index: 2, count: 4 });
        let count_only = [("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_COUNT", "2")];
        assert_eq!(resolve_shard(None, None, env(&count_only)).unwrap().unwrap().0, Shard { index: 0, count: 2 });
        let flag = Shard { index: 0, count: 1 };
        assert_eq!(resolve_shard(Some(flag), None, env(&slurm)).unwrap().unwrap().0, flag);
        let k8s = [("JOB_COMPLETION_INDEX", "1")];
        assert_eq!(resolve_shard(None, Some(3), env(&k8s)).unwrap().unwrap().0, Shard { index: 1, count: 3 });
        assert!(resolve_shard(None, Some(3), env(&[])).is_err());
        assert!(resolve_shard(None, Some(1), env(&k8s)).is_err());
        assert_eq!(resolve_shard(None, None, env(&[])).unwrap(), None);
        let stepped = [("SLURM_ARRAY_TASK_ID", "7"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "4")];
        assert!(resolve_shard(None, None, env(&stepped)).is_err());
    }
}
