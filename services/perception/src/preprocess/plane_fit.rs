//! RANSAC plane fitting with least-squares refinement (thesis 1.2.1, "plane removal": the
//! table top and walls; PCL's `SACSegmentation` with `SACMODEL_PLANE`, or
//! `SACMODEL_PERPENDICULAR_PLANE` when a normal constraint is given, and its
//! `optimizeModelCoefficients`).
//!
//! # Algorithm ([`ransac_plane`])
//!
//! 1. **Subsample.** `sample_size` random finite points (all of them when there are fewer):
//!    hypotheses are scored on these only, so a hypothesis costs the same on 5 000 points as
//!    on 300 000.
//! 2. **Hypotheses.** Repeatedly, three distinct sample points span a plane `n·p + d = 0`.
//!    Collinear draws, and, with a [`NormalConstraint`], planes whose normal is more than
//!    `max_angle_deg` from `axis` (sign ignored), are skipped without scoring. Each scored
//!    hypothesis counts its sample inliers `|n·p + d| ≤ distance_m`; the first with the most
//!    wins. `iterations` hypotheses are scored, out of at most `10 × iterations` draws, so a
//!    cloud without any fitting plane still ends.
//! 3. **Inliers.** The winner's inliers are counted on all points.
//! 4. **Refinement**, up to `refinements` rounds: the least-squares plane through the inliers
//!    (normal = smallest eigenvector of their covariance, see [`crate::geometry`]), then the
//!    inliers of that plane on all points. Why: a plane through three noisy points is tilted
//!    by about noise/spacing (3 mm over 10 cm: ~2°), which at the far end of a table moves it
//!    by the inlier distance and loses a band of real inliers; the least-squares plane
//!    averages thousands of points and lands on the surface.
//!
//!    The first round weighs all inliers alike, to pull a tilted hypothesis straight in one
//!    step. Later rounds weigh each inlier by Tukey's biweight `(1 − (r/c)²)²`, `c =
//!    distance_m/2`, of its distance `r` to the current plane: whatever else grazes the band
//!    (a wall's rows just above and below table height, the foot of an object) sits at its
//!    edge, and since which of its points are inliers follows the plane, plain least squares
//!    would settle on a plane tilted towards it; with the weights it fades out and the
//!    rounds converge on the surface. A round is kept unless it breaks the constraint or
//!    loses more than 1 % of the inliers (the hypothesis cut through two structures and the
//!    refit slid between them); rounds stop once the plane moves less than 0.005° and
//!    0.05 mm.
//! 5. The plane is returned when it has at least `min_inliers` inliers, with the RMS distance
//!    of its inliers. With a constraint, the normal is oriented along `axis` (a table's
//!    normal points up); without, its sign is arbitrary (see
//!    [`Plane::orient_towards`](crate::geometry::Plane::orient_towards)).
//!
//! The random stream is the caller's: the same seed and points give the same plane. The
//! thesis gives no values; the defaults suit a Kinect at about 1 m in 1 cm voxels.
//!
//! See also [`super::outlier_removal`] and [`super::smoothing`], which run before: smoother
//! points give a tighter plane (thesis 1.2.1).
//!
//! # Example
//!
//! ```
//! use nalgebra::{Point3, Vector3};
//! use perception::preprocess::plane_fit::{NormalConstraint, RansacParams, RansacScratch, ransac_plane};
//! use rand::SeedableRng;
//!
//! // A 30 cm × 30 cm table at z = 0.7 and a wall twice its size behind it, from 5 cm above.
//! let mut points = Vec::new();
//! for i in 0..30 {
//!     for j in 0..30 {
//!         points.push(Point3::new(0.5 + i as f32 * 0.01, j as f32 * 0.01, 0.7));
//!     }
//! }
//! for i in 0..60 {
//!     for j in 0..30 {
//!         points.push(Point3::new(1.2, i as f32 * 0.01, 0.75 + j as f32 * 0.01));
//!     }
//! }
//! let params = RansacParams {
//!     normal_constraint: Some(NormalConstraint::new(Vector3::z(), 15.0)),
//!     ..Default::default()
//! };
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let mut scratch = RansacScratch::default();
//! let fit = ransac_plane(&points, &params, &mut rng, &mut scratch).unwrap();
//! assert!((fit.plane.normal.z - 1.0).abs() < 1e-4 && (fit.plane.d + 0.7).abs() < 1e-4);
//! assert_eq!(scratch.inliers().len(), 900);
//! ```

