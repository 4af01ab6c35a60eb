//! Service data objects: expedited and segmented transfers and aborts (CiA 301 §7.2.4; reference
//! 1.5 "SDO"). Byte 0 is the command, bytes 1–2 the index, byte 3 the sub-index, 4–7 data; every
//! SDO frame has 8 data bytes. Requests go client → server on 0x600 + node, responses server →
//! client on 0x580 + node.
//!
//! * [`SdoRequest`] / [`SdoResponse`]: the frames, both directions;
//! * [`AbortCode`]: abort codes, named ones and any other;
//! * [`client::SdoClient`]: the master's side of a transfer with one node;
//! * [`server::SdoServer`] with an [`server::ObjectDictionary`]: the drive's side, for the
//!   emulator.

pub mod client;
pub mod server;
#[cfg(test)]
mod transfer_tests;

use std::fmt;

use super::{CobId, DecodeError, NodeId, exact, frame};
use crate::frame::CanFrame;

pub use client::{SdoClient, SdoClientError, SdoClientEvent, SdoFailure};
pub use server::{Access, MemoryDictionary, ObjectDictionary, SdoServer};

/// An object dictionary address: index and sub-index (the SDO "multiplexer").
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ObjectAddr {
    /// The object's index (bytes 1–2).
    pub index: u16,
    /// The sub-index (byte 3).
    pub sub: u8,
}

impl ObjectAddr {
    /// Index `index`, sub-index `sub`.
    pub const fn new(index: u16, sub: u8) -> Self {
        Self { index, sub }
    }

    /// Bytes 1–3 of an SDO frame.
    const fn bytes(self) -> [u8; 3] {
        let [lo, hi] = self.index.to_le_bytes();
        [lo, hi, self.sub]
    }

    /// From bytes 1–3 of an SDO frame.
    const fn from_frame_bytes(d: &[u8; 8]) -> Self {
        Self {
            index: u16::from_le_bytes([d[1], d[2]]),
            sub: d[3],
        }
    }
}

impl fmt::Display for ObjectAddr {
    /// `0x6064:00`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#06X}:{:02X}", self.index, self.sub)
    }
}

/// An SDO abort code (CiA 301 Table 22). Any 32-bit value is carried; the codes of reference 1.5
/// and the others this crate sends are named.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct AbortCode(pub u32);

impl AbortCode {
    /// 0x05030000: toggle bit not alternated (CiA 301).
    pub const TOGGLE_NOT_ALTERNATED: Self = Self(0x0503_0000);
    /// 0x05040000: SDO protocol timed out.
    pub const PROTOCOL_TIMED_OUT: Self = Self(0x0504_0000);
    /// 0x05040001: client/server command specifier not valid or unknown.
    pub const COMMAND_UNKNOWN: Self = Self(0x0504_0001);
    /// 0x05040005: out of memory (CiA 301).
    pub const OUT_OF_MEMORY: Self = Self(0x0504_0005);
    /// 0x06010000: unsupported access to an object (CiA 301).
    pub const UNSUPPORTED_ACCESS: Self = Self(0x0601_0000);
    /// 0x06010001: attempt to read a write-only object (CiA 301).
    pub const READ_WRITE_ONLY: Self = Self(0x0601_0001);
    /// 0x06010002: attempt to write a read-only object.
    pub const WRITE_READ_ONLY: Self = Self(0x0601_0002);
    /// 0x06020000: object does not exist in the object dictionary.
    pub const OBJECT_DOES_NOT_EXIST: Self = Self(0x0602_0000);
    /// 0x06070010: data type does not match, length of service parameter does not match
    /// (CiA 301).
    pub const LENGTH_MISMATCH: Self = Self(0x0607_0010);
    /// 0x06070012: data type does not match, length of service parameter too high (CiA 301).
    pub const LENGTH_TOO_HIGH: Self = Self(0x0607_0012);
    /// 0x06070013: data type does not match, length of service parameter too low (CiA 301).
    pub const LENGTH_TOO_LOW: Self = Self(0x0607_0013);
    /// 0x06090011: sub-index does not exist.
    pub const SUB_INDEX_DOES_NOT_EXIST: Self = Self(0x0609_0011);
    /// 0x06090030: invalid value for parameter (value range exceeded).
    pub const VALUE_RANGE_EXCEEDED: Self = Self(0x0609_0030);
    /// 0x08000000: general error (CiA 301).
    pub const GENERAL_ERROR: Self = Self(0x0800_0000);
    /// 0x08000022: data cannot be transferred because of the present device state.
    pub const NOT_IN_DEVICE_STATE: Self = Self(0x0800_0022);

