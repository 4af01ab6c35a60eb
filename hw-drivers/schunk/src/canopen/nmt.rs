//! NMT node control `[cs, node]` on COB-ID 0x000 and the SYNC object on 0x080 (CiA 301 §7.2.8.3.1,
//! §7.2.5; reference 1.5 "NMT").

use super::{CobId, DecodeError, NodeId, exact, frame};
use crate::frame::CanFrame;

/// An NMT command specifier (reference 1.5 "NMT").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NmtCommand {
    /// 0x01: start remote node (→ operational).
    Start,
    /// 0x02: stop remote node (→ stopped).
    Stop,
    /// 0x80: enter pre-operational.
    EnterPreOperational,
    /// 0x81: reset node (application and communication).
    ResetNode,
    /// 0x82: reset communication.
    ResetCommunication,
}

impl NmtCommand {
    /// Every command.
    pub const ALL: [NmtCommand; 5] = [
        Self::Start,
        Self::Stop,
        Self::EnterPreOperational,
        Self::ResetNode,
        Self::ResetCommunication,
    ];

    /// The command specifier byte.
    pub const fn cs(self) -> u8 {
        match self {
            Self::Start => 0x01,
            Self::Stop => 0x02,
            Self::EnterPreOperational => 0x80,
            Self::ResetNode => 0x81,
            Self::ResetCommunication => 0x82,
        }
    }

    /// The command with specifier `cs`, if there is one.
    pub const fn from_cs(cs: u8) -> Option<Self> {
        Some(match cs {
            0x01 => Self::Start,
            0x02 => Self::Stop,
            0x80 => Self::EnterPreOperational,
            0x81 => Self::ResetNode,
            0x82 => Self::ResetCommunication,
            _ => return None,
        })
    }
}

/// Whom an NMT command is for: node 0 in the frame means every node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NmtTarget {
    /// Every node (node byte 0).
    All,
    /// One node.
    Node(NodeId),
}

impl NmtTarget {
    /// The node byte of the frame.
    pub const fn byte(self) -> u8 {
        match self {
            Self::All => 0,
            Self::Node(n) => n.get(),
        }
    }

    /// Whether a node with id `node` must obey a command for this target.
    pub fn includes(self, node: NodeId) -> bool {
        match self {
            Self::All => true,
            Self::Node(n) => n == node,
        }
    }
}

/// An NMT command frame: `0x000 [cs, node]` (reference 1.5 "NMT").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NmtFrame {
    /// Byte 0: what to do.
    pub command: NmtCommand,
    /// Byte 1: who is to do it.
    pub target: NmtTarget,
}

impl NmtFrame {
    const WHAT: &'static str = "NMT command";

    /// The frame on COB-ID 0x000.
    pub fn to_frame(&self) -> CanFrame {
        frame(CobId::Nmt, &[self.command.cs(), self.target.byte()])
    }

    /// Decodes a frame on COB-ID 0x000 with 2 data bytes.
    pub fn from_frame(f: &CanFrame) -> Result<Self, DecodeError> {
        if f.id() != CobId::Nmt.raw() {
            return Err(DecodeError::WrongCobId {
                what: Self::WHAT,
                id: f.id(),
            });
        }
        let [cs, node] = exact::<2>(f.data(), Self::WHAT, "2")?;
        let command = NmtCommand::from_cs(cs).ok_or(DecodeError::UnknownValue {
            what: "NMT command specifier",
            value: cs.into(),
        })?;
        let target = match node {
            0 => NmtTarget::All,
            n => NmtTarget::Node(NodeId::new(n)?),
        };
        Ok(Self { command, target })
    }
}

/// The SYNC object on COB-ID 0x080: no data, or a 1-byte counter (CiA 301 §7.2.5; counter values
/// are 1–240 there, but any byte is carried as it is).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Sync {
    /// The counter byte, if the SYNC carries one.
    pub counter: Option<u8>,
}

impl Sync {
    const WHAT: &'static str = "SYNC";

    /// The frame on COB-ID 0x080 (DLC 0, or 1 with the counter).
    pub fn to_frame(&self) -> CanFrame {
        match self.counter {
            None => frame(CobId::Sync, &[]),
            Some(c) => frame(CobId::Sync, &[c]),
        }
    }

