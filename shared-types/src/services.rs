//! Every iceoryx2 service of the system, in one place.
//!
//! A service name is a contract between processes: change it here and every process follows.
//! Each service has an event service of the same name that its publisher notifies after every
//! send (iceoryx2 subscribers cannot be attached to a WaitSet directly).

use crate::header::StageId;

pub const CAMERA_POINTS: &str = "camera/points";
pub const PERCEPTION_OBJECTS: &str = "perception/objects";
pub const PERCEPTION_TRACKED: &str = "perception/tracked";
pub const GRASP_POSE: &str = "grasp/pose";
pub const ARM_GOAL: &str = "arm/goal";
pub const ARM_STATE: &str = "arm/state";
/// The supervisor's heartbeat to the arm (`Heartbeat`); the arm stops without it.
pub const ARM_HEARTBEAT: &str = "arm/heartbeat";
/// Emergency stop for the arm from any client (`EmergencyStop`), served by a thread of its own.
pub const ARM_EMERGENCY_STOP: &str = "arm/emergency_stop";
pub const SUPERVISOR_STATE: &str = "supervisor/state";
/// The model of a complete session (`ReconstructRequest` → `ReconstructReply`).
pub const RECONSTRUCT_REQUEST: &str = "reconstruct/request";
/// The reconstruction job's progress (`ReconstructStatus`).
pub const RECONSTRUCT_STATUS: &str = "reconstruct/status";
/// Simulation only: true labels per pixel and true object poses beside each frame.
pub const SIM_TRUTH: &str = "sim/truth";
/// The emulated Schunk modules' positions (`ModuleStates`), from `autodidact-schunk-sim`.
pub const SIM_ARM_MODULES: &str = "sim/arm_modules";
/// Fault injection into `autodidact-schunk-sim` (`FaultCommand`).
pub const SIM_SCHUNK_FAULTS: &str = "sim/schunk_faults";
/// Each process's health (`ProcessHealth`) on `health/<process>`, once a second.
pub const HEALTH_PREFIX: &str = "health/";

/// How a service's payload is shaped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PayloadKind {
    /// `[PointXYZRGB]` slice with the named user header.
    Cloud { header: &'static str },
    /// `[u16]` label image with the named user header.
    Labels { header: &'static str },
    /// One fixed-size message of the named type.
    Message { payload: &'static str },
    /// Request-response: one fixed-size request and one fixed-size response.
    RequestResponse {
        request: &'static str,
        response: &'static str,
    },
}

/// What a service carries and who publishes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceInfo {
    pub name: &'static str,
    pub payload: PayloadKind,
    pub producer: StageId,
    pub description: &'static str,
}

/// All services, in pipeline order.
pub const ALL: &[ServiceInfo] = &[
    ServiceInfo {
        name: CAMERA_POINTS,
        payload: PayloadKind::Cloud {
            header: "CloudHeader",
        },
        producer: StageId::Capture,
        description: "organized 640x480 clouds in the base frame, invalid pixels NaN",
    },
    ServiceInfo {
        name: PERCEPTION_OBJECTS,
        payload: PayloadKind::Message {
            payload: "ObjectList",
        },
        producer: StageId::Perception,
        description: "every segmented object of a frame",
    },
    ServiceInfo {
        name: PERCEPTION_TRACKED,
        payload: PayloadKind::Cloud {
            header: "TrackedHeader",
        },
        producer: StageId::Perception,
        description: "full-resolution crop of the tracked object and its track",
    },
    ServiceInfo {
        name: GRASP_POSE,
        payload: PayloadKind::Message {
            payload: "GraspResult",
        },
        producer: StageId::Grasp,
        description: "grasp pose, verdict and quality for the tracked object",
    },
    ServiceInfo {
        name: ARM_GOAL,
        payload: PayloadKind::RequestResponse {
            request: "ArmGoal",
            response: "ArmGoalReply",
        },
        producer: StageId::Supervisor,
        description: "goals for the arm controller (request-response: accepted or refused)",
    },
    ServiceInfo {
        name: ARM_HEARTBEAT,
        payload: PayloadKind::Message {
            payload: "Heartbeat",
        },
        producer: StageId::Supervisor,
        description: "the supervisor's heartbeat; the arm stops without it",
    },
    ServiceInfo {
        name: ARM_EMERGENCY_STOP,
        payload: PayloadKind::Message {
            payload: "EmergencyStop",
        },
        producer: StageId::Tool,
        description: "emergency stop of every arm module, from any client",
    },
    ServiceInfo {
        name: ARM_STATE,
        payload: PayloadKind::Message {
            payload: "ArmState",
        },
        producer: StageId::Arm,
        description: "joint state, sequence phase and faults of the arm",
    },
    ServiceInfo {
        name: SUPERVISOR_STATE,
        payload: PayloadKind::Message {
            payload: "SupervisorState",
        },
        producer: StageId::Supervisor,
        description: "scheduler state machine phase and view count",
    },
    ServiceInfo {
        name: RECONSTRUCT_REQUEST,
        payload: PayloadKind::RequestResponse {
            request: "ReconstructRequest",
            response: "ReconstructReply",
        },
        producer: StageId::Supervisor,
        description: "build the model of a complete session folder (request-response)",
    },
    ServiceInfo {
        name: RECONSTRUCT_STATUS,
        payload: PayloadKind::Message {
            payload: "ReconstructStatus",
        },
        producer: StageId::Reconstruct,
        description: "reconstruction job: working, done (model folder) or failed (reason)",
    },
    ServiceInfo {
        name: SIM_TRUTH,
        payload: PayloadKind::Labels {
            header: "TruthHeader",
        },
        producer: StageId::Capture,
        description: "simulation ground truth: label per pixel and true object poses",
    },
    ServiceInfo {
        name: SIM_ARM_MODULES,
        payload: PayloadKind::Message {
            payload: "ModuleStates",
        },
        producer: StageId::Arm,
        description: "emulated Schunk modules: positions, velocities, faults (autodidact-schunk-sim)",
    },
    ServiceInfo {
        name: SIM_SCHUNK_FAULTS,
        payload: PayloadKind::Message {
            payload: "FaultCommand",
        },
        producer: StageId::Tool,
        description: "faults to inject into autodidact-schunk-sim",
    },
];

/// Looks a service up by name.
pub fn info(name: &str) -> Option<&'static ServiceInfo> {
    ALL.iter().find(|s| s.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn service_names_are_unique_and_found() {
        for (i, a) in ALL.iter().enumerate() {
            assert!(ALL[i + 1..].iter().all(|b| b.name != a.name), "{}", a.name);
            assert_eq!(info(a.name), Some(a));
        }
        assert!(info("camera/nope").is_none());
    }
}
