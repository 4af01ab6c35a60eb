//! The SDO client: one transfer at a time with one node's server (CiA 301 §7.2.4.3; reference
//! 1.5 "SDO").
//!
//! Start a transfer with [`SdoClient::read`] or [`SdoClient::write`] and send the frame they
//! return; feed every received frame to [`SdoClient::on_frame`], which says what to send next and
//! finally hands over the result; call [`SdoClient::check_timeout`] now and then. Time is passed
//! in; nothing here blocks or reads a clock.

use std::fmt;
use std::time::{Duration, Instant};

use super::{AbortCode, ExpeditedData, ObjectAddr, SdoRequest, SdoResponse, SegmentData};
use crate::canopen::{CobId, NodeId};
use crate::frame::CanFrame;

/// Which way a transfer goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SdoOp {
    /// Upload: the client reads the server's object.
    Read,
    /// Download: the client writes the server's object.
    Write,
}

impl fmt::Display for SdoOp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Read => "read",
            Self::Write => "write",
        })
    }
}

/// What went wrong in an SDO transfer ([`SdoClientError::kind`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SdoErrorKind {
    /// The server aborted the transfer with this code.
    Aborted(AbortCode),
    /// A segment response carried the wrong toggle bit.
    ToggleMismatch { expected: bool },
    /// A response that does not fit the transfer's state (wrong command, wrong object, or not an
    /// SDO frame at all).
    UnexpectedResponse(CanFrame),
    /// The segmented upload delivered more or fewer bytes than the server announced.
    SizeMismatch { indicated: u32, received: usize },
    /// No response within the client's timeout.
    Timeout(Duration),
    /// The data is larger than this client handles (uploads) or SDO can carry (4 GiB).
    TooLarge { size: u64, max: u64 },
    /// A write of no bytes (SDO writes carry at least one).
    EmptyWrite,
    /// A transfer was started while another was running.
    Busy { running: ObjectAddr },
}

impl fmt::Display for SdoErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Aborted(code) => write!(f, "server aborted with {code}"),
            Self::ToggleMismatch { expected } => write!(
                f,
                "segment response with toggle bit {}, expected {}",
                u8::from(!expected),
                u8::from(*expected)
            ),
            Self::UnexpectedResponse(frame) => write!(f, "unexpected response {frame}"),
            Self::SizeMismatch {
                indicated,
                received,
            } => write!(f, "server announced {indicated} bytes but sent {received}"),
            Self::Timeout(t) => write!(f, "no response within {t:?}"),
            Self::TooLarge { size, max } => {
                write!(f, "{size} bytes is more than the {max} allowed")
            }
            Self::EmptyWrite => write!(f, "no data to write (at least 1 byte is needed)"),
            Self::Busy { running } => write!(f, "the client is busy with {running}"),
        }
    }
}

/// A failed SDO transfer: which node, object and direction, and what went wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("SDO {op} of {addr} on node {node}: {kind}")]
pub struct SdoClientError {
    /// The server's node.
    pub node: NodeId,
    /// The object transferred.
    pub addr: ObjectAddr,
    /// Read or write.
    pub op: SdoOp,
    /// What went wrong.
    pub kind: SdoErrorKind,
}

/// A transfer's end in failure: the error, and the abort frame to send the server if the client
/// aborts (none when the server aborted).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SdoFailure {
    /// What went wrong.
    pub error: SdoClientError,
    /// The abort frame to send the server (0x600 + node), if the client aborts.
    pub abort: Option<CanFrame>,
}

/// What [`SdoClient::on_frame`] made of a frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SdoClientEvent {
    /// Not a response of this client's server, or no transfer is running.
    Ignored,
    /// The transfer goes on: send this frame.
    Send(CanFrame),
    /// The transfer succeeded: the bytes read (empty after a write).
    Finished(Vec<u8>),
    /// The transfer failed; send `abort` if there is one.
    Failed(SdoFailure),
}

