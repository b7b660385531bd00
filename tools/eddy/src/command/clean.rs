use crate::exit::{self, Failure};
use crate::supervisor::registry::{self, Liveness};

/// Remove what dead runs left behind: shared memory, iceoryx2 files, registry entries.
///
/// A run whose processes were all killed (even by SIGKILL) cannot remove its own shared
/// memory (/dev/shm/eddy_<run>_*), iceoryx2 files (/tmp/iceoryx2/eddy/<run>/) and registry
/// entry (/tmp/eddy/runs/<run>/). This finds every run with such files, whatever its name,
/// and removes those of the runs with nothing alive: no supervisor answering on the control
/// socket and no live iceoryx2 node. A live run is never touched. `eddy up` does the same
/// before it starts. Prints one line per run: live (supervised), live (no supervisor), or
/// removed (with --dry-run: dead, would be removed).
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, after_long_help = exit::help())]
pub struct CleanArgs {
    /// Say what would be removed, remove nothing
    #[arg(long)]
    dry_run: bool,
}

pub fn run(args: &CleanArgs) -> Result<(), Failure> {
    let runs = registry::reclaim(!args.dry_run)?;
    if runs.is_empty() {
        println!("no eddy run has files on this machine");
    }
    for r in &runs {
        println!("{:<22} {}", r.run.as_str(), describe(r.state, args.dry_run));
    }
    Ok(())
}

/// One run's line in `eddy clean` and `eddy status --all`.
pub fn describe(state: Liveness, dry_run: bool) -> &'static str {
    match (state, dry_run) {
        (Liveness::Supervised, _) => "live (supervised)",
        (Liveness::Unsupervised, _) => "live (no supervisor; its iceoryx2 nodes are alive)",
        (Liveness::Dead, true) => "dead: would be removed",
        (Liveness::Dead, false) => "dead: removed",
    }
}