    /// Decodes a frame on COB-ID 0x080 with 0 or 1 data bytes.
    pub fn from_frame(f: &CanFrame) -> Result<Self, DecodeError> {
        if f.id() != CobId::Sync.raw() {
            return Err(DecodeError::WrongCobId {
                what: Self::WHAT,
                id: f.id(),
            });
        }
        match f.data() {
            [] => Ok(Self { counter: None }),
            [c] => Ok(Self { counter: Some(*c) }),
            d => Err(DecodeError::Length {
                what: Self::WHAT,
                len: d.len(),
                expected: "0 or 1",
            }),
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
    fn nmt_frames_are_byte_exact() {
        let cases = [
            (NmtCommand::Start, 0x01),
            (NmtCommand::Stop, 0x02),
            (NmtCommand::EnterPreOperational, 0x80),
            (NmtCommand::ResetNode, 0x81),
            (NmtCommand::ResetCommunication, 0x82),
        ];
        for (command, cs) in cases {
            let m = NmtFrame {
                command,
                target: NmtTarget::Node(n(3)),
            };
            let f = m.to_frame();
            assert_eq!((f.id(), f.data()), (0x000, &[cs, 3][..]));
            assert_eq!(NmtFrame::from_frame(&f), Ok(m));
            let all = NmtFrame {
                command,
                target: NmtTarget::All,
            };
            assert_eq!(all.to_frame().data(), &[cs, 0]);
            assert_eq!(NmtFrame::from_frame(&all.to_frame()), Ok(all));
        }
        assert!(NmtTarget::All.includes(n(9)));
        assert!(!NmtTarget::Node(n(3)).includes(n(9)));
    }

    #[test]
    fn bad_nmt_frames_are_refused_with_the_reason() {
        let f = CanFrame::new(0, &[0x03, 1]).unwrap();
        let e = NmtFrame::from_frame(&f).unwrap_err();
        assert_eq!(
            e,
            DecodeError::UnknownValue {
                what: "NMT command specifier",
                value: 3
            }
        );
        assert_eq!(e.to_string(), "NMT command specifier: unknown value 0x03");
        let f = CanFrame::new(0, &[0x01]).unwrap();
        assert_eq!(
            NmtFrame::from_frame(&f).unwrap_err().to_string(),
            "NMT command: 1 data bytes, expected 2"
        );
        let f = CanFrame::new(0, &[0x01, 200]).unwrap();
        assert!(matches!(
            NmtFrame::from_frame(&f),
            Err(DecodeError::Node(_))
        ));
        let f = CanFrame::new(0x701, &[0x01, 1]).unwrap();
        assert!(matches!(
            NmtFrame::from_frame(&f),
            Err(DecodeError::WrongCobId { id: 0x701, .. })
        ));
    }

    #[test]
    fn sync_with_and_without_counter() {
        let f = Sync { counter: None }.to_frame();
        assert_eq!((f.id(), f.dlc()), (0x080, 0));
        assert_eq!(Sync::from_frame(&f), Ok(Sync { counter: None }));
        let f = Sync { counter: Some(7) }.to_frame();
        assert_eq!((f.id(), f.data()), (0x080, &[7][..]));
        assert_eq!(Sync::from_frame(&f), Ok(Sync { counter: Some(7) }));
        let f = CanFrame::new(0x080, &[1, 2]).unwrap();
        assert!(matches!(
            Sync::from_frame(&f),
            Err(DecodeError::Length { len: 2, .. })
        ));
    }

    proptest! {
        #[test]
        fn nmt_round_trips(c in 0usize..5, node in 0u8..=127) {
            let target = match node {
                0 => NmtTarget::All,
                id => NmtTarget::Node(n(id)),
            };
            let m = NmtFrame { command: NmtCommand::ALL[c], target };
            prop_assert_eq!(NmtFrame::from_frame(&m.to_frame()), Ok(m));
        }

        #[test]
        fn sync_round_trips(counter in proptest::option::of(any::<u8>())) {
            let s = Sync { counter };
            prop_assert_eq!(Sync::from_frame(&s.to_frame()), Ok(s));
        }
    }
}