#[derive(Debug, Clone)]
enum State {
    /// Expedited download sent, waiting for 0x60.
    DownloadExpedited,
    /// Segmented download initiate sent, waiting for 0x60.
    DownloadInitiate { data: Vec<u8> },
    /// A download segment with `toggle` sent; `sent` bytes of `data` are gone.
    DownloadSegment {
        data: Vec<u8>,
        sent: usize,
        toggle: bool,
    },
    /// Upload initiate sent, waiting for the expedited data or the segmented initiate.
    UploadInitiate,
    /// Upload segment request with `toggle` sent.
    UploadSegment {
        size: Option<u32>,
        buf: Vec<u8>,
        toggle: bool,
    },
}

#[derive(Debug, Clone)]
struct Transfer {
    addr: ObjectAddr,
    op: SdoOp,
    deadline: Option<Instant>,
    state: State,
}

/// The client side of SDO transfers with one node's server.
#[derive(Debug, Clone)]
pub struct SdoClient {
    node: NodeId,
    timeout: Duration,
    max_upload: usize,
    transfer: Option<Transfer>,
}

/// Upload buffers are preallocated to the announced size up to this many bytes.
const PREALLOCATE_MAX: usize = 64 * 1024;

/// What a step of the state machine leads to.
enum Step {
    Next(State, SdoRequest),
    Done(Vec<u8>),
    Fail(SdoErrorKind, Option<AbortCode>),
}

impl SdoClient {
    /// The default response timeout (CANopen masters commonly use 0.5–1 s).
    pub const DEFAULT_TIMEOUT: Duration = Duration::from_millis(1000);
    /// The default largest upload accepted: 1 MiB.
    pub const DEFAULT_MAX_UPLOAD: usize = 1 << 20;

    /// A client for `node`'s server that gives up on a response after `timeout`.
    pub fn new(node: NodeId, timeout: Duration) -> Self {
        Self {
            node,
            timeout,
            max_upload: Self::DEFAULT_MAX_UPLOAD,
            transfer: None,
        }
    }

    /// This client with uploads limited to `max` bytes (larger ones are aborted with
    /// 0x05040005 out of memory).
    pub fn with_max_upload(mut self, max: usize) -> Self {
        self.max_upload = max;
        self
    }

    /// The server's node.
    pub fn node(&self) -> NodeId {
        self.node
    }

    /// The response timeout.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    /// Whether a transfer is running.
    pub fn is_busy(&self) -> bool {
        self.transfer.is_some()
    }

    /// The object of the running transfer.
    pub fn current(&self) -> Option<(SdoOp, ObjectAddr)> {
        self.transfer.as_ref().map(|t| (t.op, t.addr))
    }

    fn error(&self, op: SdoOp, addr: ObjectAddr, kind: SdoErrorKind) -> SdoClientError {
        SdoClientError {
            node: self.node,
            addr,
            op,
            kind,
        }
    }

    fn check_idle(&self, op: SdoOp, addr: ObjectAddr) -> Result<(), SdoClientError> {
        match &self.transfer {
            Some(t) => Err(self.error(op, addr, SdoErrorKind::Busy { running: t.addr })),
            None => Ok(()),
        }
    }

    fn start(
        &mut self,
        op: SdoOp,
        addr: ObjectAddr,
        state: State,
        request: SdoRequest,
        now: Instant,
    ) -> CanFrame {
        self.transfer = Some(Transfer {
            addr,
            op,
            deadline: now.checked_add(self.timeout),
            state,
        });
        request.to_frame(self.node)
    }

    /// Starts reading `addr`: the upload initiate frame to send.
    pub fn read(&mut self, addr: ObjectAddr, now: Instant) -> Result<CanFrame, SdoClientError> {
        self.check_idle(SdoOp::Read, addr)?;
        Ok(self.start(
            SdoOp::Read,
            addr,
            State::UploadInitiate,
            SdoRequest::UploadInitiate { addr },
            now,
        ))
    }

