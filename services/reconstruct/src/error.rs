//! Why a registration was refused. Every message about one view names it by index and by
//! the name it was given (the file path in the CLI).

/// A refused input or configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegistrationError {
    /// Registration needs two views or more.
    #[error("registration needs at least 2 views, got {got}")]
    TooFewViews { got: usize },
    /// `--angles` (or the caller) gave another number of angles than views.
    #[error(
        "{angles} nominal angles for {views} views: give one angle per view, in view order \
         (the first normally 0)"
    )]
    AngleCount { views: usize, angles: usize },
    /// A view (or its low-resolution cloud: `what`) has no points at all.
    #[error("view {index} ({name}): the {what} is empty")]
    EmptyView {
        index: usize,
        name: String,
        what: &'static str,
    },
    /// Too few finite points (NaN and infinite points are skipped).
    #[error(
        "view {index} ({name}): the {what} has {finite} finite points of {total}, at least \
         {min} are needed"
    )]
    TooFewPoints {
        index: usize,
        name: String,
        what: &'static str,
        finite: usize,
        total: usize,
        min: usize,
    },
    /// The nominal angle is NaN or infinite.
    #[error("view {index} ({name}): nominal angle {angle_rad} rad is not a finite number")]
    BadAngle {
        index: usize,
        name: String,
        angle_rad: f64,
    },
    /// The camera position is not finite.
    #[error("camera position {0:?} is not finite")]
    BadCamera([f64; 3]),
    /// The geometry gives the thesis' search nothing to work with.
    #[error("{0}")]
    Degenerate(String),
    /// A configuration value is out of range (the dotted key is named).
    #[error("{0}")]
    Config(String),
}
