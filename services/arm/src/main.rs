//! `autodidact-arm`: `arm/goal` (request-response), `arm/heartbeat` and `arm/emergency_stop`
//! in; `arm/state` out; the Schunk modules over CAN (`[bus] bus` of `config/arm.toml`: the
//! emulator's `shm:arm` by default, or a SocketCAN interface) in between.
//!
//! One thread runs the control loop, one SYNC period per turn: heartbeats, goals, then the
//! period ([`arm::controller::Controller::tick`]). Emergency stops have a thread of their
//! own with its own bus endpoint: it blocks on `arm/emergency_stop` and sends the quick stops
//! the moment a request arrives, without waiting for the control loop's period.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use arm::config::ArmConfig;
use arm::controller::Controller;
use arm::drives::{CanOpenDrives, Drives};
use clap::Parser;
use kinematics::ArmModel;
use schunk::bus::open_bus;
use shared_types::StageId;
use shared_types::clock::monotonic_ns;
use shared_types::msg::arm::{ArmGoal, ArmGoalReply, ArmState, EmergencyStop, Heartbeat};
use tracing::{error, info, warn};
use transport::service_main::MainError;
use transport::{Health, MessagePublisher, MessageSubscriber, Recv, RequestServer, Transport};

/// Drives the Schunk arm and gripper for the supervisor.
#[derive(Debug, Parser)]
#[command(name = "autodidact-arm", version)]
struct Args {
    /// Arm config (default: CONFIG_DIR/arm.toml; CONFIG_DIR is $AUTODIDACT_CONFIG_DIR,
    /// ./config or /etc/autodidact).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Transport config (default: transport.toml next to the arm config).
    #[arg(long)]
    transport: Option<PathBuf>,
    /// iceoryx2 prefix, overriding transport.toml.
    #[arg(long)]
    prefix: Option<String>,
    /// The CAN bus, overriding `[bus] bus`: `shm:NAME` or a SocketCAN interface.
    #[arg(long)]
    bus: Option<String>,
}

fn main() -> std::process::ExitCode {
    transport::service_main::run_service("autodidact-arm", || run(Args::parse()))
}

fn run(args: Args) -> Result<(), MainError> {
    let (config_file, transport_file) = transport::service_main::config_files(
        args.config.as_deref(),
        "arm.toml",
        args.transport.as_deref(),
    );
    let mut config = ArmConfig::load(&config_file)?;
    if let Some(b) = args.bus {
        config.bus.bus = b;
    }
    let model = ArmModel::new(&config.kinematics)?;
    let transport = Transport::from_file("arm", &transport_file, args.prefix.as_deref())?;
    let goals = RequestServer::<ArmGoal, ArmGoalReply>::new(&transport, &config.service.goal)?;
    let mut states = MessagePublisher::<ArmState>::new(&transport, &config.service.state)?;
    // The arm creates the heartbeat service itself so it can listen before the supervisor
    // starts (subscribers only open services); this publisher never sends.
    let _heartbeat_service =
        MessagePublisher::<Heartbeat>::new(&transport, &config.service.heartbeat)?;
    let heartbeats = MessageSubscriber::<Heartbeat>::new(
        &transport,
        &config.service.heartbeat,
        Duration::from_secs(1),
    )?;

    let estopped = Arc::new(AtomicBool::new(false));
    spawn_emergency_stop(
        &config,
        &transport_file,
        args.prefix.clone(),
        estopped.clone(),
    )?;

    let mut health = Health::new(&transport, "arm")?;
    health.ready("starting the modules")?;
    let bus = open_bus(&config.bus.bus, &transport)?;
    info!(bus = %config.bus.bus, "resetting and starting the modules");
    let mut drives = CanOpenDrives::new(bus.as_ref(), &config.bus)?;
    loop {
        health.tick()?;
        match drives.start() {
            Ok(()) => break,
            Err(e) => {
                warn!("modules not ready: {e}; retrying in 2 s");
                if !transport.sleep(Duration::from_secs(2)) {
                    return Ok(());
                }
            }
        }
    }
    info!("modules started; drives disabled until a goal asks for motion");
    let state_every = Duration::from_secs_f64(1.0 / config.service.state_rate_hz);
    let mut controller = Controller::new(model, config);
    let mut last_state = Instant::now() - state_every;
    let mut goal_in_ns = 0;
    let mut seen_estop = false;
    loop {
        health.tick()?;
        if !transport.sleep(Duration::ZERO) {
            if controller.is_busy() || drives.enabled() {
                warn!("terminated while the drives are enabled: stopping every module");
                controller.emergency_stop(&mut drives, "the arm process was terminated");
            }
            info!("terminated");
            health.stopping();
            return Ok(());
        }
        let now = Instant::now();
        while let Some(h) = heartbeats.try_recv()? {
            let _ = h;
            controller.heartbeat(now);
        }
        if estopped.load(Ordering::Acquire) && !seen_estop {
            seen_estop = true;
            controller.emergency_stop(&mut drives, "requested on arm/emergency_stop");
        }
        goals.serve(|g| {
            goal_in_ns = monotonic_ns();
            let reply = controller.handle_goal(g, &mut drives, Instant::now());
            if g.command() == Some(shared_types::msg::arm::ArmCommand::ResetFault)
                && reply.accepted == 1
            {
                seen_estop = false;
                estopped.store(false, Ordering::Release);
            }
            reply
        })?;
        controller.tick(&mut drives, now);
        if controller.take_changed() || last_state.elapsed() >= state_every {
            last_state = Instant::now();
            let mut s = controller.state();
            if s.trace
                .stamps
                .record(StageId::Arm, goal_in_ns, monotonic_ns())
                .is_err()
            {
                warn!("arm/state: stage stamps full");
            }
            health.set_state(&arm_health_state(&s));
            states.send(s)?;
            health.add_outputs(1);
        }
    }
}

