//! The process's iceoryx2 node: prefix, config file, dead-node cleanup, listing.

use std::path::{Path, PathBuf};
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as StaticPattern;
use shared_types::config::TransportConfig;
use tracing::{info, warn};

use crate::error::TransportError;

/// Longest wait for another cleaner (thread or process) of the same dead node.
const CLEANUP_TIMEOUT: Duration = Duration::from_secs(2);

/// What cleaning up after crashed processes found.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct CleanupReport {
    /// Nodes whose process is gone without having removed its resources.
    pub dead_found: usize,
    /// Of those, nodes whose resources were removed now.
    pub cleaned: usize,
    /// Dead nodes whose resources could not be removed (another process is cleaning them, or
    /// permissions).
    pub failed: usize,
}

/// A node as seen by [`Transport::list_nodes`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    pub name: String,
    pub pid: Option<u32>,
    pub executable: String,
    pub state: NodeLiveness,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeLiveness {
    Alive,
    /// The process died without cleaning up.
    Dead,
    /// This process may not inspect it (another user's node).
    Inaccessible,
    /// Resources are inconsistent (a crash during creation).
    Undefined,
}

/// A service as seen by [`Transport::list_services`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceEntry {
    pub name: String,
    /// `publish_subscribe`, `event`, `request_response` or `blackboard`.
    pub pattern: String,
    /// Payload and user header type names of a publish-subscribe service.
    pub payload_type: Option<String>,
    pub user_header_type: Option<String>,
    /// Names of the nodes attached to it.
    pub nodes: Vec<String>,
}

/// One process's connection to the system: an iceoryx2 node under the configured prefix.
///
/// Creating it removes what crashed processes of the same prefix left behind, so a service
/// restarted by systemd after a SIGKILL does not find its own stale ports.
pub struct Transport {
    node: Node<ipc::Service>,
    config: TransportConfig,
    startup_cleanup: CleanupReport,
}

impl std::fmt::Debug for Transport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Transport")
            .field("node", &self.node_name())
            .field("prefix", &self.config.prefix)
            .finish()
    }
}

/// Builds the iceoryx2 config: the configured file (or iceoryx2's lookup), with our prefix.
pub fn iceoryx2_config(config: &TransportConfig) -> Result<Config, TransportError> {
    let mut cfg = match &config.iceoryx2_config {
        Some(file) => load_iceoryx2_file(file)?,
        None => Config::global_config().clone(),
    };
    cfg.global.prefix =
        config
            .prefix
            .as_str()
            .try_into()
            .map_err(|e| TransportError::InvalidName {
                what: "prefix",
                name: config.prefix.clone(),
                reason: format!("{e:?}"),
            })?;
    Ok(cfg)
}

fn load_iceoryx2_file(file: &Path) -> Result<Config, TransportError> {
    let err = |reason: String| TransportError::Iceoryx2Config {
        file: file.to_path_buf(),
        reason,
    };
    if !file.is_file() {
        return Err(err("no such file".into()));
    }
    let path = file
        .to_str()
        .ok_or_else(|| err("path is not UTF-8".into()))?;
    let file_path: iceoryx2::prelude::FilePath =
        path.try_into().map_err(|e| err(format!("{e:?}")))?;
    // iceoryx2 reports only an error kind; a malformed file is named by path, kind and the
    // hint to check its kebab-case keys.
    Config::from_file(&file_path).map_err(|e| {
        err(format!(
            "{e:?} (keys are kebab-case, see config/iceoryx2.toml)"
        ))
    })
}

impl Transport {
    /// Creates the node `node_name` under `config.prefix` and cleans up dead nodes.
    pub fn open(node_name: &str, config: &TransportConfig) -> Result<Self, TransportError> {
        Self::open_with(node_name, config, true)
    }

    /// Creates the node without cleaning up after dead ones: for tools that report on the
    /// system (`autodidact status` shows a crashed process as dead, which it could not once
    /// its node was removed).
    pub fn open_observer(
        node_name: &str,
        config: &TransportConfig,
    ) -> Result<Self, TransportError> {
        Self::open_with(node_name, config, false)
    }

