//! `autodidact register` on simulated Kinect views written to files: the `--poses` JSON
//! (one object per view, in the order given: `view`, `rotation` [x, y, z, w],
//! `translation` [x, y, z]), the recovered turns against the truth, the merged PCD, PLY
//! views with a `range_grid` element (classic Stanford range scans) in ascii and binary,
//! and refusals naming what is wrong.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Output;

use autodidact_tests::*;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use shared_types::PointXYZRGB;
use sim::kinect::KinectConfig;
use sim::render::{KinectSim, RenderItem};
use sim::scene::{Table, TableKind};

/// The vertical axis the object turns about (base frame), 5 mm beside its centre.
const PIVOT: [f64; 2] = [0.755, 0.016];
const CAMERA: &str = "0,0,1.1";

fn rotation_about_pivot(angle: f64) -> Isometry3<f64> {
    let c = Vector3::new(PIVOT[0], PIVOT[1], 0.5);
    let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle);
    Isometry3::from_parts(Translation3::from(c - r * c), r)
}

/// The object points of one simulated Kinect view of a 6 × 9 × 12 cm box on the table at
/// x = 0.75 m, turned by `angle` (rad) about the pivot (base frame, default camera).
fn view(angle: f64, k: u64) -> Vec<PointXYZRGB> {
    let table = Table {
        kind: TableKind::Box,
        top_z_m: 0.5,
        center_m: [0.9, 0.0],
        size_m: [1.0, 1.2],
        thickness_m: 0.04,
        color: 0x00b4_a082,
    };
    let table_mesh = table.mesh();
    let object = sim::primitives::box_mesh([0.06, 0.09, 0.12]).unwrap();
    let base = Isometry3::from_parts(
        Translation3::new(0.75f32, 0.02, 0.5),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
    );
    let items = [
        RenderItem {
            mesh: &table_mesh,
            pose: Isometry3::identity(),
            label: 0,
            color: table.color,
        },
        RenderItem {
            mesh: &object,
            pose: rotation_about_pivot(angle).cast::<f32>() * base,
            label: 1,
            color: 0x00c0_4040,
        },
    ];
    let frame = KinectSim::new(KinectConfig::default(), 40 + k).render(&items);
    frame
        .cloud
        .points
        .iter()
        .zip(&frame.labels)
        .filter(|(p, l)| **l == 1 && p.is_finite())
        .map(|(p, _)| *p)
        .collect()
}

fn write_pcd(path: &Path, points: &[PointXYZRGB]) {
    let mut cloud = cloud_io::PointCloud::unorganized(points.to_vec());
    cloud.has_color = false;
    cloud_io::pcd::write(path, &cloud, cloud_io::pcd::Encoding::Binary).unwrap();
}

/// A PLY in the layout of the Stanford range scans: the vertices, then a `range_grid`
/// element (one list per grid cell: empty, or the index of the vertex seen there).
fn write_range_grid_ply(path: &Path, points: &[PointXYZRGB], binary: bool) {
    let (cols, rows) = (64usize, points.len().div_ceil(64) + 1);
    let mut f = std::fs::File::create(path).unwrap();
    let format = if binary {
        "binary_little_endian"
    } else {
        "ascii"
    };
    write!(
        f,
        "ply\nformat {format} 1.0\nobj_info num_cols {cols}\nobj_info num_rows {rows}\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         element range_grid {}\nproperty list uchar int vertex_indices\nend_header\n",
        points.len(),
        cols * rows
    )
    .unwrap();
    // Every third cell empty, the others hold the next vertex.
    let mut cells = Vec::new();
    let mut next = 0usize;
    for cell in 0..cols * rows {
        if cell % 3 == 2 || next >= points.len() {
            cells.push(None);
        } else {
            cells.push(Some(next as i32));
            next += 1;
        }
    }
    // Vertices beyond the grid's cells are simply not in the grid (allowed by the format).
    if binary {
        for p in points {
            for v in [p.x, p.y, p.z] {
                f.write_all(&v.to_le_bytes()).unwrap();
            }
        }
        for c in &cells {
            match c {
                None => f.write_all(&[0u8]).unwrap(),
                Some(i) => {
                    f.write_all(&[1u8]).unwrap();
                    f.write_all(&i.to_le_bytes()).unwrap();
                }
            }
        }
    } else {
        for p in points {
            writeln!(f, "{} {} {}", p.x, p.y, p.z).unwrap();
        }
        for c in &cells {
            match c {
                None => writeln!(f, "0").unwrap(),
                Some(i) => writeln!(f, "1 {i}").unwrap(),
            }
        }
    }
}

