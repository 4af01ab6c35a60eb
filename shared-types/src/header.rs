//! The header every cloud carries, and the per-stage stamps latency profiling reads.
//!
//! Each process appends one [`StageStamp`] (its stage, when the input arrived, when the output
//! left) to the message it publishes, so `capture → perception → grasp → supervisor → arm` is
//! measured per stage and end to end without extra messages. All times are
//! [`crate::clock::monotonic_ns`].
//!
//! Enum-like fields are stored as raw `u32` and decoded with `from_raw`: a peer built from
//! another version may send a value this build does not know, and an invalid enum
//! discriminant read from shared memory would be undefined behaviour.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::pose::Pose;

/// How many stages a message can record. The longest path today is six processes
/// (capture, perception, grasp, supervisor, arm, reconstruct); two spare slots.
pub const MAX_STAGES: usize = 8;

/// Which process stamped a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum StageId {
    Capture = 1,
    Perception = 2,
    Grasp = 3,
    Supervisor = 4,
    Arm = 5,
    Reconstruct = 6,
    /// A tool (bench, replay recorder) rather than a service.
    Tool = 7,
}

impl StageId {
    pub const ALL: [StageId; 7] = [
        Self::Capture,
        Self::Perception,
        Self::Grasp,
        Self::Supervisor,
        Self::Arm,
        Self::Reconstruct,
        Self::Tool,
    ];

    pub fn from_raw(raw: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|s| *s as u32 == raw)
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Capture => "capture",
            Self::Perception => "perception",
            Self::Grasp => "grasp",
            Self::Supervisor => "supervisor",
            Self::Arm => "arm",
            Self::Reconstruct => "reconstruct",
            Self::Tool => "tool",
        }
    }
}

/// One stage's passage: input arrived at `in_ns`, output left at `out_ns`.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::StageStamp")]
#[repr(C)]
pub struct StageStamp {
    /// Raw [`StageId`]; 0 = empty slot.
    pub stage: u32,
    pub reserved: u32,
    pub in_ns: u64,
    pub out_ns: u64,
}

impl StageStamp {
    pub fn stage_id(&self) -> Option<StageId> {
        StageId::from_raw(self.stage)
    }

    /// Time spent inside the stage.
    pub fn duration_ns(&self) -> u64 {
        self.out_ns.saturating_sub(self.in_ns)
    }
}

/// The stamps a message collected on its way, oldest first.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("autodidact::StageStamps")]
#[repr(C)]
pub struct StageStamps {
    len: u32,
    /// Stamps that did not fit: counted, so a profile shows the trace is incomplete.
    dropped: u32,
    entries: [StageStamp; MAX_STAGES],
}

/// As the recorded stamps and the dropped count (the empty slots are not data).
impl serde::Serialize for StageStamps {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("StageStamps", 2)?;
        st.serialize_field("stamps", self.as_slice())?;
        st.serialize_field("dropped", &self.dropped)?;
        st.end()
    }
}

/// A stamp could not be recorded because all [`MAX_STAGES`] slots are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("stage stamps full: {MAX_STAGES} stages recorded, stamp of {stage:?} not recorded")]
pub struct StampsFull {
    pub stage: Option<StageId>,
}

impl StageStamps {
    /// Appends a stamp. When full, the stamp is counted in [`Self::dropped`] and an error is
    /// returned for the caller to log; the message itself is still good to send.
    pub fn push(&mut self, stamp: StageStamp) -> Result<(), StampsFull> {
        let len = self.len();
        if len >= MAX_STAGES {
            self.dropped = self.dropped.saturating_add(1);
            return Err(StampsFull {
                stage: stamp.stage_id(),
            });
        }
        self.entries[len] = stamp;
        self.len += 1;
        Ok(())
    }

    pub fn record(&mut self, stage: StageId, in_ns: u64, out_ns: u64) -> Result<(), StampsFull> {
        self.push(StageStamp {
            stage: stage as u32,
            reserved: 0,
            in_ns,
            out_ns,
        })
    }

    /// Recorded stamps. A corrupt `len` from a peer is clamped to the array, never trusted.
    pub fn as_slice(&self) -> &[StageStamp] {
        &self.entries[..self.len()]
    }

    pub fn len(&self) -> usize {
        (self.len as usize).min(MAX_STAGES)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    pub fn get(&self, stage: StageId) -> Option<&StageStamp> {
        self.as_slice().iter().find(|s| s.stage == stage as u32)
    }
}

/// Coordinate frame a cloud's points are expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum FrameId {
    /// Camera optical frame: z forward, x right, y down (the Kinect's own).
    CameraOptical = 1,
    /// Robot base frame: z up (the frame every process after capture works in).
    Base = 2,
}

