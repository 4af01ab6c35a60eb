//! Euclidean cluster extraction (thesis 1.2.2; PCL's `EuclideanClusterExtraction`).
//!
//! Two points belong to the same cluster when a chain of points connects them whose
//! consecutive members are at most `tolerance_m` apart. Grown by breadth-first flood fill
//! over the voxel grid's neighbour cells (no k-d tree), from each unvisited alive point.
//! Clusters with fewer than `min_points` or more than `max_points` downsampled points are
//! dropped (noise, or a remaining piece of table or wall); the rest are ordered largest first.
//!
//! The thesis assumes at least 3 cm between objects (its ref. \[1\]); the default tolerance of
//! 2 cm keeps such objects apart while bridging the gaps a Kinect leaves in one surface.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::voxel_grid::VoxelGrid;

/// Parameters of [`euclidean_clusters`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClusterParams {
    /// Largest gap (m) between neighbouring points of one cluster. Default 0.02.
    pub tolerance_m: f32,
    /// Fewest downsampled points of a cluster. Default 20 (≈ 20 cm² of surface at 1 cm voxels).
    pub min_points: usize,
    /// Most downsampled points of a cluster. Default 20 000.
    pub max_points: usize,
}

impl Default for ClusterParams {
    fn default() -> Self {
        Self {
            tolerance_m: 0.02,
            min_points: 20,
            max_points: 20_000,
        }
    }
}

/// One cluster: its members and summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    /// Indices into the voxel grid's points.
    pub members: Vec<u32>,
    /// Mean of the members (m).
    pub centroid: Point3<f32>,
    pub bbox_min: [f32; 3],
    pub bbox_max: [f32; 3],
    /// Raw points behind the members (sum of the voxel counts).
    pub raw_points: u32,
}

/// Reusable scratch of [`euclidean_clusters`].
#[derive(Debug, Default)]
pub struct ClusterScratch {
    visited: Vec<bool>,
    queue: Vec<u32>,
    /// Member lists of clusters no longer used (put back by their owner): new clusters take
    /// these before allocating.
    pub spare: Vec<Vec<u32>>,
}

/// An empty member list from `spare` when there is one (no allocation), else a new one.
pub fn take_list(spare: &mut Vec<Vec<u32>>) -> Vec<u32> {
    let mut v = spare.pop().unwrap_or_default();
    v.clear();
    v
}

/// Clusters the alive points of `grid` into `out` (cleared first), largest first.
pub fn euclidean_clusters(
    grid: &VoxelGrid,
    params: &ClusterParams,
    scratch: &mut ClusterScratch,
    out: &mut Vec<Cluster>,
) {
    scratch.spare.extend(out.drain(..).map(|c| c.members));
    let n = grid.len();
    scratch.visited.clear();
    scratch.visited.resize(n, false);
    let reach = grid.reach_for(params.tolerance_m);
    let tol2 = params.tolerance_m * params.tolerance_m;
    for seed in 0..n {
        if scratch.visited[seed] || !grid.is_alive(seed) {
            continue;
        }
        scratch.visited[seed] = true;
        scratch.queue.clear();
        scratch.queue.push(seed as u32);
        let mut head = 0;
        while head < scratch.queue.len() {
            let i = scratch.queue[head] as usize;
            head += 1;
            let p = grid.position(i);
            let visited = &mut scratch.visited;
            let queue = &mut scratch.queue;
            grid.for_each_neighbor(i, reach, |j| {
                if !visited[j] && (grid.position(j) - p).norm_squared() <= tol2 {
                    visited[j] = true;
                    queue.push(j as u32);
                }
            });
        }
        let size = scratch.queue.len();
        if size < params.min_points || size > params.max_points {
            continue;
        }
        let mut members = take_list(&mut scratch.spare);
        members.extend_from_slice(&scratch.queue);
        out.push(summarise(grid, members));
    }
    out.sort_unstable_by_key(|c| std::cmp::Reverse(c.members.len()));
}

