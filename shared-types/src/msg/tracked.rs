//! `perception/objects` and `perception/tracked`: what perception found (thesis 1.2.2–1.2.3).

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::Trace;
use crate::header::CloudHeader;

/// Most clusters one `perception/objects` message lists; more are counted in `dropped`.
pub const MAX_OBJECTS: usize = 32;

/// State of the tracker (thesis 1.2.3: lock on a centroid, lose it, re-track).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum TrackStatus {
    /// No object has been locked yet.
    Searching = 1,
    /// The object was found near its last centroid in this frame.
    Tracking = 2,
    /// The object was not found this frame; the tracker keeps its last state for a while.
    Lost = 3,
    /// After a loss, a candidate was found and is being confirmed.
    Retracking = 4,
}

impl TrackStatus {
    pub fn from_raw(raw: u32) -> Option<Self> {
        match raw {
            1 => Some(Self::Searching),
            2 => Some(Self::Tracking),
            3 => Some(Self::Lost),
            4 => Some(Self::Retracking),
            _ => None,
        }
    }
}

/// Summary of one segmented object (a Euclidean cluster above the table), base frame.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::ObjectSummary")]
#[repr(C)]
pub struct ObjectSummary {
    /// Tracker id (stable across frames while tracked); 0 = not tracked.
    pub track_id: u32,
    pub point_count: u32,
    pub centroid_m: [f32; 3],
    pub bbox_min_m: [f32; 3],
    pub bbox_max_m: [f32; 3],
}

/// `perception/objects`: every cluster of one frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::ObjectList")]
#[repr(C)]
pub struct ObjectList {
    pub trace: Trace,
    len: u32,
    /// Clusters that did not fit in [`MAX_OBJECTS`].
    pub dropped: u32,
    objects: [ObjectSummary; MAX_OBJECTS],
}

impl Default for ObjectList {
    fn default() -> Self {
        Self {
            trace: Trace::default(),
            len: 0,
            dropped: 0,
            objects: [ObjectSummary::default(); MAX_OBJECTS],
        }
    }
}

/// As the trace, the objects it holds and the dropped count.
impl serde::Serialize for ObjectList {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("ObjectList", 3)?;
        st.serialize_field("trace", &self.trace)?;
        st.serialize_field("objects", self.as_slice())?;
        st.serialize_field("dropped", &self.dropped)?;
        st.end()
    }
}

impl ObjectList {
    /// Adds an object; past capacity it is counted in `dropped` and `false` is returned.
    pub fn push(&mut self, object: ObjectSummary) -> bool {
        let len = self.as_slice().len();
        if len == MAX_OBJECTS {
            self.dropped = self.dropped.saturating_add(1);
            return false;
        }
        self.objects[len] = object;
        self.len += 1;
        true
    }

    pub fn as_slice(&self) -> &[ObjectSummary] {
        &self.objects[..(self.len as usize).min(MAX_OBJECTS)]
    }
}

/// `perception/tracked` user header: the tracked object's clouds and its track.
///
/// The payload holds two clouds back to back: first the full-resolution crop of the object
/// from the raw frame ("preprocessing 2", thesis 1.2.6), `full_resolution_points` points,
/// then the low-resolution (downsampled, smoothed) cluster the tracker followed,
/// `low_resolution_points` points. `cloud.width` is their sum, `cloud.height` 1.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::TrackedHeader")]
#[repr(C)]
pub struct TrackedHeader {
    pub cloud: CloudHeader,
    /// Raw [`TrackStatus`].
    pub status: u32,
    /// Frames since the lock (reset on loss).
    pub frames_tracked: u32,
    pub object: ObjectSummary,
    /// Monotonic ns of the last frame the object was seen in.
    pub last_seen_ns: u64,
    /// Points of the full-resolution crop (the first part of the payload).
    pub full_resolution_points: u32,
    /// Points of the low-resolution cluster (the rest of the payload).
    pub low_resolution_points: u32,
    /// The table plane in the base frame: `n · p + d = 0` as `[nx, ny, nz, d]`, `n` pointing
    /// up; all zero when no table was found.
    pub table_plane: [f32; 4],
}

impl Default for TrackedHeader {
    fn default() -> Self {
        Self {
            cloud: CloudHeader::default(),
            status: TrackStatus::Searching as u32,
            frames_tracked: 0,
            object: ObjectSummary::default(),
            last_seen_ns: 0,
            full_resolution_points: 0,
            low_resolution_points: 0,
            table_plane: [0.0; 4],
        }
    }
}

impl TrackedHeader {
    pub fn status(&self) -> Option<TrackStatus> {
        TrackStatus::from_raw(self.status)
    }

    /// The payload split into (full resolution, low resolution); `None` if the counts do not
    /// add up to the payload (a peer's bug).
    pub fn split<'a, T>(&self, payload: &'a [T]) -> Option<(&'a [T], &'a [T])> {
        let full = self.full_resolution_points as usize;
        let low = self.low_resolution_points as usize;
        (full.checked_add(low) == Some(payload.len())).then(|| payload.split_at(full))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn object_list_counts_what_does_not_fit() {
        let mut l = ObjectList::default();
        for i in 0..MAX_OBJECTS + 3 {
            l.push(ObjectSummary {
                point_count: i as u32,
                ..Default::default()
            });
        }
        assert_eq!(l.as_slice().len(), MAX_OBJECTS);
        assert_eq!(l.dropped, 3);
        assert_eq!(l.as_slice()[5].point_count, 5);
    }

    #[test]
    fn tracked_payload_splits_into_full_and_low_resolution() {
        let h = TrackedHeader {
            full_resolution_points: 3,
            low_resolution_points: 2,
            ..Default::default()
        };
        let payload = [1, 2, 3, 4, 5];
        assert_eq!(h.split(&payload), Some((&payload[..3], &payload[3..])));
        assert_eq!(h.split(&payload[..4]), None);
    }

    #[test]
    fn track_status_decodes_known_values_only() {
        assert_eq!(TrackStatus::from_raw(2), Some(TrackStatus::Tracking));
        assert_eq!(TrackStatus::from_raw(0), None);
        assert_eq!(
            TrackedHeader::default().status(),
            Some(TrackStatus::Searching)
        );
    }
}
