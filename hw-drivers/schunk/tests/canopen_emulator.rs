//! The CANopen master against the emulated Care-O-bot 3.9 arm (nodes 3–9 LWA 4D joints, 10 the
//! PG70; `SimConfig::default()`), each on its own endpoint of an in-process bus: the emulator in
//! a thread, the master in the test's. Faults are injected through the emulator's `FaultPlan`,
//! at times taken from the emulator's own clock.
//!
//! Timing is tolerant (the machine is shared and slow): generous timeouts, no assertion on how
//! long anything took. The emulator tests run one at a time.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, mpsc};
use std::thread;
use std::time::{Duration, Instant};

use proptest::prelude::*;
mod common;
use common::TestBus;
use schunk::canopen::cia402::{Controlword, DriveState};
use schunk::canopen::emcy::{EmcyCode, ErrorRegister};
use schunk::canopen::heartbeat::NmtState;
use schunk::canopen::nmt::{NmtCommand, NmtFrame, NmtTarget, Sync};
use schunk::canopen::pdo::{MappedPdo, Rpdo1};
use schunk::canopen::sdo::{AbortCode, ExpeditedData, ObjectAddr, SdoRequest};
use schunk::canopen::{NodeId, objects};
use schunk::emulator::canopen_node::{CanOpenNode, axis_for, device_units};
use schunk::emulator::config::{ModuleConfig, SimConfig};
use schunk::emulator::faults::{DeviceFault, FaultPlan, Silence};
use schunk::emulator::{Emulator, ModuleKind, NodeBehaviour};
use schunk::frame::CanFrame;
use schunk::master::canopen::{
    CanOpenMaster, CycleReport, DeviceUnits, MasterConfig, MasterError, MasterEvent,
};

const SYNC: Duration = Duration::from_millis(10);
const LONG: Duration = Duration::from_secs(20);

/// One emulator test at a time: they are timing-sensitive and the machine has two cores.
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

fn node(id: u8) -> NodeId {
    NodeId::new(id).unwrap()
}

fn modules() -> Vec<ModuleConfig> {
    SimConfig::default().modules
}

fn module(id: u8) -> ModuleConfig {
    modules().into_iter().find(|m| m.node == id).unwrap()
}

type Command = Box<dyn FnOnce(&mut Emulator) + Send>;

/// The emulator of `SimConfig::default()`'s modules, running in its own thread on a bus
/// endpoint, taking commands (fault injection, inspection) between its passes.
struct Sim {
    commands: mpsc::Sender<Command>,
    stop: Arc<AtomicBool>,
    thread: Option<thread::JoinHandle<()>>,
}

impl Sim {
    fn start(bus: &TestBus) -> Self {
        let endpoint = bus.endpoint();
        let (commands, rx) = mpsc::channel::<Command>();
        let stop = Arc::new(AtomicBool::new(false));
        let stopping = Arc::clone(&stop);
        let thread = thread::spawn(move || {
            // The emulator holds trait objects that are not Send: it is built in its thread.
            let modules = modules().iter().map(CanOpenNode::module).collect();
            let mut emu = Emulator::new(modules, FaultPlan::default(), Duration::from_millis(1));
            while !stopping.load(Ordering::Relaxed) {
                if emu.run_once(endpoint.as_ref()).is_err() {
                    break;
                }
                while let Ok(cmd) = rx.try_recv() {
                    cmd(&mut emu);
                }
            }
        });
        Self {
            commands,
            stop,
            thread: Some(thread),
        }
    }