    /// Every named code.
    pub const NAMED: [Self; 15] = [
        Self::TOGGLE_NOT_ALTERNATED,
        Self::PROTOCOL_TIMED_OUT,
        Self::COMMAND_UNKNOWN,
        Self::OUT_OF_MEMORY,
        Self::UNSUPPORTED_ACCESS,
        Self::READ_WRITE_ONLY,
        Self::WRITE_READ_ONLY,
        Self::OBJECT_DOES_NOT_EXIST,
        Self::LENGTH_MISMATCH,
        Self::LENGTH_TOO_HIGH,
        Self::LENGTH_TOO_LOW,
        Self::SUB_INDEX_DOES_NOT_EXIST,
        Self::VALUE_RANGE_EXCEEDED,
        Self::GENERAL_ERROR,
        Self::NOT_IN_DEVICE_STATE,
    ];

    /// What a named code means.
    pub const fn name(self) -> Option<&'static str> {
        Some(match self.0 {
            0x0503_0000 => "toggle bit not alternated",
            0x0504_0000 => "SDO protocol timed out",
            0x0504_0001 => "command specifier not valid or unknown",
            0x0504_0005 => "out of memory",
            0x0601_0000 => "unsupported access to an object",
            0x0601_0001 => "attempt to read a write-only object",
            0x0601_0002 => "attempt to write a read-only object",
            0x0602_0000 => "object does not exist in the object dictionary",
            0x0607_0010 => "data type or length does not match",
            0x0607_0012 => "data type does not match, length too high",
            0x0607_0013 => "data type does not match, length too low",
            0x0609_0011 => "sub-index does not exist",
            0x0609_0030 => "value range of parameter exceeded",
            0x0800_0000 => "general error",
            0x0800_0022 => "not possible in the present device state",
            _ => return None,
        })
    }
}

impl fmt::Display for AbortCode {
    /// `0x06020000 (object does not exist in the object dictionary)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:#010X} ({})",
            self.0,
            self.name().unwrap_or("unknown abort code")
        )
    }
}

/// 1–4 data bytes of an expedited transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ExpeditedData {
    buf: [u8; 4],
    len: u8,
}

impl ExpeditedData {
    /// `data` if it has 1–4 bytes.
    pub fn new(data: &[u8]) -> Result<Self, DataLenError> {
        let mut buf = [0; 4];
        match buf.get_mut(..data.len()) {
            Some(dst) if !data.is_empty() => {
                dst.copy_from_slice(data);
                Ok(Self {
                    buf,
                    len: data.len() as u8,
                })
            }
            _ => Err(DataLenError {
                what: "expedited SDO data",
                len: data.len(),
                range: "1–4",
            }),
        }
    }

    /// The bytes.
    pub fn as_slice(&self) -> &[u8] {
        &self.buf[..usize::from(self.len)]
    }
}

/// 0–7 data bytes of one SDO segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SegmentData {
    buf: [u8; 7],
    len: u8,
}

impl SegmentData {
    /// `data` if it has at most 7 bytes.
    pub fn new(data: &[u8]) -> Result<Self, DataLenError> {
        let mut buf = [0; 7];
        match buf.get_mut(..data.len()) {
            Some(dst) => {
                dst.copy_from_slice(data);
                Ok(Self {
                    buf,
                    len: data.len() as u8,
                })
            }
            None => Err(DataLenError {
                what: "SDO segment data",
                len: data.len(),
                range: "0–7",
            }),
        }
    }

    /// The bytes.
    pub fn as_slice(&self) -> &[u8] {
        &self.buf[..usize::from(self.len)]
    }

    /// The first 7 bytes of `data` (all of them if fewer).
    pub fn first_of(data: &[u8]) -> Self {
        let chunk = data.get(..7).unwrap_or(data);
        let mut s = Self::default();
        if let Some(dst) = s.buf.get_mut(..chunk.len()) {
            dst.copy_from_slice(chunk);
            s.len = chunk.len() as u8;
        }
        s
    }

