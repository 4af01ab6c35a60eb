//! `config/arm.toml`: the arm controller's bus, limits, safety envelope and sequence
//! parameters; `[kinematics]` is the LWA 4D model of `libs/kinematics`. Every key is optional;
//! the defaults are the Care-O-bot 3.9 arm over the shared-memory bus of the emulator.

use std::path::Path;

use kinematics::{ARM_DOF, Joints, KinematicsConfig};
use serde::{Deserialize, Serialize};
use shared_types::config::{ConfigError, Validate, Validator};

use crate::trajectory::MotionLimits;

/// The whole file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmConfig {
    pub kinematics: KinematicsConfig,
    pub bus: BusConfig,
    pub motion: MotionConfig,
    pub safety: SafetyConfig,
    pub sequence: SequenceConfig,
    pub service: ServiceConfig,
}

impl ArmConfig {
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        shared_types::config::load(file)
    }

    pub fn parse(text: &str, file: &Path) -> Result<Self, ConfigError> {
        shared_types::config::parse(text, file)
    }
}

/// Where the modules are and how they are driven (CANopen CiA 402, hardware reference 1.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BusConfig {
    /// `shm:NAME` (the emulator's shared-memory bus) or a SocketCAN interface (`can0`, `vcan0`).
    pub bus: String,
    /// CAN node ids of arm_1 … arm_7 (cob3-9: 3–9).
    pub joint_nodes: [u8; ARM_DOF],
    /// CAN node id of the PG70 (cob3-9: 10).
    pub gripper_node: u8,
    /// SYNC period (ms); the trajectories are sampled at it. cob3-9: 10.
    pub sync_period_ms: u64,
    /// How long to wait for the modules' boot-up after the start-up reset (ms).
    pub boot_timeout_ms: u64,
    /// SDO reply timeout (ms).
    pub sdo_timeout_ms: u64,
    /// Heartbeat consumer time per module (ms): a module silent this long is a fault.
    pub heartbeat_timeout_ms: u64,
}

impl Default for BusConfig {
    fn default() -> Self {
        Self {
            bus: "shm:arm".into(),
            joint_nodes: [3, 4, 5, 6, 7, 8, 9],
            gripper_node: 10,
            sync_period_ms: 10,
            boot_timeout_ms: 5000,
            sdo_timeout_ms: 100,
            heartbeat_timeout_ms: 500,
        }
    }
}

/// How fast the planner may move (see [`MotionLimits`]), and the gripper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    /// Fraction of each joint's velocity limit (`[kinematics.joints]`) the plans use.
    pub velocity_scale: f64,
    /// Fraction of each joint's acceleration limit.
    pub acceleration_scale: f64,
    pub linear_speed_m_s: f64,
    pub linear_acceleration_m_s2: f64,
    pub angular_speed_rad_s: f64,
    pub angular_acceleration_rad_s2: f64,
    /// Controlled stop (Stop, heartbeat loss): the motion slows to rest along its path in this
    /// time (s).
    pub stop_time_s: f64,
    /// Jaw speed when opening (m/s); the PG70 does 0.083 at most.
    pub gripper_speed_m_s: f64,
    /// Jaw speed when closing on an object (m/s): slow, so contact is gentle, and slow
    /// enough that the jaws follow the set-point within `sequence.press_offset_m`.
    pub gripper_close_speed_m_s: f64,
    /// A motion step ends when every joint is within this of the segment's end (rad) …
    pub goal_tolerance_rad: f64,
    /// … at most this long after its last set-point (s), else the step fails (the
    /// Care-O-bot trajectory controller's goal_time is 0.6 s).
    pub goal_time_s: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        let l = MotionLimits::default();
        Self {
            velocity_scale: l.velocity_scale,
            acceleration_scale: l.acceleration_scale,
            linear_speed_m_s: l.linear_speed_m_s,
            linear_acceleration_m_s2: l.linear_acceleration_m_s2,
            angular_speed_rad_s: l.angular_speed_rad_s,
            angular_acceleration_rad_s2: l.angular_acceleration_rad_s2,
            stop_time_s: 0.4,
            gripper_speed_m_s: 0.04,
            gripper_close_speed_m_s: 0.02,
            goal_tolerance_rad: 0.005,
            goal_time_s: 1.0,
        }
    }
}

