//! `config/transport.toml`: how processes find each other and how shared memory is sized.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::{Validate, Validator};

/// Largest cloud the system is built for: 4× a Kinect frame (1280×960, e.g. merged views).
pub const MAX_CLOUD_POINTS_LIMIT: u32 = 4 * 640 * 480;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransportConfig {
    /// iceoryx2 namespace prefix: processes see each other only when they share it. Tests
    /// and parallel deployments each use their own. Letters, digits, `_`, `-`, `.`.
    pub prefix: String,
    /// iceoryx2's own config file (its format, kebab-case keys), relative to this file.
    /// Absent: iceoryx2's lookup (`./config/iceoryx2.toml`, `~/.config/iceoryx2/`,
    /// `/etc/iceoryx2/`), then built-in defaults.
    pub iceoryx2_config: Option<PathBuf>,
    pub clouds: CloudTransportConfig,
}

impl Default for TransportConfig {
    fn default() -> Self {
        Self {
            prefix: "autodidact_".into(),
            iceoryx2_config: Some("iceoryx2.toml".into()),
            clouds: CloudTransportConfig::default(),
        }
    }
}

/// Quality of service of every point cloud service.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CloudTransportConfig {
    /// Capacity of one cloud sample (points). A bigger cloud is refused, never truncated.
    /// Each sample takes `max_points × 16` bytes of shared memory.
    pub max_points: u32,
    /// Subscribers one cloud service admits.
    pub max_subscribers: u32,
    /// Samples queued per subscriber before the oldest is overwritten (latest-frame
    /// delivery) or the publisher waits (lossless delivery).
    pub subscriber_buffer: u32,
    /// Samples a subscriber may hold at once (borrowed while it works on them).
    pub subscriber_max_borrowed: u32,
}

impl Default for CloudTransportConfig {
    fn default() -> Self {
        Self {
            max_points: 640 * 480,
            max_subscribers: 4,
            subscriber_buffer: 2,
            subscriber_max_borrowed: 2,
        }
    }
}

impl CloudTransportConfig {
    /// Shared memory one cloud publisher needs (bytes): iceoryx2 keeps
    /// `max_subscribers × (buffer + borrowed) + 1 loaned` samples.
    pub fn shared_memory_bytes(&self) -> u64 {
        let samples = u64::from(self.max_subscribers)
            * u64::from(self.subscriber_buffer + self.subscriber_max_borrowed)
            + 1;
        samples * u64::from(self.max_points) * 16
    }
}

/// True if `prefix` is usable as an iceoryx2 prefix (it becomes part of file names).
pub fn is_valid_prefix(prefix: &str) -> bool {
    !prefix.is_empty()
        && prefix.len() <= 64
        && prefix
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

impl Validate for TransportConfig {
    fn validate(&self, v: &mut Validator) {
        if !is_valid_prefix(&self.prefix) {
            v.problem(
                "prefix",
                &self.prefix,
                "must be 1 to 64 characters of letters, digits, '_', '-', '.'",
            );
        }
        v.section("clouds", |v| {
            let c = &self.clouds;
            v.in_range("max_points", c.max_points, 1, MAX_CLOUD_POINTS_LIMIT);
            v.in_range("max_subscribers", c.max_subscribers, 1, 32);
            v.in_range("subscriber_buffer", c.subscriber_buffer, 1, 16);
            v.in_range("subscriber_max_borrowed", c.subscriber_max_borrowed, 1, 16);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ConfigError, parse};
    use std::path::Path;

    #[test]
    fn defaults_are_valid_and_size_a_kinect_frame() {
        let c: TransportConfig = parse("", Path::new("transport.toml")).unwrap();
        assert_eq!(c, TransportConfig::default());
        assert_eq!(c.clouds.max_points, 307_200);
        // 4 × (2 + 2) + 1 = 17 samples of 4.9 MB
        assert_eq!(c.clouds.shared_memory_bytes(), 17 * 307_200 * 16);
    }

    #[test]
    fn out_of_range_values_are_all_named() {
        let err = parse::<TransportConfig>(
            "prefix = 'a/b'\n[clouds]\nmax_points = 0\nsubscriber_buffer = 99\n",
            Path::new("config/transport.toml"),
        )
        .unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("config/transport.toml: "), "{msg}");
        assert!(msg.contains("prefix = \"a/b\""), "{msg}");
        assert!(
            msg.contains("clouds.max_points = 0: must be in [1, 1228800]"),
            "{msg}"
        );
        assert!(msg.contains("clouds.subscriber_buffer = 99"), "{msg}");
        assert!(matches!(err, ConfigError::Invalid { ref problems, .. } if problems.len() == 3));
    }

    #[test]
    fn unknown_key_is_refused_with_its_path_and_line() {
        let err = parse::<TransportConfig>(
            "prefix = 'x_'\n\n[clouds]\nmax_pionts = 5\n",
            Path::new("t.toml"),
        )
        .unwrap_err();
        match err {
            ConfigError::Parse {
                line, key, reason, ..
            } => {
                assert_eq!(line, 4);
                assert_eq!(key, "clouds.max_pionts");
                assert!(reason.contains("unknown field"), "{reason}");
            }
            other => panic!("expected a parse error, got {other}"),
        }
    }

    #[test]
    fn wrong_type_names_the_key() {
        let err = parse::<TransportConfig>("[clouds]\nmax_points = 'many'\n", Path::new("t.toml"))
            .unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("clouds.max_points"), "{msg}");
        assert!(msg.contains("line 2"), "{msg}");
    }
}
