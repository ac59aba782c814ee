//! The crate's typed error.

use std::path::{Path, PathBuf};

/// Every failure of this crate. Each variant names what was being read or built.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input is malformed: truncated, corrupt, non-finite or of a shape that cannot be used.
    #[error("{what}: {reason}")]
    Invalid {
        /// The file path, or a description of the in-memory input.
        what: String,
        /// What is wrong, in words.
        reason: String,
    },
    /// The input is well formed but uses a feature this crate does not handle.
    #[error("{what}: not supported: {reason}")]
    NotSupported {
        /// The file path, or a description of the in-memory input.
        what: String,
        /// Which feature.
        reason: String,
    },
    /// The operating system refused a read or write.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::Invalid`] about `what`.
    pub fn invalid(what: impl std::fmt::Display, reason: impl Into<String>) -> Self {
        Error::Invalid { what: what.to_string(), reason: reason.into() }
    }

    /// An [`Error::NotSupported`] about `what`.
    pub fn not_supported(what: impl std::fmt::Display, reason: impl Into<String>) -> Self {
        Error::NotSupported { what: what.to_string(), reason: reason.into() }
    }

    /// An [`Error::Io`] on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io { path: path.to_path_buf(), source }
    }
}
