//! Splitting objects that touch side by side (an improvement over the thesis, whose Euclidean
//! clustering keeps touching objects together; after PCL's LCCP, Stein et al. 2014, cut as a
//! normalized cut, Shi and Malik 2000).
//!
//! Two objects standing against each other are one Euclidean cluster, and no support face
//! lies between them for [`split_stacked`](super::stacked_split::split_stacked) to cut at.
//! What gives them away is the seam: where two convex objects meet, the surface folds
//! *inwards*. Each downsampled point gets a normal (its neighbours' plane, turned to face the
//! sensor); the connection between two neighbouring points is concave (LCCP) when the normals
//! differ by more than `concavity_tolerance_deg` and turn inwards along it:
//! `(n_a − n_b) · (p_a − p_b) < 0`.
//!
//! LCCP then cuts every concave connection and keeps what stays connected. On a 1 cm grid of
//! Kinect points a seam is never closed: the tops of two cans of one height meet flat, and
//! the points straddling a fold mix both surfaces, so their normals turn sideways about as
//! much as inwards and pass for convex. So the cut is sought globally instead: the
//! cluster's points are a graph whose connections weigh 1, concave ones `concave_weight`,
//! and its best normalized cut (the sweep over the graph's Fiedler vector) is where a narrow
//! bridge and a long concave fold cost least together.
//!
//! Single objects have folds and necks too: a mug's handle, a bottle's neck, a bunny's ears
//! and legs. A cut is only taken when it is a seam between two objects standing side by
//! side: at least `min_seam_concave` of the connections it cuts are concave; both parts hold
//! at least `min_part_points` and `min_part_fraction` of the cluster and reach down within
//! `max_base_gap_m` of its lowest point (a handle or a neck hangs above it); and the concave
//! connections cut reach down there too and rise at least `min_seam_height_m` (a mug's front
//! and the inside seen over its rim meet only up at the rim), unbroken by more than
//! `max_seam_gap_m` (PCL's stereo mug was cut at two bridges, one low by the handle and one
//! at the rim, 5 cm apart: a seam in extent, but no contact line of two objects). Each part
//! is tried again, so three objects in a row come apart too.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::geometry::{CovarianceAccumulator, Plane};
use crate::segmentation::euclidean_clusters::{Cluster, summarise, take_list};
use crate::voxel_grid::VoxelGrid;

/// Parameters of [`split_convex`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConvexSplitParams {
    /// Split at all. Default true.
    pub enabled: bool,
    /// Neighbourhood of a point's normal (m). Default 0.025.
    pub normal_radius_m: f32,
    /// Connections whose normals differ by less than this are flat (deg): LCCP's concavity
    /// tolerance. Default 20 (LCCP's 10 finds folds all over a stereo camera's mug).
    pub concavity_tolerance_deg: f32,
    /// Weight of a concave connection in the cut (flat and convex ones weigh 1). Default 0.05.
    pub concave_weight: f32,
    /// Largest normalized cut taken. Default 0.1.
    pub max_ncut: f32,
    /// Smallest share of concave connections among those cut. Default 0.5.
    pub min_seam_concave: f32,
    /// Fewest downsampled points of each part. Default 60.
    pub min_part_points: usize,
    /// Smallest share of the cluster of each part. Default 0.15.
    pub min_part_fraction: f32,
    /// Each part, and the seam, reach down within this of the cluster's lowest point (m).
    /// Default 0.02.
    pub max_base_gap_m: f32,
    /// The seam rises at least this much (m). Default 0.03.
    pub min_seam_height_m: f32,
    /// Largest gap in height between the seam's concave connections (m): a seam rises
    /// unbroken. Default 0.025.
    pub max_seam_gap_m: f32,
}

impl Default for ConvexSplitParams {
    fn default() -> Self {
        Self {
            enabled: true,
            normal_radius_m: 0.025,
            concavity_tolerance_deg: 20.0,
            concave_weight: 0.05,
            max_ncut: 0.1,
            min_seam_concave: 0.5,
            min_part_points: 60,
            min_part_fraction: 0.15,
            max_base_gap_m: 0.02,
            min_seam_height_m: 0.03,
            max_seam_gap_m: 0.025,
        }
    }
}

