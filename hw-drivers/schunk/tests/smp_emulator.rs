//! The SMP driver against the SMP emulator over an in-process bus (hardware reference 1.2,
//! section 4): the emulator loop runs in its own thread with its own endpoint; the tests
//! drive modules through `SmpModule` and, where the bytes matter, watch the bus with a
//! third endpoint.
//!
//! Timing is tolerant: timeouts are seconds, durations are never asserted.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

mod common;
use common::TestBus;
use schunk::bus::{CanBus, Received};
use schunk::driver::smp::{MotionEnd, SmpError, SmpEvent, SmpModule};
use schunk::emulator::Emulator;
use schunk::emulator::faults::{DeviceFault, FaultPlan};
use schunk::emulator::smp_node::{SmpNode, SmpNodeConfig};
use schunk::frame::CanFrame;
use schunk::smp::{Code, ConfigParam, ConfigValue, MovePosTime, Request, StateByte, StateMode};

const GRIPPER: u8 = 12;
const JOINT: u8 = 3;
const LONG: Duration = Duration::from_secs(30);

/// An emulator running in a thread until dropped.
struct Sim {
    bus: TestBus,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    /// One emulator at a time: on vcan every test shares the one bus (and its module ids).
    _serial: std::sync::MutexGuard<'static, ()>,
}

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

impl Sim {
    fn start(configs: Vec<SmpNodeConfig>, faults: FaultPlan, obstacle: Option<(u8, f32)>) -> Self {
        let serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
        let bus = TestBus::new("smp-test");
        let endpoint = bus.endpoint();
        let stop = Arc::new(AtomicBool::new(false));
        let running = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let modules = configs
                .into_iter()
                .map(|c| {
                    let id = c.id;
                    let mut m = SmpNode::module(c, &format!("smp{id}"));
                    if let Some((node, o)) = obstacle
                        && node == id
                    {
                        m.axis.obstacle = Some(o);
                    }
                    m
                })
                .collect();
            let mut emulator = Emulator::new(modules, faults, Duration::from_millis(2));
            while !running.load(Ordering::Relaxed) {
                if emulator.run_once(endpoint.as_ref()).is_err() {
                    break;
                }
            }
        });
        Self {
            bus,
            stop,
            thread: Some(thread),
            _serial: serial,
        }
    }

    fn arm() -> Self {
        Self::start(
            vec![SmpNodeConfig::gripper(GRIPPER), SmpNodeConfig::joint(JOINT)],
            FaultPlan::default(),
            None,
        )
    }

    fn endpoint(&self) -> Box<dyn CanBus + Send> {
        self.bus.endpoint()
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

fn driver(bus: &dyn CanBus, id: u8) -> SmpModule<'_> {
    SmpModule::new(bus, id)
        .with_timeout(Duration::from_secs(2))
        .with_retries(2)
}

/// The gripper referenced, fast targets (80 mm/s, 300 mm/s²).
fn referenced_gripper(g: &mut SmpModule<'_>) {
    g.reference().unwrap();
    assert_eq!(g.wait_motion(LONG).unwrap(), MotionEnd::Reached(0.0));
    g.set_target_vel(80.0).unwrap();
    g.set_target_acc(300.0).unwrap();
}

fn refused_code(e: SmpError) -> Code {
    match e {
        SmpError::Refused { code, .. } => code,
        other => panic!("expected a refusal, got {other}"),
    }
}