use nalgebra::{Point3, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::{CovarianceAccumulator, Plane};
use crate::voxel_grid::VoxelGrid;

/// Only planes whose normal lies within `max_angle_deg` of `axis` (either sign).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NormalConstraint {
    /// Direction the normal should be near (any length but zero); the returned plane's
    /// normal points along it.
    pub axis: [f32; 3],
    /// Largest angle (deg) between the normal line and `axis`.
    pub max_angle_deg: f32,
}

impl NormalConstraint {
    pub fn new(axis: Vector3<f32>, max_angle_deg: f32) -> Self {
        Self {
            axis: axis.into(),
            max_angle_deg,
        }
    }

    /// A horizontal plane in a z-up frame: normal within `max_angle_deg` of `+z`.
    pub fn horizontal(max_angle_deg: f32) -> Self {
        Self::new(Vector3::z(), max_angle_deg)
    }

    /// Unit axis and the cosine the normal must reach; `None` for a zero or non-finite axis
    /// or angle.
    fn resolved(&self) -> Option<(Vector3<f32>, f32)> {
        let axis = Vector3::from(self.axis);
        let len = axis.norm();
        (len.is_finite() && len > 0.0 && self.max_angle_deg.is_finite())
            .then(|| (axis / len, self.max_angle_deg.to_radians().cos()))
    }
}

/// Parameters of [`ransac_plane`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RansacParams {
    /// Largest point-to-plane distance of an inlier (m) (PCL `setDistanceThreshold`).
    /// Default 0.01: Kinect noise at 1 m (2 mm σ) plus a 1 cm voxel's quantisation.
    pub distance_m: f32,
    /// Hypotheses scored (PCL `setMaxIterations`). Default 200: when the plane holds 30 % of
    /// the points, a triple of its points is drawn 200 × 0.3³ = 5.4 times on average and
    /// missed with probability e⁻⁵·⁴ ≈ 0.5 %.
    pub iterations: u32,
    /// Fewest inliers (of all points) of a returned plane. Default 100 (10 cm × 10 cm at 1 cm
    /// voxels).
    pub min_inliers: usize,
    /// Points hypotheses are scored on. Default 1500: the inlier fraction of a hypothesis is
    /// then known to ±1.2 % (1σ at 30 %), enough to rank planes, and a hypothesis costs
    /// 1500 point-plane distances whatever the cloud size.
    pub sample_size: usize,
    /// Most least-squares refinement rounds (step 4 of the module doc); they stop early once
    /// the plane moves less than 0.005° and 0.05 mm. Default 10: most planes settle in 2–3,
    /// one whose band also catches a strip of another structure far out (a wall beyond the
    /// table) in 5–7. Each costs a pass over the inliers and one over all points.
    pub refinements: u32,
    /// Only planes with a normal near an axis (e.g. [`NormalConstraint::horizontal`] for the
    /// table). Default none.
    pub normal_constraint: Option<NormalConstraint>,
}

impl Default for RansacParams {
    fn default() -> Self {
        Self {
            distance_m: 0.01,
            iterations: 200,
            min_inliers: 100,
            sample_size: 1500,
            refinements: 10,
            normal_constraint: None,
        }
    }
}

/// A fitted plane; its inliers are in [`RansacScratch::inliers`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFit {
    pub plane: Plane,
    /// Points within `distance_m` of `plane`.
    pub inlier_count: usize,
    /// RMS distance of the inliers to `plane` (m).
    pub rms_m: f32,
    /// Hypotheses scored (less than `iterations` when draws ran out).
    pub hypotheses: u32,
    /// Refinement rounds kept.
    pub refinements: u32,
}

