//! `autodidact-grasp`: `perception/tracked` in, `grasp/pose` out; [`grasp::solver`] between.
//!
//! Every frame in which the tracked object is seen (status `Tracking`) gets an answer: a new
//! object is answered on its first frame, and the grasp stays fresh while the object turns.
//! Frames in which the object is lost or searched for get none: the supervisor then sees
//! the last answer age.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use grasp::config::GraspConfig;
use grasp::solver::{GraspRequest, GraspSolver};
use nalgebra::Point3;
use shared_types::StageId;
use shared_types::clock::monotonic_ns;
use shared_types::msg::Trace;
use shared_types::msg::grasp::GraspResult;
use shared_types::msg::tracked::{TrackStatus, TrackedHeader};
use shared_types::services::{GRASP_POSE, PERCEPTION_TRACKED};
use tracing::{debug, info, warn};
use transport::{CloudSample, CloudSubscriber, Health, MessagePublisher, Recv, Transport};

/// Computes a grasp for the tracked object of every `perception/tracked` frame.
#[derive(Debug, Parser)]
#[command(name = "autodidact-grasp", version)]
struct Args {
    /// Grasp config (default: CONFIG_DIR/grasp.toml; CONFIG_DIR is $AUTODIDACT_CONFIG_DIR,
    /// ./config or /etc/autodidact).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Transport config (default: transport.toml next to the grasp config).
    #[arg(long)]
    transport: Option<PathBuf>,
    /// iceoryx2 prefix, overriding transport.toml.
    #[arg(long)]
    prefix: Option<String>,
}

fn main() -> ExitCode {
    transport::service_main::run_service("autodidact-grasp", || run(Args::parse()))
}

fn run(args: Args) -> Result<(), transport::service_main::MainError> {
    let (config_file, transport_file) = transport::service_main::config_files(
        args.config.as_deref(),
        "grasp.toml",
        args.transport.as_deref(),
    );
    let config: GraspConfig = shared_types::config::load(&config_file)?;
    info!(method = config.method.name(), "grasp solver configured");
    let transport = Transport::from_file("grasp", &transport_file, args.prefix.as_deref())?;
    let mut poses = MessagePublisher::<GraspResult>::new(&transport, GRASP_POSE)?;
    let mut health = Health::new(&transport, "grasp")?;
    health.ready("waiting for perception/tracked")?;
    info!(service = PERCEPTION_TRACKED, "waiting for tracked objects");
    let Some(tracked) = health.open_patiently(&transport, || {
        CloudSubscriber::<TrackedHeader>::new(
            &transport,
            PERCEPTION_TRACKED,
            Duration::from_secs(1),
        )
    })?
    else {
        return Ok(());
    };
    let solver = GraspSolver::new(config);
    let mut points = Vec::new();
    let mut last_track = None;
    health.set_state("waiting for a tracked object");
    loop {
        health.tick()?;
        match tracked.recv_timeout(Duration::from_secs(1))? {
            Recv::Data(sample) => {
                health.add_inputs(1);
                if let Some(result) = answer(&solver, &sample, &mut points) {
                    health.set_state("grasping the tracked object");
                    if last_track != Some(result.track_id) {
                        info!(
                            track = result.track_id,
                            verdict = ?result.verdict(),
                            path = ?result.path(),
                            compute_us = result.compute_time_ns / 1000,
                            "first grasp for a new track"
                        );
                        last_track = Some(result.track_id);
                    }
                    match poses.send(result) {
                        Ok(_) => health.add_outputs(1),
                        Err(e) => warn!("grasp/pose: {e}"),
                    }
                } else {
                    health.set_state("no object in view");
                }
            }
            Recv::Timeout => {
                health.set_state("no tracked object for 1 s");
                debug!("no tracked object for 1 s");
            }
            Recv::Terminated => {
                info!("terminated");
                health.stopping();
                return Ok(());
            }
        }
    }
}

/// The answer for one tracked frame; `None` when the object is not in view or the payload
/// does not match its header (logged).
fn answer(
    solver: &GraspSolver,
    sample: &CloudSample<TrackedHeader>,
    points: &mut Vec<Point3<f32>>,
) -> Option<GraspResult> {
    let header = sample.header();
    if header.status() != Some(TrackStatus::Tracking) {
        return None;
    }
    let Some((full, _low)) = header.split(sample.points()) else {
        warn!(
            sequence = header.cloud.sequence,
            full = header.full_resolution_points,
            low = header.low_resolution_points,
            payload = sample.points().len(),
            "tracked payload does not match its header's counts; frame skipped"
        );
        return None;
    };
    points.clear();
    points.extend(full.iter().map(|p| Point3::new(p.x, p.y, p.z)));
    let c = header.object.centroid_m;
    let outcome = solver.solve(&GraspRequest {
        points,
        table_z_m: table_height(&header.table_plane, c[0], c[1]),
    });
    if !outcome.reason.is_empty() {
        debug!(track = header.object.track_id, reason = %outcome.reason, "no grasp");
    }
    let mut trace = Trace::from_cloud(&header.cloud);
    // A full stamp list is counted by the header itself; the grasp goes out regardless.
    let _ = trace
        .stamps
        .record(StageId::Grasp, sample.received_ns(), monotonic_ns());
    Some(outcome.to_message(header.object.track_id, trace))
}

/// Height of the table plane `n · p + d = 0` under (x, y); `None` when no table was found.
fn table_height(plane: &[f32; 4], x: f32, y: f32) -> Option<f32> {
    let [nx, ny, nz, d] = *plane;
    (nz.abs() > 0.5).then(|| -(d + nx * x + ny * y) / nz)
}
