//! The iceoryx2 layer every Autodidact service uses.
//!
//! * [`Transport`]: the process's node, under a configurable prefix (tests and deployments
//!   are isolated from each other), created with the settings of `config/iceoryx2.toml`,
//!   cleaning up after crashed processes at start.
//! * [`CloudPublisher`] / [`CloudSubscriber`]: point clouds in shared memory. The publisher
//!   loans a sample, the producer fills it in place, `send` stamps and notifies; the
//!   subscriber sleeps on a WaitSet (no polling) and drains its listener.
//! * [`MessagePublisher`] / [`MessageSubscriber`]: the small fixed-size messages (grasp,
//!   arm, supervisor), copied in and out, with the same waiting.
//!
//! Services are always opened through this crate, so every process asks for the same QoS
//! (iceoryx2 fixes it at creation and refuses stricter openers).
//!
//! ```no_run
//! use std::time::Duration;
//! use shared_types::{config::TransportConfig, CloudHeader, PointXYZRGB, StageId};
//! use transport::{CloudPublisher, CloudPublisherOptions, CloudSubscriber, Delivery, Recv, Transport};
//!
//! let t = Transport::open("capture", &TransportConfig::default())?;
//! let mut publisher = CloudPublisher::<CloudHeader>::new(&t, "camera/points", CloudPublisherOptions {
//!     delivery: Delivery::Latest, stage: StageId::Capture, max_points: None })?;
//! let mut loan = publisher.loan(640 * 480)?;
//! *loan.header_mut() = CloudHeader { width: 640, height: 480, ..Default::default() };
//! publisher.send(loan.write_from_fn(|i| PointXYZRGB::new(i as f32, 0.0, 1.0, 0)))?;
//!
//! let sub = CloudSubscriber::<CloudHeader>::new(&t, "camera/points", Duration::from_secs(1))?;
//! if let Recv::Data(cloud) = sub.recv_timeout(Duration::from_millis(100))? {
//!     assert_eq!(cloud.points().len(), 640 * 480);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod broadcast;
pub mod cloud;
pub mod error;
pub mod health;
pub mod labels;
pub mod logging;
pub mod message;
pub mod node;
pub mod request;
mod service;
pub mod service_main;
pub mod wakeup;

pub use broadcast::BroadcastPort;
pub use cloud::{
    CloudLoan, CloudPublisher, CloudPublisherOptions, CloudReady, CloudSample, CloudSubscriber,
    CloudUserHeader, Delivery, SendReport,
};
pub use error::TransportError;
pub use health::Health;
pub use labels::{LabelPublisher, LabelSample, LabelSubscriber};
pub use message::{Message, MessagePublisher, MessageSubscriber, Received};
pub use node::{
    CleanupReport, NodeInfo, NodeLiveness, ServiceEntry, Transport, default_config_dir,
    iceoryx2_config, list_nodes, list_services, load_config, remove_prefix_leftovers,
};
pub use request::{RequestClient, RequestServer};
pub use wakeup::Recv;