/// Reusable buffers of [`ransac_plane`]: keep one per pipeline.
#[derive(Debug, Default)]
pub struct RansacScratch {
    sample: Vec<Point3<f32>>,
    inliers: Vec<u32>,
    candidate: Vec<u32>,
    /// For [`ransac_plane_alive`]: the alive points and their grid indices.
    alive: Vec<Point3<f32>>,
    alive_index: Vec<u32>,
}

impl RansacScratch {
    /// Inliers of the last plane returned, ascending: indices into the points given to
    /// [`ransac_plane`], or grid indices after [`ransac_plane_alive`]. Empty after `None`.
    pub fn inliers(&self) -> &[u32] {
        &self.inliers
    }
}

/// Finds the plane with the most inliers in `points` (see the module doc). `None` with fewer
/// than three finite points, no valid hypothesis (all collinear, none meeting the
/// constraint), fewer than `min_inliers` inliers, or a non-positive `distance_m`. Non-finite
/// points are never sampled nor inliers.
pub fn ransac_plane<R: Rng + ?Sized>(
    points: &[Point3<f32>],
    params: &RansacParams,
    rng: &mut R,
    scratch: &mut RansacScratch,
) -> Option<PlaneFit> {
    scratch.inliers.clear();
    let fit = fit(points, params, rng, scratch);
    if fit.is_none() {
        scratch.inliers.clear();
    }
    fit
}

/// [`ransac_plane`] on the alive points of `grid`; [`RansacScratch::inliers`] are then grid
/// indices.
pub fn ransac_plane_alive<R: Rng + ?Sized>(
    grid: &VoxelGrid,
    params: &RansacParams,
    rng: &mut R,
    scratch: &mut RansacScratch,
) -> Option<PlaneFit> {
    let mut alive = std::mem::take(&mut scratch.alive);
    let mut alive_index = std::mem::take(&mut scratch.alive_index);
    alive.clear();
    alive_index.clear();
    for i in (0..grid.len()).filter(|&i| grid.is_alive(i)) {
        alive.push(grid.position(i));
        alive_index.push(i as u32);
    }
    let fit = ransac_plane(&alive, params, rng, scratch);
    for k in scratch.inliers.iter_mut() {
        *k = alive_index[*k as usize];
    }
    scratch.alive = alive;
    scratch.alive_index = alive_index;
    fit
}

fn is_finite(p: &Point3<f32>) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.z.is_finite()
}

