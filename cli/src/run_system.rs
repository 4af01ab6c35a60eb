//! `autodidact run`: starts the system's processes and shows what flows.
//!
//! Today the system is the capture process (replaying the configured recordings, or the
//! simulator with `--scene`), the perception process and the grasp process; later issues add
//! arm, supervisor and reconstruction here, each as its own process, the way systemd starts
//! them on the robot.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use shared_types::services::CAMERA_POINTS;
use transport::Transport;

use crate::inspect::{HzOptions, HzSummary, hz};
use process_guard::{ChildGuard, sibling_binary};

pub struct RunOptions {
    pub config_dir: PathBuf,
    pub prefix: Option<String>,
    pub duration: Option<Duration>,
    pub json: bool,
    /// Simulate this scene instead of the configured backend.
    pub scene: Option<PathBuf>,
}

/// Starts the processes, prints `hz` of `camera/points` until `duration` or Ctrl-C (watch
/// `autodidact hz perception/tracked` beside it), stops them.
pub fn run_system(opts: &RunOptions) -> Result<HzSummary, String> {
    let transport_file = opts.config_dir.join("transport.toml");
    let transport_cfg = transport::load_config(&transport_file, opts.prefix.as_deref())
        .map_err(|e| e.to_string())?;
    let capture_exe = sibling_binary("autodidact-capture")?;
    let mut capture = spawn_service(
        &capture_exe,
        &opts.config_dir.join("capture.toml"),
        &transport_file,
        &transport_cfg.prefix,
        opts.scene.as_deref(),
    )?;
    let perception_exe = sibling_binary("autodidact-perception")?;
    let mut perception = spawn_service(
        &perception_exe,
        &opts.config_dir.join("perception.toml"),
        &transport_file,
        &transport_cfg.prefix,
        None,
    )?;
    let grasp_exe = sibling_binary("autodidact-grasp")?;
    let mut grasp = spawn_service(
        &grasp_exe,
        &opts.config_dir.join("grasp.toml"),
        &transport_file,
        &transport_cfg.prefix,
        None,
    )?;
    let t = Transport::open("run", &transport_cfg).map_err(|e| e.to_string())?;
    let result = hz(
        &t,
        CAMERA_POINTS,
        &HzOptions {
            window: Duration::from_secs(1),
            duration: opts.duration,
            count: None,
            json: opts.json,
            wait: Duration::from_secs(20),
        },
    );
    for (name, child) in [
        ("autodidact-capture", &mut capture),
        ("autodidact-perception", &mut perception),
        ("autodidact-grasp", &mut grasp),
    ] {
        if let Ok(Some(status)) = child.try_wait()
            && !status.success()
        {
            return Err(format!("{name} stopped: {status} (its error is above)"));
        }
    }
    grasp.terminate(Duration::from_secs(5));
    perception.terminate(Duration::from_secs(5));
    capture.terminate(Duration::from_secs(5));
    result
}

fn spawn_service(
    exe: &Path,
    config: &Path,
    transport: &Path,
    prefix: &str,
    scene: Option<&Path>,
) -> Result<ChildGuard, String> {
    let name = exe
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    ChildGuard::spawn(
        &name,
        Command::new(exe)
            .arg("--config")
            .arg(config)
            .arg("--transport")
            .arg(transport)
            .args(["--prefix", prefix])
            .args(
                scene
                    .map(|s| [std::ffi::OsStr::new("--scene"), s.as_os_str()])
                    .into_iter()
                    .flatten(),
            ),
    )
    .map_err(|e| e.to_string())
}
