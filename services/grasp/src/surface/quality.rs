//! The obliqueness score of a grasp point (thesis 2.2.4): the angle cloud of algorithm 2
//! (eq. 2.24–2.26), the quality score Q (eq. 2.27–2.40) and the distance weighting that
//! makes it Q* (eq. 2.42–2.46). Lower scores are better throughout, as in the thesis.

use std::f32::consts::PI;

use nalgebra::{Point3, Vector2};

/// Eq. 2.26: the angle between two vectors, in [0, π]; `None` when either is zero.
pub fn angle_between(a: Vector2<f32>, b: Vector2<f32>) -> Option<f32> {
    let n = a.norm() * b.norm();
    (n > 1e-12).then(|| (a.dot(&b) / n).clamp(-1.0, 1.0).acos())
}

/// Algorithm 2 for one grasp point: the angles, in x, y, between the reference vector and the
/// vectors from the grasp point to each of its neighbours (one row of M^α).
///
/// Line 6 reads `pc₁(j) − pc₁ᶜᵘʳᵛ(j)`: the neighbour j minus the grasp point *i* is meant
/// (j indexes the neighbours, not the grasp points). Neighbours straight above or below the
/// grasp point give no angle and are skipped.
///
/// The reference is "a random vector" in the thesis. A random direction makes the score
/// differ between runs, and one perpendicular to a straight surface puts both angle clusters
/// at π/2, where the split at their mean (eq. 2.27) is arbitrary. The reference used is the
/// direction along the gripper's jaws (v₅ˢᵘᵖ, perpendicular to the closing axis), the
/// direction of a surface the jaws can close on flat: its angles cluster near 0 and π.
pub fn angle_row(
    grasp_point: &Point3<f32>,
    neighbours: &[Point3<f32>],
    reference: Vector2<f32>,
    out: &mut Vec<f32>,
) {
    out.clear();
    out.extend(neighbours.iter().filter_map(|p| {
        angle_between(
            reference,
            Vector2::new(p.x - grasp_point.x, p.y - grasp_point.y),
        )
    }));
}

/// Mean, spread and normed coefficient of variation of one half of the angles (eq. 2.29–2.32
/// for the upper half, 2.34–2.37 for the lower).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfStats {
    /// x̄ (eq. 2.29 / 2.34).
    pub mean: f32,
    /// s̃ (eq. 2.30 / 2.35), the population standard deviation the equations write.
    pub std_dev: f32,
    /// v* (eq. 2.32 / 2.37), in [0, 1].
    pub normed_cv: f32,
}

/// Eq. 2.29–2.32 on one half. v* = √(v / (n − 1)) is undefined for fewer than two angles and
/// for a zero mean with spread; both are scored the worst, 1 (too little evidence of a
/// surface), and v* is clamped to the [0, 1] the thesis states.
pub fn half_stats(angles: impl Iterator<Item = f32> + Clone) -> HalfStats {
    let n = angles.clone().count();
    if n == 0 {
        return HalfStats {
            mean: 0.0,
            std_dev: 0.0,
            normed_cv: 1.0,
        };
    }
    let mean = angles.clone().sum::<f32>() / n as f32;
    let std_dev = (angles.map(|a| (a - mean).powi(2)).sum::<f32>() / n as f32).sqrt();
    let normed_cv = if n < 2 {
        1.0
    } else if mean <= 1e-6 {
        if std_dev <= 1e-6 { 0.0 } else { 1.0 }
    } else {
        // Eq. 2.31, 2.32.
        ((std_dev / mean) / (n as f32 - 1.0)).sqrt().min(1.0)
    };
    HalfStats {
        mean,
        std_dev,
        normed_cv,
    }
}

/// All terms of the quality score of one grasp point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QualityTerms {
    /// x̄_c, the separator (eq. 2.27).
    pub separator: f32,
    pub upper: HalfStats,
    pub lower: HalfStats,
    /// Δx̄ (eq. 2.38): 0 when the halves' means add up to π (a straight surface).
    pub mean_gap: f32,
    /// v* (eq. 2.39).
    pub normed_cv: f32,
    /// Q (eq. 2.40), lower is better.
    pub q: f32,
}

