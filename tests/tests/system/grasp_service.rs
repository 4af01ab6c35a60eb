//! Capture (simulator) → perception → grasp over shared memory: grasps for the tracked object
//! arrive with the stage stamps of all three processes, and one of them can be executed.

use std::time::Duration;

use autodidact_tests::*;
use shared_types::StageId;
use shared_types::msg::grasp::{GraspResult, GraspVerdict};
use transport::{MessageSubscriber, Recv, Transport};

#[test]
fn grasp_publishes_a_grasp_for_the_tracked_object_of_simulated_frames() {
    let dir = TempDir::new("grasp_service");
    let prefix = unique_prefix("grasp_service");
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
    let _grasp = spawn_service(dir.path(), "autodidact-grasp", "grasp.toml", "grasp.log");
    let log = || {
        let read = |name: &str| std::fs::read_to_string(dir.path().join(name)).unwrap_or_default();
        format!(
            "grasp log:\n{}\nperception log:\n{}",
            read("grasp.log"),
            read("perception.log")
        )
    };
    let t = Transport::open("test_grasp", &transport_config(dir.path())).unwrap();
    let poses = MessageSubscriber::<GraspResult>::new(&t, "grasp/pose", Duration::from_secs(60))
        .unwrap_or_else(|e| panic!("{e}\n{}", log()));

    // Every answer carries the three stages and decodes; within a few frames of the lock one
    // of them is a valid grasp on an object standing on the table (top at 0.5 m).
    let mut seen = Vec::new();
    let mut executable = None;
    for i in 0..20 {
        let g = match poses.recv_timeout(Duration::from_secs(60)) {
            Ok(Recv::Data(g)) => g.message,
            other => panic!("grasp/pose message {i}: {other:?}\n{}", log()),
        };
        let stamps = &g.trace.stamps;
        let (Some(_), Some(perception), Some(grasp)) = (
            stamps.get(StageId::Capture),
            stamps.get(StageId::Perception),
            stamps.get(StageId::Grasp),
        ) else {
            panic!("stage stamps missing: {stamps:?}\n{}", log());
        };
        assert!(
            grasp.in_ns >= perception.out_ns && grasp.out_ns >= grasp.in_ns,
            "{stamps:?}\n{}",
            log()
        );
        assert!(g.track_id > 0, "{g:?}\n{}", log());
        let Some(verdict) = GraspVerdict::from_raw(g.verdict) else {
            panic!("verdict {} does not decode: {g:?}\n{}", g.verdict, log());
        };
        assert!(g.compute_time_ns > 0, "{g:?}\n{}", log());
        let z = g.tcp_position_m[2];
        seen.push((verdict, z));
        if verdict == GraspVerdict::Valid && g.is_executable() && (0.5..0.8).contains(&z) {
            executable = Some(g);
            break;
        }
    }
    assert!(
        executable.is_some(),
        "no executable grasp with the TCP 0.5..0.8 m high in 20 messages (verdict, tcp z): \
         {seen:?}\n{}",
        log()
    );
    drop((poses, t));
    remove_prefix_leftovers(&prefix);
}