    /// Runs `f` on the emulator between two of its passes and returns what it gives.
    fn with<R: Send + 'static>(&self, f: impl FnOnce(&mut Emulator) -> R + Send + 'static) -> R {
        let (tx, rx) = mpsc::channel();
        self.commands
            .send(Box::new(move |e| {
                let _ = tx.send(f(e));
            }))
            .expect("the emulator thread runs");
        rx.recv_timeout(LONG).expect("the emulator thread answers")
    }

    /// (position, velocity, moving, state name) of every module.
    fn axes(&self) -> Vec<(u8, f32, f32, bool, String)> {
        self.with(|e| {
            e.modules
                .iter()
                .map(|m| {
                    (
                        m.behaviour.node(),
                        m.axis.position,
                        m.axis.velocity,
                        m.axis.is_moving(),
                        m.behaviour.state_name(),
                    )
                })
                .collect()
        })
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A master for every module, patient enough for a loaded machine.
fn config() -> MasterConfig {
    let mut c = MasterConfig::new(
        modules()
            .iter()
            .map(|m| (node(m.node), device_units(m.kind()))),
    );
    c.sync_period = SYNC;
    c.pdo_timeout = Duration::from_millis(100);
    c.sdo_timeout = Duration::from_secs(2);
    c.heartbeat_timeout = Duration::from_secs(1);
    c.state_timeout = Duration::from_secs(10);
    c
}

fn all_nodes() -> Vec<NodeId> {
    modules().iter().map(|m| node(m.node)).collect()
}

/// Boot-up of every node, NMT start, every drive enabled.
fn start_and_enable(m: &mut CanOpenMaster<'_>) {
    m.wait_boot(&all_nodes(), LONG).unwrap();
    m.nmt(NmtCommand::Start, NmtTarget::All).unwrap();
    m.enable_all().unwrap();
}

/// Moves `current` towards `target` by at most `step`.
fn ramp(current: f64, target: f64, step: f64) -> f64 {
    current + (target - current).clamp(-step, step)
}

/// The largest set-point step per SYNC period for `id`: 40 % of its velocity limit.
fn step_of(id: u8) -> f64 {
    f64::from(module(id).max_velocity) * 0.4 * SYNC.as_secs_f64()
}

/// Runs sync cycles ramping every node of `setpoints` towards `targets`; returns the reports.
/// No drive may fault on the way.
fn drive_to(
    m: &mut CanOpenMaster<'_>,
    setpoints: &mut [(NodeId, f64)],
    targets: &[f64],
    cycles: usize,
) -> Vec<CycleReport> {
    let mut reports = Vec::new();
    for _ in 0..cycles {
        for ((n, sp), &t) in setpoints.iter_mut().zip(targets) {
            *sp = ramp(*sp, t, step_of(n.get()));
        }
        let r = m.sync_cycle(setpoints).unwrap();
        assert!(r.faulted().is_empty(), "cycle {}: {r:?}", r.cycle);
        reports.push(r);
    }
    reports
}

/// Holds the final set-points until `n` reports its target within `tol` (a loaded machine, or
/// the vcan VM, runs the emulator late), for at most 500 cycles.
fn settle(
    m: &mut CanOpenMaster<'_>,
    setpoints: &mut [(NodeId, f64)],
    targets: &[f64],
    n: NodeId,
    tol: f64,
) {
    let i = setpoints
        .iter()
        .position(|(k, _)| *k == n)
        .expect("node has a set-point");
    for _ in 0..500 {
        drive_to(m, setpoints, targets, 1);
        if m.positions()
            .get(&n)
            .is_some_and(|p| (p - targets[i]).abs() < tol)
        {
            return;
        }
    }
}

/// The set-points that hold every node where the master last saw it.
fn hold(m: &CanOpenMaster<'_>) -> Vec<(NodeId, f64)> {
    all_nodes()
        .into_iter()
        .map(|n| (n, m.positions().get(&n).copied().unwrap_or(0.0)))
        .collect()
}

/// Polls until `pred` picks an event (the events seen are returned too).
fn wait_event(
    m: &mut CanOpenMaster<'_>,
    pred: impl Fn(&MasterEvent) -> bool,
) -> (MasterEvent, Vec<MasterEvent>) {
    let deadline = Instant::now() + LONG;
    let mut seen = Vec::new();
    while Instant::now() < deadline {
        m.poll(Duration::from_millis(20)).unwrap();
        for e in m.events() {
            if pred(&e) {
                return (e, seen);
            }
            seen.push(e);
        }
    }
    panic!("no such event; saw {seen:?}");
}

#[test]
fn boot_sdo_enable_and_move_joints_and_gripper_with_sync_cycles() {
    let _serial = serial();
    let bus = TestBus::new("arm");
    let ep = bus.endpoint();
    let sim = Sim::start(&bus);
    let mut m = CanOpenMaster::new(ep.as_ref(), config());

    // Boot-up of every node.
    m.wait_boot(&all_nodes(), LONG).unwrap();
    let boots: Vec<NodeId> = m
        .events()
        .into_iter()
        .filter_map(|e| match e {
            MasterEvent::BootUp { node } => Some(node),
            _ => None,
        })
        .collect();
    assert_eq!(boots.len(), 8, "{boots:?}");
    for n in all_nodes() {
        assert!(boots.contains(&n), "{n}");
    }

    // The dictionary, pre-operational.
    let n3 = node(3);
    assert_eq!(m.read_u32(n3, objects::DEVICE_TYPE).unwrap(), 0x0002_0192);
    assert_eq!(
        m.read_u32(n3, objects::SUPPORTED_DRIVE_MODES).unwrap(),
        0x43
    );
    assert_eq!(m.read_u32(node(10), objects::identity(4)).unwrap(), 10);
    // 11 bytes: a segmented upload.
    let name = m.sdo_read(n3, ObjectAddr::new(0x1008, 0)).unwrap();
    assert_eq!(String::from_utf8(name).unwrap(), "arm_1_joint");
    let e = m.write_i8(n3, objects::MODES_OF_OPERATION, 2).unwrap_err();
    assert!(
        matches!(
            e,
            MasterError::SdoAbort {
                code: AbortCode::VALUE_RANGE_EXCEEDED,
                ..
            }
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("node 3") && msg.contains("0x6060:00") && msg.contains("value range"),
        "{msg}"
    );
    let e = m.write_u16(n3, objects::STATUSWORD, 0).unwrap_err();
    assert!(
        matches!(
            e,
            MasterError::SdoAbort {
                code: AbortCode::WRITE_READ_ONLY,
                ..
            }
        ),
        "{e}"
    );
    let e = m.sdo_read(n3, ObjectAddr::new(0x2345, 0)).unwrap_err();
    assert!(
        matches!(
            e,
            MasterError::SdoAbort {
                code: AbortCode::OBJECT_DOES_NOT_EXIST,
                ..
            }
        ),
        "{e}"
    );
    m.write_u16(n3, objects::HEARTBEAT_PRODUCER, 50).unwrap();
    assert_eq!(m.read_u16(n3, objects::HEARTBEAT_PRODUCER).unwrap(), 50);
    m.write_u16(n3, objects::HEARTBEAT_PRODUCER, 100).unwrap();
    let (_, state) = m.read_state(n3).unwrap();
    assert_eq!(state, DriveState::SwitchOnDisabled);
    // Nothing may be sent to drives that are not enabled.
    assert!(matches!(
        m.sync_cycle(&[(n3, 0.0)]),
        Err(MasterError::NotEnabled { .. })
    ));

    // Start: the heartbeats say operational.
    m.nmt(NmtCommand::Start, NmtTarget::All).unwrap();
    let deadline = Instant::now() + LONG;
    let started = Instant::now();
    loop {
        m.poll(Duration::from_millis(20)).unwrap();
        let ok = all_nodes().iter().all(|n| {
            let s = m.node_status(*n).unwrap();
            s.nmt == Some(NmtState::Operational) && s.last_heartbeat.is_some_and(|t| t > started)
        });
        if ok {
            break;
        }
        assert!(Instant::now() < deadline, "not all operational");
    }

    // Enable: interpolated position, 10 ms interpolation period, operation enabled.
    m.enable_all().unwrap();
    for n in all_nodes() {
        assert_eq!(m.read_state(n).unwrap().1, DriveState::OperationEnabled);
        assert_eq!(
            m.read_i8(n, objects::MODES_OF_OPERATION_DISPLAY).unwrap(),
            7
        );
        assert_eq!(m.read_u8(n, objects::IP_PERIOD_VALUE).unwrap(), 10);
        assert!(m.node_status(n).unwrap().enabled);
    }

    // Joints to their targets, the gripper opens.
    let mut setpoints = hold(&m);
    let targets = [0.1, -0.1, 0.08, -0.08, 0.1, 0.25, -0.25, 0.03];
    let reports = drive_to(&mut m, &mut setpoints, &targets, 110);
    assert!(
        reports.iter().any(|r| r.complete()),
        "no cycle got every TPDO"
    );
    let last = reports.iter().rev().find(|r| r.complete()).unwrap();
    for (n, f) in &last.nodes {
        assert_eq!(f.state, Some(DriveState::OperationEnabled), "node {n}");
        assert!(f.statusword.unwrap().ip_mode_active(), "node {n}");
    }
    // Hold: positions settle on the last set-points.
    drive_to(&mut m, &mut setpoints, &targets, 20);
    for n in all_nodes() {
        let tol = if n == node(10) { 1e-5 } else { 1e-3 };
        settle(&mut m, &mut setpoints, &targets, n, tol);
    }
    let tolerance = |n: NodeId| match m.node_status(n).unwrap().units {
        DeviceUnits::Millidegree => 2e-3,
        DeviceUnits::Micrometre => 2e-5,
    };
    let positions = m.positions();
    for (i, &(n, sp)) in setpoints.iter().enumerate() {
        assert!(
            (sp - targets[i]).abs() < 1e-9,
            "node {n} reached its target"
        );
        let p = positions[&n];
        assert!((p - sp).abs() < tolerance(n), "node {n}: {p} vs {sp}");
    }
    for (id, pos, _, _, state) in sim.axes() {
        let i = usize::from(id - 3);
        assert!(
            (f64::from(pos) - targets[i]).abs() < tolerance(node(id)),
            "node {id}: {pos}"
        );
        assert_eq!(state, "operational/operation enabled");
    }
    // The velocities came back with TPDO2 (zero at rest).
    assert!(m.node_status(node(9)).unwrap().velocity.is_some());

    // The gripper closes again; the joints hold.
    let mut closing = targets;
    closing[7] = 0.005;
    drive_to(&mut m, &mut setpoints, &closing, 100);
    settle(&mut m, &mut setpoints, &closing, node(10), 2e-5);
    drive_to(&mut m, &mut setpoints, &closing, 20);
    let p = m.positions()[&node(10)];
    assert!((p - 0.005).abs() < 2e-5, "gripper at {p}");
    // Micrometres on the wire (within the 20 µm the emulator may still lag on a loaded host).
    let um = m.read_i32(node(10), objects::POSITION_ACTUAL).unwrap();
    assert!((um - 5000).abs() <= 20, "gripper at {um} µm");
}

#[test]
fn a_device_fault_is_reported_by_emcy_and_a_fault_reset_brings_the_drive_back() {
    let _serial = serial();
    let bus = TestBus::new("arm");
    let ep = bus.endpoint();
    let sim = Sim::start(&bus);
    let mut m = CanOpenMaster::new(ep.as_ref(), config());
    start_and_enable(&mut m);
    let mut setpoints = hold(&m);
    let targets: Vec<f64> = setpoints.iter().map(|(_, p)| *p).collect();
    drive_to(&mut m, &mut setpoints, &targets, 5);

    // Over-temperature on node 4, 0.1 s from now (emulator time).
    sim.with(|e| {
        let at_s = e.now_s() + 0.1;
        e.faults.device_faults.push(DeviceFault {
            node: 4,
            code: 0x4210,
            at_s,
        });
    });
    let (e, _) = wait_event(&mut m, |e| matches!(e, MasterEvent::Emergency { .. }));
    let MasterEvent::Emergency {
        node: n,
        code,
        register,
        name,
    } = e
    else {
        unreachable!()
    };
    assert_eq!((n, code), (node(4), EmcyCode::DEVICE_OVER_TEMPERATURE));
    assert_eq!(name, "device over-temperature");
    assert!(register.has(ErrorRegister::GENERIC | ErrorRegister::TEMPERATURE));
    let n4 = node(4);
    assert_eq!(m.read_state(n4).unwrap().1, DriveState::Fault);
    assert_eq!(m.read_u16(n4, objects::ERROR_CODE).unwrap(), 0x4210);
    assert_eq!(m.read_u8(n4, objects::ERROR_REGISTER).unwrap(), 0x09);
    assert_eq!(m.node_status(n4).unwrap().fault, Some(EmcyCode(0x4210)));

    // The master refuses set-points and enable for the faulted drive.
    let e = m.sync_cycle(&setpoints).unwrap_err();
    assert!(
        matches!(e, MasterError::DriveFault { node, code } if node == n4 && code.0 == 0x4210),
        "{e}"
    );
    assert!(e.to_string().contains("node 4"), "{e}");
    assert!(matches!(m.enable(n4), Err(MasterError::DriveFault { .. })));
    // The others go on; node 4 reports fault in the cycle.
    let others: Vec<(NodeId, f64)> = setpoints
        .iter()
        .copied()
        .filter(|(n, _)| *n != n4)
        .collect();
    let r = m.sync_cycle(&others).unwrap();
    if let Some(f) = r.nodes.get(&n4).filter(|f| f.state.is_some()) {
        assert_eq!(f.state, Some(DriveState::Fault));
    }

    // Fault reset: switch on disabled, EMCY 0x0000, then enable again.
    m.fault_reset(n4).unwrap();
    assert_eq!(m.read_state(n4).unwrap().1, DriveState::SwitchOnDisabled);
    let (e, _) = wait_event(
        &mut m,
        |e| matches!(e, MasterEvent::Emergency { node, code, .. } if *node == n4 && *code == EmcyCode::ERROR_RESET),
    );
    assert!(e.to_string().contains("0x0000"), "{e}");
    assert_eq!(m.read_u8(n4, objects::ERROR_REGISTER).unwrap(), 0);
    m.enable(n4).unwrap();
    let r = m.sync_cycle(&setpoints).unwrap();
    assert!(r.faulted().is_empty(), "{r:?}");
    assert_eq!(m.read_state(n4).unwrap().1, DriveState::OperationEnabled);
}

#[test]
fn a_set_point_jump_is_a_following_error() {
    let _serial = serial();
    let bus = TestBus::new("arm");
    let ep = bus.endpoint();
    let sim = Sim::start(&bus);
    let mut m = CanOpenMaster::new(ep.as_ref(), config());
    start_and_enable(&mut m);
    let mut setpoints = hold(&m);
    let targets: Vec<f64> = setpoints.iter().map(|(_, p)| *p).collect();
    drive_to(&mut m, &mut setpoints, &targets, 5);

    // Node 6 (arm_4, 0.42 rad/s) asked for 0.5 rad in one 10 ms period.
    let n6 = node(6);
    let i = setpoints.iter().position(|(n, _)| *n == n6).unwrap();
    setpoints[i].1 += 0.5;
    m.sync_cycle(&setpoints).unwrap();
    let (e, _) = wait_event(&mut m, |e| matches!(e, MasterEvent::Emergency { .. }));
    assert!(
        matches!(e, MasterEvent::Emergency { node, code: EmcyCode::FOLLOWING_ERROR, register, name: "following error" }
            if node == n6 && register.has(ErrorRegister::GENERIC | ErrorRegister::DEVICE_PROFILE)),
        "{e:?}"
    );
    assert_eq!(m.read_state(n6).unwrap().1, DriveState::Fault);
    assert_eq!(m.read_u16(n6, objects::ERROR_CODE).unwrap(), 0x8611);
    let axes = sim.axes();
    let (_, pos, vel, moving, state) = axes.iter().find(|a| a.0 == 6).unwrap();
    assert!(!moving && *vel == 0.0, "halted");
    assert!(pos.abs() < 0.01, "did not jump: {pos}");
    assert_eq!(state, "operational/fault");
    assert!(matches!(
        m.sync_cycle(&setpoints),
        Err(MasterError::DriveFault {
            code: EmcyCode::FOLLOWING_ERROR,
            ..
        })
    ));
}

#[test]
fn a_silenced_module_is_reported_lost_and_back() {
    let _serial = serial();
    let bus = TestBus::new("arm");
    let ep = bus.endpoint();
    let sim = Sim::start(&bus);
    let mut m = CanOpenMaster::new(ep.as_ref(), config());
    m.wait_boot(&all_nodes(), LONG).unwrap();
    m.nmt(NmtCommand::Start, NmtTarget::All).unwrap();
    m.poll(Duration::from_millis(300)).unwrap();
    m.events();

    // Node 5 says nothing for 3 s (emulator time), from now.
    sim.with(|e| {
        let from_s = e.now_s();
        e.faults.silences.push(Silence {
            node: 5,
            from_s,
            until_s: from_s + 3.0,
        });
    });
    let timeout = m.config().heartbeat_timeout;
    let n5 = node(5);
    let (e, _) = wait_event(
        &mut m,
        |e| matches!(e, MasterEvent::HeartbeatLost { node, .. } if *node == n5),
    );
    let MasterEvent::HeartbeatLost { silent_for, .. } = e else {
        unreachable!()
    };
    assert!(silent_for > timeout);
    assert!(m.node_status(node(5)).unwrap().heartbeat_lost);
    assert!(e.to_string().contains("node 5: heartbeat lost"), "{e}");
    let (e, _) = wait_event(
        &mut m,
        |e| matches!(e, MasterEvent::HeartbeatRestored { node, .. } if *node == n5),
    );
    assert_eq!(
        e,
        MasterEvent::HeartbeatRestored {
            node: node(5),
            state: NmtState::Operational
        }
    );
    assert!(!m.node_status(node(5)).unwrap().heartbeat_lost);
}

#[test]
fn dropped_frames_give_missing_pdos_and_typed_sdo_timeouts_but_no_panic() {
    let _serial = serial();
    let bus = TestBus::new("arm");
    let ep = bus.endpoint();
    let ep2 = bus.endpoint();
    let sim = Sim::start(&bus);
    let mut m = CanOpenMaster::new(ep.as_ref(), config());
    start_and_enable(&mut m);
    let mut setpoints = hold(&m);
    let targets: Vec<f64> = setpoints.iter().map(|(_, p)| *p).collect();

    // A fifth of what the modules send is lost from now on.
    sim.with(|e| e.faults.drop_probability = 0.2);
    let reports = drive_to(&mut m, &mut setpoints, &targets, 30);
    let incomplete = reports.iter().filter(|r| !r.complete()).count();
    assert!(incomplete > 0, "30 cycles of 16 TPDOs each and none lost");
    for r in &reports {
        for n in &r.missing {
            let f = &r.nodes[n];
            assert!(f.position.is_none() || f.velocity.is_none(), "{r:?}");
        }
    }

    // SDO with retries: answers or typed timeouts.
    for _ in 0..10 {
        match m.read_u16(node(3), objects::STATUSWORD) {
            Ok(_) | Err(MasterError::Timeout { .. }) => {}
            Err(e) => panic!("{e}"),
        }
    }
    // Without retries and a short timeout, some reads time out. (This master's endpoint has
    // heard every reply since the start: none of that backlog may pass for an answer.)
    let mut c = config();
    c.sdo_retries = 0;
    c.sdo_timeout = Duration::from_millis(300);
    let mut impatient = CanOpenMaster::new(ep2.as_ref(), c);
    let (mut ok, mut timeouts) = (0, 0);
    for _ in 0..40 {
        match impatient.read_u16(node(7), objects::STATUSWORD) {
            Ok(_) => ok += 1,
            Err(MasterError::Timeout { node: n, what }) => {
                assert_eq!(n, node(7));
                assert!(what.contains("0x6041:00"), "{what}");
                timeouts += 1;
            }
            Err(e) => panic!("{e}"),
        }
    }
    assert!(ok > 0 && timeouts > 0, "{ok} answers, {timeouts} timeouts");
}

#[test]
fn delayed_frames_still_move_the_arm_and_answer_sdo() {
    let _serial = serial();
    let bus = TestBus::new("arm");
    let ep = bus.endpoint();
    let sim = Sim::start(&bus);
    let mut m = CanOpenMaster::new(ep.as_ref(), config());
    start_and_enable(&mut m);
    // Every frame the modules send leaves 30 ms late: three SYNC periods.
    sim.with(|e| e.faults.delay_s = 0.03);
    let mut setpoints = hold(&m);
    let mut targets: Vec<f64> = setpoints.iter().map(|(_, p)| *p).collect();
    targets[0] += 0.02;
    // TPDOs come in cycles late (a TPDO carries no cycle number: a late one passes for the
    // current cycle's, so the positions lag); no cycle fails, SDO still answers.
    drive_to(&mut m, &mut setpoints, &targets, 60);
    m.read_u16(node(3), objects::STATUSWORD).unwrap();
    // The arm followed the set-points all the same: once the delay is lifted, the master
    // sees node 3 at its target.
    sim.with(|e| e.faults.delay_s = 0.0);
    let hold_now = setpoints.clone();
    let mut last = None;
    for _ in 0..50 {
        last = m.sync_cycle(&hold_now).unwrap().nodes[&node(3)].position;
    }
    let p = last.expect("node 3 reports its position");
    assert!(
        (p - targets[0]).abs() < 1e-3,
        "node 3 at {p}, set {}",
        targets[0]
    );
}

#[test]
fn emergency_stop_stops_every_module_for_good() {
    let _serial = serial();
    let bus = TestBus::new("arm");
    let ep = bus.endpoint();
    let raw = bus.endpoint();
    let sim = Sim::start(&bus);
    let mut m = CanOpenMaster::new(ep.as_ref(), config());
    start_and_enable(&mut m);
    let mut setpoints = hold(&m);
    let start = sim.axes();
    let targets = [0.3, -0.3, 0.3, -0.3, 0.3, 0.6, -0.6, 0.06];
    drive_to(&mut m, &mut setpoints, &targets, 40);
    for (a, b) in start.iter().zip(&sim.axes()) {
        assert!(
            (a.1 - b.1).abs() > 1e-3,
            "node {} moved before the stop",
            a.0
        );
    }

    m.emergency_stop().unwrap();
    m.poll(Duration::from_millis(100)).unwrap();
    let stopped = sim.axes();
    for (id, _, vel, moving, _) in &stopped {
        assert!(!moving && *vel == 0.0, "node {id} still moving");
    }

    // Set-points are refused by the master ...
    assert!(matches!(
        m.sync_cycle(&setpoints),
        Err(MasterError::NotOperational { .. })
    ));
    // ... and ignored by the stopped modules, sent by anyone.
    let units: Vec<DeviceUnits> = setpoints
        .iter()
        .map(|(n, _)| m.node_status(*n).unwrap().units)
        .collect();
    let send_setpoints = |offset: f64| {
        for ((n, sp), units) in setpoints.iter().zip(&units) {
            let f = Rpdo1 {
                controlword: Controlword(0x001F),
                ip_setpoint: units.to_device(sp + offset).unwrap(),
            }
            .to_frame(*n);
            raw.send(&f).unwrap();
        }
        raw.send(&Sync::default().to_frame()).unwrap();
    };
    for k in 0..20 {
        send_setpoints(0.001 * f64::from(k));
        thread::sleep(SYNC);
    }
    // NMT start: the drives are switch on disabled after the quick stop; they still do not
    // move, and the master still refuses until they are enabled again.
    m.nmt(NmtCommand::Start, NmtTarget::All).unwrap();
    assert!(matches!(
        m.sync_cycle(&setpoints),
        Err(MasterError::NotEnabled { .. })
    ));
    for k in 0..20 {
        send_setpoints(0.001 * f64::from(k));
        thread::sleep(SYNC);
    }
    m.poll(Duration::from_millis(100)).unwrap();
    let later = sim.axes();
    for (a, b) in stopped.iter().zip(&later) {
        assert_eq!(a.1, b.1, "node {} moved after the stop", a.0);
        assert!(!b.3 && b.2 == 0.0, "node {}", b.0);
        assert_eq!(b.4, "operational/switch on disabled", "node {}", b.0);
    }
}

/// One thing that can happen to a node.
#[derive(Debug, Clone)]
enum Op {
    Frame(u16, Vec<u8>),
    Nmt(u8, u8),
    Sdo(u16, u8, Vec<u8>),
    Read(u16, u8),
    Rpdo(u16, i32),
    Sync,
    Tick(u16),
    Fault(u16),
}

fn op() -> impl Strategy<Value = Op> {
    let data = proptest::collection::vec(any::<u8>(), 0..=8);
    let index = prop_oneof![
        Just(0x6040u16),
        Just(0x6060),
        Just(0x607A),
        Just(0x607D),
        Just(0x6081),
        Just(0x6083),
        Just(0x60C1),
        Just(0x60C2),
        Just(0x605A),
        Just(0x1017),
        Just(0x1008),
        any::<u16>(),
    ];
    prop_oneof![
        (0u16..=0x7FF, data.clone()).prop_map(|(id, d)| Op::Frame(id, d)),
        (
            prop_oneof![
                Just(1u8),
                Just(2),
                Just(0x80),
                Just(0x81),
                Just(0x82),
                any::<u8>()
            ],
            prop_oneof![Just(0u8), Just(3), any::<u8>()]
        )
            .prop_map(|(cs, n)| Op::Nmt(cs, n)),
        (
            index.clone(),
            0u8..4,
            proptest::collection::vec(any::<u8>(), 1..=4)
        )
            .prop_map(|(i, s, d)| Op::Sdo(i, s, d)),
        (index, 0u8..4).prop_map(|(i, s)| Op::Read(i, s)),
        (
            prop_oneof![
                Just(0x06u16),
                Just(0x07),
                Just(0x0F),
                Just(0x1F),
                Just(0x80),
                Just(0x02),
                any::<u16>()
            ],
            prop_oneof![-2000i32..2000, any::<i32>()]
        )
            .prop_map(|(cw, sp)| Op::Rpdo(cw, sp)),
        Just(Op::Sync),
        (0u16..50).prop_map(Op::Tick),
        any::<u16>().prop_map(Op::Fault),
    ]
}

fn run_ops(cfg: &ModuleConfig, ops: &[Op]) -> Result<(), TestCaseError> {
    let mut node = CanOpenNode::new(cfg);
    let mut axis = axis_for(cfg);
    let id = NodeId::new(cfg.node).unwrap();
    let mut now = 0.0;
    let mut out = Vec::new();
    node.on_tick(&mut axis, None, now, &mut out);
    for op in ops {
        let frame = match op {
            Op::Frame(cob, d) => Some(CanFrame::new(*cob, d).unwrap()),
            Op::Nmt(cs, n) => Some(CanFrame::new(0, &[*cs, *n]).unwrap()),
            Op::Sdo(i, s, d) => Some(
                SdoRequest::DownloadExpedited {
                    addr: ObjectAddr::new(*i, *s),
                    data: ExpeditedData::new(d).unwrap(),
                }
                .to_frame(id),
            ),
            Op::Read(i, s) => Some(
                SdoRequest::UploadInitiate {
                    addr: ObjectAddr::new(*i, *s),
                }
                .to_frame(id),
            ),
            Op::Rpdo(cw, sp) => Some(
                Rpdo1 {
                    controlword: Controlword(*cw),
                    ip_setpoint: *sp,
                }
                .to_frame(id),
            ),
            Op::Sync => Some(Sync::default().to_frame()),
            Op::Tick(ms) => {
                let dt = f64::from(*ms) / 1000.0;
                now += dt;
                let e = axis.step(dt as f32);
                node.on_tick(&mut axis, e, now, &mut out);
                None
            }
            Op::Fault(code) => {
                node.raise_fault(&mut axis, *code, now, &mut out);
                None
            }
        };
        if let Some(f) = frame {
            node.on_frame(&mut axis, &f, now, &mut out);
        }
        prop_assert!(axis.position.is_finite() && axis.velocity.is_finite());
        prop_assert!(
            axis.position >= cfg.min - 1e-4 && axis.position <= cfg.max + 1e-4,
            "{} outside {}..{}",
            axis.position,
            cfg.min,
            cfg.max
        );
        if node.drive_state() != DriveState::OperationEnabled {
            prop_assert!(!axis.is_moving(), "{} and moving", node.state_name());
        }
        let _ = node.state_name();
    }
    // Everything it sent is CANopen from this node.
    for f in &out {
        let cob = schunk::canopen::CobId::from_raw(f.id());
        prop_assert!(
            cob.is_ok_and(|c| c.node() == Some(id)),
            "{f} is not from node {id}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn a_canopen_node_fed_anything_never_panics(
        gripper in any::<bool>(),
        ops in proptest::collection::vec(op(), 0..200),
    ) {
        let cfg = if gripper { module(10) } else { module(6) };
        prop_assert_eq!(cfg.kind() == ModuleKind::Gripper, gripper);
        run_ops(&cfg, &ops)?;
    }

    #[test]
    fn nmt_frames_for_other_nodes_change_nothing(cs in any::<u8>(), n in 4u8..=127) {
        let cfg = module(3);
        let mut node = CanOpenNode::new(&cfg);
        let mut axis = axis_for(&cfg);
        let mut out = Vec::new();
        node.on_tick(&mut axis, None, 0.0, &mut out);
        let before = node.state_name();
        let f = NmtFrame::from_frame(&CanFrame::new(0, &[cs, n]).unwrap());
        node.on_frame(&mut axis, &CanFrame::new(0, &[cs, n]).unwrap(), 0.0, &mut out);
        if f.is_ok() {
            prop_assert_eq!(node.state_name(), before);
        }
    }
}