/// Reusable buffers of [`split_convex`]: sized to the grid once, reset per cluster by
/// walking only the cluster's members.
#[derive(Debug, Default)]
pub struct ConvexSplitScratch {
    /// Grid index → position in the current cluster's member list (`u32::MAX`: not in it).
    local: Vec<u32>,
    normals: Vec<Option<Vector3<f32>>>,
    /// The cluster's graph: member `a`'s connections are `targets[offsets[a]..offsets[a + 1]]`
    /// with their `weights` (both directions stored).
    offsets: Vec<u32>,
    targets: Vec<u32>,
    weights: Vec<f32>,
    concave: Vec<bool>,
    degree: Vec<f32>,
    normalized: Vec<f32>,
    first: Vec<f32>,
    v: Vec<f32>,
    v_next: Vec<f32>,
    order: Vec<u32>,
    in_first: Vec<bool>,
    /// Heights of the concave connections a cut crosses.
    seam_heights: Vec<f32>,
}

const NONE: u32 = u32::MAX;

/// Power iterations for the Fiedler vector at most (about a millisecond on 1000 points).
const MAX_ITERATIONS: usize = 200;

/// Fewest concave connections (each counted from both ends) for a cluster to be looked at:
/// most single objects have none, and skip the cut.
const MIN_CONCAVE: usize = 20;

/// Splits the clusters in `clusters` that are objects touching side by side (in place,
/// re-sorted largest first). `table` gives heights; `viewpoint` (working frame) is where the
/// sensor was, so the normals can face it; `tolerance_m` connects points as the Euclidean
/// clustering did. Without a viewpoint nothing is split: a normal's sign, and with it the
/// difference between a seam and a ridge, is then unknown. The parts' member lists come
/// from `spare` (and a split cluster's go back to it).
#[allow(clippy::too_many_arguments)]
pub fn split_convex(
    grid: &VoxelGrid,
    table: &Plane,
    viewpoint: Option<Point3<f32>>,
    tolerance_m: f32,
    params: &ConvexSplitParams,
    scratch: &mut ConvexSplitScratch,
    spare: &mut Vec<Vec<u32>>,
    clusters: &mut Vec<Cluster>,
) {
    let Some(viewpoint) = viewpoint.filter(|_| params.enabled) else {
        return;
    };
    if scratch.local.len() != grid.len() {
        scratch.local.clear();
        scratch.local.resize(grid.len(), NONE);
    }
    let mut k = 0;
    let mut split = false;
    // Bounded: every split makes two strictly smaller clusters of at least min_part_points.
    let mut rounds = 0;
    while k < clusters.len() {
        rounds += 1;
        let parts = if rounds <= 64 {
            let c = &clusters[k];
            let members = &c.members;
            for (l, &m) in members.iter().enumerate() {
                scratch.local[m as usize] = l as u32;
            }
            let parts = seam_cut(
                grid,
                table,
                &viewpoint,
                tolerance_m,
                params,
                scratch,
                members,
            )
            .then(|| {
                let (mut first, mut second) = (take_list(spare), take_list(spare));
                for (l, &m) in members.iter().enumerate() {
                    if scratch.in_first[l] {
                        first.push(m);
                    } else {
                        second.push(m);
                    }
                }
                (first, second)
            });
            for &m in members {
                scratch.local[m as usize] = NONE;
            }
            parts
        } else {
            None
        };
        match parts {
            Some((a, b)) => {
                let old = std::mem::replace(&mut clusters[k], summarise(grid, a));
                spare.push(old.members);
                clusters.push(summarise(grid, b));
                split = true;
            }
            None => k += 1,
        }
    }
    if split {
        clusters.sort_unstable_by_key(|c| std::cmp::Reverse(c.members.len()));
    }
}

