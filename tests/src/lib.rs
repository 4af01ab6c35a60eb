//! Support for the workspace-level tests: where the binaries and the shared data are, a
//! unique iceoryx2 prefix and scratch folder per test, config files written for a test.
//!
//! The binaries are the ones `cargo build` put next to this test executable's folder
//! (`target/<profile>/`); the README's test command builds them first.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use shared_types::PointXYZRGB;

pub use process_guard::ChildGuard;

/// `target/<profile>/<name>`, or a panic that says how to build it.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> → target/<profile>/<name>
    let dir = exe.parent().and_then(Path::parent).expect("target dir");
    let path = dir.join(name);
    assert!(
        path.is_file(),
        "{} is missing: build the binaries first (cargo build --workspace --bins)",
        path.display()
    );
    path
}

/// An iceoryx2 prefix no other test (or test run) uses.
pub fn unique_prefix(test: &str) -> String {
    format!("adt_{test}_{}_", std::process::id())
}

/// The shared test data folder: `$AUTODIDACT_DATA_DIR`, else `../shared/data` beside the
/// repository.
pub fn data_dir() -> PathBuf {
    std::env::var_os("AUTODIDACT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"))
}

/// A file of the shared data, or `None` after printing why the test skips.
pub fn data_file(relative: &str) -> Option<PathBuf> {
    let path = data_dir().join(relative);
    if path.is_file() {
        Some(path)
    } else {
        eprintln!(
            "skipping: {} not found (set AUTODIDACT_DATA_DIR to the shared data folder)",
            path.display()
        );
        None
    }
}

/// The repository's `config/` folder.
pub fn repo_config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../config")
}

