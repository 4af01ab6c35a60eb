//! `autodidact status`: each process of the live system (alive, what it is doing, its output
//! rate, its last error) and the supervisor's state, from `health/<process>`,
//! `supervisor/state` and iceoryx2's node list.
//!
//! A process counts as alive only when both agree: its node's process exists and its last
//! health message is fresh. A killed process leaves a dead node (`dead`) until a live peer
//! removes its resources (iceoryx2 does that when a port meets the dead one, within a
//! frame or so), then it is `not running`; a stalled one keeps its node but its health goes
//! stale (`stalled`).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use serde::Serialize;
use shared_types::clock::monotonic_ns;
use shared_types::msg::health::{self, ProcessHealth};
use shared_types::msg::supervisor::SupervisorState;
use shared_types::services::{HEALTH_PREFIX, SUPERVISOR_STATE};
use transport::{MessageSubscriber, NodeLiveness, Transport};

/// The processes of a robot: always listed, so one that never started shows as missing.
pub const EXPECTED: &[&str] = &[
    "capture",
    "perception",
    "grasp",
    "arm",
    "reconstruct",
    "supervisor",
];

/// One process's line.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ProcessStatus {
    pub process: String,
    pub pid: Option<u32>,
    pub alive: bool,
    /// `alive`, `stalled` (process there, health stale), `dead` (process gone, node left
    /// behind) or `not running` (no trace of it).
    pub status: &'static str,
    pub state: String,
    pub ready: bool,
    pub output_hz: Option<f32>,
    pub input_hz: Option<f32>,
    pub outputs: Option<u64>,
    pub errors: u64,
    pub last_error: String,
    pub last_error_age_s: Option<f64>,
    /// Age of the last health message.
    pub health_age_s: Option<f64>,
    pub uptime_s: Option<f64>,
}

/// The supervisor's view.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SupervisorStatus {
    pub phase: String,
    pub views_stored: u32,
    pub views_total: u32,
    pub timeline: u64,
    pub track_id: u32,
    pub last_error: String,
    pub age_s: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SystemStatus {
    pub prefix: String,
    pub processes: Vec<ProcessStatus>,
    pub supervisor: Option<SupervisorStatus>,
}

