//! `arm/goal` and `arm/state`: what the supervisor asks of the arm and what the arm reports
//! (thesis 3.2).

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::{FixedText, Trace};
use crate::pose::Pose;

/// Joints of the Schunk arm (LWA 4D: 7 modules).
pub const ARM_JOINTS: usize = 7;

/// What the supervisor asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ArmCommand {
    /// Drive to the home (camera-clear) pose.
    Home = 1,
    /// Run the grasp sequence: above object, descend, close, lift.
    Grasp = 2,
    /// Turn the held object by `rotation_rad` about the presentation axis.
    Rotate = 3,
    /// Lower, release and retreat.
    Release = 4,
    /// Stop all motion now (quick stop; brakes engage).
    Stop = 5,
    /// Clear a fault after it was handled.
    ResetFault = 6,
}

impl ArmCommand {
    pub fn from_raw(raw: u32) -> Option<Self> {
        match raw {
            1 => Some(Self::Home),
            2 => Some(Self::Grasp),
            3 => Some(Self::Rotate),
            4 => Some(Self::Release),
            5 => Some(Self::Stop),
            6 => Some(Self::ResetFault),
            _ => None,
        }
    }
}

/// Phase of the grasp execution sequence (thesis 3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ArmPhase {
    Idle = 1,
    AboveObject = 2,
    Descend = 3,
    Close = 4,
    Lift = 5,
    Rotate = 6,
    Lower = 7,
    Release = 8,
    Retreat = 9,
    Homing = 10,
    Stopped = 11,
    Fault = 12,
}

impl ArmPhase {
    pub fn from_raw(raw: u32) -> Option<Self> {
        use ArmPhase::*;
        [
            Idle,
            AboveObject,
            Descend,
            Close,
            Lift,
            Rotate,
            Lower,
            Release,
            Retreat,
            Homing,
            Stopped,
            Fault,
        ]
        .into_iter()
        .find(|p| *p as u32 == raw)
    }
}

/// `arm/goal`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::ArmGoal")]
#[repr(C)]
pub struct ArmGoal {
    pub trace: Trace,
    /// Id the arm echoes in [`ArmState::goal_id`] so the supervisor knows what is reported.
    pub goal_id: u64,
    /// Raw [`ArmCommand`].
    pub command: u32,
    /// For `Rotate`: angle to turn (rad), thesis: 2π/n.
    pub rotation_rad: f32,
    /// For `Grasp`: the TCP pose to grasp at (base frame).
    pub tcp_pose: Pose,
    /// For `Grasp`: jaw opening before closing (m).
    pub opening_width_m: f32,
    /// Longest time the command may take before the arm reports a timeout fault (ms).
    pub timeout_ms: u32,
}

impl Default for ArmGoal {
    fn default() -> Self {
        Self {
            trace: Trace::default(),
            goal_id: 0,
            command: ArmCommand::Stop as u32,
            rotation_rad: 0.0,
            tcp_pose: Pose::IDENTITY,
            opening_width_m: 0.0,
            timeout_ms: 0,
        }
    }
}

impl ArmGoal {
    pub fn command(&self) -> Option<ArmCommand> {
        ArmCommand::from_raw(self.command)
    }
}

/// `arm/state`, published periodically and on every phase change.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::ArmState")]
#[repr(C)]
pub struct ArmState {
    pub sequence: u64,
    pub stamp_ns: u64,
    /// Goal being executed or last finished.
    pub goal_id: u64,
    /// Raw [`ArmPhase`].
    pub phase: u32,
    /// 0 = no fault; otherwise a drive or controller fault code, explained in `fault_text`.
    pub fault_code: u32,
    pub joint_position_rad: [f32; ARM_JOINTS],
    pub joint_velocity_rad_s: [f32; ARM_JOINTS],
    pub gripper_width_m: f32,
    /// 1 when the gripper holds an object (jaws stopped before closing fully).
    pub holding_object: u8,
    /// 1 when the last goal finished successfully.
    pub goal_done: u8,
    pub reserved: [u8; 2],
    pub tcp_pose: Pose,
    pub fault_text: FixedText<96>,
}

impl Default for ArmState {
    fn default() -> Self {
        Self {
            sequence: 0,
            stamp_ns: 0,
            goal_id: 0,
            phase: ArmPhase::Idle as u32,
            fault_code: 0,
            joint_position_rad: [0.0; ARM_JOINTS],
            joint_velocity_rad_s: [0.0; ARM_JOINTS],
            gripper_width_m: 0.0,
            holding_object: 0,
            goal_done: 0,
            reserved: [0; 2],
            tcp_pose: Pose::IDENTITY,
            fault_text: FixedText::default(),
        }
    }
}

impl ArmState {
    pub fn phase(&self) -> Option<ArmPhase> {
        ArmPhase::from_raw(self.phase)
    }

    pub fn is_faulted(&self) -> bool {
        self.fault_code != 0 || self.phase() == Some(ArmPhase::Fault)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_and_commands_round_trip_through_raw() {
        for raw in 1..=12 {
            assert_eq!(ArmPhase::from_raw(raw).unwrap() as u32, raw);
        }
        assert_eq!(ArmPhase::from_raw(13), None);
        assert_eq!(ArmCommand::from_raw(3), Some(ArmCommand::Rotate));
        assert_eq!(ArmGoal::default().command(), Some(ArmCommand::Stop));
    }

    #[test]
    fn fault_is_seen_from_code_or_phase() {
        let mut s = ArmState::default();
        assert!(!s.is_faulted());
        s.fault_code = 0x0d;
        assert!(s.is_faulted());
        s.fault_code = 0;
        s.phase = ArmPhase::Fault as u32;
        assert!(s.is_faulted());
    }
}
