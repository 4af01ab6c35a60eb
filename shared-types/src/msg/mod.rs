//! Messages other than point clouds, one file per producer.
//!
//! Every message carries a [`Trace`]: the sequence and capture stamp of the cloud it was
//! derived from and the stage stamps collected so far, so latency is traced from the camera
//! to the arm.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::header::{CloudHeader, StageStamps};

pub mod arm;
pub mod grasp;
pub mod health;
pub mod modules;
pub mod reconstruct;
pub mod supervisor;
pub mod tracked;
pub mod truth;

/// Where a message came from: the cloud it was computed from, and the stages it passed.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::Trace")]
#[repr(C)]
pub struct Trace {
    /// Sequence of this message on its own service.
    pub sequence: u64,
    /// Sequence of the source cloud (`camera/points`).
    pub source_sequence: u64,
    /// Capture stamp of the source cloud (monotonic ns).
    pub capture_stamp_ns: u64,
    pub stamps: StageStamps,
}

impl Trace {
    /// The trace of a message derived from `cloud`: inherits its stamps.
    pub fn from_cloud(cloud: &CloudHeader) -> Self {
        Self {
            sequence: 0,
            source_sequence: cloud.sequence,
            capture_stamp_ns: cloud.capture_stamp_ns,
            stamps: cloud.stamps,
        }
    }
}

/// A fixed-capacity string (UTF-8, NUL-padded) for names and error texts in messages.
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("autodidact::FixedText")]
#[repr(C)]
pub struct FixedText<const N: usize> {
    len: u32,
    bytes: [u8; N],
}

impl<const N: usize> Default for FixedText<N> {
    fn default() -> Self {
        Self {
            len: 0,
            bytes: [0; N],
        }
    }
}

impl<const N: usize> FixedText<N> {
    /// Copies `text`, cut at a character boundary if longer than `N` bytes; the returned flag
    /// says whether it was cut, so callers can log it (texts are for people, not data).
    pub fn new(text: &str) -> (Self, bool) {
        let mut end = text.len().min(N);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut out = Self::default();
        out.bytes[..end].copy_from_slice(&text.as_bytes()[..end]);
        out.len = end as u32;
        (out, end < text.len())
    }

    /// The text; bytes a peer corrupted come back as U+FFFD rather than a panic.
    pub fn as_str(&self) -> std::borrow::Cow<'_, str> {
        let len = (self.len as usize).min(N);
        String::from_utf8_lossy(&self.bytes[..len])
    }
}

/// As the string it holds (recordings, JSON output).
impl<const N: usize> serde::Serialize for FixedText<N> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.as_str())
    }
}

impl<const N: usize> std::fmt::Debug for FixedText<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_text_cuts_at_char_boundary_and_reports_it() {
        let (t, cut) = FixedText::<4>::new("aé😀");
        assert!(cut);
        assert_eq!(t.as_str(), "aé");
        let (t, cut) = FixedText::<8>::new("ok");
        assert!(!cut);
        assert_eq!(t.as_str(), "ok");
    }

    #[test]
    fn trace_inherits_the_cloud_stamps() {
        let mut h = CloudHeader {
            sequence: 42,
            capture_stamp_ns: 1000,
            ..Default::default()
        };
        h.stamps
            .record(crate::header::StageId::Capture, 1000, 1200)
            .unwrap();
        let t = Trace::from_cloud(&h);
        assert_eq!(t.source_sequence, 42);
        assert_eq!(t.stamps.len(), 1);
    }
}
