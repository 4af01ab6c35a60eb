//! CiA 402 drive profile: controlword 0x6040, statusword 0x6041, the power drive state machine
//! (states, transitions 0–16) from both sides, and modes of operation 0x6060 (reference 1.5
//! "CiA 402 controlword", "Statusword", state and transition tables, "Objects the arm uses").
//!
//! The master side is [`next_controlword`]: what to send to move a drive towards a target state.
//! The drive side (the emulator) is [`apply`] for commanded transitions and [`DriveEvent`] /
//! [`DriveState::on_event`] for the automatic ones, with [`statusword`] to report the state.

use std::fmt;

/// The controlword, object 0x6040 (reference 1.5 "CiA 402 controlword").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Controlword(pub u16);

impl Controlword {
    /// Bit 0: switch on.
    pub const SWITCH_ON_BIT: u16 = 1 << 0;
    /// Bit 1: enable voltage.
    pub const ENABLE_VOLTAGE_BIT: u16 = 1 << 1;
    /// Bit 2: quick stop (0 = quick stop requested).
    pub const QUICK_STOP_BIT: u16 = 1 << 2;
    /// Bit 3: enable operation.
    pub const ENABLE_OPERATION_BIT: u16 = 1 << 3;
    /// Bit 4, interpolated position mode: enable interpolation.
    pub const ENABLE_IP_BIT: u16 = 1 << 4;
    /// Bit 4, profile position mode: new set-point.
    pub const NEW_SETPOINT_BIT: u16 = 1 << 4;
    /// Bit 5, profile position mode: change set immediately.
    pub const CHANGE_IMMEDIATELY_BIT: u16 = 1 << 5;
    /// Bit 6, profile position mode: target is relative.
    pub const RELATIVE_BIT: u16 = 1 << 6;
    /// Bit 7: fault reset (acts on the 0 → 1 edge).
    pub const FAULT_RESET_BIT: u16 = 1 << 7;
    /// Bit 8: halt.
    pub const HALT_BIT: u16 = 1 << 8;

    /// Shutdown `0x0006` (transitions 2, 6, 8).
    pub const SHUTDOWN: Self = Self(0x0006);
    /// Switch on `0x0007` (transition 3).
    pub const SWITCH_ON: Self = Self(0x0007);
    /// Enable operation `0x000F` (transitions 4, 16; "switch on + enable operation": 3 + 4).
    pub const ENABLE_OPERATION: Self = Self(0x000F);
    /// Disable voltage `0x0000` (transitions 7, 9, 10, 12).
    pub const DISABLE_VOLTAGE: Self = Self(0x0000);
    /// Quick stop `0x0002` (transitions 7, 10, 11).
    pub const QUICK_STOP: Self = Self(0x0002);
    /// Disable operation `0x0007` (transition 5): the same bits as switch on.
    pub const DISABLE_OPERATION: Self = Self(0x0007);
    /// Fault reset `0x0080` (transition 15): acts when bit 7 goes from 0 to 1.
    pub const FAULT_RESET: Self = Self(0x0080);

    /// Whether bit `n` (0–15) is set; false for `n` ≥ 16.
    pub const fn bit(self, n: u32) -> bool {
        n < 16 && self.0 & (1 << n) != 0
    }

    /// This controlword with bit `mask` set or cleared.
    pub const fn with(self, mask: u16, on: bool) -> Self {
        if on {
            Self(self.0 | mask)
        } else {
            Self(self.0 & !mask)
        }
    }

    /// Bit 0.
    pub const fn switch_on(self) -> bool {
        self.0 & Self::SWITCH_ON_BIT != 0
    }
    /// Bit 1.
    pub const fn enable_voltage(self) -> bool {
        self.0 & Self::ENABLE_VOLTAGE_BIT != 0
    }
    /// Bit 2 clear: quick stop requested.
    pub const fn quick_stop_active(self) -> bool {
        self.0 & Self::QUICK_STOP_BIT == 0
    }
    /// Bit 3.
    pub const fn enable_operation(self) -> bool {
        self.0 & Self::ENABLE_OPERATION_BIT != 0
    }
    /// Bit 4 (interpolated position mode: enable interpolation; profile position: new set-point).
    pub const fn enable_ip(self) -> bool {
        self.0 & Self::ENABLE_IP_BIT != 0
    }
    /// Bit 5 (profile position: change set immediately).
    pub const fn change_immediately(self) -> bool {
        self.0 & Self::CHANGE_IMMEDIATELY_BIT != 0
    }
    /// Bit 6 (profile position: relative).
    pub const fn relative(self) -> bool {
        self.0 & Self::RELATIVE_BIT != 0
    }
    /// Bit 7.
    pub const fn fault_reset(self) -> bool {
        self.0 & Self::FAULT_RESET_BIT != 0
    }
    /// Bit 8.
    pub const fn halt(self) -> bool {
        self.0 & Self::HALT_BIT != 0
    }

    /// Whether bit 7 rose from `prev` to `self`: a fault reset.
    pub const fn fault_reset_edge(self, prev: Controlword) -> bool {
        self.fault_reset() && !prev.fault_reset()
    }

