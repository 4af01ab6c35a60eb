//! The CANopen personality of an emulated module: a Schunk CiA 402 drive as the Care-O-bot
//! 3.9's LWA 4D joints and PG70 speak it (hardware reference 1.4, 1.5).
//!
//! What [`CanOpenNode`] does, by CiA section:
//!
//! * **Boot-up and NMT** (CiA 301 §7.2.8.3, §7.3.2): the boot-up message `0x700+id [00]` on
//!   the first tick, then pre-operational; start / stop / enter pre-operational / reset node /
//!   reset communication, for its id or node 0 (all). Before boot-up (and after a reset, until
//!   the next tick) it is deaf. Leaving operational (stop, pre-operational, resets) halts the
//!   axis: the set-point channel is gone. While stopped it only obeys NMT (no SDO, no PDO, no
//!   SYNC, no EMCY).
//! * **Heartbeat producer** (CiA 301 §7.2.8.3.2): every 0x1017 ms (default 100, 0 = off,
//!   writable), with the NMT state.
//! * **SDO server** (CiA 301 §7.2.4) over an object dictionary that reads the live state (the
//!   table below); pre-operational and operational.
//! * **PDOs** (reference 1.4 mapping), operational only: RPDO1 `0x200+id` (controlword +
//!   interpolation set-point) is taken at once — the controlword acts on reception, the
//!   set-point waits for the SYNC; on SYNC `0x080`, the drive applies the latest set-point if it
//!   is operation enabled in mode 7 with controlword bit 4 (enable interpolation) set and bit 8
//!   (halt) clear, then sends TPDO1 (statusword, torque 0, position actual) and TPDO2
//!   (velocity demand, velocity actual).
//! * **CiA 402 state machine** (CiA 402 §6.3, [`cia402::apply_with_quick_stop_option`] with
//!   0x605A): a drive that is not operation enabled does not move. Quick stop (transition 11)
//!   halts the axis at once (the emulated quick stop ramp is infinitely steep, as
//!   [`Axis::halt`]); with the quick stop option code 0–4 (default 2) the drive then goes to
//!   switch on disabled on the next tick (transition 12), with 5–8 it stays in quick stop
//!   active. Halt (bit 8) decelerates with the profile deceleration ([`Axis::stop`]).
//! * **Faults and EMCY** (CiA 301 §7.2.7, CiA 402 transitions 13–15): a following error of the
//!   axis (a set-point the velocity limit cannot reach within the interpolation period) or
//!   [`NodeBehaviour::raise_fault`] sends EMCY with the code and the error register 0x1001,
//!   halts the axis and goes through fault reaction active to fault. The rising edge of
//!   controlword bit 7 resets it (transition 15): switch on disabled, error code and register
//!   cleared, EMCY 0x0000. Emulated faults are events, not lasting conditions, so a fault reset
//!   always clears them. EMCYs due while the node may not send (before boot-up, while stopped)
//!   are sent once it may (at most 16 are kept).
//!
//! Interpolated position mode: a set-point arriving before the axis reached the previous one
//! (SYNCs processed back to back because the emulator's thread was late) extends the
//! interpolation window by the time the axis still needs for the previous one, as a drive's
//! set-point buffer would; a genuine jump is still a following error (EMCY 0x8611).
//!
//! Set-points and profile targets outside the software limits 0x607D are clamped to them
//! (interpolated position) or refused with statusword bit 11 internal limit active (profile
//! position).
//!
//! | object | type | access | meaning |
//! |---|---|---|---|
//! | 0x1000 | u32 | ro | device type 0x00020192 (CiA 402 servo drive) |
//! | 0x1001 | u8 | ro | error register |
//! | 0x1008 | string | ro | device name (the module's name; segmented upload) |
//! | 0x1017 | u16 | rw | heartbeat producer time (ms) |
//! | 0x1018:1–4 | u32 | ro | identity: vendor, product code, revision, serial number |
//! | 0x603F | u16 | ro | error code (last EMCY code, 0 after reset) |
//! | 0x6040 | u16 | rw | controlword: a write runs the state machine |
//! | 0x6041 | u16 | ro | statusword, computed |
//! | 0x605A | i16 | rw | quick stop option code (0–8, default 2) |
//! | 0x6060 / 0x6061 | i8 | rw / ro | mode of operation / display: 1 and 7, others abort 0x06090030 |
//! | 0x6064 | i32 | ro | position actual |
//! | 0x606B / 0x606C | i32 | ro | velocity demand / actual |
//! | 0x6077 | i16 | ro | torque actual (always 0) |
//! | 0x607A | i32 | rw | target position (profile position: moves on the rising edge of bit 4) |
//! | 0x607D:1/2 | i32 | rw | software position limits (within the module's configured ones) |
//! | 0x6081 / 0x6083 | u32 | rw | profile velocity / acceleration (1 ..= the module's limit) |
//! | 0x60C1:01 | i32 | rw | interpolation set-point |
//! | 0x60C2:01 / :02 | u8 / i8 | rw | interpolation period value (≥ 1) / index (−6 ..= 0); default 8 ms |
//! | 0x6502 | u32 | ro | supported drive modes 0x43 |
//!
//! Units ([`DeviceUnits`]): joints in millidegree (mdeg/s, mdeg/s²), the ros_canopen
//! default; the gripper ([`ModuleKind::Gripper`]) in micrometre (µm/s, µm/s²), a choice of this
//! crate since the reference gives no conversion for the jaw distance.

use std::collections::VecDeque;

use super::axis::{Axis, AxisLimits, Motion, MotionEvent};
use super::config::ModuleConfig;
use super::{Module, ModuleKind, NodeBehaviour, Protocol};
use crate::canopen::cia402::{self, Controlword, DriveEvent, DriveState, Statusword};
use crate::canopen::emcy::{Emcy, EmcyCode, ErrorRegister};
use crate::canopen::heartbeat::{Heartbeat, NmtState};
use crate::canopen::nmt::{NmtCommand, NmtFrame};
use crate::canopen::objects::{InterpolationPeriod, SupportedDriveModes};
use crate::canopen::pdo::{MappedPdo, Rpdo1, Tpdo1, Tpdo2};
use crate::canopen::sdo::{AbortCode, ObjectDictionary, SdoServer};
use crate::canopen::{CobId, NodeId};
use crate::frame::CanFrame;
use crate::master::canopen::{DeviceUnits, nmt_name};

