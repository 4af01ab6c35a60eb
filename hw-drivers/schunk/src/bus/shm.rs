//! A CAN bus in shared memory (`shm:NAME`): the driver, the emulator and tools in separate
//! processes on a machine without CAN support, over an iceoryx2 broadcast service
//! (`can/NAME`, [`transport::BroadcastPort`]).
//!
//! It behaves like a bus: every endpoint receives every other endpoint's frames, never its own,
//! in the order they were sent: each message carries its send time (`CLOCK_MONOTONIC`, one
//! clock for all processes) and a receive drains what has arrived and hands it out oldest
//! first (iceoryx2 orders per sender only). Controller errors travel as messages too, so an emulator can put the bus
//! into bus-off: every endpoint then refuses to send until a `Restarted` is announced.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use shared_types::clock::monotonic_ns;
use transport::{BroadcastPort, Recv, Transport};

use super::{BusError, CanBus, ControllerError, Received};
use crate::frame::CanFrame;

/// What travels on the service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("autodidact::ShmCanFrame")]
#[repr(C)]
pub struct ShmFrame {
    /// When it was sent (monotonic ns).
    pub stamp_ns: u64,
    /// 0 data frame, 1 controller error (`error` says which).
    pub kind: u8,
    pub len: u8,
    pub id: u16,
    pub data: [u8; 8],
    pub error: u8,
    pub reserved: [u8; 3],
}

const DATA: u8 = 0;
const ERROR: u8 = 1;

fn error_code(e: ControllerError) -> u8 {
    match e {
        ControllerError::ErrorPassive => 1,
        ControllerError::ErrorWarning => 2,
        ControllerError::BusOff => 3,
        ControllerError::Restarted => 4,
        ControllerError::Overrun => 5,
        ControllerError::NoAck => 6,
        ControllerError::Other => 7,
    }
}

fn error_from(code: u8) -> ControllerError {
    match code {
        1 => ControllerError::ErrorPassive,
        2 => ControllerError::ErrorWarning,
        3 => ControllerError::BusOff,
        4 => ControllerError::Restarted,
        5 => ControllerError::Overrun,
        6 => ControllerError::NoAck,
        _ => ControllerError::Other,
    }
}

/// One endpoint on a shared-memory bus.
pub struct ShmBus {
    name: String,
    port: BroadcastPort<ShmFrame>,
    bus_off: AtomicBool,
    /// Messages that were not frames of ours to decode (bad length or id), counted.
    malformed: AtomicU64,
    /// Arrived, not yet handed out; oldest first.
    pending: RefCell<VecDeque<ShmFrame>>,
}

impl ShmBus {
    /// Joins the bus `name` (the part after `shm:`) on `transport`'s prefix.
    pub fn open(transport: &Transport, name: &str) -> Result<Self, BusError> {
        let port =
            BroadcastPort::new(transport, &format!("can/{name}")).map_err(|e| BusError::Io {
                bus: format!("shm:{name}"),
                what: "join",
                source: std::io::Error::other(e.to_string()),
            })?;
        Ok(Self {
            name: format!("shm:{name}"),
            port,
            bus_off: AtomicBool::new(false),
            malformed: AtomicU64::new(0),
            pending: RefCell::new(VecDeque::new()),
        })
    }

    /// Announces a controller error to every endpoint (and to this one's sends): the
    /// emulator's fault injection. `BusOff` stops all sending until `Restarted`.
    pub fn announce(&self, error: ControllerError) -> Result<(), BusError> {
        self.note(error);
        self.port
            .send(ShmFrame {
                stamp_ns: monotonic_ns(),
                kind: ERROR,
                len: 0,
                id: 0,
                data: [0; 8],
                error: error_code(error),
                reserved: [0; 3],
            })
            .map_err(|e| self.io("announce", e))
    }

    /// Messages dropped because they did not decode.
    pub fn malformed(&self) -> u64 {
        self.malformed.load(Ordering::Relaxed)
    }

    fn note(&self, error: ControllerError) {
        match error {
            ControllerError::BusOff => self.bus_off.store(true, Ordering::Relaxed),
            ControllerError::Restarted => self.bus_off.store(false, Ordering::Relaxed),
            _ => {}
        }
    }

    fn io(&self, what: &'static str, e: transport::TransportError) -> BusError {
        BusError::Io {
            bus: self.name.clone(),
            what,
            source: std::io::Error::other(e.to_string()),
        }
    }
}

impl CanBus for ShmBus {
    fn name(&self) -> &str {
        &self.name
    }

    fn as_shm(&self) -> Option<&ShmBus> {
        Some(self)
    }