    /// The device control command coded in bits 0–3 (CiA 402 command coding; every pattern is
    /// one of them). Bit 7 is not looked at: see [`Controlword::fault_reset_edge`].
    pub const fn command(self) -> DeviceCommand {
        if !self.enable_voltage() {
            DeviceCommand::DisableVoltage
        } else if self.quick_stop_active() {
            DeviceCommand::QuickStop
        } else if !self.switch_on() {
            DeviceCommand::Shutdown
        } else if !self.enable_operation() {
            DeviceCommand::SwitchOn
        } else {
            DeviceCommand::EnableOperation
        }
    }
}

impl fmt::Display for Controlword {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#06X}", self.0)
    }
}

/// A device control command as coded in controlword bits 0–3 (CiA 402 "command coding").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeviceCommand {
    /// Bits 3–0 `x110`: shutdown.
    Shutdown,
    /// Bits 3–0 `0111`: switch on, or disable operation when operation is enabled.
    SwitchOn,
    /// Bits 3–0 `1111`: enable operation (switch on + enable operation below switched on).
    EnableOperation,
    /// Bits 3–0 `xx0x`: disable voltage.
    DisableVoltage,
    /// Bits 3–0 `x01x`: quick stop.
    QuickStop,
}

/// The statusword, object 0x6041 (reference 1.5 "Statusword").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Statusword(pub u16);

impl Statusword {
    /// Bit 0: ready to switch on.
    pub const READY_TO_SWITCH_ON_BIT: u16 = 1 << 0;
    /// Bit 1: switched on.
    pub const SWITCHED_ON_BIT: u16 = 1 << 1;
    /// Bit 2: operation enabled.
    pub const OPERATION_ENABLED_BIT: u16 = 1 << 2;
    /// Bit 3: fault.
    pub const FAULT_BIT: u16 = 1 << 3;
    /// Bit 4: voltage enabled.
    pub const VOLTAGE_ENABLED_BIT: u16 = 1 << 4;
    /// Bit 5: quick stop (0 = quick stop active).
    pub const QUICK_STOP_BIT: u16 = 1 << 5;
    /// Bit 6: switch on disabled.
    pub const SWITCH_ON_DISABLED_BIT: u16 = 1 << 6;
    /// Bit 7: warning.
    pub const WARNING_BIT: u16 = 1 << 7;
    /// Bit 9: remote (the controlword is obeyed).
    pub const REMOTE_BIT: u16 = 1 << 9;
    /// Bit 10: target reached.
    pub const TARGET_REACHED_BIT: u16 = 1 << 10;
    /// Bit 11: internal limit active.
    pub const INTERNAL_LIMIT_BIT: u16 = 1 << 11;
    /// Bit 12, interpolated position mode: ip mode active (profile position: set-point
    /// acknowledge).
    pub const IP_MODE_ACTIVE_BIT: u16 = 1 << 12;
    /// Bit 13: mode specific (profile position, cyclic synchronous position: following error).
    pub const MODE_SPECIFIC_13_BIT: u16 = 1 << 13;

    /// Whether bit `n` (0–15) is set; false for `n` ≥ 16.
    pub const fn bit(self, n: u32) -> bool {
        n < 16 && self.0 & (1 << n) != 0
    }

    /// Bit 0.
    pub const fn ready_to_switch_on(self) -> bool {
        self.0 & Self::READY_TO_SWITCH_ON_BIT != 0
    }
    /// Bit 1.
    pub const fn switched_on(self) -> bool {
        self.0 & Self::SWITCHED_ON_BIT != 0
    }
    /// Bit 2.
    pub const fn operation_enabled(self) -> bool {
        self.0 & Self::OPERATION_ENABLED_BIT != 0
    }
    /// Bit 3.
    pub const fn fault(self) -> bool {
        self.0 & Self::FAULT_BIT != 0
    }
    /// Bit 4.
    pub const fn voltage_enabled(self) -> bool {
        self.0 & Self::VOLTAGE_ENABLED_BIT != 0
    }
    /// Bit 5 clear: quick stop active.
    pub const fn quick_stop_active(self) -> bool {
        self.0 & Self::QUICK_STOP_BIT == 0
    }
    /// Bit 6.
    pub const fn switch_on_disabled(self) -> bool {
        self.0 & Self::SWITCH_ON_DISABLED_BIT != 0
    }
    /// Bit 7.
    pub const fn warning(self) -> bool {
        self.0 & Self::WARNING_BIT != 0
    }
    /// Bit 9.
    pub const fn remote(self) -> bool {
        self.0 & Self::REMOTE_BIT != 0
    }
    /// Bit 10.
    pub const fn target_reached(self) -> bool {
        self.0 & Self::TARGET_REACHED_BIT != 0
    }
    /// Bit 11.
    pub const fn internal_limit_active(self) -> bool {
        self.0 & Self::INTERNAL_LIMIT_BIT != 0
    }
    /// Bit 12 (interpolated position mode: ip mode active).
    pub const fn ip_mode_active(self) -> bool {
        self.0 & Self::IP_MODE_ACTIVE_BIT != 0
    }

    /// The drive state this statusword reports.
    pub fn state(self) -> Result<DriveState, UnknownStatusword> {
        DriveState::from_statusword(self)
    }
}

