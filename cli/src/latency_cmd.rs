//! `autodidact latency`: listens to the live system's `perception/objects`, `grasp/pose`
//! and `arm/state` and reports each stage, each hop between stages and the chains end to end
//! (capture → grasp pose, capture → arm command) as p50 / p90 / p99 / max, optionally with a
//! Chrome / Perfetto trace of every stage passage. `--sim` is the benchmark mode: it starts
//! the simulated system itself (`autodidact run` under a prefix of its own) for N frames.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;
use shared_types::msg::arm::ArmState;
use shared_types::msg::grasp::GraspResult;
use shared_types::msg::tracked::ObjectList;
use shared_types::services::{ARM_STATE, GRASP_POSE, PERCEPTION_OBJECTS};
use transport::{Message, MessageSubscriber, Transport};

use crate::latency_book::{EndToEnd, LatencyBook, LatencyRow, RowKind};

/// What to listen for.
#[derive(Debug, Clone)]
pub struct LatencyOptions {
    /// Stop after this long.
    pub duration: Option<Duration>,
    /// Stop after this many frames reached the grasp pose (and, with `want_arm`, one arm
    /// command was seen).
    pub frames: Option<usize>,
    pub want_arm: bool,
    pub trace: Option<PathBuf>,
}

/// The report.
#[derive(Debug, Clone, Serialize)]
pub struct LatencyReport {
    pub seconds: f64,
    pub frames: usize,
    pub grasp_poses: u64,
    pub arm_commands: u64,
    /// Stamps lost to full stamp lists.
    pub dropped_stamps: u64,
    /// Services that never appeared.
    pub missing_services: Vec<&'static str>,
    pub rows: Vec<LatencyRow>,
    pub trace_file: Option<String>,
    pub trace_spans: Option<usize>,
}

/// A subscriber opened once its service exists.
struct Lazy<T: Message> {
    service: &'static str,
    sub: Option<MessageSubscriber<T>>,
}

impl<T: Message> Lazy<T> {
    fn new(service: &'static str) -> Self {
        Self { service, sub: None }
    }

    fn drain(&mut self, t: &Transport, mut f: impl FnMut(&T)) -> Result<(), String> {
        if self.sub.is_none() {
            self.sub = MessageSubscriber::new(t, self.service, Duration::ZERO).ok();
        }
        if let Some(s) = &self.sub {
            while let Some(m) = s.try_recv().map_err(|e| format!("{}: {e}", self.service))? {
                f(&m.message);
            }
        }
        Ok(())
    }
}

/// Listens until the duration, the frame count or Ctrl-C (or `stop`).
pub fn collect(
    t: &Transport,
    opts: &LatencyOptions,
    stop: Option<&AtomicBool>,
) -> Result<LatencyReport, String> {
    let mut book = LatencyBook::new();
    let mut objects = Lazy::<ObjectList>::new(PERCEPTION_OBJECTS);
    let mut grasps = Lazy::<GraspResult>::new(GRASP_POSE);
    let mut arm = Lazy::<ArmState>::new(ARM_STATE);
    let start = Instant::now();
    loop {
        objects.drain(t, |m| book.add(&m.trace, None))?;
        grasps.drain(t, |m| book.add(&m.trace, Some(EndToEnd::GraspPose)))?;
        arm.drain(t, |m| book.add(&m.trace, Some(EndToEnd::ArmCommand)))?;
        let poses = book.count(RowKind::EndToEnd(EndToEnd::GraspPose)) as usize;
        let commands = book.count(RowKind::EndToEnd(EndToEnd::ArmCommand));
        let enough = opts
            .frames
            .is_some_and(|n| poses >= n && (!opts.want_arm || commands > 0));
        if enough
            || opts.duration.is_some_and(|d| start.elapsed() >= d)
            || stop.is_some_and(|s| s.load(Ordering::Relaxed))
            || !t.sleep(Duration::from_millis(5))
        {
            break;
        }
    }
    let (trace_file, trace_spans) = match &opts.trace {
        Some(p) => (Some(p.display().to_string()), Some(book.write_trace(p)?)),
        None => (None, None),
    };
    let missing_services = [
        (PERCEPTION_OBJECTS, objects.sub.is_none()),
        (GRASP_POSE, grasps.sub.is_none()),
        (ARM_STATE, arm.sub.is_none()),
    ]
    .into_iter()
    .filter(|(_, m)| *m)
    .map(|(s, _)| s)
    .collect();
    Ok(LatencyReport {
        seconds: start.elapsed().as_secs_f64(),
        frames: book.frames(),
        grasp_poses: book.count(RowKind::EndToEnd(EndToEnd::GraspPose)),
        arm_commands: book.count(RowKind::EndToEnd(EndToEnd::ArmCommand)),
        dropped_stamps: book.dropped_stamps,
        missing_services,
        rows: book.rows(),
        trace_file,
        trace_spans,
    })
}

/// The benchmark mode: the simulated system (run file `run_file`) under `prefix` (default:
/// one of its own, so a running system is not disturbed), measured until `opts` is
/// satisfied, then stopped.
pub fn collect_simulated(
    run_file: PathBuf,
    scene: Option<PathBuf>,
    prefix: Option<String>,
    opts: &LatencyOptions,
) -> Result<LatencyReport, String> {
    let prefix = prefix.unwrap_or_else(|| format!("latency_{}_", std::process::id()));
    let stop = Arc::new(AtomicBool::new(false));
    let run_stop = stop.clone();
    let run_prefix = prefix.clone();
    let transport_file = crate::run_config::RunConfig::load(&run_file)
        .map(|c| crate::run_config::RunConfig::base_dir(&run_file).join(&c.transport))
        .map_err(|e| e.to_string())?;
    // The run thread says when the system ended by itself (a process out of restarts), so
    // the measurement does not wait for frames that will never come.
    let ended = Arc::new(AtomicBool::new(false));
    let run_ended = ended.clone();
    let system = std::thread::Builder::new()
        .name("latency-run".into())
        .spawn(move || {
            let r = crate::run_system::run_system(&crate::run_system::RunOptions {
                config: run_file,
                prefix: Some(run_prefix),
                duration: None,
                json: false,
                scene,
                models: Some(0),
                quiet: true,
                stop: Some(run_stop),
            });
            run_ended.store(true, Ordering::Relaxed);
            r
        })
        .map_err(|e| format!("cannot start the run thread: {e}"))?;
    let cfg = transport::load_config(&transport_file, Some(&prefix)).map_err(|e| e.to_string())?;
    let report = Transport::open_observer("latency", &cfg)
        .map_err(|e| e.to_string())
        .and_then(|t| collect(&t, opts, Some(&ended)));
    stop.store(true, Ordering::Relaxed);
    let summary = system
        .join()
        .map_err(|_| "the run thread panicked".to_string())??;
    if !matches!(summary.stopped_by.as_str(), "stopped" | "interrupted") {
        return Err(format!(
            "the simulated system stopped early ({}); see its logs",
            summary.stopped_by
        ));
    }
    report
}
