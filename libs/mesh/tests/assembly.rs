//! Mesh assembly on clouds sampled from known shapes with 1 mm noise: watertight, outward,
//! and within the targets (Chamfer ≤ 2 mm, F-score@5 mm ≥ 0.95) against the shape.

mod common;

use cloud_io::TriangleMesh;
use mesh::{EvalConfig, MeshConfig, MeshError, assemble, evaluate, shapes};
use nalgebra::{Point3, Vector3};

const SAMPLES: usize = 20_000;

fn eval_config() -> EvalConfig {
    EvalConfig {
        samples: SAMPLES,
        ..EvalConfig::default()
    }
}

/// Meshes `points`, checks the result is watertight and outward, and scores it against
/// `truth`; prints the figures.
fn mesh_and_score(name: &str, points: &[Point3<f32>], truth: &TriangleMesh) -> (f64, f64) {
    let out = assemble(points, &MeshConfig::default()).unwrap();
    let r = &out.report;
    assert!(out.report.watertight, "{name}: {:?}", r.topology);
    assert_eq!(mesh::check(&out.mesh), r.topology);
    assert_eq!(r.topology.components, 1, "{name}: {:?}", r.topology);
    assert_eq!(
        r.topology.euler_characteristic, 2,
        "{name}: {:?}",
        r.topology
    );
    let truth_volume = mesh::topology::signed_volume(truth);
    assert!(
        (r.volume_m3 - truth_volume).abs() < 0.05 * truth_volume,
        "{name}: volume {} vs {truth_volume}",
        r.volume_m3
    );
    let e = evaluate(&out.mesh, truth, &eval_config()).unwrap();
    let f5 = e.at(5.0).unwrap();
    println!(
        "{name}: {} points -> {} triangles ({} extracted), Chamfer {:.3} mm (acc {:.3}, comp {:.3}), F@5 {:.4} (P {:.4} R {:.4}), F@10 {:.4}, {:.0} ms",
        r.points,
        r.topology.triangles,
        r.extracted_triangles,
        e.chamfer_mm,
        e.accuracy_mm,
        e.completeness_mm,
        f5.fscore,
        f5.precision,
        f5.recall,
        e.at(10.0).unwrap().fscore,
        r.total_ms
    );
    (e.chamfer_mm, f5.fscore)
}

fn assert_targets(name: &str, (chamfer, f5): (f64, f64)) {
    assert!(chamfer <= 2.0, "{name}: Chamfer {chamfer:.3} mm");
    assert!(f5 >= 0.95, "{name}: F@5mm {f5:.4}");
}

#[test]
fn a_noisy_sphere_meshes_watertight_and_close() {
    let truth = shapes::sphere([0.02, -0.01, 0.55], 0.05, 4);
    let points = common::noisy(&common::all_around(&truth, 30_000, 1), 0.001, 2);
    assert_targets("sphere", mesh_and_score("sphere", &points, &truth));
}

#[test]
fn a_noisy_box_meshes_watertight_and_close() {
    let truth = shapes::cuboid([0.7, 0.0, 0.55], [0.06, 0.12, 0.1]);
    let points = common::noisy(&common::all_around(&truth, 30_000, 3), 0.001, 4);
    assert_targets("box", mesh_and_score("box", &points, &truth));
}

#[test]
fn a_noisy_cylinder_meshes_watertight_and_close() {
    let truth = shapes::cylinder([0.0, 0.3, 0.5], 0.033, 0.1, 128);
    let points = common::noisy(&common::all_around(&truth, 30_000, 5), 0.001, 6);
    assert_targets("cylinder", mesh_and_score("cylinder", &points, &truth));
}

#[test]
fn open_bottom_clouds_are_closed_flat() {
    for (name, truth) in [
        (
            "box, open bottom",
            shapes::cuboid([0.0, 0.0, 0.05], [0.08, 0.05, 0.1]),
        ),
        (
            "cylinder, open bottom",
            shapes::cylinder([0.0, 0.0, 0.0], 0.04, 0.15, 128),
        ),
    ] {
        let seen = common::open_bottom(&truth, 30_000, 7);
        // The bottom's share of the area is gone.
        let (lo, hi) = truth.bounding_box().unwrap();
        let bottom = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        let share = bottom / mesh::topology::surface_area(&truth) as f32;
        let missing = 1.0 - seen.len() as f32 / 30_000.0;
        assert!(
            missing > 0.7 * share && missing < 1.1 * share,
            "{name}: {missing} {share}"
        );
        let points = common::noisy(&seen, 0.001, 8);
        assert_targets(name, mesh_and_score(name, &points, &truth));
    }
}

#[test]
fn walls_that_stop_above_the_table_still_seal_the_bottom() {
    // An edge rounded under the object is never seen: here one long side's points stop 8 mm
    // above the table (more than the 6 mm hole closing) while the others reach down to it.
    let truth = shapes::cuboid([0.0, 0.0, 0.05], [0.06, 0.12, 0.1]);
    let seen: Vec<[f32; 3]> = common::open_bottom(&truth, 30_000, 17)
        .into_iter()
        .filter(|p| !(p[0] > 0.0299 && p[2] < 0.008))
        .collect();
    let points = common::noisy(&seen, 0.001, 18);
    let out = assemble(&points, &MeshConfig::default()).unwrap();
    let r = &out.report;
    assert!(r.watertight, "{:?}", r.topology);
    assert_eq!(r.topology.components, 1, "{:?}", r.topology);
    // Not a hollow shell: the interior is inside, the volume is the box's.
    assert!(r.ambiguous_normals < 100, "{}", r.ambiguous_normals);
    let volume = mesh::topology::signed_volume(&truth);
    assert!(
        (r.volume_m3 - volume).abs() < 0.05 * volume,
        "{} vs {volume}",
        r.volume_m3
    );
    let e = evaluate(&out.mesh, &truth, &eval_config()).unwrap();
    assert_targets(
        "box, one wall short",
        (e.chamfer_mm, e.at(5.0).unwrap().fscore),
    );
}

