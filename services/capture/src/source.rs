//! The seam between capture and its backends: anything that yields frames.
//!
//! Replay is the first backend; the Kinect (libfreenect) and the simulator implement the
//! same trait, and the capture loop does not know which one it runs.

use std::path::PathBuf;

use cloud_io::PointCloud;
use shared_types::msg::truth::TruthObject;

use crate::error::CaptureError;

/// One frame from a backend.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Points as the backend produced them (organized when the sensor is).
    pub cloud: PointCloud,
    /// Where the frame came from (file path, device name), for messages.
    pub origin: PathBuf,
    /// When the data was recorded (Unix ns), 0 if unknown.
    pub origin_stamp_ns: u64,
    /// What a simulator knows about the frame; `None` for real data.
    pub truth: Option<FrameTruth>,
}

/// Ground truth of a simulated frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTruth {
    /// One label per pixel, row-major: k on object k's valid points, 0 elsewhere.
    pub labels: Vec<u16>,
    /// Every object's true pose.
    pub objects: Vec<TruthObject>,
}

/// A source of frames.
pub trait FrameSource {
    /// The next frame, or `None` when the source is exhausted (end of a replay).
    fn next_frame(&mut self) -> Result<Option<Frame>, CaptureError>;

    /// What the source is, for logs (`replay of 6 files from …`).
    fn describe(&self) -> String;

    /// Whether the points are already in the robot base frame (a simulator renders them
    /// there); otherwise the capture loop applies the configured extrinsics.
    fn in_base_frame(&self) -> bool {
        false
    }
}
