//! An in-process CAN bus: endpoints that broadcast to each other over crossbeam channels.
//!
//! Each endpoint has its own unbounded receive queue (a real controller's queue is bounded,
//! but unit tests want no silent drops); a frame goes to every other endpoint. Controller
//! errors can be injected for tests of error handling.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use crossbeam::channel::{Receiver, RecvTimeoutError, Sender, unbounded};

use super::{BusError, CanBus, ControllerError, Received};
use crate::frame::CanFrame;

#[derive(Debug, Clone, Copy)]
enum Item {
    Frame(CanFrame),
    Error(ControllerError),
}

struct Shared {
    endpoints: Vec<(usize, Sender<Item>)>,
    next_id: usize,
    bus_off: bool,
}

/// The bus: hands out endpoints.
#[derive(Clone)]
pub struct MemoryBus {
    name: String,
    shared: Arc<Mutex<Shared>>,
}

impl MemoryBus {
    pub fn new(name: &str) -> Self {
        Self {
            name: name.into(),
            shared: Arc::new(Mutex::new(Shared {
                endpoints: Vec::new(),
                next_id: 0,
                bus_off: false,
            })),
        }
    }

    /// A new endpoint: it receives every frame sent from now on by the other endpoints.
    pub fn endpoint(&self) -> MemoryEndpoint {
        let (tx, rx) = unbounded();
        let mut s = self.shared.lock().unwrap_or_else(|e| e.into_inner());
        let id = s.next_id;
        s.next_id += 1;
        s.endpoints.push((id, tx));
        MemoryEndpoint {
            name: self.name.clone(),
            id,
            rx,
            shared: Arc::clone(&self.shared),
        }
    }

    /// Reports a controller error to every endpoint; `BusOff` also refuses sends until
    /// [`restart`](Self::restart).
    pub fn inject_error(&self, error: ControllerError) {
        let mut s = self.shared.lock().unwrap_or_else(|e| e.into_inner());
        if error == ControllerError::BusOff {
            s.bus_off = true;
        }
        for (_, tx) in &s.endpoints {
            let _ = tx.send(Item::Error(error));
        }
    }

    /// Ends a bus-off.
    pub fn restart(&self) {
        let mut s = self.shared.lock().unwrap_or_else(|e| e.into_inner());
        s.bus_off = false;
        for (_, tx) in &s.endpoints {
            let _ = tx.send(Item::Error(ControllerError::Restarted));
        }
    }
}

/// One endpoint of a [`MemoryBus`].
pub struct MemoryEndpoint {
    name: String,
    id: usize,
    rx: Receiver<Item>,
    shared: Arc<Mutex<Shared>>,
}

impl Drop for MemoryEndpoint {
    fn drop(&mut self) {
        let mut s = self.shared.lock().unwrap_or_else(|e| e.into_inner());
        s.endpoints.retain(|(id, _)| *id != self.id);
    }
}

impl CanBus for MemoryEndpoint {
    fn name(&self) -> &str {
        &self.name
    }

    fn send(&self, frame: &CanFrame) -> Result<(), BusError> {
        let s = self.shared.lock().unwrap_or_else(|e| e.into_inner());
        if s.bus_off {
            return Err(BusError::BusOff {
                bus: self.name.clone(),
            });
        }
        for (id, tx) in &s.endpoints {
            if *id != self.id {
                // A receiver dropped meanwhile is simply gone from the bus.
                let _ = tx.send(Item::Frame(*frame));
            }
        }
        Ok(())
    }

    fn recv(&self, timeout: Duration) -> Result<Received, BusError> {
        match self.rx.recv_timeout(timeout) {
            Ok(Item::Frame(f)) => Ok(Received::Frame(f)),
            Ok(Item::Error(e)) => Ok(Received::Error(e)),
            Err(RecvTimeoutError::Timeout) => Ok(Received::Timeout),
            Err(RecvTimeoutError::Disconnected) => Err(BusError::Closed {
                bus: self.name.clone(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_reach_every_other_endpoint_not_the_sender() {
        let bus = MemoryBus::new("mem");
        let (a, b, c) = (bus.endpoint(), bus.endpoint(), bus.endpoint());
        let f = CanFrame::new(0x605, &[0x40, 0x41, 0x60, 0x00]).unwrap();
        a.send(&f).unwrap();
        let t = Duration::from_millis(100);
        assert_eq!(b.recv(t).unwrap(), Received::Frame(f));
        assert_eq!(c.recv(t).unwrap(), Received::Frame(f));
        assert_eq!(a.recv(Duration::from_millis(5)).unwrap(), Received::Timeout);
    }

    #[test]
    fn bus_off_refuses_sends_until_restart_and_is_reported() {
        let bus = MemoryBus::new("mem");
        let (a, b) = (bus.endpoint(), bus.endpoint());
        bus.inject_error(ControllerError::BusOff);
        assert!(matches!(
            a.send(&CanFrame::new(1, &[]).unwrap()),
            Err(BusError::BusOff { .. })
        ));
        let t = Duration::from_millis(100);
        assert_eq!(b.recv(t).unwrap(), Received::Error(ControllerError::BusOff));
        bus.restart();
        assert_eq!(
            b.recv(t).unwrap(),
            Received::Error(ControllerError::Restarted)
        );
        a.send(&CanFrame::new(1, &[]).unwrap()).unwrap();
        assert!(matches!(b.recv(t).unwrap(), Received::Frame(_)));
    }
}
