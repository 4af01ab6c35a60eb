//! What every service binary's `main` does the same way: logging, the config files it reads,
//! and how a fatal error ends the process.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// A service's fatal error.
pub type MainError = Box<dyn std::error::Error + Send + Sync>;

/// Runs a service body with logging installed; an error is logged and printed as
/// `<binary>: error: …`, and the process exits with failure (systemd restarts it).
pub fn run_service(binary: &str, body: impl FnOnce() -> Result<(), MainError>) -> ExitCode {
    crate::logging::init_logging();
    match body() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            eprintln!("{binary}: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The service's own config file (`--config`, else `<config dir>/<default_name>`) and the
/// transport config (`--transport`, else `transport.toml` beside the service's file).
pub fn config_files(
    config: Option<&Path>,
    default_name: &str,
    transport: Option<&Path>,
) -> (PathBuf, PathBuf) {
    let config = config
        .map(Path::to_path_buf)
        .unwrap_or_else(|| crate::default_config_dir().join(default_name));
    let transport = transport.map(Path::to_path_buf).unwrap_or_else(|| {
        config
            .parent()
            .unwrap_or(Path::new("."))
            .join("transport.toml")
    });
    (config, transport)
}
