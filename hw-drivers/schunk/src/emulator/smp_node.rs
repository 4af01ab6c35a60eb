//! The SMP personality of an emulated Schunk module (hardware reference section 4, items
//! 2–10): framing checks, command dispatch, module state, referencing, motion with impulse
//! messages, errors and the emergency stop, periodic GET_STATE, configuration.
//!
//! The [`Axis`] is in SI units (rad for a joint, m for the gripper's jaw distance); the node
//! speaks the module's unit system (config 0x06) on the bus and converts. Everything the
//! reference leaves open is an emulator choice, listed here:
//!
//! | situation | behaviour |
//! |---|---|
//! | unit systems | joints rad (3) or degree (4, default), the gripper mm (0, default), m (1) or inch (2); others are refused by SET_CONFIG with `[02 81 1E]` |
//! | framing fault, command byte known | `[02 cmd 1D]` (length) / `[02 cmd DC]` (fragment sequence) on `0x700 + id` (4.2) |
//! | framing fault, no command byte known | spontaneous CMD_INFO `[02 8A 1D]`, or CMD_WARNING `[02 89 DC]` on `0x300 + id`; nothing is latched |
//! | parameter values | NaN, ±∞ or negative velocity/acceleration/current/jerk/time → `[02 cmd 1E]`; zero target velocity or acceleration → `[02 cmd 1E]` (a motion would never end); values above the module's maxima are clamped to them |
//! | MOVE_VEL | the sign of the velocity is the direction; the optional current becomes the target current |
//! | MOVE_POS*, optional parameters | update the stored targets (4.6) |
//! | MOVE_POS_REL / MOVE_POS_TIME_REL | relative to the current position |
//! | MOVE_POS_TIME | velocity and acceleration up to the module maxima are used as needed; if the time cannot be met the motion is as fast as allowed and the reply is its real duration |
//! | initial target time | 5 s (no source gives one; the PY test vector replies 5.0) |
//! | CMD_REFERENCE | for both kinds: moves to `reference_position + reference_offset` at `reference_velocity`; the referenced bit is cleared until it arrives; refused like a motion while an error is pending |
//! | not referenced, GET_STATE | reports the axis position anyway |
//! | bare `[01 95]` | answered like mode 0x07 (position, velocity, current) |
//! | current | 0 A idle, half the nominal current while moving, the target current while pressing on an obstacle |
//! | soft limit during MOVE_VEL | stop, state bit 6, CMD_WARNING `[02 89 D5|D6]` (not latched as an error; bit 3 until the next motion command or CMD_ACK) |
//! | CMD_EMERGENCY_STOP | replies `"OK"` then `[02 88 D9]` on `0x300 + id`; state 0x61 with error 0xD9 and bit 4 clear (PY `get_state2`) |
//! | injected faults | the SMP error byte (`raise_fault` codes above 0xFF or 0 become 0xE1 ERROR_INTERNAL); they halt the axis, are transient, and CMD_ACK always clears them |
//! | CMD_ACK without an error | `"OK"` |
//! | GET_DETAILED_ERROR_INFO | the error (`88 code`), else a pending warning (`89 code`), else `[02 96 05]`; data 0.0 |
//! | impulse messages | on after power-up and reboot; CMD_TOGGLE_IMPULSE_MESSAGE flips them |
//! | SET_CONFIG | soft limits and gear ratio apply at once (soft limits are not stored, a reboot restores them); module id, unit system, maxima, reference offset apply after CMD_REBOOT; serial/order number, data CRC and EEPROM are refused with `[02 81 03]` (INFO_NO_RIGHTS); a soft limit that would exclude the current position is refused with `[02 81 1B]` |
//! | GET_CONFIG 0xFE (EEPROM) | `[02 80 03]`; unknown sub-parameters `[02 80 1E]` |
//! | CHANGE_USER | `"OK" 00` (no passwords are known; the level stays User) |
//! | CHECK_PC_MC_COMMUNICATION with a wrong pattern | `[02 E5 09]` (INFO_COMMUNICATION_ERROR) |

use super::axis::{Axis, AxisLimits, MotionEvent};
use super::{Module, ModuleKind, NodeBehaviour, Protocol};
use crate::frame::CanFrame;
use crate::smp::{
    Channel, Code, CommunicationMode, ConfigParam, ConfigValue, DetailedError, ModuleInfo, MovePos,
    MovePosTime, Reassembler, ReassemblyError, Reply, Request, Severity, SmpId, State, StateByte,
    StateMode, TestPattern, UnitSystem, User, cmd,
};

/// The configuration of one emulated SMP module (hardware reference 4.4, 1.2.8). Lengths and
/// angles are SI (m, rad, and per second); the node converts to its unit system.
#[derive(Debug, Clone, PartialEq)]
pub struct SmpNodeConfig {
    /// The module id (1–255): commands on `0x500 + id`, replies on `0x700 + id`.
    pub id: u8,
    /// A joint (starts referenced) or the gripper (starts unreferenced, state 0x20).
    pub kind: ModuleKind,
    /// The unit system at power-up (config 0x06): angular for joints, linear for the gripper.
    pub unit_system: UnitSystem,
    /// Soft limits (config 0x07/0x08) and maxima of velocity and acceleration (0x09/0x0A).
    pub limits: AxisLimits,
    /// Maximum current, A (0x0B).
    pub max_current: f32,
    /// Nominal current, A (0x0C): the initial target current.
    pub nom_current: f32,
    /// Maximum jerk, m/s³ or rad/s³ (0x0D): half of it is the initial target jerk.
    pub max_jerk: f32,
    /// Position at power-up.
    pub initial_position: f32,
    /// Where CMD_REFERENCE moves to.
    pub reference_position: f32,
    /// How fast CMD_REFERENCE moves (at most the maximum velocity).
    pub reference_velocity: f32,
    /// Module type in the module info (ASCII, at most 8 bytes; must not start with a byte
    /// that is a config sub-parameter, 0x01–0x18 or 0xFE).
    pub module_type: String,
    /// Serial number (0x15).
    pub serial_number: u32,
    /// Order number (0x16).
    pub order_number: u32,
    /// Gear ratio (0x18).
    pub gear_ratio: f32,
}

impl SmpNodeConfig {
    /// A PG70 gripper (hardware reference 2.4, PG70S): jaw distance 0–69 mm, 83 mm/s,
    /// 320 mm/s², unit system mm; starts at 30 mm, unreferenced; references to 0 mm at
    /// 20 mm/s (design).
    pub fn gripper(id: u8) -> Self {
        Self {
            id,
            kind: ModuleKind::Gripper,
            unit_system: UnitSystem::Millimetre,
            limits: AxisLimits {
                max_velocity: 0.083,
                max_acceleration: 0.32,
                soft_low: 0.0,
                soft_high: 0.069,
            },
            max_current: 3.0,
            nom_current: 1.0,
            max_jerk: 3.2,
            initial_position: 0.03,
            reference_position: 0.0,
            reference_velocity: 0.02,
            module_type: "PG70".into(),
            serial_number: 70_000 + u32::from(id),
            order_number: 370_100,
            gear_ratio: 1.0,
        }
    }

    /// A PRL joint of the LWA 4D (hardware reference 2.2, arm_1 limits): ±(π − 0.02) rad,
    /// 0.43633 rad/s, 0.8 rad/s², unit system degree; starts at 0, referenced (absolute
    /// encoder).
    pub fn joint(id: u8) -> Self {
        Self {
            id,
            kind: ModuleKind::Joint,
            unit_system: UnitSystem::Degree,
            limits: AxisLimits {
                max_velocity: 0.436_33,
                max_acceleration: 0.8,
                soft_low: -3.121_59,
                soft_high: 3.121_59,
            },
            max_current: 10.0,
            nom_current: 5.0,
            max_jerk: 8.0,
            initial_position: 0.0,
            reference_position: 0.0,
            reference_velocity: 0.1,
            module_type: "PRL".into(),
            serial_number: 10_000 + u32::from(id),
            order_number: 306_000,
            gear_ratio: 1.0,
        }
    }

    /// The axis this module moves, at its initial position, with these limits.
    pub fn axis(&self) -> Axis {
        let position = self
            .initial_position
            .clamp(self.limits.soft_low, self.limits.soft_high);
        Axis::new(self.limits, position)
    }
}

/// The configuration values as the module keeps them (SI).
#[derive(Debug, Clone, PartialEq)]
struct Params {
    module_id: u8,
    group_id: u8,
    serial_baudrate: u16,
    can_baudrate: u16,
    communication_mode: CommunicationMode,
    unit_system: UnitSystem,
    soft_high: f32,
    soft_low: f32,
    max_velocity: f32,
    max_acceleration: f32,
    max_current: f32,
    nom_current: f32,
    max_jerk: f32,
    offset_phase_a: u16,
    offset_phase_b: u16,
    data_crc: u16,
    reference_offset: f32,
    serial_number: u32,
    order_number: u32,
    gear_ratio: f32,
}

