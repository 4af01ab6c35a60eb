//! The errors of encoding and decoding SMP messages.

use super::codes::{Code, cmd};
use super::ids::Channel;
use super::state::StateMode;
use crate::frame::FrameError;

/// Why a message could not be put on the bus.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// A message needs at least its command byte.
    #[error("an SMP message needs a command byte, got an empty message")]
    Empty,
    /// D-Len is one byte: at most 255 message bytes.
    #[error("SMP message of {0} bytes is longer than D-Len can say (at most 255)")]
    TooLong(usize),
    /// 0x84–0x86 as command byte would be read as a fragment marker (1.2.3).
    #[error("{} cannot be a message's command: it is a fragment marker", cmd::Label(*.0))]
    FragmentMarker(u8),
    /// A typed message whose fields cannot be encoded so that they decode back the same.
    #[error("{}: {reason}", cmd::Label(*.command))]
    Inconsistent {
        /// The command code of the message.
        command: u8,
        /// What is wrong.
        reason: &'static str,
    },
    /// The frame could not be built (cannot happen for SMP ids; kept to avoid panics).
    #[error(transparent)]
    Frame(#[from] FrameError),
}

/// Why a message's bytes are not the typed message they claim to be (1.2.6–1.2.8).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// No command byte.
    #[error("empty SMP message: no command byte")]
    Empty,
    /// The parameter count is none of those the command allows.
    #[error("{}: {got} parameter bytes, expected {expected}", cmd::Label(*.command))]
    Parameters {
        /// The command code.
        command: u8,
        /// Parameter bytes received.
        got: usize,
        /// The allowed counts, in words.
        expected: &'static str,
    },
    /// A text reply (`"OK"`, `"ON"`, `"OFF"`) is something else.
    #[error("{}: expected the text {expected:?}, got {got:02X?}", cmd::Label(*.command))]
    Text {
        /// The command code.
        command: u8,
        /// The text(s) the reply may hold.
        expected: &'static str,
        /// The bytes received instead.
        got: Vec<u8>,
    },
    /// A configuration value has the wrong size for its sub-parameter (1.2.8).
    #[error("config sub-parameter {sub:#04X}: {got} value bytes, expected {expected}")]
    ConfigValue {
        /// The sub-parameter.
        sub: u8,
        /// Value bytes received.
        got: usize,
        /// Value bytes of its type.
        expected: usize,
    },
    /// The message-type byte of detailed error info is not 0x88/0x89/0x8A.
    #[error(
        "detailed error info: message type {0:#04X} is not CMD_ERROR, CMD_WARNING or CMD_INFO (0x88-0x8A)"
    )]
    Severity(u8),
    /// The command byte is a fragment marker (0x84–0x86), which no message can carry.
    #[error("{} is a fragment marker, not a command", cmd::Label(*.0))]
    FragmentMarker(u8),
    /// A GET_STATE reply whose length does not fit the mode it was asked with (1.2.7).
    #[error("GET_STATE reply: {got} parameter bytes, but mode {mode:?} gives {expected}")]
    StateLength {
        /// The mode the reply was decoded with.
        mode: StateMode,
        /// Parameter bytes received.
        got: usize,
        /// Parameter bytes the mode gives.
        expected: usize,
    },
    /// A request decoded from a module's id, or a reply from the command id.
    #[error("a message on the {got:?} channel is not a {expected}")]
    Channel {
        /// The message's channel.
        got: Channel,
        /// What was being decoded.
        expected: &'static str,
    },
}

impl DecodeError {
    /// The code a module answers a request with that fails to decode (hardware reference
    /// section 4.3): INFO_WRONG_PARAMETER, INFO_MESSAGE_LENGTH for an empty message,
    /// ERROR_FRAGMENTATION for a fragment marker as command; `None` for a message on the
    /// wrong channel (not to be answered).
    pub fn code(&self) -> Option<Code> {
        match self {
            DecodeError::Empty => Some(Code::INFO_MESSAGE_LENGTH),
            DecodeError::FragmentMarker(_) => Some(Code::ERROR_FRAGMENTATION),
            DecodeError::Channel { .. } => None,
            _ => Some(Code::INFO_WRONG_PARAMETER),
        }
    }

    /// The command code of the faulty message, where known.
    pub fn command(&self) -> Option<u8> {
        match self {
            DecodeError::Parameters { command, .. } | DecodeError::Text { command, .. } => {
                Some(*command)
            }
            DecodeError::StateLength { .. } => Some(cmd::GET_STATE),
            DecodeError::Severity(_) => Some(cmd::GET_DETAILED_ERROR_INFO),
            DecodeError::FragmentMarker(c) => Some(*c),
            _ => None,
        }
    }
}
