//! `autodidact-perception`: `camera/points` in, `perception/objects` and `perception/tracked`
//! out; the chain of [`perception::pipeline`] in between.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, FrameResult, InputFrame, Perception};
use shared_types::clock::monotonic_ns;
use shared_types::msg::Trace;
use shared_types::msg::tracked::{ObjectList, ObjectSummary, TrackStatus, TrackedHeader};
use shared_types::services::{CAMERA_POINTS, PERCEPTION_OBJECTS, PERCEPTION_TRACKED};
use shared_types::{CloudHeader, FrameId, StageId};
use tracing::{debug, info, warn};
use transport::{
    CloudPublisher, CloudPublisherOptions, CloudSample, CloudSubscriber, Delivery, Health,
    MessagePublisher, Recv, Transport,
};

/// Segments and tracks objects on the table in every cloud of `camera/points`.
#[derive(Debug, Parser)]
#[command(name = "autodidact-perception", version)]
struct Args {
    /// Perception config (default: CONFIG_DIR/perception.toml; CONFIG_DIR is
    /// $AUTODIDACT_CONFIG_DIR, ./config or /etc/autodidact).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Transport config (default: transport.toml next to the perception config).
    #[arg(long)]
    transport: Option<PathBuf>,
    /// iceoryx2 prefix, overriding transport.toml.
    #[arg(long)]
    prefix: Option<String>,
}

fn main() -> ExitCode {
    transport::service_main::run_service("autodidact-perception", || run(Args::parse()))
}

fn run(args: Args) -> Result<(), transport::service_main::MainError> {
    let (config_file, transport_file) = transport::service_main::config_files(
        args.config.as_deref(),
        "perception.toml",
        args.transport.as_deref(),
    );
    let config: PerceptionConfig = shared_types::config::load(&config_file)?;
    let transport = Transport::from_file("perception", &transport_file, args.prefix.as_deref())?;
    let mut objects = MessagePublisher::<ObjectList>::new(&transport, PERCEPTION_OBJECTS)?;
    let mut tracked = CloudPublisher::<TrackedHeader>::new(
        &transport,
        PERCEPTION_TRACKED,
        CloudPublisherOptions {
            delivery: Delivery::Latest,
            stage: StageId::Perception,
            max_points: None,
        },
    )?;
    let mut health = Health::new(&transport, "perception")?;
    health.ready("waiting for camera/points")?;
    info!(service = CAMERA_POINTS, "waiting for clouds");
    // Started before capture by systemd: wait for it as long as it takes.
    let Some(clouds) = health.open_patiently(&transport, || {
        CloudSubscriber::<CloudHeader>::new(&transport, CAMERA_POINTS, Duration::from_secs(1))
    })?
    else {
        return Ok(());
    };
    let mut perception = Perception::new(config);
    let mut result = FrameResult::default();
    health.set_state("waiting for a frame");
    loop {
        health.tick()?;
        match clouds.recv_timeout(Duration::from_secs(1))? {
            Recv::Data(cloud) => {
                health.add_inputs(1);
                match handle(
                    &mut perception,
                    &mut result,
                    &cloud,
                    &mut objects,
                    &mut tracked,
                ) {
                    Ok(()) => {
                        health.add_outputs(1);
                        health.set_state("segmenting frames");
                    }
                    Err(e) => warn!(sequence = cloud.header().sequence, "{e}"),
                }
            }
            Recv::Timeout => {
                health.set_state("no frame for 1 s");
                debug!("no cloud for 1 s");
            }
            Recv::Terminated => {
                info!("terminated");
                health.stopping();
                return Ok(());
            }
        }
    }
}

fn handle(
    perception: &mut Perception,
    result: &mut FrameResult,
    cloud: &CloudSample<CloudHeader>,
    objects: &mut MessagePublisher<ObjectList>,
    tracked: &mut CloudPublisher<TrackedHeader>,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let header = cloud.header();
    let input = FrameInput {
        points: cloud.points(),
        width: header.width,
        height: header.height,
        frame: match header.frame() {
            Some(FrameId::Base) => InputFrame::Base,
            _ => InputFrame::Camera,
        },
        viewpoint: Some(header.sensor_pose.translation_m),
    };
    // One result for every frame: its buffers are reused, so a frame allocates nothing.
    perception.process_into(&input, result)?;
    let result = &*result;
    let Some(track) = result.track else {
        return Err("the pipeline returned no tracking verdict".into());
    };
    publish_objects(objects, header, cloud.received_ns(), result, track.track_id)?;
    let full = perception.full_resolution();
    let low = perception.low_resolution();
    let n = full.len() + low.len();
    let mut loan = tracked.loan(n)?;
    loan.set_stage_in(cloud.received_ns());
    let object = track
        .candidate
        .and_then(|i| result.objects.get(i))
        .map(|o| summary(o, track.track_id))
        .unwrap_or_default();
    *loan.header_mut() = TrackedHeader {
        cloud: CloudHeader {
            width: n as u32,
            height: 1,
            ..*header
        },
        status: track.status as u32,
        frames_tracked: track.frames_tracked,
        object,
        last_seen_ns: if track.candidate.is_some() {
            header.capture_stamp_ns
        } else {
            0
        },
        full_resolution_points: full.len() as u32,
        low_resolution_points: low.len() as u32,
        table_plane: result
            .table
            .map(|p| [p.normal.x, p.normal.y, p.normal.z, p.d])
            .unwrap_or([0.0; 4]),
    };
    let ready = loan.write_from_fn(|i| {
        if i < full.len() {
            full[i]
        } else {
            low[i - full.len()]
        }
    });
    tracked.send(ready)?;
    if track.status == TrackStatus::Tracking && track.frames_tracked == 1 {
        info!(
            track = track.track_id,
            points = full.len(),
            "locked an object"
        );
    }
    debug!(
        total_ms = result.times.total_ms,
        objects = result.objects.len(),
        "frame"
    );
    Ok(())
}

fn summary(o: &perception::pipeline::Object, track_id: u32) -> ObjectSummary {
    ObjectSummary {
        track_id,
        point_count: o.points,
        centroid_m: o.centroid_m,
        bbox_min_m: o.bbox_min_m,
        bbox_max_m: o.bbox_max_m,
    }
}

fn publish_objects(
    objects: &mut MessagePublisher<ObjectList>,
    header: &CloudHeader,
    received_ns: u64,
    result: &FrameResult,
    tracked_id: u32,
) -> Result<(), transport::TransportError> {
    let mut list = ObjectList::default();
    list.trace = Trace::from_cloud(header);
    let tracked_index = result.track.and_then(|t| t.candidate);
    for (i, o) in result.objects.iter().enumerate() {
        let id = if Some(i) == tracked_index {
            tracked_id
        } else {
            0
        };
        list.push(summary(o, id));
    }
    if list.dropped > 0 {
        warn!(
            dropped = list.dropped,
            "more objects than one message holds"
        );
    }
    if let Err(e) = list
        .trace
        .stamps
        .record(StageId::Perception, received_ns, monotonic_ns())
    {
        warn!("{e}");
    }
    objects.send(list)?;
    Ok(())
}
