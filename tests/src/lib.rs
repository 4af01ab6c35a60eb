//! Support for the workspace-level tests: where the binaries and the shared data are, a
//! unique iceoryx2 prefix and scratch folder per test, config files written for a test.
//!
//! The binaries are the ones `cargo build` put next to this test executable's folder
//! (`target/<profile>/`); the README's test command builds them first.

use std::path::{Path, PathBuf};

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

/// Writes `transport.toml` (shipped iceoryx2 config, `max_points`) and `capture.toml` (the
/// given `[replay]` body) into `dir`; returns the capture config path.
pub fn write_configs(dir: &Path, prefix: &str, max_points: u32, replay: &str) -> PathBuf {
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
    std::fs::write(
        &capture,
        format!("backend = \"replay\"\n[replay]\n{replay}\n"),
    )
    .expect("write capture.toml");
    capture
}

/// The transport config of a test's `transport.toml`.
pub fn transport_config(dir: &Path) -> shared_types::config::TransportConfig {
    transport::load_config(&dir.join("transport.toml"), None).expect("test transport config")
}

/// Removes the 16-byte management files iceoryx2 keeps per prefix in /dev/shm after every
/// node is gone, so test runs do not accumulate them.
pub fn remove_prefix_leftovers(prefix: &str) {
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}
