//! SMP CAN identifiers (hardware reference 1.2.1): `0x500 + id` commands,
//! `0x700 + id` replies, `0x300 + id` error/warning messages.

use std::fmt;

/// CAN id base of master → module commands.
pub const COMMAND_BASE: u16 = 0x500;
/// CAN id base of module → master replies, impulse and INFO messages.
pub const REPLY_BASE: u16 = 0x700;
/// CAN id base of module → master error and warning messages.
pub const ERROR_BASE: u16 = 0x300;

/// Which of the three SMP id ranges a frame is on (1.2.1).
///
/// Group commands (`0x400 + group`, inferred from the bit layout, unverified) are not SMP
/// to this codec.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Master → module, `0x500 + id`.
    Command,
    /// Module → master replies, impulse and INFO messages, `0x700 + id`.
    Reply,
    /// Module → master error and warning messages, `0x300 + id`.
    Error,
}

impl Channel {
    /// The CAN id of module 0 on this channel.
    pub fn base(self) -> u16 {
        match self {
            Channel::Command => COMMAND_BASE,
            Channel::Reply => REPLY_BASE,
            Channel::Error => ERROR_BASE,
        }
    }

    /// Whether frames on this channel come from a module (reply or error channel).
    pub fn from_module(self) -> bool {
        !matches!(self, Channel::Command)
    }
}

/// An SMP source/destination: channel plus module id (1.2.1). Module ids are a `u8`; the
/// reference gives 1–255, 0 is accepted as well.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct SmpId {
    /// The id range.
    pub channel: Channel,
    /// The module id.
    pub module: u8,
}

impl SmpId {
    /// The id of `module` on `channel`.
    pub fn new(channel: Channel, module: u8) -> Self {
        Self { channel, module }
    }

    /// The 11-bit CAN id (always ≤ 0x7FF).
    pub fn can_id(self) -> u16 {
        self.channel.base() + u16::from(self.module)
    }

    /// The SMP id of a CAN id, `None` outside 0x300–0x3FF, 0x500–0x5FF and 0x700–0x7FF.
    pub fn from_can_id(can_id: u16) -> Option<Self> {
        let channel = match can_id & 0xF00 {
            0x300 => Channel::Error,
            0x500 => Channel::Command,
            0x700 => Channel::Reply,
            _ => return None,
        };
        if can_id > 0x7FF {
            return None;
        }
        Some(Self::new(channel, (can_id & 0xFF) as u8))
    }
}

impl fmt::Debug for SmpId {
    /// `0x50C (Command, module 12)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:#05X} ({:?}, module {})",
            self.can_id(),
            self.channel,
            self.module
        )
    }
}

impl fmt::Display for SmpId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_map_both_ways() {
        let id = SmpId::new(Channel::Command, 12);
        assert_eq!(id.can_id(), 0x50C);
        assert_eq!(SmpId::from_can_id(0x50C), Some(id));
        assert_eq!(
            SmpId::from_can_id(0x70B),
            Some(SmpId::new(Channel::Reply, 11))
        );
        assert_eq!(
            SmpId::from_can_id(0x30C),
            Some(SmpId::new(Channel::Error, 12))
        );
        assert_eq!(SmpId::new(Channel::Reply, 255).can_id(), 0x7FF);
        for not_smp in [
            0x000, 0x0FF, 0x180, 0x2FF, 0x400, 0x40C, 0x600, 0x6FF, 0x800, 0xF0C,
        ] {
            assert_eq!(SmpId::from_can_id(not_smp), None, "{not_smp:#x}");
        }
        for can_id in 0..=0x7FFu16 {
            if let Some(id) = SmpId::from_can_id(can_id) {
                assert_eq!(id.can_id(), can_id);
            }
        }
        assert_eq!(id.to_string(), "0x50C (Command, module 12)");
    }
}
