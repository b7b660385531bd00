//! `eddy sweep`: envelope and Monte Carlo studies from a sweep file, on one machine or sharded
//! over a cluster's array job.

mod merge;
mod plots;
mod run;
mod spec;
mod summary;

/// The stable hash of a run's configuration, as a sweep's summary and `latency.json` record it.
pub use spec::config_hash;

use std::path::PathBuf;

use crate::exit::{self, Failure};

/// Envelope and Monte Carlo studies: a sweep file's runs, in parallel, sharded for a cluster.
///
/// A sweep file (TOML) names a base scenario, the controllers and axes; the product of the
/// axes and the controllers is the run list, in a fixed order (the axes in the file's order,
/// the last one fastest, the controllers fastest of all):
///
///   name = "envelope"
///   scenario = "current30"          # a built-in name, or a scenario file (relative to this one)
///   controllers = ["fteso-mpc", "leso-mpc", "mpc"]
///   duration_s = 3000               # optional: overrides the scenario's time limit
///   [axes]
///   current_direction_deg = { from = 0, to = 345, step = 15 }   # or a list
///   current_speed_m_s = [0.5, 1.0, 1.5, 2.0]
///   seed = { from = 1, to = 10 }    # the sensor noise's seed (step 1 unless given)
///   "controller.omega0" = [1.0, 2.0]   # any scenario key by its dotted path
///
/// `current_direction_deg` and `current_speed_m_s` set a constant current (one alone keeps
/// the base scenario's other value), `seed` sets noise.seed; any other key is a scenario
/// file's, dotted. An unknown key, an empty axis, or a value of the wrong type or out of range
/// is an error that names it (exit code 2), and nothing runs.
///
///   eddy sweep list FILE                    the run list (runs.jsonl) on stdout
///   eddy sweep run FILE --out DIR [--jobs N] [--shard I/N | --shards N]
///   eddy sweep merge DIR... --out DIR
///
/// On a Slurm cluster: deploy/slurm/sweep.sbatch; on Kubernetes: deploy/k8s/sweep-job.yaml.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct SweepArgs {
    #[command(subcommand)]
    command: SweepCommand,
}

#[derive(Debug, clap::Subcommand)]
enum SweepCommand {
    List(ListArgs),
    Run(run::RunArgs),
    Merge(merge::MergeArgs),
}

/// Print a sweep file's run list (the runs.jsonl `eddy sweep run` writes): one JSON object
/// per run with its index, folder name, controller, axis values, config hash and full
/// scenario.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
struct ListArgs {
    /// The sweep file (.toml)
    file: PathBuf,
}

pub fn run(args: &SweepArgs) -> Result<(), Failure> {
    match &args.command {
        SweepCommand::List(a) => {
            let sweep = spec::Sweep::load(&a.file).map_err(|e| Failure::usage(anyhow::anyhow!(e)))?;
            print!("{}", sweep.runs_jsonl());
            Ok(())
        }
        SweepCommand::Run(a) => run::run(a),
        SweepCommand::Merge(a) => merge::run(a),
    }
}
