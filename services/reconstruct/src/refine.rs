//! The refinement beyond the thesis: point-to-plane ICP in two stages.
//!
//! 1. **The thesis' model, fitted** ([`fit_axis`]): every view turned about one axis, but
//!    the axis' position (2 unknowns across the axis, starting at `p_rot`) and every view's
//!    angle (n − 1 unknowns, starting at the nominal ones) are estimated together from all
//!    views at once: each view's points are matched against the views whose nominal angle
//!    is within [`RefineConfig::pair_max_angle_deg`] of its own (those that overlap it),
//!    both ends of a pair moving with their unknowns. This is the constrained stage
//!    ("rotation angle + axis position"): the arm turns the object about the vertical
//!    through its TCP, so the true motion has exactly these unknowns, and a view that alone
//!    cannot fix a direction (a box seen on its top and one side slides along their edge;
//!    a can turns about itself) takes it from the shared axis.
//! 2. **Per view, against the growing model** ([`register_view`]): view 1 against view 0,
//!    view 2 against views 0–1 as registered, …, the k-d tree rebuilt after each view; first
//!    constrained to a turn about the axis and a shift across it (3 unknowns: a re-grasp
//!    that moved the axis between turns), then 6-DoF (a tilted grasp, an axis not exactly
//!    vertical), whose result is discarded when it tilts the view by more than
//!    [`RefineConfig::max_tilt_deg`] or does not lower the RMS residual by
//!    [`RefineConfig::full_min_gain`]. The view's new pose is then refereed against all
//!    the other views: it replaces the stage-1 pose only if it lowers the view's RMS
//!    residual against them by [`RefineConfig::view_min_gain`] without losing inliers.
//!    When the object did turn about one axis (the simulator, a grasp held through all
//!    turns) stage 1 already has the answer and stage 2 is refused, as it should be: against
//!    a partial model a view slides along what it alone cannot fix (measured on the
//!    simulated views of the tests: stage 2 alone, from the thesis' poses, is 1.0–5.4° and
//!    up to 16 mm off where stage 1 stays within 1° and 0.7 mm).
//!
//! Common to both:
//! * **Point-to-plane**, linearised (a turn `ω` about a pivot `c`, `δp = ω × (p − c) + t`),
//!   the unknowns scaled to lengths (turns × the points' RMS distance from the pivot) and
//!   the normal equations solved on their eigenvectors: directions whose eigenvalue is below
//!   [`RefineConfig::degeneracy_ratio`] of the largest are not moved (degeneracy-aware
//!   ICP), so what the surface does not constrain keeps its previous estimate instead of
//!   following noise.
//! * **Robust.** Pairs farther apart than the correspondence distance are dropped; the
//!   distance starts at [`RefineConfig::max_correspondence_m`] and shrinks by
//!   [`RefineConfig::shrink`] per iteration down to [`RefineConfig::min_correspondence_m`];
//!   pairs whose normals disagree by more than [`RefineConfig::max_normal_angle_deg`] are
//!   dropped (the front and the back of a thin wall); the rest are weighted by their
//!   incidence (below) and Huber-weighted with a threshold of [`RefineConfig::huber_k`]
//!   robust standard deviations (1.4826 × median |residual|, floored at
//!   [`RefineConfig::sigma_floor_m`]).
//! * **Converged** when, at the smallest distance, an update turns and shifts by less than
//!   [`RefineConfig::converge_rotation_rad`] and [`RefineConfig::converge_translation_m`].
//! * **Sampling.** ICP works on a [`RefineConfig::leaf_m`] voxel grid of each view; at most
//!   [`RefineConfig::max_source_points`] of them (evenly strided) are matched per view,
//!   all serve as targets.
//!
//! [`estimate_normals`]: PCA normals of the [`RefineConfig::normal_neighbours`] nearest
//! points, oriented towards the camera; each point moved onto its neighbourhood's plane
//! ([`RefineConfig::smooth`]: the Kinect's disparity steps are fixed to the camera and
//! otherwise pull every view towards the same pose — on the simulated views of the tests
//! it roughly halved the worst angle error); points seen at more than [`RefineConfig::max_incidence_deg`]
//! dropped and the others weighted by `cos^p` of their incidence
//! ([`RefineConfig::incidence_power`]).

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::RefineConfig;
use crate::geometry::{plane_basis, rotation_about, tilt_angle, to_f64, wrap_angle};
use crate::kdtree::KdTree;

/// Points with normals.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Surface {
    pub points: Vec<Point3<f32>>,
    /// Unit normals, one per point.
    pub normals: Vec<Vector3<f32>>,
    /// Weight of each point in the fits (its incidence weight, see [`estimate_normals`]).
    pub weights: Vec<f32>,
}

