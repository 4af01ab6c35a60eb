//! Ports for label images (`sim/truth`): one `u16` per pixel with a [`TruthHeader`], sent the
//! same way as clouds (loaned, filled in place, notified) since a 640×480 image is 600 kB.

use std::time::Duration;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use shared_types::msg::truth::TruthHeader;

use crate::cloud::SendReport;
use crate::error::TransportError;
use crate::node::Transport;
use crate::service::{Svc, io_err, open_event_service, open_when_created, service_name, svc_err};
use crate::wakeup::{Recv, Wakeup};

fn check_layout(service: &str, header: &TruthHeader, n: usize) -> Result<(), TransportError> {
    let expected = u64::from(header.width) * u64::from(header.height);
    if expected != n as u64 {
        return Err(TransportError::MalformedCloud {
            service: service.into(),
            sequence: header.cloud_sequence,
            reason: format!(
                "header says {}×{} labels, payload has {n}",
                header.width, header.height
            ),
        });
    }
    Ok(())
}

/// Publishes label images.
pub struct LabelPublisher {
    service: String,
    publisher: Publisher<Svc, [u16], TruthHeader>,
    notifier: Notifier<Svc>,
    capacity: usize,
}

impl LabelPublisher {
    /// `capacity`: most labels per image (pixels of the largest frame).
    pub fn new(
        transport: &Transport,
        service: &str,
        capacity: usize,
    ) -> Result<Self, TransportError> {
        let c = &transport.config().clouds;
        let publisher = transport
            .node()
            .service_builder(&service_name(service)?)
            .publish_subscribe::<[u16]>()
            .user_header::<TruthHeader>()
            .max_subscribers(c.max_subscribers as usize)
            .subscriber_max_buffer_size(c.subscriber_buffer as usize)
            .subscriber_max_borrowed_samples(c.subscriber_max_borrowed as usize)
            .history_size(0)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| svc_err(service, "open or create the label service")(&e))?
            .publisher_builder()
            .initial_max_slice_len(capacity)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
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
            capacity,
        })
    }

    /// Sends `labels` with `header` (its `width × height` must match).
    pub fn publish(
        &mut self,
        header: TruthHeader,
        labels: &[u16],
    ) -> Result<SendReport, TransportError> {
        if labels.len() > self.capacity {
            return Err(TransportError::CapacityExceeded {
                service: self.service.clone(),
                points: labels.len(),
                capacity: self.capacity,
            });
        }
        check_layout(&self.service, &header, labels.len())?;
        let mut sample = self
            .publisher
            .loan_slice_uninit(labels.len())
            .map_err(io_err(&self.service, "loan a sample"))?;
        *sample.user_header_mut() = header;
        let subscribers = sample
            .write_from_slice(labels)
            .send()
            .map_err(io_err(&self.service, "send"))?;
        self.notifier
            .notify()
            .map_err(io_err(&self.service, "notify"))?;
        Ok(SendReport {
            sequence: header.cloud_sequence,
            subscribers,
        })
    }
}

/// A received label image.
pub struct LabelSample(Sample<Svc, [u16], TruthHeader>);

impl LabelSample {
    pub fn header(&self) -> &TruthHeader {
        self.0.user_header()
    }

    pub fn labels(&self) -> &[u16] {
        self.0.payload()
    }
}

/// Receives label images.
pub struct LabelSubscriber {
    service: String,
    subscriber: Subscriber<Svc, [u16], TruthHeader>,
    wakeup: Wakeup,
}

impl LabelSubscriber {
    /// Opens `service`, waiting up to `wait` for its publisher.
    pub fn new(
        transport: &Transport,
        service: &str,
        wait: Duration,
    ) -> Result<Self, TransportError> {
        let name = service_name(service)?;
        let factory = open_when_created(service, "open the label service", wait, || {
            transport
                .node()
                .service_builder(&name)
                .publish_subscribe::<[u16]>()
                .user_header::<TruthHeader>()
                .open()
        })?;
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(transport.config().clouds.subscriber_buffer as usize)
            .create()
            .map_err(|e| svc_err(service, "create a subscriber")(&e))?;
        Ok(Self {
            service: service.into(),
            subscriber,
            wakeup: Wakeup::new(transport, service)?,
        })
    }

    pub fn try_recv(&self) -> Result<Option<LabelSample>, TransportError> {
        let Some(s) = self
            .subscriber
            .receive()
            .map_err(io_err(&self.service, "receive"))?
        else {
            return Ok(None);
        };
        check_layout(&self.service, s.user_header(), s.payload().len())?;
        Ok(Some(LabelSample(s)))
    }

    pub fn recv_timeout(&self, timeout: Duration) -> Result<Recv<LabelSample>, TransportError> {
        self.wakeup.recv_with(timeout, || self.try_recv())
    }
}
