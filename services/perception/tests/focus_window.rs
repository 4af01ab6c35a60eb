//! While an object is tracked, only the pixels that can see the focus box (fig. 1.9) are
//! read: what the chain finds must be exactly what it finds reading the whole frame, with far
//! fewer pixels read; a camera that moved or a cloud that is not an image falls back to the
//! whole frame.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, FrameResult, InputFrame, Perception};
use shared_types::PointXYZRGB;
use sim::render::{KinectSim, SimFrame};
use sim::truth::{render_scene, scene_poses};

mod common;

use common::{base_frame, scene};

fn chains() -> (Perception, Perception) {
    let windowed = PerceptionConfig::default();
    assert!(windowed.tracking.focus_window, "on by default");
    let mut whole = windowed.clone();
    whole.tracking.focus_window = false;
    (Perception::new(windowed), Perception::new(whole))
}

/// Both chains on one frame: the same objects, track, table and full-resolution crop, bit
/// for bit. Returns the windowed chain's result.
fn same_results(
    windowed: &mut Perception,
    whole: &mut Perception,
    input: &FrameInput<'_>,
    what: &str,
) -> FrameResult {
    let a = windowed.process(input).unwrap();
    let b = whole.process(input).unwrap();
    assert_eq!(a.objects, b.objects, "{what}: objects");
    assert_eq!(a.track, b.track, "{what}: track");
    assert_eq!(a.table, b.table, "{what}: table");
    assert_eq!(a.working_to_input, b.working_to_input, "{what}: frame");
    assert_eq!(
        windowed.full_resolution(),
        whole.full_resolution(),
        "{what}: full resolution"
    );
    assert_eq!(
        windowed.low_resolution(),
        whole.low_resolution(),
        "{what}: low resolution"
    );
    let n = input.points.len();
    let (mut la, mut lb) = (Vec::new(), Vec::new());
    windowed.raw_labels(n, &mut la);
    whole.raw_labels(n, &mut lb);
    assert_eq!(la, lb, "{what}: labels");
    assert_eq!(
        b.pixels_read, n,
        "{what}: the whole chain reads every pixel"
    );
    a
}

#[test]
fn a_tracked_object_moving_over_the_table_is_found_the_same_reading_a_fraction_of_the_frame() {
    let scene = scene("table_primitives.toml");
    let mut sensor = KinectSim::new(scene.camera.clone(), 21);
    let (mut windowed, mut whole) = chains();
    let mut poses = scene_poses(&scene);
    let frame = render_scene(&mut sensor, &scene, &poses);
    let first = same_results(&mut windowed, &mut whole, &base_frame(&frame), "frame 0");
    assert_eq!(
        first.pixels_read,
        frame.cloud.points.len(),
        "not yet locked"
    );
    let locked = first.track.unwrap().candidate.expect("an object is locked");
    let c = first.objects[locked].centroid_m;
    let index = (0..poses.len())
        .min_by(|&a, &b| {
            let d = |i: usize| {
                (poses[i].translation.vector.xy() - nalgebra::Vector2::new(c[0], c[1])).norm()
            };
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    let mut fractions = Vec::new();
    for k in 1..=8 {
        // 2 cm a frame, turning: the window follows.
        poses[index] = Translation3::new(0.02, 0.0, 0.0)
            * poses[index]
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.1);
        let frame = render_scene(&mut sensor, &scene, &poses);
        let r = same_results(
            &mut windowed,
            &mut whole,
            &base_frame(&frame),
            &format!("frame {k}"),
        );
        assert!(!windowed.full_resolution().is_empty(), "frame {k}");
        fractions.push(r.pixels_read as f64 / frame.cloud.points.len() as f64);
        eprintln!(
            "frame {k}: {:.0} % of the frame read",
            100.0 * fractions[k - 1]
        );
    }
    assert!(
        fractions.iter().all(|f| *f < 0.5),
        "fraction of the frame read while tracking: {fractions:?}"
    );
}

/// A camera-frame cloud (what a sensor writes to a PCD): the simulated frame moved back into
/// the camera's optical frame.
fn camera_frame(frame: &SimFrame) -> Vec<PointXYZRGB> {
    let vp = &frame.cloud.viewpoint;
    let q = vp.quaternion; // [w, x, y, z]
    let pose = Isometry3::from_parts(
        Translation3::from(Vector3::from(vp.translation)),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])),
    )
    .inverse();
    frame
        .cloud
        .points
        .iter()
        .map(|p| {
            if p.is_finite() {
                let c = pose * nalgebra::Point3::new(p.x, p.y, p.z);
                PointXYZRGB::new(c.x, c.y, c.z, p.rgb)
            } else {
                *p
            }
        })
        .collect()
}