    /// Starts writing `data` to `addr`: expedited for 1–4 bytes, segmented (with the size
    /// indicated) beyond. Returns the initiate frame to send.
    pub fn write(
        &mut self,
        addr: ObjectAddr,
        data: &[u8],
        now: Instant,
    ) -> Result<CanFrame, SdoClientError> {
        let op = SdoOp::Write;
        self.check_idle(op, addr)?;
        if data.is_empty() {
            return Err(self.error(op, addr, SdoErrorKind::EmptyWrite));
        }
        if let Ok(data) = ExpeditedData::new(data) {
            let req = SdoRequest::DownloadExpedited { addr, data };
            return Ok(self.start(op, addr, State::DownloadExpedited, req, now));
        }
        let size = u32::try_from(data.len()).map_err(|_| {
            self.error(
                op,
                addr,
                SdoErrorKind::TooLarge {
                    size: data.len() as u64,
                    max: u64::from(u32::MAX),
                },
            )
        })?;
        let req = SdoRequest::DownloadInitiate {
            addr,
            size: Some(size),
        };
        let state = State::DownloadInitiate {
            data: data.to_vec(),
        };
        Ok(self.start(op, addr, state, req, now))
    }

    /// Abandons the running transfer: the abort frame with `code` to send (none if idle).
    pub fn abort(&mut self, code: AbortCode) -> Option<CanFrame> {
        let t = self.transfer.take()?;
        Some(SdoRequest::Abort { addr: t.addr, code }.to_frame(self.node))
    }

    /// Whether the running transfer's response is overdue at `now`: if so, the transfer ends
    /// with a timeout error and an abort frame 0x05040000 to send.
    pub fn check_timeout(&mut self, now: Instant) -> Option<SdoFailure> {
        let t = self.transfer.as_ref()?;
        let deadline = t.deadline?;
        if now < deadline {
            return None;
        }
        let (op, addr) = (t.op, t.addr);
        let abort = self.abort(AbortCode::PROTOCOL_TIMED_OUT);
        Some(SdoFailure {
            error: self.error(op, addr, SdoErrorKind::Timeout(self.timeout)),
            abort,
        })
    }

    /// Feeds a received frame: frames not on this client's response COB-ID (0x580 + node), or
    /// arriving when no transfer runs, are ignored.
    pub fn on_frame(&mut self, frame: &CanFrame, now: Instant) -> SdoClientEvent {
        if frame.id() != CobId::SdoTx(self.node).raw() {
            return SdoClientEvent::Ignored;
        }
        let Some(t) = self.transfer.take() else {
            return SdoClientEvent::Ignored;
        };
        let (op, addr) = (t.op, t.addr);
        let step = match SdoResponse::from_bytes(frame.data()) {
            Err(_) => Step::Fail(
                SdoErrorKind::UnexpectedResponse(*frame),
                Some(AbortCode::COMMAND_UNKNOWN),
            ),
            Ok(SdoResponse::Abort { code, .. }) => Step::Fail(SdoErrorKind::Aborted(code), None),
            Ok(response) => self.step(t.state, addr, response, frame),
        };
        match step {
            Step::Next(state, request) => {
                self.transfer = Some(Transfer {
                    addr,
                    op,
                    deadline: now.checked_add(self.timeout),
                    state,
                });
                SdoClientEvent::Send(request.to_frame(self.node))
            }
            Step::Done(data) => SdoClientEvent::Finished(data),
            Step::Fail(kind, abort) => SdoClientEvent::Failed(SdoFailure {
                error: self.error(op, addr, kind),
                abort: abort.map(|code| SdoRequest::Abort { addr, code }.to_frame(self.node)),
            }),
        }
    }

