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
