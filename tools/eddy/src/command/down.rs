use std::time::{Duration, Instant};

use anyhow::anyhow;

use crate::exit::{self, Failure};
use crate::supervisor::control::{self, Request};
use crate::supervisor::registry;

/// How long `down` waits for the supervisor to finish (the figures take a moment).
const PATIENCE: Duration = Duration::from_secs(60);

/// Stop a running stack, as Ctrl-C in its terminal would.
///
/// Tells the supervisor (`eddy up`) of a live run to stop: it stops the simulator first (which
/// flushes its files), then the others, writes the results and exits. Returns once it has.
/// Without --run it stops the only live run; with several live it lists them and fails.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct DownArgs {
    /// The run to stop [default: the only live one]
    #[arg(long, value_name = "NAME")]
    run: Option<String>,
}

pub fn run(args: &DownArgs) -> Result<(), Failure> {
    let run = registry::pick(args.run.as_deref())?;
    control::request(&run, Request::Down).map_err(Failure::run_name)?;
    let until = Instant::now() + PATIENCE;
    while registry::is_live(&run) {
        if Instant::now() > until {
            return Err(anyhow!("run {run} was told to stop but is still up after {} s", PATIENCE.as_secs()).into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    println!("run {run} is down");
    Ok(())
}
