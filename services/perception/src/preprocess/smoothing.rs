//! Edge-keeping MLS smoothing (thesis 1.2.1, against the "stairway effect" of fig. 1.6; a
//! first-order relative of PCL's `MovingLeastSquares`).
//!
//! A Kinect measures depth in disparity steps that grow with the square of the distance
//! (3 mm at 1 m, 7 mm at 1.5 m), so a slanted smooth surface comes out as terraces: the
//! stairway effect. Smoothing fits a local plane to each point's neighbourhood and moves the
//! point onto it; where the neighbourhood is not flat (an edge, a corner, a thin rim) the
//! point stays where it is, so the shapes a grasp depends on keep their edges.
//!
//! # Algorithm
//!
//! For each point `p` with neighbours `qⱼ` (the other points within `radius_m`):
//!
//! 1. Weights `wⱼ = exp(−|qⱼ − p|² / 2σ²)` with `σ = radius_m / 2`
//!    ([`MlsWeighting::Gaussian`]: near points count most, the weight at the radius is
//!    e⁻² ≈ 0.14), or `wⱼ = 1` ([`MlsWeighting::Uniform`]).
//! 2. The weighted centroid `c` and covariance `C = Σ wⱼ (qⱼ − c)(qⱼ − c)ᵀ / Σ wⱼ` with
//!    eigenvalues `λ0 ≤ λ1 ≤ λ2`, from the closed-form solver of [`crate::geometry`]; the
//!    plane's normal `n` is the eigenvector of `λ0`.
//! 3. The surface variation `κ = λ0 / (λ0 + λ1 + λ2)`: 0 on a plane, about 0.1 at a
//!    right-angle edge, up to 1/3 for a blob.
//! 4. If `p` has at least `min_neighbors` neighbours and `κ ≤ max_curvature`, `p` moves to its
//!    projection on the plane, `p' = p − ((p − c)·n) n`; otherwise it stays.
//!
//! `p` itself is left out of its own fit: its offset from the surface is what smoothing
//! removes, and with it in, the noisiest points (those that need it most) would raise their
//! own `κ` and be kept as "curved". All new positions are computed from the old ones and
//! applied afterwards, so the result does not depend on the order of the points.
//!
//! **Radius and noise.** Noise alone gives `κ ≈ s² / (s² + λ1 + λ2)` for a noise (or stair)
//! amplitude `s` (RMS, m), and a flat neighbourhood of radius `r` has `λ1 + λ2 ≈ 0.34 r²`
//! with Gaussian weights (`0.5 r²` uniform). So a surface is smoothed only when
//! `r ≳ 7.4 s` (Gaussian, `max_curvature` 0.05): 2.2 cm for 3 mm of noise, 1.5 cm for the
//! Kinect's 2 mm at 1 m; a smaller radius leaves a noisy surface alone as "curved". A larger
//! one lets an edge tilt the planes of points up to `r` from it (by about 0.5 mm at 2.5 cm,
//! see the tests), and costs time in proportion to the points within `r`.
//!
//! **Not a second-order MLS.** PCL can fit a polynomial over the plane and project onto it;
//! a plane is cheaper, but on a surface curved with radius `R` the weighted centroid lies
//! inside the curve, and a point moves inwards by about `0.17 r²/R` per curved direction
//! (Gaussian weights): 1 mm on a can of 3.3 cm radius at the grid's 2.5 cm, 0.6 mm at the
//! organized variant's 1.5 cm.
//!
//! # Variants
//!
//! * [`mls_smoothing`]: the voxel grid; neighbours come from a
//!   [`NeighborIndex`](super::neighbor_index) of the alive points, built per call.
//! * [`organized_mls_smoothing`]: the full-resolution crop (preprocessing 2, thesis 1.2.6);
//!   neighbours are the crop pixels in a `window_px × window_px` square around the pixel
//!   (every `stride_px`-th row and column) that lie within `radius_m`: no k-d tree.
//!
//! The thesis gives no parameter values (it refers to its ref. \[1\]); the defaults are tuned
//! on synthetic noise, terraces and edges (see the tests).
//!
//! See also [`super::outlier_removal`], which runs before (an outlier would tilt its
//! neighbours' planes), and [`super::plane_fit`], which runs after and finds smoother planes.
//!
//! # Example
//!
//! ```
//! use perception::preprocess::smoothing::{MlsParams, MlsScratch, mls_smoothing};
//! use perception::voxel_grid::{Aabb, VoxelGrid};
//! use shared_types::PointXYZRGB;
//!
//! // A 30 cm × 30 cm slope sampled every 2.5 mm with z in 5 mm terraces: a stairway.
//! let raw: Vec<PointXYZRGB> = (0..120 * 120)
//!     .map(|i| {
//!         let (x, y) = (0.1 + (i % 120) as f32 * 0.0025, 0.1 + (i / 120) as f32 * 0.0025);
//!         let z = 0.3 + 0.3 * x;
//!         PointXYZRGB::new(x, y, (z / 0.005).round() * 0.005, 0)
//!     })
//!     .collect();
//! let mut grid = VoxelGrid::default();
//! grid.build(&raw, Aabb { min: [0.0; 3], max: [1.0; 3] }, 0.01).unwrap();
//! let stats = mls_smoothing(&mut grid, &MlsParams::default(), &mut MlsScratch::default());
//! assert!(stats.projected > grid.len() * 9 / 10);
//! ```

