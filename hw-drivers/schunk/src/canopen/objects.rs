//! Object dictionary entries the arm uses (reference 1.4 and 1.5 "Objects the arm uses"), the
//! interpolation period record 0x60C2 and supported drive modes 0x6502.

use std::fmt;
use std::time::Duration;

use super::cia402::ModeOfOperation;
use super::sdo::ObjectAddr;

/// 0x1000: device type (u32).
pub const DEVICE_TYPE: ObjectAddr = ObjectAddr::new(0x1000, 0);
/// 0x1001: error register (u8).
pub const ERROR_REGISTER: ObjectAddr = ObjectAddr::new(0x1001, 0);
/// 0x1016:n: heartbeat consumer time n (u32, `node << 16 | ms`).
pub const fn heartbeat_consumer(n: u8) -> ObjectAddr {
    ObjectAddr::new(0x1016, n)
}
/// 0x1017: heartbeat producer time (u16 ms).
pub const HEARTBEAT_PRODUCER: ObjectAddr = ObjectAddr::new(0x1017, 0);
/// 0x1018:n: identity (1 vendor id, 2 product code, 3 revision, 4 serial number; u32 each).
pub const fn identity(n: u8) -> ObjectAddr {
    ObjectAddr::new(0x1018, n)
}
/// 0x603F: error code (u16).
pub const ERROR_CODE: ObjectAddr = ObjectAddr::new(0x603F, 0);
/// 0x6040: controlword (u16).
pub const CONTROLWORD: ObjectAddr = ObjectAddr::new(0x6040, 0);
/// 0x6041: statusword (u16).
pub const STATUSWORD: ObjectAddr = ObjectAddr::new(0x6041, 0);
/// 0x605A: quick stop option code (i16).
pub const QUICK_STOP_OPTION: ObjectAddr = ObjectAddr::new(0x605A, 0);
/// 0x6060: modes of operation (i8).
pub const MODES_OF_OPERATION: ObjectAddr = ObjectAddr::new(0x6060, 0);
/// 0x6061: modes of operation display (i8).
pub const MODES_OF_OPERATION_DISPLAY: ObjectAddr = ObjectAddr::new(0x6061, 0);
/// 0x6064: position actual value (i32).
pub const POSITION_ACTUAL: ObjectAddr = ObjectAddr::new(0x6064, 0);
/// 0x606B: velocity demand value (i32).
pub const VELOCITY_DEMAND: ObjectAddr = ObjectAddr::new(0x606B, 0);
/// 0x606C: velocity actual value (i32).
pub const VELOCITY_ACTUAL: ObjectAddr = ObjectAddr::new(0x606C, 0);
/// 0x6077: torque actual value (i16, per mille of rated torque).
pub const TORQUE_ACTUAL: ObjectAddr = ObjectAddr::new(0x6077, 0);
/// 0x607A: target position (i32).
pub const TARGET_POSITION: ObjectAddr = ObjectAddr::new(0x607A, 0);
/// 0x607D:1: minimum software position limit (i32).
pub const SOFTWARE_LIMIT_MIN: ObjectAddr = ObjectAddr::new(0x607D, 1);
/// 0x607D:2: maximum software position limit (i32).
pub const SOFTWARE_LIMIT_MAX: ObjectAddr = ObjectAddr::new(0x607D, 2);
/// 0x6081: profile velocity (u32).
pub const PROFILE_VELOCITY: ObjectAddr = ObjectAddr::new(0x6081, 0);
/// 0x6083: profile acceleration (u32).
pub const PROFILE_ACCELERATION: ObjectAddr = ObjectAddr::new(0x6083, 0);
/// 0x60C1:01: interpolation data record, the set-point (i32).
pub const IP_SETPOINT: ObjectAddr = ObjectAddr::new(0x60C1, 1);
/// 0x60C2:01: interpolation time period value (u8).
pub const IP_PERIOD_VALUE: ObjectAddr = ObjectAddr::new(0x60C2, 1);
/// 0x60C2:02: interpolation time index (i8).
pub const IP_PERIOD_INDEX: ObjectAddr = ObjectAddr::new(0x60C2, 2);
/// 0x6502: supported drive modes (u32).
pub const SUPPORTED_DRIVE_MODES: ObjectAddr = ObjectAddr::new(0x6502, 0);

/// The interpolation time period 0x60C2: `value · 10^index` seconds (reference 1.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct InterpolationPeriod {
    /// 0x60C2:01.
    pub value: u8,
    /// 0x60C2:02.
    pub index: i8,
}

impl InterpolationPeriod {
    /// The Schunk default (DCF): 8 × 10⁻³ s.
    pub const SCHUNK_DEFAULT: Self = Self::from_millis(8);
    /// What cob3-9 ran: 10 ms, the SYNC period.
    pub const COB3_9: Self = Self::from_millis(10);

    /// `ms` milliseconds: value `ms`, index −3.
    pub const fn from_millis(ms: u8) -> Self {
        Self {
            value: ms,
            index: -3,
        }
    }

    /// The period in seconds.
    pub fn seconds(self) -> f64 {
        f64::from(self.value) * 10f64.powi(i32::from(self.index))
    }

    /// The period as a duration; `None` if it does not fit one (index above 17).
    pub fn duration(self) -> Option<Duration> {
        Duration::try_from_secs_f64(self.seconds()).ok()
    }
}

impl fmt::Display for InterpolationPeriod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} × 10^{} s", self.value, self.index)
    }
}

/// Supported drive modes, object 0x6502: one bit per mode (CiA 402).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SupportedDriveModes(pub u32);

impl SupportedDriveModes {
    /// The Schunk DCF value 0x43: profile position, velocity, interpolated position.
    pub const SCHUNK: Self = Self(0x43);

    /// Whether `mode` is supported.
    pub const fn supports(self, mode: ModeOfOperation) -> bool {
        self.0 & mode.supported_bit() != 0
    }

    /// The supported modes this crate knows.
    pub fn modes(self) -> Vec<ModeOfOperation> {
        ModeOfOperation::ALL
            .into_iter()
            .filter(|m| self.supports(*m))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_period() {
        let p = InterpolationPeriod::SCHUNK_DEFAULT;
        assert_eq!((p.value, p.index), (8, -3));
        assert!((p.seconds() - 0.008).abs() < 1e-15);
        assert_eq!(p.duration(), Some(Duration::from_millis(8)));
        assert_eq!(
            InterpolationPeriod::COB3_9.duration(),
            Some(Duration::from_millis(10))
        );
        assert_eq!(p.to_string(), "8 × 10^-3 s");
        let huge = InterpolationPeriod {
            value: 255,
            index: 127,
        };
        assert_eq!(huge.duration(), None);
        let tiny = InterpolationPeriod {
            value: 1,
            index: -128,
        };
        assert_eq!(tiny.duration(), Some(Duration::ZERO));
    }

    #[test]
    fn schunk_drive_modes() {
        use ModeOfOperation as M;
        assert_eq!(
            SupportedDriveModes::SCHUNK.modes(),
            [M::ProfilePosition, M::Velocity, M::InterpolatedPosition]
        );
        assert!(!SupportedDriveModes::SCHUNK.supports(M::ProfileVelocity));
    }

    #[test]
    fn addresses() {
        assert_eq!(IP_SETPOINT, ObjectAddr::new(0x60C1, 1));
        assert_eq!(identity(4).to_string(), "0x1018:04");
        assert_eq!(heartbeat_consumer(1).sub, 1);
    }
}
