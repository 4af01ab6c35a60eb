//! The sim backend follows the world: an object the gripper lifts is seen, and reported,
//! where the gripper took it.

use std::path::Path;

use capture::sim_source::SimSource;
use capture::source::FrameSource;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

#[test]
fn a_lifted_object_is_rendered_and_reported_where_the_gripper_holds_it() {
    let scene =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenes/table_primitives.toml");
    let mut source = SimSource::open(&scene, Some(1)).unwrap();
    let can = source.scene().object("can").unwrap();
    let (label, start) = (can.label, can.pose);
    let index = usize::from(label) - 1;

    // Top-down grasp of the can (10 cm tall), closing across its diameter.
    let top_down = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f32::consts::PI);
    let at = |z: f32| {
        Isometry3::from_parts(
            Translation3::new(
                start.translation.x,
                start.translation.y,
                start.translation.z + z,
            ),
            top_down,
        )
    };
    let world = source.world_mut();
    world.set_gripper(at(0.09), 0.068).unwrap();
    world
        .close_gripper()
        .expect("a can gripped across its diameter is held");
    world
        .set_gripper(at(0.19), world.gripper().opening_m)
        .unwrap();

    let frame = source.next_frame().unwrap().unwrap();
    let truth = frame.truth.unwrap();
    let reported = truth.objects[index];
    assert_eq!(reported.held, 1);
    let lifted = reported.pose.to_isometry().translation.vector - start.translation.vector;
    assert!(
        (lifted - Vector3::new(0.0, 0.0, 0.1)).norm() < 2e-3,
        "{lifted}"
    );
    // Its points are now all above the table top by more than the lift minus noise.
    let table = source.scene().table.top_z_m;
    let seen: Vec<_> = frame
        .cloud
        .points
        .iter()
        .zip(&truth.labels)
        .filter(|(_, l)| **l == label)
        .map(|(p, _)| p.z)
        .collect();
    assert!(seen.len() > 100, "{}", seen.len());
    assert!(
        seen.iter().all(|z| *z > table + 0.09),
        "lowest {:?}",
        seen.iter().cloned().fold(f32::INFINITY, f32::min)
    );
}
