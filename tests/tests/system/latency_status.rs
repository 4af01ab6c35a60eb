//! Looking at a running system: `autodidact latency --sim` measures every stage of a short
//! simulated run, `autodidact status` tells a live process from a killed one.

use std::time::{Duration, Instant};

use autodidact_tests::*;

#[test]
fn latency_sim_reports_every_stage_and_writes_a_trace() {
    let dir = TempDir::new("latency_sim");
    let prefix = unique_prefix("latency_sim");
    let scene = repo_config_dir().join("scenes/table_arm.toml");
    write_sim_system(dir.path(), &prefix, &scene, 0.0, 8);
    let trace = dir.path().join("trace.json");
    let report = autodidact_json(&[
        "latency",
        "--sim",
        "--run-config",
        dir.path().join("sim.toml").to_str().unwrap(),
        "--prefix",
        &prefix,
        "--frames",
        "20",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
    ]);
    let rows = report["rows"].as_array().unwrap();
    let row = |name: &str| {
        rows.iter()
            .find(|r| r["name"] == name)
            .unwrap_or_else(|| panic!("no row {name:?}: {report:#}"))
    };
    for stage in ["capture", "perception", "grasp", "supervisor", "arm"] {
        let r = row(stage);
        assert!(r["count"].as_u64().unwrap() >= 1, "{r}");
        assert!(r["p50_ms"].as_f64().unwrap() > 0.0, "{r}");
    }
    let grasp = row("end to end: capture → grasp pose");
    assert!(grasp["count"].as_u64().unwrap() >= 20, "{grasp}");
    let arm = row("end to end: capture → arm command");
    assert!(arm["count"].as_u64().unwrap() >= 1, "{arm}");
    // End to end covers the stages it passes.
    let p50 = |r: &serde_json::Value| r["p50_ms"].as_f64().unwrap();
    assert!(p50(grasp) >= p50(row("perception")), "{report:#}");
    assert!(p50(row("capture → perception")) >= 0.0);
    // The trace: Chrome JSON, a lane per process, a slice per stage passage.
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&trace).unwrap()).unwrap();
    let events = t["traceEvents"].as_array().unwrap();
    assert_eq!(
        events.iter().filter(|e| e["ph"] == "X").count() as u64,
        report["trace_spans"].as_u64().unwrap()
    );
    for lane in ["capture", "perception", "grasp", "supervisor", "arm"] {
        assert!(
            events
                .iter()
                .any(|e| e["ph"] == "M" && e["args"]["name"] == lane),
            "no lane {lane}"
        );
    }
    // `latency --sim` stopped what it started.
    assert!(pids_with(&[&prefix]).is_empty(), "processes left behind");
}

fn status(dir: &std::path::Path) -> serde_json::Value {
    autodidact_json(&["status", "--config-dir", dir.to_str().unwrap(), "--json"])
}

fn process<'a>(s: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["process"] == name)
        .unwrap_or_else(|| panic!("no {name}: {s:#}"))
}

#[test]
fn status_shows_live_processes_and_a_killed_one_as_dead() {
    let dir = TempDir::new("status_killed");
    let prefix = unique_prefix("status_killed");
    let config = write_configs(
        dir.path(),
        &prefix,
        400_000,
        &format!(
            "{}arm_config = \"\"\n",
            sim_capture_toml("scenes/table_primitives.toml", 10.0)
        ),
    );
    let _capture = spawn_capture(dir.path(), &config, &[]);
    let mut perception = spawn_service(
        dir.path(),
        "autodidact-perception",
        "perception.toml",
        "perception.log",
    );
    let deadline = Instant::now() + Duration::from_secs(60);
    let s = loop {
        let s = status(dir.path());
        let p = process(&s, "perception");
        if process(&s, "capture")["alive"] == true
            && p["alive"] == true
            && p["output_hz"].as_f64().unwrap_or(0.0) > 0.0
        {
            break s;
        }
        assert!(
            Instant::now() < deadline,
            "capture and perception not both alive and busy in 60 s: {s:#}\n{}",
            std::fs::read_to_string(dir.path().join("perception.log")).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(500));
    };
    let p = process(&s, "perception");
    assert_eq!(p["pid"].as_u64().unwrap(), u64::from(perception.pid()));
    assert_eq!(p["status"], "alive");
    assert_eq!(p["ready"], true);
    assert!(p["state"].as_str().unwrap().contains("frame"), "{p}");
    // Never started: listed, not alive.
    assert_eq!(process(&s, "arm")["status"], "not running");

    perception.kill_hard();
    let s = status(dir.path());
    let p = process(&s, "perception");
    assert_eq!(p["alive"], false, "{s:#}");
    // `dead` while its node is left; a live peer (capture, which it subscribed to) removes a
    // dead node's resources within a frame or so, and from then on it is `not running`.
    assert!(
        p["status"] == "dead" || p["status"] == "not running",
        "{s:#}"
    );
    assert_eq!(process(&s, "capture")["alive"], true, "{s:#}");
    // The text table says it too.
    let o = run_autodidact(&["status", "--config-dir", dir.path().to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("perception"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        line.contains("dead") || line.contains("not running"),
        "{text}"
    );
    assert!(
        text.lines()
            .any(|l| l.starts_with("capture") && l.contains("alive")),
        "{text}"
    );
    drop(_capture);
    remove_prefix_leftovers(&prefix);
}