/// 0x1000: a CiA 402 device (0x192 = 402) of type servo drive (bit 17).
pub const DEVICE_TYPE: u32 = 0x0002_0192;
/// 0x1017 after boot-up: 100 ms.
pub const DEFAULT_HEARTBEAT_MS: u16 = 100;
/// 0x605A after boot-up: 2, quick stop then switch on disabled (the CiA 402 default).
pub const DEFAULT_QUICK_STOP_OPTION: i16 = 2;
/// 0x1018:1. The reference does not give Schunk's CiA vendor id; 0 marks the emulator.
pub const VENDOR_ID: u32 = 0;
/// 0x1018:2 of a joint (PRL module of the LWA 4D); an emulator value.
pub const PRODUCT_CODE_JOINT: u32 = 0x0000_0001;
/// 0x1018:2 of the gripper (PG70); an emulator value.
pub const PRODUCT_CODE_GRIPPER: u32 = 0x0000_0002;
/// 0x1018:3; an emulator value. 0x1018:4 (serial number) is the node id.
pub const REVISION: u32 = 0x0001_0000;

/// At most this many EMCYs wait for the node to be allowed to send.
const MAX_PENDING_EMCY: usize = 16;
/// The interpolation window is extended by at most this much (s) for a lagging axis.
const MAX_LAG_S: f32 = 0.5;

/// The objects of the dictionary (for "sub-index does not exist" vs "object does not exist").
const INDICES: [u16; 22] = [
    0x1000, 0x1001, 0x1008, 0x1017, 0x1018, 0x603F, 0x6040, 0x6041, 0x605A, 0x6060, 0x6061, 0x6064,
    0x606B, 0x606C, 0x6077, 0x607A, 0x607D, 0x6081, 0x6083, 0x60C1, 0x60C2, 0x6502,
];

/// The units a module of `kind` uses on CANopen: millidegree for joints, micrometre for the
/// gripper.
pub const fn device_units(kind: ModuleKind) -> DeviceUnits {
    match kind {
        ModuleKind::Joint => DeviceUnits::Millidegree,
        ModuleKind::Gripper => DeviceUnits::Micrometre,
    }
}

/// The axis of a module as configured: its limits, at its initial position.
pub fn axis_for(cfg: &ModuleConfig) -> Axis {
    Axis::new(
        AxisLimits {
            max_velocity: cfg.max_velocity,
            max_acceleration: cfg.max_acceleration,
            soft_low: cfg.min,
            soft_high: cfg.max,
        },
        cfg.initial,
    )
}

/// The object dictionary's state and the CiA 402 drive (everything SDO can reach).
#[derive(Debug, Clone)]
struct Drive {
    units: DeviceUnits,
    name: String,
    product_code: u32,
    serial: u32,
    /// The configured limits: what 0x607D, 0x6081, 0x6083 may not exceed.
    base: AxisLimits,
    heartbeat_ms: u16,
    state: DriveState,
    controlword: Controlword,
    mode: i8,
    quick_stop_option: i16,
    error_code: u16,
    error_register: u8,
    target_position: i32,
    soft_limits: (i32, i32),
    ip_setpoint: i32,
    ip_period: InterpolationPeriod,
    /// When the axis is planned to reach the last set-point (emulator seconds).
    ip_due_s: f64,
    /// Profile position: the set-point was taken (statusword bit 12).
    setpoint_ack: bool,
    /// Statusword bit 11.
    internal_limit: bool,
    /// EMCYs to send.
    emcy: VecDeque<Emcy>,
}

/// The error register bits for an EMCY code (CiA 301 §7.5.2.2): generic always, plus the class.
fn register_for(code: EmcyCode) -> u8 {
    let class = match code.0 >> 8 {
        0x20..=0x2F => ErrorRegister::CURRENT,
        0x30..=0x3F => ErrorRegister::VOLTAGE,
        0x40..=0x4F => ErrorRegister::TEMPERATURE,
        0x81 => ErrorRegister::COMMUNICATION,
        0x80..=0x8F => ErrorRegister::DEVICE_PROFILE,
        0xFF => ErrorRegister::MANUFACTURER,
        _ => 0,
    };
    ErrorRegister::GENERIC | class
}

/// `data` as exactly `N` bytes, or the abort for a write of the wrong length.
fn exact<const N: usize>(data: &[u8]) -> Result<[u8; N], AbortCode> {
    data.try_into().map_err(|_| {
        if data.len() > N {
            AbortCode::LENGTH_TOO_HIGH
        } else {
            AbortCode::LENGTH_TOO_LOW
        }
    })
}

impl Drive {
    fn new(cfg: &ModuleConfig) -> Self {
        let units = device_units(cfg.kind());
        let base = axis_for(cfg).limits;
        Self {
            units,
            name: cfg.name.clone(),
            product_code: match cfg.kind() {
                ModuleKind::Joint => PRODUCT_CODE_JOINT,
                ModuleKind::Gripper => PRODUCT_CODE_GRIPPER,
            },
            serial: u32::from(cfg.node),
            base,
            heartbeat_ms: DEFAULT_HEARTBEAT_MS,
            state: DriveState::INITIAL,
            controlword: Controlword::default(),
            mode: cia402::ModeOfOperation::InterpolatedPosition.value(),
            quick_stop_option: DEFAULT_QUICK_STOP_OPTION,
            error_code: 0,
            error_register: 0,
            target_position: units.to_device_saturating(f64::from(cfg.initial)),
            soft_limits: (
                units.to_device_saturating(f64::from(base.soft_low)),
                units.to_device_saturating(f64::from(base.soft_high)),
            ),
            ip_setpoint: units.to_device_saturating(f64::from(cfg.initial)),
            ip_period: InterpolationPeriod::SCHUNK_DEFAULT,
            ip_due_s: 0.0,
            setpoint_ack: false,
            internal_limit: false,
            emcy: VecDeque::new(),
        }
    }

    fn dev(&self, si: f32) -> i32 {
        self.units.to_device_saturating(f64::from(si))
    }

    fn si(&self, device: i64) -> f32 {
        let d = device.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32;
        self.units.from_device(d) as f32
    }

    fn position(&self, axis: &Axis) -> i32 {
        self.dev(axis.position)
    }

    fn velocity_demand(&self, axis: &Axis) -> i32 {
        match axis.motion {
            Motion::Following { velocity, .. } => self.dev(velocity),
            Motion::Idle => 0,
            _ => self.dev(axis.velocity),
        }
    }

