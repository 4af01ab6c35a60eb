//! Ports for the small fixed-size messages (`grasp/pose`, `arm/goal`, `arm/state`,
//! `supervisor/state`, `perception/objects`): copied in and out, since they are a few hundred
//! bytes; their QoS comes from `defaults.publish-subscribe` of `iceoryx2.toml` (a queue of 4
//! per subscriber, the oldest overwritten when a subscriber falls behind).

use std::fmt::Debug;
use std::time::Duration;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use shared_types::ZeroCopySend;
use shared_types::clock::monotonic_ns;

use crate::cloud::SendReport;
use crate::error::TransportError;
use crate::node::Transport;
use crate::service::{Svc, io_err, open_event_service, open_when_created, service_name, svc_err};
use crate::wakeup::{Recv, Wakeup};

/// A message type that may travel on a message service.
pub trait Message: Debug + Copy + ZeroCopySend + 'static {}
impl<T: Debug + Copy + ZeroCopySend + 'static> Message for T {}

/// Publishes messages of type `T`.
pub struct MessagePublisher<T: Message> {
    service: String,
    publisher: Publisher<Svc, T, ()>,
    notifier: Notifier<Svc>,
    sent: u64,
}

impl<T: Message> MessagePublisher<T> {
    /// Creates the publisher (and the service, with the configured defaults, if it is new).
    pub fn new(transport: &Transport, service: &str) -> Result<Self, TransportError> {
        let publisher = transport
            .node()
            .service_builder(&service_name(service)?)
            .publish_subscribe::<T>()
            .open_or_create()
            .map_err(|e| svc_err(service, "open or create the message service")(&e))?
            .publisher_builder()
            .create()
            .map_err(|e| svc_err(service, "create a publisher")(&e))?;
        let notifier = open_event_service(transport, service)?
            .notifier_builder()
            .create()
            .map_err(|e| svc_err(service, "create a notifier")(&e))?;
        Ok(Self {
            service: service.into(),
            publisher,
            notifier,
            sent: 0,
        })
    }

    /// Copies `message` into shared memory, sends it and notifies.
    pub fn send(&mut self, message: T) -> Result<SendReport, TransportError> {
        let subscribers = self
            .publisher
            .send_copy(message)
            .map_err(io_err(&self.service, "send"))?;
        self.notifier
            .notify()
            .map_err(io_err(&self.service, "notify"))?;
        self.sent += 1;
        Ok(SendReport {
            sequence: self.sent - 1,
            subscribers,
        })
    }
}

/// A received message and when it was taken off the queue (monotonic ns).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received<T> {
    pub message: T,
    pub received_ns: u64,
}

/// Receives messages of type `T`.
pub struct MessageSubscriber<T: Message> {
    service: String,
    subscriber: Subscriber<Svc, T, ()>,
    wakeup: Wakeup,
}

impl<T: Message> MessageSubscriber<T> {
    /// Opens `service`, waiting up to `wait` for a publisher to create it.
    pub fn new(
        transport: &Transport,
        service: &str,
        wait: Duration,
    ) -> Result<Self, TransportError> {
        let name = service_name(service)?;
        let factory = open_when_created(service, "open the message service", wait, || {
            transport
                .node()
                .service_builder(&name)
                .publish_subscribe::<T>()
                .open()
        })?;
        let subscriber = factory
            .subscriber_builder()
            .create()
            .map_err(|e| svc_err(service, "create a subscriber")(&e))?;
        Ok(Self {
            service: service.into(),
            subscriber,
            wakeup: Wakeup::new(transport, service)?,
        })
    }

    /// The oldest queued message, if any; never blocks.
    pub fn try_recv(&self) -> Result<Option<Received<T>>, TransportError> {
        Ok(self
            .subscriber
            .receive()
            .map_err(io_err(&self.service, "receive"))?
            .map(|s| Received {
                message: *s.payload(),
                received_ns: monotonic_ns(),
            }))
    }

    /// The newest queued message, discarding older ones (for state topics, where only the
    /// latest matters).
    pub fn latest(&self) -> Result<Option<Received<T>>, TransportError> {
        let mut last = None;
        while let Some(m) = self.try_recv()? {
            last = Some(m);
        }
        Ok(last)
    }

    /// Sleeps until a message arrives, `timeout` passes, or a termination signal.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Recv<Received<T>>, TransportError> {
        self.wakeup.recv_with(timeout, || self.try_recv())
    }
}