impl Surface {
    /// At most `max` points, evenly strided through the surface (all if `max` is 0 or not
    /// smaller than the length).
    pub fn subsample(&self, max: usize) -> Surface {
        let n = self.len();
        if max == 0 || max >= n {
            return self.clone();
        }
        let mut out = Surface::default();
        for i in 0..max {
            let j = i * n / max;
            out.points.push(self.points[j]);
            out.normals.push(self.normals[j]);
            out.weights.push(self.weights[j]);
        }
        out
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The surface moved by `pose`.
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Surface {
        let pose = pose.cast::<f32>();
        Surface {
            points: self.points.iter().map(|p| pose * p).collect(),
            normals: self.normals.iter().map(|n| pose.rotation * n).collect(),
            weights: self.weights.clone(),
        }
    }

    fn extend(&mut self, other: &Surface) {
        self.points.extend_from_slice(&other.points);
        self.normals.extend_from_slice(&other.normals);
        self.weights.extend_from_slice(&other.weights);
    }
}

/// The eigenvector of the smallest eigenvalue of a symmetric 3×3 matrix (upper triangle
/// given), `None` when the two smallest are both ~0 (the points lie on a line) or the
/// matrix is not finite. Closed form (Smith 1961): plain arithmetic, fast in debug builds.
fn plane_normal(c: &[[f64; 3]; 3]) -> Option<[f64; 3]> {
    let (a00, a01, a02, a11, a12, a22) = (c[0][0], c[0][1], c[0][2], c[1][1], c[1][2], c[2][2]);
    let trace = a00 + a11 + a22;
    if !trace.is_finite() || trace <= 0.0 {
        return None;
    }
    let q = trace / 3.0;
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let p2 = (a00 - q).powi(2) + (a11 - q).powi(2) + (a22 - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p.is_nan() || p <= 1e-15 * trace {
        // A multiple of the identity: no preferred direction.
        return None;
    }
    let b = |x: f64| x / p;
    let (b00, b11, b22) = (b(a00 - q), b(a11 - q), b(a22 - q));
    let (b01, b02, b12) = (b(a01), b(a02), b(a12));
    let det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
        + b02 * (b01 * b12 - b11 * b02);
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let middle = trace - largest - smallest;
    // A line of points (second eigenvalue ~ 0) has no plane. The trigonometric form is
    // accurate to ~1e-8 of the trace near repeated eigenvalues, hence the margin.
    if middle.is_nan() || middle <= 1e-6 * trace {
        return None;
    }
    let rows = [
        [a00 - smallest, a01, a02],
        [a01, a11 - smallest, a12],
        [a02, a12, a22 - smallest],
    ];
    let mut best = [0.0; 3];
    let mut best_norm = 0.0;
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let v = cross(rows[i], rows[j]);
        let norm = dot(v, v);
        if norm > best_norm {
            best = v;
            best_norm = norm;
        }
    }
    if best_norm <= 0.0 {
        return None;
    }
    let len = best_norm.sqrt();
    Some(best.map(|v| v / len))
}

/// PCA normals of `points` from their `k` nearest neighbours, oriented towards `viewpoint`,
/// with each point moved onto its neighbourhood's plane when `smooth` (a first-order moving
/// least squares step: the Kinect's disparity steps, the thesis' "stairway effect" of
/// fig. 1.6, are fixed to the camera and would otherwise pull the views towards the same
/// pose), and incidence weights `cos^incidence_power θ` (θ between the normal and the ray to the
/// viewpoint: a depth camera's error along the normal grows towards grazing views). Points
/// whose neighbourhood is degenerate (fewer than 3 distinct neighbours, a line) or seen at
/// more than `max_incidence_deg` are left out.
pub fn estimate_normals(
    points: &[Point3<f32>],
    k: usize,
    viewpoint: &Point3<f64>,
    max_incidence_deg: f64,
    incidence_power: f64,
    smooth: bool,
) -> Surface {
    let cos_max = max_incidence_deg.to_radians().cos();
    let mut out = Surface::default();
    let Some(tree) = KdTree::new(points) else {
        return out;
    };
    let mut found = Vec::with_capacity(k);
    for p in points {
        tree.nearest_k(&[p.x, p.y, p.z], k, &mut found);
        if found.len() < 3 {
            continue;
        }
        let mut mean = [0.0f64; 3];
        for &(i, _) in &found {
            let q = f64s(&points[i]);
            for k in 0..3 {
                mean[k] += q[k];
            }
        }
        let mean = mean.map(|v| v / found.len() as f64);
        let mut cov = [[0.0f64; 3]; 3];
        for &(i, _) in &found {
            let d = sub(f64s(&points[i]), mean);
            for a in 0..3 {
                for b in a..3 {
                    cov[a][b] += d[a] * d[b];
                }
            }
        }
        let Some(n) = plane_normal(&cov) else {
            continue;
        };
        let mut n = Vector3::from(n);
        if n.dot(&(viewpoint - to_f64(p))) < 0.0 {
            n = -n;
        }
        let mean = Vector3::from(mean);
        let n = n.normalize();
        let ray = viewpoint - to_f64(p);
        let cos = n.dot(&ray) / ray.norm();
        if cos.is_nan() || cos < cos_max {
            continue;
        }
        if smooth {
            let d = to_f64(p).coords - mean;
            out.points.push(Point3::from(
                (to_f64(p).coords - n * d.dot(&n)).cast::<f32>(),
            ));
        } else {
            out.points.push(*p);
        }
        out.normals.push(n.cast::<f32>());
        out.weights.push(cos.powf(incidence_power) as f32);
    }
    out
}

/// A rigid motion as plain arrays: cheap to apply in the inner loops.
#[derive(Debug, Clone, Copy)]
struct Rigid {
    r: [[f64; 3]; 3],
    t: [f64; 3],
}

impl Rigid {
    fn new(pose: &Isometry3<f64>) -> Self {
        let m = pose.rotation.to_rotation_matrix();
        let m = m.matrix();
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = m[(i, j)];
            }
        }
        let t = pose.translation.vector;
        Self {
            r,
            t: [t.x, t.y, t.z],
        }
    }

    fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.r;
        [
            r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
            r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
            r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
        ]
    }

    fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let v = self.rotate(p);
        [v[0] + self.t[0], v[1] + self.t[1], v[2] + self.t[2]]
    }
}

