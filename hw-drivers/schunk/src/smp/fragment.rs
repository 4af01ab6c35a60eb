//! SMP messages on CAN frames: the D-Len layout (hardware reference 1.2.2) and
//! fragmentation with FRAG_START / FRAG_MIDDLE / FRAG_END (1.2.3).
//!
//! A *message* is the command byte plus its parameters; D-Len is its length. Messages of up
//! to 7 bytes travel as `[D-Len, message…]` with DLC = D-Len + 1. Longer ones are split:
//!
//! * first frame `[D-Len, 0x84, first 6 message bytes]` (DLC 8),
//! * middle frames `[still to come, 0x85, next 6 bytes]` (DLC 8) while more than 6 bytes
//!   remain, where "still to come" counts this frame's payload,
//! * last frame `[still to come, 0x86, last 1–6 bytes]` (DLC = still to come + 2).

use std::collections::HashMap;
use std::fmt;

use super::codes::Code;
use super::error::EncodeError;
use super::ids::{Channel, SmpId};
use crate::frame::{CanFrame, FrameError};

pub use super::codes::cmd::{FRAG_END, FRAG_MIDDLE, FRAG_START};

/// Longest message (command + parameters) that fits one frame (1.2.2).
pub const MAX_SINGLE_FRAME_LEN: usize = 7;
/// Longest message D-Len can describe.
pub const MAX_MESSAGE_LEN: usize = u8::MAX as usize;
/// Message bytes carried by FRAG_START and FRAG_MIDDLE frames (1.2.3).
const FRAGMENT_PAYLOAD: usize = 6;

/// A complete SMP message with where it came from or goes to.
///
/// Always holds 1–255 bytes: the command code (never a fragment marker), then the
/// parameters.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct Message {
    id: SmpId,
    bytes: Vec<u8>,
}

impl Message {
    /// A message of `bytes` (command + parameters) on `id`.
    pub fn new(id: SmpId, bytes: Vec<u8>) -> Result<Self, EncodeError> {
        check_message(&bytes)?;
        Ok(Self { id, bytes })
    }

    /// Where the message came from / goes to.
    pub fn id(&self) -> SmpId {
        self.id
    }

    /// The command code (first byte).
    pub fn command(&self) -> u8 {
        self.bytes.first().copied().unwrap_or_default()
    }

    /// The parameters after the command code.
    pub fn params(&self) -> &[u8] {
        self.bytes.get(1..).unwrap_or_default()
    }

    /// Command code and parameters (D-Len of them).
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// The message's bytes, consuming it.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }

    /// The frames that carry the message (1.2.2, 1.2.3).
    pub fn to_frames(&self) -> Result<Vec<CanFrame>, EncodeError> {
        encode(self.id.module, self.id.channel, &self.bytes)
    }
}

impl fmt::Debug for Message {
    /// `0x70C (Reply, module 12) [95 D6 A3 …]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?} {:02X?}", self.id, self.bytes)
    }
}

pub(crate) fn check_message(message: &[u8]) -> Result<(), EncodeError> {
    match message.first() {
        None => Err(EncodeError::Empty),
        Some(_) if message.len() > MAX_MESSAGE_LEN => Err(EncodeError::TooLong(message.len())),
        Some(&c) if (FRAG_START..=FRAG_END).contains(&c) => Err(EncodeError::FragmentMarker(c)),
        Some(_) => Ok(()),
    }
}

/// Puts `message` (command + parameters) for/from `module_id` on `channel` into frames:
/// one frame for up to 7 bytes, otherwise FRAG_START, FRAG_MIDDLE…, FRAG_END (1.2.3).
///
/// `encode(12, Channel::Command, &[0xB5, 0, 0, 0xF0, 0x41, 0, 0, 0x80, 0x3F])` gives
/// `0x50C [09 84 B5 00 00 F0 41 00]`, `0x50C [03 86 00 80 3F]`.
pub fn encode(
    module_id: u8,
    channel: Channel,
    message: &[u8],
) -> Result<Vec<CanFrame>, EncodeError> {
    check_message(message)?;
    let id = SmpId::new(channel, module_id).can_id();
    // D-Len fits a u8: checked above.
    let d_len = message.len() as u8;
    if message.len() <= MAX_SINGLE_FRAME_LEN {
        let mut data = [0u8; 8];
        data[0] = d_len;
        data[1..=message.len()].copy_from_slice(message);
        return Ok(vec![CanFrame::new(id, &data[..=message.len()])?]);
    }
    let mut frames = Vec::with_capacity(message.len().div_ceil(FRAGMENT_PAYLOAD));
    let (first, mut rest) = message.split_at(FRAGMENT_PAYLOAD);
    frames.push(fragment_frame(id, d_len, FRAG_START, first)?);
    while rest.len() > FRAGMENT_PAYLOAD {
        let (chunk, tail) = rest.split_at(FRAGMENT_PAYLOAD);
        frames.push(fragment_frame(id, rest.len() as u8, FRAG_MIDDLE, chunk)?);
        rest = tail;
    }
    frames.push(fragment_frame(id, rest.len() as u8, FRAG_END, rest)?);
    Ok(frames)
}

