//! The bus the emulator tests run on: in-process by default; SocketCAN on the interface
//! `AUTODIDACT_VCAN` names when it is set (`scripts/hil`: vcan0, directly or in the vcan VM),
//! so the same scenarios run against the kernel's CAN stack.

use schunk::bus::CanBus;
use schunk::bus::memory::MemoryBus;
use schunk::bus::socketcan::SocketCanBus;

pub enum TestBus {
    Memory(MemoryBus),
    Vcan(String),
}

impl TestBus {
    pub fn new(name: &str) -> Self {
        match std::env::var("AUTODIDACT_VCAN") {
            Ok(iface) if !iface.is_empty() => Self::Vcan(iface),
            _ => Self::Memory(MemoryBus::new(name)),
        }
    }

    /// A new endpoint: it hears every frame the other endpoints send from now on.
    pub fn endpoint(&self) -> Box<dyn CanBus + Send> {
        match self {
            Self::Memory(b) => Box::new(b.endpoint()),
            Self::Vcan(iface) => Box::new(
                SocketCanBus::open(iface).unwrap_or_else(|e| panic!("opening {iface}: {e}")),
            ),
        }
    }
}