/// The arm's state for `autodidact status`: the sequence phase, or the fault.
fn arm_health_state(s: &ArmState) -> String {
    let phase = s.phase().map(|p| p.name()).unwrap_or("unknown phase");
    if s.fault_text.as_str().is_empty() {
        phase.to_string()
    } else {
        format!("{phase}: {}", s.fault_text.as_str())
    }
}

/// The emergency stop thread: its own node and bus endpoint; on every request on
/// `arm/emergency_stop` a quick stop to every module and NMT stop to all, then the flag for
/// the control loop.
fn spawn_emergency_stop(
    config: &ArmConfig,
    transport_file: &std::path::Path,
    prefix: Option<String>,
    flag: Arc<AtomicBool>,
) -> Result<(), MainError> {
    let config = config.clone();
    let transport_file = transport_file.to_path_buf();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), String>>();
    std::thread::Builder::new()
        .name("estop".into())
        .spawn(move || {
            let setup = || -> Result<_, MainError> {
                let t = Transport::from_file("arm_estop", &transport_file, prefix.as_deref())?;
                let _svc =
                    MessagePublisher::<EmergencyStop>::new(&t, &config.service.emergency_stop)?;
                let sub = MessageSubscriber::<EmergencyStop>::new(
                    &t,
                    &config.service.emergency_stop,
                    Duration::from_secs(1),
                )?;
                let bus = open_bus(&config.bus.bus, &t)?;
                Ok((t, _svc, sub, bus))
            };
            let (t, _svc, sub, bus) = match setup() {
                Ok(v) => {
                    let _ = ready_tx.send(Ok(()));
                    v
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e.to_string()));
                    return;
                }
            };
            let drives = CanOpenDrives::new(bus.as_ref(), &config.bus);
            let Ok(mut drives) = drives else {
                error!("emergency stop thread: bad bus config");
                return;
            };
            let _ = &t;
            loop {
                match sub.recv_timeout(Duration::from_secs(1)) {
                    Ok(Recv::Data(r)) => {
                        let m = r.message;
                        if let Err(e) = drives.emergency_stop() {
                            error!("emergency stop frames: {e}");
                        }
                        flag.store(true, Ordering::Release);
                        error!(
                            sender = %m.sender.as_str(),
                            latency_us = (monotonic_ns().saturating_sub(m.stamp_ns)) / 1000,
                            "emergency stop sent to every module"
                        );
                    }
                    Ok(Recv::Timeout) => {}
                    Ok(Recv::Terminated) => return,
                    Err(e) => {
                        error!("arm/emergency_stop: {e}");
                        std::thread::sleep(Duration::from_millis(100));
                    }
                }
            }
        })?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(format!("emergency stop thread: {e}").into()),
        Err(_) => Err("emergency stop thread died at start".into()),
    }
}
