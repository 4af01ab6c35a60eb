//! `autodidact-arm` as a process against `autodidact-schunk-sim` on a shared-memory bus: the
//! request-response goal interface, the grasp sequence with the jaws stopping on an object
//! (set through `sim/schunk_faults`), `arm/state` with its stamp, heartbeat refusal, and the
//! emergency stop from another client stopping every module.

use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use autodidact_tests::*;
use nalgebra::UnitQuaternion;
use shared_types::Pose;
use shared_types::StageId;
use shared_types::clock::monotonic_ns;
use shared_types::msg::FixedText;
use shared_types::msg::arm::{
    ArmCommand, ArmGoal, ArmGoalReply, ArmPhase, ArmState, Heartbeat, StepStatus,
};
use shared_types::msg::modules::{FaultCommand, FaultKind, ModuleStates};
use transport::{LabelSubscriber, MessagePublisher, MessageSubscriber, RequestClient, Transport};

/// Emulator and controller with the same fast joints, so the sequence takes seconds.
fn top_down(x: f64, y: f64, z: f64) -> Pose {
    let q = UnitQuaternion::from_euler_angles(0.0, std::f64::consts::PI, 0.0);
    let q = q.quaternion();
    Pose {
        translation_m: [x as f32, y as f32, z as f32],
        rotation_xyzw: [q.i, q.j, q.k, q.w].map(|v| v as f32),
    }
}

