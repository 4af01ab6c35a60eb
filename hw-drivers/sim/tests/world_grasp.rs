//! The world model: grasps that hold and grasps that do not, a held object moving with the
//! gripper, and what happens when it is let go.
//!
//! Scene used throughout: a 1.0 m × 1.2 m table top at z = 0.7 m centred on (0.5, 0), the floor
//! at z = 0, objects standing on the top at x = 0.5, and a top-down gripper (approach along
//! base −z, closing along base y).

use std::f32::consts::PI;

use cloud_io::TriangleMesh;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use sim::world::{
    ContactParams, GraspFailure, GripperModel, Posture, Release, TableSurface, World, WorldError,
    WorldObject,
};

const TOP: f32 = 0.7;
const PG70_MAX: f32 = 0.069;

// ---------------------------------------------------------------------------------------------
// Meshes

/// A prism: the convex `profile` (counter-clockwise in the y–z plane seen from +x) extruded
/// over x ∈ [−sx/2, sx/2]. Closed, outward counter-clockwise triangles.
fn prism(profile: &[[f32; 2]], sx: f32) -> TriangleMesh {
    let n = profile.len() as u32;
    let mut vertices = Vec::new();
    for &[y, z] in profile {
        vertices.push([-0.5 * sx, y, z]); // 2i
        vertices.push([0.5 * sx, y, z]); // 2i + 1
    }
    let mut triangles = Vec::new();
    for i in 0..n {
        let j = (i + 1) % n;
        let (a_minus, a_plus, b_minus, b_plus) = (2 * i, 2 * i + 1, 2 * j, 2 * j + 1);
        triangles.push([a_minus, b_minus, b_plus]);
        triangles.push([a_minus, b_plus, a_plus]);
    }
    for i in 1..n - 1 {
        triangles.push([1, 2 * i + 1, 2 * i + 3]); // +x cap, counter-clockwise seen from +x
        triangles.push([0, 2 * i + 2, 2 * i]); // −x cap, reversed
    }
    TriangleMesh::new(vertices, triangles).unwrap()
}

/// A box `sx × sy × sz` with its origin at the bottom centre.
fn box_mesh(sx: f32, sy: f32, sz: f32) -> TriangleMesh {
    let (hy, hz) = (0.5 * sy, sz);
    prism(&[[-hy, 0.0], [hy, 0.0], [hy, hz], [-hy, hz]], sx)
}

/// A wedge 0.04 m long (x), 0.05 m wide at the bottom (y), 0.05 m high, whose +y face leans
/// back by `slant_deg` from vertical: its normal is `slant_deg` off the closing axis.
fn wedge(slant_deg: f32) -> TriangleMesh {
    let (a, h) = (0.025, 0.05);
    let top_y = a - h * slant_deg.to_radians().tan();
    prism(&[[-a, 0.0], [a, 0.0], [top_y, h], [-a, h]], 0.04)
}

/// Signed volume of a mesh: positive for closed, outward counter-clockwise triangles.
fn signed_volume(mesh: &TriangleMesh) -> f32 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| Vector3::from(mesh.vertices[i as usize]));
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

// ---------------------------------------------------------------------------------------------
// World and poses

fn table() -> TableSurface {
    TableSurface {
        top_z_m: TOP,
        center_m: [0.5, 0.0],
        size_m: [1.0, 1.2],
        floor_z_m: 0.0,
    }
}

fn object(mesh: TriangleMesh, x: f32, mass_kg: f32, com_z: f32) -> WorldObject {
    WorldObject {
        name: "test object".into(),
        mesh,
        pose: Isometry3::translation(x, 0.0, TOP),
        mass_kg,
        center_of_mass_m: [0.0, 0.0, com_z],
    }
}

/// The 5 × 4 × 10 cm, 200 g box standing at (0.5, 0) on the table.
fn standard_box() -> WorldObject {
    object(box_mesh(0.05, 0.04, 0.10), 0.5, 0.2, 0.05)
}

fn world(objects: Vec<WorldObject>) -> World {
    World::new(
        table(),
        objects,
        GripperModel::default(),
        ContactParams::default(),
    )
    .unwrap()
}

/// Top-down gripper with its TCP at `(x, y, z)`, turned by `yaw_deg` about base z.
fn top_down(x: f32, y: f32, z: f32, yaw_deg: f32) -> Isometry3<f32> {
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians());
    let down = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), PI);
    Isometry3::from_parts(Translation3::new(x, y, z), yaw * down)
}

/// `pose` turned by `angle_deg` about the base-frame `axis` through `point`.
fn turned_about(
    pose: &Isometry3<f32>,
    point: Point3<f32>,
    axis: Vector3<f32>,
    angle_deg: f32,
) -> Isometry3<f32> {
    let turn = UnitQuaternion::from_axis_angle(
        &nalgebra::Unit::new_normalize(axis),
        angle_deg.to_radians(),
    );
    Translation3::from(point.coords) * turn * Translation3::from(-point.coords) * pose
}

