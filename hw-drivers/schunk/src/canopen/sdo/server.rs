//! The SDO server: the drive's side of SDO transfers, for the emulator (CiA 301 §7.2.4.3;
//! reference 1.5 "SDO").
//!
//! [`SdoServer::on_frame`] takes each request of its node and answers it from an
//! [`ObjectDictionary`]: expedited and segmented reads and writes, aborts for what the dictionary
//! refuses (0x06020000 no such object, 0x06090011 no such sub-index, ...), for unknown commands
//! (0x05040001, which includes block transfers) and for broken segment sequences (0x05030000
//! toggle). [`MemoryDictionary`] is a ready-made dictionary.

use std::collections::BTreeMap;

use super::{AbortCode, ExpeditedData, ObjectAddr, SdoRequest, SdoResponse, SegmentData};
use crate::canopen::{CobId, NodeId};
use crate::frame::CanFrame;

/// An object dictionary an SDO server serves. Errors are the abort codes to send.
pub trait ObjectDictionary {
    /// The value of object `index`:`sub`, little-endian.
    fn read(&self, index: u16, sub: u8) -> Result<Vec<u8>, AbortCode>;

    /// Writes `data` to object `index`:`sub`.
    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), AbortCode>;

    /// Whether a segmented write of `size` bytes (if indicated) to `index`:`sub` could succeed,
    /// asked when it starts so that a doomed transfer is aborted at once. Defaults to yes: the
    /// final [`ObjectDictionary::write`] decides.
    fn check_write(&self, index: u16, sub: u8, size: Option<u32>) -> Result<(), AbortCode> {
        let _ = (index, sub, size);
        Ok(())
    }
}

#[derive(Debug, Clone, Default)]
enum State {
    #[default]
    Idle,
    /// Segmented download in progress; the next segment must carry `toggle`.
    Download {
        addr: ObjectAddr,
        size: Option<u32>,
        buf: Vec<u8>,
        toggle: bool,
    },
    /// Segmented upload in progress; `sent` bytes of `data` are gone, the next request must
    /// carry `toggle`.
    Upload {
        addr: ObjectAddr,
        data: Vec<u8>,
        sent: usize,
        toggle: bool,
    },
}

/// The server side of SDO for one node.
#[derive(Debug, Clone)]
pub struct SdoServer {
    node: NodeId,
    max_download: usize,
    state: State,
}

/// Download buffers are preallocated to the indicated size up to this many bytes.
const PREALLOCATE_MAX: usize = 64 * 1024;

impl SdoServer {
    /// The default largest segmented download accepted: 1 MiB.
    pub const DEFAULT_MAX_DOWNLOAD: usize = 1 << 20;

    /// The server of `node`: it answers requests on 0x600 + node, on 0x580 + node.
    pub fn new(node: NodeId) -> Self {
        Self {
            node,
            max_download: Self::DEFAULT_MAX_DOWNLOAD,
            state: State::Idle,
        }
    }

    /// This server with segmented downloads limited to `max` bytes (larger ones are aborted with
    /// 0x05040005 out of memory).
    pub fn with_max_download(mut self, max: usize) -> Self {
        self.max_download = max;
        self
    }

    /// The server's node.
    pub fn node(&self) -> NodeId {
        self.node
    }

    /// Whether a segmented transfer is in progress.
    pub fn is_busy(&self) -> bool {
        !matches!(self.state, State::Idle)
    }

    /// Drops any transfer in progress (NMT reset communication, boot-up).
    pub fn reset(&mut self) {
        self.state = State::Idle;
    }

    /// Handles a received frame: the response to send, if any. Frames for other COB-IDs, aborts
    /// from the client and frames without 8 data bytes get none.
    pub fn on_frame<D: ObjectDictionary + ?Sized>(
        &mut self,
        frame: &CanFrame,
        od: &mut D,
    ) -> Option<CanFrame> {
        if frame.id() != CobId::SdoRx(self.node).raw() || frame.dlc() != 8 {
            return None;
        }
        let response = match SdoRequest::from_bytes(frame.data()) {
            Ok(request) => self.handle(request, od)?,
            Err(_) => {
                // 8 bytes, so only the command specifier can be wrong.
                self.state = State::Idle;
                let d = frame.data();
                let addr = match (d.get(1), d.get(2), d.get(3)) {
                    (Some(&lo), Some(&hi), Some(&sub)) => {
                        ObjectAddr::new(u16::from_le_bytes([lo, hi]), sub)
                    }
                    _ => ObjectAddr::new(0, 0),
                };
                abort(addr, AbortCode::COMMAND_UNKNOWN)
            }
        };
        Some(response.to_frame(self.node))
    }

