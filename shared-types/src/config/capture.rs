//! `config/capture.toml`: the capture process (thesis 1.1) and its backends.
//!
//! Top-level keys say how frames are paced and delivered, whatever the backend; `[replay]`,
//! `[sim]` and `[kinect]` configure one backend each.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::{Validate, Validator};
use crate::pose::Pose;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaptureConfig {
    /// Where clouds come from.
    pub backend: Backend,
    /// Service to publish on.
    #[serde(default = "default_service")]
    pub service: String,
    /// Frames per second. Absent: as fast as subscribers take them (lossless,
    /// back-pressure), for the simulator as fast as it renders.
    #[serde(default = "default_rate")]
    pub rate_hz: Option<f64>,
    /// Stop after this many frames (absent: at the end of the source, or never).
    #[serde(default)]
    pub max_frames: Option<u64>,
    /// Subscribers that must be connected before the first frame is sent, so a consumer
    /// started at the same time does not miss the start.
    #[serde(default)]
    pub wait_for_subscribers: u32,
    /// Give up waiting for subscribers after this long (s).
    #[serde(default = "default_wait_timeout")]
    pub wait_timeout_s: f64,
    #[serde(default)]
    pub replay: ReplayConfig,
    #[serde(default)]
    pub sim: SimConfig,
    #[serde(default)]
    pub kinect: KinectSourceConfig,
    /// Replay and Kinect: pose of the camera's optical frame in the robot base frame (the
    /// simulator takes its camera from the scene).
    #[serde(default)]
    pub extrinsics: Extrinsics,
}

fn default_service() -> String {
    crate::services::CAMERA_POINTS.to_string()
}

fn default_rate() -> Option<f64> {
    Some(30.0)
}

fn default_wait_timeout() -> f64 {
    30.0
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// Recorded PCD/PLY files.
    Replay,
    /// The simulated Kinect rendering a scene file.
    Sim,
    /// A Kinect v1 through libfreenect (capture built with the `kinect` feature).
    Kinect,
}

/// Replay of recorded files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplayConfig {
    /// A PCD/PLY file, a folder (its files in name order) or a glob pattern (`data/*.pcd`,
    /// matches in name order). Relative to the config file.
    pub source: PathBuf,
    /// Start again after the last file.
    #[serde(rename = "loop")]
    pub loop_playback: bool,
    /// Frame the files' points are in. `camera`: transformed into the base frame with
    /// `extrinsics`. `base`: published as they are.
    pub input_frame: InputFrame,
    /// When frames go out: `rate` (at `rate_hz`, or as fast as taken) or `recorded` (as far
    /// apart as the times in the file names say: a recording plays at its own timing).
    pub timing: ReplayTiming,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self {
            source: PathBuf::new(),
            loop_playback: false,
            input_frame: InputFrame::Camera,
            timing: ReplayTiming::Rate,
        }
    }
}

/// How a replay is paced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReplayTiming {
    Rate,
    Recorded,
}

/// The simulated Kinect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Scene file (`config/scenes/*.toml`), relative to the config file.
    pub scene: PathBuf,
    /// Noise seed, overriding the scene's.
    pub seed: Option<u64>,
    /// Service for the ground truth published beside each frame; empty: none.
    pub truth_service: String,
    /// The arm config (`arm.toml`, relative to the config file) whose kinematics put the
    /// simulated gripper where the emulated modules' joints say: the world then follows
    /// `arm_modules_service` and the gripper grasps, carries and puts down objects. Empty: the
    /// world's gripper is not driven (objects stay where the scene put them).
    pub arm_config: PathBuf,
    /// The emulated modules' positions (`autodidact-schunk-sim`).
    pub arm_modules_service: String,
    /// Where the jaws meet an object is sent to the emulator on this service.
    pub schunk_faults_service: String,
    /// With `arm_config`: every object the gripper lets go of turns about its own vertical
    /// by a random angle within ± this (deg), as a real object slips when the jaws open, so
    /// the true turns differ from the nominal 2π/n the arm reports. Default 0 (exact).
    pub release_turn_noise_deg: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            scene: PathBuf::new(),
            seed: None,
            truth_service: crate::services::SIM_TRUTH.to_string(),
            arm_config: PathBuf::new(),
            arm_modules_service: crate::services::SIM_ARM_MODULES.to_string(),
            schunk_faults_service: crate::services::SIM_SCHUNK_FAULTS.to_string(),
            release_turn_noise_deg: 0.0,
        }
    }
}

