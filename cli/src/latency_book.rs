//! The latency book: per-stage, between-stage and end-to-end latencies from the stage
//! stamps messages carry (`shared_types::header`), in HDR histograms, and the spans for a
//! Chrome / Perfetto trace file.
//!
//! One frame's stamps reach the book several times (the grasp pose carries capture and
//! perception, the arm state carries all of them again): each stamp is counted once, keyed by
//! its frame (capture stamp), stage and arrival time.

use std::collections::HashSet;
use std::io::Write;
use std::path::Path;

use hdrhistogram::Histogram;
use serde::Serialize;
use shared_types::msg::Trace;
use shared_types::{StageId, StageStamp};

/// Largest latency a histogram holds (1 h, µs); larger ones are clamped to it.
const MAX_US: u64 = 3_600_000_000;
/// Spans kept for the trace file (a minute at 30 Hz of five stages, many times over).
const MAX_SPANS: usize = 500_000;

/// What a row measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RowKind {
    /// Inside one process: input arrived → output left.
    Stage(StageId),
    /// From one process's output to the next one's input (IPC and queueing).
    Transit(StageId, StageId),
    /// Frame captured → the end of a chain.
    EndToEnd(EndToEnd),
}

/// The chains measured end to end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EndToEnd {
    /// Frame captured → grasp pose published.
    GraspPose,
    /// Frame captured → the arm took the command made from it.
    ArmCommand,
}

impl RowKind {
    pub fn name(self) -> String {
        match self {
            Self::Stage(s) => s.name().to_string(),
            Self::Transit(a, b) => format!("{} → {}", a.name(), b.name()),
            Self::EndToEnd(EndToEnd::GraspPose) => "end to end: capture → grasp pose".into(),
            Self::EndToEnd(EndToEnd::ArmCommand) => "end to end: capture → arm command".into(),
        }
    }

    fn kind(self) -> &'static str {
        match self {
            Self::Stage(_) => "stage",
            Self::Transit(..) => "transit",
            Self::EndToEnd(_) => "end_to_end",
        }
    }

    /// Pipeline order: each stage, then the hop after it; end-to-end rows last.
    fn order(self) -> (u32, u32, u32) {
        match self {
            Self::Stage(s) => (s as u32, 0, 0),
            Self::Transit(a, b) => (a as u32, 1, b as u32),
            Self::EndToEnd(e) => (100, e as u32, 0),
        }
    }
}

/// One printed row.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LatencyRow {
    pub name: String,
    pub kind: &'static str,
    pub count: u64,
    pub p50_ms: f64,
    pub p90_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
    pub mean_ms: f64,
}

/// A stage's passage for the trace file.
#[derive(Debug, Clone, Copy)]
struct Span {
    stage: StageId,
    in_ns: u64,
    out_ns: u64,
    frame: u64,
}

/// Latencies collected so far.
pub struct LatencyBook {
    seen: HashSet<(u64, RowKindKey, u64)>,
    rows: Vec<(RowKind, Histogram<u64>)>,
    spans: Vec<Span>,
    /// Stamps a full stamp list could not hold (reported, so a short trace is not mistaken
    /// for a fast one).
    pub dropped_stamps: u64,
    /// Frames whose stamps reached the book.
    frames: HashSet<u64>,
}

/// `RowKind` as a hashable key of plain numbers.
type RowKindKey = (u32, u32, u32);

impl Default for LatencyBook {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyBook {
    pub fn new() -> Self {
        Self {
            seen: HashSet::new(),
            rows: Vec::new(),
            spans: Vec::new(),
            dropped_stamps: 0,
            frames: HashSet::new(),
        }
    }

    /// Frames seen (distinct capture stamps).
    pub fn frames(&self) -> usize {
        self.frames.len()
    }

    /// Samples of one row so far.
    pub fn count(&self, kind: RowKind) -> u64 {
        self.rows
            .iter()
            .find(|(k, _)| *k == kind)
            .map(|(_, h)| h.len())
            .unwrap_or(0)
    }

    fn record(&mut self, kind: RowKind, frame: u64, at_ns: u64, ns: u64) {
        if !self.seen.insert((frame, kind.order(), at_ns)) {
            return;
        }
        let us = (ns / 1000).clamp(1, MAX_US);
        let h = match self.rows.iter().position(|(k, _)| *k == kind) {
            Some(i) => &mut self.rows[i].1,
            None => {
                let h = Histogram::new_with_bounds(1, MAX_US, 3)
                    .expect("constant histogram bounds are valid");
                self.rows.push((kind, h));
                &mut self.rows.last_mut().expect("just pushed").1
            }
        };
        h.saturating_record(us);
    }

