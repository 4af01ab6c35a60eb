//! The perception chain of one frame (thesis fig. 1.3): crop and downsample, remove outliers,
//! remove the table (and walls), smooth what is left, cluster, track, and carve the tracked
//! object out of the raw frame at full resolution.
//!
//! [`Perception`] keeps every buffer between frames; with [`Perception::process_into`] a frame
//! in steady state allocates nothing (`tests/steady_state_allocations.rs` counts).
//!
//! **Frames.** Clouds from the capture process are in the robot base frame (z up): the
//! configured workspace box crops them and the table is the largest plane whose normal is
//! within `plane.max_tilt_deg` of +z. A cloud straight from a sensor ([`InputFrame::Camera`],
//! e.g. the mOSD PCD files) has no known "up": the largest plane facing the camera's up
//! (−y, within 60°) among the points nearer than `workspace.camera_max_depth_m` is taken as
//! the table, and the chain runs in a *table frame*: z along the table's normal, x the
//! camera's viewing direction projected onto the table, origin at the camera.

use std::time::Instant;

use nalgebra::{Isometry3, Point3, Rotation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use shared_types::PointXYZRGB;

use crate::config::PerceptionConfig;
use crate::geometry::Plane;
use crate::preprocess::outlier_removal::{
    OutlierScratch, organized_radius_outlier_removal, radius_outlier_removal,
    statistical_outlier_removal,
};
use crate::preprocess::plane_fit::{
    NormalConstraint, PlaneFit, RansacParams, RansacScratch, ransac_plane, ransac_plane_alive,
};
use crate::preprocess::smoothing::{MlsScratch, mls_smoothing, organized_mls_smoothing};
use crate::segmentation::convexity_split::{ConvexSplitScratch, split_convex};
use crate::segmentation::euclidean_clusters::{Cluster, ClusterScratch, euclidean_clusters};
use crate::segmentation::stacked_split::{StackedScratch, split_stacked};
use crate::tracking::{Candidate, TrackUpdate, Tracker};
use crate::voxel_grid::{Aabb, VoxelGrid};

/// Which frame an input cloud is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputFrame {
    /// The robot base frame, z up (what capture publishes).
    Base,
    /// A camera optical frame (z forward, y down) with no known pose: "up" is found from
    /// the table.
    Camera,
}

/// One frame to process.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    /// Row-major, organized `width × height` (or unorganized, `height == 1`), NaN allowed.
    pub points: &'a [PointXYZRGB],
    pub width: u32,
    pub height: u32,
    pub frame: InputFrame,
    /// Where the sensor was, in the input's frame (base-frame input: the header's sensor
    /// pose). It orients the surface normals that tell a seam between two objects from a
    /// ridge of one; camera-frame input has its sensor at the origin and ignores this.
    /// `None`: objects touching side by side are not split.
    pub viewpoint: Option<[f32; 3]>,
}

/// Why a frame could not be processed. Frames without a table or without objects are not
/// errors: they give empty results.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    #[error("frame of {points} points does not match its layout {width}×{height}")]
    Layout {
        points: usize,
        width: u32,
        height: u32,
    },
    #[error(transparent)]
    Grid(#[from] crate::voxel_grid::GridError),
}

/// Milliseconds spent in each stage of one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimes {
    pub up_ms: f64,
    pub downsample_ms: f64,
    pub outliers_ms: f64,
    pub smoothing_ms: f64,
    pub plane_ms: f64,
    pub clusters_ms: f64,
    pub tracking_ms: f64,
    pub full_resolution_ms: f64,
    pub total_ms: f64,
}

/// An object found in a frame (working frame: base, or the table frame for camera input).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Object {
    pub centroid_m: [f32; 3],
    pub bbox_min_m: [f32; 3],
    pub bbox_max_m: [f32; 3],
    /// Raw points of the frame that belong to it.
    pub points: u32,
    /// Downsampled points.
    pub voxels: usize,
}

/// What one frame gave.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameResult {
    /// Largest first.
    pub objects: Vec<Object>,
    /// The table in the working frame, normal up.
    pub table: Option<Plane>,
    /// Working frame → input frame (identity for base-frame input).
    pub working_to_input: Isometry3<f32>,
    /// The tracker's verdict (only from [`Perception::process`]).
    pub track: Option<TrackUpdate>,
    pub times: StageTimes,
}