fn camera_input<'a>(points: &'a [PointXYZRGB], frame: &SimFrame) -> FrameInput<'a> {
    FrameInput {
        points,
        width: frame.cloud.width,
        height: frame.cloud.height,
        frame: InputFrame::Camera,
        viewpoint: None,
    }
}

#[test]
fn camera_frame_input_keeps_its_table_frame_and_reads_only_the_window() {
    let scene = scene("table_primitives.toml");
    let mut sensor = KinectSim::new(scene.camera.clone(), 5);
    let (mut windowed, mut whole) = chains();
    let poses = scene_poses(&scene);
    let mut read = Vec::new();
    for k in 0..5 {
        let frame = render_scene(&mut sensor, &scene, &poses);
        let points = camera_frame(&frame);
        let r = same_results(
            &mut windowed,
            &mut whole,
            &camera_input(&points, &frame),
            &format!("frame {k}"),
        );
        assert!(r.table.is_some() && !r.objects.is_empty(), "frame {k}");
        read.push(r.pixels_read);
    }
    let n = 640 * 480;
    assert_eq!(read[0], n, "the first frame finds up over all of it");
    assert!(
        read[1..].iter().all(|&r| r < n / 2),
        "pixels read: {read:?}"
    );
}

#[test]
fn a_camera_that_moved_or_a_cloud_that_is_no_image_is_read_whole() {
    let scene = scene("table_primitives.toml");
    let mut sensor = KinectSim::new(scene.camera.clone(), 8);
    let (mut windowed, mut whole) = chains();
    let poses = scene_poses(&scene);
    let frame = render_scene(&mut sensor, &scene, &poses);
    same_results(&mut windowed, &mut whole, &base_frame(&frame), "lock");
    let r = same_results(&mut windowed, &mut whole, &base_frame(&frame), "tracked");
    assert!(r.pixels_read < frame.cloud.points.len() / 2);

    // The camera turned 3° about its own position (the viewpoint is where it was): the map
    // no longer agrees, so the whole frame is read, and the results stay the same.
    let mut turned_scene = scene.clone();
    turned_scene.camera.rpy_rad[2] += 3f64.to_radians();
    let mut turned_sensor = KinectSim::new(turned_scene.camera.clone(), 8);
    let frame = render_scene(&mut turned_sensor, &turned_scene, &poses);
    let r = same_results(&mut windowed, &mut whole, &base_frame(&frame), "turned");
    assert_eq!(r.pixels_read, frame.cloud.points.len(), "read whole");

    // Rows out of order: no map fits, every frame is read whole and found the same.
    let frame = render_scene(&mut sensor, &scene, &poses);
    let w = frame.cloud.width as usize;
    let mut shuffled = frame.cloud.points.clone();
    let rows: Vec<Vec<PointXYZRGB>> = shuffled.chunks(w).map(<[_]>::to_vec).collect();
    for (k, row) in rows.iter().enumerate() {
        let to = (k * 7) % rows.len(); // 480 rows, 7 coprime: a permutation
        shuffled[to * w..(to + 1) * w].copy_from_slice(row);
    }
    let mut input = base_frame(&frame);
    input.points = &shuffled;
    let (mut windowed, mut whole) = chains();
    for k in 0..3 {
        let r = same_results(&mut windowed, &mut whole, &input, &format!("shuffled {k}"));
        assert_eq!(r.pixels_read, shuffled.len(), "shuffled {k}");
    }
}