impl Params {
    fn from_config(c: &SmpNodeConfig) -> Self {
        Self {
            module_id: c.id,
            group_id: 0,
            serial_baudrate: 9600,
            can_baudrate: 500,
            communication_mode: CommunicationMode::Can,
            unit_system: c.unit_system,
            soft_high: c.limits.soft_high,
            soft_low: c.limits.soft_low,
            max_velocity: c.limits.max_velocity,
            max_acceleration: c.limits.max_acceleration,
            max_current: c.max_current,
            nom_current: c.nom_current,
            max_jerk: c.max_jerk,
            offset_phase_a: 0,
            offset_phase_b: 0,
            data_crc: 0,
            reference_offset: 0.0,
            serial_number: c.serial_number,
            order_number: c.order_number,
            gear_ratio: c.gear_ratio,
        }
    }
}

/// The targets later motions use (4.4), SI.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Targets {
    velocity: f32,
    acceleration: f32,
    jerk: f32,
    current: f32,
    time: f32,
}

impl Targets {
    /// 10 % / 10 % / 50 % of the maxima, nominal current (1.2.6, PY); 5 s (design).
    fn initial(p: &Params) -> Self {
        Self {
            velocity: 0.1 * p.max_velocity,
            acceleration: 0.1 * p.max_acceleration,
            jerk: 0.5 * p.max_jerk,
            current: p.nom_current,
            time: 5.0,
        }
    }
}

/// GET_STATE with `time > 0` (4.9).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Periodic {
    period: f64,
    mode: StateMode,
    next_s: f64,
}

/// Which kind of motion the axis is doing, for what its end means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Activity {
    Idle,
    Referencing,
    Moving,
    Stopping,
}

/// Why a command is refused: the code of its negative reply `[02 cmd code]`.
type Refusal = Code;

/// Checked optional motion parameters (SI), stored only if the command is carried out.
#[derive(Debug, Clone, Copy, Default)]
struct NewTargets {
    velocity: Option<f32>,
    acceleration: Option<f32>,
    current: Option<f32>,
    jerk: Option<f32>,
}

/// One emulated SMP module (hardware reference section 4): a [`NodeBehaviour`] that answers
/// frames on `0x500 + id` for the [`Axis`] it is given.
#[derive(Debug, Clone)]
pub struct SmpNode {
    config: SmpNodeConfig,
    /// EEPROM values: what GET_CONFIG reports (soft limits and gear ratio excepted) and what
    /// CMD_REBOOT puts in effect.
    stored: Params,
    /// The values in effect.
    active: Params,
    targets: Targets,
    reassembler: Reassembler,
    referenced: bool,
    activity: Activity,
    error: Option<Code>,
    warning: Option<Code>,
    move_end: bool,
    position_reached: bool,
    pressing: bool,
    impulse: bool,
    periodic: Option<Periodic>,
    /// The last position target, SI and as commanded, so that a reached target reads back
    /// exactly as it was sent.
    last_target: Option<(f32, f32)>,
}

impl SmpNode {
    /// A module as it is after power-up.
    pub fn new(config: SmpNodeConfig) -> Self {
        let params = Params::from_config(&config);
        Self {
            targets: Targets::initial(&params),
            stored: params.clone(),
            active: params,
            reassembler: Reassembler::new(),
            referenced: config.kind == ModuleKind::Joint,
            activity: Activity::Idle,
            error: None,
            warning: None,
            move_end: false,
            position_reached: false,
            pressing: false,
            impulse: true,
            periodic: None,
            last_target: None,
            config,
        }
    }

