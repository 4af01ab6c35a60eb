//! `autodidact arm estop | reset | state`: the live arm from a terminal.
//!
//! * `estop` publishes on `arm/emergency_stop` (served by the arm's own thread, not its control
//!   loop) and waits for `arm/state` to confirm `emergency_stopped`;
//! * `reset` sends `reset_fault` on `arm/goal` (the drives stay disabled until a motion goal);
//! * `state` prints the latest `arm/state`.

use std::time::{Duration, Instant};

use serde::Serialize;
use shared_types::clock::monotonic_ns;
use shared_types::msg::FixedText;
use shared_types::msg::arm::{
    ArmCommand, ArmGoal, ArmGoalReply, ArmPhase, ArmState, EmergencyStop, StepStatus,
};
use shared_types::services::{ARM_EMERGENCY_STOP, ARM_GOAL, ARM_STATE};
use transport::{MessagePublisher, MessageSubscriber, Recv, RequestClient, Transport};

/// `arm/state` as JSON.
#[derive(Debug, Serialize)]
pub struct StateOut {
    pub phase: String,
    pub goal_id: u64,
    pub goal_status: String,
    pub step_status: String,
    pub steps_done: u8,
    pub joints_rad: [f32; 7],
    pub gripper_width_m: f32,
    pub holding_object: bool,
    pub tcp: [f32; 3],
    pub orientation: [f32; 4],
    pub fault_code: u32,
    pub fault: String,
}

fn status_name(s: Option<StepStatus>) -> &'static str {
    match s {
        Some(StepStatus::None) => "none",
        Some(StepStatus::Running) => "running",
        Some(StepStatus::Done) => "done",
        Some(StepStatus::Failed) => "failed",
        None => "unknown",
    }
}

impl From<&ArmState> for StateOut {
    fn from(s: &ArmState) -> Self {
        Self {
            phase: s.phase().map_or("unknown", |p| p.name()).into(),
            goal_id: s.goal_id,
            goal_status: status_name(s.goal_status()).into(),
            step_status: status_name(s.step_status()).into(),
            steps_done: s.steps_done,
            joints_rad: s.joint_position_rad,
            gripper_width_m: s.gripper_width_m,
            holding_object: s.holding_object == 1,
            tcp: s.tcp_pose.translation_m,
            orientation: s.tcp_pose.rotation_xyzw,
            fault_code: s.fault_code,
            fault: s.fault_text.as_str().into_owned(),
        }
    }
}

fn latest_state(t: &Transport, wait: Duration) -> Result<ArmState, String> {
    let sub = MessageSubscriber::<ArmState>::new(t, ARM_STATE, wait)
        .map_err(|e| format!("{e} (is autodidact-arm running under this prefix?)"))?;
    match sub.recv_timeout(wait).map_err(|e| e.to_string())? {
        Recv::Data(s) => Ok(sub
            .latest()
            .map_err(|e| e.to_string())?
            .map_or(s.message, |l| l.message)),
        _ => Err(format!("no {ARM_STATE} within {wait:?}")),
    }
}

pub fn state(t: &Transport, json: bool) -> Result<String, String> {
    let s = latest_state(t, Duration::from_secs(2))?;
    let o = StateOut::from(&s);
    if json {
        return serde_json::to_string_pretty(&o).map_err(|e| e.to_string());
    }
    let mut out = format!(
        "phase {} (step {}), goal {} {}, {} steps done\njoints [{}] rad\ngripper {:.1} mm{}\nTCP ({:.3}, {:.3}, {:.3}) m",
        o.phase,
        o.step_status,
        o.goal_id,
        o.goal_status,
        o.steps_done,
        o.joints_rad
            .iter()
            .map(|v| format!("{v:.3}"))
            .collect::<Vec<_>>()
            .join(", "),
        o.gripper_width_m * 1e3,
        if o.holding_object { ", holding" } else { "" },
        o.tcp[0],
        o.tcp[1],
        o.tcp[2],
    );
    if !o.fault.is_empty() {
        out += &format!("\nfault {:#x}: {}", o.fault_code, o.fault);
    }
    Ok(out)
}

/// Emergency stop; `Ok` once the arm reports it (the frames went out before that).
pub fn estop(t: &Transport) -> Result<String, String> {
    let states = MessageSubscriber::<ArmState>::new(t, ARM_STATE, Duration::from_secs(1)).ok();
    let mut p =
        MessagePublisher::<EmergencyStop>::new(t, ARM_EMERGENCY_STOP).map_err(|e| e.to_string())?;
    let sent = p
        .send(EmergencyStop {
            stamp_ns: monotonic_ns(),
            sender: FixedText::new("autodidact arm estop").0,
        })
        .map_err(|e| e.to_string())?;
    if sent.subscribers == 0 {
        return Err(format!(
            "nobody listens on {ARM_EMERGENCY_STOP}: is autodidact-arm running under this prefix? \
             Stop the arm by other means."
        ));
    }
    let Some(states) = states else {
        return Ok("emergency stop sent (no arm/state to confirm it)".into());
    };
    let end = Instant::now() + Duration::from_secs(2);
    while Instant::now() < end {
        if let Ok(Recv::Data(s)) = states.recv_timeout(Duration::from_millis(100))
            && s.message.phase() == Some(ArmPhase::EmergencyStopped)
        {
            return Ok(
                "emergency stop: every module stopped (send `autodidact arm reset` to clear)"
                    .into(),
            );
        }
    }
    Err("emergency stop sent, but arm/state did not confirm it within 2 s".into())
}

pub fn reset(t: &Transport) -> Result<String, String> {
    let c = RequestClient::<ArmGoal, ArmGoalReply>::new(t, ARM_GOAL).map_err(|e| e.to_string())?;
    let r = c
        .request(
            ArmGoal {
                goal_id: monotonic_ns(),
                command: ArmCommand::ResetFault as u32,
                ..Default::default()
            },
            Duration::from_secs(5),
        )
        .map_err(|e| e.to_string())?;
    if r.accepted == 1 {
        Ok("faults reset; the drives stay disabled until a motion goal".into())
    } else {
        Err(format!("reset refused: {}", r.reason.as_str()))
    }
}