    fn handle<D: ObjectDictionary + ?Sized>(
        &mut self,
        request: SdoRequest,
        od: &mut D,
    ) -> Option<SdoResponse> {
        use SdoRequest as Q;
        let state = std::mem::take(&mut self.state);
        Some(match (state, request) {
            // A client abort ends whatever runs; nothing is answered.
            (_, Q::Abort { .. }) => return None,
            // A new initiate abandons a transfer in progress (the client gave up on it).
            (_, Q::DownloadExpedited { addr, data }) => {
                match od.write(addr.index, addr.sub, data.as_slice()) {
                    Ok(()) => SdoResponse::DownloadInitiate { addr },
                    Err(code) => abort(addr, code),
                }
            }
            (_, Q::DownloadInitiate { addr, size }) => {
                if size.is_some_and(|s| u64::from(s) > self.max_download as u64) {
                    return Some(abort(addr, AbortCode::OUT_OF_MEMORY));
                }
                if let Err(code) = od.check_write(addr.index, addr.sub, size) {
                    return Some(abort(addr, code));
                }
                let capacity = size.map_or(0, |s| (s as usize).min(PREALLOCATE_MAX));
                self.state = State::Download {
                    addr,
                    size,
                    buf: Vec::with_capacity(capacity),
                    toggle: false,
                };
                SdoResponse::DownloadInitiate { addr }
            }
            (_, Q::UploadInitiate { addr }) => match od.read(addr.index, addr.sub) {
                Err(code) => abort(addr, code),
                Ok(data) => match ExpeditedData::new(&data) {
                    Ok(data) => SdoResponse::UploadExpedited { addr, data },
                    Err(_) => match u32::try_from(data.len()) {
                        Err(_) => abort(addr, AbortCode::LENGTH_TOO_HIGH),
                        Ok(size) => {
                            self.state = State::Upload {
                                addr,
                                data,
                                sent: 0,
                                toggle: false,
                            };
                            SdoResponse::UploadInitiate {
                                addr,
                                size: Some(size),
                            }
                        }
                    },
                },
            },
            (
                State::Download {
                    addr,
                    size,
                    mut buf,
                    toggle,
                },
                Q::DownloadSegment {
                    toggle: t,
                    data,
                    last,
                },
            ) => {
                if t != toggle {
                    return Some(abort(addr, AbortCode::TOGGLE_NOT_ALTERNATED));
                }
                buf.extend_from_slice(data.as_slice());
                match size {
                    Some(s) if buf.len() > s as usize => {
                        return Some(abort(addr, AbortCode::LENGTH_TOO_HIGH));
                    }
                    Some(s) if last && buf.len() < s as usize => {
                        return Some(abort(addr, AbortCode::LENGTH_TOO_LOW));
                    }
                    None if buf.len() > self.max_download => {
                        return Some(abort(addr, AbortCode::OUT_OF_MEMORY));
                    }
                    _ => {}
                }
                if last {
                    if let Err(code) = od.write(addr.index, addr.sub, &buf) {
                        return Some(abort(addr, code));
                    }
                } else {
                    self.state = State::Download {
                        addr,
                        size,
                        buf,
                        toggle: !toggle,
                    };
                }
                SdoResponse::DownloadSegment { toggle: t }
            }
            (
                State::Upload {
                    addr,
                    data,
                    sent,
                    toggle,
                },
                Q::UploadSegment { toggle: t },
            ) => {
                if t != toggle {
                    return Some(abort(addr, AbortCode::TOGGLE_NOT_ALTERNATED));
                }
                let rest = data.get(sent..).unwrap_or_default();
                let segment = SegmentData::first_of(rest);
                let last = segment.as_slice().len() == rest.len();
                if !last {
                    let sent = sent + segment.as_slice().len();
                    self.state = State::Upload {
                        addr,
                        data,
                        sent,
                        toggle: !toggle,
                    };
                }
                SdoResponse::UploadSegment {
                    toggle,
                    data: segment,
                    last,
                }
            }
            // A segment outside its transfer.
            (State::Download { addr, .. } | State::Upload { addr, .. }, _) => {
                abort(addr, AbortCode::COMMAND_UNKNOWN)
            }
            (State::Idle, Q::DownloadSegment { .. } | Q::UploadSegment { .. }) => {
                abort(ObjectAddr::new(0, 0), AbortCode::COMMAND_UNKNOWN)
            }
        })
    }
}

