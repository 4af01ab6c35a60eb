//! The controller against the emulated CiA 402 modules: the whole grasp sequence, emergency
//! stop mid-motion, a drive fault mid-sequence, heartbeat loss, refusals, and nothing moving
//! after a start. On an in-process bus by default; on SocketCAN when `AUTODIDACT_VCAN` names
//! an interface (`scripts/hil`: vcan0, directly or inside the vcan VM), so the same sequence
//! runs through the kernel's CAN stack.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use arm::config::ArmConfig;
use arm::controller::Controller;
use arm::drives::{CanOpenDrives, Drives};
use kinematics::ArmModel;
use nalgebra::{Translation3, UnitQuaternion};
use schunk::bus::CanBus;
use schunk::bus::memory::MemoryBus;
use schunk::bus::socketcan::SocketCanBus;
use schunk::emulator::build::build_modules;
use schunk::emulator::config::SimConfig;
use schunk::emulator::{Emulator, ModuleKind};
use shared_types::Pose;
use shared_types::msg::arm::{ArmCommand, ArmGoal, ArmPhase, StepStatus};

/// Joints faster than the real arm's (so the test takes seconds, not a minute), the same in
/// the emulator and the controller's model.
const FAST_VELOCITY: f32 = 1.5;
const FAST_ACCELERATION: f32 = 4.0;

fn fast_config() -> ArmConfig {
    let mut c = ArmConfig::default();
    for j in &mut c.kinematics.joints {
        j.max_velocity_rad_s = f64::from(FAST_VELOCITY);
        j.max_acceleration_rad_s2 = f64::from(FAST_ACCELERATION);
    }
    c.motion.linear_speed_m_s = 0.25;
    c.motion.linear_acceleration_m_s2 = 1.0;
    c.motion.angular_speed_rad_s = 1.5;
    c.motion.angular_acceleration_rad_s2 = 4.0;
    c.motion.gripper_speed_m_s = 0.08;
    c.motion.gripper_close_speed_m_s = 0.03;
    c.bus.boot_timeout_ms = 3000;
    // The emulator may run in the software-emulated vcan VM, on a loaded machine: its axes can
    // lag the set-points by more than a real drive's.
    c.motion.goal_time_s = 3.0;
    c
}

enum EmuCommand {
    Obstacle(Option<f32>),
    Fault(u8, u16),
}

/// The emulator runs in a thread of its own (its modules are not `Send`, so it is built
/// there); commands go in over a channel, positions come out after every tick.
enum TestBus {
    Memory(MemoryBus),
    Vcan(String),
}

impl TestBus {
    fn new(name: &str) -> Self {
        match std::env::var("AUTODIDACT_VCAN") {
            Ok(iface) if !iface.is_empty() => Self::Vcan(iface),
            _ => Self::Memory(MemoryBus::new(name)),
        }
    }

    fn endpoint(&self) -> Box<dyn CanBus + Send> {
        match self {
            Self::Memory(b) => Box::new(b.endpoint()),
            Self::Vcan(iface) => Box::new(
                SocketCanBus::open(iface).unwrap_or_else(|e| panic!("opening {iface}: {e}")),
            ),
        }
    }
}

/// One test at a time: they share vcan0 under `scripts/hil` (same node ids), and they are
/// timing-sensitive on a two-core machine.
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

