//! What every port needs: service names, error mapping, the event service beside each
//! publish-subscribe service.

use iceoryx2::prelude::*;

use crate::error::TransportError;
use crate::node::Transport;

pub(crate) type Svc = ipc::Service;

pub(crate) fn service_name(name: &str) -> Result<ServiceName, TransportError> {
    name.try_into().map_err(|e| TransportError::InvalidName {
        what: "service name",
        name: name.into(),
        reason: format!("{e:?}"),
    })
}

pub(crate) fn svc_err(
    service: &str,
    op: &'static str,
) -> impl FnOnce(&dyn std::fmt::Display) -> TransportError {
    let service = service.to_string();
    move |e| TransportError::Service {
        service,
        op,
        reason: e.to_string(),
    }
}

pub(crate) fn io_err<E: std::fmt::Display>(
    service: &str,
    op: &'static str,
) -> impl FnOnce(E) -> TransportError {
    let service = service.to_string();
    move |e| TransportError::Io {
        service,
        op,
        reason: e.to_string(),
    }
}

/// The event service of the same name: publishers notify it after each send.
pub(crate) fn open_event_service(
    transport: &Transport,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Svc>, TransportError> {
    let sname = service_name(name)?;
    transport
        .node()
        .service_builder(&sname)
        .event()
        .open_or_create()
        .map_err(|e| svc_err(name, "open or create the event service")(&e))
}

/// Opens a service its publisher creates, retrying while it does not exist yet, for at most
/// `wait`. Subscribers never create a service: the publisher's settings must decide its QoS.
pub(crate) fn open_when_created<F>(
    service: &str,
    what: &'static str,
    wait: std::time::Duration,
    mut open: impl FnMut() -> Result<
        F,
        iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError,
    >,
) -> Result<F, TransportError> {
    use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError::DoesNotExist;
    let start = std::time::Instant::now();
    loop {
        match open() {
            Ok(f) => return Ok(f),
            // Start-up only: iceoryx2 has no event for "a service was created".
            Err(DoesNotExist) if start.elapsed() < wait => {
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            Err(DoesNotExist) => {
                return Err(TransportError::NotAvailable {
                    service: service.into(),
                    waited_ms: start.elapsed().as_millis() as u64,
                });
            }
            Err(e) => return Err(svc_err(service, what)(&e)),
        }
    }
}
