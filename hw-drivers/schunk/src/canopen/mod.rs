//! CANopen (CiA 301 communication profile, CiA 402 drive profile) as the Schunk drives of the
//! Care-O-bot 3.9 arm speak it: frame codecs and small state machines, no I/O, no threads, no
//! clocks (time is passed in). Hardware reference sections 1.4 (the Schunk personality) and 1.5
//! (CiA 301 / 402 essentials).
//!
//! | module | job |
//! |---|---|
//! | [`cob_id`] | node ids 1–127, classification of an 11-bit id into function code and node |
//! | [`nmt`] | NMT commands `[cs, node]` and the SYNC frame |
//! | [`heartbeat`] | heartbeat / boot-up frames and NMT states |
//! | [`sdo`] | SDO frames (expedited, segmented, abort), the client and server state machines |
//! | [`pdo`] | the Schunk PDO mapping: RPDO1, TPDO1, TPDO2 |
//! | [`emcy`] | emergency frames and their error codes |
//! | [`cia402`] | controlword, statusword, drive states, transitions 0–16, modes of operation |
//! | [`objects`] | indices of the objects the arm uses, interpolation period, supported modes |
//! | [`units`] | the ros_canopen default unit conversion (millidegree ↔ rad) |
//!
//! [`Message::decode`] classifies and decodes any frame met on the bus.

pub mod cia402;
pub mod cob_id;
pub mod emcy;
pub mod heartbeat;
pub mod nmt;
pub mod objects;
pub mod pdo;
pub mod sdo;
pub mod units;

use crate::frame::CanFrame;

pub use cob_id::{CobId, CobIdError, NodeId, NodeIdError, PdoNumber};