    fn open_with(
        node_name: &str,
        config: &TransportConfig,
        cleanup: bool,
    ) -> Result<Self, TransportError> {
        let iox = iceoryx2_config(config)?;
        let name: NodeName = node_name
            .try_into()
            .map_err(|e| TransportError::InvalidName {
                what: "node name",
                name: node_name.into(),
                reason: format!("{e:?}"),
            })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&iox)
            // Termination requests (SIGINT/SIGTERM) end WaitSet waits with a result instead of
            // killing the process mid-send, so services shut down cleanly under systemd.
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|e| TransportError::Node {
                node: node_name.into(),
                reason: e.to_string(),
            })?;
        let mut transport = Self {
            node,
            config: config.clone(),
            startup_cleanup: CleanupReport::default(),
        };
        if !cleanup {
            return Ok(transport);
        }
        transport.startup_cleanup = transport.cleanup_dead_nodes();
        let c = transport.startup_cleanup;
        if c.dead_found > 0 {
            info!(
                node = node_name,
                prefix = %config.prefix,
                dead = c.dead_found,
                cleaned = c.cleaned,
                failed = c.failed,
                "removed resources of crashed processes"
            );
        }
        Ok(transport)
    }

    /// Loads `transport.toml` (validated, `iceoryx2_config` resolved relative to it), then
    /// [`Self::open`]s.
    pub fn from_file(
        node_name: &str,
        file: &Path,
        prefix_override: Option<&str>,
    ) -> Result<Self, Box<dyn std::error::Error + Send + Sync>> {
        let config = load_config(file, prefix_override)?;
        Ok(Self::open(node_name, &config)?)
    }

    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    pub fn config(&self) -> &TransportConfig {
        &self.config
    }

    pub fn node_name(&self) -> String {
        self.node.name().as_str().to_string()
    }

    /// Sleeps for `duration` unless a termination request (SIGINT/SIGTERM) arrives first.
    /// Returns `false` when the process should stop.
    pub fn sleep(&self, duration: Duration) -> bool {
        self.node.wait(duration).is_ok()
    }

    /// What the cleanup at creation found.
    pub fn startup_cleanup(&self) -> CleanupReport {
        self.startup_cleanup
    }

    /// Removes the resources of nodes whose process died (SIGKILL, crash, power loss of a
    /// container) under this prefix.
    pub fn cleanup_dead_nodes(&self) -> CleanupReport {
        let mut report = CleanupReport::default();
        let listed = Node::<ipc::Service>::list(self.node.config(), |state| {
            if let NodeState::Dead(view) = state {
                report.dead_found += 1;
                let name = view
                    .details()
                    .as_ref()
                    .map(|d| d.name().as_str().to_string())
                    .unwrap_or_default();
                // Blocking, with a bound: iceoryx2 lets one thread per process clean at a
                // time, and another process may be cleaning the same node right now.
                match view.blocking_remove_stale_resources(CLEANUP_TIMEOUT) {
                    Ok(()) => report.cleaned += 1,
                    Err(e) => {
                        report.failed += 1;
                        warn!(node = %name, error = ?e, "could not remove a dead node's resources");
                    }
                }
            }
            CallbackProgression::Continue
        });
        if let Err(e) = listed {
            warn!(error = ?e, "could not list nodes for dead-node cleanup");
        }
        report
    }

    /// Every node under this prefix.
    pub fn list_nodes(&self) -> Result<Vec<NodeInfo>, TransportError> {
        list_nodes(self.node.config())
    }

    /// Every service under this prefix.
    pub fn list_services(&self) -> Result<Vec<ServiceEntry>, TransportError> {
        list_services(self.node.config())
    }
}

/// Loads `transport.toml`, resolving its `iceoryx2_config` relative to the file.
pub fn load_config(
    file: &Path,
    prefix_override: Option<&str>,
) -> Result<TransportConfig, shared_types::config::ConfigError> {
    let mut config: TransportConfig = shared_types::config::load(file)?;
    if let Some(p) = &config.iceoryx2_config {
        config.iceoryx2_config = Some(shared_types::config::resolve_relative(file, p));
    }
    if let Some(prefix) = prefix_override {
        config.prefix = prefix.to_string();
        let mut v = shared_types::config::Validator::default();
        shared_types::config::Validate::validate(&config, &mut v);
        v.finish(Path::new("--prefix"))?;
    }
    Ok(config)
}