#[test]
fn the_gripper_is_referenced_moved_and_read_back_next_to_a_joint() {
    let sim = Sim::arm();
    let (ge, je) = (sim.endpoint(), sim.endpoint());
    let (mut g, mut j) = (driver(ge.as_ref(), GRIPPER), driver(je.as_ref(), JOINT));

    let s = g.get_state(StateMode::ALL).unwrap();
    assert_eq!((s.state, s.error), (StateByte(0x20), Code::NO_ERROR));
    assert_eq!(j.get_state(StateMode::NONE).unwrap().state, StateByte(0x21));
    // Motion before referencing is refused with NOT_REFERENCED.
    let e = g.move_pos(10.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "SMP module 12: 0xB0 MOVE_POS refused with 0x06 NOT_REFERENCED"
    );
    assert_eq!(
        refused_code(g.move_vel(-5.0).unwrap_err()),
        Code::NOT_REFERENCED
    );

    referenced_gripper(&mut g);
    // The joint moves meanwhile (degrees); its frames must not confuse the gripper's driver.
    j.set_target_vel(25.0).unwrap();
    assert!(j.move_pos(-5.0).unwrap().is_some());
    for pos in [10.0f32, 35.5, 69.0, 0.0, 5.25] {
        let t = g.move_pos(pos).unwrap().expect("an estimate");
        assert!(t.is_finite() && t >= 0.0);
        assert_eq!(g.wait_motion(LONG).unwrap(), MotionEnd::Reached(pos));
        let s = g.get_state(StateMode::POSITION).unwrap();
        assert_eq!(s.position, Some(pos));
        assert!(s.state.referenced() && s.state.position_reached() && !s.state.moving());
    }
    assert_eq!(j.wait_motion(LONG).unwrap(), MotionEnd::Reached(-5.0));
    assert_eq!(
        j.get_state(StateMode::POSITION).unwrap().position,
        Some(-5.0)
    );
    assert_eq!(
        g.get_config(ConfigParam::UnitSystem).unwrap(),
        ConfigValue::UnitSystem(schunk::smp::UnitSystem::Millimetre)
    );
    assert_eq!(g.module_info().unwrap().module_type_str(), "PG70");
    assert!(
        g.drain_events().is_empty(),
        "impulses were taken by wait_motion"
    );
}

#[test]
fn targets_beyond_the_soft_limits_are_refused() {
    let sim = Sim::arm();
    let ge = sim.endpoint();
    let mut g = driver(ge.as_ref(), GRIPPER);
    referenced_gripper(&mut g);
    assert_eq!(
        g.get_config(ConfigParam::SoftHigh).unwrap(),
        ConfigValue::SoftHigh(69.0)
    );
    for beyond in [69.5, 70.0, -0.5, 1e9] {
        let e = g.move_pos(beyond).unwrap_err();
        assert_eq!(refused_code(e), Code::INFO_VALUE_LIMIT_MAX, "{beyond}");
    }
    let e = g.move_pos(70.0).unwrap_err();
    assert!(e.to_string().contains("INFO_VALUE_LIMIT_MAX"), "{e}");
    // Nothing moved.
    assert!(!g.get_state(StateMode::NONE).unwrap().state.moving());
    // Wrong parameters.
    assert_eq!(
        refused_code(g.set_target_vel(-1.0).unwrap_err()),
        Code::INFO_WRONG_PARAMETER
    );
    assert_eq!(
        refused_code(g.move_pos(f32::NAN).unwrap_err()),
        Code::INFO_WRONG_PARAMETER
    );
}

#[test]
fn emergency_stop_refuses_motion_until_acknowledged() {
    let sim = Sim::arm();
    let ge = sim.endpoint();
    let mut g = driver(ge.as_ref(), GRIPPER);
    referenced_gripper(&mut g);
    g.set_target_vel(10.0).unwrap();
    g.move_pos(60.0).unwrap();
    g.poll(Duration::from_millis(200)).unwrap();
    g.emergency_stop().unwrap();
    // The motion ends with the error, which stays in the queue.
    match g.wait_motion(LONG) {
        Err(SmpError::Fault { code, .. }) => assert_eq!(code, Code::ERROR_EMERGENCY_STOP),
        other => panic!("{other:?}"),
    }
    assert!(
        g.drain_events()
            .contains(&SmpEvent::Error(Code::ERROR_EMERGENCY_STOP))
    );
    let s = g.get_state(StateMode::ALL).unwrap();
    assert_eq!(
        (s.state, s.error),
        (StateByte(0x61), Code::ERROR_EMERGENCY_STOP)
    );
    assert!(s.position.unwrap() < 60.0);
    let d = g.detailed_error().unwrap().unwrap();
    assert_eq!(d.code, Code::ERROR_EMERGENCY_STOP);
    for e in [
        g.move_pos(10.0).unwrap_err(),
        g.move_vel(5.0).unwrap_err(),
        g.reference().unwrap_err(),
    ] {
        assert_eq!(refused_code(e), Code::ERROR_EMERGENCY_STOP);
    }
    g.ack().unwrap();
    let s = g.get_state(StateMode::NONE).unwrap();
    assert_eq!((s.error, s.state.error()), (Code::NO_ERROR, false));
    assert_eq!(g.detailed_error().unwrap(), None);
    g.move_pos(10.0).unwrap();
    assert_eq!(g.wait_motion(LONG).unwrap(), MotionEnd::Reached(10.0));
}

