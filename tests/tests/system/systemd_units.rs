//! `autodidact install-units` writes units that systemd accepts: `systemd-analyze verify`
//! (Debian's `systemd`) checks every key, the ExecStart binaries and the target's references.

use std::process::Command;

use autodidact_tests::{TempDir, autodidact_json, bin, repo_config_dir};

/// `systemd-analyze`, or `None` (the test skips, unless CI requires it).
fn analyzer() -> Option<&'static str> {
    let found = Command::new("systemd-analyze")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        assert!(
            std::env::var_os("AUTODIDACT_REQUIRE_SYSTEMD").is_none(),
            "systemd-analyze is missing but AUTODIDACT_REQUIRE_SYSTEMD is set"
        );
        eprintln!("skipped: systemd-analyze not installed (Debian package `systemd`)");
        return None;
    }
    Some("systemd-analyze")
}

fn verify(tool: &str, dir: &std::path::Path, units: &[String]) -> std::process::Output {
    Command::new(tool)
        .args(["verify", "--man=no"])
        .args(units.iter().map(|u| dir.join(u)))
        .output()
        .expect("run systemd-analyze")
}

#[test]
fn installed_units_pass_systemd_analyze_verify() {
    let Some(tool) = analyzer() else { return };
    let dir = TempDir::new("systemd_units");
    let units_dir = dir.path().join("units");
    let bin_dir = bin("autodidact").parent().unwrap().to_path_buf();
    let done = autodidact_json(&[
        "install-units",
        "--unit-dir",
        units_dir.to_str().unwrap(),
        "--bin-dir",
        bin_dir.to_str().unwrap(),
        "--config-dir",
        repo_config_dir().to_str().unwrap(),
        "--json",
    ]);
    let units: Vec<String> = done["units"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u.as_str().unwrap().to_string())
        .collect();
    assert_eq!(units.len(), 7, "{done}");
    assert!(units.contains(&"autodidact.target".to_string()));
    assert_eq!(
        done["missing_binaries"].as_array().unwrap().len(),
        0,
        "{done}"
    );
    let o = verify(tool, &units_dir, &units);
    let err = String::from_utf8_lossy(&o.stderr);
    // Unknown keys are only warnings to systemd (exit 0): any output is a failure here.
    assert!(
        o.status.success() && err.trim().is_empty(),
        "systemd-analyze verify: {}\n{err}",
        o.status
    );

    // And the check can fail: a unit whose binary is not there.
    let arm = units_dir.join("autodidact-arm.service");
    let text = std::fs::read_to_string(&arm).unwrap();
    std::fs::write(
        &arm,
        text.replace("autodidact-arm --config", "autodidact-nope --config"),
    )
    .unwrap();
    let o = verify(tool, &units_dir, &["autodidact-arm.service".to_string()]);
    assert!(!o.status.success(), "a missing binary passed verify");
    assert!(String::from_utf8_lossy(&o.stderr).contains("autodidact-nope"));
}

/// What systemd would hear from a `Type=notify` service with a watchdog: a datagram socket
/// as `NOTIFY_SOCKET`, the reconstruction process started on it as systemd starts it.
#[test]
fn a_service_reports_ready_feeds_the_watchdog_and_says_when_it_stops() {
    use std::os::unix::net::UnixDatagram;
    use std::time::{Duration, Instant};

    let dir = TempDir::new("sd_notify");
    let socket = dir.path().join("notify.sock");
    let listener = UnixDatagram::bind(&socket).unwrap();
    listener
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let prefix = autodidact_tests::unique_prefix("sd_notify");
    let mut service = autodidact_tests::ChildGuard::spawn(
        "autodidact-reconstruct",
        Command::new(bin("autodidact-reconstruct"))
            .arg("--config")
            .arg(repo_config_dir().join("reconstruct.toml"))
            .args(["--prefix", &prefix])
            .env("NOTIFY_SOCKET", &socket)
            // 400 ms: fed every 200 ms from the main loop.
            .env("WATCHDOG_USEC", "400000")
            .env_remove("WATCHDOG_PID")
            .stdout(std::process::Stdio::null())
            .stderr(std::fs::File::create(dir.path().join("reconstruct.log")).unwrap()),
    )
    .unwrap();
    let mut heard: Vec<String> = Vec::new();
    let mut buf = [0u8; 4096];
    let listen = |heard: &mut Vec<String>, until: Instant, buf: &mut [u8]| {
        while Instant::now() < until {
            if let Ok(n) = listener.recv(buf) {
                heard.extend(
                    String::from_utf8_lossy(&buf[..n])
                        .lines()
                        .map(str::to_string),
                );
            }
        }
    };
    listen(
        &mut heard,
        Instant::now() + Duration::from_secs(3),
        &mut buf,
    );
    let log = || std::fs::read_to_string(dir.path().join("reconstruct.log")).unwrap_or_default();
    let ready = heard.iter().position(|l| l == "READY=1");
    assert!(ready.is_some(), "no READY=1: {heard:?}\n{}", log());
    assert!(heard.iter().any(|l| l == "STATUS=idle"), "{heard:?}");
    let feeds = heard.iter().filter(|l| *l == "WATCHDOG=1").count();
    // About 15 in 3 s after start-up; well above what a stalled loop would send.
    assert!(feeds >= 5, "{feeds} watchdog feeds in 3 s: {heard:?}");
    assert!(
        heard.iter().position(|l| l == "WATCHDOG=1") > ready,
        "the watchdog was fed before READY=1: {heard:?}"
    );
    // A clean stop says so (systemd does not count it as a failure).
    let status = service
        .terminate(Duration::from_secs(10))
        .expect("stops on SIGTERM");
    assert!(status.success(), "{status}\n{}", log());
    listen(
        &mut heard,
        Instant::now() + Duration::from_millis(300),
        &mut buf,
    );
    assert!(heard.iter().any(|l| l == "STOPPING=1"), "{heard:?}");
    autodidact_tests::remove_prefix_leftovers(&prefix);
}