impl MotionConfig {
    pub fn limits(&self) -> MotionLimits {
        MotionLimits {
            velocity_scale: self.velocity_scale,
            acceleration_scale: self.acceleration_scale,
            linear_speed_m_s: self.linear_speed_m_s,
            linear_acceleration_m_s2: self.linear_acceleration_m_s2,
            angular_speed_rad_s: self.angular_speed_rad_s,
            angular_acceleration_rad_s2: self.angular_acceleration_rad_s2,
        }
    }
}

/// What the arm refuses before any frame is sent (see [`crate::safety`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyConfig {
    /// The box (base frame, m) every Cartesian target of a sequence must be inside.
    pub workspace_min_m: [f64; 3],
    pub workspace_max_m: [f64; 3],
    /// The table top: height and rectangle (base frame, m), as the simulated scene has it.
    pub table_top_z_m: f64,
    pub table_center_m: [f64; 2],
    pub table_size_m: [f64; 2],
    /// Lowest the TCP (the fingertips' midpoint) may go above the table top (m).
    pub tcp_clearance_m: f64,
    /// Lowest a joint frame (wrist, elbow, …) may go above the table top where it is over the
    /// table (m).
    pub link_clearance_m: f64,
    /// The supervisor's heartbeat must be younger than this to start a motion, and a motion
    /// stops when it gets older (ms).
    pub heartbeat_timeout_ms: u64,
    /// The longest a goal may take unless it says otherwise (ms).
    pub goal_timeout_ms: u64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            workspace_min_m: [0.25, -0.6, 0.5],
            workspace_max_m: [1.2, 0.6, 1.3],
            table_top_z_m: 0.5,
            table_center_m: [0.9, 0.0],
            table_size_m: [1.0, 1.2],
            tcp_clearance_m: 0.003,
            link_clearance_m: 0.05,
            heartbeat_timeout_ms: 500,
            goal_timeout_ms: 180_000,
        }
    }
}

/// The grasp execution sequence (thesis 3.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SequenceConfig {
    /// Δz_sup (eq. 3.1): the support point is this far above the grasp TCP (m).
    pub support_height_m: f64,
    /// How far the object is lifted before it is turned (m).
    pub lift_height_m: f64,
    /// ε of 3.2: the object is put down at the grasp height plus this, so it is not squeezed
    /// into the table (m).
    pub place_offset_m: f64,
    /// The idle pose (rad): the arm out of the camera's view (fig. 3.6). Default: the LWA 4D
    /// stretched along its mount axis, as the thesis' "arm is stretched out".
    pub idle_joints: Joints,
    /// Jaw opening before the descent when the goal gives none (m).
    pub pregrasp_opening_m: f64,
    /// Added to a goal's opening (m), for the approach.
    pub opening_margin_m: f64,
    /// The widest the jaws open (m): PG70 69 mm between the jaws (hardware reference 2.4).
    pub max_opening_m: f64,
    /// The jaws closing below this (m) means nothing is between them: the close step fails.
    pub min_grip_width_m: f64,
    /// While closing, the set-point leads the measured jaws by at most this (m): against an
    /// object the drive presses, never runs into a following error (the emulated PG70 faults
    /// beyond 0.87 mm per 10 ms period). It must exceed how far the free jaws trail the
    /// set-point (about one period at the closing speed: 0.2 mm at 0.02 m/s).
    pub press_offset_m: f64,
    /// GoIdle from a TCP lower than this above the table first rises straight up to it (m),
    /// so the joint-space move cannot sweep through the object.
    pub safe_height_m: f64,
}

