//! One process's connection to one run: its iceoryx2 `Config` and `Node`.

use eddy_shared_types::{Command, Cycle, Estimate, Measurement};
use iceoryx2::config::Config;
use iceoryx2::node::{Node, NodeBuilder};
use iceoryx2::prelude::{ipc, FileName, Path, SemanticString, SignalHandlingMode};

use crate::channel::{Channel, Opening, Payload};
use crate::error::iceoryx;
use crate::{Inbox, IpcError, Outbox, RunName, StackSettings};

/// A process's access to the services of one run.
///
/// Built from [`Config::default()`] (never from a config file or an
/// environment variable) with the run's own prefix and root path, so every
/// process of the run agrees on the same config and no two runs share a
/// file. The node does not install signal handlers
/// ([`SignalHandlingMode::Disabled`]); the process handles its own signals.
///
/// Outboxes and inboxes are single-threaded (`ipc::Service` ports are not
/// `Send`): create them on the thread that uses them.
#[derive(Debug)]
pub struct Transport {
    run: RunName,
    node: Node<ipc::Service>,
}

/// The services of a run, created by the supervisor. Keep it alive for the
/// whole run: a service disappears when the last handle or port on it is
/// dropped.
#[derive(Debug)]
pub struct StackServices {
    _measurement: Channel<Measurement>,
    _estimate: Channel<Estimate>,
    _command: Channel<Command>,
    _cycle: Channel<Cycle>,
}

/// What [`Transport::cleanup_dead_nodes`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeadNodes {
    /// Dead nodes whose resources were removed.
    pub cleaned: u64,
    /// Dead nodes that could not be removed (no permission, or another
    /// process is removing them right now).
    pub failed: u64,
}

impl Transport {
    /// Connects this process to `run`. Creating the node also cleans up the
    /// run's dead nodes (iceoryx2's `cleanup-dead-nodes-on-creation`).
    pub fn new(run: &RunName) -> Result<Self, IpcError> {
        let node = NodeBuilder::new()
            .config(&config(run)?)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(iceoryx(format!("creating a node for run {run}")))?;
        Ok(Self { run: run.clone(), node })
    }

    /// Creates the run's measurement, estimate, command and cycle channels with
    /// `settings`. Only the supervisor calls this, once, before it starts the
    /// other processes; it fails if a service already exists (a leftover of
    /// a killed run: [`crate::remove_run_files`] first).
    pub fn create_services(&self, settings: &StackSettings) -> Result<StackServices, IpcError> {
        Ok(StackServices {
            _measurement: self.channel(settings, Opening::Create)?,
            _estimate: self.channel(settings, Opening::Create)?,
            _command: self.channel(settings, Opening::Create)?,
            _cycle: self.channel(settings, Opening::Create)?,
        })
    }

    /// A publisher of `T` on `<run>/<T::SERVICE>`. The service is opened with
    /// `settings` as minimum requirements, or created if it does not exist.
    pub fn outbox<T: Payload>(&self, settings: &StackSettings) -> Result<Outbox<T>, IpcError> {
        Outbox::new(self.channel(settings, Opening::OpenOrCreate)?)
    }

    /// A subscriber of `T` on `<run>/<T::SERVICE>`; opened like
    /// [`Transport::outbox`].
    pub fn inbox<T: Payload>(&self, settings: &StackSettings) -> Result<Inbox<T>, IpcError> {
        Inbox::new(self.channel(settings, Opening::OpenOrCreate)?, settings.subscriber_buffer_size)
    }

    /// A listener's subscriber of `T`: as [`Transport::inbox`], with the deeper buffer of
    /// [`StackSettings::listener_buffer_size`], for a process off the cycle's path.
    pub fn listener_inbox<T: Payload>(&self, settings: &StackSettings) -> Result<Inbox<T>, IpcError> {
        Inbox::new(self.channel(settings, Opening::OpenOrCreate)?, settings.listener_buffer_size)
    }

    /// Removes the resources of the run's dead nodes (processes that died
    /// without cleaning up, e.g. SIGKILLed) so their ports no longer count
    /// against the services' limits. A dead node is one whose process no
    /// longer holds its lock file; an unreaped zombie already counts as dead.
    pub fn cleanup_dead_nodes(&self) -> DeadNodes {
        let state = self.node.try_cleanup_dead_nodes();
        DeadNodes { cleaned: state.cleanups, failed: state.failed_cleanups }
    }

    fn channel<T: Payload>(&self, settings: &StackSettings, opening: Opening) -> Result<Channel<T>, IpcError> {
        Channel::open(&self.node, &self.run, settings, opening)
    }
}

/// The iceoryx2 config of `run`: defaults plus the run's prefix and root path.
pub(crate) fn config(run: &RunName) -> Result<Config, IpcError> {
    let prefix = run.prefix();
    let root = run.root_path();
    let root = root.to_str().expect("run root paths are ASCII");
    let mut config = Config::default();
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(iceoryx(format!("prefix {prefix:?}")))?;
    config.global.set_root_path(&Path::new(root.as_bytes()).map_err(iceoryx(format!("root path {root:?}")))?);
    Ok(config)
}
