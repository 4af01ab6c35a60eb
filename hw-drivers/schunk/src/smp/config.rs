//! GET_CONFIG / SET_CONFIG sub-parameters and module info (hardware reference 1.2.8).

use std::fmt;

use super::error::{DecodeError, EncodeError};
use super::wire::Reader;

macro_rules! config_params {
    ($($(#[$m:meta])* $name:ident = $val:literal,)*) => {
        /// A configuration sub-parameter (1.2.8). Sub-parameters not in the table are kept
        /// as [`ConfigParam::Other`].
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum ConfigParam {
            $( $(#[$m])* $name, )*
            /// A sub-parameter not in 1.2.8 (never one of the above).
            Other(u8),
        }

        impl ConfigParam {
            /// The sub-parameter byte.
            pub fn sub(self) -> u8 {
                match self {
                    $( ConfigParam::$name => $val, )*
                    ConfigParam::Other(sub) => sub,
                }
            }

            /// The parameter of a sub-parameter byte.
            pub fn from_sub(sub: u8) -> Self {
                match sub {
                    $( $val => ConfigParam::$name, )*
                    other => ConfigParam::Other(other),
                }
            }
        }
    };
}

config_params! {
    /// 0x01 module id, u8.
    ModuleId = 0x01,
    /// 0x02 group id, u8.
    GroupId = 0x02,
    /// 0x03 serial baud rate (1200…38400), u16.
    SerialBaudrate = 0x03,
    /// 0x04 CAN bit rate in kbit/s (50…1000), u16.
    CanBaudrate = 0x04,
    /// 0x05 communication mode, u8.
    CommunicationMode = 0x05,
    /// 0x06 unit system, u8 (1.2.4).
    UnitSystem = 0x06,
    /// 0x07 upper soft limit, f32 (applies at once, not stored).
    SoftHigh = 0x07,
    /// 0x08 lower soft limit, f32 (applies at once, not stored).
    SoftLow = 0x08,
    /// 0x09 maximum velocity, f32.
    MaxVelocity = 0x09,
    /// 0x0A maximum acceleration, f32.
    MaxAcceleration = 0x0A,
    /// 0x0B maximum current, f32.
    MaxCurrent = 0x0B,
    /// 0x0C nominal current, f32.
    NomCurrent = 0x0C,
    /// 0x0D maximum jerk, f32.
    MaxJerk = 0x0D,
    /// 0x0E phase A offset, u16.
    OffsetPhaseA = 0x0E,
    /// 0x0F phase B offset, u16.
    OffsetPhaseB = 0x0F,
    /// 0x13 data CRC, u16.
    DataCrc = 0x13,
    /// 0x14 reference offset, f32.
    ReferenceOffset = 0x14,
    /// 0x15 serial number, u32.
    SerialNumber = 0x15,
    /// 0x16 order number, u32.
    OrderNumber = 0x16,
    /// 0x18 gear ratio, f32.
    GearRatio = 0x18,
    /// 0xFE the whole EEPROM, opaque bytes.
    Eeprom = 0xFE,
}

impl ConfigParam {
    /// Value bytes of the parameter's type, `None` for the variable-size EEPROM dump and
    /// unknown sub-parameters.
    pub fn value_len(self) -> Option<usize> {
        use ConfigParam::*;
        match self {
            ModuleId | GroupId | CommunicationMode | UnitSystem => Some(1),
            SerialBaudrate | CanBaudrate | OffsetPhaseA | OffsetPhaseB | DataCrc => Some(2),
            SoftHigh | SoftLow | MaxVelocity | MaxAcceleration | MaxCurrent | NomCurrent
            | MaxJerk | ReferenceOffset | SerialNumber | OrderNumber | GearRatio => Some(4),
            Eeprom | Other(_) => None,
        }
    }

    /// Whether `sub` is in the table of 1.2.8.
    pub fn is_known(sub: u8) -> bool {
        !matches!(ConfigParam::from_sub(sub), ConfigParam::Other(_))
    }
}

/// The unit system, config 0x06 (1.2.4). The integer systems (6–9) put integers where the
/// float systems put f32; this codec encodes f32 only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UnitSystem {
    /// 0: mm.
    Millimetre,
    /// 1: m.
    Metre,
    /// 2: inch.
    Inch,
    /// 3: rad.
    Radian,
    /// 4: degree.
    Degree,
    /// 5: internal units.
    Internal,
    /// 6: µm (integer).
    Micrometre,
    /// 7: µdegree (integer).
    Microdegree,
    /// 8: µinch (integer).
    Microinch,
    /// 9: millidegree (integer).
    Millidegree,
    /// A value not in 1.2.4 (never 0–9).
    Other(u8),
}

impl UnitSystem {
    const ALL: [UnitSystem; 10] = [
        UnitSystem::Millimetre,
        UnitSystem::Metre,
        UnitSystem::Inch,
        UnitSystem::Radian,
        UnitSystem::Degree,
        UnitSystem::Internal,
        UnitSystem::Micrometre,
        UnitSystem::Microdegree,
        UnitSystem::Microinch,
        UnitSystem::Millidegree,
    ];

    /// The unit system of a config byte.
    pub fn from_u8(v: u8) -> Self {
        Self::ALL
            .get(usize::from(v))
            .copied()
            .unwrap_or(UnitSystem::Other(v))
    }

    /// The config byte.
    pub fn to_u8(self) -> u8 {
        match self {
            UnitSystem::Other(v) => v,
            known => Self::ALL.iter().position(|u| *u == known).unwrap_or(0) as u8,
        }
    }

    /// Whether positions etc. are integers rather than f32 in this system (6–9).
    pub fn is_integer(self) -> bool {
        matches!(self.to_u8(), 6..=9)
    }
}

/// The communication mode, config 0x05 (1.2.8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CommunicationMode {
    /// 0: automatic.
    Auto,
    /// 1: serial.
    Serial,
    /// 2: CAN.
    Can,
    /// 3: Profibus DPV0.
    ProfibusDpv0,
    /// 4: serial, silent.
    SerialSilent,
    /// A value not in 1.2.8 (never 0–4).
    Other(u8),
}

impl CommunicationMode {
    const ALL: [CommunicationMode; 5] = [
        CommunicationMode::Auto,
        CommunicationMode::Serial,
        CommunicationMode::Can,
        CommunicationMode::ProfibusDpv0,
        CommunicationMode::SerialSilent,
    ];

    /// The mode of a config byte.
    pub fn from_u8(v: u8) -> Self {
        Self::ALL
            .get(usize::from(v))
            .copied()
            .unwrap_or(CommunicationMode::Other(v))
    }

    /// The config byte.
    pub fn to_u8(self) -> u8 {
        match self {
            CommunicationMode::Other(v) => v,
            known => Self::ALL.iter().position(|m| *m == known).unwrap_or(0) as u8,
        }
    }
}

/// A sub-parameter with its value: SET_CONFIG's parameters and GET_CONFIG's reply
/// (`[sub, value]`, 1.2.8). Floats are in the module's unit system.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigValue {
    /// 0x01.
    ModuleId(u8),
    /// 0x02.
    GroupId(u8),
    /// 0x03, baud.
    SerialBaudrate(u16),
    /// 0x04, kbit/s.
    CanBaudrate(u16),
    /// 0x05.
    CommunicationMode(CommunicationMode),
    /// 0x06.
    UnitSystem(UnitSystem),
    /// 0x07.
    SoftHigh(f32),
    /// 0x08.
    SoftLow(f32),
    /// 0x09.
    MaxVelocity(f32),
    /// 0x0A.
    MaxAcceleration(f32),
    /// 0x0B, A.
    MaxCurrent(f32),
    /// 0x0C, A.
    NomCurrent(f32),
    /// 0x0D.
    MaxJerk(f32),
    /// 0x0E.
    OffsetPhaseA(u16),
    /// 0x0F.
    OffsetPhaseB(u16),
    /// 0x13.
    DataCrc(u16),
    /// 0x14.
    ReferenceOffset(f32),
    /// 0x15.
    SerialNumber(u32),
    /// 0x16.
    OrderNumber(u32),
    /// 0x18.
    GearRatio(f32),
    /// 0xFE: the EEPROM contents, opaque.
    Eeprom(Vec<u8>),
    /// A sub-parameter not in 1.2.8 with its raw value bytes.
    Other {
        /// The sub-parameter (never one of 1.2.8).
        sub: u8,
        /// The value bytes as sent.
        bytes: Vec<u8>,
    },
}

impl ConfigValue {
    /// The sub-parameter this value is for.
    pub fn param(&self) -> ConfigParam {
        use ConfigValue as V;
        match self {
            V::ModuleId(_) => ConfigParam::ModuleId,
            V::GroupId(_) => ConfigParam::GroupId,
            V::SerialBaudrate(_) => ConfigParam::SerialBaudrate,
            V::CanBaudrate(_) => ConfigParam::CanBaudrate,
            V::CommunicationMode(_) => ConfigParam::CommunicationMode,
            V::UnitSystem(_) => ConfigParam::UnitSystem,
            V::SoftHigh(_) => ConfigParam::SoftHigh,
            V::SoftLow(_) => ConfigParam::SoftLow,
            V::MaxVelocity(_) => ConfigParam::MaxVelocity,
            V::MaxAcceleration(_) => ConfigParam::MaxAcceleration,
            V::MaxCurrent(_) => ConfigParam::MaxCurrent,
            V::NomCurrent(_) => ConfigParam::NomCurrent,
            V::MaxJerk(_) => ConfigParam::MaxJerk,
            V::OffsetPhaseA(_) => ConfigParam::OffsetPhaseA,
            V::OffsetPhaseB(_) => ConfigParam::OffsetPhaseB,
            V::DataCrc(_) => ConfigParam::DataCrc,
            V::ReferenceOffset(_) => ConfigParam::ReferenceOffset,
            V::SerialNumber(_) => ConfigParam::SerialNumber,
            V::OrderNumber(_) => ConfigParam::OrderNumber,
            V::GearRatio(_) => ConfigParam::GearRatio,
            V::Eeprom(_) => ConfigParam::Eeprom,
            V::Other { sub, .. } => ConfigParam::Other(*sub),
        }
    }

    /// `[sub, value…]`, little-endian (1.2.4).
    pub(crate) fn write(&self, out: &mut Vec<u8>, command: u8) -> Result<(), EncodeError> {
        use ConfigValue as V;
        out.push(self.param().sub());
        match self {
            V::ModuleId(v) | V::GroupId(v) => out.push(*v),
            V::CommunicationMode(m) => out.push(m.to_u8()),
            V::UnitSystem(u) => out.push(u.to_u8()),
            V::SerialBaudrate(v)
            | V::CanBaudrate(v)
            | V::OffsetPhaseA(v)
            | V::OffsetPhaseB(v)
            | V::DataCrc(v) => out.extend_from_slice(&v.to_le_bytes()),
            V::SoftHigh(v)
            | V::SoftLow(v)
            | V::MaxVelocity(v)
            | V::MaxAcceleration(v)
            | V::MaxCurrent(v)
            | V::NomCurrent(v)
            | V::MaxJerk(v)
            | V::ReferenceOffset(v)
            | V::GearRatio(v) => out.extend_from_slice(&v.to_le_bytes()),
            V::SerialNumber(v) | V::OrderNumber(v) => out.extend_from_slice(&v.to_le_bytes()),
            V::Eeprom(bytes) => out.extend_from_slice(bytes),
            V::Other { sub, bytes } => {
                if ConfigParam::is_known(*sub) {
                    return Err(EncodeError::Inconsistent {
                        command,
                        reason: "ConfigValue::Other with a sub-parameter of the table (use its variant)",
                    });
                }
                out.extend_from_slice(bytes);
            }
        }
        Ok(())
    }

    /// Decodes `[sub, value…]`; `command` is for the error when there is no sub byte.
    pub(crate) fn read(params: &[u8], command: u8) -> Result<Self, DecodeError> {
        use ConfigValue as V;
        let Some((&sub, value)) = params.split_first() else {
            return Err(DecodeError::Parameters {
                command,
                got: 0,
                expected: "a sub-parameter byte and a value",
            });
        };
        let param = ConfigParam::from_sub(sub);
        if let Some(expected) = param.value_len()
            && value.len() != expected
        {
            return Err(DecodeError::ConfigValue {
                sub,
                got: value.len(),
                expected,
            });
        }
        let mut r = Reader::new(value);
        let wrong = DecodeError::ConfigValue {
            sub,
            got: value.len(),
            expected: param.value_len().unwrap_or(value.len()),
        };
        let v = match param {
            ConfigParam::ModuleId => r.u8().map(V::ModuleId),
            ConfigParam::GroupId => r.u8().map(V::GroupId),
            ConfigParam::SerialBaudrate => r.u16().map(V::SerialBaudrate),
            ConfigParam::CanBaudrate => r.u16().map(V::CanBaudrate),
            ConfigParam::CommunicationMode => r
                .u8()
                .map(|b| V::CommunicationMode(CommunicationMode::from_u8(b))),
            ConfigParam::UnitSystem => r.u8().map(|b| V::UnitSystem(UnitSystem::from_u8(b))),
            ConfigParam::SoftHigh => r.f32().map(V::SoftHigh),
            ConfigParam::SoftLow => r.f32().map(V::SoftLow),
            ConfigParam::MaxVelocity => r.f32().map(V::MaxVelocity),
            ConfigParam::MaxAcceleration => r.f32().map(V::MaxAcceleration),
            ConfigParam::MaxCurrent => r.f32().map(V::MaxCurrent),
            ConfigParam::NomCurrent => r.f32().map(V::NomCurrent),
            ConfigParam::MaxJerk => r.f32().map(V::MaxJerk),
            ConfigParam::OffsetPhaseA => r.u16().map(V::OffsetPhaseA),
            ConfigParam::OffsetPhaseB => r.u16().map(V::OffsetPhaseB),
            ConfigParam::DataCrc => r.u16().map(V::DataCrc),
            ConfigParam::ReferenceOffset => r.f32().map(V::ReferenceOffset),
            ConfigParam::SerialNumber => r.u32().map(V::SerialNumber),
            ConfigParam::OrderNumber => r.u32().map(V::OrderNumber),
            ConfigParam::GearRatio => r.f32().map(V::GearRatio),
            ConfigParam::Eeprom => Some(V::Eeprom(r.rest().to_vec())),
            ConfigParam::Other(sub) => Some(V::Other {
                sub,
                bytes: r.rest().to_vec(),
            }),
        };
        v.ok_or(wrong)
    }
}

/// Parameter bytes of the module info that GET_CONFIG without sub-parameter returns.
pub const MODULE_INFO_LEN: usize = 44;

/// What GET_CONFIG without sub-parameter returns (1.2.8): 44 bytes, D-Len 45.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct ModuleInfo {
    /// Module type, ASCII padded with NULs (`"PR-70\0\0\0"`).
    pub module_type: [u8; 8],
    /// Order number.
    pub order_number: u32,
    /// Firmware version ×100 (121 = 1.21).
    pub firmware_version: u16,
    /// Protocol version.
    pub protocol_version: u16,
    /// Hardware version ×100.
    pub hardware_version: u16,
    /// Firmware build date, ASCII (`"11:22:27  Jul  3 2008"`).
    pub firmware_date: [u8; 21],
    /// Five undocumented trailing bytes, kept as received.
    pub reserved: [u8; 5],
}

