//! The systemd units of a robot: one `Type=notify` service per process and the target that
//! starts them in order; `autodidact install-units` writes them, `config/systemd/` holds them
//! as rendered with the default paths (a test keeps the two the same).
//!
//! What the hardening must leave alone, and why:
//! * iceoryx2 keeps its shared memory in `/dev/shm` and its service, node and event files
//!   under `/tmp/iceoryx2/`, and every process of the system must see the same ones: no
//!   `PrivateTmp`, no `PrivateDevices` (a private `/dev` has its own `/dev/shm`), no
//!   `PrivateIPC`, and `RemoveIPC=no` (systemd would otherwise remove the user's IPC objects
//!   when its last process stops). `ProtectSystem=full` rather than `strict`, because
//!   `strict` makes `/tmp` read-only.
//! * The arm talks SocketCAN: `AF_CAN` in its address families, `AF_NETLINK` for the
//!   interface lookup. The capture process opens the Kinect over USB (libusb, udev's
//!   `plugdev` group in Debian's libfreenect rules).
//! * Every process runs as one dedicated user, so the files iceoryx2 creates are shared by
//!   ownership, not by world-writable modes.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Where the installed system lives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnitPaths {
    /// Folder of the `autodidact-*` binaries.
    pub bin_dir: PathBuf,
    /// Folder of the config files (`capture.toml`, …, `transport.toml`).
    pub config_dir: PathBuf,
    /// The dedicated user (and group) every service runs as.
    pub user: String,
    /// Seconds without a watchdog feed before systemd restarts a service.
    pub watchdog_s: u32,
    /// The arm's CAN bus (`autodidact-arm --bus`): a SocketCAN interface, whose device the
    /// arm's unit waits for, or `shm:NAME` for the emulated modules.
    pub can: String,
    /// The capture backend (`autodidact-capture --backend`).
    pub capture_backend: String,
    /// The object library (`autodidact-supervisor --library`), in the state directory.
    pub library: PathBuf,
}

impl Default for UnitPaths {
    fn default() -> Self {
        Self {
            bin_dir: "/usr/local/bin".into(),
            config_dir: "/etc/autodidact".into(),
            user: "autodidact".into(),
            watchdog_s: 10,
            can: "can0".into(),
            capture_backend: "kinect".into(),
            library: "/var/lib/autodidact/library".into(),
        }
    }
}

/// One service of the robot, in start order.
struct ServiceUnit {
    process: &'static str,
    description: &'static str,
    /// Lines added to `[Service]` for this process.
    extra: &'static [&'static str],
}

/// The robot's processes in start order: producers first, so each consumer finds its input
/// (they also wait for it, so order is an optimisation, not a requirement).
const SERVICES: &[ServiceUnit] = &[
    ServiceUnit {
        process: "capture",
        description: "capture (Kinect v1 to camera/points)",
        extra: &[
            "# The Kinect over USB: udev gives plugdev the device (Debian's libfreenect rules).",
            "SupplementaryGroups=plugdev",
            "RestrictAddressFamilies=AF_UNIX AF_NETLINK",
        ],
    },
    ServiceUnit {
        process: "perception",
        description: "perception (preprocessing, segmentation, tracking)",
        extra: &["RestrictAddressFamilies=AF_UNIX"],
    },
    ServiceUnit {
        process: "grasp",
        description: "grasp solver (PG70 top-down antipodal grasps)",
        extra: &["RestrictAddressFamilies=AF_UNIX"],
    },
    ServiceUnit {
        process: "arm",
        description: "arm controller (Schunk modules over SocketCAN)",
        extra: &[
            "# SocketCAN, and netlink to look the interface up.",
            "RestrictAddressFamilies=AF_UNIX AF_CAN AF_NETLINK",
        ],
    },
    ServiceUnit {
        process: "reconstruct",
        description: "reconstruction (registration and mesh of each session)",
        extra: &["RestrictAddressFamilies=AF_UNIX"],
    },
    ServiceUnit {
        process: "supervisor",
        description: "supervisor (the scheduler state machine)",
        extra: &["RestrictAddressFamilies=AF_UNIX"],
    },
];

/// The target's file name.
pub const TARGET: &str = "autodidact.target";

/// The unit file name of a process.
pub fn unit_name(process: &str) -> String {
    format!("autodidact-{process}.service")
}

/// Every unit file (name, text): the services in start order, then the target.
pub fn render_units(paths: &UnitPaths) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (i, s) in SERVICES.iter().enumerate() {
        out.push((unit_name(s.process), render_service(s, i, paths)));
    }
    out.push((TARGET.to_string(), render_target()));
    out
}