impl Default for SequenceConfig {
    fn default() -> Self {
        Self {
            support_height_m: 0.10,
            lift_height_m: 0.08,
            place_offset_m: 0.005,
            idle_joints: [0.0; ARM_DOF],
            pregrasp_opening_m: 0.069,
            opening_margin_m: 0.015,
            max_opening_m: 0.069,
            min_grip_width_m: 0.002,
            press_offset_m: 0.0007,
            safe_height_m: 0.15,
        }
    }
}

/// Service names (the defaults of `shared_types::services`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServiceConfig {
    pub goal: String,
    pub state: String,
    pub heartbeat: String,
    pub emergency_stop: String,
    /// `arm/state` is published at this rate (Hz) and on every step change.
    pub state_rate_hz: f64,
}

impl Default for ServiceConfig {
    fn default() -> Self {
        use shared_types::services as s;
        Self {
            goal: s::ARM_GOAL.into(),
            state: s::ARM_STATE.into(),
            heartbeat: s::ARM_HEARTBEAT.into(),
            emergency_stop: s::ARM_EMERGENCY_STOP.into(),
            state_rate_hz: 25.0,
        }
    }
}

impl Validate for ArmConfig {
    fn validate(&self, v: &mut Validator) {
        for p in self.kinematics.problems() {
            v.problem(&format!("kinematics.{}", p.key), p.value, p.reason);
        }
        v.section("bus", |v| {
            let b = &self.bus;
            if b.bus.trim().is_empty() {
                v.problem(
                    "bus",
                    &b.bus,
                    "name a bus: shm:NAME or a SocketCAN interface",
                );
            }
            let mut nodes: Vec<u8> = b.joint_nodes.to_vec();
            nodes.push(b.gripper_node);
            for n in &nodes {
                if !(1..=127).contains(n) {
                    v.problem("joint_nodes", nodes.clone(), "CANopen node ids are 1..=127");
                    break;
                }
            }
            let mut sorted = nodes.clone();
            sorted.sort_unstable();
            sorted.dedup();
            if sorted.len() != nodes.len() {
                v.problem(
                    "joint_nodes",
                    nodes,
                    "node ids must be distinct (gripper_node included)",
                );
            }
            v.in_range("sync_period_ms", b.sync_period_ms, 1, 255);
            v.in_range("boot_timeout_ms", b.boot_timeout_ms, 10, 600_000);
            v.in_range("sdo_timeout_ms", b.sdo_timeout_ms, 1, 10_000);
            v.in_range("heartbeat_timeout_ms", b.heartbeat_timeout_ms, 20, 60_000);
        });
        v.section("motion", |v| {
            let m = &self.motion;
            v.in_range("velocity_scale", m.velocity_scale, 0.01, 1.0);
            v.in_range("acceleration_scale", m.acceleration_scale, 0.01, 1.0);
            v.in_range("linear_speed_m_s", m.linear_speed_m_s, 0.001, 1.0);
            v.in_range(
                "linear_acceleration_m_s2",
                m.linear_acceleration_m_s2,
                0.001,
                10.0,
            );
            v.in_range("angular_speed_rad_s", m.angular_speed_rad_s, 0.001, 3.0);
            v.in_range(
                "angular_acceleration_rad_s2",
                m.angular_acceleration_rad_s2,
                0.001,
                30.0,
            );
            v.in_range("stop_time_s", m.stop_time_s, 0.02, 5.0);
            v.in_range("gripper_speed_m_s", m.gripper_speed_m_s, 0.001, 0.083);
            v.in_range(
                "gripper_close_speed_m_s",
                m.gripper_close_speed_m_s,
                0.001,
                0.083,
            );
            v.in_range("goal_tolerance_rad", m.goal_tolerance_rad, 0.0001, 0.2);
            v.in_range("goal_time_s", m.goal_time_s, 0.01, 30.0);
        });
        v.section("safety", |v| {
            let s = &self.safety;
            v.finite_within("workspace_min_m", &s.workspace_min_m, 10.0);
            v.finite_within("workspace_max_m", &s.workspace_max_m, 10.0);
            if (0..3).any(|i| s.workspace_min_m[i] >= s.workspace_max_m[i]) {
                v.problem(
                    "workspace_max_m",
                    s.workspace_max_m,
                    format!(
                        "must be above workspace_min_m {:?} on every axis",
                        s.workspace_min_m
                    ),
                );
            }
            v.in_range("table_top_z_m", s.table_top_z_m, -5.0, 5.0);
            v.finite_within("table_center_m", &s.table_center_m, 10.0);
            if !s.table_size_m.iter().all(|d| d.is_finite() && *d > 0.0) {
                v.problem(
                    "table_size_m",
                    s.table_size_m,
                    "both sides must be positive",
                );
            }
            v.in_range("tcp_clearance_m", s.tcp_clearance_m, 0.0, 0.5);
            v.in_range("link_clearance_m", s.link_clearance_m, 0.0, 0.5);
            v.in_range("heartbeat_timeout_ms", s.heartbeat_timeout_ms, 20, 60_000);
            v.in_range("goal_timeout_ms", s.goal_timeout_ms, 100, 3_600_000);
        });
        v.section("sequence", |v| {
            let q = &self.sequence;
            v.in_range("support_height_m", q.support_height_m, 0.01, 0.5);
            v.in_range("lift_height_m", q.lift_height_m, 0.005, 0.5);
            v.in_range("place_offset_m", q.place_offset_m, 0.0, 0.05);
            v.finite_within("idle_joints", &q.idle_joints, 2.0 * std::f64::consts::PI);
            for (i, j) in self.kinematics.joints.iter().enumerate().take(ARM_DOF) {
                let x = q.idle_joints[i];
                if !(x >= j.lower_rad && x <= j.upper_rad) {
                    v.problem(
                        "idle_joints",
                        q.idle_joints,
                        format!(
                            "{} = {x} is outside its limits [{}, {}]",
                            j.name, j.lower_rad, j.upper_rad
                        ),
                    );
                }
            }
            v.in_range("pregrasp_opening_m", q.pregrasp_opening_m, 0.005, 0.1);
            v.in_range("opening_margin_m", q.opening_margin_m, 0.0, 0.05);
            v.in_range("max_opening_m", q.max_opening_m, 0.005, 0.2);
            if q.pregrasp_opening_m > q.max_opening_m {
                v.problem(
                    "pregrasp_opening_m",
                    q.pregrasp_opening_m,
                    format!("must not exceed max_opening_m ({})", q.max_opening_m),
                );
            }
            v.in_range("min_grip_width_m", q.min_grip_width_m, 0.0, 0.05);
            v.in_range("press_offset_m", q.press_offset_m, 0.0, 0.005);
            v.in_range("safe_height_m", q.safe_height_m, 0.0, 1.0);
        });
        v.section("service", |v| {
            let s = &self.service;
            for (k, name) in [
                ("goal", &s.goal),
                ("state", &s.state),
                ("heartbeat", &s.heartbeat),
                ("emergency_stop", &s.emergency_stop),
            ] {
                if name.is_empty() {
                    v.problem(k, name, "must not be empty");
                }
            }
            v.in_range("state_rate_hz", s.state_rate_hz, 0.1, 1000.0);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_file_is_the_defaults() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/arm.toml");
        let c = ArmConfig::load(&file).unwrap();
        assert_eq!(c, ArmConfig::default());
    }

    #[test]
    fn bad_values_are_named() {
        let e = ArmConfig::parse(
            "[safety]\nworkspace_min_m = [1.0, 0.0, 0.0]\nworkspace_max_m = [0.5, 1.0, 1.0]\n\
             [bus]\ngripper_node = 3\n[sequence]\nidle_joints = [0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0]\n",
            Path::new("arm.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("safety.workspace_max_m"), "{e}");
        assert!(e.contains("bus.joint_nodes"), "{e}");
        assert!(e.contains("arm_4_joint"), "{e}");
        let e = ArmConfig::parse("[motion]\nspeed = 1.0\n", Path::new("arm.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("motion") && e.contains("speed"), "{e}");
    }
}