    /// The segment's bytes: the first `len` of `d[1..8]`.
    fn from_frame_bytes(d: &[u8; 8], len: usize) -> Self {
        let mut s = Self::default();
        if let (Some(dst), Some(src)) = (s.buf.get_mut(..len), d.get(1..1 + len)) {
            dst.copy_from_slice(src);
            s.len = len as u8;
        }
        s
    }
}

/// Data of the wrong length for an SDO field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{what}: {len} bytes, must be {range}")]
pub struct DataLenError {
    /// Which field.
    pub what: &'static str,
    /// The length given.
    pub len: usize,
    /// The lengths allowed.
    pub range: &'static str,
}

/// An SDO request, client → server on 0x600 + node (reference 1.5 SDO table, "request" column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SdoRequest {
    /// Expedited download (write) of 4 / 3 / 2 / 1 bytes: `0x23` / `0x27` / `0x2B` / `0x2F`.
    DownloadExpedited {
        addr: ObjectAddr,
        data: ExpeditedData,
    },
    /// Segmented download initiate: `0x21` with the size in bytes 4–7 (`0x20`: size not
    /// indicated).
    DownloadInitiate { addr: ObjectAddr, size: Option<u32> },
    /// Download segment `0x00 | t | n<<1 | c`: toggle `t` (0x10), `n` unused bytes, `c` last
    /// (0x01).
    DownloadSegment {
        toggle: bool,
        data: SegmentData,
        last: bool,
    },
    /// Upload (read) initiate: `0x40`.
    UploadInitiate { addr: ObjectAddr },
    /// Upload segment request: `0x60 | t`.
    UploadSegment { toggle: bool },
    /// Abort: `0x80`, the code in bytes 4–7.
    Abort { addr: ObjectAddr, code: AbortCode },
}

/// An SDO response, server → client on 0x580 + node (reference 1.5 SDO table, "response" column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SdoResponse {
    /// Download initiate response (expedited or segmented): `0x60`.
    DownloadInitiate { addr: ObjectAddr },
    /// Download segment response: `0x20 | t`.
    DownloadSegment { toggle: bool },
    /// Expedited upload of 4 / 3 / 2 / 1 bytes: `0x43` / `0x47` / `0x4B` / `0x4F`.
    UploadExpedited {
        addr: ObjectAddr,
        data: ExpeditedData,
    },
    /// Segmented upload initiate: `0x41` with the size in bytes 4–7 (`0x40`: size not
    /// indicated).
    UploadInitiate { addr: ObjectAddr, size: Option<u32> },
    /// Upload segment `0x00 | t | n<<1 | c`.
    UploadSegment {
        toggle: bool,
        data: SegmentData,
        last: bool,
    },
    /// Abort: `0x80`, the code in bytes 4–7.
    Abort { addr: ObjectAddr, code: AbortCode },
}

const TOGGLE: u8 = 0x10;

/// `cmd, index, sub, d0..d3`.
fn with_addr(cmd: u8, addr: ObjectAddr, data: [u8; 4]) -> [u8; 8] {
    let [i0, i1, s] = addr.bytes();
    let [d0, d1, d2, d3] = data;
    [cmd, i0, i1, s, d0, d1, d2, d3]
}

/// An expedited initiate: `base | (4 - len) << 2 | e | s`.
fn expedited(base: u8, addr: ObjectAddr, data: &ExpeditedData) -> [u8; 8] {
    let n = 4 - data.len;
    with_addr(base | n << 2 | 0x03, addr, data.buf)
}

/// A segment: `base | t | n << 1 | c`, the data in bytes 1–7.
fn segment(base: u8, toggle: bool, data: &SegmentData, last: bool) -> [u8; 8] {
    let n = 7 - data.len;
    let cmd = base | if toggle { TOGGLE } else { 0 } | n << 1 | u8::from(last);
    let [d0, d1, d2, d3, d4, d5, d6] = data.buf;
    [cmd, d0, d1, d2, d3, d4, d5, d6]
}

/// A segmented initiate: `base | s`, the size in bytes 4–7.
fn sized(base: u8, addr: ObjectAddr, size: Option<u32>) -> [u8; 8] {
    match size {
        Some(size) => with_addr(base | 0x01, addr, size.to_le_bytes()),
        None => with_addr(base, addr, [0; 4]),
    }
}

