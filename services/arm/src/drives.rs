//! The modules as the controller sees them: seven joints and a gripper, driven one SYNC
//! period at a time. [`CanOpenDrives`] is the Care-O-bot 3.9's CiA 402 personality over
//! [`schunk::master::canopen::CanOpenMaster`].

use std::time::Duration;

use kinematics::{ARM_DOF, Joints};
use schunk::bus::{CanBus, ControllerError};
use schunk::canopen::NodeId;
use schunk::canopen::nmt::{NmtCommand, NmtTarget};
use schunk::master::canopen::{CanOpenMaster, DeviceUnits, MasterConfig, MasterEvent};

use crate::config::BusConfig;

/// Fault codes of the controller itself (drive faults carry their EMCY code, < 0x10000).
pub mod codes {
    /// The CAN controller or bus failed (bus-off, I/O).
    pub const BUS: u32 = 0x1_0001;
    /// A module stopped sending its heartbeat.
    pub const HEARTBEAT_LOST: u32 = 0x1_0002;
    /// A module did not answer a SYNC for several periods.
    pub const NO_FEEDBACK: u32 = 0x1_0003;
    /// Enabling, resetting or starting the modules failed.
    pub const ENABLE: u32 = 0x1_0004;
    /// A step of the sequence failed (gripper did not open, nothing grasped, timeout).
    pub const STEP: u32 = 0x1_0005;
    /// Emergency stop requested.
    pub const EMERGENCY_STOP: u32 = 0x1_0006;
    /// A drive reported fault without an EMCY code.
    pub const DRIVE: u32 = 0x1_1000;
}

/// A fault of the modules or the bus: a code and what happened, for `arm/state`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{text} (code {code:#x})")]
pub struct DriveFault {
    pub code: u32,
    pub text: String,
}

impl DriveFault {
    pub fn new(code: u32, text: impl Into<String>) -> Self {
        Self {
            code,
            text: text.into(),
        }
    }
}

/// One period's measurements.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Feedback {
    pub joints: Joints,
    pub joint_velocity: Joints,
    pub gripper_m: f64,
    pub gripper_velocity: f64,
    /// Every module answered this period.
    pub complete: bool,
}

/// What the controller needs of the modules.
pub trait Drives {
    /// Start-up: the modules reset and started, nothing enabled (nothing can move).
    fn start(&mut self) -> Result<(), DriveFault>;
    /// Brings every module to operation enabled in interpolated position mode.
    fn enable(&mut self) -> Result<(), DriveFault>;
    fn enabled(&self) -> bool;
    /// One SYNC period: the set-points (joints rad, jaw distance m) if enabled, else none;
    /// returns what the modules reported.
    fn cycle(&mut self, setpoints: Option<(&Joints, f64)>) -> Result<Feedback, DriveFault>;
    /// Quick stop of every module, then NMT stop: nothing moves whatever comes later.
    fn emergency_stop(&mut self) -> Result<(), DriveFault>;
    /// Clears faults and an emergency stop: modules started again, not enabled.
    fn reset(&mut self) -> Result<(), DriveFault>;
    /// The faults noticed since the last call (EMCY, heartbeat loss, controller errors).
    fn faults(&mut self) -> Vec<DriveFault>;
}

/// The CiA 402 modules of the Care-O-bot 3.9 arm on one bus.
pub struct CanOpenDrives<'a> {
    master: CanOpenMaster<'a>,
    joints: [NodeId; ARM_DOF],
    gripper: NodeId,
    boot_timeout: Duration,
    enabled: bool,
    missing_cycles: u32,
    last: Feedback,
}

fn node(id: u8) -> Result<NodeId, DriveFault> {
    NodeId::new(id).map_err(|e| DriveFault::new(codes::ENABLE, format!("node {id}: {e}")))
}

fn master_fault(e: impl std::fmt::Display) -> DriveFault {
    DriveFault::new(codes::ENABLE, e.to_string())
}

impl<'a> CanOpenDrives<'a> {
    pub fn new(bus: &'a dyn CanBus, config: &BusConfig) -> Result<Self, DriveFault> {
        let mut joints = [node(1)?; ARM_DOF];
        for (i, id) in config.joint_nodes.iter().enumerate() {
            joints[i] = node(*id)?;
        }
        let gripper = node(config.gripper_node)?;
        let mut nodes: Vec<(NodeId, DeviceUnits)> = joints
            .iter()
            .map(|n| (*n, DeviceUnits::Millidegree))
            .collect();
        nodes.push((gripper, DeviceUnits::Micrometre));
        let mut mc = MasterConfig::new(nodes);
        mc.sync_period = Duration::from_millis(config.sync_period_ms);
        mc.pdo_timeout = mc.sync_period;
        mc.sdo_timeout = Duration::from_millis(config.sdo_timeout_ms);
        mc.heartbeat_timeout = Duration::from_millis(config.heartbeat_timeout_ms);
        Ok(Self {
            master: CanOpenMaster::new(bus, mc),
            joints,
            gripper,
            boot_timeout: Duration::from_millis(config.boot_timeout_ms),
            enabled: false,
            missing_cycles: 0,
            last: Feedback::default(),
        })
    }