fn render_service(s: &ServiceUnit, index: usize, p: &UnitPaths) -> String {
    let mut t = String::new();
    let after: Vec<String> = SERVICES[..index]
        .iter()
        .map(|s| unit_name(s.process))
        .collect();
    let bin = p.bin_dir.join(format!("autodidact-{}", s.process));
    let config = p.config_dir.join(format!("{}.toml", s.process));
    // What differs between the robot and the shipped (simulated) configs is said here, in
    // the unit, so the config files can stay as shipped.
    let (args, device) = match s.process {
        "capture" => (format!(" --backend {}", p.capture_backend), None),
        "arm" => (
            format!(" --bus {}", p.can),
            (!p.can.starts_with("shm:"))
                .then(|| format!("sys-subsystem-net-devices-{}.device", p.can)),
        ),
        "supervisor" => (format!(" --library {}", p.library.display()), None),
        _ => (String::new(), None),
    };
    let _ = writeln!(
        t,
        "# Generated by `autodidact install-units`; see docs/robot.md.\n\
         [Unit]\n\
         Description=Autodidact {}\n\
         Documentation=https://github.com/autodidact-robotics/autodidact/blob/main/docs/robot.md\n\
         PartOf={TARGET}",
        s.description
    );
    let mut after = after;
    if let Some(d) = &device {
        // Up at boot before the arm starts (the interface and its bit rate are the system's).
        let _ = writeln!(t, "Wants={d}");
        after.push(d.clone());
    }
    if !after.is_empty() {
        let _ = writeln!(t, "After={}", after.join(" "));
    }
    let _ = writeln!(
        t,
        "# Restarted at most 5 times in 2 minutes, then left failed for a person to look at.\n\
         StartLimitIntervalSec=120\n\
         StartLimitBurst=5\n\
         \n\
         [Service]\n\
         # READY=1 once its services are open; WATCHDOG=1 from the main loop.\n\
         Type=notify\n\
         NotifyAccess=main\n\
         ExecStart={} --config {}{args}\n\
         WatchdogSec={}s\n\
         Restart=on-failure\n\
         RestartSec=2s\n\
         TimeoutStartSec=90s\n\
         TimeoutStopSec=15s\n\
         User={user}\n\
         Group={user}\n\
         Environment=RUST_LOG=info\n\
         WorkingDirectory={}\n\
         StateDirectory=autodidact\n\
         # iceoryx2: /dev/shm and /tmp/iceoryx2 are shared by every process of the system.\n\
         PrivateTmp=no\n\
         RemoveIPC=no\n\
         ProtectSystem=full\n\
         ProtectHome=yes\n\
         NoNewPrivileges=yes\n\
         CapabilityBoundingSet=\n\
         ProtectKernelTunables=yes\n\
         ProtectKernelModules=yes\n\
         ProtectKernelLogs=yes\n\
         ProtectControlGroups=yes\n\
         ProtectClock=yes\n\
         ProtectHostname=yes\n\
         RestrictNamespaces=yes\n\
         RestrictSUIDSGID=yes\n\
         RestrictRealtime=yes\n\
         LockPersonality=yes\n\
         MemoryDenyWriteExecute=yes\n\
         SystemCallArchitectures=native",
        bin.display(),
        config.display(),
        p.watchdog_s,
        p.config_dir.display(),
        user = p.user,
    );
    for line in s.extra {
        let _ = writeln!(t, "{line}");
    }
    let _ = writeln!(t, "\n[Install]\nWantedBy={TARGET}");
    t
}

fn render_target() -> String {
    let mut t = String::new();
    let units: Vec<String> = SERVICES.iter().map(|s| unit_name(s.process)).collect();
    let _ = writeln!(
        t,
        "# Generated by `autodidact install-units`; see docs/robot.md.\n\
         [Unit]\n\
         Description=Autodidact: every process of the object-learning robot\n\
         Documentation=https://github.com/autodidact-robotics/autodidact/blob/main/docs/robot.md\n\
         Wants={}\n\
         After={}\n\
         \n\
         [Install]\n\
         WantedBy=multi-user.target",
        units.join(" "),
        units.join(" ")
    );
    t
}

/// What `install-units` did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Installed {
    pub unit_dir: PathBuf,
    pub units: Vec<String>,
    pub missing_binaries: Vec<PathBuf>,
}

