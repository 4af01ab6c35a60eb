//! Outlier removal (thesis 1.2.1: "single points with no related neighbours"; PCL's
//! `StatisticalOutlierRemoval` and `RadiusOutlierRemoval`).
//!
//! # Statistical outlier removal ([`statistical_outlier_removal`])
//!
//! 1. For every alive point `i`, the mean distance `dᵢ` to its `mean_k` nearest alive
//!    neighbours within `search_radius_m`. A point with fewer neighbours there uses those it
//!    has; one with none gets `dᵢ = ∞`.
//! 2. Over the finite `dᵢ`, their mean `μ` and (sample) standard deviation `σ`.
//! 3. Points with `dᵢ > μ + std_mul·σ` are removed (and all with `dᵢ = ∞`).
//!
//! All `dᵢ` are taken before any point is removed, so the result does not depend on the
//! order of the points (PCL's semantics). On a clean surface of voxels the `dᵢ` are nearly
//! equal and `σ` is small, and a border point, with neighbours on one side only, has a
//! larger `dᵢ`: with the default `std_mul` of 1.0 (PCL's tutorial value) the outer ring of
//! every surface goes. In the tests that is all 156 border points of a clean 40 × 40 patch;
//! `std_mul` 3 keeps all but its 12 corner-most points. Raise it where borders matter.
//!
//! The search looks within 1.5 voxels first (scaled by `√(mean_k/8)`): if `mean_k` points
//! are there, they are the nearest of the whole radius, and only border and sparse points
//! need the full `search_radius_m`.
//!
//! # Radius outlier removal ([`radius_outlier_removal`])
//!
//! A point is removed when fewer than `min_neighbors` other alive points lie within
//! `radius_m` of it; counts are taken before any removal. Cheaper than the statistical
//! filter (it stops counting at `min_neighbors`), with an absolute meaning ("nothing within
//! 2 cm is not a surface"), and it keeps borders.
//!
//! # Organized variant ([`organized_radius_outlier_removal`])
//!
//! The radius test on the full-resolution organized crop (preprocessing 2, thesis 1.2.6):
//! the candidates are the pixels of a `window_px × window_px` square around the pixel that
//! are in the crop mask, so the camera grid is the neighbour search and no k-d tree is built.
//! It catches the "flying pixels" a depth camera leaves between a foreground edge and the
//! background: close in the image, far in depth.
//!
//! **Borders.** A pixel on an object's silhouette has only part of the window on its own surface
//! (about half on an edge, less on a corner or a thin rim; the rest is background outside the
//! crop), and with the Kinect's axial noise (2–3 mm σ along the ray on a box top at 0.75 m seen 60°
//! from its normal, more towards grazing) fewer than `min_neighbors` of those are often within the
//! radius. The plain count then removes silhouette pixels with ordinary noise, and the object comes
//! out narrower than the surface its pixels sample (a simulated YCB cracker box by 2.0–2.5 mm in 4
//! of 166 poses, `tests/full_resolution_extent.rs`). So, as DBSCAN does, a pixel that fails the
//! count is kept when a crop pixel within the radius (and the window) passes it
//! ([`OrganizedRadiusOutlierParams::keep_borders`]): a border pixel of a surface. It is one step
//! only, a border pixel keeps no other, so no chain of noise grows out of a surface and a lone
//! pixel, pair or small blob still goes.
//!
//! What the filter still drops on a silhouette are pixels with no passing pixel within the radius:
//! mostly the noise's tail, a centimetre or more off the surface the pixel samples (the Kinect's
//! axial noise grows towards grazing incidence). That makes the crop up to ~12 mm narrower than the
//! *measured* pixels' extent (on a box top's far side, where the rays' noise points into free
//! space) but not narrower than the object; keeping them would make it as much wider. Where one
//! such pixel is the object's only sample of a corner, or a sliver of a face seen edge-on has fewer
//! pixels than `min_neighbors`, the crop is a few millimetres short (2.7–4.0 mm in 3 of the 166
//! poses).
//!
//! Both grid filters search a [`NeighborIndex`](super::neighbor_index) of the alive points.
//! The thesis gives no parameter values (it refers to its ref. \[1\]); `mean_k` and `std_mul`
//! follow PCL's tutorial in spirit (it uses 50 neighbours on raw clouds; 8 is the ring of a
//! voxel in a plane), the radii are set for 1 cm voxels.
//!
//! See also [`super::smoothing`], the next step.
//!
//! # Example
//!
//! ```
//! use perception::preprocess::outlier_removal::{
//!     OutlierScratch, RadiusOutlierParams, StatisticalOutlierParams, radius_outlier_removal,
//!     statistical_outlier_removal,
//! };
//! use perception::voxel_grid::{Aabb, VoxelGrid};
//! use shared_types::PointXYZRGB;
//!
//! // A 20 cm × 20 cm patch sampled every 5 mm and one lone point 30 cm above it.
//! let mut raw: Vec<PointXYZRGB> = (0..1600)
//!     .map(|i| {
//!         let (x, y) = (0.1025 + (i % 40) as f32 * 0.005, 0.1025 + (i / 40) as f32 * 0.005);
//!         PointXYZRGB::new(x, y, 0.205, 0)
//!     })
//!     .collect();
//! raw.push(PointXYZRGB::new(0.2, 0.2, 0.505, 0));
//! let bounds = Aabb { min: [0.0; 3], max: [1.0; 3] };
//! let mut grid = VoxelGrid::default();
//! grid.build(&raw, bounds, 0.01).unwrap();
//! let lone = grid.voxel_of_raw(1600).unwrap();
//! let mut scratch = OutlierScratch::default();
//! let removed = radius_outlier_removal(&mut grid, &RadiusOutlierParams::default(), &mut scratch);
//! assert_eq!(removed, 1);
//! assert!(!grid.is_alive(lone));
//!
//! grid.build(&raw, bounds, 0.01).unwrap();
//! let params = StatisticalOutlierParams { std_mul: 3.0, ..Default::default() };
//! statistical_outlier_removal(&mut grid, &params, &mut scratch);
//! assert!(!grid.is_alive(lone));
//! assert!(grid.alive_count() >= 390, "of the patch's 400 voxels");
//! ```

