//! `autodidact-schunk-sim` as a process on a shared-memory bus, seen by `autodidact can probe`
//! and by a CANopen master in this process; a bad config is refused naming its key.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use autodidact_tests::*;
use schunk::bus::shm::ShmBus;
use schunk::canopen::NodeId;
use schunk::canopen::nmt::{NmtCommand, NmtTarget};
use schunk::master::canopen::{CanOpenMaster, MasterConfig};
use shared_types::msg::modules::ModuleStates;
use transport::{MessageSubscriber, Recv, Transport};

fn start_sim(dir: &std::path::Path, bus: &str, config: &str) -> ChildGuard {
    let file = dir.join("schunk-sim.toml");
    std::fs::write(&file, config).unwrap();
    ChildGuard::spawn(
        "autodidact-schunk-sim",
        Command::new(bin("autodidact-schunk-sim"))
            .args(["--bus", bus, "--config"])
            .arg(&file)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.join("sim.log")).unwrap()),
    )
    .unwrap()
}

fn probe(dir: &std::path::Path, bus: &str) -> serde_json::Value {
    let out = Command::new(bin("autodidact"))
        .args(["can", "probe", "--bus", bus, "--json", "--config-dir"])
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_default_arm_answers_a_probe_and_a_master_over_shared_memory() {
    let dir = TempDir::new("schunk_sim");
    let prefix = unique_prefix("schunk_sim");
    write_configs(dir.path(), &prefix, 1000, "");
    let sim = start_sim(dir.path(), "shm:arm", "");
    let log = || std::fs::read_to_string(dir.path().join("sim.log")).unwrap_or_default();
    let t = Transport::open("test_schunk", &transport_config(dir.path())).unwrap();
    // The positions service appears once the emulator runs.
    let states =
        MessageSubscriber::<ModuleStates>::new(&t, "sim/arm_modules", Duration::from_secs(60))
            .unwrap_or_else(|e| panic!("{e}\n{}", log()));
    let Recv::Data(s) = states.recv_timeout(Duration::from_secs(30)).unwrap() else {
        panic!("no module states\n{}", log());
    };
    assert_eq!(s.message.count, 8);
    assert_eq!(&s.message.nodes[..8], &[3, 4, 5, 6, 7, 8, 9, 10]);
    assert_eq!(s.message.gripper[7], 1);

    // `autodidact can probe`: eight CiA 402 drives, switch on disabled, at zero.
    let v = probe(dir.path(), "shm:arm");
    let found = v.as_array().unwrap_or_else(|| panic!("{v}"));
    let nodes: Vec<u64> = found.iter().map(|m| m["node"].as_u64().unwrap()).collect();
    assert_eq!(nodes, vec![3, 4, 5, 6, 7, 8, 9, 10], "{v}");
    for m in found {
        assert_eq!(m["protocol"], "canopen", "{m}");
        assert!(
            m["state"].as_str().unwrap().contains("switch on disabled"),
            "{m}"
        );
        assert!(m["position"].as_f64().unwrap().abs() < 1e-6, "{m}");
    }

    // A master in this process starts the nodes and moves joint 3 a little.
    let bus = ShmBus::open(&t, "arm").unwrap();
    let nodes: Vec<NodeId> = (3..=10).map(|n| NodeId::new(n).unwrap()).collect();
    let mut c = MasterConfig::cob3_9();
    c.sdo_timeout = Duration::from_secs(2);
    c.state_timeout = Duration::from_secs(10);
    let mut m = CanOpenMaster::new(&bus, c);
    m.nmt(NmtCommand::Start, NmtTarget::All).unwrap();
    let n3 = nodes[0];
    m.enable(n3).unwrap_or_else(|e| panic!("{e}\n{}", log()));
    let mut sp = 0.0;
    let deadline = Instant::now() + Duration::from_secs(30);
    while sp < 0.05 && Instant::now() < deadline {
        sp += 0.001;
        m.sync_cycle(&[(n3, sp)]).unwrap();
    }
    // The emulator's published state follows.
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut last = 0.0;
    while Instant::now() < deadline {
        if let Recv::Data(s) = states.recv_timeout(Duration::from_millis(200)).unwrap() {
            last = s.message.positions[0];
            if (last - 0.05).abs() < 0.002 {
                break;
            }
        }
    }
    assert!((last - 0.05).abs() < 0.002, "joint 3 at {last}\n{}", log());
    drop(sim);
    remove_prefix_leftovers(&prefix);
}

#[test]
fn an_smp_gripper_answers_the_probe_and_a_bad_config_is_refused() {
    let dir = TempDir::new("schunk_sim_smp");
    let prefix = unique_prefix("schunk_sim_smp");
    write_configs(dir.path(), &prefix, 1000, "");
    let config = "[[modules]]\nnode = 12\nname = \"pg70\"\nkind = \"gripper\"\nprotocol = \"smp\"\n\
                  min = 0.0\nmax = 0.068\nmax_velocity = 0.083\nmax_acceleration = 0.32\ninitial = 0.03\n";
    let _sim = start_sim(dir.path(), "shm:grip", config);
    let t = Transport::open("test_schunk_smp", &transport_config(dir.path())).unwrap();
    MessageSubscriber::<ModuleStates>::new(&t, "sim/arm_modules", Duration::from_secs(60)).unwrap();
    let v = probe(dir.path(), "shm:grip");
    let found = v.as_array().unwrap();
    assert_eq!(found.len(), 1, "{v}");
    assert_eq!(found[0]["node"], 12);
    assert_eq!(found[0]["protocol"], "smp");
    // 30 mm in the PG70's unit system (mm).
    assert!(
        (found[0]["position"].as_f64().unwrap() - 30.0).abs() < 0.01,
        "{v}"
    );

    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "tick_ms = 0.0\n").unwrap();
    let out = Command::new(bin("autodidact-schunk-sim"))
        .args(["--bus", "shm:x", "--duration", "1", "--config"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("tick_ms"));
    remove_prefix_leftovers(&prefix);
}