/// Eq. 2.27–2.40 on one row of angles; `None` when the row is empty.
pub fn quality_score(angles: &[f32]) -> Option<QualityTerms> {
    if angles.is_empty() {
        return None;
    }
    // Eq. 2.27.
    let separator = angles.iter().sum::<f32>() / angles.len() as f32;
    // Eq. 2.28 and 2.33 (angles equal to the separator belong to neither half, as written).
    let upper = half_stats(angles.iter().copied().filter(move |&a| a > separator));
    let lower = half_stats(angles.iter().copied().filter(move |&a| a < separator));
    // Eq. 2.38.
    let mean_gap = ((PI - (upper.mean + lower.mean)).abs() / PI).min(1.0);
    // Eq. 2.39.
    let normed_cv = 0.5 * (upper.normed_cv + lower.normed_cv);
    // Eq. 2.40.
    let q = (normed_cv + 2.0 * mean_gap) / 3.0;
    Some(QualityTerms {
        separator,
        upper,
        lower,
        mean_gap,
        normed_cv,
        q,
    })
}

/// Eq. 2.42–2.46: Q* = Q + 0.5·dst*, dst* the grasp point's distance to the first estimate's
/// finger tip normed to [0, 1] over all grasp points of that tip (all 0 when they are equally
/// far).
pub fn distance_weighted(q: &[f32], grasp_points: &[Point3<f32>], tip: &Point3<f32>) -> Vec<f32> {
    // Eq. 2.42.
    let dst: Vec<f32> = grasp_points.iter().map(|p| (p - tip).norm()).collect();
    // Eq. 2.43, 2.44.
    let lo = dst.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = dst.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let span = hi - lo;
    q.iter()
        .zip(&dst)
        .map(|(q, d)| {
            // Eq. 2.45.
            let normed = if span > 1e-9 { (d - lo) / span } else { 0.0 };
            // Eq. 2.46.
            q + 0.5 * normed
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_neighbours(dir: Vector2<f32>, jitter: f32) -> Vec<Point3<f32>> {
        (1..=20)
            .flat_map(|i| {
                let t = i as f32 * 0.002;
                let off = if i % 2 == 0 { jitter } else { -jitter };
                let perp = Vector2::new(-dir.y, dir.x) * off;
                [
                    Point3::new(t * dir.x + perp.x, t * dir.y + perp.y, 0.0),
                    Point3::new(-t * dir.x + perp.x, -t * dir.y + perp.y, 0.0),
                ]
            })
            .collect()
    }

    #[test]
    fn a_straight_surface_scores_near_zero_an_area_scores_worse() {
        let reference = Vector2::new(1.0, 0.0);
        let mut row = Vec::new();
        angle_row(
            &Point3::origin(),
            &line_neighbours(reference, 0.0),
            reference,
            &mut row,
        );
        let straight = quality_score(&row).unwrap();
        assert!(straight.mean_gap < 1e-4, "{straight:?}");
        assert!(straight.q < 0.05, "{straight:?}");

        // A surface patch seen from above (oblique): neighbours all around the point.
        let mut area = Vec::new();
        for i in -5..=5 {
            for j in -5..=5 {
                if (i, j) != (0, 0) {
                    area.push(Point3::new(i as f32 * 0.002, j as f32 * 0.002, 0.0));
                }
            }
        }
        angle_row(&Point3::origin(), &area, reference, &mut row);
        let oblique = quality_score(&row).unwrap();
        assert!(oblique.q > straight.q + 0.05, "{oblique:?} vs {straight:?}");
    }

    #[test]
    fn a_kink_scores_worse_than_a_line() {
        let reference = Vector2::new(1.0, 0.0);
        // An L: one arm along x, one along y.
        let mut kink: Vec<Point3<f32>> = (1..=20)
            .map(|i| Point3::new(i as f32 * 0.002, 0.0, 0.0))
            .collect();
        kink.extend((1..=20).map(|i| Point3::new(0.0, i as f32 * 0.002, 0.0)));
        let mut row = Vec::new();
        angle_row(&Point3::origin(), &kink, reference, &mut row);
        let q = quality_score(&row).unwrap();
        assert!(q.mean_gap > 0.4, "{q:?}");
    }

    #[test]
    fn distance_weighting_norms_to_one_half() {
        let pts = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.01, 0.0, 0.0),
            Point3::new(0.02, 0.0, 0.0),
        ];
        let w = distance_weighted(&[0.1, 0.1, 0.1], &pts, &Point3::origin());
        assert!(
            (w[0] - 0.1).abs() < 1e-6 && (w[1] - 0.35).abs() < 1e-6 && (w[2] - 0.6).abs() < 1e-6
        );
        assert_eq!(
            distance_weighted(&[0.2], &pts[..1], &Point3::origin()),
            vec![0.2]
        );
        assert!(quality_score(&[]).is_none());
    }
}
