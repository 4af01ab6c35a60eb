//! Principal curvatures k₁, k₂ and k_res = |k₁| + |k₂| (thesis 2.2.4, eq. 2.22–2.23, table
//! 2.1), and the Φ_curv filter.
//!
//! The thesis takes k₁, k₂ from PCL's `PrincipalCurvaturesEstimation`, which returns the
//! eigenvalues of the covariance of the neighbours' projected normals: never negative, so it
//! cannot tell the concave from the convex classes of table 2.1, and it needs a normal for
//! every neighbour. Here the curvatures are those of the osculating quadric instead: the
//! neighbourhood is put in its PCA frame (normal = least-variance axis) and
//! `h = a·u² + b·u·v + c·v² + d·u + e·v + f` is fitted by least squares; k₁ ≥ k₂ are the
//! eigenvalues of the Hessian `[[2a, b], [b, 2c]]`: signed curvatures (1/m) as the thesis
//! describes them (inverse radii of the osculating circles), one neighbourhood query each.

use nalgebra::{Matrix2, Matrix3, Matrix6, Point3, SymmetricEigen, Vector3, Vector6};

/// Fewest neighbours a quadric is fitted to (6 unknowns, and some redundancy against noise).
pub const MIN_NEIGHBOURS: usize = 10;

/// The principal curvatures at a point (1/m), k₁ ≥ k₂.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Curvatures {
    pub k1: f32,
    pub k2: f32,
}

impl Curvatures {
    /// Eq. 2.22: `k_res = |k₁| + |k₂|`; 0 for a plane.
    pub fn k_res(&self) -> f32 {
        self.k1.abs() + self.k2.abs()
    }
}

/// Fits the quadric to `neighbours` (absolute positions) and returns its curvatures at the
/// point of the surface nearest `at`; `None` with fewer than [`MIN_NEIGHBOURS`] or a
/// degenerate (collinear) neighbourhood.
pub fn principal_curvatures(at: &Point3<f32>, neighbours: &[Point3<f32>]) -> Option<Curvatures> {
    if neighbours.len() < MIN_NEIGHBOURS {
        return None;
    }
    // Work in f64 relative to the query point: squares of millimetre offsets lose digits in f32.
    let rel: Vec<Vector3<f64>> = neighbours.iter().map(|p| (p - at).cast::<f64>()).collect();
    let n = rel.len() as f64;
    let mean = rel.iter().sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::<f64>::zeros();
    for r in &rel {
        let d = r - mean;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov / n);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    // Collinear points: the second-smallest spread is zero, no surface to fit.
    if eig.eigenvalues[order[1]] <= 1e-14 {
        return None;
    }
    let normal = eig.eigenvectors.column(order[0]).into_owned();
    let e1 = eig.eigenvectors.column(order[2]).into_owned();
    let e2 = normal.cross(&e1);
    // Fit in coordinates scaled by the neighbourhood's extent: the u⁴ sums are ~1e-10 in
    // metres and would drown in any regularisation next to the constant term's n.
    let extent = rel
        .iter()
        .map(|r| (r - mean).norm())
        .fold(0.0_f64, f64::max)
        .max(1e-9);
    let mut ata = Matrix6::<f64>::zeros();
    let mut atb = Vector6::<f64>::zeros();
    for r in &rel {
        let d = (r - mean) / extent;
        let (u, v, h) = (d.dot(&e1), d.dot(&e2), d.dot(&normal));
        let row = Vector6::new(u * u, u * v, v * v, u, v, 1.0);
        ata += row * row.transpose();
        atb += row * h;
    }
    ata += Matrix6::identity() * 1e-12;
    let coef = ata.cholesky()?.solve(&atb) / extent;
    let hessian = Matrix2::new(2.0 * coef[0], coef[1], coef[1], 2.0 * coef[2]);
    let ev = SymmetricEigen::new(hessian).eigenvalues;
    let (k1, k2) = if ev[0] >= ev[1] {
        (ev[0], ev[1])
    } else {
        (ev[1], ev[0])
    };
    (k1.is_finite() && k2.is_finite()).then_some(Curvatures {
        k1: k1 as f32,
        k2: k2 as f32,
    })
}