fn fragment_frame(id: u16, count: u8, marker: u8, payload: &[u8]) -> Result<CanFrame, FrameError> {
    let mut data = [0u8; 8];
    data[0] = count;
    data[1] = marker;
    let n = payload.len().min(FRAGMENT_PAYLOAD);
    data[2..2 + n].copy_from_slice(&payload[..n]);
    CanFrame::new(id, &data[..2 + n])
}

/// Which kind of frame of a message (1.2.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameKind {
    /// An unfragmented message, DLC = D-Len + 1.
    Single,
    /// FRAG_START, DLC 8.
    Start,
    /// FRAG_MIDDLE, DLC 8.
    Middle,
    /// FRAG_END, DLC = bytes in the frame + 2.
    End,
}

/// How a fragment sequence was inconsistent (1.2.3; reported as ERROR_FRAGMENTATION).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FragmentProblem {
    /// FRAG_MIDDLE or FRAG_END without a FRAG_START before it.
    #[error("{0:?} fragment without a FRAG_START before it")]
    NotStarted(FrameKind),
    /// FRAG_START announcing a message short enough for one frame.
    #[error("FRAG_START announces D-Len {0}, but only messages longer than 7 bytes are fragmented")]
    StartTooShort(u8),
    /// A fragment's "still to come" count disagrees with what is missing.
    #[error(
        "{kind:?} fragment says {announced} bytes are still to come, but {missing} are missing"
    )]
    CountMismatch {
        /// The fragment's kind.
        kind: FrameKind,
        /// Its count byte.
        announced: u8,
        /// Bytes missing from the message being reassembled.
        missing: u8,
    },
    /// FRAG_START whose command byte is itself a fragment marker (0x84–0x86).
    #[error("FRAG_START carries {0:#04X} as command, a fragment marker")]
    MarkerAsCommand(u8),
    /// FRAG_MIDDLE where the rest fits one frame: it must be FRAG_END.
    #[error("FRAG_MIDDLE with only {0} bytes still to come: that must be a FRAG_END")]
    EndExpected(u8),
}

/// Why a received frame did not give a message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReassemblyError {
    /// The CAN id is in none of the SMP ranges (1.2.1).
    #[error("CAN id {0:#05X} is not an SMP id (0x300/0x500/0x700 + module)")]
    NotSmp(u16),
    /// DLC 0: not even a D-Len.
    #[error("{0}: empty frame, no D-Len")]
    EmptyFrame(SmpId),
    /// `[00]`: D-Len 0, no command byte.
    #[error("{0}: D-Len 0, the message has no command byte")]
    NoCommand(SmpId),
    /// The frame's length byte does not match its DLC (INFO_MESSAGE_LENGTH).
    #[error(
        "{id}: {kind:?} frame with length byte {length} needs DLC {expected_dlc}, got DLC {dlc}"
    )]
    LengthMismatch {
        /// Where the frame came from.
        id: SmpId,
        /// Which kind of frame (by its byte 1).
        kind: FrameKind,
        /// The frame's byte 0 (D-Len, or the fragment's count).
        length: u8,
        /// The frame's DLC.
        dlc: usize,
        /// The DLC that byte 0 implies.
        expected_dlc: usize,
        /// The message's command code, where known.
        command: Option<u8>,
    },
    /// The fragment sequence is broken (ERROR_FRAGMENTATION).
    #[error("{id}: broken fragment sequence: {problem}")]
    Fragmentation {
        /// Where the frame came from.
        id: SmpId,
        /// What was wrong.
        problem: FragmentProblem,
        /// The message's command code, where known.
        command: Option<u8>,
    },
}

