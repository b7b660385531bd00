use std::fmt::Write as _;

use anyhow::Context;

use crate::exit::{self, Failure};
use crate::supervisor::control::{self, Request, Status};
use crate::supervisor::registry;

/// Show a running stack: processes with pids and restarts, cycle count, mode, observer swaps.
///
/// Asks the supervisor (`eddy up`) of a live run over its control socket,
/// /tmp/eddy/runs/<run>/control.sock. Without --run it asks the only live run; with several
/// live it lists them and fails. Entries of supervisors that died are removed on the way.
/// With --all it lists every run with files on this machine instead, live or dead (the
/// dead ones are what `eddy clean` removes).
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct StatusArgs {
    /// The run to ask [default: the only live one]
    #[arg(long, value_name = "NAME")]
    run: Option<String>,
    /// Print the supervisor's JSON reply as it is
    #[arg(long)]
    json: bool,
    /// List every run with files on this machine, live and stale
    #[arg(long, conflicts_with_all = ["run", "json"])]
    all: bool,
}

pub fn run(args: &StatusArgs) -> Result<(), Failure> {
    if args.all {
        for r in registry::reclaim(false)? {
            println!("{:<22} {}", r.run.as_str(), crate::command::clean::describe(r.state, true));
        }
        return Ok(());
    }
    let run = registry::pick(args.run.as_deref())?;
    let reply = control::request(&run, Request::Status).map_err(Failure::run_name)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&reply).context("printing the reply")?);
    } else {
        let status: Status = serde_json::from_value(reply).context("reading the reply")?;
        print!("{}", render(&status));
    }
    Ok(())
}

fn render(s: &Status) -> String {
    let cycle = s.cycle.map_or_else(|| "-".to_owned(), |c| c.to_string());
    let mut text = format!(
        "run {}: {} / {}, {}; cycle {cycle} of {}; up {:.1} s; supervisor pid {}; results in {}\n",
        s.run, s.scenario, s.controller, s.mode, s.cycles_max, s.elapsed_s, s.supervisor_pid, s.out
    );
    let _ = writeln!(text, "  {:<10} {:>8} {:>8}  state", "process", "pid", "restarts");
    for p in &s.processes {
        let pid = p.pid.map_or_else(|| "-".to_owned(), |p| p.to_string());
        let generation = p.generation.map(|g| format!(" (generation {g})")).unwrap_or_default();
        let _ = writeln!(text, "  {:<10} {pid:>8} {:>8}  {}{generation}", p.role, p.restarts, p.state);
    }
    for (i, swap) in s.swaps.iter().enumerate() {
        let _ = writeln!(text, "  swap {i} to {}: {}; {}", swap.kind, swap.state, swap.detail);
    }
    text
}
