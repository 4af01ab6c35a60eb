//! `autodidact-capture`: wires the capture loop to config, iceoryx2 and signals.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use capture::pacing::Pacing;
use capture::publisher_sink::NodeWaiter;
use capture::replay::ReplaySource;
use capture::sim_source::SimSource;

mod arm_world;
use capture::source::FrameSource;
use capture::{CaptureSettings, run_capture};
use clap::Parser;
use shared_types::StageId;
use shared_types::config::{self, Backend, CaptureConfig, InputFrame, ReplayConfig, ReplayTiming};
use tracing::info;
use transport::{
    CloudPublisher, CloudPublisherOptions, Delivery, Health, LabelPublisher, Transport,
};

/// Publishes organized point clouds in the robot base frame on `camera/points`, from
/// recorded files (replay) or the simulated Kinect (sim).
#[derive(Debug, Parser)]
#[command(name = "autodidact-capture", version)]
struct Args {
    /// Capture config (default: CONFIG_DIR/capture.toml; CONFIG_DIR is
    /// $AUTODIDACT_CONFIG_DIR, ./config or /etc/autodidact).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Transport config (default: transport.toml next to the capture config).
    #[arg(long)]
    transport: Option<PathBuf>,
    /// iceoryx2 prefix, overriding transport.toml (isolates tests and parallel systems).
    #[arg(long)]
    prefix: Option<String>,
    /// The backend, overriding `backend`: replay, sim or kinect (the robot's units say
    /// kinect).
    #[arg(long, value_parser = ["replay", "sim", "kinect"], conflicts_with = "scene")]
    backend: Option<String>,
    /// Simulate this scene file (switches to the sim backend).
    #[arg(long, conflicts_with = "source")]
    scene: Option<PathBuf>,
    /// Replay source (file, folder or glob), overriding replay.source. A folder written by
    /// `autodidact record` plays its camera frames at the recorded timing.
    #[arg(long)]
    source: Option<PathBuf>,
    /// Replay pacing: rate (rate_hz) or recorded (the times in the file names).
    #[arg(long, value_parser = ["rate", "recorded"])]
    timing: Option<String>,
    /// Frames per second, overriding rate_hz.
    #[arg(long, conflicts_with = "afap")]
    rate: Option<f64>,
    /// As fast as subscribers take the clouds (lossless, back-pressure).
    #[arg(long)]
    afap: bool,
    /// Start again after the last file.
    #[arg(long = "loop")]
    loop_playback: bool,
    /// Stop after this many frames.
    #[arg(long)]
    max_frames: Option<u64>,
    /// Subscribers to wait for before the first frame.
    #[arg(long)]
    wait_for_subscribers: Option<u32>,
    /// Frame the files' points are in: camera (transformed with the extrinsics) or base.
    #[arg(long, value_parser = ["camera", "base"])]
    input_frame: Option<String>,
}

fn main() -> ExitCode {
    transport::service_main::run_service("autodidact-capture", || run(Args::parse()))
}

fn run(args: Args) -> Result<(), transport::service_main::MainError> {
    let (config_file, transport_file) = transport::service_main::config_files(
        args.config.as_deref(),
        "capture.toml",
        args.transport.as_deref(),
    );
    let mut cfg: CaptureConfig = config::load(&config_file)?;
    cfg.replay.source = config::resolve_relative(&config_file, &cfg.replay.source);
    cfg.sim.scene = config::resolve_relative(&config_file, &cfg.sim.scene);
    if !cfg.sim.arm_config.as_os_str().is_empty() {
        cfg.sim.arm_config = config::resolve_relative(&config_file, &cfg.sim.arm_config);
    }
    apply_overrides(&mut cfg, &args);
    if cfg.backend == Backend::Replay {
        use_recording(&mut cfg.replay);
    }
    let mut v = config::Validator::default();
    config::Validate::validate(&cfg, &mut v);
    v.finish(&PathBuf::from("command line"))?;

    let transport = Transport::from_file("capture", &transport_file, args.prefix.as_deref())?;

    let pacing = match (cfg.backend, cfg.replay.timing, cfg.rate_hz) {
        (Backend::Replay, ReplayTiming::Recorded, _) => Pacing::Recorded,
        (_, _, Some(hz)) => Pacing::Rate { hz },
        (_, _, None) => Pacing::AsFastAsPossible,
    };
    let delivery = match pacing {
        Pacing::Rate { .. } | Pacing::Recorded => Delivery::Latest,
        Pacing::AsFastAsPossible => Delivery::Lossless,
    };
    let mut source = open_source(&cfg, &transport_file, args.prefix.as_deref())?;
    let mut publisher = CloudPublisher::new(
        &transport,
        &cfg.service,
        CloudPublisherOptions {
            delivery,
            stage: StageId::Capture,
            max_points: None,
        },
    )?;
    let mut truth = match cfg.backend {
        Backend::Sim if !cfg.sim.truth_service.is_empty() => Some(LabelPublisher::new(
            &transport,
            &cfg.sim.truth_service,
            publisher.capacity(),
        )?),
        _ => None,
    };
    // Lossless delivery only holds for subscribers already connected: without one, "as
    // fast as subscribers take them" would discard every frame.
    let wanted = match delivery {
        Delivery::Lossless => cfg.wait_for_subscribers.max(1),
        Delivery::Latest => cfg.wait_for_subscribers,
    };
    let mut health = Health::new(&transport, "capture")?;
    health.ready(&format!("publishing {}", cfg.service))?;
    if wanted > 0 {
        info!(service = %cfg.service, wanted, "waiting for subscribers");
        health.set_state(&format!("waiting for {wanted} subscriber(s)"));
        // In one-second steps with the watchdog fed: wait_timeout_s may be longer than it.
        let start = std::time::Instant::now();
        let timeout = Duration::from_secs_f64(cfg.wait_timeout_s);
        let connected = loop {
            health.tick()?;
            let left = timeout.saturating_sub(start.elapsed());
            match publisher.wait_for_subscribers(wanted as usize, left.min(Duration::from_secs(1)))
            {
                Ok(n) => break n,
                Err(transport::TransportError::SubscribersMissing {
                    service, connected, ..
                }) if left.is_zero() => {
                    return Err(transport::TransportError::SubscribersMissing {
                        service,
                        connected,
                        wanted: wanted as usize,
                        waited_ms: start.elapsed().as_millis() as u64,
                    }
                    .into());
                }
                Err(transport::TransportError::SubscribersMissing { .. }) => {}
                Err(e) => return Err(e.into()),
            }
        };
        info!(connected, "subscribers connected");
        health.set_state(&format!("publishing {}", cfg.service));
    }
    let settings = CaptureSettings {
        camera_in_base: (cfg.replay.input_frame == InputFrame::Camera)
            .then(|| cfg.extrinsics.pose().to_isometry()),
        pacing,
        max_frames: cfg.max_frames,
    };
    let stats = run_capture(
        source.as_mut(),
        &mut publisher,
        truth.as_mut().map(|t| t as &mut dyn capture::TruthSink),
        &mut NodeWaiter {
            transport: &transport,
            health: Some(&mut health),
        },
        &settings,
    )?;
    health.stopping();
    info!(
        frames = stats.frames,
        points = stats.points,
        overruns = stats.overruns,
        stopped = stats.stopped,
        "done"
    );
    Ok(())
}

