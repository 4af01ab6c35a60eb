//! `health/<process>`: what each process says about itself once a second, for
//! `autodidact status` (and anyone chasing a stall): alive, what it is doing, how fast its
//! output goes, and the last error it logged.
//!
//! Whether a process is alive is not taken from this message alone (a dead process sends
//! nothing): `status` also asks iceoryx2 whether the node's process still exists, and calls a
//! process whose last health message is older than [`STALE_AFTER_NS`] stalled.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::FixedText;

/// The service of one process's health: `health/<process>`.
pub fn service_for(process: &str) -> String {
    format!("{}{process}", crate::services::HEALTH_PREFIX)
}

/// How often a process publishes its health.
pub const PUBLISH_PERIOD_NS: u64 = 1_000_000_000;
/// A health message older than this (three periods) means the process has stalled.
pub const STALE_AFTER_NS: u64 = 3 * PUBLISH_PERIOD_NS;

/// One process's account of itself.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::ProcessHealth")]
#[repr(C)]
pub struct ProcessHealth {
    /// Counts this process's health messages (a restart starts again at 1).
    pub sequence: u64,
    /// When sent ([`crate::clock::monotonic_ns`]).
    pub stamp_ns: u64,
    /// When the process started (monotonic ns).
    pub started_ns: u64,
    pub pid: u32,
    /// 1 once its services are open (what systemd's READY=1 said).
    pub ready: u8,
    pub reserved: [u8; 3],
    /// Messages the process published in total, and per second over the last period.
    pub outputs: u64,
    pub output_hz: f32,
    /// Messages it took in per second over the last period.
    pub input_hz: f32,
    pub inputs: u64,
    /// Errors and warnings logged since start; `last_error` is the latest (warnings begin
    /// with `warning: `), `last_error_ns` when.
    pub errors: u64,
    pub last_error_ns: u64,
    /// The process name (`capture`, `perception`, …).
    pub process: FixedText<32>,
    /// What it is doing, in a few words (`waiting for camera/points`, a phase name).
    pub state: FixedText<64>,
    pub last_error: FixedText<200>,
}