fn lifted(pose: &Isometry3<f32>, dx: f32, dy: f32, dz: f32) -> Isometry3<f32> {
    Translation3::new(dx, dy, dz) * pose
}

/// The standard box, grasped top-down at mid-height (pads over z 0.75–0.78 m).
fn holding_box() -> World {
    let mut w = world(vec![standard_box()]);
    w.set_gripper(top_down(0.5, 0.0, 0.75, 0.0), 0.06).unwrap();
    w.close_gripper().unwrap();
    w
}

fn assert_close(actual: f32, expected: f32, tolerance: f32, what: &str) {
    assert!(
        (actual - expected).abs() <= tolerance,
        "{what}: {actual} differs from {expected} by more than {tolerance}"
    );
}

fn up_axis(w: &World, index: usize) -> Vector3<f32> {
    w.object_pose(index).unwrap().rotation * Vector3::z()
}

fn com_base(w: &World, index: usize) -> Point3<f32> {
    let o = &w.objects()[index];
    o.pose * Point3::from(o.center_of_mass_m)
}

// ---------------------------------------------------------------------------------------------
// Tests

#[test]
fn test_meshes_are_closed_and_outward() {
    assert_close(
        signed_volume(&box_mesh(0.05, 0.04, 0.1)),
        2e-4,
        1e-9,
        "box volume",
    );
    // Trapezoid area × length.
    let top_y = 0.025 - 0.05 * 20_f32.to_radians().tan();
    let area = 0.5 * (0.05 + (top_y + 0.025)) * 0.05;
    assert_close(
        signed_volume(&wedge(20.0)),
        area * 0.04,
        1e-9,
        "wedge volume",
    );
}

#[test]
fn holds_a_box_grasped_across_its_faces() {
    let mut w = world(vec![standard_box()]);
    w.set_gripper(top_down(0.5, 0.0, 0.75, 0.0), 0.06).unwrap();
    let grasp = w.close_gripper().unwrap();

    assert_eq!(grasp.object, 0);
    assert_eq!(w.held(), Some(0));
    assert_close(grasp.width_m, 0.04, 1e-5, "width");
    assert_close(w.gripper().opening_m, 0.04, 1e-5, "opening after closing");
    assert_close(grasp.pushed_m, 0.0, 1e-5, "push of a centred box");
    let [c1, c2] = grasp.contacts;
    assert_eq!((c1.finger, c2.finger), (1, 2));
    // The whole pad lies on the face: every sample ray is in the patch.
    assert_eq!((c1.samples, c2.samples), (35, 35));
    assert!(c1.angle_deg < 0.1 && c2.angle_deg < 0.1, "{grasp:?}");
    // Top-down, gripper +y is base +y: finger 1 presses on the +y face.
    assert_close(c1.point_m.y, 0.02, 1e-5, "finger 1 contact y");
    assert_close(c2.point_m.y, -0.02, 1e-5, "finger 2 contact y");
    assert!((c1.normal - Vector3::y()).norm() < 1e-5, "{:?}", c1.normal);
    assert!(grasp.gravity_torque_nm < 1e-4, "{grasp:?}");
    assert_close(
        grasp.tangential_load_n,
        0.2 * 9.81,
        1e-4,
        "weight in the pads",
    );
    assert_close(grasp.friction_n, 40.0, 1e-4, "2 mu F");
    assert_eq!(w.grasp(), Some(&grasp));
}

#[test]
fn holds_a_box_grasped_from_the_side() {
    let mut w = world(vec![standard_box()]);
    // Approach along base +x, closing along base y: gripper x = y × z = base −z.
    let rotation = Rotation3::from_basis_unchecked(&[-Vector3::z(), Vector3::y(), Vector3::x()]);
    let pose = Isometry3::from_parts(
        Translation3::new(0.5, 0.0, 0.75),
        UnitQuaternion::from_rotation_matrix(&rotation),
    );
    w.set_gripper(pose, 0.05).unwrap();
    let grasp = w.close_gripper().unwrap();
    assert_close(grasp.width_m, 0.04, 1e-5, "width");
    // Pads over base x 0.47–0.50; the box starts at 0.475: one sample column misses.
    assert_eq!(grasp.contacts[0].samples, 30);
}

#[test]
fn an_off_centre_box_is_pushed_between_the_pads() {
    let mut w = world(vec![standard_box()]);
    w.set_gripper(top_down(0.5, 0.01, 0.75, 0.0), 0.06).unwrap();
    let grasp = w.close_gripper().unwrap();
    // Finger 2 touches at once, finger 1 after 2 cm: the box moves 1 cm towards finger 1.
    assert_close(grasp.pushed_m, 0.01, 1e-5, "push");
    let pose = w.object_pose(0).unwrap();
    assert_close(pose.translation.y, 0.01, 1e-5, "box y after the push");
    assert_close(pose.translation.z, TOP, 1e-6, "box z");
}