fn centroid(points: &[PointXYZRGB]) -> Point3<f64> {
    let s = points
        .iter()
        .map(|p| Vector3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z)))
        .sum::<Vector3<f64>>();
    Point3::from(s / points.len() as f64)
}

/// The arm turned the object by 45° each time (so `--angles` is needed: the default
/// would be k · 90°), the truth off by up to 4°.
const NOMINAL: [f64; 4] = [0.0, 45.0, 90.0, 135.0];
const ANGLES: &str = "0,45,90,135";
const TRUTH: [f64; 4] = [0.0, 48.5, 86.8, 136.9];

struct Views {
    dir: TempDir,
    files: Vec<PathBuf>,
    clouds: Vec<Vec<PointXYZRGB>>,
}

fn views(test: &str, ply: bool) -> Views {
    let dir = TempDir::new(test);
    let mut files = Vec::new();
    let mut clouds = Vec::new();
    for (k, deg) in TRUTH.iter().enumerate() {
        let points = view(deg.to_radians(), k as u64);
        let file = match (ply, k) {
            (true, 1) => {
                let f = dir.path().join("view1_ascii.ply");
                write_range_grid_ply(&f, &points, false);
                f
            }
            (true, 2) => {
                let f = dir.path().join("view2_binary.ply");
                write_range_grid_ply(&f, &points, true);
                f
            }
            _ => {
                let f = dir.path().join(format!("view{k}.pcd"));
                write_pcd(&f, &points);
                f
            }
        };
        files.push(file);
        clouds.push(points);
    }
    Views { dir, files, clouds }
}

fn register(v: &Views, extra: &[&str]) -> (Output, PathBuf, PathBuf) {
    let out = v.dir.path().join("merged.pcd");
    let poses = v.dir.path().join("poses.json");
    let mut args: Vec<String> = vec!["register".into()];
    args.extend(v.files.iter().map(|f| f.display().to_string()));
    args.extend(
        [
            "--angles",
            ANGLES,
            "--camera",
            CAMERA,
            "--out",
            out.to_str().unwrap(),
            "--poses",
            poses.to_str().unwrap(),
        ]
        .map(String::from),
    );
    args.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    (run_autodidact(&refs), out, poses)
}

/// Checks the poses file against the truth; returns the worst rotation error (deg) and the
/// worst shift of a view's centroid (mm).
fn check_poses(v: &Views, poses: &Path) -> (f64, f64) {
    let text = std::fs::read_to_string(poses).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let entries = json.as_array().expect("an array");
    assert_eq!(entries.len(), v.files.len());
    let mut worst = (0.0f64, 0.0f64);
    for (k, e) in entries.iter().enumerate() {
        let keys: Vec<&String> = e.as_object().unwrap().keys().collect();
        assert_eq!(keys.len(), 3, "{e}");
        assert_eq!(
            e["view"].as_str().unwrap(),
            v.files[k].display().to_string()
        );
        let r: Vec<f64> = e["rotation"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let t: Vec<f64> = e["translation"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!((r.len(), t.len()), (4, 3), "{e}");
        let q = UnitQuaternion::from_quaternion(Quaternion::new(r[3], r[0], r[1], r[2]));
        let pose = Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), q);
        let truth = rotation_about_pivot(-(TRUTH[k] - TRUTH[0]).to_radians());
        let c = centroid(&v.clouds[k]);
        let rot = (truth.inverse() * pose).rotation.angle().to_degrees();
        let shift = (pose * c - truth * c).norm() * 1e3;
        println!("view {k}: rotation error {rot:.3}°, centroid shift {shift:.2} mm");
        worst.0 = worst.0.max(rot);
        worst.1 = worst.1.max(shift);
    }
    let first = &entries[0];
    assert_eq!(
        first["rotation"].as_array().unwrap()[3].as_f64(),
        Some(1.0),
        "the first view is the frame: {first}"
    );
    worst
}