/// The Kinect v1 through libfreenect (hardware reference §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KinectSourceConfig {
    /// libfreenect's device index (0: the first Kinect on the USB bus).
    pub device_index: u32,
    /// What the depth stream carries; decides the default intrinsics.
    pub depth_mode: KinectDepthMode,
    /// Pinhole intrinsics (px) of the image the depth is in. Absent: the mode's default
    /// (hardware reference §3.2: ROS's RGB defaults for `registered`, its depth/IR defaults for
    /// `11bit`).
    pub fx: Option<f64>,
    pub fy: Option<f64>,
    pub cx: Option<f64>,
    pub cy: Option<f64>,
    /// Depths outside `[min_depth_m, max_depth_m]` are "no data" (NaN). Default 0.5–4.0 m, the
    /// window §3.4 recommends for grasp perception.
    pub min_depth_m: f64,
    pub max_depth_m: f64,
    /// Pause between attempts to open a Kinect that is not there or was lost (s).
    pub retry_interval_s: f64,
    /// No frame for this long from an open device: it is taken as lost and opened again (s).
    pub frame_timeout_s: f64,
}

impl Default for KinectSourceConfig {
    fn default() -> Self {
        Self {
            device_index: 0,
            depth_mode: KinectDepthMode::Registered,
            fx: None,
            fy: None,
            cx: None,
            cy: None,
            min_depth_m: 0.5,
            max_depth_m: 4.0,
            retry_interval_s: 2.0,
            frame_timeout_s: 2.0,
        }
    }
}

impl KinectSourceConfig {
    /// `[fx, fy, cx, cy]`: the configured values, the mode's defaults where absent.
    pub fn intrinsics(&self) -> [f64; 4] {
        let [fx, fy, cx, cy] = self.depth_mode.default_intrinsics();
        [
            self.fx.unwrap_or(fx),
            self.fy.unwrap_or(fy),
            self.cx.unwrap_or(cx),
            self.cy.unwrap_or(cy),
        ]
    }
}

/// libfreenect's depth format (hardware reference §3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum KinectDepthMode {
    /// `FREENECT_DEPTH_REGISTERED`: millimetres reprojected onto the 640 × 480 RGB image
    /// (0 = no data), so colour and depth share a pixel.
    #[serde(rename = "registered")]
    Registered,
    /// `FREENECT_DEPTH_11BIT`: raw disparity in the depth camera's image (2047 = no data),
    /// converted with the §3.3 fit. The only format the packaged fakenect (0.5.3) replays.
    #[serde(rename = "11bit")]
    Raw11Bit,
}

impl KinectDepthMode {
    /// `[fx, fy, cx, cy]` of hardware reference §3.2 for the image this mode's depth is in.
    pub fn default_intrinsics(self) -> [f64; 4] {
        match self {
            Self::Registered => [525.0, 525.0, 319.5, 239.5],
            Self::Raw11Bit => [575.8157, 575.8157, 314.5, 235.5],
        }
    }

