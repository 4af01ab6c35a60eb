//! Splitting stacked objects (an improvement over the thesis, whose Euclidean clustering keeps
//! touching objects together).
//!
//! An object resting on another one touches it, so both are one Euclidean cluster (mOSD's
//! stacked and occluded scenes). What gives the stack away is the support: the lower object's
//! top face is a horizontal plane *inside* the cluster, with the upper object's points above
//! it. For each cluster, the largest horizontal plane among its points that lie clearly above
//! the table and clearly below the cluster's top is fitted; if it holds enough points and
//! enough of the cluster lies above it, the cluster is cut there: points more than
//! `margin_m` above the plane form the upper object, the rest the lower one. Each part is
//! checked again, so a stack of three comes apart too.

use nalgebra::{Point3, Vector3};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::{CovarianceAccumulator, Plane};
use crate::preprocess::plane_fit::{NormalConstraint, RansacParams, RansacScratch, ransac_plane};
use crate::segmentation::euclidean_clusters::{Cluster, summarise, take_list};
use crate::voxel_grid::VoxelGrid;

/// Parameters of [`split_stacked`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StackedSplitParams {
    /// Split at all. Default true.
    pub enabled: bool,
    /// The support face lies at least this far above the table and below the cluster's top
    /// (m). Default 0.02.
    pub min_gap_m: f32,
    /// Fewest downsampled points on the support face. Default 40.
    pub min_support_points: usize,
    /// Fewest downsampled points of each part. Default 60.
    pub min_part_points: usize,
    /// Points up to this far above the support face stay with the lower object (m). Default 0.008.
    pub margin_m: f32,
    /// Inlier distance and tilt of the support face (m, deg). Defaults 0.008, 10.
    pub distance_m: f32,
    pub max_tilt_deg: f32,
}

impl Default for StackedSplitParams {
    fn default() -> Self {
        Self {
            enabled: true,
            min_gap_m: 0.02,
            min_support_points: 40,
            min_part_points: 60,
            margin_m: 0.008,
            distance_m: 0.008,
            max_tilt_deg: 10.0,
        }
    }
}

/// Whether the surface around grid point `i` (its neighbours within 2 cm) faces up.
fn faces_up(grid: &VoxelGrid, i: usize, reach: usize, up_cos: f32) -> bool {
    let p = grid.position(i);
    let mut acc = CovarianceAccumulator::new(&p);
    acc.add(&p);
    grid.for_each_neighbor(i, reach, |j| {
        let q = grid.position(j);
        if (q - p).norm_squared() <= 0.02 * 0.02 {
            acc.add(&q);
        }
    });
    acc.fit_plane()
        .is_some_and(|fit| fit.plane.normal.z.abs() >= up_cos)
}

/// Reusable buffers of [`split_stacked`].
#[derive(Debug, Default)]
pub struct StackedScratch {
    todo: Vec<Cluster>,
    band: Vec<Point3<f32>>,
    band_index: Vec<u32>,
}

