//! `autodidact can probe --bus BUS`: every module that answers on a bus.

use std::time::Duration;

use serde::Serialize;

#[derive(Debug, Serialize)]
struct ProbeOut {
    node: u8,
    protocol: &'static str,
    state: String,
    position: Option<f64>,
    position_raw: Option<f64>,
}

/// Probes `bus` (`shm:NAME` on `transport`'s prefix, or a SocketCAN interface).
pub fn probe(
    bus: &str,
    transport: &transport::Transport,
    window: Duration,
    json: bool,
) -> Result<String, String> {
    let endpoint = schunk::bus::open_bus(bus, transport).map_err(|e| e.to_string())?;
    let found = schunk::probe::probe(endpoint.as_ref(), window).map_err(|e| e.to_string())?;
    let out: Vec<ProbeOut> = found
        .into_iter()
        .map(|r| ProbeOut {
            node: r.node,
            protocol: r.protocol.name(),
            state: r.state,
            position: r.position,
            position_raw: r.position_raw,
        })
        .collect();
    if json {
        return serde_json::to_string_pretty(&out).map_err(|e| e.to_string());
    }
    if out.is_empty() {
        return Ok(format!("no module answered on {bus}"));
    }
    let mut s = format!("{} module(s) on {bus}:\n", out.len());
    for m in &out {
        s.push_str(&format!(
            "  node {:>3}  {:<8} {:<45} position {}\n",
            m.node,
            m.protocol,
            m.state,
            m.position.map_or("-".into(), |p| format!("{p:.4}"))
        ));
    }
    Ok(s)
}