/// The perception chain and its buffers.
pub struct Perception {
    config: PerceptionConfig,
    grid: VoxelGrid,
    coarse: VoxelGrid,
    work: Vec<PointXYZRGB>,
    candidates: Vec<Point3<f32>>,
    clusters: Vec<Cluster>,
    ransac: RansacScratch,
    outliers: OutlierScratch,
    cluster_scratch: ClusterScratch,
    convex: ConvexSplitScratch,
    stacked: StackedScratch,
    mls: MlsScratch,
    voxel_label: Vec<u16>,
    tracker: Tracker,
    rng: ChaCha8Rng,
    full_mask: Vec<bool>,
    full_points: Vec<PointXYZRGB>,
    low_points: Vec<PointXYZRGB>,
    smoothed: Vec<PointXYZRGB>,
    work_rect: Vec<PointXYZRGB>,
    track_candidates: Vec<Candidate>,
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

impl Perception {
    pub fn new(config: PerceptionConfig) -> Self {
        Self {
            tracker: Tracker::new(config.tracking.clone()),
            rng: ChaCha8Rng::seed_from_u64(config.plane.seed),
            config,
            grid: VoxelGrid::default(),
            coarse: VoxelGrid::default(),
            work: Vec::new(),
            candidates: Vec::new(),
            clusters: Vec::new(),
            ransac: RansacScratch::default(),
            outliers: OutlierScratch::default(),
            cluster_scratch: ClusterScratch::default(),
            convex: ConvexSplitScratch::default(),
            stacked: StackedScratch::default(),
            mls: MlsScratch::default(),
            voxel_label: Vec::new(),
            full_mask: Vec::new(),
            full_points: Vec::new(),
            low_points: Vec::new(),
            smoothed: Vec::new(),
            work_rect: Vec::new(),
            track_candidates: Vec::new(),
        }
    }

    pub fn config(&self) -> &PerceptionConfig {
        &self.config
    }

    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// Preprocessing and segmentation of one frame, without tracking.
    pub fn segment(&mut self, input: &FrameInput<'_>) -> Result<FrameResult, PerceptionError> {
        let mut result = FrameResult::default();
        self.run(input, None, &mut result)?;
        Ok(result)
    }

    /// The whole chain with tracking: the tracked object's full-resolution crop is then in
    /// [`Self::full_resolution`], its low-resolution cluster in [`Self::low_resolution`].
    pub fn process(&mut self, input: &FrameInput<'_>) -> Result<FrameResult, PerceptionError> {
        let mut result = FrameResult::default();
        self.process_into(input, &mut result)?;
        Ok(result)
    }

    /// [`Self::process`] into a result kept by the caller: with the same `result` from frame
    /// to frame, a frame allocates nothing once the buffers have grown (the service's loop).
    pub fn process_into(
        &mut self,
        input: &FrameInput<'_>,
        result: &mut FrameResult,
    ) -> Result<(), PerceptionError> {
        let focus = self.tracker.focus();
        self.run(input, focus, result)?;
        let t = Instant::now();
        // Reused between frames: the tracker's view of the clusters.
        self.track_candidates.clear();
        self.track_candidates
            .extend(self.clusters.iter().map(|c| Candidate {
                centroid: c.centroid,
                points: c.members.len(),
            }));
        let update = self.tracker.update(&self.track_candidates);
        result.times.tracking_ms = ms(t);
        let t = Instant::now();
        self.full_points.clear();
        self.low_points.clear();
        if let (Some(i), Some(table)) = (update.candidate, result.table) {
            self.carve_full_resolution(input, i, &table);
        }
        result.times.full_resolution_ms = ms(t);
        result.times.total_ms += result.times.tracking_ms + result.times.full_resolution_ms;
        result.track = Some(update);
        Ok(())
    }

    /// The tracked object at full resolution (preprocessing 2), working frame.
    pub fn full_resolution(&self) -> &[PointXYZRGB] {
        &self.full_points
    }

    /// The tracked cluster's downsampled points, working frame.
    pub fn low_resolution(&self) -> &[PointXYZRGB] {
        &self.low_points
    }

    /// Label of every raw point of the last frame: 0 for points of no object, k for the k-th
    /// object (largest first).
    pub fn raw_labels(&self, raw_points: usize, out: &mut Vec<u16>) {
        out.clear();
        out.extend((0..raw_points).map(|i| {
            self.grid
                .voxel_of_raw(i)
                .map(|v| self.voxel_label[v])
                .unwrap_or(0)
        }));
    }

