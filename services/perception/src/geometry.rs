//! Shared 3-D math of the perception steps: planes, weighted covariance and the closed-form
//! eigen decomposition of a symmetric 3×3 matrix.
//!
//! # Fitting a plane to points
//!
//! The least-squares plane through points `pᵢ` with weights `wᵢ` passes through their weighted
//! centroid `c = Σ wᵢ pᵢ / Σ wᵢ`, and its normal is the eigenvector of the smallest eigenvalue
//! of their covariance
//!
//! ```text
//! C = Σ wᵢ (pᵢ − c)(pᵢ − c)ᵀ / Σ wᵢ          eigenvalues λ0 ≤ λ1 ≤ λ2   (m²)
//! ```
//!
//! because `λ0 = nᵀCn` is the weighted mean squared distance of the points to the plane with
//! normal `n`, and the smallest eigenvector minimises it. `λ0/(λ0+λ1+λ2)`, the *surface
//! variation* (Pauly et al. 2002), is 0 for points on a plane and at most 1/3 for a blob: a
//! cheap curvature measure that needs no second-order fit.
//!
//! [`CovarianceAccumulator`] collects the sums relative to a reference point (the query
//! point, the first inlier): the points of a neighbourhood lie within centimetres of each
//! other but metres from the origin, and subtracting the mean from raw sums of `x²` would
//! cancel most of the digits. The sums are `f64` for the same reason; on scalar code they
//! cost the same as `f32`.
//!
//! # Eigen decomposition in closed form
//!
//! [`SymMat3::eigenvalues`] solves the characteristic cubic with the trigonometric method
//! (Smith 1961): with `q = tr(A)/3`, `p = √(tr((A − qI)²)/6)`, `B = (A − qI)/p` and
//! `φ = acos(det(B)/2)/3`, the eigenvalues are `q + 2p·cos(φ + 2πk/3)`, `k = 0, 1, 2`. An
//! eigenvector of `λ` is the largest cross product of two rows of `A − λI` (the rows span the
//! plane orthogonal to it). Both are a few dozen flops without iteration (nalgebra's
//! `SymmetricEigen` sweeps until it converges), which matters for a fit per point. The matrix
//! is scaled by its largest entry first, so thresholds are relative.

use nalgebra::{Point3, Vector3};

/// A plane `n·p + d = 0` with unit normal `n`; `d` is in metres (minus the distance of the
/// plane from the origin along `n`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vector3<f32>,
    /// Offset (m): `signed_distance(origin) = d`.
    pub d: f32,
}

impl Plane {
    /// The plane with normal `normal` (any length but zero, normalised here) through `point`.
    /// `None` for a zero or non-finite normal or point.
    pub fn from_point_normal(point: &Point3<f32>, normal: &Vector3<f32>) -> Option<Self> {
        let len = normal.norm();
        if !(len.is_finite() && len > 0.0 && point.coords.iter().all(|v| v.is_finite())) {
            return None;
        }
        let normal = normal / len;
        Some(Self {
            normal,
            d: -normal.dot(&point.coords),
        })
    }

    /// The plane through three points; `None` when they are (nearly) collinear or not finite.
    ///
    /// "Nearly" is relative: the triangle's area must be above `1e-6` of the square of its
    /// longest edge (a sine of the smallest corner angle of about 1e-6), below that the
    /// normal is mostly rounding noise.
    pub fn through_points(a: &Point3<f32>, b: &Point3<f32>, c: &Point3<f32>) -> Option<Self> {
        let ab = b - a;
        let ac = c - a;
        let n = ab.cross(&ac);
        let longest_sq = ab
            .norm_squared()
            .max(ac.norm_squared())
            .max((c - b).norm_squared());
        let n_len = n.norm();
        // |ab × ac| = 2·area; compare it with the longest edge² so the test is scale-free.
        if !(n_len.is_finite() && n_len > 1e-6 * longest_sq) {
            return None;
        }
        Self::from_point_normal(a, &n)
    }

    /// Signed distance of `p` (m): positive on the side the normal points to.
    #[inline]
    pub fn signed_distance(&self, p: &Point3<f32>) -> f32 {
        self.normal.dot(&p.coords) + self.d
    }

    /// The foot of the perpendicular from `p` onto the plane.
    #[inline]
    pub fn project(&self, p: &Point3<f32>) -> Point3<f32> {
        p - self.normal * self.signed_distance(p)
    }