    fn ip_period_s(&self) -> f32 {
        let s = self.ip_period.seconds();
        if s.is_finite() && s > 0.0 {
            s as f32
        } else {
            0.008
        }
    }

    /// Interpolation is on: operation enabled, mode 7, bit 4 set, no halt.
    fn ip_active(&self) -> bool {
        self.state == DriveState::OperationEnabled
            && self.mode == cia402::ModeOfOperation::InterpolatedPosition.value()
            && self.controlword.enable_ip()
            && !self.controlword.halt()
    }

    fn statusword(&self, axis: &Axis) -> Statusword {
        use DriveState as S;
        let mut extra = Statusword::QUICK_STOP_BIT | Statusword::REMOTE_BIT;
        if matches!(
            self.state,
            S::ReadyToSwitchOn | S::SwitchedOn | S::OperationEnabled | S::QuickStopActive
        ) {
            extra |= Statusword::VOLTAGE_ENABLED_BIT;
        }
        if self.internal_limit {
            extra |= Statusword::INTERNAL_LIMIT_BIT;
        }
        if self.state == S::OperationEnabled {
            if !axis.is_moving() {
                extra |= Statusword::TARGET_REACHED_BIT;
            }
            let pp = cia402::ModeOfOperation::ProfilePosition.value();
            if self.ip_active() || (self.mode == pp && self.setpoint_ack) {
                // Bit 12: ip mode active (mode 7) / set-point acknowledge (mode 1).
                extra |= Statusword::IP_MODE_ACTIVE_BIT;
            }
        }
        cia402::statusword(self.state, extra)
    }

    fn push_emcy(&mut self, code: EmcyCode) {
        if self.emcy.len() >= MAX_PENDING_EMCY {
            self.emcy.pop_front();
        }
        self.emcy.push_back(Emcy {
            code,
            register: ErrorRegister(self.error_register),
            manufacturer: [0; 5],
        });
    }

    /// A fault (transitions 13, 14): error code and register, EMCY, halt, fault.
    fn fault(&mut self, axis: &mut Axis, code: EmcyCode) {
        self.error_code = code.0;
        self.error_register = register_for(code);
        self.state = self.state.on_event(DriveEvent::Fault);
        axis.halt();
        self.setpoint_ack = false;
        self.state = self.state.on_event(DriveEvent::FaultReactionDone);
        self.push_emcy(code);
    }

    /// A controlword, from SDO or RPDO1: the state machine, and what it means for the axis.
    fn apply_controlword(&mut self, axis: &mut Axis, cw: Controlword) {
        let prev = self.controlword;
        let old = self.state;
        let new = cia402::apply_with_quick_stop_option(old, cw, prev, self.quick_stop_option);
        self.controlword = cw;
        self.state = new;
        if matches!(old, DriveState::Fault) && !matches!(new, DriveState::Fault) {
            // Transition 15: the fault is gone.
            self.error_code = 0;
            self.error_register = 0;
            self.internal_limit = false;
            self.push_emcy(EmcyCode::ERROR_RESET);
        }
        if new != DriveState::OperationEnabled {
            // Disabled, quick stop: no motion.
            axis.halt();
            self.setpoint_ack = false;
            return;
        }
        let entered = old != DriveState::OperationEnabled;
        if entered {
            self.ip_setpoint = self.position(axis);
        }
        if cw.halt() {
            axis.stop();
            return;
        }
        let bit4_rose = cw.bit(4) && (!prev.bit(4) || entered);
        match self.mode {
            7 if bit4_rose => {
                // Interpolation starts where the axis is.
                self.ip_setpoint = self.position(axis);
            }
            1 if bit4_rose => self.start_profile_move(axis, cw),
            1 if !cw.bit(4) => self.setpoint_ack = false,
            _ => {}
        }
    }

    /// Profile position mode: a new set-point (bit 4 rising) moves to 0x607A.
    fn start_profile_move(&mut self, axis: &mut Axis, cw: Controlword) {
        let mut target = i64::from(self.target_position);
        if cw.relative() {
            target += i64::from(self.position(axis));
        }
        let in_limits =
            (i64::from(self.soft_limits.0)..=i64::from(self.soft_limits.1)).contains(&target);
        let si = self.si(target);
        match axis.move_to(si) {
            Ok(_) if in_limits => {
                self.internal_limit = false;
                self.setpoint_ack = true;
            }
            _ => {
                axis.halt();
                self.internal_limit = true;
                self.setpoint_ack = false;
            }
        }
    }

    /// On SYNC: the latest interpolation set-point to the axis.
    fn apply_setpoint(&mut self, axis: &mut Axis, now_s: f64) {
        if !self.ip_active() {
            self.ip_due_s = now_s;
            return;
        }
        let sp = self
            .ip_setpoint
            .clamp(self.soft_limits.0, self.soft_limits.1);
        self.internal_limit = sp != self.ip_setpoint;
        let target = self.si(i64::from(sp));
        // Time still needed for the previous set-point, as a drive's set-point buffer queues
        // them: what is left of the previous window (SYNCs processed back to back by a late
        // emulator thread), or the distance the axis is behind at its top speed (ticks that
        // came late), whichever is longer. Not the distance over the planned velocity: an axis
        // held back (jaws on an object) would stretch every later window with it, and crawl.
        let behind = match axis.motion {
            Motion::Following { target, .. } => {
                (target - axis.position).abs() / self.base.max_velocity.max(1e-9)
            }
            _ => 0.0,
        };
        let lag = ((self.ip_due_s - now_s) as f32)
            .max(behind)
            .clamp(0.0, MAX_LAG_S);
        let window = self.ip_period_s() + lag;
        self.ip_due_s = now_s + f64::from(window);
        if let Some(MotionEvent::FollowingError { .. }) = axis.follow(target, window) {
            self.fault(axis, EmcyCode::FOLLOWING_ERROR);
        }
    }

    fn set_mode(&mut self, axis: &mut Axis, mode: i8) {
        if mode != self.mode {
            axis.halt();
            self.setpoint_ack = false;
            self.ip_setpoint = self.position(axis);
        }
        self.mode = mode;
    }

