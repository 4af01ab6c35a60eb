//! The Kinect v1 backend: depth and colour through libfreenect into an organized 640 × 480
//! cloud in the camera optical frame (z forward, x right, y down), invalid pixels NaN
//! (hardware reference §3, "Kinect v1 (Xbox 360) camera and depth model").
//!
//! * **Depth.** `kinect.depth_mode = "registered"` (`FREENECT_DEPTH_REGISTERED`, the default):
//!   millimetres reprojected by libfreenect onto the RGB image, 0 = no data (§3.1), so a
//!   pixel's depth and colour belong together; back-projected with the RGB intrinsics
//!   (§3.2, ROS default 525 / 319.5 / 239.5). `"11bit"` (`FREENECT_DEPTH_11BIT`): raw disparity
//!   in the depth camera's image, 2047 = no data, Z = 1 / (3.3309495161 − 0.0030711016 · raw)
//!   (§3.3, the same fit the simulator quantises with, [`sim::kinect::raw_to_depth`]), with
//!   the depth/IR intrinsics (575.8157 / 314.5 / 235.5); the colour at the same pixel is then
//!   off by the cameras' ≈ 2.5 cm baseline. `11bit` is the only format the packaged fakenect
//!   (0.5.3) replays.
//! * **Validity.** Depths outside `[kinect.min_depth_m, kinect.max_depth_m]` (default 0.5–4 m,
//!   §3.4) are NaN, as are the sensor's own "no data" values.
//! * **Conversion** ([`depth_to_cloud`]) is a plain function, built without the feature.
//! * **Device** ([`KinectDriver`], [`KinectDevice`]): with the `kinect` feature,
//!   `crate::kinect_device::LibfreenectDriver` (libfreenect's asynchronous API); tests drive
//!   [`KinectSource`] with fakes.
//! * **Errors and retries.** No Kinect at `kinect.device_index`, or one that stops delivering
//!   frames for `kinect.frame_timeout_s` (unplugged), is reported ("no Kinect found (device
//!   index 0): is it plugged in …", "Kinect (device index 0) lost: …") and opened again every
//!   `kinect.retry_interval_s`, for as long as the process runs. The first failure of a streak
//!   and each new reason are logged at warn, repeats at attempts 2, 4, 8, … and every 64th
//!   (the rest at debug), so an absent camera does not flood the log; success after failures
//!   is logged at info. Waiting goes through a sleeper that returns `false` on SIGTERM /
//!   SIGINT, which ends the source.
//!
//! The source emits frames in the camera frame ([`FrameSource::in_base_frame`] is false): the
//! capture loop applies `[extrinsics]`.

use std::path::PathBuf;
use std::time::Duration;

use cloud_io::{PointCloud, Viewpoint};
use shared_types::PointXYZRGB;
use shared_types::config::{KinectDepthMode, KinectSourceConfig};
use tracing::{debug, info, warn};

use crate::error::CaptureError;
use crate::source::{Frame, FrameSource};

/// Image size of every mode this backend uses (`FREENECT_RESOLUTION_MEDIUM`).
pub const WIDTH: u32 = 640;
pub const HEIGHT: u32 = 480;
/// Depth values per frame.
pub const DEPTH_PIXELS: usize = (WIDTH * HEIGHT) as usize;
/// Bytes of one RGB frame (8-bit R, G, B per pixel).
pub const RGB_BYTES: usize = DEPTH_PIXELS * 3;

/// How a depth image is turned into points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthCamera {
    pub mode: KinectDepthMode,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub min_depth_m: f64,
    pub max_depth_m: f64,
}

impl DepthCamera {
    pub fn from_config(config: &KinectSourceConfig) -> Self {
        let [fx, fy, cx, cy] = config.intrinsics();
        Self {
            mode: config.depth_mode,
            fx,
            fy,
            cx,
            cy,
            min_depth_m: config.min_depth_m,
            max_depth_m: config.max_depth_m,
        }
    }

    /// The depth (m) a pixel value stands for in this mode, `None` for "no data" and for
    /// depths outside the valid window.
    pub fn depth_m(&self, value: u16) -> Option<f64> {
        let z = match self.mode {
            KinectDepthMode::Registered => (value != 0).then(|| f64::from(value) / 1000.0),
            KinectDepthMode::Raw11Bit => sim::kinect::raw_to_depth(value),
        }?;
        (z >= self.min_depth_m && z <= self.max_depth_m).then_some(z)
    }
}