#[test]
fn grasps_the_object_between_the_fingers() {
    let mut w = world(vec![
        standard_box(),
        object(box_mesh(0.05, 0.03, 0.1), 0.7, 0.2, 0.05),
    ]);
    w.set_gripper(top_down(0.7, 0.0, 0.75, 0.0), 0.06).unwrap();
    let grasp = w.close_gripper().unwrap();
    assert_eq!(grasp.object, 1);
    assert_close(grasp.width_m, 0.03, 1e-5, "width of the second box");
}

#[test]
fn refuses_a_grasp_on_an_edge() {
    let mut w = world(vec![object(box_mesh(0.04, 0.04, 0.1), 0.5, 0.2, 0.05)]);
    let gripper = top_down(0.5, 0.0, 0.75, 45.0);
    w.set_gripper(gripper, PG70_MAX).unwrap();
    let before = w.object_pose(0).unwrap();
    match w.close_gripper() {
        Err(GraspFailure::OutsideFrictionCone {
            object: 0,
            finger,
            angle_deg,
            limit_deg,
            pad_offset_m,
            normal,
        }) => {
            assert!(finger == 1 || finger == 2);
            assert_close(angle_deg, 45.0, 0.5, "edge contact angle");
            assert_close(limit_deg, 0.5_f32.atan().to_degrees(), 1e-4, "cone");
            // The vertical edge straight ahead is met first by the pad's centre line, and
            // the faces either side of it are vertical.
            assert_close(pad_offset_m[0], 0.0, 1e-4, "across the pad");
            assert_close(normal.z, 0.0, 1e-3, "normal of a vertical face");
            assert_close(normal.norm(), 1.0, 1e-4, "unit normal");
            // In the base frame the normal is one of the unturned box's faces (±x or ±y); in
            // the gripper's frame, turned 45°, it would lie between them.
            assert_close(
                normal.x.abs().max(normal.y.abs()),
                1.0,
                1e-3,
                "a face normal of the box, base frame",
            );
        }
        other => panic!("expected a friction cone refusal, got {other:?}"),
    }
    // A refused grasp changes nothing.
    assert_eq!(w.held(), None);
    assert_eq!(w.gripper().opening_m, PG70_MAX);
    assert_eq!(w.gripper().pose, gripper);
    assert_eq!(w.object_pose(0).unwrap(), before);
}

#[test]
fn refuses_a_grasp_with_the_fingers_missing() {
    // Fingertips 1 cm above the box top.
    let mut w = world(vec![standard_box()]);
    w.set_gripper(top_down(0.5, 0.0, 0.81, 0.0), 0.06).unwrap();
    assert_eq!(w.close_gripper(), Err(GraspFailure::NoObjectBetweenFingers));
    // Fingers beside the box.
    w.set_gripper(top_down(0.6, 0.0, 0.75, 0.0), 0.06).unwrap();
    assert_eq!(w.close_gripper(), Err(GraspFailure::NoObjectBetweenFingers));
    assert_eq!(w.held(), None);
}

