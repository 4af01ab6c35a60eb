//! `config/perception.toml`: every parameter of the chain, with units and defaults.
//!
//! Sections follow the pipeline: `[workspace]` crop, `[voxel_grid]`, `[outliers]`,
//! `[smoothing]`, `[plane]`, `[clusters]`, `[stacked]`, `[convexity]`, `[tracking]`, `[full_resolution]`. Every key is
//! optional; the defaults run the mOSD Kinect scenes and the simulator's scenes.

use serde::{Deserialize, Serialize};
use shared_types::config::{Validate, Validator};

use crate::preprocess::outlier_removal::{
    OrganizedRadiusOutlierParams, RadiusOutlierParams, StatisticalOutlierParams,
};
use crate::preprocess::smoothing::{MlsParams, OrganizedMlsParams};
use crate::segmentation::euclidean_clusters::ClusterParams;
use crate::tracking::TrackerParams;

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// Pose of the camera in the base frame, for camera-frame input (`autodidact segment` on
    /// a sensor's PCD). Absent: "up" is found from the table.
    pub extrinsics: Option<shared_types::config::Extrinsics>,
    pub workspace: WorkspaceConfig,
    pub voxel_grid: VoxelGridConfig,
    pub outliers: OutlierConfig,
    /// Edge-keeping MLS smoothing of the downsampled cloud (fig. 1.6).
    pub smoothing: MlsParams,
    pub plane: PlaneConfig,
    pub clusters: ClusterParams,
    /// Splitting objects stacked on one another (not in the thesis).
    pub stacked: crate::segmentation::stacked_split::StackedSplitParams,
    /// Splitting objects that touch side by side at the concave seam between them (not in
    /// the thesis; after LCCP).
    pub convexity: crate::segmentation::convexity_split::ConvexSplitParams,
    pub tracking: TrackerParams,
    pub full_resolution: FullResolutionConfig,
}

/// Where objects can be (thesis 1.2.1: crop before anything else, so that a wall never
/// outvotes the table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorkspaceConfig {
    /// Crop box in the base frame (m), used when clouds arrive in the base frame.
    /// Default x 0.2 … 1.6, y −0.8 … 0.8, z 0 … 1.5: in front of the robot, below the camera.
    pub min_m: [f32; 3],
    pub max_m: [f32; 3],
    /// Clouds in the camera frame with no known "up" (a PCD straight from a sensor): only
    /// points nearer than this along the optical axis (m) are used, like PCL's tabletop
    /// tutorials' pass-through. Default 1.5.
    pub camera_max_depth_m: f32,
    /// Objects reach at most this high above the table (m). Default 0.5.
    pub max_object_height_m: f32,
}

impl Default for WorkspaceConfig {
    fn default() -> Self {
        Self {
            min_m: [0.2, -0.8, 0.0],
            max_m: [1.6, 0.8, 1.5],
            camera_max_depth_m: 1.5,
            max_object_height_m: 0.5,
        }
    }
}

/// Downsampling (thesis 1.2.1, "downsizing").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VoxelGridConfig {
    /// Voxel edge (m). Default 0.01.
    pub leaf_m: f32,
}

impl Default for VoxelGridConfig {
    fn default() -> Self {
        Self { leaf_m: 0.01 }
    }
}

/// Outlier removal (thesis 1.2.1: "single points with no related neighbours"): each filter
/// runs when its table is present; the defaults run the radius filter only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutlierConfig {
    pub radius: Option<RadiusOutlierParams>,
    pub statistical: Option<StatisticalOutlierParams>,
}

impl Default for OutlierConfig {
    fn default() -> Self {
        Self {
            radius: Some(RadiusOutlierParams::default()),
            statistical: None,
        }
    }
}

/// Finding and removing the table (and walls).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlaneConfig {
    /// Inlier distance of a plane (m). Default 0.012 (Kinect noise at 1.5 m plus a voxel).
    pub distance_m: f32,
    /// RANSAC hypotheses per plane. Default 200.
    pub iterations: u32,
    /// The table's normal lies within this angle of "up" (deg). Default 15.
    pub max_tilt_deg: f32,
    /// Points this close above the table plane (m) count as table, not object. Default 0.015.
    pub table_margin_m: f32,
    /// Other planes (walls) with at least this many downsampled points are removed too.
    /// Default 1500.
    pub min_wall_points: usize,
    /// Seed of the RANSAC sampling: the same frame gives the same planes. Default 1.
    pub seed: u64,
}

impl Default for PlaneConfig {
    fn default() -> Self {
        Self {
            distance_m: 0.012,
            iterations: 200,
            max_tilt_deg: 15.0,
            table_margin_m: 0.015,
            min_wall_points: 1500,
            seed: 1,
        }
    }
}

/// Preprocessing 2 (thesis 1.2.6): the tracked object at full resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FullResolutionConfig {
    /// Margin around the tracked cluster's box (m). Default 0.01.
    pub margin_m: f32,
    /// Outlier removal on the image grid of the crop.
    pub outliers: OrganizedRadiusOutlierParams,
    /// Edge-keeping smoothing on the image grid; absent: not smoothed.
    pub smoothing: Option<OrganizedMlsParams>,
}

impl Default for FullResolutionConfig {
    fn default() -> Self {
        Self {
            margin_m: 0.01,
            outliers: OrganizedRadiusOutlierParams::default(),
            // Every second pixel of an 11-px window (36 neighbours, ±5 px ≈ 9 mm at 1 m): a
            // fifth of the cost of the full 21-px window, which made this the slowest stage
            // of the chain (20 ms on the mug scene). Noisier pixels are left unsmoothed.
            smoothing: Some(OrganizedMlsParams {
                window_px: 11,
                stride_px: 2,
                ..OrganizedMlsParams::default()
            }),
        }
    }
}