    fn step(
        &self,
        state: State,
        addr: ObjectAddr,
        response: SdoResponse,
        frame: &CanFrame,
    ) -> Step {
        use SdoResponse as R;
        let unexpected = || {
            Step::Fail(
                SdoErrorKind::UnexpectedResponse(*frame),
                Some(AbortCode::COMMAND_UNKNOWN),
            )
        };
        match (state, response) {
            (State::DownloadExpedited, R::DownloadInitiate { addr: a }) if a == addr => {
                Step::Done(Vec::new())
            }
            (State::DownloadInitiate { data }, R::DownloadInitiate { addr: a }) if a == addr => {
                next_download_segment(data, 0, false)
            }
            (State::DownloadSegment { data, sent, toggle }, R::DownloadSegment { toggle: t }) => {
                if t != toggle {
                    Step::Fail(
                        SdoErrorKind::ToggleMismatch { expected: toggle },
                        Some(AbortCode::TOGGLE_NOT_ALTERNATED),
                    )
                } else if sent >= data.len() {
                    Step::Done(Vec::new())
                } else {
                    next_download_segment(data, sent, !toggle)
                }
            }
            (State::UploadInitiate, R::UploadExpedited { addr: a, data }) if a == addr => {
                Step::Done(data.as_slice().to_vec())
            }
            (State::UploadInitiate, R::UploadInitiate { addr: a, size }) if a == addr => {
                // Preallocate what was announced, but not much: the server may lie.
                let announced = size.map_or(0, |s| (s as usize).min(PREALLOCATE_MAX));
                if size.is_some_and(|s| u64::from(s) > self.max_upload as u64) {
                    return Step::Fail(
                        SdoErrorKind::TooLarge {
                            size: size.map_or(0, u64::from),
                            max: self.max_upload as u64,
                        },
                        Some(AbortCode::OUT_OF_MEMORY),
                    );
                }
                Step::Next(
                    State::UploadSegment {
                        size,
                        buf: Vec::with_capacity(announced),
                        toggle: false,
                    },
                    SdoRequest::UploadSegment { toggle: false },
                )
            }
            (
                State::UploadSegment {
                    size,
                    mut buf,
                    toggle,
                },
                R::UploadSegment {
                    toggle: t,
                    data,
                    last,
                },
            ) => {
                if t != toggle {
                    return Step::Fail(
                        SdoErrorKind::ToggleMismatch { expected: toggle },
                        Some(AbortCode::TOGGLE_NOT_ALTERNATED),
                    );
                }
                buf.extend_from_slice(data.as_slice());
                let received = buf.len();
                match size {
                    Some(indicated)
                        if received > indicated as usize
                            || (last && received != indicated as usize) =>
                    {
                        return Step::Fail(
                            SdoErrorKind::SizeMismatch {
                                indicated,
                                received,
                            },
                            Some(AbortCode::LENGTH_MISMATCH),
                        );
                    }
                    None if received > self.max_upload => {
                        return Step::Fail(
                            SdoErrorKind::TooLarge {
                                size: received as u64,
                                max: self.max_upload as u64,
                            },
                            Some(AbortCode::OUT_OF_MEMORY),
                        );
                    }
                    _ => {}
                }
                if last {
                    Step::Done(buf)
                } else {
                    Step::Next(
                        State::UploadSegment {
                            size,
                            buf,
                            toggle: !toggle,
                        },
                        SdoRequest::UploadSegment { toggle: !toggle },
                    )
                }
            }
            _ => unexpected(),
        }
    }
}

/// The segment of `data` from `sent` on, with `toggle`.
fn next_download_segment(data: Vec<u8>, sent: usize, toggle: bool) -> Step {
    let rest = data.get(sent..).unwrap_or_default();
    let segment = SegmentData::first_of(rest);
    let last = segment.as_slice().len() == rest.len();
    let sent = sent + segment.as_slice().len();
    Step::Next(
        State::DownloadSegment { data, sent, toggle },
        SdoRequest::DownloadSegment {
            toggle,
            data: segment,
            last,
        },
    )
}
