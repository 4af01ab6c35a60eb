//! A publisher killed with SIGKILL is detected as dead and what it left in shared memory is
//! removed, so its service can be used again.

use std::path::Path;
use std::time::Duration;

use autodidact_tests::*;
use shared_types::CloudHeader;
use transport::{CloudSubscriber, NodeLiveness, Recv, Transport};

fn start_capture(dir: &Path, config: &Path, wait_for_subscribers: u32) -> ChildGuard {
    spawn_capture(
        dir,
        config,
        &["--wait-for-subscribers", &wait_for_subscribers.to_string()],
    )
}

/// A looping 50 Hz replay of one synthetic file, under the test's own prefix.
fn looping_system(test: &str) -> (TempDir, String, std::path::PathBuf) {
    let dir = TempDir::new(test);
    let prefix = unique_prefix(test);
    let file = write_synthetic_cloud(dir.path(), "one.pcd", 500, cloud_io::pcd::Encoding::Binary);
    let config = write_configs(
        dir.path(),
        &prefix,
        1000,
        &replay_toml(
            "rate_hz = 50.0",
            &format!("{}\nloop = true", source_line(&file)),
        ),
    );
    (dir, prefix, config)
}

fn first_cloud(t: &Transport) -> CloudHeader {
    let sub =
        CloudSubscriber::<CloudHeader>::new(t, "camera/points", Duration::from_secs(30)).unwrap();
    match sub.recv_timeout(Duration::from_secs(30)).unwrap() {
        Recv::Data(c) => *c.header(),
        other => panic!("no cloud: {other:?}"),
    }
}

#[test]
fn killed_publisher_is_detected_dead_and_its_resources_are_cleaned_up() {
    let (dir, prefix, config) = looping_system("dead_node");
    let t = Transport::open("test_watch", &transport_config(dir.path())).unwrap();

    let mut capture = start_capture(dir.path(), &config, 0);
    let pid = capture.pid();
    first_cloud(&t);
    capture.kill_hard();

    let nodes = t.list_nodes().unwrap();
    let killed = nodes
        .iter()
        .find(|n| n.pid == Some(pid))
        .expect("the killed node is still listed");
    assert_eq!(killed.state, NodeLiveness::Dead, "{nodes:?}");
    assert_eq!(killed.name, "capture");

    let report = t.cleanup_dead_nodes();
    assert!(
        report.dead_found >= 1 && report.cleaned >= 1 && report.failed == 0,
        "{report:?}"
    );
    let nodes = t.list_nodes().unwrap();
    assert!(nodes.iter().all(|n| n.pid != Some(pid)), "{nodes:?}");
    let services = t.list_services().unwrap();
    assert!(
        services
            .iter()
            .all(|s| s.nodes.iter().all(|n| !n.ends_with("(dead)"))),
        "{services:?}"
    );

    // The service works again: a restarted capture publishes from sequence 0 (it waits for
    // our subscriber, so the first cloud is not missed).
    let mut restarted = start_capture(dir.path(), &config, 1);
    assert_eq!(first_cloud(&t).sequence, 0);
    restarted.terminate(Duration::from_secs(5));
    drop(t);
    remove_prefix_leftovers(&prefix);
}

#[test]
fn a_new_node_cleans_up_after_a_crashed_one_at_start() {
    let (dir, prefix, config) = looping_system("startup_cleanup");
    let mut capture = start_capture(dir.path(), &config, 0);
    {
        let t = Transport::open("test_probe", &transport_config(dir.path())).unwrap();
        first_cloud(&t);
    }
    capture.kill_hard();
    let t = Transport::open("test_after", &transport_config(dir.path())).unwrap();
    let report = t.startup_cleanup();
    assert!(report.dead_found >= 1 && report.cleaned >= 1, "{report:?}");
    drop(t);
    remove_prefix_leftovers(&prefix);
}