use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use shared_types::PointXYZRGB;

use super::neighbor_index::{Neighbor, NeighborIndex, Neighbors};
use crate::geometry::SymMat3;
use crate::voxel_grid::VoxelGrid;

/// How neighbours are weighted in the local plane fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MlsWeighting {
    /// `exp(−d² / 2σ²)`, `σ = radius_m / 2`.
    Gaussian,
    /// All neighbours alike.
    Uniform,
}

/// Parameters of [`mls_smoothing`] (voxel grid).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MlsParams {
    /// Neighbourhood radius (m). Default 0.025: 2.5 voxels of 1 cm, 20 neighbours on a
    /// plane (at exactly 2 voxels the 4 neighbours 2 cells away sit on the radius and only
    /// the 8 adjacent ones count reliably), and wide enough for 3 mm of noise (see the
    /// module doc).
    pub radius_m: f32,
    /// Largest surface variation `λ0/(λ0+λ1+λ2)` that is still smoothed. Default 0.05 (a
    /// right-angle edge has about 0.1).
    pub max_curvature: f32,
    /// Fewest neighbours (other points within the radius) for a fit. Default 5.
    pub min_neighbors: usize,
    /// Neighbour weights. Default `gaussian` (moves points next to an edge half as much
    /// as `uniform`).
    pub weighting: MlsWeighting,
}

impl Default for MlsParams {
    fn default() -> Self {
        Self {
            radius_m: 0.025,
            max_curvature: 0.05,
            min_neighbors: 5,
            weighting: MlsWeighting::Gaussian,
        }
    }
}

/// Parameters of [`organized_mls_smoothing`] (full-resolution organized crop).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OrganizedMlsParams {
    /// Side of the square of candidate pixels (px), centred on the pixel; an even value acts
    /// as the next odd one. Default 21 (±10 px: ±17 mm at 1 m from a Kinect v1, so up to
    /// 1 m the radius, not the window, bounds the neighbourhood).
    pub window_px: usize,
    /// Only every `stride_px`-th row and column of the window is looked at (the pixel's own
    /// row and column among them). Default 2: a quarter of the work, and still ~60
    /// neighbours at 1 m, where pixels are 1.7 mm apart.
    pub stride_px: usize,
    /// Neighbourhood radius (m). Default 0.015: wide enough for the Kinect's noise and
    /// steps at 1 m (2 mm, see the module doc).
    pub radius_m: f32,
    /// As [`MlsParams::max_curvature`]. Default 0.05.
    pub max_curvature: f32,
    /// As [`MlsParams::min_neighbors`]. Default 5.
    pub min_neighbors: usize,
    /// As [`MlsParams::weighting`]. Default `gaussian`.
    pub weighting: MlsWeighting,
}

impl Default for OrganizedMlsParams {
    fn default() -> Self {
        Self {
            window_px: 21,
            stride_px: 2,
            radius_m: 0.015,
            max_curvature: 0.05,
            min_neighbors: 5,
            weighting: MlsWeighting::Gaussian,
        }
    }
}

/// What smoothing did with the points it looked at.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MlsStats {
    /// Moved onto their local plane.
    pub projected: usize,
    /// Kept: the neighbourhood is not flat enough (edges, corners, noise beyond the radius).
    pub curved: usize,
    /// Kept: fewer than `min_neighbors` neighbours (or a degenerate, e.g. collinear, one).
    pub sparse: usize,
}