    /// The same plane with the normal reversed.
    #[must_use]
    pub fn flipped(&self) -> Self {
        Self {
            normal: -self.normal,
            d: -self.d,
        }
    }

    /// The plane, flipped if needed so `viewpoint` lies on the side the normal points to
    /// (the camera, for a normal facing the sensor; a point far above, for "up"). A viewpoint
    /// on the plane leaves it as it is.
    #[must_use]
    pub fn orient_towards(self, viewpoint: &Point3<f32>) -> Self {
        if self.signed_distance(viewpoint) < 0.0 {
            self.flipped()
        } else {
            self
        }
    }

    /// The plane, flipped if needed so its normal has a non-negative component along
    /// `direction` (`+z` for a normal pointing up).
    #[must_use]
    pub fn orient_along(self, direction: &Vector3<f32>) -> Self {
        if self.normal.dot(direction) < 0.0 {
            self.flipped()
        } else {
            self
        }
    }

    /// Angle (rad, in `[0, π/2]`) between the plane's normal *line* and `axis`: the sign of
    /// the normal does not matter, so a table is at 0 from `+z` whichever way its normal
    /// points. `axis` need not be unit length; a zero axis gives NaN.
    pub fn angle_to(&self, axis: &Vector3<f32>) -> f32 {
        // atan2 of |sin| and |cos| stays accurate near 0, where acos(cos) in f32 cannot
        // resolve angles below 0.02°.
        let sin = self.normal.cross(axis).norm();
        let cos = self.normal.dot(axis).abs();
        if axis.norm_squared() > 0.0 {
            sin.atan2(cos)
        } else {
            f32::NAN
        }
    }
}

/// A symmetric 3×3 matrix by its upper triangle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SymMat3 {
    pub xx: f64,
    pub xy: f64,
    pub xz: f64,
    pub yy: f64,
    pub yz: f64,
    pub zz: f64,
}

/// Eigenvalues (ascending) and their orthonormal eigenvectors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SymmetricEigen3 {
    pub values: [f64; 3],
    /// `vectors[k]` belongs to `values[k]`; the three form a right-handed basis.
    pub vectors: [Vector3<f64>; 3],
}

/// Cross products of two rows of `A − λI` below this squared length (on the matrix scaled to a
/// largest entry of 1) mean `λ` is a repeated eigenvalue: its eigenvector is not unique.
/// The cross product's length is `|λ1 − λ|·|λ2 − λ|` for the other two eigenvalues `λ1, λ2`,
/// so this takes gaps below about 1e-6 of the matrix scale as "repeated". It cannot be much
/// smaller: a double root of the cubic is only found to about 1e-8 (see
/// [`SymMat3::eigenvalues`]).
const REPEATED_EIGENVALUE_SQ: f64 = 1e-12;

impl SymMat3 {
    fn max_abs(&self) -> f64 {
        [self.xx, self.xy, self.xz, self.yy, self.yz, self.zz]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
    }

    fn scaled(&self, s: f64) -> Self {
        Self {
            xx: self.xx * s,
            xy: self.xy * s,
            xz: self.xz * s,
            yy: self.yy * s,
            yz: self.yz * s,
            zz: self.zz * s,
        }
    }

    fn is_finite(&self) -> bool {
        [self.xx, self.xy, self.xz, self.yy, self.yz, self.zz]
            .iter()
            .all(|v| v.is_finite())
    }

    /// Determinant.
    pub fn det(&self) -> f64 {
        self.xx * (self.yy * self.zz - self.yz * self.yz)
            - self.xy * (self.xy * self.zz - self.yz * self.xz)
            + self.xz * (self.xy * self.yz - self.yy * self.xz)
    }

