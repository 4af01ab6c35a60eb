//! The capture process (thesis 1.1): publishes organized clouds in the robot base frame on
//! `camera/points`, invalid pixels as NaN.
//!
//! | module | job |
//! |---|---|
//! | [`source`] | the backend seam ([`source::FrameSource`]): replay, simulator, Kinect |
//! | [`replay`] | recorded PCD/PLY files from a file, folder or glob, in name order |
//! | [`sim_source`] | the simulated Kinect rendering a scene, with ground truth |
//! | [`kinect`] | the Kinect v1 through libfreenect (feature `kinect`); depth image → cloud always |
//! | [`fakenect`] | recordings in libfreenect's fakenect format, from the simulated Kinect |
//! | [`frame_transform`] | camera frame → base frame with the configured extrinsics |
//! | [`pacing`] | fixed rate on an absolute schedule, or as fast as subscribers take them |
//! | [`capture_loop`] | frame → transform → publish, independent of IPC and clock |
//! | [`publisher_sink`] | the loop's sink on an iceoryx2 cloud publisher |

pub mod capture_loop;
pub mod error;
pub mod fakenect;
pub mod frame_transform;
#[cfg(feature = "kinect")]
pub mod freenect_ffi;
pub mod kinect;
#[cfg(feature = "kinect")]
pub mod kinect_device;
pub mod pacing;
pub mod publisher_sink;
pub mod replay;
pub mod sim_source;
pub mod source;

pub use capture_loop::{
    CaptureSettings, CaptureStats, CloudSink, Proceed, TruthSink, Waiter, run_capture,
};
pub use error::CaptureError;