#[test]
fn refuses_a_one_sided_shell_only_one_finger_touches() {
    // A single quad facing +y (a scanned shell, not closed): finger 1 meets its front, finger 2
    // only its back.
    let (x, h) = (0.02, 0.05);
    let quad = TriangleMesh::new(
        vec![[-x, 0.0, 0.0], [-x, 0.0, h], [x, 0.0, h], [x, 0.0, 0.0]],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap();
    let mut w = world(vec![object(quad, 0.5, 0.05, 0.025)]);
    w.set_gripper(top_down(0.5, 0.0, 0.72, 0.0), 0.04).unwrap();
    assert_eq!(
        w.close_gripper(),
        Err(GraspFailure::FingerMissing {
            object: 0,
            finger: 2
        })
    );
}

#[test]
fn closing_on_nothing() {
    let mut w = world(vec![]);
    w.set_gripper(top_down(0.5, 0.0, 0.9, 0.0), 0.05).unwrap();
    let failure = w.close_gripper().unwrap_err();
    assert_eq!(failure, GraspFailure::NoObjectBetweenFingers);
    assert!(
        failure.to_string().contains("closed on nothing"),
        "{failure}"
    );
    assert_eq!(w.gripper().opening_m, 0.05);
    // Opening with nothing held only moves the fingers.
    assert_eq!(w.open_gripper(0.06), Ok(Release::NothingHeld));
    assert_eq!(w.gripper().opening_m, 0.06);
}

#[test]
fn refuses_a_slanted_face_outside_the_friction_cone() {
    let mut w = world(vec![object(wedge(35.0), 0.5, 0.1, 0.02)]);
    w.set_gripper(top_down(0.5, 0.0, TOP + 0.01, 0.0), PG70_MAX)
        .unwrap();
    match w.close_gripper() {
        Err(GraspFailure::OutsideFrictionCone {
            object: 0,
            finger: 1,
            angle_deg,
            limit_deg,
            pad_offset_m,
            normal,
        }) => {
            assert_close(angle_deg, 35.0, 0.01, "slant");
            assert_close(limit_deg, 26.565, 0.001, "atan(0.5)");
            // The slanted face leans 35° out of the vertical, and the pad meets it on its
            // length (0 at the fingertip, 30 mm at the palm end).
            assert_close(
                normal.z.abs(),
                35.0_f32.to_radians().sin(),
                1e-3,
                "slant of the normal",
            );
            assert!(
                (0.0..=0.0301).contains(&pad_offset_m[1]),
                "first touch {pad_offset_m:?} not on the pad"
            );
        }
        other => panic!("expected a friction cone refusal of finger 1, got {other:?}"),
    }
}

#[test]
fn holds_a_slanted_face_inside_the_friction_cone() {
    let mut w = world(vec![object(wedge(15.0), 0.5, 0.1, 0.02)]);
    w.set_gripper(top_down(0.5, 0.0, TOP + 0.01, 0.0), PG70_MAX)
        .unwrap();
    let grasp = w.close_gripper().unwrap();
    let [c1, c2] = grasp.contacts;
    assert_close(c1.angle_deg, 15.0, 0.01, "finger 1 on the slant");
    assert_close(c2.angle_deg, 0.0, 0.01, "finger 2 on the upright face");
    // Rows 5 mm apart step 1.3 mm back on a 15° slant: only the fingertip row is in contact.
    assert_eq!(c1.samples, 5);
    assert_eq!(c2.samples, 35);
    // Width at the fingertips, 1 cm above the wedge's bottom.
    let expected = 0.025 + (0.025 - 0.01 * 15_f32.to_radians().tan());
    assert_close(grasp.width_m, expected, 1e-5, "width");
}

#[test]
fn refuses_a_long_heavy_bar_gripped_far_from_its_centre_of_mass() {
    let bar = || object(box_mesh(0.3, 0.04, 0.04), 0.5, 0.5, 0.02);
    let mut w = world(vec![bar()]);
    w.set_gripper(top_down(0.62, 0.0, TOP + 0.005, 0.0), 0.06)
        .unwrap();
    match w.close_gripper() {
        Err(GraspFailure::WouldRotateOut {
            object: 0,
            gravity_torque_nm,
            friction_torque_nm,
        }) => {
            // m·g·d = 0.5 kg · 9.81 m/s² · 0.12 m.
            assert_close(gravity_torque_nm, 0.5 * 9.81 * 0.12, 1e-3, "gravity torque");
            assert!(friction_torque_nm < gravity_torque_nm);
            assert!(friction_torque_nm > 0.1, "{friction_torque_nm}");
        }
        other => panic!("expected WouldRotateOut, got {other:?}"),
    }

    // The same bar gripped over its centre of mass holds.
    let mut w = world(vec![bar()]);
    w.set_gripper(top_down(0.5, 0.0, TOP + 0.005, 0.0), 0.06)
        .unwrap();
    let grasp = w.close_gripper().unwrap();
    assert!(grasp.gravity_torque_nm < 1e-3, "{grasp:?}");
    assert!(grasp.friction_torque_nm > 0.1, "{grasp:?}");
}

#[test]
fn refuses_an_object_too_heavy_for_the_friction() {
    let mut w = world(vec![object(box_mesh(0.05, 0.04, 0.1), 0.5, 5.0, 0.05)]);
    w.set_gripper(top_down(0.5, 0.0, 0.75, 0.0), 0.06).unwrap();
    match w.close_gripper() {
        Err(GraspFailure::WouldSlip {
            object: 0,
            weight_n,
            friction_n,
        }) => {
            assert_close(weight_n, 5.0 * 9.81, 1e-3, "weight");
            assert_close(friction_n, 2.0 * 0.5 * 40.0, 1e-4, "friction");
        }
        other => panic!("expected WouldSlip, got {other:?}"),
    }
}

#[test]
fn refuses_an_object_too_wide_for_the_opening() {
    let mut w = world(vec![object(box_mesh(0.05, 0.09, 0.1), 0.5, 0.2, 0.05)]);
    assert_eq!(
        w.set_gripper(top_down(0.5, 0.0, 0.75, 0.0), 0.09),
        Err(WorldError::OpeningOutOfRange {
            opening_m: 0.09,
            max_opening_m: PG70_MAX
        })
    );
    // Brought down over it fully open, the pads end up inside it.
    w.set_gripper(top_down(0.5, 0.0, 0.75, 0.0), PG70_MAX)
        .unwrap();
    match w.close_gripper() {
        Err(GraspFailure::TooWide {
            object: 0,
            width_m,
            max_opening_m,
        }) => {
            assert_close(width_m, 0.09, 1e-5, "width");
            assert_eq!(max_opening_m, PG70_MAX);
        }
        other => panic!("expected TooWide, got {other:?}"),
    }
}

#[test]
fn refuses_a_gripper_brought_into_the_object() {
    let mut w = world(vec![standard_box()]);
    w.set_gripper(top_down(0.5, 0.0, 0.75, 0.0), 0.03).unwrap();
    match w.close_gripper() {
        Err(GraspFailure::FingerInsideObject {
            object: 0,
            finger: 1,
            width_m,
            opening_m,
        }) => {
            assert_close(width_m, 0.04, 1e-5, "width");
            assert_eq!(opening_m, 0.03);
        }
        other => panic!("expected FingerInsideObject, got {other:?}"),
    }
}

#[test]
fn a_held_object_moves_rigidly_with_the_gripper() {
    let mut w = holding_box();
    let start = w.gripper().pose;
    let in_gripper = start.inverse() * w.object_pose(0).unwrap();
    let tcp = Point3::from(start.translation.vector);
    let poses = [
        lifted(&start, 0.0, 0.0, 0.15),
        turned_about(
            &lifted(&start, 0.1, -0.05, 0.2),
            tcp,
            Vector3::new(1.0, 1.0, 0.0),
            40.0,
        ),
        turned_about(&start, tcp, Vector3::z(), -120.0),
    ];
    for pose in poses {
        w.move_gripper(pose).unwrap();
        let expected = pose * in_gripper;
        let actual = w.object_pose(0).unwrap();
        assert!(
            (actual.translation.vector - expected.translation.vector).norm() < 1e-6,
            "{actual:?} vs {expected:?}"
        );
        assert!(actual.rotation.angle_to(&expected.rotation) < 1e-5);
        assert_eq!(w.held(), Some(0));
    }

    // While holding, the jaws stay at the object's width...
    let pose = w.gripper().pose;
    w.set_gripper(pose, 0.02).unwrap();
    assert_close(
        w.gripper().opening_m,
        0.04,
        1e-5,
        "opening pressed on the box",
    );
    // ...and a wider opening is a release, which set_gripper refuses.
    assert!(matches!(
        w.set_gripper(pose, 0.05),
        Err(WorldError::WouldRelease { object: 0, .. })
    ));
    assert!(matches!(
        w.open_gripper(0.04),
        Err(WorldError::StillHolding { object: 0, .. })
    ));
    assert!(matches!(
        w.set_object_pose(0, Isometry3::identity()),
        Err(WorldError::ObjectHeld { index: 0 })
    ));
    // Closing again keeps the grasp.
    assert_eq!(w.close_gripper().unwrap().object, 0);
}

#[test]
fn put_down_on_the_table_it_stays_as_held() {
    let mut w = holding_box();
    let start = w.gripper().pose;
    w.move_gripper(lifted(&start, 0.0, 0.0, 0.1)).unwrap();
    let tcp = Point3::from(start.translation.vector) + Vector3::new(0.1, 0.2, 0.1);
    let carried = turned_about(&lifted(&start, 0.1, 0.2, 0.1), tcp, Vector3::z(), 30.0);
    w.move_gripper(carried).unwrap();
    // Lower until the box's bottom is 1 mm above the top.
    let height = w.lowest_point_z_m(0).unwrap() - TOP;
    w.move_gripper(lifted(&carried, 0.0, 0.0, 0.001 - height))
        .unwrap();
    let held_pose = w.object_pose(0).unwrap();

    assert_eq!(w.open_gripper(0.06), Ok(Release::Placed { object: 0 }));
    assert_eq!(w.held(), None);
    let pose = w.object_pose(0).unwrap();
    assert!(pose.rotation.angle_to(&held_pose.rotation) < 1e-6);
    assert_close(pose.translation.x, held_pose.translation.x, 1e-6, "x");
    assert_close(pose.translation.y, held_pose.translation.y, 1e-6, "y");
    assert_close(
        w.lowest_point_z_m(0).unwrap(),
        TOP,
        1e-5,
        "bottom on the top",
    );

    // Free again: it can be grasped where it was put.
    let mut regrip = carried;
    regrip.translation.vector.z = 0.75;
    w.set_gripper(regrip, 0.06).unwrap();
    assert_eq!(w.close_gripper().unwrap().object, 0);
}

#[test]
fn put_down_on_an_edge_it_topples() {
    let mut w = holding_box();
    let start = w.gripper().pose;
    let tcp = Point3::from(start.translation.vector);
    let tilted = turned_about(&start, tcp, Vector3::x(), 10.0);
    w.move_gripper(tilted).unwrap();
    let height = w.lowest_point_z_m(0).unwrap() - TOP;
    w.move_gripper(lifted(&tilted, 0.0, 0.0, 0.0005 - height))
        .unwrap();
    assert_eq!(
        w.open_gripper(0.06),
        Ok(Release::Toppled {
            object: 0,
            posture: Posture::Upright
        })
    );
    assert!(up_axis(&w, 0).z > 1.0 - 1e-5);
    assert_close(
        w.lowest_point_z_m(0).unwrap(),
        TOP,
        1e-5,
        "bottom on the top",
    );
}

/// Grasps the standard box (turned by `yaw_deg`), lifts it 20 cm, tilts the gripper by
/// `tilt_deg` about base x through the TCP and lets go.
fn drop_tilted(yaw_deg: f32, tilt_deg: f32) -> (World, Release, Point3<f32>) {
    let mut w = world(vec![standard_box()]);
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians());
    w.set_object_pose(
        0,
        Isometry3::from_parts(Translation3::new(0.5, 0.0, TOP), yaw),
    )
    .unwrap();
    w.set_gripper(top_down(0.5, 0.0, 0.75, yaw_deg), 0.06)
        .unwrap();
    w.close_gripper().unwrap();
    let up = lifted(&w.gripper().pose, 0.0, 0.0, 0.2);
    let tilted = turned_about(
        &up,
        Point3::from(up.translation.vector),
        Vector3::x(),
        tilt_deg,
    );
    w.move_gripper(tilted).unwrap();
    let com = com_base(&w, 0);
    let release = w.open_gripper(PG70_MAX).unwrap();
    (w, release, com)
}