fn u32_at_4(d: &[u8; 8]) -> u32 {
    u32::from_le_bytes([d[4], d[5], d[6], d[7]])
}

/// The data of an expedited initiate: `4 - n` bytes if the size is indicated (`s`), else 4.
fn expedited_data(d: &[u8; 8]) -> ExpeditedData {
    let len = if d[0] & 0x01 != 0 {
        4 - usize::from((d[0] >> 2) & 0x03)
    } else {
        4
    };
    let mut buf = [0; 4];
    if let (Some(dst), Some(src)) = (buf.get_mut(..len), d.get(4..4 + len)) {
        dst.copy_from_slice(src);
    }
    ExpeditedData {
        buf,
        len: len as u8,
    }
}

/// A segment's fields: toggle, data (`7 - n` bytes), last.
fn segment_fields(d: &[u8; 8]) -> (bool, SegmentData, bool) {
    let n = usize::from((d[0] >> 1) & 0x07);
    (
        d[0] & TOGGLE != 0,
        SegmentData::from_frame_bytes(d, 7 - n),
        d[0] & 0x01 != 0,
    )
}

fn size_field(d: &[u8; 8]) -> Option<u32> {
    (d[0] & 0x01 != 0).then(|| u32_at_4(d))
}

fn sdo_bytes(data: &[u8], what: &'static str) -> Result<[u8; 8], DecodeError> {
    exact::<8>(data, what, "8")
}

impl SdoRequest {
    const WHAT: &'static str = "SDO request";

    /// The 8 data bytes.
    pub fn to_bytes(&self) -> [u8; 8] {
        match self {
            Self::DownloadExpedited { addr, data } => expedited(0x20, *addr, data),
            Self::DownloadInitiate { addr, size } => sized(0x20, *addr, *size),
            Self::DownloadSegment { toggle, data, last } => segment(0x00, *toggle, data, *last),
            Self::UploadInitiate { addr } => with_addr(0x40, *addr, [0; 4]),
            Self::UploadSegment { toggle } => {
                [0x60 | if *toggle { TOGGLE } else { 0 }, 0, 0, 0, 0, 0, 0, 0]
            }
            Self::Abort { addr, code } => with_addr(0x80, *addr, code.0.to_le_bytes()),
        }
    }

    /// Decodes 8 data bytes by the client command specifier (bits 7–5 of byte 0); reserved bits
    /// are ignored. Block transfers (specifiers 5, 6) and 7 are unknown commands.
    pub fn from_bytes(data: &[u8]) -> Result<Self, DecodeError> {
        let d = sdo_bytes(data, Self::WHAT)?;
        let addr = ObjectAddr::from_frame_bytes(&d);
        Ok(match d[0] >> 5 {
            0 => {
                let (toggle, data, last) = segment_fields(&d);
                Self::DownloadSegment { toggle, data, last }
            }
            1 if d[0] & 0x02 != 0 => Self::DownloadExpedited {
                addr,
                data: expedited_data(&d),
            },
            1 => Self::DownloadInitiate {
                addr,
                size: size_field(&d),
            },
            2 => Self::UploadInitiate { addr },
            3 => Self::UploadSegment {
                toggle: d[0] & TOGGLE != 0,
            },
            4 => Self::Abort {
                addr,
                code: AbortCode(u32_at_4(&d)),
            },
            _ => {
                return Err(DecodeError::UnknownValue {
                    what: "SDO client command specifier",
                    value: u32::from(d[0]),
                });
            }
        })
    }

    /// The frame to `node`'s server (0x600 + node).
    pub fn to_frame(&self, node: NodeId) -> CanFrame {
        frame(CobId::SdoRx(node), &self.to_bytes())
    }

    /// Decodes a frame on 0x600 + node: the server's node and the request.
    pub fn from_frame(f: &CanFrame) -> Result<(NodeId, Self), DecodeError> {
        let Ok(CobId::SdoRx(node)) = CobId::from_raw(f.id()) else {
            return Err(DecodeError::WrongCobId {
                what: Self::WHAT,
                id: f.id(),
            });
        };
        Ok((node, Self::from_bytes(f.data())?))
    }
}

impl SdoResponse {
    const WHAT: &'static str = "SDO response";