    /// The eigenvalues in ascending order, in closed form (see the module doc). `None` if an
    /// entry is not finite.
    ///
    /// Accurate to about 1e-15 of the largest |entry|, except near a repeated eigenvalue:
    /// there `acos` is evaluated next to ±1, where rounding costs half the digits, and the
    /// eigenvalues are good to about 1e-8 of the largest |entry| (plenty for a plane normal or
    /// a surface variation compared with 0.05).
    pub fn eigenvalues(&self) -> Option<[f64; 3]> {
        if !self.is_finite() {
            return None;
        }
        let scale = self.max_abs();
        if scale == 0.0 {
            return Some([0.0; 3]);
        }
        let a = self.scaled(1.0 / scale);
        let off = a.xy * a.xy + a.xz * a.xz + a.yz * a.yz;
        if off == 0.0 {
            // Diagonal: exact.
            let mut v = [self.xx, self.yy, self.zz];
            v.sort_by(f64::total_cmp);
            return Some(v);
        }
        let q = (a.xx + a.yy + a.zz) / 3.0;
        let p2 = (a.xx - q).powi(2) + (a.yy - q).powi(2) + (a.zz - q).powi(2) + 2.0 * off;
        if p2 <= 1e-30 {
            // A multiple of the identity: one triple eigenvalue.
            return Some([q * scale; 3]);
        }
        let p = (p2 / 6.0).sqrt();
        let b = SymMat3 {
            xx: a.xx - q,
            yy: a.yy - q,
            zz: a.zz - q,
            ..a
        }
        .scaled(1.0 / p);
        // det(B)/2 is in [−1, 1] in exact arithmetic; rounding can step outside.
        let r = (b.det() / 2.0).clamp(-1.0, 1.0);
        let phi = r.acos() / 3.0;
        let largest = q + 2.0 * p * phi.cos();
        let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
        let middle = 3.0 * q - largest - smallest;
        let mut v = [smallest, middle, largest];
        // Ordered in exact arithmetic; rounding may swap two nearly equal ones.
        v.sort_by(f64::total_cmp);
        Some(v.map(|x| x * scale))
    }

    /// A unit eigenvector of eigenvalue `lambda` (as returned by [`Self::eigenvalues`]).
    /// `None` when `lambda` is a repeated eigenvalue (its eigenvectors span a plane or all of
    /// space, so no single one is defined) or the matrix is not finite.
    pub fn eigenvector(&self, lambda: f64) -> Option<Vector3<f64>> {
        let scale = self.max_abs();
        if !(scale.is_finite() && scale > 0.0 && lambda.is_finite()) {
            return None;
        }
        let a = self.scaled(1.0 / scale);
        let l = lambda / scale;
        let r0 = Vector3::new(a.xx - l, a.xy, a.xz);
        let r1 = Vector3::new(a.xy, a.yy - l, a.yz);
        let r2 = Vector3::new(a.xz, a.yz, a.zz - l);
        let candidates = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
        let (best, len_sq) = candidates.iter().map(|c| (c, c.norm_squared())).fold(
            (&candidates[0], -1.0),
            |acc, c| if c.1 > acc.1 { c } else { acc },
        );
        (len_sq > REPEATED_EIGENVALUE_SQ).then(|| best / len_sq.sqrt())
    }

    /// Full decomposition: eigenvalues ascending with an orthonormal right-handed basis of
    /// eigenvectors. Where an eigenvalue is repeated its vectors are any orthonormal pair of
    /// its eigenspace. `None` if an entry is not finite.
    pub fn eigen(&self) -> Option<SymmetricEigen3> {
        let values = self.eigenvalues()?;
        let v0 = self.eigenvector(values[0]);
        let v2 = self.eigenvector(values[2]);
        let (v0, v2) = match (v0, v2) {
            // Make v2 exactly orthogonal to v0 (rounding leaves them at ~1e-12 from it).
            (Some(v0), Some(v2)) => (v0, (v2 - v0 * v0.dot(&v2)).normalize()),
            (Some(v0), None) => (v0, any_orthogonal(&v0)),
            (None, Some(v2)) => (any_orthogonal(&v2), v2),
            (None, None) => (Vector3::x(), Vector3::z()),
        };
        let v1 = v2.cross(&v0);
        Some(SymmetricEigen3 {
            values,
            vectors: [v0, v1, v2],
        })
    }
}

/// A unit vector orthogonal to unit vector `v`.
fn any_orthogonal(v: &Vector3<f64>) -> Vector3<f64> {
    // Cross with the axis least aligned with v: never close to parallel.
    let axis = if v.x.abs() <= v.y.abs() && v.x.abs() <= v.z.abs() {
        Vector3::x()
    } else if v.y.abs() <= v.z.abs() {
        Vector3::y()
    } else {
        Vector3::z()
    };
    v.cross(&axis).normalize()
}

