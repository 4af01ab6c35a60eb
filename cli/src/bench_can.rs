//! `autodidact bench can [--bus BUS]`: CANopen round trips against the emulated arm.
//!
//! The emulator (`SimConfig::default()`: 7 joints and the PG70, CiA 402) runs in a thread on
//! its own endpoint of BUS (`shm:NAME`, default a fresh one, or a SocketCAN interface such as
//! vcan0); the master in this thread starts and enables every drive, then measures:
//!
//! * an SDO read (statusword of node 3), request to response;
//! * SYNC until every node's TPDO1 and TPDO2 are in (raw frames);
//! * the master's 10 ms SYNC cycle (RPDO1 to every node, SYNC, all TPDOs) held for `samples`
//!   periods: how far each period is off 10 ms, and how many are off by more than half.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use schunk::bus::Received;
use schunk::canopen::NodeId;
use schunk::canopen::nmt::{NmtCommand, NmtTarget};
use schunk::canopen::sdo::ObjectAddr;
use schunk::emulator::Emulator;
use schunk::emulator::build::build_modules;
use schunk::emulator::config::SimConfig;
use schunk::emulator::faults::FaultPlan;
use schunk::frame::CanFrame;
use schunk::master::canopen::{CanOpenMaster, MasterConfig};
use serde::Serialize;
use shared_types::config::TransportConfig;

use crate::latency_stats::{Percentiles, percentiles};

#[derive(Debug, Serialize)]
pub struct CanBenchReport {
    pub bus: String,
    pub nodes: usize,
    pub samples: usize,
    pub sdo_round_trip_us: Option<Percentiles>,
    pub sync_cycle_us: Option<Percentiles>,
    pub sync_period_ms: f64,
    /// |period − 10 ms| between consecutive SYNCs the master sent.
    pub sync_period_jitter_us: Option<Percentiles>,
    /// Periods more than half a period off.
    pub overruns: usize,
    /// Cycles in which some node's PDOs did not arrive within the period.
    pub incomplete_cycles: usize,
}

pub fn bench_can(
    bus: Option<&str>,
    transport_cfg: &TransportConfig,
    samples: usize,
) -> Result<CanBenchReport, String> {
    if samples == 0 {
        return Err("--samples must be at least 1".into());
    }
    let spec = bus
        .map(str::to_string)
        .unwrap_or_else(|| format!("shm:bench_can_{}", std::process::id()));
    let transport =
        transport::Transport::open("bench_can", transport_cfg).map_err(|e| e.to_string())?;
    let master_bus = schunk::bus::open_bus(&spec, &transport).map_err(|e| e.to_string())?;

    // The emulator thread: its own node and endpoint (neither is Send).
    let stop = Arc::new(AtomicBool::new(false));
    let stopping = Arc::clone(&stop);
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<(), String>>();
    let sim_spec = spec.clone();
    let sim_cfg = transport_cfg.clone();
    let sim = std::thread::spawn(move || {
        let run = || -> Result<(), String> {
            let t =
                transport::Transport::open("bench_can_sim", &sim_cfg).map_err(|e| e.to_string())?;
            let bus = schunk::bus::open_bus(&sim_spec, &t).map_err(|e| e.to_string())?;
            let mut emu = Emulator::new(
                build_modules(&SimConfig::default()),
                FaultPlan::default(),
                Duration::from_millis(1),
            );
            let _ = ready_tx.send(Ok(()));
            while !stopping.load(Ordering::Relaxed) {
                emu.run_once(bus.as_ref()).map_err(|e| e.to_string())?;
            }
            Ok(())
        };
        if let Err(e) = run() {
            let _ = ready_tx.send(Err(e));
        }
    });
    let result = (|| {
        ready_rx
            .recv_timeout(Duration::from_secs(30))
            .map_err(|_| "the emulator thread did not start".to_string())??;
        measure(master_bus.as_ref(), &spec, samples)
    })();
    stop.store(true, Ordering::Relaxed);
    let _ = sim.join();
    result
}