/// A depth image (`WIDTH × HEIGHT` u16, row-major, in `camera.mode`'s encoding) and the RGB
/// image beside it (`WIDTH × HEIGHT × 3` bytes) as an organized cloud in the camera optical
/// frame: pixel (u, v) with depth Z at `((u − cx) Z / fx, (v − cy) Z / fy, Z)`, its colour
/// packed `0x00RRGGBB`; pixels without a valid depth are [`PointXYZRGB::INVALID`].
pub fn depth_to_cloud(
    depth: &[u16],
    rgb: &[u8],
    camera: &DepthCamera,
) -> Result<PointCloud, CaptureError> {
    if depth.len() != DEPTH_PIXELS {
        return Err(CaptureError::KinectFrame(format!(
            "depth image of {} values, {DEPTH_PIXELS} ({WIDTH}x{HEIGHT}) expected",
            depth.len()
        )));
    }
    if rgb.len() != RGB_BYTES {
        return Err(CaptureError::KinectFrame(format!(
            "RGB image of {} bytes, {RGB_BYTES} ({WIDTH}x{HEIGHT}x3) expected",
            rgb.len()
        )));
    }
    let width = WIDTH as usize;
    let points = depth
        .iter()
        .zip(rgb.chunks_exact(3))
        .enumerate()
        .map(|(i, (&value, c))| match camera.depth_m(value) {
            Some(z) => {
                let (u, v) = ((i % width) as f64, (i / width) as f64);
                PointXYZRGB::new(
                    ((u - camera.cx) * z / camera.fx) as f32,
                    ((v - camera.cy) * z / camera.fy) as f32,
                    z as f32,
                    PointXYZRGB::pack_rgb(c[0], c[1], c[2]),
                )
            }
            None => PointXYZRGB::INVALID,
        })
        .collect();
    Ok(PointCloud {
        width: WIDTH,
        height: HEIGHT,
        points,
        labels: None,
        has_color: true,
        viewpoint: Viewpoint::IDENTITY,
    })
}

/// One frame as a device delivers it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawFrame {
    /// `DEPTH_PIXELS` values in the mode's encoding.
    pub depth: Vec<u16>,
    /// `RGB_BYTES` bytes.
    pub rgb: Vec<u8>,
    /// The device's timestamp of the depth frame.
    pub timestamp: u32,
}

/// An open Kinect.
pub trait KinectDevice {
    /// Waits up to `timeout` for the next depth frame and the newest colour image into `out`;
    /// [`CaptureError::KinectLost`] when none comes or the device fails.
    fn grab(&mut self, timeout: Duration, out: &mut RawFrame) -> Result<(), CaptureError>;
}

/// Opens Kinects.
pub trait KinectDriver {
    /// Opens device `index` streaming depth in `mode` and RGB;
    /// [`CaptureError::KinectNotFound`] when there is none to open.
    fn open(
        &mut self,
        index: u32,
        mode: KinectDepthMode,
    ) -> Result<Box<dyn KinectDevice>, CaptureError>;

    /// For logs.
    fn name(&self) -> &str;
}

/// Sleeps between retries; returns `false` when the process should stop instead.
pub type Sleeper = Box<dyn FnMut(Duration) -> bool>;

/// The Kinect as a [`FrameSource`], reopening it whenever it is missing or lost.
pub struct KinectSource {
    driver: Box<dyn KinectDriver>,
    device: Option<Box<dyn KinectDevice>>,
    sleeper: Sleeper,
    index: u32,
    camera: DepthCamera,
    retry_interval: Duration,
    frame_timeout: Duration,
    raw: RawFrame,
    /// Failed attempts since the last frame (or the start).
    failures: u64,
    last_error: Option<String>,
    frames: u64,
}

