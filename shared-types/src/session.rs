//! The session folder's manifest (`LIBRARY/sessions/<session>/manifest.json`): the file the
//! supervisor's view store writes (thesis 1.2.4, the PC-controller) and the reconstruction
//! reads. One definition, so the two processes cannot disagree about the format.

use serde::{Deserialize, Serialize};

/// The manifest's file name in a session folder.
pub const MANIFEST_FILE: &str = "manifest.json";

/// Where a session stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SessionState {
    /// Views are being collected.
    Collecting,
    /// n views stored; the reconstruction may run.
    Complete,
    /// The model was built (its folder in `model`).
    Reconstructed,
    /// Given up (`reason`).
    Abandoned,
}

impl SessionState {
    pub fn name(self) -> &'static str {
        match self {
            Self::Collecting => "collecting",
            Self::Complete => "complete",
            Self::Reconstructed => "reconstructed",
            Self::Abandoned => "abandoned",
        }
    }
}

/// The arm when the view was taken.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ArmSnapshot {
    pub joints_rad: [f32; 7],
    pub gripper_width_m: f32,
    pub phase: String,
}

/// One stored view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewEntry {
    /// 1-based.
    pub index: u32,
    /// The object's nominal rotation relative to view 1 (rad, right-handed about base z):
    /// (index − 1) · 2π/n, as the arm turned it.
    pub nominal_angle_rad: f64,
    /// Capture stamp of the frame (monotonic ns) and its sequence on `camera/points`.
    pub capture_stamp_ns: u64,
    pub cloud_sequence: u64,
    /// When the view was written (wall clock, ns since the Unix epoch).
    pub stored_unix_ns: u64,
    pub full: String,
    pub low: String,
    pub full_points: usize,
    pub low_points: usize,
    /// Centroid of the low-resolution cluster (base frame, m).
    pub centroid_m: [f32; 3],
    pub arm: ArmSnapshot,
    /// The turn since the previous view (none for view 1, or when the arm's goal is unknown).
    #[serde(default)]
    pub turn: Option<Turn>,
    /// The table plane perception found in the frame (base frame, `n · p + d = 0` as
    /// `[nx, ny, nz, d]`, `n` up); none when it found none.
    #[serde(default)]
    pub table_plane: Option<[f32; 4]>,
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub session: String,
    pub state: SessionState,
    /// n of thesis 3.2.
    pub views_total: u32,
    /// The camera position in the base frame (for the registration's v_init, 1.2.5).
    pub camera_position_m: [f64; 3],
    pub track_id: u32,
    pub views: Vec<ViewEntry>,
    #[serde(default)]
    pub reason: String,
    /// The model folder once reconstructed.
    #[serde(default)]
    pub model: String,
    /// The arm goal in flight (written before it is sent, cleared when the next view is
    /// stored): a supervisor restarted meanwhile waits for it instead of turning the object
    /// twice.
    #[serde(default)]
    pub pending_goal: Option<PendingGoal>,
}

/// An arm goal sent for this session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PendingGoal {
    pub goal_id: u64,
    pub command: String,
    /// A manipulation's turn: about the vertical through the grasp's TCP (base frame, m) …
    #[serde(default)]
    pub turn_about_m: Option<[f64; 3]>,
    /// … by this angle (rad, right-handed about base z).
    #[serde(default)]
    pub angle_rad: f64,
}

/// The turn that took the object from the previous view to this one, as the arm was asked
/// to make it: the reconstruction composes these into each view's starting pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Turn {
    pub goal_id: u64,
    /// A point on the vertical the object turned about (the grasp's TCP, base frame, m).
    pub about_m: [f64; 3],
    /// Right-handed about base z (rad).
    pub angle_rad: f64,
}

/// The model folder of a session folder: `LIBRARY/sessions/<name>` → `LIBRARY/models/<name>`
/// (`None` when `session_dir` has no such parents).
pub fn model_dir_for(session_dir: &std::path::Path) -> Option<std::path::PathBuf> {
    let name = session_dir.file_name()?;
    let library = session_dir.parent()?.parent()?;
    Some(library.join("models").join(name))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn model_dir_mirrors_the_session_dir() {
        assert_eq!(
            model_dir_for(Path::new("/lib/sessions/s1")).unwrap(),
            Path::new("/lib/models/s1")
        );
        assert_eq!(model_dir_for(Path::new("s1")), None);
    }

    #[test]
    fn manifest_refuses_unknown_keys() {
        let text = r#"{"session":"s","state":"complete","views_total":2,
            "camera_position_m":[0,0,1],"track_id":1,"views":[],"colour":1}"#;
        let e = serde_json::from_str::<Manifest>(text).unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
    }
}