    fn send(&self, frame: &CanFrame) -> Result<(), BusError> {
        if self.bus_off.load(Ordering::Relaxed) {
            return Err(BusError::BusOff {
                bus: self.name.clone(),
            });
        }
        let mut data = [0u8; 8];
        data[..frame.dlc()].copy_from_slice(frame.data());
        self.port
            .send(ShmFrame {
                stamp_ns: monotonic_ns(),
                kind: DATA,
                len: frame.dlc() as u8,
                id: frame.id(),
                data,
                error: 0,
                reserved: [0; 3],
            })
            .map_err(|e| self.io("send", e))
    }

    fn recv(&self, timeout: Duration) -> Result<Received, BusError> {
        let deadline = Instant::now() + timeout;
        loop {
            self.drain()?;
            let next = self.pending.borrow_mut().pop_front();
            let m = match next {
                Some(m) => m,
                None => {
                    let left = deadline.saturating_duration_since(Instant::now());
                    match self
                        .port
                        .recv_timeout(left)
                        .map_err(|e| self.io("receive", e))?
                    {
                        Recv::Data(m) => {
                            self.insert(m);
                            continue;
                        }
                        Recv::Timeout => return Ok(Received::Timeout),
                        Recv::Terminated => {
                            return Err(BusError::Closed {
                                bus: self.name.clone(),
                            });
                        }
                    }
                }
            };
            if m.kind == ERROR {
                let e = error_from(m.error);
                self.note(e);
                return Ok(Received::Error(e));
            }
            let len = m.len as usize;
            match m.data.get(..len).map(|d| CanFrame::new(m.id, d)) {
                Some(Ok(f)) => return Ok(Received::Frame(f)),
                _ => {
                    self.malformed.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    }
}

impl ShmBus {
    /// Moves everything that has arrived into `pending`, in send order.
    fn drain(&self) -> Result<(), BusError> {
        while let Some(m) = self.port.try_recv().map_err(|e| self.io("receive", e))? {
            self.insert(m);
        }
        Ok(())
    }

    fn insert(&self, m: ShmFrame) {
        let mut p = self.pending.borrow_mut();
        // Mostly appended at the end: search from the back.
        let at = p
            .iter()
            .rposition(|q| q.stamp_ns <= m.stamp_ns)
            .map_or(0, |i| i + 1);
        p.insert(at, m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::config::TransportConfig;

    fn transport(test: &str) -> Transport {
        let cfg = TransportConfig {
            prefix: format!("adt_schunk_{test}_{}_", std::process::id()),
            iceoryx2_config: Some(
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/iceoryx2.toml"),
            ),
            ..Default::default()
        };
        Transport::open(test, &cfg).unwrap()
    }

    #[test]
    fn frames_cross_in_order_to_others_only_and_bus_off_stops_sending() {
        let t = transport("shm_bus");
        let (a, b, c) = (
            ShmBus::open(&t, "test").unwrap(),
            ShmBus::open(&t, "test").unwrap(),
            ShmBus::open(&t, "test").unwrap(),
        );
        assert_eq!(a.name(), "shm:test");
        let frames: Vec<CanFrame> = (0..50u8)
            .map(|i| CanFrame::new(0x180 + (i as u16 % 8), &[i, 1, 2]).unwrap())
            .collect();
        for f in &frames {
            a.send(f).unwrap();
        }
        let t100 = Duration::from_millis(200);
        for f in &frames {
            assert_eq!(b.recv(t100).unwrap(), Received::Frame(*f));
            assert_eq!(c.recv(t100).unwrap(), Received::Frame(*f));
        }
        assert_eq!(
            a.recv(Duration::from_millis(10)).unwrap(),
            Received::Timeout
        );

        c.announce(ControllerError::BusOff).unwrap();
        assert_eq!(
            a.recv(t100).unwrap(),
            Received::Error(ControllerError::BusOff)
        );
        assert!(matches!(a.send(&frames[0]), Err(BusError::BusOff { .. })));
        assert!(matches!(c.send(&frames[0]), Err(BusError::BusOff { .. })));
        c.announce(ControllerError::Restarted).unwrap();
        assert_eq!(
            a.recv(t100).unwrap(),
            Received::Error(ControllerError::Restarted)
        );
        a.send(&frames[1]).unwrap();
        assert_eq!(
            b.recv(t100).unwrap(),
            Received::Error(ControllerError::BusOff)
        );
        assert_eq!(
            b.recv(t100).unwrap(),
            Received::Error(ControllerError::Restarted)
        );
        assert_eq!(b.recv(t100).unwrap(), Received::Frame(frames[1]));
        assert_eq!(b.malformed(), 0);
    }
}
