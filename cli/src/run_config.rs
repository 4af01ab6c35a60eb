//! `config/sim.toml` (and any file given to `autodidact run --config`): which processes make
//! up the system, with which configs, and how `autodidact run` supervises them.
//!
//! ```toml
//! transport = "transport.toml"
//!
//! [run]
//! models = 1                # stop after this many models (0: until Ctrl-C / --duration)
//! max_restarts = 5          # restarts of one process within restart_window_s
//! restart_window_s = 60.0
//! restart_delay_s = 0.5
//! stop_timeout_s = 5.0      # SIGTERM, then SIGKILL after this
//! log_dir = "../logs"       # one <name>.log per process
//!
//! [[process]]
//! name = "capture"
//! binary = "autodidact-capture"
//! config = "capture.toml"
//! args = ["--scene", "scenes/table_arm.toml"]
//! ```
//!
//! Every process is started in the folder of this file (relative paths in `config` and
//! `args` are relative to it) with `--config CONFIG --transport TRANSPORT --prefix PREFIX`
//! and then `args`, in the order listed; they stop in the reverse order.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use shared_types::config::{ConfigError, Validate, Validator};

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    #[serde(default = "default_transport")]
    pub transport: String,
    #[serde(default)]
    pub run: RunSection,
    pub process: Vec<ProcessEntry>,
}

fn default_transport() -> String {
    "transport.toml".into()
}

/// `[run]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSection {
    /// Stop once this many models are built; 0 runs until Ctrl-C or `--duration`.
    pub models: u32,
    /// A process that exits is started again, at most this many times within
    /// `restart_window_s`; one more exit stops the whole system with an error.
    pub max_restarts: u32,
    pub restart_window_s: f64,
    /// Pause before a restart (s).
    pub restart_delay_s: f64,
    /// SIGTERM, then SIGKILL after this (s).
    pub stop_timeout_s: f64,
    /// Folder of the processes' logs (`<name>.log`, appended); "" leaves them on the terminal.
    pub log_dir: String,
}

impl Default for RunSection {
    fn default() -> Self {
        Self {
            models: 1,
            max_restarts: 5,
            restart_window_s: 60.0,
            restart_delay_s: 0.5,
            stop_timeout_s: 5.0,
            log_dir: "../logs".into(),
        }
    }
}

/// One `[[process]]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessEntry {
    /// Its name in messages and its log file's name.
    pub name: String,
    /// The executable, found next to `autodidact`.
    pub binary: String,
    /// Its config file (`--config`); "" passes none.
    #[serde(default)]
    pub config: String,
    #[serde(default)]
    pub args: Vec<String>,
    /// Start it again when it exits (default true).
    #[serde(default = "yes")]
    pub restart: bool,
}

fn yes() -> bool {
    true
}

impl Validate for RunConfig {
    fn validate(&self, v: &mut Validator) {
        if self.process.is_empty() {
            v.problem("process", 0usize, "list at least one [[process]]");
        }
        for (i, p) in self.process.iter().enumerate() {
            let key = |k: &str| format!("process[{i}].{k}");
            let valid_name = !p.name.is_empty()
                && p.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
            if !valid_name {
                v.problem(
                    &key("name"),
                    &p.name,
                    "letters, digits, - and _ only (it names the log file)",
                );
            }
            if self.process[..i].iter().any(|q| q.name == p.name) {
                v.problem(&key("name"), &p.name, "used twice");
            }
            if p.binary.is_empty() || p.binary.contains('/') {
                v.problem(
                    &key("binary"),
                    &p.binary,
                    "the name of an executable next to autodidact",
                );
            }
        }
        let r = &self.run;
        v.in_range("run.max_restarts", r.max_restarts, 0, 1000);
        v.in_range("run.restart_window_s", r.restart_window_s, 1.0, 86_400.0);
        v.in_range("run.restart_delay_s", r.restart_delay_s, 0.0, 60.0);
        v.in_range("run.stop_timeout_s", r.stop_timeout_s, 0.1, 600.0);
    }
}

impl RunConfig {
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        shared_types::config::load(file)
    }

    /// The folder everything is relative to.
    pub fn base_dir(file: &Path) -> PathBuf {
        let dir = file.parent().unwrap_or(Path::new("."));
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf())
    }

    /// The value after `flag` in a process's `args`.
    pub fn arg_value<'a>(entry: &'a ProcessEntry, flag: &str) -> Option<&'a str> {
        let i = entry.args.iter().position(|a| a == flag)?;
        entry.args.get(i + 1).map(String::as_str)
    }
}

/// Restarts of one process, for the `max_restarts` in `restart_window_s` rule.
#[derive(Debug, Clone, Default)]
pub struct RestartBudget {
    /// When each restart happened (s since the start).
    times_s: Vec<f64>,
}

impl RestartBudget {
    /// Counts a restart at `now_s`; `false` when it exceeds `max` within `window_s`.
    pub fn allow(&mut self, now_s: f64, max: u32, window_s: f64) -> bool {
        self.times_s.retain(|t| now_s - t < window_s);
        if self.times_s.len() as u32 >= max {
            return false;
        }
        self.times_s.push(now_s);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<RunConfig, String> {
        shared_types::config::parse::<RunConfig>(text, Path::new("sim.toml"))
            .map_err(|e| e.to_string())
    }

    #[test]
    fn the_shipped_file_loads_and_names_every_process() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/sim.toml");
        let c = RunConfig::load(&file).unwrap();
        let names: Vec<_> = c.process.iter().map(|p| p.name.as_str()).collect();
        for n in [
            "schunk-sim",
            "arm",
            "capture",
            "perception",
            "grasp",
            "reconstruct",
            "supervisor",
        ] {
            assert!(names.contains(&n), "{n} missing: {names:?}");
        }
        let base = RunConfig::base_dir(&file);
        for p in &c.process {
            assert!(
                p.config.is_empty() || base.join(&p.config).is_file(),
                "{}: {} not found",
                p.name,
                p.config
            );
        }
        let capture = c.process.iter().find(|p| p.name == "capture").unwrap();
        let scene = RunConfig::arg_value(capture, "--scene").unwrap();
        assert!(base.join(scene).is_file(), "{scene}");
    }

    #[test]
    fn bad_files_name_the_key() {
        let e = parse("[[process]]\nname = \"a b\"\nbinary = \"x\"\n").unwrap_err();
        assert!(e.contains("process[0].name"), "{e}");
        let e = parse(
            "[[process]]\nname = \"a\"\nbinary = \"x\"\n[[process]]\nname = \"a\"\nbinary = \"../y\"\n",
        )
        .unwrap_err();
        assert!(
            e.contains("used twice") && e.contains("process[1].binary"),
            "{e}"
        );
        let e = parse("process = []\n[run]\nstop_timeout_s = 0.0\n").unwrap_err();
        assert!(
            e.contains("at least one") && e.contains("run.stop_timeout_s"),
            "{e}"
        );
        let e = parse("[[process]]\nname = \"a\"\nbinary = \"x\"\ncolour = 1\n").unwrap_err();
        assert!(e.contains("colour"), "{e}");
    }

    #[test]
    fn restarts_are_limited_within_the_window() {
        let mut b = RestartBudget::default();
        assert!(b.allow(0.0, 2, 10.0));
        assert!(b.allow(1.0, 2, 10.0));
        assert!(!b.allow(2.0, 2, 10.0), "a third within 10 s");
        assert!(b.allow(10.5, 2, 10.0), "the first has left the window");
        let mut none = RestartBudget::default();
        assert!(!none.allow(0.0, 0, 10.0));
    }
}
