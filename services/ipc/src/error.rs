//! The one error type of this crate.

use std::error::Error;
use std::path::PathBuf;

/// Why an IPC operation failed.
///
/// iceoryx2 has one error enum per operation; they are kept as the
/// [`source`](Error::source) of [`IpcError::Iceoryx`] so a caller that needs
/// to react to one particular failure can [`IpcError::cause`] it, e.g.
/// `err.cause::<PublisherCreateError>() ==
/// Some(&PublisherCreateError::ExceedsMaxSupportedPublishers)`.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// A run name outside `[a-z0-9-]{1,20}`.
    #[error("invalid run name {name:?}: {reason}")]
    InvalidRunName { name: String, reason: &'static str },
    /// An iceoryx2 call failed; `what` says which one and on what.
    #[error("{what}: {source}")]
    Iceoryx { what: String, source: Box<dyn Error + Send + Sync> },
    /// A run file or directory could not be removed.
    #[error("removing {path:?}: {source}")]
    Cleanup { path: PathBuf, source: std::io::Error },
}

impl IpcError {
    /// The iceoryx2 error behind this one, if it is an `E`.
    pub fn cause<E: Error + 'static>(&self) -> Option<&E> {
        match self {
            Self::Iceoryx { source, .. } => source.downcast_ref(),
            _ => None,
        }
    }
}

/// `map_err` adapter: wraps an iceoryx2 error with a description of the call.
pub(crate) fn iceoryx<E: Error + Send + Sync + 'static>(what: impl Into<String>) -> impl FnOnce(E) -> IpcError {
    move |source| IpcError::Iceoryx { what: what.into(), source: Box::new(source) }
}