#[test]
fn register_writes_poses_and_the_merged_cloud() {
    let v = views("register_cli_pcd", false);
    let (o, out, poses) = register(&v, &["--json"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    println!("{}", serde_json::to_string_pretty(&summary).unwrap());
    let found: Vec<f64> = summary["views"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["found_deg"].as_f64().unwrap())
        .collect();
    for (k, f) in found.iter().enumerate() {
        assert!(
            (f - TRUTH[k]).abs() < 1.0,
            "view {k}: found {f:.2}°, true {}",
            TRUTH[k]
        );
        assert_eq!(
            summary["views"][k]["nominal_deg"].as_f64(),
            Some(NOMINAL[k])
        );
    }
    let (rot, shift) = check_poses(&v, &poses);
    assert!(rot <= 1.0, "rotation error {rot:.3}°");
    assert!(shift <= 3.0, "translation error {shift:.2} mm");
    let merged = cloud_io::read_cloud(&out).unwrap();
    assert_eq!(
        merged.len() as u64,
        summary["merged_points"].as_u64().unwrap()
    );
    assert!(merged.len() > 3000, "{} merged points", merged.len());

    // The thesis alone is worse, and the text summary names every view.
    let (o, _, poses) = register(&v, &["--thesis-only"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for f in &v.files {
        assert!(text.contains(&f.display().to_string()), "{text}");
    }
    assert!(text.contains("no refinement"), "{text}");
    let (thesis_rot, thesis_shift) = check_poses(&v, &poses);
    println!("thesis only: {thesis_rot:.3}° {thesis_shift:.2} mm");
    assert!(thesis_rot > rot && thesis_shift > shift);
}

#[test]
fn ply_views_with_a_range_grid_load() {
    let v = views("register_cli_ply", true);
    // The reader on its own: the grid is skipped, every vertex kept, in ascii and binary.
    for k in [1, 2] {
        let c = cloud_io::read_cloud(&v.files[k]).unwrap();
        assert_eq!(c.len(), v.clouds[k].len(), "{}", v.files[k].display());
        assert!(
            c.points
                .iter()
                .zip(&v.clouds[k])
                .all(|(a, b)| (a.x, a.y, a.z) == (b.x, b.y, b.z))
        );
    }
    let (o, _, poses) = register(&v, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (rot, shift) = check_poses(&v, &poses);
    assert!(rot <= 1.0 && shift <= 3.0, "{rot:.3}° {shift:.2} mm");
}

#[test]
fn bad_input_is_refused_with_the_reason() {
    let v = views("register_cli_bad", false);
    let out = v.dir.path().join("m.pcd");
    let files: Vec<String> = v.files.iter().map(|f| f.display().to_string()).collect();
    let expect_failure = |args: &[&str], needle: &str| {
        let o = run_autodidact(args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    };
    let o = out.to_str().unwrap();
    expect_failure(
        &[
            "register", &files[0], &files[1], &files[2], "--angles", "0,90", "--out", o,
        ],
        "2 nominal angles for 3 views",
    );
    expect_failure(
        &["register", &files[0], "--out", o],
        "registration needs at least 2 views, got 1",
    );
    let missing = v.dir.path().join("nope.pcd");
    let missing = missing.to_str().unwrap();
    expect_failure(&["register", &files[0], missing, "--out", o], missing);
    // A view of NaN points only.
    let nan = v.dir.path().join("nan.pcd");
    write_pcd(&nan, &[PointXYZRGB::new(f32::NAN, 0.0, 0.0, 0); 500]);
    let nan = nan.to_str().unwrap();
    expect_failure(
        &["register", &files[0], nan, "--camera", CAMERA, "--out", o],
        &format!("view 1 ({nan}): the cloud has 0 finite points of 500"),
    );
    expect_failure(
        &[
            "register", &files[0], &files[1], "--angles", "0,abc", "--out", o,
        ],
        "--angles: \"abc\" is not a number",
    );
}
