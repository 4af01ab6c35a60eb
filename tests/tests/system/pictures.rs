//! `autodidact pictures` as a user runs it: a simulated Kinect frame into the four stage
//! pictures, a reconstructed model into its views and mesh pictures; the PNGs decode, show
//! what they should (cluster colours, the gripper), come out the same twice; bad inputs are
//! refused naming the file.

use std::f64::consts::TAU;
use std::path::Path;

use autodidact_tests::*;
use shared_types::PointXYZRGB;
use shared_types::session::{ArmSnapshot, Manifest, SessionState, Turn, ViewEntry};

const FRAME_PICTURES: [&str; 4] = [
    "1-raw.png",
    "2-segmented.png",
    "3-tracked.png",
    "4-grasp.png",
];

fn decode(path: &Path) -> render::Image {
    render::png_file::read(path)
        .unwrap_or_else(|e| panic!("{e}"))
        .image
}

/// The pictures' gripper magenta (200, 60, 200) under any shading: red and blue alike, green
/// well below both.
fn gripper_like(p: [u8; 3]) -> bool {
    let [r, g, b] = p.map(i32::from);
    r >= 50 && b >= 50 && (r - b).abs() <= 12 && 2 * g < r.min(b)
}

#[test]
fn a_simulated_frame_gives_four_pictures_with_clusters_and_the_gripper() {
    let dir = TempDir::new("pictures_frame");
    let frame = dir.path().join("frame.pcd");
    let scene = repo_config_dir().join("scenes/table_arm.toml");
    let o = run_autodidact(&[
        "sim",
        "render",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        frame.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let out = dir.path().join("pictures");
    let args = |out: &Path| {
        vec![
            "pictures".to_string(),
            "frame".into(),
            frame.display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "--size".into(),
            "640x480".into(),
            "--json".into(),
        ]
    };
    let a = args(&out);
    let v = autodidact_json(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let pictures = v["pictures"].as_array().expect("pictures");
    assert_eq!(pictures.len(), 4, "{v}");
    assert_eq!(v["grasp"]["verdict"], "graspable", "{v}");
    assert!(
        v["tracked"]["full_resolution_points"].as_u64().unwrap() > 500,
        "{v}"
    );
    for (p, name) in pictures.iter().zip(FRAME_PICTURES) {
        let file = out.join(name);
        assert_eq!(p["file"], file.display().to_string());
        assert_eq!(
            p["bytes"].as_u64().unwrap(),
            std::fs::metadata(&file).unwrap().len()
        );
        assert!(p["points"].as_u64().unwrap() > 0, "{name}: {p}");
        let img = decode(&file);
        assert_eq!((img.width, img.height), (640, 480), "{name}");
    }
    assert!(
        pictures[3]["triangles"].as_u64().unwrap() >= 36,
        "palm and two jaws"
    );

    // The block is cluster 1: its label colour (drawn unshaded) covers a good part of 2.
    let segmented = decode(&out.join("2-segmented.png"));
    let cluster = render::colour::label_colour(1);
    let n = segmented.pixels().filter(|p| *p == cluster).count();
    assert!(n > 300, "{n} pixels of cluster 1's colour");
    let raw = decode(&out.join("1-raw.png"));
    assert_eq!(
        raw.pixels().filter(|p| *p == cluster).count(),
        0,
        "raw shows the cloud's own colours"
    );
    let grasp = decode(&out.join("4-grasp.png"));
    let n = grasp.pixels().filter(|p| gripper_like(*p)).count();
    assert!(n > 2000, "{n} gripper-coloured pixels");
    assert_eq!(segmented.pixels().filter(|p| gripper_like(*p)).count(), 0);

    // Same frame, same bytes.
    let again = dir.path().join("again");
    let a = args(&again);
    autodidact_json(&a.iter().map(String::as_str).collect::<Vec<_>>());
    for name in FRAME_PICTURES {
        assert!(
            std::fs::read(out.join(name)).unwrap() == std::fs::read(again.join(name)).unwrap(),
            "{name} differs between two runs"
        );
    }
}

/// Box half-sizes (m), where it stands (x, y on the table at z = 0.5) and the camera.
const HALF: [f64; 3] = [0.025, 0.04, 0.05];
const AT: [f64; 2] = [0.45, -0.2];
const CAMERA: [f64; 3] = [0.0, 0.0, 1.1];

/// What the camera sees of the box turned by `angle` about its vertical axis: the faces
/// turned towards it (no bottom), on a 2 mm lattice.
fn box_view(angle: f64) -> Vec<PointXYZRGB> {
    let (s, c) = angle.sin_cos();
    let to_world = |p: [f64; 3]| {
        [
            AT[0] + c * p[0] - s * p[1],
            AT[1] + s * p[0] + c * p[1],
            0.5 + HALF[2] + p[2],
        ]
    };
    let mut points = Vec::new();
    // Faces as (normal axis, sign); the bottom (z, −1) stands on the table.
    for (axis, sign) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0)] {
        let mut n = [0.0; 3];
        n[axis] = sign;
        let centre = to_world([n[0] * HALF[0], n[1] * HALF[1], n[2] * HALF[2]]);
        let nw = [c * n[0] - s * n[1], s * n[0] + c * n[1], n[2]];
        let towards: f64 = (0..3).map(|k| nw[k] * (CAMERA[k] - centre[k])).sum();
        if towards <= 0.0 {
            continue;
        }
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let steps = |k: usize| (2.0 * HALF[k] / 0.002) as i32;
        for i in 0..=steps(u) {
            for j in 0..=steps(v) {
                let mut p = [0.0; 3];
                p[axis] = sign * HALF[axis];
                p[u] = -HALF[u] + f64::from(i) * 0.002;
                p[v] = -HALF[v] + f64::from(j) * 0.002;
                let w = to_world(p);
                points.push(PointXYZRGB::new(
                    w[0] as f32,
                    w[1] as f32,
                    w[2] as f32,
                    0x00E0A020,
                ));
            }
        }
    }
    points
}

/// A complete session of `n` views of the box turned by 2π/n each time about its axis, as
/// the supervisor's view store writes it.
fn write_session(session: &Path, n: u32) {
    std::fs::create_dir_all(session).unwrap();
    let mut views = Vec::new();
    for k in 0..n {
        let angle = f64::from(k) * TAU / f64::from(n);
        let points = box_view(angle);
        let low: Vec<PointXYZRGB> = points.iter().step_by(4).copied().collect();
        let (full, low_name) = (
            format!("view_{:02}_full.pcd", k + 1),
            format!("view_{:02}_low.pcd", k + 1),
        );
        for (name, pts) in [(&full, &points), (&low_name, &low)] {
            cloud_io::pcd::write(
                &session.join(name),
                &cloud_io::PointCloud::unorganized(pts.clone()),
                cloud_io::pcd::Encoding::Binary,
            )
            .unwrap();
        }
        views.push(ViewEntry {
            index: k + 1,
            nominal_angle_rad: angle,
            capture_stamp_ns: u64::from(k),
            cloud_sequence: u64::from(k),
            stored_unix_ns: 0,
            full,
            low: low_name,
            full_points: points.len(),
            low_points: low.len(),
            centroid_m: [AT[0] as f32, AT[1] as f32, 0.55],
            arm: ArmSnapshot::default(),
            turn: (k > 0).then_some(Turn {
                goal_id: u64::from(k),
                about_m: [AT[0], AT[1], 0.55],
                angle_rad: TAU / f64::from(n),
            }),
            table_plane: Some([0.0, 0.0, 1.0, -0.5]),
        });
    }
    let m = Manifest {
        session: session.file_name().unwrap().to_string_lossy().into_owned(),
        state: SessionState::Complete,
        views_total: n,
        camera_position_m: CAMERA,
        track_id: 1,
        views,
        reason: String::new(),
        model: String::new(),
        pending_goal: None,
    };
    std::fs::write(
        session.join(shared_types::session::MANIFEST_FILE),
        serde_json::to_string_pretty(&m).unwrap(),
    )
    .unwrap();
}

#[test]
fn a_reconstructed_model_gives_view_and_mesh_pictures() {
    let dir = TempDir::new("pictures_model");
    let session = dir.path().join("library/sessions/box");
    write_session(&session, 6);
    let r = autodidact_json(&["reconstruct", session.to_str().unwrap(), "--json"]);
    let model = r["model_dir"].as_str().expect("model_dir").to_string();

    let out = dir.path().join("pictures");
    let v = autodidact_json(&[
        "pictures",
        "model",
        &model,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["views"], 6, "{v}");
    let names: Vec<&str> = v["pictures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["file"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 3, "{v}");
    for name in ["5-views.png", "5-views-top.png", "6-mesh.png"] {
        let file = out.join(name);
        assert!(names.contains(&file.to_str().unwrap()), "{name}: {v}");
        let img = decode(&file);
        assert_eq!((img.width, img.height), (800, 600));
    }
    // One colour per view: every view's label colour is in the picture.
    let views = decode(&out.join("5-views.png"));
    for k in 1..=6 {
        let c = render::colour::label_colour(k);
        assert!(views.pixels().any(|p| p == c), "view {k}'s colour missing");
    }
    assert!(v["mesh_triangles"].as_u64().unwrap() > 12, "{v}");
    // The shaded mesh: many grey-blue shades, no view colours.
    let mesh = decode(&out.join("6-mesh.png"));
    let shaded = mesh
        .pixels()
        .filter(|p| p[2] > p[0] && p[2] >= p[1] && *p != [250, 250, 250])
        .count();
    assert!(shaded > 5000, "{shaded} mesh pixels");

    // Without the session folder: the merged cloud instead of the views.
    std::fs::remove_dir_all(&session).unwrap();
    let v = autodidact_json(&[
        "pictures",
        "model",
        &model,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        v["session"].is_null() && v["view_points"].as_u64().unwrap() > 1000,
        "{v}"
    );
}

#[test]
fn bad_inputs_are_refused_naming_the_file() {
    let dir = TempDir::new("pictures_refuse");
    let out = dir.path().join("out");
    let missing = dir.path().join("missing.pcd");
    let garbage = dir.path().join("garbage.pcd");
    std::fs::write(&garbage, b"this is not a point cloud\n").unwrap();
    // `pictures KIND INPUT --out OUT EXTRA…`, which must fail; its stderr.
    let refused = |kind: &str, input: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["pictures", kind, input.to_str().unwrap(), "--out"];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        let o = run_autodidact(&args);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(!err.contains("panicked"), "{err}");
        err
    };
    for input in [&missing, &garbage] {
        let err = refused("frame", input, &[]);
        assert!(
            err.contains(input.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
    }
    let err = refused("model", dir.path(), &[]);
    assert!(err.contains("model.json"), "{err}");
    std::fs::write(dir.path().join("model.json"), b"{\"session\": 1}").unwrap();
    let err = refused("model", dir.path(), &[]);
    assert!(
        err.contains("model.json") && err.contains("not a model record"),
        "{err}"
    );
    let err = refused("frame", &garbage, &["--size", "big"]);
    assert!(err.contains("--size"), "{err}");
}
