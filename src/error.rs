//! The library's error type: every failure names the file and the element at fault.

use std::path::{Path, PathBuf};

/// Anything that can go wrong while loading models or running trials.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A model file (URDF, profile, scene, mesh) is unreadable or invalid.
    #[error("{file}: {element}: {message}")]
    Invalid {
        /// The file at fault.
        file: PathBuf,
        /// The element, field or key inside it (for example `joint 'f1_prox'`).
        element: String,
        /// What is wrong.
        message: String,
    },
    /// A name given on the command line or in a scene does not exist.
    #[error("unknown {kind} '{name}'; known: {known}")]
    Unknown {
        /// What kind of thing was looked up (hand, object, family).
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// The names that do exist.
        known: String,
    },
    /// Writing results failed.
    #[error("cannot write {file}: {source}")]
    Write {
        /// The file being written.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An invalid element in a file.
    pub fn invalid(file: &Path, element: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Invalid {
            file: file.to_path_buf(),
            element: element.into(),
            message: message.into(),
        }
    }
}
