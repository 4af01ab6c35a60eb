//! The PDOs of the Schunk DCF mapping (reference 1.4): RPDO1 = controlword 0x6040 (u16) +
//! interpolation set-point 0x60C1:01 (i32); TPDO1 = statusword 0x6041 (u16) + torque actual 0x6077
//! (i16) + position actual 0x6064 (i32); TPDO2 = velocity demand 0x606B (i32) + velocity actual
//! 0x606C (i32). Little-endian, in mapping order; a PDO of another length is refused.

use super::cia402::{Controlword, Statusword};
use super::{CobId, DecodeError, NodeId, PdoNumber, exact, frame};
use crate::frame::CanFrame;

/// A PDO with a fixed mapping: its COB-ID and its byte layout.
pub trait MappedPdo: Sized {
    /// What the PDO is called in messages.
    const NAME: &'static str;
    /// Number of data bytes.
    const LEN: usize;
    /// The PDO's COB-ID for `node`.
    fn cob_id(node: NodeId) -> CobId;
    /// The data bytes.
    fn to_bytes(&self) -> Vec<u8>;
    /// Decodes exactly [`Self::LEN`] data bytes.
    fn from_bytes(data: &[u8]) -> Result<Self, DecodeError>;

    /// The frame for `node`.
    fn to_frame(&self, node: NodeId) -> CanFrame {
        frame(Self::cob_id(node), &self.to_bytes())
    }

    /// Decodes a frame on this PDO's COB-ID: the node and the values.
    fn from_frame(f: &CanFrame) -> Result<(NodeId, Self), DecodeError> {
        let node = CobId::from_raw(f.id())
            .ok()
            .and_then(CobId::node)
            .filter(|&n| Self::cob_id(n).raw() == f.id())
            .ok_or(DecodeError::WrongCobId {
                what: Self::NAME,
                id: f.id(),
            })?;
        Ok((node, Self::from_bytes(f.data())?))
    }
}

/// RPDO1 (master → drive, 0x200 + node, 6 bytes): controlword and interpolated position
/// set-point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rpdo1 {
    /// 0x6040.
    pub controlword: Controlword,
    /// 0x60C1:01, in device units (millidegree with the ros_canopen conversion).
    pub ip_setpoint: i32,
}

impl MappedPdo for Rpdo1 {
    const NAME: &'static str = "RPDO1 (controlword, ip set-point)";
    const LEN: usize = 6;

    fn cob_id(node: NodeId) -> CobId {
        CobId::Rpdo(PdoNumber::Pdo1, node)
    }

    fn to_bytes(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(Self::LEN);
        v.extend_from_slice(&self.controlword.0.to_le_bytes());
        v.extend_from_slice(&self.ip_setpoint.to_le_bytes());
        v
    }

    fn from_bytes(data: &[u8]) -> Result<Self, DecodeError> {
        let [c0, c1, p0, p1, p2, p3] = exact::<6>(data, Self::NAME, "6")?;
        Ok(Self {
            controlword: Controlword(u16::from_le_bytes([c0, c1])),
            ip_setpoint: i32::from_le_bytes([p0, p1, p2, p3]),
        })
    }
}

/// TPDO1 (drive → master, 0x180 + node, 8 bytes): statusword, torque and position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Tpdo1 {
    /// 0x6041.
    pub statusword: Statusword,
    /// 0x6077, per mille of rated torque.
    pub torque: i16,
    /// 0x6064, in device units.
    pub position: i32,
}

impl MappedPdo for Tpdo1 {
    const NAME: &'static str = "TPDO1 (statusword, torque, position)";
    const LEN: usize = 8;

    fn cob_id(node: NodeId) -> CobId {
        CobId::Tpdo(PdoNumber::Pdo1, node)
    }

    fn to_bytes(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(Self::LEN);
        v.extend_from_slice(&self.statusword.0.to_le_bytes());
        v.extend_from_slice(&self.torque.to_le_bytes());
        v.extend_from_slice(&self.position.to_le_bytes());
        v
    }

    fn from_bytes(data: &[u8]) -> Result<Self, DecodeError> {
        let [s0, s1, t0, t1, p0, p1, p2, p3] = exact::<8>(data, Self::NAME, "8")?;
        Ok(Self {
            statusword: Statusword(u16::from_le_bytes([s0, s1])),
            torque: i16::from_le_bytes([t0, t1]),
            position: i32::from_le_bytes([p0, p1, p2, p3]),
        })
    }
}

/// TPDO2 (drive → master, 0x280 + node, 8 bytes): velocity demand and actual velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Tpdo2 {
    /// 0x606B, in device units.
    pub velocity_demand: i32,
    /// 0x606C, in device units.
    pub velocity_actual: i32,
}

