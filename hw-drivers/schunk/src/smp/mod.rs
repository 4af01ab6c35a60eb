//! The Schunk Motion Protocol (SMP) over CAN: a pure codec, no I/O (hardware reference
//! section 1.2).
//!
//! | layer | items |
//! |---|---|
//! | ids (1.2.1) | [`Channel`], [`SmpId`]: `0x500`/`0x700`/`0x300` + module id |
//! | frames (1.2.2, 1.2.3) | [`encode`] a message into frames, [`Reassembler`] frames into [`Message`]s |
//! | messages (1.2.5, 1.2.6) | [`Request`] (master → module), [`Reply`] (module → master) |
//! | values (1.2.7–1.2.9) | [`State`], [`StateByte`], [`StateMode`], [`ConfigValue`], [`ModuleInfo`], [`Code`], [`cmd`] |
//!
//! A *message* is the command byte and its parameters (D-Len bytes). Floats are f32 and
//! integers little-endian (1.2.4), in the module's unit system; the integer unit systems
//! (config 0x06 values 6–9) are not handled here.
//!
//! ```
//! use schunk::smp::{Channel, Reassembler, Reply, Request, StateMode, StateRequest};
//!
//! let get_state = Request::GetState(Some(StateRequest { period: 0.0, mode: StateMode::ALL }));
//! let frames = get_state.to_frames(12).unwrap();
//! assert_eq!(format!("{:?}", frames[0]), "0x50C [06 95 00 00 00 00 07]");
//!
//! // The module's answer, three fragments on 0x70C.
//! let answer = [
//!     &[0x0F, 0x84, 0x95, 0xD6, 0xA3, 0x70, 0x41, 0x56][..],
//!     &[0x09, 0x85, 0xC9, 0x41, 0x40, 0x3C, 0x41, 0xEB],
//!     &[0x03, 0x86, 0x3E, 0x03, 0x00],
//! ];
//! let mut reassembler = Reassembler::new();
//! let mut message = None;
//! for data in answer {
//!     message = reassembler.push(&schunk::frame::CanFrame::new(0x70C, data).unwrap()).unwrap();
//! }
//! let message = message.unwrap();
//! assert_eq!(message.id().channel, Channel::Reply);
//! let Reply::State(state) = message.reply(StateMode::ALL).unwrap() else { panic!() };
//! assert!((state.position.unwrap() - 15.04).abs() < 1e-5);
//! assert!(state.state.referenced() && state.state.moving());
//! ```

#![warn(missing_docs)]

mod codes;
mod command;
mod config;
mod error;
mod fragment;
mod ids;
mod reply;
mod state;
mod wire;

#[cfg(test)]
mod fuzz;
#[cfg(test)]
mod tests;

pub use codes::{Code, cmd};
pub use command::{MovePos, MovePosTime, Request, StateRequest, TestPattern};
pub use config::{
    CommunicationMode, ConfigParam, ConfigValue, MODULE_INFO_LEN, ModuleInfo, UnitSystem,
};
pub use error::{DecodeError, EncodeError};
pub use fragment::{
    FRAG_END, FRAG_MIDDLE, FRAG_START, FragmentProblem, FrameKind, MAX_MESSAGE_LEN,
    MAX_SINGLE_FRAME_LEN, Message, Reassembler, ReassemblyError, encode,
};
pub use ids::{COMMAND_BASE, Channel, ERROR_BASE, REPLY_BASE, SmpId};
pub use reply::{DetailedError, Reply, Severity, User};
pub use state::{State, StateByte, StateMode};