    /// An emulator [`Module`]: this node and the axis of `config`.
    pub fn module(config: SmpNodeConfig, name: &str) -> Module {
        Module {
            name: name.into(),
            kind: config.kind,
            axis: config.axis(),
            behaviour: Box::new(SmpNode::new(config)),
        }
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &SmpNodeConfig {
        &self.config
    }

    /// The module id it answers to now (changes after SET_CONFIG 0x01 and CMD_REBOOT).
    pub fn id(&self) -> u8 {
        self.active.module_id
    }

    /// The unit system in effect.
    pub fn unit_system(&self) -> UnitSystem {
        self.active.unit_system
    }

    /// The pending error (0xD9 after an emergency stop), if any.
    pub fn error(&self) -> Option<Code> {
        self.error
    }

    /// Whether the module is referenced (state bit 0).
    pub fn referenced(&self) -> bool {
        self.referenced
    }

    /// The state byte of GET_STATE (1.2.7, 4.4) for the axis in its present state.
    pub fn state_byte(&self, axis: &Axis) -> StateByte {
        let moving = axis.is_moving();
        let faulted = self.error.is_some_and(|e| e != Code::ERROR_EMERGENCY_STOP);
        StateByte(0)
            .with(StateByte::REFERENCED, self.referenced)
            .with(StateByte::MOVING, moving)
            .with(StateByte::WARNING, self.warning.is_some())
            .with(StateByte::ERROR, faulted)
            .with(StateByte::BRAKE, !moving)
            .with(StateByte::MOVE_END, self.move_end)
            .with(StateByte::POSITION_REACHED, self.position_reached)
    }

    // ----- units -----

    /// Module units per SI unit.
    fn scale(unit: UnitSystem) -> f64 {
        match unit {
            UnitSystem::Millimetre => 1000.0,
            UnitSystem::Inch => 1.0 / 0.0254,
            UnitSystem::Degree => 180.0 / std::f64::consts::PI,
            _ => 1.0,
        }
    }

    fn unit_fits(&self, unit: UnitSystem) -> bool {
        match self.config.kind {
            ModuleKind::Joint => matches!(unit, UnitSystem::Radian | UnitSystem::Degree),
            ModuleKind::Gripper => matches!(
                unit,
                UnitSystem::Millimetre | UnitSystem::Metre | UnitSystem::Inch
            ),
        }
    }

    fn to_unit(&self, si: f32) -> f32 {
        (f64::from(si) * Self::scale(self.active.unit_system)) as f32
    }

    fn to_si(&self, unit: f32) -> f32 {
        (f64::from(unit) / Self::scale(self.active.unit_system)) as f32
    }

    /// The axis position in module units; a reached target reads back as commanded.
    fn position_unit(&self, axis: &Axis) -> f32 {
        match self.last_target {
            Some((si, unit)) if si == axis.position => unit,
            _ => self.to_unit(axis.position),
        }
    }

    // ----- output -----

    fn send(&self, reply: Reply, out: &mut Vec<CanFrame>) {
        match reply.to_frames(self.id()) {
            Ok(frames) => out.extend(frames),
            Err(e) => tracing::warn!("SMP module {}: cannot encode {reply:?}: {e}", self.id()),
        }
    }

    /// `[02 cmd code]`; a spontaneous message where the command byte cannot carry a
    /// negative reply (0x88–0x8A, fragment markers).
    fn refuse(&self, command: Option<u8>, code: Code, out: &mut Vec<CanFrame>) {
        let refusable = command.filter(|c| {
            Severity::from_command(*c).is_none() && !(cmd::FRAG_START..=cmd::FRAG_END).contains(c)
        });
        let reply = match refusable {
            Some(command) => Reply::Refused { command, code },
            None => Reply::Spontaneous {
                severity: if code.is_info() {
                    Severity::Info
                } else {
                    Severity::Warning
                },
                code,
            },
        };
        self.send(reply, out);
    }

    fn state(&self, axis: &Axis, mode: StateMode) -> State {
        let current = if self.pressing {
            self.targets.current
        } else if axis.is_moving() {
            0.5 * self.active.nom_current
        } else {
            0.0
        };
        State {
            position: mode.position().then(|| self.position_unit(axis)),
            velocity: mode.velocity().then(|| self.to_unit(axis.velocity)),
            current: mode.current().then_some(current),
            state: self.state_byte(axis),
            error: self.error.unwrap_or(Code::NO_ERROR),
        }
    }

    /// Puts the limits in effect on the axis.
    fn sync(&self, axis: &mut Axis) {
        axis.limits = AxisLimits {
            max_velocity: self.active.max_velocity,
            max_acceleration: self.active.max_acceleration,
            soft_low: self.active.soft_low,
            soft_high: self.active.soft_high,
        };
    }

    // ----- dispatch -----

    fn on_message(&mut self, axis: &mut Axis, bytes: &[u8], now_s: f64, out: &mut Vec<CanFrame>) {
        let command = bytes.first().copied();
        let request = match Request::decode(bytes) {
            Ok(r) => r,
            Err(e) => {
                let code = e.code().unwrap_or(Code::INFO_WRONG_PARAMETER);
                self.refuse(command, code, out);
                return;
            }
        };
        let c = request.command();
        let result = self.execute(axis, request, now_s, out);
        if let Err(code) = result {
            self.refuse(Some(c), code, out);
        }
    }

    /// Carries out a request; its positive reply (and anything that follows it) goes to
    /// `out`, a refusal is returned.
    fn execute(
        &mut self,
        axis: &mut Axis,
        request: Request,
        now_s: f64,
        out: &mut Vec<CanFrame>,
    ) -> Result<(), Refusal> {
        use Request as R;
        let c = request.command();
        match request {
            R::GetConfig(None) => self.send(Reply::ModuleInfo(self.module_info()), out),
            R::GetConfig(Some(p)) => {
                let v = self.config_value(p)?;
                self.send(Reply::Config(v), out);
            }
            R::SetConfig(v) => {
                let p = v.param();
                self.set_config(axis, v)?;
                self.send(Reply::ConfigSet(p), out);
            }
            R::Ack => {
                self.error = None;
                self.warning = None;
                self.send(Reply::Ok(c), out);
            }
            R::EmergencyStop => {
                axis.halt();
                self.activity = Activity::Idle;
                self.error = Some(Code::ERROR_EMERGENCY_STOP);
                self.move_end = true;
                self.position_reached = false;
                self.pressing = false;
                self.send(Reply::Ok(c), out);
                self.send(
                    Reply::Spontaneous {
                        severity: Severity::Error,
                        code: Code::ERROR_EMERGENCY_STOP,
                    },
                    out,
                );
            }
            R::Stop => {
                axis.profile_acceleration = self.targets.acceleration;
                axis.stop();
                if axis.is_moving() {
                    self.activity = Activity::Stopping;
                }
                self.pressing = false;
                self.send(Reply::Ok(c), out);
            }
            R::Reference => {
                self.motion_allowed(false)?;
                let target = (self.config.reference_position + self.active.reference_offset)
                    .clamp(self.active.soft_low, self.active.soft_high);
                self.begin_motion(axis);
                axis.profile_velocity = self
                    .config
                    .reference_velocity
                    .min(self.active.max_velocity)
                    .max(1e-6);
                axis.profile_acceleration = self.targets.acceleration;
                axis.move_to(target)
                    .map_err(|_| Code::INFO_VALUE_LIMIT_MAX)?;
                self.referenced = false;
                self.activity = Activity::Referencing;
                self.last_target = Some((target, self.to_unit(target)));
                self.send(Reply::Ok(c), out);
            }
            R::GetState(None) => self.send(Reply::State(self.state(axis, StateMode::ALL)), out),
            R::GetState(Some(s)) => {
                if !s.period.is_finite() || s.period < 0.0 {
                    return Err(Code::INFO_WRONG_PARAMETER);
                }
                self.periodic = (s.period > 0.0).then(|| Periodic {
                    period: f64::from(s.period),
                    mode: s.mode,
                    next_s: now_s + f64::from(s.period),
                });
                self.send(Reply::State(self.state(axis, s.mode)), out);
            }
            R::GetDetailedErrorInfo => {
                let (severity, code) = match (self.error, self.warning) {
                    (Some(e), _) => (Severity::Error, e),
                    (None, Some(w)) => (Severity::Warning, w),
                    (None, None) => return Err(Code::INFO_FAILED),
                };
                self.send(
                    Reply::DetailedError(DetailedError {
                        severity,
                        code,
                        data: 0.0,
                    }),
                    out,
                );
            }
            R::SetTargetVel(v) => {
                self.targets.velocity = self.positive_rate(v, self.active.max_velocity)?;
                self.send(Reply::Ok(c), out);
            }
            R::SetTargetAcc(v) => {
                self.targets.acceleration = self.positive_rate(v, self.active.max_acceleration)?;
                self.send(Reply::Ok(c), out);
            }
            R::SetTargetJerk(v) => {
                self.targets.jerk = self.to_si(non_negative(v)?).min(self.active.max_jerk);
                self.send(Reply::Ok(c), out);
            }
            R::SetTargetCur(v) => {
                self.targets.current = non_negative(v)?.min(self.active.max_current);
                self.send(Reply::Ok(c), out);
            }
            R::SetTargetTime(v) => {
                self.targets.time = non_negative(v)?;
                self.send(Reply::Ok(c), out);
            }
            R::MovePos(m) => {
                let t = self.move_pos(axis, m, false)?;
                self.send(move_reply(c, t), out);
            }
            R::MovePosRel(m) => {
                let t = self.move_pos(axis, m, true)?;
                self.send(move_reply(c, t), out);
            }
            R::MovePosTime(m) => {
                let t = self.move_pos_time(axis, m, false)?;
                self.send(move_reply(c, t), out);
            }
            R::MovePosTimeRel(m) => {
                let t = self.move_pos_time(axis, m, true)?;
                self.send(move_reply(c, t), out);
            }
            R::MoveVel { velocity, current } => {
                if !velocity.is_finite() {
                    return Err(Code::INFO_WRONG_PARAMETER);
                }
                let current = current.map(non_negative).transpose()?;
                self.motion_allowed(true)?;
                if let Some(i) = current {
                    self.targets.current = i.min(self.active.max_current);
                }
                self.begin_motion(axis);
                axis.profile_acceleration = self.targets.acceleration;
                axis.move_velocity(self.to_si(velocity));
                self.activity = Activity::Moving;
                self.last_target = None;
                self.send(Reply::Ok(c), out);
            }
            R::Reboot => {
                self.send(Reply::Ok(c), out);
                self.reboot(axis);
                self.send(
                    Reply::Spontaneous {
                        severity: Severity::Info,
                        code: Code::INFO_BOOT,
                    },
                    out,
                );
            }
            R::ChangeUser { .. } => self.send(Reply::UserChanged(User::User), out),
            R::CheckMcPcCommunication => {
                self.send(Reply::McPcPattern(TestPattern::REFERENCE), out);
            }
            R::CheckPcMcCommunication(p) => {
                if p != TestPattern::REFERENCE {
                    return Err(Code::INFO_COMMUNICATION_ERROR);
                }
                self.send(Reply::PcMcChecked(0), out);
            }
            R::ToggleImpulseMessage => {
                self.impulse = !self.impulse;
                self.send(Reply::ImpulseMessages(self.impulse), out);
            }
            R::Unknown { .. } => return Err(Code::INFO_UNKNOWN_COMMAND),
        }
        Ok(())
    }

    /// Motion commands are refused while an error is pending (with its code) and, unless
    /// referencing, before the module is referenced (4.5, 4.8).
    fn motion_allowed(&self, needs_reference: bool) -> Result<(), Refusal> {
        if let Some(e) = self.error {
            return Err(e);
        }
        if needs_reference && !self.referenced {
            return Err(Code::NOT_REFERENCED);
        }
        Ok(())
    }

    /// A velocity or acceleration target: finite and positive, clamped to `max` (SI).
    fn positive_rate(&self, v: f32, max: f32) -> Result<f32, Refusal> {
        if !v.is_finite() || v <= 0.0 {
            return Err(Code::INFO_WRONG_PARAMETER);
        }
        Ok(self.to_si(v).min(max))
    }

    /// The optional MOVE_POS* parameters, checked and converted (SI), not yet stored.
    fn check_targets(
        &self,
        velocity: Option<f32>,
        acceleration: Option<f32>,
        current: Option<f32>,
        jerk: Option<f32>,
    ) -> Result<NewTargets, Refusal> {
        Ok(NewTargets {
            velocity: velocity
                .map(|v| self.positive_rate(v, self.active.max_velocity))
                .transpose()?,
            acceleration: acceleration
                .map(|a| self.positive_rate(a, self.active.max_acceleration))
                .transpose()?,
            current: current
                .map(non_negative)
                .transpose()?
                .map(|i| i.min(self.active.max_current)),
            jerk: jerk
                .map(non_negative)
                .transpose()?
                .map(|j| self.to_si(j).min(self.active.max_jerk)),
        })
    }

    /// The optional MOVE_POS* parameters become the targets (design, 4.6).
    fn store_targets(&mut self, t: NewTargets) {
        if let Some(v) = t.velocity {
            self.targets.velocity = v;
        }
        if let Some(a) = t.acceleration {
            self.targets.acceleration = a;
        }
        if let Some(i) = t.current {
            self.targets.current = i;
        }
        if let Some(j) = t.jerk {
            self.targets.jerk = j;
        }
    }

    /// The SI target of an absolute or relative position in module units (already checked
    /// finite), checked against the soft limits as the master reads them (4.6: `[02 cmd 1B]`).
    fn target(&self, axis: &Axis, position: f32, relative: bool) -> Result<(f32, f32), Refusal> {
        let unit = if relative {
            self.position_unit(axis) + position
        } else {
            position
        };
        let (lo, hi) = (
            self.to_unit(self.active.soft_low),
            self.to_unit(self.active.soft_high),
        );
        if !unit.is_finite() || unit < lo || unit > hi {
            return Err(Code::INFO_VALUE_LIMIT_MAX);
        }
        let si = self
            .to_si(unit)
            .clamp(self.active.soft_low, self.active.soft_high);
        Ok((si, unit))
    }

    /// Clears the end-of-motion bits of the previous motion (4.4).
    fn begin_motion(&mut self, axis: &mut Axis) {
        self.position_reached = false;
        self.move_end = false;
        self.pressing = false;
        self.warning = None;
        self.sync(axis);
    }

    fn start_position_move(&mut self, axis: &mut Axis, target: (f32, f32)) -> Result<f32, Refusal> {
        let t = axis
            .move_to(target.0)
            .map_err(|_| Code::INFO_VALUE_LIMIT_MAX)?;
        self.activity = Activity::Moving;
        self.last_target = Some(target);
        Ok(t)
    }

    /// The checks every MOVE_POS* makes, in order: parameters (1E), pending error (its code),
    /// reference (06), soft limits (1B).
    fn check_move(
        &self,
        axis: &Axis,
        position: f32,
        relative: bool,
        targets: (Option<f32>, Option<f32>, Option<f32>, Option<f32>),
    ) -> Result<((f32, f32), NewTargets), Refusal> {
        if !position.is_finite() {
            return Err(Code::INFO_WRONG_PARAMETER);
        }
        let new = self.check_targets(targets.0, targets.1, targets.2, targets.3)?;
        self.motion_allowed(true)?;
        Ok((self.target(axis, position, relative)?, new))
    }

    /// MOVE_POS / MOVE_POS_REL: the estimated duration (s).
    fn move_pos(&mut self, axis: &mut Axis, m: MovePos, relative: bool) -> Result<f32, Refusal> {
        let (target, new) = self.check_move(
            axis,
            m.position,
            relative,
            (m.velocity, m.acceleration, m.current, m.jerk),
        )?;
        self.store_targets(new);
        self.begin_motion(axis);
        axis.profile_velocity = self.targets.velocity;
        axis.profile_acceleration = self.targets.acceleration;
        self.start_position_move(axis, target)
    }

    /// MOVE_POS_TIME / MOVE_POS_TIME_REL: the duration (s) — the requested one if the
    /// maxima allow it, else the shortest possible.
    fn move_pos_time(
        &mut self,
        axis: &mut Axis,
        m: MovePosTime,
        relative: bool,
    ) -> Result<f32, Refusal> {
        let time = m.time.map(non_negative).transpose()?;
        let (target, new) = self.check_move(
            axis,
            m.position,
            relative,
            (m.velocity, m.acceleration, m.current, None),
        )?;
        self.store_targets(new);
        if let Some(t) = time {
            self.targets.time = t;
        }
        self.begin_motion(axis);
        let t = self.targets.time;
        let d = (target.0 - axis.position).abs();
        let (v_max, a_max) = (self.active.max_velocity, self.active.max_acceleration);
        // A trapezoid of duration t over d: v² − a·t·v + a·d = 0, solvable if a·t² ≥ 4d.
        let mut a = self.targets.acceleration.min(a_max);
        if a * t * t < 4.0 * d {
            a = (4.0 * d / (t * t)).min(a_max);
        }
        let disc = a * a * t * t - 4.0 * a * d;
        let (v, exact) = if disc >= 0.0 {
            let v = (a * t - disc.sqrt()) / 2.0;
            (v, v <= v_max)
        } else {
            ((a * d).sqrt(), false)
        };
        axis.profile_velocity = v.min(v_max).max(1e-6);
        axis.profile_acceleration = a.max(1e-6);
        let estimate = self.start_position_move(axis, target)?;
        Ok(if exact && d > 0.0 { t } else { estimate })
    }

    // ----- configuration -----

    fn module_info(&self) -> ModuleInfo {
        let mut module_type = [0u8; 8];
        for (dst, src) in module_type.iter_mut().zip(self.config.module_type.bytes()) {
            *dst = src;
        }
        let mut firmware_date = [b' '; 21];
        for (dst, src) in firmware_date.iter_mut().zip(b"00:00:00  Jan  1 2024") {
            *dst = *src;
        }
        ModuleInfo {
            module_type,
            order_number: self.active.order_number,
            firmware_version: 121,
            protocol_version: 3,
            hardware_version: 530,
            firmware_date,
            reserved: *b"\0EMU ",
        }
    }

    fn config_value(&self, p: ConfigParam) -> Result<ConfigValue, Refusal> {
        use ConfigParam as P;
        use ConfigValue as V;
        let s = &self.stored;
        let u = |si: f32| (f64::from(si) * Self::scale(s.unit_system)) as f32;
        Ok(match p {
            P::ModuleId => V::ModuleId(s.module_id),
            P::GroupId => V::GroupId(s.group_id),
            P::SerialBaudrate => V::SerialBaudrate(s.serial_baudrate),
            P::CanBaudrate => V::CanBaudrate(s.can_baudrate),
            P::CommunicationMode => V::CommunicationMode(s.communication_mode),
            P::UnitSystem => V::UnitSystem(s.unit_system),
            // Soft limits are in effect at once and not stored: report what applies.
            P::SoftHigh => V::SoftHigh(self.to_unit(self.active.soft_high)),
            P::SoftLow => V::SoftLow(self.to_unit(self.active.soft_low)),
            P::MaxVelocity => V::MaxVelocity(u(s.max_velocity)),
            P::MaxAcceleration => V::MaxAcceleration(u(s.max_acceleration)),
            P::MaxCurrent => V::MaxCurrent(s.max_current),
            P::NomCurrent => V::NomCurrent(s.nom_current),
            P::MaxJerk => V::MaxJerk(u(s.max_jerk)),
            P::OffsetPhaseA => V::OffsetPhaseA(s.offset_phase_a),
            P::OffsetPhaseB => V::OffsetPhaseB(s.offset_phase_b),
            P::DataCrc => V::DataCrc(s.data_crc),
            P::ReferenceOffset => V::ReferenceOffset(u(s.reference_offset)),
            P::SerialNumber => V::SerialNumber(s.serial_number),
            P::OrderNumber => V::OrderNumber(s.order_number),
            P::GearRatio => V::GearRatio(self.active.gear_ratio),
            P::Eeprom => return Err(Code::INFO_NO_RIGHTS),
            P::Other(_) => return Err(Code::INFO_WRONG_PARAMETER),
        })
    }

    /// A value in the unit system that will apply after the reboot (the stored one).
    fn stored_si(&self, v: f32) -> Result<f32, Refusal> {
        if !v.is_finite() || v <= 0.0 {
            return Err(Code::INFO_WRONG_PARAMETER);
        }
        Ok((f64::from(v) / Self::scale(self.stored.unit_system)) as f32)
    }

    fn set_config(&mut self, axis: &mut Axis, v: ConfigValue) -> Result<(), Refusal> {
        use ConfigValue as V;
        const WRONG: Code = Code::INFO_WRONG_PARAMETER;
        match v {
            V::ModuleId(0) => return Err(WRONG),
            V::ModuleId(id) => self.stored.module_id = id,
            V::GroupId(g) => self.stored.group_id = g,
            V::SerialBaudrate(b) => {
                if ![1200, 2400, 4800, 9600, 19200, 38400].contains(&b) {
                    return Err(WRONG);
                }
                self.stored.serial_baudrate = b;
            }
            V::CanBaudrate(b) => {
                if ![50, 100, 125, 250, 500, 800, 1000].contains(&b) {
                    return Err(WRONG);
                }
                self.stored.can_baudrate = b;
            }
            V::CommunicationMode(CommunicationMode::Other(_)) => return Err(WRONG),
            V::CommunicationMode(m) => self.stored.communication_mode = m,
            V::UnitSystem(u) => {
                if !self.unit_fits(u) {
                    return Err(WRONG);
                }
                self.stored.unit_system = u;
            }
            V::SoftHigh(h) | V::SoftLow(h) if !h.is_finite() => return Err(WRONG),
            V::SoftHigh(h) => {
                if h < self.to_unit(self.active.soft_low) {
                    return Err(WRONG);
                }
                if self.position_unit(axis) > h {
                    return Err(Code::INFO_VALUE_LIMIT_MAX);
                }
                self.active.soft_high = self.to_si(h).max(axis.position);
                self.sync(axis);
            }
            V::SoftLow(l) => {
                if l > self.to_unit(self.active.soft_high) {
                    return Err(WRONG);
                }
                if self.position_unit(axis) < l {
                    return Err(Code::INFO_VALUE_LIMIT_MAX);
                }
                self.active.soft_low = self.to_si(l).min(axis.position);
                self.sync(axis);
            }
            V::MaxVelocity(x) => self.stored.max_velocity = self.stored_si(x)?,
            V::MaxAcceleration(x) => self.stored.max_acceleration = self.stored_si(x)?,
            V::MaxJerk(x) => self.stored.max_jerk = self.stored_si(x)?,
            V::MaxCurrent(x) => self.stored.max_current = positive(x)?,
            V::NomCurrent(x) => self.stored.nom_current = positive(x)?,
            V::OffsetPhaseA(x) => self.stored.offset_phase_a = x,
            V::OffsetPhaseB(x) => self.stored.offset_phase_b = x,
            V::ReferenceOffset(x) => {
                if !x.is_finite() {
                    return Err(WRONG);
                }
                self.stored.reference_offset =
                    (f64::from(x) / Self::scale(self.stored.unit_system)) as f32;
            }
            V::GearRatio(g) => {
                let g = positive(g)?;
                self.stored.gear_ratio = g;
                self.active.gear_ratio = g;
            }
            V::DataCrc(_) | V::SerialNumber(_) | V::OrderNumber(_) | V::Eeprom(_) => {
                return Err(Code::INFO_NO_RIGHTS);
            }
            V::Other { .. } => return Err(WRONG),
        }
        Ok(())
    }

    /// CMD_REBOOT (4.10): the stored configuration takes effect, volatile state is reset
    /// (targets, error, reference of a gripper, impulse flag, periodic state); the axis
    /// stops where it is.
    fn reboot(&mut self, axis: &mut Axis) {
        axis.halt();
        let mut params = self.stored.clone();
        // Soft limits are not stored: the configured ones return.
        params.soft_low = self.config.limits.soft_low;
        params.soft_high = self.config.limits.soft_high;
        self.active = params;
        self.targets = Targets::initial(&self.active);
        self.reassembler.clear();
        self.referenced = self.config.kind == ModuleKind::Joint;
        self.activity = Activity::Idle;
        self.error = None;
        self.warning = None;
        self.move_end = false;
        self.position_reached = false;
        self.pressing = false;
        self.impulse = true;
        self.periodic = None;
        self.last_target = None;
        self.sync(axis);
    }

    fn on_motion_event(&mut self, axis: &mut Axis, event: MotionEvent, out: &mut Vec<CanFrame>) {
        match event {
            MotionEvent::Reached(si) => {
                if self.activity == Activity::Referencing {
                    self.referenced = true;
                }
                self.activity = Activity::Idle;
                self.position_reached = true;
                if self.impulse {
                    let pos = match self.last_target {
                        Some((t, unit)) if t == si => unit,
                        _ => self.to_unit(si),
                    };
                    self.send(Reply::PositionReached(pos), out);
                }
            }
            MotionEvent::Blocked(si) => {
                self.activity = Activity::Idle;
                self.move_end = true;
                self.pressing = true;
                if self.impulse {
                    self.send(Reply::MoveBlocked(self.to_unit(si)), out);
                }
            }
            MotionEvent::SoftLimit { upper, .. } => {
                self.activity = Activity::Idle;
                self.move_end = true;
                let code = if upper {
                    Code::ERROR_SOFT_HIGH
                } else {
                    Code::ERROR_SOFT_LOW
                };
                self.warning = Some(code);
                self.send(
                    Reply::Spontaneous {
                        severity: Severity::Warning,
                        code,
                    },
                    out,
                );
            }
            MotionEvent::Stopped(_) => self.activity = Activity::Idle,
            MotionEvent::FollowingError { .. } => self.fault(axis, Code::ERROR_TOW, out),
        }
    }

    /// A device fault: the error byte and state bit 4, the axis halts, CMD_ERROR on
    /// `0x300 + id` (4.8).
    fn fault(&mut self, axis: &mut Axis, code: Code, out: &mut Vec<CanFrame>) {
        axis.halt();
        self.activity = Activity::Idle;
        self.pressing = false;
        self.position_reached = false;
        self.error = Some(code);
        self.send(
            Reply::Spontaneous {
                severity: Severity::Error,
                code,
            },
            out,
        );
    }
}

fn move_reply(command: u8, seconds: f32) -> Reply {
    if seconds.is_finite() {
        Reply::MoveTime { command, seconds }
    } else {
        Reply::Ok(command)
    }
}

fn non_negative(v: f32) -> Result<f32, Refusal> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(Code::INFO_WRONG_PARAMETER)
    }
}

