//! The CANopen master of the Care-O-bot 3.9 arm: NMT, SDO, the SYNC cycle with RPDO1 / TPDO1 /
//! TPDO2, heartbeat consumer, EMCY, and the CiA 402 drive state machine from the master's side
//! (hardware reference 1.4 and 1.5).
//!
//! [`CanOpenMaster`] runs on one [`CanBus`] endpoint, in the caller's thread (the bus is not
//! `Send`), and never spawns: every method that waits (an SDO reply, the TPDOs after a SYNC, a
//! state change) keeps receiving and processes *every* frame that arrives meanwhile, so
//! heartbeats, emergencies and PDOs are never lost while it waits. What it learnt is in
//! [`CanOpenMaster::node_status`] and [`CanOpenMaster::positions`]; what happened is queued for
//! [`CanOpenMaster::events`].
//!
//! A typical session (the ros_canopen sequence of cob3-9):
//!
//! 1. [`CanOpenMaster::wait_boot`] for the boot-up of every node (or reset them with
//!    [`CanOpenMaster::nmt`] `ResetNode` first if they booted before the master started);
//! 2. [`CanOpenMaster::nmt`] `Start` to all (CiA 301 §7.2.8.3.1);
//! 3. [`CanOpenMaster::enable_all`]: interpolated position mode 7, the interpolation period set
//!    to the SYNC period, and the CiA 402 state machine driven to operation enabled over SDO;
//! 4. [`CanOpenMaster::sync_cycle`] every SYNC period with the set-points;
//! 5. [`CanOpenMaster::emergency_stop`] when anything goes wrong.
//!
//! Units: positions are rad for joints and m for the gripper; [`DeviceUnits`] converts them to
//! what the drives' objects hold.

use std::collections::{BTreeMap, VecDeque};
use std::fmt;
use std::time::{Duration, Instant};

use crate::bus::{BusError, CanBus, ControllerError, Received};
use crate::canopen::cia402::{
    self, Controlword, DriveState, ModeOfOperation, NextStep, Statusword,
};
use crate::canopen::emcy::{EmcyCode, ErrorRegister};
use crate::canopen::heartbeat::NmtState;
use crate::canopen::nmt::{NmtCommand, NmtFrame, NmtTarget, Sync};
use crate::canopen::objects;
use crate::canopen::pdo::{MappedPdo, Rpdo1, Tpdo1, Tpdo2};
use crate::canopen::sdo::client::SdoErrorKind;
use crate::canopen::sdo::{
    AbortCode, ObjectAddr, SdoClient, SdoClientError, SdoClientEvent, SdoResponse,
};
use crate::canopen::{CobId, Message, NodeId, PdoNumber, units};
use crate::frame::CanFrame;

/// How a drive's position and velocity objects (0x6064, 0x606B, 0x606C, 0x607A, 0x607D,
/// 0x6081, 0x6083, 0x60C1:01) relate to SI units. Master and emulator share it, so both sides
/// agree by construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeviceUnits {
    /// Joints: millidegree (mdeg/s, mdeg/s²) ↔ rad (rad/s, rad/s²), the ros_canopen default
    /// conversion of reference 1.4 ([`units`], bit for bit).
    Millidegree,
    /// The PG70 gripper's jaw distance: micrometre (µm/s, µm/s²) ↔ m. The reference gives no
    /// conversion for the gripper (ros_canopen's millidegree default means nothing for a jaw
    /// distance); this is the crate's choice: `rint(m · 10⁶)`.
    Micrometre,
}

impl DeviceUnits {
    /// The device value of `si` (rad or m, or their derivatives), rounded half to even; `None`
    /// if `si` is not finite or the result does not fit the drive's i32.
    pub fn to_device(self, si: f64) -> Option<i32> {
        match self {
            Self::Millidegree => units::pos_to_device(si).ok(),
            Self::Micrometre => {
                if !si.is_finite() {
                    return None;
                }
                let d = (si * 1e6).round_ties_even();
                if d < f64::from(i32::MIN) || d > f64::from(i32::MAX) {
                    None
                } else {
                    // In range and integral: the cast is exact.
                    Some(d as i32)
                }
            }
        }
    }

    /// [`Self::to_device`], saturating: NaN gives 0, values beyond the i32 range its ends
    /// (for the emulator, which must always report something).
    pub fn to_device_saturating(self, si: f64) -> i32 {
        match self.to_device(si) {
            Some(v) => v,
            None if si.is_nan() => 0,
            None if si > 0.0 => i32::MAX,
            None => i32::MIN,
        }
    }

    /// The SI value of the device value `v`.
    pub fn from_device(self, v: i32) -> f64 {
        match self {
            Self::Millidegree => units::pos_from_device(v),
            Self::Micrometre => f64::from(v) / 1e6,
        }
    }

    /// The device unit of positions: `"millidegree"` or `"micrometre"`.
    pub const fn device_name(self) -> &'static str {
        match self {
            Self::Millidegree => "millidegree",
            Self::Micrometre => "micrometre",
        }
    }

    /// The SI unit of positions: `"rad"` or `"m"`.
    pub const fn si_name(self) -> &'static str {
        match self {
            Self::Millidegree => "rad",
            Self::Micrometre => "m",
        }
    }
}

/// What a [`CanOpenMaster`] talks to and how patient it is.
#[derive(Debug, Clone, PartialEq)]
pub struct MasterConfig {
    /// The nodes (CiA 402 drives) and their units, in the order they are enabled.
    pub nodes: Vec<(NodeId, DeviceUnits)>,
    /// The SYNC period (cob3-9: 10 ms). [`CanOpenMaster::sync_cycle`] sends SYNC no more often,
    /// and [`CanOpenMaster::enable`] writes it to the interpolation period 0x60C2.
    pub sync_period: Duration,
    /// How long [`CanOpenMaster::sync_cycle`] waits for the TPDOs after a SYNC. Default: the
    /// SYNC period.
    pub pdo_timeout: Duration,
    /// How long an SDO transfer waits for each reply (CiA 301 leaves it to the master).
    pub sdo_timeout: Duration,
    /// How many times a timed-out SDO transfer is tried again (reads and the writes the
    /// master does are idempotent). Aborts are never retried.
    pub sdo_retries: u32,
    /// Heartbeat consumer time: a node whose heartbeat has not been seen for this long is
    /// reported lost (CiA 301 §7.2.8.3.2; monitoring starts with the node's first heartbeat).
    pub heartbeat_timeout: Duration,
    /// How long [`CanOpenMaster::enable`] and [`CanOpenMaster::fault_reset`] wait for the
    /// drive to reach the state asked for.
    pub state_timeout: Duration,
}