/// Lists nodes without creating one (for inspection tools).
pub fn list_nodes(iox: &Config) -> Result<Vec<NodeInfo>, TransportError> {
    let mut nodes = Vec::new();
    Node::<ipc::Service>::list(iox, |state| {
        let (liveness, details) = match &state {
            NodeState::Alive(v) => (NodeLiveness::Alive, v.details().clone()),
            NodeState::Dead(v) => (NodeLiveness::Dead, v.details().clone()),
            NodeState::Inaccessible(_) => (NodeLiveness::Inaccessible, None),
            NodeState::Undefined(_) => (NodeLiveness::Undefined, None),
        };
        let pid = match &state {
            NodeState::Alive(v) => v.id().pid::<ipc::Service>().ok().map(|p| p.value() as u32),
            NodeState::Dead(v) => v.id().pid::<ipc::Service>().ok().map(|p| p.value() as u32),
            _ => None,
        };
        nodes.push(NodeInfo {
            name: details
                .as_ref()
                .map(|d| d.name().as_str().to_string())
                .unwrap_or_default(),
            executable: details
                .as_ref()
                .map(|d| d.executable().to_string())
                .unwrap_or_default(),
            pid,
            state: liveness,
        });
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Io {
        service: "(nodes)".into(),
        op: "list nodes",
        reason: e.to_string(),
    })?;
    nodes.sort_by(|a, b| a.name.cmp(&b.name).then(a.pid.cmp(&b.pid)));
    Ok(nodes)
}

/// Lists services without creating a node.
pub fn list_services(iox: &Config) -> Result<Vec<ServiceEntry>, TransportError> {
    let mut services = Vec::new();
    ipc::Service::list(iox, |details| {
        let s = &details.static_details;
        let (pattern, payload, user_header) = match s.messaging_pattern() {
            StaticPattern::PublishSubscribe(_) => {
                let t = s.publish_subscribe().message_type_details();
                (
                    "publish_subscribe",
                    Some(t.payload.type_name().to_string()),
                    Some(t.user_header.type_name().to_string()),
                )
            }
            StaticPattern::Event(_) => ("event", None, None),
            StaticPattern::RequestResponse(_) => ("request_response", None, None),
            _ => ("other", None, None),
        };
        let nodes = details
            .dynamic_details
            .as_ref()
            .map(|d| {
                d.nodes
                    .iter()
                    .filter_map(|n| match n {
                        NodeState::Alive(v) => v.details().as_ref().map(|d| d.name().to_string()),
                        NodeState::Dead(v) => {
                            v.details().as_ref().map(|d| format!("{} (dead)", d.name()))
                        }
                        _ => None,
                    })
                    .collect()
            })
            .unwrap_or_default();
        services.push(ServiceEntry {
            name: s.name().to_string(),
            pattern: pattern.into(),
            payload_type: payload,
            user_header_type: user_header,
            nodes,
        });
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Io {
        service: "(services)".into(),
        op: "list services",
        reason: e.to_string(),
    })?;
    services.sort_by(|a, b| a.name.cmp(&b.name).then(a.pattern.cmp(&b.pattern)));
    Ok(services)
}

/// Finds `config/transport.toml` for a binary: `$AUTODIDACT_CONFIG_DIR`, then `./config`,
/// then `/etc/autodidact`.
pub fn default_config_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("AUTODIDACT_CONFIG_DIR") {
        return PathBuf::from(dir);
    }
    let local = PathBuf::from("config");
    if local.join("transport.toml").is_file() {
        return local;
    }
    PathBuf::from("/etc/autodidact")
}

/// Removes the small management files iceoryx2 keeps per prefix in `/dev/shm` even after a
/// clean exit (16 bytes each). Call it only once every node of `prefix` is gone: tools and
/// tests that make a prefix per run use it so runs do not accumulate them.
pub fn remove_prefix_leftovers(prefix: &str) {
    if prefix.is_empty() {
        return; // never everything
    }
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}
