//! Thesis 1.2.5, step by step: the rotation point on the camera ray through the centroid,
//! found by the quality of eq. 1.1, and the rotation of every view about the axis through
//! it by its nominal angle.
//!
//! The idea (fig. 1.11): the distance from a circle's centre to its perimeter is the same
//! everywhere, so the right centre makes the distances of all points as alike as possible.
//! The views need not be rotated first: a rotation about an axis through a candidate point
//! keeps every point's distance to it, so the sorted distances of the superimposed, not yet
//! rotated views (fig. 1.10) are those of the registered object.
//!
//! 1. [`geometric_centroid`] of all points of all (low-resolution) views;
//! 2. [`initial_vector`] `v_init` from the camera to it, scaling `r = 1`;
//! 3. for ΔR scalings ([`scaling_values`]), the shifted centroid `camera + r · v_init`
//!    ([`shifted_centroid`]), the distances to every point sorted ascending
//!    ([`sorted_distances`], the thesis' `f_r`) and their quality `Q_r` ([`quality`],
//!    eq. 1.1);
//! 4. `r_opt = argmin Q`, `p_rot = camera + r_opt · v_init` ([`search_rotation_point`]);
//! 5. every view `k` rotated about the axis through `p_rot` by its nominal angle
//!    ([`thesis_poses`]; the thesis uses `k · 2π / n`).
//!
//! Where the thesis is weak:
//! * The search is one-dimensional: `p_rot` can only be found if the true rotation axis
//!   crosses the camera ray through the centroid. That holds when the visible surface is
//!   mirror-symmetric about the plane through the camera and the axis (a cylinder turned
//!   about its own axis, fig. 1.12's cup); an asymmetric object, or one gripped off its
//!   centre (the arm turns about the vertical through its TCP, not through the object),
//!   has its axis beside the ray, and the search returns at best the ray's point nearest
//!   to it.
//! * The axis is taken as exactly vertical through `p_rot`; a tilted grasp is not modelled.
//! * The nominal angle is used as the true one; the gripper's turn differs from it by
//!   degrees, which no choice of `p_rot` can correct (a 5° error moves a point 4 cm from the
//!   axis by 3.5 mm). The refinement ([`crate::refine`]) is what fixes both.
//! * `Q` is a sum of third differences of a sorted, noisy sequence, so its minimum is
//!   shallow and noisy: on 8 simulated Kinect views of a plain 8 cm can (the case the
//!   method was designed for) `Q` falls from 0.20 m far from the axis to 0.076 near it but
//!   varies by only a few per cent within ±6 mm of the axis; `p_rot` lands 3.4 mm (5 mm
//!   low-resolution voxels) or 2.2 mm (full resolution) from the axis, where the centroid
//!   itself is 21 mm off.

use nalgebra::{Isometry3, Point3, Unit, Vector3};

use crate::geometry::{plane_basis, rotation_about, to_f64};
use crate::{RegistrationError, ThesisConfig};

/// The geometric centroid of all points of all views together (thesis: "a geometrical
/// centroid using all current point in the PCs"), `None` without points.
pub fn geometric_centroid<'a>(
    views: impl IntoIterator<Item = &'a [Point3<f32>]>,
) -> Option<Point3<f64>> {
    let mut sum = Vector3::zeros();
    let mut n = 0usize;
    for view in views {
        for p in view {
            sum += to_f64(p).coords;
            n += 1;
        }
    }
    (n > 0).then(|| Point3::from(sum / n as f64))
}

/// `v_init`: the vector from the camera (initial point) to the centroid (terminal point);
/// its length is the scaling `r = 1`.
pub fn initial_vector(camera: &Point3<f64>, centroid: &Point3<f64>) -> Vector3<f64> {
    centroid - camera
}

/// The centroid shifted along the camera ray: `camera + r · v_init` (thesis: "a
/// modification in the scaling value r leads to a new vector length and therefore to a new
/// centroid position").
pub fn shifted_centroid(camera: &Point3<f64>, v_init: &Vector3<f64>, r: f64) -> Point3<f64> {
    camera + v_init * r
}

/// The ΔR scalings tried: `iterations` values evenly spaced over `[1 − half_span,
/// 1 + half_span]`, both ends included (an odd count includes `r = 1`).
pub fn scaling_values(iterations: usize, half_span: f64) -> Vec<f64> {
    match iterations {
        0 => Vec::new(),
        1 => vec![1.0],
        n => (0..n)
            .map(|i| 1.0 - half_span + 2.0 * half_span * i as f64 / (n - 1) as f64)
            .collect(),
    }
}