#[test]
fn nan_points_are_skipped_and_counted() {
    let truth = shapes::cuboid([0.0, 0.0, 0.05], [0.05, 0.05, 0.05]);
    let mut points = common::noisy(&common::all_around(&truth, 8_000, 9), 0.0005, 10);
    points.extend([
        Point3::new(f32::NAN, 0.0, 0.0),
        Point3::new(0.0, f32::INFINITY, 0.0),
    ]);
    let out = assemble(&points, &MeshConfig::default()).unwrap();
    assert_eq!(out.report.skipped_nonfinite, 2);
    assert_eq!(out.report.points, 8_000);
    assert!(out.report.watertight);
}

#[test]
fn stray_points_do_not_stretch_the_grid() {
    let truth = shapes::cuboid([0.0, 0.0, 0.05], [0.05, 0.05, 0.05]);
    let mut points = common::noisy(&common::all_around(&truth, 8_000, 13), 0.001, 14);
    points.extend([Point3::new(0.5, 0.5, 0.5), Point3::new(-0.4, 0.2, 0.3)]);
    let out = assemble(&points, &MeshConfig::default()).unwrap();
    assert_eq!(out.report.outliers, 2);
    assert_eq!(out.report.voxel_m, 0.002);
    assert!(
        out.report.grid.iter().all(|&n| n < 60),
        "{:?}",
        out.report.grid
    );
    assert!(out.report.watertight);
}

#[test]
fn given_normals_are_used() {
    let truth = shapes::sphere([0.0, 0.0, 0.2], 0.04, 4);
    let raw = common::all_around(&truth, 10_000, 15);
    // True normals, half of them pointing inwards: orientation is decided again.
    let normals: Vec<Vector3<f32>> = raw
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let n = Vector3::new(p[0], p[1], p[2] - 0.2).normalize();
            if i % 2 == 0 { n } else { -n }
        })
        .collect();
    let points = common::noisy(&raw, 0.001, 16);
    let out = mesh::assemble_with_normals(&points, &normals, &MeshConfig::default()).unwrap();
    assert!(out.report.watertight, "{:?}", out.report.topology);
    let e = evaluate(&out.mesh, &truth, &eval_config()).unwrap();
    assert!(e.chamfer_mm < 1.0, "{e:?}");
    let err = mesh::assemble_with_normals(&points, &normals[1..], &MeshConfig::default());
    assert_eq!(
        err.unwrap_err().to_string(),
        format!("{} normals for {} points", normals.len() - 1, points.len())
    );
}

#[test]
fn bad_clouds_are_refused_with_a_reason() {
    let c = MeshConfig::default();
    assert_eq!(assemble(&[], &c).unwrap_err(), MeshError::EmptyCloud);
    let nan = vec![Point3::new(f32::NAN, f32::NAN, f32::NAN); 500];
    let err = assemble(&nan, &c).unwrap_err();
    assert_eq!(
        err.to_string(),
        "too few finite points: 0 (need at least 50; 500 non-finite points skipped)"
    );
    let few: Vec<_> = (0..10)
        .map(|i| Point3::new(i as f32 * 0.01, 0.0, 0.0))
        .collect();
    assert!(matches!(
        assemble(&few, &c),
        Err(MeshError::TooFewPoints { finite: 10, .. })
    ));
    let same = vec![Point3::new(0.1, 0.2, 0.3); 100];
    let err = assemble(&same, &c).unwrap_err();
    assert!(matches!(err, MeshError::DegenerateCloud { .. }), "{err}");
    let line: Vec<_> = (0..100)
        .map(|i| Point3::new(i as f32 * 0.001, 0.0, 0.0))
        .collect();
    let err = assemble(&line, &c).unwrap_err();
    assert!(matches!(err, MeshError::DegenerateCloud { .. }), "{err}");
    let bad = MeshConfig {
        voxel_m: 0.0,
        ..MeshConfig::default()
    };
    let err = assemble(&line, &bad).unwrap_err().to_string();
    assert!(err.contains("voxel_m = 0.0: must be in"), "{err}");
}

#[test]
fn a_flat_patch_on_the_table_has_no_volume() {
    // Points only at the bottom cut (a sheet lying on the table): nothing inside, said so.
    let points: Vec<_> = (0..2500)
        .map(|i| Point3::new((i % 50) as f32 * 0.001, (i / 50) as f32 * 0.001, 0.0))
        .collect();
    let err = assemble(&points, &MeshConfig::default()).unwrap_err();
    assert!(matches!(err, MeshError::NoSurface { .. }), "{err}");
    assert!(err.to_string().starts_with("no surface found"), "{err}");
}

#[test]
fn the_triangle_budget_is_kept() {
    let truth = shapes::sphere([0.0, 0.0, 0.1], 0.05, 4);
    let points = common::noisy(&common::all_around(&truth, 20_000, 11), 0.001, 12);
    let c = MeshConfig {
        max_triangles: 2_000,
        ..MeshConfig::default()
    };
    let out = assemble(&points, &c).unwrap();
    assert!(
        out.report.topology.triangles <= 2_000,
        "{:?}",
        out.report.topology
    );
    assert!(out.report.watertight, "{:?}", out.report.topology);
}
