//! SMP command codes (hardware reference 1.2.6) and INFO/ERROR codes (1.2.9).

use std::fmt;

/// Command codes: the byte after D-Len (hardware reference 1.2.6).
///
/// Codes marked *unverified* in the reference are listed for naming only; the typed
/// [`Request`](super::Request)/[`Reply`](super::Reply) enums treat them as unknown commands.
pub mod cmd {
    macro_rules! commands {
        ($($(#[$m:meta])* $name:ident = $val:literal,)*) => {
            $( $(#[$m])* pub const $name: u8 = $val; )*
            /// The reference's name of a command code, `None` if the code is not in 1.2.6.
            pub fn name(code: u8) -> Option<&'static str> {
                match code {
                    $( $val => Some(stringify!($name)), )*
                    _ => None,
                }
            }
        };
    }

    commands! {
        /// Reads module info or one configuration sub-parameter.
        GET_CONFIG = 0x80,
        /// Writes one configuration sub-parameter.
        SET_CONFIG = 0x81,
        /// Extended GET_CONFIG (unverified, not decoded).
        GET_CONFIG_EXT = 0x82,
        /// Extended SET_CONFIG (unverified, not decoded).
        SET_CONFIG_EXT = 0x83,
        /// First fragment of a message with D-Len > 7 (1.2.3).
        FRAG_START = 0x84,
        /// Middle fragment (1.2.3).
        FRAG_MIDDLE = 0x85,
        /// Last fragment (1.2.3).
        FRAG_END = 0x86,
        /// Fragment acknowledgement (exists as a code, used by nobody).
        FRAG_ACK = 0x87,
        /// Spontaneous error message, module → master.
        CMD_ERROR = 0x88,
        /// Spontaneous warning message, module → master.
        CMD_WARNING = 0x89,
        /// Spontaneous info message, module → master.
        CMD_INFO = 0x8A,
        /// Acknowledges (clears) a pending error.
        CMD_ACK = 0x8B,
        /// Immediate stop (CMD_FAST_STOP in other headers).
        CMD_EMERGENCY_STOP = 0x90,
        /// Controlled stop.
        CMD_STOP = 0x91,
        /// Homing.
        CMD_REFERENCE = 0x92,
        /// Impulse message: the motion was blocked, with the position.
        CMD_MOVE_BLOCKED = 0x93,
        /// Impulse message: the target was reached, with the position.
        CMD_POS_REACHED = 0x94,
        /// Position/velocity/current, state byte and error code (1.2.7).
        GET_STATE = 0x95,
        /// Type, code and data of the active error.
        GET_DETAILED_ERROR_INFO = 0x96,
        /// Hand referencing (unverified, not decoded).
        CMD_REFERENCE_HAND = 0x97,
        /// Target velocity for later motions.
        SET_TARGET_VEL = 0xA0,
        /// Target acceleration for later motions.
        SET_TARGET_ACC = 0xA1,
        /// Target jerk for later motions.
        SET_TARGET_JERK = 0xA2,
        /// Target (limit) current for later motions.
        SET_TARGET_CUR = 0xA3,
        /// Target duration for later timed motions.
        SET_TARGET_TIME = 0xA4,
        /// Target position (unverified, not decoded).
        SET_TARGET_POS = 0xA6,
        /// Relative target position (unverified, not decoded).
        SET_TARGET_POS_REL = 0xA7,
        /// Moves to an absolute position.
        MOVE_POS = 0xB0,
        /// Moves to an absolute position in a given time.
        MOVE_POS_TIME = 0xB1,
        /// Current-controlled motion (unverified, not decoded).
        MOVE_CUR = 0xB3,
        /// Velocity-controlled motion, optionally current-limited.
        MOVE_VEL = 0xB5,
        /// Gripping motion (parameters unverified, not decoded).
        MOVE_GRIP = 0xB7,
        /// Moves by a relative distance.
        MOVE_POS_REL = 0xB8,
        /// Moves by a relative distance in a given time.
        MOVE_POS_TIME_REL = 0xB9,
        /// Reboots the module.
        CMD_REBOOT = 0xE0,
        /// Changes the user level (password).
        CHANGE_USER = 0xE3,
        /// The module sends the test pattern.
        CHECK_MC_PC_COMMUNICATION = 0xE4,
        /// The master sends the test pattern.
        CHECK_PC_MC_COMMUNICATION = 0xE5,
        /// Disconnect (unverified, not decoded).
        CMD_DISCONNECT = 0xE6,
        /// Switches impulse messages (POS_REACHED/MOVE_BLOCKED) on or off.
        CMD_TOGGLE_IMPULSE_MESSAGE = 0xE7,
    }

    /// Formats a command code with its name: `0xB0 MOVE_POS`, `0x42 (unknown command)`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct Label(pub u8);

    impl std::fmt::Display for Label {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            match name(self.0) {
                Some(n) => write!(f, "{:#04X} {n}", self.0),
                None => write!(f, "{:#04X} (unknown command)", self.0),
            }
        }
    }
}

/// An INFO/ERROR code (hardware reference 1.2.9): negative replies `[02 cmd code]`,
/// spontaneous `[02 88|89|8A code]`, the error byte of GET_STATE and detailed error info.
///
/// Every byte is a valid `Code`; codes not in the table keep their value and have no
/// [`name`](Code::name).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Code(pub u8);

macro_rules! info_codes {
    ($($(#[$m:meta])* $name:ident = $val:literal,)*) => {
        impl Code {
            $( $(#[$m])* pub const $name: Code = Code($val); )*

            /// The reference's name of the code, `None` if it is not in 1.2.9.
            pub fn name(self) -> Option<&'static str> {
                match self.0 {
                    $( $val => Some(stringify!($name)), )*
                    _ => None,
                }
            }
        }
    };
}

info_codes! {
    /// No error (a convenience value: the error byte of GET_STATE when all is well).
    NO_ERROR = 0x00,
    /// The module has booted (sent as CMD_INFO after a reboot).
    INFO_BOOT = 0x01,
    /// No free memory.
    INFO_NO_FREE_SPACE = 0x02,
    /// The current user level may not do this.
    INFO_NO_RIGHTS = 0x03,
    /// Unknown command code.
    INFO_UNKNOWN_COMMAND = 0x04,
    /// The command failed (e.g. detailed error info without an active error).
    INFO_FAILED = 0x05,
    /// Motion refused: the module is not referenced.
    NOT_REFERENCED = 0x06,
    /// Searching the sine vector (commutation).
    INFO_SEARCH_SINE_VECTOR = 0x07,
    /// No error.
    INFO_NO_ERROR = 0x08,
    /// Communication error.
    INFO_COMMUNICATION_ERROR = 0x09,
    /// Timeout.
    INFO_TIMEOUT = 0x10,
    /// Unknown axis index (EGL).
    INFO_UNKNOWN_AXIS_INDEX = 0x11,
    /// Wrong baud rate.
    INFO_WRONG_BAUDRATE = 0x16,
    /// Checksum error.
    INFO_CHECKSUM = 0x19,
    /// Target out of range (e.g. MOVE_POS beyond the soft limits).
    INFO_VALUE_LIMIT_MAX = 0x1B,
    /// D-Len does not match the received length.
    INFO_MESSAGE_LENGTH = 0x1D,
    /// Parameter outside its domain, or a wrong parameter count.
    INFO_WRONG_PARAMETER = 0x1E,
    /// End of the stored program.
    INFO_PROGRAM_END = 0x1F,
    /// Trigger.
    INFO_TRIGGER = 0x40,
    /// Ready.
    INFO_READY = 0x41,
    /// A configuration GUI connected.
    INFO_GUI_CONNECTED = 0x42,
    /// The configuration GUI disconnected.
    INFO_GUI_DISCONNECTED = 0x43,
    /// The stored program changed.
    INFO_PROGRAM_CHANGED = 0x44,
    /// Temperature too low.
    ERROR_TEMP_LOW = 0x70,
    /// Temperature too high.
    ERROR_TEMP_HIGH = 0x71,
    /// Logic voltage too low.
    ERROR_LOGIC_LOW = 0x72,
    /// Logic voltage too high.
    ERROR_LOGIC_HIGH = 0x73,
    /// Motor voltage too low (EGL: probably the safety circuit is not closed).
    ERROR_MOTOR_VOLTAGE_LOW = 0x74,
    /// Motor voltage too high.
    ERROR_MOTOR_VOLTAGE_HIGH = 0x75,
    /// Cable break.
    ERROR_CABLE_BREAK = 0x76,
    /// Motor temperature.
    ERROR_MOTOR_TEMP = 0x78,
    /// Overshoot (EGL).
    ERROR_OVERSHOOT = 0x82,
    /// Wrong ramp type.
    ERROR_WRONG_RAMP_TYPE = 0xC8,
    /// Configuration memory.
    ERROR_CONFIG_MEMORY = 0xD2,
    /// Program memory.
    ERROR_PROGRAM_MEMORY = 0xD3,
    /// Invalid phrase (program mode).
    ERROR_INVALID_PHRASE = 0xD4,
    /// Lower soft limit reached.
    ERROR_SOFT_LOW = 0xD5,
    /// Upper soft limit reached.
    ERROR_SOFT_HIGH = 0xD6,
    /// Pressure.
    ERROR_PRESSURE = 0xD7,
    /// Service required.
    ERROR_SERVICE = 0xD8,
    /// Emergency stop (EGL: ERROR_FAST_STOP); cleared by CMD_ACK.
    ERROR_EMERGENCY_STOP = 0xD9,
    /// Tracking (following) error.
    ERROR_TOW = 0xDA,
    /// VPC3 (Profibus controller).
    ERROR_VPC3 = 0xDB,
    /// Inconsistent fragment sequence (1.2.3).
    ERROR_FRAGMENTATION = 0xDC,
    /// Commutation.
    ERROR_COMMUTATION = 0xDD,
    /// Current.
    ERROR_CURRENT = 0xDE,
    /// I²t (thermal current limit).
    ERROR_I2T = 0xDF,
    /// Initialisation.
    ERROR_INITIALIZE = 0xE0,
    /// Internal error.
    ERROR_INTERNAL = 0xE1,
    /// Lower hard limit.
    ERROR_HARD_LOW = 0xE2,
    /// Upper hard limit.
    ERROR_HARD_HIGH = 0xE3,
    /// Too fast.
    ERROR_TOO_FAST = 0xE4,
    /// Resolver check failed (EGL; another public header lists 0xEB, left unnamed here).
    ERROR_RESOLVER_CHECK_FAILED = 0xE5,
    /// Math error.
    ERROR_MATH = 0xEC,
}

impl Code {
    /// Whether the code is in the informational range (< 0x70), as opposed to the
    /// error/warning range (1.2.9).
    pub fn is_info(self) -> bool {
        self.0 < 0x70
    }
}

impl From<u8> for Code {
    fn from(v: u8) -> Self {
        Code(v)
    }
}

impl From<Code> for u8 {
    fn from(c: Code) -> Self {
        c.0
    }
}

impl fmt::Debug for Code {
    /// `0xD9 ERROR_EMERGENCY_STOP`, or `0x42 (unknown code)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name() {
            Some(n) => write!(f, "{:#04X} {n}", self.0),
            None => write!(f, "{:#04X} (unknown code)", self.0),
        }
    }
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_have_names_and_unknown_codes_keep_their_value() {
        assert_eq!(Code::from(0xD9), Code::ERROR_EMERGENCY_STOP);
        assert_eq!(Code(0x1D).name(), Some("INFO_MESSAGE_LENGTH"));
        assert_eq!(Code(0xEB).name(), None);
        assert_eq!(u8::from(Code(0xEB)), 0xEB);
        assert_eq!(format!("{}", Code(0xDC)), "0xDC ERROR_FRAGMENTATION");
        assert_eq!(format!("{}", Code(0x42)), "0x42 INFO_GUI_CONNECTED");
        assert_eq!(format!("{}", Code(0x4F)), "0x4F (unknown code)");
        assert!(Code::NOT_REFERENCED.is_info() && !Code::ERROR_SOFT_LOW.is_info());
        for b in 0..=255u8 {
            assert_eq!(u8::from(Code::from(b)), b);
        }
    }

    #[test]
    fn command_names() {
        assert_eq!(cmd::name(cmd::MOVE_POS), Some("MOVE_POS"));
        assert_eq!(cmd::name(0x42), None);
        assert_eq!(cmd::Label(0xB5).to_string(), "0xB5 MOVE_VEL");
        assert_eq!(cmd::Label(0x42).to_string(), "0x42 (unknown command)");
    }
}
