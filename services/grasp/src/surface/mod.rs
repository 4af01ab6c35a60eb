//! Thesis 2.2.4, surface grasp pose estimation: the support points near each finger tip are
//! reduced (Φ_nn, voxel downsizing, Φ_curv), scored for obliqueness (angle cloud, eq. 2.24–
//! 2.40) and distance to the first estimate (eq. 2.42–2.46), and the n_max best per side are
//! aligned into grasps (algorithm 3).

pub mod align;
pub mod curvature;
pub mod quality;

use std::collections::HashMap;

use nalgebra::{Point3, Vector2};

use crate::config::ThesisParams;
use crate::geometric::SupportAxis;
use crate::grasp_points::GraspPoints;
use crate::neighbours::Neighbours;
use crate::support::Support;

pub use align::Side;

/// A grasp of M^spe with the score it was chosen by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoredGrasp {
    pub grasp: GraspPoints,
    /// Q* of the grasp point (eq. 2.46), lower is better.
    pub score: f32,
    /// The side whose surface point the grasp was aligned to.
    pub side: Side,
}

/// How many points each step kept, per side (for logs and tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepCounts {
    pub support: usize,
    pub nearest: usize,
    pub downsized: usize,
    pub curvature: usize,
    pub scored: usize,
    pub kept: usize,
}

/// The outcome of 2.2.4.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SurfaceResult {
    /// M^spe, best score first.
    pub candidates: Vec<ScoredGrasp>,
    pub tip1: StepCounts,
    pub tip2: StepCounts,
}

/// Eq. 2.20–2.21 and Φ_nn: of a tip's support points, the fraction `phi_nn` nearest the tip.
pub fn nearest_neighbour_reduction(
    cut2: &[Point3<f32>],
    support: &[usize],
    tip: &Point3<f32>,
    phi_nn: f32,
) -> Vec<Point3<f32>> {
    let mut by_distance: Vec<(f32, Point3<f32>)> = support
        .iter()
        .map(|&i| ((cut2[i] - tip).norm(), cut2[i]))
        .collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
    by_distance.truncate(curvature::keep_count(by_distance.len(), phi_nn));
    by_distance.into_iter().map(|(_, p)| p).collect()
}

/// The downsizing of thesis ref. \[20\] (PCL's voxel grid): one point per occupied voxel of edge `leaf_m`,
/// the centroid of its points, in voxel order (deterministic).
pub fn downsize(points: &[Point3<f32>], leaf_m: f32) -> Vec<Point3<f32>> {
    let mut voxels: HashMap<[i32; 3], (nalgebra::Vector3<f64>, u32)> = HashMap::new();
    for p in points {
        let key = [
            (p.x / leaf_m).floor() as i32,
            (p.y / leaf_m).floor() as i32,
            (p.z / leaf_m).floor() as i32,
        ];
        let e = voxels.entry(key).or_insert((nalgebra::Vector3::zeros(), 0));
        e.0 += p.coords.cast::<f64>();
        e.1 += 1;
    }
    let mut cells: Vec<_> = voxels.into_iter().collect();
    cells.sort_by_key(|(k, _)| *k);
    cells
        .into_iter()
        .map(|(_, (sum, n))| Point3::from((sum / n as f64).cast::<f32>()))
        .collect()
}

/// Trees over pc₁ᶜᵘᵗ (curvature neighbourhoods) and pc₂ᶜᵘᵗ (angle cloud), built once.
pub struct SurfaceClouds<'a> {
    pub cut1: &'a [Point3<f32>],
    pub cut1_tree: &'a Neighbours,
    pub cut2: &'a [Point3<f32>],
    pub cut2_tree: &'a Neighbours,
}

/// 2.2.4 for both sides.
pub fn surface_grasp_candidates(
    clouds: &SurfaceClouds<'_>,
    support: &Support,
    first: &GraspPoints,
    axis: &SupportAxis,
    params: &ThesisParams,
) -> SurfaceResult {
    let reference = axis.v5;
    let (c1, mut out1) = one_side(clouds, &support.tip1, first, Side::Tip1, reference, params);
    let (c2, out2) = one_side(clouds, &support.tip2, first, Side::Tip2, reference, params);
    out1.extend(out2);
    // Algorithm 4 takes M^spe row by row and stops at the first valid grasp. The thesis stacks
    // side 1's rows before side 2's; sorted by Q* instead, the best grasp of either side is
    // tried first.
    out1.sort_by(|a, b| a.score.total_cmp(&b.score));
    SurfaceResult {
        candidates: out1,
        tip1: c1,
        tip2: c2,
    }
}