fn positive(v: f32) -> Result<f32, Refusal> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Code::INFO_WRONG_PARAMETER)
    }
}

impl NodeBehaviour for SmpNode {
    fn node(&self) -> u8 {
        self.id()
    }

    fn protocol(&self) -> Protocol {
        Protocol::Smp
    }

    /// Frames on `0x500 + id` only (4.11); everything else on the bus is ignored.
    fn on_frame(&mut self, axis: &mut Axis, frame: &CanFrame, now_s: f64, out: &mut Vec<CanFrame>) {
        if frame.id() != SmpId::new(Channel::Command, self.id()).can_id() {
            return;
        }
        self.sync(axis);
        match self.reassembler.push(frame) {
            Ok(None) => {}
            Ok(Some(message)) => self.on_message(axis, message.bytes(), now_s, out),
            Err(e) => {
                let code = e.code().unwrap_or(Code::INFO_MESSAGE_LENGTH);
                let command = match &e {
                    ReassemblyError::LengthMismatch { command, .. }
                    | ReassemblyError::Fragmentation { command, .. } => *command,
                    _ => None,
                };
                tracing::debug!("SMP module {}: {e}", self.id());
                self.refuse(command, code, out);
            }
        }
    }

    fn on_tick(
        &mut self,
        axis: &mut Axis,
        event: Option<MotionEvent>,
        now_s: f64,
        out: &mut Vec<CanFrame>,
    ) {
        self.sync(axis);
        if let Some(e) = event {
            self.on_motion_event(axis, e, out);
        }
        if let Some(p) = self.periodic
            && now_s >= p.next_s
        {
            self.send(Reply::State(self.state(axis, p.mode)), out);
            let mut next = p.next_s + p.period;
            if next <= now_s {
                next = now_s + p.period;
            }
            self.periodic = Some(Periodic { next_s: next, ..p });
        }
    }