fn assert_resting_on(w: &World, index: usize, z: f32) {
    let o = &w.objects()[index];
    let lowest = o
        .mesh
        .vertices
        .iter()
        .map(|v| (o.pose * Point3::from(*v)).z)
        .fold(f32::INFINITY, f32::min);
    assert_close(lowest, z, 1e-5, "lowest vertex on the support");
}

#[test]
fn released_in_the_air_tilted_less_than_45_degrees_it_lands_upright() {
    let (w, release, com_before) = drop_tilted(20.0, 30.0);
    match release {
        Release::Fell {
            object: 0,
            drop_m,
            posture: Posture::Upright,
        } => assert!(drop_m > 0.15, "{drop_m}"),
        other => panic!("expected an upright fall, got {other:?}"),
    }
    assert!(up_axis(&w, 0).z > 1.0 - 1e-5, "{:?}", up_axis(&w, 0));
    assert_resting_on(&w, 0, TOP);
    // Straight down, heading kept.
    let com = com_base(&w, 0);
    assert_close(com.x, com_before.x, 1e-5, "com x");
    assert_close(com.y, com_before.y, 1e-5, "com y");
    let x_axis = w.object_pose(0).unwrap().rotation * Vector3::x();
    assert_close(x_axis.y.atan2(x_axis.x).to_degrees(), 20.0, 0.01, "heading");
}