#[test]
fn an_injected_fault_is_reported_spontaneously_and_cleared_by_ack() {
    let plan = FaultPlan {
        device_faults: vec![DeviceFault {
            node: JOINT,
            code: 0x71,
            at_s: 0.5,
        }],
        ..FaultPlan::default()
    };
    let sim = Sim::start(vec![SmpNodeConfig::joint(JOINT)], plan, None);
    let je = sim.endpoint();
    let mut j = driver(je.as_ref(), JOINT);
    let deadline = Instant::now() + LONG;
    let event = loop {
        match j.next_event(Duration::from_secs(1)).unwrap() {
            Some(e @ SmpEvent::Error(_)) => break e,
            Some(_) => {}
            None => assert!(Instant::now() < deadline, "no CMD_ERROR"),
        }
    };
    assert_eq!(event, SmpEvent::Error(Code::ERROR_TEMP_HIGH));
    let s = j.get_state(StateMode::NONE).unwrap();
    assert!(s.state.error());
    assert_eq!(s.error, Code::ERROR_TEMP_HIGH);
    let e = j.move_pos(1.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "SMP module 3: 0xB0 MOVE_POS refused with 0x71 ERROR_TEMP_HIGH"
    );
    j.ack().unwrap();
    let s = j.get_state(StateMode::NONE).unwrap();
    assert_eq!((s.state, s.error), (StateByte(0x21), Code::NO_ERROR));
    j.set_target_vel(25.0).unwrap();
    j.move_pos(1.0).unwrap();
    assert_eq!(j.wait_motion(LONG).unwrap(), MotionEnd::Reached(1.0));
}

#[test]
fn periodic_get_state_arrives_as_events_until_period_zero() {
    let sim = Sim::arm();
    let ge = sim.endpoint();
    let mut g = driver(ge.as_ref(), GRIPPER);
    let first = g.get_state_periodic(0.05, StateMode::POSITION).unwrap();
    assert_eq!(first.state, StateByte(0x20));
    g.poll(Duration::from_secs(1)).unwrap();
    let states = g
        .drain_events()
        .into_iter()
        .filter(|e| matches!(e, SmpEvent::State(s) if s.position.is_some()))
        .count();
    assert!(states >= 3, "{states} periodic states in 1 s at 20 Hz");
    // A one-shot GET_STATE of another mode, while periodic replies keep coming, ends it.
    let all = g.get_state(StateMode::ALL).unwrap();
    assert!(all.position.is_some() && all.velocity.is_some() && all.current.is_some());
    g.poll(Duration::from_millis(300)).unwrap();
    g.drain_events();
    g.poll(Duration::from_millis(500)).unwrap();
    assert!(g.drain_events().is_empty());
}

#[test]
fn unknown_commands_are_answered_with_info_unknown_command() {
    let sim = Sim::arm();
    let ge = sim.endpoint();
    let mut g = driver(ge.as_ref(), GRIPPER);
    for command in [0x42u8, 0xB7, 0x82, 0xFF] {
        let e = g
            .request(&Request::Unknown {
                command,
                params: vec![],
            })
            .unwrap_err();
        assert!(e.to_string().contains("INFO_UNKNOWN_COMMAND"), "{e}");
        assert_eq!(refused_code(e), Code::INFO_UNKNOWN_COMMAND);
    }
}

