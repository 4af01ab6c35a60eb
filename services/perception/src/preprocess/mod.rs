//! Preprocessing (thesis 1.2.1): after downsizing ([`crate::voxel_grid`]), outlier removal,
//! smoothing against the stairway effect (fig. 1.6) and plane fitting for plane removal.
//! Each step exists for the voxel grid and, where preprocessing 2 (thesis 1.2.6) needs it,
//! as an `organized_` variant for the full-resolution crop of the camera image.
pub mod neighbor_index;
pub mod outlier_removal;
pub mod plane_fit;
pub mod smoothing;
