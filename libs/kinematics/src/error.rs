//! Why a kinematics configuration could not be used: the file, the dotted key, the value found
//! and what was expected (the house style of `shared_types::config`).

use std::fmt;
use std::path::PathBuf;

/// One wrong value of a kinematics config.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigProblem {
    /// Dotted key, e.g. `joints[3].lower_rad` (`kinematics.joints[3].lower_rad` in
    /// `config/arm.toml`).
    pub key: String,
    /// The value found, as Rust prints it.
    pub value: String,
    pub reason: String,
}

impl fmt::Display for ConfigProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.key, self.value, self.reason)
    }
}

/// Why a kinematics config could not be loaded or turned into an [`crate::ArmModel`].
#[derive(Debug, thiserror::Error)]
pub enum KinematicsError {
    /// The file could not be read (missing, permissions).
    #[error("{}: cannot read: {source}", .file.display())]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Not valid TOML, or a key has the wrong type or is unknown.
    #[error("{source_name}: line {line}: {key}: {reason}")]
    Parse {
        source_name: String,
        line: usize,
        key: String,
        reason: String,
    },
    /// Parsed, but values are missing, out of range or inconsistent; every problem is listed.
    #[error("{source_name}: {}", .problems.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    Invalid {
        /// The file, or "kinematics config" for a config built in code.
        source_name: String,
        problems: Vec<ConfigProblem>,
    },
}