#[test]
fn released_in_the_air_tilted_more_than_45_degrees_it_lies_on_its_side() {
    let (w, release, com_before) = drop_tilted(0.0, 60.0);
    assert!(
        matches!(
            release,
            Release::Fell {
                object: 0,
                posture: Posture::Tipped,
                ..
            }
        ),
        "{release:?}"
    );
    let rotation = w.object_pose(0).unwrap().rotation;
    assert!(
        (rotation * Vector3::z()).z.abs() < 1e-5,
        "up axis horizontal"
    );
    // On a face: turned about base x, its 5 × 10 cm face (normal object y) is down.
    assert!((rotation * Vector3::y()).z.abs() > 1.0 - 1e-5);
    assert_resting_on(&w, 0, TOP);
    let com = com_base(&w, 0);
    assert_close(com.z, TOP + 0.02, 1e-5, "lying on the 4 cm side");
    assert_close(com.x, com_before.x, 1e-5, "com x");
    assert_close(com.y, com_before.y, 1e-5, "com y");
}

#[test]
fn released_upside_down_it_lands_on_its_head() {
    let (w, release, _) = drop_tilted(0.0, 170.0);
    assert_eq!(release.posture(), Some(Posture::UpsideDown), "{release:?}");
    assert!(up_axis(&w, 0).z < -1.0 + 1e-5);
    assert_resting_on(&w, 0, TOP);
}