use serde::{Deserialize, Serialize};
use shared_types::PointXYZRGB;

use super::neighbor_index::{NeighborIndex, Neighbors};
use crate::voxel_grid::VoxelGrid;

/// Parameters of [`statistical_outlier_removal`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StatisticalOutlierParams {
    /// Neighbours per point whose mean distance is `dᵢ` (PCL `setMeanK`). Default 8.
    pub mean_k: usize,
    /// Multiplier of the standard deviation in the threshold `μ + std_mul·σ` (PCL
    /// `setStddevMulThresh`). Default 1.0.
    pub std_mul: f32,
    /// Neighbours are only looked for within this distance (m); PCL searches without
    /// limit. Default 0.025: the 8 nearest points of a surface of 1 cm voxels are within
    /// 1.42 cm inside it and 2.24 cm at its border. Avoid whole multiples of the voxel: at
    /// 2 cm a ring of a surface lies on the radius and rounding picks which of its points
    /// count.
    pub search_radius_m: f32,
}

impl Default for StatisticalOutlierParams {
    fn default() -> Self {
        Self {
            mean_k: 8,
            std_mul: 1.0,
            search_radius_m: 0.025,
        }
    }
}

/// Parameters of [`radius_outlier_removal`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RadiusOutlierParams {
    /// Neighbourhood radius (m) (PCL `setRadiusSearch`). Default 0.02 (two 1 cm voxels; a
    /// voxel of a surface has 8 neighbours within 1.42 cm, 4 more at 2 cm).
    pub radius_m: f32,
    /// Fewest other alive points within `radius_m` that keep a point (PCL
    /// `setMinNeighborsInRadius`). Default 4.
    pub min_neighbors: usize,
}

impl Default for RadiusOutlierParams {
    fn default() -> Self {
        Self {
            radius_m: 0.02,
            min_neighbors: 4,
        }
    }
}

/// Parameters of [`organized_radius_outlier_removal`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OrganizedRadiusOutlierParams {
    /// Neighbourhood radius (m). Default 0.01.
    pub radius_m: f32,
    /// Fewest other crop pixels within `radius_m` (and the window) that keep a pixel.
    /// Default 4.
    pub min_neighbors: usize,
    /// Side of the square of candidate pixels (px), centred on the pixel; an even value acts
    /// as the next odd one. Default 5 (±2 px, ±3.5 mm at 1 m from a Kinect v1).
    pub window_px: usize,
    /// Also keep a pixel with fewer than `min_neighbors` when a crop pixel within `radius_m`
    /// (and the window) has them: the border of a surface (see the module doc). Default true.
    pub keep_borders: bool,
}

