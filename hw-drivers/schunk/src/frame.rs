//! A classic CAN data frame: an 11-bit standard identifier and 0–8 data bytes. CANopen and the
//! Schunk Motion Protocol use nothing else; extended and remote frames met on a bus are
//! reported by the bus, not turned into these.

use std::fmt;

/// Largest standard (11-bit) identifier.
pub const MAX_STANDARD_ID: u16 = 0x7FF;

/// Why a frame could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("CAN id {0:#x} is not an 11-bit standard id (at most 0x7FF)")]
    IdOutOfRange(u32),
    #[error("{0} data bytes do not fit a classic CAN frame (at most 8)")]
    TooLong(usize),
}

/// A standard data frame.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct CanFrame {
    id: u16,
    len: u8,
    data: [u8; 8],
}

impl CanFrame {
    /// A frame with identifier `id` and `data` (DLC = `data.len()`).
    pub fn new(id: u16, data: &[u8]) -> Result<Self, FrameError> {
        if id > MAX_STANDARD_ID {
            return Err(FrameError::IdOutOfRange(id as u32));
        }
        if data.len() > 8 {
            return Err(FrameError::TooLong(data.len()));
        }
        let mut d = [0u8; 8];
        d[..data.len()].copy_from_slice(data);
        Ok(Self {
            id,
            len: data.len() as u8,
            data: d,
        })
    }

    /// The 11-bit identifier.
    pub fn id(&self) -> u16 {
        self.id
    }

    /// The data bytes (DLC of them).
    pub fn data(&self) -> &[u8] {
        &self.data[..self.len as usize]
    }

    /// Data length code.
    pub fn dlc(&self) -> usize {
        self.len as usize
    }
}

impl fmt::Debug for CanFrame {
    /// `0x50C [09 84 B5 00 00 F0 41 00]`, as the hardware reference and `candump` write them.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#05X} [", self.id)?;
        for (i, b) in self.data().iter().enumerate() {
            if i > 0 {
                write!(f, " ")?;
            }
            write!(f, "{b:02X}")?;
        }
        write!(f, "]")
    }
}

impl fmt::Display for CanFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_keep_id_and_data_and_refuse_what_does_not_fit() {
        let f = CanFrame::new(0x50C, &[0x09, 0x84, 0xB5]).unwrap();
        assert_eq!(
            (f.id(), f.data(), f.dlc()),
            (0x50C, &[0x09, 0x84, 0xB5][..], 3)
        );
        assert_eq!(format!("{f:?}"), "0x50C [09 84 B5]");
        assert_eq!(
            CanFrame::new(0x800, &[]),
            Err(FrameError::IdOutOfRange(0x800))
        );
        assert_eq!(CanFrame::new(1, &[0; 9]), Err(FrameError::TooLong(9)));
        assert_eq!(CanFrame::new(0, &[]).unwrap().data(), &[] as &[u8]);
    }
}