impl ReassemblyError {
    /// The code a module answers with (hardware reference section 4.2): INFO_MESSAGE_LENGTH
    /// for length faults, ERROR_FRAGMENTATION for broken sequences; `None` for non-SMP ids.
    pub fn code(&self) -> Option<Code> {
        match self {
            ReassemblyError::NotSmp(_) => None,
            ReassemblyError::EmptyFrame(_)
            | ReassemblyError::NoCommand(_)
            | ReassemblyError::LengthMismatch { .. } => Some(Code::INFO_MESSAGE_LENGTH),
            ReassemblyError::Fragmentation { .. } => Some(Code::ERROR_FRAGMENTATION),
        }
    }

    /// The command code of the faulty message, where it is known (for `[02 cmd code]`).
    pub fn command(&self) -> Option<u8> {
        match self {
            ReassemblyError::LengthMismatch { command, .. }
            | ReassemblyError::Fragmentation { command, .. } => *command,
            _ => None,
        }
    }

    /// Where the faulty frame came from, `None` for non-SMP ids.
    pub fn id(&self) -> Option<SmpId> {
        match self {
            ReassemblyError::NotSmp(_) => None,
            ReassemblyError::EmptyFrame(id) | ReassemblyError::NoCommand(id) => Some(*id),
            ReassemblyError::LengthMismatch { id, .. }
            | ReassemblyError::Fragmentation { id, .. } => Some(*id),
        }
    }
}

#[derive(Debug, Clone)]
struct Partial {
    d_len: u8,
    bytes: Vec<u8>,
}

impl Partial {
    fn missing(&self) -> u8 {
        (usize::from(self.d_len).saturating_sub(self.bytes.len())) as u8
    }
}

/// Turns received frames into messages (1.2.3): one reassembly buffer per CAN id.
///
/// * FRAG_START (re)starts the buffer of its id, dropping any unfinished message.
/// * A single-frame message on an id with an unfinished message is delivered; the
///   unfinished one is dropped (its sender has evidently given it up).
/// * Any error drops the unfinished message of that id.
///
/// Strict about lengths: single frames need DLC = D-Len + 1 exactly (no padding), fragments
/// must follow 1.2.3 to the byte. Never panics; memory is bounded (at most 768 buffers of
/// 255 bytes).
#[derive(Debug, Clone, Default)]
pub struct Reassembler {
    partial: HashMap<u16, Partial>,
}

impl Reassembler {
    /// No unfinished messages.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds one frame: a complete message, `None` while a fragmented one is incomplete,
    /// or why the frame was refused.
    pub fn push(&mut self, frame: &CanFrame) -> Result<Option<Message>, ReassemblyError> {
        let can_id = frame.id();
        let id = SmpId::from_can_id(can_id).ok_or(ReassemblyError::NotSmp(can_id))?;
        let result = self.push_smp(id, frame.data());
        if result.is_err() {
            self.partial.remove(&can_id);
        }
        result
    }

