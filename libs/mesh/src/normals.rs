//! Unoriented normals by k-nearest-neighbour PCA (kiddo's immutable k-d tree): the
//! eigenvector of the neighbourhood's covariance with the smallest eigenvalue.

use std::num::NonZeroUsize;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Normals (unit, unoriented) and the distance from each point to its k-th neighbour.
pub(crate) struct NormalEstimate {
    pub normals: Vec<[f32; 3]>,
    /// Distance (m) to the k-th nearest point (the point itself counts as the first).
    pub kth_distance: Vec<f32>,
}

/// k-NN PCA normals of `points` (finite, at least 3). A neighbourhood without a plane (all
/// points on one spot or on a line) gets the normal +z, which the orientation step may flip.
pub(crate) fn estimate(points: &[[f32; 3]], k: usize) -> Option<NormalEstimate> {
    let tree: ImmutableKdTree<f32, 3> = ImmutableKdTree::new_from_slice(points).ok()?;
    let k = NonZeroUsize::new(k.min(points.len()).max(1))?;
    let mut normals = Vec::with_capacity(points.len());
    let mut kth_distance = Vec::with_capacity(points.len());
    for p in points {
        let found = tree
            .query(p)
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute();
        kth_distance.push(found.last().map_or(0.0, |n| n.distance.sqrt()));
        let mut mean = Vector3::<f64>::zeros();
        for n in &found {
            let q = points[n.item as usize];
            mean += Vector3::new(q[0] as f64, q[1] as f64, q[2] as f64);
        }
        mean /= found.len() as f64;
        let mut cov = Matrix3::<f64>::zeros();
        for n in &found {
            let q = points[n.item as usize];
            let d = Vector3::new(q[0] as f64, q[1] as f64, q[2] as f64) - mean;
            cov += d * d.transpose();
        }
        normals.push(smallest_eigenvector(&cov).unwrap_or([0.0, 0.0, 1.0]));
    }
    Some(NormalEstimate {
        normals,
        kth_distance,
    })
}

/// The unit eigenvector of the smallest eigenvalue; `None` without a well-defined plane.
fn smallest_eigenvector(cov: &Matrix3<f64>) -> Option<[f32; 3]> {
    let trace = cov.trace();
    if trace.is_nan() || trace <= 0.0 {
        return None;
    }
    let eig = SymmetricEigen::new(*cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    // A line (two vanishing eigenvalues) has no normal.
    if eig.eigenvalues[order[1]] <= 1e-9 * trace {
        return None;
    }
    let n = eig.eigenvectors.column(order[0]);
    let len = n.norm();
    (len > 0.0).then(|| {
        [
            (n[0] / len) as f32,
            (n[1] / len) as f32,
            (n[2] / len) as f32,
        ]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_normals_are_perpendicular() {
        let points: Vec<[f32; 3]> = (0..400)
            .map(|i| {
                let (x, y) = ((i % 20) as f32 * 0.001, (i / 20) as f32 * 0.001);
                [x, y, 0.3 * x + 0.01]
            })
            .collect();
        let est = estimate(&points, 12).unwrap();
        let expected = Vector3::new(-0.3f32, 0.0, 1.0).normalize();
        for n in &est.normals {
            let d = Vector3::new(n[0], n[1], n[2]).dot(&expected).abs();
            assert!(d > 0.999, "{n:?}");
        }
        assert!(est.kth_distance.iter().all(|&d| d > 0.0 && d < 0.005));
    }

    #[test]
    fn a_line_has_no_normal() {
        let cov = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        assert!(smallest_eigenvector(&cov).is_none());
        assert!(smallest_eigenvector(&Matrix3::zeros()).is_none());
    }
}
