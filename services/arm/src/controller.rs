//! The controller: one SYNC period at a time, it runs the current goal's plan step by step,
//! drives the jaws, watches the heartbeat, the goal's deadline and the modules' faults, and
//! reports what it is doing.
//!
//! States (`ArmPhase`): `disabled` after a start (the drives are not enabled: nothing moves
//! until a goal asks for motion) → a step of the sequence while a goal runs → `idle` when it
//! succeeded; `stopped` after a controlled stop (Stop, heartbeat lost, goal timeout, a step
//! that failed); `fault` after a drive fault or a CAN error (every module quick-stopped);
//! `emergency_stopped` after an emergency stop. From `fault` and `emergency_stopped` only
//! `reset_fault` leads out (to `disabled`).
//!
//! A controlled stop slows the motion to rest along its path: the plan's clock runs at a rate
//! σ that falls from 1 to 0 over `stop_time_s`, so the joints decelerate together and stay on
//! the planned path. A fault does not wait for that: the drives are quick-stopped at once.

use std::time::{Duration, Instant};

use kinematics::{ARM_DOF, ArmModel, Joints};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use shared_types::Pose;
use shared_types::clock::monotonic_ns;
use shared_types::msg::FixedText;
use shared_types::msg::arm::{ArmCommand, ArmGoal, ArmGoalReply, ArmPhase, ArmState, StepStatus};
use tracing::{error, info, warn};

use crate::config::ArmConfig;
use crate::drives::{DriveFault, Drives, Feedback, codes};
use crate::safety::SafetyEnvelope;
use crate::sequence::{GripperAction, Plan, Planner, Refusal};

/// Jaws within this of an opening target count as there (m).
const OPEN_TOLERANCE_M: f64 = 0.001;
/// The jaws count as stopped on an object after this many periods without moving.
const STILL_CYCLES: u32 = 10;
/// "Not moving": less than this per period (m) and a velocity actual below this (m/s).
const STILL_M: f64 = 0.00005;
const STILL_M_S: f64 = 0.0005;
/// The jaws must have closed this far before standing still counts as touching the object:
/// the opening is the grasp width plus a margin, so they always travel some way, and a drive
/// that has not started yet (a late SYNC, a loaded machine) is not mistaken for contact.
const MIN_CLOSE_TRAVEL_M: f64 = 0.001;

struct GripperProgress {
    setpoint: f64,
    /// Where the jaws were when the step began.
    start: f64,
    still: u32,
    last: f64,
    started: Instant,
}

struct Running {
    goal_id: u64,
    command: ArmCommand,
    plan: Plan,
    step: usize,
    /// Position in the current step's samples, in periods (fractional while stopping).
    clock: f64,
    gripper: Option<GripperProgress>,
    deadline: Instant,
    /// Controlled stop in progress: σ and why.
    stopping: Option<(f64, String)>,
    /// When the current step's last set-point went out.
    arrive_by: Option<Instant>,
}

/// The arm controller (see the module documentation).
pub struct Controller {
    model: ArmModel,
    safety: SafetyEnvelope,
    config: ArmConfig,
    period_s: f64,
    phase: ArmPhase,
    running: Option<Running>,
    /// Set-points of the last period (joints, jaws); None until the drives are enabled.
    setpoint: Option<(Joints, f64)>,
    feedback: Option<Feedback>,
    heartbeat_at: Option<Instant>,
    fault: Option<DriveFault>,
    goal_id: u64,
    goal_status: StepStatus,
    step_status: StepStatus,
    steps_done: u8,
    holding: bool,
    /// Why the last goal failed without a fault (stop, heartbeat, a failed step).
    last_failure: Option<String>,
    /// A quick stop is owed to the modules: sending it failed (bus-off).
    stop_pending: bool,
    /// Something changed that `arm/state` should report now.
    changed: bool,
    trace: shared_types::msg::Trace,
}

