//! Log setup shared by every binary: `tracing` to stderr, filtered by `RUST_LOG` (default
//! `info`). iceoryx2's own logs arrive as tracing events too.
//!
//! Under systemd (`JOURNAL_STREAM` set, stderr connected to the journal) each line starts
//! with its syslog priority (`<3>` error … `<7>` debug), so `journalctl -p warning` filters
//! by level, and without time or colour (the journal stamps each line itself).
//! Error and warning events are also counted and the last one kept for the health message
//! ([`crate::health`]): `autodidact status` shows a process's last error without a log.
//! Warnings count because the services log a failed frame as a warning and go on.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use shared_types::clock::monotonic_ns;
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::EnvFilter;
use tracing_subscriber::fmt::format::{DefaultFields, Format, Full, Writer};
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::util::SubscriberInitExt;

static ERRORS: AtomicU64 = AtomicU64::new(0);
static LAST_ERROR: Mutex<Option<(String, u64)>> = Mutex::new(None);

/// Errors logged so far by this process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ErrorsLogged {
    pub count: u64,
    /// The last error's text and when (monotonic ns).
    pub last: Option<(String, u64)>,
}

/// What [`init_logging`]'s error counter has seen.
pub fn errors_logged() -> ErrorsLogged {
    ErrorsLogged {
        count: ERRORS.load(Ordering::Relaxed),
        last: LAST_ERROR.lock().map(|g| g.clone()).unwrap_or(None),
    }
}

/// Keeps the text of every ERROR and WARN event (its message and fields).
struct LastError;

impl<S: Subscriber> Layer<S> for LastError {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let level = *event.metadata().level();
        if level > Level::WARN {
            return;
        }
        let mut text = TextVisitor(if level == Level::WARN {
            "warning: ".into()
        } else {
            String::new()
        });
        event.record(&mut text);
        ERRORS.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut last) = LAST_ERROR.lock() {
            *last = Some((text.0, monotonic_ns()));
        }
    }
}

struct TextVisitor(String);

impl tracing::field::Visit for TextVisitor {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        use std::fmt::Write;
        if !self.0.is_empty() && !self.0.ends_with(' ') {
            self.0.push(' ');
        }
        if field.name() == "message" {
            let _ = write!(self.0, "{value:?}");
        } else {
            let _ = write!(self.0, "{}={value:?}", field.name());
        }
    }

    fn record_str(&mut self, field: &tracing::field::Field, value: &str) {
        if field.name() == "message" {
            if !self.0.is_empty() && !self.0.ends_with(' ') {
                self.0.push(' ');
            }
            self.0.push_str(value);
        } else {
            self.record_debug(field, &value);
        }
    }
}

/// The default line with the syslog priority in front, for the journal.
struct JournalLine(Format<Full, ()>);

impl<S, N> FormatEvent<S, N> for JournalLine
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> std::fmt::Result {
        write!(writer, "<{}>", syslog_priority(*event.metadata().level()))?;
        self.0.format_event(ctx, writer, event)
    }
}

/// sd-daemon(3) priorities.
pub fn syslog_priority(level: Level) -> u8 {
    match level {
        Level::ERROR => 3,
        Level::WARN => 4,
        Level::INFO => 6,
        Level::DEBUG | Level::TRACE => 7,
    }
}

/// Installs the subscriber once; later calls are no-ops.
pub fn init_logging() {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let journal = std::env::var_os("JOURNAL_STREAM").is_some();
    let registry = tracing_subscriber::registry().with(filter).with(LastError);
    let _ = if journal {
        let line = JournalLine(Format::default().without_time().with_target(false));
        registry
            .with(
                tracing_subscriber::fmt::layer()
                    .with_writer(std::io::stderr)
                    .with_ansi(false)
                    .fmt_fields(DefaultFields::new())
                    .event_format(line),
            )
            .try_init()
    } else {
        registry
            .with(
                tracing_subscriber::fmt::layer()
                    .with_writer(std::io::stderr)
                    .with_target(false),
            )
            .try_init()
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_events_are_counted_and_kept() {
        let subscriber = tracing_subscriber::registry().with(LastError);
        tracing::subscriber::with_default(subscriber, || {
            let before = errors_logged().count;
            tracing::info!("not a problem");
            tracing::warn!(sequence = 7, "no table plane");
            assert_eq!(
                errors_logged().last.unwrap().0,
                "warning: no table plane sequence=7"
            );
            tracing::error!(service = "camera/points", "receive failed");
            let after = errors_logged();
            assert_eq!(after.count, before + 2);
            let (text, _) = after.last.unwrap();
            assert_eq!(text, "receive failed service=\"camera/points\"");
        });
    }

    #[test]
    fn journal_priorities_follow_sd_daemon() {
        assert_eq!(syslog_priority(Level::ERROR), 3);
        assert_eq!(syslog_priority(Level::WARN), 4);
        assert_eq!(syslog_priority(Level::INFO), 6);
        assert_eq!(syslog_priority(Level::DEBUG), 7);
    }
}