/// Whether one cluster (its `members`, marked in `s.local`) is two objects; if so, which
/// members are the first is in `s.in_first`.
fn seam_cut(
    grid: &VoxelGrid,
    table: &Plane,
    viewpoint: &Point3<f32>,
    tolerance_m: f32,
    params: &ConvexSplitParams,
    s: &mut ConvexSplitScratch,
    members: &[u32],
) -> bool {
    let n = members.len();
    let min_part = params
        .min_part_points
        .max((params.min_part_fraction * n as f32).ceil() as usize);
    if n < 2 * min_part {
        return false;
    }
    surface_normals(grid, viewpoint, params.normal_radius_m, s, members);
    let concave = connection_graph(grid, tolerance_m, params, s, members);
    if concave < MIN_CONCAVE {
        return false;
    }
    fiedler_order(grid, s, members);
    let Some(ncut) = best_sweep_cut(s, n, min_part) else {
        return false;
    };
    if ncut > params.max_ncut {
        return false;
    }

    // Is the cut a seam between two standing objects?
    let height = |l: usize| table.signed_distance(&grid.position(members[l] as usize));
    let base = (0..n).map(height).fold(f32::INFINITY, f32::min);
    let ground = base + params.max_base_gap_m;
    let (mut lowest_first, mut lowest_second) = (f32::INFINITY, f32::INFINITY);
    for l in 0..n {
        if s.in_first[l] {
            lowest_first = lowest_first.min(height(l));
        } else {
            lowest_second = lowest_second.min(height(l));
        }
    }
    if lowest_first > ground || lowest_second > ground {
        return false;
    }
    let (mut cut, mut cut_concave) = (0usize, 0usize);
    s.seam_heights.clear();
    for a in (0..n).filter(|&a| s.in_first[a]) {
        for e in s.offsets[a] as usize..s.offsets[a + 1] as usize {
            let b = s.targets[e] as usize;
            if s.in_first[b] {
                continue;
            }
            cut += 1;
            if s.concave[e] {
                cut_concave += 1;
                s.seam_heights.push((height(a) + height(b)) * 0.5);
            }
        }
    }
    cut_concave as f32 >= params.min_seam_concave * cut as f32
        && rises_from_the_ground(
            &mut s.seam_heights,
            ground,
            params.min_seam_height_m,
            params.max_seam_gap_m,
        )
}

/// Whether some unbroken run of `heights` (no gap over `max_gap`) starts at or below
/// `ground` and rises at least `min_rise`.
fn rises_from_the_ground(heights: &mut [f32], ground: f32, min_rise: f32, max_gap: f32) -> bool {
    heights.sort_unstable_by(f32::total_cmp);
    let Some(&lowest) = heights.first() else {
        return false;
    };
    let mut start = lowest;
    let mut prev = lowest;
    for &h in heights.iter() {
        if h - prev > max_gap {
            start = h;
        }
        if start <= ground && h - start >= min_rise {
            return true;
        }
        prev = h;
    }
    false
}

/// Each member's normal from its neighbours in the cluster, facing the sensor (`None` where
/// fewer than three points or a line give no plane).
fn surface_normals(
    grid: &VoxelGrid,
    viewpoint: &Point3<f32>,
    radius_m: f32,
    s: &mut ConvexSplitScratch,
    members: &[u32],
) {
    let reach = grid.reach_for(radius_m);
    let r2 = radius_m * radius_m;
    s.normals.clear();
    s.normals.extend(members.iter().map(|&m| {
        let p = grid.position(m as usize);
        let mut acc = CovarianceAccumulator::new(&p);
        acc.add(&p);
        grid.for_each_neighbor(m as usize, reach, |j| {
            let q = grid.position(j);
            if s.local[j] != NONE && (q - p).norm_squared() <= r2 {
                acc.add(&q);
            }
        });
        let fit = acc.fit_plane()?;
        Some(fit.plane.orient_towards(viewpoint).normal)
    }));
}

/// The connections (members within `tolerance_m`) with their weights and the members'
/// degrees; returns how many are concave (from both ends).
fn connection_graph(
    grid: &VoxelGrid,
    tolerance_m: f32,
    params: &ConvexSplitParams,
    s: &mut ConvexSplitScratch,
    members: &[u32],
) -> usize {
    let cos_tol = params.concavity_tolerance_deg.to_radians().cos();
    let (reach, t2) = (grid.reach_for(tolerance_m), tolerance_m * tolerance_m);
    s.offsets.clear();
    s.targets.clear();
    s.weights.clear();
    s.concave.clear();
    s.degree.clear();
    let mut concave = 0;
    for (a, &m) in members.iter().enumerate() {
        s.offsets.push(s.targets.len() as u32);
        let pa = grid.position(m as usize);
        let na = s.normals[a];
        let mut degree = 0.0;
        grid.for_each_neighbor(m as usize, reach, |j| {
            let b = s.local[j];
            if b == NONE || b as usize == a {
                return;
            }
            let d = pa - grid.position(j);
            if d.norm_squared() > t2 {
                return;
            }
            let is_concave = match (na, s.normals[b as usize]) {
                (Some(na), Some(nb)) => na.dot(&nb) < cos_tol && (na - nb).dot(&d) < 0.0,
                _ => false,
            };
            let w = if is_concave {
                concave += 1;
                params.concave_weight
            } else {
                1.0
            };
            s.targets.push(b);
            s.weights.push(w);
            s.concave.push(is_concave);
            degree += w;
        });
        // An isolated point (none within the tolerance) still needs a degree to divide by.
        s.degree.push(degree.max(1e-6));
    }
    s.offsets.push(s.targets.len() as u32);
    concave
}

