//! Point cloud ports: a publisher that loans a sample, lets the producer fill it in place,
//! stamps and sends it; a subscriber that sleeps on a WaitSet until a cloud arrives.
//!
//! ```text
//! publisher                               subscriber
//! loan(n) ──▶ CloudLoan                    recv_timeout()
//!   header_mut(), write_from_fn(..)          drain listener, receive() ── sample? ──▶ CloudSample
//!   ──▶ CloudReady                           │ none
//! send(ready): sequence, stage stamp,        ▼
//!   send(), notify() ──── event ─────────▶ WaitSet wakes (epoll on the listener fd)
//! ```
//!
//! The points are written once, into shared memory, and every subscriber reads that memory.

use std::fmt::Debug;
use std::mem::MaybeUninit;
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut::SampleMut;
use iceoryx2::sample_mut_uninit::SampleMutUninit;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use shared_types::clock::monotonic_ns;
use shared_types::msg::tracked::TrackedHeader;
use shared_types::{CloudHeader, PointXYZRGB, StageId, ZeroCopySend};
use tracing::warn;

use crate::error::TransportError;
use crate::node::Transport;
use crate::service::{Svc, io_err, open_event_service, open_when_created, service_name, svc_err};
use crate::wakeup::{Recv, Wakeup};

/// A user header that contains a [`CloudHeader`]: `CloudHeader` itself (`camera/points`) or
/// a header that extends it (`perception/tracked`).
pub trait CloudUserHeader: Debug + Default + Copy + ZeroCopySend + 'static {
    fn cloud(&self) -> &CloudHeader;
    fn cloud_mut(&mut self) -> &mut CloudHeader;
}

impl CloudUserHeader for CloudHeader {
    fn cloud(&self) -> &CloudHeader {
        self
    }
    fn cloud_mut(&mut self) -> &mut CloudHeader {
        self
    }
}

impl CloudUserHeader for TrackedHeader {
    fn cloud(&self) -> &CloudHeader {
        &self.cloud
    }
    fn cloud_mut(&mut self) -> &mut CloudHeader {
        &mut self.cloud
    }
}

/// What happens when a subscriber falls behind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// The oldest queued cloud is overwritten: a slow subscriber sees the newest frames and
    /// gaps in `sequence`. Right for a live camera.
    Latest,
    /// The publisher waits until every subscriber has room: nothing is lost, a slow subscriber
    /// slows the producer. Right for replay "as fast as subscribers take them".
    Lossless,
}

/// Options of one cloud publisher.
#[derive(Debug, Clone, Copy)]
pub struct CloudPublisherOptions {
    pub delivery: Delivery,
    /// Stage stamped on every cloud sent.
    pub stage: StageId,
    /// Capacity override (points); `None` = `clouds.max_points` of the transport config.
    pub max_points: Option<usize>,
}

/// Opens or creates a cloud service with the system's QoS. Every process goes through here,
/// so creator and openers agree (iceoryx2 fixes QoS at creation).
fn open_or_create_cloud_service<H: CloudUserHeader>(
    transport: &Transport,
    name: &str,
    delivery: Option<Delivery>,
) -> Result<PortFactory<Svc, [PointXYZRGB], H>, TransportError> {
    let c = &transport.config().clouds;
    let sname = service_name(name)?;
    let mut builder = transport
        .node()
        .service_builder(&sname)
        .publish_subscribe::<[PointXYZRGB]>()
        .user_header::<H>()
        .max_publishers(2)
        .max_subscribers(c.max_subscribers as usize)
        .max_nodes(c.max_subscribers as usize + 4)
        .history_size(0)
        .subscriber_max_buffer_size(c.subscriber_buffer as usize)
        .subscriber_max_borrowed_samples(c.subscriber_max_borrowed as usize);
    if let Some(d) = delivery {
        builder = builder.enable_safe_overflow(d == Delivery::Latest);
    }
    builder
        .open_or_create()
        .map_err(|e| svc_err(name, "open or create the cloud service")(&e))
}

/// Publishes clouds on one service.
pub struct CloudPublisher<H: CloudUserHeader = CloudHeader> {
    service: String,
    factory: PortFactory<Svc, [PointXYZRGB], H>,
    publisher: Publisher<Svc, [PointXYZRGB], H>,
    notifier: Notifier<Svc>,
    capacity: usize,
    stage: StageId,
    next_sequence: u64,
}

/// A loaned, not yet filled sample. Fill it with [`Self::write_from_fn`] or
/// [`Self::write_from_slice`]; dropping it returns the memory unsent.
pub struct CloudLoan<H: CloudUserHeader> {
    sample: SampleMutUninit<Svc, [MaybeUninit<PointXYZRGB>], H>,
    stage_in_ns: u64,
}

/// A filled sample, ready for [`CloudPublisher::send`].
pub struct CloudReady<H: CloudUserHeader> {
    sample: SampleMut<Svc, [PointXYZRGB], H>,
    stage_in_ns: u64,
}

/// What a send did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SendReport {
    pub sequence: u64,
    /// Subscribers the cloud was delivered to.
    pub subscribers: usize,
}