impl FrameId {
    pub fn from_raw(raw: u32) -> Option<Self> {
        match raw {
            1 => Some(Self::CameraOptical),
            2 => Some(Self::Base),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::CameraOptical => "camera_optical",
            Self::Base => "base",
        }
    }
}

/// Header of every point cloud message (the user header of a `[PointXYZRGB]` service).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::CloudHeader")]
#[repr(C)]
pub struct CloudHeader {
    /// Per-publisher message counter, starting at 0; a gap means frames were lost.
    pub sequence: u64,
    /// When the sensor data was taken (monotonic ns). For replay: when the frame was read.
    pub capture_stamp_ns: u64,
    /// When the data was originally recorded (Unix ns, from a replayed file), 0 if unknown.
    pub origin_stamp_ns: u64,
    /// Raw [`FrameId`] of the points.
    pub frame_id: u32,
    /// Organized clouds: image width and height (640×480 for the Kinect). Unorganized:
    /// `width` = number of points, `height` = 1.
    pub width: u32,
    pub height: u32,
    /// Pose of the sensor in `frame_id` (identity when the points are in the sensor frame).
    pub sensor_pose: Pose,
    pub stamps: StageStamps,
}

impl Default for CloudHeader {
    fn default() -> Self {
        Self {
            sequence: 0,
            capture_stamp_ns: 0,
            origin_stamp_ns: 0,
            frame_id: FrameId::Base as u32,
            width: 0,
            height: 1,
            sensor_pose: Pose::IDENTITY,
            stamps: StageStamps::default(),
        }
    }
}

impl CloudHeader {
    pub fn frame(&self) -> Option<FrameId> {
        FrameId::from_raw(self.frame_id)
    }

    pub fn is_organized(&self) -> bool {
        self.height > 1
    }

    /// Number of points the layout claims (`width × height`), for checking against the payload.
    pub fn layout_points(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_record_in_order_and_refuse_past_capacity() {
        let mut s = StageStamps::default();
        for i in 0..MAX_STAGES as u64 {
            s.record(StageId::Tool, i, i + 10).unwrap();
        }
        let err = s.record(StageId::Arm, 100, 200).unwrap_err();
        assert_eq!(err.stage, Some(StageId::Arm));
        assert_eq!(s.len(), MAX_STAGES);
        assert_eq!(s.dropped(), 1);
        assert_eq!(s.as_slice()[3].in_ns, 3);
        assert_eq!(s.as_slice()[3].duration_ns(), 10);
    }

    #[test]
    fn stamps_find_a_stage() {
        let mut s = StageStamps::default();
        s.record(StageId::Capture, 5, 7).unwrap();
        s.record(StageId::Perception, 9, 20).unwrap();
        assert_eq!(s.get(StageId::Perception).unwrap().in_ns, 9);
        assert!(s.get(StageId::Grasp).is_none());
    }

    #[test]
    fn corrupt_stamp_length_is_clamped() {
        let s = StageStamps {
            len: 1000,
            ..Default::default()
        };
        assert_eq!(s.as_slice().len(), MAX_STAGES);
    }

    #[test]
    fn unknown_raw_values_decode_to_none() {
        assert_eq!(StageId::from_raw(0), None);
        assert_eq!(StageId::from_raw(99), None);
        assert_eq!(FrameId::from_raw(7), None);
        for s in StageId::ALL {
            assert_eq!(StageId::from_raw(s as u32), Some(s));
        }
    }

    #[test]
    fn header_layout_is_stable_and_padding_free() {
        // Peers map this header directly; a silent size change would break running systems.
        assert_eq!(std::mem::size_of::<StageStamp>(), 24);
        assert_eq!(std::mem::size_of::<StageStamps>(), 8 + 24 * MAX_STAGES);
        assert_eq!(
            std::mem::size_of::<CloudHeader>(),
            8 * 3 + 4 * 3 + 28 + (8 + 24 * MAX_STAGES)
        );
    }

    #[test]
    fn default_header_is_unorganized_in_base_frame() {
        let h = CloudHeader::default();
        assert_eq!(h.frame(), Some(FrameId::Base));
        assert!(!h.is_organized());
        assert_eq!(h.layout_points(), 0);
    }
}