impl Default for OrganizedRadiusOutlierParams {
    fn default() -> Self {
        Self {
            radius_m: 0.01,
            min_neighbors: 4,
            window_px: 5,
            keep_borders: true,
        }
    }
}

/// Reusable buffers of the outlier filters: keep one per pipeline, so a frame allocates
/// nothing once they have grown to the largest cloud.
#[derive(Debug, Default)]
pub struct OutlierScratch {
    index: NeighborIndex,
    /// Points to remove, gathered before any is removed.
    removed: Vec<u32>,
    /// Border pixels the organized filter keeps.
    kept: Vec<u32>,
    /// `dᵢ` per point (statistical filter).
    mean_distance: Vec<f32>,
    /// One point's neighbours, and their squared distances.
    near: Neighbors,
    distances: Vec<f32>,
}

/// Statistical outlier removal on the alive points of `grid` (see the module doc); returns how
/// many it removed.
pub fn statistical_outlier_removal(
    grid: &mut VoxelGrid,
    params: &StatisticalOutlierParams,
    scratch: &mut OutlierScratch,
) -> usize {
    let n = grid.len();
    let k = params.mean_k.max(1);
    let OutlierScratch {
        index,
        removed,
        mean_distance,
        near,
        distances,
        ..
    } = scratch;
    // Most points have their k nearest much closer than the search radius: on a surface of
    // voxels, k = 8 are within 1.42 voxels. Look there first; if at least k points are
    // there, they are the k nearest of the whole search radius (anything farther is farther
    // than all of them), and only the others (borders, sparse points) need the full search.
    let search = params.search_radius_m;
    let first = (1.5 * grid.leaf_m() * (k as f32 / 8.0).sqrt()).min(search);
    index.build_alive(grid, first);
    mean_distance.clear();
    mean_distance.resize(n, f32::INFINITY);
    // Pass 1: dᵢ of every alive point, before anything is removed.
    let (mut sum, mut sum_sq, mut finite) = (0.0f64, 0.0f64, 0usize);
    for (i, slot) in mean_distance.iter_mut().enumerate() {
        if !grid.is_alive(i) {
            continue;
        }
        let p = grid.position(i);
        let gather = |radius: f32, near: &mut Neighbors, distances: &mut Vec<f32>| {
            index.gather_within(&p, radius, near);
            distances.clear();
            distances.extend(near.iter().filter(|q| q.id as usize != i).map(|q| q.d2));
        };
        gather(first, near, distances);
        if distances.len() < k && first < search {
            gather(search, near, distances);
        }
        if distances.is_empty() {
            continue; // stays ∞: removed below
        }
        // The k smallest, in any order: a partial selection, O(neighbours).
        let nearest = if distances.len() > k {
            distances.select_nth_unstable_by(k - 1, f32::total_cmp);
            &distances[..k]
        } else {
            &distances[..]
        };
        let d = nearest.iter().map(|d2| d2.sqrt()).sum::<f32>() / nearest.len() as f32;
        *slot = d;
        sum += f64::from(d);
        sum_sq += f64::from(d) * f64::from(d);
        finite += 1;
    }
    // Pass 2: μ and σ over the finite dᵢ.
    let threshold = if finite > 0 {
        let mean = sum / finite as f64;
        let variance = if finite > 1 {
            ((sum_sq - sum * mean) / (finite - 1) as f64).max(0.0)
        } else {
            0.0
        };
        (mean + f64::from(params.std_mul) * variance.sqrt()) as f32
    } else {
        f32::INFINITY // only lone points: all have dᵢ = ∞ and go
    };
    // Pass 3: remove (dᵢ = ∞ always goes, even when the threshold is ∞).
    removed.clear();
    removed.extend(
        (0..n)
            .filter(|&i| {
                grid.is_alive(i) && !(mean_distance[i] <= threshold && mean_distance[i].is_finite())
            })
            .map(|i| i as u32),
    );
    for &i in removed.iter() {
        grid.remove(i as usize);
    }
    removed.len()
}