impl MappedPdo for Tpdo2 {
    const NAME: &'static str = "TPDO2 (velocity demand, velocity actual)";
    const LEN: usize = 8;

    fn cob_id(node: NodeId) -> CobId {
        CobId::Tpdo(PdoNumber::Pdo2, node)
    }

    fn to_bytes(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(Self::LEN);
        v.extend_from_slice(&self.velocity_demand.to_le_bytes());
        v.extend_from_slice(&self.velocity_actual.to_le_bytes());
        v
    }

    fn from_bytes(data: &[u8]) -> Result<Self, DecodeError> {
        let [d0, d1, d2, d3, a0, a1, a2, a3] = exact::<8>(data, Self::NAME, "8")?;
        Ok(Self {
            velocity_demand: i32::from_le_bytes([d0, d1, d2, d3]),
            velocity_actual: i32::from_le_bytes([a0, a1, a2, a3]),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn n(id: u8) -> NodeId {
        NodeId::new(id).unwrap()
    }

    #[test]
    fn pdo_frames_are_byte_exact() {
        let r = Rpdo1 {
            controlword: Controlword(0x001F),
            ip_setpoint: -2,
        };
        let f = r.to_frame(n(3));
        assert_eq!(
            (f.id(), f.data()),
            (0x203, &[0x1F, 0x00, 0xFE, 0xFF, 0xFF, 0xFF][..])
        );
        assert_eq!(Rpdo1::from_frame(&f), Ok((n(3), r)));

        let t = Tpdo1 {
            statusword: Statusword(0x1637),
            torque: -100,
            position: 90_000,
        };
        let f = t.to_frame(n(3));
        assert_eq!(
            (f.id(), f.data()),
            (0x183, &[0x37, 0x16, 0x9C, 0xFF, 0x90, 0x5F, 0x01, 0x00][..])
        );
        assert_eq!(Tpdo1::from_frame(&f), Ok((n(3), t)));

        let t = Tpdo2 {
            velocity_demand: 1000,
            velocity_actual: -1,
        };
        let f = t.to_frame(n(3));
        assert_eq!(
            (f.id(), f.data()),
            (0x283, &[0xE8, 0x03, 0x00, 0x00, 0xFF, 0xFF, 0xFF, 0xFF][..])
        );
        assert_eq!(Tpdo2::from_frame(&f), Ok((n(3), t)));
    }

    #[test]
    fn wrong_lengths_and_cob_ids_are_refused() {
        let f = CanFrame::new(0x203, &[0x1F, 0, 0, 0, 0]).unwrap();
        assert_eq!(
            Rpdo1::from_frame(&f).unwrap_err().to_string(),
            "RPDO1 (controlword, ip set-point): 5 data bytes, expected 6"
        );
        let f = CanFrame::new(0x183, &[0; 7]).unwrap();
        assert!(matches!(
            Tpdo1::from_frame(&f),
            Err(DecodeError::Length { len: 7, .. })
        ));
        let f = CanFrame::new(0x283, &[0; 6]).unwrap();
        assert!(Tpdo2::from_frame(&f).is_err());
        // TPDO1 bytes on TPDO2's COB-ID, and an RPDO1 on RPDO2's.
        let f = CanFrame::new(0x283, &[0; 8]).unwrap();
        assert!(matches!(
            Tpdo1::from_frame(&f),
            Err(DecodeError::WrongCobId { id: 0x283, .. })
        ));
        let f = CanFrame::new(0x303, &[0; 6]).unwrap();
        assert!(Rpdo1::from_frame(&f).is_err());
        let f = CanFrame::new(0x200, &[0; 6]).unwrap();
        assert!(Rpdo1::from_frame(&f).is_err());
    }

    proptest! {
        #[test]
        fn pdos_round_trip(id in 1u8..=127, a in any::<u16>(), b in any::<i16>(), c in any::<i32>(), d in any::<i32>()) {
            let node = n(id);
            let r = Rpdo1 { controlword: Controlword(a), ip_setpoint: c };
            prop_assert_eq!(Rpdo1::from_frame(&r.to_frame(node)), Ok((node, r)));
            let t = Tpdo1 { statusword: Statusword(a), torque: b, position: c };
            prop_assert_eq!(Tpdo1::from_frame(&t.to_frame(node)), Ok((node, t)));
            let t = Tpdo2 { velocity_demand: c, velocity_actual: d };
            prop_assert_eq!(Tpdo2::from_frame(&t.to_frame(node)), Ok((node, t)));
        }
    }
}