    fn read(&self, axis: &Axis, index: u16, sub: u8) -> Result<Vec<u8>, AbortCode> {
        let u32v = |v: u32| v.to_le_bytes().to_vec();
        let i32v = |v: i32| v.to_le_bytes().to_vec();
        Ok(match (index, sub) {
            (0x1000, 0) => u32v(DEVICE_TYPE),
            (0x1001, 0) => vec![self.error_register],
            (0x1008, 0) => self.name.as_bytes().to_vec(),
            (0x1017, 0) => self.heartbeat_ms.to_le_bytes().to_vec(),
            (0x1018, 0) => vec![4],
            (0x1018, 1) => u32v(VENDOR_ID),
            (0x1018, 2) => u32v(self.product_code),
            (0x1018, 3) => u32v(REVISION),
            (0x1018, 4) => u32v(self.serial),
            (0x603F, 0) => self.error_code.to_le_bytes().to_vec(),
            (0x6040, 0) => self.controlword.0.to_le_bytes().to_vec(),
            (0x6041, 0) => self.statusword(axis).0.to_le_bytes().to_vec(),
            (0x605A, 0) => self.quick_stop_option.to_le_bytes().to_vec(),
            (0x6060, 0) | (0x6061, 0) => self.mode.to_le_bytes().to_vec(),
            (0x6064, 0) => i32v(self.position(axis)),
            (0x606B, 0) => i32v(self.velocity_demand(axis)),
            (0x606C, 0) => i32v(self.dev(axis.velocity)),
            (0x6077, 0) => 0i16.to_le_bytes().to_vec(),
            (0x607A, 0) => i32v(self.target_position),
            (0x607D, 0) => vec![2],
            (0x607D, 1) => i32v(self.soft_limits.0),
            (0x607D, 2) => i32v(self.soft_limits.1),
            (0x6081, 0) => u32v(self.dev(axis.profile_velocity).max(0) as u32),
            (0x6083, 0) => u32v(self.dev(axis.profile_acceleration).max(0) as u32),
            (0x60C1, 0) => vec![1],
            (0x60C1, 1) => i32v(self.ip_setpoint),
            (0x60C2, 0) => vec![2],
            (0x60C2, 1) => vec![self.ip_period.value],
            (0x60C2, 2) => self.ip_period.index.to_le_bytes().to_vec(),
            (0x6502, 0) => u32v(SupportedDriveModes::SCHUNK.0),
            _ => return Err(missing(index)),
        })
    }

    fn write(
        &mut self,
        axis: &mut Axis,
        index: u16,
        sub: u8,
        data: &[u8],
    ) -> Result<(), AbortCode> {
        let range = AbortCode::VALUE_RANGE_EXCEEDED;
        match (index, sub) {
            (0x1017, 0) => self.heartbeat_ms = u16::from_le_bytes(exact(data)?),
            (0x6040, 0) => {
                let cw = Controlword(u16::from_le_bytes(exact(data)?));
                self.apply_controlword(axis, cw);
            }
            (0x605A, 0) => {
                let v = i16::from_le_bytes(exact(data)?);
                if !(0..=8).contains(&v) {
                    return Err(range);
                }
                self.quick_stop_option = v;
            }
            (0x6060, 0) => {
                let m = i8::from_le_bytes(exact(data)?);
                let pp = cia402::ModeOfOperation::ProfilePosition.value();
                let ip = cia402::ModeOfOperation::InterpolatedPosition.value();
                if m != pp && m != ip {
                    return Err(range);
                }
                self.set_mode(axis, m);
            }
            (0x607A, 0) => self.target_position = i32::from_le_bytes(exact(data)?),
            (0x607D, 1 | 2) => {
                let v = i32::from_le_bytes(exact(data)?);
                let (lo, hi) = if sub == 1 {
                    (v, self.soft_limits.1)
                } else {
                    (self.soft_limits.0, v)
                };
                let (base_lo, base_hi) =
                    (self.dev(self.base.soft_low), self.dev(self.base.soft_high));
                if lo >= hi || lo < base_lo || hi > base_hi {
                    return Err(range);
                }
                self.soft_limits = (lo, hi);
                axis.limits.soft_low = self.si(i64::from(lo));
                axis.limits.soft_high = self.si(i64::from(hi));
            }
            (0x6081, 0) | (0x6083, 0) => {
                let v = u32::from_le_bytes(exact(data)?);
                let velocity = index == 0x6081;
                let max = if velocity {
                    self.base.max_velocity
                } else {
                    self.base.max_acceleration
                };
                // One device unit of slack for the rounding of the limit.
                if v == 0 || i64::from(v) > i64::from(self.dev(max)) + 1 {
                    return Err(range);
                }
                let si = self.si(i64::from(v)).min(max);
                if velocity {
                    axis.profile_velocity = si;
                } else {
                    axis.profile_acceleration = si;
                }
            }
            (0x60C1, 1) => self.ip_setpoint = i32::from_le_bytes(exact(data)?),
            (0x60C2, 1) => {
                let [v] = exact::<1>(data)?;
                if v == 0 {
                    return Err(range);
                }
                self.ip_period.value = v;
            }
            (0x60C2, 2) => {
                let i = i8::from_le_bytes(exact(data)?);
                if !(-6..=0).contains(&i) {
                    return Err(range);
                }
                self.ip_period.index = i;
            }
            _ => {
                // Readable means read-only here; otherwise the read's abort says why.
                self.read(axis, index, sub)?;
                return Err(AbortCode::WRITE_READ_ONLY);
            }
        }
        Ok(())
    }
}

/// The abort for an address the dictionary does not have.
fn missing(index: u16) -> AbortCode {
    if INDICES.contains(&index) {
        AbortCode::SUB_INDEX_DOES_NOT_EXIST
    } else {
        AbortCode::OBJECT_DOES_NOT_EXIST
    }
}

/// The dictionary the SDO server sees: the drive and its axis, for the time of one request.
struct Dictionary<'a> {
    drive: &'a mut Drive,
    axis: &'a mut Axis,
}

impl ObjectDictionary for Dictionary<'_> {
    fn read(&self, index: u16, sub: u8) -> Result<Vec<u8>, AbortCode> {
        self.drive.read(self.axis, index, sub)
    }

    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), AbortCode> {
        self.drive.write(self.axis, index, sub, data)
    }
}

/// An emulated Schunk CiA 402 drive (see the module documentation).
#[derive(Debug, Clone)]
pub struct CanOpenNode {
    id: u8,
    /// `None` when the configured id is not a node id (1–127): the node stays silent.
    node: Option<NodeId>,
    sdo: Option<SdoServer>,
    nmt: NmtState,
    booted: bool,
    last_heartbeat_s: f64,
    drive: Drive,
    /// The drive as it boots: restored by NMT reset node.
    initial: Drive,
    /// The axis settings as configured: restored by NMT reset node.
    initial_profile: (f32, f32),
}

