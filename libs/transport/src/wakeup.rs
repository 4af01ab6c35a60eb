//! Sleeping until a publisher says it sent something: the listener of a service's event
//! service on a WaitSet (epoll on the listener's file descriptor, no polling).

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use crate::error::TransportError;
use crate::node::Transport;
use crate::service::{Svc, io_err, open_event_service, svc_err};

/// Outcome of waiting for data.
#[derive(Debug)]
pub enum Recv<T> {
    Data(T),
    /// Nothing arrived within the timeout.
    Timeout,
    /// SIGINT or SIGTERM: the process should shut down.
    Terminated,
}

/// The listener and WaitSet of one subscriber.
pub(crate) struct Wakeup {
    service: String,
    listener: Listener<Svc>,
    waitset: WaitSet<Svc>,
}

impl Wakeup {
    pub(crate) fn new(transport: &Transport, service: &str) -> Result<Self, TransportError> {
        let listener = open_event_service(transport, service)?
            .listener_builder()
            .create()
            .map_err(|e| svc_err(service, "create a listener")(&e))?;
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<Svc>()
            .map_err(|e| svc_err(service, "create a waitset")(&format!("{e:?}")))?;
        Ok(Self {
            service: service.into(),
            listener,
            waitset,
        })
    }

    /// Returns what `try_recv` yields, sleeping on the WaitSet while it yields nothing, until
    /// `timeout` passes or a termination request arrives.
    pub(crate) fn recv_with<T>(
        &self,
        timeout: Duration,
        mut try_recv: impl FnMut() -> Result<Option<T>, TransportError>,
    ) -> Result<Recv<T>, TransportError> {
        let deadline = Instant::now() + timeout;
        loop {
            // Drain before receiving: a notification for data taken now must not wake the
            // next wait (the WaitSet fires while the listener holds events).
            self.listener
                .try_wait(|_| {})
                .map_err(io_err(&self.service, "drain the listener"))?;
            if let Some(data) = try_recv()? {
                return Ok(Recv::Data(data));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(Recv::Timeout);
            }
            let guard = self
                .waitset
                .attach_notification(&self.listener)
                .map_err(|e| svc_err(&self.service, "attach to the waitset")(&format!("{e:?}")))?;
            let result = self
                .waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Stop, deadline - now)
                .map_err(|e| TransportError::Io {
                    service: self.service.clone(),
                    op: "wait",
                    reason: format!("{e:?}"),
                })?;
            drop(guard);
            if matches!(
                result,
                WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
            ) {
                return Ok(Recv::Terminated);
            }
        }
    }
}
