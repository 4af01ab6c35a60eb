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

    /// A frame with no points at all: nothing downstream can use it.
    #[error("{file}: the cloud is empty")]
    Empty { file: PathBuf },

    /// The simulator's scene file could not be loaded.
    #[error("sim: {0}")]
    Scene(Box<sim::scene::SceneError>),

    /// The scene's objects could not be put into the world model (bad mass, inside-out mesh).
    #[error("sim world: {0}")]
    World(String),

    #[error(transparent)]
    Transport(#[from] transport::TransportError),
}
