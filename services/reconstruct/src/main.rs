//! `autodidact-reconstruct`: `reconstruct/request` in (a complete session folder), the model
//! folder out ([`reconstruct::session_job`]), `reconstruct/status` about the job. Requests are
//! answered at once; a worker thread does the work, so the process keeps answering (and
//! refusing what it cannot queue) while a model is being built.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Parser;
use crossbeam::channel::{self, TryRecvError, TrySendError};
use reconstruct::service_config::ReconstructConfig;
use reconstruct::session_job::{JobConfig, JobError, Outcome, reconstruct_session};
use shared_types::clock::monotonic_ns;
use shared_types::msg::FixedText;
use shared_types::msg::reconstruct::{
    ReconstructPhase, ReconstructReply, ReconstructRequest, ReconstructStatus,
};
use shared_types::services::{RECONSTRUCT_REQUEST, RECONSTRUCT_STATUS};
use shared_types::session::MANIFEST_FILE;
use tracing::{error, info, warn};
use transport::service_main::MainError;
use transport::{Health, MessagePublisher, RequestServer, Transport};

/// Builds object models from complete session folders (thesis 1.2.5–1.2.6).
#[derive(Debug, Parser)]
#[command(name = "autodidact-reconstruct", version)]
struct Args {
    /// Reconstruction config (default: CONFIG_DIR/reconstruct.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Transport config (default: transport.toml next to the reconstruction config).
    #[arg(long)]
    transport: Option<PathBuf>,
    /// iceoryx2 prefix, overriding transport.toml.
    #[arg(long)]
    prefix: Option<String>,
}

/// Jobs waiting beyond the one being built; more are refused ("busy").
const QUEUE: usize = 8;

struct Job {
    request_id: u64,
    session_dir: PathBuf,
}

type JobResult = (u64, PathBuf, Result<Outcome, JobError>);

fn main() -> std::process::ExitCode {
    transport::service_main::run_service("autodidact-reconstruct", || run(Args::parse()))
}

/// Why a request is refused before it is queued.
fn refusal(session_dir: &std::path::Path) -> Option<String> {
    if session_dir.as_os_str().is_empty() {
        return Some("no session folder given".into());
    }
    if !session_dir.is_absolute() {
        return Some(format!(
            "{}: give the session folder as an absolute path",
            session_dir.display()
        ));
    }
    if !session_dir.join(MANIFEST_FILE).is_file() {
        return Some(format!(
            "{}: no {MANIFEST_FILE}: not a session folder",
            session_dir.display()
        ));
    }
    None
}

fn status(
    request_id: u64,
    phase: ReconstructPhase,
    session_dir: &std::path::Path,
    message: &str,
) -> ReconstructStatus {
    ReconstructStatus {
        stamp_ns: monotonic_ns(),
        request_id,
        phase: phase as u32,
        session_dir: FixedText::new(&session_dir.display().to_string()).0,
        message: FixedText::new(message).0,
        ..Default::default()
    }
}

fn worker(
    jobs: channel::Receiver<Job>,
    started: channel::Sender<(u64, PathBuf)>,
    done: channel::Sender<JobResult>,
    config: JobConfig,
) {
    for job in jobs {
        let _ = started.send((job.request_id, job.session_dir.clone()));
        let span = tracing::info_span!("reconstruct", request = job.request_id);
        let _enter = span.enter();
        let result = reconstruct_session(&job.session_dir, &config);
        if done
            .send((job.request_id, job.session_dir, result))
            .is_err()
        {
            return;
        }
    }
}

