//! `arm/goal` (request-response), `arm/state` and `arm/heartbeat`: what the supervisor asks of
//! the arm, what the arm answers and reports, and the heartbeat without which it does not move
//! (thesis 3.2).

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::{FixedText, Trace};
use crate::pose::Pose;

/// Joints of the Schunk arm (LWA 4D: 7 modules).
pub const ARM_JOINTS: usize = 7;

/// What a client asks for on `arm/goal`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ArmCommand {
    /// Drive to the idle pose (the camera's view clear, thesis fig. 3.6).
    GoIdle = 1,
    /// The first manipulation (thesis fig. 3.1): the grasp sequence without the rotation.
    FirstManipulation = 2,
    /// The grasp execution sequence of thesis 3.2 / fig. 3.2: grasp at `tcp_pose`, lift, turn
    /// by `rotation_rad` about the vertical through the grasp, put down, release, idle.
    Manipulate = 3,
    /// Controlled stop: decelerate along the path and hold; the running goal fails.
    Stop = 4,
    /// Emergency stop: quick stop of every module at once; nothing moves until `ResetFault`.
    EmergencyStop = 5,
    /// Clear a fault or an emergency stop after it was handled.
    ResetFault = 6,
}

impl ArmCommand {
    pub fn from_raw(raw: u32) -> Option<Self> {
        use ArmCommand::*;
        [
            GoIdle,
            FirstManipulation,
            Manipulate,
            Stop,
            EmergencyStop,
            ResetFault,
        ]
        .into_iter()
        .find(|c| *c as u32 == raw)
    }

    /// The command's name in logs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::GoIdle => "go_idle",
            Self::FirstManipulation => "first_manipulation",
            Self::Manipulate => "manipulate",
            Self::Stop => "stop",
            Self::EmergencyStop => "emergency_stop",
            Self::ResetFault => "reset_fault",
        }
    }

    /// Does the command move the arm?
    pub fn moves(self) -> bool {
        matches!(
            self,
            Self::GoIdle | Self::FirstManipulation | Self::Manipulate
        )
    }
}

/// The step the arm is in: the named steps of the grasp execution sequence (thesis 3.2,
/// fig. 3.2 / 3.7, letters A–J) and the controller's own states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ArmPhase {
    /// At rest, nothing to do (after a goal, or at the idle pose).
    Idle = 1,
    /// To the support point above the grasp, Δz_sup higher (eq. 3.1), jaws opened.
    AboveObject = 2,
    /// Straight down to the grasp TCP.
    Descend = 3,
    /// Closing the jaws on the object.
    Close = 4,
    /// Straight up with the object.
    Lift = 5,
    /// Turning the object by 2π/n about the vertical through the grasp.
    Rotate = 6,
    /// Straight down to the grasp height plus ε.
    Lower = 7,
    /// Opening the jaws.
    Release = 8,
    /// Straight up to the support point.
    Retreat = 9,
    /// To the idle pose.
    Homing = 10,
    /// Stopped on request or because the heartbeat stopped; holding position.
    Stopped = 11,
    /// A drive fault, CAN error or failed step; see `fault_code` / `fault_text`.
    Fault = 12,
    /// Drives not enabled: after a start, nothing moves until a goal asks it to.
    Disabled = 13,
    /// Emergency stop: every module quick-stopped; only `ResetFault` is accepted.
    EmergencyStopped = 14,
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
            Disabled,
            EmergencyStopped,
        ]
        .into_iter()
        .find(|p| *p as u32 == raw)
    }

    /// The step's name in logs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Idle => "idle",
            Self::AboveObject => "above_object",
            Self::Descend => "descend",
            Self::Close => "close",
            Self::Lift => "lift",
            Self::Rotate => "rotate",
            Self::Lower => "lower",
            Self::Release => "release",
            Self::Retreat => "retreat",
            Self::Homing => "homing",
            Self::Stopped => "stopped",
            Self::Fault => "fault",
            Self::Disabled => "disabled",
            Self::EmergencyStopped => "emergency_stopped",
        }
    }
}

/// Where the current step (and goal) stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StepStatus {
    None = 0,
    Running = 1,
    Done = 2,
    Failed = 3,
}

impl StepStatus {
    pub fn from_raw(raw: u8) -> Option<Self> {
        match raw {
            0 => Some(Self::None),
            1 => Some(Self::Running),
            2 => Some(Self::Done),
            3 => Some(Self::Failed),
            _ => None,
        }
    }
}