/// Reusable buffers of [`mls_smoothing`]: the neighbour index, one point's neighbours, and
/// the new positions, applied after all are computed. ([`organized_mls_smoothing`] needs
/// none: it sums each pixel's window as it reads it.)
#[derive(Debug, Default)]
pub struct MlsScratch {
    index: NeighborIndex,
    moves: Vec<(u32, Point3<f32>)>,
    near: Neighbors,
}

/// One neighbourhood fit: weights, gate and projection shared by both variants.
#[derive(Debug, Clone, Copy)]
struct Kernel {
    radius_m: f32,
    radius_sq: f32,
    /// `1 / 2σ²` with `σ = r/2`, or 0 for uniform weights.
    inv_two_sigma_sq: f32,
    max_curvature: f64,
    min_neighbors: usize,
}

enum Outcome {
    Projected(Point3<f32>),
    Curved,
    Sparse,
}

impl Kernel {
    fn new(
        radius_m: f32,
        max_curvature: f32,
        min_neighbors: usize,
        weighting: MlsWeighting,
    ) -> Self {
        let sigma = radius_m / 2.0;
        Self {
            radius_m,
            radius_sq: radius_m * radius_m,
            inv_two_sigma_sq: match weighting {
                MlsWeighting::Gaussian => 1.0 / (2.0 * sigma * sigma),
                MlsWeighting::Uniform => 0.0,
            },
            max_curvature: f64::from(max_curvature),
            min_neighbors,
        }
    }

    /// The fit of `p`'s neighbours `near` (see the module doc); `skip` (the query point
    /// itself, when it is among them) is left out.
    ///
    /// The neighbours are gathered first (a branch-free search, see
    /// [`NeighborIndex::gather_within`]) and summed here in one tight loop. The sums are of
    /// `f32` offsets from `p`: centimetres, of which `f32` keeps 1e-7, so nothing is lost
    /// against `f64` sums of positions; the covariance and its eigen decomposition are
    /// `f64`.
    fn fit(&self, p: &Point3<f32>, skip: u32, near: &[Neighbor]) -> Outcome {
        let others = near.iter().filter(|q| q.id != skip).count();
        if others < self.min_neighbors.max(3) {
            return Outcome::Sparse;
        }
        let mut m = Moments::default();
        for q in near {
            let w = if q.id == skip { 0.0 } else { self.weight(q.d2) };
            m.add(w, q.offset);
        }
        self.project(p, &m)
    }

    /// The weight of a neighbour `d2` (squared distance) from the point.
    #[inline]
    fn weight(&self, d2: f32) -> f32 {
        let k2 = self.inv_two_sigma_sq;
        if k2 > 0.0 {
            gaussian_weight(d2 * k2)
        } else {
            1.0
        }
    }

    /// The plane of the weighted moments and `p` moved onto it (or why not).
    fn project(&self, p: &Point3<f32>, m: &Moments) -> Outcome {
        let s = m.0.map(f64::from);
        let inv = 1.0 / s[0];
        let m = [s[1] * inv, s[2] * inv, s[3] * inv];
        let cov = SymMat3 {
            xx: s[4] * inv - m[0] * m[0],
            xy: s[5] * inv - m[0] * m[1],
            xz: s[6] * inv - m[0] * m[2],
            yy: s[7] * inv - m[1] * m[1],
            yz: s[8] * inv - m[1] * m[2],
            zz: s[9] * inv - m[2] * m[2],
        };
        let Some(values) = cov.eigenvalues() else {
            return Outcome::Sparse;
        };
        let sum: f64 = values.iter().map(|v| v.max(0.0)).sum();
        if sum.is_nan() || sum <= 0.0 {
            return Outcome::Sparse;
        }
        if values[0].max(0.0) / sum > self.max_curvature {
            return Outcome::Curved;
        }
        let Some(n) = cov.eigenvector(values[0]) else {
            return Outcome::Sparse; // collinear neighbours: no plane
        };
        // p' = p − ((p − c)·n) n with c = p + m, so p' = p + (m·n) n.
        let t = m[0] * n.x + m[1] * n.y + m[2] * n.z;
        Outcome::Projected(Point3::new(
            (f64::from(p.x) + t * n.x) as f32,
            (f64::from(p.y) + t * n.y) as f32,
            (f64::from(p.z) + t * n.z) as f32,
        ))
    }
}