    fn all_nodes(&self) -> Vec<NodeId> {
        let mut v = self.joints.to_vec();
        v.push(self.gripper);
        v
    }

    pub fn master(&mut self) -> &mut CanOpenMaster<'a> {
        &mut self.master
    }
}

impl Drives for CanOpenDrives<'_> {
    fn start(&mut self) -> Result<(), DriveFault> {
        // A reset first: drives left enabled by an earlier run must not follow stale
        // set-points; after the reset they are switch-on-disabled until a goal enables them.
        self.master
            .nmt(NmtCommand::ResetNode, NmtTarget::All)
            .map_err(master_fault)?;
        self.master
            .wait_boot(&self.all_nodes(), self.boot_timeout)
            .map_err(master_fault)?;
        self.master
            .nmt(NmtCommand::Start, NmtTarget::All)
            .map_err(master_fault)?;
        self.enabled = false;
        Ok(())
    }

    fn enable(&mut self) -> Result<(), DriveFault> {
        self.master.enable_all().map_err(master_fault)?;
        self.enabled = true;
        Ok(())
    }

    fn enabled(&self) -> bool {
        self.enabled
    }

    fn cycle(&mut self, setpoints: Option<(&Joints, f64)>) -> Result<Feedback, DriveFault> {
        let mut sp: Vec<(NodeId, f64)> = Vec::with_capacity(ARM_DOF + 1);
        if let Some((q, g)) = setpoints
            && self.enabled
        {
            sp.extend(self.joints.iter().zip(q.iter()).map(|(n, v)| (*n, *v)));
            sp.push((self.gripper, g));
        }
        let report = self.master.sync_cycle(&sp).map_err(|e| {
            let code = match &e {
                schunk::master::canopen::MasterError::Bus(_) => codes::BUS,
                schunk::master::canopen::MasterError::DriveFault { code, .. } => {
                    u32::from(code.0).max(1)
                }
                _ => codes::DRIVE,
            };
            DriveFault::new(code, e.to_string())
        })?;
        let mut fb = self.last;
        for (i, n) in self.joints.iter().enumerate() {
            if let Some(f) = report.nodes.get(n) {
                if let Some(p) = f.position {
                    fb.joints[i] = p;
                }
                if let Some(v) = f.velocity {
                    fb.joint_velocity[i] = v;
                }
            }
        }
        if let Some(f) = report.nodes.get(&self.gripper) {
            if let Some(p) = f.position {
                fb.gripper_m = p;
            }
            if let Some(v) = f.velocity {
                fb.gripper_velocity = v;
            }
        }
        fb.complete = report.complete() && report.nodes.len() == ARM_DOF + 1;
        if fb.complete {
            self.missing_cycles = 0;
        } else {
            self.missing_cycles += 1;
            // One late TPDO is jitter; five periods in a row is a module gone.
            if self.missing_cycles >= 5 && self.enabled {
                let list: Vec<String> = report.missing.iter().map(|n| n.to_string()).collect();
                return Err(DriveFault::new(
                    codes::NO_FEEDBACK,
                    format!(
                        "no feedback from node(s) {} for {} SYNC periods",
                        list.join(", "),
                        self.missing_cycles
                    ),
                ));
            }
        }
        let faulted = report.faulted();
        if let Some(n) = faulted.first() {
            let code = self
                .master
                .node_status(*n)
                .and_then(|s| s.fault)
                .map(|c| u32::from(c.0))
                .unwrap_or(codes::DRIVE);
            return Err(DriveFault::new(code, format!("node {n}: drive in fault")));
        }
        self.last = fb;
        Ok(fb)
    }

    fn emergency_stop(&mut self) -> Result<(), DriveFault> {
        self.enabled = false;
        self.master
            .emergency_stop()
            .map_err(|e| DriveFault::new(codes::BUS, e.to_string()))
    }

    fn reset(&mut self) -> Result<(), DriveFault> {
        self.enabled = false;
        self.master
            .nmt(NmtCommand::Start, NmtTarget::All)
            .map_err(master_fault)?;
        for n in self.all_nodes() {
            self.master.fault_reset(n).map_err(master_fault)?;
        }
        Ok(())
    }

    fn faults(&mut self) -> Vec<DriveFault> {
        self.master
            .events()
            .into_iter()
            .filter_map(|e| match &e {
                MasterEvent::Emergency { code, name, .. } if code.0 != 0 => {
                    Some(DriveFault::new(u32::from(code.0), format!("{e} ({name})")))
                }
                MasterEvent::HeartbeatLost { .. } => {
                    Some(DriveFault::new(codes::HEARTBEAT_LOST, e.to_string()))
                }
                // Bus-off: nothing reaches the modules any more. Error passive, warnings and
                // overruns are logged; the missing-feedback check catches what they cause.
                MasterEvent::Controller(ControllerError::BusOff) => {
                    Some(DriveFault::new(codes::BUS, e.to_string()))
                }
                MasterEvent::Controller(_) => {
                    tracing::warn!("{e}");
                    None
                }
                _ => None,
            })
            .collect()
    }
}
