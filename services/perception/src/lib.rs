//! The perception process (thesis 1.2.1–1.2.3, 1.2.6).
pub mod segmentation;
pub mod tracking;
pub mod voxel_grid;