/// Weighted moments of neighbour offsets: w, wx, wy, wz, wxx, wxy, wxz, wyy, wyz, wzz, ten
/// independent running sums, kept in registers.
#[derive(Debug, Default, Clone, Copy)]
struct Moments([f32; 10]);

impl Moments {
    #[inline]
    fn add(&mut self, w: f32, [x, y, z]: [f32; 3]) {
        let s = &mut self.0;
        let (wx, wy, wz) = (w * x, w * y, w * z);
        s[0] += w;
        s[1] += wx;
        s[2] += wy;
        s[3] += wz;
        s[4] += wx * x;
        s[5] += wx * y;
        s[6] += wx * z;
        s[7] += wy * y;
        s[8] += wy * z;
        s[9] += wz * z;
    }
}

/// `exp(−x)` for `x` in `[0, 2]` (the Gaussian weight inside the radius: `x = d²/2σ²`,
/// `σ = r/2`), as `e⁻¹·exp(t)`, `t = 1 − x`, with the Taylor series of `exp(t)` to `t⁸`:
/// relative error below 1e-5 on the interval. `f32::exp` (a libm call) took a quarter of
/// the smoothing time.
#[inline]
fn gaussian_weight(x: f32) -> f32 {
    const INV_E: f32 = 0.367_879_44;
    const C: [f32; 9] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
        1.0 / 40320.0,
    ];
    let t = 1.0 - x;
    INV_E * C.iter().rev().fold(0.0, |acc, c| acc * t + c)
}

impl MlsStats {
    fn count(&mut self, outcome: &Outcome) {
        match outcome {
            Outcome::Projected(_) => self.projected += 1,
            Outcome::Curved => self.curved += 1,
            Outcome::Sparse => self.sparse += 1,
        }
    }
}

/// Smooths the alive points of `grid` in place (see the module doc). A moved point stays
/// registered in its cell ([`VoxelGrid::set_position`]); it moves by millimetres, a
/// fraction of the voxel.
pub fn mls_smoothing(
    grid: &mut VoxelGrid,
    params: &MlsParams,
    scratch: &mut MlsScratch,
) -> MlsStats {
    let kernel = Kernel::new(
        params.radius_m,
        params.max_curvature,
        params.min_neighbors,
        params.weighting,
    );
    let MlsScratch { index, moves, near } = scratch;
    index.build_alive(grid, params.radius_m);
    moves.clear();
    let mut stats = MlsStats::default();
    for i in 0..grid.len() {
        if !grid.is_alive(i) {
            continue;
        }
        let p = grid.position(i);
        index.gather_within(&p, kernel.radius_m, near);
        let outcome = kernel.fit(&p, i as u32, near);
        stats.count(&outcome);
        if let Outcome::Projected(q) = outcome {
            moves.push((i as u32, q));
        }
    }
    for &(i, q) in moves.iter() {
        grid.set_position(i as usize, [q.x, q.y, q.z]);
    }
    stats
}