/// The thesis' `f_r`: the distances (m) from `centre` to every point, sorted ascending.
pub fn sorted_distances(points: &[Point3<f32>], centre: &Point3<f64>) -> Vec<f64> {
    let (cx, cy, cz) = (centre.x, centre.y, centre.z);
    let mut d: Vec<f64> = points
        .iter()
        .map(|p| {
            let (x, y, z) = (
                f64::from(p.x) - cx,
                f64::from(p.y) - cy,
                f64::from(p.z) - cz,
            );
            (x * x + y * y + z * z).sqrt()
        })
        .collect();
    d.sort_unstable_by(f64::total_cmp);
    d
}

/// The discrete second derivative of `f` over its index (unit spacing: `f` is a function of
/// the point's rank `j`): `f''(j) = f(j+1) − 2 f(j) + f(j−1)` for `j = 1 … N−2`, returned
/// with `out[j − 1] = f''(j)`. Empty for fewer than 3 values.
pub fn second_derivative(f: &[f64]) -> Vec<f64> {
    f.windows(3).map(|w| w[2] - 2.0 * w[1] + w[0]).collect()
}

/// Eq. 1.1, `Q_r = Σ_j |f_r''(j−1) − f_r''(j)|`: how much the curvature of the sorted
/// distances changes, summed over the points (m; lower is better).
///
/// Reading: the thesis sums "for j = 1 … i" without defining `i` or the derivative. Here
/// `f''` is the central second difference of [`second_derivative`] (defined for ranks
/// `1 … N−2` of the `N` sorted distances), and the sum runs over every `j` at which both
/// `f''(j−1)` and `f''(j)` exist, `j = 2 … N−2`: `Q` is the total variation of `f''`. `Q`
/// is 0 for fewer than 4 points.
pub fn quality(f: &[f64]) -> f64 {
    second_derivative(f)
        .windows(2)
        .map(|w| (w[0] - w[1]).abs())
        .sum()
}

/// What the search found, with everything fig. 1.13–1.14 plot.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisSearch {
    /// Centroid of all (low-resolution) points (m).
    pub centroid: Point3<f64>,
    /// Camera → centroid.
    pub v_init: Vector3<f64>,
    /// Largest extent of the points across the axis (m): the scale of the r range.
    pub object_size_m: f64,
    /// The scalings tried, ascending.
    pub r: Vec<f64>,
    /// `Q_r` for each.
    pub q: Vec<f64>,
    /// Index of the smallest `Q` (the first, on ties).
    pub best: usize,
    /// `r_opt`.
    pub r_opt: f64,
    /// `p_rot = camera + r_opt · v_init`: the point the rotation axis passes through.
    pub p_rot: Point3<f64>,
    /// Points the score was computed on.
    pub points: usize,
}

/// The largest extent (m) of `points` across `axis`: the bounding box in the plane
/// perpendicular to it.
fn extent_across(points: &[Point3<f32>], axis: &Unit<Vector3<f64>>) -> f64 {
    let (e1, e2) = plane_basis(axis);
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        let c = to_f64(p).coords;
        for (k, e) in [e1, e2].iter().enumerate() {
            let v = c.dot(e);
            lo[k] = lo[k].min(v);
            hi[k] = hi[k].max(v);
        }
    }
    (hi[0] - lo[0]).max(hi[1] - lo[1]).max(0.0)
}