/// Why a frame could not be decoded as the CANopen message it was given as.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The frame's identifier is not the COB-ID of this kind of message.
    #[error("{what}: frame id {id:#05X} is not on this message's COB-ID")]
    WrongCobId { what: &'static str, id: u16 },
    /// The frame has the wrong number of data bytes.
    #[error("{what}: {len} data bytes, expected {expected}")]
    Length {
        what: &'static str,
        len: usize,
        expected: &'static str,
    },
    /// A field holds a value the protocol does not define.
    #[error("{what}: unknown value {value:#04X}")]
    UnknownValue { what: &'static str, value: u32 },
    /// The frame's identifier is not a CANopen COB-ID at all.
    #[error(transparent)]
    CobId(#[from] CobIdError),
    /// A node id in the data is out of range.
    #[error(transparent)]
    Node(#[from] NodeIdError),
}

/// Any CANopen frame, classified by its COB-ID and decoded (CiA 301 §7.2 / reference 1.5).
///
/// PDO contents depend on the mapping, so PDOs are handed on as frames: decode them with
/// [`pdo::Rpdo1`], [`pdo::Tpdo1`] or [`pdo::Tpdo2`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Message {
    /// NMT command from the master.
    Nmt(nmt::NmtFrame),
    /// SYNC, with its counter if it has one.
    Sync(nmt::Sync),
    /// TIME stamp (0x100): not decoded, the arm does not use it.
    Time(CanFrame),
    /// Emergency from `node`.
    Emcy { node: NodeId, emcy: emcy::Emcy },
    /// A process data object: `cob` says which PDO of which node.
    Pdo { cob: CobId, frame: CanFrame },
    /// SDO request (client → server) for `node`'s server.
    SdoRequest {
        node: NodeId,
        request: sdo::SdoRequest,
    },
    /// SDO response (server → client) from `node`'s server.
    SdoResponse {
        node: NodeId,
        response: sdo::SdoResponse,
    },
    /// Heartbeat or boot-up.
    Heartbeat(heartbeat::Heartbeat),
}

impl Message {
    /// Classifies `frame` by its COB-ID and decodes its data.
    pub fn decode(frame: &CanFrame) -> Result<Self, DecodeError> {
        let cob = CobId::from_raw(frame.id())?;
        Ok(match cob {
            CobId::Nmt => Message::Nmt(nmt::NmtFrame::from_frame(frame)?),
            CobId::Sync => Message::Sync(nmt::Sync::from_frame(frame)?),
            CobId::Time => Message::Time(*frame),
            CobId::Emcy(_) => {
                let (node, emcy) = emcy::Emcy::from_frame(frame)?;
                Message::Emcy { node, emcy }
            }
            CobId::Tpdo(..) | CobId::Rpdo(..) => Message::Pdo { cob, frame: *frame },
            CobId::SdoRx(_) => {
                let (node, request) = sdo::SdoRequest::from_frame(frame)?;
                Message::SdoRequest { node, request }
            }
            CobId::SdoTx(_) => {
                let (node, response) = sdo::SdoResponse::from_frame(frame)?;
                Message::SdoResponse { node, response }
            }
            CobId::Heartbeat(_) => Message::Heartbeat(heartbeat::Heartbeat::from_frame(frame)?),
        })
    }
}

/// A frame on a COB-ID this module computed, with at most 8 bytes: cannot fail.
fn frame(cob: CobId, data: &[u8]) -> CanFrame {
    match CanFrame::new(cob.raw(), data) {
        Ok(f) => f,
        // COB-IDs are at most 0x77F and every encoder writes at most 8 bytes.
        Err(e) => unreachable!("CANopen encoder built an invalid frame: {e}"),
    }
}

/// Checks that `data` has exactly `N` bytes and returns them as an array.
fn exact<const N: usize>(
    data: &[u8],
    what: &'static str,
    expected: &'static str,
) -> Result<[u8; N], DecodeError> {
    data.try_into().map_err(|_| DecodeError::Length {
        what,
        len: data.len(),
        expected,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn messages_are_classified_and_decoded() {
        let f = CanFrame::new(0x000, &[0x01, 0x05]).unwrap();
        assert!(matches!(Message::decode(&f), Ok(Message::Nmt(_))));
        let f = CanFrame::new(0x705, &[0x7F]).unwrap();
        assert!(matches!(Message::decode(&f), Ok(Message::Heartbeat(_))));
        let f = CanFrame::new(0x185, &[0; 8]).unwrap();
        assert!(matches!(
            Message::decode(&f),
            Ok(Message::Pdo {
                cob: CobId::Tpdo(PdoNumber::Pdo1, _),
                ..
            })
        ));
        let f = CanFrame::new(0x585, &[0x60, 0x40, 0x60, 0, 0, 0, 0, 0]).unwrap();
        assert!(matches!(
            Message::decode(&f),
            Ok(Message::SdoResponse { .. })
        ));
        let f = CanFrame::new(0x001, &[]).unwrap();
        assert_eq!(
            Message::decode(&f),
            Err(DecodeError::CobId(CobIdError::Unassigned(0x001)))
        );
    }

    proptest! {
        #[test]
        fn decoding_any_frame_never_panics(
            id in 0u16..=0x7FF,
            data in proptest::collection::vec(any::<u8>(), 0..=8),
        ) {
            let f = CanFrame::new(id, &data).unwrap();
            let _ = Message::decode(&f);
            let _ = CobId::from_raw(id);
            let _ = nmt::NmtFrame::from_frame(&f);
            let _ = nmt::Sync::from_frame(&f);
            let _ = heartbeat::Heartbeat::from_frame(&f);
            let _ = emcy::Emcy::from_frame(&f);
            let _ = sdo::SdoRequest::from_frame(&f);
            let _ = sdo::SdoResponse::from_frame(&f);
            use pdo::MappedPdo;
            let _ = pdo::Rpdo1::from_frame(&f);
            let _ = pdo::Tpdo1::from_frame(&f);
            let _ = pdo::Tpdo2::from_frame(&f);
            let _ = sdo::SdoRequest::from_bytes(&data);
            let _ = sdo::SdoResponse::from_bytes(&data);
        }
    }
}
