//! The bus a driver or an emulator talks on.
//!
//! [`CanBus`] is what the protocol code sees: send a frame, receive the next one with a
//! timeout, hear about controller errors. Implementations:
//!
//! * [`memory::MemoryBus`]: in-process, for unit tests and one-process simulations;
//! * a shared-memory bus between processes (machines without CAN support);
//! * SocketCAN (real buses and vcan).
//!
//! Like a real CAN bus, every endpoint receives every frame sent by the others, never its own.

pub mod memory;
pub mod shm;
pub mod socketcan;

use std::time::Duration;

use crate::frame::CanFrame;

/// What the controller reports besides frames (SocketCAN error frames, or injected by an
/// emulated bus).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerError {
    /// Error counters above 127: the node only sends passive error flags.
    ErrorPassive,
    /// Error counters above 96.
    ErrorWarning,
    /// Error counter above 255: the controller took itself off the bus.
    BusOff,
    /// The controller restarted after bus-off.
    Restarted,
    /// Frames were lost in the controller's or the driver's receive buffer.
    Overrun,
    /// No acknowledgement: nobody else is on the bus.
    NoAck,
    /// Any other error the controller flagged (protocol violation, transceiver, arbitration).
    Other,
}

/// What a receive gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Received {
    Frame(CanFrame),
    Error(ControllerError),
    /// Nothing within the timeout.
    Timeout,
}

/// Why the bus itself failed.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The interface does not exist (SocketCAN ENODEV) or the shared-memory bus was never
    /// created.
    #[error("CAN bus {bus}: no such interface")]
    NoSuchInterface { bus: String },
    /// The kernel has no CAN support (AF_CAN unavailable).
    #[error("CAN bus {bus}: this kernel has no CAN support; use a shm: bus or the vcan VM")]
    Unsupported { bus: String },
    /// The controller is bus-off: nothing can be sent until it restarts.
    #[error("CAN bus {bus}: bus-off, cannot send")]
    BusOff { bus: String },
    /// The transmit queue is full (no one acknowledges, or the bus is saturated).
    #[error("CAN bus {bus}: transmit queue full")]
    TxFull { bus: String },
    /// Every other endpoint is gone (in-process and shared-memory buses).
    #[error("CAN bus {bus}: closed")]
    Closed { bus: String },
    #[error("CAN bus {bus}: {what}: {source}")]
    Io {
        bus: String,
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
}

/// One endpoint on a CAN bus.
///
/// Not `Send`: the shared-memory endpoint is bound to the thread that opened it (iceoryx2
/// ports). Drivers and the emulator run one loop per bus endpoint that both sends and
/// receives, timed by receive timeouts, which also keeps their behaviour deterministic.
pub trait CanBus {
    /// The bus's name (`vcan0`, `shm:arm`, `mem`), for messages.
    fn name(&self) -> &str;
    /// Queues a frame for sending; returns when the bus accepted it.
    fn send(&self, frame: &CanFrame) -> Result<(), BusError>;
    /// The next frame or controller error, waiting at most `timeout`.
    fn recv(&self, timeout: Duration) -> Result<Received, BusError>;
    /// The shared-memory endpoint behind this bus, where faults such as bus-off can be
    /// announced; `None` for other buses.
    fn as_shm(&self) -> Option<&shm::ShmBus> {
        None
    }
}

/// Opens the bus a command line or config names: `shm:NAME` (the shared-memory bus NAME on
/// `transport`'s prefix) or a SocketCAN interface (`can0`, `vcan0`).
pub fn open_bus(spec: &str, transport: &transport::Transport) -> Result<Box<dyn CanBus>, BusError> {
    match spec.strip_prefix("shm:") {
        Some("") => Err(BusError::NoSuchInterface { bus: spec.into() }),
        Some(name) => Ok(Box::new(shm::ShmBus::open(transport, name)?)),
        None => Ok(Box::new(socketcan::SocketCanBus::open(spec)?)),
    }
}
