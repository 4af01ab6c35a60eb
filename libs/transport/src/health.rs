//! A process's health: systemd's readiness and watchdog (`sd_notify`), and the
//! `health/<process>` message `autodidact status` reads.
//!
//! Every service's main loop calls [`Health::tick`] on each pass. The watchdog is fed from
//! there, not from a thread of its own: a main loop that stalls (a blocked IPC call, a
//! deadlock) stops feeding it, and systemd restarts the service (`WatchdogSec`,
//! `Restart=on-failure`). Outside systemd (`NOTIFY_SOCKET` unset) the notifications are
//! no-ops and only the health message goes out.

use std::time::{Duration, Instant};

use shared_types::clock::monotonic_ns;
use shared_types::msg::FixedText;
use shared_types::msg::health::{self, ProcessHealth};
use tracing::warn;

use crate::error::TransportError;
use crate::logging;
use crate::message::MessagePublisher;
use crate::node::Transport;

/// Publishes one process's health and talks to systemd.
pub struct Health {
    publisher: MessagePublisher<ProcessHealth>,
    message: ProcessHealth,
    /// Feed the watchdog this often (half of `WATCHDOG_USEC`); `None` without a watchdog.
    feed_every: Option<Duration>,
    last_feed: Instant,
    last_publish_ns: u64,
    counted_outputs: u64,
    counted_inputs: u64,
    notify_failed: bool,
}

impl Health {
    /// Opens `health/<process>`. Nothing is sent before the first [`Self::tick`].
    pub fn new(transport: &Transport, process: &str) -> Result<Self, TransportError> {
        let publisher = MessagePublisher::new(transport, &health::service_for(process))?;
        let now = monotonic_ns();
        let message = ProcessHealth {
            started_ns: now,
            pid: std::process::id(),
            process: FixedText::new(process).0,
            state: FixedText::new("starting").0,
            ..Default::default()
        };
        Ok(Self {
            publisher,
            message,
            // The manager's deadline is WATCHDOG_USEC; feeding at half leaves a full period
            // of slack for one slow pass.
            feed_every: sd_notify::watchdog_enabled().map(|d| d / 2),
            last_feed: Instant::now(),
            last_publish_ns: 0,
            counted_outputs: 0,
            counted_inputs: 0,
            notify_failed: false,
        })
    }

    /// The services are open: READY=1 to systemd (a `Type=notify` unit is started then,
    /// and the units ordered after it start), and the health message says so at once.
    pub fn ready(&mut self, state: &str) -> Result<(), TransportError> {
        self.message.ready = 1;
        self.set_state(state);
        self.notify(&[
            sd_notify::NotifyState::Ready,
            sd_notify::NotifyState::Status(state),
        ]);
        self.publish(monotonic_ns())
    }

    /// What the process is doing now, in a few words; told to systemd (`systemctl status`
    /// shows it) when it changes.
    pub fn set_state(&mut self, state: &str) {
        if self.message.state.as_str() != state {
            self.message.state = FixedText::new(state).0;
            self.notify(&[sd_notify::NotifyState::Status(state)]);
        }
    }

    /// `n` messages published.
    pub fn add_outputs(&mut self, n: u64) {
        self.message.outputs += n;
    }

    /// `n` messages taken in.
    pub fn add_inputs(&mut self, n: u64) {
        self.message.inputs += n;
    }

    /// Feeds the watchdog when due and publishes the health message once a period.
    pub fn tick(&mut self) -> Result<(), TransportError> {
        if let Some(every) = self.feed_every
            && self.last_feed.elapsed() >= every
        {
            self.last_feed = Instant::now();
            self.notify(&[sd_notify::NotifyState::Watchdog]);
        }
        let now = monotonic_ns();
        if now.saturating_sub(self.last_publish_ns) >= health::PUBLISH_PERIOD_NS {
            self.publish(now)?;
        }
        Ok(())
    }

    /// STOPPING=1: a clean exit is under way (systemd does not count it as a failure).
    pub fn stopping(&mut self) {
        self.set_state("stopping");
        self.notify(&[sd_notify::NotifyState::Stopping]);
        let _ = self.publish(monotonic_ns());
    }

    fn publish(&mut self, now: u64) -> Result<(), TransportError> {
        let m = &mut self.message;
        let period_s = if self.last_publish_ns == 0 {
            (now.saturating_sub(m.started_ns)) as f64 / 1e9
        } else {
            (now - self.last_publish_ns) as f64 / 1e9
        };
        if period_s > 0.0 {
            m.output_hz = ((m.outputs - self.counted_outputs) as f64 / period_s) as f32;
            m.input_hz = ((m.inputs - self.counted_inputs) as f64 / period_s) as f32;
        }
        self.counted_outputs = m.outputs;
        self.counted_inputs = m.inputs;
        let errors = logging::errors_logged();
        m.errors = errors.count;
        if let Some((text, at_ns)) = errors.last {
            m.last_error = FixedText::new(&text).0;
            m.last_error_ns = at_ns;
        }
        m.sequence += 1;
        m.stamp_ns = now;
        self.last_publish_ns = now;
        self.publisher.send(*m)?;
        Ok(())
    }

    fn notify(&mut self, state: &[sd_notify::NotifyState<'_>]) {
        if let Err(e) = sd_notify::notify(state)
            && !self.notify_failed
        {
            // Once: a broken notify socket would otherwise log on every pass.
            self.notify_failed = true;
            warn!("sd_notify failed ({e}); systemd will not see readiness or the watchdog");
        }
    }

    /// The message as it would be sent next (tests, and `status` of the process itself).
    pub fn message(&self) -> &ProcessHealth {
        &self.message
    }
}

impl Health {
    /// Opens a port with `open` (which should give up after about a second when the
    /// service does not exist yet) again and again until it succeeds, feeding the watchdog
    /// between tries: a service started before its producer waits as long as it takes.
    /// `None` when the process was asked to terminate meanwhile.
    pub fn open_patiently<P>(
        &mut self,
        transport: &Transport,
        mut open: impl FnMut() -> Result<P, TransportError>,
    ) -> Result<Option<P>, TransportError> {
        loop {
            self.tick()?;
            match open() {
                Ok(port) => return Ok(Some(port)),
                Err(TransportError::NotAvailable { .. }) => {
                    if !transport.sleep(Duration::from_millis(100)) {
                        return Ok(None);
                    }
                }
                Err(e) => return Err(e),
            }
        }
    }
}

/// WATCHDOG=1 without a [`Health`] at hand: for waits deep inside a backend (the Kinect
/// source retrying a missing device) that would otherwise starve the watchdog and have
/// systemd restart a process that is doing what it should. A no-op without a watchdog.
pub fn feed_watchdog() {
    if sd_notify::watchdog_enabled().is_some() {
        let _ = sd_notify::notify(&[sd_notify::NotifyState::Watchdog]);
    }
}
