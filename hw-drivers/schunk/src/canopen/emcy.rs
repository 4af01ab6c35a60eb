//! Emergency objects: 8 bytes on COB-ID 0x080 + node, error code u16, error register u8 (object
//! 0x1001), 5 manufacturer-specific bytes (CiA 301 §7.2.7; reference 1.5 "EMCY").

use std::fmt;

use super::{CobId, DecodeError, NodeId, exact, frame};
use crate::frame::CanFrame;

/// An emergency error code (CiA 301 Table 21, CiA 402). Any 16-bit value is carried; the codes of
/// reference 1.5 are named.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct EmcyCode(pub u16);

impl EmcyCode {
    /// 0x0000: error reset or no error (sent when an error is cleared).
    pub const ERROR_RESET: Self = Self(0x0000);
    /// 0x1000: generic error.
    pub const GENERIC: Self = Self(0x1000);
    /// 0x2310: continuous over-current.
    pub const CONTINUOUS_OVER_CURRENT: Self = Self(0x2310);
    /// 0x3210: DC-link over-voltage.
    pub const DC_LINK_OVER_VOLTAGE: Self = Self(0x3210);
    /// 0x4210: excess temperature of the device.
    pub const DEVICE_OVER_TEMPERATURE: Self = Self(0x4210);
    /// 0x5000: device hardware.
    pub const DEVICE_HARDWARE: Self = Self(0x5000);
    /// 0x6000: device software.
    pub const DEVICE_SOFTWARE: Self = Self(0x6000);
    /// 0x7300: sensor.
    pub const SENSOR: Self = Self(0x7300);
    /// 0x8110: CAN overrun (objects lost).
    pub const CAN_OVERRUN: Self = Self(0x8110);
    /// 0x8120: CAN in error passive mode.
    pub const CAN_ERROR_PASSIVE: Self = Self(0x8120);
    /// 0x8130: life guard or heartbeat error.
    pub const LIFE_GUARD_HEARTBEAT: Self = Self(0x8130);
    /// 0x8140: recovered from bus-off.
    pub const RECOVERED_FROM_BUS_OFF: Self = Self(0x8140);
    /// 0x8611: following error (CiA 402).
    pub const FOLLOWING_ERROR: Self = Self(0x8611);
    /// 0xFF00: manufacturer specific.
    pub const MANUFACTURER_SPECIFIC: Self = Self(0xFF00);

    /// Every named code.
    pub const NAMED: [Self; 14] = [
        Self::ERROR_RESET,
        Self::GENERIC,
        Self::CONTINUOUS_OVER_CURRENT,
        Self::DC_LINK_OVER_VOLTAGE,
        Self::DEVICE_OVER_TEMPERATURE,
        Self::DEVICE_HARDWARE,
        Self::DEVICE_SOFTWARE,
        Self::SENSOR,
        Self::CAN_OVERRUN,
        Self::CAN_ERROR_PASSIVE,
        Self::LIFE_GUARD_HEARTBEAT,
        Self::RECOVERED_FROM_BUS_OFF,
        Self::FOLLOWING_ERROR,
        Self::MANUFACTURER_SPECIFIC,
    ];

    /// The name of one of the codes of reference 1.5.
    pub const fn name(self) -> Option<&'static str> {
        Some(match self.0 {
            0x0000 => "error reset or no error",
            0x1000 => "generic error",
            0x2310 => "continuous over-current",
            0x3210 => "DC-link over-voltage",
            0x4210 => "device over-temperature",
            0x5000 => "device hardware",
            0x6000 => "device software",
            0x7300 => "sensor",
            0x8110 => "CAN overrun",
            0x8120 => "CAN error passive",
            0x8130 => "life guard or heartbeat error",
            0x8140 => "recovered from bus-off",
            0x8611 => "following error",
            0xFF00 => "manufacturer specific",
            _ => return None,
        })
    }

    /// The error class of the code's high byte (CiA 301 Table 21), for codes without a name.
    pub const fn class(self) -> &'static str {
        match self.0 >> 8 {
            0x00 => "error reset or no error",
            0x10 => "generic error",
            0x20..=0x2F => "current",
            0x30..=0x3F => "voltage",
            0x40..=0x4F => "temperature",
            0x50 => "device hardware",
            0x60..=0x6F => "device software",
            0x70 => "additional modules",
            0x80..=0x8F => "monitoring",
            0x90 => "external error",
            0xF0 => "additional functions",
            0xFF => "device specific",
            _ => "reserved",
        }
    }
}

impl fmt::Display for EmcyCode {
    /// `0x2310 (continuous over-current)`, or `0x2311 (current)` with the class for others.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name() {
            Some(name) => write!(f, "{:#06X} ({name})", self.0),
            None => write!(f, "{:#06X} ({})", self.0, self.class()),
        }
    }
}

/// The error register, object 0x1001 (CiA 301 §7.5.2.2): one bit per kind of error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ErrorRegister(pub u8);

impl ErrorRegister {
    /// Bit 0: generic error (set whenever any error is present).
    pub const GENERIC: u8 = 0x01;
    /// Bit 1: current.
    pub const CURRENT: u8 = 0x02;
    /// Bit 2: voltage.
    pub const VOLTAGE: u8 = 0x04;
    /// Bit 3: temperature.
    pub const TEMPERATURE: u8 = 0x08;
    /// Bit 4: communication error (overrun, error state).
    pub const COMMUNICATION: u8 = 0x10;
    /// Bit 5: device profile specific.
    pub const DEVICE_PROFILE: u8 = 0x20;
    /// Bit 7: manufacturer specific.
    pub const MANUFACTURER: u8 = 0x80;

