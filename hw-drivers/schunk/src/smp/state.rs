//! GET_STATE (hardware reference 1.2.7): the mode bits of the request, the state byte and
//! the fields of the reply.

use std::fmt;

use super::codes::Code;

/// Which floats a GET_STATE reply carries (the request's `mode` byte, 1.2.7).
///
/// Bits other than the three known ones are kept (a request round-trips) but select nothing.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StateMode(pub u8);

impl StateMode {
    /// Bit 0: position.
    pub const POSITION: StateMode = StateMode(0x01);
    /// Bit 1: velocity.
    pub const VELOCITY: StateMode = StateMode(0x02);
    /// Bit 2: current.
    pub const CURRENT: StateMode = StateMode(0x04);
    /// Position, velocity and current (0x07).
    pub const ALL: StateMode = StateMode(0x07);
    /// No floats: only state and error bytes.
    pub const NONE: StateMode = StateMode(0x00);

    /// Whether the reply carries the position.
    pub fn position(self) -> bool {
        self.0 & Self::POSITION.0 != 0
    }

    /// Whether the reply carries the velocity.
    pub fn velocity(self) -> bool {
        self.0 & Self::VELOCITY.0 != 0
    }

    /// Whether the reply carries the current.
    pub fn current(self) -> bool {
        self.0 & Self::CURRENT.0 != 0
    }

    /// How many f32 the reply carries (0–3).
    pub fn float_count(self) -> usize {
        (self.0 & Self::ALL.0).count_ones() as usize
    }

    /// Parameter bytes of the reply: the floats, the state byte and the error byte.
    pub fn reply_len(self) -> usize {
        4 * self.float_count() + 2
    }
}

impl fmt::Debug for StateMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StateMode({:#04X}", self.0)?;
        for (on, name) in [
            (self.position(), "pos"),
            (self.velocity(), "vel"),
            (self.current(), "cur"),
        ] {
            if on {
                write!(f, " {name}")?;
            }
        }
        write!(f, ")")
    }
}

/// The state byte of a GET_STATE reply (1.2.7).
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StateByte(pub u8);

impl StateByte {
    /// Bit 0: referenced.
    pub const REFERENCED: u8 = 0x01;
    /// Bit 1: moving.
    pub const MOVING: u8 = 0x02;
    /// Bit 2: program (phrase) mode.
    pub const PROGRAM_MODE: u8 = 0x04;
    /// Bit 3: a warning is pending.
    pub const WARNING: u8 = 0x08;
    /// Bit 4: an error is pending.
    pub const ERROR: u8 = 0x10;
    /// Bit 5: brake engaged.
    pub const BRAKE: u8 = 0x20;
    /// Bit 6: move end / motion blocked.
    pub const MOVE_END: u8 = 0x40;
    /// Bit 7: position reached.
    pub const POSITION_REACHED: u8 = 0x80;

    const NAMES: [(u8, &'static str); 8] = [
        (Self::REFERENCED, "referenced"),
        (Self::MOVING, "moving"),
        (Self::PROGRAM_MODE, "program_mode"),
        (Self::WARNING, "warning"),
        (Self::ERROR, "error"),
        (Self::BRAKE, "brake"),
        (Self::MOVE_END, "move_end"),
        (Self::POSITION_REACHED, "position_reached"),
    ];

    /// Whether all bits of `mask` are set.
    pub fn contains(self, mask: u8) -> bool {
        self.0 & mask == mask
    }

    /// The byte with the bits of `mask` set (`on`) or cleared.
    #[must_use]
    pub fn with(self, mask: u8, on: bool) -> Self {
        if on {
            StateByte(self.0 | mask)
        } else {
            StateByte(self.0 & !mask)
        }
    }

    /// Bit 0.
    pub fn referenced(self) -> bool {
        self.contains(Self::REFERENCED)
    }

    /// Bit 1.
    pub fn moving(self) -> bool {
        self.contains(Self::MOVING)
    }

    /// Bit 2.
    pub fn program_mode(self) -> bool {
        self.contains(Self::PROGRAM_MODE)
    }

    /// Bit 3.
    pub fn warning(self) -> bool {
        self.contains(Self::WARNING)
    }

    /// Bit 4.
    pub fn error(self) -> bool {
        self.contains(Self::ERROR)
    }

    /// Bit 5.
    pub fn brake(self) -> bool {
        self.contains(Self::BRAKE)
    }

    /// Bit 6.
    pub fn move_end(self) -> bool {
        self.contains(Self::MOVE_END)
    }

    /// Bit 7.
    pub fn position_reached(self) -> bool {
        self.contains(Self::POSITION_REACHED)
    }
}

impl fmt::Debug for StateByte {
    /// `StateByte(0x61 referenced brake move_end)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StateByte({:#04X}", self.0)?;
        for (mask, name) in Self::NAMES {
            if self.contains(mask) {
                write!(f, " {name}")?;
            }
        }
        write!(f, ")")
    }
}

/// The fields of a GET_STATE reply (1.2.7): the floats the mode selected, in the order
/// position, velocity, current, then the state byte and the error code.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Position (mode bit 0), in the module's unit system.
    pub position: Option<f32>,
    /// Velocity (mode bit 1).
    pub velocity: Option<f32>,
    /// Current in A (mode bit 2).
    pub current: Option<f32>,
    /// The state bits.
    pub state: StateByte,
    /// The active error, [`Code::NO_ERROR`] if none.
    pub error: Code,
}

impl State {
    /// The mode whose reply has exactly these floats.
    pub fn mode(&self) -> StateMode {
        StateMode(
            u8::from(self.position.is_some())
                | u8::from(self.velocity.is_some()) << 1
                | u8::from(self.current.is_some()) << 2,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_bits_read_as_in_the_reference() {
        let s = StateByte(0x61);
        assert!(s.referenced() && s.brake() && s.move_end());
        assert!(!s.error() && !s.moving() && !s.position_reached());
        assert_eq!(
            format!("{s:?}"),
            "StateByte(0x61 referenced brake move_end)"
        );
        let s = StateByte(0x03);
        assert!(s.referenced() && s.moving() && !s.brake());
        let s = StateByte(0x20);
        assert!(!s.referenced() && s.brake());
        assert_eq!(
            StateByte(0x20)
                .with(StateByte::REFERENCED | StateByte::MOVING, true)
                .with(StateByte::BRAKE, false),
            StateByte(0x03)
        );
        assert!(StateByte(0xFF).warning() && StateByte(0xFF).program_mode());
    }

    #[test]
    fn mode_bits_select_floats() {
        assert_eq!(StateMode::ALL.float_count(), 3);
        assert_eq!(StateMode::ALL.reply_len(), 14);
        assert_eq!(StateMode::POSITION.reply_len(), 6);
        assert_eq!(StateMode(0x0A).float_count(), 1);
        assert!(StateMode(0x05).position() && StateMode(0x05).current());
        assert!(!StateMode(0x05).velocity());
        let st = State {
            velocity: Some(1.0),
            current: Some(2.0),
            ..State::default()
        };
        assert_eq!(st.mode(), StateMode(0x06));
        assert_eq!(format!("{:?}", StateMode(0x06)), "StateMode(0x06 vel cur)");
    }
}