impl Controller {
    pub fn new(model: ArmModel, config: ArmConfig) -> Self {
        Self {
            model,
            safety: SafetyEnvelope::new(config.safety.clone()),
            period_s: config.bus.sync_period_ms as f64 / 1000.0,
            config,
            phase: ArmPhase::Disabled,
            running: None,
            setpoint: None,
            feedback: None,
            heartbeat_at: None,
            fault: None,
            goal_id: 0,
            goal_status: StepStatus::None,
            step_status: StepStatus::None,
            steps_done: 0,
            holding: false,
            last_failure: None,
            stop_pending: false,
            changed: true,
            trace: Default::default(),
        }
    }

    pub fn phase(&self) -> ArmPhase {
        self.phase
    }

    pub fn fault(&self) -> Option<&DriveFault> {
        self.fault.as_ref()
    }

    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    pub fn feedback(&self) -> Option<&Feedback> {
        self.feedback.as_ref()
    }

    pub fn is_busy(&self) -> bool {
        self.running.is_some()
    }

    /// Takes the "report now" flag (a step started or ended, a fault, a goal finished).
    pub fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }

    /// The supervisor's heartbeat arrived.
    pub fn heartbeat(&mut self, now: Instant) {
        self.heartbeat_at = Some(now);
    }

    fn heartbeat_fresh(&self, now: Instant) -> bool {
        let timeout = Duration::from_millis(self.config.safety.heartbeat_timeout_ms);
        self.heartbeat_at
            .is_some_and(|t| now.saturating_duration_since(t) <= timeout)
    }

    fn set_phase(&mut self, phase: ArmPhase) {
        if self.phase != phase {
            self.phase = phase;
            self.changed = true;
        }
    }

    fn planner(&self) -> Planner<'_> {
        Planner {
            model: &self.model,
            safety: &self.safety,
            sequence: &self.config.sequence,
            limits: self.config.motion.limits(),
            period_s: self.period_s,
        }
    }

    /// Plans a goal without running it (for tests and a dry run).
    pub fn plan(&self, goal: &ArmGoal, current: &Joints) -> Result<Plan, Refusal> {
        let planner = self.planner();
        match goal.command() {
            Some(ArmCommand::GoIdle) => planner.go_idle(current),
            Some(c @ (ArmCommand::FirstManipulation | ArmCommand::Manipulate)) => {
                let p = &goal.tcp_pose;
                let (t, r) = (
                    p.translation_m.map(f64::from),
                    p.rotation_xyzw.map(f64::from),
                );
                let q = Quaternion::new(r[3], r[0], r[1], r[2]);
                let norm = q.norm();
                if (norm - 1.0).abs() >= 1e-3 || !norm.is_finite() {
                    return Err(Refusal::InvalidGoal(format!(
                        "tcp_pose rotation {:?} is not a unit quaternion (norm {norm})",
                        p.rotation_xyzw
                    )));
                }
                let grasp = Isometry3::from_parts(
                    Translation3::new(t[0], t[1], t[2]),
                    UnitQuaternion::from_quaternion(q),
                );
                let rotation =
                    (c == ArmCommand::Manipulate).then_some(f64::from(goal.rotation_rad));
                planner.manipulation(current, &grasp, rotation, f64::from(goal.opening_width_m))
            }
            _ => Err(Refusal::InvalidGoal("not a motion command".into())),
        }
    }

    fn reply(goal: &ArmGoal, accepted: bool, reason: &str) -> ArmGoalReply {
        ArmGoalReply {
            trace: goal.trace,
            goal_id: goal.goal_id,
            accepted: u8::from(accepted),
            reason: FixedText::new(reason).0,
            ..Default::default()
        }
    }

    /// A request on `arm/goal`: accepted (and started) or refused with the reason. Refusals
    /// send nothing to the modules.
    pub fn handle_goal(
        &mut self,
        goal: &ArmGoal,
        drives: &mut dyn Drives,
        now: Instant,
    ) -> ArmGoalReply {
        let Some(command) = goal.command() else {
            let r = format!("unknown command {}", goal.command);
            warn!(goal = goal.goal_id, "refused: {r}");
            return Self::reply(goal, false, &r);
        };
        let refuse = |why: String| {
            warn!(
                goal = goal.goal_id,
                command = command.name(),
                "refused: {why}"
            );
            Self::reply(goal, false, &why)
        };
        match command {
            ArmCommand::EmergencyStop => {
                self.emergency_stop(drives, "emergency stop requested on arm/goal");
                Self::reply(goal, true, "")
            }
            ArmCommand::Stop => {
                self.begin_stop("stop requested".into());
                Self::reply(goal, true, "")
            }
            ArmCommand::ResetFault => {
                if self.running.is_some() {
                    return refuse("a goal is running; stop it first".into());
                }
                match drives.reset() {
                    Ok(()) => {
                        info!("faults reset; drives disabled until the next motion goal");
                        self.fault = None;
                        self.stop_pending = false;
                        self.setpoint = None;
                        self.set_phase(ArmPhase::Disabled);
                        self.changed = true;
                        Self::reply(goal, true, "")
                    }
                    Err(e) => refuse(format!("reset failed: {e}")),
                }
            }
            ArmCommand::GoIdle | ArmCommand::FirstManipulation | ArmCommand::Manipulate => {
                if let Some(f) = &self.fault {
                    return refuse(format!("in fault ({f}); send reset_fault first"));
                }
                if self.phase == ArmPhase::EmergencyStopped {
                    return refuse("emergency stopped; send reset_fault first".into());
                }
                if let Some(r) = &self.running {
                    return refuse(format!(
                        "busy with goal {} ({})",
                        r.goal_id,
                        self.phase.name()
                    ));
                }
                if !self.heartbeat_fresh(now) {
                    return refuse(format!(
                        "no heartbeat on arm/heartbeat within {} ms: the arm does not move \
                         without its supervisor",
                        self.config.safety.heartbeat_timeout_ms
                    ));
                }
                let Some(fb) = self.feedback else {
                    return refuse("no position feedback from the modules yet".into());
                };
                let planning = Instant::now();
                let plan = match self.plan(goal, &fb.joints) {
                    Ok(p) => p,
                    Err(e) => return refuse(e.to_string()),
                };
                let plan_ms = planning.elapsed().as_secs_f64() * 1e3;
                if !drives.enabled() {
                    if let Err(e) = drives.enable() {
                        let why = format!("enabling the drives failed: {e}");
                        self.raise_fault(drives, DriveFault::new(codes::ENABLE, why.clone()));
                        return refuse(why);
                    }
                    info!("drives enabled");
                }
                // Hold where the arm is until the first sample.
                if self.setpoint.is_none() {
                    self.setpoint = Some((fb.joints, fb.gripper_m));
                }
                let timeout_ms = if goal.timeout_ms > 0 {
                    u64::from(goal.timeout_ms)
                } else {
                    self.config.safety.goal_timeout_ms
                };
                info!(
                    goal = goal.goal_id,
                    command = command.name(),
                    steps = plan.steps.len(),
                    planned_s = format!("{:.1}", plan.duration_s()),
                    plan_ms = format!("{plan_ms:.1}"),
                    "goal accepted"
                );
                self.goal_id = goal.goal_id;
                self.trace = goal.trace;
                self.last_failure = None;
                self.goal_status = StepStatus::Running;
                self.steps_done = 0;
                self.running = Some(Running {
                    goal_id: goal.goal_id,
                    command,
                    plan,
                    step: 0,
                    clock: 0.0,
                    gripper: None,
                    deadline: now + Duration::from_millis(timeout_ms),
                    stopping: None,
                    arrive_by: None,
                });
                self.start_step(now);
                Self::reply(goal, true, "")
            }
        }
    }

    fn start_step(&mut self, now: Instant) {
        let Some(r) = &mut self.running else { return };
        let step = &r.plan.steps[r.step];
        r.clock = 0.0;
        r.arrive_by = None;
        r.gripper = step.gripper.map(|_| GripperProgress {
            setpoint: self.setpoint.map_or(0.0, |s| s.1),
            start: self.feedback.map_or(0.0, |f| f.gripper_m),
            still: 0,
            last: self.feedback.map_or(0.0, |f| f.gripper_m),
            started: now,
        });
        if matches!(step.gripper, Some(GripperAction::Open { .. })) {
            self.holding = false;
        }
        let phase = step.phase;
        info!(
            goal = r.goal_id,
            step = phase.name(),
            planned_s = format!("{:.2}", step.motion.duration_s()),
            "step started"
        );
        self.step_status = StepStatus::Running;
        self.set_phase(phase);
        self.changed = true;
    }

    /// Starts a controlled stop of the running goal (no-op without one).
    pub fn begin_stop(&mut self, why: String) {
        if let Some(r) = &mut self.running
            && r.stopping.is_none()
        {
            warn!(goal = r.goal_id, "stopping: {why}");
            r.stopping = Some((1.0, why));
        }
    }

    fn finish_goal(&mut self, ok: bool, why: Option<String>) {
        let Some(r) = self.running.take() else { return };
        if ok {
            info!(
                goal = r.goal_id,
                command = r.command.name(),
                "goal succeeded"
            );
            self.goal_status = StepStatus::Done;
            self.set_phase(ArmPhase::Idle);
        } else {
            let why = why.unwrap_or_default();
            warn!(
                goal = r.goal_id,
                step = self.phase.name(),
                "goal failed: {why}"
            );
            self.goal_status = StepStatus::Failed;
            self.step_status = StepStatus::Failed;
            if self.fault.is_none() && self.phase != ArmPhase::EmergencyStopped {
                self.last_failure = Some(why);
                self.set_phase(ArmPhase::Stopped);
            }
        }
        self.changed = true;
    }

    fn raise_fault(&mut self, drives: &mut dyn Drives, fault: DriveFault) {
        error!("fault: {fault}; every module quick-stopped");
        if let Err(e) = drives.emergency_stop() {
            error!("quick stop after the fault failed too: {e}; retrying every period");
            self.stop_pending = true;
        }
        self.setpoint = None;
        let why = fault.to_string();
        self.fault = Some(fault);
        self.finish_goal(false, Some(why));
        self.set_phase(ArmPhase::Fault);
        self.changed = true;
    }

    /// Emergency stop: every module quick-stopped and NMT-stopped at once.
    pub fn emergency_stop(&mut self, drives: &mut dyn Drives, why: &str) {
        error!("emergency stop: {why}");
        if let Err(e) = drives.emergency_stop() {
            error!("emergency stop frames: {e}; retrying every period");
            self.stop_pending = true;
        }
        self.mark_emergency_stopped(why);
    }

    /// The modules were emergency-stopped by someone else (the e-stop thread): stop sending.
    pub fn mark_emergency_stopped(&mut self, why: &str) {
        self.setpoint = None;
        self.finish_goal(false, Some(format!("emergency stop: {why}")));
        self.set_phase(ArmPhase::EmergencyStopped);
        self.changed = true;
    }

    /// The joints at `clock` periods into `samples` (linear between samples).
    fn sample_at(start: &Joints, samples: &[Joints], clock: f64) -> Joints {
        if samples.is_empty() {
            return *start;
        }
        let k = clock.floor();
        let frac = clock - k;
        let k = k as usize;
        let at = |i: usize| -> &Joints {
            if i == 0 {
                start
            } else {
                &samples[(i - 1).min(samples.len() - 1)]
            }
        };
        let (a, b) = (at(k), at(k + 1));
        std::array::from_fn(|i| a[i] + frac * (b[i] - a[i]))
    }

    /// One SYNC period: compute the set-points, exchange them with the modules, advance.
    pub fn tick(&mut self, drives: &mut dyn Drives, now: Instant) {
        // A quick stop that could not be sent (bus-off) goes out as soon as the bus takes it.
        if self.stop_pending && drives.emergency_stop().is_ok() {
            info!("the pending quick stop reached the bus");
            self.stop_pending = false;
        }
        for f in drives.faults() {
            if self.fault.is_none() && self.phase != ArmPhase::EmergencyStopped {
                self.raise_fault(drives, f);
            } else {
                warn!("{f}");
            }
        }
        if self.running.is_some() {
            if !self.heartbeat_fresh(now) {
                self.begin_stop(format!(
                    "no heartbeat on arm/heartbeat for {} ms",
                    self.config.safety.heartbeat_timeout_ms
                ));
            }
            if self.running.as_ref().is_some_and(|r| now >= r.deadline) {
                self.begin_stop("the goal's timeout passed".into());
            }
        }
        let setpoint = self.next_setpoint();
        let sent = setpoint.filter(|_| drives.enabled());
        match drives.cycle(sent.as_ref().map(|(q, g)| (q, *g))) {
            Ok(fb) => {
                self.feedback = Some(fb);
                if sent.is_some() {
                    self.setpoint = sent;
                }
            }
            Err(f) => {
                if self.fault.is_none() && self.phase != ArmPhase::EmergencyStopped {
                    self.raise_fault(drives, f);
                }
                return;
            }
        }
        self.advance(now);
    }

    fn next_setpoint(&mut self) -> Option<(Joints, f64)> {
        let (hold_q, hold_g) = self.setpoint?;
        let fb = self.feedback?;
        let cfg = &self.config;
        let Some(r) = &mut self.running else {
            // Holding: keep pressing on a held object, else keep the jaws where they are.
            let g = if self.holding {
                (fb.gripper_m - cfg.sequence.press_offset_m).max(0.0)
            } else {
                hold_g
            };
            return Some((hold_q, g));
        };
        let step = &r.plan.steps[r.step];
        let rate = r.stopping.as_ref().map_or(1.0, |s| s.0);
        r.clock = (r.clock + rate).min(step.motion.samples.len() as f64);
        let q = Self::sample_at(&step.motion.start, &step.motion.samples, r.clock);
        let dt = self.period_s;
        let g = match (&mut r.gripper, step.gripper) {
            (Some(_), _) if r.stopping.is_some() => fb.gripper_m,
            (Some(p), Some(GripperAction::Open { width_m })) => {
                let d = width_m - p.setpoint;
                let max = cfg.motion.gripper_speed_m_s * dt;
                p.setpoint += d.clamp(-max, max);
                p.setpoint
            }
            (Some(p), Some(GripperAction::Close)) => {
                let ramp = p.setpoint - cfg.motion.gripper_close_speed_m_s * dt;
                p.setpoint = ramp
                    .max(fb.gripper_m - cfg.sequence.press_offset_m)
                    .max(0.0);
                p.setpoint
            }
            _ if self.holding => (fb.gripper_m - cfg.sequence.press_offset_m).max(0.0),
            _ => hold_g,
        };
        if let Some((sigma, _)) = &mut r.stopping {
            *sigma -= dt / cfg.motion.stop_time_s;
        }
        Some((q, g))
    }

    /// After a period: is the step done, did it fail, did the stop come to rest?
    fn advance(&mut self, now: Instant) {
        let Some(fb) = self.feedback else { return };
        let seq = self.config.sequence.clone();
        let speed = self.config.motion.clone();
        let Some(r) = &mut self.running else { return };
        if let Some((sigma, why)) = &r.stopping
            && *sigma <= 0.0
        {
            let why = format!("stopped: {why}");
            self.finish_goal(false, Some(why));
            return;
        }
        if r.stopping.is_some() {
            return;
        }
        let step = &r.plan.steps[r.step];
        let mut failed = None;
        let motion_done = if r.clock < step.motion.samples.len() as f64 {
            false
        } else {
            // The set-points are all out; the step ends when the joints are there.
            let end = step.motion.end();
            let worst = (0..ARM_DOF)
                .map(|i| ((fb.joints[i] - end[i]).abs(), i))
                .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
            let arrived = worst.0 <= speed.goal_tolerance_rad;
            let since = r.arrive_by.get_or_insert(now);
            if !arrived && now.duration_since(*since).as_secs_f64() > speed.goal_time_s {
                failed = Some(format!(
                    "the arm did not reach the end of the step: {} is at {:.4} rad, {:.4} rad \
                     off the commanded {:.4}, {:.1} s after the last set-point",
                    self.model.joints()[worst.1].name,
                    fb.joints[worst.1],
                    worst.0,
                    self.setpoint.map_or(f64::NAN, |s| s.0[worst.1]),
                    speed.goal_time_s
                ));
            }
            arrived
        };
        let gripper_done = match (&mut r.gripper, step.gripper) {
            (None, _) | (_, None) => true,
            (Some(p), Some(GripperAction::Open { width_m })) => {
                let ramp_s = (width_m - p.last).abs() / speed.gripper_speed_m_s;
                if (fb.gripper_m - width_m).abs() <= OPEN_TOLERANCE_M {
                    true
                } else {
                    if now.duration_since(p.started).as_secs_f64() > ramp_s + 2.0 {
                        failed = Some(format!(
                            "the jaws did not open to {:.1} mm (at {:.1} mm)",
                            width_m * 1e3,
                            fb.gripper_m * 1e3
                        ));
                    }
                    false
                }
            }
            (Some(p), Some(GripperAction::Close)) => {
                // Only fresh feedback counts: a period without the gripper's TPDO repeats the
                // old position, which is not the jaws standing still.
                if fb.complete {
                    let moved = (fb.gripper_m - p.last).abs();
                    p.last = fb.gripper_m;
                    let still = moved < STILL_M && fb.gripper_velocity.abs() < STILL_M_S;
                    p.still = if still { p.still + 1 } else { 0 };
                }
                let ramp_s = fb.gripper_m / speed.gripper_close_speed_m_s;
                if fb.gripper_m < seq.min_grip_width_m {
                    failed = Some(format!(
                        "nothing grasped: the jaws closed to {:.1} mm",
                        fb.gripper_m * 1e3
                    ));
                    false
                } else if p.still >= STILL_CYCLES
                    && p.setpoint < fb.gripper_m
                    && p.start - fb.gripper_m >= MIN_CLOSE_TRAVEL_M
                {
                    self.holding = true;
                    info!(
                        width_mm = format!("{:.1}", fb.gripper_m * 1e3),
                        "holding the object"
                    );
                    true
                } else {
                    if now.duration_since(p.started).as_secs_f64() > ramp_s + 5.0 {
                        failed = Some("the jaws did not stop on an object in time".into());
                    }
                    false
                }
            }
        };
        if let Some(why) = failed {
            let phase = self.phase.name();
            self.finish_goal(false, Some(format!("{phase}: {why}")));
            return;
        }
        if !(motion_done && gripper_done) {
            return;
        }
        let Some(r) = &mut self.running else { return };
        info!(goal = r.goal_id, step = self.phase.name(), "step done");
        self.steps_done = self.steps_done.saturating_add(1);
        self.step_status = StepStatus::Done;
        self.changed = true;
        r.step += 1;
        if r.step >= r.plan.steps.len() {
            self.finish_goal(true, None);
        } else {
            self.start_step(now);
        }
    }

    /// The state for `arm/state`.
    pub fn state(&self) -> ArmState {
        let mut s = ArmState {
            trace: self.trace,
            stamp_ns: monotonic_ns(),
            goal_id: self.goal_id,
            phase: self.phase as u32,
            holding_object: u8::from(self.holding),
            goal_status: self.goal_status as u8,
            step_status: self.step_status as u8,
            steps_done: self.steps_done,
            ..Default::default()
        };
        if let Some(fb) = &self.feedback {
            for i in 0..ARM_DOF {
                s.joint_position_rad[i] = fb.joints[i] as f32;
                s.joint_velocity_rad_s[i] = fb.joint_velocity[i] as f32;
            }
            s.gripper_width_m = fb.gripper_m as f32;
            let tcp = self.model.fk(&fb.joints);
            let q = tcp.rotation.quaternion();
            s.tcp_pose = Pose {
                translation_m: [tcp.translation.x, tcp.translation.y, tcp.translation.z]
                    .map(|v| v as f32),
                rotation_xyzw: [q.i, q.j, q.k, q.w].map(|v| v as f32),
            };
        }
        if let Some(f) = &self.fault {
            s.fault_code = f.code;
            s.fault_text = FixedText::new(&f.text).0;
        } else if let Some(t) = &self.last_failure {
            s.fault_text = FixedText::new(t).0;
        }
        s
    }
}