/// The configured backend; in simulation with `[sim] arm_config`, the world follows the
/// emulated arm.
fn open_source(
    cfg: &CaptureConfig,
    transport_file: &std::path::Path,
    prefix: Option<&str>,
) -> Result<Box<dyn FrameSource>, transport::service_main::MainError> {
    Ok(match cfg.backend {
        Backend::Replay => Box::new(ReplaySource::open(
            &cfg.replay.source,
            cfg.replay.loop_playback,
        )?),
        Backend::Sim => {
            let mut sim = SimSource::open(&cfg.sim.scene, cfg.sim.seed)?;
            if !cfg.sim.arm_config.as_os_str().is_empty() {
                let kinematics = kinematics::load_kinematics_section(&cfg.sim.arm_config)?;
                let model = kinematics::ArmModel::new(&kinematics)?;
                let t = Transport::from_file("capture_world", transport_file, prefix)?;
                sim.set_driver(Box::new(arm_world::ArmWorldDriver::new(
                    t,
                    model,
                    &cfg.sim.arm_modules_service,
                    &cfg.sim.schunk_faults_service,
                    cfg.sim.release_turn_noise_deg,
                    cfg.sim.seed.unwrap_or(1),
                )));
            }
            Box::new(sim)
        }
        // Retries wait on a node of their own, so SIGTERM ends them at once, and feed the
        // watchdog: waiting for an unplugged Kinect is not a hang.
        Backend::Kinect => {
            capture::kinect::open_source::<transport::service_main::MainError>(&cfg.kinect, || {
                let t = Transport::from_file("capture_kinect", transport_file, prefix)?;
                Ok(Box::new(move |d: Duration| {
                    // In one-second slices: a retry interval may be longer than the watchdog.
                    let end = std::time::Instant::now() + d;
                    loop {
                        transport::health::feed_watchdog();
                        let left = end.saturating_duration_since(std::time::Instant::now());
                        if left.is_zero() {
                            return true;
                        }
                        if !t.sleep(left.min(Duration::from_secs(1))) {
                            return false;
                        }
                    }
                }))
            })?
        }
    })
}

/// A folder written by `autodidact record`: its camera frames, in the base frame (capture
/// recorded them after the extrinsics), at the recorded timing.
fn use_recording(replay: &mut ReplayConfig) {
    if !replay.source.join("recording.json").is_file() {
        return;
    }
    let frames = replay.source.join("camera_points");
    info!(recording = %replay.source.display(), "replaying a recording: its camera frames, base frame, recorded timing");
    replay.source = frames;
    replay.input_frame = InputFrame::Base;
    replay.timing = ReplayTiming::Recorded;
}

fn apply_overrides(cfg: &mut CaptureConfig, args: &Args) {
    match args.backend.as_deref() {
        Some("replay") => cfg.backend = Backend::Replay,
        Some("sim") => cfg.backend = Backend::Sim,
        Some("kinect") => cfg.backend = Backend::Kinect,
        _ => {}
    }
    if let Some(s) = &args.source {
        cfg.replay.source = s.clone();
    }
    if let Some(hz) = args.rate {
        cfg.rate_hz = Some(hz);
    }
    if args.afap {
        cfg.rate_hz = None;
    }
    if args.loop_playback {
        cfg.replay.loop_playback = true;
    }
    if let Some(n) = args.max_frames {
        cfg.max_frames = Some(n);
    }
    if let Some(n) = args.wait_for_subscribers {
        cfg.wait_for_subscribers = n;
    }
    match args.timing.as_deref() {
        Some("recorded") => cfg.replay.timing = ReplayTiming::Recorded,
        Some("rate") => cfg.replay.timing = ReplayTiming::Rate,
        _ => {}
    }
    match args.input_frame.as_deref() {
        Some("camera") => cfg.replay.input_frame = InputFrame::Camera,
        Some("base") => cfg.replay.input_frame = InputFrame::Base,
        _ => {}
    }
    if let Some(scene) = &args.scene {
        cfg.backend = Backend::Sim;
        cfg.sim.scene = scene.clone();
    }
}