impl MasterConfig {
    /// `nodes` with the defaults: SYNC 10 ms (cob3-9), PDO window 10 ms, SDO timeout 1 s with
    /// 2 retries, heartbeat consumer time 500 ms (five producer periods of 100 ms), state
    /// timeout 2 s.
    pub fn new(nodes: impl IntoIterator<Item = (NodeId, DeviceUnits)>) -> Self {
        Self {
            nodes: nodes.into_iter().collect(),
            sync_period: Duration::from_millis(10),
            pdo_timeout: Duration::from_millis(10),
            sdo_timeout: SdoClient::DEFAULT_TIMEOUT,
            sdo_retries: 2,
            heartbeat_timeout: Duration::from_millis(500),
            state_timeout: Duration::from_secs(2),
        }
    }

    /// The Care-O-bot 3.9 arm: joints on nodes 3–9 (millidegree), the PG70 on node 10
    /// (micrometre), with the defaults of [`MasterConfig::new`].
    pub fn cob3_9() -> Self {
        Self::new((3..=10u8).filter_map(|id| {
            let units = if id == 10 {
                DeviceUnits::Micrometre
            } else {
                DeviceUnits::Millidegree
            };
            NodeId::new(id).ok().map(|n| (n, units))
        }))
    }
}

/// Why a master operation failed. Every variant names the node (and object) it concerns.
#[derive(Debug, thiserror::Error)]
pub enum MasterError {
    /// No answer in time: an SDO reply (after the retries), a boot-up, a state change.
    #[error("node {node}: timed out waiting for {what}")]
    Timeout { node: NodeId, what: String },
    /// The drive's SDO server refused the transfer (CiA 301 abort codes).
    #[error("node {node}: SDO transfer of {addr} aborted by the drive with {code}")]
    SdoAbort {
        node: NodeId,
        addr: ObjectAddr,
        code: AbortCode,
    },
    /// The bus itself failed (bus-off, closed, I/O).
    #[error("CAN bus: {0}")]
    Bus(#[from] BusError),
    /// The drive is in fault (CiA 402 fault state): `code` is its last EMCY code or error code
    /// 0x603F, or 0x1000 (generic) if the fault was only seen in the statusword.
    #[error("node {node}: drive in fault, error {code}; call fault_reset, then enable")]
    DriveFault { node: NodeId, code: EmcyCode },
    /// The node is NMT stopped: it takes neither SDO nor PDOs (CiA 301 §7.3.2).
    #[error("node {node}: not NMT operational (stopped); send NMT start first")]
    NotOperational { node: NodeId },
    /// Set-points were given for a drive the master has not enabled, or whose enable an
    /// emergency stop, a fault or a reboot has cancelled.
    #[error(
        "node {node}: drive not enabled (never enabled, or emergency stop, fault or reboot since); call enable first"
    )]
    NotEnabled { node: NodeId },
    /// The node is not in [`MasterConfig::nodes`].
    #[error("node {node} is not one of this master's nodes")]
    UnknownNode { node: NodeId },
    /// A set-point that is not finite or does not fit the drive's i32 in device units.
    #[error("node {node}: set-point {value} {} cannot be sent in {}", units.si_name(), units.device_name())]
    InvalidSetpoint {
        node: NodeId,
        value: f64,
        units: DeviceUnits,
    },
    /// The drive answered something the protocol does not allow here.
    #[error("node {node}: protocol error: {what}")]
    Protocol { node: NodeId, what: String },
}

/// Something the master noticed on the bus, queued for [`CanOpenMaster::events`].
#[derive(Debug, Clone, PartialEq)]
pub enum MasterEvent {
    /// A boot-up message (heartbeat state 0x00, CiA 301 §7.2.8.3.2) from a configured node.
    BootUp { node: NodeId },
    /// An emergency message (CiA 301 §7.2.7) from any node; code 0x0000 means the error was
    /// reset.
    Emergency {
        node: NodeId,
        code: EmcyCode,
        register: ErrorRegister,
        /// The code's name (reference 1.5), or its class for codes without one.
        name: &'static str,
    },
    /// No heartbeat from a configured node for the consumer time.
    HeartbeatLost { node: NodeId, silent_for: Duration },
    /// A heartbeat from a node reported lost.
    HeartbeatRestored { node: NodeId, state: NmtState },
    /// The CAN controller reported an error (error passive, bus-off, overrun, ...).
    Controller(ControllerError),
}

impl fmt::Display for MasterEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BootUp { node } => write!(f, "node {node}: boot-up"),
            Self::Emergency {
                node,
                code,
                register,
                ..
            } => write!(
                f,
                "node {node}: EMCY {code}, error register {:#04X}",
                register.0
            ),
            Self::HeartbeatLost { node, silent_for } => {
                write!(f, "node {node}: heartbeat lost (silent for {silent_for:?})")
            }
            Self::HeartbeatRestored { node, state } => {
                write!(f, "node {node}: heartbeat back ({})", nmt_name(*state))
            }
            Self::Controller(e) => write!(f, "CAN controller: {e:?}"),
        }
    }
}

/// The NMT state's name, as CiA 301 writes it.
pub const fn nmt_name(state: NmtState) -> &'static str {
    match state {
        NmtState::BootUp => "boot-up",
        NmtState::Stopped => "stopped",
        NmtState::Operational => "operational",
        NmtState::PreOperational => "pre-operational",
    }
}

/// What the master knows of one node.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeStatus {
    /// Its units.
    pub units: DeviceUnits,
    /// Its NMT state: from its last heartbeat, or what the master last commanded.
    pub nmt: Option<NmtState>,
    /// When its last heartbeat arrived.
    pub last_heartbeat: Option<Instant>,
    /// Whether its heartbeat is currently reported lost.
    pub heartbeat_lost: bool,
    /// Whether a boot-up was seen since the master started or last reset it.
    pub booted: bool,
    /// The last statusword (TPDO1).
    pub statusword: Option<Statusword>,
    /// The last position actual (TPDO1), SI.
    pub position: Option<f64>,
    /// The last velocity actual (TPDO2), SI per second.
    pub velocity: Option<f64>,
    /// The fault the drive is known to be in (last EMCY code), if any.
    pub fault: Option<EmcyCode>,
    /// Whether [`CanOpenMaster::enable`] brought it to operation enabled and nothing has
    /// cancelled that since.
    pub enabled: bool,
    /// Whether the master stopped it (emergency stop, NMT stop) and has not started, reset
    /// or sent it to pre-operational since. While set, SDO and set-points are refused
    /// whatever its heartbeats say: a heartbeat the node sent before the stop reached it
    /// must not undo the stop.
    pub stop_latched: bool,
    tpdo1_at: Option<Instant>,
    tpdo2_at: Option<Instant>,
    last_setpoint: i32,
}

impl NodeStatus {
    fn new(units: DeviceUnits) -> Self {
        Self {
            units,
            nmt: None,
            last_heartbeat: None,
            heartbeat_lost: false,
            booted: false,
            statusword: None,
            position: None,
            velocity: None,
            fault: None,
            enabled: false,
            stop_latched: false,
            tpdo1_at: None,
            tpdo2_at: None,
            last_setpoint: 0,
        }
    }

    /// The drive state of the last statusword, if it decodes.
    pub fn drive_state(&self) -> Option<DriveState> {
        self.statusword.and_then(|s| s.state().ok())
    }
}

