//! `autodidact bench estop [--samples N] [--json]`: emergency stop latency of the arm process,
//! from the request to the last stop frame on the bus.
//!
//! Starts `autodidact-schunk-sim` and `autodidact-arm` (the sibling binaries) on a fresh
//! shared-memory bus under a prefix of its own, sends heartbeats, enables the drives (a
//! `go_idle` goal, so the arm runs its 10 ms SYNC cycle with set-points: the bus as it is
//! mid-motion), then per sample: stamps a request, watches the bus for the NMT stop to all
//! nodes that ends every emergency stop (after the quick stop to each drive), resets, and
//! enables again. Both request paths are measured in the same run, side by side:
//!
//! * `arm/emergency_stop` (publish-subscribe; a thread of the arm blocks on it), and
//! * an `emergency_stop` goal on `arm/goal` (request-response, served by the control loop
//!   once per SYNC period).
//!
//! The frame's time is when this process received it (its own endpoint of the bus), so the
//! figures include one bus delivery: they are an upper bound of the arm's own latency.

use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use process_guard::{ChildGuard, sibling_binary};
use schunk::bus::Received;
use schunk::canopen::nmt::{NmtCommand, NmtFrame, NmtTarget};
use serde::Serialize;
use shared_types::clock::monotonic_ns;
use shared_types::config::TransportConfig;
use shared_types::msg::FixedText;
use shared_types::msg::arm::{
    ArmCommand, ArmGoal, ArmGoalReply, ArmPhase, ArmState, EmergencyStop, Heartbeat, StepStatus,
};
use transport::{MessagePublisher, MessageSubscriber, RequestClient, Transport};

use crate::latency_stats::{Percentiles, percentiles};

#[derive(Debug, Serialize)]
pub struct EstopBenchReport {
    pub samples: usize,
    /// `arm/emergency_stop` → NMT stop on the bus.
    pub estop_service_us: Option<Percentiles>,
    /// `emergency_stop` goal on `arm/goal` → NMT stop on the bus.
    pub goal_us: Option<Percentiles>,
    /// Requests whose stop frame did not appear within 1 s.
    pub missed: usize,
}

fn wait_phase(
    states: &MessageSubscriber<ArmState>,
    phase: ArmPhase,
    max: Duration,
) -> Result<ArmState, String> {
    let end = Instant::now() + max;
    while Instant::now() < end {
        if let Ok(transport::Recv::Data(s)) = states.recv_timeout(Duration::from_millis(100))
            && s.message.phase() == Some(phase)
        {
            return Ok(s.message);
        }
    }
    Err(format!(
        "the arm did not reach {} within {max:?}",
        phase.name()
    ))
}

fn goal(
    client: &RequestClient<ArmGoal, ArmGoalReply>,
    id: u64,
    command: ArmCommand,
) -> Result<(), String> {
    let r = client
        .request(
            ArmGoal {
                goal_id: id,
                command: command as u32,
                ..Default::default()
            },
            Duration::from_secs(10),
        )
        .map_err(|e| e.to_string())?;
    if r.accepted != 1 {
        return Err(format!("{} refused: {}", command.name(), r.reason.as_str()));
    }
    Ok(())
}

pub fn bench_estop(
    config_dir: &Path,
    transport_cfg: &TransportConfig,
    samples: usize,
) -> Result<EstopBenchReport, String> {
    if samples == 0 {
        return Err("--samples must be at least 1".into());
    }
    let mut cfg = transport_cfg.clone();
    cfg.prefix = format!("bench_estop_{}_", std::process::id());
    let bus = format!("shm:bench_estop_{}", std::process::id());
    let transport_file = config_dir.join("transport.toml");
    let spawn = |name: &str, config: &str| -> Result<ChildGuard, String> {
        let exe = sibling_binary(name)?;
        ChildGuard::spawn(
            name,
            Command::new(exe)
                .arg("--config")
                .arg(config_dir.join(config))
                .arg("--transport")
                .arg(&transport_file)
                .args(["--prefix", &cfg.prefix, "--bus", &bus])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null()),
        )
        .map_err(|e| e.to_string())
    };
    let mut sim = spawn("autodidact-schunk-sim", "schunk-sim.toml")?;
    let mut arm = spawn("autodidact-arm", "arm.toml")?;
    let result = measure(&cfg, &bus, samples);
    arm.terminate(Duration::from_secs(5));
    sim.terminate(Duration::from_secs(5));
    transport::remove_prefix_leftovers(&cfg.prefix);
    result
}

