//! `autodidact`: starts the system, inspects it, benchmarks it.

mod arm_cmd;
mod arm_live;
mod bench_arm;
mod bench_can;
mod bench_ik;
mod bench_ipc;
mod bench_mesh;
mod bench_perception;
mod bench_register;
mod can_cmd;
mod eval_mesh_cmd;
mod grasp_cmd;
mod grasp_eval;
mod inspect;
mod latency_book;
mod latency_cmd;
mod latency_stats;
mod mesh_cmd;
mod pictures_cmd;
mod reconstruct_cmd;
mod record_cmd;
mod register_cmd;
mod run_config;
mod run_system;
mod segment_cmd;
mod sim_cmd;
mod status_cmd;
mod systemd_units;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "autodidact",
    version,
    about = "A robot that teaches itself what objects look like"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

/// Where to find the live system.
#[derive(Debug, clap::Args)]
struct Target {
    /// Config folder (default: $AUTODIDACT_CONFIG_DIR, ./config, /etc/autodidact).
    #[arg(long)]
    config_dir: Option<PathBuf>,
    /// iceoryx2 prefix of the system, overriding transport.toml.
    #[arg(long)]
    prefix: Option<String>,
}

impl Target {
    fn config_dir(&self) -> PathBuf {
        self.config_dir
            .clone()
            .unwrap_or_else(transport::default_config_dir)
    }

    fn transport_config(&self) -> Result<shared_types::config::TransportConfig, String> {
        transport::load_config(
            &self.config_dir().join("transport.toml"),
            self.prefix.as_deref(),
        )
        .map_err(|e| e.to_string())
    }

    fn transport(&self, node: &str) -> Result<transport::Transport, String> {
        transport::Transport::open(node, &self.transport_config()?).map_err(|e| e.to_string())
    }