    fn push_smp(&mut self, id: SmpId, data: &[u8]) -> Result<Option<Message>, ReassemblyError> {
        let can_id = id.can_id();
        let Some((&length, rest)) = data.split_first() else {
            return Err(ReassemblyError::EmptyFrame(id));
        };
        let kind = match rest.first() {
            Some(&FRAG_START) => FrameKind::Start,
            Some(&FRAG_MIDDLE) => FrameKind::Middle,
            Some(&FRAG_END) => FrameKind::End,
            _ => FrameKind::Single,
        };
        let pending_command = self
            .partial
            .get(&can_id)
            .and_then(|p| p.bytes.first().copied());
        let expected_dlc = match kind {
            FrameKind::Single => usize::from(length) + 1,
            FrameKind::Start | FrameKind::Middle => 8,
            FrameKind::End => usize::from(length) + 2,
        };
        if data.len() != expected_dlc {
            return Err(ReassemblyError::LengthMismatch {
                id,
                kind,
                length,
                dlc: data.len(),
                expected_dlc,
                command: match kind {
                    FrameKind::Single => rest.first().copied(),
                    FrameKind::Start => rest.get(1).copied(),
                    FrameKind::Middle | FrameKind::End => pending_command,
                },
            });
        }
        let fragmentation = |problem, command| ReassemblyError::Fragmentation {
            id,
            problem,
            command,
        };
        match kind {
            FrameKind::Single => {
                if length == 0 {
                    return Err(ReassemblyError::NoCommand(id));
                }
                self.partial.remove(&can_id);
                Ok(Some(Message {
                    id,
                    bytes: rest.to_vec(),
                }))
            }
            FrameKind::Start => {
                let payload = rest.get(1..).unwrap_or_default();
                if usize::from(length) <= MAX_SINGLE_FRAME_LEN {
                    return Err(fragmentation(
                        FragmentProblem::StartTooShort(length),
                        payload.first().copied(),
                    ));
                }
                if let Some(&c) = payload.first()
                    && (FRAG_START..=FRAG_END).contains(&c)
                {
                    return Err(fragmentation(FragmentProblem::MarkerAsCommand(c), Some(c)));
                }
                let mut bytes = Vec::with_capacity(usize::from(length));
                bytes.extend_from_slice(payload);
                self.partial.insert(
                    can_id,
                    Partial {
                        d_len: length,
                        bytes,
                    },
                );
                Ok(None)
            }
            FrameKind::Middle | FrameKind::End => {
                let Some(partial) = self.partial.get_mut(&can_id) else {
                    return Err(fragmentation(FragmentProblem::NotStarted(kind), None));
                };
                let missing = partial.missing();
                if length != missing {
                    return Err(fragmentation(
                        FragmentProblem::CountMismatch {
                            kind,
                            announced: length,
                            missing,
                        },
                        pending_command,
                    ));
                }
                if kind == FrameKind::Middle && usize::from(missing) <= FRAGMENT_PAYLOAD {
                    return Err(fragmentation(
                        FragmentProblem::EndExpected(missing),
                        pending_command,
                    ));
                }
                partial
                    .bytes
                    .extend_from_slice(rest.get(1..).unwrap_or_default());
                if kind == FrameKind::Middle {
                    return Ok(None);
                }
                let bytes = self
                    .partial
                    .remove(&can_id)
                    .map(|p| p.bytes)
                    .unwrap_or_default();
                Ok(Some(Message { id, bytes }))
            }
        }
    }

    /// Whether a fragmented message from/to `id` is incomplete.
    pub fn is_pending(&self, id: SmpId) -> bool {
        self.partial.contains_key(&id.can_id())
    }

    /// How many fragmented messages are incomplete.
    pub fn pending(&self) -> usize {
        self.partial.len()
    }

