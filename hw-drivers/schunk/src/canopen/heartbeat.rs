//! Heartbeat and boot-up: one state byte on COB-ID 0x700 + node (CiA 301 §7.2.8.3.2; reference
//! 1.5 "Heartbeat"). Producer time is object 0x1017 (u16 ms), consumer times 0x1016:n
//! ([`consumer_time`]).

use super::{CobId, DecodeError, NodeId, exact, frame};
use crate::frame::CanFrame;

/// The NMT state a node reports in its heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NmtState {
    /// 0x00: boot-up (sent once, after initialisation).
    BootUp,
    /// 0x04: stopped.
    Stopped,
    /// 0x05: operational.
    Operational,
    /// 0x7F: pre-operational.
    PreOperational,
}

impl NmtState {
    /// Every state.
    pub const ALL: [NmtState; 4] = [
        Self::BootUp,
        Self::Stopped,
        Self::Operational,
        Self::PreOperational,
    ];

    /// The heartbeat byte.
    pub const fn byte(self) -> u8 {
        match self {
            Self::BootUp => 0x00,
            Self::Stopped => 0x04,
            Self::Operational => 0x05,
            Self::PreOperational => 0x7F,
        }
    }

    /// The state with heartbeat byte `b`, if there is one.
    pub const fn from_byte(b: u8) -> Option<Self> {
        Some(match b {
            0x00 => Self::BootUp,
            0x04 => Self::Stopped,
            0x05 => Self::Operational,
            0x7F => Self::PreOperational,
            _ => return None,
        })
    }
}

/// A heartbeat (or boot-up) frame of one node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Heartbeat {
    /// The sending node (from the COB-ID).
    pub node: NodeId,
    /// Its NMT state.
    pub state: NmtState,
}

impl Heartbeat {
    const WHAT: &'static str = "heartbeat";

    /// The frame `0x700 + node [state]`.
    pub fn to_frame(&self) -> CanFrame {
        frame(CobId::Heartbeat(self.node), &[self.state.byte()])
    }

    /// Decodes a frame on 0x700 + node with one data byte.
    pub fn from_frame(f: &CanFrame) -> Result<Self, DecodeError> {
        let Ok(CobId::Heartbeat(node)) = CobId::from_raw(f.id()) else {
            return Err(DecodeError::WrongCobId {
                what: Self::WHAT,
                id: f.id(),
            });
        };
        let [b] = exact::<1>(f.data(), Self::WHAT, "1")?;
        let state = NmtState::from_byte(b).ok_or(DecodeError::UnknownValue {
            what: "heartbeat state",
            value: b.into(),
        })?;
        Ok(Self { node, state })
    }
}

/// A heartbeat consumer time entry of object 0x1016:n: `node << 16 | ms` (reference 1.5).
pub const fn consumer_time(node: NodeId, ms: u16) -> u32 {
    (node.get() as u32) << 16 | ms as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn n(id: u8) -> NodeId {
        NodeId::new(id).unwrap()
    }

    #[test]
    fn heartbeat_frames_are_byte_exact() {
        for (state, b) in [
            (NmtState::BootUp, 0x00),
            (NmtState::Stopped, 0x04),
            (NmtState::Operational, 0x05),
            (NmtState::PreOperational, 0x7F),
        ] {
            let h = Heartbeat { node: n(12), state };
            let f = h.to_frame();
            assert_eq!((f.id(), f.data()), (0x70C, &[b][..]));
            assert_eq!(Heartbeat::from_frame(&f), Ok(h));
        }
    }

    #[test]
    fn bad_heartbeats_are_refused() {
        let f = CanFrame::new(0x70C, &[0x06]).unwrap();
        assert_eq!(
            Heartbeat::from_frame(&f).unwrap_err().to_string(),
            "heartbeat state: unknown value 0x06"
        );
        let f = CanFrame::new(0x70C, &[]).unwrap();
        assert!(matches!(
            Heartbeat::from_frame(&f),
            Err(DecodeError::Length { len: 0, .. })
        ));
        let f = CanFrame::new(0x60C, &[0x05]).unwrap();
        assert!(matches!(
            Heartbeat::from_frame(&f),
            Err(DecodeError::WrongCobId { .. })
        ));
        let f = CanFrame::new(0x700, &[0x05]).unwrap();
        assert!(Heartbeat::from_frame(&f).is_err());
    }

    #[test]
    fn consumer_time_packs_node_and_ms() {
        assert_eq!(consumer_time(n(3), 100), 0x0003_0064);
    }

    proptest! {
        #[test]
        fn heartbeat_round_trips(id in 1u8..=127, s in 0usize..4) {
            let h = Heartbeat { node: n(id), state: NmtState::ALL[s] };
            prop_assert_eq!(Heartbeat::from_frame(&h.to_frame()), Ok(h));
        }
    }
}
