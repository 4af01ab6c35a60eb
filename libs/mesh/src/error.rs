//! What can go wrong when assembling or evaluating a mesh.

/// Why a mesh could not be assembled or evaluated. Every message says what was wrong with
/// which input; no input makes the crate panic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// The cloud has no points at all.
    #[error("the point cloud is empty")]
    EmptyCloud,
    /// Too few finite points to fit a surface (NaN / infinite points are skipped and counted).
    #[error(
        "too few finite points: {finite} (need at least {required}; {skipped_nonfinite} non-finite points skipped)"
    )]
    TooFewPoints {
        finite: usize,
        required: usize,
        skipped_nonfinite: usize,
    },
    /// More points than the configuration allows (refused, not truncated).
    #[error("too many points: {points} (the limit, mesh.max_points, is {limit})")]
    TooManyPoints { points: usize, limit: usize },
    /// The normals given with the points do not match them.
    #[error("{normals} normals for {points} points")]
    NormalCount { points: usize, normals: usize },
    /// The points span no volume (all on one spot), so no grid can be laid over them.
    #[error("the points span no volume: extent {extent_m:?} m")]
    DegenerateCloud { extent_m: [f32; 3] },
    /// The implicit surface has no zero crossing inside the grid (nothing to mesh).
    #[error("no surface found: the implicit function has no zero crossing ({detail})")]
    NoSurface { detail: String },
    /// A mesh (given or produced) cannot be used: `what` names it (e.g. "truth mesh").
    #[error("{what}: degenerate mesh: {reason}")]
    DegenerateMesh { what: String, reason: String },
    /// The configuration is out of range (the message names the key).
    #[error("invalid mesh configuration: {0}")]
    Config(String),
}