/// Steps 1–4: `p_rot` from the superimposed (low-resolution) views seen from `camera`.
///
/// `points` are all views' points together. Fails when there are fewer than 4 points or
/// the camera sits on the centroid (no ray).
pub fn search_rotation_point(
    points: &[Point3<f32>],
    camera: &Point3<f64>,
    axis: &Unit<Vector3<f64>>,
    config: &ThesisConfig,
) -> Result<AxisSearch, RegistrationError> {
    if points.len() < 4 {
        return Err(RegistrationError::Degenerate(format!(
            "the thesis' search needs at least 4 points, the views have {}",
            points.len()
        )));
    }
    let centroid = geometric_centroid([points]).expect("points are not empty");
    let v_init = initial_vector(camera, &centroid);
    let length = v_init.norm();
    let object_size_m = extent_across(points, axis);
    if length.is_nan() || length <= 1e-6 {
        return Err(RegistrationError::Degenerate(format!(
            "the camera ({:.4}, {:.4}, {:.4}) is at the centroid of the views: no camera ray \
             to search along (is the camera position given in the views' frame?)",
            camera.x, camera.y, camera.z
        )));
    }
    // The centroid moves by ± span · size along the ray; never behind the camera.
    let half_span = (config.span_object_sizes * object_size_m / length).min(0.99);
    let r = scaling_values(config.iterations, half_span);
    let q: Vec<f64> = r
        .iter()
        .map(|&r| {
            quality(&sorted_distances(
                points,
                &shifted_centroid(camera, &v_init, r),
            ))
        })
        .collect();
    let best = q
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i);
    let r_opt = r[best];
    Ok(AxisSearch {
        centroid,
        v_init,
        object_size_m,
        p_rot: shifted_centroid(camera, &v_init, r_opt),
        r,
        q,
        best,
        r_opt,
        points: points.len(),
    })
}

/// Step 5 as poses: view `k` was taken with the object turned by `angles_rad[k]` about the
/// axis through `p_rot`, so turning it back by `−angles_rad[k]` maps it into the first
/// view's frame (the thesis rotates every view `k` by `k · α`; the sign depends on which
/// way the turntable ran, here fixed by the right-handed nominal angle).
pub fn thesis_poses(
    p_rot: &Point3<f64>,
    axis: &Unit<Vector3<f64>>,
    angles_rad: &[f64],
) -> Vec<Isometry3<f64>> {
    angles_rad
        .iter()
        .map(|&a| rotation_about(p_rot, axis, -a))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_differences_and_quality_of_known_sequences() {
        // A straight line has no curvature, a parabola a constant one: Q = 0 for both.
        let line: Vec<f64> = (0..10).map(|j| 0.5 + 0.01 * j as f64).collect();
        assert!(second_derivative(&line).iter().all(|v| v.abs() < 1e-12));
        assert!(quality(&line) < 1e-12);
        let parabola: Vec<f64> = (0..10).map(|j| (j * j) as f64).collect();
        assert!(
            second_derivative(&parabola)
                .iter()
                .all(|v| (v - 2.0).abs() < 1e-12)
        );
        assert!(quality(&parabola) < 1e-12);
        // One kink: f'' = [0, 1, 0] → |0 − 1| + |1 − 0| = 2.
        assert_eq!(
            second_derivative(&[0.0, 0.0, 0.0, 1.0, 2.0]),
            vec![0.0, 1.0, 0.0]
        );
        assert!((quality(&[0.0, 0.0, 0.0, 1.0, 2.0]) - 2.0).abs() < 1e-12);
        assert_eq!(quality(&[1.0, 2.0, 3.0]), 0.0);
    }

    #[test]
    fn scalings_are_symmetric_about_one() {
        let r = scaling_values(101, 0.1);
        assert_eq!(r.len(), 101);
        assert!((r[0] - 0.9).abs() < 1e-12 && (r[100] - 1.1).abs() < 1e-12);
        assert!((r[50] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_full_ring_is_centred() {
        // Points on a circle of 5 cm about (1, 0, 0.5), seen from the origin: the centroid
        // is the centre, and the search keeps it there.
        let pts: Vec<Point3<f32>> = (0..360)
            .map(|i| {
                let a = (i as f32).to_radians();
                Point3::new(1.0 + 0.05 * a.cos(), 0.05 * a.sin(), 0.5)
            })
            .collect();
        let s = search_rotation_point(
            &pts,
            &Point3::origin(),
            &Vector3::z_axis(),
            &ThesisConfig {
                iterations: 101,
                ..ThesisConfig::default()
            },
        )
        .unwrap();
        assert!((s.object_size_m - 0.1).abs() < 1e-3);
        assert!(
            (s.p_rot - Point3::new(1.0, 0.0, 0.5)).norm() < 1e-3,
            "{:?}",
            s.p_rot
        );
    }

    #[test]
    fn the_camera_on_the_centroid_is_refused() {
        let pts = [Point3::new(0.1f32, 0.0, 0.0), Point3::new(-0.1, 0.0, 0.0)].repeat(2);
        let e = search_rotation_point(
            &pts,
            &Point3::origin(),
            &Vector3::z_axis(),
            &ThesisConfig::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("no camera ray"), "{e}");
    }
}