    /// `code` is the SMP error byte (e.g. 0x71 ERROR_TEMP_HIGH); 0 and codes above 0xFF
    /// become 0xE1 ERROR_INTERNAL.
    fn raise_fault(&mut self, axis: &mut Axis, code: u16, _now_s: f64, out: &mut Vec<CanFrame>) {
        let code = match u8::try_from(code) {
            Ok(0) | Err(_) => Code::ERROR_INTERNAL,
            Ok(c) => Code(c),
        };
        self.fault(axis, code, out);
    }

    /// The state byte, and the error if one is pending: `0x21`, `0x61 0xD9 ERROR_EMERGENCY_STOP`.
    fn state_name(&self) -> String {
        let moving = self.activity != Activity::Idle;
        let byte = StateByte(0)
            .with(StateByte::REFERENCED, self.referenced)
            .with(StateByte::MOVING, moving)
            .with(StateByte::BRAKE, !moving)
            .with(StateByte::WARNING, self.warning.is_some())
            .with(
                StateByte::ERROR,
                self.error.is_some_and(|e| e != Code::ERROR_EMERGENCY_STOP),
            )
            .with(StateByte::MOVE_END, self.move_end)
            .with(StateByte::POSITION_REACHED, self.position_reached);
        match self.error {
            Some(e) => format!("{:#04X} {e}", byte.0),
            None => format!("{:#04X}", byte.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::collection::vec;
    use proptest::prelude::*;

    use super::*;

    const ID: u8 = 0x0C;

    fn f(id: u16, data: &[u8]) -> CanFrame {
        CanFrame::new(id, data).unwrap()
    }

    /// A node and its axis, driven by hand with simulated time (1 ms ticks).
    struct Rig {
        node: SmpNode,
        axis: Axis,
        now: f64,
    }

    impl Rig {
        fn new(config: SmpNodeConfig) -> Self {
            Self {
                axis: config.axis(),
                node: SmpNode::new(config),
                now: 0.0,
            }
        }

        fn gripper() -> Self {
            Self::new(SmpNodeConfig::gripper(ID))
        }

        fn joint() -> Self {
            Self::new(SmpNodeConfig::joint(ID))
        }

        fn frame(&mut self, frame: CanFrame) -> Vec<CanFrame> {
            let mut out = Vec::new();
            self.node
                .on_frame(&mut self.axis, &frame, self.now, &mut out);
            out
        }

        /// `data` on `0x500 + id`.
        fn send(&mut self, data: &[u8]) -> Vec<CanFrame> {
            let id = 0x500 + u16::from(self.node.id());
            self.frame(f(id, data))
        }

        fn tick(&mut self, seconds: f64) -> Vec<CanFrame> {
            let mut out = Vec::new();
            for _ in 0..(seconds * 1000.0).round() as usize {
                self.now += 0.001;
                let e = self.axis.step(0.001);
                self.node.on_tick(&mut self.axis, e, self.now, &mut out);
            }
            out
        }

        /// Ticks until something is sent (at most `seconds`).
        fn until_sent(&mut self, seconds: f64) -> Vec<CanFrame> {
            for _ in 0..(seconds * 1000.0) as usize {
                let out = self.tick(0.001);
                if !out.is_empty() {
                    return out;
                }
            }
            Vec::new()
        }

        fn fault(&mut self, code: u16) -> Vec<CanFrame> {
            let mut out = Vec::new();
            self.node
                .raise_fault(&mut self.axis, code, self.now, &mut out);
            out
        }

        fn state(&mut self) -> State {
            let out = self.send(&[0x06, 0x95, 0, 0, 0, 0, 0x07]);
            let mut r = Reassembler::new();
            let m = out
                .iter()
                .filter_map(|fr| r.push(fr).unwrap())
                .next()
                .unwrap();
            match m.reply(StateMode::ALL).unwrap() {
                Reply::State(s) => s,
                other => panic!("{other:?}"),
            }
        }

        fn referenced(mut self) -> Self {
            assert_eq!(
                self.send(&[0x01, 0x92]),
                [f(0x70C, &[0x03, 0x92, 0x4F, 0x4B])]
            );
            let out = self.until_sent(10.0);
            assert_eq!(out.len(), 1);
            assert_eq!(out[0].data()[1], 0x94);
            self
        }
    }

    fn reply(data: &[u8]) -> Vec<CanFrame> {
        vec![f(0x70C, data)]
    }

    fn f32_at(frame: &CanFrame, at: usize) -> f32 {
        f32::from_le_bytes(frame.data()[at..at + 4].try_into().unwrap())
    }

    // ----- hardware reference 1.2.11, byte for byte -----

    #[test]
    fn reference_exchanges_of_1_2_11() {
        let mut g = Rig::gripper();
        // Unit system: mm.
        assert_eq!(
            g.send(&[0x02, 0x80, 0x06]),
            reply(&[0x03, 0x80, 0x06, 0x00])
        );
        // Reference, then CMD_POS_REACHED at the reference position (0 mm).
        assert_eq!(g.send(&[0x01, 0x92]), reply(&[0x03, 0x92, 0x4F, 0x4B]));
        assert_eq!(g.until_sent(10.0), reply(&[0x05, 0x94, 0, 0, 0, 0]));
        // Move pos time 10.0: the default target time, 5.0 s.
        assert_eq!(
            g.send(&[0x05, 0xB1, 0x00, 0x00, 0x20, 0x41]),
            reply(&[0x05, 0xB1, 0x00, 0x00, 0xA0, 0x40])
        );
        let t0 = g.now;
        assert_eq!(
            g.until_sent(10.0),
            reply(&[0x05, 0x94, 0x00, 0x00, 0x20, 0x41])
        );
        assert!((g.now - t0 - 5.0).abs() < 0.1, "took {}", g.now - t0);
        // Move to 10.0 from 10.0: estimated 0 s, and reached.
        let out = g.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41]);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].data()[..2], [0x05, 0xB0]);
        assert_eq!(f32_at(&out[0], 2), 0.0);
        assert_eq!(
            g.until_sent(1.0),
            reply(&[0x05, 0x94, 0x00, 0x00, 0x20, 0x41])
        );
        // Set target vel 12.2, set target cur 1.0.
        assert_eq!(
            g.send(&[0x05, 0xA0, 0x33, 0x33, 0x43, 0x41]),
            reply(&[0x03, 0xA0, 0x4F, 0x4B])
        );
        assert_eq!(
            g.send(&[0x05, 0xA3, 0x00, 0x00, 0x80, 0x3F]),
            reply(&[0x03, 0xA3, 0x4F, 0x4B])
        );
        // The EGL script's two-byte float is a wrong parameter count.
        assert_eq!(
            g.send(&[0x03, 0xA3, 0x80, 0x3F]),
            reply(&[0x02, 0xA3, 0x1E])
        );
        // Move vel 30.0, stop.
        assert_eq!(
            g.send(&[0x05, 0xB5, 0x00, 0x00, 0xF0, 0x41]),
            reply(&[0x03, 0xB5, 0x4F, 0x4B])
        );
        g.tick(0.2);
        assert_eq!(g.send(&[0x01, 0x91]), reply(&[0x03, 0x91, 0x4F, 0x4B]));
        assert!(g.tick(2.0).is_empty(), "no impulse message after a stop");
        // Get state (all): three fragments.
        let out = g.send(&[0x06, 0x95, 0x00, 0x00, 0x00, 0x00, 0x07]);
        assert_eq!(out.len(), 3);
        assert_eq!(out[0].data()[..3], [0x0F, 0x84, 0x95]);
        assert_eq!(out[1].data()[..2], [0x09, 0x85]);
        assert_eq!(out[2].data()[..2], [0x03, 0x86]);
        assert_eq!(out[2].data()[3..], [0x21, 0x00], "referenced, brake");
        // Detailed error without and with an error; acknowledge.
        assert_eq!(g.send(&[0x01, 0x96]), reply(&[0x02, 0x96, 0x05]));
        assert_eq!(
            g.send(&[0x01, 0x90]),
            vec![
                f(0x70C, &[0x03, 0x90, 0x4F, 0x4B]),
                f(0x30C, &[0x02, 0x88, 0xD9])
            ]
        );
        assert_eq!(
            g.send(&[0x01, 0x96]),
            reply(&[0x07, 0x96, 0x88, 0xD9, 0x00, 0x00, 0x00, 0x00])
        );
        // PY get_state2: 0x61 with error 0xD9 (bit 4 clear).
        assert_eq!(
            g.send(&[0x06, 0x95, 0, 0, 0, 0, 0x00]),
            reply(&[0x03, 0x95, 0x61, 0xD9])
        );
        assert_eq!(g.send(&[0x01, 0x8B]), reply(&[0x03, 0x8B, 0x4F, 0x4B]));
        // Toggle impulse messages: on after power-up, so OFF first.
        assert_eq!(
            g.send(&[0x01, 0xE7]),
            reply(&[0x04, 0xE7, 0x4F, 0x46, 0x46])
        );
        assert_eq!(g.send(&[0x01, 0xE7]), reply(&[0x03, 0xE7, 0x4F, 0x4E]));
        // Set module id 12 (applies after reboot).
        assert_eq!(
            g.send(&[0x03, 0x81, 0x01, 0x0C]),
            reply(&[0x04, 0x81, 0x4F, 0x4B, 0x01])
        );
    }

    #[test]
    fn move_to_ten_replies_the_estimate_then_reaches_it_exactly() {
        let mut g = Rig::gripper().referenced();
        let out = g.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41]);
        assert_eq!(out.len(), 1);
        assert_eq!(
            (out[0].id(), &out[0].data()[..2]),
            (0x70C, &[0x05, 0xB0][..])
        );
        // 10 mm at 8.3 mm/s and 32 mm/s² (10 % of the maxima).
        let t = f32_at(&out[0], 2);
        assert!((t - (10.0 / 8.3 + 8.3 / 32.0)).abs() < 1e-3, "{t}");
        assert_eq!(g.state().state, StateByte(0x03), "referenced, moving");
        let t0 = g.now;
        assert_eq!(
            g.until_sent(10.0),
            reply(&[0x05, 0x94, 0x00, 0x00, 0x20, 0x41])
        );
        assert!((g.now - t0 - f64::from(t)).abs() < 0.1);
        let s = g.state();
        assert_eq!(
            (s.position, s.state, s.error),
            (Some(10.0), StateByte(0xA1), Code(0))
        );
        // Mode 0x01 is one frame, `[07 95 pos state err]` (PG70S).
        assert_eq!(
            g.send(&[0x06, 0x95, 0, 0, 0, 0, 0x01]),
            reply(&[0x07, 0x95, 0x00, 0x00, 0x20, 0x41, 0xA1, 0x00])
        );
    }

    #[test]
    fn a_joint_speaks_degrees_and_starts_referenced() {
        let mut j = Rig::joint();
        assert_eq!(
            j.send(&[0x02, 0x80, 0x06]),
            reply(&[0x03, 0x80, 0x06, 0x04])
        );
        assert_eq!(j.state().state, StateByte(0x21));
        let out = j.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41]);
        assert_eq!(out[0].data()[..2], [0x05, 0xB0]);
        assert_eq!(
            j.until_sent(30.0),
            reply(&[0x05, 0x94, 0x00, 0x00, 0x20, 0x41])
        );
        assert!((j.axis.position - 10f32.to_radians()).abs() < 1e-6);
        // Soft high ±(π − 0.02) rad = ±178.85°.
        let out = j.send(&Request::GetConfig(Some(ConfigParam::SoftHigh)).encode_framed());
        let ConfigValue::SoftHigh(h) = ConfigValue::read(&out[0].data()[2..], 0x80).unwrap() else {
            panic!()
        };
        assert!((h - 178.854).abs() < 0.01, "{h}");
    }

    trait EncodeFramed {
        fn encode_framed(&self) -> Vec<u8>;
    }

    impl EncodeFramed for Request {
        /// `[D-Len, message]` of a single-frame request.
        fn encode_framed(&self) -> Vec<u8> {
            let m = self.encode().unwrap();
            let mut d = vec![m.len() as u8];
            d.extend(m);
            d
        }
    }

    // ----- framing and parameters (4.2, 4.3) -----

    #[test]
    fn malformed_input_is_answered_with_length_and_fragmentation_codes() {
        let mut g = Rig::gripper();
        // DLC one short, and padding.
        assert_eq!(
            g.send(&[0x05, 0xB0, 0, 0, 0x20]),
            reply(&[0x02, 0xB0, 0x1D])
        );
        assert_eq!(g.send(&[0x01, 0x92, 0, 0]), reply(&[0x02, 0x92, 0x1D]));
        // No command byte: a spontaneous INFO.
        assert_eq!(g.send(&[0x00]), reply(&[0x02, 0x8A, 0x1D]));
        assert_eq!(g.send(&[]), reply(&[0x02, 0x8A, 0x1D]));
        // A FRAG_END without FRAG_START: no command known, a warning.
        assert_eq!(
            g.send(&[0x03, 0x86, 1, 2, 3]),
            vec![f(0x30C, &[0x02, 0x89, 0xDC])]
        );
        // A FRAG_END with the wrong count after a good FRAG_START.
        assert!(
            g.send(&[0x09, 0x84, 0xB5, 0x00, 0x00, 0xF0, 0x41, 0x00])
                .is_empty()
        );
        assert_eq!(
            g.send(&[0x02, 0x86, 0x00, 0x80]),
            reply(&[0x02, 0xB5, 0xDC])
        );
        // ... and with a DLC that does not fit its count.
        assert!(
            g.send(&[0x09, 0x84, 0xB5, 0x00, 0x00, 0xF0, 0x41, 0x00])
                .is_empty()
        );
        assert_eq!(
            g.send(&[0x03, 0x86, 0x00, 0x80]),
            reply(&[0x02, 0xB5, 0x1D])
        );
        // The good sequence (MOVE_VEL 30, 1 A) is decoded: not referenced yet.
        assert!(
            g.send(&[0x09, 0x84, 0xB5, 0x00, 0x00, 0xF0, 0x41, 0x00])
                .is_empty()
        );
        assert_eq!(
            g.send(&[0x03, 0x86, 0x00, 0x80, 0x3F]),
            reply(&[0x02, 0xB5, 0x06])
        );
        // A fragment marker as command: too short for a FRAG_MIDDLE, or inside a FRAG_START.
        assert_eq!(g.send(&[0x01, 0x85]), reply(&[0x02, 0x8A, 0x1D]));
        assert_eq!(
            g.send(&[0x09, 0x84, 0x85, 0, 0, 0, 0, 0]),
            vec![f(0x30C, &[0x02, 0x89, 0xDC])]
        );
        // Frames for other modules and on the module's own reply ids are not answered.
        assert!(g.frame(f(0x50B, &[0x01, 0x92])).is_empty());
        assert!(g.frame(f(0x70C, &[0x01, 0x92])).is_empty());
        assert!(g.frame(f(0x30C, &[0x01, 0x92])).is_empty());
        assert!(g.frame(f(0x123, &[])).is_empty());
    }

    #[test]
    fn unknown_commands_and_wrong_parameters_are_refused() {
        let mut g = Rig::gripper().referenced();
        assert_eq!(g.send(&[0x01, 0x42]), reply(&[0x02, 0x42, 0x04]));
        assert_eq!(g.send(&[0x02, 0x82, 0x01]), reply(&[0x02, 0x82, 0x04]));
        assert_eq!(g.send(&[0x01, 0xB7]), reply(&[0x02, 0xB7, 0x04]));
        // Parameter counts.
        assert_eq!(g.send(&[0x02, 0xB0, 0x00]), reply(&[0x02, 0xB0, 0x1E]));
        assert_eq!(g.send(&[0x02, 0x91, 0x00]), reply(&[0x02, 0x91, 0x1E]));
        assert_eq!(
            g.send(&[0x03, 0x95, 0x00, 0x00]),
            reply(&[0x02, 0x95, 0x1E])
        );
        assert_eq!(g.send(&[0x02, 0x81, 0x07]), reply(&[0x02, 0x81, 0x1E]));
        // NaN, negative velocity / acceleration / current, zero velocity.
        let nan = f32::NAN.to_le_bytes();
        let neg = (-1.0f32).to_le_bytes();
        let one = 1.0f32.to_le_bytes();
        let with = |c: u8, p: &[&[u8; 4]]| {
            let mut m = vec![c];
            p.iter().for_each(|b| m.extend_from_slice(*b));
            m
        };
        for (c, params) in [
            (0xB0, vec![&nan]),
            (0xB0, vec![&one, &neg]),
            (0xB0, vec![&one, &one, &neg]),
            (0xB5, vec![&nan]),
            (0xB5, vec![&one, &neg]),
            (0xA0, vec![&neg]),
            (0xA0, vec![&[0; 4]]),
            (0xA1, vec![&nan]),
            (0xA3, vec![&neg]),
            (0xA4, vec![&neg]),
            (0xB1, vec![&one, &one, &one, &one, &neg]),
        ] {
            let m = with(c, &params);
            let frames = crate::smp::encode(ID, Channel::Command, &m).unwrap();
            let out: Vec<CanFrame> = frames.into_iter().flat_map(|fr| g.frame(fr)).collect();
            assert_eq!(out, reply(&[0x02, c, 0x1E]), "{m:02X?}");
        }
        // Negative MOVE_VEL velocity is a direction, not a wrong parameter.
        assert_eq!(
            g.send(&with(0xB5, &[&neg]).encode_single()),
            reply(&[0x03, 0xB5, 0x4F, 0x4B])
        );
        // GET_STATE with a negative period.
        assert_eq!(
            g.send(&[0x06, 0x95, 0x00, 0x00, 0x80, 0xBF, 0x07]),
            reply(&[0x02, 0x95, 0x1E])
        );
    }

    trait EncodeSingle {
        fn encode_single(&self) -> Vec<u8>;
    }

    impl EncodeSingle for Vec<u8> {
        fn encode_single(&self) -> Vec<u8> {
            let mut d = vec![self.len() as u8];
            d.extend_from_slice(self);
            d
        }
    }

    // ----- state, referencing, motion, errors (4.4–4.8) -----

    #[test]
    fn the_gripper_needs_a_reference_and_respects_its_soft_limits() {
        let mut g = Rig::gripper();
        let s = g.state();
        assert_eq!((s.state, s.error), (StateByte(0x20), Code(0)));
        assert!((s.position.unwrap() - 30.0).abs() < 1e-4);
        assert_eq!(
            g.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41]),
            reply(&[0x02, 0xB0, 0x06])
        );
        assert_eq!(
            g.send(&[0x05, 0xB5, 0x00, 0x00, 0xF0, 0x41]),
            reply(&[0x02, 0xB5, 0x06])
        );
        let mut g = g.referenced();
        assert_eq!(g.state().state, StateByte(0xA1));
        // 70 mm and −1 mm are beyond the stroke (0–69 mm); 69 mm is not.
        assert_eq!(
            g.send(&[0x05, 0xB0, 0x00, 0x00, 0x8C, 0x42]),
            reply(&[0x02, 0xB0, 0x1B])
        );
        assert_eq!(
            g.send(&[0x05, 0xB0, 0x00, 0x00, 0x80, 0xBF]),
            reply(&[0x02, 0xB0, 0x1B])
        );
        assert!(!g.axis.is_moving());
        assert_eq!(
            g.send(&[0x05, 0xB0, 0x00, 0x00, 0x8A, 0x42])[0].data()[1],
            0xB0
        );
        assert!(g.axis.is_moving());
        assert_eq!(
            g.until_sent(20.0),
            reply(&[0x05, 0x94, 0x00, 0x00, 0x8A, 0x42])
        );
        // A lower soft limit applies at once; GET_CONFIG reads it back.
        let fifty = 50.0f32.to_le_bytes();
        let mut set = vec![0x06, 0x81, 0x07];
        set.extend_from_slice(&fifty);
        assert_eq!(
            g.send(&set),
            reply(&[0x02, 0x81, 0x1B]),
            "would exclude 69 mm"
        );
        set[2] = 0x08;
        assert_eq!(g.send(&set), reply(&[0x04, 0x81, 0x4F, 0x4B, 0x08]));
        let mut get = g.send(&[0x02, 0x80, 0x08]);
        assert_eq!(
            get.remove(0).data(),
            [0x06, 0x80, 0x08, 0x00, 0x00, 0x48, 0x42]
        );
        assert_eq!(
            g.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41]),
            reply(&[0x02, 0xB0, 0x1B])
        );
        // Relative motion: 69 − 10 = 59 mm is allowed.
        let mut rel = vec![0x05, 0xB8];
        rel.extend_from_slice(&(-10.0f32).to_le_bytes());
        assert_eq!(g.send(&rel)[0].data()[..2], [0x05, 0xB8]);
        assert_eq!(
            g.until_sent(20.0),
            reply(&[0x05, 0x94, 0x00, 0x00, 0x6C, 0x42])
        );
    }

    #[test]
    fn emergency_stop_halts_latches_d9_until_ack() {
        let mut g = Rig::gripper().referenced();
        g.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x42]);
        g.tick(0.5);
        assert!(g.axis.velocity > 0.0);
        assert_eq!(
            g.send(&[0x01, 0x90]),
            vec![
                f(0x70C, &[0x03, 0x90, 0x4F, 0x4B]),
                f(0x30C, &[0x02, 0x88, 0xD9])
            ]
        );
        assert_eq!((g.axis.velocity, g.axis.is_moving()), (0.0, false));
        let here = g.axis.position;
        assert!(g.tick(1.0).is_empty());
        assert_eq!(g.axis.position, here);
        let s = g.state();
        assert_eq!(
            (s.state, s.error),
            (StateByte(0x61), Code::ERROR_EMERGENCY_STOP)
        );
        assert_eq!(g.node.state_name(), "0x61 0xD9 ERROR_EMERGENCY_STOP");
        // Motion refused with the error code; stop and state are still answered.
        assert_eq!(
            g.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41]),
            reply(&[0x02, 0xB0, 0xD9])
        );
        assert_eq!(
            g.send(&[0x05, 0xB5, 0x00, 0x00, 0xF0, 0x41]),
            reply(&[0x02, 0xB5, 0xD9])
        );
        assert_eq!(g.send(&[0x01, 0x92]), reply(&[0x02, 0x92, 0xD9]));
        assert_eq!(g.send(&[0x01, 0x91]), reply(&[0x03, 0x91, 0x4F, 0x4B]));
        assert_eq!(g.send(&[0x01, 0x8B]), reply(&[0x03, 0x8B, 0x4F, 0x4B]));
        let s = g.state();
        assert_eq!((s.state, s.error), (StateByte(0x61), Code(0)));
        assert_eq!(
            g.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41])[0].data()[1],
            0xB0
        );
        assert_eq!(
            g.until_sent(20.0),
            reply(&[0x05, 0x94, 0x00, 0x00, 0x20, 0x41])
        );
    }

    #[test]
    fn injected_faults_set_bit_4_and_are_cleared_by_ack() {
        let mut j = Rig::joint();
        j.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41]);
        j.tick(0.2);
        assert_eq!(j.fault(0x71), vec![f(0x30C, &[0x02, 0x88, 0x71])]);
        assert!(!j.axis.is_moving());
        let s = j.state();
        assert_eq!((s.state, s.error), (StateByte(0x31), Code::ERROR_TEMP_HIGH));
        assert_eq!(
            j.send(&[0x01, 0x96]),
            reply(&[0x07, 0x96, 0x88, 0x71, 0x00, 0x00, 0x00, 0x00])
        );
        assert_eq!(
            j.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x41]),
            reply(&[0x02, 0xB0, 0x71])
        );
        assert_eq!(j.send(&[0x01, 0x8B]), reply(&[0x03, 0x8B, 0x4F, 0x4B]));
        assert_eq!(j.state().state, StateByte(0x21));
        // Codes that are no SMP error byte become ERROR_INTERNAL.
        assert_eq!(j.fault(0x4210), vec![f(0x30C, &[0x02, 0x88, 0xE1])]);
        assert_eq!(j.fault(0), vec![f(0x30C, &[0x02, 0x88, 0xE1])]);
    }

    #[test]
    fn an_obstacle_blocks_the_jaws_and_a_soft_limit_ends_a_velocity_move() {
        let mut g = Rig::gripper().referenced();
        // Open to 40 mm fast, put an object of 20 mm in, close with MOVE_VEL.
        let mut m = vec![0x11, 0xB0];
        for v in [40.0f32, 80.0, 300.0, 2.0] {
            m.extend_from_slice(&v.to_le_bytes());
        }
        let frames = crate::smp::encode(ID, Channel::Command, &m[1..]).unwrap();
        let out: Vec<CanFrame> = frames.into_iter().flat_map(|fr| g.frame(fr)).collect();
        assert_eq!(out[0].data()[..2], [0x05, 0xB0]);
        g.until_sent(5.0);
        g.axis.obstacle = Some(0.02);
        assert_eq!(
            g.send(&[0x05, 0xB5, 0x00, 0x00, 0x20, 0xC1]),
            reply(&[0x03, 0xB5, 0x4F, 0x4B])
        );
        assert_eq!(
            g.until_sent(10.0),
            reply(&[0x05, 0x93, 0x00, 0x00, 0xA0, 0x41])
        );
        let s = g.state();
        assert_eq!(s.state, StateByte(0x61), "referenced, brake, blocked");
        assert_eq!(s.current, Some(2.0), "pressing with the target current");
        // Opening runs into the upper soft limit: a warning, no impulse.
        g.axis.obstacle = None;
        assert_eq!(
            g.send(&[0x05, 0xB5, 0x00, 0x00, 0x20, 0x42])[0].data()[1],
            0xB5
        );
        assert_eq!(g.until_sent(10.0), vec![f(0x30C, &[0x02, 0x89, 0xD6])]);
        let s = g.state();
        assert_eq!(
            s.state,
            StateByte(0x69),
            "referenced, warning, brake, move end"
        );
        assert!((s.position.unwrap() - 69.0).abs() < 1e-3);
        assert_eq!(
            g.send(&[0x01, 0x96]),
            reply(&[0x07, 0x96, 0x89, 0xD6, 0x00, 0x00, 0x00, 0x00])
        );
        // Impulse messages off: a reached target is silent.
        g.send(&[0x01, 0xE7]);
        g.send(&[0x05, 0xB0, 0x00, 0x00, 0x20, 0x42]);
        assert!(g.tick(5.0).is_empty());
        assert!(g.state().state.position_reached());
    }

    #[test]
    fn periodic_get_state_until_time_zero() {
        let mut g = Rig::gripper();
        let req = [0x06, 0x95, 0xCD, 0xCC, 0xCC, 0x3D, 0x01]; // 0.1 s, position
        let first = g.send(&req);
        assert_eq!(first.len(), 1);
        assert_eq!(first[0].data()[..2], [0x07, 0x95]);
        let out = g.tick(1.0);
        assert!((9..=11).contains(&out.len()), "{}", out.len());
        assert!(out.iter().all(|fr| fr.data() == first[0].data()));
        assert_eq!(g.send(&[0x06, 0x95, 0, 0, 0, 0, 0x01]).len(), 1);
        assert!(g.tick(1.0).is_empty());
    }

    #[test]
    fn reboot_applies_the_stored_configuration_and_says_boot() {
        let mut g = Rig::gripper().referenced();
        assert_eq!(
            g.send(&[0x03, 0x81, 0x01, 0x0D]),
            reply(&[0x04, 0x81, 0x4F, 0x4B, 0x01])
        );
        // Stored (GET_CONFIG) but not yet in effect.
        assert_eq!(
            g.send(&[0x02, 0x80, 0x01]),
            reply(&[0x03, 0x80, 0x01, 0x0D])
        );
        assert_eq!(g.node.node(), ID);
        // The unit system must suit the kind.
        assert_eq!(
            g.send(&[0x03, 0x81, 0x06, 0x04]),
            reply(&[0x02, 0x81, 0x1E])
        );
        assert_eq!(
            g.send(&[0x03, 0x81, 0x06, 0x01]),
            reply(&[0x04, 0x81, 0x4F, 0x4B, 0x06])
        );
        assert_eq!(
            g.send(&[0x01, 0xE0]),
            vec![
                f(0x70C, &[0x03, 0xE0, 0x4F, 0x4B]),
                f(0x70D, &[0x02, 0x8A, 0x01])
            ]
        );
        assert_eq!(g.node.node(), 0x0D);
        assert!(
            g.frame(f(0x50C, &[0x01, 0x95])).is_empty(),
            "0x50C is no longer its id"
        );
        let s = g.state();
        assert_eq!(s.state, StateByte(0x20), "a gripper needs a new reference");
        assert_eq!(s.position, Some(0.0), "m now: the jaws are at 0 m");
        let info = g.send(&[0x01, 0x80]);
        assert_eq!(info.len(), 8, "module info, D-Len 45");
        let mut r = Reassembler::new();
        let m = info
            .iter()
            .filter_map(|fr| r.push(fr).unwrap())
            .next()
            .unwrap();
        let Reply::ModuleInfo(i) = m.reply(StateMode::ALL).unwrap() else {
            panic!()
        };
        assert_eq!(i.module_type_str(), "PG70");
    }

    #[test]
    fn communication_checks_and_user() {
        let mut g = Rig::gripper();
        let out = g.send(&[0x01, 0xE4]);
        let mut r = Reassembler::new();
        let m = out
            .iter()
            .filter_map(|fr| r.push(fr).unwrap())
            .next()
            .unwrap();
        assert_eq!(
            m.reply(StateMode::ALL),
            Ok(Reply::McPcPattern(TestPattern::REFERENCE))
        );
        let frames = Request::CheckPcMcCommunication(TestPattern::REFERENCE)
            .to_frames(ID)
            .unwrap();
        let out: Vec<CanFrame> = frames.into_iter().flat_map(|fr| g.frame(fr)).collect();
        assert_eq!(out, reply(&[0x04, 0xE5, 0x4F, 0x4B, 0x00]));
        assert_eq!(
            g.send(&[0x01, 0xE3]),
            reply(&[0x04, 0xE3, 0x4F, 0x4B, 0x00])
        );
    }

    // ----- no panics -----

    fn frame_strategy() -> impl Strategy<Value = CanFrame> {
        let id = prop_oneof![
            4 => Just(0x50Cu16),
            1 => Just(0x50D),
            1 => Just(0x70C),
            1 => 0u16..=0x7FF,
        ];
        let data = prop_oneof![
            // Plausible SMP: D-Len, a known command, parameters.
            3 => (0u8..=8, prop_oneof![
                Just(0x80u8), Just(0x81), Just(0x8B), Just(0x90), Just(0x91), Just(0x92),
                Just(0x95), Just(0x96), Just(0xA0), Just(0xA3), Just(0xA4), Just(0xB0),
                Just(0xB1), Just(0xB5), Just(0xB8), Just(0xB9), Just(0xE0), Just(0xE7),
                Just(0x84), Just(0x85), Just(0x86), any::<u8>(),
            ], vec(any::<u8>(), 0..=6))
                .prop_map(|(len, c, mut p)| {
                    p.insert(0, c);
                    p.insert(0, len);
                    p
                }),
            1 => vec(any::<u8>(), 0..=8),
        ];
        (id, data).prop_map(|(id, d)| CanFrame::new(id, &d).unwrap())
    }

    #[derive(Debug, Clone)]
    enum Input {
        Frame(CanFrame),
        Tick(u16),
        Fault(u16),
        Obstacle(Option<f32>),
    }

    fn input() -> impl Strategy<Value = Input> {
        prop_oneof![
            8 => frame_strategy().prop_map(Input::Frame),
            2 => (1u16..500).prop_map(Input::Tick),
            1 => any::<u16>().prop_map(Input::Fault),
            1 => proptest::option::of(-0.01f32..0.08).prop_map(Input::Obstacle),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn arbitrary_frames_never_panic_and_answers_are_well_formed(
            gripper in any::<bool>(),
            inputs in vec(input(), 0..60),
        ) {
            let mut rig = if gripper { Rig::gripper() } else { Rig::joint() };
            let mut checker = Reassembler::new();
            for i in inputs {
                let id_before = rig.node.id();
                let out = match i {
                    Input::Frame(fr) => rig.frame(fr),
                    Input::Tick(ms) => rig.tick(f64::from(ms) / 1000.0),
                    Input::Fault(c) => rig.fault(c),
                    Input::Obstacle(o) => {
                        rig.axis.obstacle = o;
                        Vec::new()
                    }
                };
                let ids = [id_before, rig.node.id()];
                for fr in &out {
                    let id = SmpId::from_can_id(fr.id()).unwrap();
                    prop_assert!(id.channel.from_module() && ids.contains(&id.module), "{fr:?}");
                    let m = checker.push(fr);
                    prop_assert!(m.is_ok(), "{fr:?}: {m:?}");
                }
                let _ = rig.node.state_name();
                prop_assert!(rig.axis.position.is_finite());
            }
        }
    }
}