impl<H: CloudUserHeader> CloudLoan<H> {
    pub fn header_mut(&mut self) -> &mut H {
        self.sample.user_header_mut()
    }

    /// When this stage's input arrived (monotonic ns); defaults to the time of the loan.
    pub fn set_stage_in(&mut self, in_ns: u64) {
        self.stage_in_ns = in_ns;
    }

    /// Points in this loan.
    pub fn len(&self) -> usize {
        self.sample.payload().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Fills point `i` with `f(i)`, in place in shared memory.
    pub fn write_from_fn(self, f: impl FnMut(usize) -> PointXYZRGB) -> CloudReady<H> {
        CloudReady {
            sample: self.sample.write_from_fn(f),
            stage_in_ns: self.stage_in_ns,
        }
    }

    /// Copies `points` (exactly [`Self::len`] of them) into the sample.
    pub fn write_from_slice(self, points: &[PointXYZRGB]) -> CloudReady<H> {
        CloudReady {
            sample: self.sample.write_from_slice(points),
            stage_in_ns: self.stage_in_ns,
        }
    }
}

impl<H: CloudUserHeader> CloudReady<H> {
    pub fn header_mut(&mut self) -> &mut H {
        self.sample.user_header_mut()
    }

    pub fn points(&self) -> &[PointXYZRGB] {
        self.sample.payload()
    }
}

impl<H: CloudUserHeader> CloudPublisher<H> {
    /// Creates the publisher (and the service, if it does not exist yet).
    pub fn new(
        transport: &Transport,
        service: &str,
        options: CloudPublisherOptions,
    ) -> Result<Self, TransportError> {
        let capacity = options
            .max_points
            .unwrap_or(transport.config().clouds.max_points as usize);
        let factory =
            open_or_create_cloud_service::<H>(transport, service, Some(options.delivery))?;
        let publisher = factory
            .publisher_builder()
            .initial_max_slice_len(capacity)
            // Static: every sample sized once at start, no reallocation at run time.
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .backpressure_strategy(match options.delivery {
                Delivery::Latest => BackpressureStrategy::DiscardData,
                Delivery::Lossless => BackpressureStrategy::RetryUntilDelivered,
            })
            .create()
            .map_err(|e| svc_err(service, "create a publisher")(&e))?;
        let notifier = open_event_service(transport, service)?
            .notifier_builder()
            .create()
            .map_err(|e| svc_err(service, "create a notifier")(&e))?;
        Ok(Self {
            service: service.into(),
            factory,
            publisher,
            notifier,
            capacity,
            stage: options.stage,
            next_sequence: 0,
        })
    }

    pub fn service(&self) -> &str {
        &self.service
    }

    /// Most points one cloud may have.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Sequence the next cloud will carry.
    pub fn next_sequence(&self) -> u64 {
        self.next_sequence
    }

    /// Subscribers currently connected to the service.
    pub fn subscriber_count(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Blocks until `wanted` subscribers are connected, or fails after `timeout`. Needed
    /// before lossless delivery: iceoryx2 applies back-pressure only to subscribers the
    /// publisher has connected to, earlier clouds would be dropped unseen.
    pub fn wait_for_subscribers(
        &self,
        wanted: usize,
        timeout: Duration,
    ) -> Result<usize, TransportError> {
        let start = Instant::now();
        loop {
            let connected = self.subscriber_count();
            if connected >= wanted {
                self.publisher
                    .update_connections()
                    .map_err(io_err(&self.service, "connect to subscribers"))?;
                return Ok(connected);
            }
            if start.elapsed() >= timeout {
                return Err(TransportError::SubscribersMissing {
                    service: self.service.clone(),
                    connected,
                    wanted,
                    waited_ms: start.elapsed().as_millis() as u64,
                });
            }
            // Start-up only: iceoryx2 has no event for "a subscriber connected".
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Loans a sample for `points` points. A cloud above the capacity is refused.
    pub fn loan(&mut self, points: usize) -> Result<CloudLoan<H>, TransportError> {
        if points > self.capacity {
            return Err(TransportError::CapacityExceeded {
                service: self.service.clone(),
                points,
                capacity: self.capacity,
            });
        }
        let stage_in_ns = monotonic_ns();
        let sample = self
            .publisher
            .loan_slice_uninit(points)
            .map_err(io_err(&self.service, "loan a sample"))?;
        Ok(CloudLoan {
            sample,
            stage_in_ns,
        })
    }

    /// Stamps (sequence, this stage's in/out times) and sends the cloud, then notifies.
    ///
    /// A header whose `width × height` does not match the points is refused: subscribers rely
    /// on it to index organized clouds.
    pub fn send(&mut self, mut ready: CloudReady<H>) -> Result<SendReport, TransportError> {
        let sequence = self.next_sequence;
        let n = ready.points().len();
        let header = ready.sample.user_header_mut().cloud_mut();
        if header.layout_points() != n as u64 {
            return Err(TransportError::MalformedCloud {
                service: self.service.clone(),
                sequence,
                reason: format!(
                    "header says {}×{} = {} points, payload has {n}; not sent",
                    header.width,
                    header.height,
                    header.layout_points()
                ),
            });
        }
        header.sequence = sequence;
        if let Err(e) = header
            .stamps
            .record(self.stage, ready.stage_in_ns, monotonic_ns())
        {
            warn!(service = %self.service, "{e}");
        }
        let subscribers = ready.sample.send().map_err(io_err(&self.service, "send"))?;
        self.next_sequence += 1;
        self.notifier
            .notify()
            .map_err(io_err(&self.service, "notify"))?;
        Ok(SendReport {
            sequence,
            subscribers,
        })
    }

    /// Loans, copies `points`, sends: for producers that already hold the cloud.
    pub fn publish(
        &mut self,
        header: H,
        points: &[PointXYZRGB],
    ) -> Result<SendReport, TransportError> {
        let mut loan = self.loan(points.len())?;
        *loan.header_mut() = header;
        self.send(loan.write_from_slice(points))
    }
}

/// A received cloud. Holding it keeps the shared memory borrowed (the publisher cannot reuse
/// the slot): process and drop it.
pub struct CloudSample<H: CloudUserHeader = CloudHeader> {
    sample: Sample<Svc, [PointXYZRGB], H>,
    received_ns: u64,
}

impl<H: CloudUserHeader> Debug for CloudSample<H> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CloudSample")
            .field("header", self.header())
            .field("points", &self.points().len())
            .finish()
    }
}

impl<H: CloudUserHeader> CloudSample<H> {
    pub fn header(&self) -> &H {
        self.sample.user_header()
    }

