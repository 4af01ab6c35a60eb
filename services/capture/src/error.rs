//! Errors of the capture process.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum CaptureError {
    /// The replay source names nothing that exists. Fix `replay.source` (file, folder, glob).
    #[error("replay source {pattern}: {reason}")]
    NoFrames { pattern: String, reason: String },

    /// A recorded file could not be read; replay stops rather than skip a frame silently.
    #[error("replay: {0}")]
    File(#[from] cloud_io::CloudIoError),

    /// A frame has more points than one sample holds: refused whole, never truncated.
    #[error(
        "{file}: {points} points exceed the cloud capacity of {capacity} \
         (raise clouds.max_points in transport.toml)"
    )]
    Oversize {
        file: PathBuf,
        points: usize,
        capacity: usize,
    },

    /// Recorded timing needs each file's time, from its name (`…_<unix µs>.pcd` or PCL's
    /// `frame_<date>T<time>.pcd`).
    #[error(
        "{file}: replay.timing = \"recorded\" but the file name holds no time \
         (expected …_<16-digit Unix µs>.pcd or frame_YYYYMMDDTHHMMSS.ffffff.pcd)"
    )]
    NoRecordedTime { file: PathBuf },

    /// A frame with no points at all: nothing downstream can use it.
    #[error("{file}: the cloud is empty")]
    Empty { file: PathBuf },

    /// The simulator's scene file could not be loaded.
    #[error("sim: {0}")]
    Scene(Box<sim::scene::SceneError>),

    /// The scene's objects could not be put into the world model (bad mass, inside-out mesh).
    #[error("sim world: {0}")]
    World(String),

    /// libfreenect sees no Kinect at the configured index (or may not open it). The Kinect
    /// source retries at `kinect.retry_interval_s`.
    #[error(
        "no Kinect found (device index {index}): is it plugged in and is the user in the \
         plugdev group? ({detail})"
    )]
    KinectNotFound { index: u32, detail: String },

    /// An open Kinect stopped delivering frames (unplugged, USB error); it is opened again.
    #[error("Kinect (device index {index}) lost: {reason}")]
    KinectLost { index: u32, reason: String },

    /// A frame whose buffers do not have the size of the mode (a driver or library mismatch).
    #[error("Kinect frame: {0}")]
    KinectFrame(String),

    /// `backend = "kinect"` in a capture binary built without libfreenect.
    #[error(
        "backend = \"kinect\": this autodidact-capture was built without the `kinect` feature: \
         cargo build --features autodidact-capture/kinect (needs the Debian package libfreenect-dev)"
    )]
    KinectNotBuilt,

    #[error(transparent)]
    Transport(#[from] transport::TransportError),
}
