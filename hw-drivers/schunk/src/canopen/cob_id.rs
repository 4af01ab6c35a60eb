//! Node ids and COB-IDs: which function code and node an 11-bit identifier stands for, in the
//! CiA 301 pre-defined connection set (reference 1.5 "COB-IDs").

use std::fmt;

/// Why a number is not a CANopen node id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum NodeIdError {
    /// The number is 0 or above 127.
    #[error("CANopen node id {0} is out of range (1–127)")]
    OutOfRange(u8),
}

/// A CANopen node id, 1–127 (CiA 301 §7.3.2; reference 1.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(u8);

impl NodeId {
    /// Smallest node id.
    pub const MIN: u8 = 1;
    /// Largest node id.
    pub const MAX: u8 = 127;

    /// `id` if it is a valid node id (1–127).
    pub const fn new(id: u8) -> Result<Self, NodeIdError> {
        if id >= Self::MIN && id <= Self::MAX {
            Ok(Self(id))
        } else {
            Err(NodeIdError::OutOfRange(id))
        }
    }

    /// The id as a number.
    pub const fn get(self) -> u8 {
        self.0
    }
}

impl TryFrom<u8> for NodeId {
    type Error = NodeIdError;
    fn try_from(id: u8) -> Result<Self, Self::Error> {
        Self::new(id)
    }
}

impl fmt::Display for NodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// Which of the four default PDOs of a node (CiA 301 §7.3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PdoNumber {
    /// PDO 1 (TPDO 0x180, RPDO 0x200 + node).
    Pdo1,
    /// PDO 2 (TPDO 0x280, RPDO 0x300 + node).
    Pdo2,
    /// PDO 3 (TPDO 0x380, RPDO 0x400 + node).
    Pdo3,
    /// PDO 4 (TPDO 0x480, RPDO 0x500 + node).
    Pdo4,
}

impl PdoNumber {
    /// All four, in order.
    pub const ALL: [PdoNumber; 4] = [Self::Pdo1, Self::Pdo2, Self::Pdo3, Self::Pdo4];

    /// 1–4.
    pub const fn number(self) -> u8 {
        match self {
            Self::Pdo1 => 1,
            Self::Pdo2 => 2,
            Self::Pdo3 => 3,
            Self::Pdo4 => 4,
        }
    }

    /// Offset of this PDO's COB-ID base from the first PDO's (0x100 per PDO).
    const fn offset(self) -> u16 {
        (self.number() as u16 - 1) * 0x100
    }
}

/// Why an 11-bit identifier is not a CANopen COB-ID of the pre-defined connection set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum CobIdError {
    /// Above 0x7FF.
    #[error("CAN id {0:#x} is not an 11-bit identifier")]
    NotStandard(u16),
    #[error(
        "CAN id {0:#05X} is not a COB-ID of the CANopen pre-defined connection set (or names node 0)"
    )]
    /// Not NMT, SYNC, TIME, EMCY, PDO, SDO or heartbeat of a node 1–127.
    Unassigned(u16),
}

/// The meaning of an identifier in the pre-defined connection set (CiA 301 §7.3.5; reference
/// 1.5 "COB-IDs"). TPDO and SDO tx are sent by the node, RPDO and SDO rx received by it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CobId {
    /// 0x000: NMT commands.
    Nmt,
    /// 0x080: SYNC.
    Sync,
    /// 0x100: TIME stamp.
    Time,
    /// 0x080 + node: emergency.
    Emcy(NodeId),
    /// 0x180 / 0x280 / 0x380 / 0x480 + node: transmit PDO 1–4 (node → master).
    Tpdo(PdoNumber, NodeId),
    /// 0x200 / 0x300 / 0x400 / 0x500 + node: receive PDO 1–4 (master → node).
    Rpdo(PdoNumber, NodeId),
    /// 0x580 + node: SDO server → client (responses of the node's server).
    SdoTx(NodeId),
    /// 0x600 + node: SDO client → server (requests to the node's server).
    SdoRx(NodeId),
    /// 0x700 + node: heartbeat and boot-up.
    Heartbeat(NodeId),
}

impl CobId {
    /// The identifier.
    pub const fn raw(self) -> u16 {
        match self {
            Self::Nmt => 0x000,
            Self::Sync => 0x080,
            Self::Time => 0x100,
            Self::Emcy(n) => 0x080 + n.0 as u16,
            Self::Tpdo(p, n) => 0x180 + p.offset() + n.0 as u16,
            Self::Rpdo(p, n) => 0x200 + p.offset() + n.0 as u16,
            Self::SdoTx(n) => 0x580 + n.0 as u16,
            Self::SdoRx(n) => 0x600 + n.0 as u16,
            Self::Heartbeat(n) => 0x700 + n.0 as u16,
        }
    }

    /// Classifies an identifier: function code (bits 10–7) and node id (bits 6–0).
    pub fn from_raw(id: u16) -> Result<Self, CobIdError> {
        if id > crate::frame::MAX_STANDARD_ID {
            return Err(CobIdError::NotStandard(id));
        }
        match id {
            0x000 => return Ok(Self::Nmt),
            0x080 => return Ok(Self::Sync),
            0x100 => return Ok(Self::Time),
            _ => {}
        }
        let unassigned = CobIdError::Unassigned(id);
        let node = NodeId::new((id & 0x7F) as u8).map_err(|_| unassigned)?;
        Ok(match id >> 7 {
            0x1 => Self::Emcy(node),
            0x3 => Self::Tpdo(PdoNumber::Pdo1, node),
            0x4 => Self::Rpdo(PdoNumber::Pdo1, node),
            0x5 => Self::Tpdo(PdoNumber::Pdo2, node),
            0x6 => Self::Rpdo(PdoNumber::Pdo2, node),
            0x7 => Self::Tpdo(PdoNumber::Pdo3, node),
            0x8 => Self::Rpdo(PdoNumber::Pdo3, node),
            0x9 => Self::Tpdo(PdoNumber::Pdo4, node),
            0xA => Self::Rpdo(PdoNumber::Pdo4, node),
            0xB => Self::SdoTx(node),
            0xC => Self::SdoRx(node),
            0xE => Self::Heartbeat(node),
            _ => return Err(unassigned),
        })
    }