impl CanOpenNode {
    /// The drive of module `cfg` (node id, kind → units, limits → 0x607D, 0x6081, 0x6083). An
    /// id outside 1–127 (which config validation refuses) gives a node that never sends.
    pub fn new(cfg: &ModuleConfig) -> Self {
        let node = NodeId::new(cfg.node).ok();
        let drive = Drive::new(cfg);
        let axis = axis_for(cfg);
        Self {
            id: cfg.node,
            node,
            sdo: node.map(SdoServer::new),
            nmt: NmtState::PreOperational,
            booted: false,
            last_heartbeat_s: 0.0,
            initial: drive.clone(),
            drive,
            initial_profile: (axis.profile_velocity, axis.profile_acceleration),
        }
    }

    /// The whole module for an [`super::Emulator`]: name, kind, the axis of [`axis_for`] and this
    /// personality.
    pub fn module(cfg: &ModuleConfig) -> Module {
        Module {
            name: cfg.name.clone(),
            kind: cfg.kind(),
            axis: axis_for(cfg),
            behaviour: Box::new(Self::new(cfg)),
        }
    }

    /// The NMT state (pre-operational before boot-up too).
    pub fn nmt_state(&self) -> NmtState {
        self.nmt
    }

    /// The CiA 402 state.
    pub fn drive_state(&self) -> DriveState {
        self.drive.state
    }

    /// The statusword the drive would report now for `axis`.
    pub fn statusword(&self, axis: &Axis) -> Statusword {
        self.drive.statusword(axis)
    }

    /// The units of the drive's objects.
    pub fn units(&self) -> DeviceUnits {
        self.drive.units
    }

    fn on_nmt(&mut self, axis: &mut Axis, command: NmtCommand) {
        let was_operational = self.nmt == NmtState::Operational;
        match command {
            NmtCommand::Start => self.nmt = NmtState::Operational,
            NmtCommand::Stop => {
                self.nmt = NmtState::Stopped;
                axis.halt();
                if let Some(s) = &mut self.sdo {
                    s.reset();
                }
            }
            NmtCommand::EnterPreOperational => {
                self.nmt = NmtState::PreOperational;
                if was_operational {
                    axis.halt();
                }
            }
            NmtCommand::ResetNode => {
                // Application and communication: the drive boots again (the absolute encoder
                // keeps the position).
                axis.halt();
                self.drive = self.initial.clone();
                axis.limits = self.drive.base;
                (axis.profile_velocity, axis.profile_acceleration) = self.initial_profile;
                self.reset_communication();
            }
            NmtCommand::ResetCommunication => {
                axis.halt();
                self.drive.heartbeat_ms = self.initial.heartbeat_ms;
                self.reset_communication();
            }
        }
    }

    /// Boot-up again on the next tick.
    fn reset_communication(&mut self) {
        if let Some(s) = &mut self.sdo {
            s.reset();
        }
        self.nmt = NmtState::PreOperational;
        self.booted = false;
    }

    /// Sends the pending EMCYs if the node may.
    fn flush_emcy(&mut self, node: NodeId, out: &mut Vec<CanFrame>) {
        if !self.booted || self.nmt == NmtState::Stopped {
            return;
        }
        out.extend(self.drive.emcy.drain(..).map(|e| e.to_frame(node)));
    }

    fn on_sync(&mut self, axis: &mut Axis, node: NodeId, now_s: f64, out: &mut Vec<CanFrame>) {
        self.drive.apply_setpoint(axis, now_s);
        self.flush_emcy(node, out);
        let d = &self.drive;
        out.push(
            Tpdo1 {
                statusword: d.statusword(axis),
                torque: 0,
                position: d.position(axis),
            }
            .to_frame(node),
        );
        out.push(
            Tpdo2 {
                velocity_demand: d.velocity_demand(axis),
                velocity_actual: d.dev(axis.velocity),
            }
            .to_frame(node),
        );
    }
}

impl NodeBehaviour for CanOpenNode {
    fn node(&self) -> u8 {
        self.id
    }

    fn protocol(&self) -> Protocol {
        Protocol::CanOpen
    }

    fn on_frame(&mut self, axis: &mut Axis, frame: &CanFrame, now_s: f64, out: &mut Vec<CanFrame>) {
        let Some(node) = self.node else {
            return;
        };
        if !self.booted {
            // Initialising: deaf until the boot-up is sent.
            return;
        }
        let id = frame.id();
        if id == CobId::Nmt.raw() {
            if let Ok(NmtFrame { command, target }) = NmtFrame::from_frame(frame)
                && target.includes(node)
            {
                self.on_nmt(axis, command);
            }
        } else if self.nmt == NmtState::Stopped {
            // Stopped: NMT only.
        } else if id == CobId::SdoRx(node).raw() {
            if let Some(server) = &mut self.sdo {
                let mut od = Dictionary {
                    drive: &mut self.drive,
                    axis,
                };
                if let Some(reply) = server.on_frame(frame, &mut od) {
                    out.push(reply);
                }
            }
        } else if self.nmt != NmtState::Operational {
            // Pre-operational: no PDOs, no SYNC.
        } else if id == CobId::Sync.raw() {
            self.on_sync(axis, node, now_s, out);
        } else if id == Rpdo1::cob_id(node).raw() {
            // A PDO of another length is not processed (CiA 301 would also allow an EMCY
            // 0x8210; the Schunk drives' behaviour is not documented).
            if let Ok(rpdo) = Rpdo1::from_bytes(frame.data()) {
                self.drive.apply_controlword(axis, rpdo.controlword);
                self.drive.ip_setpoint = rpdo.ip_setpoint;
            }
        }
        self.flush_emcy(node, out);
    }

