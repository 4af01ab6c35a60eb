//! `autodidact mesh` and `autodidact eval-mesh` as a user runs them: a generated object cloud
//! (open bottom, 1 mm noise) meshed watertight and scored against its truth; the JSON keys
//! the issue names; refusals with the file named.

use std::path::Path;

use autodidact_tests::*;
use cloud_io::TriangleMesh;
use shared_types::PointXYZRGB;

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing or not a number: {v}"))
}

/// Box size (m) and its centre's x, y; it stands on z = 0.5.
const SIZE: [f32; 3] = [0.06, 0.1, 0.08];
const AT: [f32; 2] = [0.7, 0.05];

/// The box as 12 triangles, outward.
fn truth_box() -> TriangleMesh {
    let vertices = (0..8)
        .map(|c: u32| {
            let s = |a: u32| if c >> a & 1 == 1 { 0.5 } else { -0.5 };
            [
                AT[0] + s(0) * SIZE[0],
                AT[1] + s(1) * SIZE[1],
                0.5 + (s(2) + 0.5) * SIZE[2],
            ]
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    TriangleMesh::new(vertices, triangles).unwrap()
}

/// A deterministic, roughly Gaussian jitter of `sigma` (sum of uniforms).
fn jitter(state: &mut u64, sigma: f32) -> f32 {
    let mut sum = 0.0;
    for _ in 0..4 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        sum += (*state >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
    }
    // Four uniforms on [-0.5, 0.5] have variance 1/3.
    sum * sigma * 3f32.sqrt()
}

/// The box's top and four sides on a 1.5 mm lattice, no bottom (it stands on the table),
/// with ≈ 1 mm noise.
fn write_cloud(path: &Path) {
    let mut points = Vec::new();
    let mut state = 7u64;
    let step = 0.0015;
    let lo = [AT[0] - SIZE[0] / 2.0, AT[1] - SIZE[1] / 2.0, 0.5];
    let hi = [AT[0] + SIZE[0] / 2.0, AT[1] + SIZE[1] / 2.0, 0.5 + SIZE[2]];
    let mut push = |p: [f32; 3], state: &mut u64| {
        let q = p.map(|x| x + jitter(state, 0.001));
        points.push(PointXYZRGB::new(q[0], q[1], q[2], 0));
    };
    let n = |a: usize| ((hi[a] - lo[a]) / step) as usize;
    for i in 0..=n(0) {
        for j in 0..=n(1) {
            let (x, y) = (lo[0] + i as f32 * step, lo[1] + j as f32 * step);
            push([x, y, hi[2]], &mut state);
        }
    }
    for k in 0..=n(2) {
        let z = lo[2] + k as f32 * step;
        for i in 0..=n(0) {
            let x = lo[0] + i as f32 * step;
            push([x, lo[1], z], &mut state);
            push([x, hi[1], z], &mut state);
        }
        for j in 0..=n(1) {
            let y = lo[1] + j as f32 * step;
            push([lo[0], y, z], &mut state);
            push([hi[0], y, z], &mut state);
        }
    }
    // A few invalid points, as a merged cloud may carry.
    points.extend([PointXYZRGB::INVALID; 3]);
    cloud_io::pcd::write(
        path,
        &cloud_io::PointCloud::unorganized(points),
        cloud_io::pcd::Encoding::Binary,
    )
    .unwrap();
}

#[test]
fn mesh_then_eval_mesh_meet_the_targets_with_the_documented_keys() {
    let dir = TempDir::new("mesh_cli_box");
    let (cloud, out, truth) = (
        dir.path().join("box.pcd"),
        dir.path().join("box_mesh.ply"),
        dir.path().join("truth.ply"),
    );
    write_cloud(&cloud);
    cloud_io::ply::write_mesh(&truth, &truth_box(), cloud_io::ply::PlyEncoding::Ascii).unwrap();

    let m = autodidact_json(&[
        "mesh",
        cloud.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    for key in [
        "input",
        "output",
        "points",
        "skipped_nonfinite",
        "vertices",
        "triangles",
        "watertight",
        "boundary_edges",
        "non_manifold_edges",
        "components",
        "volume_cm3",
        "voxel_mm",
        "time_ms",
        "report",
    ] {
        assert!(m.get(key).is_some(), "{key} missing: {m}");
    }
    assert_eq!(m["watertight"], true, "{m}");
    assert_eq!(num(&m, "boundary_edges"), 0.0);
    assert_eq!(num(&m, "components"), 1.0);
    assert_eq!(num(&m, "skipped_nonfinite"), 3.0);
    assert_eq!(num(&m, "voxel_mm"), 2.0);
    let volume = (SIZE[0] * SIZE[1] * SIZE[2]) as f64 * 1e6;
    assert!(
        (num(&m, "volume_cm3") - volume).abs() < 0.05 * volume,
        "{m}"
    );
    // The file is what the summary says, and closed.
    let written = cloud_io::read_mesh(&out).unwrap();
    assert_eq!(written.triangles.len() as f64, num(&m, "triangles"));
    assert_eq!(written.vertices.len() as f64, num(&m, "vertices"));
    let (lo, hi) = written.bounding_box().unwrap();
    assert!(
        (lo[2] - 0.5).abs() < 0.004 && (hi[2] - 0.58).abs() < 0.004,
        "{lo:?} {hi:?}"
    );

    let e = autodidact_json(&[
        "eval-mesh",
        out.to_str().unwrap(),
        "--truth",
        truth.to_str().unwrap(),
        "--samples",
        "20000",
        "--json",
    ]);
    for key in [
        "chamfer_mm",
        "fscore_5mm",
        "fscore_10mm",
        "precision_5mm",
        "recall_5mm",
        "precision_10mm",
        "recall_10mm",
        "accuracy_mm",
        "completeness_mm",
        "hausdorff_mm",
        "samples",
        "seed",
        "time_ms",
    ] {
        assert!(e.get(key).is_some(), "{key} missing: {e}");
    }
    eprintln!(
        "box: Chamfer {:.3} mm, F@5mm {:.4}, F@10mm {:.4}",
        num(&e, "chamfer_mm"),
        num(&e, "fscore_5mm"),
        num(&e, "fscore_10mm")
    );
    assert!(num(&e, "chamfer_mm") <= 2.0, "{e}");
    assert!(num(&e, "chamfer_mm") > 0.05, "{e}");
    assert!(num(&e, "fscore_5mm") >= 0.95, "{e}");
    assert_eq!(num(&e, "fscore_10mm"), 1.0, "{e}");
    assert_eq!(num(&e, "samples"), 20000.0);

    // The truth against itself, text output.
    let o = run_autodidact(&[
        "eval-mesh",
        truth.to_str().unwrap(),
        "--truth",
        truth.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    assert!(
        text.starts_with("Chamfer 0.000 mm") && text.contains("F@5mm 1.0000"),
        "{text}"
    );
}

#[test]
fn bad_inputs_are_refused_naming_the_file() {
    let dir = TempDir::new("mesh_cli_bad");
    let missing = dir.path().join("missing.pcd");
    let out = dir.path().join("out.ply");
    let o = run_autodidact(&[
        "mesh",
        missing.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("missing.pcd: cannot read"), "{err}");

    let nan = dir.path().join("nan.pcd");
    cloud_io::pcd::write(
        &nan,
        &cloud_io::PointCloud::unorganized(vec![PointXYZRGB::INVALID; 200]),
        cloud_io::pcd::Encoding::Ascii,
    )
    .unwrap();
    let o = run_autodidact(&[
        "mesh",
        nan.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("nan.pcd: too few finite points: 0") && err.contains("200 non-finite"),
        "{err}"
    );

    let empty = dir.path().join("empty.pcd");
    cloud_io::pcd::write(
        &empty,
        &cloud_io::PointCloud::unorganized(vec![]),
        cloud_io::pcd::Encoding::Ascii,
    )
    .unwrap();
    let o = run_autodidact(&[
        "mesh",
        empty.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("empty.pcd: the point cloud is empty"), "{err}");

    let garbage = dir.path().join("garbage.ply");
    std::fs::write(&garbage, "not a ply file\n").unwrap();
    let o = run_autodidact(&[
        "eval-mesh",
        garbage.to_str().unwrap(),
        "--truth",
        garbage.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("garbage.ply"), "{err}");

    let o = run_autodidact(&["mesh", nan.to_str().unwrap(), "--out", "mesh.obj"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("give --out a .ply name"), "{err}");
}

#[test]
fn bench_mesh_reports_time_and_quality() {
    let v = autodidact_json(&[
        "bench", "mesh", "--points", "8000", "--repeat", "1", "--json",
    ]);
    for key in [
        "total_ms",
        "normals_ms",
        "field_ms",
        "extract_ms",
        "simplify_ms",
    ] {
        assert!(v[key]["p50"].as_f64().is_some(), "{key}: {v}");
    }
    assert_eq!(v["points"], 8000);
    assert_eq!(v["watertight"], true, "{v}");
    assert!(num(&v, "chamfer_mm") < 2.0, "{v}");
}