/// Splits the stacks among `clusters` (in place, re-sorted largest first). The parts' member
/// lists come from `spare` (and a split cluster's go back to it).
#[allow(clippy::too_many_arguments)]
pub fn split_stacked(
    grid: &VoxelGrid,
    table: &Plane,
    params: &StackedSplitParams,
    rng: &mut ChaCha8Rng,
    scratch: &mut RansacScratch,
    buffers: &mut StackedScratch,
    spare: &mut Vec<Vec<u32>>,
    clusters: &mut Vec<Cluster>,
) {
    if !params.enabled {
        return;
    }
    let StackedScratch {
        todo,
        band,
        band_index,
    } = buffers;
    todo.clear();
    std::mem::swap(todo, clusters);
    // Bounded: each split makes two strictly smaller clusters.
    let mut rounds = 0;
    while let Some(c) = todo.pop() {
        rounds += 1;
        if rounds > 64 {
            clusters.push(c);
            continue;
        }
        let height = |i: u32| table.signed_distance(&grid.position(i as usize));
        let top = c
            .members
            .iter()
            .map(|&i| height(i))
            .fold(f32::NEG_INFINITY, f32::max);
        band.clear();
        band_index.clear();
        // Candidates: points in the band whose surface faces up. Without the normal test, a
        // horizontal slice through tall walls (a ring around a cylinder, the fronts of boxes)
        // outvotes a small support face.
        let up_cos = params.max_tilt_deg.to_radians().cos().min(0.87);
        let reach = grid.reach_for(0.02);
        for &i in &c.members {
            let h = height(i);
            if h > params.min_gap_m
                && h < top - params.min_gap_m
                && faces_up(grid, i as usize, reach, up_cos)
            {
                band.push(grid.position(i as usize));
                band_index.push(i);
            }
        }
        let ransac = RansacParams {
            distance_m: params.distance_m,
            iterations: 100,
            min_inliers: params.min_support_points,
            normal_constraint: Some(NormalConstraint::new(Vector3::z(), params.max_tilt_deg)),
            ..Default::default()
        };
        let support = if band.len() >= params.min_support_points {
            ransac_plane(band, &ransac, rng, scratch)
        } else {
            None
        };
        let Some(support) = support else {
            clusters.push(c);
            continue;
        };
        let cut = support.plane.orient_along(&Vector3::z());
        let above = |i: u32| cut.signed_distance(&grid.position(i as usize)) > params.margin_m;
        let n_upper = c.members.iter().filter(|&&i| above(i)).count();
        if n_upper < params.min_part_points || c.members.len() - n_upper < params.min_part_points {
            clusters.push(c);
            continue;
        }
        let (mut upper, mut lower) = (take_list(spare), take_list(spare));
        for &i in &c.members {
            if above(i) {
                upper.push(i)
            } else {
                lower.push(i)
            }
        }
        spare.push(c.members);
        todo.push(summarise(grid, upper));
        todo.push(summarise(grid, lower));
    }
    clusters.sort_unstable_by_key(|c| std::cmp::Reverse(c.members.len()));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segmentation::euclidean_clusters::{
        ClusterParams, ClusterScratch, euclidean_clusters,
    };
    use crate::voxel_grid::Aabb;
    use rand::SeedableRng;
    use shared_types::PointXYZRGB;

    /// The visible surface (top and the four sides) of a box standing at `z0`.
    fn box_surface(c: [f32; 2], half: [f32; 2], z0: f32, height: f32, out: &mut Vec<PointXYZRGB>) {
        let s = 0.004;
        let steps = |a: f32, b: f32| ((b - a) / s) as i32;
        for i in 0..=steps(-half[0], half[0]) {
            for j in 0..=steps(-half[1], half[1]) {
                out.push(PointXYZRGB::new(
                    c[0] - half[0] + i as f32 * s,
                    c[1] - half[1] + j as f32 * s,
                    z0 + height,
                    0,
                ));
            }
        }
        for k in 0..=steps(0.0, height) {
            let z = z0 + k as f32 * s;
            for i in 0..=steps(-half[0], half[0]) {
                for y in [c[1] - half[1], c[1] + half[1]] {
                    out.push(PointXYZRGB::new(c[0] - half[0] + i as f32 * s, y, z, 0));
                }
            }
            for j in 0..=steps(-half[1], half[1]) {
                for x in [c[0] - half[0], c[0] + half[0]] {
                    out.push(PointXYZRGB::new(x, c[1] - half[1] + j as f32 * s, z, 0));
                }
            }
        }
    }

    fn clusters_of(points: &[PointXYZRGB]) -> Vec<Cluster> {
        let mut grid = VoxelGrid::default();
        grid.build(
            points,
            Aabb {
                min: [0.0, -0.5, 0.0],
                max: [1.0, 0.5, 0.6],
            },
            0.01,
        )
        .unwrap();
        let mut clusters = Vec::new();
        euclidean_clusters(
            &grid,
            &ClusterParams::default(),
            &mut ClusterScratch::default(),
            &mut clusters,
        );
        let table = Plane {
            normal: Vector3::z(),
            d: -0.1,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        split_stacked(
            &grid,
            &table,
            &StackedSplitParams::default(),
            &mut rng,
            &mut RansacScratch::default(),
            &mut StackedScratch::default(),
            &mut Vec::new(),
            &mut clusters,
        );
        clusters
    }

    #[test]
    fn a_box_standing_on_a_wider_box_comes_apart_at_the_support() {
        let mut pts = Vec::new();
        box_surface([0.5, 0.0], [0.12, 0.12], 0.1, 0.06, &mut pts);
        box_surface([0.5, 0.0], [0.05, 0.05], 0.16, 0.08, &mut pts);
        let clusters = clusters_of(&pts);
        assert_eq!(
            clusters.len(),
            2,
            "{:?}",
            clusters.iter().map(|c| c.members.len()).collect::<Vec<_>>()
        );
        let (a, b) = (&clusters[0], &clusters[1]);
        // The lower box ends at the support face, the upper one starts above it.
        let (lower, upper) = if a.bbox_max[2] < b.bbox_max[2] {
            (a, b)
        } else {
            (b, a)
        };
        assert!(
            lower.bbox_max[2] < 0.175 && upper.bbox_min[2] > 0.16,
            "{:?} {:?}",
            lower.bbox_max,
            upper.bbox_min
        );
    }

    #[test]
    fn a_single_tall_box_is_not_split() {
        let mut pts = Vec::new();
        box_surface([0.5, 0.0], [0.06, 0.06], 0.1, 0.2, &mut pts);
        assert_eq!(clusters_of(&pts).len(), 1);
    }
}
