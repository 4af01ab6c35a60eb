//! Capture (simulator) → perception over shared memory: objects and the tracked object arrive
//! with the stage stamps of both processes.

use std::time::Duration;

use autodidact_tests::*;
use shared_types::StageId;
use shared_types::msg::tracked::{ObjectList, TrackStatus, TrackedHeader};
use transport::{CloudSubscriber, MessageSubscriber, Recv, Transport};

#[test]
fn perception_publishes_objects_and_the_tracked_object_of_simulated_frames() {
    let dir = TempDir::new("perception_service");
    let prefix = unique_prefix("perception_service");
    let config = write_configs(
        dir.path(),
        &prefix,
        307_200,
        &sim_capture_toml("scenes/table_primitives.toml", 10.0),
    );
    let _capture = spawn_capture(dir.path(), &config, &[]);
    let _perception = spawn_service(
        dir.path(),
        "autodidact-perception",
        "perception.toml",
        "perception.log",
    );
    let log = || std::fs::read_to_string(dir.path().join("perception.log")).unwrap_or_default();
    let t = Transport::open("test_perception", &transport_config(dir.path())).unwrap();
    let objects =
        MessageSubscriber::<ObjectList>::new(&t, "perception/objects", Duration::from_secs(60))
            .unwrap_or_else(|e| panic!("{e}\n{}", log()));
    let tracked =
        CloudSubscriber::<TrackedHeader>::new(&t, "perception/tracked", Duration::from_secs(60))
            .unwrap();

    let Recv::Data(list) = objects.recv_timeout(Duration::from_secs(60)).unwrap() else {
        panic!("no objects\n{}", log());
    };
    let list = list.message;
    assert!(list.as_slice().len() >= 5, "{:?}", list.as_slice());
    assert!(list.trace.stamps.get(StageId::Capture).is_some());
    assert!(list.trace.stamps.get(StageId::Perception).is_some());

    // The tracker locks within a few frames; its message carries both clouds.
    let mut locked = None;
    for _ in 0..20 {
        match tracked.recv_timeout(Duration::from_secs(60)).unwrap() {
            Recv::Data(s) if s.header().status() == Some(TrackStatus::Tracking) => {
                let h = *s.header();
                let (full, low) = h.split(s.points()).expect("counts add up");
                assert!(
                    full.len() > 500 && !low.is_empty(),
                    "{} full, {} low",
                    full.len(),
                    low.len()
                );
                assert!(full.iter().all(|p| p.is_finite()));
                locked = Some(h);
                break;
            }
            Recv::Data(_) => {}
            other => panic!("{other:?}\n{}", log()),
        }
    }
    let h = locked.expect("an object was locked");
    let capture = h.cloud.stamps.get(StageId::Capture).unwrap();
    let perception = h.cloud.stamps.get(StageId::Perception).unwrap();
    assert!(perception.in_ns >= capture.out_ns && perception.out_ns >= perception.in_ns);
    assert!(h.object.track_id > 0);
    assert!(
        h.table_plane[2] > 0.9,
        "table normal up: {:?}",
        h.table_plane
    );
    drop((objects, tracked, t));
    remove_prefix_leftovers(&prefix);
}