    fn on_tick(
        &mut self,
        axis: &mut Axis,
        event: Option<MotionEvent>,
        now_s: f64,
        out: &mut Vec<CanFrame>,
    ) {
        let Some(node) = self.node else {
            return;
        };
        if !self.booted {
            out.push(
                Heartbeat {
                    node,
                    state: NmtState::BootUp,
                }
                .to_frame(),
            );
            self.booted = true;
            self.nmt = NmtState::PreOperational;
            self.last_heartbeat_s = now_s;
            self.drive.state = self.drive.state.on_event(DriveEvent::Initialised);
        }
        match event {
            Some(MotionEvent::FollowingError { .. }) => {
                self.drive.fault(axis, EmcyCode::FOLLOWING_ERROR);
            }
            Some(MotionEvent::SoftLimit { .. }) => self.drive.internal_limit = true,
            _ => {}
        }
        let d = &mut self.drive;
        if axis.is_moving()
            && (d.state != DriveState::OperationEnabled || self.nmt == NmtState::Stopped)
        {
            axis.halt();
        }
        if d.state == DriveState::QuickStopActive && !axis.is_moving() && d.quick_stop_option <= 4 {
            // Transition 12: the (instant) quick stop is done.
            d.state = d.state.on_event(DriveEvent::QuickStopDone);
        }
        let period = f64::from(d.heartbeat_ms) / 1000.0;
        if d.heartbeat_ms > 0 && now_s - self.last_heartbeat_s >= period - 1e-6 {
            out.push(
                Heartbeat {
                    node,
                    state: self.nmt,
                }
                .to_frame(),
            );
            self.last_heartbeat_s = now_s;
        }
        self.flush_emcy(node, out);
    }

    /// A device fault with EMCY code `code` (0 is taken as 0x1000 generic error).
    fn raise_fault(&mut self, axis: &mut Axis, code: u16, _now_s: f64, out: &mut Vec<CanFrame>) {
        let Some(node) = self.node else {
            return;
        };
        let code = if code == 0 {
            EmcyCode::GENERIC
        } else {
            EmcyCode(code)
        };
        self.drive.fault(axis, code);
        self.flush_emcy(node, out);
    }