/// Listens for `listen` (a bit more than one health period gives every live process a
/// fresh message) and reports.
pub fn system_status(t: &Transport, listen: Duration) -> Result<SystemStatus, String> {
    // Nodes first, and only the services of live processes opened: opening a service whose
    // node died makes iceoryx2 remove that node's resources, and a crashed process would
    // then look as if it had never run (status is for finding those, and leaves them).
    let nodes = t.list_nodes().map_err(|e| e.to_string())?;
    let alive = |name: &str| {
        nodes
            .iter()
            .any(|n| n.name == name && n.state == NodeLiveness::Alive)
    };
    let services = t.list_services().map_err(|e| e.to_string())?;
    let mut names: Vec<String> = EXPECTED.iter().map(|s| s.to_string()).collect();
    for s in &services {
        if let Some(p) = s.name.strip_prefix(HEALTH_PREFIX)
            && !names.iter().any(|n| n == p)
            && s.pattern == "publish_subscribe"
        {
            names.push(p.to_string());
        }
    }
    let subs: Vec<(String, Option<MessageSubscriber<ProcessHealth>>)> = names
        .iter()
        .map(|n| {
            let sub = alive(n)
                .then(|| MessageSubscriber::new(t, &health::service_for(n), Duration::ZERO).ok())
                .flatten();
            (n.clone(), sub)
        })
        .collect();
    let supervisor = alive("supervisor")
        .then(|| {
            MessageSubscriber::<SupervisorState>::new(t, SUPERVISOR_STATE, Duration::ZERO).ok()
        })
        .flatten();
    let mut latest: BTreeMap<String, ProcessHealth> = BTreeMap::new();
    let mut sup: Option<SupervisorState> = None;
    let end = Instant::now() + listen;
    loop {
        for (name, sub) in &subs {
            if let Some(sub) = sub
                && let Some(m) = sub.latest().map_err(|e| e.to_string())?
            {
                latest.insert(name.clone(), m.message);
            }
        }
        if let Some(s) = &supervisor
            && let Some(m) = s.latest().map_err(|e| e.to_string())?
        {
            sup = Some(m.message);
        }
        if Instant::now() >= end || !t.sleep(Duration::from_millis(50)) {
            break;
        }
    }
    // A node that appeared while listening (a process just started) counts too.
    let mut nodes = nodes;
    for n in t.list_nodes().map_err(|e| e.to_string())? {
        if !nodes.iter().any(|m| m.name == n.name && m.pid == n.pid) {
            nodes.push(n);
        }
    }
    let now = monotonic_ns();
    let age = |stamp: u64| now.saturating_sub(stamp) as f64 / 1e9;
    let processes = names
        .iter()
        .map(|name| {
            let h = latest.get(name);
            // The node of this process: the health message's pid if there is one.
            let node = nodes
                .iter()
                .filter(|n| &n.name == name)
                .find(|n| h.is_none_or(|h| n.pid == Some(h.pid)))
                .or_else(|| nodes.iter().find(|n| &n.name == name));
            let fresh = h.is_some_and(|h| now.saturating_sub(h.stamp_ns) <= health::STALE_AFTER_NS);
            let process_there = node.is_some_and(|n| n.state == NodeLiveness::Alive);
            let status = match (process_there, fresh, node) {
                (true, true, _) => "alive",
                (true, false, _) => "stalled",
                (false, _, Some(_)) => "dead",
                (false, _, None) => "not running",
            };
            ProcessStatus {
                process: name.clone(),
                pid: h.map(|h| h.pid).or_else(|| node.and_then(|n| n.pid)),
                alive: status == "alive",
                status,
                state: h.map(|h| h.state.as_str().into_owned()).unwrap_or_default(),
                ready: h.is_some_and(|h| h.ready == 1),
                output_hz: h.map(|h| h.output_hz),
                input_hz: h.map(|h| h.input_hz),
                outputs: h.map(|h| h.outputs),
                errors: h.map(|h| h.errors).unwrap_or(0),
                last_error: h
                    .map(|h| h.last_error.as_str().into_owned())
                    .unwrap_or_default(),
                last_error_age_s: h.filter(|h| h.errors > 0).map(|h| age(h.last_error_ns)),
                health_age_s: h.map(|h| age(h.stamp_ns)),
                uptime_s: h.map(|h| age(h.started_ns)),
            }
        })
        .collect();
    Ok(SystemStatus {
        prefix: t.config().prefix.clone(),
        processes,
        supervisor: sup.map(|s| SupervisorStatus {
            phase: s
                .phase()
                .map(|p| p.name().to_string())
                .unwrap_or_else(|| format!("unknown ({})", s.phase)),
            views_stored: s.views_stored,
            views_total: s.views_total,
            timeline: s.timeline_id,
            track_id: s.track_id,
            last_error: s.last_error.as_str().into_owned(),
            age_s: age(s.stamp_ns),
        }),
    })
}

/// The table people read.
pub fn print_status(s: &SystemStatus) {
    match &s.supervisor {
        Some(v) => println!(
            "supervisor: {} — view {}/{}, timeline {}, track {}{}",
            v.phase,
            v.views_stored,
            v.views_total,
            v.timeline,
            v.track_id,
            if v.last_error.is_empty() {
                String::new()
            } else {
                format!(", last error: {}", v.last_error)
            }
        ),
        None => println!("supervisor: no supervisor/state (not running?)"),
    }
    println!(
        "{:<12} {:>8} {:<11} {:>7} {:>7} {:<34} last error",
        "process", "pid", "status", "out/s", "in/s", "state"
    );
    let rate = |r: Option<f32>| r.map(|r| format!("{r:.1}")).unwrap_or_else(|| "-".into());
    for p in &s.processes {
        let error = match (p.last_error.is_empty(), p.last_error_age_s) {
            (true, _) => "-".to_string(),
            (false, Some(a)) => format!("{} ({a:.0} s ago, {} in all)", p.last_error, p.errors),
            (false, None) => p.last_error.clone(),
        };
        println!(
            "{:<12} {:>8} {:<11} {:>7} {:>7} {:<34} {error}",
            p.process,
            p.pid.map(|p| p.to_string()).unwrap_or_else(|| "-".into()),
            p.status,
            rate(p.output_hz),
            rate(p.input_hz),
            p.state
        );
    }
}