/// Smooths the crop of an organized cloud (see the module doc) into `out`: a crop pixel
/// (`mask` set, finite) gets its smoothed or kept position with its colour, every other pixel
/// [`PointXYZRGB::INVALID`], so `out` is the organized crop (PCL's "keep organized").
///
/// `points` is row-major `width × height`; `mask` marks the crop (same length).
///
/// # Panics
///
/// If `points`, `mask` or `out` is not `width × height` long.
pub fn organized_mls_smoothing(
    points: &[PointXYZRGB],
    width: u32,
    height: u32,
    mask: &[bool],
    params: &OrganizedMlsParams,
    out: &mut [PointXYZRGB],
) -> MlsStats {
    let (w, h) = (width as usize, height as usize);
    assert_eq!(
        points.len(),
        w * h,
        "organized cloud is not {width}×{height}"
    );
    assert_eq!(mask.len(), w * h, "mask is not {width}×{height}");
    assert_eq!(out.len(), w * h, "output is not {width}×{height}");
    let kernel = Kernel::new(
        params.radius_m,
        params.max_curvature,
        params.min_neighbors,
        params.weighting,
    );
    let stride = params.stride_px.max(1);
    // Steps of `stride` either side that stay inside the window.
    let steps = (params.window_px / 2 / stride) as isize;
    let offsets = move |centre: usize, len: usize| {
        (-steps..=steps)
            .map(move |k| centre as isize + k * stride as isize)
            .filter(move |&c| c >= 0 && (c as usize) < len)
            .map(|c| c as usize)
    };
    let mut stats = MlsStats::default();
    let position = |q: &PointXYZRGB| Point3::new(q.x, q.y, q.z);
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            let src = &points[i];
            if !mask[i] || !src.is_finite() {
                out[i] = PointXYZRGB::INVALID;
                continue;
            }
            let p = position(src);
            // Gathered and summed in one pass (the window's pixels are visited once, in the
            // order `Kernel::fit` would sum them).
            let mut moments = Moments::default();
            let mut count = 0usize;
            for y in offsets(v, h) {
                let row = y * w;
                for x in offsets(u, w) {
                    let j = row + x;
                    if j != i && mask[j] {
                        let q = &points[j];
                        let d = [q.x - p.x, q.y - p.y, q.z - p.z];
                        let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                        // NaN fails the `<=`.
                        if d2 <= kernel.radius_sq {
                            moments.add(kernel.weight(d2), d);
                            count += 1;
                        }
                    }
                }
            }
            let outcome = if count < kernel.min_neighbors.max(3) {
                Outcome::Sparse
            } else {
                kernel.project(&p, &moments)
            };
            stats.count(&outcome);
            out[i] = match outcome {
                Outcome::Projected(q) => PointXYZRGB::new(q.x, q.y, q.z, src.rgb),
                _ => *src,
            };
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Plane;
    use crate::voxel_grid::Aabb;
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Gaussian noise (Box–Muller), to keep the tests free of rand_distr.
    fn normal(rng: &mut ChaCha8Rng, sigma: f32) -> f32 {
        let u1: f32 = rng.random_range(f32::EPSILON..1.0);
        let u2: f32 = rng.random_range(0.0..1.0);
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
    }

    fn grid_of(raw: &[PointXYZRGB], leaf_m: f32) -> VoxelGrid {
        let bounds = Aabb {
            min: [0.0; 3],
            max: [1.0; 3],
        };
        let mut g = VoxelGrid::default();
        g.build(raw, bounds, leaf_m).unwrap();
        g
    }

    /// RMS distance to `plane` of the alive grid points that `select` accepts.
    fn rms_to(grid: &VoxelGrid, plane: &Plane, select: impl Fn(&Point3<f32>) -> bool) -> f32 {
        let (mut sum, mut n) = (0.0f64, 0usize);
        for i in (0..grid.len()).filter(|&i| grid.is_alive(i)) {
            let p = grid.position(i);
            if select(&p) {
                sum += f64::from(plane.signed_distance(&p)).powi(2);
                n += 1;
            }
        }
        assert!(n > 50, "only {n} points selected");
        (sum / n as f64).sqrt() as f32
    }

    /// The plane `z = z0 + sx·x + sy·y`.
    fn slope(z0: f32, sx: f32, sy: f32) -> Plane {
        Plane::from_point_normal(&Point3::new(0.0, 0.0, z0), &Vector3::new(-sx, -sy, 1.0)).unwrap()
    }

    /// Raw points `(x, y, f(x, y))` on `[x0, x1] × [y0, y1]`, every `step`, at the centres of
    /// the `step` squares.
    fn surface(
        x: (f32, f32),
        y: (f32, f32),
        step: f32,
        mut f: impl FnMut(f32, f32) -> f32,
    ) -> Vec<PointXYZRGB> {
        let nx = ((x.1 - x.0) / step).round() as usize;
        let ny = ((y.1 - y.0) / step).round() as usize;
        let mut out = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let (px, py) = (x.0 + (i as f32 + 0.5) * step, y.0 + (j as f32 + 0.5) * step);
                out.push(PointXYZRGB::new(px, py, f(px, py), 0));
            }
        }
        out
    }

    #[test]
    fn a_noisy_slanted_plane_comes_out_at_least_twice_as_flat() {
        // One raw point per 1 cm voxel column, so the voxels keep the full 3 mm of noise.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let truth = slope(0.3, 0.3, -0.2);
        let raw = surface((0.2, 0.6), (0.3, 0.7), 0.01, |x, y| {
            0.3 + 0.3 * x - 0.2 * y + normal(&mut rng, 0.003)
        });
        let mut grid = grid_of(&raw, 0.01);
        let inner = |p: &Point3<f32>| (0.23..0.57).contains(&p.x) && (0.33..0.67).contains(&p.y);
        let before = rms_to(&grid, &truth, inner);
        let stats = mls_smoothing(&mut grid, &MlsParams::default(), &mut MlsScratch::default());
        let after = rms_to(&grid, &truth, inner);
        assert!(before > 0.0025, "the noise is there: {before}");
        assert!(after * 2.0 <= before, "RMS {before} → {after} ({stats:?})");
    }

    /// A box corner at (0.505, 0.505, 0.505): its top (z = 0.505) and two sides (x = 0.505,
    /// y = 0.505), one raw point per 1 cm voxel, noiseless except for 3 mm of noise on the
    /// top's far quadrant (x, y < 0.33), 17 cm from the edges.
    fn box_corner() -> Vec<PointXYZRGB> {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let c = |k: usize| 0.205 + k as f32 * 0.01;
        let mut raw = Vec::new();
        for i in 0..31 {
            for j in 0..31 {
                let (x, y) = (c(i), c(j));
                let noise = if x < 0.33 && y < 0.33 {
                    normal(&mut rng, 0.003)
                } else {
                    0.0
                };
                raw.push(PointXYZRGB::new(x, y, 0.505 + noise, 0));
            }
        }
        for a in 0..31 {
            for k in 0..30 {
                raw.push(PointXYZRGB::new(0.505, c(a), c(k), 0));
                if a < 30 {
                    raw.push(PointXYZRGB::new(c(a), 0.505, c(k), 0));
                }
            }
        }
        raw
    }

    #[test]
    fn a_box_corner_keeps_its_edges_while_a_noisy_flat_part_is_smoothed() {
        let raw = box_corner();
        let mut grid = grid_of(&raw, 0.01);
        let before: Vec<Point3<f32>> = (0..grid.len()).map(|i| grid.position(i)).collect();
        let top = slope(0.505, 0.0, 0.0);
        let noisy = |p: &Point3<f32>| p.x < 0.31 && p.y < 0.31 && p.z > 0.48;
        let rms_before = rms_to(&grid, &top, noisy);
        let stats = mls_smoothing(&mut grid, &MlsParams::default(), &mut MlsScratch::default());
        let rms_after = rms_to(&grid, &top, noisy);
        assert!(
            rms_after * 2.0 <= rms_before,
            "noisy part: {rms_before} → {rms_after}"
        );
        // Distance of a point to the nearest of the three edges of the corner.
        let to_edge = |p: &Point3<f32>| {
            let d = [0.505 - p.x, 0.505 - p.y, 0.505 - p.z].map(|v| v.max(0.0));
            (d[0].hypot(d[1]))
                .min(d[0].hypot(d[2]))
                .min(d[1].hypot(d[2]))
        };
        let (mut on_edge, mut near_edge) = (0.0f32, 0.0f32);
        for (i, b) in before.iter().enumerate() {
            let moved = (grid.position(i) - b).norm();
            match to_edge(b) {
                d if d < 0.011 => on_edge = on_edge.max(moved),
                d if d < 0.04 => near_edge = near_edge.max(moved),
                _ => {}
            }
        }
        assert!(on_edge <= 0.001, "edge points moved {on_edge} m");
        assert!(
            near_edge <= 0.001,
            "points within 4 cm of an edge moved {near_edge} m"
        );
        assert!(
            stats.curved > 0 && stats.projected > stats.curved,
            "{stats:?}"
        );
    }

    #[test]
    fn a_stairway_slope_comes_out_at_least_twice_as_flat() {
        // A slope of 0.3 (17°) sampled every 2.5 mm with z rounded to 5 mm steps: 1.7 cm
        // treads, 1.4 mm RMS off the true plane; 1 cm voxels average 16 samples each.
        let truth = slope(0.3, 0.3, 0.05);
        let raw = surface((0.2, 0.6), (0.3, 0.7), 0.0025, |x, y| {
            let z = 0.3 + 0.3 * x + 0.05 * y;
            (z / 0.005).round() * 0.005
        });
        let mut grid = grid_of(&raw, 0.01);
        let inner = |p: &Point3<f32>| (0.23..0.57).contains(&p.x) && (0.33..0.67).contains(&p.y);
        let before = rms_to(&grid, &truth, inner);
        let stats = mls_smoothing(&mut grid, &MlsParams::default(), &mut MlsScratch::default());
        let after = rms_to(&grid, &truth, inner);
        assert!(before > 0.0008, "the voxels keep the stairs: {before}");
        assert!(after * 2.0 <= before, "RMS {before} → {after} ({stats:?})");
    }

    #[test]
    fn the_result_does_not_depend_on_the_order_of_the_points() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let raw = surface((0.2, 0.5), (0.2, 0.5), 0.01, |x, _| {
            0.4 + 0.2 * x + normal(&mut rng, 0.003)
        });
        let reversed: Vec<PointXYZRGB> = raw.iter().rev().copied().collect();
        let mut a = grid_of(&raw, 0.01);
        let mut b = grid_of(&reversed, 0.01);
        let mut scratch = MlsScratch::default();
        mls_smoothing(&mut a, &MlsParams::default(), &mut scratch);
        mls_smoothing(&mut b, &MlsParams::default(), &mut scratch);
        for r in 0..raw.len() {
            let pa = a.position(a.voxel_of_raw(r).unwrap());
            let pb = b.position(b.voxel_of_raw(raw.len() - 1 - r).unwrap());
            // Sums in another order round differently: micrometres, not the millimetres of
            // moving points one after the other.
            assert!((pa - pb).norm() < 1e-6, "raw point {r}: {pa} vs {pb}");
        }
    }

    #[test]
    fn removed_points_neither_move_nor_count_as_neighbours() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let raw = surface((0.2, 0.5), (0.2, 0.5), 0.01, |_, _| {
            0.405 + normal(&mut rng, 0.003)
        });
        let keep = |r: usize| !r.is_multiple_of(3);
        let mut all = grid_of(&raw, 0.01);
        for r in (0..raw.len()).filter(|&r| !keep(r)) {
            all.remove(all.voxel_of_raw(r).unwrap());
        }
        let kept: Vec<PointXYZRGB> = (0..raw.len())
            .filter(|&r| keep(r))
            .map(|r| raw[r])
            .collect();
        let mut only = grid_of(&kept, 0.01);
        let mut scratch = MlsScratch::default();
        let a = mls_smoothing(&mut all, &MlsParams::default(), &mut scratch);
        let b = mls_smoothing(&mut only, &MlsParams::default(), &mut scratch);
        assert_eq!(a, b);
        assert!(a.projected > 0);
        let mut k = 0;
        for (r, p) in raw.iter().enumerate() {
            let here = all.position(all.voxel_of_raw(r).unwrap());
            if keep(r) {
                let there = only.position(only.voxel_of_raw(k).unwrap());
                assert!((here - there).norm() < 1e-6);
                k += 1;
            } else {
                assert_eq!(here, Point3::new(p.x, p.y, p.z), "removed point {r} moved");
            }
        }
    }

    #[test]
    fn lone_points_are_left_alone() {
        let raw = [
            PointXYZRGB::new(0.1, 0.1, 0.1, 0),
            PointXYZRGB::new(0.5, 0.5, 0.5, 0),
            PointXYZRGB::new(0.51, 0.5, 0.5, 0),
        ];
        let mut grid = grid_of(&raw, 0.01);
        let stats = mls_smoothing(&mut grid, &MlsParams::default(), &mut MlsScratch::default());
        assert_eq!(
            stats,
            MlsStats {
                projected: 0,
                curved: 0,
                sparse: 3
            }
        );
    }

    #[test]
    fn the_fast_gaussian_weight_matches_exp() {
        for k in 0..=2000 {
            let x = k as f32 * 0.001;
            let exact = (-x).exp();
            assert!(
                (gaussian_weight(x) - exact).abs() <= 1e-5 * exact,
                "x = {x}"
            );
        }
    }

    /// A `w × h` organized cloud of a surface seen head-on from 1 m: pixel (u, v) at
    /// x = (u − w/2)·1.7 mm, y = (v − h/2)·1.7 mm, z = f(x, y), colour = pixel index.
    fn organized(w: u32, h: u32, mut f: impl FnMut(f32, f32) -> f32) -> Vec<PointXYZRGB> {
        let mut out = Vec::with_capacity((w * h) as usize);
        for v in 0..h {
            for u in 0..w {
                let x = (u as f32 - w as f32 / 2.0) * 0.0017;
                let y = (v as f32 - h as f32 / 2.0) * 0.0017;
                out.push(PointXYZRGB::new(x, y, f(x, y), v * w + u));
            }
        }
        out
    }

    #[test]
    fn organized_smoothing_flattens_disparity_steps_and_keeps_the_crop_organized() {
        // A slope of 0.5 at 1 m with depth in 3 mm steps (the Kinect's at 1 m), a NaN hole,
        // and a crop mask without the left 6 columns.
        let (w, h) = (80u32, 60u32);
        let truth = slope(1.0, 0.5, 0.1);
        let mut pts = organized(w, h, |x, y| {
            ((1.0 + 0.5 * x + 0.1 * y) / 0.003).round() * 0.003
        });
        let at = |u: u32, v: u32| (v * w + u) as usize;
        for v in 25..30 {
            for u in 40..44 {
                pts[at(u, v)] = PointXYZRGB::INVALID;
            }
        }
        let mask: Vec<bool> = (0..pts.len()).map(|i| i as u32 % w >= 6).collect();
        let mut out = vec![PointXYZRGB::new(9.0, 9.0, 9.0, 0); pts.len()];
        let stats =
            organized_mls_smoothing(&pts, w, h, &mask, &OrganizedMlsParams::default(), &mut out);
        let rms = |cloud: &[PointXYZRGB]| {
            let inner: Vec<f32> = (0..pts.len())
                .filter(|&i| {
                    let (u, v) = (i as u32 % w, i as u32 / w);
                    (16..70).contains(&u) && (10..50).contains(&v) && cloud[i].is_finite()
                })
                .map(|i| truth.signed_distance(&Point3::new(cloud[i].x, cloud[i].y, cloud[i].z)))
                .collect();
            (inner.iter().map(|d| d * d).sum::<f32>() / inner.len() as f32).sqrt()
        };
        let (before, after) = (rms(&pts), rms(&out));
        assert!(before > 0.0007, "the steps are there: {before}");
        assert!(after * 2.0 <= before, "RMS {before} → {after} ({stats:?})");
        for (i, o) in out.iter().enumerate() {
            if mask[i] && pts[i].is_finite() {
                assert_eq!(o.rgb, pts[i].rgb, "pixel {i} keeps its colour");
                assert!((o.x - pts[i].x).abs() < 0.003 && (o.z - pts[i].z).abs() < 0.003);
            } else {
                assert!(
                    o.bits_eq(&PointXYZRGB::INVALID),
                    "pixel {i} outside the crop or NaN"
                );
            }
        }
        assert_eq!(
            stats.projected + stats.curved + stats.sparse,
            mask.iter().filter(|m| **m).count() - 20
        );
    }

    #[test]
    fn organized_smoothing_keeps_a_right_angle_fold() {
        // A roof: z = 1 + |x|, two faces at 90°, noiseless. Nothing should move by more
        // than a millimetre, least of all the ridge.
        let (w, h) = (60u32, 40u32);
        let pts = organized(w, h, |x, _| 1.0 + x.abs());
        let mask = vec![true; pts.len()];
        let mut out = vec![PointXYZRGB::INVALID; pts.len()];
        let stats =
            organized_mls_smoothing(&pts, w, h, &mask, &OrganizedMlsParams::default(), &mut out);
        let mut ridge = 0.0f32;
        let mut worst = 0.0f32;
        for (i, (p, o)) in pts.iter().zip(&out).enumerate() {
            let moved = ((o.x - p.x).powi(2) + (o.y - p.y).powi(2) + (o.z - p.z).powi(2)).sqrt();
            worst = worst.max(moved);
            if (i as u32 % w).abs_diff(w / 2) <= 1 {
                ridge = ridge.max(moved);
            }
        }
        assert!(ridge <= 0.0001, "ridge moved {ridge} m");
        assert!(worst <= 0.001, "a point moved {worst} m ({stats:?})");
        assert!(stats.curved > 0);
    }

    #[test]
    #[should_panic(expected = "output is not 4×2")]
    fn organized_smoothing_refuses_mismatched_buffers() {
        let pts = vec![PointXYZRGB::new(0.0, 0.0, 1.0, 0); 8];
        let mut out = vec![PointXYZRGB::INVALID; 7];
        organized_mls_smoothing(
            &pts,
            4,
            2,
            &[true; 8],
            &OrganizedMlsParams::default(),
            &mut out,
        );
    }
}