    /// Whether every bit of `mask` is set.
    pub const fn has(self, mask: u8) -> bool {
        self.0 & mask == mask
    }
}

/// An emergency message (reference 1.5 "EMCY").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Emcy {
    /// Bytes 0–1: the error code.
    pub code: EmcyCode,
    /// Byte 2: the error register 0x1001 at the time.
    pub register: ErrorRegister,
    /// Bytes 3–7: manufacturer-specific error field.
    pub manufacturer: [u8; 5],
}

impl Emcy {
    const WHAT: &'static str = "EMCY";

    /// The 8 data bytes.
    pub fn to_bytes(&self) -> [u8; 8] {
        let [c0, c1] = self.code.0.to_le_bytes();
        let [m0, m1, m2, m3, m4] = self.manufacturer;
        [c0, c1, self.register.0, m0, m1, m2, m3, m4]
    }

    /// Decodes exactly 8 data bytes.
    pub fn from_bytes(data: &[u8]) -> Result<Self, DecodeError> {
        let [c0, c1, register, m0, m1, m2, m3, m4] = exact::<8>(data, Self::WHAT, "8")?;
        Ok(Self {
            code: EmcyCode(u16::from_le_bytes([c0, c1])),
            register: ErrorRegister(register),
            manufacturer: [m0, m1, m2, m3, m4],
        })
    }

    /// The frame on 0x080 + `node`.
    pub fn to_frame(&self, node: NodeId) -> CanFrame {
        frame(CobId::Emcy(node), &self.to_bytes())
    }

    /// Decodes a frame on 0x080 + node: the sending node and the message.
    pub fn from_frame(f: &CanFrame) -> Result<(NodeId, Self), DecodeError> {
        let Ok(CobId::Emcy(node)) = CobId::from_raw(f.id()) else {
            return Err(DecodeError::WrongCobId {
                what: Self::WHAT,
                id: f.id(),
            });
        };
        Ok((node, Self::from_bytes(f.data())?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn emcy_frames_are_byte_exact() {
        let node = NodeId::new(4).unwrap();
        let e = Emcy {
            code: EmcyCode::FOLLOWING_ERROR,
            register: ErrorRegister(ErrorRegister::GENERIC | ErrorRegister::DEVICE_PROFILE),
            manufacturer: [1, 2, 3, 4, 5],
        };
        let f = e.to_frame(node);
        assert_eq!(
            (f.id(), f.data()),
            (0x084, &[0x11, 0x86, 0x21, 1, 2, 3, 4, 5][..])
        );
        assert_eq!(Emcy::from_frame(&f), Ok((node, e)));
        assert!(e.register.has(ErrorRegister::GENERIC));
        assert!(!e.register.has(ErrorRegister::VOLTAGE));
    }

    #[test]
    fn every_named_code_and_unknown_ones() {
        let expected: [(u16, &str); 14] = [
            (0x0000, "error reset or no error"),
            (0x1000, "generic error"),
            (0x2310, "continuous over-current"),
            (0x3210, "DC-link over-voltage"),
            (0x4210, "device over-temperature"),
            (0x5000, "device hardware"),
            (0x6000, "device software"),
            (0x7300, "sensor"),
            (0x8110, "CAN overrun"),
            (0x8120, "CAN error passive"),
            (0x8130, "life guard or heartbeat error"),
            (0x8140, "recovered from bus-off"),
            (0x8611, "following error"),
            (0xFF00, "manufacturer specific"),
        ];
        for ((code, name), named) in expected.into_iter().zip(EmcyCode::NAMED) {
            assert_eq!(named, EmcyCode(code));
            assert_eq!(named.name(), Some(name));
            let e = Emcy {
                code: named,
                register: ErrorRegister(1),
                manufacturer: [0; 5],
            };
            assert_eq!(&e.to_bytes()[..2], &code.to_le_bytes());
        }
        let odd = Emcy::from_bytes(&[0x11, 0x23, 0, 0, 0, 0, 0, 0]).unwrap();
        assert_eq!(odd.code, EmcyCode(0x2311));
        assert_eq!(odd.code.name(), None);
        assert_eq!(odd.code.to_string(), "0x2311 (current)");
        assert_eq!(EmcyCode::SENSOR.to_string(), "0x7300 (sensor)".to_string());
    }

    #[test]
    fn short_and_misplaced_emcy_frames_are_refused() {
        let f = CanFrame::new(0x084, &[0, 0x10, 1]).unwrap();
        assert_eq!(
            Emcy::from_frame(&f).unwrap_err().to_string(),
            "EMCY: 3 data bytes, expected 8"
        );
        let f = CanFrame::new(0x080, &[0; 8]).unwrap();
        assert!(matches!(
            Emcy::from_frame(&f),
            Err(DecodeError::WrongCobId { id: 0x080, .. })
        ));
    }

    proptest! {
        #[test]
        fn emcy_round_trips(id in 1u8..=127, code in any::<u16>(), reg in any::<u8>(), m in any::<[u8; 5]>()) {
            let node = NodeId::new(id).unwrap();
            let e = Emcy { code: EmcyCode(code), register: ErrorRegister(reg), manufacturer: m };
            prop_assert_eq!(Emcy::from_frame(&e.to_frame(node)), Ok((node, e)));
        }
    }
}