/// Radius outlier removal on the alive points of `grid` (see the module doc); returns how many
/// it removed.
pub fn radius_outlier_removal(
    grid: &mut VoxelGrid,
    params: &RadiusOutlierParams,
    scratch: &mut OutlierScratch,
) -> usize {
    let min = params.min_neighbors;
    let OutlierScratch { index, removed, .. } = scratch;
    removed.clear();
    if min == 0 {
        return 0;
    }
    index.build_alive(grid, params.radius_m);
    for i in 0..grid.len() {
        if grid.is_alive(i)
            && index.count_within(&grid.position(i), params.radius_m, i as u32, min) < min
        {
            removed.push(i as u32);
        }
    }
    for &i in removed.iter() {
        grid.remove(i as usize);
    }
    removed.len()
}

/// Radius outlier removal on an organized cloud (see the module doc): clears `mask[i]` of
/// every pixel of the crop with fewer than `min_neighbors` crop pixels within `radius_m` in
/// the window around it; a non-finite pixel in the mask is cleared too. Returns how many
/// pixels it cleared.
///
/// `points` is row-major `width × height`; `mask` marks the crop (same length).
///
/// # Panics
///
/// If `points` or `mask` is not `width × height` long.
pub fn organized_radius_outlier_removal(
    points: &[PointXYZRGB],
    width: u32,
    height: u32,
    mask: &mut [bool],
    params: &OrganizedRadiusOutlierParams,
    scratch: &mut OutlierScratch,
) -> usize {
    let (w, h) = (width as usize, height as usize);
    assert_eq!(
        points.len(),
        w * h,
        "organized cloud is not {width}×{height}"
    );
    assert_eq!(mask.len(), w * h, "mask is not {width}×{height}");
    let removed = &mut scratch.removed;
    removed.clear();
    let min = params.min_neighbors;
    let half = params.window_px / 2;
    let r2 = params.radius_m * params.radius_m;
    for v in 0..h {
        let rows = v.saturating_sub(half)..=(v + half).min(h - 1);
        for u in 0..w {
            let i = v * w + u;
            if !mask[i] {
                continue;
            }
            let p = &points[i];
            if !p.is_finite() {
                removed.push(i as u32);
                continue;
            }
            let cols = u.saturating_sub(half)..=(u + half).min(w - 1);
            let mut count = 0usize;
            'window: for y in rows.clone() {
                for x in cols.clone() {
                    let j = y * w + x;
                    // NaN neighbours fail the `<=`.
                    if j != i && mask[j] && dist_sq(p, &points[j]) <= r2 {
                        count += 1;
                        if count >= min {
                            break 'window;
                        }
                    }
                }
            }
            if count < min {
                removed.push(i as u32);
            }
        }
    }
    // Now the mask marks only the pixels that passed the count.
    for &i in removed.iter() {
        mask[i as usize] = false;
    }
    if params.keep_borders && min > 0 {
        // A silhouette pixel has part of the window on its surface only (module doc), so a
        // failed pixel within the radius of one that passed is a border pixel: kept. The mask
        // is restored only after all are decided, so a border pixel keeps no other.
        let kept = &mut scratch.kept;
        kept.clear();
        removed.retain(|&i| {
            let i = i as usize;
            let p = &points[i];
            if !p.is_finite() {
                return true;
            }
            let (u, v) = (i % w, i / w);
            let cols = u.saturating_sub(half)..=(u + half).min(w - 1);
            let border = (v.saturating_sub(half)..=(v + half).min(h - 1)).any(|y| {
                cols.clone()
                    .any(|x| mask[y * w + x] && dist_sq(p, &points[y * w + x]) <= r2)
            });
            if border {
                kept.push(i as u32);
            }
            !border
        });
        for &i in kept.iter() {
            mask[i as usize] = true;
        }
    }
    removed.len()
}

