//! `config/supervisor.toml`: the scheduler's n, retries, timeouts and where the object library
//! lives. Every key is optional.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use shared_types::config::{ConfigError, Validate, Validator};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorConfig {
    /// n of thesis 3.2: views per object; the object is turned by 2π/n between them.
    pub views: u32,
    /// Failed grasps (nothing held, slipped, step failed) per object before it is given up.
    pub max_retries: u32,
    /// The object library: `sessions/` (the view store) and `models/` (reconstructions);
    /// relative to this file.
    pub library: PathBuf,
    /// Resume the newest unfinished session at start (after a crash or a restart).
    pub resume: bool,
    pub timeouts: Timeouts,
    /// The arm's heartbeat period (ms); the arm stops when it misses them (its
    /// `safety.heartbeat_timeout_ms`, default 500).
    pub heartbeat_period_ms: u64,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self {
            views: 8,
            max_retries: 2,
            library: PathBuf::from("../library"),
            resume: true,
            timeouts: Timeouts::default(),
            heartbeat_period_ms: 100,
        }
    }
}

/// How long each wait may take before its failure transition fires (s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Timeouts {
    /// A valid grasp for the tracked object (else: not graspable, the object is retired).
    pub grasp_s: f64,
    /// The object tracked again in a frame taken after the arm is home (else: lost).
    pub retrack_s: f64,
    /// One arm goal (a sequence takes 30–110 s on the real arm; thesis 4: 108 s on average).
    pub arm_goal_s: f64,
    /// The reconstruction of one session.
    pub reconstruct_s: f64,
}

impl Default for Timeouts {
    fn default() -> Self {
        Self {
            grasp_s: 20.0,
            retrack_s: 10.0,
            arm_goal_s: 180.0,
            reconstruct_s: 120.0,
        }
    }
}

impl SupervisorConfig {
    /// Loads `file`; `library` comes back resolved against the file's folder.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        let mut c: Self = shared_types::config::load(file)?;
        c.library = shared_types::config::resolve_relative(file, &c.library);
        Ok(c)
    }
}

impl Validate for SupervisorConfig {
    fn validate(&self, v: &mut Validator) {
        v.in_range("views", self.views, 2, 360);
        v.in_range("max_retries", self.max_retries, 0, 100);
        if self.library.as_os_str().is_empty() {
            v.problem("library", &self.library, "name the object library folder");
        }
        v.in_range("heartbeat_period_ms", self.heartbeat_period_ms, 10, 10_000);
        v.section("timeouts", |v| {
            let t = &self.timeouts;
            v.in_range("grasp_s", t.grasp_s, 0.1, 3600.0);
            v.in_range("retrack_s", t.retrack_s, 0.1, 3600.0);
            v.in_range("arm_goal_s", t.arm_goal_s, 1.0, 3600.0);
            v.in_range("reconstruct_s", t.reconstruct_s, 1.0, 36_000.0);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_file_is_the_defaults() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/supervisor.toml");
        let c = SupervisorConfig::load(&file).unwrap();
        let mut d = SupervisorConfig::default();
        d.library = shared_types::config::resolve_relative(&file, &d.library);
        assert_eq!(c, d);
    }

    #[test]
    fn bad_values_are_named() {
        let e = shared_types::config::parse::<SupervisorConfig>(
            "views = 1\n[timeouts]\nretrack_s = -1.0\n",
            Path::new("supervisor.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("views") && e.contains("timeouts.retrack_s"),
            "{e}"
        );
        let e = shared_types::config::parse::<SupervisorConfig>(
            "view = 8\n",
            Path::new("supervisor.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("view"), "{e}");
    }
}