/// Sends heartbeats every 50 ms until dropped.
struct HeartbeatSender {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl HeartbeatSender {
    fn start(dir: &std::path::Path) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let cfg = transport_config(dir);
        let thread = std::thread::spawn(move || {
            let t = Transport::open("test_heartbeat", &cfg).unwrap();
            let mut p = MessagePublisher::<Heartbeat>::new(&t, "arm/heartbeat").unwrap();
            let mut n = 0;
            while !s.load(Ordering::Relaxed) {
                n += 1;
                let _ = p.send(Heartbeat {
                    sequence: n,
                    stamp_ns: monotonic_ns(),
                    sender: FixedText::new("test").0,
                });
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        Self {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for HeartbeatSender {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn wait_state(
    states: &MessageSubscriber<ArmState>,
    max: Duration,
    mut until: impl FnMut(&ArmState) -> bool,
) -> Option<ArmState> {
    let end = Instant::now() + max;
    while Instant::now() < end {
        if let transport::Recv::Data(s) = states.recv_timeout(Duration::from_millis(200)).unwrap()
            && until(&s.message)
        {
            return Some(s.message);
        }
    }
    None
}

#[test]
fn the_arm_process_runs_a_sequence_and_stops_on_an_emergency_stop() {
    let dir = TempDir::new("arm_service");
    let prefix = unique_prefix("arm_service");
    write_configs(dir.path(), &prefix, 1000, "");
    write_fast_arm_configs(dir.path(), "shm:arm", None);
    let _sim = spawn_service(
        dir.path(),
        "autodidact-schunk-sim",
        "schunk-sim.toml",
        "sim.log",
    );
    let mut arm = spawn_service(dir.path(), "autodidact-arm", "arm.toml", "arm.log");
    let log = || {
        format!(
            "--- arm.log\n{}\n--- sim.log\n{}",
            std::fs::read_to_string(dir.path().join("arm.log")).unwrap_or_default(),
            std::fs::read_to_string(dir.path().join("sim.log")).unwrap_or_default()
        )
    };
    let t = Transport::open("test_arm_client", &transport_config(dir.path())).unwrap();
    let states = MessageSubscriber::<ArmState>::new(&t, "arm/state", Duration::from_secs(60))
        .unwrap_or_else(|e| panic!("{e}\n{}", log()));
    let modules =
        MessageSubscriber::<ModuleStates>::new(&t, "sim/arm_modules", Duration::from_secs(60))
            .unwrap_or_else(|e| panic!("{e}\n{}", log()));
    let goals = RequestClient::<ArmGoal, ArmGoalReply>::new(&t, "arm/goal").unwrap();
    // After the start: disabled, nothing moves.
    let s = wait_state(&states, Duration::from_secs(30), |s| {
        s.phase() == Some(ArmPhase::Disabled)
    })
    .unwrap_or_else(|| panic!("no disabled state\n{}", log()));
    assert_eq!(s.joint_position_rad, [0.0; 7]);

    let manipulate = |id: u64| ArmGoal {
        goal_id: id,
        command: ArmCommand::Manipulate as u32,
        tcp_pose: top_down(0.45, -0.2, 0.56),
        rotation_rad: std::f32::consts::FRAC_PI_3,
        opening_width_m: 0.05,
        ..Default::default()
    };
    // Without a heartbeat: refused.
    let r = goals
        .request(manipulate(1), Duration::from_secs(10))
        .unwrap_or_else(|e| panic!("{e}\n{}", log()));
    assert_eq!(r.accepted, 0);
    assert!(
        r.reason.as_str().contains("heartbeat"),
        "{}",
        r.reason.as_str()
    );

    let heartbeat = HeartbeatSender::start(dir.path());
    std::thread::sleep(Duration::from_millis(200));
    // The jaws will meet a 40 mm object.
    let mut faults = MessagePublisher::<FaultCommand>::new(&t, "sim/schunk_faults").unwrap();
    faults
        .send(FaultCommand {
            kind: FaultKind::Obstacle as u32,
            node: 10,
            value: 0.04,
            ..Default::default()
        })
        .unwrap();
    let r = goals
        .request(manipulate(2), Duration::from_secs(10))
        .unwrap();
    assert_eq!(r.accepted, 1, "{}\n{}", r.reason.as_str(), log());
    assert_eq!(r.goal_id, 2);
    let mut held = false;
    let done = wait_state(&states, Duration::from_secs(90), |s| {
        held |= s.holding_object == 1 && (s.gripper_width_m - 0.04).abs() < 0.002;
        s.goal_id == 2 && s.goal_status() != Some(StepStatus::Running)
    })
    .unwrap_or_else(|| panic!("the sequence did not end\n{}", log()));
    assert_eq!(
        done.goal_status(),
        Some(StepStatus::Done),
        "{}\n{}",
        done.fault_text.as_str(),
        log()
    );
    assert!(held, "never held the object at 40 mm");
    assert_eq!(done.steps_done, 9);
    assert_eq!(done.phase(), Some(ArmPhase::Idle));
    assert!(done.trace.stamps.get(StageId::Arm).is_some());
    let out = Command::new(bin("autodidact"))
        .args(["arm", "state", "--json", "--config-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["phase"], "idle", "{v}");
    assert_eq!(v["goal_status"], "done", "{v}");

    // Emergency stop from another client mid-motion.
    let r = goals
        .request(manipulate(3), Duration::from_secs(10))
        .unwrap();
    assert_eq!(r.accepted, 1, "{}", r.reason.as_str());
    wait_state(&states, Duration::from_secs(10), |s| {
        s.joint_velocity_rad_s.iter().any(|v| v.abs() > 0.3)
    })
    .unwrap_or_else(|| panic!("never moved\n{}", log()));
    // From a terminal: `autodidact arm estop` returns once arm/state confirms it.
    let out = Command::new(bin("autodidact"))
        .args(["arm", "estop", "--config-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stderr),
        log()
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("every module stopped"));
    let s = wait_state(&states, Duration::from_secs(5), |s| {
        s.phase() == Some(ArmPhase::EmergencyStopped)
    })
    .unwrap_or_else(|| panic!("no emergency stop\n{}", log()));
    assert_eq!(s.goal_status(), Some(StepStatus::Failed));
    std::thread::sleep(Duration::from_millis(100));
    let first = modules.latest().unwrap().unwrap().message;
    std::thread::sleep(Duration::from_millis(500));
    let later = modules.latest().unwrap().unwrap().message;
    for i in 0..8 {
        assert_eq!(
            first.positions[i], later.positions[i],
            "module {i} moved after the emergency stop"
        );
    }

    // Killed mid-motion and restarted: the modules stop with the SYNCs, the new process resets
    // them and nothing moves until it is asked to; then it moves again.
    let r = goals
        .request(
            ArmGoal {
                goal_id: 4,
                command: ArmCommand::ResetFault as u32,
                ..Default::default()
            },
            Duration::from_secs(10),
        )
        .unwrap();
    assert_eq!(r.accepted, 1, "{}", r.reason.as_str());
    let r = goals
        .request(manipulate(5), Duration::from_secs(10))
        .unwrap();
    assert_eq!(r.accepted, 1, "{}", r.reason.as_str());
    wait_state(&states, Duration::from_secs(10), |s| {
        s.joint_velocity_rad_s.iter().any(|v| v.abs() > 0.3)
    })
    .unwrap_or_else(|| panic!("never moved\n{}", log()));
    arm.kill_hard();
    let _ = std::fs::rename(dir.path().join("arm.log"), dir.path().join("arm.1.log"));
    let _arm = spawn_service(dir.path(), "autodidact-arm", "arm.toml", "arm.log");
    let s = wait_state(&states, Duration::from_secs(30), |s| {
        s.phase() == Some(ArmPhase::Disabled) && s.stamp_ns > 0 && s.goal_id == 0
    })
    .unwrap_or_else(|| panic!("the restarted arm did not report\n{}", log()));
    assert_eq!(s.goal_status(), Some(StepStatus::None));
    let first = modules.latest().unwrap().unwrap().message;
    std::thread::sleep(Duration::from_millis(500));
    let later = modules.latest().unwrap().unwrap().message;
    assert_eq!(
        first.positions[..8],
        later.positions[..8],
        "a module moved after the restart"
    );
    let r = goals
        .request(
            ArmGoal {
                goal_id: 6,
                command: ArmCommand::GoIdle as u32,
                ..Default::default()
            },
            Duration::from_secs(10),
        )
        .unwrap();
    assert_eq!(r.accepted, 1, "{}\n{}", r.reason.as_str(), log());
    let s = wait_state(&states, Duration::from_secs(60), |s| {
        s.goal_id == 6 && s.goal_status() != Some(StepStatus::Running)
    })
    .unwrap_or_else(|| panic!("go_idle did not end\n{}", log()));
    assert_eq!(
        s.goal_status(),
        Some(StepStatus::Done),
        "{}\n{}",
        s.fault_text.as_str(),
        log()
    );
    assert!(s.joint_position_rad.iter().all(|q| q.abs() < 0.01));
    drop(heartbeat);
    remove_prefix_leftovers(&prefix);
}

/// The latest truth of the scene's first object (the block), from `sim/truth`.
fn block_pose(truth: &LabelSubscriber, max: Duration) -> Option<(nalgebra::Isometry3<f32>, bool)> {
    let end = Instant::now() + max;
    let mut last = None;
    while Instant::now() < end {
        match truth.recv_timeout(Duration::from_millis(100)).unwrap() {
            transport::Recv::Data(l) => {
                let o = l.header().objects()[0];
                last = Some((o.pose.to_isometry(), o.held == 1));
                // Drain to the newest.
                while let Some(l) = truth.try_recv().unwrap() {
                    let o = l.header().objects()[0];
                    last = Some((o.pose.to_isometry(), o.held == 1));
                }
                return last;
            }
            _ => continue,
        }
    }
    last
}

/// Arm, emulator and the simulated world together: the block of `table_arm.toml` is grasped,
/// lifted, turned by 2π/6 about the vertical through the grasp and put back where it stood.
#[test]
fn the_sequence_turns_the_simulated_object_about_the_vertical_through_the_grasp() {
    let dir = TempDir::new("arm_world");
    let prefix = unique_prefix("arm_world");
    let capture = format!(
        "{}arm_config = {:?}\n",
        sim_capture_toml("scenes/table_arm.toml", 5.0),
        dir.path().join("arm.toml").display().to_string()
    );
    let config = write_configs(dir.path(), &prefix, 400_000, &capture);
    write_fast_arm_configs(dir.path(), "shm:arm", None);
    let _sim = spawn_service(
        dir.path(),
        "autodidact-schunk-sim",
        "schunk-sim.toml",
        "sim.log",
    );
    let _arm = spawn_service(dir.path(), "autodidact-arm", "arm.toml", "arm.log");
    let _capture = spawn_capture(dir.path(), &config, &[]);
    let log = || {
        format!(
            "--- arm.log\n{}\n--- capture.log\n{}",
            std::fs::read_to_string(dir.path().join("arm.log")).unwrap_or_default(),
            capture_log(dir.path())
        )
    };
    let t = Transport::open("test_arm_world", &transport_config(dir.path())).unwrap();
    let truth = LabelSubscriber::new(&t, "sim/truth", Duration::from_secs(60))
        .unwrap_or_else(|e| panic!("{e}\n{}", log()));
    let states = MessageSubscriber::<ArmState>::new(&t, "arm/state", Duration::from_secs(60))
        .unwrap_or_else(|e| panic!("{e}\n{}", log()));
    wait_state(&states, Duration::from_secs(30), |s| {
        s.phase() == Some(ArmPhase::Disabled)
    })
    .unwrap_or_else(|| panic!("the arm did not start\n{}", log()));
    let (start, _) = block_pose(&truth, Duration::from_secs(30)).expect("no truth");
    let _heartbeat = HeartbeatSender::start(dir.path());
    std::thread::sleep(Duration::from_millis(200));
    let goals = RequestClient::<ArmGoal, ArmGoalReply>::new(&t, "arm/goal").unwrap();
    // Top-down, closing across the block's 40 mm side (its x axis), 2 cm below its top.
    let (_, _, yaw) = start.rotation.euler_angles();
    let grip =
        UnitQuaternion::from_euler_angles(0.0, 0.0, f64::from(yaw) + std::f64::consts::FRAC_PI_2)
            * UnitQuaternion::from_euler_angles(0.0, std::f64::consts::PI, 0.0);
    let q = grip.quaternion();
    let p = start.translation.vector;
    let alpha = std::f32::consts::TAU / 6.0;
    let goal = ArmGoal {
        goal_id: 1,
        command: ArmCommand::Manipulate as u32,
        tcp_pose: Pose {
            translation_m: [p.x, p.y, p.z + 0.08],
            rotation_xyzw: [q.i, q.j, q.k, q.w].map(|v| v as f32),
        },
        rotation_rad: alpha,
        opening_width_m: 0.04,
        ..Default::default()
    };
    let r = goals.request(goal, Duration::from_secs(10)).unwrap();
    assert_eq!(r.accepted, 1, "{}\n{}", r.reason.as_str(), log());
    let mut lifted = false;
    let done = wait_state(&states, Duration::from_secs(120), |s| {
        if s.phase() == Some(ArmPhase::Rotate) {
            lifted = true;
        }
        s.goal_id == 1 && s.goal_status() != Some(StepStatus::Running)
    })
    .unwrap_or_else(|| panic!("the sequence did not end\n{}", log()));
    assert_eq!(
        done.goal_status(),
        Some(StepStatus::Done),
        "{}\n{}",
        done.fault_text.as_str(),
        log()
    );
    assert!(lifted);
    std::thread::sleep(Duration::from_millis(300));
    let (end, held) = block_pose(&truth, Duration::from_secs(10)).expect("no truth");
    assert!(!held, "still held");
    let turn = (end.rotation * start.rotation.inverse()).scaled_axis();
    assert!(
        (turn.z - alpha).abs() < 0.02 && turn.xy().norm() < 0.02,
        "turned by {turn:?}, wanted {alpha} about z\n{}",
        log()
    );
    let moved = (end.translation.vector - start.translation.vector)
        .xy()
        .norm();
    assert!(moved < 0.005, "the block moved {moved} m sideways");
    assert!((end.translation.z - start.translation.z).abs() < 0.002);
    remove_prefix_leftovers(&prefix);
}

#[test]
fn a_bad_arm_config_is_refused_naming_the_key() {
    let dir = TempDir::new("arm_bad_config");
    let prefix = unique_prefix("arm_bad_config");
    write_configs(dir.path(), &prefix, 1000, "");
    std::fs::write(
        dir.path().join("arm.toml"),
        "[safety]\nheartbeat_timeout_ms = 0\n",
    )
    .unwrap();
    let out = Command::new(bin("autodidact-arm"))
        .arg("--config")
        .arg(dir.path().join("arm.toml"))
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("safety.heartbeat_timeout_ms"), "{err}");
}
