//! The `autodidact` command against a live system: services, hz, run, bench ipc.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use autodidact_tests::*;

fn synthetic_system(test: &str, points: usize) -> (TempDir, String) {
    let dir = TempDir::new(test);
    let prefix = unique_prefix(test);
    let file = write_synthetic_cloud(
        dir.path(),
        "frame.pcd",
        points,
        cloud_io::pcd::Encoding::BinaryCompressed,
    );
    write_configs(
        dir.path(),
        &prefix,
        points as u32,
        &replay_toml(
            "rate_hz = 40.0",
            &format!("{}\nloop = true", source_line(&file)),
        ),
    );
    (dir, prefix)
}

fn start_capture(dir: &Path) -> ChildGuard {
    spawn_capture(dir, &dir.join("capture.toml"), &[])
}

/// Runs `autodidact args…` with a watchdog; returns stdout. Output goes through files, not
/// pipes, so a chatty command cannot block on a full pipe while we wait for it.
fn autodidact(args: &[&str]) -> String {
    let scratch = TempDir::new(&format!(
        "cli_out_{}",
        args.join("_").replace(['/', '.'], "")
    ));
    let (out, err) = (scratch.path().join("stdout"), scratch.path().join("stderr"));
    let mut child = ChildGuard::spawn(
        "autodidact",
        Command::new(bin("autodidact"))
            .args(args)
            .stdout(std::fs::File::create(&out).unwrap())
            .stderr(std::fs::File::create(&err).unwrap()),
    )
    .unwrap();
    let status = child
        .wait_timeout(Duration::from_secs(120))
        .expect("autodidact finishes");
    assert!(
        status.success(),
        "autodidact {args:?} failed: {}",
        std::fs::read_to_string(&err).unwrap_or_default()
    );
    std::fs::read_to_string(&out).unwrap()
}

fn json_lines(out: &str) -> Vec<serde_json::Value> {
    out.lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

#[test]
fn services_lists_the_capture_service_and_node() {
    let (dir, prefix) = synthetic_system("cli_services", 300);
    let config_dir = dir.path().to_str().unwrap().to_string();
    let _capture = start_capture(dir.path());
    // hz first: it waits until the capture process has created its service.
    autodidact(&[
        "hz",
        "camera/points",
        "--config-dir",
        &config_dir,
        "--count",
        "1",
    ]);
    let out = autodidact(&["services", "--config-dir", &config_dir, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["prefix"], prefix.as_str());
    let services = v["services"].as_array().unwrap();
    let cloud = services
        .iter()
        .find(|s| s["name"] == "camera/points" && s["pattern"] == "publish_subscribe")
        .unwrap_or_else(|| panic!("{out}"));
    assert_eq!(cloud["payload_type"], "autodidact::PointXYZRGB");
    assert_eq!(cloud["user_header_type"], "autodidact::CloudHeader");
    assert!(
        cloud["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|n| n == "capture"),
        "{out}"
    );
    let nodes = v["nodes"].as_array().unwrap();
    assert!(
        nodes
            .iter()
            .any(|n| n["name"] == "capture" && n["state"] == "alive"),
        "{out}"
    );
    drop(_capture);
    remove_prefix_leftovers(&prefix);
}

#[test]
fn hz_reports_rate_and_size_of_a_live_cloud_service() {
    let (dir, prefix) = synthetic_system("cli_hz", 2000);
    let config_dir = dir.path().to_str().unwrap().to_string();
    let _capture = start_capture(dir.path());
    let out = autodidact(&[
        "hz",
        "camera/points",
        "--config-dir",
        &config_dir,
        "--window",
        "0.5",
        "--duration",
        "2.5",
        "--json",
    ]);
    let windows = json_lines(&out);
    assert!(!windows.is_empty(), "{out}");
    let busy: Vec<_> = windows
        .iter()
        .filter(|w| w["messages"].as_u64().unwrap() > 0)
        .collect();
    assert!(!busy.is_empty(), "{out}");
    for w in busy {
        assert_eq!(w["service"], "camera/points");
        assert_eq!(w["points"], 2000);
        assert_eq!(w["bytes"], 32000);
        assert_eq!(w["width"], 2000);
        assert_eq!(w["height"], 1);
        assert!(w["rate_hz"].as_f64().unwrap() > 0.0);
    }
    drop(_capture);
    remove_prefix_leftovers(&prefix);
}

#[test]
fn run_starts_capture_and_shows_the_clouds() {
    let (dir, prefix) = synthetic_system("cli_run", 1000);
    let config_dir = dir.path().to_str().unwrap().to_string();
    let out = autodidact(&[
        "run",
        "--config-dir",
        &config_dir,
        "--duration",
        "2",
        "--json",
    ]);
    let windows = json_lines(&out);
    assert!(
        windows
            .iter()
            .any(|w| w["messages"].as_u64().unwrap() > 0 && w["points"] == 1000),
        "{out}"
    );
    remove_prefix_leftovers(&prefix);
}

#[test]
fn bench_ipc_prints_the_documented_json() {
    let out = autodidact(&[
        "bench",
        "ipc",
        "--points",
        "2000",
        "--messages",
        "25",
        "--rate",
        "0",
        "--json",
    ]);
    let v = &json_lines(&out)[0];
    assert_eq!(v["points"], 2000);
    for path in ["zero_copy", "uds"] {
        for key in [
            "recv_p50_us",
            "recv_p99_us",
            "recv_max_us",
            "done_p50_us",
            "done_p99_us",
            "done_max_us",
            "msgs_per_s",
        ] {
            let x = v[path][key]
                .as_f64()
                .unwrap_or_else(|| panic!("{path}.{key} missing: {out}"));
            assert!(x.is_finite() && x >= 0.0, "{path}.{key} = {x}");
        }
        assert_eq!(v[path]["received"], 25, "{out}");
        assert!(
            v[path]["recv_p50_us"].as_f64().unwrap() <= v[path]["done_p50_us"].as_f64().unwrap()
        );
    }
}
