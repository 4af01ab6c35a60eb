//! `supervisor/state`: where the scheduler state machine is (thesis 3.1).

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::FixedText;

/// States of the scheduler (thesis 3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum SupervisorPhase {
    /// Waiting for perception to lock on an object.
    WaitingForObject = 1,
    /// Object tracked; waiting for a valid grasp.
    WaitingForGrasp = 2,
    /// The arm runs the first manipulation (grasp and present).
    Grasping = 3,
    /// Checking the object is still tracked and storing a view.
    CapturingView = 4,
    /// Turning the object to the next view.
    Manipulating = 5,
    /// All n views stored; reconstruction running.
    Reconstructing = 6,
    /// A fault stopped the timeline (see `last_error`).
    Fault = 7,
    /// Stopped by an operator.
    Stopped = 8,
}

impl SupervisorPhase {
    pub fn from_raw(raw: u32) -> Option<Self> {
        use SupervisorPhase::*;
        [
            WaitingForObject,
            WaitingForGrasp,
            Grasping,
            CapturingView,
            Manipulating,
            Reconstructing,
            Fault,
            Stopped,
        ]
        .into_iter()
        .find(|p| *p as u32 == raw)
    }

    pub fn name(self) -> &'static str {
        use SupervisorPhase::*;
        match self {
            WaitingForObject => "waiting_for_object",
            WaitingForGrasp => "waiting_for_grasp",
            Grasping => "grasping",
            CapturingView => "capturing_view",
            Manipulating => "manipulating",
            Reconstructing => "reconstructing",
            Fault => "fault",
            Stopped => "stopped",
        }
    }
}

/// `supervisor/state`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::SupervisorState")]
#[repr(C)]
pub struct SupervisorState {
    pub sequence: u64,
    pub stamp_ns: u64,
    /// One timeline = one object, from first grasp to its mesh.
    pub timeline_id: u64,
    /// Raw [`SupervisorPhase`].
    pub phase: u32,
    /// Views stored so far in this timeline, and the n the timeline aims for.
    pub views_stored: u32,
    pub views_total: u32,
    /// Tracked object the timeline is about.
    pub track_id: u32,
    pub last_error: FixedText<120>,
}

impl Default for SupervisorState {
    fn default() -> Self {
        Self {
            sequence: 0,
            stamp_ns: 0,
            timeline_id: 0,
            phase: SupervisorPhase::WaitingForObject as u32,
            views_stored: 0,
            views_total: 0,
            track_id: 0,
            last_error: FixedText::default(),
        }
    }
}

impl SupervisorState {
    pub fn phase(&self) -> Option<SupervisorPhase> {
        SupervisorPhase::from_raw(self.phase)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_decode() {
        for raw in 1..=8 {
            assert_eq!(SupervisorPhase::from_raw(raw).unwrap() as u32, raw);
        }
        assert_eq!(SupervisorPhase::from_raw(0), None);
        assert_eq!(
            SupervisorState::default().phase(),
            Some(SupervisorPhase::WaitingForObject)
        );
    }
}