/// A scratch folder removed when dropped.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("adt_{test}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create scratch folder");
        Self(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes `transport.toml` (shipped iceoryx2 config, `max_points`), `capture.toml` (given
/// whole), an empty `perception.toml` and a copy of the shipped `grasp.toml` into `dir`;
/// returns the capture config path.
pub fn write_configs(dir: &Path, prefix: &str, max_points: u32, capture_toml: &str) -> PathBuf {
    let iox = repo_config_dir().join("iceoryx2.toml");
    std::fs::write(
        dir.join("transport.toml"),
        format!(
            "prefix = \"{prefix}\"\niceoryx2_config = {:?}\n[clouds]\nmax_points = {max_points}\n",
            iox.display().to_string()
        ),
    )
    .expect("write transport.toml");
    let capture = dir.join("capture.toml");
    std::fs::write(&capture, capture_toml).expect("write capture.toml");
    // Perception with its defaults, for `autodidact run`.
    std::fs::write(dir.join("perception.toml"), "").expect("write perception.toml");
    // Grasp with the shipped config (its values are the defaults), for `autodidact run`.
    std::fs::copy(repo_config_dir().join("grasp.toml"), dir.join("grasp.toml"))
        .expect("write grasp.toml");
    capture
}

/// A replay `capture.toml`: top-level keys (pacing) and the `[replay]` section.
pub fn replay_toml(top: &str, replay: &str) -> String {
    format!("backend = \"replay\"\n{top}\n[replay]\n{replay}\n")
}

/// The transport config of a test's `transport.toml`.
pub fn transport_config(dir: &Path) -> shared_types::config::TransportConfig {
    transport::load_config(&dir.join("transport.toml"), None).expect("test transport config")
}

pub use transport::remove_prefix_leftovers;

/// Writes an unorganized cloud of `points` points (x increasing, z = 1 m) to `dir/name`.
pub fn write_synthetic_cloud(
    dir: &Path,
    name: &str,
    points: usize,
    encoding: cloud_io::pcd::Encoding,
) -> PathBuf {
    let path = dir.join(name);
    let cloud = cloud_io::PointCloud::unorganized(
        (0..points)
            .map(|i| PointXYZRGB::new(i as f32 * 1e-3, 0.0, 1.0, 7))
            .collect(),
    );
    cloud_io::pcd::write(&path, &cloud, encoding).expect("write synthetic cloud");
    path
}

/// `replay.source = …` for a `write_configs` body.
pub fn source_line(file: &Path) -> String {
    format!("source = {:?}", file.display().to_string())
}

/// Starts `autodidact-capture --config <config> <extra…>`, its stderr in `dir/capture.log`.
pub fn spawn_capture(dir: &Path, config: &Path, extra: &[&str]) -> ChildGuard {
    let log = std::fs::File::create(dir.join("capture.log")).expect("capture log");
    ChildGuard::spawn(
        "autodidact-capture",
        Command::new(bin("autodidact-capture"))
            .arg("--config")
            .arg(config)
            .args(extra)
            .stdout(Stdio::null())
            .stderr(log),
    )
    .expect("start autodidact-capture")
}

/// Starts service binary `name` (`autodidact-perception`, …) with `--config DIR/CONFIG`, its
/// stderr in `DIR/LOG`; stopped when the guard drops.
pub fn spawn_service(dir: &Path, name: &str, config: &str, log: &str) -> ChildGuard {
    let log = std::fs::File::create(dir.join(log)).expect("service log");
    ChildGuard::spawn(
        name,
        Command::new(bin(name))
            .arg("--config")
            .arg(dir.join(config))
            .stdout(Stdio::null())
            .stderr(log),
    )
    .unwrap_or_else(|e| panic!("start {name}: {e}"))
}

/// A `capture.toml` that simulates `scene` (relative to `config/`) at `rate_hz`.
pub fn sim_capture_toml(scene: &str, rate_hz: f64) -> String {
    format!(
        "backend = \"sim\"\nrate_hz = {rate_hz:?}\n[sim]\nscene = {:?}\n",
        repo_config_dir().join(scene).display().to_string()
    )
}

/// What `spawn_capture` logged.
pub fn capture_log(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("capture.log")).unwrap_or_default()
}

/// Runs capture with a `capture.toml` that must fail; returns its log.
pub fn capture_failure(
    test: &str,
    max_points: u32,
    capture_toml: impl FnOnce(&Path) -> String,
) -> String {
    let dir = TempDir::new(test);
    let prefix = unique_prefix(test);
    let body = capture_toml(dir.path());
    let config = write_configs(dir.path(), &prefix, max_points, &body);
    let mut capture = spawn_capture(dir.path(), &config, &[]);
    let status = capture
        .wait_timeout(Duration::from_secs(30))
        .expect("capture exits by itself");
    let log = capture_log(dir.path());
    assert!(!status.success(), "capture should have failed:\n{log}");
    remove_prefix_leftovers(&prefix);
    log
}

/// Joint speed and acceleration of the fast arm configs (rad/s, rad/s²): about 3× the shipped
/// ones, so a whole grasp-turn-release sequence takes seconds, not half a minute.
pub const FAST_VELOCITY: f64 = 1.5;
pub const FAST_ACCELERATION: f64 = 4.0;

/// The table of `config/scenes/table_arm.toml` (centre and size, m), for the arm's safety
/// envelope.
pub const TABLE_ARM_TABLE: ([f64; 2], [f64; 2]) = ([0.6, -0.2], [0.8, 0.9]);

/// Writes `schunk-sim.toml` and `arm.toml` into `dir` for the emulated modules on `bus`,
/// sped up ([`FAST_VELOCITY`]); `table` replaces the safety envelope's table.
pub fn write_fast_arm_configs(dir: &Path, bus: &str, table: Option<([f64; 2], [f64; 2])>) {
    let mut sim = schunk::emulator::config::SimConfig {
        bus: bus.into(),
        ..Default::default()
    };
    for m in &mut sim.modules {
        if m.name.starts_with("arm_") {
            m.max_velocity = FAST_VELOCITY as f32;
            m.max_acceleration = FAST_ACCELERATION as f32;
        }
    }
    std::fs::write(dir.join("schunk-sim.toml"), toml::to_string(&sim).unwrap()).unwrap();
    let mut arm = arm::config::ArmConfig::default();
    arm.bus.bus = bus.into();
    for j in &mut arm.kinematics.joints {
        j.max_velocity_rad_s = FAST_VELOCITY;
        j.max_acceleration_rad_s2 = FAST_ACCELERATION;
    }
    arm.motion.linear_speed_m_s = 0.25;
    arm.motion.linear_acceleration_m_s2 = 1.0;
    arm.motion.angular_speed_rad_s = 1.5;
    arm.motion.angular_acceleration_rad_s2 = 4.0;
    arm.motion.gripper_speed_m_s = 0.08;
    arm.motion.gripper_close_speed_m_s = 0.03;
    // The tests share the machine with others: the emulator may lag more than a drive would.
    arm.motion.goal_time_s = 3.0;
    if let Some((center, size)) = table {
        arm.safety.table_center_m = center;
        arm.safety.table_size_m = size;
    }
    std::fs::write(dir.join("arm.toml"), toml::to_string(&arm).unwrap()).unwrap();
}

/// Processes (other than this one) whose command line contains every one of `parts`.
pub fn pids_with(parts: &[&str]) -> Vec<i32> {
    let me = std::process::id() as i32;
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<i32>().ok())
        .filter(|&pid| pid != me)
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|c| {
                let line = String::from_utf8_lossy(&c).replace('\0', " ");
                parts.iter().all(|p| line.contains(p))
            })
        })
        .collect()
}