fn measure(
    bus: &dyn schunk::bus::CanBus,
    spec: &str,
    samples: usize,
) -> Result<CanBenchReport, String> {
    let mut config = MasterConfig::cob3_9();
    config.sdo_timeout = Duration::from_secs(2);
    config.state_timeout = Duration::from_secs(10);
    let period = config.sync_period;
    let nodes: Vec<NodeId> = (3..=10u8).filter_map(|n| NodeId::new(n).ok()).collect();
    let mut m = CanOpenMaster::new(bus, config);
    m.wait_boot(&nodes, Duration::from_secs(30))
        .map_err(|e| e.to_string())?;
    m.nmt(NmtCommand::Start, NmtTarget::All)
        .map_err(|e| e.to_string())?;
    m.enable_all().map_err(|e| e.to_string())?;

    let statusword = ObjectAddr::new(0x6041, 0);
    let mut sdo = Vec::with_capacity(samples);
    for _ in 0..samples {
        let t = Instant::now();
        m.read_u16(nodes[0], statusword)
            .map_err(|e| e.to_string())?;
        sdo.push(t.elapsed().as_nanos() as u64);
    }

    // SYNC -> every TPDO1 and TPDO2, on the raw bus (the master's pacing left out).
    let sync = CanFrame::new(0x080, &[]).map_err(|e| e.to_string())?;
    let mut cycle = Vec::with_capacity(samples);
    let mut incomplete = 0;
    for _ in 0..samples {
        let t = Instant::now();
        bus.send(&sync).map_err(|e| e.to_string())?;
        let mut seen = std::collections::BTreeSet::new();
        let deadline = t + period;
        while seen.len() < 2 * nodes.len() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            if let Received::Frame(f) = bus.recv(left).map_err(|e| e.to_string())? {
                let id = f.id();
                if (0x181..=0x1FF).contains(&id) || (0x281..=0x2FF).contains(&id) {
                    seen.insert(id);
                }
            }
        }
        if seen.len() == 2 * nodes.len() {
            cycle.push(t.elapsed().as_nanos() as u64);
        } else {
            incomplete += 1;
        }
        std::thread::sleep(period.saturating_sub(t.elapsed()));
    }

    // The master's own 10 ms cycle (it waits for each SYNC's slot): period deviation.
    let hold: Vec<(NodeId, f64)> = nodes
        .iter()
        .map(|n| (*n, m.positions().get(n).copied().unwrap_or(0.0)))
        .collect();
    let mut jitter = Vec::with_capacity(samples);
    let mut overruns = 0;
    let mut last: Option<Instant> = None;
    for _ in 0..samples {
        let r = m.sync_cycle(&hold).map_err(|e| e.to_string())?;
        let Some(now) = m.last_sync() else { continue };
        if let Some(prev) = last {
            let p = (now - prev).as_nanos() as i64;
            let dev = (p - period.as_nanos() as i64).unsigned_abs();
            if dev > period.as_nanos() as u64 / 2 {
                overruns += 1;
            }
            jitter.push(dev);
        }
        last = Some(now);
        if !r.complete() {
            incomplete += 1;
        }
    }
    Ok(CanBenchReport {
        bus: spec.to_string(),
        nodes: nodes.len(),
        samples,
        sdo_round_trip_us: percentiles(&sdo),
        sync_cycle_us: percentiles(&cycle),
        sync_period_ms: period.as_secs_f64() * 1000.0,
        sync_period_jitter_us: percentiles(&jitter),
        overruns,
        incomplete_cycles: incomplete,
    })
}

pub fn render(r: &CanBenchReport) -> String {
    let p = |x: &Option<Percentiles>| {
        x.map_or("-".into(), |p| {
            format!(
                "p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
                p.p50_us, p.p99_us, p.max_us
            )
        })
    };
    format!(
        "bench can on {} ({} nodes, {} samples)\n  SDO read round trip:   {}\n  SYNC -> all TPDOs:     {}\n  {} ms period, |period - {} ms|: {}\n  overruns {}, incomplete cycles {}\n",
        r.bus,
        r.nodes,
        r.samples,
        p(&r.sdo_round_trip_us),
        p(&r.sync_cycle_us),
        r.sync_period_ms,
        r.sync_period_ms,
        p(&r.sync_period_jitter_us),
        r.overruns,
        r.incomplete_cycles
    )
}
