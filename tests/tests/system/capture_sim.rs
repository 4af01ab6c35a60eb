//! The capture process with the simulated Kinect: clouds in the base frame and the ground
//! truth beside them, over shared memory to another process.

use std::time::Duration;

use autodidact_tests::*;
use shared_types::{CloudHeader, FrameId};
use transport::{CloudSubscriber, LabelSubscriber, Recv, Transport};

#[test]
fn sim_backend_publishes_frames_with_their_ground_truth() {
    let dir = TempDir::new("capture_sim");
    let prefix = unique_prefix("capture_sim");
    let scene = repo_config_dir().join("scenes/table_primitives.toml");
    let config = write_configs(
        dir.path(),
        &prefix,
        307_200,
        &format!(
            "backend = \"sim\"\nmax_frames = 2\nwait_for_subscribers = 1\n[sim]\nscene = {:?}\nseed = 5\n",
            scene.display().to_string()
        ),
    );
    let mut capture = spawn_capture(dir.path(), &config, &["--afap"]);
    let t = Transport::open("test_sim", &transport_config(dir.path())).unwrap();
    // Truth first: capture waits only for the cloud subscriber, so the truth one must already
    // be connected when the first frame goes out.
    let truth = LabelSubscriber::new(&t, "sim/truth", Duration::from_secs(30))
        .unwrap_or_else(|e| panic!("{e}\n{}", capture_log(dir.path())));
    let clouds =
        CloudSubscriber::<CloudHeader>::new(&t, "camera/points", Duration::from_secs(30)).unwrap();
    let scene = sim::scene::load_scene(&scene).unwrap();
    for seq in 0..2u64 {
        let Recv::Data(cloud) = clouds.recv_timeout(Duration::from_secs(30)).unwrap() else {
            panic!("no cloud {seq}\n{}", capture_log(dir.path()));
        };
        let Recv::Data(labels) = truth.recv_timeout(Duration::from_secs(30)).unwrap() else {
            panic!("no truth {seq}\n{}", capture_log(dir.path()));
        };
        let h = cloud.header();
        assert_eq!(h.sequence, seq);
        assert_eq!((h.width, h.height), (640, 480));
        assert_eq!(h.frame(), Some(FrameId::Base));
        assert_eq!(labels.header().cloud_sequence, seq);
        assert_eq!(labels.header().capture_stamp_ns, h.capture_stamp_ns);
        assert_eq!(labels.labels().len(), 640 * 480);
        // A label marks a valid point, and every object is seen.
        for (p, l) in cloud.points().iter().zip(labels.labels()) {
            assert!(*l == 0 || p.is_finite());
        }
        for o in &scene.objects {
            assert!(
                labels.labels().iter().filter(|l| **l == o.label).count() > 300,
                "{}",
                o.name
            );
        }
        let objects = labels.header().objects();
        assert_eq!(objects.len(), scene.objects.len());
        for (truth, o) in objects.iter().zip(&scene.objects) {
            assert_eq!(truth.label, u32::from(o.label));
            let t = truth.pose.to_isometry().translation.vector;
            assert!((t - o.pose.translation.vector).norm() < 1e-6);
        }
    }
    let status = capture
        .wait_timeout(Duration::from_secs(30))
        .expect("capture stops after 2 frames");
    assert!(status.success(), "{}", capture_log(dir.path()));
    drop((clouds, truth, t));
    remove_prefix_leftovers(&prefix);
}
