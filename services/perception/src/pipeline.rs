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
use crate::focus_window::{PixelWindow, RayProjection};
use crate::geometry::{CovarianceAccumulator, Plane};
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
    /// Euclidean clustering (what PCL's cluster extraction does).
    pub clusters_ms: f64,
    /// The splits of touching objects after it (side by side, stacked): ours only.
    pub splits_ms: f64,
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
    /// Pixels (points) of the frame the chain read: all of them, or once an object is
    /// tracked in an organized frame, the image rectangle that can see the focus box.
    pub pixels_read: usize,
    pub times: StageTimes,
}

/// The perception chain and its buffers.
pub struct Perception {
    config: PerceptionConfig,
    grid: VoxelGrid,
    coarse: VoxelGrid,
    work: Vec<PointXYZRGB>,
    /// The pixels read this frame (the focus window, or the whole frame).
    window: PixelWindow,
    /// Ray → pixel map of the frames' layout, fitted on the first tracked frame.
    projection: Option<RayProjection>,
    /// The layout no map could be fitted to (not refitted every frame).
    unfit_layout: Option<(usize, usize, Point3<f32>)>,
    /// Camera-frame input: the table frame found last (table → camera, crop box, table z),
    /// reused while an object is tracked and the table stays where it was.
    up: Option<(Isometry3<f32>, Aabb, f32)>,
    /// The last frame's table (working frame), where the focus box ends below.
    last_table: Option<Plane>,
    /// The crop box of the last frame (working frame).
    bounds: Aabb,
    /// The tracked object's box in the last frame, when it was seen whole.
    object_box: Option<Aabb>,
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
            window: PixelWindow::default(),
            projection: None,
            unfit_layout: None,
            up: None,
            last_table: None,
            bounds: Aabb {
                min: [0.0; 3],
                max: [0.0; 3],
            },
            object_box: None,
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

