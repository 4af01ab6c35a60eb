//! Looking at a live system: `autodidact services` and `autodidact hz`.

use std::time::{Duration, Instant};

use serde::Serialize;
use shared_types::msg::tracked::TrackedHeader;
use shared_types::services::{self, PayloadKind};
use shared_types::{CloudHeader, PointXYZRGB};
use transport::{CloudSubscriber, CloudUserHeader, NodeLiveness, Recv, Transport};

use crate::latency_stats::percentiles;

/// Prints services and nodes under the transport's prefix.
pub fn print_services(t: &Transport, json: bool) -> Result<(), String> {
    let services = t.list_services().map_err(|e| e.to_string())?;
    let me = t.node_name();
    let nodes: Vec<_> = t
        .list_nodes()
        .map_err(|e| e.to_string())?
        .into_iter()
        .filter(|n| !(n.name == me && n.pid == Some(std::process::id())))
        .collect();
    if json {
        #[derive(Serialize)]
        struct Out<'a> {
            prefix: &'a str,
            services: Vec<serde_json::Value>,
            nodes: Vec<serde_json::Value>,
        }
        let out = Out {
            prefix: &t.config().prefix,
            services: services
                .iter()
                .map(|s| {
                    serde_json::json!({
                        "name": s.name, "pattern": s.pattern, "payload_type": s.payload_type,
                        "user_header_type": s.user_header_type,
                        "nodes": s.nodes.iter().filter(|n| **n != me).collect::<Vec<_>>(),
                    })
                })
                .collect(),
            nodes: nodes
                .iter()
                .map(|n| {
                    serde_json::json!({"name": n.name, "pid": n.pid, "state": format!("{:?}", n.state).to_lowercase(), "executable": n.executable})
                })
                .collect(),
        };
        println!(
            "{}",
            serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    println!("prefix {}", t.config().prefix);
    println!("services:");
    if services.is_empty() {
        println!("  (none)");
    }
    for s in &services {
        let types = match (&s.payload_type, &s.user_header_type) {
            (Some(p), Some(h)) if h != "()" => format!(" [{p}] + {h}"),
            (Some(p), _) => format!(" {p}"),
            _ => String::new(),
        };
        let attached: Vec<&str> = s
            .nodes
            .iter()
            .map(String::as_str)
            .filter(|n| *n != me)
            .collect();
        println!(
            "  {:<22} {:<18}{types}  nodes: {}",
            s.name,
            s.pattern,
            attached.join(", ")
        );
    }
    println!("nodes:");
    if nodes.is_empty() {
        println!("  (none)");
    }
    for n in &nodes {
        let state = match n.state {
            NodeLiveness::Alive => "alive",
            NodeLiveness::Dead => "dead",
            NodeLiveness::Inaccessible => "inaccessible",
            NodeLiveness::Undefined => "undefined",
        };
        println!(
            "  {:<16} pid {:<8} {state:<12} {}",
            n.name,
            n.pid.map(|p| p.to_string()).unwrap_or_else(|| "?".into()),
            n.executable
        );
    }
    Ok(())
}

/// Options of `autodidact hz`.
#[derive(Debug, Clone)]
pub struct HzOptions {
    pub window: Duration,
    /// Stop after this long (None: until Ctrl-C).
    pub duration: Option<Duration>,
    /// Stop after this many messages.
    pub count: Option<u64>,
    pub json: bool,
    /// How long to wait for the service to appear.
    pub wait: Duration,
}

/// One window of `hz` output.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct HzWindow {
    pub service: String,
    pub rate_hz: f64,
    pub messages: u64,
    pub points: usize,
    pub bytes: usize,
    pub width: u32,
    pub height: u32,
    /// Time from capture to this process receiving it (p50, µs).
    pub age_p50_us: f64,
    /// Messages missing from the sequence (overwritten for a slow reader, or lost).
    pub lost: u64,
}

/// Total of a `hz` run.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct HzSummary {
    pub messages: u64,
    pub seconds: f64,
    pub rate_hz: f64,
    pub lost: u64,
}