    /// Takes a message's trace. `end` names the chain the message ends (the grasp pose, the
    /// arm state of a command), `None` for intermediate messages.
    pub fn add(&mut self, trace: &Trace, end: Option<EndToEnd>) {
        let frame = trace.capture_stamp_ns;
        self.dropped_stamps += u64::from(trace.stamps.dropped());
        // Stamps without a time (a state sent before any goal) say nothing.
        let stamps: Vec<(StageId, &StageStamp)> = trace
            .stamps
            .as_slice()
            .iter()
            .filter(|s| s.in_ns > 0 && s.out_ns >= s.in_ns)
            .filter_map(|s| s.stage_id().map(|id| (id, s)))
            .collect();
        if frame == 0 || !stamps.iter().any(|(id, _)| *id == StageId::Capture) {
            // Not from a camera frame (a homing goal): only the stages themselves count.
            for (id, s) in &stamps {
                self.record(RowKind::Stage(*id), s.in_ns, s.in_ns, s.duration_ns());
            }
            return;
        }
        self.frames.insert(frame);
        for (id, s) in &stamps {
            let before = self.seen.len();
            self.record(RowKind::Stage(*id), frame, s.in_ns, s.duration_ns());
            if self.seen.len() > before && self.spans.len() < MAX_SPANS {
                self.spans.push(Span {
                    stage: *id,
                    in_ns: s.in_ns,
                    out_ns: s.out_ns,
                    frame: trace.source_sequence,
                });
            }
        }
        for pair in stamps.windows(2) {
            let ((a, sa), (b, sb)) = (pair[0], pair[1]);
            self.record(
                RowKind::Transit(a, b),
                frame,
                sb.in_ns,
                sb.in_ns.saturating_sub(sa.out_ns),
            );
        }
        let first_in = stamps[0].1.in_ns;
        match end {
            Some(EndToEnd::GraspPose) => {
                if let Some((_, g)) = stamps.iter().find(|(id, _)| *id == StageId::Grasp) {
                    let e = RowKind::EndToEnd(EndToEnd::GraspPose);
                    self.record(e, frame, g.out_ns, g.out_ns.saturating_sub(first_in));
                }
            }
            Some(EndToEnd::ArmCommand) => {
                if let Some((_, a)) = stamps.iter().find(|(id, _)| *id == StageId::Arm) {
                    let e = RowKind::EndToEnd(EndToEnd::ArmCommand);
                    self.record(e, frame, a.in_ns, a.in_ns.saturating_sub(first_in));
                }
            }
            None => {}
        }
    }

    /// The rows in pipeline order.
    pub fn rows(&self) -> Vec<LatencyRow> {
        let mut rows: Vec<&(RowKind, Histogram<u64>)> = self.rows.iter().collect();
        rows.sort_by_key(|(k, _)| k.order());
        let ms = |us: u64| us as f64 / 1000.0;
        rows.into_iter()
            .map(|(k, h)| LatencyRow {
                name: k.name(),
                kind: k.kind(),
                count: h.len(),
                p50_ms: ms(h.value_at_quantile(0.50)),
                p90_ms: ms(h.value_at_quantile(0.90)),
                p99_ms: ms(h.value_at_quantile(0.99)),
                max_ms: ms(h.max()),
                mean_ms: h.mean() / 1000.0,
            })
            .collect()
    }

