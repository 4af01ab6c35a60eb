//! `config/capture.toml`: the capture process (thesis 1.1) and its backends.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::{Validate, Validator};
use crate::pose::Pose;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaptureConfig {
    /// Where clouds come from. Only `replay` exists so far; `kinect` and `sim` join with
    /// their drivers.
    pub backend: Backend,
    /// Service to publish on.
    #[serde(default = "default_service")]
    pub service: String,
    #[serde(default)]
    pub replay: ReplayConfig,
    /// Pose of the camera's optical frame in the robot base frame.
    #[serde(default)]
    pub extrinsics: Extrinsics,
}

fn default_service() -> String {
    crate::services::CAMERA_POINTS.to_string()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// Recorded PCD files.
    Replay,
}

/// Replay of recorded PCD files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplayConfig {
    /// A PCD file, a folder (its `*.pcd` files in name order) or a glob pattern
    /// (`data/*.pcd`, matches in name order). Relative to the config file.
    pub source: PathBuf,
    /// Frames per second. Absent: as fast as subscribers take them (lossless, back-pressure).
    pub rate_hz: Option<f64>,
    /// Start again after the last file.
    #[serde(rename = "loop")]
    pub loop_playback: bool,
    /// Stop after this many frames (absent: after the last file, or never when looping).
    pub max_frames: Option<u64>,
    /// Subscribers that must be connected before the first frame is sent, so a consumer
    /// started at the same time does not miss the start.
    pub wait_for_subscribers: u32,
    /// Give up waiting for subscribers after this long (s).
    pub wait_timeout_s: f64,
    /// Frame the files' points are in. `camera`: transformed into the base frame with
    /// `extrinsics`. `base`: published as they are.
    pub input_frame: InputFrame,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self {
            source: PathBuf::new(),
            rate_hz: Some(30.0),
            loop_playback: false,
            max_frames: None,
            wait_for_subscribers: 0,
            wait_timeout_s: 30.0,
            input_frame: InputFrame::Camera,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputFrame {
    Camera,
    Base,
}

/// Camera pose in the base frame (URDF convention: translation, then roll-pitch-yaw about
/// fixed x, y, z).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Extrinsics {
    pub translation_m: [f64; 3],
    pub rpy_rad: [f64; 3],
}

impl Default for Extrinsics {
    /// A nominal mount: 1.1 m above the base origin, looking along +x and 45° down (optical
    /// z forward, y down). Calibrate for a real robot.
    fn default() -> Self {
        Self {
            translation_m: [0.0, 0.0, 1.1],
            rpy_rad: [
                -(std::f64::consts::FRAC_PI_2 + std::f64::consts::FRAC_PI_4),
                0.0,
                -std::f64::consts::FRAC_PI_2,
            ],
        }
    }
}

impl Extrinsics {
    pub fn pose(&self) -> Pose {
        Pose::from_translation_rpy(self.translation_m, self.rpy_rad)
    }
}

impl Validate for CaptureConfig {
    fn validate(&self, v: &mut Validator) {
        if self.service.is_empty() {
            v.problem("service", &self.service, "must not be empty");
        }
        match self.backend {
            Backend::Replay => v.section("replay", |v| {
                let r = &self.replay;
                if r.source.as_os_str().is_empty() {
                    v.problem(
                        "source",
                        &r.source,
                        "a PCD file, folder or glob is required",
                    );
                }
                if let Some(rate) = r.rate_hz {
                    v.in_range("rate_hz", rate, 0.01, 1000.0);
                }
                if r.max_frames == Some(0) {
                    v.problem("max_frames", 0, "must be at least 1 (omit it for no limit)");
                }
                v.in_range("wait_for_subscribers", r.wait_for_subscribers, 0, 32);
                v.in_range("wait_timeout_s", r.wait_timeout_s, 0.0, 3600.0);
            }),
        }
        v.section("extrinsics", |v| {
            v.finite_within("translation_m", &self.extrinsics.translation_m, 10.0);
            v.finite_within(
                "rpy_rad",
                &self.extrinsics.rpy_rad,
                2.0 * std::f64::consts::PI,
            );
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse;
    use std::path::Path;

    #[test]
    fn minimal_replay_config_gets_defaults() {
        let c: CaptureConfig = parse(
            "backend = 'replay'\n[replay]\nsource = 'scenes/*.pcd'\n",
            Path::new("capture.toml"),
        )
        .unwrap();
        assert_eq!(c.service, "camera/points");
        assert_eq!(c.replay.rate_hz, Some(30.0));
        assert!(!c.replay.loop_playback);
        assert_eq!(c.replay.input_frame, InputFrame::Camera);
    }

    #[test]
    fn nan_rate_and_infinite_extrinsics_are_refused() {
        let err = parse::<CaptureConfig>(
            "backend = 'replay'\n[replay]\nsource = 'a.pcd'\nrate_hz = nan\n\
             [extrinsics]\ntranslation_m = [0.0, inf, 0.0]\n",
            Path::new("capture.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("replay.rate_hz = NaN: must be in [0.01, 1000]"),
            "{err}"
        );
        assert!(err.contains("extrinsics.translation_m"), "{err}");
    }

    #[test]
    fn unknown_backend_lists_the_known_ones() {
        let err = parse::<CaptureConfig>("backend = 'webcam'\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("backend"), "{err}");
        assert!(err.contains("replay"), "{err}");
    }

    #[test]
    fn default_extrinsics_look_forward_and_down() {
        let iso = Extrinsics::default().pose().to_isometry();
        // Optical z (viewing direction) in the base frame.
        let view = iso.rotation * nalgebra::Vector3::new(0.0f32, 0.0, 1.0);
        assert!(
            view.x > 0.7 && view.z < -0.7 && view.y.abs() < 1e-6,
            "{view}"
        );
        // Optical y (image down) points mostly down too.
        let down = iso.rotation * nalgebra::Vector3::new(0.0f32, 1.0, 0.0);
        assert!(down.z < -0.7, "{down}");
    }
}