/// Orders the members (`s.order`) along the graph's Fiedler vector: the second eigenvector
/// of the normalized adjacency `D^-1/2 W D^-1/2`, by power iteration with the first one
/// (`√d`) projected out, started from the cluster's longest horizontal extent (the line
/// through two objects side by side, so that few iterations are needed).
fn fiedler_order(grid: &VoxelGrid, s: &mut ConvexSplitScratch, members: &[u32]) {
    let n = members.len();
    let mut acc = CovarianceAccumulator::new(&grid.position(members[0] as usize));
    for &m in members {
        let mut p = grid.position(m as usize);
        p.z = 0.0;
        acc.add(&p);
    }
    let axis = acc
        .covariance()
        .and_then(|c| Some(c.eigen()?.vectors[2]))
        .map(|v| Vector3::new(v.x as f32, v.y as f32, 0.0))
        .unwrap_or_else(Vector3::x);
    // The normalized adjacency, entry by entry, and the first eigenvector √d / |√d|.
    s.normalized.clear();
    for a in 0..n {
        let da = s.degree[a].sqrt();
        for e in s.offsets[a] as usize..s.offsets[a + 1] as usize {
            let db = s.degree[s.targets[e] as usize].sqrt();
            s.normalized.push(s.weights[e] / (da * db));
        }
    }
    let total: f32 = s.degree.iter().sum();
    s.first.clear();
    s.first.extend(s.degree.iter().map(|d| (d / total).sqrt()));
    s.v.clear();
    s.v.extend(
        members
            .iter()
            .map(|&m| grid.position(m as usize).coords.dot(&axis)),
    );
    deflate_normalise(&mut s.v, &s.first);
    for _ in 0..MAX_ITERATIONS {
        // v ← ½ (I + D^-1/2 W D^-1/2) v: the shift keeps every eigenvalue in [0, 1], so the
        // largest after the first is the Fiedler vector's.
        s.v_next.clear();
        s.v_next.extend((0..n).map(|a| {
            let range = s.offsets[a] as usize..s.offsets[a + 1] as usize;
            let sum: f32 = s.targets[range.clone()]
                .iter()
                .zip(&s.normalized[range])
                .map(|(&b, &w)| w * s.v[b as usize])
                .sum();
            0.5 * (s.v[a] + sum)
        }));
        deflate_normalise(&mut s.v_next, &s.first);
        let change: f32 =
            s.v.iter()
                .zip(&s.v_next)
                .map(|(a, b)| (a - b) * (a - b))
                .sum();
        std::mem::swap(&mut s.v, &mut s.v_next);
        // Only the order matters: a change of 10⁻³ of the (unit) vector leaves it.
        if change < 1e-6 {
            break;
        }
    }
    // The cut's indicator is D^-1/2 v.
    for (a, x) in s.v.iter_mut().enumerate() {
        *x /= s.degree[a].sqrt();
    }
    s.order.clear();
    s.order.extend(0..n as u32);
    let v = &s.v;
    s.order
        .sort_unstable_by(|&a, &b| v[a as usize].total_cmp(&v[b as usize]));
}

/// Removes from `v` its part along the unit vector `first`, and scales it to unit length.
fn deflate_normalise(v: &mut [f32], first: &[f32]) {
    let along: f32 = v.iter().zip(first).map(|(x, f)| x * f).sum();
    for (x, f) in v.iter_mut().zip(first) {
        *x -= along * f;
    }
    let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt();
    if norm > 0.0 {
        v.iter_mut().for_each(|x| *x /= norm);
    }
}