    /// Writes the spans as a Chrome trace (JSON object format; chrome://tracing and
    /// ui.perfetto.dev open it): one lane per process, one slice per stage passage, its
    /// frame in the slice's arguments. Times in µs from the first span.
    pub fn write_trace(&self, path: &Path) -> Result<usize, String> {
        let origin = self.spans.iter().map(|s| s.in_ns).min().unwrap_or(0);
        let fail = |e: std::io::Error| format!("{}: cannot write the trace: {e}", path.display());
        let file = std::fs::File::create(path).map_err(fail)?;
        let mut w = std::io::BufWriter::new(file);
        write!(w, "{{\"displayTimeUnit\":\"ms\",\"traceEvents\":[").map_err(fail)?;
        let mut first = true;
        let mut sep = |w: &mut std::io::BufWriter<std::fs::File>| {
            let s = if first { "" } else { "," };
            first = false;
            writeln!(w, "{s}")
        };
        for stage in StageId::ALL {
            if self.spans.iter().any(|s| s.stage == stage) {
                sep(&mut w).map_err(fail)?;
                write!(
                    w,
                    "{{\"name\":\"thread_name\",\"ph\":\"M\",\"pid\":1,\"tid\":{},\"args\":{{\"name\":\"{}\"}}}}",
                    stage as u32,
                    stage.name()
                )
                .map_err(fail)?;
            }
        }
        for s in &self.spans {
            sep(&mut w).map_err(fail)?;
            write!(
                w,
                "{{\"name\":\"{}\",\"cat\":\"stage\",\"ph\":\"X\",\"pid\":1,\"tid\":{},\"ts\":{:.3},\"dur\":{:.3},\"args\":{{\"frame\":{}}}}}",
                s.stage.name(),
                s.stage as u32,
                (s.in_ns - origin) as f64 / 1000.0,
                (s.out_ns - s.in_ns) as f64 / 1000.0,
                s.frame
            )
            .map_err(fail)?;
        }
        write!(w, "\n]}}\n").map_err(fail)?;
        w.flush().map_err(fail)?;
        Ok(self.spans.len())
    }
}

/// The table people read.
pub fn print_rows(rows: &[LatencyRow]) {
    println!(
        "{:<36} {:>7} {:>9} {:>9} {:>9} {:>9}",
        "stage (ms)", "n", "p50", "p90", "p99", "max"
    );
    for r in rows {
        println!(
            "{:<36} {:>7} {:>9.3} {:>9.3} {:>9.3} {:>9.3}",
            r.name, r.count, r.p50_ms, r.p90_ms, r.p99_ms, r.max_ms
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame captured at `t0` ms through capture, perception, grasp (+ supervisor, arm).
    fn trace(t0: u64, through_arm: bool) -> Trace {
        let ms = |m: u64| (t0 + m) * 1_000_000;
        let mut t = Trace {
            capture_stamp_ns: ms(0),
            source_sequence: t0,
            ..Default::default()
        };
        t.stamps.record(StageId::Capture, ms(0), ms(2)).unwrap();
        t.stamps.record(StageId::Perception, ms(3), ms(13)).unwrap();
        t.stamps.record(StageId::Grasp, ms(14), ms(16)).unwrap();
        if through_arm {
            t.stamps
                .record(StageId::Supervisor, ms(20), ms(21))
                .unwrap();
            t.stamps.record(StageId::Arm, ms(22), ms(30)).unwrap();
        }
        t
    }

    fn row<'a>(rows: &'a [LatencyRow], name: &str) -> &'a LatencyRow {
        rows.iter()
            .find(|r| r.name == name)
            .unwrap_or_else(|| panic!("{name}: {rows:?}"))
    }

    #[test]
    fn stages_hops_and_chains_are_measured_once_per_frame() {
        let mut book = LatencyBook::new();
        for k in 0..10 {
            let t = trace(1000 + 33 * k, false);
            book.add(&t, Some(EndToEnd::GraspPose));
            // The same frame again (perception/objects, a second arm state): no new samples.
            book.add(&t, None);
        }
        let arm = trace(1000, true);
        book.add(&arm, Some(EndToEnd::ArmCommand));
        book.add(&arm, Some(EndToEnd::ArmCommand));
        let rows = book.rows();
        assert_eq!(book.frames(), 10);
        assert_eq!(row(&rows, "perception").count, 10);
        assert!((row(&rows, "perception").p50_ms - 10.0).abs() < 0.02);
        assert!((row(&rows, "capture → perception").p99_ms - 1.0).abs() < 0.01);
        assert!((row(&rows, "end to end: capture → grasp pose").max_ms - 16.0).abs() < 0.02);
        let e2e = row(&rows, "end to end: capture → arm command");
        assert_eq!(e2e.count, 1);
        assert!((e2e.p50_ms - 22.0).abs() < 0.03);
        assert_eq!(row(&rows, "arm").count, 1);
        assert_eq!(row(&rows, "grasp → supervisor").count, 1);
        // Pipeline order: capture first, the chains last.
        assert_eq!(rows[0].name, "capture");
        assert_eq!(
            rows.last().unwrap().name,
            "end to end: capture → arm command"
        );
    }

    #[test]
    fn stamps_without_times_or_frames_are_not_chains() {
        let mut book = LatencyBook::new();
        let mut idle = Trace::default();
        // An arm state before any goal: the arm stamp's input time is 0.
        idle.stamps.record(StageId::Arm, 0, 5_000_000).unwrap();
        book.add(&idle, Some(EndToEnd::ArmCommand));
        assert!(book.rows().is_empty());
        // A homing goal: an arm stamp, no camera frame.
        let mut home = Trace::default();
        home.stamps
            .record(StageId::Arm, 1_000_000, 3_000_000)
            .unwrap();
        book.add(&home, Some(EndToEnd::ArmCommand));
        let rows = book.rows();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].name, "arm");
        assert_eq!(book.frames(), 0);
    }

    #[test]
    fn the_trace_file_is_chrome_json_with_a_lane_per_process() {
        let mut book = LatencyBook::new();
        book.add(&trace(5000, true), Some(EndToEnd::ArmCommand));
        let path = std::env::temp_dir().join(format!("latency-{}.json", std::process::id()));
        assert_eq!(book.write_trace(&path).unwrap(), 5);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        std::fs::remove_file(&path).ok();
        let events = v["traceEvents"].as_array().unwrap();
        let lanes = events.iter().filter(|e| e["ph"] == "M").count();
        assert_eq!(lanes, 5);
        let perception = events
            .iter()
            .find(|e| e["ph"] == "X" && e["name"] == "perception")
            .unwrap();
        assert_eq!(perception["ts"].as_f64().unwrap(), 3000.0);
        assert_eq!(perception["dur"].as_f64().unwrap(), 10000.0);
    }
}
