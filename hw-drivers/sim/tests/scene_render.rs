//! Example scenes rendered by the simulated Kinect: objects seen where they are, labels true.

use std::path::Path;

use sim::render::KinectSim;
use sim::scene::load_scene;
use sim::truth::{objects_in_base, render_scene, scene_poses};

fn scenes() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/scenes"))
}

#[test]
fn primitives_scene_shows_every_object_with_its_label_on_its_surface() {
    let scene = load_scene(&scenes().join("table_primitives.toml")).unwrap();
    let mut sensor = KinectSim::new(scene.camera.clone(), scene.seed);
    let frame = render_scene(&mut sensor, &scene, &scene_poses(&scene));
    assert_eq!((frame.cloud.width, frame.cloud.height), (640, 480));
    assert!(frame.stats.valid > 100_000, "{:?}", frame.stats);
    for object in &scene.objects {
        let mesh = object.mesh_in_base();
        let (lo, hi) = mesh.bounding_box().unwrap();
        let pixels: Vec<_> = frame
            .labels
            .iter()
            .zip(&frame.cloud.points)
            .filter(|(l, _)| **l == object.label)
            .map(|(_, p)| p)
            .collect();
        assert!(
            pixels.len() > 300,
            "{} shows {} pixels",
            object.name,
            pixels.len()
        );
        // Every labelled point lies in the object's box, give or take the sensor noise.
        let slack = 0.02;
        for p in pixels {
            assert!(p.is_finite());
            assert!(
                (0..3)
                    .all(|k| p.position()[k] >= lo[k] - slack && p.position()[k] <= hi[k] + slack),
                "{}: {p:?} outside {lo:?}..{hi:?}",
                object.name
            );
        }
    }
    // The table is seen, unlabelled, at its height.
    let table_top = scene.table.top_z_m;
    let on_table = frame
        .cloud
        .points
        .iter()
        .zip(&frame.labels)
        .filter(|(p, l)| **l == 0 && p.is_finite() && (p.z - table_top).abs() < 0.01)
        .count();
    assert!(on_table > 50_000, "{on_table}");
}

#[test]
fn truth_mesh_holds_every_object_at_its_pose() {
    let scene = load_scene(&scenes().join("table_primitives.toml")).unwrap();
    let mesh = objects_in_base(&scene, &scene_poses(&scene));
    let expected: usize = scene.objects.iter().map(|o| o.mesh.triangles.len()).sum();
    assert_eq!(mesh.triangles.len(), expected);
    mesh.validate().unwrap();
    let (lo, _) = mesh.bounding_box().unwrap();
    assert!((lo[2] - scene.table.top_z_m).abs() < 1e-3);
}