#[test]
fn a_blocked_motion_and_a_soft_limit_end_the_wait() {
    let mut config = SmpNodeConfig::gripper(GRIPPER);
    config.reference_position = 0.069;
    let sim = Sim::start(vec![config], FaultPlan::default(), Some((GRIPPER, 0.02)));
    let ge = sim.endpoint();
    let mut g = driver(ge.as_ref(), GRIPPER);
    g.reference().unwrap();
    assert_eq!(g.wait_motion(LONG).unwrap(), MotionEnd::Reached(69.0));
    g.set_target_acc(300.0).unwrap();
    g.move_vel_current(-40.0, 2.0).unwrap();
    assert_eq!(g.wait_motion(LONG).unwrap(), MotionEnd::Blocked(20.0));
    let s = g.get_state(StateMode::ALL).unwrap();
    assert_eq!(s.current, Some(2.0));
    assert!(s.state.move_end());
    g.move_vel(40.0).unwrap();
    assert_eq!(
        g.wait_motion(LONG).unwrap(),
        MotionEnd::SoftLimit(Code::ERROR_SOFT_HIGH)
    );
    assert!(
        g.drain_events()
            .contains(&SmpEvent::Warning(Code::ERROR_SOFT_HIGH))
    );
    // After a stop nothing ends the wait: it times out, saying what it waited for.
    g.move_vel(-5.0).unwrap();
    g.stop().unwrap();
    let e = g.wait_motion(Duration::from_millis(500)).unwrap_err();
    assert!(matches!(e, SmpError::Timeout { .. }), "{e}");
    assert!(e.to_string().contains("end of the motion"), "{e}");
}

/// Every frame the sniffer saw until the bus is quiet for a moment.
fn sniffed(sniffer: &dyn CanBus) -> Vec<CanFrame> {
    let mut out = Vec::new();
    while let Ok(Received::Frame(f)) = sniffer.recv(Duration::from_millis(300)) {
        out.push(f);
    }
    out
}

fn frames(list: &[(u16, &[u8])]) -> Vec<CanFrame> {
    list.iter()
        .map(|(id, d)| CanFrame::new(*id, d).unwrap())
        .collect()
}

#[test]
fn the_reference_exchanges_of_1_2_11_go_over_the_bus_byte_for_byte() {
    let sim = Sim::start(
        vec![SmpNodeConfig::gripper(GRIPPER)],
        FaultPlan::default(),
        None,
    );
    let (ge, sniffer) = (sim.endpoint(), sim.endpoint());
    let mut g = driver(ge.as_ref(), GRIPPER);
    const OK: [u8; 2] = [0x4F, 0x4B];

    assert_eq!(
        g.get_config(ConfigParam::UnitSystem).unwrap(),
        ConfigValue::UnitSystem(schunk::smp::UnitSystem::Millimetre)
    );
    assert_eq!(
        sniffed(sniffer.as_ref()),
        frames(&[
            (0x50C, &[0x02, 0x80, 0x06]),
            (0x70C, &[0x03, 0x80, 0x06, 0x00])
        ])
    );
    g.reference().unwrap();
    g.wait_motion(LONG).unwrap();
    assert_eq!(
        sniffed(sniffer.as_ref()),
        frames(&[
            (0x50C, &[0x01, 0x92]),
            (0x70C, &[0x03, 0x92, OK[0], OK[1]]),
            (0x70C, &[0x05, 0x94, 0, 0, 0, 0]),
        ])
    );
    g.set_target_vel(12.2).unwrap();
    g.set_target_cur(1.0).unwrap();
    assert_eq!(
        sniffed(sniffer.as_ref()),
        frames(&[
            (0x50C, &[0x05, 0xA0, 0x33, 0x33, 0x43, 0x41]),
            (0x70C, &[0x03, 0xA0, 0x4F, 0x4B]),
            (0x50C, &[0x05, 0xA3, 0x00, 0x00, 0x80, 0x3F]),
            (0x70C, &[0x03, 0xA3, 0x4F, 0x4B]),
        ])
    );
    assert_eq!(
        g.move_pos_time(MovePosTime::to(10.0)).unwrap(),
        Some(5.0),
        "the default target time"
    );
    assert_eq!(
        g.wait_motion(LONG).unwrap(),
        MotionEnd::Reached(10.0),
        "later 05 94 00 00 20 41"
    );
    assert_eq!(
        sniffed(sniffer.as_ref()),
        frames(&[
            (0x50C, &[0x05, 0xB1, 0x00, 0x00, 0x20, 0x41]),
            (0x70C, &[0x05, 0xB1, 0x00, 0x00, 0xA0, 0x40]),
            (0x70C, &[0x05, 0x94, 0x00, 0x00, 0x20, 0x41]),
        ])
    );
    g.move_vel(30.0).unwrap();
    g.stop().unwrap();
    assert_eq!(
        sniffed(sniffer.as_ref()),
        frames(&[
            (0x50C, &[0x05, 0xB5, 0x00, 0x00, 0xF0, 0x41]),
            (0x70C, &[0x03, 0xB5, 0x4F, 0x4B]),
            (0x50C, &[0x01, 0x91]),
            (0x70C, &[0x03, 0x91, 0x4F, 0x4B]),
        ])
    );
    g.emergency_stop().unwrap();
    assert!(g.detailed_error().unwrap().is_some());
    g.ack().unwrap();
    // The module's error impulse (0x30C) follows its reply to the emergency stop, but the
    // master may already have sent its next request: two senders, and a slow VM lets either
    // reach the bus first. The impulse must come after that reply; the rest keeps its order.
    let mut seen = sniffed(sniffer.as_ref());
    let impulse = CanFrame::new(0x30C, &[0x02, 0x88, 0xD9]).unwrap();
    let at = seen.iter().position(|f| *f == impulse);
    assert!(
        at.is_some_and(|i| i >= 2),
        "the error impulse after the reply: {seen:?}"
    );
    seen.retain(|f| *f != impulse);
    assert_eq!(
        seen,
        frames(&[
            (0x50C, &[0x01, 0x90]),
            (0x70C, &[0x03, 0x90, 0x4F, 0x4B]),
            (0x50C, &[0x01, 0x96]),
            (0x70C, &[0x07, 0x96, 0x88, 0xD9, 0x00, 0x00, 0x00, 0x00]),
            (0x50C, &[0x01, 0x8B]),
            (0x70C, &[0x03, 0x8B, 0x4F, 0x4B]),
        ])
    );
    assert!(!g.toggle_impulse_messages().unwrap());
    assert!(g.toggle_impulse_messages().unwrap());
    g.set_config(ConfigValue::ModuleId(12)).unwrap();
    g.get_state(StateMode::ALL).unwrap();
    let seen = sniffed(sniffer.as_ref());
    assert_eq!(
        seen[..6],
        frames(&[
            (0x50C, &[0x01, 0xE7]),
            (0x70C, &[0x04, 0xE7, 0x4F, 0x46, 0x46]),
            (0x50C, &[0x01, 0xE7]),
            (0x70C, &[0x03, 0xE7, 0x4F, 0x4E]),
            (0x50C, &[0x03, 0x81, 0x01, 0x0C]),
            (0x70C, &[0x04, 0x81, 0x4F, 0x4B, 0x01]),
        ])
    );
    // GET_STATE (all): the request, then three fragments (1.2.3).
    assert_eq!(
        seen[6],
        frames(&[(0x50C, &[0x06, 0x95, 0, 0, 0, 0, 0x07])])[0]
    );
    let heads: Vec<&[u8]> = seen[7..].iter().map(|f| &f.data()[..2]).collect();
    assert_eq!(heads, [&[0x0F, 0x84][..], &[0x09, 0x85], &[0x03, 0x86]]);
}