#[inline]
fn dist_sq(a: &PointXYZRGB, b: &PointXYZRGB) -> f32 {
    let (dx, dy, dz) = (a.x - b.x, a.y - b.y, a.z - b.z);
    dx * dx + dy * dy + dz * dz
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::voxel_grid::Aabb;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn bounds() -> Aabb {
        Aabb {
            min: [0.0; 3],
            max: [1.0, 1.0, 1.0],
        }
    }

    /// A 40 cm × 40 cm patch at z = 0.305 (mid-cell) sampled at 2.5 mm (half a step off the cell borders,
    /// so a 1 cm voxel gets 4 × 4 samples) with ±1 mm jitter in z (so the voxel means vary
    /// like a sensor's), then 20 lone points scattered 10–60 cm above it,
    /// each at least 10 cm from the others. Returns the cloud and the raw indices of the lone
    /// points.
    fn patch_with_lone_points(seed: u64) -> (Vec<PointXYZRGB>, Vec<usize>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut raw = Vec::new();
        for iy in 0..160 {
            for ix in 0..160 {
                raw.push(PointXYZRGB::new(
                    0.30125 + ix as f32 * 0.0025,
                    0.30125 + iy as f32 * 0.0025,
                    0.305 + rng.random_range(-0.001..0.001),
                    0,
                ));
            }
        }
        let mut lone: Vec<[f32; 3]> = Vec::new();
        while lone.len() < 20 {
            let p = [
                rng.random_range(0.05..0.95),
                rng.random_range(0.05..0.95),
                rng.random_range(0.4..0.9),
            ];
            let far = lone
                .iter()
                .all(|q| (0..3).map(|k| (p[k] - q[k]) * (p[k] - q[k])).sum::<f32>() > 0.01);
            if far {
                lone.push(p);
            }
        }
        let first = raw.len();
        raw.extend(lone.iter().map(|p| PointXYZRGB::new(p[0], p[1], p[2], 0)));
        (raw, (first..first + 20).collect())
    }

    fn grid_of(raw: &[PointXYZRGB], leaf_m: f32) -> VoxelGrid {
        let mut g = VoxelGrid::default();
        g.build(raw, bounds(), leaf_m).unwrap();
        g
    }

    /// (lone points removed, patch points removed, patch points).
    fn tally(grid: &VoxelGrid, lone: &[usize]) -> (usize, usize, usize) {
        let lone_voxels: Vec<usize> = lone
            .iter()
            .map(|&r| grid.voxel_of_raw(r).unwrap())
            .collect();
        let lone_removed = lone_voxels.iter().filter(|&&v| !grid.is_alive(v)).count();
        let patch = grid.len() - lone_voxels.len();
        let patch_removed = (0..grid.len())
            .filter(|v| !lone_voxels.contains(v) && !grid.is_alive(*v))
            .count();
        (lone_removed, patch_removed, patch)
    }

    /// Whether downsampled point `v` is on the outermost ring of the patch's voxels.
    fn on_patch_border(grid: &VoxelGrid, v: usize) -> bool {
        let p = grid.position(v);
        [p.x, p.y].iter().any(|&c| !(0.31..0.69).contains(&c))
    }

    #[test]
    fn statistical_removes_the_lone_points_and_under_one_percent_of_a_patch() {
        let (raw, lone) = patch_with_lone_points(1);
        let mut grid = grid_of(&raw, 0.01);
        let params = StatisticalOutlierParams {
            std_mul: 3.0,
            ..Default::default()
        };
        let removed =
            statistical_outlier_removal(&mut grid, &params, &mut OutlierScratch::default());
        let (lone_removed, patch_removed, patch) = tally(&grid, &lone);
        assert_eq!(patch, 1600);
        assert_eq!(lone_removed, 20);
        assert!(
            patch_removed * 100 < patch,
            "{patch_removed} of {patch} patch points removed"
        );
        assert_eq!(removed, lone_removed + patch_removed);
        println!("std_mul 3: {patch_removed} of {patch} patch points removed");
    }

    #[test]
    fn statistical_with_the_defaults_trims_only_the_border_of_a_patch() {
        let (raw, lone) = patch_with_lone_points(2);
        let mut grid = grid_of(&raw, 0.01);
        statistical_outlier_removal(
            &mut grid,
            &StatisticalOutlierParams::default(),
            &mut OutlierScratch::default(),
        );
        let (lone_removed, patch_removed, patch) = tally(&grid, &lone);
        assert_eq!(lone_removed, 20);
        let lone_voxels: Vec<usize> = lone
            .iter()
            .map(|&r| grid.voxel_of_raw(r).unwrap())
            .collect();
        for v in (0..grid.len()).filter(|v| !grid.is_alive(*v) && !lone_voxels.contains(v)) {
            assert!(
                on_patch_border(&grid, v),
                "inner point {} removed",
                grid.position(v)
            );
        }
        println!("defaults: {patch_removed} of {patch} patch points removed");
    }

    #[test]
    fn statistical_uses_the_neighbours_a_point_has_and_is_order_independent() {
        // Three points 1 cm apart in a row plus one 8 cm away (beyond the reach of 2 cells).
        // With mean_k 8 the row's points use the 2 neighbours they have: the ends
        // dᵢ = (1 + 2)/2 = 1.5 cm, the middle 1 cm; μ = 1.33 cm, σ = 0.29 cm, so the
        // threshold 1.62 cm keeps the row; the lone point (dᵢ = ∞) goes.
        let raw: Vec<_> = [0.105, 0.115, 0.125, 0.205]
            .iter()
            .map(|&x| PointXYZRGB::new(x, 0.5, 0.5, 0))
            .collect();
        let mut grid = grid_of(&raw, 0.01);
        let params = StatisticalOutlierParams::default();
        assert_eq!(
            statistical_outlier_removal(&mut grid, &params, &mut OutlierScratch::default()),
            1
        );
        assert_eq!(grid.alive_mask(), &[true, true, true, false]);
    }

    #[test]
    fn statistical_on_a_single_point_removes_it_and_on_nothing_does_nothing() {
        let mut grid = grid_of(&[PointXYZRGB::new(0.5, 0.5, 0.5, 0)], 0.01);
        let mut s = OutlierScratch::default();
        let p = StatisticalOutlierParams::default();
        assert_eq!(statistical_outlier_removal(&mut grid, &p, &mut s), 1);
        let mut empty = grid_of(&[], 0.01);
        assert_eq!(statistical_outlier_removal(&mut empty, &p, &mut s), 0);
    }

    #[test]
    fn radius_removes_exactly_the_lone_points_of_a_patch() {
        // 5 mm voxels: with 1 cm ones a corner point of the patch would have its 4th and 5th
        // neighbours at exactly the 2 cm radius, and the claim would hang on rounding.
        let (raw, lone) = patch_with_lone_points(3);
        let mut grid = grid_of(&raw, 0.005);
        let removed = radius_outlier_removal(
            &mut grid,
            &RadiusOutlierParams::default(),
            &mut OutlierScratch::default(),
        );
        let (lone_removed, patch_removed, _) = tally(&grid, &lone);
        assert_eq!((lone_removed, patch_removed, removed), (20, 0, 20));
    }

    #[test]
    fn radius_counts_before_removing_so_removal_does_not_cascade() {
        // A row of 10 points 1 cm apart, radius 1.5 cm, at least 2 neighbours: the inner
        // points have 2, the ends 1. Only the ends go; removing while counting would take
        // their neighbours' second neighbour away and eat the row from both ends.
        let raw: Vec<_> = (0..10)
            .map(|i| PointXYZRGB::new(0.105 + i as f32 * 0.01, 0.5, 0.5, 0))
            .collect();
        let mut grid = grid_of(&raw, 0.01);
        let params = RadiusOutlierParams {
            radius_m: 0.015,
            min_neighbors: 2,
        };
        assert_eq!(
            radius_outlier_removal(&mut grid, &params, &mut OutlierScratch::default()),
            2
        );
        let alive: Vec<bool> = grid.alive_mask().to_vec();
        assert_eq!(
            alive,
            [false, true, true, true, true, true, true, true, true, false]
        );
    }

    /// A 30 × 20 organized grid: a plane at 1 m seen at 2 mm per pixel, a NaN hole, and two
    /// flying pixels 5 cm behind the surface.
    fn organized_scene() -> (Vec<PointXYZRGB>, u32, u32) {
        let (w, h) = (30u32, 20u32);
        let mut pts = Vec::new();
        for v in 0..h {
            for u in 0..w {
                pts.push(PointXYZRGB::new(u as f32 * 0.002, v as f32 * 0.002, 1.0, 0));
            }
        }
        for (u, v) in [(10, 10), (11, 10), (10, 11)] {
            pts[v * w as usize + u] = PointXYZRGB::INVALID;
        }
        for (u, v) in [(20, 5), (5, 15)] {
            pts[v * w as usize + u].z = 1.05;
        }
        (pts, w, h)
    }

    #[test]
    fn organized_radius_clears_flying_pixels_and_nan_pixels_of_the_mask() {
        let (pts, w, h) = organized_scene();
        // The crop: everything but the first two columns; the NaN pixel (10, 10) is in it.
        let mut mask: Vec<bool> = (0..pts.len()).map(|i| i % w as usize >= 2).collect();
        let before = mask.iter().filter(|m| **m).count();
        let removed = organized_radius_outlier_removal(
            &pts,
            w,
            h,
            &mut mask,
            &OrganizedRadiusOutlierParams::default(),
            &mut OutlierScratch::default(),
        );
        let at = |u: usize, v: usize| mask[v * w as usize + u];
        assert!(!at(20, 5) && !at(5, 15), "flying pixels cleared");
        assert!(
            !at(10, 10) && !at(11, 10) && !at(10, 11),
            "NaN pixels cleared"
        );
        assert!(
            at(2, 0) && at(29, 19) && at(9, 10) && at(12, 10),
            "corners and hole rim kept"
        );
        assert_eq!(removed, 5);
        assert_eq!(mask.iter().filter(|m| **m).count(), before - 5);
    }

    #[test]
    fn organized_radius_counts_only_pixels_of_the_mask() {
        let (pts, w, h) = organized_scene();
        // A 1-pixel-wide column of the valid plane is the crop: the other pixels are near in
        // 3-D but not in the mask. In the 5×5 window a column pixel has at most the 4 pixels
        // ±2 rows away; the two at each end have 2 or 3 and go (without the border rule,
        // which would keep them beside the third).
        let mut mask: Vec<bool> = (0..pts.len()).map(|i| i % w as usize == 0).collect();
        let params = OrganizedRadiusOutlierParams {
            keep_borders: false,
            ..Default::default()
        };
        let removed = organized_radius_outlier_removal(
            &pts,
            w,
            h,
            &mut mask,
            &params,
            &mut OutlierScratch::default(),
        );
        let kept: Vec<bool> = (0..h as usize).map(|v| mask[v * w as usize]).collect();
        let mut expected = vec![true; h as usize];
        for v in [0, 1, 18, 19] {
            expected[v] = false;
        }
        assert_eq!(kept, expected);
        assert_eq!(removed, 4);
        assert_eq!(mask.iter().filter(|m| **m).count(), 16);
    }

    #[test]
    fn organized_radius_keeps_border_pixels_but_no_chain_from_them() {
        // A plane seen at 2 mm per pixel, every window pixel within the radius. The crop: a 10 × 10
        // square, a 6-pixel line out of its right edge (row 10, columns 15–20) and a lone
        // pixel. With min_neighbors 10 the square's corners (8 candidates) fail, its edges
        // (11–14) pass; on the line only column 15 passes (12: the square's two columns and
        // two line pixels).
        let (w, h) = (30u32, 20u32);
        let w_ = w as usize;
        let pts: Vec<PointXYZRGB> = (0..w_ * h as usize)
            .map(|i| PointXYZRGB::new((i % w_) as f32 * 0.002, (i / w_) as f32 * 0.002, 1.0, 0))
            .collect();
        let crop = |u: usize, v: usize| {
            ((5..15).contains(&u) && (5..15).contains(&v))
                || (v == 10 && (15..21).contains(&u))
                || (u, v) == (25, 3)
        };
        let run = |keep_borders: bool| {
            let mut mask: Vec<bool> = (0..pts.len()).map(|i| crop(i % w_, i / w_)).collect();
            let params = OrganizedRadiusOutlierParams {
                min_neighbors: 10,
                keep_borders,
                ..Default::default()
            };
            let removed = organized_radius_outlier_removal(
                &pts,
                w,
                h,
                &mut mask,
                &params,
                &mut OutlierScratch::default(),
            );
            (removed, mask)
        };
        let (removed, mask) = run(false);
        let at = |mask: &[bool], u: usize, v: usize| mask[v * w_ + u];
        assert_eq!(
            removed,
            4 + 5 + 1,
            "corners, line from column 16, lone pixel"
        );
        assert!(!at(&mask, 5, 5) && !at(&mask, 14, 14) && at(&mask, 6, 5));
        // Borders: the corners and line columns 16 and 17 (within two pixels of column 15)
        // stay; 18–20 have only border pixels near them and go, as does the lone pixel.
        let (removed, mask) = run(true);
        assert_eq!(removed, 3 + 1);
        assert!((5..15).all(|u| (5..15).all(|v| at(&mask, u, v))));
        let line: Vec<bool> = (15..21).map(|u| at(&mask, u, 10)).collect();
        assert_eq!(line, [true, true, true, false, false, false]);
        assert!(!at(&mask, 25, 3));
    }
}