    /// [`Self::segment`] into a result kept by the caller (no allocation in steady state).
    pub fn segment_into(
        &mut self,
        input: &FrameInput<'_>,
        result: &mut FrameResult,
    ) -> Result<(), PerceptionError> {
        self.run(input, None, result)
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
        let focus = self.focus();
        if focus.is_none() {
            // A layout no map fitted (e.g. a first tracked frame mostly invalid) is tried
            // again with the next lock, not given up for the process's life.
            self.unfit_layout = None;
        }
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
        self.object_box = update.candidate.and_then(|i| {
            // Seen whole only if it does not reach the box it was looked for in.
            let c = &self.clusters[i];
            let (b, leaf) = (&self.bounds, self.config.voxel_grid.leaf_m);
            let clipped = (0..2)
                .any(|k| c.bbox_min[k] - b.min[k] < leaf || b.max[k] - c.bbox_max[k] < leaf)
                || b.max[2] - c.bbox_max[2] < leaf;
            (!clipped).then_some(Aabb {
                min: c.bbox_min,
                max: c.bbox_max,
            })
        });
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
        focus: Option<Aabb>,
        out: &mut FrameResult,
    ) -> Result<(), PerceptionError> {
        let start = Instant::now();
        out.objects.clear();
        out.table = None;
        out.working_to_input = Isometry3::identity();
        out.track = None;
        out.pixels_read = 0;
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
        let (width, height) = (input.width as usize, input.height as usize);

        // 1. The working frame and the crop box.
        let t = Instant::now();
        let (working_to_input, bounds, up_reused) = match input.frame {
            InputFrame::Base => {
                let workspace = Aabb {
                    min: cfg.workspace.min_m,
                    max: cfg.workspace.max_m,
                };
                // The last table under the tracked centroid.
                let table_z = focus.zip(self.last_table).and_then(|(f, t)| {
                    let n = t.normal;
                    let c = [0, 1].map(|k| 0.5 * (f.min[k] + f.max[k]));
                    (n.z > 0.5).then(|| -(t.d + n.x * c[0] + n.y * c[1]) / n.z)
                });
                (
                    Isometry3::identity(),
                    focus_box(workspace, focus, table_z),
                    false,
                )
            }
            InputFrame::Camera => match (focus, self.up) {
                // A fixed camera's table does not move: while tracking, the last one is kept
                // (checked against the table found below).
                // Its crop box already ends 5 cm below the table.
                (Some(_), Some((frame, b, _))) => (frame, focus_box(b, focus, None), true),
                _ => match self.find_up(input.points)? {
                    Some((frame, b, table_z)) => {
                        self.up = Some((frame, b, table_z));
                        (frame, focus_box(b, focus, None), false)
                    }
                    None => {
                        self.up = None;
                        times.up_ms = ms(t);
                        times.total_ms = ms(start);
                        self.voxel_label.clear();
                        self.grid = VoxelGrid::default();
                        out.pixels_read = input.points.len();
                        return Ok(());
                    }
                },
            },
        };
        times.up_ms = ms(t);

        // 2. Downsample (voxel grid) in the working frame: while tracking, over the pixels
        // that can see the focus box only.
        let t = Instant::now();
        // The layout was checked: width × height points (an unorganized cloud is one row).
        let full = PixelWindow::full(width, height);
        let window = match focus {
            Some(_) if height > 1 && cfg.tracking.focus_window => self
                .focus_window(input, &bounds, &working_to_input)
                .unwrap_or(full),
            _ => full,
        };
        self.downsample_over(input, &working_to_input, window, bounds)?;
        let mut window = window;
        // A point of the box on the window's border: the window was too small (a map that
        // no longer fits); the whole frame, and a new map on the next tracked frame.
        let source: &[PointXYZRGB] = if input.frame == InputFrame::Base {
            input.points
        } else {
            &self.work
        };
        if window != full
            && window.inner_border(width, height).any(|i| {
                let p = &source[i];
                p.is_finite() && bounds.contains(&[p.x, p.y, p.z])
            })
        {
            self.projection = None;
            window = full;
            self.downsample_over(input, &working_to_input, window, bounds)?;
        }
        self.window = window;
        self.bounds = bounds;
        out.pixels_read = if up_reused || input.frame == InputFrame::Base {
            window.area()
        } else {
            input.points.len()
        };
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
        // While tracking, the last table is the prior (same working frame: base, or a kept
        // table frame).
        let prior = match input.frame {
            InputFrame::Base => focus.and(self.last_table),
            InputFrame::Camera => self.last_table.filter(|_| up_reused),
        };
        let table = self.remove_planes(&cfg, prior);
        times.plane_ms = ms(t);
        self.last_table = table;
        if up_reused {
            if !self.table_where_it_was(table.as_ref()) {
                // The camera or the table moved: find "up" again on the next frame.
                self.up = None;
            }
        } else if let Some(up) = &mut self.up {
            // The table the frames kept will be compared with: this fit, not the coarse one.
            match &table {
                Some(t) => up.2 = -t.d,
                None => self.up = None,
            }
        }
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
        times.clusters_ms = ms(t);
        let t = Instant::now();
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
        times.splits_ms = ms(t);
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
    /// in the table frame, the table's height in it), or `None` when no plane faces up.
    fn find_up(
        &mut self,
        raw: &[PointXYZRGB],
    ) -> Result<Option<(Isometry3<f32>, Aabb, f32)>, PerceptionError> {
        let w = &self.config.workspace;
        let depth = w.camera_max_depth_m;
        let half = depth; // a cone of ±45°·… fits in ±depth laterally
        let bounds = Aabb {
            min: [-half, -half, 0.0],
            max: [half, half, depth],
        };
        let coarse_leaf = (2.0 * self.config.voxel_grid.leaf_m).max(0.015);
        self.coarse.build(raw, bounds, coarse_leaf)?;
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
        Ok(Some((table_to_camera, bounds, table_z)))
    }

    /// The box preprocessing keeps while an object is locked (fig. 1.9): the neighbourhood of
    /// its centroid, narrowed to its own box grown by the largest move and a margin once it
    /// was seen whole.
    fn focus(&self) -> Option<Aabb> {
        let (c, half) = self.tracker.focus()?;
        let cube = Aabb {
            min: [c.x - half, c.y - half, c.z - half],
            max: [c.x + half, c.y + half, c.z + half],
        };
        let Some(b) = self.object_box else {
            return Some(cube);
        };
        let t = &self.config.tracking;
        let grow = t.max_jump_m + t.focus_margin_m;
        let tight = Aabb {
            min: [0, 1, 2].map(|k| (b.min[k] - grow).max(cube.min[k])),
            max: [0, 1, 2].map(|k| (b.max[k] + grow).min(cube.max[k])),
        };
        Some(if (0..3).all(|k| tight.min[k] < tight.max[k]) {
            tight
        } else {
            cube
        })
    }

    /// Whether the table found in a frame whose "up" was kept is that table: level within 5°
    /// and within 2 cm of its height.
    fn table_where_it_was(&self, table: Option<&Plane>) -> bool {
        match (table, self.up) {
            (Some(t), Some((_, _, z))) => {
                t.normal.z >= 5f32.to_radians().cos() && ((-t.d) - z).abs() <= 0.02
            }
            _ => false,
        }
    }

    /// The image rectangle that can see `bounds` (working frame), or `None` (read the whole
    /// frame) when the layout has no map, the box is not in front of the camera, or the
    /// frame no longer agrees with the map.
    fn focus_window(
        &mut self,
        input: &FrameInput<'_>,
        bounds: &Aabb,
        working_to_input: &Isometry3<f32>,
    ) -> Option<PixelWindow> {
        let (width, height) = (input.width as usize, input.height as usize);
        let centre = match input.frame {
            InputFrame::Camera => Point3::origin(),
            InputFrame::Base => Point3::from(input.viewpoint?),
        };
        let layout = (width, height, centre);
        if !self
            .projection
            .as_ref()
            .is_some_and(|p| p.fits_layout(width, height, &centre))
        {
            if self.unfit_layout == Some(layout) {
                return None;
            }
            self.projection = RayProjection::fit(input.points, width, height, centre);
            self.unfit_layout = self.projection.is_none().then_some(layout);
        }
        let projection = self.projection.as_ref()?;
        let window = projection.window(bounds, |c| working_to_input * c)?;
        if !projection.agrees(input.points, &window) {
            self.projection = None;
            return None;
        }
        Some(window)
    }

    /// The pixels of `window` in the working frame, binned into the grid over `bounds`.
    /// Camera-frame input is moved into the working frame in the same pass, each pixel kept
    /// in `self.work` (frame-sized; pixels outside the window are not written and not read)
    /// for the steps that go back to the raw frame.
    fn downsample_over(
        &mut self,
        input: &FrameInput<'_>,
        working_to_input: &Isometry3<f32>,
        window: PixelWindow,
        bounds: Aabb,
    ) -> Result<(), PerceptionError> {
        let width = input.width as usize;
        let leaf = self.config.voxel_grid.leaf_m;
        if input.frame == InputFrame::Base {
            self.grid
                .build_window(input.points, width, window, bounds, leaf, |_, p| *p)?;
            return Ok(());
        }
        // As a matrix: a quaternion rotation per point costs twice the multiplications.
        let to_working = working_to_input.inverse();
        let r = to_working.rotation.to_rotation_matrix().into_inner();
        let t = to_working.translation.vector;
        if self.work.len() != input.points.len() {
            self.work.clear();
            self.work.resize(input.points.len(), PointXYZRGB::INVALID);
        }
        let work = &mut self.work;
        self.grid
            .build_window(input.points, width, window, bounds, leaf, |i, p| {
                let w = if p.is_finite() {
                    let q = r * nalgebra::Vector3::new(p.x, p.y, p.z) + t;
                    PointXYZRGB::new(q.x, q.y, q.z, p.rgb)
                } else {
                    *p
                };
                work[i] = w;
                w
            })?;
        Ok(())
    }

    /// Removes the table (the largest near-horizontal plane, and everything below it) and
    /// large other planes; returns the table.
    fn remove_planes(&mut self, cfg: &PerceptionConfig, prior: Option<Plane>) -> Option<Plane> {
        let table = match prior.and_then(|last| self.table_near(&last, cfg)) {
            Some(table) => table,
            None => self
                .fit_alive(
                    cfg,
                    Some(NormalConstraint::horizontal(cfg.plane.max_tilt_deg)),
                )?
                .plane
                .orient_along(&Vector3::z()),
        };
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

    /// While tracking: the last table refitted to the points near it (Tukey weights within
    /// `plane.distance_m`). A fixed camera's table stays put, and the focus box holds so
    /// little of it that RANSAC can take an object's top face or a tilted mix for it.
    /// `None` (RANSAC then) when too few points lie near it or the fit left it: more than 3°
    /// or 1 cm off.
    fn table_near(&self, last: &Plane, cfg: &PerceptionConfig) -> Option<Plane> {
        let c = cfg.plane.distance_m;
        let mut acc: Option<CovarianceAccumulator> = None;
        let mut n = 0usize;
        for i in (0..self.grid.len()).filter(|&i| self.grid.is_alive(i)) {
            let p = self.grid.position(i);
            let r = last.signed_distance(&p);
            if r.abs() <= c {
                let t = 1.0 - f64::from(r / c).powi(2);
                acc.get_or_insert_with(|| CovarianceAccumulator::new(&p))
                    .add_weighted(&p, t * t);
                n += 1;
            }
        }
        if n < cfg.clusters.min_points.max(30) {
            return None;
        }
        let fit = acc?.fit_plane()?;
        let table = fit.plane.orient_along(&Vector3::z());
        let kept = table.normal.dot(&last.normal) >= 3f32.to_radians().cos()
            && last.signed_distance(&fit.centroid).abs() <= 0.01;
        kept.then_some(table)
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
        // Only the pixels this frame read (the focus window while tracking).
        let (mut u0, mut v0, mut u1, mut v1) = (usize::MAX, usize::MAX, 0, 0);
        for row in self.window.rows(w) {
            let first = row.start;
            for (j, p) in source[row].iter().enumerate() {
                if keep(p) {
                    let i = first + j;
                    let (u, v) = (i % w, i / w);
                    u0 = u0.min(u);
                    u1 = u1.max(u);
                    v0 = v0.min(v);
                    v1 = v1.max(v);
                }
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

/// How far below the last table the focus box reaches (m): the table is found again in it.
const TABLE_BELOW_M: f32 = 0.05;

/// `b` narrowed to the tracked neighbourhood `focus` (fig. 1.9), except downwards, where it
/// reaches to just below the last frame's table (`table_z`, under the focus), so the table
/// is found again even under an object held up high. `b` itself when not tracking or when
/// the two do not overlap.
fn focus_box(b: Aabb, focus: Option<Aabb>, table_z: Option<f32>) -> Aabb {
    let Some(focus) = focus else {
        return b;
    };
    let mut f = b;
    for k in 0..2 {
        f.min[k] = f.min[k].max(focus.min[k]);
        f.max[k] = f.max[k].min(focus.max[k]);
    }
    f.max[2] = f.max[2].min(focus.max[2]);
    if let Some(z) = table_z {
        f.min[2] = f.min[2].max(z - TABLE_BELOW_M);
    }
    if (0..3).any(|k| f.min[k] >= f.max[k]) {
        b
    } else {
        f
    }
}