impl fmt::Display for Statusword {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#06X}", self.0)
    }
}

/// A statusword that matches no row of the state table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "statusword {0} matches no CiA 402 drive state (bits 0-3, 5, 6 = {bits:#04X})",
    bits = .0.0 & 0x6F
)]
pub struct UnknownStatusword(pub Statusword);

/// A state of the CiA 402 power drive state machine (reference 1.5 state table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DriveState {
    /// Self-test and initialisation after power-on (mask 0x004F, value 0x0000).
    NotReadyToSwitchOn,
    /// Initialised, power stage off, waiting for shutdown (0x004F, 0x0040).
    SwitchOnDisabled,
    /// Waiting for switch on (0x006F, 0x0021).
    ReadyToSwitchOn,
    /// Power stage on, no torque (0x006F, 0x0023).
    SwitchedOn,
    /// Following set-points (0x006F, 0x0027).
    OperationEnabled,
    /// Stopping with the quick stop function (0x006F, 0x0007).
    QuickStopActive,
    /// Reacting to a fault (0x004F, 0x000F).
    FaultReactionActive,
    /// Stopped by a fault, waiting for a fault reset (0x004F, 0x0008).
    Fault,
}

impl DriveState {
    /// Every state, in the order of the reference table.
    pub const ALL: [DriveState; 8] = [
        Self::NotReadyToSwitchOn,
        Self::SwitchOnDisabled,
        Self::ReadyToSwitchOn,
        Self::SwitchedOn,
        Self::OperationEnabled,
        Self::QuickStopActive,
        Self::FaultReactionActive,
        Self::Fault,
    ];

    /// The state after power-on (transition 0).
    pub const INITIAL: DriveState = Self::NotReadyToSwitchOn;

    /// The statusword mask and value of this state's row in the table.
    pub const fn mask_value(self) -> (u16, u16) {
        match self {
            Self::NotReadyToSwitchOn => (0x004F, 0x0000),
            Self::SwitchOnDisabled => (0x004F, 0x0040),
            Self::ReadyToSwitchOn => (0x006F, 0x0021),
            Self::SwitchedOn => (0x006F, 0x0023),
            Self::OperationEnabled => (0x006F, 0x0027),
            Self::QuickStopActive => (0x006F, 0x0007),
            Self::FaultReactionActive => (0x004F, 0x000F),
            Self::Fault => (0x004F, 0x0008),
        }
    }

    /// The state whose row `sw & mask == value` matches (the rows are disjoint).
    pub fn from_statusword(sw: Statusword) -> Result<Self, UnknownStatusword> {
        Self::ALL
            .into_iter()
            .find(|s| {
                let (mask, value) = s.mask_value();
                sw.0 & mask == value
            })
            .ok_or(UnknownStatusword(sw))
    }

    /// The state after an automatic event (transitions 1, 12, 13, 14); unchanged when the event
    /// does not apply to this state.
    pub const fn on_event(self, event: DriveEvent) -> Self {
        match (self, event) {
            (Self::NotReadyToSwitchOn, DriveEvent::Initialised) => Self::SwitchOnDisabled,
            (Self::QuickStopActive, DriveEvent::QuickStopDone) => Self::SwitchOnDisabled,
            (Self::FaultReactionActive | Self::Fault, DriveEvent::Fault) => self,
            (_, DriveEvent::Fault) => Self::FaultReactionActive,
            (Self::FaultReactionActive, DriveEvent::FaultReactionDone) => Self::Fault,
            _ => self,
        }
    }

    /// Whether a master can command a drive into this state (the targets of
    /// [`next_controlword`]).
    pub const fn is_commandable(self) -> bool {
        matches!(
            self,
            Self::SwitchOnDisabled
                | Self::ReadyToSwitchOn
                | Self::SwitchedOn
                | Self::OperationEnabled
        )
    }
}

impl fmt::Display for DriveState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NotReadyToSwitchOn => "not ready to switch on",
            Self::SwitchOnDisabled => "switch on disabled",
            Self::ReadyToSwitchOn => "ready to switch on",
            Self::SwitchedOn => "switched on",
            Self::OperationEnabled => "operation enabled",
            Self::QuickStopActive => "quick stop active",
            Self::FaultReactionActive => "fault reaction active",
            Self::Fault => "fault",
        })
    }
}

/// What moves the drive state machine without a controlword (CiA 402 automatic transitions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DriveEvent {
    /// Transition 1: self-test and initialisation done (not ready → switch on disabled).
    Initialised,
    /// Transition 12: the quick stop ramp finished, with a quick stop option code 0x605A of 1–4
    /// (quick stop active → switch on disabled).
    QuickStopDone,
    /// Transition 13: a fault occurred (any state → fault reaction active; no change when
    /// already in a fault state).
    Fault,
    /// Transition 14: the fault reaction finished (fault reaction active → fault).
    FaultReactionDone,
}