/// A least-squares plane with the shape of the points it was fitted to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneEstimate {
    /// Through the (weighted) centroid; the normal's sign is arbitrary.
    pub plane: Plane,
    pub centroid: Point3<f32>,
    /// Covariance eigenvalues λ0 ≤ λ1 ≤ λ2 (m²); λ0 is the weighted mean squared distance to
    /// the plane.
    pub eigenvalues: [f64; 3],
}

impl PlaneEstimate {
    /// `λ0 / (λ0 + λ1 + λ2)`: 0 on a plane, up to 1/3 for an isotropic blob.
    pub fn surface_variation(&self) -> f64 {
        let sum: f64 = self.eigenvalues.iter().sum();
        if sum > 0.0 {
            self.eigenvalues[0] / sum
        } else {
            0.0
        }
    }
}

/// Running weighted sums for a centroid and covariance (see the module doc). Plain `Copy`
/// data: make one per neighbourhood on the stack, no allocation.
#[derive(Debug, Clone, Copy)]
pub struct CovarianceAccumulator {
    origin: [f64; 3],
    count: u32,
    weight: f64,
    sum: [f64; 3],
    /// xx, xy, xz, yy, yz, zz.
    sum_sq: [f64; 6],
}

impl CovarianceAccumulator {
    /// Sums relative to `origin`, a point near the ones to come (the query point).
    pub fn new(origin: &Point3<f32>) -> Self {
        Self {
            origin: [origin.x, origin.y, origin.z].map(f64::from),
            count: 0,
            weight: 0.0,
            sum: [0.0; 3],
            sum_sq: [0.0; 6],
        }
    }

    #[inline]
    pub fn add(&mut self, p: &Point3<f32>) {
        self.add_weighted(p, 1.0);
    }

    /// Adds `p` with weight `w ≥ 0`.
    #[inline]
    pub fn add_weighted(&mut self, p: &Point3<f32>, w: f64) {
        let d = [
            f64::from(p.x) - self.origin[0],
            f64::from(p.y) - self.origin[1],
            f64::from(p.z) - self.origin[2],
        ];
        self.count += 1;
        self.weight += w;
        for (s, dk) in self.sum.iter_mut().zip(d) {
            *s += w * dk;
        }
        self.sum_sq[0] += w * d[0] * d[0];
        self.sum_sq[1] += w * d[0] * d[1];
        self.sum_sq[2] += w * d[0] * d[2];
        self.sum_sq[3] += w * d[1] * d[1];
        self.sum_sq[4] += w * d[1] * d[2];
        self.sum_sq[5] += w * d[2] * d[2];
    }

    /// Points added.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Sum of the weights.
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// Weighted centroid; `None` before any weight was added.
    pub fn centroid(&self) -> Option<Point3<f32>> {
        (self.weight > 0.0).then(|| {
            let m = self.sum.map(|s| s / self.weight);
            Point3::new(
                (self.origin[0] + m[0]) as f32,
                (self.origin[1] + m[1]) as f32,
                (self.origin[2] + m[2]) as f32,
            )
        })
    }

    /// Weighted covariance `Σ wᵢ (pᵢ − c)(pᵢ − c)ᵀ / Σ wᵢ` (m²); `None` before any weight.
    pub fn covariance(&self) -> Option<SymMat3> {
        if self.weight.is_nan() || self.weight <= 0.0 {
            return None;
        }
        let inv = 1.0 / self.weight;
        let m = self.sum.map(|s| s * inv);
        let s = self.sum_sq.map(|v| v * inv);
        Some(SymMat3 {
            xx: s[0] - m[0] * m[0],
            xy: s[1] - m[0] * m[1],
            xz: s[2] - m[0] * m[2],
            yy: s[3] - m[1] * m[1],
            yz: s[4] - m[1] * m[2],
            zz: s[5] - m[2] * m[2],
        })
    }

