//! Errors of the transport layer. Every message starts with the service (or node) it is about.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// `config/iceoryx2.toml` (or the file `transport.toml` points to) could not be used.
    /// Fix: check the path, or remove `iceoryx2_config` to use iceoryx2's built-in defaults.
    #[error("iceoryx2 config {file}: {reason}")]
    Iceoryx2Config { file: PathBuf, reason: String },

    /// A name is not valid for iceoryx2 (node, service or prefix).
    #[error("invalid {what} {name:?}: {reason}")]
    InvalidName {
        what: &'static str,
        name: String,
        reason: String,
    },

    /// The node could not be created (shared memory not writable, too many nodes).
    #[error("node {node}: cannot create: {reason}")]
    Node { node: String, reason: String },

    /// Opening or creating a service, or a port on it, failed. An `IncompatibleTypes` or
    /// `IncompatibleOverflowBehavior` reason means a peer created the service with other
    /// types or another delivery mode: peers of different builds, or a stale service of a
    /// crashed system under the same prefix.
    #[error("{service}: cannot {op}: {reason}")]
    Service {
        service: String,
        op: &'static str,
        reason: String,
    },

    /// The service does not exist yet (its publisher has not started) and waiting timed out.
    #[error("{service}: no publisher created it within {waited_ms} ms")]
    NotAvailable { service: String, waited_ms: u64 },

    /// A cloud does not fit in the configured sample capacity. It is refused whole, never
    /// truncated. Fix: raise `clouds.max_points` in `transport.toml` (costs shared memory).
    #[error(
        "{service}: cloud of {points} points exceeds the capacity of {capacity} points \
         (transport.toml clouds.max_points)"
    )]
    CapacityExceeded {
        service: String,
        points: usize,
        capacity: usize,
    },

    /// A received cloud's header does not match its payload (a peer's bug): refused.
    #[error("{service}: malformed cloud #{sequence}: {reason}")]
    MalformedCloud {
        service: String,
        sequence: u64,
        reason: String,
    },

    /// Sending, receiving or waiting failed.
    #[error("{service}: {op} failed: {reason}")]
    Io {
        service: String,
        op: &'static str,
        reason: String,
    },

    /// A request got no response in time: no server runs, or it is stuck.
    #[error("{service}: no response within {waited_ms} ms ({servers} servers connected)")]
    NoResponse {
        service: String,
        waited_ms: u64,
        servers: usize,
    },

    /// Fewer subscribers than required connected in time.
    #[error("{service}: {connected} of {wanted} subscribers connected within {waited_ms} ms")]
    SubscribersMissing {
        service: String,
        connected: usize,
        wanted: usize,
        waited_ms: u64,
    },
}
