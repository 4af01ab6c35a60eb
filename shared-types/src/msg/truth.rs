//! `sim/truth`: what the simulator knows and a real sensor never tells, published beside each
//! simulated frame so segmentation, tracking and reconstruction can be scored.
//!
//! The payload is one label per pixel of the frame (`[u16]`, row-major, same `width × height`
//! as the cloud): k where a valid point lies on object k, 0 for the table, background and
//! pixels without data. The header names the cloud it belongs to and every object's true pose.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::pose::Pose;

/// Most objects a truth message describes.
pub const MAX_TRUTH_OBJECTS: usize = 16;

/// One object's true state.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::TruthObject")]
#[repr(C)]
pub struct TruthObject {
    /// The object's label in the label image (1-based, scene order).
    pub label: u32,
    /// 1 while the gripper holds it.
    pub held: u8,
    pub reserved: [u8; 3],
    /// Object frame (origin at the bottom centre, +z up) in the base frame.
    pub pose: Pose,
}

/// User header of `sim/truth`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::TruthHeader")]
#[repr(C)]
pub struct TruthHeader {
    /// Sequence of the `camera/points` cloud this truth belongs to.
    pub cloud_sequence: u64,
    /// Its capture stamp (monotonic ns).
    pub capture_stamp_ns: u64,
    pub width: u32,
    pub height: u32,
    len: u32,
    /// Objects beyond [`MAX_TRUTH_OBJECTS`], counted.
    pub dropped: u32,
    objects: [TruthObject; MAX_TRUTH_OBJECTS],
}

impl Default for TruthHeader {
    fn default() -> Self {
        Self {
            cloud_sequence: 0,
            capture_stamp_ns: 0,
            width: 0,
            height: 0,
            len: 0,
            dropped: 0,
            objects: [TruthObject::default(); MAX_TRUTH_OBJECTS],
        }
    }
}

impl TruthHeader {
    /// The truth of the `width × height` frame `cloud_sequence`, without objects yet.
    pub fn new(cloud_sequence: u64, capture_stamp_ns: u64, width: u32, height: u32) -> Self {
        Self {
            cloud_sequence,
            capture_stamp_ns,
            width,
            height,
            ..Default::default()
        }
    }

    /// Adds an object; past capacity it is counted in `dropped` and `false` is returned.
    pub fn push(&mut self, object: TruthObject) -> bool {
        let len = self.objects().len();
        if len == MAX_TRUTH_OBJECTS {
            self.dropped = self.dropped.saturating_add(1);
            return false;
        }
        self.objects[len] = object;
        self.len += 1;
        true
    }

    pub fn objects(&self) -> &[TruthObject] {
        &self.objects[..(self.len as usize).min(MAX_TRUTH_OBJECTS)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_header_counts_objects_past_capacity() {
        let mut h = TruthHeader::default();
        for i in 0..MAX_TRUTH_OBJECTS as u32 + 2 {
            h.push(TruthObject {
                label: i + 1,
                ..Default::default()
            });
        }
        assert_eq!(h.objects().len(), MAX_TRUTH_OBJECTS);
        assert_eq!(h.dropped, 2);
        assert_eq!(h.objects()[2].label, 3);
    }
}