    /// The least-squares plane; `None` with fewer than three points, or when the points are
    /// collinear (or coincide), so no plane is defined.
    pub fn fit_plane(&self) -> Option<PlaneEstimate> {
        if self.count < 3 {
            return None;
        }
        let cov = self.covariance()?;
        let eigenvalues = cov.eigenvalues()?;
        let normal = cov.eigenvector(eigenvalues[0])?;
        let centroid = self.centroid()?;
        let normal = Vector3::new(normal.x as f32, normal.y as f32, normal.z as f32);
        Some(PlaneEstimate {
            plane: Plane::from_point_normal(&centroid, &normal)?,
            centroid,
            eigenvalues: eigenvalues.map(|v| v.max(0.0)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn to_matrix(m: &SymMat3) -> Matrix3<f64> {
        Matrix3::new(m.xx, m.xy, m.xz, m.xy, m.yy, m.yz, m.xz, m.yz, m.zz)
    }

    /// `R diag(values) Rᵀ` for a random rotation.
    fn with_eigenvalues(values: [f64; 3], rng: &mut ChaCha8Rng) -> SymMat3 {
        let axis = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let r = nalgebra::Rotation3::new(axis * 3.0).into_inner();
        let m = r * Matrix3::from_diagonal(&Vector3::from(values)) * r.transpose();
        SymMat3 {
            xx: m[(0, 0)],
            xy: m[(0, 1)],
            xz: m[(0, 2)],
            yy: m[(1, 1)],
            yz: m[(1, 2)],
            zz: m[(2, 2)],
        }
    }

    /// `tol`: residual `|Av − λv|` and eigenvalue error, relative to the largest |entry|.
    fn check_decomposition(m: &SymMat3, tol: f64) {
        let e = m.eigen().unwrap();
        let a = to_matrix(m);
        let scale = m.max_abs().max(1e-300);
        for k in 0..3 {
            let v = e.vectors[k];
            assert!((v.norm() - 1.0).abs() < 1e-9, "unit vector {k}: {v}");
            let residual = (a * v - v * e.values[k]).norm() / scale;
            assert!(
                residual < tol,
                "A v = λ v for {k}: residual {residual} of {m:?}"
            );
        }
        assert!(e.vectors[0].dot(&e.vectors[1]).abs() < 1e-9);
        assert!(e.vectors[0].dot(&e.vectors[2]).abs() < 1e-9);
        assert!(e.vectors[2].cross(&e.vectors[0]).dot(&e.vectors[1]) > 0.999);
        let mut reference: Vec<f64> = a.symmetric_eigenvalues().iter().copied().collect();
        reference.sort_by(f64::total_cmp);
        for (k, (got, want)) in e.values.iter().zip(&reference).enumerate() {
            assert!(
                (got - want).abs() < tol * scale,
                "eigenvalue {k}: {got} vs nalgebra {want}"
            );
        }
    }

    #[test]
    fn closed_form_eigen_matches_nalgebra_on_random_matrices() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..2000 {
            let values = [0, 1, 2].map(|_| rng.random_range(-2.0..2.0) * 1e-4);
            check_decomposition(&with_eigenvalues(values, &mut rng), 1e-9);
        }
    }

    #[test]
    fn closed_form_eigen_handles_repeated_and_zero_eigenvalues() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for values in [
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 1.0],
            [0.0, 0.0, 1.0],    // points on a line
            [0.0, 1.0, 1.0],    // an isotropic disc
            [1e-12, 1.0, 2.0],  // a very flat patch
            [-1.0, 2.0, 2.0],   // repeated largest
            [1e-9, 1e-9, 1e-3], // needle
        ] {
            check_decomposition(&with_eigenvalues(values, &mut rng), 1e-7);
        }
        // Exactly diagonal, unsorted.
        let d = SymMat3 {
            xx: 3.0,
            yy: 1.0,
            zz: 2.0,
            ..Default::default()
        };
        assert_eq!(d.eigenvalues().unwrap(), [1.0, 2.0, 3.0]);
        check_decomposition(&d, 1e-12);
    }

    #[test]
    fn repeated_eigenvalues_have_no_single_eigenvector_and_nan_has_none() {
        let line = SymMat3 {
            xx: 1.0,
            ..Default::default()
        };
        let v = line.eigenvalues().unwrap();
        assert!(
            line.eigenvector(v[0]).is_none(),
            "λ = 0 twice: a plane of vectors"
        );
        assert!(line.eigenvector(v[2]).unwrap().x.abs() > 0.999_999);
        let nan = SymMat3 {
            xy: f64::NAN,
            ..line
        };
        assert!(nan.eigenvalues().is_none());
        assert!(nan.eigen().is_none());
    }

    #[test]
    fn plane_fit_recovers_a_tilted_plane_far_from_the_origin() {
        let normal = Vector3::new(0.3f32, -0.2, 1.0).normalize();
        let u = normal.cross(&Vector3::x()).normalize();
        let v = normal.cross(&u);
        let origin = Point3::new(1.5f32, -2.0, 3.0);
        let mut acc = CovarianceAccumulator::new(&origin);
        for i in 0..20 {
            for j in 0..20 {
                let p = origin + u * (i as f32 * 0.002) + v * (j as f32 * 0.002);
                acc.add(&p);
            }
        }
        let fit = acc.fit_plane().unwrap();
        let plane = fit.plane.orient_along(&normal);
        assert!((plane.normal - normal).norm() < 1e-4, "{}", plane.normal);
        assert!(plane.signed_distance(&origin).abs() < 1e-5);
        assert!(fit.surface_variation() < 1e-6);
    }

    #[test]
    fn plane_fit_refuses_collinear_and_too_few_points() {
        let mut acc = CovarianceAccumulator::new(&Point3::origin());
        for i in 0..10 {
            acc.add(&Point3::new(i as f32 * 0.01, i as f32 * 0.02, 1.0));
        }
        assert!(acc.fit_plane().is_none());
        let mut two = CovarianceAccumulator::new(&Point3::origin());
        two.add(&Point3::new(0.0, 0.0, 0.0));
        two.add(&Point3::new(1.0, 0.0, 0.0));
        assert!(two.fit_plane().is_none());
        assert!(
            CovarianceAccumulator::new(&Point3::origin())
                .centroid()
                .is_none()
        );
    }

    #[test]
    fn weights_pull_the_centroid() {
        let mut acc = CovarianceAccumulator::new(&Point3::new(10.0, 0.0, 0.0));
        acc.add_weighted(&Point3::new(10.0, 0.0, 0.0), 3.0);
        acc.add_weighted(&Point3::new(14.0, 0.0, 0.0), 1.0);
        assert_eq!(acc.centroid().unwrap(), Point3::new(11.0, 0.0, 0.0));
        // Weighted variance: (3·1² + 1·3²)/4 = 3.
        assert!((acc.covariance().unwrap().xx - 3.0).abs() < 1e-12);
    }

    #[test]
    fn plane_through_points_distance_projection_and_orientation() {
        let a = Point3::new(0.0f32, 0.0, 0.5);
        let b = Point3::new(1.0, 0.0, 0.5);
        let c = Point3::new(0.0, 1.0, 0.5);
        let plane = Plane::through_points(&a, &b, &c)
            .unwrap()
            .orient_towards(&Point3::new(0.3, 0.3, -4.0));
        assert!((plane.normal - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-6);
        assert!((plane.signed_distance(&Point3::new(7.0, 2.0, 0.0)) - 0.5).abs() < 1e-6);
        let plane = plane.orient_along(&Vector3::z());
        assert!((plane.d + 0.5).abs() < 1e-6, "z = 0.5 up: d = −0.5");
        let p = plane.project(&Point3::new(0.2, 0.3, 2.0));
        assert!((p - Point3::new(0.2, 0.3, 0.5)).norm() < 1e-6);
        assert!(plane.angle_to(&Vector3::z()) < 1e-6);
        assert!(
            plane.angle_to(&-Vector3::z()) < 1e-6,
            "sign of the normal ignored"
        );
        let slightly = Plane::from_point_normal(&a, &Vector3::new(1e-4, 0.0, 1.0)).unwrap();
        assert!(
            (slightly.angle_to(&(Vector3::z() * 3.0)) - 1e-4).abs() < 1e-8,
            "small angles resolved"
        );
        assert!(plane.angle_to(&Vector3::zeros()).is_nan());
        let tilted = Plane::from_point_normal(&a, &Vector3::new(0.0, 1.0, 1.0)).unwrap();
        assert!((tilted.angle_to(&Vector3::z()).to_degrees() - 45.0).abs() < 1e-3);
    }

    #[test]
    fn degenerate_planes_are_refused() {
        let a = Point3::new(0.0f32, 0.0, 0.0);
        let b = Point3::new(1.0, 1.0, 1.0);
        assert!(Plane::through_points(&a, &b, &Point3::new(2.0, 2.0, 2.0)).is_none());
        assert!(Plane::through_points(&a, &a, &b).is_none());
        assert!(Plane::through_points(&a, &b, &Point3::new(f32::NAN, 0.0, 0.0)).is_none());
        assert!(Plane::from_point_normal(&a, &Vector3::zeros()).is_none());
    }
}