/// The summary (centroid, box, raw count) of a set of grid points.
pub fn summarise(grid: &VoxelGrid, members: Vec<u32>) -> Cluster {
    let mut sum = [0.0f64; 3];
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    let mut raw = 0;
    for &m in &members {
        let p = grid.position(m as usize);
        for k in 0..3 {
            sum[k] += f64::from(p[k]);
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
        raw += grid.count(m as usize);
    }
    let n = members.len() as f64;
    Cluster {
        centroid: Point3::new(
            (sum[0] / n) as f32,
            (sum[1] / n) as f32,
            (sum[2] / n) as f32,
        ),
        bbox_min: lo,
        bbox_max: hi,
        raw_points: raw,
        members,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::voxel_grid::Aabb;
    use shared_types::PointXYZRGB;

    fn blob(c: [f32; 3], half: f32, step: f32) -> Vec<PointXYZRGB> {
        let n = (2.0 * half / step) as i32;
        let mut v = vec![];
        for i in 0..=n {
            for j in 0..=n {
                v.push(PointXYZRGB::new(
                    c[0] - half + i as f32 * step,
                    c[1] - half + j as f32 * step,
                    c[2],
                    0,
                ));
            }
        }
        v
    }

    fn grid(points: &[PointXYZRGB]) -> VoxelGrid {
        let mut g = VoxelGrid::default();
        g.build(
            points,
            Aabb {
                min: [0.0; 3],
                max: [1.0; 3],
            },
            0.01,
        )
        .unwrap();
        g
    }

    #[test]
    fn separated_blobs_become_clusters_largest_first() {
        let mut pts = blob([0.3, 0.3, 0.5], 0.05, 0.005);
        pts.extend(blob([0.6, 0.3, 0.5], 0.08, 0.005)); // 3 cm clear of nothing; bigger
        pts.extend(blob([0.3, 0.7, 0.5], 0.005, 0.005)); // tiny: below min_points
        let g = grid(&pts);
        let mut out = vec![];
        euclidean_clusters(
            &g,
            &ClusterParams::default(),
            &mut ClusterScratch::default(),
            &mut out,
        );
        assert_eq!(out.len(), 2);
        assert!(out[0].members.len() > out[1].members.len());
        assert!((out[0].centroid.x - 0.6).abs() < 0.01);
        assert!((out[1].centroid.y - 0.3).abs() < 0.01);
        assert!(out[0].bbox_min[0] < 0.53 && out[0].bbox_max[0] > 0.67);
    }

    #[test]
    fn a_gap_wider_than_the_tolerance_splits_a_chain_and_a_narrower_one_does_not() {
        let line = |x0: f32, x1: f32| {
            (0..=((x1 - x0) / 0.005) as i32)
                .map(move |i| PointXYZRGB::new(x0 + i as f32 * 0.005, 0.5, 0.5, 0))
        };
        let split: Vec<_> = line(0.1, 0.3).chain(line(0.33, 0.5)).collect();
        let joined: Vec<_> = line(0.1, 0.3).chain(line(0.305, 0.5)).collect();
        let params = ClusterParams {
            min_points: 5,
            ..Default::default()
        };
        let mut out = vec![];
        euclidean_clusters(
            &grid(&split),
            &params,
            &mut ClusterScratch::default(),
            &mut out,
        );
        assert_eq!(out.len(), 2);
        euclidean_clusters(
            &grid(&joined),
            &params,
            &mut ClusterScratch::default(),
            &mut out,
        );
        assert_eq!(out.len(), 1);
    }

    #[test]
    fn removed_points_are_not_clustered_and_oversize_clusters_dropped() {
        let pts = blob([0.5, 0.5, 0.5], 0.1, 0.005);
        let mut g = grid(&pts);
        let mut out = vec![];
        let params = ClusterParams {
            max_points: 100,
            ..Default::default()
        };
        euclidean_clusters(&g, &params, &mut ClusterScratch::default(), &mut out);
        assert!(out.is_empty(), "one 400-voxel cluster exceeds max_points");
        for i in 0..g.len() {
            g.remove(i);
        }
        euclidean_clusters(
            &g,
            &ClusterParams::default(),
            &mut ClusterScratch::default(),
            &mut out,
        );
        assert!(out.is_empty());
    }
}