impl KinectSource {
    /// A source for `config` (validated); the device is opened on the first frame.
    pub fn new(
        config: &KinectSourceConfig,
        driver: Box<dyn KinectDriver>,
        sleeper: Sleeper,
    ) -> Self {
        Self {
            driver,
            device: None,
            sleeper,
            index: config.device_index,
            camera: DepthCamera::from_config(config),
            retry_interval: Duration::from_secs_f64(config.retry_interval_s),
            frame_timeout: Duration::from_secs_f64(config.frame_timeout_s),
            raw: RawFrame::default(),
            failures: 0,
            last_error: None,
            frames: 0,
        }
    }

    /// The message of the most recent failure (not found, lost), if there was one.
    pub fn last_error(&self) -> Option<&str> {
        self.last_error.as_deref()
    }

    /// Failed attempts since the last frame.
    pub fn failures(&self) -> u64 {
        self.failures
    }

    pub fn camera(&self) -> &DepthCamera {
        &self.camera
    }

    /// Reports `error`, waits the retry interval; `false` when the process should stop.
    fn failed(&mut self, error: &CaptureError) -> bool {
        self.failures += 1;
        let message = error.to_string();
        let new_reason = self.last_error.as_deref() != Some(message.as_str());
        let attempt = self.failures;
        let retry_in_s = self.retry_interval.as_secs_f64();
        if new_reason || attempt.is_power_of_two() || attempt.is_multiple_of(64) {
            warn!(attempt, retry_in_s, "{message}; retrying");
        } else {
            debug!(attempt, retry_in_s, "{message}; retrying");
        }
        self.last_error = Some(message);
        let go_on = (self.sleeper)(self.retry_interval);
        if !go_on {
            info!(
                device_index = self.index,
                "stopped while waiting for the Kinect"
            );
        }
        go_on
    }
}

impl FrameSource for KinectSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, CaptureError> {
        loop {
            if self.device.is_none() {
                match self.driver.open(self.index, self.camera.mode) {
                    Ok(device) => {
                        info!(
                            device_index = self.index,
                            depth_mode = self.camera.mode.name(),
                            driver = self.driver.name(),
                            "Kinect open"
                        );
                        self.device = Some(device);
                    }
                    Err(e) => {
                        if !self.failed(&e) {
                            return Ok(None);
                        }
                        continue;
                    }
                }
            }
            let Some(device) = self.device.as_mut() else {
                continue;
            };
            match device.grab(self.frame_timeout, &mut self.raw) {
                Ok(()) => {
                    let cloud = depth_to_cloud(&self.raw.depth, &self.raw.rgb, &self.camera)?;
                    if self.failures > 0 {
                        info!(
                            device_index = self.index,
                            failed_attempts = self.failures,
                            "Kinect frames again"
                        );
                        self.failures = 0;
                    }
                    self.frames += 1;
                    return Ok(Some(Frame {
                        cloud,
                        origin: PathBuf::from(format!("kinect:{}", self.index)),
                        origin_stamp_ns: shared_types::clock::realtime_ns(),
                        truth: None,
                    }));
                }
                Err(e) => {
                    // Closed before the wait, so the next attempt starts from a fresh context.
                    self.device = None;
                    if !self.failed(&e) {
                        return Ok(None);
                    }
                }
            }
        }
    }

    fn describe(&self) -> String {
        format!(
            "Kinect v1 device {} via {}, depth {} (fx {} fy {} cx {} cy {}, {}-{} m)",
            self.index,
            self.driver.name(),
            self.camera.mode.name(),
            self.camera.fx,
            self.camera.fy,
            self.camera.cx,
            self.camera.cy,
            self.camera.min_depth_m,
            self.camera.max_depth_m
        )
    }
}

/// The configured Kinect as the capture process's source; `sleeper` makes the waiting
/// between retries (called only when the backend is built, so its error type is the
/// caller's). Without the `kinect` feature: [`CaptureError::KinectNotBuilt`], naming the
/// feature.
pub fn open_source<E: From<CaptureError>>(
    config: &KinectSourceConfig,
    sleeper: impl FnOnce() -> Result<Sleeper, E>,
) -> Result<Box<dyn FrameSource>, E> {
    #[cfg(feature = "kinect")]
    {
        Ok(Box::new(KinectSource::new(
            config,
            Box::new(crate::kinect_device::LibfreenectDriver),
            sleeper()?,
        )))
    }
    #[cfg(not(feature = "kinect"))]
    {
        let _ = (config, sleeper);
        Err(CaptureError::KinectNotBuilt.into())
    }
}