#[test]
fn released_beside_the_table_it_falls_to_the_floor() {
    let mut w = holding_box();
    let beside = lifted(&w.gripper().pose, 0.7, 0.0, 0.1);
    w.move_gripper(beside).unwrap();
    let release = w.open_gripper(PG70_MAX).unwrap();
    match release {
        Release::FellOffTable {
            object: 0,
            drop_m,
            posture: Posture::Upright,
        } => assert_close(drop_m, TOP + 0.1, 1e-5, "drop to the floor"),
        other => panic!("expected a fall off the table, got {other:?}"),
    }
    assert_resting_on(&w, 0, 0.0);
}

#[test]
fn the_same_calls_give_the_same_world() {
    fn script() -> Vec<String> {
        let mut log = Vec::new();
        let mut w = world(vec![
            standard_box(),
            object(box_mesh(0.3, 0.04, 0.04), 0.2, 0.5, 0.02),
            object(wedge(15.0), 0.8, 0.1, 0.02),
        ]);
        let steps: [(Isometry3<f32>, f32); 4] = [
            (top_down(0.5, 0.003, 0.75, 4.0), 0.06),
            (top_down(0.3, 0.0, TOP + 0.005, 0.0), 0.06),
            (top_down(0.2, 0.0, TOP + 0.005, 0.0), 0.06),
            (top_down(0.8, 0.0, TOP + 0.01, 0.0), PG70_MAX),
        ];
        for (pose, opening) in steps {
            log.push(format!("{:?}", w.set_gripper(pose, opening)));
            log.push(format!("{:?}", w.close_gripper()));
            let carried = turned_about(
                &lifted(&pose, 0.01, 0.02, 0.25),
                Point3::origin(),
                Vector3::z(),
                7.0,
            );
            log.push(format!("{:?}", w.move_gripper(carried)));
            log.push(format!("{:?}", w.open_gripper(PG70_MAX)));
        }
        for o in w.objects() {
            log.push(format!("{:?}", o.pose));
        }
        log
    }
    let first = script();
    assert_eq!(first, script());
    // The script did grasp, carry and drop something.
    assert!(first.iter().any(|l| l.starts_with("Ok(Fell")), "{first:#?}");
}

#[test]
fn bad_input_is_refused_with_the_value_named() {
    let nan_mu = ContactParams {
        mu: f32::NAN,
        ..ContactParams::default()
    };
    let err = World::new(table(), vec![], GripperModel::default(), nan_mu)
        .err()
        .unwrap();
    assert!(
        err.to_string().contains("contact.mu") && err.to_string().contains("NaN"),
        "{err}"
    );

    let no_force = GripperModel {
        grip_force_n: -1.0,
        ..GripperModel::default()
    };
    let err = World::new(table(), vec![], no_force, ContactParams::default())
        .err()
        .unwrap();
    assert!(err.to_string().contains("gripper.grip_force_n"), "{err}");

    let weightless = WorldObject {
        mass_kg: 0.0,
        ..standard_box()
    };
    let err = World::new(
        table(),
        vec![weightless],
        GripperModel::default(),
        ContactParams::default(),
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("mass_kg"), "{err}");

    let outside = WorldObject {
        center_of_mass_m: [0.0, 0.0, 1.0],
        ..standard_box()
    };
    let err = World::new(
        table(),
        vec![outside],
        GripperModel::default(),
        ContactParams::default(),
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("center_of_mass_m.z"), "{err}");

    let mut empty = standard_box();
    empty.mesh.triangles.clear();
    assert!(matches!(
        World::new(
            table(),
            vec![empty],
            GripperModel::default(),
            ContactParams::default()
        ),
        Err(WorldError::InvalidMesh { .. })
    ));

    let mut w = world(vec![standard_box()]);
    let mut nan_pose = top_down(0.5, 0.0, 0.75, 0.0);
    nan_pose.translation.vector.x = f32::NAN;
    let err = w.set_gripper(nan_pose, 0.05).unwrap_err();
    assert!(matches!(err, WorldError::InvalidPose { .. }), "{err}");
    assert!(err.to_string().contains("NaN"), "{err}");
    assert!(matches!(
        w.open_gripper(f32::NAN),
        Err(WorldError::OpeningOutOfRange { .. })
    ));
    assert!(matches!(
        w.set_gripper(top_down(0.5, 0.0, 0.75, 0.0), -0.01),
        Err(WorldError::OpeningOutOfRange { .. })
    ));
    assert!(matches!(
        w.set_object_pose(3, Isometry3::identity()),
        Err(WorldError::NoSuchObject { index: 3, count: 1 })
    ));
    // Nothing of that changed the world.
    assert_eq!(w.gripper().pose, Isometry3::identity());
    assert_eq!(
        w.object_pose(0).unwrap(),
        Isometry3::translation(0.5, 0.0, TOP)
    );
}