fn f64s(p: &Point3<f32>) -> [f64; 3] {
    [f64::from(p.x), f64::from(p.y), f64::from(p.z)]
}

fn f64v(v: &Vector3<f32>) -> [f64; 3] {
    [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// A target surface with its k-d tree.
pub struct Model {
    surface: Surface,
    tree: Option<KdTree>,
}

impl Model {
    pub fn new(surface: Surface) -> Self {
        let tree = KdTree::new(&surface.points);
        Self { surface, tree }
    }

    pub fn surface(&self) -> &Surface {
        &self.surface
    }

    /// Adds `more` and rebuilds the tree.
    pub fn extend(&mut self, more: &Surface) {
        self.surface.extend(more);
        self.tree = KdTree::new(&self.surface.points);
    }

    /// The model point nearest to `p` (model frame) within `max_d2` (squared), with its
    /// position and normal.
    fn nearest(&self, p: [f64; 3], max_d2: f32) -> Option<([f64; 3], [f64; 3], f64)> {
        let tree = self.tree.as_ref()?;
        let (j, _) = tree.nearest_within(&[p[0] as f32, p[1] as f32, p[2] as f32], max_d2)?;
        Some((
            f64s(&self.surface.points[j]),
            f64v(&self.surface.normals[j]),
            f64::from(self.surface.weights[j]),
        ))
    }
}

/// Dense normal equations `H x = −g` of a small problem, filled from sparse rows.
struct Normal {
    n: usize,
    h: Vec<f64>,
    g: Vec<f64>,
}

impl Normal {
    fn new(n: usize) -> Self {
        Self {
            n,
            h: vec![0.0; n * n],
            g: vec![0.0; n],
        }
    }

    /// Adds `w · (J x + r)²` for the row with entries `vals` at `idx`.
    fn add(&mut self, idx: &[usize], vals: &[f64], w: f64, r: f64) {
        for (a, &ia) in idx.iter().enumerate() {
            self.g[ia] += w * r * vals[a];
            for (b, &ib) in idx.iter().enumerate() {
                self.h[ia * self.n + ib] += w * vals[a] * vals[b];
            }
        }
    }

    /// The diagonal of the pseudo-inverse of `H`, unknowns scaled as in
    /// [`solve`](Self::solve) to choose the directions (eigen-directions below `ratio` of the
    /// largest eigenvalue count as unconstrained: their share is infinite).
    fn inverse_diagonal(&self, scale: &[f64], ratio: f64) -> Option<Vec<f64>> {
        let n = self.n;
        let h = nalgebra::DMatrix::from_fn(n, n, |i, j| self.h[i * n + j] / (scale[i] * scale[j]));
        let eig = h.symmetric_eigen();
        let max = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !max.is_finite() || max <= 0.0 {
            return None;
        }
        let mut d = vec![0.0; n];
        for i in 0..n {
            let l = eig.eigenvalues[i];
            let v = eig.eigenvectors.column(i);
            for (j, dj) in d.iter_mut().enumerate() {
                if l > ratio * max {
                    *dj += v[j] * v[j] / l;
                } else if v[j].abs() > 1e-3 {
                    *dj = f64::INFINITY;
                }
            }
        }
        for (dj, s) in d.iter_mut().zip(scale) {
            *dj /= s * s;
        }
        Some(d)
    }

    /// Solves with unknown `i` scaled by `scale[i]` (turns by a length, so all unknowns are
    /// lengths), leaving out eigen-directions below `ratio` of the largest eigenvalue.
    fn solve(&self, scale: &[f64], ratio: f64) -> Option<Vec<f64>> {
        let n = self.n;
        let h = nalgebra::DMatrix::from_fn(n, n, |i, j| self.h[i * n + j] / (scale[i] * scale[j]));
        let g = nalgebra::DVector::from_fn(n, |i, _| self.g[i] / scale[i]);
        let eig = h.symmetric_eigen();
        let max = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !max.is_finite() || max <= 0.0 {
            return None;
        }
        let mut y = nalgebra::DVector::<f64>::zeros(n);
        for i in 0..n {
            let l = eig.eigenvalues[i];
            if l > ratio * max {
                let v = eig.eigenvectors.column(i);
                y -= v * (v.dot(&g) / l);
            }
        }
        let x: Vec<f64> = (0..n).map(|i| y[i] / scale[i]).collect();
        x.iter().all(|v| v.is_finite()).then_some(x)
    }
}

/// The Huber threshold of residuals `r`: `huber_k` robust standard deviations.
fn huber_threshold(r: &mut [f64], config: &RefineConfig) -> f64 {
    let mid = r.len() / 2;
    let median = *r.select_nth_unstable_by(mid, f64::total_cmp).1;
    config.huber_k * (1.4826 * median).max(config.sigma_floor_m)
}

fn huber_weight(r: f64, threshold: f64) -> f64 {
    if r.abs() <= threshold {
        1.0
    } else {
        threshold / r.abs()
    }
}

/// The correspondence distance of iteration `it` (from 0).
fn distance_at(it: usize, config: &RefineConfig) -> f64 {
    (config.max_correspondence_m * config.shrink.powi(it.min(1000) as i32))
        .max(config.min_correspondence_m)
}

struct Pair {
    p: [f64; 3],
    n: [f64; 3],
    r: f64,
    /// Incidence weights of both ends.
    w: f64,
}

/// The pairs of `source` moved by `pose` with `model` within `max_dist`, normals within
/// `cos_max`.
fn pairs(
    source: &Surface,
    model: &Model,
    pose: &Rigid,
    max_dist: f64,
    cos_max: f64,
    out: &mut Vec<Pair>,
) {
    out.clear();
    let max_d2 = (max_dist * max_dist) as f32;
    for ((s, ns), ws) in source
        .points
        .iter()
        .zip(&source.normals)
        .zip(&source.weights)
    {
        let p = pose.apply(f64s(s));
        let Some((q, n, wq)) = model.nearest(p, max_d2) else {
            continue;
        };
        if dot(pose.rotate(f64v(ns)), n) < cos_max {
            continue;
        }
        out.push(Pair {
            p,
            n,
            r: dot(sub(p, q), n),
            w: f64::from(*ws) * wq,
        });
    }
}

fn rms(r: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for v in r {
        s += v * v;
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

/// The quality of `pose`: RMS point-to-plane residual and inlier fraction of `source`
/// against `model` at correspondence distance `dist` (normal check as in ICP).
pub fn evaluate(
    source: &Surface,
    model: &Model,
    pose: &Isometry3<f64>,
    dist: f64,
    config: &RefineConfig,
) -> (f64, f64) {
    let mut found = Vec::new();
    let cos_max = config.max_normal_angle_deg.to_radians().cos();
    pairs(source, model, &Rigid::new(pose), dist, cos_max, &mut found);
    let fraction = if source.is_empty() {
        0.0
    } else {
        found.len() as f64 / source.len() as f64
    };
    (rms(found.iter().map(|p| p.r)), fraction)
}

/// Which motions a per-view stage may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dof {
    /// A turn about the axis and a shift across it (3 unknowns).
    AboutAxis,
    /// Any rigid motion (6 unknowns).
    Full,
}

/// What one per-view ICP stage did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpResult {
    /// Source frame → target frame.
    pub pose: Isometry3<f64>,
    pub iterations: usize,
    pub converged: bool,
    /// RMS point-to-plane residual (m) of the pairs within the smallest correspondence
    /// distance, at `pose`.
    pub rms_m: f64,
    /// Fraction of the source points with such a pair.
    pub inlier_fraction: f64,
}

/// One per-view ICP stage of `source` against `model` from `init`, at most `iterations`
/// iterations.
pub fn icp(
    source: &Surface,
    model: &Model,
    init: Isometry3<f64>,
    dof: Dof,
    iterations: usize,
    axis: &Unit<Vector3<f64>>,
    config: &RefineConfig,
) -> IcpResult {
    let cos_max = config.max_normal_angle_deg.to_radians().cos();
    let (e1, e2) = plane_basis(axis);
    let (u, e1, e2) = (arr(&axis.into_inner()), arr(&e1), arr(&e2));
    let mut pose = init;
    let mut found = Vec::with_capacity(source.len());
    let mut abs_r = Vec::with_capacity(source.len());
    let mut converged = false;
    let mut done = 0;
    for it in 0..iterations {
        done = it + 1;
        let dist = distance_at(it, config);
        pairs(source, model, &Rigid::new(&pose), dist, cos_max, &mut found);
        if found.len() < 6 {
            break;
        }
        abs_r.clear();
        abs_r.extend(found.iter().map(|p| p.r.abs()));
        let huber = huber_threshold(&mut abs_r, config);
        let mut c = [0.0; 3];
        for p in &found {
            for (ck, pk) in c.iter_mut().zip(p.p) {
                *ck += pk;
            }
        }
        c = c.map(|v| v / found.len() as f64);
        let lever = rms(found.iter().map(|p| dot(sub(p.p, c), sub(p.p, c)).sqrt())).max(1e-3);
        let (mut normal, scale) = match dof {
            Dof::Full => (Normal::new(6), vec![lever, lever, lever, 1.0, 1.0, 1.0]),
            Dof::AboutAxis => (Normal::new(3), vec![lever, 1.0, 1.0]),
        };
        for p in &found {
            let w = p.w * huber_weight(p.r, huber);
            let m = cross(sub(p.p, c), p.n);
            match dof {
                Dof::Full => normal.add(
                    &[0, 1, 2, 3, 4, 5],
                    &[m[0], m[1], m[2], p.n[0], p.n[1], p.n[2]],
                    w,
                    p.r,
                ),
                Dof::AboutAxis => {
                    normal.add(&[0, 1, 2], &[dot(m, u), dot(p.n, e1), dot(p.n, e2)], w, p.r)
                }
            }
        }
        let Some(x) = normal.solve(&scale, config.degeneracy_ratio) else {
            break;
        };
        let (omega, t) = match dof {
            Dof::Full => (
                Vector3::new(x[0], x[1], x[2]),
                Vector3::new(x[3], x[4], x[5]),
            ),
            Dof::AboutAxis => (
                Vector3::from(u) * x[0],
                Vector3::from(e1) * x[1] + Vector3::from(e2) * x[2],
            ),
        };
        let rotation = UnitQuaternion::from_scaled_axis(omega);
        let c = Vector3::from(c);
        // x ↦ c + R (x − c) + t
        let delta = Isometry3::from_parts(Translation3::from(c + t - rotation * c), rotation);
        pose = delta * pose;
        if dist <= config.min_correspondence_m
            && omega.norm() < config.converge_rotation_rad
            && t.norm() < config.converge_translation_m
        {
            converged = true;
            break;
        }
    }
    let (rms_m, inlier_fraction) =
        evaluate(source, model, &pose, config.min_correspondence_m, config);
    IcpResult {
        pose,
        iterations: done,
        converged,
        rms_m,
        inlier_fraction,
    }
}

/// What the joint axis fit found.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisFit {
    /// A point of the fitted axis (`p_rot` moved across the axis).
    pub point: Point3<f64>,
    /// Every view's turn relative to view 0 (rad; view 0: 0).
    pub angles_rad: Vec<f64>,
    /// How well each turn is constrained: its formal standard error (rad) from the final
    /// normal equations (view 0: 0; infinite where the surfaces do not constrain it).
    /// Neighbouring points' errors are correlated, so the true error is several times
    /// larger; compare views with it, and distrust a turn whose σ is large.
    pub angle_sigma_rad: Vec<f64>,
    pub iterations: usize,
    pub converged: bool,
    /// RMS point-to-plane residual (m) over all pairs within the smallest correspondence
    /// distance.
    pub rms_m: f64,
    /// Ordered view pairs matched (k against j and j against k count twice).
    pub view_pairs: usize,
}

impl AxisFit {
    /// The pose of view `k` (view → view 0).
    pub fn pose(&self, k: usize, axis: &Unit<Vector3<f64>>) -> Isometry3<f64> {
        rotation_about(&self.point, axis, -self.angles_rad[k])
    }
}

/// The views each view is matched against: nominal angles within `max_deg`, at least the
/// nearest one.
fn partners(angles: &[f64], max_deg: f64) -> Vec<Vec<usize>> {
    let n = angles.len();
    (0..n)
        .map(|k| {
            let gap = |j: usize| wrap_angle(angles[j] - angles[k]).abs();
            let mut near: Vec<usize> = (0..n)
                .filter(|&j| j != k && gap(j) <= max_deg.to_radians())
                .collect();
            if near.is_empty()
                && let Some(j) = (0..n)
                    .filter(|&j| j != k)
                    .min_by(|&a, &b| gap(a).total_cmp(&gap(b)))
            {
                near.push(j);
            }
            near
        })
        .collect()
}

/// One residual of the axis fit: a sparse Jacobian row (at most 4 unknowns) and the
/// point-to-plane residual.
struct Row {
    idx: [usize; 4],
    vals: [f64; 4],
    len: usize,
    r: f64,
    w: f64,
}

impl Row {
    fn push(&mut self, i: usize, v: f64) {
        self.idx[self.len] = i;
        self.vals[self.len] = v;
        self.len += 1;
    }
}

/// The fixed parts of the axis fit.
struct AxisProblem {
    /// Each view's source points (subsampled).
    sources: Vec<Surface>,
    models: Vec<Model>,
    partners: Vec<Vec<usize>>,
    axis: Unit<Vector3<f64>>,
    e1: [f64; 3],
    e2: [f64; 3],
    cos_max: f64,
}

impl AxisProblem {
    /// Unknown index of the axis shift along e1 (e2 follows); θ_k is unknown k − 1.
    fn shift_index(&self) -> usize {
        self.sources.len() - 1
    }

    /// Every pair of every view with its partners at `theta`, `point`, within `dist`.
    fn rows(&self, theta: &[f64], point: &Point3<f64>, dist: f64, rows: &mut Vec<Row>) {
        rows.clear();
        let n = self.sources.len();
        let max_d2 = (dist * dist) as f32;
        let poses: Vec<Isometry3<f64>> = (0..n)
            .map(|k| rotation_about(point, &self.axis, -theta[k]))
            .collect();
        let rigid: Vec<Rigid> = poses.iter().map(Rigid::new).collect();
        let inverse: Vec<Rigid> = poses.iter().map(|p| Rigid::new(&p.inverse())).collect();
        let (a, u) = (arr(&point.coords), arr(&self.axis.into_inner()));
        let ia = self.shift_index();
        for k in 0..n {
            for &j in &self.partners[k] {
                // (R_j − R_k) e: how a shift of the axis moves the pair apart.
                let dr = |e: [f64; 3]| sub(rigid[j].rotate(e), rigid[k].rotate(e));
                let (d1, d2) = (dr(self.e1), dr(self.e2));
                let surface = &self.sources[k];
                for ((s, ns), ws) in surface
                    .points
                    .iter()
                    .zip(&surface.normals)
                    .zip(&surface.weights)
                {
                    let p = rigid[k].apply(f64s(s));
                    let Some((ql, nl, wq)) = self.models[j].nearest(inverse[j].apply(p), max_d2)
                    else {
                        continue;
                    };
                    let q = rigid[j].apply(ql);
                    let nrm = rigid[j].rotate(nl);
                    if dot(rigid[k].rotate(f64v(ns)), nrm) < self.cos_max {
                        continue;
                    }
                    let mut row = Row {
                        idx: [0; 4],
                        vals: [0.0; 4],
                        len: 0,
                        r: dot(sub(p, q), nrm),
                        w: f64::from(*ws) * wq,
                    };
                    // p = a + R(−θ_k)(s − a): ∂p/∂θ_k = −u × (p − a); q likewise with θ_j.
                    if k > 0 {
                        row.push(k - 1, -dot(cross(u, sub(p, a)), nrm));
                    }
                    if j > 0 {
                        row.push(j - 1, dot(cross(u, sub(q, a)), nrm));
                    }
                    row.push(ia, dot(nrm, d1));
                    row.push(ia + 1, dot(nrm, d2));
                    rows.push(row);
                }
            }
        }
    }
}

/// Stage 1: one axis (through `p_rot`, moved across the axis) and every view's turn about
/// it (from `angles`, relative to view 0), fitted to all views at once. `surfaces` are in
/// their own views' frames.
pub fn fit_axis(
    surfaces: &[Surface],
    p_rot: &Point3<f64>,
    angles: &[f64],
    axis: &Unit<Vector3<f64>>,
    config: &RefineConfig,
) -> AxisFit {
    let n = surfaces.len();
    let (e1v, e2v) = plane_basis(axis);
    let problem = AxisProblem {
        sources: surfaces
            .iter()
            .map(|s| s.subsample(config.max_source_points))
            .collect(),
        models: surfaces.iter().map(|s| Model::new(s.clone())).collect(),
        partners: partners(angles, config.pair_max_angle_deg),
        axis: *axis,
        e1: arr(&e1v),
        e2: arr(&e2v),
        cos_max: config.max_normal_angle_deg.to_radians().cos(),
    };
    let mut theta: Vec<f64> = angles.iter().map(|a| a - angles[0]).collect();
    let mut point = *p_rot;
    let unknowns = n + 1;
    let ia = problem.shift_index();
    // Turns scaled by the points' RMS distance from the axis.
    let u = arr(&axis.into_inner());
    let lever = rms(surfaces.iter().flat_map(|s| {
        s.points.iter().map(|p| {
            let d = sub(f64s(p), arr(&p_rot.coords));
            let along = dot(d, u);
            (dot(d, d) - along * along).max(0.0).sqrt()
        })
    }))
    .max(1e-3);
    let mut scale = vec![lever; unknowns];
    scale[ia] = 1.0;
    scale[ia + 1] = 1.0;
    let mut rows = Vec::new();
    let mut abs_r = Vec::new();
    let mut converged = false;
    let mut done = 0;
    for it in 0..config.axis_iterations {
        let dist = distance_at(it, config);
        problem.rows(&theta, &point, dist, &mut rows);
        if rows.len() < unknowns + 3 {
            break;
        }
        done = it + 1;
        abs_r.clear();
        abs_r.extend(rows.iter().map(|r| r.r.abs()));
        let huber = huber_threshold(&mut abs_r, config);
        let mut normal = Normal::new(unknowns);
        for r in &rows {
            normal.add(
                &r.idx[..r.len],
                &r.vals[..r.len],
                r.w * huber_weight(r.r, huber),
                r.r,
            );
        }
        let Some(x) = normal.solve(&scale, config.degeneracy_ratio) else {
            break;
        };
        for k in 1..n {
            theta[k] += x[k - 1];
        }
        let shift = e1v * x[ia] + e2v * x[ia + 1];
        point += shift;
        let turn = x[..n - 1].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if dist <= config.min_correspondence_m
            && turn < config.converge_rotation_rad
            && shift.norm() < config.converge_translation_m
        {
            converged = true;
            break;
        }
    }
    problem.rows(&theta, &point, config.min_correspondence_m, &mut rows);
    // Formal standard errors of the turns: σ² (Jᵀ W J)⁻¹ at the final pairs, σ² the
    // weighted residual variance. Pairs of neighbouring points are not independent, so this
    // is a measure of how well each turn is constrained rather than of its error.
    let mut normal = Normal::new(unknowns);
    let (mut sum_wr2, mut sum_w) = (0.0, 0.0);
    for r in &rows {
        normal.add(&r.idx[..r.len], &r.vals[..r.len], r.w, r.r);
        sum_wr2 += r.w * r.r * r.r;
        sum_w += r.w;
    }
    let variance = if rows.len() > unknowns && sum_w > 0.0 {
        sum_wr2 / sum_w * rows.len() as f64 / (rows.len() - unknowns) as f64
    } else {
        f64::NAN
    };
    let diagonal = normal.inverse_diagonal(&scale, config.degeneracy_ratio);
    let mut angle_sigma_rad = vec![0.0; n];
    for k in 1..n {
        angle_sigma_rad[k] = diagonal
            .as_ref()
            .map_or(f64::INFINITY, |d| (variance * d[k - 1]).sqrt());
    }
    AxisFit {
        point,
        angles_rad: theta,
        angle_sigma_rad,
        iterations: done,
        converged,
        rms_m: rms(rows.iter().map(|r| r.r)),
        view_pairs: problem.partners.iter().map(Vec::len).sum(),
    }
}

/// What the refinement's stage 2 did with one view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewRefinement {
    /// The constrained step against the growing model.
    pub constrained: IcpResult,
    /// The 6-DoF step, if it ran.
    pub full: Option<IcpResult>,
    /// Whether the 6-DoF result was taken over the constrained one.
    pub full_kept: bool,
    /// Too few inliers against the growing model: nothing was tried further.
    pub failed: bool,
    /// The view at its stage-1 pose against all the other views (RMS m, inlier fraction)…
    pub start_rms_m: f64,
    pub start_inlier_fraction: f64,
    /// … and at the stage-2 pose.
    pub rms_m: f64,
    pub inlier_fraction: f64,
    /// Whether the stage-2 pose replaced the stage-1 pose (it lowered the RMS against all
    /// other views by [`RefineConfig::view_min_gain`] without losing inliers).
    pub kept: bool,
}

