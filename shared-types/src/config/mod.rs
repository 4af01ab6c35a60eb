//! Configuration files (`config/*.toml`): loading and validation.
//!
//! Every config struct is `deny_unknown_fields` (a typo is an error, not a silently ignored
//! key) and is validated before any port opens. Errors name the file, the dotted key, the
//! value found and what was expected. Ranges are checked as "inside", so NaN fails.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

pub mod capture;
pub mod transport;

pub use capture::{
    Backend, CaptureConfig, Extrinsics, InputFrame, KinectDepthMode, KinectSourceConfig,
    ReplayConfig, ReplayTiming, SimConfig,
};
pub use transport::{CloudTransportConfig, TransportConfig};

/// A config value that is wrong, with where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// Dotted key, e.g. `replay.source`.
    pub key: String,
    /// What the file holds, as written back in TOML-ish form.
    pub value: String,
    pub reason: String,
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.key, self.value, self.reason)
    }
}

/// Why a configuration could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read (missing, permissions).
    #[error("{file}: cannot read: {source}")]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML, or a key has the wrong type or is unknown.
    #[error("{file}: line {line}: {key}: {reason}")]
    Parse {
        file: PathBuf,
        line: usize,
        key: String,
        reason: String,
    },
    /// The file parsed but values are out of range or inconsistent; every problem is listed.
    #[error("{file}: {}", .problems.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    Invalid {
        file: PathBuf,
        problems: Vec<Invalid>,
    },
}

/// Collects validation problems with their dotted keys.
#[derive(Debug, Default)]
pub struct Validator {
    prefix: String,
    problems: Vec<Invalid>,
}

impl Validator {
    fn key(&self, key: &str) -> String {
        if self.prefix.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.prefix)
        }
    }

    /// Records a problem with `key` (relative to the current section).
    pub fn problem(&mut self, key: &str, value: impl fmt::Debug, reason: impl Into<String>) {
        self.problems.push(Invalid {
            key: self.key(key),
            value: format!("{value:?}"),
            reason: reason.into(),
        });
    }

    /// Requires `min <= value <= max` (false for NaN).
    pub fn in_range<T: PartialOrd + fmt::Debug + fmt::Display>(
        &mut self,
        key: &str,
        value: T,
        min: T,
        max: T,
    ) {
        if !(value >= min && value <= max) {
            let reason = format!("must be in [{min}, {max}]");
            self.problem(key, value, reason);
        }
    }

    /// Requires every component finite and `|v| <= max_abs`.
    pub fn finite_within(&mut self, key: &str, values: &[f64], max_abs: f64) {
        if !values.iter().all(|v| v.is_finite() && v.abs() <= max_abs) {
            self.problem(
                key,
                values,
                format!("every component must be finite and within ±{max_abs}"),
            );
        }
    }

    /// Validates a nested section under `section.`.
    pub fn section(&mut self, section: &str, f: impl FnOnce(&mut Validator)) {
        let nested = self.key(section);
        let saved = std::mem::replace(&mut self.prefix, nested);
        f(self);
        self.prefix = saved;
    }

    pub fn finish(self, file: &Path) -> Result<(), ConfigError> {
        if self.problems.is_empty() {
            Ok(())
        } else {
            Err(ConfigError::Invalid {
                file: file.to_path_buf(),
                problems: self.problems,
            })
        }
    }
}

/// A config struct that can check itself.
pub trait Validate {
    fn validate(&self, v: &mut Validator);
}

/// Loads and validates a TOML config file.
pub fn load<T: DeserializeOwned + Validate>(file: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(file).map_err(|source| ConfigError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    parse(&text, file)
}

/// Parses and validates config text; `file` is used in messages only.
pub fn parse<T: DeserializeOwned + Validate>(text: &str, file: &Path) -> Result<T, ConfigError> {
    let de = toml::Deserializer::new(text);
    let value: T = serde_path_to_error::deserialize(de).map_err(|e| {
        let key = e.path().to_string();
        let inner = e.into_inner();
        let line = inner
            .span()
            .map(|s| {
                text.as_bytes()[..s.start.min(text.len())]
                    .iter()
                    .filter(|&&b| b == b'\n')
                    .count()
                    + 1
            })
            .unwrap_or(0);
        ConfigError::Parse {
            file: file.to_path_buf(),
            line,
            key: if key == "." {
                "(top level)".into()
            } else {
                key
            },
            reason: inner.message().trim().to_string(),
        }
    })?;
    let mut v = Validator::default();
    value.validate(&mut v);
    v.finish(file)?;
    Ok(value)
}

/// Resolves a path written in a config file: relative paths are relative to the file's folder,
/// so a config works from any working directory.
pub fn resolve_relative(config_file: &Path, path: &Path) -> PathBuf {
    if path.is_absolute() {
        path.to_path_buf()
    } else {
        config_file
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .join(path)
    }
}