#[test]
fn holds_a_can_and_a_mug_built_by_the_primitives() {
    use sim::primitives::{cup, cylinder, mesh_properties};
    let from_primitive = |mesh: TriangleMesh, x: f32| {
        let props = mesh_properties(&mesh);
        WorldObject {
            name: "primitive".into(),
            pose: Isometry3::translation(x, 0.0, TOP),
            mass_kg: 0.3,
            center_of_mass_m: props.center_of_mass_m,
            mesh,
        }
    };
    let can = from_primitive(cylinder(0.03, 0.12, 32).unwrap(), 0.3);
    // The handle points along +x, out of the way of pads closing along y.
    let mug = from_primitive(cup(0.03, 0.1, 0.003, true, 32).unwrap(), 0.7);
    let mut w = world(vec![can, mug]);

    for (index, x) in [(0, 0.3), (1, 0.7)] {
        w.set_gripper(top_down(x, 0.0, TOP + 0.04, 0.0), PG70_MAX)
            .unwrap();
        let grasp = w.close_gripper().unwrap();
        assert_eq!(grasp.object, index);
        // 32 facets: the width across them lies between r·cos(π/32) and r, doubled.
        let inscribed = 0.06 * (PI / 32.0).cos();
        assert!(
            grasp.width_m >= inscribed - 1e-5 && grasp.width_m <= 0.06 + 1e-5,
            "{grasp:?}"
        );
        for c in grasp.contacts {
            assert!(c.angle_deg < 360.0 / 32.0, "{c:?}");
        }
        assert_eq!(
            w.open_gripper(PG70_MAX),
            Ok(Release::Placed { object: index })
        );
    }
}

/// A can (radius 30 mm, 100 mm high) with a rolled rim: 1.5 mm proud at 96 mm, its flanks
/// about 37° off the vertical.
fn rimmed_can() -> WorldObject {
    use sim::primitives::{mesh_properties, revolved};
    let profile = [
        (0.0, 0.0),
        (0.03, 0.0),
        (0.03, 0.094),
        (0.0315, 0.096),
        (0.03, 0.098),
        (0.029, 0.1),
        (0.0, 0.1),
    ];
    let mesh = revolved(&profile, 64).unwrap();
    let props = mesh_properties(&mesh);
    WorldObject {
        name: "rimmed can".into(),
        pose: Isometry3::translation(0.5, 0.0, TOP),
        mass_kg: 0.3,
        center_of_mass_m: props.center_of_mass_m,
        mesh,
    }
}

#[test]
fn holds_a_can_by_its_rim_found_between_the_sample_rows() {
    // Tips at 80.2 mm: the pad's sample rows lie at 80.2, 85.2, 90.2, 95.2 and 100.2 mm, and
    // the one at 95.2 mm meets the rim's lower flank first (normal 37° down). The pad itself
    // touches the rim where it is widest, at 96 mm, square to it.
    let mut w = world(vec![rimmed_can()]);
    w.set_gripper(top_down(0.5, 0.0, TOP + 0.0802, 0.0), PG70_MAX)
        .unwrap();
    let grasp = w.close_gripper().unwrap();
    // 64 facets: across the rim between 2·31.5 mm·cos(π/64) and 63 mm, less what the search's
    // 0.5 mm steps along the pad miss of the ring on its 0.75 mm/mm flanks (0.19 mm a side).
    let inscribed = 0.063 * (PI / 64.0).cos() - 2.0 * 0.75 * 0.00025;
    assert!(
        grasp.width_m >= inscribed - 1e-5 && grasp.width_m <= 0.063 + 1e-5,
        "width {} across the rim",
        grasp.width_m
    );
    for c in grasp.contacts {
        assert!(c.angle_deg < 360.0 / 64.0, "{c:?}");
        assert!(c.normal.z.abs() < 1e-3, "{c:?}");
    }
}

#[test]
fn refuses_a_cone_that_widens_under_the_fingertips_between_the_sample_columns() {
    // The same can upside down, gripped with the tips 1 mm above the rim's widest ring (now
    // at 4 mm): the pad's tip edge rests on the flank, which leans 37° out under it, wherever
    // the search across the pad lands.
    let mut can = rimmed_can();
    let flip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    can.pose = Isometry3::from_parts(Translation3::new(0.5, 0.0, TOP + 0.1), flip);
    let mut w = world(vec![can]);
    w.set_gripper(top_down(0.5, 0.0, TOP + 0.005, 0.0), PG70_MAX)
        .unwrap();
    match w.close_gripper() {
        Err(GraspFailure::OutsideFrictionCone {
            angle_deg,
            pad_offset_m,
            ..
        }) => {
            assert!(angle_deg > 30.0, "{angle_deg}");
            assert!(
                pad_offset_m[1].abs() < 1e-3,
                "touch {pad_offset_m:?} not at the tip"
            );
        }
        other => panic!("expected a friction cone refusal at the fingertips, got {other:?}"),
    }
}