    pub fn cloud_header(&self) -> &CloudHeader {
        self.sample.user_header().cloud()
    }

    pub fn points(&self) -> &[PointXYZRGB] {
        self.sample.payload()
    }

    /// When this process took the cloud off the queue (monotonic ns): the next stage's "in".
    pub fn received_ns(&self) -> u64 {
        self.received_ns
    }
}

/// Receives clouds of one service.
pub struct CloudSubscriber<H: CloudUserHeader = CloudHeader> {
    service: String,
    subscriber: Subscriber<Svc, [PointXYZRGB], H>,
    wakeup: Wakeup,
}

impl<H: CloudUserHeader> CloudSubscriber<H> {
    /// Opens `service`, waiting up to `wait` for its publisher to create it (a subscriber never
    /// creates a cloud service: the publisher's delivery mode must decide its QoS).
    pub fn new(
        transport: &Transport,
        service: &str,
        wait: Duration,
    ) -> Result<Self, TransportError> {
        let sname = service_name(service)?;
        let factory = open_when_created(service, "open the cloud service", wait, || {
            transport
                .node()
                .service_builder(&sname)
                .publish_subscribe::<[PointXYZRGB]>()
                .user_header::<H>()
                .open()
        })?;
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(transport.config().clouds.subscriber_buffer as usize)
            .create()
            .map_err(|e| svc_err(service, "create a subscriber")(&e))?;
        let wakeup = Wakeup::new(transport, service)?;
        Ok(Self {
            service: service.into(),
            subscriber,
            wakeup,
        })
    }

    pub fn service(&self) -> &str {
        &self.service
    }

    /// The cloud already queued, if any; never blocks.
    pub fn try_recv(&self) -> Result<Option<CloudSample<H>>, TransportError> {
        let Some(sample) = self
            .subscriber
            .receive()
            .map_err(io_err(&self.service, "receive"))?
        else {
            return Ok(None);
        };
        let received_ns = monotonic_ns();
        let header = sample.user_header().cloud();
        let n = sample.payload().len() as u64;
        if header.layout_points() != n {
            return Err(TransportError::MalformedCloud {
                service: self.service.clone(),
                sequence: header.sequence,
                reason: format!(
                    "header says {}×{} points, payload has {n}; dropped",
                    header.width, header.height
                ),
            });
        }
        Ok(Some(CloudSample {
            sample,
            received_ns,
        }))
    }

    /// Sleeps on the WaitSet until a cloud arrives, `timeout` passes, or a termination signal.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Recv<CloudSample<H>>, TransportError> {
        self.wakeup.recv_with(timeout, || self.try_recv())
    }

    /// Receives clouds until `f` breaks, `idle_timeout` passes without a cloud (returns
    /// `Recv::Timeout`), or a termination signal (`Recv::Terminated`).
    pub fn run<B>(
        &self,
        idle_timeout: Duration,
        mut f: impl FnMut(CloudSample<H>) -> std::ops::ControlFlow<B>,
    ) -> Result<Recv<B>, TransportError> {
        loop {
            match self.recv_timeout(idle_timeout)? {
                Recv::Data(s) => {
                    if let std::ops::ControlFlow::Break(b) = f(s) {
                        return Ok(Recv::Data(b));
                    }
                }
                Recv::Timeout => return Ok(Recv::Timeout),
                Recv::Terminated => return Ok(Recv::Terminated),
            }
        }
    }
}