    /// The 8 data bytes.
    pub fn to_bytes(&self) -> [u8; 8] {
        match self {
            Self::DownloadInitiate { addr } => with_addr(0x60, *addr, [0; 4]),
            Self::DownloadSegment { toggle } => {
                [0x20 | if *toggle { TOGGLE } else { 0 }, 0, 0, 0, 0, 0, 0, 0]
            }
            Self::UploadExpedited { addr, data } => expedited(0x40, *addr, data),
            Self::UploadInitiate { addr, size } => sized(0x40, *addr, *size),
            Self::UploadSegment { toggle, data, last } => segment(0x00, *toggle, data, *last),
            Self::Abort { addr, code } => with_addr(0x80, *addr, code.0.to_le_bytes()),
        }
    }

    /// Decodes 8 data bytes by the server command specifier (bits 7–5 of byte 0); reserved bits
    /// are ignored. Block transfers (specifiers 5, 6) and 7 are unknown commands.
    pub fn from_bytes(data: &[u8]) -> Result<Self, DecodeError> {
        let d = sdo_bytes(data, Self::WHAT)?;
        let addr = ObjectAddr::from_frame_bytes(&d);
        Ok(match d[0] >> 5 {
            0 => {
                let (toggle, data, last) = segment_fields(&d);
                Self::UploadSegment { toggle, data, last }
            }
            1 => Self::DownloadSegment {
                toggle: d[0] & TOGGLE != 0,
            },
            2 if d[0] & 0x02 != 0 => Self::UploadExpedited {
                addr,
                data: expedited_data(&d),
            },
            2 => Self::UploadInitiate {
                addr,
                size: size_field(&d),
            },
            3 => Self::DownloadInitiate { addr },
            4 => Self::Abort {
                addr,
                code: AbortCode(u32_at_4(&d)),
            },
            _ => {
                return Err(DecodeError::UnknownValue {
                    what: "SDO server command specifier",
                    value: u32::from(d[0]),
                });
            }
        })
    }

    /// The frame from `node`'s server (0x580 + node).
    pub fn to_frame(&self, node: NodeId) -> CanFrame {
        frame(CobId::SdoTx(node), &self.to_bytes())
    }

