//! Errors a user can act on. Each names the file and, where there is one, the key or array.
//! Bad input exits with code 2, a failure while running with code 1 (see [`Error::exit_code`]).

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: cannot read or write: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },

    /// An input that cannot be read at all: missing, a folder, not UTF-8, a symlink loop.
    #[error("{}: cannot read: {message}", path.display())]
    Read { path: PathBuf, message: String },

    #[error("{}: invalid config: {message}", path.display())]
    ConfigParse { path: PathBuf, message: String },

    #[error("{}: key `{key}`: expected {expected}, found {found}", path.display())]
    ConfigValue { path: PathBuf, key: String, expected: String, found: String },

    #[error("{}: not the JSON expected: {message}", path.display())]
    Json { path: PathBuf, message: String },

    #[error("{}: array `{array}`: {message}", path.display())]
    Dataset { path: PathBuf, array: String, message: String },

    #[error("{}: writing failed: {message}", path.display())]
    Write { path: PathBuf, message: String },

    #[error("{}: not a readable .npz file: {message}", path.display())]
    Npz { path: PathBuf, message: String },

    #[error("{}: bad checkpoint: {message}", path.display())]
    Checkpoint { path: PathBuf, message: String },

    #[error("training failed: {0}")]
    Training(String),

    /// Input that does not fit what it is used with, where no file names it (a dataset built
    /// in memory, say); `what` says what it is.
    #[error("{what}: {message}")]
    Input { what: String, message: String },

    /// A command-line argument (only the command line raises these).
    #[error("invalid argument {arg}: {message}")]
    Argument { arg: String, message: String },

    #[error("{0}")]
    Backend(#[from] mtlrp_model::BackendError),

    /// Stopped on request (Ctrl-C) with what was done kept; the message says how to go on.
    #[error("{0}")]
    Stopped(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io { path: path.to_path_buf(), source }
    }

    /// An input file that cannot be read (exit code 2, like any bad input).
    pub fn read(path: &Path, source: std::io::Error) -> Self {
        let message = match source.kind() {
            std::io::ErrorKind::IsADirectory => "is a folder, not a file".to_string(),
            std::io::ErrorKind::InvalidData => "not UTF-8 text".to_string(),
            _ => source.to_string(),
        };
        Error::Read { path: path.to_path_buf(), message }
    }

    pub fn input(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Input { what: what.into(), message: message.into() }
    }

    pub fn dataset(path: &Path, array: &str, message: impl Into<String>) -> Self {
        Error::Dataset { path: path.to_path_buf(), array: array.to_string(), message: message.into() }
    }

    /// 2 for input the user must fix, 1 for a failure at run time, 130 (the shell's code for
    /// an interrupt) for a stop on request.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Stopped(_) => 130,
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => 2,
            Error::Io { .. } | Error::Write { .. } | Error::Training(_) => 1,
            Error::Backend(mtlrp_model::BackendError::Unavailable { .. }) => 1,
            _ => 2,
        }
    }
}