/// Stage 2's two steps for one view against `model`: constrained, then 6-DoF. Returns the
/// candidate pose and the steps' results.
pub fn register_view(
    source: &Surface,
    model: &Model,
    init: Isometry3<f64>,
    axis: &Unit<Vector3<f64>>,
    config: &RefineConfig,
) -> (Isometry3<f64>, IcpResult, Option<IcpResult>, bool, bool) {
    let constrained = icp(
        source,
        model,
        init,
        Dof::AboutAxis,
        config.constrained_iterations,
        axis,
        config,
    );
    if constrained.inlier_fraction.is_nan()
        || constrained.inlier_fraction < config.min_inlier_fraction
    {
        return (init, constrained, None, false, true);
    }
    let mut pose = constrained.pose;
    let mut full_kept = false;
    let mut full = None;
    if config.full_iterations > 0 {
        let f = icp(
            source,
            model,
            constrained.pose,
            Dof::Full,
            config.full_iterations,
            axis,
            config,
        );
        let tilt = tilt_angle(&f.pose.rotation, axis).to_degrees();
        if tilt <= config.max_tilt_deg
            && f.inlier_fraction >= config.min_inlier_fraction
            && f.rms_m <= constrained.rms_m * (1.0 - config.full_min_gain)
        {
            pose = f.pose;
            full_kept = true;
        }
        full = Some(f);
    }
    (pose, constrained, full, full_kept, false)
}

