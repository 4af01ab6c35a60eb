//! How close a reconstructed mesh is to the truth: Chamfer distance and F-score.
//!
//! Both surfaces are sampled uniformly by area ([`EvalConfig::samples`] points each,
//! seeded). Each sample's distance is to the other mesh's **surface** (exact point-to-triangle
//! projection with parry3d's `TriMesh`, a BVH), not to the other sample set, so a mesh
//! against itself scores exactly 0 and the figures do not depend on the sample density.
//!
//! * accuracy: mean distance from the reconstruction's samples to the truth;
//! * completeness: mean distance from the truth's samples to the reconstruction;
//! * Chamfer distance: the mean of the two;
//! * precision(τ): the fraction of reconstruction samples within τ of the truth; recall(τ):
//!   the fraction of truth samples within τ of the reconstruction; F(τ) = 2PR / (P + R).

use cloud_io::TriangleMesh;
use parry3d::math::Vector;
use parry3d::query::PointQuery;
use serde::Serialize;

use crate::MeshError;
use crate::config::{EvalConfig, check};
use crate::sample::{sample_uniform, trimesh};

/// Precision, recall and F-score at one threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FScore {
    pub threshold_mm: f64,
    pub precision: f64,
    pub recall: f64,
    pub fscore: f64,
}

/// The comparison of a reconstruction with the truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshEval {
    /// Samples on each surface.
    pub samples: usize,
    /// Mean of accuracy and completeness (mm).
    pub chamfer_mm: f64,
    /// Mean distance reconstruction → truth (mm).
    pub accuracy_mm: f64,
    /// Mean distance truth → reconstruction (mm).
    pub completeness_mm: f64,
    /// Largest sample distance in either direction (mm).
    pub hausdorff_mm: f64,
    /// One entry per configured threshold, in order.
    pub fscores: Vec<FScore>,
}

impl MeshEval {
    /// The entry for threshold `mm` (within 1 µm).
    pub fn at(&self, mm: f64) -> Option<&FScore> {
        self.fscores
            .iter()
            .find(|f| (f.threshold_mm - mm).abs() < 1e-3)
    }
}

/// Compares `reconstruction` with `truth` (both in metres).
pub fn evaluate(
    reconstruction: &TriangleMesh,
    truth: &TriangleMesh,
    config: &EvalConfig,
) -> Result<MeshEval, MeshError> {
    check(config)?;
    let (what_r, what_t) = ("reconstructed mesh", "truth mesh");
    let tree_r = trimesh(reconstruction, what_r)?;
    let tree_t = trimesh(truth, what_t)?;
    let on_r = sample_uniform(reconstruction, config.samples, config.seed, what_r)?;
    let on_t = sample_uniform(truth, config.samples, config.seed.wrapping_add(1), what_t)?;
    let to_truth = distances(&on_r, &tree_t);
    let to_reconstruction = distances(&on_t, &tree_r);
    let mean = |d: &[f32]| d.iter().map(|&x| x as f64).sum::<f64>() / d.len() as f64;
    let within = |d: &[f32], t: f32| d.iter().filter(|&&x| x <= t).count() as f64 / d.len() as f64;
    let accuracy = mean(&to_truth);
    let completeness = mean(&to_reconstruction);
    let hausdorff = to_truth
        .iter()
        .chain(&to_reconstruction)
        .copied()
        .fold(0f32, f32::max);
    let fscores = config
        .thresholds_m
        .iter()
        .map(|&t| {
            let precision = within(&to_truth, t);
            let recall = within(&to_reconstruction, t);
            let fscore = if precision + recall > 0.0 {
                2.0 * precision * recall / (precision + recall)
            } else {
                0.0
            };
            FScore {
                threshold_mm: t as f64 * 1e3,
                precision,
                recall,
                fscore,
            }
        })
        .collect();
    Ok(MeshEval {
        samples: config.samples,
        chamfer_mm: 0.5 * (accuracy + completeness) * 1e3,
        accuracy_mm: accuracy * 1e3,
        completeness_mm: completeness * 1e3,
        hausdorff_mm: hausdorff as f64 * 1e3,
        fscores,
    })
}

/// Distance from each point to the surface of `mesh` (m).
fn distances(points: &[[f32; 3]], mesh: &parry3d::shape::TriMesh) -> Vec<f32> {
    points
        .iter()
        .map(|p| {
            // The unsigned distance: parry's `distance_to_local_point` is negative for points
            // it finds "inside" a non-solid mesh (e.g. exactly on it).
            let q = Vector::new(p[0], p[1], p[2]);
            (mesh.project_local_point(q, false).point - q).length()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    fn config(samples: usize) -> EvalConfig {
        EvalConfig {
            samples,
            ..EvalConfig::default()
        }
    }

    #[test]
    fn a_mesh_against_itself_is_perfect() {
        let s = shapes::sphere([0.0, 0.0, 0.1], 0.05, 3);
        let e = evaluate(&s, &s, &config(5000)).unwrap();
        assert!(e.chamfer_mm < 1e-3, "{e:?}");
        for f in &e.fscores {
            assert_eq!((f.precision, f.recall, f.fscore), (1.0, 1.0, 1.0));
        }
        assert!(e.at(5.0).is_some() && e.at(10.0).is_some() && e.at(7.0).is_none());
    }

    #[test]
    fn degenerate_meshes_are_refused_by_name() {
        let s = shapes::cuboid([0.0; 3], [0.1; 3]);
        let flat = TriangleMesh {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            triangles: vec![[0, 1, 2]],
            colors: None,
        };
        let err = evaluate(&flat, &s, &config(100)).unwrap_err().to_string();
        assert!(
            err.contains("reconstructed mesh: degenerate mesh") && err.contains("no area"),
            "{err}"
        );
        let mut nan = s.clone();
        nan.vertices[3][1] = f32::NAN;
        let err = evaluate(&s, &nan, &config(100)).unwrap_err().to_string();
        assert!(
            err.contains("truth mesh: degenerate mesh: vertex 3 is not finite"),
            "{err}"
        );
        let err = evaluate(&s, &s, &config(0)).unwrap_err().to_string();
        assert!(err.contains("samples"), "{err}");
    }
}
