//! Segmentation (thesis 1.2.2): what remains after preprocessing, split into objects.
pub mod convexity_split;
pub mod euclidean_clusters;
pub mod stacked_split;