    fn run(
        &mut self,
        input: &FrameInput<'_>,
        focus: Option<(Point3<f32>, f32)>,
        out: &mut FrameResult,
    ) -> Result<(), PerceptionError> {
        let start = Instant::now();
        out.objects.clear();
        out.table = None;
        out.working_to_input = Isometry3::identity();
        out.track = None;
        out.times = StageTimes::default();
        // Nothing of the last frame may reach the tracker when this one ends early.
        self.recycle_clusters();
        if input.points.len() as u64 != u64::from(input.width) * u64::from(input.height) {
            return Err(PerceptionError::Layout {
                points: input.points.len(),
                width: input.width,
                height: input.height,
            });
        }
        let cfg = self.config.clone();
        let times = &mut out.times;

        // 1. The working frame and the crop box.
        let t = Instant::now();
        let (working_to_input, bounds) = match input.frame {
            InputFrame::Base => {
                let mut b = Aabb {
                    min: cfg.workspace.min_m,
                    max: cfg.workspace.max_m,
                };
                if let Some((c, h)) = focus {
                    // Fig. 1.9: only the neighbourhood of the tracked centroid; the table
                    // plane below it is still inside, so it can be found again.
                    for k in 0..2 {
                        b.min[k] = b.min[k].max(c[k] - h);
                        b.max[k] = b.max[k].min(c[k] + h);
                    }
                    if (0..3).any(|k| b.min[k] >= b.max[k]) {
                        b = Aabb {
                            min: cfg.workspace.min_m,
                            max: cfg.workspace.max_m,
                        };
                    }
                }
                (Isometry3::identity(), b)
            }
            InputFrame::Camera => match self.find_up(input.points)? {
                Some(frame) => frame,
                None => {
                    times.up_ms = ms(t);
                    times.total_ms = ms(start);
                    self.voxel_label.clear();
                    self.grid = VoxelGrid::default();
                    return Ok(());
                }
            },
        };
        times.up_ms = ms(t);

        // 2. Downsample (voxel grid) in the working frame.
        let t = Instant::now();
        let source: &[PointXYZRGB] = if input.frame == InputFrame::Base {
            input.points
        } else {
            let to_working = working_to_input.inverse();
            self.work.clear();
            self.work.extend(input.points.iter().map(|p| {
                if p.is_finite() {
                    let q = to_working * Point3::new(p.x, p.y, p.z);
                    PointXYZRGB::new(q.x, q.y, q.z, p.rgb)
                } else {
                    *p
                }
            }));
            &self.work
        };
        self.grid
            .build(source, bounds, cfg.voxel_grid.leaf_m, |_, _| true)?;
        times.downsample_ms = ms(t);

        // 3. Outliers (thesis: "single points with no related neighbours").
        let t = Instant::now();
        if let Some(p) = &cfg.outliers.radius {
            radius_outlier_removal(&mut self.grid, p, &mut self.outliers);
        }
        if let Some(p) = &cfg.outliers.statistical {
            statistical_outlier_removal(&mut self.grid, p, &mut self.outliers);
        }
        times.outliers_ms = ms(t);

        // 5. Table (and walls).
        let t = Instant::now();
        let table = self.remove_planes(&cfg);
        times.plane_ms = ms(t);
        let Some(table) = table else {
            self.voxel_label.clear();
            self.voxel_label.resize(self.grid.len(), 0);
            times.total_ms = ms(start);
            out.working_to_input = working_to_input;
            return Ok(());
        };

        // 5b. Smoothing against the stairway effect (fig. 1.6), on what is left after the
        // table: the thesis smooths before plane removal, but the table found without it
        // matched the smoothed one within 0.05 mm with the same inliers, and smoothing the
        // objects only saves most of the step's time.
        let t = Instant::now();
        mls_smoothing(&mut self.grid, &cfg.smoothing, &mut self.mls);
        times.smoothing_ms = ms(t);

        // 6. Clusters.
        let t = Instant::now();
        euclidean_clusters(
            &self.grid,
            &cfg.clusters,
            &mut self.cluster_scratch,
            &mut self.clusters,
        );
        // Side by side first: a lower neighbour's top face would otherwise pass for the
        // support of a stack and cut the taller one at its height.
        let viewpoint = match input.frame {
            InputFrame::Base => input.viewpoint.map(Point3::from),
            InputFrame::Camera => Some(working_to_input.inverse() * Point3::origin()),
        };
        split_convex(
            &self.grid,
            &table,
            viewpoint,
            cfg.clusters.tolerance_m,
            &cfg.convexity,
            &mut self.convex,
            &mut self.cluster_scratch.spare,
            &mut self.clusters,
        );
        split_stacked(
            &self.grid,
            &table,
            &cfg.stacked,
            &mut self.rng,
            &mut self.ransac,
            &mut self.stacked,
            &mut self.cluster_scratch.spare,
            &mut self.clusters,
        );
        self.voxel_label.clear();
        self.voxel_label.resize(self.grid.len(), 0);
        for (k, c) in self.clusters.iter().enumerate() {
            for &m in &c.members {
                self.voxel_label[m as usize] = (k + 1).min(usize::from(u16::MAX)) as u16;
            }
        }
        out.objects.extend(self.clusters.iter().map(|c| Object {
            centroid_m: c.centroid.into(),
            bbox_min_m: c.bbox_min,
            bbox_max_m: c.bbox_max,
            points: c.raw_points,
            voxels: c.members.len(),
        }));
        times.clusters_ms = ms(t);
        times.total_ms = ms(start);
        out.table = Some(table);
        out.working_to_input = working_to_input;
        Ok(())
    }