/// Runs `autodidact args…` to completion (at most 300 s), its output through files in a
/// scratch folder of its own (tests run in parallel).
pub fn run_autodidact(args: &[&str]) -> std::process::Output {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static CALLS: AtomicUsize = AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, Ordering::Relaxed);
    let scratch = TempDir::new(&format!("autodidact_call_{call}"));
    let (out, err) = (scratch.path().join("stdout"), scratch.path().join("stderr"));
    let mut child = ChildGuard::spawn(
        "autodidact",
        Command::new(bin("autodidact"))
            .args(args)
            .stdout(std::fs::File::create(&out).expect("stdout file"))
            .stderr(std::fs::File::create(&err).expect("stderr file")),
    )
    .expect("start autodidact");
    let status = child
        .wait_timeout(Duration::from_secs(300))
        .unwrap_or_else(|| panic!("autodidact {args:?} did not finish in 300 s"));
    std::process::Output {
        status,
        stdout: std::fs::read(&out).expect("stdout"),
        stderr: std::fs::read(&err).expect("stderr"),
    }
}

/// [`run_autodidact`], which must succeed and print one JSON value.
pub fn autodidact_json(args: &[&str]) -> serde_json::Value {
    let o = run_autodidact(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8_lossy(&o.stdout);
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

/// Writes the configs of a whole simulated system into `dir`: the shipped run file
/// (`dir/sim.toml`, logs in `dir/logs`) and configs, with the arm sped up, the object slipping
/// ±`slip_deg` at each release, `views` views per object and the supervisor's library in
/// `dir/library` (returned).
pub fn write_sim_system(
    dir: &Path,
    prefix: &str,
    scene: &Path,
    slip_deg: f64,
    views: u32,
) -> PathBuf {
    let capture = format!(
        "backend = \"sim\"\nrate_hz = 10.0\n[sim]\nscene = {:?}\narm_config = {:?}\nrelease_turn_noise_deg = {slip_deg:?}\n",
        scene.display().to_string(),
        dir.join("arm.toml").display().to_string()
    );
    write_configs(dir, prefix, 400_000, &capture);
    write_fast_arm_configs(dir, "shm:arm", Some(TABLE_ARM_TABLE));
    let library = dir.join("library");
    std::fs::write(
        dir.join("supervisor.toml"),
        format!(
            "views = {views}\nmax_retries = 3\nlibrary = {:?}\n[timeouts]\ngrasp_s = 30.0\nretrack_s = 20.0\narm_goal_s = 60.0\nreconstruct_s = 120.0\n",
            library.display().to_string()
        ),
    )
    .expect("write supervisor.toml");
    std::fs::copy(
        repo_config_dir().join("reconstruct.toml"),
        dir.join("reconstruct.toml"),
    )
    .expect("write reconstruct.toml");
    // The shipped run file, with the capture config above (it names the scene).
    let run = std::fs::read_to_string(repo_config_dir().join("sim.toml"))
        .expect("read config/sim.toml")
        .replace("args = [\"--scene\", \"scenes/table_arm.toml\"]\n", "")
        .replace("log_dir = \"../logs\"", "log_dir = \"logs\"");
    assert!(
        !run.contains("--scene"),
        "config/sim.toml changed: update write_sim_system"
    );
    std::fs::write(dir.join("sim.toml"), run).expect("write sim.toml");
    library
}