fn fit<R: Rng + ?Sized>(
    points: &[Point3<f32>],
    params: &RansacParams,
    rng: &mut R,
    scratch: &mut RansacScratch,
) -> Option<PlaneFit> {
    let dist = params.distance_m;
    if dist.is_nan() || dist <= 0.0 || params.iterations == 0 {
        return None;
    }
    let constraint = match &params.normal_constraint {
        Some(c) => Some(c.resolved()?),
        None => None,
    };
    let meets =
        |plane: &Plane| constraint.is_none_or(|(axis, cos)| plane.normal.dot(&axis).abs() >= cos);

    // 1. The subsample, of finite points only.
    let finite = points.iter().filter(|p| is_finite(p)).count();
    if finite < 3 {
        return None;
    }
    let sample = &mut scratch.sample;
    sample.clear();
    if finite <= params.sample_size.max(3) {
        sample.extend(points.iter().filter(|p| is_finite(p)));
    } else {
        // At least half the draws hit a finite point when half the cloud is finite; the
        // cap only matters for a cloud of nearly all NaN, where a smaller sample is fine.
        for _ in 0..params.sample_size.saturating_mul(20) {
            let p = points[rng.random_range(0..points.len())];
            if is_finite(&p) {
                sample.push(p);
                if sample.len() == params.sample_size {
                    break;
                }
            }
        }
        if sample.len() < 3 {
            return None;
        }
    }
    let m = sample.len();

    // 2. Hypotheses, scored on the subsample.
    let mut best: Option<(Plane, usize)> = None;
    let mut hypotheses = 0u32;
    for _ in 0..params.iterations.saturating_mul(10) {
        if hypotheses == params.iterations {
            break;
        }
        let a = rng.random_range(0..m);
        let mut b = rng.random_range(0..m - 1);
        b += usize::from(b >= a); // uniform over the others
        let (lo, hi) = (a.min(b), a.max(b));
        let mut c = rng.random_range(0..m - 2);
        c += usize::from(c >= lo);
        c += usize::from(c >= hi);
        let Some(plane) = Plane::through_points(&sample[a], &sample[b], &sample[c]) else {
            continue;
        };
        if !meets(&plane) {
            continue;
        }
        hypotheses += 1;
        let score = sample
            .iter()
            .filter(|p| plane.signed_distance(p).abs() <= dist)
            .count();
        if best.is_none_or(|(_, s)| score > s) {
            best = Some((plane, score));
        }
    }
    let (mut plane, _) = best?;

    // 3. Inliers on all points (NaN fails the `<=`).
    let mut count = collect_inliers(points, &plane, dist, &mut scratch.inliers);

    // 4. Least-squares refinement.
    let mut refinements = 0;
    for round in 0..params.refinements {
        // Round 0 weighs all inliers alike (c = ∞): from a tilted hypothesis, its inliers at
        // the far end are near the band's edge and must count fully to pull it straight.
        let c = if round == 0 {
            f32::INFINITY
        } else {
            0.5 * dist
        };
        let Some(refined) = refit(points, &scratch.inliers, &plane, c) else {
            break;
        };
        // Keep the hypothesis' side, so a constrained plane stays oriented.
        let refined = refined.orient_along(&plane.normal);
        if !meets(&refined) {
            break;
        }
        let refined_count = collect_inliers(points, &refined, dist, &mut scratch.candidate);
        // The count wobbles by a few points as the band moves; a real loss means the refit
        // slid between two structures the hypothesis cut through: keep the hypothesis then.
        if refined_count * 100 < count * 99 {
            break;
        }
        let settled =
            (refined.normal - plane.normal).norm() < 1e-4 && (refined.d - plane.d).abs() < 5e-5;
        plane = refined;
        count = refined_count;
        refinements += 1;
        std::mem::swap(&mut scratch.inliers, &mut scratch.candidate);
        if settled {
            break;
        }
    }

    // 5. Accept, orient, report.
    if count < params.min_inliers.max(3) {
        return None;
    }
    if let Some((axis, _)) = constraint {
        plane = plane.orient_along(&axis);
    }
    let sum_sq: f64 = scratch
        .inliers
        .iter()
        .map(|&i| f64::from(plane.signed_distance(&points[i as usize])).powi(2))
        .sum();
    Some(PlaneFit {
        plane,
        inlier_count: count,
        rms_m: (sum_sq / count as f64).sqrt() as f32,
        hypotheses,
        refinements,
    })
}

/// Writes the indices of the points within `dist` of `plane` into `out`; returns how many.
fn collect_inliers(points: &[Point3<f32>], plane: &Plane, dist: f32, out: &mut Vec<u32>) -> usize {
    out.clear();
    out.extend(
        points
            .iter()
            .enumerate()
            .filter(|(_, p)| plane.signed_distance(p).abs() <= dist)
            .map(|(i, _)| i as u32),
    );
    out.len()
}

