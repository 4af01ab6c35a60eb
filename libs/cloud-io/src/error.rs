//! The one error type of this crate.
//!
//! Every message starts with the source name (the path as given, or the name passed with a
//! reader) and says where in the file the problem is: the header line, the text line of
//! ascii data, or the byte offset of binary data, then what is wrong, e.g.
//! `learn0.pcd: header line 4: TYPE has 4 entries but FIELDS has 5`.

use std::io;

/// Why reading or writing a cloud or mesh failed, and where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CloudIoError {
    /// The operating system refused to open, read or write the file.
    #[error("{source_name}: cannot {action}: {source}")]
    Io {
        source_name: String,
        /// `"open"`, `"read"`, `"create"` or `"write"`.
        action: &'static str,
        #[source]
        source: io::Error,
    },

    /// The header (PCD or PLY) is malformed or inconsistent.
    #[error("{source_name}: header line {line}: {reason}")]
    Header {
        source_name: String,
        /// 1-based line number in the file.
        line: usize,
        reason: String,
    },

    /// A text line of the body (ascii PCD/PLY data, OBJ) is malformed.
    #[error("{source_name}: line {line}: {reason}")]
    Text {
        source_name: String,
        /// 1-based line number in the file.
        line: usize,
        reason: String,
    },

    /// Binary data is truncated, corrupt or disagrees with the header.
    #[error("{source_name}: {section} data at byte {offset}: {reason}")]
    Binary {
        source_name: String,
        /// The encoding being decoded, e.g. `binary_compressed`, `binary_little_endian`.
        section: &'static str,
        /// Byte offset from the start of the file.
        offset: u64,
        reason: String,
    },

    /// A cloud or mesh is internally inconsistent (checked before writing and by
    /// [`PointCloud::validate`](crate::PointCloud::validate)), or cannot be stored in the
    /// requested format.
    #[error("{source_name}: {reason}")]
    Invalid { source_name: String, reason: String },

    /// [`read_cloud`](crate::read_cloud) / [`read_mesh`](crate::read_mesh) got a file
    /// extension they do not know.
    #[error("{source_name}: unsupported file extension {extension:?} (supported: {supported})")]
    UnsupportedFormat {
        source_name: String,
        extension: String,
        supported: &'static str,
    },
}

impl CloudIoError {
    pub(crate) fn io(source_name: &str, action: &'static str, source: io::Error) -> Self {
        Self::Io {
            source_name: source_name.to_owned(),
            action,
            source,
        }
    }

    pub(crate) fn header(source_name: &str, line: usize, reason: impl Into<String>) -> Self {
        Self::Header {
            source_name: source_name.to_owned(),
            line,
            reason: reason.into(),
        }
    }

    pub(crate) fn text(source_name: &str, line: usize, reason: impl Into<String>) -> Self {
        Self::Text {
            source_name: source_name.to_owned(),
            line,
            reason: reason.into(),
        }
    }

    pub(crate) fn binary(
        source_name: &str,
        section: &'static str,
        offset: usize,
        reason: impl Into<String>,
    ) -> Self {
        Self::Binary {
            source_name: source_name.to_owned(),
            section,
            offset: offset as u64,
            reason: reason.into(),
        }
    }

    pub(crate) fn invalid(source_name: &str, reason: impl Into<String>) -> Self {
        Self::Invalid {
            source_name: source_name.to_owned(),
            reason: reason.into(),
        }
    }

    /// Re-labels an error produced without a file name (e.g. by
    /// [`PointCloud::validate`](crate::PointCloud::validate)) with the file it concerns.
    pub(crate) fn with_source_name(mut self, name: &str) -> Self {
        match &mut self {
            Self::Io { source_name, .. }
            | Self::Header { source_name, .. }
            | Self::Text { source_name, .. }
            | Self::Binary { source_name, .. }
            | Self::Invalid { source_name, .. }
            | Self::UnsupportedFormat { source_name, .. } => *source_name = name.to_owned(),
        }
        self
    }
}