/// The drive-side commanded transitions (2–12, 15, 16): the state after the drive in `state`
/// received `cw`, the previous controlword having been `prev` (for the fault reset edge).
///
/// Transition 16 (quick stop active → operation enabled on enable operation) is taken, as with a
/// quick stop option code 0x605A of 5–8; [`apply_with_quick_stop_option`] lets the option code
/// decide. Bits 0–3 are decoded whatever bit 7 says; in fault, only the rising edge of bit 7
/// (transition 15) does anything. Automatic transitions are [`DriveState::on_event`].
pub const fn apply(state: DriveState, cw: Controlword, prev: Controlword) -> DriveState {
    transition(state, cw, prev, true)
}

/// [`apply`] for a drive whose quick stop option code (0x605A) is `quick_stop_option`: transition
/// 16 is only taken for codes 5–8 ("stay in quick stop active").
pub const fn apply_with_quick_stop_option(
    state: DriveState,
    cw: Controlword,
    prev: Controlword,
    quick_stop_option: i16,
) -> DriveState {
    transition(
        state,
        cw,
        prev,
        quick_stop_option >= 5 && quick_stop_option <= 8,
    )
}

const fn transition(
    state: DriveState,
    cw: Controlword,
    prev: Controlword,
    allow_16: bool,
) -> DriveState {
    use DeviceCommand as C;
    use DriveState as S;
    match (state, cw.command()) {
        // 15
        (S::Fault, _) if cw.fault_reset_edge(prev) => S::SwitchOnDisabled,
        (S::Fault | S::FaultReactionActive | S::NotReadyToSwitchOn, _) => state,
        // 2
        (S::SwitchOnDisabled, C::Shutdown) => S::ReadyToSwitchOn,
        (S::SwitchOnDisabled, _) => state,
        // 3, and 3 + 4 for "switch on + enable operation"
        (S::ReadyToSwitchOn, C::SwitchOn) => S::SwitchedOn,
        (S::ReadyToSwitchOn, C::EnableOperation) => S::OperationEnabled,
        // 7
        (S::ReadyToSwitchOn, C::QuickStop | C::DisableVoltage) => S::SwitchOnDisabled,
        (S::ReadyToSwitchOn, C::Shutdown) => state,
        // 4
        (S::SwitchedOn, C::EnableOperation) => S::OperationEnabled,
        // 6
        (S::SwitchedOn, C::Shutdown) => S::ReadyToSwitchOn,
        // 10
        (S::SwitchedOn, C::DisableVoltage | C::QuickStop) => S::SwitchOnDisabled,
        (S::SwitchedOn, C::SwitchOn) => state,
        // 5 (disable operation)
        (S::OperationEnabled, C::SwitchOn) => S::SwitchedOn,
        // 8
        (S::OperationEnabled, C::Shutdown) => S::ReadyToSwitchOn,
        // 9
        (S::OperationEnabled, C::DisableVoltage) => S::SwitchOnDisabled,
        // 11
        (S::OperationEnabled, C::QuickStop) => S::QuickStopActive,
        (S::OperationEnabled, C::EnableOperation) => state,
        // 12 (disable voltage; "quick stop done" is DriveEvent::QuickStopDone)
        (S::QuickStopActive, C::DisableVoltage) => S::SwitchOnDisabled,
        // 16
        (S::QuickStopActive, C::EnableOperation) if allow_16 => S::OperationEnabled,
        (S::QuickStopActive, _) => state,
    }
}

/// The statusword a drive in `state` reports: the state's table value in the bits of its mask,
/// `extra` (voltage enabled, warning, remote, target reached, mode bits, ...) in the others.
pub const fn statusword(state: DriveState, extra: u16) -> Statusword {
    let (mask, value) = state.mask_value();
    Statusword((extra & !mask) | value)
}

/// What the master should do next on the way to a target state ([`next_controlword`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NextStep {
    /// The drive is in the target state.
    Reached,
    /// Send this controlword (then wait for the statusword to change).
    Send(Controlword),
    /// The drive is in an automatic transition (not ready to switch on, fault reaction active):
    /// wait for its statusword to change.
    Wait,
}

/// A target state no controlword can lead to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "CiA 402 state '{0}' cannot be commanded: targets are switch on disabled, ready to switch on, switched on and operation enabled"
)]
pub struct NotCommandable(pub DriveState);