/// The sweep over `s.order`: the prefix (both sides at least `min_part`) of least normalized
/// cut `cut/vol(A) + cut/vol(B)`; marks it in `s.in_first` and returns the cut.
fn best_sweep_cut(s: &mut ConvexSplitScratch, n: usize, min_part: usize) -> Option<f32> {
    let total: f64 = s.degree.iter().map(|&d| f64::from(d)).sum();
    s.in_first.clear();
    s.in_first.resize(n, false);
    let (mut cut, mut vol) = (0.0f64, 0.0f64);
    let mut best: Option<(usize, f64)> = None;
    for i in 0..n - min_part {
        let a = s.order[i] as usize;
        for e in s.offsets[a] as usize..s.offsets[a + 1] as usize {
            let w = f64::from(s.weights[e]);
            if s.in_first[s.targets[e] as usize] {
                cut -= w;
            } else {
                cut += w;
            }
        }
        s.in_first[a] = true;
        vol += f64::from(s.degree[a]);
        if i + 1 >= min_part {
            let ncut = cut.max(0.0) / vol + cut.max(0.0) / (total - vol).max(1e-9);
            if best.is_none_or(|(_, b)| ncut < b) {
                best = Some((i + 1, ncut));
            }
        }
    }
    let (len, ncut) = best?;
    s.in_first.iter_mut().for_each(|x| *x = false);
    for &a in &s.order[..len] {
        s.in_first[a as usize] = true;
    }
    Some(ncut as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::voxel_grid::Aabb;
    use shared_types::PointXYZRGB;

    /// Points on the faces of axis-aligned boxes that a sensor in front (−x), to the left
    /// (+y) and above sees: top, front and left side, at 5 mm spacing, from 2 cm above the
    /// ground (the table removal takes the rest); points inside or against another box are
    /// hidden.
    fn boxes(boxes: &[([f32; 3], [f32; 3])]) -> Vec<PointXYZRGB> {
        let step = 0.005;
        let range = |a: f32, b: f32| {
            let n = ((b - a) / step).round() as usize;
            (0..=n).map(move |i| a + i as f32 * step)
        };
        let mut pts = Vec::new();
        for (b, (lo, hi)) in boxes.iter().enumerate() {
            let mut faces = Vec::new();
            for y in range(lo[1], hi[1]) {
                faces.extend(range(lo[0], hi[0]).map(|x| [x, y, hi[2]]));
                faces.extend(range(lo[2].max(0.02), hi[2]).map(|z| [lo[0], y, z]));
            }
            for x in range(lo[0], hi[0]) {
                faces.extend(range(lo[2].max(0.02), hi[2]).map(|z| [x, hi[1], z]));
            }
            let against_another = |p: &[f32; 3]| {
                boxes.iter().enumerate().any(|(o, (lo, hi))| {
                    o != b && (0..3).all(|k| p[k] > lo[k] - 0.003 && p[k] < hi[k] + 0.003)
                })
            };
            pts.extend(faces.into_iter().filter(|p| !against_another(p)));
        }
        pts.into_iter()
            .map(|[x, y, z]| PointXYZRGB::new(x, y, z, 0))
            .collect()
    }

    fn clusters_of(points: &[PointXYZRGB]) -> (VoxelGrid, Vec<Cluster>) {
        let mut grid = VoxelGrid::default();
        let bounds = Aabb {
            min: [-0.5, -0.5, -0.1],
            max: [0.5, 0.5, 0.5],
        };
        grid.build(points, bounds, 0.01).unwrap();
        let mut clusters = Vec::new();
        crate::segmentation::euclidean_clusters::euclidean_clusters(
            &grid,
            &Default::default(),
            &mut Default::default(),
            &mut clusters,
        );
        (grid, clusters)
    }

    fn table() -> Plane {
        Plane::from_point_normal(&Point3::origin(), &Vector3::z()).unwrap()
    }

    /// [`split_convex`] with the test's table, the clusters' tolerance and fresh buffers.
    fn split(
        grid: &VoxelGrid,
        viewpoint: Option<Point3<f32>>,
        params: &ConvexSplitParams,
        clusters: &mut Vec<Cluster>,
    ) {
        split_convex(
            grid,
            &table(),
            viewpoint,
            0.02,
            params,
            &mut ConvexSplitScratch::default(),
            &mut Vec::new(),
            clusters,
        );
    }

    const SENSOR: Point3<f32> = Point3::new(-0.8, 0.4, 0.6);

    #[test]
    fn a_seam_must_rise_unbroken_from_the_ground() {
        // A contact line from the base up, with the gaps a noisy fold leaves.
        let mut line = [0.012, 0.03, 0.021, 0.05, 0.07, 0.055];
        assert!(rises_from_the_ground(&mut line, 0.02, 0.03, 0.025));
        // PCL's stereo mug: two bridges, by the handle low and at the rim, 5 cm apart.
        let mut bridges = [0.022, 0.024, 0.034, 0.082, 0.085, 0.091, 0.097];
        assert!(!rises_from_the_ground(&mut bridges, 0.035, 0.03, 0.025));
        // Unbroken but starting above the ground (a handle's fold).
        let mut high = [0.05, 0.06, 0.07, 0.09];
        assert!(!rises_from_the_ground(&mut high, 0.02, 0.03, 0.025));
        assert!(!rises_from_the_ground(&mut [], 0.02, 0.03, 0.025));
    }

    #[test]
    fn two_boxes_side_by_side_come_apart_where_they_touch() {
        // A tall box and a lower one, touching along y = 0, the lower one set back 3 cm: the
        // seam is a concave fold (the taller one's side meets the lower one's front and top).
        let points = boxes(&[
            ([0.0, -0.08, 0.0], [0.06, 0.0, 0.15]),
            ([0.03, 0.002, 0.0], [0.09, 0.08, 0.09]),
        ]);
        let (grid, mut clusters) = clusters_of(&points);
        assert_eq!(clusters.len(), 1, "one Euclidean cluster to start with");
        let n = clusters[0].members.len();
        split(&grid, Some(SENSOR), &Default::default(), &mut clusters);
        assert_eq!(clusters.len(), 2, "{clusters:?}");
        assert_eq!(clusters.iter().map(|c| c.members.len()).sum::<usize>(), n);
        let mut ys: Vec<f32> = clusters.iter().map(|c| c.centroid.y).collect();
        ys.sort_by(f32::total_cmp);
        assert!(ys[0] < -0.02 && ys[1] > 0.02, "{ys:?}");
        // Every point on the side it belongs to (1 cm slack at the seam).
        for c in &clusters {
            let side = c.centroid.y.signum();
            for &m in &c.members {
                assert!(grid.position(m as usize).y * side > -0.01);
            }
        }
    }

    #[test]
    fn one_box_stays_whole_and_without_a_viewpoint_nothing_is_split() {
        let points = boxes(&[([0.0, -0.08, 0.0], [0.06, 0.08, 0.15])]);
        let (grid, mut clusters) = clusters_of(&points);
        let p = ConvexSplitParams::default();
        split(&grid, Some(SENSOR), &p, &mut clusters);
        assert_eq!(clusters.len(), 1);

        let points = boxes(&[
            ([0.0, -0.08, 0.0], [0.06, 0.0, 0.15]),
            ([0.03, 0.002, 0.0], [0.09, 0.08, 0.09]),
        ]);
        let (grid, mut clusters) = clusters_of(&points);
        split(&grid, None, &p, &mut clusters);
        assert_eq!(clusters.len(), 1);
        let off = ConvexSplitParams {
            enabled: false,
            ..p
        };
        split(&grid, Some(SENSOR), &off, &mut clusters);
        assert_eq!(clusters.len(), 1);
    }

    #[test]
    fn a_part_that_hangs_above_the_base_stays_with_its_object() {
        // A box with a block sticking out of its front 7 cm above the ground (a handle): the
        // block's top meets the front in a concave fold, but the block does not stand.
        let points = boxes(&[
            ([0.0, -0.08, 0.0], [0.06, 0.08, 0.15]),
            ([-0.06, -0.06, 0.07], [-0.002, 0.06, 0.12]),
        ]);
        let (grid, mut clusters) = clusters_of(&points);
        assert_eq!(clusters.len(), 1);
        let p = ConvexSplitParams::default();
        split(&grid, Some(SENSOR), &p, &mut clusters);
        assert_eq!(clusters.len(), 1, "{clusters:?}");
    }
}
