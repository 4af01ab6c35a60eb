//! The chain on simulated scenes whose answer is known, the tracker over moving frames, and
//! frames that hold nothing usable.

use nalgebra::{Isometry3, Translation3};
use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, InputFrame, Perception, PerceptionError};
use shared_types::PointXYZRGB;
use shared_types::msg::tracked::TrackStatus;
use sim::render::KinectSim;
use sim::truth::{render_scene, scene_poses};

mod common;

use common::{base_frame, scene};

#[test]
fn every_simulated_object_is_its_own_cluster() {
    let scene = scene("table_primitives.toml");
    let mut sensor = KinectSim::new(scene.camera.clone(), 3);
    let frame = render_scene(&mut sensor, &scene, &scene_poses(&scene));
    let mut p = Perception::new(PerceptionConfig::default());
    let result = p.segment(&base_frame(&frame)).unwrap();
    let table = result.table.expect("the table is found");
    assert!(
        (table.signed_distance(&nalgebra::Point3::new(0.9, 0.0, scene.table.top_z_m))).abs() < 0.01
    );
    let mut labels = Vec::new();
    p.raw_labels(frame.cloud.points.len(), &mut labels);
    let ious = common::best_ious(&frame.labels, &labels);
    for o in &scene.objects {
        let best = ious[&o.label];
        assert!(
            best >= 0.5,
            "{}: IoU {best:.2} ({:?})",
            o.name,
            result.objects
        );
    }
    assert!(
        result.objects.len() <= scene.objects.len() + 1,
        "{:?}",
        result.objects
    );
}

#[test]
fn the_tracker_follows_a_moving_object_loses_it_and_locks_another() {
    let scene = scene("table_primitives.toml");
    let mut sensor = KinectSim::new(scene.camera.clone(), 9);
    let mut config = PerceptionConfig::default();
    config.tracking.max_misses = 3;
    let mut p = Perception::new(config);
    let mut poses = scene_poses(&scene);
    let first = p
        .process(&base_frame(&render_scene(&mut sensor, &scene, &poses)))
        .unwrap();
    let track = first.track.unwrap();
    assert_eq!(track.status, TrackStatus::Tracking);
    let locked = track.candidate.unwrap();
    let start = first.objects[locked].centroid_m;
    // The locked object: the scene object whose pose is nearest that centroid.
    let index = (0..poses.len())
        .min_by(|&a, &b| {
            let d = |i: usize| {
                (poses[i].translation.vector.xy() - nalgebra::Vector2::new(start[0], start[1]))
                    .norm()
            };
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    assert!(!p.full_resolution().is_empty() && !p.low_resolution().is_empty());
    // Slide it 2 cm per frame along −x (towards the robot): followed, same track.
    for k in 1..=4 {
        poses[index] = Translation3::new(-0.02, 0.0, 0.0) * poses[index];
        let r = p
            .process(&base_frame(&render_scene(&mut sensor, &scene, &poses)))
            .unwrap();
        let u = r.track.unwrap();
        assert_eq!(
            (u.status, u.track_id),
            (TrackStatus::Tracking, track.track_id),
            "frame {k}"
        );
        let c = r.objects[u.candidate.unwrap()].centroid_m;
        assert!(
            (c[0] - (start[0] - 0.02 * k as f32)).abs() < 0.01,
            "frame {k}: {c:?}"
        );
    }
    // Taken away (far out of the workspace): lost for max_misses frames, then a new lock.
    poses[index] = Isometry3::translation(5.0, 5.0, 0.0);
    for _ in 0..3 {
        let u = p
            .process(&base_frame(&render_scene(&mut sensor, &scene, &poses)))
            .unwrap()
            .track
            .unwrap();
        assert_eq!(u.status, TrackStatus::Lost);
        assert!(p.full_resolution().is_empty());
    }
    let u = p
        .process(&base_frame(&render_scene(&mut sensor, &scene, &poses)))
        .unwrap()
        .track
        .unwrap();
    assert_eq!(u.status, TrackStatus::Tracking);
    assert_eq!(u.track_id, track.track_id + 1);
}

#[test]
fn frames_without_anything_usable_give_empty_results() {
    let mut p = Perception::new(PerceptionConfig::default());
    for frame in [InputFrame::Base, InputFrame::Camera] {
        // All NaN.
        let nan = vec![PointXYZRGB::INVALID; 640 * 480];
        let r = p
            .segment(&FrameInput {
                points: &nan,
                width: 640,
                height: 480,
                frame,
                viewpoint: None,
            })
            .unwrap();
        assert!(r.objects.is_empty() && r.table.is_none());
        // Empty.
        let r = p
            .segment(&FrameInput {
                points: &[],
                width: 0,
                height: 0,
                frame,
                viewpoint: None,
            })
            .unwrap();
        assert!(r.objects.is_empty());
        // No plane: a small blob floating in the workspace.
        let blob: Vec<_> = (0..400)
            .map(|i| {
                PointXYZRGB::new(
                    0.8 + (i % 20) as f32 * 0.002,
                    (i / 20) as f32 * 0.002,
                    0.9,
                    0,
                )
            })
            .collect();
        let r = p
            .segment(&FrameInput {
                points: &blob,
                width: 400,
                height: 1,
                frame,
                viewpoint: None,
            })
            .unwrap();
        assert!(r.table.is_none() && r.objects.is_empty(), "{r:?}");
        let mut labels = vec![];
        p.raw_labels(blob.len(), &mut labels);
        assert!(labels.iter().all(|l| *l == 0));
    }
    let err = p
        .segment(&FrameInput {
            points: &[PointXYZRGB::INVALID; 5],
            width: 2,
            height: 2,
            frame: InputFrame::Base,
            viewpoint: None,
        })
        .unwrap_err();
    assert!(matches!(err, PerceptionError::Layout { points: 5, .. }));
    assert_eq!(
        err.to_string(),
        "frame of 5 points does not match its layout 2×2"
    );
}

#[test]
fn a_frame_without_a_table_is_a_miss_for_the_tracker() {
    // Nothing of the last frame may stand in for this one's objects.
    let scene = scene("table_primitives.toml");
    let mut sensor = KinectSim::new(scene.camera.clone(), 4);
    let frame = render_scene(&mut sensor, &scene, &scene_poses(&scene));
    let mut p = Perception::new(PerceptionConfig::default());
    let locked = p.process(&base_frame(&frame)).unwrap().track.unwrap();
    assert_eq!(locked.status, TrackStatus::Tracking);
    let nan = vec![PointXYZRGB::INVALID; frame.cloud.points.len()];
    let r = p
        .process(&FrameInput {
            points: &nan,
            width: frame.cloud.width,
            height: frame.cloud.height,
            frame: InputFrame::Base,
            viewpoint: None,
        })
        .unwrap();
    let u = r.track.unwrap();
    assert!(r.objects.is_empty());
    assert_eq!((u.status, u.candidate), (TrackStatus::Lost, None), "{u:?}");
    assert!(p.full_resolution().is_empty());
}