    /// Last frame's clusters: their member lists go back to the pool the clustering draws
    /// from, so a frame allocates none.
    fn recycle_clusters(&mut self) {
        self.cluster_scratch
            .spare
            .extend(self.clusters.drain(..).map(|c| c.members));
    }

    /// Finds the table in a camera-frame cloud; returns (table frame → camera frame, crop box
    /// in the table frame), or `None` when no plane faces up.
    fn find_up(
        &mut self,
        raw: &[PointXYZRGB],
    ) -> Result<Option<(Isometry3<f32>, Aabb)>, PerceptionError> {
        let w = &self.config.workspace;
        let depth = w.camera_max_depth_m;
        let half = depth; // a cone of ±45°·… fits in ±depth laterally
        let bounds = Aabb {
            min: [-half, -half, 0.0],
            max: [half, half, depth],
        };
        let coarse_leaf = (2.0 * self.config.voxel_grid.leaf_m).max(0.015);
        self.coarse.build(raw, bounds, coarse_leaf, |_, _| true)?;
        self.candidates.clear();
        self.candidates
            .extend((0..self.coarse.len()).map(|i| self.coarse.position(i)));
        let params = RansacParams {
            distance_m: self.config.plane.distance_m.max(coarse_leaf),
            iterations: self.config.plane.iterations,
            min_inliers: 50,
            normal_constraint: Some(NormalConstraint::new(-Vector3::y(), 60.0)),
            ..Default::default()
        };
        let Some(fit) = ransac_plane(&self.candidates, &params, &mut self.rng, &mut self.ransac)
        else {
            return Ok(None);
        };
        // Up: the side the camera (at the origin) is on.
        let plane = fit.plane.orient_towards(&Point3::origin());
        let up = plane.normal;
        let forward = Vector3::z() - up * up.dot(&Vector3::z());
        let forward = if forward.norm() > 1e-3 {
            forward.normalize()
        } else {
            up.cross(&Vector3::x()).normalize()
        };
        let left = up.cross(&forward);
        // Columns: the table frame's axes in camera coordinates.
        let r =
            Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[forward, left, up]));
        let table_to_camera =
            Isometry3::from_parts(Default::default(), UnitQuaternion::from_rotation_matrix(&r));
        let to_table = table_to_camera.inverse();
        // The crop: above the table, over its extent.
        let table_z = -plane.d; // camera at z = 0 above the plane n·p + d = 0 with d > 0
        let mut lo = [f32::INFINITY; 2];
        let mut hi = [f32::NEG_INFINITY; 2];
        for &i in self.ransac.inliers() {
            let q = to_table * self.candidates[i as usize];
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let margin = 0.05;
        let bounds = Aabb {
            min: [lo[0] - margin, lo[1] - margin, table_z - 0.05],
            max: [
                hi[0] + margin,
                hi[1] + margin,
                table_z + w.max_object_height_m,
            ],
        };
        Ok(Some((table_to_camera, bounds)))
    }