impl Validate for PerceptionConfig {
    fn validate(&self, v: &mut Validator) {
        v.section("workspace", |v| {
            let w = &self.workspace;
            for k in 0..3 {
                if !(w.min_m[k].is_finite() && w.max_m[k].is_finite() && w.min_m[k] < w.max_m[k]) {
                    v.problem(
                        "max_m",
                        w.max_m,
                        format!("must exceed min_m {:?} on every axis", w.min_m),
                    );
                    break;
                }
            }
            v.in_range("camera_max_depth_m", w.camera_max_depth_m, 0.3, 10.0);
            v.in_range("max_object_height_m", w.max_object_height_m, 0.01, 2.0);
        });
        v.section("voxel_grid", |v| {
            v.in_range("leaf_m", self.voxel_grid.leaf_m, 0.002, 0.1)
        });
        if let Err(e) = crate::voxel_grid::cells_needed(
            &crate::voxel_grid::Aabb {
                min: self.workspace.min_m,
                max: self.workspace.max_m,
            },
            self.voxel_grid.leaf_m,
        ) {
            v.problem("voxel_grid.leaf_m", self.voxel_grid.leaf_m, e.to_string());
        }
        v.section("plane", |v| {
            let p = &self.plane;
            v.in_range("distance_m", p.distance_m, 0.001, 0.1);
            v.in_range("iterations", p.iterations, 10, 100_000);
            v.in_range("max_tilt_deg", p.max_tilt_deg, 0.0, 60.0);
            v.in_range("table_margin_m", p.table_margin_m, 0.0, 0.1);
            v.in_range("min_wall_points", p.min_wall_points, 10, 10_000_000);
        });
        v.section("clusters", |v| {
            let c = &self.clusters;
            v.in_range("tolerance_m", c.tolerance_m, 0.001, 0.2);
            v.in_range("min_points", c.min_points, 1, 10_000_000);
            if c.max_points < c.min_points {
                v.problem(
                    "max_points",
                    c.max_points,
                    format!("must be at least min_points ({})", c.min_points),
                );
            }
        });
        v.section("convexity", |v| {
            let c = &self.convexity;
            v.in_range("normal_radius_m", c.normal_radius_m, 0.005, 0.1);
            v.in_range(
                "concavity_tolerance_deg",
                c.concavity_tolerance_deg,
                0.0,
                90.0,
            );
            v.in_range("concave_weight", c.concave_weight, 0.0, 1.0);
            v.in_range("max_ncut", c.max_ncut, 0.0, 2.0);
            v.in_range("min_seam_concave", c.min_seam_concave, 0.0, 1.0);
            v.in_range("min_part_points", c.min_part_points, 1, 10_000_000);
            v.in_range("min_part_fraction", c.min_part_fraction, 0.0, 0.5);
            v.in_range("max_base_gap_m", c.max_base_gap_m, 0.0, 0.5);
            v.in_range("min_seam_height_m", c.min_seam_height_m, 0.0, 0.5);
        });
        v.section("tracking", |v| {
            let t = &self.tracking;
            v.in_range("max_jump_m", t.max_jump_m, 0.001, 1.0);
            v.in_range("max_misses", t.max_misses, 1, 10_000);
            v.in_range("focus_half_size_m", t.focus_half_size_m, 0.02, 2.0);
            v.in_range("focus_margin_m", t.focus_margin_m, 0.0, 1.0);
        });
        v.section("outliers", |v| {
            if let Some(r) = &self.outliers.radius {
                v.in_range("radius.radius_m", r.radius_m, 0.001, 0.2);
            }
            if let Some(s) = &self.outliers.statistical {
                v.in_range("statistical.mean_k", s.mean_k, 1, 100);
                v.in_range("statistical.std_mul", s.std_mul, 0.0, 10.0);
            }
        });
        v.section("smoothing", |v| {
            v.in_range("radius_m", self.smoothing.radius_m, 0.001, 0.2);
            v.in_range(
                "max_curvature",
                self.smoothing.max_curvature,
                0.0,
                1.0 / 3.0,
            );
        });
        v.section("full_resolution", |v| {
            let f = &self.full_resolution;
            v.in_range("margin_m", f.margin_m, 0.0, 0.2);
            v.in_range("outliers.window_px", f.outliers.window_px, 1, 31);
            v.in_range("outliers.radius_m", f.outliers.radius_m, 0.001, 0.1);
            if let Some(m) = &f.smoothing {
                v.in_range("smoothing.window_px", m.window_px, 1, 31);
                v.in_range("smoothing.radius_m", m.radius_m, 0.001, 0.1);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn defaults_are_valid_and_an_empty_file_gives_them() {
        let c: PerceptionConfig =
            shared_types::config::parse("", Path::new("perception.toml")).unwrap();
        assert_eq!(c, PerceptionConfig::default());
    }

    #[test]
    fn bad_values_are_named() {
        let err = shared_types::config::parse::<PerceptionConfig>(
            "[voxel_grid]\nleaf_m = 0.0\n[clusters]\nmin_points = 50\nmax_points = 10\n[workspace]\nmin_m = [1.0, 0.0, 0.0]\nmax_m = [0.5, 1.0, 1.0]\n[convexity]\nmin_part_fraction = 0.7\n",
            Path::new("perception.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("voxel_grid.leaf_m = 0.0"), "{err}");
        assert!(
            err.contains("clusters.max_points = 10: must be at least min_points (50)"),
            "{err}"
        );
        assert!(err.contains("workspace.max_m"), "{err}");
        assert!(err.contains("convexity.min_part_fraction = 0.7"), "{err}");
    }
}
