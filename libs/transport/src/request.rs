//! Request-response for small fixed-size messages (`arm/goal`): a client sends a request and
//! waits for the one response; the server answers every queued request when it polls.
//!
//! Both sides open or create the service with iceoryx2's request-response defaults, so either
//! may start first. The server polls ([`RequestServer::serve`]) from its own loop: the arm's
//! control loop runs every SYNC period anyway, and answering within it keeps the goal and the
//! motion it starts in one thread.

use std::time::{Duration, Instant};

use iceoryx2::port::client::Client;
use iceoryx2::port::server::Server;

use crate::error::TransportError;
use crate::message::Message;
use crate::node::Transport;
use crate::service::{Svc, io_err, service_name, svc_err};

fn open<Req: Message, Resp: Message>(
    transport: &Transport,
    service: &str,
) -> Result<
    iceoryx2::service::port_factory::request_response::PortFactory<Svc, Req, (), Resp, ()>,
    TransportError,
> {
    transport
        .node()
        .service_builder(&service_name(service)?)
        .request_response::<Req, Resp>()
        .open_or_create()
        .map_err(|e| svc_err(service, "open or create the request-response service")(&e))
}

/// Answers requests of type `Req` with a `Resp`.
pub struct RequestServer<Req: Message, Resp: Message> {
    service: String,
    server: Server<Svc, Req, (), Resp, ()>,
}

impl<Req: Message, Resp: Message> RequestServer<Req, Resp> {
    pub fn new(transport: &Transport, service: &str) -> Result<Self, TransportError> {
        let server = open::<Req, Resp>(transport, service)?
            .server_builder()
            .create()
            .map_err(|e| svc_err(service, "create a server")(&e))?;
        Ok(Self {
            service: service.into(),
            server,
        })
    }

    /// Answers every queued request with `answer`; returns how many were answered. Never
    /// blocks. A response that cannot be sent (the client went away) is logged and dropped:
    /// the request was still handled.
    pub fn serve(&self, mut answer: impl FnMut(&Req) -> Resp) -> Result<usize, TransportError> {
        let mut n = 0;
        while let Some(request) = self
            .server
            .receive()
            .map_err(io_err(&self.service, "receive a request"))?
        {
            let response = answer(request.payload());
            if let Err(e) = request.send_copy(response) {
                tracing::warn!(service = %self.service, "response not delivered: {e:?}");
            }
            n += 1;
        }
        Ok(n)
    }
}

/// Sends requests of type `Req` and waits for their `Resp`.
pub struct RequestClient<Req: Message, Resp: Message> {
    service: String,
    client: Client<Svc, Req, (), Resp, ()>,
}

impl<Req: Message, Resp: Message> RequestClient<Req, Resp> {
    pub fn new(transport: &Transport, service: &str) -> Result<Self, TransportError> {
        let client = open::<Req, Resp>(transport, service)?
            .client_builder()
            .create()
            .map_err(|e| svc_err(service, "create a client")(&e))?;
        Ok(Self {
            service: service.into(),
            client,
        })
    }

    /// Sends `request` and waits up to `timeout` for its response. Without a server (it has
    /// not started, or died) the request is sent again every 100 ms until one connects, so a
    /// client started first still gets its answer.
    pub fn request(&self, request: Req, timeout: Duration) -> Result<Resp, TransportError> {
        let start = Instant::now();
        loop {
            let pending = self
                .client
                .send_copy(request)
                .map_err(io_err(&self.service, "send a request"))?;
            let resend_at = Instant::now() + Duration::from_millis(100);
            loop {
                if let Some(r) = pending
                    .receive()
                    .map_err(io_err(&self.service, "receive a response"))?
                {
                    return Ok(*r.payload());
                }
                let servers = pending.number_of_server_connections();
                if start.elapsed() >= timeout {
                    return Err(TransportError::NoResponse {
                        service: self.service.clone(),
                        waited_ms: start.elapsed().as_millis() as u64,
                        servers,
                    });
                }
                // A server that connected after the send never saw this request.
                if servers == 0 && Instant::now() >= resend_at {
                    break;
                }
                std::thread::sleep(Duration::from_micros(200));
            }
        }
    }
}