impl ModuleInfo {
    /// The module type as text, without trailing NULs and spaces.
    pub fn module_type_str(&self) -> String {
        text(&self.module_type)
    }

    /// The firmware date as text, without trailing NULs and spaces.
    pub fn firmware_date_str(&self) -> String {
        text(&self.firmware_date)
    }

    pub(crate) fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.module_type);
        out.extend_from_slice(&self.order_number.to_le_bytes());
        out.extend_from_slice(&self.firmware_version.to_le_bytes());
        out.extend_from_slice(&self.protocol_version.to_le_bytes());
        out.extend_from_slice(&self.hardware_version.to_le_bytes());
        out.extend_from_slice(&self.firmware_date);
        out.extend_from_slice(&self.reserved);
    }

    /// Decodes exactly [`MODULE_INFO_LEN`] bytes.
    pub(crate) fn read(params: &[u8]) -> Option<Self> {
        if params.len() != MODULE_INFO_LEN {
            return None;
        }
        let mut r = Reader::new(params);
        Some(Self {
            module_type: r.array()?,
            order_number: r.u32()?,
            firmware_version: r.u16()?,
            protocol_version: r.u16()?,
            hardware_version: r.u16()?,
            firmware_date: r.array()?,
            reserved: r.array()?,
        })
    }
}