/// The weighted least-squares plane through `inliers`, each weighted by Tukey's biweight
/// `(1 − (r/c)²)²` (0 beyond `c`) of its distance `r` to `plane`; `c = ∞` weighs all alike.
fn refit(points: &[Point3<f32>], inliers: &[u32], plane: &Plane, c: f32) -> Option<Plane> {
    let first = points[*inliers.first()? as usize];
    let mut acc = CovarianceAccumulator::new(&first);
    let inv_c2 = 1.0 / f64::from(c * c); // 0 for c = ∞: every weight 1
    for &i in inliers {
        let p = &points[i as usize];
        let r = f64::from(plane.signed_distance(p));
        let t = 1.0 - r * r * inv_c2;
        if t > 0.0 {
            acc.add_weighted(p, t * t);
        }
    }
    acc.fit_plane().map(|e| e.plane)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Gaussian noise (Box–Muller), to keep the test free of rand_distr.
    fn normal(rng: &mut ChaCha8Rng, sigma: f32) -> f32 {
        let u1: f32 = rng.random_range(f32::EPSILON..1.0);
        let u2: f32 = rng.random_range(0.0..1.0);
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
    }

    /// Points on the plane through `origin` spanned by `u`, `v`, on a grid of `n × m` at
    /// `step`, with Gaussian noise of `sigma` along the normal.
    fn plane_points(
        origin: Point3<f32>,
        u: Vector3<f32>,
        v: Vector3<f32>,
        (n, m, step): (usize, usize, f32),
        sigma: f32,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Point3<f32>> {
        let normal = u.cross(&v).normalize();
        let mut out = Vec::with_capacity(n * m);
        for i in 0..n {
            for j in 0..m {
                out.push(
                    origin
                        + u * (i as f32 * step)
                        + v * (j as f32 * step)
                        + normal * normal_noise(rng, sigma),
                );
            }
        }
        out
    }

    fn normal_noise(rng: &mut ChaCha8Rng, sigma: f32) -> f32 {
        if sigma > 0.0 { normal(rng, sigma) } else { 0.0 }
    }

    #[test]
    fn finds_a_noisy_plane_among_thirty_percent_outliers_within_a_degree_and_two_mm() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let true_normal = Vector3::new(0.2f32, -0.1, 1.0).normalize();
        let u = true_normal.cross(&Vector3::x()).normalize();
        let v = true_normal.cross(&u);
        let origin = Point3::new(0.4f32, -0.3, 0.6);
        let mut points = plane_points(origin, u, v, (70, 100, 0.008), 0.003, &mut rng);
        let on_plane = points.len();
        // 30 % of the cloud: uniform in a 1 m box around the plane.
        let outliers = on_plane * 3 / 7;
        for _ in 0..outliers {
            points.push(Point3::new(
                rng.random_range(0.0..1.0),
                rng.random_range(-0.8..0.2),
                rng.random_range(0.2..1.2),
            ));
        }
        let true_d = -true_normal.dot(&origin.coords);
        for seed in 0..5 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut scratch = RansacScratch::default();
            let fit =
                ransac_plane(&points, &RansacParams::default(), &mut rng, &mut scratch).unwrap();
            let plane = fit.plane.orient_along(&true_normal);
            let angle = plane.normal.angle(&true_normal).to_degrees();
            assert!(angle < 1.0, "seed {seed}: normal {angle}° off");
            assert!(
                (plane.d - true_d).abs() < 0.002,
                "seed {seed}: d {} vs {true_d}",
                plane.d
            );
            // 3 mm noise, ±1 cm band: nearly all plane points, few outliers (the band holds
            // ~2 % of the box).
            assert!(
                fit.inlier_count >= on_plane * 99 / 100,
                "{} of {on_plane}",
                fit.inlier_count
            );
            assert!(fit.inlier_count <= on_plane + outliers / 20);
            assert!((fit.rms_m - 0.003).abs() < 0.0008, "rms {}", fit.rms_m);
            assert_eq!(scratch.inliers().len(), fit.inlier_count);
            assert!(fit.refinements >= 1);
        }
    }

    #[test]
    fn refinement_tightens_the_plane_of_a_three_point_hypothesis() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let points = plane_points(
            Point3::new(0.0, 0.0, 0.5),
            Vector3::x(),
            Vector3::y(),
            (100, 100, 0.01),
            0.003,
            &mut rng,
        );
        let mut errors = [0.0f32; 2];
        for (k, refinements) in [0, RansacParams::default().refinements]
            .into_iter()
            .enumerate()
        {
            for seed in 0..20 {
                let params = RansacParams {
                    refinements,
                    ..Default::default()
                };
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let fit = ransac_plane(&points, &params, &mut rng, &mut RansacScratch::default())
                    .unwrap();
                errors[k] += fit.plane.angle_to(&Vector3::z()).to_degrees() / 20.0;
            }
        }
        // The least-squares plane of 10 000 points is within ~0.01°; the best triple is not.
        assert!(errors[1] < 0.05, "refined: {}°", errors[1]);
        assert!(
            errors[1] * 5.0 < errors[0],
            "raw {}° vs refined {}°",
            errors[0],
            errors[1]
        );
    }

    #[test]
    fn a_horizontal_constraint_picks_the_smaller_table_over_the_larger_wall() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        // Table: 50 cm × 40 cm at z = 0.72 (2000 points); wall: 120 cm × 80 cm at x = 1.3
        // (9600 points), behind the table, reaching below and above it.
        let mut points = plane_points(
            Point3::new(0.6, -0.2, 0.72),
            Vector3::x(),
            Vector3::y(),
            (50, 40, 0.01),
            0.002,
            &mut rng,
        );
        let table = points.len();
        points.extend(plane_points(
            Point3::new(1.3, -0.6, 0.3),
            Vector3::y(),
            Vector3::z(),
            (120, 80, 0.01),
            0.002,
            &mut rng,
        ));
        let mut scratch = RansacScratch::default();
        let free = ransac_plane(
            &points,
            &RansacParams::default(),
            &mut ChaCha8Rng::seed_from_u64(1),
            &mut scratch,
        )
        .unwrap();
        assert!(
            free.plane.angle_to(&Vector3::x()).to_degrees() < 1.0,
            "unconstrained: the wall"
        );
        let params = RansacParams {
            normal_constraint: Some(NormalConstraint::horizontal(15.0)),
            ..Default::default()
        };
        for seed in 0..5 {
            let fit = ransac_plane(
                &points,
                &params,
                &mut ChaCha8Rng::seed_from_u64(seed),
                &mut scratch,
            )
            .unwrap();
            // Up, and at the table's height. The wall's rows 1 cm above and below table
            // height, 45 cm beyond the table's centre, graze the band: with plain least
            // squares the plane would stay tilted towards them by 0.3–0.5°.
            let tilt = fit.plane.angle_to(&Vector3::z()).to_degrees();
            let centre = Point3::new(0.845, -0.005, 0.72);
            let height = fit.plane.signed_distance(&centre);
            assert!(
                fit.plane.normal.z > 0.0 && tilt < 0.05,
                "seed {seed}: normal {}",
                fit.plane.normal
            );
            assert!(
                height.abs() < 0.0005,
                "seed {seed}: {height} m off at the table centre"
            );
            assert!(
                (fit.plane.d + 0.72).abs() < 0.001,
                "seed {seed}: d {}",
                fit.plane.d
            );
            // The table, and the wall's 2 cm band at the table's height.
            assert!(fit.inlier_count >= table && fit.inlier_count <= table + 3 * 120);
            // Every table point is an inlier (the inliers are ascending, the table first).
            assert!(
                scratch
                    .inliers()
                    .iter()
                    .take(table)
                    .copied()
                    .eq(0..table as u32)
            );
        }
    }

    #[test]
    fn degenerate_inputs_give_none() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut s = RansacScratch::default();
        let p = RansacParams {
            min_inliers: 0,
            ..Default::default()
        };
        let pt = |x: f32, y: f32, z: f32| Point3::new(x, y, z);
        assert!(ransac_plane(&[], &p, &mut rng, &mut s).is_none());
        assert!(
            ransac_plane(
                &[pt(0.0, 0.0, 0.0), pt(1.0, 0.0, 0.0)],
                &p,
                &mut rng,
                &mut s
            )
            .is_none()
        );
        let line: Vec<_> = (0..100).map(|i| pt(i as f32 * 0.01, 0.0, 0.5)).collect();
        assert!(
            ransac_plane(&line, &p, &mut rng, &mut s).is_none(),
            "collinear"
        );
        let same = vec![pt(0.3, 0.3, 0.3); 50];
        assert!(
            ransac_plane(&same, &p, &mut rng, &mut s).is_none(),
            "one point repeated"
        );
        let mut nan = vec![pt(f32::NAN, 0.0, 0.0); 100];
        nan.extend([pt(0.0, 0.0, 0.0), pt(1.0, 0.0, 0.0)]);
        assert!(
            ransac_plane(&nan, &p, &mut rng, &mut s).is_none(),
            "two finite points"
        );
        let square = [
            pt(0.0, 0.0, 0.0),
            pt(1.0, 0.0, 0.0),
            pt(0.0, 1.0, 0.0),
            pt(1.0, 1.0, 0.0),
        ];
        let bad = [
            RansacParams {
                distance_m: 0.0,
                ..p.clone()
            },
            RansacParams {
                distance_m: f32::NAN,
                ..p.clone()
            },
            RansacParams {
                iterations: 0,
                ..p.clone()
            },
            RansacParams {
                min_inliers: 5,
                ..p.clone()
            },
            RansacParams {
                normal_constraint: Some(NormalConstraint::new(Vector3::zeros(), 10.0)),
                ..p.clone()
            },
            RansacParams {
                normal_constraint: Some(NormalConstraint::new(Vector3::x(), 10.0)),
                ..p.clone()
            },
        ];
        for params in &bad {
            assert!(
                ransac_plane(&square, params, &mut rng, &mut s).is_none(),
                "{params:?}"
            );
            assert!(s.inliers().is_empty());
        }
        let fit = ransac_plane(&square, &p, &mut rng, &mut s).unwrap();
        assert_eq!(fit.inlier_count, 4);
        assert_eq!(s.inliers(), &[0, 1, 2, 3]);
    }

    #[test]
    fn nan_points_are_skipped_and_the_result_is_deterministic() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut points = plane_points(
            Point3::new(0.0, 0.0, 1.0),
            Vector3::x(),
            Vector3::z(),
            (60, 60, 0.01),
            0.002,
            &mut rng,
        );
        for i in (0..points.len()).step_by(3) {
            points[i] = Point3::new(f32::NAN, f32::NAN, f32::NAN);
        }
        let run = |seed| {
            let mut s = RansacScratch::default();
            let fit = ransac_plane(
                &points,
                &RansacParams::default(),
                &mut ChaCha8Rng::seed_from_u64(seed),
                &mut s,
            )
            .unwrap();
            (fit, s.inliers().to_vec())
        };
        let (a, ia) = run(9);
        let (b, ib) = run(9);
        assert_eq!(a, b);
        assert_eq!(ia, ib);
        assert_eq!(a.inlier_count, 2400);
        assert!(ia.iter().all(|&i| i % 3 != 0), "no NaN point is an inlier");
        assert!(a.plane.angle_to(&Vector3::y()).to_degrees() < 0.5);
    }

    #[test]
    fn alive_points_of_a_grid_and_grid_indices_as_inliers() {
        use crate::voxel_grid::Aabb;
        use shared_types::PointXYZRGB;
        let mut raw = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                raw.push(PointXYZRGB::new(
                    0.105 + i as f32 * 0.01,
                    0.105 + j as f32 * 0.01,
                    0.305,
                    0,
                ));
            }
        }
        let mut grid = VoxelGrid::default();
        grid.build(
            &raw,
            Aabb {
                min: [0.0; 3],
                max: [1.0; 3],
            },
            0.01,
        )
        .unwrap();
        for i in 0..800 {
            grid.remove(i);
        }
        let mut s = RansacScratch::default();
        let fit = ransac_plane_alive(
            &grid,
            &RansacParams::default(),
            &mut ChaCha8Rng::seed_from_u64(2),
            &mut s,
        )
        .unwrap();
        assert_eq!(fit.inlier_count, 800);
        assert_eq!(s.inliers().first(), Some(&800));
        assert_eq!(s.inliers().last(), Some(&1599));
        assert!((fit.plane.signed_distance(&Point3::new(0.0, 0.0, 0.305))).abs() < 1e-5);
    }
}