    /// The name in `capture.toml`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Registered => "registered",
            Self::Raw11Bit => "11bit",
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
        if let Some(rate) = self.rate_hz {
            v.in_range("rate_hz", rate, 0.01, 1000.0);
        }
        if self.max_frames == Some(0) {
            v.problem("max_frames", 0, "must be at least 1 (omit it for no limit)");
        }
        v.in_range("wait_for_subscribers", self.wait_for_subscribers, 0, 32);
        v.in_range("wait_timeout_s", self.wait_timeout_s, 0.0, 3600.0);
        match self.backend {
            Backend::Replay => v.section("replay", |v| {
                if self.replay.source.as_os_str().is_empty() {
                    v.problem(
                        "source",
                        &self.replay.source,
                        "a PCD file, folder or glob is required",
                    );
                }
            }),
            Backend::Sim => v.section("sim", |v| {
                if self.sim.scene.as_os_str().is_empty() {
                    v.problem("scene", &self.sim.scene, "a scene file is required");
                }
                v.in_range(
                    "release_turn_noise_deg",
                    self.sim.release_turn_noise_deg,
                    0.0,
                    45.0,
                );
            }),
            Backend::Kinect => v.section("kinect", |v| self.kinect.validate(v)),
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

impl Validate for KinectSourceConfig {
    fn validate(&self, v: &mut Validator) {
        v.in_range("device_index", self.device_index, 0, 63);
        for (key, value, max) in [
            ("fx", self.fx, 10_000.0),
            ("fy", self.fy, 10_000.0),
            ("cx", self.cx, 640.0),
            ("cy", self.cy, 480.0),
        ] {
            if let Some(value) = value {
                let min = if key.starts_with('f') { 1.0 } else { 0.0 };
                v.in_range(key, value, min, max);
            }
        }
        // FREENECT_DEPTH_MM_MAX_VALUE: libfreenect reports at most 10 m.
        v.in_range("min_depth_m", self.min_depth_m, 0.0, 10.0);
        v.in_range("max_depth_m", self.max_depth_m, 0.0, 10.0);
        if self.min_depth_m >= self.max_depth_m {
            v.problem(
                "max_depth_m",
                self.max_depth_m,
                format!("must be greater than min_depth_m ({})", self.min_depth_m),
            );
        }
        v.in_range("retry_interval_s", self.retry_interval_s, 0.05, 600.0);
        v.in_range("frame_timeout_s", self.frame_timeout_s, 0.1, 60.0);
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
        assert_eq!(c.rate_hz, Some(30.0));
        assert!(!c.replay.loop_playback);
        assert_eq!(c.replay.input_frame, InputFrame::Camera);
        assert_eq!(c.sim.truth_service, "sim/truth");
    }

    #[test]
    fn nan_rate_and_infinite_extrinsics_are_refused() {
        let err = parse::<CaptureConfig>(
            "backend = 'replay'\nrate_hz = nan\n[replay]\nsource = 'a.pcd'\n\
             [extrinsics]\ntranslation_m = [0.0, inf, 0.0]\n",
            Path::new("capture.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("rate_hz = NaN: must be in [0.01, 1000]"),
            "{err}"
        );
        assert!(err.contains("extrinsics.translation_m"), "{err}");
    }

    #[test]
    fn each_backend_requires_its_source() {
        let err = parse::<CaptureConfig>("backend = 'sim'\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("sim.scene"), "{err}");
        let err = parse::<CaptureConfig>("backend = 'replay'\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("replay.source"), "{err}");
    }

    #[test]
    fn unknown_backend_lists_the_known_ones() {
        let err = parse::<CaptureConfig>("backend = 'webcam'\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("backend"), "{err}");
        assert!(err.contains("replay") && err.contains("sim"), "{err}");
    }

    #[test]
    fn kinect_defaults_follow_the_depth_mode() {
        let c: CaptureConfig = parse("backend = 'kinect'\n", Path::new("c.toml")).unwrap();
        assert_eq!(c.kinect.depth_mode, KinectDepthMode::Registered);
        assert_eq!(c.kinect.intrinsics(), [525.0, 525.0, 319.5, 239.5]);
        let c: CaptureConfig = parse(
            "backend = 'kinect'\n[kinect]\ndepth_mode = '11bit'\nfx = 580.0\n",
            Path::new("c.toml"),
        )
        .unwrap();
        assert_eq!(c.kinect.intrinsics(), [580.0, 575.8157, 314.5, 235.5]);
    }

    #[test]
    fn bad_kinect_values_are_named() {
        let err = parse::<CaptureConfig>(
            "backend = 'kinect'\n[kinect]\ncx = 700.0\nmin_depth_m = 3.0\nmax_depth_m = 1.0\n\
             retry_interval_s = 0.0\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("kinect.cx = 700.0: must be in [0, 640]"),
            "{err}"
        );
        assert!(
            err.contains("kinect.max_depth_m = 1.0: must be greater than min_depth_m (3)"),
            "{err}"
        );
        assert!(err.contains("kinect.retry_interval_s"), "{err}");
        let err = parse::<CaptureConfig>(
            "backend = 'kinect'\n[kinect]\ndepth_mode = 'mm'\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("registered") && err.contains("11bit"), "{err}");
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