/// The request on `arm/goal`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::ArmGoal")]
#[repr(C)]
pub struct ArmGoal {
    pub trace: Trace,
    /// Id the arm echoes in the reply and in [`ArmState::goal_id`].
    pub goal_id: u64,
    /// Raw [`ArmCommand`].
    pub command: u32,
    /// For `Manipulate`: angle to turn about the vertical (rad), thesis: 2π/n.
    pub rotation_rad: f32,
    /// For `Manipulate` / `FirstManipulation`: the grasp TCP pose (base frame), as
    /// `grasp/pose` gives it (+z the approach, +y the closing axis).
    pub tcp_pose: Pose,
    /// Jaw opening before the descent (m); 0: the gripper's configured pre-grasp opening.
    pub opening_width_m: f32,
    /// Longest time the goal may take (ms); 0: the configured default.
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

/// The response on `arm/goal`: accepted (the arm starts on it) or refused with the reason,
/// before anything moved.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::ArmGoalReply")]
#[repr(C)]
pub struct ArmGoalReply {
    pub trace: Trace,
    pub goal_id: u64,
    /// 1 accepted, 0 refused.
    pub accepted: u8,
    pub reserved: [u8; 7],
    /// Why it was refused (empty when accepted).
    pub reason: FixedText<120>,
}

/// `arm/state`, published periodically and on every step change.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::ArmState")]
#[repr(C)]
pub struct ArmState {
    /// The goal's trace with the arm's stamp appended (in: goal received, out: this state).
    pub trace: Trace,
    pub sequence: u64,
    pub stamp_ns: u64,
    /// Goal being executed or last finished.
    pub goal_id: u64,
    /// Raw [`ArmPhase`].
    pub phase: u32,
    /// 0 = no fault; otherwise a drive (EMCY) or controller fault code, explained in
    /// `fault_text`.
    pub fault_code: u32,
    pub joint_position_rad: [f32; ARM_JOINTS],
    pub joint_velocity_rad_s: [f32; ARM_JOINTS],
    pub gripper_width_m: f32,
    /// 1 when the gripper holds an object (jaws stopped before closing fully).
    pub holding_object: u8,
    /// Raw [`StepStatus`] of the goal: running, done (succeeded), failed.
    pub goal_status: u8,
    /// Raw [`StepStatus`] of the current step (`phase`).
    pub step_status: u8,
    /// Steps of the goal finished so far.
    pub steps_done: u8,
    /// TCP pose from the measured joints (forward kinematics, base frame).
    pub tcp_pose: Pose,
    pub fault_text: FixedText<96>,
}

impl Default for ArmState {
    fn default() -> Self {
        Self {
            trace: Trace::default(),
            sequence: 0,
            stamp_ns: 0,
            goal_id: 0,
            phase: ArmPhase::Disabled as u32,
            fault_code: 0,
            joint_position_rad: [0.0; ARM_JOINTS],
            joint_velocity_rad_s: [0.0; ARM_JOINTS],
            gripper_width_m: 0.0,
            holding_object: 0,
            goal_status: StepStatus::None as u8,
            step_status: StepStatus::None as u8,
            steps_done: 0,
            tcp_pose: Pose::IDENTITY,
            fault_text: FixedText::default(),
        }
    }
}

impl ArmState {
    pub fn phase(&self) -> Option<ArmPhase> {
        ArmPhase::from_raw(self.phase)
    }

    pub fn goal_status(&self) -> Option<StepStatus> {
        StepStatus::from_raw(self.goal_status)
    }

    pub fn step_status(&self) -> Option<StepStatus> {
        StepStatus::from_raw(self.step_status)
    }

    pub fn is_faulted(&self) -> bool {
        self.fault_code != 0
            || matches!(
                self.phase(),
                Some(ArmPhase::Fault | ArmPhase::EmergencyStopped)
            )
    }
}

/// `arm/heartbeat`: the supervisor's "I am alive". The arm stops when it has not seen one for
/// its configured timeout, and refuses to start moving without a recent one.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("autodidact::Heartbeat")]
#[repr(C)]
pub struct Heartbeat {
    pub sequence: u64,
    /// Monotonic ns when sent.
    pub stamp_ns: u64,
    /// Who sends it (for the arm's log).
    pub sender: FixedText<32>,
}

/// `arm/emergency_stop`: stop every module now. Any process may publish it; the arm serves it
/// on a thread of its own, so it does not wait for the control cycle.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("autodidact::EmergencyStop")]
#[repr(C)]
pub struct EmergencyStop {
    /// Monotonic ns when requested (the latency benchmark measures from here).
    pub stamp_ns: u64,
    /// Who asked (for the arm's log).
    pub sender: FixedText<32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_and_commands_round_trip_through_raw() {
        for raw in 1..=14 {
            assert_eq!(ArmPhase::from_raw(raw).unwrap() as u32, raw);
        }
        assert_eq!(ArmPhase::from_raw(15), None);
        assert_eq!(ArmPhase::from_raw(0), None);
        for raw in 1..=6 {
            assert_eq!(ArmCommand::from_raw(raw).unwrap() as u32, raw);
        }
        assert_eq!(ArmCommand::from_raw(7), None);
        assert_eq!(ArmGoal::default().command(), Some(ArmCommand::Stop));
        assert!(ArmCommand::Manipulate.moves() && !ArmCommand::EmergencyStop.moves());
        for raw in 0..=3 {
            assert_eq!(StepStatus::from_raw(raw).unwrap() as u8, raw);
        }
        assert_eq!(StepStatus::from_raw(4), None);
    }

    #[test]
    fn fault_is_seen_from_code_or_phase() {
        let mut s = ArmState::default();
        assert!(!s.is_faulted());
        assert_eq!(s.phase(), Some(ArmPhase::Disabled));
        s.fault_code = 0x0d;
        assert!(s.is_faulted());
        s.fault_code = 0;
        s.phase = ArmPhase::Fault as u32;
        assert!(s.is_faulted());
        s.phase = ArmPhase::EmergencyStopped as u32;
        assert!(s.is_faulted());
    }
}