    /// Decodes a frame on 0x580 + node: the server's node and the response.
    pub fn from_frame(f: &CanFrame) -> Result<(NodeId, Self), DecodeError> {
        let Ok(CobId::SdoTx(node)) = CobId::from_raw(f.id()) else {
            return Err(DecodeError::WrongCobId {
                what: Self::WHAT,
                id: f.id(),
            });
        };
        Ok((node, Self::from_bytes(f.data())?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const A: ObjectAddr = ObjectAddr::new(0x6064, 0x02);

    fn ex(d: &[u8]) -> ExpeditedData {
        ExpeditedData::new(d).unwrap()
    }
    fn seg(d: &[u8]) -> SegmentData {
        SegmentData::new(d).unwrap()
    }

    /// Every command byte of the reference table, both ways.
    #[test]
    fn request_bytes_are_exact() {
        let cases: [(SdoRequest, [u8; 8]); 14] = [
            (
                SdoRequest::DownloadExpedited {
                    addr: A,
                    data: ex(&[1, 2, 3, 4]),
                },
                [0x23, 0x64, 0x60, 0x02, 1, 2, 3, 4],
            ),
            (
                SdoRequest::DownloadExpedited {
                    addr: A,
                    data: ex(&[1, 2, 3]),
                },
                [0x27, 0x64, 0x60, 0x02, 1, 2, 3, 0],
            ),
            (
                SdoRequest::DownloadExpedited {
                    addr: A,
                    data: ex(&[1, 2]),
                },
                [0x2B, 0x64, 0x60, 0x02, 1, 2, 0, 0],
            ),
            (
                SdoRequest::DownloadExpedited {
                    addr: A,
                    data: ex(&[1]),
                },
                [0x2F, 0x64, 0x60, 0x02, 1, 0, 0, 0],
            ),
            (
                SdoRequest::DownloadInitiate {
                    addr: A,
                    size: Some(20),
                },
                [0x21, 0x64, 0x60, 0x02, 20, 0, 0, 0],
            ),
            (
                SdoRequest::DownloadInitiate {
                    addr: A,
                    size: None,
                },
                [0x20, 0x64, 0x60, 0x02, 0, 0, 0, 0],
            ),
            (
                SdoRequest::DownloadSegment {
                    toggle: false,
                    data: seg(&[1, 2, 3, 4, 5, 6, 7]),
                    last: false,
                },
                [0x00, 1, 2, 3, 4, 5, 6, 7],
            ),
            (
                SdoRequest::DownloadSegment {
                    toggle: true,
                    data: seg(&[1, 2, 3, 4, 5, 6, 7]),
                    last: false,
                },
                [0x10, 1, 2, 3, 4, 5, 6, 7],
            ),
            (
                // 6 bytes of 20 left: n = 1 unused, last.
                SdoRequest::DownloadSegment {
                    toggle: false,
                    data: seg(&[1, 2, 3, 4, 5, 6]),
                    last: true,
                },
                [0x03, 1, 2, 3, 4, 5, 6, 0],
            ),
            (
                SdoRequest::DownloadSegment {
                    toggle: true,
                    data: seg(&[9]),
                    last: true,
                },
                [0x1D, 9, 0, 0, 0, 0, 0, 0],
            ),
            (
                SdoRequest::UploadInitiate { addr: A },
                [0x40, 0x64, 0x60, 0x02, 0, 0, 0, 0],
            ),
            (
                SdoRequest::UploadSegment { toggle: false },
                [0x60, 0, 0, 0, 0, 0, 0, 0],
            ),
            (
                SdoRequest::UploadSegment { toggle: true },
                [0x70, 0, 0, 0, 0, 0, 0, 0],
            ),
            (
                SdoRequest::Abort {
                    addr: A,
                    code: AbortCode::PROTOCOL_TIMED_OUT,
                },
                [0x80, 0x64, 0x60, 0x02, 0x00, 0x00, 0x04, 0x05],
            ),
        ];
        let node = NodeId::new(3).unwrap();
        for (req, bytes) in cases {
            assert_eq!(req.to_bytes(), bytes, "{req:?}");
            assert_eq!(SdoRequest::from_bytes(&bytes), Ok(req), "{bytes:02X?}");
            let f = req.to_frame(node);
            assert_eq!((f.id(), f.data()), (0x603, &bytes[..]));
            assert_eq!(SdoRequest::from_frame(&f), Ok((node, req)));
        }
    }

    #[test]
    fn response_bytes_are_exact() {
        let cases: [(SdoResponse, [u8; 8]); 13] = [
            (
                SdoResponse::DownloadInitiate { addr: A },
                [0x60, 0x64, 0x60, 0x02, 0, 0, 0, 0],
            ),
            (
                SdoResponse::DownloadSegment { toggle: false },
                [0x20, 0, 0, 0, 0, 0, 0, 0],
            ),
            (
                SdoResponse::DownloadSegment { toggle: true },
                [0x30, 0, 0, 0, 0, 0, 0, 0],
            ),
            (
                SdoResponse::UploadExpedited {
                    addr: A,
                    data: ex(&[1, 2, 3, 4]),
                },
                [0x43, 0x64, 0x60, 0x02, 1, 2, 3, 4],
            ),
            (
                SdoResponse::UploadExpedited {
                    addr: A,
                    data: ex(&[1, 2, 3]),
                },
                [0x47, 0x64, 0x60, 0x02, 1, 2, 3, 0],
            ),
            (
                SdoResponse::UploadExpedited {
                    addr: A,
                    data: ex(&[1, 2]),
                },
                [0x4B, 0x64, 0x60, 0x02, 1, 2, 0, 0],
            ),
            (
                SdoResponse::UploadExpedited {
                    addr: A,
                    data: ex(&[1]),
                },
                [0x4F, 0x64, 0x60, 0x02, 1, 0, 0, 0],
            ),
            (
                SdoResponse::UploadInitiate {
                    addr: A,
                    size: Some(0x0102_0304),
                },
                [0x41, 0x64, 0x60, 0x02, 4, 3, 2, 1],
            ),
            (
                SdoResponse::UploadInitiate {
                    addr: A,
                    size: None,
                },
                [0x40, 0x64, 0x60, 0x02, 0, 0, 0, 0],
            ),
            (
                SdoResponse::UploadSegment {
                    toggle: false,
                    data: seg(&[1, 2, 3, 4, 5, 6, 7]),
                    last: false,
                },
                [0x00, 1, 2, 3, 4, 5, 6, 7],
            ),
            (
                SdoResponse::UploadSegment {
                    toggle: true,
                    data: seg(&[1, 2, 3, 4, 5, 6]),
                    last: true,
                },
                [0x13, 1, 2, 3, 4, 5, 6, 0],
            ),
            (
                SdoResponse::UploadSegment {
                    toggle: false,
                    data: seg(&[]),
                    last: true,
                },
                [0x0F, 0, 0, 0, 0, 0, 0, 0],
            ),
            (
                SdoResponse::Abort {
                    addr: A,
                    code: AbortCode::OBJECT_DOES_NOT_EXIST,
                },
                [0x80, 0x64, 0x60, 0x02, 0x00, 0x00, 0x02, 0x06],
            ),
        ];
        let node = NodeId::new(127).unwrap();
        for (resp, bytes) in cases {
            assert_eq!(resp.to_bytes(), bytes, "{resp:?}");
            assert_eq!(SdoResponse::from_bytes(&bytes), Ok(resp), "{bytes:02X?}");
            let f = resp.to_frame(node);
            assert_eq!((f.id(), f.data()), (0x5FF, &bytes[..]));
            assert_eq!(SdoResponse::from_frame(&f), Ok((node, resp)));
        }
    }

    #[test]
    fn lenient_decoding_of_what_other_stacks_send() {
        // Expedited without size indicated: 4 bytes.
        assert_eq!(
            SdoRequest::from_bytes(&[0x22, 0x64, 0x60, 0, 1, 2, 3, 4]),
            Ok(SdoRequest::DownloadExpedited {
                addr: ObjectAddr::new(0x6064, 0),
                data: ex(&[1, 2, 3, 4])
            })
        );
        assert_eq!(
            SdoResponse::from_bytes(&[0x42, 0x64, 0x60, 0, 1, 2, 3, 4]),
            Ok(SdoResponse::UploadExpedited {
                addr: ObjectAddr::new(0x6064, 0),
                data: ex(&[1, 2, 3, 4])
            })
        );
    }

    #[test]
    fn bad_sdo_frames_are_refused() {
        for cmd in [0xA0u8, 0xC0, 0xE0, 0xA4] {
            let e = SdoRequest::from_bytes(&[cmd, 0, 0, 0, 0, 0, 0, 0]).unwrap_err();
            assert_eq!(
                e,
                DecodeError::UnknownValue {
                    what: "SDO client command specifier",
                    value: cmd.into()
                }
            );
            assert!(SdoResponse::from_bytes(&[cmd, 0, 0, 0, 0, 0, 0, 0]).is_err());
        }
        assert_eq!(
            SdoRequest::from_bytes(&[0x40, 0, 0, 0])
                .unwrap_err()
                .to_string(),
            "SDO request: 4 data bytes, expected 8"
        );
        let f = CanFrame::new(0x583, &[0x40, 0, 0, 0, 0, 0, 0, 0]).unwrap();
        assert!(matches!(
            SdoRequest::from_frame(&f),
            Err(DecodeError::WrongCobId { id: 0x583, .. })
        ));
        assert!(ExpeditedData::new(&[]).is_err());
        assert_eq!(
            ExpeditedData::new(&[0; 5]).unwrap_err().to_string(),
            "expedited SDO data: 5 bytes, must be 1–4"
        );
        assert!(SegmentData::new(&[0; 8]).is_err());
        assert_eq!(SegmentData::first_of(&[1; 9]).as_slice(), &[1; 7]);
        assert_eq!(SegmentData::first_of(&[1, 2]).as_slice(), &[1, 2]);
    }

    #[test]
    fn abort_codes() {
        let expected: [(u32, &str); 7] = [
            (0x0504_0000, "SDO protocol timed out"),
            (0x0504_0001, "command specifier not valid or unknown"),
            (0x0601_0002, "attempt to write a read-only object"),
            (
                0x0602_0000,
                "object does not exist in the object dictionary",
            ),
            (0x0609_0011, "sub-index does not exist"),
            (0x0609_0030, "value range of parameter exceeded"),
            (0x0800_0022, "not possible in the present device state"),
        ];
        for (code, name) in expected {
            assert_eq!(AbortCode(code).name(), Some(name));
            assert!(AbortCode::NAMED.contains(&AbortCode(code)));
        }
        for code in AbortCode::NAMED {
            assert!(code.name().is_some());
        }
        assert_eq!(
            AbortCode::SUB_INDEX_DOES_NOT_EXIST.to_string(),
            "0x06090011 (sub-index does not exist)"
        );
        // Unknown codes are kept.
        let r = SdoResponse::from_bytes(&[0x80, 0, 0x20, 1, 0x78, 0x56, 0x34, 0x12]).unwrap();
        assert_eq!(
            r,
            SdoResponse::Abort {
                addr: ObjectAddr::new(0x2000, 1),
                code: AbortCode(0x1234_5678)
            }
        );
        assert_eq!(
            AbortCode(0x1234_5678).to_string(),
            "0x12345678 (unknown abort code)"
        );
        assert_eq!(ObjectAddr::new(0x60C1, 1).to_string(), "0x60C1:01");
    }

    fn addr() -> impl Strategy<Value = ObjectAddr> {
        (any::<u16>(), any::<u8>()).prop_map(|(i, s)| ObjectAddr::new(i, s))
    }
    fn expedited_data() -> impl Strategy<Value = ExpeditedData> {
        proptest::collection::vec(any::<u8>(), 1..=4).prop_map(|v| ex(&v))
    }
    fn segment_data() -> impl Strategy<Value = SegmentData> {
        proptest::collection::vec(any::<u8>(), 0..=7).prop_map(|v| seg(&v))
    }

    fn request() -> impl Strategy<Value = SdoRequest> {
        prop_oneof![
            (addr(), expedited_data())
                .prop_map(|(addr, data)| SdoRequest::DownloadExpedited { addr, data }),
            (addr(), proptest::option::of(any::<u32>()))
                .prop_map(|(addr, size)| SdoRequest::DownloadInitiate { addr, size }),
            (any::<bool>(), segment_data(), any::<bool>()).prop_map(|(toggle, data, last)| {
                SdoRequest::DownloadSegment { toggle, data, last }
            }),
            addr().prop_map(|addr| SdoRequest::UploadInitiate { addr }),
            any::<bool>().prop_map(|toggle| SdoRequest::UploadSegment { toggle }),
            (addr(), any::<u32>()).prop_map(|(addr, c)| SdoRequest::Abort {
                addr,
                code: AbortCode(c)
            }),
        ]
    }

    fn response() -> impl Strategy<Value = SdoResponse> {
        prop_oneof![
            addr().prop_map(|addr| SdoResponse::DownloadInitiate { addr }),
            any::<bool>().prop_map(|toggle| SdoResponse::DownloadSegment { toggle }),
            (addr(), expedited_data())
                .prop_map(|(addr, data)| SdoResponse::UploadExpedited { addr, data }),
            (addr(), proptest::option::of(any::<u32>()))
                .prop_map(|(addr, size)| SdoResponse::UploadInitiate { addr, size }),
            (any::<bool>(), segment_data(), any::<bool>())
                .prop_map(|(toggle, data, last)| SdoResponse::UploadSegment { toggle, data, last }),
            (addr(), any::<u32>()).prop_map(|(addr, c)| SdoResponse::Abort {
                addr,
                code: AbortCode(c)
            }),
        ]
    }

    proptest! {
        #[test]
        fn requests_round_trip(req in request(), id in 1u8..=127) {
            let node = NodeId::new(id).unwrap();
            prop_assert_eq!(SdoRequest::from_frame(&req.to_frame(node)), Ok((node, req)));
        }

        #[test]
        fn responses_round_trip(resp in response(), id in 1u8..=127) {
            let node = NodeId::new(id).unwrap();
            prop_assert_eq!(SdoResponse::from_frame(&resp.to_frame(node)), Ok((node, resp)));
        }

        #[test]
        fn any_bytes_decode_or_fail_cleanly(data in proptest::collection::vec(any::<u8>(), 0..=8)) {
            if let Ok(r) = SdoRequest::from_bytes(&data) {
                // What decodes re-encodes to a frame that decodes the same.
                prop_assert_eq!(SdoRequest::from_bytes(&r.to_bytes()), Ok(r));
            }
            if let Ok(r) = SdoResponse::from_bytes(&data) {
                prop_assert_eq!(SdoResponse::from_bytes(&r.to_bytes()), Ok(r));
            }
        }
    }
}
