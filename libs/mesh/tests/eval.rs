//! Chamfer distance and F-score on meshes whose answers are known in closed form.

use cloud_io::TriangleMesh;
use mesh::{EvalConfig, evaluate, shapes};

fn config() -> EvalConfig {
    EvalConfig {
        samples: 20_000,
        ..EvalConfig::default()
    }
}

fn translated(mesh: &TriangleMesh, by: [f32; 3]) -> TriangleMesh {
    let mut m = mesh.clone();
    for v in &mut m.vertices {
        for a in 0..3 {
            v[a] += by[a];
        }
    }
    m
}

#[test]
fn a_mesh_against_itself_scores_zero_and_one() {
    let truth = shapes::cylinder([0.1, 0.2, 0.0], 0.04, 0.15, 64);
    let e = evaluate(&truth, &truth, &config()).unwrap();
    assert!(e.chamfer_mm < 1e-3, "{e:?}");
    assert!(e.hausdorff_mm < 1e-2, "{e:?}");
    for f in &e.fscores {
        assert_eq!((f.precision, f.recall, f.fscore), (1.0, 1.0, 1.0), "{f:?}");
    }
    assert_eq!(e.samples, 20_000);
}

#[test]
fn a_surface_offset_by_3_mm_is_3_mm_away() {
    // Concentric spheres 3 mm apart: every sample is 3 mm from the other surface.
    let truth = shapes::sphere([0.0, 0.0, 0.1], 0.05, 5);
    let offset = shapes::sphere([0.0, 0.0, 0.1], 0.053, 5);
    let e = evaluate(&offset, &truth, &config()).unwrap();
    assert!((e.chamfer_mm - 3.0).abs() < 0.05, "{e:?}");
    assert!((e.accuracy_mm - 3.0).abs() < 0.05 && (e.completeness_mm - 3.0).abs() < 0.05);
    let (f5, f10) = (e.at(5.0).unwrap(), e.at(10.0).unwrap());
    assert_eq!(f5.fscore, 1.0, "{f5:?}");
    assert_eq!(f10.fscore, 1.0, "{f10:?}");
    // At 2 mm nothing is close enough.
    let strict = evaluate(
        &offset,
        &truth,
        &EvalConfig {
            thresholds_m: vec![0.002],
            ..config()
        },
    )
    .unwrap();
    assert_eq!(strict.fscores[0].fscore, 0.0);
}

#[test]
fn a_cube_translated_by_3_mm() {
    // 10 cm cube moved 3 mm along x: the ±x faces are 3 mm off, the other four coincide but
    // for a 3 mm strip (mean 1.5 mm there): Chamfer ≈ (2·3 + 4·0.03·1.5) / 6 ≈ 1.03 mm, less
    // a little near the ±x faces' edges.
    let truth = shapes::cuboid([0.0, 0.0, 0.05], [0.1, 0.1, 0.1]);
    let moved = translated(&truth, [0.003, 0.0, 0.0]);
    let e = evaluate(&moved, &truth, &config()).unwrap();
    assert!(e.chamfer_mm > 0.9 && e.chamfer_mm < 1.1, "{e:?}");
    assert!((e.hausdorff_mm - 3.0).abs() < 0.01, "{e:?}");
    let (f5, f10) = (e.at(5.0).unwrap(), e.at(10.0).unwrap());
    assert_eq!((f5.fscore, f10.fscore), (1.0, 1.0));
    // The ±x faces (a third of the area) are 3 mm away: beyond a 2.5 mm threshold.
    let e = evaluate(
        &moved,
        &truth,
        &EvalConfig {
            thresholds_m: vec![0.0025],
            ..config()
        },
    )
    .unwrap();
    let f = e.fscores[0];
    assert!((f.precision - 0.68).abs() < 0.03, "{f:?}");
    assert!((f.recall - 0.68).abs() < 0.03, "{f:?}");
}

#[test]
fn a_mesh_scaled_twice_scores_poorly() {
    // r = 5 cm against r = 10 cm, same centre: every sample is 50 mm off.
    let truth = shapes::sphere([0.0, 0.0, 0.0], 0.05, 4);
    let mut doubled = truth.clone();
    for v in &mut doubled.vertices {
        *v = v.map(|x| 2.0 * x);
    }
    let e = evaluate(&doubled, &truth, &config()).unwrap();
    assert!((e.chamfer_mm - 50.0).abs() < 0.2, "{e:?}");
    for f in &e.fscores {
        assert_eq!(f.fscore, 0.0, "{f:?}");
    }
}

#[test]
fn precision_and_recall_keep_their_directions() {
    // The reconstruction has the object plus a spurious cube of the same area far away:
    // precision 1/2 (half its surface is not on the truth), recall 1, F = 2/3.
    let truth = shapes::cuboid([0.0, 0.0, 0.05], [0.1, 0.1, 0.1]);
    let blob = translated(&truth, [1.0, 0.0, 0.0]);
    let mut reconstruction = truth.clone();
    let offset = reconstruction.vertices.len() as u32;
    reconstruction.vertices.extend(&blob.vertices);
    reconstruction
        .triangles
        .extend(blob.triangles.iter().map(|t| t.map(|i| i + offset)));
    let e = evaluate(&reconstruction, &truth, &config()).unwrap();
    let f5 = e.at(5.0).unwrap();
    assert!((f5.precision - 0.5).abs() < 0.02, "{f5:?}");
    assert_eq!(f5.recall, 1.0);
    assert!((f5.fscore - 2.0 / 3.0).abs() < 0.02, "{f5:?}");
    // And the other way round.
    let e = evaluate(&truth, &reconstruction, &config()).unwrap();
    let f5 = e.at(5.0).unwrap();
    assert_eq!(f5.precision, 1.0);
    assert!((f5.recall - 0.5).abs() < 0.02, "{f5:?}");
}

#[test]
fn sampling_is_seeded() {
    let a = shapes::sphere([0.0; 3], 0.05, 3);
    let b = shapes::sphere([0.001, 0.0, 0.0], 0.05, 3);
    let c = config();
    assert_eq!(evaluate(&a, &b, &c).unwrap(), evaluate(&a, &b, &c).unwrap());
    let other = evaluate(&a, &b, &EvalConfig { seed: 9, ..c }).unwrap();
    assert_ne!(other, evaluate(&a, &b, &config()).unwrap());
}