/// One node's answer to one SYNC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeFeedback {
    /// Position actual from this cycle's TPDO1 (rad or m).
    pub position: Option<f64>,
    /// Velocity actual from this cycle's TPDO2 (rad/s or m/s).
    pub velocity: Option<f64>,
    /// Statusword from this cycle's TPDO1.
    pub statusword: Option<Statusword>,
    /// The drive state the statusword encodes.
    pub state: Option<DriveState>,
}

/// What one [`CanOpenMaster::sync_cycle`] brought back.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleReport {
    /// The cycle's number (1 for the first).
    pub cycle: u64,
    /// Every node expected to answer (all configured nodes not known to be NMT stopped).
    pub nodes: BTreeMap<NodeId, NodeFeedback>,
    /// The nodes whose TPDO1 or TPDO2 did not arrive within the PDO window.
    pub missing: Vec<NodeId>,
}

impl CycleReport {
    /// Whether every expected node answered with both TPDOs.
    pub fn complete(&self) -> bool {
        self.missing.is_empty()
    }

    /// The nodes whose statusword reported fault (or fault reaction active).
    pub fn faulted(&self) -> Vec<NodeId> {
        self.nodes
            .iter()
            .filter(|(_, f)| f.statusword.is_some_and(|s| s.fault()))
            .map(|(n, _)| *n)
            .collect()
    }
}

/// At most this many events are kept; older ones are dropped (counted in
/// [`CanOpenMaster::dropped_events`]).
pub const MAX_EVENTS: usize = 1024;

/// Granularity of the waits inside SDO transfers and state changes.
const POLL_STEP: Duration = Duration::from_millis(5);

/// Which way an SDO transfer goes.
#[derive(Clone, Copy)]
enum SdoJob<'d> {
    Read,
    Write(&'d [u8]),
}

/// The CANopen master over one bus endpoint (see the module documentation).
pub struct CanOpenMaster<'a> {
    bus: &'a dyn CanBus,
    config: MasterConfig,
    nodes: BTreeMap<NodeId, NodeStatus>,
    events: VecDeque<MasterEvent>,
    dropped_events: u64,
    cycle: u64,
    last_sync: Option<Instant>,
    /// The slot of the last SYNC: the next is one period later (the period is kept on the
    /// slots, so the RPDOs sent before each SYNC do not make every period longer).
    last_slot: Option<Instant>,
}

