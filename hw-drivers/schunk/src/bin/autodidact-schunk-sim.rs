//! `autodidact-schunk-sim --bus BUS [--config FILE]`: the Care-O-bot 3.9's Schunk modules
//! (default: LWA 4D joints on nodes 3–9 and the PG70 on node 10, CiA 402) answering on a bus,
//! `shm:NAME` or a SocketCAN interface. Publishes their positions on `sim/arm_modules` and
//! takes faults to inject from `sim/schunk_faults`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Parser;
use schunk::bus::{CanBus, ControllerError, open_bus};
use schunk::emulator::config::SimConfig;
use schunk::emulator::{Emulator, ModuleKind, build::build_modules, faults::Silence};
use shared_types::clock::monotonic_ns;
use shared_types::msg::modules::{FaultCommand, FaultKind, MAX_MODULES, ModuleStates};
use shared_types::services::SIM_SCHUNK_FAULTS;
use tracing::{debug, info, warn};
use transport::{Health, MessagePublisher, MessageSubscriber, Transport};

/// Emulates Schunk modules on a CAN bus.
#[derive(Debug, Parser)]
#[command(name = "autodidact-schunk-sim", version)]
struct Args {
    /// `shm:NAME` (shared-memory bus) or a SocketCAN interface (`vcan0`); overrides the
    /// config's `bus`.
    #[arg(long)]
    bus: Option<String>,
    /// Emulator config (default: CONFIG_DIR/schunk-sim.toml; CONFIG_DIR is
    /// $AUTODIDACT_CONFIG_DIR, ./config or /etc/autodidact).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Transport config (default: transport.toml next to the emulator config).
    #[arg(long)]
    transport: Option<PathBuf>,
    /// iceoryx2 prefix, overriding transport.toml.
    #[arg(long)]
    prefix: Option<String>,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long)]
    duration: Option<f64>,
}

fn main() -> ExitCode {
    transport::service_main::run_service("autodidact-schunk-sim", || run(Args::parse()))
}