#[cfg(test)]
mod tests {
    use std::cell::RefCell;
    use std::collections::VecDeque;
    use std::rc::Rc;

    use super::*;

    fn camera(mode: KinectDepthMode) -> DepthCamera {
        DepthCamera::from_config(&KinectSourceConfig {
            depth_mode: mode,
            ..Default::default()
        })
    }

    fn image(fill: u16) -> (Vec<u16>, Vec<u8>) {
        (vec![fill; DEPTH_PIXELS], vec![0; RGB_BYTES])
    }

    #[test]
    fn registered_millimetres_back_project_with_the_rgb_intrinsics() {
        let cam = camera(KinectDepthMode::Registered);
        let (mut depth, mut rgb) = image(0);
        // Pixel (u, v) = (419.5 → 420, 139.5 → 140) at 1.05 m.
        let i = 140 * 640 + 420;
        depth[i] = 1050;
        rgb[3 * i..3 * i + 3].copy_from_slice(&[10, 20, 30]);
        let cloud = depth_to_cloud(&depth, &rgb, &cam).unwrap();
        assert_eq!((cloud.width, cloud.height), (640, 480));
        let p = cloud.points[i];
        assert!((p.z - 1.05).abs() < 1e-6, "{p:?}");
        assert!((f64::from(p.x) - (420.0 - 319.5) * 1.05 / 525.0).abs() < 1e-6);
        assert!((f64::from(p.y) - (140.0 - 239.5) * 1.05 / 525.0).abs() < 1e-6);
        assert_eq!(p.rgb_bytes(), (10, 20, 30));
        // 0 is "no data": every other pixel is NaN, and the grid stays a grid.
        assert_eq!(cloud.points.iter().filter(|p| p.is_finite()).count(), 1);
        assert!(cloud.points[0].x.is_nan());
    }

    #[test]
    fn depths_outside_the_window_are_nan() {
        let cam = camera(KinectDepthMode::Registered);
        assert_eq!(cam.depth_m(499), None);
        assert_eq!(cam.depth_m(500), Some(0.5));
        assert_eq!(cam.depth_m(4000), Some(4.0));
        assert_eq!(cam.depth_m(4001), None);
        assert_eq!(cam.depth_m(10_000), None);
    }

    #[test]
    fn raw_11bit_uses_the_disparity_fit() {
        let cam = camera(KinectDepthMode::Raw11Bit);
        assert_eq!(cam.fx, 575.8157);
        // hardware reference §3.3: raw 759 ≈ 1.0 m, 922 ≈ 2.0 m; 2047 = no data.
        assert!((cam.depth_m(759).unwrap() - 1.0).abs() < 0.003);
        assert!((cam.depth_m(922).unwrap() - 2.0).abs() < 0.02);
        assert_eq!(cam.depth_m(2047), None);
        // Raw 0 is 0.30 m, below the window.
        assert_eq!(cam.depth_m(0), None);
        let (depth, rgb) = image(sim::kinect::depth_to_raw(1.5));
        let cloud = depth_to_cloud(&depth, &rgb, &cam).unwrap();
        let centre = cloud.points[235 * 640 + 314];
        assert!((centre.z - 1.5).abs() < 0.004, "{centre:?}");
        assert!(
            centre.x.abs() < 0.002 && centre.y.abs() < 0.002,
            "{centre:?}"
        );
    }

    #[test]
    fn wrong_buffer_sizes_are_refused() {
        let cam = camera(KinectDepthMode::Registered);
        let err = depth_to_cloud(&[0; 10], &[0; RGB_BYTES], &cam).unwrap_err();
        assert!(
            err.to_string().contains("depth image of 10 values"),
            "{err}"
        );
        let err = depth_to_cloud(&[0; DEPTH_PIXELS], &[0; 5], &cam).unwrap_err();
        assert!(err.to_string().contains("RGB image of 5 bytes"), "{err}");
    }

    /// What a fake device does on each open / grab.
    enum Step {
        NotFound,
        Open,
        Frame(u16),
        Lost,
    }

    struct FakeDriver(Rc<RefCell<VecDeque<Step>>>);
    struct FakeDevice(Rc<RefCell<VecDeque<Step>>>);

