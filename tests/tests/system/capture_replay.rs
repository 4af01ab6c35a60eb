//! The capture process replays recorded clouds to a subscriber in another process over
//! shared memory (architecture test tier 2 + 3).

use std::path::Path;
use std::time::Duration;

use autodidact_tests::*;
use capture::frame_transform::FrameTransform;
use cloud_io::pcd::Encoding;
use shared_types::config::Extrinsics;
use shared_types::{CloudHeader, FrameId, PointXYZRGB, StageId};
use transport::{CloudSubscriber, Recv, Transport};

/// Replays `file` three times (lossless) and returns the clouds the subscriber got.
fn replay_three(
    test: &str,
    file: &Path,
    input_frame: &str,
) -> Vec<(CloudHeader, Vec<PointXYZRGB>)> {
    let dir = TempDir::new(test);
    let prefix = unique_prefix(test);
    let config = write_configs(
        dir.path(),
        &prefix,
        307_200,
        &replay_toml(
            "max_frames = 3\nwait_for_subscribers = 1",
            &format!(
                "{}\nloop = true\ninput_frame = \"{input_frame}\"",
                source_line(file)
            ),
        ),
    );
    // As fast as the subscriber takes them: lossless, nothing skipped.
    let mut capture = spawn_capture(dir.path(), &config, &["--afap"]);
    let t = Transport::open("test_sub", &transport_config(dir.path())).unwrap();
    let sub = CloudSubscriber::<CloudHeader>::new(&t, "camera/points", Duration::from_secs(30))
        .unwrap_or_else(|e| panic!("{e}\ncapture log:\n{}", capture_log(dir.path())));
    let mut got = Vec::new();
    while got.len() < 3 {
        match sub.recv_timeout(Duration::from_secs(30)).unwrap() {
            Recv::Data(c) => got.push((*c.header(), c.points().to_vec())),
            other => panic!(
                "after {} clouds: {other:?}\ncapture log:\n{}",
                got.len(),
                capture_log(dir.path())
            ),
        }
    }
    let status = capture
        .wait_timeout(Duration::from_secs(30))
        .expect("capture exits after max_frames");
    assert!(
        status.success(),
        "capture failed:\n{}",
        capture_log(dir.path())
    );
    drop(sub);
    drop(t);
    remove_prefix_leftovers(&prefix);
    got
}

fn check_header(h: &CloudHeader, sequence: u64) {
    assert_eq!(h.sequence, sequence);
    assert_eq!((h.width, h.height), (640, 480));
    assert_eq!(h.frame(), Some(FrameId::Base));
    assert!(h.capture_stamp_ns > 0);
    let stamp = h.stamps.get(StageId::Capture).expect("capture stage stamp");
    assert_eq!(stamp.in_ns, h.capture_stamp_ns);
    assert!(stamp.out_ns >= stamp.in_ns);
    assert_eq!(h.stamps.len(), 1);
}

#[test]
fn capture_replays_a_mosd_scene_and_a_subscriber_process_receives_identical_points() {
    let Some(file) = data_file("mosd/learn0.pcd") else {
        return;
    };
    let expected = cloud_io::pcd::read(&file).unwrap();
    let got = replay_three("replay_base", &file, "base");
    let mut last_stamp = 0;
    for (seq, (header, points)) in got.iter().enumerate() {
        check_header(header, seq as u64);
        assert!(header.capture_stamp_ns > last_stamp);
        last_stamp = header.capture_stamp_ns;
        assert_eq!(points.len(), expected.points.len());
        let differing = points
            .iter()
            .zip(&expected.points)
            .filter(|(a, b)| !a.bits_eq(b))
            .count();
        assert_eq!(
            differing, 0,
            "frame {seq}: {differing} points differ from the file"
        );
        // The scene keeps its NaN pixels in their slots.
        assert!(points.iter().filter(|p| !p.is_finite()).count() > 1000);
    }
}

#[test]
fn camera_frame_replay_arrives_in_the_base_frame() {
    let Some(file) = data_file("mosd/learn33.pcd") else {
        return;
    };
    let raw = cloud_io::pcd::read(&file).unwrap();
    let extrinsics = Extrinsics::default();
    let t = FrameTransform::new(extrinsics.pose().to_isometry());
    let got = replay_three("replay_camera", &file, "camera");
    let (header, points) = &got[0];
    check_header(header, 0);
    assert!(
        points
            .iter()
            .zip(&raw.points)
            .all(|(a, b)| a.bits_eq(&t.apply(b)))
    );
    assert_eq!(header.sensor_pose.translation_m, [0.0, 0.0, 1.1]);
    // The table lies below the camera: most valid points are lower than 1.1 m.
    let valid: Vec<_> = points.iter().filter(|p| p.is_finite()).collect();
    assert!(valid.iter().filter(|p| p.z < 1.1).count() * 10 > valid.len() * 9);
}

#[test]
fn capture_refuses_a_cloud_above_the_capacity_and_says_so() {
    let log = capture_failure("oversize_capture", 1000, |dir| {
        replay_toml(
            "",
            &source_line(&write_synthetic_cloud(
                dir,
                "synthetic.pcd",
                2000,
                Encoding::Binary,
            )),
        )
    });
    assert!(
        log.contains("synthetic.pcd: 2000 points exceed the cloud capacity of 1000"),
        "{log}"
    );
}

#[test]
fn capture_refuses_a_bad_config_naming_file_and_key() {
    let log = capture_failure("bad_config", 1000, |_| {
        replay_toml("rate_hz = -3.0", "source = \"x.pcd\"")
    });
    assert!(
        log.contains("capture.toml: rate_hz = -3.0: must be in [0.01, 1000]"),
        "{log}"
    );
}

#[test]
fn capture_reports_a_missing_replay_source() {
    let log = capture_failure("missing_source", 1000, |_| {
        replay_toml("", "source = \"nothing/*.pcd\"")
    });
    assert!(
        log.contains("nothing/*.pcd: matches no .pcd or .ply file"),
        "{log}"
    );
}