impl<'a> CanOpenMaster<'a> {
    /// A master for `config`'s nodes on `bus`. Sends nothing.
    pub fn new(bus: &'a dyn CanBus, config: MasterConfig) -> Self {
        let nodes = config
            .nodes
            .iter()
            .map(|&(n, u)| (n, NodeStatus::new(u)))
            .collect();
        Self {
            bus,
            config,
            nodes,
            events: VecDeque::new(),
            dropped_events: 0,
            cycle: 0,
            last_sync: None,
            last_slot: None,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &MasterConfig {
        &self.config
    }

    /// The configured node ids, ascending.
    pub fn node_ids(&self) -> Vec<NodeId> {
        self.nodes.keys().copied().collect()
    }

    /// What the master knows of `node`.
    pub fn node_status(&self, node: NodeId) -> Option<&NodeStatus> {
        self.nodes.get(&node)
    }

    /// The latest position actual of every node that reported one (rad or m).
    pub fn positions(&self) -> BTreeMap<NodeId, f64> {
        self.nodes
            .iter()
            .filter_map(|(n, s)| s.position.map(|p| (*n, p)))
            .collect()
    }

    /// Takes the queued events, oldest first.
    pub fn events(&mut self) -> Vec<MasterEvent> {
        self.events.drain(..).collect()
    }

    /// How many events were dropped because nobody took them (more than [`MAX_EVENTS`]).
    pub fn dropped_events(&self) -> u64 {
        self.dropped_events
    }

    // ----- bus plumbing -------------------------------------------------------------------

    fn send(&self, frame: &CanFrame) -> Result<(), MasterError> {
        self.bus.send(frame).map_err(MasterError::Bus)
    }

    fn push_event(&mut self, e: MasterEvent) {
        if self.events.len() >= MAX_EVENTS {
            self.events.pop_front();
            self.dropped_events += 1;
        }
        self.events.push_back(e);
    }

    /// Receives once, waiting at most `timeout`: a frame is handed back unprocessed; controller
    /// errors are queued as events; on a timeout (the receive queue is empty, so every
    /// heartbeat that came is counted) the heartbeat consumer is checked.
    fn receive(&mut self, timeout: Duration) -> Result<Option<CanFrame>, MasterError> {
        match self.bus.recv(timeout)? {
            Received::Frame(f) => Ok(Some(f)),
            Received::Error(e) => {
                self.push_event(MasterEvent::Controller(e));
                Ok(None)
            }
            Received::Timeout => {
                self.check_heartbeats(Instant::now());
                Ok(None)
            }
        }
    }

    /// Processes frames until `deadline` (at least whatever is queued now).
    fn poll_until(&mut self, deadline: Instant) -> Result<usize, MasterError> {
        let mut n = 0;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.receive(left)? {
                Some(f) => {
                    self.handle_frame(&f, Instant::now());
                    n += 1;
                }
                // Past the deadline, what was queued is drained: stop at the first empty
                // receive.
                None if left.is_zero() => break,
                None => {}
            }
        }
        self.check_heartbeats(Instant::now());
        Ok(n)
    }

    /// Processes every frame for `timeout` (what is queued now when zero): heartbeats (NMT
    /// state, consumer), EMCY (events), TPDO1/TPDO2 (state, positions). Returns how many
    /// frames came.
    pub fn poll(&mut self, timeout: Duration) -> Result<usize, MasterError> {
        let deadline = Instant::now()
            .checked_add(timeout)
            .unwrap_or_else(Instant::now);
        self.poll_until(deadline)
    }

    /// Takes in one frame (anything but the reply of a running SDO transfer).
    fn handle_frame(&mut self, frame: &CanFrame, now: Instant) {
        // Frames that are not CANopen (another protocol on the bus, noise) are ignored.
        let Ok(msg) = Message::decode(frame) else {
            return;
        };
        match msg {
            Message::Heartbeat(hb) => {
                let Some(st) = self.nodes.get_mut(&hb.node) else {
                    return;
                };
                let mut events = Vec::new();
                if hb.state == NmtState::BootUp {
                    // A node that (re)booted has lost its drive state and parameters.
                    st.booted = true;
                    st.enabled = false;
                    st.fault = None;
                    events.push(MasterEvent::BootUp { node: hb.node });
                }
                if st.heartbeat_lost {
                    st.heartbeat_lost = false;
                    events.push(MasterEvent::HeartbeatRestored {
                        node: hb.node,
                        state: hb.state,
                    });
                }
                st.nmt = Some(hb.state);
                st.last_heartbeat = Some(now);
                for e in events {
                    self.push_event(e);
                }
            }
            Message::Emcy { node, emcy } => {
                if let Some(st) = self.nodes.get_mut(&node) {
                    if emcy.code == EmcyCode::ERROR_RESET {
                        st.fault = None;
                    } else {
                        st.fault = Some(emcy.code);
                        st.enabled = false;
                    }
                }
                let name = emcy.code.name().unwrap_or(emcy.code.class());
                self.push_event(MasterEvent::Emergency {
                    node,
                    code: emcy.code,
                    register: emcy.register,
                    name,
                });
            }
            Message::Pdo {
                cob: CobId::Tpdo(PdoNumber::Pdo1, node),
                frame,
            } => {
                let Some(st) = self.nodes.get_mut(&node) else {
                    return;
                };
                if let Ok((_, t)) = Tpdo1::from_frame(&frame) {
                    st.statusword = Some(t.statusword);
                    st.position = Some(st.units.from_device(t.position));
                    st.tpdo1_at = Some(now);
                    if t.statusword.fault() {
                        st.enabled = false;
                        st.fault.get_or_insert(EmcyCode::GENERIC);
                    }
                }
            }
            Message::Pdo {
                cob: CobId::Tpdo(PdoNumber::Pdo2, node),
                frame,
            } => {
                let Some(st) = self.nodes.get_mut(&node) else {
                    return;
                };
                if let Ok((_, t)) = Tpdo2::from_frame(&frame) {
                    st.velocity = Some(st.units.from_device(t.velocity_actual));
                    st.tpdo2_at = Some(now);
                }
            }
            _ => {}
        }
    }

    /// Heartbeat consumer (CiA 301 §7.2.8.3.2): reports nodes silent for the consumer time.
    fn check_heartbeats(&mut self, now: Instant) {
        let timeout = self.config.heartbeat_timeout;
        let mut lost = Vec::new();
        for (n, st) in &mut self.nodes {
            if let Some(t) = st.last_heartbeat {
                let silent = now.saturating_duration_since(t);
                if !st.heartbeat_lost && silent > timeout {
                    st.heartbeat_lost = true;
                    lost.push(MasterEvent::HeartbeatLost {
                        node: *n,
                        silent_for: silent,
                    });
                }
            }
        }
        for e in lost {
            self.push_event(e);
        }
    }

    fn status(&self, node: NodeId) -> Result<&NodeStatus, MasterError> {
        self.nodes
            .get(&node)
            .ok_or(MasterError::UnknownNode { node })
    }

    /// [`MasterError::NotOperational`] if `node` is NMT stopped, by its heartbeat or by the
    /// master's latched stop.
    fn check_operational(&self, node: NodeId) -> Result<&NodeStatus, MasterError> {
        let st = self.status(node)?;
        if st.stop_latched || st.nmt == Some(NmtState::Stopped) {
            return Err(MasterError::NotOperational { node });
        }
        Ok(st)
    }

    fn status_mut(&mut self, node: NodeId) -> Result<&mut NodeStatus, MasterError> {
        self.nodes
            .get_mut(&node)
            .ok_or(MasterError::UnknownNode { node })
    }

    // ----- NMT ----------------------------------------------------------------------------

    /// Sends NMT `command` to `target` (node 0 = all; CiA 301 §7.2.8.3.1) and records the state
    /// the nodes will be in. Frames already queued are processed first, so that a heartbeat
    /// sent before the command does not overwrite the new state. A reset clears what the
    /// master knew (boot-up, enable, heartbeat monitoring until the next heartbeat).
    pub fn nmt(&mut self, command: NmtCommand, target: NmtTarget) -> Result<(), MasterError> {
        self.poll(Duration::ZERO)?;
        self.send(&NmtFrame { command, target }.to_frame())?;
        self.record_nmt(command, target);
        Ok(())
    }

    /// Records what NMT `command` to `target` leaves the nodes in; a stop is latched
    /// ([`NodeStatus::stop_latched`]) until any other command.
    fn record_nmt(&mut self, command: NmtCommand, target: NmtTarget) {
        for (n, st) in &mut self.nodes {
            if !target.includes(*n) {
                continue;
            }
            st.stop_latched = command == NmtCommand::Stop;
            match command {
                NmtCommand::Start => st.nmt = Some(NmtState::Operational),
                NmtCommand::Stop => st.nmt = Some(NmtState::Stopped),
                NmtCommand::EnterPreOperational => st.nmt = Some(NmtState::PreOperational),
                NmtCommand::ResetNode | NmtCommand::ResetCommunication => {
                    if command == NmtCommand::ResetNode {
                        st.enabled = false;
                        st.fault = None;
                    }
                    st.nmt = None;
                    st.booted = false;
                    st.last_heartbeat = None;
                    st.heartbeat_lost = false;
                }
            }
        }
    }

    /// Waits until every node of `nodes` has sent its boot-up (since the master started, or
    /// since the master last reset it), processing every frame meanwhile. Nodes that booted
    /// before the master listened are not seen: reset them with [`CanOpenMaster::nmt`] first.
    pub fn wait_boot(&mut self, nodes: &[NodeId], timeout: Duration) -> Result<(), MasterError> {
        for &n in nodes {
            self.status(n)?;
        }
        let deadline = Instant::now()
            .checked_add(timeout)
            .unwrap_or_else(Instant::now);
        loop {
            let missing: Vec<NodeId> = nodes
                .iter()
                .copied()
                .filter(|n| !self.nodes.get(n).is_some_and(|s| s.booted))
                .collect();
            let Some(&first) = missing.first() else {
                return Ok(());
            };
            if Instant::now() >= deadline {
                let list: Vec<String> = missing.iter().map(|n| n.to_string()).collect();
                return Err(MasterError::Timeout {
                    node: first,
                    what: format!("boot-up (no boot-up from nodes {})", list.join(", ")),
                });
            }
            let step = deadline.min(Instant::now() + POLL_STEP);
            self.poll_until(step)?;
        }
    }

    // ----- SDO ----------------------------------------------------------------------------

    /// Reads object `addr` of `node` (CiA 301 §7.2.4: expedited or segmented upload), retrying
    /// timeouts [`MasterConfig::sdo_retries`] times.
    pub fn sdo_read(&mut self, node: NodeId, addr: ObjectAddr) -> Result<Vec<u8>, MasterError> {
        self.sdo(node, addr, SdoJob::Read)
    }

    /// Writes `data` to object `addr` of `node` (expedited for 1–4 bytes, segmented beyond),
    /// retrying timeouts [`MasterConfig::sdo_retries`] times.
    pub fn sdo_write(
        &mut self,
        node: NodeId,
        addr: ObjectAddr,
        data: &[u8],
    ) -> Result<(), MasterError> {
        self.sdo(node, addr, SdoJob::Write(data)).map(|_| ())
    }

    fn sdo(
        &mut self,
        node: NodeId,
        addr: ObjectAddr,
        job: SdoJob<'_>,
    ) -> Result<Vec<u8>, MasterError> {
        self.check_operational(node)?;
        let mut attempt = 0;
        loop {
            match self.sdo_once(node, addr, job) {
                Err(MasterError::Timeout { .. }) if attempt < self.config.sdo_retries => {
                    attempt += 1;
                }
                other => return other,
            }
        }
    }

    /// One SDO transfer, processing every other frame while it waits.
    fn sdo_once(
        &mut self,
        node: NodeId,
        addr: ObjectAddr,
        job: SdoJob<'_>,
    ) -> Result<Vec<u8>, MasterError> {
        // Whatever is queued predates the request: take it in first, so that an old reply of
        // the same object (a backlog, a transfer that timed out) is not taken for the answer.
        self.poll(Duration::ZERO)?;
        let mut client = SdoClient::new(node, self.config.sdo_timeout);
        let first = match job {
            SdoJob::Read => client.read(addr, Instant::now()),
            SdoJob::Write(data) => client.write(addr, data, Instant::now()),
        }
        .map_err(|e| client_error(e, addr))?;
        self.send(&first)?;
        let reply_id = CobId::SdoTx(node).raw();
        loop {
            if let Some(failure) = client.check_timeout(Instant::now()) {
                if let Some(abort) = failure.abort {
                    // Best effort: the server may be gone.
                    let _ = self.bus.send(&abort);
                }
                return Err(client_error(failure.error, addr));
            }
            let Some(frame) = self.receive(POLL_STEP)? else {
                continue;
            };
            if frame.id() != reply_id {
                self.handle_frame(&frame, Instant::now());
                continue;
            }
            if is_stale_reply(&frame, addr) {
                // A late reply to an earlier, timed-out transfer of another object.
                continue;
            }
            match client.on_frame(&frame, Instant::now()) {
                SdoClientEvent::Ignored => {}
                SdoClientEvent::Send(next) => self.send(&next)?,
                SdoClientEvent::Finished(data) => return Ok(data),
                SdoClientEvent::Failed(failure) => {
                    if let Some(abort) = failure.abort {
                        let _ = self.bus.send(&abort);
                    }
                    return Err(client_error(failure.error, addr));
                }
            }
        }
    }

    fn read_exact<const N: usize>(
        &mut self,
        node: NodeId,
        addr: ObjectAddr,
    ) -> Result<[u8; N], MasterError> {
        let data = self.sdo_read(node, addr)?;
        data.as_slice()
            .try_into()
            .map_err(|_| MasterError::Protocol {
                node,
                what: format!("{addr} read {} bytes, expected {N}", data.len()),
            })
    }

    /// Reads an u8 object (e.g. 0x1001 error register).
    pub fn read_u8(&mut self, node: NodeId, addr: ObjectAddr) -> Result<u8, MasterError> {
        self.read_exact::<1>(node, addr).map(|[b]| b)
    }

    /// Reads an i8 object (e.g. 0x6061 mode display).
    pub fn read_i8(&mut self, node: NodeId, addr: ObjectAddr) -> Result<i8, MasterError> {
        self.read_exact::<1>(node, addr).map(i8::from_le_bytes)
    }

    /// Reads an u16 object (e.g. 0x6041 statusword).
    pub fn read_u16(&mut self, node: NodeId, addr: ObjectAddr) -> Result<u16, MasterError> {
        self.read_exact::<2>(node, addr).map(u16::from_le_bytes)
    }

    /// Reads an u32 object (e.g. 0x1000 device type).
    pub fn read_u32(&mut self, node: NodeId, addr: ObjectAddr) -> Result<u32, MasterError> {
        self.read_exact::<4>(node, addr).map(u32::from_le_bytes)
    }

    /// Reads an i32 object (e.g. 0x6064 position actual).
    pub fn read_i32(&mut self, node: NodeId, addr: ObjectAddr) -> Result<i32, MasterError> {
        self.read_exact::<4>(node, addr).map(i32::from_le_bytes)
    }

    /// Writes an u8 object.
    pub fn write_u8(&mut self, node: NodeId, addr: ObjectAddr, v: u8) -> Result<(), MasterError> {
        self.sdo_write(node, addr, &[v])
    }

    /// Writes an i8 object (e.g. 0x6060 modes of operation).
    pub fn write_i8(&mut self, node: NodeId, addr: ObjectAddr, v: i8) -> Result<(), MasterError> {
        self.sdo_write(node, addr, &v.to_le_bytes())
    }

    /// Writes an u16 object (e.g. 0x6040 controlword, 0x1017 heartbeat producer time).
    pub fn write_u16(&mut self, node: NodeId, addr: ObjectAddr, v: u16) -> Result<(), MasterError> {
        self.sdo_write(node, addr, &v.to_le_bytes())
    }

    /// Writes an u32 object (e.g. 0x6081 profile velocity).
    pub fn write_u32(&mut self, node: NodeId, addr: ObjectAddr, v: u32) -> Result<(), MasterError> {
        self.sdo_write(node, addr, &v.to_le_bytes())
    }

    /// Writes an i32 object (e.g. 0x607A target position).
    pub fn write_i32(&mut self, node: NodeId, addr: ObjectAddr, v: i32) -> Result<(), MasterError> {
        self.sdo_write(node, addr, &v.to_le_bytes())
    }

    /// Reads the statusword 0x6041 and the state it encodes.
    pub fn read_state(&mut self, node: NodeId) -> Result<(Statusword, DriveState), MasterError> {
        let sw = Statusword(self.read_u16(node, objects::STATUSWORD)?);
        let state = sw.state().map_err(|e| MasterError::Protocol {
            node,
            what: e.to_string(),
        })?;
        if let Ok(st) = self.status_mut(node) {
            st.statusword = Some(sw);
        }
        Ok((sw, state))
    }

    /// The drive's error code 0x603F as an EMCY code (falls back to the last EMCY, then 0x1000
    /// generic, if it cannot be read).
    fn fault_code(&mut self, node: NodeId) -> EmcyCode {
        match self.read_u16(node, objects::ERROR_CODE) {
            Ok(c) if c != 0 => EmcyCode(c),
            _ => self
                .nodes
                .get(&node)
                .and_then(|s| s.fault)
                .unwrap_or(EmcyCode::GENERIC),
        }
    }

    // ----- CiA 402 ------------------------------------------------------------------------

    /// Brings `node`'s drive to operation enabled in interpolated position mode (CiA 402
    /// §6.3 state machine, mode 7): writes 0x6060 = 7 and the interpolation period 0x60C2 =
    /// the SYNC period (when it is a whole number of 1–255 ms), then walks the state machine
    /// with [`cia402::next_controlword`] — SDO writes of 0x6040, reads of 0x6041 — within
    /// [`MasterConfig::state_timeout`], and checks the mode display 0x6061.
    ///
    /// A drive in fault is not reset behind the operator's back: that is
    /// [`MasterError::DriveFault`]; call [`CanOpenMaster::fault_reset`] first.
    pub fn enable(&mut self, node: NodeId) -> Result<(), MasterError> {
        self.check_operational(node)?;
        let deadline = Instant::now()
            .checked_add(self.config.state_timeout)
            .unwrap_or_else(Instant::now);
        let (_, state) = self.read_state(node)?;
        if matches!(state, DriveState::Fault | DriveState::FaultReactionActive) {
            let code = self.fault_code(node);
            return Err(MasterError::DriveFault { node, code });
        }
        self.write_i8(
            node,
            objects::MODES_OF_OPERATION,
            ModeOfOperation::InterpolatedPosition.value(),
        )?;
        if let Some(ms) = whole_millis(self.config.sync_period) {
            let period = objects::InterpolationPeriod::from_millis(ms);
            self.write_u8(node, objects::IP_PERIOD_VALUE, period.value)?;
            self.write_i8(node, objects::IP_PERIOD_INDEX, period.index)?;
        }
        let mut last = Controlword(self.read_u16(node, objects::CONTROLWORD)?);
        loop {
            let (_, state) = self.read_state(node)?;
            if matches!(state, DriveState::Fault | DriveState::FaultReactionActive) {
                let code = self.fault_code(node);
                return Err(MasterError::DriveFault { node, code });
            }
            let step = cia402::next_controlword(state, DriveState::OperationEnabled, last)
                .map_err(|e| MasterError::Protocol {
                    node,
                    what: e.to_string(),
                })?;
            match step {
                NextStep::Reached => break,
                NextStep::Send(cw) => {
                    self.write_u16(node, objects::CONTROLWORD, cw.0)?;
                    last = cw;
                }
                NextStep::Wait => {
                    self.poll(POLL_STEP)?;
                }
            }
            if Instant::now() >= deadline {
                return Err(MasterError::Timeout {
                    node,
                    what: format!("operation enabled (the drive is in '{state}')"),
                });
            }
        }
        let mode = self.read_i8(node, objects::MODES_OF_OPERATION_DISPLAY)?;
        if mode != ModeOfOperation::InterpolatedPosition.value() {
            return Err(MasterError::Protocol {
                node,
                what: format!(
                    "{} shows mode {mode}, expected 7 (interpolated position)",
                    objects::MODES_OF_OPERATION_DISPLAY
                ),
            });
        }
        let position = self.read_i32(node, objects::POSITION_ACTUAL)?;
        let st = self.status_mut(node)?;
        st.enabled = true;
        st.fault = None;
        st.last_setpoint = position;
        st.position = Some(st.units.from_device(position));
        Ok(())
    }

    /// [`CanOpenMaster::enable`] for every configured node, in configuration order; stops at
    /// the first failure.
    pub fn enable_all(&mut self) -> Result<(), MasterError> {
        let nodes: Vec<NodeId> = self.config.nodes.iter().map(|(n, _)| *n).collect();
        for n in nodes {
            self.enable(n)?;
        }
        Ok(())
    }

    /// Clears a fault of `node`'s drive (CiA 402 transition 15): controlword 0x0000, then the
    /// fault reset edge 0x0080, then waits (within [`MasterConfig::state_timeout`]) for the
    /// drive to leave fault and clears bit 7 again. A drive that is not in fault is left as it
    /// is. The drive ends in switch on disabled: call [`CanOpenMaster::enable`] to move again.
    pub fn fault_reset(&mut self, node: NodeId) -> Result<(), MasterError> {
        self.check_operational(node)?;
        let deadline = Instant::now()
            .checked_add(self.config.state_timeout)
            .unwrap_or_else(Instant::now);
        let (_, state) = self.read_state(node)?;
        if matches!(state, DriveState::Fault | DriveState::FaultReactionActive) {
            self.write_u16(node, objects::CONTROLWORD, Controlword::DISABLE_VOLTAGE.0)?;
            self.write_u16(node, objects::CONTROLWORD, Controlword::FAULT_RESET.0)?;
            loop {
                let (_, state) = self.read_state(node)?;
                if !matches!(state, DriveState::Fault | DriveState::FaultReactionActive) {
                    break;
                }
                if Instant::now() >= deadline {
                    let code = self.fault_code(node);
                    return Err(MasterError::DriveFault { node, code });
                }
                self.poll(POLL_STEP)?;
            }
            self.write_u16(node, objects::CONTROLWORD, Controlword::DISABLE_VOLTAGE.0)?;
        }
        let st = self.status_mut(node)?;
        st.fault = None;
        st.enabled = false;
        Ok(())
    }

    // ----- SYNC cycle -----------------------------------------------------------------------

    /// How long before a SYNC slot the master stops blocking and polls instead.
    const SYNC_SPIN: Duration = Duration::from_micros(600);

    /// When the last SYNC was sent.
    pub fn last_sync(&self) -> Option<Instant> {
        self.last_sync
    }

    /// One SYNC cycle (CiA 301 §7.2.5, reference 1.4 PDO mapping): for each `(node, set-point)`
    /// (rad or m) an RPDO1 with controlword enable operation + enable interpolation (0x001F)
    /// and the set-point in device units, then SYNC; then the TPDO1 and TPDO2 of every node
    /// until all arrived or [`MasterConfig::pdo_timeout`] passed. SYNCs keep to a grid of
    /// [`MasterConfig::sync_period`]: the cycle first waits (processing frames) for its slot, one
    /// period after the last one (a cycle more than a period late starts a new grid).
    ///
    /// Nothing is sent if a set-point names a node that is unknown, NMT stopped, known to be in
    /// fault, or not enabled; nodes without a set-point keep their last one (the drive holds
    /// its position).
    pub fn sync_cycle(&mut self, setpoints: &[(NodeId, f64)]) -> Result<CycleReport, MasterError> {
        let mut rpdos = Vec::with_capacity(setpoints.len());
        for &(node, value) in setpoints {
            let st = self.check_operational(node)?;
            if let Some(code) = st.fault {
                return Err(MasterError::DriveFault { node, code });
            }
            if !st.enabled {
                return Err(MasterError::NotEnabled { node });
            }
            let units = st.units;
            let device = units.to_device(value).ok_or(MasterError::InvalidSetpoint {
                node,
                value,
                units,
            })?;
            rpdos.push((node, device));
        }
        let slot = self
            .last_slot
            .and_then(|t| t.checked_add(self.config.sync_period))
            // A cycle that came more than a period late starts a new grid.
            .filter(|next| Instant::now() <= *next + self.config.sync_period);
        if let Some(next) = slot {
            // Blocking receives wake up late by up to a few hundred µs: wait blocking until
            // shortly before the slot, then poll without blocking up to it (measured with
            // `autodidact bench can`).
            self.poll_until(next.checked_sub(Self::SYNC_SPIN).unwrap_or(next))?;
            while Instant::now() < next {
                self.poll(Duration::ZERO)?;
                std::hint::spin_loop();
            }
        } else {
            self.poll(Duration::ZERO)?;
        }
        let cw = Controlword::ENABLE_OPERATION.with(Controlword::ENABLE_IP_BIT, true);
        for &(node, ip_setpoint) in &rpdos {
            self.send(
                &Rpdo1 {
                    controlword: cw,
                    ip_setpoint,
                }
                .to_frame(node),
            )?;
            if let Some(st) = self.nodes.get_mut(&node) {
                st.last_setpoint = ip_setpoint;
            }
        }
        self.send(&Sync::default().to_frame())?;
        let sync_at = Instant::now();
        self.last_sync = Some(sync_at);
        self.last_slot = Some(slot.unwrap_or(sync_at));
        self.cycle += 1;

        let expected: Vec<NodeId> = self
            .nodes
            .iter()
            .filter(|(_, s)| s.nmt != Some(NmtState::Stopped))
            .map(|(n, _)| *n)
            .collect();
        let fresh = |t: Option<Instant>| t.is_some_and(|t| t >= sync_at);
        let deadline = sync_at
            .checked_add(self.config.pdo_timeout)
            .unwrap_or(sync_at);
        loop {
            let all = expected.iter().all(|n| {
                self.nodes
                    .get(n)
                    .is_some_and(|s| fresh(s.tpdo1_at) && fresh(s.tpdo2_at))
            });
            let left = deadline.saturating_duration_since(Instant::now());
            if all || left.is_zero() {
                break;
            }
            if let Some(f) = self.receive(left)? {
                self.handle_frame(&f, Instant::now());
            }
        }

        let mut report = CycleReport {
            cycle: self.cycle,
            nodes: BTreeMap::new(),
            missing: Vec::new(),
        };
        for n in expected {
            let Some(s) = self.nodes.get(&n) else {
                continue;
            };
            let (t1, t2) = (fresh(s.tpdo1_at), fresh(s.tpdo2_at));
            if !(t1 && t2) {
                report.missing.push(n);
            }
            let statusword = if t1 { s.statusword } else { None };
            report.nodes.insert(
                n,
                NodeFeedback {
                    position: if t1 { s.position } else { None },
                    velocity: if t2 { s.velocity } else { None },
                    statusword,
                    state: statusword.and_then(|w| w.state().ok()),
                },
            );
        }
        Ok(report)
    }

    /// Emergency stop: an RPDO1 with the quick stop controlword 0x0002 to every node (CiA 402
    /// transition 11: the drives stop at once), then NMT stop to all (node 0), so that nothing
    /// moves whatever comes later. Every frame is tried even if one fails; the first failure is
    /// returned. Every node is marked not enabled and its stop latched
    /// ([`NodeStatus::stop_latched`]): set-points are refused until it is NMT started and
    /// enabled again, even if a heartbeat sent before the stop still says operational. The
    /// frames are sent at once, without first taking in what is queued.
    pub fn emergency_stop(&mut self) -> Result<(), MasterError> {
        let mut first_err = None;
        let quick_stop: Vec<(NodeId, i32)> = self
            .nodes
            .iter()
            .map(|(n, s)| (*n, s.last_setpoint))
            .collect();
        for (node, ip_setpoint) in quick_stop {
            let f = Rpdo1 {
                controlword: Controlword::QUICK_STOP,
                ip_setpoint,
            }
            .to_frame(node);
            if let Err(e) = self.send(&f) {
                first_err.get_or_insert(e);
            }
        }
        let stop = NmtFrame {
            command: NmtCommand::Stop,
            target: NmtTarget::All,
        };
        if let Err(e) = self.send(&stop.to_frame()) {
            first_err.get_or_insert(e);
        }
        self.record_nmt(stop.command, stop.target);
        for st in self.nodes.values_mut() {
            st.enabled = false;
        }
        first_err.map_or(Ok(()), Err)
    }
}

/// `d` as a whole number of 1–255 ms.
fn whole_millis(d: Duration) -> Option<u8> {
    if !d.subsec_nanos().is_multiple_of(1_000_000) {
        return None;
    }
    u8::try_from(d.as_millis()).ok().filter(|&ms| ms > 0)
}

/// Whether `frame` (on the node's SDO reply COB-ID) is the initiate reply for another object
/// than `addr`: left over from an earlier transfer that timed out.
fn is_stale_reply(frame: &CanFrame, addr: ObjectAddr) -> bool {
    match SdoResponse::from_bytes(frame.data()) {
        Ok(
            SdoResponse::UploadExpedited { addr: a, .. }
            | SdoResponse::UploadInitiate { addr: a, .. }
            | SdoResponse::DownloadInitiate { addr: a },
        ) => a != addr,
        _ => false,
    }
}

fn client_error(e: SdoClientError, addr: ObjectAddr) -> MasterError {
    let node = e.node;
    match e.kind {
        SdoErrorKind::Aborted(code) => MasterError::SdoAbort { node, addr, code },
        SdoErrorKind::Timeout(t) => MasterError::Timeout {
            node,
            what: format!("the SDO {} reply of {addr} ({t:?})", e.op),
        },
        _ => MasterError::Protocol {
            node,
            what: e.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::memory::MemoryBus;

    fn n(id: u8) -> NodeId {
        NodeId::new(id).unwrap()
    }

    #[test]
    fn device_units() {
        let mm = DeviceUnits::Millidegree;
        assert_eq!(mm.to_device(std::f64::consts::PI), Some(180_000));
        assert_eq!(mm.to_device(f64::NAN), None);
        let um = DeviceUnits::Micrometre;
        assert_eq!(um.to_device(0.068), Some(68_000));
        assert_eq!(um.to_device(-0.0000015), Some(-2));
        assert_eq!(um.to_device(1e6), None);
        assert_eq!(um.to_device_saturating(1e6), i32::MAX);
        assert_eq!(um.to_device_saturating(-1e6), i32::MIN);
        assert_eq!(um.to_device_saturating(f64::NAN), 0);
        assert!((um.from_device(68_000) - 0.068).abs() < 1e-12);
        assert_eq!((um.si_name(), um.device_name()), ("m", "micrometre"));
    }

    #[test]
    fn errors_name_node_and_object() {
        let e = MasterError::SdoAbort {
            node: n(4),
            addr: objects::MODES_OF_OPERATION,
            code: AbortCode::VALUE_RANGE_EXCEEDED,
        };
        assert_eq!(
            e.to_string(),
            "node 4: SDO transfer of 0x6060:00 aborted by the drive with 0x06090030 (value range of parameter exceeded)"
        );
        let e = MasterError::InvalidSetpoint {
            node: n(10),
            value: f64::INFINITY,
            units: DeviceUnits::Micrometre,
        };
        assert_eq!(
            e.to_string(),
            "node 10: set-point inf m cannot be sent in micrometre"
        );
        let e = MasterError::DriveFault {
            node: n(6),
            code: EmcyCode::FOLLOWING_ERROR,
        };
        assert!(e.to_string().contains("0x8611 (following error)"), "{e}");
    }

    #[test]
    fn the_cob3_9_config_and_periods() {
        let c = MasterConfig::cob3_9();
        assert_eq!(c.nodes.len(), 8);
        assert_eq!(c.nodes[7], (n(10), DeviceUnits::Micrometre));
        assert_eq!(whole_millis(Duration::from_millis(10)), Some(10));
        assert_eq!(whole_millis(Duration::from_micros(10_500)), None);
        assert_eq!(whole_millis(Duration::from_secs(1)), None);
        assert_eq!(whole_millis(Duration::ZERO), None);
    }

    #[test]
    fn nothing_answers_an_sdo_to_an_empty_bus_but_a_typed_timeout() {
        let bus = MemoryBus::new("mem");
        let ep = bus.endpoint();
        let _other = bus.endpoint();
        let mut c = MasterConfig::new([(n(3), DeviceUnits::Millidegree)]);
        c.sdo_timeout = Duration::from_millis(20);
        c.sdo_retries = 1;
        let mut m = CanOpenMaster::new(&ep, c);
        let e = m.read_u16(n(3), objects::STATUSWORD).unwrap_err();
        assert!(
            matches!(&e, MasterError::Timeout { node, .. } if *node == n(3)),
            "{e}"
        );
        assert!(e.to_string().contains("0x6041:00"), "{e}");
        assert!(matches!(
            m.sdo_read(n(9), objects::STATUSWORD),
            Err(MasterError::UnknownNode { .. })
        ));
        assert!(matches!(
            m.sync_cycle(&[(n(3), 0.0)]),
            Err(MasterError::NotEnabled { .. })
        ));
    }

    #[test]
    fn emergency_stop_on_a_bus_off_bus_tries_everything_and_says_why() {
        let bus = MemoryBus::new("mem");
        let ep = bus.endpoint();
        let other = bus.endpoint();
        let mut m = CanOpenMaster::new(&ep, MasterConfig::cob3_9());
        bus.inject_error(ControllerError::BusOff);
        let e = m.emergency_stop().unwrap_err();
        assert!(
            matches!(e, MasterError::Bus(BusError::BusOff { .. })),
            "{e}"
        );
        assert!(m.node_ids().iter().all(|n| {
            let s = m.node_status(*n).unwrap();
            !s.enabled && s.nmt == Some(NmtState::Stopped)
        }));
        m.poll(Duration::ZERO).unwrap();
        assert_eq!(
            m.events(),
            vec![MasterEvent::Controller(ControllerError::BusOff)]
        );
        bus.restart();
        m.emergency_stop().unwrap();
        // Eight quick stops on RPDO1, then NMT stop to all.
        let mut ids = Vec::new();
        loop {
            match other.recv(Duration::from_millis(20)).unwrap() {
                Received::Frame(f) => ids.push((f.id(), f.data().to_vec())),
                Received::Error(_) => {}
                Received::Timeout => break,
            }
        }
        assert_eq!(ids.len(), 9, "{ids:?}");
        assert_eq!(ids[0], (0x203, vec![0x02, 0, 0, 0, 0, 0]));
        assert_eq!(ids[8], (0x000, vec![0x02, 0x00]));
    }

    #[test]
    fn a_heartbeat_sent_before_the_emergency_stop_does_not_undo_it() {
        use crate::canopen::heartbeat::Heartbeat;
        let bus = MemoryBus::new("mem");
        let ep = bus.endpoint();
        let node = bus.endpoint();
        let mut m = CanOpenMaster::new(&ep, MasterConfig::new([(n(3), DeviceUnits::Millidegree)]));
        let operational = Heartbeat {
            node: n(3),
            state: NmtState::Operational,
        }
        .to_frame();
        node.send(&operational).unwrap();
        m.poll(Duration::ZERO).unwrap();
        assert_eq!(
            m.node_status(n(3)).unwrap().nmt,
            Some(NmtState::Operational)
        );

        m.emergency_stop().unwrap();
        // The node's heartbeat crossed the NMT stop on the bus: it still says operational.
        node.send(&operational).unwrap();
        m.poll(Duration::from_millis(5)).unwrap();
        let st = m.node_status(n(3)).unwrap();
        assert_eq!(
            st.nmt,
            Some(NmtState::Operational),
            "the heartbeat is taken in"
        );
        assert!(st.stop_latched && !st.enabled);
        for e in [
            m.sync_cycle(&[(n(3), 0.0)]).map(|_| ()),
            m.enable(n(3)),
            m.fault_reset(n(3)),
            m.read_u16(n(3), objects::STATUSWORD).map(|_| ()),
        ] {
            assert!(
                matches!(e, Err(MasterError::NotOperational { node }) if node == n(3)),
                "{e:?}"
            );
        }

        // Only an explicit NMT start lifts the latch; the drive must still be enabled again.
        m.nmt(NmtCommand::Start, NmtTarget::Node(n(3))).unwrap();
        assert!(!m.node_status(n(3)).unwrap().stop_latched);
        assert!(matches!(
            m.sync_cycle(&[(n(3), 0.0)]),
            Err(MasterError::NotEnabled { .. })
        ));
        // A plain NMT stop latches too.
        m.nmt(NmtCommand::Stop, NmtTarget::All).unwrap();
        node.send(&operational).unwrap();
        m.poll(Duration::from_millis(5)).unwrap();
        assert!(matches!(
            m.sync_cycle(&[(n(3), 0.0)]),
            Err(MasterError::NotOperational { .. })
        ));
    }

    #[test]
    fn stray_frames_and_controller_errors_are_taken_in() {
        let bus = MemoryBus::new("mem");
        let ep = bus.endpoint();
        let other = bus.endpoint();
        let mut m = CanOpenMaster::new(&ep, MasterConfig::cob3_9());
        for f in [
            CanFrame::new(0x7FF, &[1, 2]).unwrap(),
            CanFrame::new(0x183, &[1]).unwrap(),
            CanFrame::new(0x703, &[0x00]).unwrap(),
            CanFrame::new(0x083, &[0x10, 0x42, 0x09, 0, 0, 0, 0, 0]).unwrap(),
            CanFrame::new(0x183, &[0x27, 0x16, 0, 0, 0x90, 0x5F, 0x01, 0x00]).unwrap(),
        ] {
            other.send(&f).unwrap();
        }
        bus.inject_error(ControllerError::ErrorPassive);
        m.poll(Duration::from_millis(20)).unwrap();
        let events = m.events();
        assert_eq!(
            events,
            vec![
                MasterEvent::BootUp { node: n(3) },
                MasterEvent::Emergency {
                    node: n(3),
                    code: EmcyCode::DEVICE_OVER_TEMPERATURE,
                    register: ErrorRegister(0x09),
                    name: "device over-temperature",
                },
                MasterEvent::Controller(ControllerError::ErrorPassive),
            ]
        );
        let s = m.node_status(n(3)).unwrap();
        assert_eq!(s.nmt, Some(NmtState::BootUp));
        assert_eq!(s.fault, Some(EmcyCode::DEVICE_OVER_TEMPERATURE));
        assert_eq!(s.drive_state(), Some(DriveState::OperationEnabled));
        assert_eq!(m.positions()[&n(3)], units::pos_from_device(90_000));
    }
}
