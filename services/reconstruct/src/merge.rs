//! The registered views into one cloud: a voxel grid, then statistical and radius outlier
//! removal (own code: perception's filters sit in a crate that pulls in the IPC stack).

use nalgebra::{Point3, Vector3};

use crate::MergeConfig;
use crate::kdtree::KdTree;

/// One point per occupied voxel of edge `leaf_m` (the centroid of the points in it), in the
/// order of the voxels' integer coordinates (deterministic). `leaf_m <= 0` or a leaf so
/// small that a coordinate leaves `i64` returns the points unchanged.
pub fn voxel_downsample(points: &[Point3<f32>], leaf_m: f64) -> Vec<Point3<f32>> {
    if leaf_m.is_nan() || leaf_m <= 0.0 || points.is_empty() {
        return points.to_vec();
    }
    let inv = 1.0 / leaf_m;
    let mut keyed: Vec<([i64; 3], u32)> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let k = [p.x, p.y, p.z].map(|c| (f64::from(c) * inv).floor());
        if !k.iter().all(|c| c.abs() < 1e15) {
            return points.to_vec();
        }
        keyed.push((k.map(|c| c as i64), i as u32));
    }
    keyed.sort_unstable();
    let mut out = Vec::new();
    let mut start = 0;
    while start < keyed.len() {
        let key = keyed[start].0;
        let mut end = start;
        let mut sum = Vector3::<f64>::zeros();
        while end < keyed.len() && keyed[end].0 == key {
            sum += points[keyed[end].1 as usize].coords.cast::<f64>();
            end += 1;
        }
        out.push(Point3::from((sum / (end - start) as f64).cast::<f32>()));
        start = end;
    }
    out
}

/// Removes points whose mean distance to their `k` nearest neighbours is more than
/// `std_ratio` standard deviations above the mean of that over the cloud (PCL's
/// `StatisticalOutlierRemoval`). `k == 0` or fewer than `k + 1` points: unchanged.
pub fn statistical_outlier_removal(
    points: &[Point3<f32>],
    k: usize,
    std_ratio: f64,
) -> Vec<Point3<f32>> {
    if k == 0 || points.len() <= k {
        return points.to_vec();
    }
    let Some(tree) = KdTree::new(points) else {
        return points.to_vec();
    };
    let mut found = Vec::with_capacity(k + 1);
    let mean_dist: Vec<f64> = points
        .iter()
        .map(|p| {
            tree.nearest_k(&[p.x, p.y, p.z], k + 1, &mut found);
            // The first is the point itself (or a duplicate of it, at distance 0 as well).
            let s: f64 = found[1..].iter().map(|&(_, d2)| f64::from(d2).sqrt()).sum();
            s / (found.len() - 1).max(1) as f64
        })
        .collect();
    let n = mean_dist.len() as f64;
    let mean = mean_dist.iter().sum::<f64>() / n;
    let var = mean_dist.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let limit = mean + std_ratio * var.sqrt();
    points
        .iter()
        .zip(&mean_dist)
        .filter(|&(_, &d)| d <= limit)
        .map(|(p, _)| *p)
        .collect()
}

/// Removes points with fewer than `min_neighbours` other points within `radius_m`.
/// `radius_m <= 0`: unchanged.
pub fn radius_outlier_removal(
    points: &[Point3<f32>],
    radius_m: f64,
    min_neighbours: usize,
) -> Vec<Point3<f32>> {
    if radius_m.is_nan() || radius_m <= 0.0 || min_neighbours == 0 {
        return points.to_vec();
    }
    let Some(tree) = KdTree::new(points) else {
        return points.to_vec();
    };
    points
        .iter()
        .filter(|p| tree.count_within(&[p.x, p.y, p.z], radius_m as f32) > min_neighbours)
        .copied()
        .collect()
}

/// The merge of [`MergeConfig`]: voxel grid, statistical, then radius outlier removal.
pub fn merge_points(points: &[Point3<f32>], config: &MergeConfig) -> Vec<Point3<f32>> {
    let voxels = voxel_downsample(points, config.leaf_m);
    let kept = statistical_outlier_removal(
        &voxels,
        config.statistical_neighbours,
        config.statistical_std_ratio,
    );
    radius_outlier_removal(&kept, config.radius_m, config.radius_min_neighbours)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(step: f32, n: i32) -> Vec<Point3<f32>> {
        let mut v = Vec::new();
        for i in 0..n {
            for j in 0..n {
                v.push(Point3::new(i as f32 * step, j as f32 * step, 0.5));
            }
        }
        v
    }

    #[test]
    fn voxels_average_their_points() {
        let pts = vec![
            Point3::new(0.0011, 0.0, 0.0),
            Point3::new(0.0019, 0.0, 0.0),
            Point3::new(0.0051, 0.0, 0.0),
        ];
        let v = voxel_downsample(&pts, 0.002);
        assert_eq!(v.len(), 2);
        assert!((v[0].x - 0.0015).abs() < 1e-6);
        assert!((v[1].x - 0.0051).abs() < 1e-6);
        assert_eq!(voxel_downsample(&pts, 0.0).len(), 3);
    }

    #[test]
    fn outliers_are_removed_and_the_surface_kept() {
        let mut pts = grid(0.002, 30);
        pts.push(Point3::new(0.03, 0.03, 0.55));
        pts.push(Point3::new(-0.05, 0.0, 0.5));
        let kept = statistical_outlier_removal(&pts, 8, 2.0);
        assert_eq!(kept.len(), 900);
        let kept = radius_outlier_removal(&pts, 0.005, 3);
        assert_eq!(kept.len(), 900);
        assert_eq!(
            merge_points(&pts, &MergeConfig::default()).len(),
            voxel_downsample(&grid(0.002, 30), 0.002).len()
        );
    }
}