fn run(args: Args) -> Result<(), MainError> {
    let (config_file, transport_file) = transport::service_main::config_files(
        args.config.as_deref(),
        "reconstruct.toml",
        args.transport.as_deref(),
    );
    let cfg = ReconstructConfig::load(&config_file)?;
    let transport = Transport::from_file("reconstruct", &transport_file, args.prefix.as_deref())?;
    let server = RequestServer::<ReconstructRequest, ReconstructReply>::new(
        &transport,
        RECONSTRUCT_REQUEST,
    )?;
    let mut statuses = MessagePublisher::<ReconstructStatus>::new(&transport, RECONSTRUCT_STATUS)?;

    let (job_tx, job_rx) = channel::bounded::<Job>(QUEUE);
    let (started_tx, started_rx) = channel::unbounded();
    let (done_tx, done_rx) = channel::unbounded::<JobResult>();
    let job_config = cfg.job();
    let worker = std::thread::Builder::new()
        .name("reconstruct-worker".into())
        .spawn(move || worker(job_rx, started_tx, done_tx, job_config))?;
    info!(config = %config_file.display(), "ready");
    let mut health = Health::new(&transport, "reconstruct")?;
    health.ready("idle")?;

    let mut sequence = 0;
    let mut last = ReconstructStatus::default();
    let mut last_sent = Instant::now() - Duration::from_secs(1);
    loop {
        health.tick()?;
        if !transport.sleep(Duration::from_millis(20)) {
            info!("terminated");
            health.stopping();
            // The worker ends with its current job when the queue is dropped; a model
            // folder is complete or absent, so leaving mid-job loses nothing.
            drop(job_tx);
            return Ok(());
        }
        server.serve(|req| {
            let session_dir = PathBuf::from(req.session_dir.as_str().as_ref());
            let mut reply = ReconstructReply {
                request_id: req.request_id,
                ..Default::default()
            };
            let reason = refusal(&session_dir).or_else(|| {
                match job_tx.try_send(Job {
                    request_id: req.request_id,
                    session_dir: session_dir.clone(),
                }) {
                    Ok(()) => None,
                    Err(TrySendError::Full(_)) => {
                        Some(format!("busy: {QUEUE} sessions are already waiting"))
                    }
                    Err(TrySendError::Disconnected(_)) => {
                        Some("the reconstruction worker has stopped".into())
                    }
                }
            });
            match reason {
                None => {
                    info!(request = req.request_id, session = %session_dir.display(), "queued");
                    reply.accepted = 1;
                }
                Some(r) => {
                    warn!(request = req.request_id, "refused: {r}");
                    reply.reason = FixedText::new(&r).0;
                }
            }
            reply
        })?;
        let mut changed = None;
        while let Ok((id, dir)) = started_rx.try_recv() {
            info!(request = id, session = %dir.display(), "registering and meshing");
            changed = Some(status(id, ReconstructPhase::Working, &dir, "working"));
        }
        match done_rx.try_recv() {
            Ok((id, dir, Ok(o))) => {
                let r = &o.record;
                let summary = format!(
                    "{} views, worst RMS {:.2} mm, {:.0}×{:.0}×{:.0} mm, {} triangles{}",
                    r.views.len(),
                    r.worst_rms_mm,
                    r.dimensions_m[0] * 1e3,
                    r.dimensions_m[1] * 1e3,
                    r.dimensions_m[2] * 1e3,
                    r.mesh.triangles,
                    if o.existed { " (already built)" } else { "" }
                );
                info!(
                    request = id,
                    model = %o.model_dir.display(),
                    registration_ms = r.timings.registration_ms,
                    mesh_ms = r.timings.mesh_ms,
                    total_ms = r.timings.total_ms,
                    "model written: {summary}"
                );
                let mut s = status(id, ReconstructPhase::Done, &dir, &summary);
                s.model_dir = FixedText::new(&o.model_dir.display().to_string()).0;
                s.views = r.views.len() as u32;
                s.registration_ms = r.timings.registration_ms as f32;
                s.mesh_ms = r.timings.mesh_ms as f32;
                s.total_ms = r.timings.total_ms as f32;
                changed = Some(s);
            }
            Ok((id, dir, Err(e))) => {
                error!(request = id, "no model: {e}");
                changed = Some(status(id, ReconstructPhase::Failed, &dir, &e.to_string()));
            }
            Err(TryRecvError::Empty) => {}
            Err(TryRecvError::Disconnected) => {
                let _ = worker.join();
                return Err("the reconstruction worker stopped".into());
            }
        }
        if let Some(s) = changed {
            last = s;
            let phase = s.phase().map(|p| p.name()).unwrap_or("unknown");
            health.set_state(&format!("{phase} (request {})", s.request_id));
            if s.phase() == Some(ReconstructPhase::Done) {
                health.add_outputs(1);
            }
        } else if last_sent.elapsed() < Duration::from_secs(1) {
            continue;
        }
        sequence += 1;
        last.sequence = sequence;
        last.stamp_ns = monotonic_ns();
        statuses.send(last)?;
        last_sent = Instant::now();
    }
}
