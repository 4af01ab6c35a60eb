//! Log setup shared by every binary: `tracing` to stderr (journald picks it up under systemd),
//! filtered by `RUST_LOG` (default `info`). iceoryx2's own logs arrive as tracing events too.

use tracing_subscriber::EnvFilter;

/// Installs the subscriber once; later calls are no-ops.
pub fn init_logging() {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .try_init();
}