fn text(bytes: &[u8]) -> String {
    let s = String::from_utf8_lossy(bytes);
    s.trim_end_matches(['\0', ' ']).to_string()
}

impl fmt::Debug for ModuleInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ModuleInfo")
            .field("module_type", &self.module_type_str())
            .field("order_number", &self.order_number)
            .field("firmware_version", &self.firmware_version)
            .field("protocol_version", &self.protocol_version)
            .field("hardware_version", &self.hardware_version)
            .field("firmware_date", &self.firmware_date_str())
            .field("reserved", &format_args!("{:02X?}", self.reserved))
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_and_enums_round_trip_every_byte() {
        for b in 0..=255u8 {
            assert_eq!(ConfigParam::from_sub(b).sub(), b);
            assert_eq!(UnitSystem::from_u8(b).to_u8(), b);
            assert_eq!(CommunicationMode::from_u8(b).to_u8(), b);
        }
        assert_eq!(ConfigParam::from_sub(0x18), ConfigParam::GearRatio);
        assert_eq!(ConfigParam::from_sub(0x17), ConfigParam::Other(0x17));
        assert_eq!(UnitSystem::from_u8(0), UnitSystem::Millimetre);
        assert_eq!(UnitSystem::from_u8(4), UnitSystem::Degree);
        assert!(UnitSystem::Millidegree.is_integer() && !UnitSystem::Radian.is_integer());
        assert_eq!(CommunicationMode::from_u8(2), CommunicationMode::Can);
    }

    #[test]
    fn values_have_the_sizes_of_their_types() {
        let mut out = Vec::new();
        ConfigValue::SoftHigh(69.0).write(&mut out, 0x81).unwrap();
        assert_eq!(out, [0x07, 0x00, 0x00, 0x8A, 0x42]);
        assert_eq!(
            ConfigValue::read(&out, 0x81),
            Ok(ConfigValue::SoftHigh(69.0))
        );
        assert_eq!(
            ConfigValue::read(&[0x04, 0xF4, 0x01], 0x80),
            Ok(ConfigValue::CanBaudrate(500))
        );
        assert_eq!(
            ConfigValue::read(&[0x07, 0x00, 0x00], 0x80),
            Err(DecodeError::ConfigValue {
                sub: 7,
                got: 2,
                expected: 4
            })
        );
        assert!(matches!(
            ConfigValue::read(&[], 0x81),
            Err(DecodeError::Parameters { command: 0x81, .. })
        ));
        assert_eq!(
            ConfigValue::read(&[0x30, 1, 2, 3], 0x80),
            Ok(ConfigValue::Other {
                sub: 0x30,
                bytes: vec![1, 2, 3]
            })
        );
        let bad = ConfigValue::Other {
            sub: 0x01,
            bytes: vec![1],
        };
        assert!(bad.write(&mut Vec::new(), 0x81).is_err());
    }
}