/// The whole refinement of `surfaces` (each in its own view's frame) from the thesis'
/// `p_rot` and the nominal `angles` (relative to view 0): the axis fit, then every view
/// against the growing model. Returns the poses (view → view 0), the axis fit and, for
/// views 1…, what stage 2 did.
pub fn refine(
    surfaces: &[Surface],
    p_rot: &Point3<f64>,
    angles: &[f64],
    axis: &Unit<Vector3<f64>>,
    config: &RefineConfig,
) -> (Vec<Isometry3<f64>>, AxisFit, Vec<Option<ViewRefinement>>) {
    let n = surfaces.len();
    let fit = fit_axis(surfaces, p_rot, angles, axis, config);
    let starts: Vec<Isometry3<f64>> = (0..n).map(|k| fit.pose(k, axis)).collect();
    let (poses, reports) = refine_views(surfaces, starts, None, axis, config);
    (poses, fit, reports)
}

/// Stage 2 alone: every view against the growing model, from `poses` (view → view 0).
/// What [`refine`] does after the axis fit, and what a registration does from the arm's
/// motions (turns about a different vertical at every re-grasp, which no single axis
/// describes). With `steps` (view k → view k − 1, the arm's turn), view k starts from view
/// k − 1's registered pose and its step, so an error of one turn (the object slipped on
/// release) is not carried into the next. Returns the poses and, for views 1…, what was
/// done.
pub fn refine_views(
    surfaces: &[Surface],
    mut poses: Vec<Isometry3<f64>>,
    steps: Option<&[Isometry3<f64>]>,
    axis: &Unit<Vector3<f64>>,
    config: &RefineConfig,
) -> (Vec<Isometry3<f64>>, Vec<Option<ViewRefinement>>) {
    let n = surfaces.len();
    let mut reports = vec![None; n];
    if n < 2 || (config.constrained_iterations == 0 && config.full_iterations == 0) {
        return (poses, reports);
    }
    let moved: Vec<Surface> = surfaces
        .iter()
        .zip(&poses)
        .map(|(s, p)| s.transformed(p))
        .collect();
    let mut model = Model::new(moved[0].clone());
    let dist = config.min_correspondence_m;
    for k in 1..n {
        if let Some(step) = steps.and_then(|s| s.get(k)) {
            poses[k] = poses[k - 1] * step;
        }
        let source = surfaces[k].subsample(config.max_source_points);
        let (candidate, constrained, full, full_kept, failed) =
            register_view(&source, &model, poses[k], axis, config);
        // The referee: this view against all the others (earlier ones as kept).
        let mut others = Surface::default();
        for (i, s) in surfaces.iter().enumerate() {
            if i != k {
                others.extend(&s.transformed(&poses[i]));
            }
        }
        let others = Model::new(others);
        let (start_rms_m, start_inlier_fraction) =
            evaluate(&source, &others, &poses[k], dist, config);
        let (rms_m, inlier_fraction) = evaluate(&source, &others, &candidate, dist, config);
        let kept = !failed
            && rms_m <= start_rms_m * (1.0 - config.view_min_gain)
            && inlier_fraction >= start_inlier_fraction - 0.01;
        if kept {
            poses[k] = candidate;
        }
        reports[k] = Some(ViewRefinement {
            constrained,
            full,
            full_kept,
            failed,
            start_rms_m,
            start_inlier_fraction,
            rms_m,
            inlier_fraction,
            kept,
        });
        if k + 1 < n {
            model.extend(&surfaces[k].transformed(&poses[k]));
        }
    }
    (poses, reports)
}