/// Measures rate and size of a live cloud service.
pub fn hz(t: &Transport, service: &str, opts: &HzOptions) -> Result<HzSummary, String> {
    match services::info(service).map(|s| s.payload) {
        Some(PayloadKind::Cloud {
            header: "TrackedHeader",
        }) => hz_typed::<TrackedHeader>(t, service, opts),
        Some(PayloadKind::Labels { header }) => Err(format!(
            "{service}: carries label images ({header}), not clouds; hz measures cloud services"
        )),
        Some(PayloadKind::Message { payload }) => Err(format!(
            "{service}: carries {payload} messages, not clouds; hz measures cloud services"
        )),
        Some(PayloadKind::RequestResponse { request, .. }) => Err(format!(
            "{service}: a request-response service ({request} requests), not clouds; hz \
             measures cloud services"
        )),
        _ => hz_typed::<CloudHeader>(t, service, opts),
    }
}

fn hz_typed<H: CloudUserHeader>(
    t: &Transport,
    service: &str,
    opts: &HzOptions,
) -> Result<HzSummary, String> {
    let sub = CloudSubscriber::<H>::new(t, service, opts.wait).map_err(|e| e.to_string())?;
    let start = Instant::now();
    let mut summary = HzSummary::default();
    let mut window_start = Instant::now();
    let mut ages = Vec::new();
    let mut window_msgs = 0u64;
    let mut window_lost = 0u64;
    let mut last_seq: Option<u64> = None;
    let mut last_shape = (0usize, 0u32, 0u32);
    loop {
        let elapsed = start.elapsed();
        if opts.duration.is_some_and(|d| elapsed >= d)
            || opts.count.is_some_and(|c| summary.messages >= c)
        {
            break;
        }
        let until_window = opts.window.saturating_sub(window_start.elapsed());
        let until_end = opts
            .duration
            .map(|d| d.saturating_sub(elapsed))
            .unwrap_or(Duration::MAX);
        match sub
            .recv_timeout(until_window.min(until_end))
            .map_err(|e| e.to_string())?
        {
            Recv::Data(s) => {
                let h = s.cloud_header();
                if let Some(prev) = last_seq
                    && h.sequence > prev + 1
                {
                    window_lost += h.sequence - prev - 1;
                }
                last_seq = Some(h.sequence);
                ages.push(s.received_ns().saturating_sub(h.capture_stamp_ns));
                last_shape = (s.points().len(), h.width, h.height);
                window_msgs += 1;
                summary.messages += 1;
            }
            Recv::Timeout => {}
            Recv::Terminated => break,
        }
        if window_start.elapsed() >= opts.window {
            let secs = window_start.elapsed().as_secs_f64();
            let w = HzWindow {
                service: service.into(),
                rate_hz: window_msgs as f64 / secs,
                messages: window_msgs,
                points: last_shape.0,
                bytes: last_shape.0 * std::mem::size_of::<PointXYZRGB>(),
                width: last_shape.1,
                height: last_shape.2,
                age_p50_us: percentiles(&ages).map(|p| p.p50_us).unwrap_or(0.0),
                lost: window_lost,
            };
            print_window(&w, opts.json);
            summary.lost += window_lost;
            ages.clear();
            window_msgs = 0;
            window_lost = 0;
            window_start = Instant::now();
        }
    }
    summary.lost += window_lost;
    summary.seconds = start.elapsed().as_secs_f64();
    summary.rate_hz = summary.messages as f64 / summary.seconds.max(1e-9);
    Ok(summary)
}

fn print_window(w: &HzWindow, json: bool) {
    if json {
        println!("{}", serde_json::to_string(w).unwrap_or_default());
    } else if w.messages == 0 {
        println!("{}: no messages", w.service);
    } else {
        println!(
            "{}: {:7.2} Hz  {} points ({:.1} MB, {}x{})  age p50 {:.2} ms  lost {}",
            w.service,
            w.rate_hz,
            w.points,
            w.bytes as f64 / 1e6,
            w.width,
            w.height,
            w.age_p50_us / 1000.0,
            w.lost
        );
    }
}
