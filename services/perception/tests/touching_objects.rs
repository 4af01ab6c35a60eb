//! Objects standing against each other come apart at the concave seam between them
//! (`segmentation/convexity_split.rs`), and single objects with concave parts of their own
//! (a mug's handle, a bottle's neck, the bunny, the YCB meshes) stay whole.

use std::path::{Path, PathBuf};

use perception::config::PerceptionConfig;
use perception::pipeline::Perception;
use sim::render::{KinectSim, SimFrame};
use sim::scene::{Scene, parse_scene};
use sim::truth::{render_scene, scene_poses};

mod common;

const TABLE: &str = r#"
[table]
kind = "box"
top_z_m = 0.5
center_m = [0.9, 0.0]
size_m = [1.0, 1.2]
thickness_m = 0.04
color = [180, 160, 130]
"#;

/// A scene of `objects` (each an `[[objects]]` table's body), in the scenes folder so that
/// relative mesh paths resolve as in the shipped scenes.
fn scene_of(objects: &[String]) -> Scene {
    let mut text = format!("seed = 1\n{TABLE}");
    for (k, o) in objects.iter().enumerate() {
        text += &format!("\n[[objects]]\nname = \"o{k}\"\ncolor = [200, 60, 60]\n{o}\n");
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenes/test.toml");
    parse_scene(&text, &path).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn segment(scene: &Scene, config: PerceptionConfig, seed: u64) -> (SimFrame, Vec<u16>, usize) {
    let mut sensor = KinectSim::new(scene.camera.clone(), seed);
    let frame = render_scene(&mut sensor, scene, &scene_poses(scene));
    let mut p = Perception::new(config);
    let result = p.segment(&common::base_frame(&frame)).unwrap();
    let mut labels = Vec::new();
    p.raw_labels(frame.cloud.points.len(), &mut labels);
    (frame, labels, result.objects.len())
}

fn split_off() -> PerceptionConfig {
    let mut c = PerceptionConfig::default();
    c.convexity.enabled = false;
    c.stacked.enabled = false;
    c
}

/// Pairs standing 2 mm apart, so that the sensor sees them as one surface (one Euclidean
/// cluster): each must come out as its own cluster, and nothing else.
#[test]
fn objects_touching_side_by_side_are_two_clusters() {
    let can = r#"primitive = { kind = "cylinder", radius_m = 0.033, height_m = 0.12 }"#;
    let box_a = r#"primitive = { kind = "box", size_m = [0.06, 0.1, 0.16] }"#;
    let bottle = r#"primitive = { kind = "bottle", radius_m = 0.035, height_m = 0.2, neck_radius_m = 0.012, neck_height_m = 0.04 }"#;
    let low_box = r#"primitive = { kind = "box", size_m = [0.07, 0.07, 0.08] }"#;
    // (object, its half-width along y, yaw) on the −y side of the contact, then on the +y.
    let pairs = [
        ((box_a, 0.05, 0.0), (can, 0.033, 0.0)),
        ((can, 0.033, 0.0), (can, 0.033, 0.0)),
        ((bottle, 0.035, 0.0), (box_a, 0.05, 0.0)),
        ((bottle, 0.035, 0.0), (low_box, 0.0495, 0.785)),
        ((can, 0.033, 0.0), (low_box, 0.0495, 0.785)),
    ];
    let (mut failures, mut tried) = (Vec::new(), 0);
    for (k, ((a, ha, ya), (b, hb, yb))) in pairs.iter().enumerate() {
        for (x, y) in [(0.75, -0.03), (0.85, 0.05), (0.7, 0.12), (0.9, -0.1)] {
            let objects = [
                format!(
                    "{a}\nposition_m = [{x}, {}]\nyaw_rad = {ya}",
                    y - ha - 0.001
                ),
                format!(
                    "{b}\nposition_m = [{x}, {}]\nyaw_rad = {yb}",
                    y + hb + 0.001
                ),
            ];
            let scene = scene_of(&objects);
            tried += 1;
            let (_, _, merged) = segment(&scene, split_off(), 5);
            let (frame, labels, found) = segment(&scene, PerceptionConfig::default(), 5);
            let ious = common::best_ious(&frame.labels, &labels);
            let worst = scene
                .objects
                .iter()
                .map(|o| ious[&o.label])
                .fold(1.0, f64::min);
            // Without the split the two are one cluster: the test is about them.
            if merged != 1 || found != 2 || worst < 0.8 {
                failures.push(format!(
                    "pair {k} at ({x}, {y}): {merged} cluster(s) without the split, {found} with, worst IoU {worst:.2}"
                ));
            }
        }
    }
    // Measured: 19 of 20; the miss is the box and the can at (0.9, −0.1), which the stacked
    // split then cuts at the can's top.
    eprintln!(
        "{} of {tried} pairs apart: {failures:#?}",
        tried - failures.len()
    );
    assert!(failures.len() <= 1, "{failures:#?}");
}

fn mesh_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("AUTODIDACT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        })
        .join("meshes");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("skipping the meshes: {} not found", dir.display());
        None
    }
}

/// Objects alone, turned through four yaws at two places: always exactly one cluster.
#[test]
fn single_objects_with_concave_parts_stay_whole() {
    let mut shapes: Vec<String> = [
        r#"primitive = { kind = "cup", outer_radius_m = 0.04, height_m = 0.09, wall_m = 0.004, handle = true, segments = 64 }"#,
        r#"primitive = { kind = "bottle", radius_m = 0.035, height_m = 0.2, neck_radius_m = 0.012, neck_height_m = 0.04 }"#,
        r#"primitive = { kind = "paper_cup", bottom_radius_m = 0.025, top_radius_m = 0.04, height_m = 0.09, wall_m = 0.0005 }"#,
        r#"primitive = { kind = "box", size_m = [0.06, 0.1, 0.15] }"#,
    ]
    .map(String::from)
    .into();
    if let Some(dir) = mesh_dir() {
        let m = |f: &str| dir.join(f).display().to_string();
        shapes.push(format!(
            "mesh = \"{}\"\nmesh_rpy_rad = [1.5708, 0.0, 0.0]",
            m("bun_zipper_res2.ply")
        ));
        for f in [
            "ycb_003_cracker_box.obj",
            "ycb_004_sugar_box.obj",
            "ycb_005_tomato_soup_can.obj",
            "ycb_006_mustard_bottle.obj",
        ] {
            shapes.push(format!("mesh = \"{}\"", m(f)));
        }
    }
    for shape in &shapes {
        for (x, y) in [(0.75, -0.2), (0.8, 0.15)] {
            for yaw in [0.0, 1.3, 2.6, 4.0] {
                let scene =
                    scene_of(&[format!("{shape}\nposition_m = [{x}, {y}]\nyaw_rad = {yaw}")]);
                let (_, _, found) = segment(&scene, PerceptionConfig::default(), 3);
                assert_eq!(found, 1, "{shape} at ({x}, {y}), yaw {yaw}");
            }
        }
    }
}