fn run(args: Args) -> Result<(), transport::service_main::MainError> {
    let (config_file, transport_file) = transport::service_main::config_files(
        args.config.as_deref(),
        "schunk-sim.toml",
        args.transport.as_deref(),
    );
    let mut config: SimConfig = shared_types::config::load(&config_file)?;
    if let Some(bus) = args.bus {
        config.bus = bus;
    }
    if config.modules.len() > MAX_MODULES {
        return Err(format!(
            "{}: {} modules, at most {MAX_MODULES} are reported on {}",
            config_file.display(),
            config.modules.len(),
            config.state_service
        )
        .into());
    }
    let transport = Transport::from_file("schunk_sim", &transport_file, args.prefix.as_deref())?;
    let bus = open_bus(&config.bus, &transport)?;
    let mut emulator = Emulator::new(
        build_modules(&config),
        config.faults.plan(),
        Duration::from_secs_f64(config.tick_ms / 1000.0),
    );
    let mut states = MessagePublisher::<ModuleStates>::new(&transport, &config.state_service)?;
    // The fault service is created here (a publisher creates it) so that tools can open it
    // whenever they like; this process only listens.
    let _fault_service = MessagePublisher::<FaultCommand>::new(&transport, SIM_SCHUNK_FAULTS)?;
    let faults = MessageSubscriber::<FaultCommand>::new(
        &transport,
        SIM_SCHUNK_FAULTS,
        Duration::from_secs(1),
    )?;
    info!(
        bus = %config.bus,
        modules = emulator.modules.len(),
        "emulating {}",
        emulator
            .modules
            .iter()
            .map(|m| format!("{} ({} {})", m.name, m.behaviour.protocol().name(), m.behaviour.node()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let end = args
        .duration
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    let mut last_publish = Instant::now();
    let mut bus_off_until: Option<Instant> = None;
    let mut health = Health::new(&transport, "schunk_sim")?;
    health.ready(&format!("emulating {} modules", emulator.modules.len()))?;
    loop {
        emulator.run_once(bus.as_ref())?;
        if last_publish.elapsed() >= Duration::from_millis(20) {
            last_publish = Instant::now();
            health.tick()?;
            states.send(module_states(&emulator))?;
            health.add_outputs(1);
            while let Some(cmd) = faults.try_recv()? {
                apply_fault(
                    &mut emulator,
                    bus.as_ref(),
                    &cmd.message,
                    &mut bus_off_until,
                );
            }
            if let Some(t) = bus_off_until
                && Instant::now() >= t
            {
                bus_off_until = None;
                announce(bus.as_ref(), ControllerError::Restarted);
            }
            if !transport.sleep(Duration::ZERO) {
                info!("terminated");
                health.stopping();
                return Ok(());
            }
        }
        if end.is_some_and(|e| Instant::now() >= e) {
            return Ok(());
        }
    }
}

fn module_states(e: &Emulator) -> ModuleStates {
    let mut s = ModuleStates {
        stamp_ns: monotonic_ns(),
        count: e.modules.len() as u32,
        ..Default::default()
    };
    for (i, m) in e.modules.iter().enumerate().take(MAX_MODULES) {
        s.nodes[i] = m.behaviour.node();
        s.gripper[i] = u8::from(m.kind == ModuleKind::Gripper);
        s.fault[i] = u8::from(m.behaviour.state_name().contains("fault"));
        s.positions[i] = m.axis.position;
        s.velocities[i] = m.axis.velocity;
    }
    s
}

fn apply_fault(
    e: &mut Emulator,
    bus: &dyn CanBus,
    cmd: &FaultCommand,
    bus_off_until: &mut Option<Instant>,
) {
    let now = e.now_s();
    match FaultKind::from_raw(cmd.kind) {
        Some(FaultKind::DeviceFault) => {
            info!(node = cmd.node, code = cmd.code, "injecting a device fault");
            e.faults.raise_now(cmd.node as u8, cmd.code as u16);
        }
        Some(FaultKind::Silence) => {
            info!(node = cmd.node, ms = cmd.duration_ms, "silencing a module");
            e.faults.silences.push(Silence {
                node: cmd.node as u8,
                from_s: now,
                until_s: now + cmd.duration_ms as f64 / 1000.0,
            });
        }
        Some(FaultKind::DropFrames) => {
            e.faults.drop_probability = f64::from(cmd.value).clamp(0.0, 1.0)
        }
        Some(FaultKind::DelayFrames) => e.faults.delay_s = f64::from(cmd.value.max(0.0)) / 1000.0,
        Some(FaultKind::BusOff) => {
            info!(ms = cmd.duration_ms, "bus-off");
            announce(bus, ControllerError::BusOff);
            *bus_off_until = Some(Instant::now() + Duration::from_millis(cmd.duration_ms as u64));
        }
        Some(FaultKind::Obstacle) => {
            let obstacle = (cmd.value >= 0.0 && cmd.value.is_finite()).then_some(cmd.value);
            match e.modules.iter_mut().find(|m| {
                m.kind == ModuleKind::Gripper && u32::from(m.behaviour.node()) == cmd.node
            }) {
                Some(m) => {
                    debug!(node = cmd.node, ?obstacle, "jaw obstacle");
                    m.axis.obstacle = obstacle;
                }
                None => warn!(
                    node = cmd.node,
                    "obstacle for a node that is no gripper ignored"
                ),
            }
        }
        None => warn!(kind = cmd.kind, "unknown fault command ignored"),
    }
}

/// Bus-off and restart can only be announced on the shared-memory bus; on SocketCAN the
/// controller decides (use `ip link set … down` on a real bus).
fn announce(bus: &dyn CanBus, error: ControllerError) {
    if let Some(shm) = bus.as_shm()
        && let Err(e) = shm.announce(error)
    {
        warn!("announcing {error:?}: {e}");
    } else if bus.as_shm().is_none() {
        warn!("{error:?} can only be injected on a shm: bus");
    }
}