    /// Drops all unfinished messages.
    pub fn clear(&mut self) {
        self.partial.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(id: u16, data: &[u8]) -> CanFrame {
        CanFrame::new(id, data).unwrap()
    }

    fn reassemble_all(frames: &[CanFrame]) -> Vec<Result<Option<Message>, ReassemblyError>> {
        let mut r = Reassembler::new();
        frames.iter().map(|fr| r.push(fr)).collect()
    }

    #[test]
    fn move_vel_with_current_is_two_fragments() {
        let msg = [0xB5, 0x00, 0x00, 0xF0, 0x41, 0x00, 0x00, 0x80, 0x3F];
        let frames = encode(12, Channel::Command, &msg).unwrap();
        assert_eq!(
            frames,
            [
                f(0x50C, &[0x09, 0x84, 0xB5, 0x00, 0x00, 0xF0, 0x41, 0x00]),
                f(0x50C, &[0x03, 0x86, 0x00, 0x80, 0x3F]),
            ]
        );
        let out = reassemble_all(&frames);
        assert_eq!(out[0], Ok(None));
        let m = out[1].clone().unwrap().unwrap();
        assert_eq!(m.bytes(), msg);
        assert_eq!(m.id(), SmpId::new(Channel::Command, 12));
        assert_eq!((m.command(), m.params().len()), (0xB5, 8));
    }

    #[test]
    fn seventeen_bytes_are_three_fragments() {
        let msg: Vec<u8> = (0..17).map(|i| if i == 0 { 0xB0 } else { i }).collect();
        let frames = encode(3, Channel::Command, &msg).unwrap();
        assert_eq!(
            frames,
            [
                f(0x503, &[0x11, 0x84, 0xB0, 1, 2, 3, 4, 5]),
                f(0x503, &[0x0B, 0x85, 6, 7, 8, 9, 10, 11]),
                f(0x503, &[0x05, 0x86, 12, 13, 14, 15, 16]),
            ]
        );
        let out = reassemble_all(&frames);
        assert_eq!(out[2].clone().unwrap().unwrap().bytes(), msg);
    }

    #[test]
    fn boundaries_of_fragmentation() {
        for len in 1..=MAX_MESSAGE_LEN {
            let mut msg = vec![0x95u8; len];
            msg[1..]
                .iter_mut()
                .enumerate()
                .for_each(|(i, b)| *b = i as u8);
            let frames = encode(7, Channel::Reply, &msg).unwrap();
            let expected_frames = if len <= 7 {
                1
            } else {
                1 + (len - 6).div_ceil(6)
            };
            assert_eq!(frames.len(), expected_frames, "len {len}");
            if len <= 7 {
                assert_eq!(frames[0].dlc(), len + 1);
            } else {
                assert!(frames[..frames.len() - 1].iter().all(|f| f.dlc() == 8));
                let last = frames[frames.len() - 1];
                assert_eq!(last.data()[1], FRAG_END);
                assert_eq!(usize::from(last.data()[0]) + 2, last.dlc());
            }
            let mut r = Reassembler::new();
            let (last, init) = frames.split_last().unwrap();
            for fr in init {
                assert_eq!(r.push(fr), Ok(None));
            }
            assert_eq!(r.push(last).unwrap().unwrap().bytes(), msg);
            assert_eq!(r.pending(), 0);
        }
        // D-Len 12: the last frame carries 6 bytes and has DLC 8.
        let frames = encode(1, Channel::Reply, &[0x80; 12]).unwrap();
        assert_eq!(frames[1].data()[..2], [0x06, FRAG_END]);
        assert_eq!(frames[1].dlc(), 8);
    }

    #[test]
    fn encode_refuses_what_it_cannot_frame() {
        assert_eq!(encode(1, Channel::Command, &[]), Err(EncodeError::Empty));
        assert_eq!(
            encode(1, Channel::Command, &[0x80; 256]),
            Err(EncodeError::TooLong(256))
        );
        assert_eq!(
            encode(1, Channel::Command, &[0x85, 1]),
            Err(EncodeError::FragmentMarker(0x85))
        );
        assert_eq!(
            EncodeError::FragmentMarker(0x84).to_string(),
            "0x84 FRAG_START cannot be a message's command: it is a fragment marker"
        );
        assert!(Message::new(SmpId::new(Channel::Reply, 1), vec![]).is_err());
    }

    #[test]
    fn length_faults_are_message_length_errors() {
        let mut r = Reassembler::new();
        let e = r.push(&f(0x50C, &[0x05, 0xB0, 0, 0, 0x20])).unwrap_err();
        assert_eq!(
            e,
            ReassemblyError::LengthMismatch {
                id: SmpId::new(Channel::Command, 12),
                kind: FrameKind::Single,
                length: 5,
                dlc: 5,
                expected_dlc: 6,
                command: Some(0xB0),
            }
        );
        assert_eq!(e.code(), Some(Code::INFO_MESSAGE_LENGTH));
        assert_eq!(e.command(), Some(0xB0));
        assert_eq!(
            e.to_string(),
            "0x50C (Command, module 12): Single frame with length byte 5 needs DLC 6, got DLC 5"
        );
        // Padding to DLC 8 is refused too.
        let e = r
            .push(&f(0x50C, &[0x01, 0x92, 0, 0, 0, 0, 0, 0]))
            .unwrap_err();
        assert_eq!(e.command(), Some(0x92));
        assert_eq!(
            r.push(&f(0x50C, &[])),
            Err(ReassemblyError::EmptyFrame(SmpId::new(
                Channel::Command,
                12
            )))
        );
        assert_eq!(
            r.push(&f(0x50C, &[0x00])),
            Err(ReassemblyError::NoCommand(SmpId::new(Channel::Command, 12)))
        );
        // A short FRAG_START.
        let e = r.push(&f(0x70C, &[0x0F, 0x84, 0x95, 1, 2])).unwrap_err();
        assert_eq!(
            (e.code(), e.command()),
            (Some(Code::INFO_MESSAGE_LENGTH), Some(0x95))
        );
        // FRAG_END whose count does not match its DLC.
        r.push(&f(0x70C, &[0x09, 0x84, 0x95, 1, 2, 3, 4, 5]))
            .unwrap();
        let e = r.push(&f(0x70C, &[0x03, 0x86, 1, 2])).unwrap_err();
        assert!(matches!(
            e,
            ReassemblyError::LengthMismatch {
                kind: FrameKind::End,
                expected_dlc: 5,
                command: Some(0x95),
                ..
            }
        ));
        assert!(!r.is_pending(SmpId::new(Channel::Reply, 12)));
    }

    #[test]
    fn broken_sequences_are_fragmentation_errors() {
        let start = f(0x70C, &[0x0F, 0x84, 0x95, 1, 2, 3, 4, 5]);
        let middle = f(0x70C, &[0x09, 0x85, 6, 7, 8, 9, 10, 11]);
        let end = f(0x70C, &[0x03, 0x86, 12, 13, 14]);
        let id = SmpId::new(Channel::Reply, 12);
        let problem = |frames: &[CanFrame]| {
            let mut r = Reassembler::new();
            let mut last = Ok(None);
            for fr in frames {
                last = r.push(fr);
            }
            match last {
                Err(ReassemblyError::Fragmentation {
                    problem, command, ..
                }) => {
                    assert!(!r.is_pending(id));
                    (problem, command)
                }
                other => panic!("expected a fragmentation error, got {other:?}"),
            }
        };
        assert_eq!(
            problem(&[middle]),
            (FragmentProblem::NotStarted(FrameKind::Middle), None)
        );
        assert_eq!(
            problem(&[end]),
            (FragmentProblem::NotStarted(FrameKind::End), None)
        );
        assert_eq!(
            problem(&[start, end]),
            (
                FragmentProblem::CountMismatch {
                    kind: FrameKind::End,
                    announced: 3,
                    missing: 9
                },
                Some(0x95)
            )
        );
        assert_eq!(
            problem(&[start, middle, middle]),
            (
                FragmentProblem::CountMismatch {
                    kind: FrameKind::Middle,
                    announced: 9,
                    missing: 3
                },
                Some(0x95)
            )
        );
        let short_start = f(0x70C, &[0x07, 0x84, 0x95, 1, 2, 3, 4, 5]);
        assert_eq!(
            problem(&[short_start]),
            (FragmentProblem::StartTooShort(7), Some(0x95))
        );
        let start12 = f(0x70C, &[0x0C, 0x84, 0x95, 1, 2, 3, 4, 5]);
        let middle6 = f(0x70C, &[0x06, 0x85, 6, 7, 8, 9, 10, 11]);
        assert_eq!(
            problem(&[start12, middle6]),
            (FragmentProblem::EndExpected(6), Some(0x95))
        );
        let marker_start = f(0x70C, &[0x09, 0x84, 0x85, 1, 2, 3, 4, 5]);
        assert_eq!(
            problem(&[marker_start]),
            (FragmentProblem::MarkerAsCommand(0x85), Some(0x85))
        );
        let e = Reassembler::new().push(&end).unwrap_err();
        assert_eq!(e.code(), Some(Code::ERROR_FRAGMENTATION));
        assert_eq!(
            e.to_string(),
            "0x70C (Reply, module 12): broken fragment sequence: End fragment without a FRAG_START before it"
        );
    }

    #[test]
    fn restarts_interleaving_and_separate_buffers() {
        let start = f(0x70C, &[0x0F, 0x84, 0x95, 1, 2, 3, 4, 5]);
        let middle = f(0x70C, &[0x09, 0x85, 6, 7, 8, 9, 10, 11]);
        let end = f(0x70C, &[0x03, 0x86, 12, 13, 14]);
        let mut r = Reassembler::new();
        // A new FRAG_START restarts.
        assert_eq!(r.push(&start), Ok(None));
        assert_eq!(r.push(&middle), Ok(None));
        assert_eq!(r.push(&start), Ok(None));
        assert_eq!(r.push(&middle), Ok(None));
        // Another module's frames and the error channel of the same module do not disturb.
        assert_eq!(
            r.push(&f(0x70B, &[0x0F, 0x84, 0x95, 0, 0, 0, 0, 0])),
            Ok(None)
        );
        let err = r.push(&f(0x30C, &[0x02, 0x88, 0xD9])).unwrap().unwrap();
        assert_eq!(err.bytes(), [0x88, 0xD9]);
        assert_eq!(r.pending(), 2);
        let m = r.push(&end).unwrap().unwrap();
        assert_eq!(
            m.bytes(),
            (0..15)
                .map(|i| if i == 0 { 0x95 } else { i })
                .collect::<Vec<u8>>()
        );
        assert_eq!(r.pending(), 1);
        // A single frame on an id with an unfinished message is delivered, the rest dropped.
        let single = r
            .push(&f(0x70B, &[0x03, 0x91, 0x4F, 0x4B]))
            .unwrap()
            .unwrap();
        assert_eq!(single.command(), 0x91);
        assert_eq!(r.pending(), 0);
        assert_eq!(
            r.push(&f(0x123, &[0x01, 0x91])),
            Err(ReassemblyError::NotSmp(0x123))
        );
        r.push(&start).unwrap();
        r.clear();
        assert_eq!(r.pending(), 0);
    }
}