/// Fig. 2.15: keeps the fraction `phi_curv` of `items` with the lowest k_res (at least one
/// when any has a curvature); items without a curvature are dropped. Returns the kept
/// indices, lowest k_res first.
pub fn curvature_filter(k_res: &[Option<f32>], phi_curv: f32) -> Vec<usize> {
    let mut known: Vec<(usize, f32)> = k_res
        .iter()
        .enumerate()
        .filter_map(|(i, k)| k.map(|k| (i, k)))
        .collect();
    known.sort_by(|a, b| a.1.total_cmp(&b.1));
    let keep = keep_count(known.len(), phi_curv);
    known.truncate(keep);
    known.into_iter().map(|(i, _)| i).collect()
}

/// `ceil(phi · n)`, at least 1 when `n > 0`: a fraction of a small set never rounds to
/// nothing (Φ_nn, Φ_curv, Φ_ac).
pub fn keep_count(n: usize, phi: f32) -> usize {
    if n == 0 {
        return 0;
    }
    // The epsilon keeps 0.3 (0.300000012 in f32) of 10 at 3.
    ((phi as f64 * n as f64 - 1e-6).ceil() as usize).clamp(1, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patch(f: impl Fn(f32, f32) -> f32) -> Vec<Point3<f32>> {
        let mut pts = Vec::new();
        for i in -6..=6 {
            for j in -6..=6 {
                let (u, v) = (i as f32 * 0.0015, j as f32 * 0.0015);
                pts.push(Point3::new(u, v, f(u, v)));
            }
        }
        pts
    }

    #[test]
    fn a_plane_has_no_curvature() {
        let c = principal_curvatures(&Point3::origin(), &patch(|u, v| 0.1 * u + 0.2 * v)).unwrap();
        assert!(c.k_res() < 0.5, "{c:?}");
    }

    #[test]
    fn a_cylinder_of_radius_3_cm_has_one_curvature_of_33() {
        let r = 0.03_f32;
        let c = principal_curvatures(&Point3::origin(), &patch(|u, _| r - (r * r - u * u).sqrt()))
            .unwrap();
        let (big, small) = (c.k1.abs().max(c.k2.abs()), c.k1.abs().min(c.k2.abs()));
        assert!((big - 1.0 / r).abs() < 2.0, "{c:?}");
        assert!(small < 1.0, "{c:?}");
    }

    #[test]
    fn a_sphere_curves_both_ways_with_one_sign() {
        let r = 0.04_f32;
        let c = principal_curvatures(
            &Point3::origin(),
            &patch(|u, v| r - (r * r - u * u - v * v).sqrt()),
        )
        .unwrap();
        assert!(c.k1 * c.k2 > 0.0, "{c:?}");
        assert!(
            (c.k1.abs() - 25.0).abs() < 3.0 && (c.k2.abs() - 25.0).abs() < 3.0,
            "{c:?}"
        );
    }

    #[test]
    fn too_few_or_collinear_points_give_none() {
        assert!(principal_curvatures(&Point3::origin(), &patch(|_, _| 0.0)[..5]).is_none());
        let line: Vec<_> = (0..20)
            .map(|i| Point3::new(i as f32 * 0.001, 0.0, 0.0))
            .collect();
        assert!(principal_curvatures(&Point3::origin(), &line).is_none());
    }

    #[test]
    fn the_filter_keeps_the_flattest() {
        let k = [Some(3.0), None, Some(1.0), Some(2.0), Some(0.5)];
        assert_eq!(curvature_filter(&k, 0.5), vec![4, 2]);
        assert_eq!(curvature_filter(&[None, None], 0.8), Vec::<usize>::new());
        assert_eq!(keep_count(3, 0.1), 1);
    }
}