fn measure(cfg: &TransportConfig, bus: &str, samples: usize) -> Result<EstopBenchReport, String> {
    let t = Transport::open("bench_estop", cfg).map_err(|e| e.to_string())?;
    let states = MessageSubscriber::<ArmState>::new(&t, "arm/state", Duration::from_secs(30))
        .map_err(|e| e.to_string())?;
    wait_phase(&states, ArmPhase::Disabled, Duration::from_secs(30))?;
    let goals =
        RequestClient::<ArmGoal, ArmGoalReply>::new(&t, "arm/goal").map_err(|e| e.to_string())?;
    let mut estop = MessagePublisher::<EmergencyStop>::new(&t, "arm/emergency_stop")
        .map_err(|e| e.to_string())?;

    // Heartbeats and the bus monitor, each in a thread with its own node.
    let stop = Arc::new(AtomicBool::new(false));
    let last_nmt_stop = Arc::new(AtomicU64::new(0));
    let threads = {
        let (s1, s2) = (stop.clone(), stop.clone());
        let (c1, c2) = (cfg.clone(), cfg.clone());
        let seen = last_nmt_stop.clone();
        let bus = bus.to_string();
        let hb = std::thread::spawn(move || {
            let Ok(t) = Transport::open("bench_estop_hb", &c1) else {
                return;
            };
            let Ok(mut p) = MessagePublisher::<Heartbeat>::new(&t, "arm/heartbeat") else {
                return;
            };
            let mut n = 0;
            while !s1.load(Ordering::Relaxed) {
                n += 1;
                let _ = p.send(Heartbeat {
                    sequence: n,
                    stamp_ns: monotonic_ns(),
                    sender: FixedText::new("bench estop").0,
                });
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        let mon = std::thread::spawn(move || {
            let Ok(t) = Transport::open("bench_estop_mon", &c2) else {
                return;
            };
            let Ok(b) = schunk::bus::open_bus(&bus, &t) else {
                return;
            };
            let stop_all = NmtFrame {
                command: NmtCommand::Stop,
                target: NmtTarget::All,
            };
            while !s2.load(Ordering::Relaxed) {
                if let Ok(Received::Frame(f)) = b.recv(Duration::from_millis(50))
                    && NmtFrame::from_frame(&f).is_ok_and(|m| m == stop_all)
                {
                    seen.store(monotonic_ns(), Ordering::Release);
                }
            }
        });
        [hb, mon]
    };
    std::thread::sleep(Duration::from_millis(300));

    let mut via_service = Vec::new();
    let mut via_goal = Vec::new();
    let mut missed = 0;
    let mut id = 0;
    let mut run = || -> Result<(), String> {
        for k in 0..2 * samples {
            id += 1;
            goal(&goals, id, ArmCommand::GoIdle)?;
            let s = wait_phase(&states, ArmPhase::Idle, Duration::from_secs(30))?;
            if s.goal_status() != Some(StepStatus::Done) {
                return Err(format!("go_idle failed: {}", s.fault_text.as_str()));
            }
            // Let a few SYNC periods with set-points go by.
            std::thread::sleep(Duration::from_millis(30 + (k as u64 * 7) % 10));
            let t0 = monotonic_ns();
            if k % 2 == 0 {
                estop
                    .send(EmergencyStop {
                        stamp_ns: t0,
                        sender: FixedText::new("bench estop").0,
                    })
                    .map_err(|e| e.to_string())?;
            } else {
                id += 1;
                goal(&goals, id, ArmCommand::EmergencyStop)?;
            }
            let end = Instant::now() + Duration::from_secs(1);
            let mut got = None;
            while Instant::now() < end {
                let seen = last_nmt_stop.load(Ordering::Acquire);
                if seen > t0 {
                    got = Some(seen - t0);
                    break;
                }
                std::thread::sleep(Duration::from_micros(100));
            }
            match got {
                Some(ns) if k % 2 == 0 => via_service.push(ns),
                Some(ns) => via_goal.push(ns),
                None => missed += 1,
            }
            wait_phase(&states, ArmPhase::EmergencyStopped, Duration::from_secs(5))?;
            id += 1;
            goal(&goals, id, ArmCommand::ResetFault)?;
            wait_phase(&states, ArmPhase::Disabled, Duration::from_secs(5))?;
        }
        Ok(())
    };
    let r = run();
    stop.store(true, Ordering::Relaxed);
    for th in threads {
        let _ = th.join();
    }
    r?;
    Ok(EstopBenchReport {
        samples,
        estop_service_us: percentiles(&via_service),
        goal_us: percentiles(&via_goal),
        missed,
    })
}

pub fn render(r: &EstopBenchReport) -> String {
    let row = |name: &str, p: &Option<Percentiles>| match p {
        Some(p) => format!(
            "{name:<34} p50 {:>8.0} µs  p99 {:>8.0} µs  max {:>8.0} µs\n",
            p.p50_us, p.p99_us, p.max_us
        ),
        None => format!("{name:<34} no samples\n"),
    };
    let mut s = format!(
        "emergency stop, request → NMT stop on the bus, {} samples per path (goal ≤ 10 ms)\n",
        r.samples
    );
    s += &row("arm/emergency_stop (own thread)", &r.estop_service_us);
    s += &row("arm/goal emergency_stop (loop)", &r.goal_us);
    if let (Some(a), Some(b)) = (&r.estop_service_us, &r.goal_us) {
        s += &format!(
            "ratio goal / own thread, p50: {:.1}x\n",
            b.p50_us / a.p50_us.max(1e-9)
        );
    }
    if r.missed > 0 {
        s += &format!("{} requests without a stop frame within 1 s\n", r.missed);
    }
    s
}