    /// `"<NMT state>/<CiA 402 state>"`, e.g. `"operational/operation enabled"`;
    /// `"initialising/..."` before boot-up.
    fn state_name(&self) -> String {
        let nmt = if self.booted {
            nmt_name(self.nmt)
        } else {
            "initialising"
        };
        format!("{nmt}/{}", self.drive.state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::canopen::heartbeat::Heartbeat;
    use crate::canopen::nmt::{NmtTarget, Sync};
    use crate::canopen::objects;
    use crate::canopen::sdo::{ObjectAddr, SdoRequest, SdoResponse};
    use crate::emulator::config::SimConfig;

    struct Rig {
        node: CanOpenNode,
        axis: Axis,
        now: f64,
    }

    fn id(n: u8) -> NodeId {
        NodeId::new(n).unwrap()
    }

    impl Rig {
        fn new(index: usize) -> Self {
            let cfg = &SimConfig::default().modules[index];
            Self {
                node: CanOpenNode::new(cfg),
                axis: axis_for(cfg),
                now: 0.0,
            }
        }

        fn nid(&self) -> NodeId {
            id(self.node.node())
        }

        fn tick(&mut self, dt: f64) -> Vec<CanFrame> {
            self.now += dt;
            let e = self.axis.step(dt as f32);
            let mut out = Vec::new();
            self.node.on_tick(&mut self.axis, e, self.now, &mut out);
            out
        }

        fn frame(&mut self, f: CanFrame) -> Vec<CanFrame> {
            let mut out = Vec::new();
            self.node.on_frame(&mut self.axis, &f, self.now, &mut out);
            out
        }

        fn nmt(&mut self, command: NmtCommand) -> Vec<CanFrame> {
            self.frame(
                NmtFrame {
                    command,
                    target: NmtTarget::All,
                }
                .to_frame(),
            )
        }

        fn sdo(&mut self, req: SdoRequest) -> SdoResponse {
            let n = self.nid();
            let out = self.frame(req.to_frame(n));
            assert_eq!(out.len(), 1, "{out:?}");
            SdoResponse::from_frame(&out[0]).unwrap().1
        }

        fn read(&mut self, addr: ObjectAddr) -> Result<Vec<u8>, AbortCode> {
            match self.sdo(SdoRequest::UploadInitiate { addr }) {
                SdoResponse::UploadExpedited { data, .. } => Ok(data.as_slice().to_vec()),
                SdoResponse::Abort { code, .. } => Err(code),
                other => panic!("{other:?}"),
            }
        }

        fn write(&mut self, addr: ObjectAddr, data: &[u8]) -> Result<(), AbortCode> {
            let data = crate::canopen::sdo::ExpeditedData::new(data).unwrap();
            match self.sdo(SdoRequest::DownloadExpedited { addr, data }) {
                SdoResponse::DownloadInitiate { .. } => Ok(()),
                SdoResponse::Abort { code, .. } => Err(code),
                other => panic!("{other:?}"),
            }
        }

        fn cw(&mut self, cw: Controlword) {
            self.write(objects::CONTROLWORD, &cw.0.to_le_bytes())
                .unwrap();
        }

        fn state(&mut self) -> DriveState {
            let sw = self.read(objects::STATUSWORD).unwrap();
            Statusword(u16::from_le_bytes([sw[0], sw[1]]))
                .state()
                .unwrap()
        }

        fn enable(&mut self) {
            for cw in [
                Controlword::SHUTDOWN,
                Controlword::SWITCH_ON,
                Controlword::ENABLE_OPERATION,
            ] {
                self.cw(cw);
            }
            assert_eq!(self.state(), DriveState::OperationEnabled);
        }

        fn rpdo(&mut self, cw: u16, sp: i32) -> Vec<CanFrame> {
            let n = self.nid();
            self.frame(
                Rpdo1 {
                    controlword: Controlword(cw),
                    ip_setpoint: sp,
                }
                .to_frame(n),
            )
        }

        fn sync(&mut self) -> Vec<CanFrame> {
            self.frame(Sync::default().to_frame())
        }
    }

    fn emcy_codes(frames: &[CanFrame]) -> Vec<u16> {
        frames
            .iter()
            .filter_map(|f| Emcy::from_frame(f).ok())
            .map(|(_, e)| e.code.0)
            .collect()
    }

    #[test]
    fn boots_then_beats_and_obeys_nmt() {
        let mut r = Rig::new(0);
        assert_eq!(r.node.state_name(), "initialising/not ready to switch on");
        // Deaf before boot-up.
        assert!(
            r.frame(
                SdoRequest::UploadInitiate {
                    addr: objects::DEVICE_TYPE
                }
                .to_frame(id(3))
            )
            .is_empty()
        );
        let out = r.tick(0.001);
        assert_eq!(
            out,
            vec![
                Heartbeat {
                    node: id(3),
                    state: NmtState::BootUp
                }
                .to_frame()
            ]
        );
        assert_eq!(r.node.state_name(), "pre-operational/switch on disabled");
        let mut beats = 0;
        for _ in 0..1000 {
            for f in r.tick(0.001) {
                assert_eq!(
                    f,
                    Heartbeat {
                        node: id(3),
                        state: NmtState::PreOperational
                    }
                    .to_frame()
                );
                beats += 1;
            }
        }
        assert!(
            (9..=11).contains(&beats),
            "{beats} heartbeats in 1 s at 100 ms"
        );
        r.nmt(NmtCommand::Start);
        assert_eq!(r.node.nmt_state(), NmtState::Operational);
        r.write(objects::HEARTBEAT_PRODUCER, &0u16.to_le_bytes())
            .unwrap();
        assert!((0..500).all(|_| r.tick(0.001).is_empty()), "heartbeat off");
        // Node 0 and its own id; other ids are not for it.
        r.frame(
            NmtFrame {
                command: NmtCommand::Stop,
                target: NmtTarget::Node(id(4)),
            }
            .to_frame(),
        );
        assert_eq!(r.node.nmt_state(), NmtState::Operational);
        r.frame(
            NmtFrame {
                command: NmtCommand::Stop,
                target: NmtTarget::Node(id(3)),
            }
            .to_frame(),
        );
        assert_eq!(r.node.nmt_state(), NmtState::Stopped);
        // Stopped: no SDO.
        assert!(
            r.frame(
                SdoRequest::UploadInitiate {
                    addr: objects::DEVICE_TYPE
                }
                .to_frame(id(3))
            )
            .is_empty()
        );
        r.nmt(NmtCommand::EnterPreOperational);
        assert_eq!(r.read(objects::HEARTBEAT_PRODUCER), Ok(vec![0, 0]));
        // Reset communication: boot-up again, 0x1017 back to 100 ms.
        r.nmt(NmtCommand::ResetCommunication);
        assert_eq!(
            r.tick(0.001),
            vec![
                Heartbeat {
                    node: id(3),
                    state: NmtState::BootUp
                }
                .to_frame()
            ]
        );
        assert_eq!(
            r.read(objects::HEARTBEAT_PRODUCER),
            Ok(100u16.to_le_bytes().to_vec())
        );
    }

    #[test]
    fn the_dictionary_reflects_the_drive_and_refuses_what_it_must() {
        let mut r = Rig::new(0);
        r.tick(0.001);
        assert_eq!(
            r.read(objects::DEVICE_TYPE),
            Ok(DEVICE_TYPE.to_le_bytes().to_vec())
        );
        assert_eq!(
            r.read(objects::SUPPORTED_DRIVE_MODES),
            Ok(0x43u32.to_le_bytes().to_vec())
        );
        assert_eq!(
            r.read(objects::identity(4)),
            Ok(3u32.to_le_bytes().to_vec())
        );
        assert_eq!(r.read(objects::IP_PERIOD_VALUE), Ok(vec![8]));
        assert_eq!(r.read(objects::IP_PERIOD_INDEX), Ok(vec![(-3i8) as u8]));
        // arm_1: ±3.12159 rad = ±178854 mdeg.
        assert_eq!(
            r.read(objects::SOFTWARE_LIMIT_MAX),
            Ok(178_854i32.to_le_bytes().to_vec())
        );
        assert_eq!(
            r.write(objects::MODES_OF_OPERATION, &[2]),
            Err(AbortCode::VALUE_RANGE_EXCEEDED)
        );
        assert_eq!(
            r.write(objects::MODES_OF_OPERATION, &[6]),
            Err(AbortCode::VALUE_RANGE_EXCEEDED)
        );
        r.write(objects::MODES_OF_OPERATION, &[1]).unwrap();
        assert_eq!(r.read(objects::MODES_OF_OPERATION_DISPLAY), Ok(vec![1]));
        assert_eq!(
            r.write(objects::STATUSWORD, &[0, 0]),
            Err(AbortCode::WRITE_READ_ONLY)
        );
        assert_eq!(
            r.write(objects::CONTROLWORD, &[0]),
            Err(AbortCode::LENGTH_TOO_LOW)
        );
        assert_eq!(
            r.write(objects::CONTROLWORD, &[0, 0, 0]),
            Err(AbortCode::LENGTH_TOO_HIGH)
        );
        assert_eq!(
            r.read(ObjectAddr::new(0x2000, 0)),
            Err(AbortCode::OBJECT_DOES_NOT_EXIST)
        );
        assert_eq!(
            r.read(ObjectAddr::new(0x6041, 1)),
            Err(AbortCode::SUB_INDEX_DOES_NOT_EXIST)
        );
        assert_eq!(
            r.write(objects::SOFTWARE_LIMIT_MAX, &200_000i32.to_le_bytes()),
            Err(AbortCode::VALUE_RANGE_EXCEEDED)
        );
        assert_eq!(
            r.write(objects::PROFILE_VELOCITY, &0u32.to_le_bytes()),
            Err(AbortCode::VALUE_RANGE_EXCEEDED)
        );
        r.write(objects::PROFILE_VELOCITY, &10_000u32.to_le_bytes())
            .unwrap();
        assert_eq!(
            r.read(objects::PROFILE_VELOCITY),
            Ok(10_000u32.to_le_bytes().to_vec())
        );
        assert_eq!(r.state(), DriveState::SwitchOnDisabled);
    }

    #[test]
    fn profile_position_moves_on_a_new_set_point() {
        let mut r = Rig::new(0);
        r.tick(0.001);
        r.write(objects::MODES_OF_OPERATION, &[1]).unwrap();
        r.write(objects::TARGET_POSITION, &5_000i32.to_le_bytes())
            .unwrap();
        r.enable();
        assert!(!r.axis.is_moving());
        r.cw(Controlword(0x001F));
        assert!(r.axis.is_moving());
        for _ in 0..5000 {
            r.tick(0.001);
        }
        let pos = r.read(objects::POSITION_ACTUAL).unwrap();
        assert_eq!(pos, 5_000i32.to_le_bytes().to_vec());
        let sw = r.read(objects::STATUSWORD).unwrap();
        let sw = Statusword(u16::from_le_bytes([sw[0], sw[1]]));
        assert!(sw.target_reached() && !sw.internal_limit_active(), "{sw}");
        // Beyond the software limit: refused, bit 11.
        r.write(objects::TARGET_POSITION, &500_000i32.to_le_bytes())
            .unwrap();
        r.cw(Controlword(0x000F));
        r.cw(Controlword(0x001F));
        assert!(!r.axis.is_moving());
        let sw = r.read(objects::STATUSWORD).unwrap();
        assert!(Statusword(u16::from_le_bytes([sw[0], sw[1]])).internal_limit_active());
    }

    #[test]
    fn interpolation_follows_set_points_on_sync_only_when_operational_and_enabled() {
        let mut r = Rig::new(0);
        r.tick(0.001);
        r.enable();
        // Pre-operational: RPDO and SYNC are ignored.
        assert!(r.rpdo(0x1F, 1000).is_empty());
        assert!(r.sync().is_empty());
        assert_eq!(r.node.drive.ip_setpoint, 0);
        r.nmt(NmtCommand::Start);
        for k in 1..=20 {
            r.rpdo(0x1F, k * 50);
            let out = r.sync();
            assert_eq!(out.len(), 2, "{out:?}");
            let (_, t1) = Tpdo1::from_frame(&out[0]).unwrap();
            assert_eq!(t1.statusword.state(), Ok(DriveState::OperationEnabled));
            assert!(t1.statusword.ip_mode_active());
            assert_eq!(t1.position, (k - 1) * 50);
            for _ in 0..10 {
                r.tick(0.001);
            }
        }
        assert_eq!(r.node.drive.position(&r.axis), 1000);
        // Without bit 4 the set-point is not applied.
        r.rpdo(0x0F, 5000);
        r.sync();
        assert!(!r.axis.is_moving());
        // A jump: following error.
        r.rpdo(0x1F, 1000);
        r.rpdo(0x1F, 90_000);
        let out = r.sync();
        assert_eq!(emcy_codes(&out), vec![0x8611]);
        let (_, t1) = Tpdo1::from_frame(&out[1]).unwrap();
        assert_eq!(t1.statusword.state(), Ok(DriveState::Fault));
        assert_eq!(
            r.read(objects::ERROR_CODE),
            Ok(0x8611u16.to_le_bytes().to_vec())
        );
        assert_eq!(r.read(objects::ERROR_REGISTER), Ok(vec![0x21]));
        assert!(!r.axis.is_moving());
        // Set-points do nothing in fault; the fault reset edge clears it with EMCY 0.
        r.rpdo(0x1F, 1000);
        r.sync();
        assert!(!r.axis.is_moving());
        let out = r.rpdo(0x80, 1000);
        assert_eq!(emcy_codes(&out), vec![0x0000]);
        assert_eq!(r.node.drive_state(), DriveState::SwitchOnDisabled);
        assert_eq!(r.read(objects::ERROR_REGISTER), Ok(vec![0]));
    }

    #[test]
    fn bunched_syncs_are_not_a_following_error() {
        let mut r = Rig::new(0);
        r.tick(0.001);
        r.enable();
        r.nmt(NmtCommand::Start);
        // arm_1: 0.436 rad/s = 25 mdeg/ms; 8 ms period: 200 mdeg per SYNC is the limit. Five
        // SYNCs at 150 mdeg each, without the axis moving in between.
        for k in 1..=5 {
            r.rpdo(0x1F, k * 150);
            assert!(emcy_codes(&r.sync()).is_empty(), "SYNC {k}");
        }
        for _ in 0..100 {
            r.tick(0.001);
        }
        assert_eq!(r.node.drive.position(&r.axis), 750);
        assert_eq!(r.node.drive_state(), DriveState::OperationEnabled);
    }

    #[test]
    fn quick_stop_and_nmt_stop_halt_and_raised_faults_are_reported() {
        let mut r = Rig::new(7); // the PG70, micrometre
        assert_eq!(r.node.units(), DeviceUnits::Micrometre);
        r.tick(0.001);
        r.enable();
        r.nmt(NmtCommand::Start);
        for k in 1..=10 {
            r.rpdo(0x1F, k * 100);
            r.sync();
            for _ in 0..5 {
                r.tick(0.001);
            }
        }
        assert!(r.axis.position > 0.0005);
        r.rpdo(0x1F, 1500);
        r.sync();
        r.tick(0.001);
        assert!(r.axis.is_moving());
        r.rpdo(0x02, 1500);
        assert_eq!(r.node.drive_state(), DriveState::QuickStopActive);
        assert!(!r.axis.is_moving() && r.axis.velocity == 0.0);
        r.tick(0.001);
        assert_eq!(r.node.drive_state(), DriveState::SwitchOnDisabled);
        // Enable operation does not bring it back from switch on disabled.
        r.rpdo(0x1F, 3000);
        r.sync();
        assert!(!r.axis.is_moving());

        let mut out = Vec::new();
        r.node.raise_fault(&mut r.axis, 0x4210, r.now, &mut out);
        assert_eq!(emcy_codes(&out), vec![0x4210]);
        let (_, e) = Emcy::from_frame(&out[0]).unwrap();
        assert_eq!(
            e.register.0,
            ErrorRegister::GENERIC | ErrorRegister::TEMPERATURE
        );
        assert_eq!(r.node.state_name(), "operational/fault");
        // Stopped: the EMCY waits; NMT stop halts.
        r.nmt(NmtCommand::Stop);
        let mut out = Vec::new();
        r.node.raise_fault(&mut r.axis, 0x2310, r.now, &mut out);
        assert!(out.is_empty());
        let out = r.nmt(NmtCommand::EnterPreOperational);
        assert_eq!(emcy_codes(&out), vec![0x2310]);
        // Reset node: back to the boot state.
        r.nmt(NmtCommand::ResetNode);
        r.tick(0.001);
        assert_eq!(r.node.state_name(), "pre-operational/switch on disabled");
        assert_eq!(r.read(objects::ERROR_CODE), Ok(vec![0, 0]));
    }

    #[test]
    fn an_invalid_node_id_stays_silent() {
        let mut cfg = SimConfig::default().modules[0].clone();
        cfg.node = 0;
        let mut node = CanOpenNode::new(&cfg);
        let mut axis = axis_for(&cfg);
        let mut out = Vec::new();
        node.on_tick(&mut axis, None, 1.0, &mut out);
        node.raise_fault(&mut axis, 1, 1.0, &mut out);
        node.on_frame(&mut axis, &Sync::default().to_frame(), 1.0, &mut out);
        assert!(out.is_empty());
    }
}