/// Writes every unit into `unit_dir` (each through a temporary file and a rename, so a
/// running systemd never reads half a unit).
pub fn install_units(unit_dir: &Path, paths: &UnitPaths) -> Result<Installed, String> {
    if paths.user.is_empty() || paths.user.contains(char::is_whitespace) {
        return Err(format!("--user {:?}: not a user name", paths.user));
    }
    for (what, dir) in [
        ("--bin-dir", &paths.bin_dir),
        ("--config-dir", &paths.config_dir),
    ] {
        if !dir.is_absolute() {
            return Err(format!(
                "{what} {}: systemd needs an absolute path",
                dir.display()
            ));
        }
    }
    let paths = &UnitPaths {
        bin_dir: normalized(&paths.bin_dir, "--bin-dir")?,
        config_dir: normalized(&paths.config_dir, "--config-dir")?,
        ..paths.clone()
    };
    if paths.can.is_empty() || paths.can.contains(char::is_whitespace) {
        return Err(format!("--can {:?}: not an interface name", paths.can));
    }
    if !["replay", "sim", "kinect"].contains(&paths.capture_backend.as_str()) {
        return Err(format!(
            "--capture-backend {:?}: replay, sim or kinect",
            paths.capture_backend
        ));
    }
    if !paths.library.is_absolute() {
        return Err(format!(
            "--library {}: systemd needs an absolute path",
            paths.library.display()
        ));
    }
    if paths.watchdog_s < 2 {
        return Err(format!(
            "--watchdog {} s: at least 2 s (the main loops feed it at half the period)",
            paths.watchdog_s
        ));
    }
    std::fs::create_dir_all(unit_dir)
        .map_err(|e| format!("{}: cannot create the folder: {e}", unit_dir.display()))?;
    let mut units = Vec::new();
    for (name, text) in render_units(paths) {
        let path = unit_dir.join(&name);
        let tmp = unit_dir.join(format!(".{name}.tmp"));
        std::fs::write(&tmp, text)
            .and_then(|()| std::fs::rename(&tmp, &path))
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
        units.push(name);
    }
    let missing_binaries = SERVICES
        .iter()
        .map(|s| paths.bin_dir.join(format!("autodidact-{}", s.process)))
        .filter(|b| !b.is_file())
        .collect();
    Ok(Installed {
        unit_dir: unit_dir.to_path_buf(),
        units,
        missing_binaries,
    })
}

/// systemd refuses paths with `.` or `..` in them: the real path when it exists.
fn normalized(dir: &Path, what: &str) -> Result<PathBuf, String> {
    use std::path::Component;
    if dir
        .components()
        .all(|c| matches!(c, Component::RootDir | Component::Normal(_)))
    {
        return Ok(dir.to_path_buf());
    }
    std::fs::canonicalize(dir).map_err(|e| {
        format!(
            "{what} {}: has . or .. in it and cannot be resolved ({e})",
            dir.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_units_are_the_default_rendering() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/systemd");
        for (name, text) in render_units(&UnitPaths::default()) {
            let shipped = std::fs::read_to_string(dir.join(&name))
                .unwrap_or_else(|e| panic!("config/systemd/{name}: {e}"));
            assert_eq!(
                shipped, text,
                "config/systemd/{name} differs from the rendering: \
                 run `autodidact install-units --unit-dir config/systemd`"
            );
        }
    }

    #[test]
    fn services_start_in_order_and_share_iceoryx2() {
        let units = render_units(&UnitPaths::default());
        let arm = &units
            .iter()
            .find(|(n, _)| n == "autodidact-arm.service")
            .unwrap()
            .1;
        assert!(arm.contains("After=autodidact-capture.service autodidact-perception.service"));
        assert!(arm.contains("AF_CAN"));
        assert!(arm.contains("--bus can0\n"));
        assert!(arm.contains("Wants=sys-subsystem-net-devices-can0.device"));
        let unit = |name: &str| &units.iter().find(|(n, _)| n == name).unwrap().1;
        assert!(unit("autodidact-capture.service").contains("--backend kinect\n"));
        assert!(
            unit("autodidact-supervisor.service")
                .contains("--library /var/lib/autodidact/library\n")
        );
        // The emulated modules have no device to wait for.
        let shm = render_units(&UnitPaths {
            can: "shm:arm".into(),
            ..Default::default()
        });
        let arm = &shm
            .iter()
            .find(|(n, _)| n == "autodidact-arm.service")
            .unwrap()
            .1;
        assert!(arm.contains("--bus shm:arm\n") && !arm.contains("net-devices"));
        for (name, text) in &units[..units.len() - 1] {
            for line in [
                "Type=notify",
                "PrivateTmp=no",
                "RemoveIPC=no",
                "Restart=on-failure",
            ] {
                assert!(text.contains(line), "{name}: {line}");
            }
            assert!(!text.contains("PrivateDevices"), "{name}");
        }
        let target = &units.last().unwrap().1;
        assert!(target.contains("Wants=autodidact-capture.service"));
    }

    #[test]
    fn bad_install_paths_are_refused() {
        let dir = std::env::temp_dir().join(format!("units-{}", std::process::id()));
        let relative = UnitPaths {
            bin_dir: "target/release".into(),
            ..Default::default()
        };
        let e = install_units(&dir, &relative).unwrap_err();
        assert!(e.contains("--bin-dir target/release"), "{e}");
        let user = UnitPaths {
            user: "a b".into(),
            ..Default::default()
        };
        assert!(install_units(&dir, &user).unwrap_err().contains("--user"));
        assert!(!dir.exists());
    }
}
