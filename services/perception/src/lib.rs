//! The perception process (thesis 1.2.1–1.2.3, 1.2.6): from `camera/points` to the objects on
//! the table and the tracked one.
//!
//! | module | thesis | job |
//! |---|---|---|
//! | [`voxel_grid`] | 1.2.1 | downsampling, and the neighbour search of every later step |
//! | [`preprocess`] | 1.2.1 | outlier removal, smoothing (stairway effect, fig. 1.6), plane fitting |
//! | [`segmentation`] | 1.2.2 | Euclidean clusters |
//! | [`tracking`] | 1.2.3 | lock, follow, lose, re-lock; the focus box of fig. 1.9 |
//! | [`focus_window`] | 1.2.3 | the focus box as the image rectangle that can see it |
//! | [`pipeline`] | fig. 1.3 | the chain of one frame, "preprocessing 2" (1.2.6), stage times |
//! | [`config`] | — | `config/perception.toml` |
pub mod config;
pub mod focus_window;
pub mod geometry;
pub mod pipeline;
pub mod preprocess;
pub mod segmentation;
pub mod tracking;
pub mod voxel_grid;