fn abort(addr: ObjectAddr, code: AbortCode) -> SdoResponse {
    SdoResponse::Abort { addr, code }
}

/// Who may do what with an object (CiA 301 attribute "access type").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Access {
    /// Read only: writes abort with 0x06010002.
    ReadOnly,
    /// Write only: reads abort with 0x06010001.
    WriteOnly,
    /// Read and write.
    ReadWrite,
}

#[derive(Debug, Clone)]
struct Entry {
    value: Vec<u8>,
    access: Access,
    /// Writes must keep the length (typed objects); domains take any length.
    fixed_len: bool,
}

/// An object dictionary in memory: byte values by index and sub-index, with access rights and
/// length checks.
///
/// Aborts: no entry with the index 0x06020000, index known but not the sub-index 0x06090011,
/// access 0x06010001 / 0x06010002, a write of the wrong length to a typed entry 0x06070012 (too
/// long) / 0x06070013 (too short).
#[derive(Debug, Clone, Default)]
pub struct MemoryDictionary {
    entries: BTreeMap<ObjectAddr, Entry>,
}

impl MemoryDictionary {
    /// An empty dictionary.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds (or replaces) a typed entry: writes must have the length of `value`.
    pub fn insert(&mut self, addr: ObjectAddr, access: Access, value: &[u8]) {
        self.entries.insert(
            addr,
            Entry {
                value: value.to_vec(),
                access,
                fixed_len: true,
            },
        );
    }

    /// Adds (or replaces) a domain or string entry: writes may have any length.
    pub fn insert_domain(&mut self, addr: ObjectAddr, access: Access, value: &[u8]) {
        self.entries.insert(
            addr,
            Entry {
                value: value.to_vec(),
                access,
                fixed_len: false,
            },
        );
    }

    /// The value of an entry.
    pub fn get(&self, addr: ObjectAddr) -> Option<&[u8]> {
        self.entries.get(&addr).map(|e| e.value.as_slice())
    }

    /// Sets an entry's value from the device side (no access or length check); false if there is
    /// no such entry.
    pub fn set(&mut self, addr: ObjectAddr, value: &[u8]) -> bool {
        match self.entries.get_mut(&addr) {
            Some(e) => {
                e.value = value.to_vec();
                true
            }
            None => false,
        }
    }

    fn entry(&self, index: u16, sub: u8) -> Result<&Entry, AbortCode> {
        self.entries
            .get(&ObjectAddr::new(index, sub))
            .ok_or_else(|| self.missing(index))
    }

    fn missing(&self, index: u16) -> AbortCode {
        let any_sub = self
            .entries
            .range(ObjectAddr::new(index, 0)..=ObjectAddr::new(index, u8::MAX))
            .next()
            .is_some();
        if any_sub {
            AbortCode::SUB_INDEX_DOES_NOT_EXIST
        } else {
            AbortCode::OBJECT_DOES_NOT_EXIST
        }
    }

    fn check_len(entry: &Entry, len: usize) -> Result<(), AbortCode> {
        if !entry.fixed_len || len == entry.value.len() {
            Ok(())
        } else if len > entry.value.len() {
            Err(AbortCode::LENGTH_TOO_HIGH)
        } else {
            Err(AbortCode::LENGTH_TOO_LOW)
        }
    }
}

impl ObjectDictionary for MemoryDictionary {
    fn read(&self, index: u16, sub: u8) -> Result<Vec<u8>, AbortCode> {
        let e = self.entry(index, sub)?;
        match e.access {
            Access::WriteOnly => Err(AbortCode::READ_WRITE_ONLY),
            Access::ReadOnly | Access::ReadWrite => Ok(e.value.clone()),
        }
    }

    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), AbortCode> {
        let e = self.entry(index, sub)?;
        if e.access == Access::ReadOnly {
            return Err(AbortCode::WRITE_READ_ONLY);
        }
        Self::check_len(e, data.len())?;
        self.set(ObjectAddr::new(index, sub), data);
        Ok(())
    }

    fn check_write(&self, index: u16, sub: u8, size: Option<u32>) -> Result<(), AbortCode> {
        let e = self.entry(index, sub)?;
        if e.access == Access::ReadOnly {
            return Err(AbortCode::WRITE_READ_ONLY);
        }
        match size {
            Some(size) => Self::check_len(e, size as usize),
            None => Ok(()),
        }
    }
}