    /// Removes the table (the largest near-horizontal plane, and everything below it) and
    /// large other planes; returns the table.
    fn remove_planes(&mut self, cfg: &PerceptionConfig) -> Option<Plane> {
        let fit = self.fit_alive(
            cfg,
            Some(NormalConstraint::horizontal(cfg.plane.max_tilt_deg)),
        )?;
        let table = fit.plane.orient_along(&Vector3::z());
        for i in 0..self.grid.len() {
            if self.grid.is_alive(i)
                && table.signed_distance(&self.grid.position(i)) < cfg.plane.table_margin_m
            {
                self.grid.remove(i);
            }
        }
        // Walls and other big planes.
        for _ in 0..2 {
            let Some(wall) = self.fit_alive(cfg, None) else {
                break;
            };
            if wall.inlier_count < cfg.plane.min_wall_points {
                break;
            }
            for k in 0..self.ransac.inliers().len() {
                let i = self.ransac.inliers()[k] as usize;
                self.grid.remove(i);
            }
        }
        Some(table)
    }

    fn fit_alive(
        &mut self,
        cfg: &PerceptionConfig,
        constraint: Option<NormalConstraint>,
    ) -> Option<PlaneFit> {
        let params = RansacParams {
            distance_m: cfg.plane.distance_m,
            iterations: cfg.plane.iterations,
            min_inliers: cfg.clusters.min_points.max(30),
            normal_constraint: constraint,
            ..Default::default()
        };
        ransac_plane_alive(&self.grid, &params, &mut self.rng, &mut self.ransac)
    }

    /// Preprocessing 2 (thesis 1.2.6): the box around cluster `i`, cut from the raw frame at
    /// full resolution, above the table, outliers removed and smoothed.
    fn carve_full_resolution(&mut self, input: &FrameInput<'_>, i: usize, table: &Plane) {
        let cfg = &self.config;
        let cluster = &self.clusters[i];
        let m = cfg.full_resolution.margin_m;
        let b = Aabb {
            min: cluster.bbox_min.map(|v| v - m),
            max: cluster.bbox_max.map(|v| v + m),
        };
        let source: &[PointXYZRGB] = if input.frame == InputFrame::Base {
            input.points
        } else {
            &self.work
        };
        let keep = |p: &PointXYZRGB| {
            p.is_finite()
                && b.contains(&[p.x, p.y, p.z])
                && table.signed_distance(&Point3::new(p.x, p.y, p.z)) >= cfg.plane.table_margin_m
        };
        let f = &cfg.full_resolution;
        let (w, h) = (input.width as usize, input.height as usize);
        // The image rectangle holding the crop: the organized filters then run on a few
        // thousand pixels instead of the whole 640×480 frame.
        let (mut u0, mut v0, mut u1, mut v1) = (usize::MAX, usize::MAX, 0, 0);
        for (i, p) in source.iter().enumerate() {
            if keep(p) {
                let (u, v) = (i % w, i / w);
                u0 = u0.min(u);
                u1 = u1.max(u);
                v0 = v0.min(v);
                v1 = v1.max(v);
            }
        }
        if u0 > u1 {
            return;
        }
        let (rw, rh) = (u1 - u0 + 1, v1 - v0 + 1);
        self.smoothed.clear();
        for v in v0..=v1 {
            self.smoothed
                .extend_from_slice(&source[v * w + u0..=v * w + u1]);
        }
        self.full_mask.clear();
        self.full_mask.extend(self.smoothed.iter().map(keep));
        if h > 1 {
            organized_radius_outlier_removal(
                &self.smoothed,
                rw as u32,
                rh as u32,
                &mut self.full_mask,
                &f.outliers,
                &mut self.outliers,
            );
            if let Some(m) = &f.smoothing {
                self.work_rect.clear();
                self.work_rect.extend_from_slice(&self.smoothed);
                organized_mls_smoothing(
                    &self.work_rect,
                    rw as u32,
                    rh as u32,
                    &self.full_mask,
                    m,
                    &mut self.mls,
                    &mut self.smoothed,
                );
            }
        }
        self.full_points.extend(
            self.smoothed
                .iter()
                .zip(&self.full_mask)
                .filter(|(_, k)| **k)
                .map(|(p, _)| *p),
        );
        self.low_points.extend(
            cluster
                .members
                .iter()
                .map(|&j| self.grid.points()[j as usize]),
        );
    }
}
