//! A many-to-many service: every port publishes and every port receives what the others
//! publish, like nodes on a field bus. The shared-memory CAN bus runs on it.
//!
//! Each message carries its sender's port id so that a port can skip its own messages
//! (iceoryx2 delivers a publisher's samples to every subscriber of the service, its own
//! process's included). The queue per port is deep (a SYNC is followed by a burst of one
//! answer per node) and overflows by dropping the oldest message, which the port counts, as a
//! CAN controller counts an overrun.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use shared_types::ZeroCopySend;

use crate::error::TransportError;
use crate::message::Message;
use crate::node::Transport;
use crate::service::{Svc, io_err, open_event_service, service_name, svc_err};
use crate::wakeup::{Recv, Wakeup};

/// Most ports on one broadcast service.
pub const MAX_PORTS: usize = 16;
/// Messages queued per port before the oldest is dropped.
pub const QUEUE_DEPTH: usize = 1024;

/// A message with the id of the port that sent it.
#[derive(Debug, Clone, Copy)]
#[repr(C)]
pub struct Envelope<T: Message> {
    pub sender: u64,
    pub message: T,
}

// SAFETY: `repr(C)`, a plain integer and a `ZeroCopySend` message: no pointers, no drop glue.
// The type name (iceoryx2's type check between processes) is the Rust name, `T` included.
unsafe impl<T: Message> ZeroCopySend for Envelope<T> {}

/// One port: publishes to, and receives from, every other port of the service.
pub struct BroadcastPort<T: Message> {
    service: String,
    id: u64,
    publisher: Publisher<Svc, Envelope<T>, ()>,
    subscriber: Subscriber<Svc, Envelope<T>, ()>,
    notifier: Notifier<Svc>,
    wakeup: Wakeup,
}

/// Port ids: the process id in the high half, a counter in the low half.
static NEXT_PORT: AtomicU64 = AtomicU64::new(0);

impl<T: Message> BroadcastPort<T> {
    /// Joins `service`, creating it if this is the first port.
    pub fn new(transport: &Transport, service: &str) -> Result<Self, TransportError> {
        let name = service_name(service)?;
        let factory = transport
            .node()
            .service_builder(&name)
            .publish_subscribe::<Envelope<T>>()
            .max_publishers(MAX_PORTS)
            .max_subscribers(MAX_PORTS)
            .max_nodes(MAX_PORTS)
            .history_size(0)
            .subscriber_max_buffer_size(QUEUE_DEPTH)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| svc_err(service, "open or create the broadcast service")(&e))?;
        let publisher = factory
            .publisher_builder()
            .create()
            .map_err(|e| svc_err(service, "create a publisher")(&e))?;
        let subscriber = factory
            .subscriber_builder()
            .create()
            .map_err(|e| svc_err(service, "create a subscriber")(&e))?;
        let notifier = open_event_service(transport, service)?
            .notifier_builder()
            .create()
            .map_err(|e| svc_err(service, "create a notifier")(&e))?;
        let id = ((std::process::id() as u64) << 32) | NEXT_PORT.fetch_add(1, Ordering::Relaxed);
        Ok(Self {
            service: service.into(),
            id,
            publisher,
            subscriber,
            notifier,
            wakeup: Wakeup::new(transport, service)?,
        })
    }

    /// This port's id (what its messages carry as `sender`).
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Sends `message` to every other port.
    pub fn send(&self, message: T) -> Result<(), TransportError> {
        self.publisher
            .send_copy(Envelope {
                sender: self.id,
                message,
            })
            .map_err(io_err(&self.service, "send"))?;
        self.notifier
            .notify()
            .map_err(io_err(&self.service, "notify"))?;
        Ok(())
    }

    /// The oldest message from another port, if any; never blocks.
    pub fn try_recv(&self) -> Result<Option<T>, TransportError> {
        loop {
            match self
                .subscriber
                .receive()
                .map_err(io_err(&self.service, "receive"))?
            {
                None => return Ok(None),
                Some(s) if s.payload().sender == self.id => continue,
                Some(s) => return Ok(Some(s.payload().message)),
            }
        }
    }

    /// Waits up to `timeout` for a message from another port.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Recv<T>, TransportError> {
        self.wakeup.recv_with(timeout, || self.try_recv())
    }
}
