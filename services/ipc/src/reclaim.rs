//! Finding the runs that left files behind, and telling a dead run from a live one.
//!
//! A run whose processes were all killed (SIGKILL of the whole process group, a power cut of
//! the process tree) cannot remove its own shared memory: the segments stay in RAM until
//! someone deletes them. Every run's files carry its name ([`crate::run`]), so the runs on
//! this machine are the names found in `/dev/shm/eddy_<run>_*` and `<iceoryx2 root>/eddy/`.
//! A run is live while any of its iceoryx2 nodes is: iceoryx2 tells a node whose process
//! died from a live one (its node monitor), and a node whose state it cannot read counts as
//! live, so nothing is ever pulled from under a running process.

use std::collections::BTreeSet;
use std::fs;

use iceoryx2::node::{Node, NodeState};
use iceoryx2::prelude::{ipc, CallbackProgression};

use crate::error::iceoryx;
use crate::run::{runs_root, SHM_DIR};
use crate::transport::config;
use crate::{IpcError, RunName};

/// The names of the runs with files on this machine, sorted.
pub fn runs_with_files() -> Vec<RunName> {
    let mut names = BTreeSet::new();
    if let Ok(entries) = fs::read_dir(SHM_DIR) {
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Some(run) = name.strip_prefix("eddy_").and_then(|rest| rest.split_once('_')).map(|(run, _)| run) {
                names.extend(RunName::new(run).ok());
            }
        }
    }
    if let Ok(entries) = fs::read_dir(runs_root()) {
        for entry in entries.flatten() {
            names.extend(RunName::new(&entry.file_name().to_string_lossy()).ok());
        }
    }
    names.into_iter().collect()
}

/// Whether any iceoryx2 node of `run` is alive, or in a state iceoryx2 cannot judge.
pub fn has_live_node(run: &RunName) -> Result<bool, IpcError> {
    let mut live = false;
    Node::<ipc::Service>::list(&config(run)?, |state| {
        live = !matches!(state, NodeState::Dead(_));
        if live {
            CallbackProgression::Stop
        } else {
            CallbackProgression::Continue
        }
    })
    .map_err(iceoryx(format!("listing the nodes of run {run}")))?;
    Ok(live)
}
