//! The library's error type and the exit codes the binary maps it to.

use std::path::PathBuf;

use crate::config::ConfigError;

/// A run stopped because the state became unphysical (exit code 3).
#[derive(Debug, Clone, thiserror::Error)]
#[error("blow-up at step {step} (t = {time:.6e} s): particle {particle} {what}")]
pub struct BlowUp {
    pub step: u64,
    pub time: f64,
    pub particle: u32,
    pub what: String,
}

/// Anything that stops a command.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad scene, bad flag, bad input file (exit 2).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The request cannot be met on this machine, e.g. not enough memory (exit 2).
    #[error("{0}")]
    Refused(String),
    /// The simulation became unphysical (exit 3).
    #[error(transparent)]
    BlowUp(#[from] BlowUp),
    /// Reading or writing a file failed (exit 1).
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// SIGINT or SIGTERM stopped the run after writing a checkpoint (exit 130 or 143).
    #[error("interrupted by {signal} at step {step} (t = {time:.6e} s); checkpoint written; continue with: he4sph resume {dir}")]
    Interrupted {
        signal: &'static str,
        step: u64,
        time: f64,
        dir: String,
    },
    /// SIGINT or SIGTERM stopped a command of several runs (`sweep`, `calibrate`) after passing
    /// the signal on to its running point (exit 130 or 143).
    #[error("{what}: stopped by {signal}")]
    Stopped { signal: &'static str, what: String },
    /// Anything else (exit 1).
    #[error("{0}")]
    Other(String),
}

impl Error {
    /// Process exit code for this error: 2 bad input, 3 blow-up, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Config(_) | Error::Refused(_) => 2,
            Error::BlowUp(_) => 3,
            Error::Interrupted { signal, .. } | Error::Stopped { signal, .. } => {
                if *signal == "SIGINT" {
                    130
                } else {
                    143
                }
            }
            Error::Io { .. } | Error::Other(_) => 1,
        }
    }

    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.into();
        move |source| Error::Io { path, source }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
