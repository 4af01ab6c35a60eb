//! `reconstruct/request` and `reconstruct/status`: the supervisor asks the reconstruction
//! process (thesis 1.2.5–1.2.6) to turn a complete session folder into a model, and watches
//! the job's status.
//!
//! The request is answered at once (accepted, or refused with the reason); the work runs
//! after it, and `reconstruct/status` reports every change of the job (working, done with
//! the model folder, failed with the reason). Asking again for a session that already has
//! its model answers `done` without rebuilding it, so a restarted supervisor can ask again.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::FixedText;

/// Bytes of a path in these messages.
pub const PATH_BYTES: usize = 256;

/// Asks for the model of one session.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::ReconstructRequest")]
#[repr(C)]
pub struct ReconstructRequest {
    /// Chosen by the client; the status of this job carries it.
    pub request_id: u64,
    /// The session folder (`LIBRARY/sessions/<name>`), absolute.
    pub session_dir: FixedText<PATH_BYTES>,
}

/// The answer on `reconstruct/request`.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::ReconstructReply")]
#[repr(C)]
pub struct ReconstructReply {
    pub request_id: u64,
    /// 1 accepted (queued), 0 refused.
    pub accepted: u8,
    pub reserved: [u8; 7],
    pub reason: FixedText<120>,
}

/// Where a reconstruction job stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ReconstructPhase {
    /// Waiting for a request.
    Idle = 0,
    /// Registering the views and building the mesh.
    Working = 1,
    /// The model folder is written (`model_dir`).
    Done = 2,
    /// Given up (`message`).
    Failed = 3,
}

impl ReconstructPhase {
    pub fn from_raw(raw: u32) -> Option<Self> {
        [Self::Idle, Self::Working, Self::Done, Self::Failed]
            .into_iter()
            .find(|p| *p as u32 == raw)
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Idle => "idle",
            Self::Working => "working",
            Self::Done => "done",
            Self::Failed => "failed",
        }
    }
}

/// `reconstruct/status`: published on every change of a job and once a second.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::ReconstructStatus")]
#[repr(C)]
pub struct ReconstructStatus {
    pub sequence: u64,
    pub stamp_ns: u64,
    /// The job's request (0 while idle).
    pub request_id: u64,
    /// Raw [`ReconstructPhase`].
    pub phase: u32,
    /// Views registered.
    pub views: u32,
    /// Registration, mesh assembly and the whole job (ms; 0 until done).
    pub registration_ms: f32,
    pub mesh_ms: f32,
    pub total_ms: f32,
    pub reserved: u32,
    pub session_dir: FixedText<PATH_BYTES>,
    pub model_dir: FixedText<PATH_BYTES>,
    /// Why it failed, or a one-line summary when done.
    pub message: FixedText<160>,
}

impl Default for ReconstructStatus {
    fn default() -> Self {
        Self {
            sequence: 0,
            stamp_ns: 0,
            request_id: 0,
            phase: ReconstructPhase::Idle as u32,
            views: 0,
            registration_ms: 0.0,
            mesh_ms: 0.0,
            total_ms: 0.0,
            reserved: 0,
            session_dir: FixedText::default(),
            model_dir: FixedText::default(),
            message: FixedText::default(),
        }
    }
}

impl ReconstructStatus {
    pub fn phase(&self) -> Option<ReconstructPhase> {
        ReconstructPhase::from_raw(self.phase)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_decode() {
        for raw in 0..=3 {
            assert_eq!(ReconstructPhase::from_raw(raw).unwrap() as u32, raw);
        }
        assert_eq!(ReconstructPhase::from_raw(4), None);
        assert_eq!(
            ReconstructStatus::default().phase(),
            Some(ReconstructPhase::Idle)
        );
    }
}