fn one_side(
    clouds: &SurfaceClouds<'_>,
    support: &[usize],
    first: &GraspPoints,
    side: Side,
    reference: Vector2<f32>,
    params: &ThesisParams,
) -> (StepCounts, Vec<ScoredGrasp>) {
    let tip = match side {
        Side::Tip1 => first.tip1,
        Side::Tip2 => first.tip2,
    };
    let mut counts = StepCounts {
        support: support.len(),
        ..Default::default()
    };
    // Φ_nn, then the voxel downsizing (fig. 2.12, 2.13).
    let nearest = nearest_neighbour_reduction(clouds.cut2, support, &tip, params.phi_nn);
    counts.nearest = nearest.len();
    let downsized = downsize(&nearest, params.downsize_leaf_m);
    counts.downsized = downsized.len();

    // Eq. 2.22–2.23 and Φ_curv (fig. 2.15).
    let mut idx = Vec::new();
    let mut neigh = Vec::new();
    let k_res: Vec<Option<f32>> = downsized
        .iter()
        .map(|p| {
            clouds
                .cut1_tree
                .within(p, params.curvature_radius_m, &mut idx);
            neigh.clear();
            neigh.extend(idx.iter().map(|&i| clouds.cut1[i]));
            curvature::principal_curvatures(p, &neigh).map(|c| c.k_res())
        })
        .collect();
    let flattest = curvature::curvature_filter(&k_res, params.phi_curv);
    counts.curvature = flattest.len();

    // Eq. 2.24–2.40: every grasp point's Φ_ac·n(pc₁ᶜᵘᵗ) nearest neighbours in pc₂ᶜᵘᵗ.
    let k_ac = curvature::keep_count(clouds.cut1.len(), params.phi_ac).min(clouds.cut2.len());
    let mut row = Vec::new();
    let mut scored_points = Vec::new();
    let mut q = Vec::new();
    let mut scratch = Vec::new();
    for &i in &flattest {
        let p = downsized[i];
        // Eq. 2.27–2.40 use the neighbours as a set: their order does not matter.
        clouds
            .cut2_tree
            .nearest_any_order(&p, k_ac, &mut scratch, &mut idx);
        neigh.clear();
        neigh.extend(idx.iter().map(|&j| clouds.cut2[j]));
        quality::angle_row(&p, &neigh, reference, &mut row);
        if let Some(terms) = quality::quality_score(&row) {
            scored_points.push(p);
            q.push(terms.q);
        }
    }
    counts.scored = scored_points.len();

    // Eq. 2.42–2.46, then the n_max lowest Q* (fig. 2.23) and algorithm 3.
    let q_star = quality::distance_weighted(&q, &scored_points, &tip);
    let mut order: Vec<usize> = (0..scored_points.len()).collect();
    order.sort_by(|&a, &b| q_star[a].total_cmp(&q_star[b]));
    order.truncate(params.n_max);
    let grasps: Vec<ScoredGrasp> = order
        .into_iter()
        .filter_map(|i| {
            align::align_to_surface(first, side, &scored_points[i], params.d_tar_m).map(|grasp| {
                ScoredGrasp {
                    grasp,
                    score: q_star[i],
                    side,
                }
            })
        })
        .collect();
    counts.kept = grasps.len();
    (counts, grasps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduction_keeps_the_nearest_fraction() {
        let cut2: Vec<_> = (0..10)
            .map(|i| Point3::new(i as f32 * 0.01, 0.0, 0.0))
            .collect();
        let all: Vec<usize> = (0..10).collect();
        let kept = nearest_neighbour_reduction(&cut2, &all, &Point3::new(0.095, 0.0, 0.0), 0.3);
        assert_eq!(kept.len(), 3);
        assert!(kept.iter().all(|p| p.x >= 0.07));
    }

    #[test]
    fn downsizing_keeps_one_centroid_per_voxel() {
        let pts = [
            Point3::new(0.001, 0.001, 0.001),
            Point3::new(0.003, 0.003, 0.003),
            Point3::new(0.011, 0.001, 0.001),
        ];
        let d = downsize(&pts, 0.01);
        assert_eq!(d.len(), 2);
        assert!((d[0] - Point3::new(0.002, 0.002, 0.002)).norm() < 1e-6);
    }
}
