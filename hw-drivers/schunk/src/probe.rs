//! `autodidact can probe`: which modules answer on a bus, in which protocol, in what state,
//! where.
//!
//! Both protocols are asked at once, every id 1–127: CANopen nodes with an SDO read of the
//! statusword (0x6041) and then of the position (0x6064), SMP modules with a GET_STATE for
//! the position. The ids do not collide in a harmful way: an SMP request on 0x500 + id is an
//! unmapped RPDO4 to a CANopen node, and an SMP reply on 0x700 + id is never one byte long,
//! which a heartbeat is. Heartbeats seen meanwhile give the NMT state.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use crate::bus::{BusError, CanBus, Received};
use crate::canopen::cia402::Statusword;
use crate::canopen::heartbeat::Heartbeat;
use crate::canopen::sdo::{ObjectAddr, SdoClient, SdoClientEvent};
use crate::canopen::{NodeId, units};
use crate::emulator::Protocol;
use crate::frame::CanFrame;
use crate::smp::{Channel, Reassembler, Reply, Request, SmpId, StateMode, StateRequest};

/// One module that answered.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeResult {
    pub node: u8,
    pub protocol: Protocol,
    /// CANopen: the CiA 402 state (and the NMT state from its heartbeat, if seen); SMP: the
    /// state byte's flags and the error code.
    pub state: String,
    /// CANopen: 0x6064 converted from millidegrees (ros_canopen's unit) to rad; SMP: the
    /// module's own unit system (mm for a PG70, degree or rad for a joint).
    pub position: Option<f64>,
    /// The raw position as the module sent it (CANopen: 0x6064 in device units).
    pub position_raw: Option<f64>,
}

/// Asks every id, waits up to `window` for answers (twice: the CANopen position is read once
/// the statusword came back), and lists who answered, by id.
pub fn probe(bus: &dyn CanBus, window: Duration) -> Result<Vec<ProbeResult>, BusError> {
    let statusword = ObjectAddr::new(0x6041, 0);
    let position = ObjectAddr::new(0x6064, 0);
    let mut clients: BTreeMap<u8, SdoClient> = BTreeMap::new();
    let now = Instant::now();
    for n in 1..=127u8 {
        let Ok(node) = NodeId::new(n) else { continue };
        let mut c = SdoClient::new(node, window);
        if let Ok(f) = c.read(statusword, now) {
            bus.send(&f)?;
            clients.insert(n, c);
        }
        let req = Request::GetState(Some(StateRequest {
            period: 0.0,
            mode: StateMode::POSITION,
        }));
        if let Ok(frames) = req.to_frames(n) {
            for f in frames {
                bus.send(&f)?;
            }
        }
    }
    let mut canopen: BTreeMap<u8, (Option<u16>, Option<i32>)> = BTreeMap::new();
    let mut nmt: BTreeMap<u8, String> = BTreeMap::new();
    let mut smp: BTreeMap<u8, ProbeResult> = BTreeMap::new();
    let mut reassembler = Reassembler::new();
    let mut deadline = Instant::now() + window;
    let mut asked_position = false;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            // Second round: positions of the CANopen nodes that answered.
            if asked_position || canopen.is_empty() {
                break;
            }
            asked_position = true;
            let now = Instant::now();
            for n in canopen.keys() {
                if let Some(c) = clients.get_mut(n)
                    && let Ok(f) = c.read(position, now)
                {
                    bus.send(&f)?;
                }
            }
            deadline = Instant::now() + window;
            continue;
        }
        let frame = match bus.recv(left)? {
            Received::Frame(f) => f,
            Received::Error(_) | Received::Timeout => continue,
        };
        if let Ok(hb) = Heartbeat::from_frame(&frame) {
            nmt.insert(hb.node.get(), format!("{:?}", hb.state).to_lowercase());
            continue;
        }
        if handle_sdo(&frame, &mut clients, &mut canopen, asked_position) {
            continue;
        }
        handle_smp(&frame, &mut reassembler, &mut smp);
    }
    let mut out: Vec<ProbeResult> = canopen
        .into_iter()
        .map(|(node, (sw, pos))| {
            let drive = sw.map(|sw| match Statusword(sw).state() {
                Ok(s) => s.to_string(),
                Err(_) => format!("statusword {sw:#06x}"),
            });
            let state = match (drive, nmt.get(&node)) {
                (Some(d), Some(n)) => format!("{n}, {d}"),
                (Some(d), None) => d,
                (None, Some(n)) => n.clone(),
                (None, None) => "answers".into(),
            };
            ProbeResult {
                node,
                protocol: Protocol::CanOpen,
                state,
                position: pos.map(units::pos_from_device),
                position_raw: pos.map(f64::from),
            }
        })
        .collect();
    out.extend(smp.into_values());
    out.sort_by_key(|r| (r.node, r.protocol.name()));
    Ok(out)
}

/// An SDO response to one of the probe's clients; records what it read.
fn handle_sdo(
    frame: &CanFrame,
    clients: &mut BTreeMap<u8, SdoClient>,
    canopen: &mut BTreeMap<u8, (Option<u16>, Option<i32>)>,
    second_round: bool,
) -> bool {
    let id = frame.id();
    if !(0x581..=0x5FF).contains(&id) {
        return false;
    }
    let node = (id - 0x580) as u8;
    let Some(c) = clients.get_mut(&node) else {
        return false;
    };
    match c.on_frame(frame, Instant::now()) {
        SdoClientEvent::Finished(bytes) => {
            let entry = canopen.entry(node).or_insert((None, None));
            if !second_round {
                if let [a, b, ..] = bytes[..] {
                    entry.0 = Some(u16::from_le_bytes([a, b]));
                }
            } else if let [a, b, c2, d, ..] = bytes[..] {
                entry.1 = Some(i32::from_le_bytes([a, b, c2, d]));
            }
            true
        }
        SdoClientEvent::Failed(_) => {
            // An abort still proves a CANopen node is there.
            canopen.entry(node).or_insert((None, None));
            true
        }
        SdoClientEvent::Send(_) | SdoClientEvent::Ignored => false,
    }
}

/// A GET_STATE reply from an SMP module.
fn handle_smp(
    frame: &CanFrame,
    reassembler: &mut Reassembler,
    smp: &mut BTreeMap<u8, ProbeResult>,
) {
    let Some(SmpId {
        channel: Channel::Reply,
        module,
    }) = SmpId::from_can_id(frame.id())
    else {
        return;
    };
    // A one-byte frame on 0x700 + id is a CANopen heartbeat, handled before.
    let Ok(Some(message)) = reassembler.push(frame) else {
        return;
    };
    match Reply::decode(message.bytes(), StateMode::POSITION) {
        Ok(Reply::State(s)) => {
            smp.insert(
                module,
                ProbeResult {
                    node: module,
                    protocol: Protocol::Smp,
                    state: format!("{:?} (error {})", s.state, s.error),
                    position: s.position.map(f64::from),
                    position_raw: s.position.map(f64::from),
                },
            );
        }
        Ok(Reply::Refused { code, .. }) => {
            smp.entry(module).or_insert(ProbeResult {
                node: module,
                protocol: Protocol::Smp,
                state: format!("refused: {code}"),
                position: None,
                position_raw: None,
            });
        }
        _ => {}
    }
}