    impl KinectDriver for FakeDriver {
        fn open(
            &mut self,
            index: u32,
            _mode: KinectDepthMode,
        ) -> Result<Box<dyn KinectDevice>, CaptureError> {
            match self.0.borrow_mut().pop_front() {
                Some(Step::Open) => Ok(Box::new(FakeDevice(self.0.clone()))),
                _ => Err(CaptureError::KinectNotFound {
                    index,
                    detail: "libfreenect sees 0 Kinects".into(),
                }),
            }
        }

        fn name(&self) -> &str {
            "fake"
        }
    }

    impl KinectDevice for FakeDevice {
        fn grab(&mut self, _timeout: Duration, out: &mut RawFrame) -> Result<(), CaptureError> {
            match self.0.borrow_mut().pop_front() {
                Some(Step::Frame(mm)) => {
                    out.depth = vec![mm; DEPTH_PIXELS];
                    out.rgb = vec![7; RGB_BYTES];
                    Ok(())
                }
                _ => Err(CaptureError::KinectLost {
                    index: 0,
                    reason: "no depth frame for 2.0 s (unplugged?)".into(),
                }),
            }
        }
    }

    fn source(
        steps: Vec<Step>,
        stop_after_sleeps: usize,
    ) -> (KinectSource, Rc<RefCell<Vec<Duration>>>) {
        let sleeps = Rc::new(RefCell::new(Vec::new()));
        let recorded = sleeps.clone();
        let config = KinectSourceConfig {
            retry_interval_s: 0.5,
            ..Default::default()
        };
        let source = KinectSource::new(
            &config,
            Box::new(FakeDriver(Rc::new(RefCell::new(steps.into())))),
            Box::new(move |d| {
                recorded.borrow_mut().push(d);
                recorded.borrow().len() < stop_after_sleeps
            }),
        );
        (source, sleeps)
    }

    #[test]
    fn a_missing_kinect_is_reported_and_retried_at_the_interval() {
        use Step::*;
        let (mut src, sleeps) = source(vec![NotFound, NotFound, Open, Frame(1000)], 10);
        let frame = src.next_frame().unwrap().unwrap();
        assert_eq!(frame.cloud.points.len(), DEPTH_PIXELS);
        assert!((frame.cloud.points[0].z - 1.0).abs() < 1e-6);
        assert!(!src.in_base_frame());
        assert_eq!(*sleeps.borrow(), vec![Duration::from_millis(500); 2]);
        assert_eq!(src.failures(), 0);
        assert_eq!(
            src.last_error(),
            Some(
                "no Kinect found (device index 0): is it plugged in and is the user in the \
                 plugdev group? (libfreenect sees 0 Kinects)"
            )
        );
    }

    #[test]
    fn a_lost_kinect_is_reopened_without_losing_the_run() {
        use Step::*;
        let (mut src, sleeps) =
            source(vec![Open, Frame(800), Lost, NotFound, Open, Frame(900)], 10);
        assert!((src.next_frame().unwrap().unwrap().cloud.points[0].z - 0.8).abs() < 1e-6);
        assert!((src.next_frame().unwrap().unwrap().cloud.points[0].z - 0.9).abs() < 1e-6);
        assert_eq!(sleeps.borrow().len(), 2);
    }

    #[test]
    fn a_stop_request_while_waiting_ends_the_source() {
        use Step::*;
        let (mut src, sleeps) = source(vec![NotFound, NotFound, NotFound], 2);
        assert!(src.next_frame().unwrap().is_none());
        assert_eq!(sleeps.borrow().len(), 2);
        assert_eq!(src.failures(), 2);
        assert!(src.last_error().unwrap().contains("no Kinect found"));
    }

    #[cfg(not(feature = "kinect"))]
    #[test]
    fn without_the_feature_the_backend_names_it() {
        let err = open_source::<CaptureError>(&KinectSourceConfig::default(), || {
            panic!("no sleeper is needed to refuse")
        })
        .err()
        .unwrap()
        .to_string();
        assert!(
            err.contains("built without the `kinect` feature")
                && err.contains("cargo build --features autodidact-capture/kinect"),
            "{err}"
        );
    }
}