/// Leave-one-out quality of `poses`: each view (at most
/// [`RefineConfig::max_source_points`] of its points) against all the others, at distance
/// `dist`: `(rms_m, inlier_fraction)` per view.
pub fn leave_one_out(
    surfaces: &[Surface],
    poses: &[Isometry3<f64>],
    dist: f64,
    config: &RefineConfig,
) -> Vec<(f64, f64)> {
    let moved: Vec<Surface> = surfaces
        .iter()
        .zip(poses)
        .map(|(s, p)| s.transformed(p))
        .collect();
    (0..moved.len())
        .map(|k| {
            let mut others = Surface::default();
            for (i, s) in moved.iter().enumerate() {
                if i != k {
                    others.extend(s);
                }
            }
            evaluate(
                &moved[k].subsample(config.max_source_points),
                &Model::new(others),
                &Isometry3::identity(),
                dist,
                config,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box's three visible faces (top, −x, −y side), 2 mm apart.
    fn corner() -> Vec<Point3<f32>> {
        let mut v = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let (a, b) = (i as f32 * 0.002, j as f32 * 0.002);
                v.push(Point3::new(0.7 + a, b, 0.6));
                v.push(Point3::new(0.7, b, 0.52 + a));
                v.push(Point3::new(0.7 + a, 0.0, 0.52 + b * 0.8));
            }
        }
        v
    }

    #[test]
    fn closed_form_normal_matches_the_eigen_solver() {
        let sets = [
            [[2.0, 0.3, -0.1], [0.0, 1.0, 0.2], [0.0, 0.0, 0.01]],
            [[1e-6, 2e-7, 0.0], [0.0, 3e-6, -1e-7], [0.0, 0.0, 2e-6]],
            [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        ];
        for c in sets {
            let m = nalgebra::Matrix3::new(
                c[0][0], c[0][1], c[0][2], c[0][1], c[1][1], c[1][2], c[0][2], c[1][2], c[2][2],
            );
            let eig = m.symmetric_eigen();
            let i = (0..3usize)
                .min_by(|&a, &b| {
                    let (x, y): (f64, f64) = (eig.eigenvalues[a], eig.eigenvalues[b]);
                    x.total_cmp(&y)
                })
                .unwrap();
            let want = eig.eigenvectors.column(i);
            let got = Vector3::from(plane_normal(&c).unwrap());
            assert!(
                got.dot(&want).abs() > 1.0 - 1e-9,
                "{c:?}: {got:?} vs {want:?}"
            );
        }
        // A line and a point have no plane.
        assert!(plane_normal(&[[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]).is_none());
        assert!(plane_normal(&[[0.0; 3]; 3]).is_none());
    }

    #[test]
    fn normals_face_the_camera() {
        let s = estimate_normals(
            &corner(),
            12,
            &Point3::new(0.0, -0.5, 1.1),
            90.0,
            1.0,
            false,
        );
        assert!(s.len() > 4000);
        let top = s
            .points
            .iter()
            .zip(&s.normals)
            .filter(|(p, _)| p.z > 0.5999 && p.x > 0.71 && p.y > 0.01)
            .map(|(_, n)| *n)
            .collect::<Vec<_>>();
        assert!(top.iter().all(|n| n.z > 0.999), "{:?}", top.first());
    }

    #[test]
    fn both_stages_recover_a_turn_about_the_axis() {
        let axis = Vector3::z_axis();
        let cam = Point3::new(0.0, -0.5, 1.1);
        let target = estimate_normals(&corner(), 12, &cam, 90.0, 1.0, false);
        let truth = rotation_about(&Point3::new(0.74, 0.03, 0.5), &axis, 0.08);
        // The source is the target seen after the object turned by `truth⁻¹`.
        let source = target.transformed(&truth.inverse());
        let model = Model::new(target.clone());
        let init = rotation_about(&Point3::new(0.745, 0.03, 0.5), &axis, 0.0);
        let config = RefineConfig::default();
        for dof in [Dof::AboutAxis, Dof::Full] {
            let r = icp(&source, &model, init, dof, 60, &axis, &config);
            let err = r.pose.inverse() * truth;
            assert!(err.rotation.angle() < 1e-4, "{dof:?}: {r:?}");
            assert!(err.translation.vector.norm() < 1e-4, "{dof:?}: {r:?}");
            assert!(r.inlier_fraction > 0.9 && r.rms_m < 1e-4, "{dof:?}: {r:?}");
        }
    }
}