struct Rig {
    bus: TestBus,
    _serial: MutexGuard<'static, ()>,
    commands: std::sync::mpsc::Sender<EmuCommand>,
    positions: Arc<Mutex<Vec<f32>>>,
    /// The modules' CiA 402 states, for failure messages.
    states: Arc<Mutex<Vec<String>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Rig {
    fn new(name: &str) -> Self {
        let mut sim = SimConfig::default();
        for m in &mut sim.modules {
            if m.name.starts_with("arm_") {
                m.max_velocity = FAST_VELOCITY;
                m.max_acceleration = FAST_ACCELERATION;
            }
        }
        let serial = serial();
        let bus = TestBus::new(name);
        let vcan = matches!(bus, TestBus::Vcan(_));
        let stop = Arc::new(AtomicBool::new(false));
        let positions = Arc::new(Mutex::new(Vec::new()));
        let (tx, rx) = std::sync::mpsc::channel();
        let ep = bus.endpoint();
        let (s, pos) = (stop.clone(), positions.clone());
        let states = Arc::new(Mutex::new(Vec::new()));
        let st = states.clone();
        let thread = std::thread::spawn(move || {
            // 1 ms axis steps in process; 2 ms on vcan, where the test may run inside the
            // software-emulated VM (each step costs a pass over every module).
            let tick = if vcan { 2 } else { 1 };
            let mut e = Emulator::new(
                build_modules(&sim),
                sim.faults.plan(),
                Duration::from_millis(tick),
            );
            while !s.load(Ordering::Relaxed) {
                while let Ok(cmd) = rx.try_recv() {
                    match cmd {
                        EmuCommand::Obstacle(o) => {
                            for m in &mut e.modules {
                                if m.kind == ModuleKind::Gripper {
                                    m.axis.obstacle = o;
                                }
                            }
                        }
                        EmuCommand::Fault(node, code) => e.faults.raise_now(node, code),
                    }
                }
                e.run_once(ep.as_ref()).unwrap();
                *pos.lock().unwrap() = e.positions();
                *st.lock().unwrap() = e.modules.iter().map(|m| m.behaviour.state_name()).collect();
            }
        });
        Self {
            bus,
            _serial: serial,
            states,
            commands: tx,
            positions,
            stop,
            thread: Some(thread),
        }
    }

    fn send(&self, c: EmuCommand) {
        self.commands.send(c).unwrap();
    }

    fn states(&self) -> Vec<String> {
        self.states.lock().unwrap().clone()
    }

    fn positions(&self) -> Vec<f32> {
        self.positions.lock().unwrap().clone()
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn top_down(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
    let r = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
        * UnitQuaternion::from_euler_angles(0.0, std::f64::consts::PI, 0.0);
    let q = r.quaternion();
    let t = Translation3::new(x, y, z);
    Pose {
        translation_m: [t.x, t.y, t.z].map(|v| v as f32),
        rotation_xyzw: [q.i, q.j, q.k, q.w].map(|v| v as f32),
    }
}

fn goal(id: u64, command: ArmCommand, pose: Pose, rotation: f32) -> ArmGoal {
    ArmGoal {
        goal_id: id,
        command: command as u32,
        tcp_pose: pose,
        rotation_rad: rotation,
        opening_width_m: 0.05,
        ..Default::default()
    }
}

/// Runs `n` periods with the heartbeat alive, calling `each` after every period.
fn run(
    c: &mut Controller,
    d: &mut dyn Drives,
    max: Duration,
    heartbeat: bool,
    mut until: impl FnMut(&Controller) -> bool,
) -> bool {
    let end = Instant::now() + max;
    while Instant::now() < end {
        let now = Instant::now();
        if heartbeat {
            c.heartbeat(now);
        }
        c.tick(d, now);
        if until(c) {
            return true;
        }
    }
    false
}

/// The controller on `bus`, the modules started (nothing enabled), first feedback in
/// (heartbeats sent while waiting when `heartbeat`).
fn start(bus: &dyn CanBus, heartbeat: bool) -> (CanOpenDrives<'_>, Controller) {
    let cfg = fast_config();
    let mut drives = CanOpenDrives::new(bus, &cfg.bus).unwrap();
    drives.start().unwrap();
    let mut c = Controller::new(ArmModel::new(&cfg.kinematics).unwrap(), cfg);
    assert!(
        run(
            &mut c,
            &mut drives,
            Duration::from_secs(2),
            heartbeat,
            |c| c.feedback().is_some()
        ),
        "no feedback from the modules"
    );
    (drives, c)
}

#[test]
fn the_grasp_sequence_runs_on_the_emulated_modules() {
    let rig = Rig::new("arm_sequence");
    let bus = rig.bus.endpoint();
    // After the start nothing is enabled: a few periods of feedback only.
    let (mut drives, mut c) = start(bus.as_ref(), true);
    assert_eq!(c.phase(), ArmPhase::Disabled);
    assert!(!drives.enabled());

    // The jaws meet a 40 mm object.
    rig.send(EmuCommand::Obstacle(Some(0.04)));
    let alpha = std::f32::consts::TAU / 6.0;
    let reply = c.handle_goal(
        &goal(
            7,
            ArmCommand::Manipulate,
            top_down(0.45, -0.2, 0.56, 0.3),
            alpha,
        ),
        &mut drives,
        Instant::now(),
    );
    assert_eq!(reply.accepted, 1, "{}", reply.reason.as_str());
    let mut phases = vec![];
    let mut held_in = vec![];
    let done = run(&mut c, &mut drives, Duration::from_secs(60), true, |c| {
        if phases.last() != Some(&c.phase()) {
            phases.push(c.phase());
        }
        if c.phase() == ArmPhase::Close && std::env::var("DBG").is_ok() {
            let f = c.feedback().unwrap();
            eprintln!(
                "jaws {:.5} v {:.5} complete {}",
                f.gripper_m, f.gripper_velocity, f.complete
            );
        }
        if c.state().holding_object == 1 && held_in.last() != Some(&c.phase()) {
            held_in.push(c.phase());
        }
        c.state().goal_status != StepStatus::Running as u8
    });
    let s = c.state();
    assert!(done, "timed out in {:?}", c.phase());
    assert_eq!(
        s.goal_status,
        StepStatus::Done as u8,
        "{}; the emulated modules are at {:?} in {:?}; feedback {:?}",
        s.fault_text.as_str(),
        rig.positions(),
        rig.states(),
        c.feedback()
    );
    use ArmPhase::*;
    assert_eq!(
        phases,
        vec![
            AboveObject,
            Descend,
            Close,
            Lift,
            Rotate,
            Lower,
            Release,
            Retreat,
            Homing,
            Idle
        ]
    );
    // Held from the end of the close to the release.
    assert_eq!(held_in, vec![Lift, Rotate, Lower]);
    assert_eq!(s.steps_done, 9);
    // Back at the idle pose, measured by the emulated modules: the step ended within the goal
    // tolerance (5 mrad), and the last set-point is the pose itself.
    std::thread::sleep(Duration::from_millis(100));
    let p = rig.positions();
    for (i, v) in p.iter().take(7).enumerate() {
        assert!(v.abs() < 1e-3, "joint {i} at {v}");
    }
}

#[test]
fn emergency_stop_mid_motion_stops_every_joint() {
    let rig = Rig::new("arm_estop");
    let bus = rig.bus.endpoint();
    let (mut drives, mut c) = start(bus.as_ref(), true);
    let reply = c.handle_goal(
        &goal(
            1,
            ArmCommand::Manipulate,
            top_down(0.45, -0.2, 0.56, 0.0),
            1.0,
        ),
        &mut drives,
        Instant::now(),
    );
    assert_eq!(reply.accepted, 1, "{}", reply.reason.as_str());
    // Mid-way to the support point.
    let mut moving = false;
    run(&mut c, &mut drives, Duration::from_secs(5), true, |c| {
        moving = c
            .feedback()
            .is_some_and(|f| f.joint_velocity.iter().any(|v| v.abs() > 0.3));
        moving
    });
    assert!(moving, "never moved");
    c.emergency_stop(&mut drives, "test");
    assert_eq!(c.phase(), ArmPhase::EmergencyStopped);
    std::thread::sleep(Duration::from_millis(50));
    let a = rig.positions();
    // The periods go on (nothing is sent to the stopped modules); nothing moves.
    run(
        &mut c,
        &mut drives,
        Duration::from_millis(500),
        true,
        |_| false,
    );
    let b = rig.positions();
    for i in 0..8 {
        assert!(
            (a[i] - b[i]).abs() < 1e-6,
            "module {i} moved {} -> {}",
            a[i],
            b[i]
        );
    }
    assert_eq!(c.state().goal_status, StepStatus::Failed as u8);
    // Motion is refused until the fault is reset.
    let r = c.handle_goal(
        &goal(2, ArmCommand::GoIdle, Pose::IDENTITY, 0.0),
        &mut drives,
        Instant::now(),
    );
    assert_eq!(r.accepted, 0);
    assert!(
        r.reason.as_str().contains("reset_fault"),
        "{}",
        r.reason.as_str()
    );
    let r = c.handle_goal(
        &goal(3, ArmCommand::ResetFault, Pose::IDENTITY, 0.0),
        &mut drives,
        Instant::now(),
    );
    assert_eq!(r.accepted, 1, "{}", r.reason.as_str());
    assert_eq!(c.phase(), ArmPhase::Disabled);
    run(
        &mut c,
        &mut drives,
        Duration::from_millis(100),
        true,
        |_| false,
    );
    let r = c.handle_goal(
        &goal(4, ArmCommand::GoIdle, Pose::IDENTITY, 0.0),
        &mut drives,
        Instant::now(),
    );
    assert_eq!(r.accepted, 1, "{}", r.reason.as_str());
    assert!(run(
        &mut c,
        &mut drives,
        Duration::from_secs(20),
        true,
        |c| c.state().goal_status != StepStatus::Running as u8
    ));
    assert_eq!(c.state().goal_status, StepStatus::Done as u8);
}

#[test]
fn a_drive_fault_mid_sequence_ends_it_with_the_fault_and_no_further_motion() {
    let rig = Rig::new("arm_fault");
    let bus = rig.bus.endpoint();
    let (mut drives, mut c) = start(bus.as_ref(), true);
    rig.send(EmuCommand::Obstacle(Some(0.04)));
    let reply = c.handle_goal(
        &goal(
            1,
            ArmCommand::Manipulate,
            top_down(0.45, -0.2, 0.56, 0.0),
            1.0,
        ),
        &mut drives,
        Instant::now(),
    );
    assert_eq!(reply.accepted, 1, "{}", reply.reason.as_str());
    let lifting = run(&mut c, &mut drives, Duration::from_secs(30), true, |c| {
        c.phase() == ArmPhase::Lift
    });
    assert!(
        lifting,
        "never lifted: {:?}, {}",
        c.phase(),
        c.state().fault_text.as_str()
    );
    // Over-temperature (EMCY 0x4310) on arm_4 while lifting.
    rig.send(EmuCommand::Fault(6, 0x4310));
    assert!(run(
        &mut c,
        &mut drives,
        Duration::from_secs(2),
        true,
        |c| c.phase() == ArmPhase::Fault
    ));
    let s = c.state();
    assert_eq!(s.fault_code, 0x4310, "{}", s.fault_text.as_str());
    assert!(
        s.fault_text.as_str().contains("node 6"),
        "{}",
        s.fault_text.as_str()
    );
    assert_eq!(s.goal_status, StepStatus::Failed as u8);
    std::thread::sleep(Duration::from_millis(50));
    let a = rig.positions();
    run(
        &mut c,
        &mut drives,
        Duration::from_millis(500),
        true,
        |_| false,
    );
    let b = rig.positions();
    for i in 0..8 {
        assert!(
            (a[i] - b[i]).abs() < 1e-6,
            "module {i} moved after the fault"
        );
    }
}

#[test]
fn heartbeat_loss_stops_the_arm_and_motion_needs_a_heartbeat() {
    let rig = Rig::new("arm_heartbeat");
    let bus = rig.bus.endpoint();
    let (mut drives, mut c) = start(bus.as_ref(), false);
    // No heartbeat yet: refused, nothing enabled.
    let g = goal(
        1,
        ArmCommand::Manipulate,
        top_down(0.45, -0.2, 0.56, 0.0),
        1.0,
    );
    let r = c.handle_goal(&g, &mut drives, Instant::now());
    assert_eq!(r.accepted, 0);
    assert!(
        r.reason.as_str().contains("heartbeat"),
        "{}",
        r.reason.as_str()
    );
    assert!(!drives.enabled());
    c.heartbeat(Instant::now());
    let r = c.handle_goal(&g, &mut drives, Instant::now());
    assert_eq!(r.accepted, 1, "{}", r.reason.as_str());
    // Heartbeat for 1 s, then none.
    let t0 = Instant::now();
    run(&mut c, &mut drives, Duration::from_secs(1), true, |_| false);
    let stopped = run(&mut c, &mut drives, Duration::from_secs(3), false, |c| {
        c.phase() == ArmPhase::Stopped
    });
    assert!(
        stopped,
        "still {:?}: {}",
        c.phase(),
        c.state().fault_text.as_str()
    );
    let s = c.state();
    assert!(
        s.fault_text.as_str().contains("heartbeat"),
        "{}",
        s.fault_text.as_str()
    );
    assert!(t0.elapsed() < Duration::from_secs(3));
    std::thread::sleep(Duration::from_millis(30));
    let a = rig.positions();
    run(
        &mut c,
        &mut drives,
        Duration::from_millis(300),
        false,
        |_| false,
    );
    let b = rig.positions();
    for i in 0..7 {
        assert!((a[i] - b[i]).abs() < 1e-4, "joint {i} still moving");
    }
}

#[test]
fn unsafe_goals_are_refused_before_anything_is_sent() {
    let rig = Rig::new("arm_refuse");
    let bus = rig.bus.endpoint();
    let (mut drives, mut c) = start(bus.as_ref(), true);
    for (pose, word) in [
        (top_down(0.45, -0.2, 0.45, 0.0), "workspace"),
        (top_down(0.45, -0.2, 0.501, 0.0), "table"),
        (top_down(1.1, 0.5, 0.7, 0.0), "reach"),
    ] {
        c.heartbeat(Instant::now());
        let r = c.handle_goal(
            &goal(1, ArmCommand::Manipulate, pose, 1.0),
            &mut drives,
            Instant::now(),
        );
        assert_eq!(r.accepted, 0);
        assert!(
            r.reason.as_str().contains(word),
            "{word}: {}",
            r.reason.as_str()
        );
    }
    let mut bad = goal(
        1,
        ArmCommand::Manipulate,
        top_down(0.45, -0.2, 0.56, 0.0),
        1.0,
    );
    bad.tcp_pose.rotation_xyzw = [0.0, 0.0, 0.0, 2.0];
    assert_eq!(c.handle_goal(&bad, &mut drives, Instant::now()).accepted, 0);
    bad.command = 99;
    assert!(
        c.handle_goal(&bad, &mut drives, Instant::now())
            .reason
            .as_str()
            .contains("unknown command")
    );
    assert!(!drives.enabled(), "a refusal enabled the drives");
    assert_eq!(c.phase(), ArmPhase::Disabled);
}

#[test]
fn bus_off_mid_motion_is_a_fault_that_stops_the_motion() {
    let rig = Rig::new("arm_bus_off");
    let TestBus::Memory(memory) = &rig.bus else {
        eprintln!("bus-off is injected on the in-process bus only; skipped on vcan");
        return;
    };
    let bus = rig.bus.endpoint();
    let (mut drives, mut c) = start(bus.as_ref(), true);
    let reply = c.handle_goal(
        &goal(
            1,
            ArmCommand::Manipulate,
            top_down(0.45, -0.2, 0.56, 0.0),
            1.0,
        ),
        &mut drives,
        Instant::now(),
    );
    assert_eq!(reply.accepted, 1, "{}", reply.reason.as_str());
    assert!(run(
        &mut c,
        &mut drives,
        Duration::from_secs(5),
        true,
        |c| {
            c.feedback()
                .is_some_and(|f| f.joint_velocity.iter().any(|v| v.abs() > 0.3))
        }
    ));
    memory.inject_error(schunk::bus::ControllerError::BusOff);
    assert!(run(
        &mut c,
        &mut drives,
        Duration::from_secs(2),
        true,
        |c| c.phase() == ArmPhase::Fault
    ));
    let s = c.state();
    assert_eq!(s.goal_status, StepStatus::Failed as u8);
    assert!(
        s.fault_text.as_str().to_lowercase().contains("bus"),
        "{}",
        s.fault_text.as_str()
    );
    // The quick stop could not go out during the bus-off; once the bus is back it does, and
    // every module is NMT-stopped and still.
    memory.restart();
    run(
        &mut c,
        &mut drives,
        Duration::from_millis(200),
        true,
        |_| false,
    );
    std::thread::sleep(Duration::from_millis(50));
    let a = rig.positions();
    run(
        &mut c,
        &mut drives,
        Duration::from_millis(300),
        true,
        |_| false,
    );
    let b = rig.positions();
    for i in 0..8 {
        assert!(
            (a[i] - b[i]).abs() < 1e-6,
            "module {i} moved after the bus-off"
        );
    }
    let states = rig.states();
    assert!(
        states.iter().all(|s| s.starts_with("stopped")),
        "{states:?}"
    );
}