    /// A node that leaves dead nodes in place, for the tools that report them.
    fn observer(&self, node: &str) -> Result<transport::Transport, String> {
        transport::Transport::open_observer(node, &self.transport_config()?)
            .map_err(|e| e.to_string())
    }
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Start every process of the system (by default on simulated hardware: config/sim.toml),
    /// restart any that exits, follow the supervisor, print each model as it is built; stop
    /// after `[run] models` models, --duration or Ctrl-C.
    Run {
        /// The run file: which processes with which configs (default: CONFIG_DIR/sim.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        #[command(flatten)]
        target: Target,
        /// Stop after this many seconds.
        #[arg(long)]
        duration: Option<f64>,
        /// Stop after this many models (0: never), overriding `[run] models`.
        #[arg(long)]
        models: Option<u32>,
        /// One JSON object per line: every event, a status each second, the summary last.
        #[arg(long)]
        json: bool,
        /// Simulate this scene (config/scenes/*.toml): the capture process's --scene.
        #[arg(long)]
        scene: Option<PathBuf>,
    },
    /// Write the systemd units of a robot (a `Type=notify` service per process with its
    /// watchdog, and `autodidact.target` starting them in order); see docs/robot.md.
    InstallUnits {
        /// Where the units go.
        #[arg(long, default_value = "/etc/systemd/system")]
        unit_dir: PathBuf,
        /// Folder of the installed autodidact-* binaries.
        #[arg(long, default_value = "/usr/local/bin")]
        bin_dir: PathBuf,
        /// Folder of the installed config files.
        #[arg(long, default_value = "/etc/autodidact")]
        config_dir: PathBuf,
        /// The dedicated user (and group) of every service.
        #[arg(long, default_value = "autodidact")]
        user: String,
        /// WatchdogSec of every service, seconds.
        #[arg(long, default_value_t = 10)]
        watchdog: u32,
        /// The arm's CAN interface (its unit waits for the device), or shm:NAME for the
        /// emulated modules.
        #[arg(long, default_value = "can0")]
        can: String,
        /// The capture backend: kinect, replay or sim.
        #[arg(long, default_value = "kinect")]
        capture_backend: String,
        /// The object library (in the units' state directory).
        #[arg(long, default_value = "/var/lib/autodidact/library")]
        library: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Each process of the live system (alive, state, output rate, last error) and the
    /// supervisor's state.
    Status {
        #[command(flatten)]
        target: Target,
        /// Seconds to listen (each process reports once a second).
        #[arg(long, default_value_t = 1.2)]
        listen: f64,
        #[arg(long)]
        json: bool,
    },
    /// Per-stage and end-to-end latency (capture → perception → grasp → arm command) of the
    /// live system from the stage stamps its messages carry: p50 / p90 / p99 / max.
    Latency {
        #[command(flatten)]
        target: Target,
        /// Stop after this many seconds (default: Ctrl-C; with --sim: 120 s at most).
        #[arg(long)]
        duration: Option<f64>,
        /// Stop after this many frames reached a grasp pose (with --sim: 300, and at least
        /// one arm command).
        #[arg(long)]
        frames: Option<usize>,
        /// Benchmark mode: start the simulated system (the run file, default
        /// CONFIG_DIR/sim.toml) under a prefix of its own and measure it.
        #[arg(long)]
        sim: bool,
        /// The run file for --sim.
        #[arg(long, requires = "sim")]
        run_config: Option<PathBuf>,
        /// The scene for --sim.
        #[arg(long, requires = "sim")]
        scene: Option<PathBuf>,
        /// Write a Chrome / Perfetto trace (JSON) of every stage passage here.
        #[arg(long)]
        trace: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Record every cloud and message of the live system into a folder (camera frames and
    /// tracked objects as PCDs, messages as JSON lines, with their times), to replay with
    /// `autodidact-capture --source DIR` at the recorded timing.
    Record {
        /// The recording folder (created; must not hold a recording already).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        target: Target,
        /// Stop after this many seconds.
        #[arg(long)]
        duration: Option<f64>,
        /// Stop after this many camera frames (and --linger more seconds for their results).
        #[arg(long)]
        frames: Option<u64>,
        /// Seconds to go on after the last of --frames.
        #[arg(long, default_value_t = 1.0)]
        linger: f64,
        #[arg(long)]
        json: bool,
    },
    /// List live services and nodes.
    Services {
        #[command(flatten)]
        target: Target,
        #[arg(long)]
        json: bool,
    },
    /// Message rate and size of a live cloud service.
    Hz {
        /// Service name, e.g. camera/points.
        service: String,
        #[command(flatten)]
        target: Target,
        /// Seconds per report line.
        #[arg(long, default_value_t = 1.0)]
        window: f64,
        /// Stop after this many seconds.
        #[arg(long)]
        duration: Option<f64>,
        /// Stop after this many messages.
        #[arg(long)]
        count: Option<u64>,
        /// Seconds to wait for the service to appear.
        #[arg(long, default_value_t = 10.0)]
        wait: f64,
        #[arg(long)]
        json: bool,
    },
    /// Register the views of an object turned between them (thesis 1.2.5, then ICP) and
    /// merge them into one cloud; `--poses` writes each view's pose in the first view's
    /// frame (JSON: `view`, `rotation` [x, y, z, w], `translation` [x, y, z] m).
    Register {
        /// View files (PCD or PLY), all in one fixed frame, the first defines the output frame.
        #[arg(required = true, num_args = 1..)]
        views: Vec<PathBuf>,
        /// Nominal turn of the object in each view relative to the first, in degrees,
        /// right-handed about --axis, one per view (default: k·360/n).
        #[arg(long, allow_hyphen_values = true, value_name = "DEG,...")]
        angles: Option<String>,
        /// The turning axis in the views' frame: x, y or z (default z, or the config's).
        #[arg(long, value_parser = ["x", "y", "z"])]
        axis: Option<String>,
        /// The camera position in the views' frame, m (default 0,0,0: sensor-frame files;
        /// base-frame views: where the extrinsics put the camera, e.g. 0,0,1.1).
        #[arg(long, allow_hyphen_values = true, value_name = "X,Y,Z")]
        camera: Option<String>,
        /// Merged cloud (binary PCD).
        #[arg(long)]
        out: PathBuf,
        /// Write the poses as JSON here.
        #[arg(long)]
        poses: Option<PathBuf>,
        /// A TOML file with a `[registration]` table (default: the built-in defaults).
        #[arg(long)]
        config: Option<PathBuf>,
        /// The thesis' registration only (nominal angles about p_rot, no ICP).
        #[arg(long)]
        thesis_only: bool,
        #[arg(long)]
        json: bool,
    },
    /// Build the model of a complete session folder (LIBRARY/sessions/NAME) into
    /// LIBRARY/models/NAME: what autodidact-reconstruct does for the supervisor.
    Reconstruct {
        /// The session folder (with its manifest.json).
        session: PathBuf,
        /// Reconstruction config (default: CONFIG_DIR/reconstruct.toml, else the defaults).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Config folder for the default config.
        #[arg(long)]
        config_dir: Option<PathBuf>,
        /// Rebuild the model even if the folder has one.
        #[arg(long)]
        force: bool,
        /// Print the model record (model.json) with `model_dir`.
        #[arg(long)]
        json: bool,
    },
    /// Grasp one object cloud (base frame, z up, table below): the grasp solver offline.
    Grasp {
        input: PathBuf,
        /// Grasp config (default: the built-in defaults, as config/grasp.toml ships them).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override the config's method: thesis or improved.
        #[arg(long)]
        method: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Measure grasp success in simulation: random poses on the table, Kinect view,
    /// perception, grasp, then the world model's approach, close and lift checks.
    GraspEval {
        /// Mesh files (.obj, .ply; metres, +z up) or scene files (.toml; each object alone).
        #[arg(long, num_args = 1.., required = true)]
        objects: Vec<String>,
        #[arg(long, default_value_t = 50)]
        trials: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Grasp config (default: the built-in defaults).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override the config's method: thesis or improved.
        #[arg(long)]
        method: Option<String>,
        /// Write each failed trial's object cloud here (PCD, base frame).
        #[arg(long)]
        dump: Option<PathBuf>,
        /// Print the world model's account of each failed close (angles, forces) and of
        /// each approach that hit the object (how deep, on the side facing the camera or
        /// away from it); with --alternatives, also each failed grasp and the one that would
        /// have saved it, in the object's frame.
        #[arg(long)]
        verbose: bool,
        /// On a failed grasp, try up to N of the solver's next valid candidates in the world
        /// too and report which would have held (analysis; success counts the first only).
        #[arg(long, default_value_t = 0)]
        alternatives: usize,
        #[arg(long)]
        json: bool,
    },
    /// Segment one point cloud file: the perception library offline.
    Segment {
        /// Input PCD (or PLY) file.
        input: PathBuf,
        /// Output PCD: the input's points and order, with a `label` per point (0: no object,
        /// 1..k: the objects, largest first).
        #[arg(long)]
        out: PathBuf,
        /// Perception config (default: built-in defaults).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Frame of the input: auto (VIEWPOINT at the origin = camera frame, else base frame),
        /// camera (up found from the table unless the config gives extrinsics) or base.
        #[arg(long, default_value = "auto", value_parser = ["auto", "camera", "base"])]
        frame: String,
        /// Print the objects and the time of each stage as JSON.
        #[arg(long)]
        json: bool,
    },
    /// A watertight mesh (PLY) from a registered object cloud (PCD or PLY points; metres,
    /// z up: the unseen bottom is closed flat at the lowest seen height).
    Mesh {
        input: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// A TOML file whose `[mesh]` table configures the assembly (default: built-in defaults).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Grid spacing (mm), overriding mesh.voxel_m.
        #[arg(long)]
        voxel_mm: Option<f32>,
        /// Most triangles, overriding mesh.max_triangles.
        #[arg(long)]
        max_triangles: Option<usize>,
        /// Do not close the bottom (the cloud was seen from all sides).
        #[arg(long)]
        open_bottom: bool,
        /// ASCII PLY instead of binary.
        #[arg(long)]
        ascii: bool,
        #[arg(long)]
        json: bool,
    },
    /// Chamfer distance (mm) and F-score at 5 and 10 mm of a mesh against the truth (PLY or
    /// OBJ, metres), both surfaces sampled uniformly by area.
    EvalMesh {
        mesh: PathBuf,
        #[arg(long)]
        truth: PathBuf,
        /// Samples per surface.
        #[arg(long, default_value_t = 100_000)]
        samples: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
    /// The simulator offline: render a frame, write the ground truth.
    Sim {
        #[command(subcommand)]
        sim: SimCmd,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        bench: BenchCmd,
    },
    /// CAN buses of the Schunk modules.
    Can {
        #[command(subcommand)]
        can: CanCmd,
    },
    /// The arm's kinematics offline (robot base frame; rad, m).
    Arm {
        #[command(subcommand)]
        arm: ArmCmd,
    },
    /// Pictures (PNG) of each stage: a camera frame's raw cloud, clusters, tracked object and
    /// grasp; a model's registered views and mesh.
    Pictures {
        #[command(subcommand)]
        pictures: pictures_cmd::PicturesCmd,
    },
}

#[derive(Debug, Subcommand)]
enum ArmCmd {
    /// Emergency stop of the running arm (`arm/emergency_stop`): every module quick-stopped
    /// and NMT-stopped; waits for `arm/state` to confirm.
    Estop {
        #[command(flatten)]
        target: Target,
    },
    /// Clears a fault or an emergency stop (`reset_fault` on `arm/goal`).
    Reset {
        #[command(flatten)]
        target: Target,
    },
    /// The latest `arm/state`: step, goal, joints, gripper, TCP, fault.
    State {
        #[command(flatten)]
        target: Target,
        #[arg(long)]
        json: bool,
    },
    /// The TCP pose of 7 joint angles (rad); joints outside their limits are refused.
    /// `--json`: `position` [x, y, z] m, `orientation` [x, y, z, w], `rpy_rad`, `joints`.
    #[command(allow_negative_numbers = true)]
    Fk {
        /// arm_1_joint … arm_7_joint (rad).
        #[arg(num_args = 7, required = true, value_names = ["J1", "J2", "J3", "J4", "J5", "J6", "J7"])]
        joints: Vec<f64>,
        /// A file with a `[kinematics]` table (config/arm.toml; default: the built-in cob3-9
        /// values it ships).
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Joint angles that put the TCP at a pose (position m, orientation quaternion x y z w),
    /// nearest to the seed. Fails (exit code 1, the reason on stderr) when the pose is out of
    /// reach or blocked by a joint limit. `--json`: `joints`, `iterations`,
    /// `position_error_m`, `orientation_error_rad`, or `error`.
    #[command(allow_negative_numbers = true)]
    Ik {
        #[arg(num_args = 7, required = true, value_names = ["X", "Y", "Z", "QX", "QY", "QZ", "QW"])]
        pose: Vec<f64>,
        /// The posture to stay near, usually the current one: 7 angles (rad) in one argument,
        /// comma- or space-separated (`--seed -0.1,0.2,0,1.2,0,0.5,0` or `--seed "-0.1 0.2 …"`);
        /// default: home, all zeros.
        #[arg(long, allow_hyphen_values = true, value_name = "J1,…,J7")]
        seed: Option<String>,
        /// A file with a `[kinematics]` table (default: the built-in cob3-9 values).
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Subcommand)]
enum CanCmd {
    /// List every module that answers (node, protocol, state, position); `--json`: an array
    /// of objects with `node`, `protocol`, `state`, `position`.
    Probe {
        /// A SocketCAN interface (`can0`, `vcan0`) or `shm:NAME` for the shared-memory bus.
        #[arg(long)]
        bus: String,
        #[command(flatten)]
        target: Target,
        /// How long to wait for answers, per round (ms).
        #[arg(long, default_value_t = 300)]
        window_ms: u64,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Subcommand)]
enum SimCmd {
    /// Render one simulated Kinect frame of a scene to a PCD file (robot base frame).
    Render {
        /// Scene file (config/scenes/*.toml).
        #[arg(long)]
        scene: PathBuf,
        /// Output PCD file.
        #[arg(long)]
        out: PathBuf,
        /// Add a `label` field: k on object k, 0 on the table and where there is no data.
        #[arg(long)]
        labels: bool,
        /// Noise seed (default: the scene's).
        #[arg(long)]
        seed: Option<u64>,
        /// PCD encoding.
        #[arg(long, default_value = "binary_compressed", value_parser = ["ascii", "binary", "binary_compressed"])]
        encoding: String,
    },
    /// Write the scene's true object meshes, at their poses in the base frame, to a PLY file.
    Truth {
        #[arg(long)]
        scene: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// ASCII PLY instead of binary.
        #[arg(long)]
        ascii: bool,
    },
    /// Record simulated Kinect frames in libfreenect's fakenect format (INDEX.txt, raw
    /// 11-bit depth PGMs, RGB PPMs), to replay through the Kinect backend without a device.
    Fakenect {
        /// Scene file (config/scenes/*.toml); its camera must be 640x480.
        #[arg(long)]
        scene: PathBuf,
        /// Frames to record.
        #[arg(long, default_value_t = 30)]
        frames: usize,
        /// Output folder (created; must not hold a recording already).
        #[arg(long)]
        out: PathBuf,
        /// Noise seed (default: the scene's).
        #[arg(long)]
        seed: Option<u64>,
        /// Frame rate the recording claims (fakenect replays at it).
        #[arg(long, default_value_t = 30.0)]
        rate: f64,
    },
}

#[derive(Debug, Subcommand)]
enum BenchCmd {
    /// Mesh assembly time for the merged cloud of 8 views of a 15 cm object, per stage.
    Mesh {
        #[arg(long, default_value_t = 50_000)]
        points: usize,
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        /// Object mesh (.obj, .ply; metres, z up; default: a 15 cm cylinder).
        #[arg(long)]
        object: Option<PathBuf>,
        /// A TOML file whose `[mesh]` table configures the assembly.
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// The perception chain per stage on a recorded 640×480 frame, beside PCL's tools.
    Perception {
        /// Input (default: the shared data's table_scene_mug_stereo_textured.pcd).
        #[arg(long)]
        input: Option<PathBuf>,
        #[arg(long, default_value_t = 100)]
        frames: usize,
        /// Skip the PCL tools chain.
        #[arg(long)]
        no_pcl: bool,
        #[arg(long)]
        json: bool,
    },
    /// Time per simulated Kinect frame on one thread (render, shadow, noise).
    /// Time the grasp solver on the clouds grasp-eval's trials see, both methods side by
    /// side: total and per-stage p50 / p99 / max on one thread.
    /// CANopen round trips against the emulated arm (in a thread on its own endpoint):
    /// SDO read, SYNC -> all TPDOs, and the 10 ms SYNC cycle's period jitter.
    Can {
        /// `shm:NAME` (default: a fresh shared-memory bus) or a SocketCAN interface (vcan0).
        #[arg(long)]
        bus: Option<String>,
        #[command(flatten)]
        target: Target,
        #[arg(long, default_value_t = 500)]
        samples: usize,
        #[arg(long)]
        json: bool,
    },
    /// Registration time of simulated views of an object turned between them (thesis step
    /// and refinement separately) and the worst view's error against the truth.
    Register {
        #[arg(long, default_value_t = 8)]
        views: usize,
        /// Registrations of the same views.
        #[arg(long, default_value_t = 5)]
        repeat: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
    Grasp {
        /// Mesh or scene files, as for grasp-eval.
        #[arg(long, num_args = 1.., required = true)]
        objects: Vec<String>,
        #[arg(long, default_value_t = 10)]
        trials: usize,
        /// Solves per cloud.
        #[arg(long, default_value_t = 20)]
        repeat: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Grasp config (default: the built-in defaults).
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    Sim {
        /// Scene (default: the Stanford bunny, 16k triangles, on a table).
        #[arg(long)]
        scene: Option<PathBuf>,
        #[arg(long, default_value_t = 50)]
        frames: usize,
        #[arg(long)]
        json: bool,
    },
    /// Zero-copy shared memory against a Unix domain socket, two processes, same bytes.
    Ipc {
        /// Points per message (16 B each); 640×480 by default.
        #[arg(long, default_value_t = 307_200)]
        points: usize,
        /// Measured messages per path (after 20 warm-up messages).
        #[arg(long, default_value_t = 300)]
        messages: usize,
        /// Messages per second; 0 = as fast as possible.
        #[arg(long, default_value_t = 30.0)]
        rate: f64,
        /// Run 10k, 100k, 307.2k and 1.2M points one after another.
        #[arg(long, conflicts_with = "points")]
        sweep: bool,
        /// One JSON object (per size) instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Emergency stop latency of the arm process, request to the NMT stop on the bus: via
    /// `arm/emergency_stop` and via an `emergency_stop` goal on `arm/goal`, side by side
    /// (starts autodidact-schunk-sim and autodidact-arm on a bus of its own).
    Estop {
        #[command(flatten)]
        target: Target,
        /// Emergency stops per path.
        #[arg(long, default_value_t = 20)]
        samples: usize,
        #[arg(long)]
        json: bool,
    },
    /// IK time per solve, side by side: seeded with the previous sample of a trajectory
    /// (1 cm / 0.02 rad steps), from the home pose, and top-down table targets from the home
    /// pose; p50 / p99 / max and success rate.
    Ik {
        /// Targets per case.
        #[arg(long, default_value_t = 2000)]
        samples: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
    /// The receiving process of `bench ipc` (started by it).
    #[command(hide = true)]
    IpcPeer {
        #[arg(long)]
        mode: String,
        #[arg(long)]
        endpoint: String,
        #[arg(long)]
        points: usize,
        #[arg(long)]
        messages: usize,
    },
}

fn secs(s: f64, what: &str) -> Result<Duration, String> {
    Duration::try_from_secs_f64(s)
        .map_err(|_| format!("{what} must be a non-negative number of seconds, got {s}"))
}

fn main() -> ExitCode {
    transport::logging::init_logging();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("autodidact: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Cmd::Pictures { pictures } => {
            println!("{}", pictures_cmd::run(pictures)?);
            Ok(())
        }
        Cmd::Run {
            config,
            target,
            duration,
            models,
            json,
            scene,
        } => {
            let config = config.unwrap_or_else(|| target.config_dir().join("sim.toml"));
            let summary = run_system::run_system(&run_system::RunOptions {
                config,
                prefix: target.prefix.clone(),
                duration: duration.map(|d| secs(d, "--duration")).transpose()?,
                json,
                scene,
                models,
                quiet: false,
                stop: None,
            })?;
            if json {
                let mut v = serde_json::to_value(&summary).map_err(|e| e.to_string())?;
                v["event"] = "summary".into();
                println!("{v}");
            } else {
                println!(
                    "run: {} model(s) in {:.1} s ({} camera frames), stopped by {}{}",
                    summary.models.len(),
                    summary.seconds,
                    summary.frames,
                    summary.stopped_by,
                    summary
                        .models
                        .iter()
                        .map(|m| format!("\n  {}", m.model_dir))
                        .collect::<String>()
                );
            }
            Ok(())
        }
        Cmd::InstallUnits {
            unit_dir,
            bin_dir,
            config_dir,
            user,
            watchdog,
            can,
            capture_backend,
            library,
            json,
        } => {
            let paths = systemd_units::UnitPaths {
                bin_dir,
                config_dir,
                user,
                watchdog_s: watchdog,
                can,
                capture_backend,
                library,
            };
            let done = systemd_units::install_units(&unit_dir, &paths)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string(&done).map_err(|e| e.to_string())?
                );
            } else {
                for u in &done.units {
                    println!("wrote {}", done.unit_dir.join(u).display());
                }
                for b in &done.missing_binaries {
                    eprintln!("warning: {} does not exist yet", b.display());
                }
                println!(
                    "next: useradd --system --user-group --groups plugdev {user}; \
                     systemctl daemon-reload; systemctl enable --now {}",
                    systemd_units::TARGET,
                    user = paths.user
                );
            }
            Ok(())
        }
        Cmd::Status {
            target,
            listen,
            json,
        } => {
            let t = target.observer("status")?;
            let s = status_cmd::system_status(&t, secs(listen, "--listen")?)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?
                );
            } else {
                status_cmd::print_status(&s);
            }
            Ok(())
        }
        Cmd::Latency {
            target,
            duration,
            frames,
            sim,
            run_config,
            scene,
            trace,
            json,
        } => {
            let mut opts = latency_cmd::LatencyOptions {
                duration: duration.map(|d| secs(d, "--duration")).transpose()?,
                frames,
                want_arm: false,
                trace,
            };
            let report = if sim {
                opts.frames = Some(frames.unwrap_or(300));
                opts.want_arm = true;
                opts.duration = Some(opts.duration.unwrap_or(Duration::from_secs(120)));
                let run_file = run_config.unwrap_or_else(|| target.config_dir().join("sim.toml"));
                latency_cmd::collect_simulated(run_file, scene, target.prefix.clone(), &opts)?
            } else {
                latency_cmd::collect(&target.observer("latency")?, &opts, None)?
            };
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
                );
            } else {
                println!(
                    "latency: {} frames in {:.1} s, {} grasp poses, {} arm commands{}",
                    report.frames,
                    report.seconds,
                    report.grasp_poses,
                    report.arm_commands,
                    if report.missing_services.is_empty() {
                        String::new()
                    } else {
                        format!(" (never appeared: {})", report.missing_services.join(", "))
                    }
                );
                latency_book::print_rows(&report.rows);
                if report.dropped_stamps > 0 {
                    println!(
                        "warning: {} stage stamps did not fit their message",
                        report.dropped_stamps
                    );
                }
                if let (Some(f), Some(n)) = (&report.trace_file, report.trace_spans) {
                    println!("trace: {f} ({n} spans; open in ui.perfetto.dev or chrome://tracing)");
                }
            }
            Ok(())
        }
        Cmd::Record {
            out,
            target,
            duration,
            frames,
            linger,
            json,
        } => {
            let t = target.observer("record")?;
            let r = record_cmd::record(
                &t,
                &record_cmd::RecordOptions {
                    out: out.clone(),
                    duration: duration.map(|d| secs(d, "--duration")).transpose()?,
                    frames,
                    linger: secs(linger, "--linger")?,
                },
            )?;
            if json {
                println!("{}", serde_json::to_string(&r).map_err(|e| e.to_string())?);
            } else {
                println!(
                    "recorded {:.1} s into {} (stopped by {}):",
                    r.seconds,
                    out.display(),
                    r.stopped_by
                );
                for s in &r.services {
                    println!(
                        "  {:<22} {:>7} messages, {} lost, {} dropped",
                        s.service, s.messages, s.lost, s.dropped
                    );
                }
            }
            Ok(())
        }
        Cmd::Services { target, json } => {
            inspect::print_services(&target.observer("inspect")?, json)
        }
        Cmd::Hz {
            service,
            target,
            window,
            duration,
            count,
            wait,
            json,
        } => {
            let t = target.transport("hz")?;
            if window <= 0.0 || !window.is_finite() {
                return Err(format!("--window must be positive, got {window}"));
            }
            let summary = inspect::hz(
                &t,
                &service,
                &inspect::HzOptions {
                    window: secs(window, "--window")?,
                    duration: duration.map(|d| secs(d, "--duration")).transpose()?,
                    count,
                    json,
                    wait: secs(wait, "--wait")?,
                },
            )?;
            if !json {
                println!(
                    "{service}: {} messages in {:.1} s ({:.2} Hz), {} lost",
                    summary.messages, summary.seconds, summary.rate_hz, summary.lost
                );
            }
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::Ipc {
                    points,
                    messages,
                    rate,
                    sweep,
                    json,
                },
        } => {
            if !(rate >= 0.0 && rate.is_finite()) {
                return Err(format!("--rate must be >= 0, got {rate}"));
            }
            if messages == 0 {
                return Err("--messages must be at least 1".into());
            }
            let sizes = if sweep {
                vec![10_000, 100_000, 307_200, 1_228_800]
            } else {
                vec![points]
            };
            let mut reports = Vec::new();
            for points in sizes {
                if points == 0
                    || points > shared_types::config::transport::MAX_CLOUD_POINTS_LIMIT as usize
                {
                    return Err(format!(
                        "--points must be in [1, {}], got {points}",
                        shared_types::config::transport::MAX_CLOUD_POINTS_LIMIT
                    ));
                }
                let r = bench_ipc::run(&bench_ipc::BenchParams {
                    points,
                    messages,
                    rate_hz: rate,
                })?;
                if json {
                    println!("{}", serde_json::to_string(&r).map_err(|e| e.to_string())?);
                }
                reports.push(r);
            }
            if !json {
                bench_ipc::print_table(&reports);
            }
            Ok(())
        }
        Cmd::Can {
            can:
                CanCmd::Probe {
                    bus,
                    target,
                    window_ms,
                    json,
                },
        } => {
            let t = target.transport("can_probe")?;
            println!(
                "{}",
                can_cmd::probe(&bus, &t, Duration::from_millis(window_ms), json)?
            );
            Ok(())
        }
        Cmd::Register {
            views,
            angles,
            axis,
            camera,
            out,
            poses,
            config,
            thesis_only,
            json,
        } => {
            println!(
                "{}",
                register_cmd::run(&register_cmd::RegisterOptions {
                    views: &views,
                    angles: angles.as_deref(),
                    axis: axis.as_deref(),
                    camera: camera.as_deref(),
                    out: &out,
                    poses: poses.as_deref(),
                    config: config.as_deref(),
                    thesis_only,
                    json,
                })?
            );
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::Register {
                    views,
                    repeat,
                    seed,
                    json,
                },
        } => {
            let r = bench_register::run(views, repeat, seed)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", bench_register::render(&r));
            }
            Ok(())
        }
        Cmd::Reconstruct {
            session,
            config,
            config_dir,
            force,
            json,
        } => {
            let dir = config_dir.unwrap_or_else(transport::default_config_dir);
            println!(
                "{}",
                reconstruct_cmd::run(&session, config.as_deref(), &dir, force, json)?
            );
            Ok(())
        }
        Cmd::Grasp {
            input,
            config,
            method,
            json,
        } => {
            println!(
                "{}",
                grasp_cmd::grasp(&input, config.as_deref(), method.as_deref(), json)?
            );
            Ok(())
        }
        Cmd::Mesh {
            input,
            out,
            config,
            voxel_mm,
            max_triangles,
            open_bottom,
            ascii,
            json,
        } => {
            let overrides = mesh_cmd::Overrides {
                voxel_mm,
                max_triangles,
                open_bottom,
            };
            let config = mesh_cmd::load_config(config.as_deref(), &overrides)?;
            println!("{}", mesh_cmd::mesh(&input, &out, &config, ascii, json)?);
            Ok(())
        }
        Cmd::EvalMesh {
            mesh,
            truth,
            samples,
            seed,
            json,
        } => {
            println!(
                "{}",
                eval_mesh_cmd::eval_mesh(&mesh, &truth, samples, seed, json)?
            );
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::Mesh {
                    points,
                    repeat,
                    object,
                    config,
                    json,
                },
        } => {
            let config = mesh_cmd::load_config(config.as_deref(), &Default::default())?;
            let report = bench_mesh::bench_mesh(points, repeat, object.as_deref(), &config)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", bench_mesh::render(&report));
            }
            Ok(())
        }
        Cmd::GraspEval {
            objects,
            trials,
            seed,
            config,
            method,
            dump,
            verbose,
            alternatives,
            json,
        } => {
            let config = grasp_cmd::load_config(config.as_deref(), method.as_deref())?;
            let report = grasp_eval::grasp_eval(&grasp_eval::EvalOptions {
                objects: &objects,
                trials,
                seed,
                config,
                dump: dump.as_deref(),
                verbose,
                alternatives,
            })?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", grasp_eval::render_text(&report));
            }
            Ok(())
        }
        Cmd::Segment {
            input,
            out,
            config,
            frame,
            json,
        } => {
            let frame = match frame.as_str() {
                "camera" => segment_cmd::FrameChoice::Camera,
                "base" => segment_cmd::FrameChoice::Base,
                _ => segment_cmd::FrameChoice::Auto,
            };
            println!(
                "{}",
                segment_cmd::segment(&input, &out, config.as_deref(), frame, json)?
            );
            Ok(())
        }
        Cmd::Sim {
            sim:
                SimCmd::Render {
                    scene,
                    out,
                    labels,
                    seed,
                    encoding,
                },
        } => {
            let encoding = match encoding.as_str() {
                "ascii" => cloud_io::pcd::Encoding::Ascii,
                "binary" => cloud_io::pcd::Encoding::Binary,
                _ => cloud_io::pcd::Encoding::BinaryCompressed,
            };
            println!("{}", sim_cmd::render(&scene, &out, labels, seed, encoding)?);
            Ok(())
        }
        Cmd::Sim {
            sim: SimCmd::Truth { scene, out, ascii },
        } => {
            println!("{}", sim_cmd::truth(&scene, &out, ascii)?);
            Ok(())
        }
        Cmd::Sim {
            sim:
                SimCmd::Fakenect {
                    scene,
                    frames,
                    out,
                    seed,
                    rate,
                },
        } => {
            println!("{}", sim_cmd::fakenect(&scene, frames, &out, seed, rate)?);
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::Perception {
                    input,
                    frames,
                    no_pcl,
                    json,
                },
        } => {
            if frames == 0 {
                return Err("--frames must be at least 1".into());
            }
            let input = input.unwrap_or_else(|| {
                PathBuf::from(concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/../../shared/data/table_scene_mug_stereo_textured.pcd"
                ))
            });
            let r = bench_perception::run(&input, frames, !no_pcl)?;
            if json {
                println!("{}", serde_json::to_string(&r).map_err(|e| e.to_string())?);
            } else {
                bench_perception::print(&r);
            }
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::Can {
                    bus,
                    target,
                    samples,
                    json,
                },
        } => {
            let cfg = transport::load_config(
                &target.config_dir().join("transport.toml"),
                target.prefix.as_deref(),
            )
            .map_err(|e| e.to_string())?;
            let report = bench_can::bench_can(bus.as_deref(), &cfg, samples)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", bench_can::render(&report));
            }
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::Grasp {
                    objects,
                    trials,
                    repeat,
                    seed,
                    config,
                    json,
                },
        } => {
            let config = grasp_cmd::load_config(config.as_deref(), None)?;
            let report = grasp_eval::bench_grasp(&objects, trials, repeat, seed, &config)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", grasp_eval::render_bench(&report));
            }
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::Sim {
                    scene,
                    frames,
                    json,
                },
        } => {
            if frames == 0 {
                return Err("--frames must be at least 1".into());
            }
            let scene = scene
                .unwrap_or_else(|| transport::default_config_dir().join("scenes/table_bunny.toml"));
            let r = sim_cmd::bench(&scene, frames)?;
            if json {
                println!("{}", serde_json::to_string(&r).map_err(|e| e.to_string())?);
            } else {
                println!(
                    "{}: {} triangles, {} frames on one thread: {:.1} ms p50, {:.1} ms p99, {:.1} ms max per frame ({} valid points)",
                    r.scene,
                    r.triangles,
                    r.frames,
                    r.frame_p50_ms,
                    r.frame_p99_ms,
                    r.frame_max_ms,
                    r.valid_points
                );
            }
            Ok(())
        }
        Cmd::Arm {
            arm:
                ArmCmd::Fk {
                    joints,
                    config,
                    json,
                },
        } => {
            println!("{}", arm_cmd::fk(&joints, config.as_deref(), json)?);
            Ok(())
        }
        Cmd::Arm {
            arm:
                ArmCmd::Ik {
                    pose,
                    seed,
                    config,
                    json,
                },
        } => {
            println!(
                "{}",
                arm_cmd::ik(&pose, seed.as_deref(), config.as_deref(), json)?
            );
            Ok(())
        }
        Cmd::Arm {
            arm: ArmCmd::Estop { target },
        } => {
            println!("{}", arm_live::estop(&target.transport("cli_arm")?)?);
            Ok(())
        }
        Cmd::Arm {
            arm: ArmCmd::Reset { target },
        } => {
            println!("{}", arm_live::reset(&target.transport("cli_arm")?)?);
            Ok(())
        }
        Cmd::Arm {
            arm: ArmCmd::State { target, json },
        } => {
            println!("{}", arm_live::state(&target.transport("cli_arm")?, json)?);
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::Estop {
                    target,
                    samples,
                    json,
                },
        } => {
            let dir = target.config_dir();
            let cfg = transport::load_config(&dir.join("transport.toml"), target.prefix.as_deref())
                .map_err(|e| e.to_string())?;
            let report = bench_arm::bench_estop(&dir, &cfg, samples)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", bench_arm::render(&report));
            }
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::Ik {
                    samples,
                    seed,
                    json,
                },
        } => {
            let report = bench_ik::run(samples, seed)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", bench_ik::render(&report));
            }
            Ok(())
        }
        Cmd::Bench {
            bench:
                BenchCmd::IpcPeer {
                    mode,
                    endpoint,
                    points,
                    messages,
                },
        } => bench_ipc::run_peer(&mode, &endpoint, points, messages),
    }
}
