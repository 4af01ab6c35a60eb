//! Support for the workspace-level tests: where the binaries and the shared data are, a
//! unique iceoryx2 prefix and scratch folder per test, config files written for a test.
//!
//! The binaries are the ones `cargo build` put next to this test executable's folder
//! (`target/<profile>/`); the README's test command builds them first.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use shared_types::PointXYZRGB;

pub use process_guard::ChildGuard;

/// `target/<profile>/<name>`, or a panic that says how to build it.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> → target/<profile>/<name>
    let dir = exe.parent().and_then(Path::parent).expect("target dir");
    let path = dir.join(name);
    assert!(
        path.is_file(),
        "{} is missing: build the binaries first (cargo build --workspace --bins)",
        path.display()
    );
    path
}

/// An iceoryx2 prefix no other test (or test run) uses.
pub fn unique_prefix(test: &str) -> String {
    format!("adt_{test}_{}_", std::process::id())
}

/// The shared test data folder: `$AUTODIDACT_DATA_DIR`, else `../shared/data` beside the
/// repository.
pub fn data_dir() -> PathBuf {
    std::env::var_os("AUTODIDACT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"))
}

/// A file of the shared data, or `None` after printing why the test skips.
pub fn data_file(relative: &str) -> Option<PathBuf> {
    let path = data_dir().join(relative);
    if path.is_file() {
        Some(path)
    } else {
        eprintln!(
            "skipping: {} not found (set AUTODIDACT_DATA_DIR to the shared data folder)",
            path.display()
        );
        None
    }
}

/// The repository's `config/` folder.
pub fn repo_config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../config")
}

/// A scratch folder removed when dropped.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("adt_{test}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create scratch folder");
        Self(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes `transport.toml` (shipped iceoryx2 config, `max_points`), `capture.toml` (given
/// whole), an empty `perception.toml` and a copy of the shipped `grasp.toml` into `dir`;
/// returns the capture config path.
pub fn write_configs(dir: &Path, prefix: &str, max_points: u32, capture_toml: &str) -> PathBuf {
    let iox = repo_config_dir().join("iceoryx2.toml");
    std::fs::write(
        dir.join("transport.toml"),
        format!(
            "prefix = \"{prefix}\"\niceoryx2_config = {:?}\n[clouds]\nmax_points = {max_points}\n",
            iox.display().to_string()
        ),
    )
    .expect("write transport.toml");
    let capture = dir.join("capture.toml");
    std::fs::write(&capture, capture_toml).expect("write capture.toml");
    // Perception with its defaults, for `autodidact run`.
    std::fs::write(dir.join("perception.toml"), "").expect("write perception.toml");
    // Grasp with the shipped config (its values are the defaults), for `autodidact run`.
    std::fs::copy(repo_config_dir().join("grasp.toml"), dir.join("grasp.toml"))
        .expect("write grasp.toml");
    capture
}

/// A replay `capture.toml`: top-level keys (pacing) and the `[replay]` section.
pub fn replay_toml(top: &str, replay: &str) -> String {
    format!("backend = \"replay\"\n{top}\n[replay]\n{replay}\n")
}

/// The transport config of a test's `transport.toml`.
pub fn transport_config(dir: &Path) -> shared_types::config::TransportConfig {
    transport::load_config(&dir.join("transport.toml"), None).expect("test transport config")
}

pub use transport::remove_prefix_leftovers;

/// Writes an unorganized cloud of `points` points (x increasing, z = 1 m) to `dir/name`.
pub fn write_synthetic_cloud(
    dir: &Path,
    name: &str,
    points: usize,
    encoding: cloud_io::pcd::Encoding,
) -> PathBuf {
    let path = dir.join(name);
    let cloud = cloud_io::PointCloud::unorganized(
        (0..points)
            .map(|i| PointXYZRGB::new(i as f32 * 1e-3, 0.0, 1.0, 7))
            .collect(),
    );
    cloud_io::pcd::write(&path, &cloud, encoding).expect("write synthetic cloud");
    path
}

/// `replay.source = …` for a `write_configs` body.
pub fn source_line(file: &Path) -> String {
    format!("source = {:?}", file.display().to_string())
}

/// Starts `autodidact-capture --config <config> <extra…>`, its stderr in `dir/capture.log`.
pub fn spawn_capture(dir: &Path, config: &Path, extra: &[&str]) -> ChildGuard {
    let log = std::fs::File::create(dir.join("capture.log")).expect("capture log");
    ChildGuard::spawn(
        "autodidact-capture",
        Command::new(bin("autodidact-capture"))
            .arg("--config")
            .arg(config)
            .args(extra)
            .stdout(Stdio::null())
            .stderr(log),
    )
    .expect("start autodidact-capture")
}

/// Starts service binary `name` (`autodidact-perception`, …) with `--config DIR/CONFIG`, its
/// stderr in `DIR/LOG`; stopped when the guard drops.
pub fn spawn_service(dir: &Path, name: &str, config: &str, log: &str) -> ChildGuard {
    let log = std::fs::File::create(dir.join(log)).expect("service log");
    ChildGuard::spawn(
        name,
        Command::new(bin(name))
            .arg("--config")
            .arg(dir.join(config))
            .stdout(Stdio::null())
            .stderr(log),
    )
    .unwrap_or_else(|e| panic!("start {name}: {e}"))
}

/// A `capture.toml` that simulates `scene` (relative to `config/`) at `rate_hz`.
pub fn sim_capture_toml(scene: &str, rate_hz: f64) -> String {
    format!(
        "backend = \"sim\"\nrate_hz = {rate_hz:?}\n[sim]\nscene = {:?}\n",
        repo_config_dir().join(scene).display().to_string()
    )
}

/// What `spawn_capture` logged.
pub fn capture_log(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("capture.log")).unwrap_or_default()
}

/// Runs capture with a `capture.toml` that must fail; returns its log.
pub fn capture_failure(
    test: &str,
    max_points: u32,
    capture_toml: impl FnOnce(&Path) -> String,
) -> String {
    let dir = TempDir::new(test);
    let prefix = unique_prefix(test);
    let body = capture_toml(dir.path());
    let config = write_configs(dir.path(), &prefix, max_points, &body);
    let mut capture = spawn_capture(dir.path(), &config, &[]);
    let status = capture
        .wait_timeout(Duration::from_secs(30))
        .expect("capture exits by itself");
    let log = capture_log(dir.path());
    assert!(!status.success(), "capture should have failed:\n{log}");
    remove_prefix_leftovers(&prefix);
    log
}