/// The controlword to send to a drive in `current` to move it one transition towards `target`;
/// `last_sent` is the previous controlword (a fault reset needs bit 7 to rise, so if it is still
/// set, it is cleared first).
///
/// Paths: fault → fault reset → switch on disabled → shutdown → ready to switch on → switch on →
/// switched on → enable operation → operation enabled, and back with disable operation,
/// shutdown and disable voltage. Quick stop active leaves by disable voltage (transition 12),
/// which every quick stop option code allows.
pub fn next_controlword(
    current: DriveState,
    target: DriveState,
    last_sent: Controlword,
) -> Result<NextStep, NotCommandable> {
    use DriveState as S;
    if !target.is_commandable() {
        return Err(NotCommandable(target));
    }
    let send = |cw: Controlword| Ok(NextStep::Send(cw));
    // Rank along the main path: the drive is moved up or down it.
    const fn rank(s: DriveState) -> u8 {
        match s {
            S::SwitchOnDisabled => 0,
            S::ReadyToSwitchOn => 1,
            S::SwitchedOn => 2,
            _ => 3,
        }
    }
    match current {
        S::NotReadyToSwitchOn | S::FaultReactionActive => Ok(NextStep::Wait),
        S::Fault if last_sent.fault_reset() => send(Controlword::DISABLE_VOLTAGE),
        S::Fault => send(Controlword::FAULT_RESET),
        S::QuickStopActive => send(Controlword::DISABLE_VOLTAGE),
        _ if rank(current) == rank(target) => Ok(NextStep::Reached),
        _ if rank(current) < rank(target) => match current {
            S::SwitchOnDisabled => send(Controlword::SHUTDOWN),
            S::ReadyToSwitchOn => send(Controlword::SWITCH_ON),
            _ => send(Controlword::ENABLE_OPERATION),
        },
        // Going down: one step at a time, through the main path.
        _ => match (current, target) {
            (_, S::SwitchOnDisabled) => send(Controlword::DISABLE_VOLTAGE),
            (_, S::ReadyToSwitchOn) => send(Controlword::SHUTDOWN),
            _ => send(Controlword::DISABLE_OPERATION),
        },
    }
}

/// Why a byte is not a mode of operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{0} is not a CiA 402 mode of operation this crate knows (1–4, 6–10)")]
pub struct UnknownMode(pub i8);

/// Modes of operation, object 0x6060 (and its display 0x6061), an i8 (CiA 402; reference 1.5
/// "Objects the arm uses").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(i8)]
pub enum ModeOfOperation {
    /// 1: profile position (pp).
    ProfilePosition = 1,
    /// 2: velocity (vl).
    Velocity = 2,
    /// 3: profile velocity (pv).
    ProfileVelocity = 3,
    /// 4: profile torque (tq).
    ProfileTorque = 4,
    /// 6: homing (hm).
    Homing = 6,
    /// 7: interpolated position (ip): the mode the arm runs in.
    InterpolatedPosition = 7,
    /// 8: cyclic synchronous position (csp).
    CyclicSynchronousPosition = 8,
    /// 9: cyclic synchronous velocity (csv).
    CyclicSynchronousVelocity = 9,
    /// 10: cyclic synchronous torque (cst).
    CyclicSynchronousTorque = 10,
}

impl ModeOfOperation {
    /// Every mode.
    pub const ALL: [ModeOfOperation; 9] = [
        Self::ProfilePosition,
        Self::Velocity,
        Self::ProfileVelocity,
        Self::ProfileTorque,
        Self::Homing,
        Self::InterpolatedPosition,
        Self::CyclicSynchronousPosition,
        Self::CyclicSynchronousVelocity,
        Self::CyclicSynchronousTorque,
    ];

    /// The value of 0x6060.
    pub const fn value(self) -> i8 {
        self as i8
    }

    /// The bit of this mode in "supported drive modes" 0x6502 (CiA 402: pp bit 0, vl 1, pv 2,
    /// tq 3, hm 5, ip 6, csp 7, csv 8, cst 9).
    pub const fn supported_bit(self) -> u32 {
        match self {
            Self::ProfilePosition => 1 << 0,
            Self::Velocity => 1 << 1,
            Self::ProfileVelocity => 1 << 2,
            Self::ProfileTorque => 1 << 3,
            Self::Homing => 1 << 5,
            Self::InterpolatedPosition => 1 << 6,
            Self::CyclicSynchronousPosition => 1 << 7,
            Self::CyclicSynchronousVelocity => 1 << 8,
            Self::CyclicSynchronousTorque => 1 << 9,
        }
    }
}

