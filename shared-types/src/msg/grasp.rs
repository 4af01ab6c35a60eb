//! `grasp/pose`: the grasp solver's answer for the tracked object (thesis chapter 2).

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::Trace;

/// Whether the grasp may be executed, and if not, why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum GraspVerdict {
    /// Collision-free and within the gripper's stroke: may be executed.
    Valid = 1,
    /// No grasp candidate could be computed (too few points, degenerate shape).
    NoCandidate = 2,
    /// The best candidate collides with the table or the object (thesis 2.2.5).
    Collision = 3,
    /// The object is wider than the gripper opens (PG70: 70 mm).
    TooWide = 4,
    /// The TCP pose cannot be reached by the arm.
    Unreachable = 5,
    /// The candidate's quality is below the configured threshold.
    LowQuality = 6,
}

impl GraspVerdict {
    pub fn from_raw(raw: u32) -> Option<Self> {
        match raw {
            1 => Some(Self::Valid),
            2 => Some(Self::NoCandidate),
            3 => Some(Self::Collision),
            4 => Some(Self::TooWide),
            5 => Some(Self::Unreachable),
            6 => Some(Self::LowQuality),
            _ => None,
        }
    }
}

/// Which path of the thesis produced the grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum GraspPath {
    /// 2.2.1: geometric estimate from the object's principal axes.
    GeometricEstimate = 1,
    /// 2.2.2: support points on the object's silhouette.
    SupportPoints = 2,
    /// 2.2.3: special viewpoint (object seen from straight above or side).
    SpecialViewpoint = 3,
    /// 2.2.4: surface grasp estimation with curvature and obliqueness.
    SurfaceEstimate = 4,
}

impl GraspPath {
    pub fn from_raw(raw: u32) -> Option<Self> {
        match raw {
            1 => Some(Self::GeometricEstimate),
            2 => Some(Self::SupportPoints),
            3 => Some(Self::SpecialViewpoint),
            4 => Some(Self::SurfaceEstimate),
            _ => None,
        }
    }

    pub fn thesis_section(self) -> &'static str {
        match self {
            Self::GeometricEstimate => "2.2.1",
            Self::SupportPoints => "2.2.2",
            Self::SpecialViewpoint => "2.2.3",
            Self::SurfaceEstimate => "2.2.4",
        }
    }
}

/// `grasp/pose`: a grasp for the tracked object, base frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::GraspResult")]
#[repr(C)]
pub struct GraspResult {
    pub trace: Trace,
    /// Raw [`GraspVerdict`].
    pub verdict: u32,
    /// Raw [`GraspPath`].
    pub path: u32,
    /// Track the grasp is for (see `perception/tracked`).
    pub track_id: u32,
    /// Grasp quality in [0, 1]; higher is better.
    pub quality: f32,
    /// Tool centre point position (m).
    pub tcp_position_m: [f32; 3],
    /// Gripper orientation, unit quaternion `[x, y, z, w]`.
    pub orientation_xyzw: [f32; 4],
    /// Contact points of the two fingers on the object (m).
    pub finger_tips_m: [[f32; 3]; 2],
    /// Jaw opening needed before closing (m).
    pub opening_width_m: f32,
    /// Candidates the evaluation (thesis 2.2.5) looked at before this verdict.
    pub candidates_evaluated: u32,
    /// Time the solver took for this grasp (ns).
    pub compute_time_ns: u64,
}

impl Default for GraspResult {
    fn default() -> Self {
        Self {
            trace: Trace::default(),
            verdict: GraspVerdict::NoCandidate as u32,
            path: GraspPath::GeometricEstimate as u32,
            track_id: 0,
            quality: 0.0,
            tcp_position_m: [0.0; 3],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
            finger_tips_m: [[0.0; 3]; 2],
            opening_width_m: 0.0,
            candidates_evaluated: 0,
            compute_time_ns: 0,
        }
    }
}

impl GraspResult {
    pub fn verdict(&self) -> Option<GraspVerdict> {
        GraspVerdict::from_raw(self.verdict)
    }

    pub fn path(&self) -> Option<GraspPath> {
        GraspPath::from_raw(self.path)
    }

    /// Valid and made only of finite numbers: what the supervisor requires before executing.
    pub fn is_executable(&self) -> bool {
        self.verdict() == Some(GraspVerdict::Valid)
            && self.quality.is_finite()
            && self.opening_width_m.is_finite()
            && self
                .tcp_position_m
                .iter()
                .chain(&self.orientation_xyzw)
                .chain(self.finger_tips_m.iter().flatten())
                .all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_valid_finite_grasp_is_executable() {
        let mut g = GraspResult {
            verdict: GraspVerdict::Valid as u32,
            ..Default::default()
        };
        assert!(g.is_executable());
        g.finger_tips_m[1][2] = f32::NAN;
        assert!(!g.is_executable());
        assert!(!GraspResult::default().is_executable());
    }

    #[test]
    fn paths_name_their_thesis_section() {
        assert_eq!(GraspPath::from_raw(4).unwrap().thesis_section(), "2.2.4");
        assert_eq!(GraspPath::from_raw(9), None);
        assert_eq!(GraspVerdict::from_raw(3), Some(GraspVerdict::Collision));
    }
}