#[test]
fn the_driver_survives_a_bus_that_drops_thirty_percent_of_the_replies() {
    let plan = FaultPlan {
        drop_probability: 0.3,
        seed: 7,
        ..FaultPlan::default()
    };
    let sim = Sim::start(vec![SmpNodeConfig::joint(JOINT)], plan, None);
    let (je, sniffer) = (sim.endpoint(), sim.endpoint());
    let mut j = SmpModule::new(je.as_ref(), JOINT)
        .with_timeout(Duration::from_millis(400))
        .with_retries(40);
    let mut requests = 0;
    j.set_target_vel(25.0).unwrap();
    j.set_target_acc(45.0).unwrap();
    requests += 2;
    for target in [3.0f32, -2.5, 0.0, 4.0] {
        j.move_pos(target).unwrap();
        requests += 1;
        // Impulse messages may be lost too: poll the state until the target is reached.
        let deadline = Instant::now() + LONG;
        loop {
            let s = j.get_state(StateMode::POSITION).unwrap();
            requests += 1;
            if s.position == Some(target) && !s.state.moving() {
                break;
            }
            assert!(Instant::now() < deadline, "never reached {target}: {s:?}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    // Fragmented replies need all three frames through.
    let s = j.get_state(StateMode::ALL).unwrap();
    requests += 1;
    assert_eq!(s.position, Some(4.0));
    let sent = sniffed(sniffer.as_ref())
        .iter()
        .filter(|f| f.id() == 0x500 + u16::from(JOINT))
        .count();
    assert!(
        sent > requests,
        "{sent} request frames for {requests} requests: some were retried"
    );
}