impl TryFrom<i8> for ModeOfOperation {
    type Error = UnknownMode;
    fn try_from(v: i8) -> Result<Self, UnknownMode> {
        Self::ALL
            .into_iter()
            .find(|m| m.value() == v)
            .ok_or(UnknownMode(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use DriveState as S;
    use proptest::prelude::*;

    const CW: Controlword = Controlword(0);

    #[test]
    fn controlword_bits_and_commands() {
        let cw = Controlword(0x01FF);
        assert!(cw.switch_on() && cw.enable_voltage() && !cw.quick_stop_active());
        assert!(cw.enable_operation() && cw.enable_ip() && cw.change_immediately());
        assert!(cw.relative() && cw.fault_reset() && cw.halt());
        assert!(cw.bit(8) && !cw.bit(9) && !cw.bit(16) && !cw.bit(99));
        assert!(Controlword(0).quick_stop_active());
        assert_eq!(
            Controlword::ENABLE_OPERATION.with(Controlword::ENABLE_IP_BIT, true),
            Controlword(0x001F)
        );
        assert_eq!(
            Controlword(0x001F).with(Controlword::ENABLE_IP_BIT, false),
            Controlword(0x000F)
        );
        let named = [
            (Controlword::SHUTDOWN, 0x0006, DeviceCommand::Shutdown),
            (Controlword::SWITCH_ON, 0x0007, DeviceCommand::SwitchOn),
            (
                Controlword::ENABLE_OPERATION,
                0x000F,
                DeviceCommand::EnableOperation,
            ),
            (
                Controlword::DISABLE_VOLTAGE,
                0x0000,
                DeviceCommand::DisableVoltage,
            ),
            (Controlword::QUICK_STOP, 0x0002, DeviceCommand::QuickStop),
            (
                Controlword::DISABLE_OPERATION,
                0x0007,
                DeviceCommand::SwitchOn,
            ),
            (
                Controlword::FAULT_RESET,
                0x0080,
                DeviceCommand::DisableVoltage,
            ),
        ];
        for (cw, raw, cmd) in named {
            assert_eq!(cw.0, raw);
            assert_eq!(cw.command(), cmd, "{cw}");
        }
        // The "x" bits of the command coding do not matter.
        assert_eq!(Controlword(0x000E).command(), DeviceCommand::Shutdown);
        assert_eq!(Controlword(0x000B).command(), DeviceCommand::QuickStop);
        assert_eq!(Controlword(0x000D).command(), DeviceCommand::DisableVoltage);
        assert_eq!(
            Controlword(0x011F).command(),
            DeviceCommand::EnableOperation
        );
        assert!(Controlword::FAULT_RESET.fault_reset_edge(CW));
        assert!(!Controlword::FAULT_RESET.fault_reset_edge(Controlword::FAULT_RESET));
    }

    #[test]
    fn statusword_bits() {
        let sw = Statusword(0x3EFF);
        assert!(sw.ready_to_switch_on() && sw.switched_on() && sw.operation_enabled());
        assert!(sw.fault() && sw.voltage_enabled() && !sw.quick_stop_active());
        assert!(sw.switch_on_disabled() && sw.warning() && sw.remote());
        assert!(sw.target_reached() && sw.internal_limit_active() && sw.ip_mode_active());
        assert!(sw.bit(13) && !sw.bit(8) && !sw.bit(16));
        assert!(Statusword(0).quick_stop_active());
    }

    #[test]
    fn all_eight_rows_decode() {
        // Typical statuswords of real drives (with voltage enabled, remote etc.) and the bare
        // table values.
        let cases = [
            (0x0000, S::NotReadyToSwitchOn),
            (0x0040, S::SwitchOnDisabled),
            (0x0250, S::SwitchOnDisabled),
            (0x0021, S::ReadyToSwitchOn),
            (0x0231, S::ReadyToSwitchOn),
            (0x0023, S::SwitchedOn),
            (0x0233, S::SwitchedOn),
            (0x0027, S::OperationEnabled),
            (0x1637, S::OperationEnabled),
            (0x0007, S::QuickStopActive),
            (0x0217, S::QuickStopActive),
            (0x000F, S::FaultReactionActive),
            (0x002F, S::FaultReactionActive),
            (0x0008, S::Fault),
            (0x0228, S::Fault),
        ];
        for (raw, state) in cases {
            assert_eq!(
                DriveState::from_statusword(Statusword(raw)),
                Ok(state),
                "{raw:#06x}"
            );
        }
        for state in DriveState::ALL {
            let (_, value) = state.mask_value();
            assert_eq!(Statusword(value).state(), Ok(state));
        }
        let e = DriveState::from_statusword(Statusword(0x0001)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "statusword 0x0001 matches no CiA 402 drive state (bits 0-3, 5, 6 = 0x01)"
        );
        // Bit 6 with ready to switch on: no row.
        assert!(DriveState::from_statusword(Statusword(0x0061)).is_err());
    }

    /// Every commanded transition of the table, from every state it applies to.
    #[test]
    fn every_commanded_transition() {
        let c = |cw: Controlword| cw;
        let table: [(u8, S, Controlword, S); 19] = [
            (
                2,
                S::SwitchOnDisabled,
                c(Controlword::SHUTDOWN),
                S::ReadyToSwitchOn,
            ),
            (
                3,
                S::ReadyToSwitchOn,
                c(Controlword::SWITCH_ON),
                S::SwitchedOn,
            ),
            (
                4,
                S::SwitchedOn,
                c(Controlword::ENABLE_OPERATION),
                S::OperationEnabled,
            ),
            (
                5,
                S::OperationEnabled,
                c(Controlword::DISABLE_OPERATION),
                S::SwitchedOn,
            ),
            (
                6,
                S::SwitchedOn,
                c(Controlword::SHUTDOWN),
                S::ReadyToSwitchOn,
            ),
            (
                7,
                S::ReadyToSwitchOn,
                c(Controlword::QUICK_STOP),
                S::SwitchOnDisabled,
            ),
            (
                7,
                S::ReadyToSwitchOn,
                c(Controlword::DISABLE_VOLTAGE),
                S::SwitchOnDisabled,
            ),
            (
                8,
                S::OperationEnabled,
                c(Controlword::SHUTDOWN),
                S::ReadyToSwitchOn,
            ),
            (
                9,
                S::OperationEnabled,
                c(Controlword::DISABLE_VOLTAGE),
                S::SwitchOnDisabled,
            ),
            (
                10,
                S::SwitchedOn,
                c(Controlword::DISABLE_VOLTAGE),
                S::SwitchOnDisabled,
            ),
            (
                10,
                S::SwitchedOn,
                c(Controlword::QUICK_STOP),
                S::SwitchOnDisabled,
            ),
            (
                11,
                S::OperationEnabled,
                c(Controlword::QUICK_STOP),
                S::QuickStopActive,
            ),
            (
                12,
                S::QuickStopActive,
                c(Controlword::DISABLE_VOLTAGE),
                S::SwitchOnDisabled,
            ),
            (
                15,
                S::Fault,
                c(Controlword::FAULT_RESET),
                S::SwitchOnDisabled,
            ),
            (
                16,
                S::QuickStopActive,
                c(Controlword::ENABLE_OPERATION),
                S::OperationEnabled,
            ),
            // "switch on + enable operation": 3 + 4.
            (
                3,
                S::ReadyToSwitchOn,
                c(Controlword::ENABLE_OPERATION),
                S::OperationEnabled,
            ),
            // Mode bits, halt do not change the command.
            (4, S::SwitchedOn, Controlword(0x011F), S::OperationEnabled),
            (
                11,
                S::OperationEnabled,
                Controlword(0x001B),
                S::QuickStopActive,
            ),
            (
                2,
                S::SwitchOnDisabled,
                Controlword(0x000E),
                S::ReadyToSwitchOn,
            ),
        ];
        for (n, from, cw, to) in table {
            assert_eq!(
                apply(from, cw, CW),
                to,
                "transition {n} from {from} with {cw}"
            );
        }
    }

    #[test]
    fn commands_that_do_not_apply_leave_the_state() {
        let all = [
            Controlword::SHUTDOWN,
            Controlword::SWITCH_ON,
            Controlword::ENABLE_OPERATION,
            Controlword::DISABLE_VOLTAGE,
            Controlword::QUICK_STOP,
        ];
        let stays = [
            (S::NotReadyToSwitchOn, &all[..]),
            (S::FaultReactionActive, &all[..]),
            (S::Fault, &all[..]),
            (
                S::SwitchOnDisabled,
                &[
                    Controlword::SWITCH_ON,
                    Controlword::ENABLE_OPERATION,
                    Controlword::DISABLE_VOLTAGE,
                    Controlword::QUICK_STOP,
                ][..],
            ),
            (S::ReadyToSwitchOn, &[Controlword::SHUTDOWN][..]),
            (S::SwitchedOn, &[Controlword::SWITCH_ON][..]),
            (S::OperationEnabled, &[Controlword::ENABLE_OPERATION][..]),
            (
                S::QuickStopActive,
                &[
                    Controlword::SHUTDOWN,
                    Controlword::SWITCH_ON,
                    Controlword::QUICK_STOP,
                ][..],
            ),
        ];
        for (state, cws) in stays {
            for &cw in cws {
                assert_eq!(apply(state, cw, CW), state, "{state} with {cw}");
            }
        }
        // A fault reset needs the edge: bit 7 held high does nothing.
        assert_eq!(
            apply(S::Fault, Controlword::FAULT_RESET, Controlword::FAULT_RESET),
            S::Fault
        );
        // Fault reset with other bits set still resets.
        assert_eq!(
            apply(S::Fault, Controlword(0x0086), CW),
            S::SwitchOnDisabled
        );
    }

    #[test]
    fn transition_16_follows_the_quick_stop_option_code() {
        let cw = Controlword::ENABLE_OPERATION;
        for code in -3i16..=12 {
            let expected = if (5..=8).contains(&code) {
                S::OperationEnabled
            } else {
                S::QuickStopActive
            };
            assert_eq!(
                apply_with_quick_stop_option(S::QuickStopActive, cw, CW, code),
                expected,
                "option code {code}"
            );
        }
        // Everything else is the same as apply.
        assert_eq!(
            apply_with_quick_stop_option(S::OperationEnabled, Controlword::QUICK_STOP, CW, 2),
            S::QuickStopActive
        );
    }

    #[test]
    fn automatic_transitions() {
        assert_eq!(DriveState::INITIAL, S::NotReadyToSwitchOn); // 0
        assert_eq!(
            S::NotReadyToSwitchOn.on_event(DriveEvent::Initialised),
            S::SwitchOnDisabled
        ); // 1
        assert_eq!(
            S::QuickStopActive.on_event(DriveEvent::QuickStopDone),
            S::SwitchOnDisabled
        ); // 12
        for state in DriveState::ALL {
            let expected = match state {
                S::Fault => S::Fault,
                _ => S::FaultReactionActive,
            };
            assert_eq!(
                state.on_event(DriveEvent::Fault),
                expected,
                "13 from {state}"
            );
        }
        assert_eq!(
            S::FaultReactionActive.on_event(DriveEvent::FaultReactionDone),
            S::Fault
        ); // 14
        // Events that do not apply change nothing.
        assert_eq!(
            S::SwitchedOn.on_event(DriveEvent::Initialised),
            S::SwitchedOn
        );
        assert_eq!(
            S::SwitchedOn.on_event(DriveEvent::QuickStopDone),
            S::SwitchedOn
        );
        assert_eq!(
            S::SwitchedOn.on_event(DriveEvent::FaultReactionDone),
            S::SwitchedOn
        );
    }

    #[test]
    fn drive_statuswords_decode_to_their_state() {
        for state in DriveState::ALL {
            for extra in [0u16, 0xFFFF, 0x0210, 0x1600] {
                let sw = statusword(state, extra);
                assert_eq!(sw.state(), Ok(state), "{state} extra {extra:#x}");
            }
        }
        assert_eq!(statusword(S::OperationEnabled, 0x0210), Statusword(0x0237));
    }

    /// Runs the master's `next_controlword` against the drive's `apply` until the target is
    /// reached; automatic transitions happen when the master waits.
    fn drive_to(
        mut state: DriveState,
        target: DriveState,
        mut last: Controlword,
    ) -> Vec<Controlword> {
        let mut sent = Vec::new();
        for _ in 0..16 {
            match next_controlword(state, target, last).unwrap() {
                NextStep::Reached => return sent,
                NextStep::Send(cw) => {
                    state = apply(state, cw, last);
                    last = cw;
                    sent.push(cw);
                }
                NextStep::Wait => {
                    state = state
                        .on_event(DriveEvent::Initialised)
                        .on_event(DriveEvent::FaultReactionDone);
                }
            }
        }
        panic!("{target} not reached from {state} after {sent:?}");
    }

    #[test]
    fn towards_operation_enabled_from_every_state() {
        for from in DriveState::ALL {
            for last in [
                Controlword(0),
                Controlword::FAULT_RESET,
                Controlword(0x001F),
            ] {
                drive_to(from, S::OperationEnabled, last);
            }
        }
        assert_eq!(
            drive_to(S::Fault, S::OperationEnabled, CW),
            [
                Controlword::FAULT_RESET,
                Controlword::SHUTDOWN,
                Controlword::SWITCH_ON,
                Controlword::ENABLE_OPERATION
            ]
        );
        assert_eq!(
            drive_to(S::Fault, S::OperationEnabled, Controlword::FAULT_RESET)[..2],
            [Controlword::DISABLE_VOLTAGE, Controlword::FAULT_RESET]
        );
        assert_eq!(
            drive_to(S::QuickStopActive, S::OperationEnabled, CW),
            [
                Controlword::DISABLE_VOLTAGE,
                Controlword::SHUTDOWN,
                Controlword::SWITCH_ON,
                Controlword::ENABLE_OPERATION
            ]
        );
    }

    #[test]
    fn every_commandable_target_from_every_state() {
        for from in DriveState::ALL {
            for target in DriveState::ALL.into_iter().filter(|t| t.is_commandable()) {
                drive_to(from, target, CW);
            }
        }
        assert_eq!(
            drive_to(S::OperationEnabled, S::SwitchOnDisabled, CW),
            [Controlword::DISABLE_VOLTAGE]
        );
        assert_eq!(
            drive_to(S::OperationEnabled, S::ReadyToSwitchOn, CW),
            [Controlword::SHUTDOWN]
        );
        assert_eq!(
            drive_to(S::OperationEnabled, S::SwitchedOn, CW),
            [Controlword::DISABLE_OPERATION]
        );
        for target in [
            S::NotReadyToSwitchOn,
            S::QuickStopActive,
            S::FaultReactionActive,
            S::Fault,
        ] {
            assert_eq!(
                next_controlword(S::SwitchedOn, target, CW),
                Err(NotCommandable(target))
            );
        }
    }

    #[test]
    fn modes_of_operation() {
        let expected = [
            (1, 0x1),
            (2, 0x2),
            (3, 0x4),
            (4, 0x8),
            (6, 0x20),
            (7, 0x40),
            (8, 0x80),
            (9, 0x100),
            (10, 0x200),
        ];
        for (mode, (v, bit)) in ModeOfOperation::ALL.into_iter().zip(expected) {
            assert_eq!(mode.value(), v);
            assert_eq!(mode.supported_bit(), bit);
            assert_eq!(ModeOfOperation::try_from(v), Ok(mode));
        }
        assert_eq!(ModeOfOperation::InterpolatedPosition.value(), 7);
        for v in [0i8, 5, 11, -1, i8::MIN] {
            assert_eq!(ModeOfOperation::try_from(v), Err(UnknownMode(v)));
        }
    }

    proptest! {
        #[test]
        fn statusword_decoding_never_panics_and_state_is_consistent(raw in any::<u16>()) {
            if let Ok(state) = Statusword(raw).state() {
                prop_assert_eq!(statusword(state, raw), Statusword(raw));
            }
        }

        #[test]
        fn drive_statuswords_round_trip(s in 0usize..8, extra in any::<u16>()) {
            let state = DriveState::ALL[s];
            prop_assert_eq!(statusword(state, extra).state(), Ok(state));
        }

        #[test]
        fn any_controlword_sequence_keeps_the_drive_in_a_valid_state(
            cws in proptest::collection::vec(any::<u16>(), 0..40),
            s in 0usize..8,
        ) {
            let mut state = DriveState::ALL[s];
            let mut prev = Controlword(0);
            for raw in cws {
                let cw = Controlword(raw);
                state = apply(state, cw, prev);
                prev = cw;
                prop_assert_eq!(statusword(state, 0).state(), Ok(state));
            }
            // From wherever it ended, the master can bring it to operation enabled.
            drive_to(state, S::OperationEnabled, prev);
        }
    }
}