    /// The node the identifier belongs to (none for the broadcast objects NMT, SYNC, TIME).
    pub const fn node(self) -> Option<NodeId> {
        match self {
            Self::Nmt | Self::Sync | Self::Time => None,
            Self::Emcy(n)
            | Self::Tpdo(_, n)
            | Self::Rpdo(_, n)
            | Self::SdoTx(n)
            | Self::SdoRx(n)
            | Self::Heartbeat(n) => Some(n),
        }
    }
}

impl fmt::Display for CobId {
    /// `TPDO1 of node 5 (0x185)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let raw = self.raw();
        match self {
            Self::Nmt => write!(f, "NMT ({raw:#05X})"),
            Self::Sync => write!(f, "SYNC ({raw:#05X})"),
            Self::Time => write!(f, "TIME ({raw:#05X})"),
            Self::Emcy(n) => write!(f, "EMCY of node {n} ({raw:#05X})"),
            Self::Tpdo(p, n) => write!(f, "TPDO{} of node {n} ({raw:#05X})", p.number()),
            Self::Rpdo(p, n) => write!(f, "RPDO{} of node {n} ({raw:#05X})", p.number()),
            Self::SdoTx(n) => write!(f, "SDO response of node {n} ({raw:#05X})"),
            Self::SdoRx(n) => write!(f, "SDO request to node {n} ({raw:#05X})"),
            Self::Heartbeat(n) => write!(f, "heartbeat of node {n} ({raw:#05X})"),
        }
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
    fn node_ids_are_1_to_127() {
        assert_eq!(NodeId::new(0), Err(NodeIdError::OutOfRange(0)));
        assert_eq!(NodeId::new(128), Err(NodeIdError::OutOfRange(128)));
        assert_eq!(NodeId::new(1).unwrap().get(), 1);
        assert_eq!(NodeId::try_from(127).unwrap().get(), 127);
        assert_eq!(
            NodeId::new(0).unwrap_err().to_string(),
            "CANopen node id 0 is out of range (1–127)"
        );
    }

    #[test]
    fn the_reference_cob_ids() {
        let cases = [
            (CobId::Nmt, 0x000),
            (CobId::Sync, 0x080),
            (CobId::Time, 0x100),
            (CobId::Emcy(n(5)), 0x085),
            (CobId::Tpdo(PdoNumber::Pdo1, n(5)), 0x185),
            (CobId::Tpdo(PdoNumber::Pdo2, n(5)), 0x285),
            (CobId::Tpdo(PdoNumber::Pdo3, n(5)), 0x385),
            (CobId::Tpdo(PdoNumber::Pdo4, n(5)), 0x485),
            (CobId::Rpdo(PdoNumber::Pdo1, n(5)), 0x205),
            (CobId::Rpdo(PdoNumber::Pdo2, n(5)), 0x305),
            (CobId::Rpdo(PdoNumber::Pdo3, n(5)), 0x405),
            (CobId::Rpdo(PdoNumber::Pdo4, n(5)), 0x505),
            (CobId::SdoTx(n(5)), 0x585),
            (CobId::SdoRx(n(5)), 0x605),
            (CobId::Heartbeat(n(5)), 0x705),
            (CobId::Heartbeat(n(127)), 0x77F),
            (CobId::Emcy(n(1)), 0x081),
        ];
        for (cob, raw) in cases {
            assert_eq!(cob.raw(), raw, "{cob}");
            assert_eq!(CobId::from_raw(raw), Ok(cob), "{raw:#x}");
        }
        assert_eq!(CobId::Sync.node(), None);
        assert_eq!(CobId::SdoRx(n(9)).node(), Some(n(9)));
        assert_eq!(
            CobId::Tpdo(PdoNumber::Pdo1, n(5)).to_string(),
            "TPDO1 of node 5 (0x185)"
        );
    }

    #[test]
    fn ids_outside_the_connection_set_are_refused() {
        for raw in [
            0x001, 0x07F, 0x101, 0x17F, 0x180, 0x200, 0x580, 0x600, 0x680, 0x6FF, 0x700, 0x780,
            0x7E5, 0x7FF,
        ] {
            assert_eq!(
                CobId::from_raw(raw),
                Err(CobIdError::Unassigned(raw)),
                "{raw:#x}"
            );
        }
        assert_eq!(CobId::from_raw(0x800), Err(CobIdError::NotStandard(0x800)));
    }

    proptest! {
        #[test]
        fn classification_round_trips(raw in any::<u16>()) {
            if let Ok(cob) = CobId::from_raw(raw) {
                prop_assert_eq!(cob.raw(), raw);
            }
        }

        #[test]
        fn every_node_cob_id_round_trips(id in 1u8..=127, kind in 0usize..12) {
            let node = n(id);
            let cob = match kind {
                0 => CobId::Emcy(node),
                1..=4 => CobId::Tpdo(PdoNumber::ALL[kind - 1], node),
                5..=8 => CobId::Rpdo(PdoNumber::ALL[kind - 5], node),
                9 => CobId::SdoTx(node),
                10 => CobId::SdoRx(node),
                _ => CobId::Heartbeat(node),
            };
            prop_assert_eq!(CobId::from_raw(cob.raw()), Ok(cob));
            prop_assert_eq!(cob.node(), Some(node));
        }
    }
}
