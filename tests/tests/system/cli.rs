//! The `autodidact` command against a live system: services, hz, run, bench ipc.

use std::path::Path;
use std::process::Command;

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

/// Runs `autodidact args…` (which must succeed); returns stdout.
fn autodidact(args: &[&str]) -> String {
    let o = run_autodidact(args);
    assert!(
        o.status.success(),
        "autodidact {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).expect("UTF-8 output")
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
fn run_starts_the_listed_processes_and_stops_them() {
    let (dir, prefix) = synthetic_system("cli_run", 1000);
    std::fs::write(
        dir.path().join("sim.toml"),
        "[run]\nmodels = 0\nlog_dir = \"logs\"\n\n[[process]]\nname = \"capture\"\nbinary = \"autodidact-capture\"\nconfig = \"capture.toml\"\n\n[[process]]\nname = \"perception\"\nbinary = \"autodidact-perception\"\nconfig = \"perception.toml\"\n",
    )
    .unwrap();
    let config_dir = dir.path().to_str().unwrap().to_string();
    let out = autodidact(&[
        "run",
        "--config-dir",
        &config_dir,
        "--duration",
        "3",
        "--json",
    ]);
    let events = json_lines(&out);
    let started: Vec<_> = events
        .iter()
        .filter(|e| e["event"] == "started")
        .map(|e| e["process"].as_str().unwrap())
        .collect();
    assert_eq!(started, ["capture", "perception"], "{out}");
    assert!(
        events
            .iter()
            .any(|e| e["event"] == "status" && e["frames"].as_u64().unwrap() > 0),
        "no frames seen\n{out}"
    );
    let summary = events.last().unwrap();
    assert_eq!(summary["event"], "summary", "{out}");
    assert_eq!(summary["stopped_by"], "duration");
    assert!(summary["models"].as_array().unwrap().is_empty());
    assert!(dir.path().join("logs/capture.log").is_file());
    assert!(pids_with(&[&prefix]).is_empty(), "processes left after run");
    remove_prefix_leftovers(&prefix);
}

#[test]
fn run_refuses_a_bad_run_file_with_the_key() {
    let dir = TempDir::new("cli_run_bad");
    let file = dir.path().join("sim.toml");
    std::fs::write(
        &file,
        "[[process]]\nname = \"a\"\nbinary = \"autodidact-nope\"\n",
    )
    .unwrap();
    let out = Command::new(bin("autodidact"))
        .args(["run", "--config"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("autodidact-nope not found"), "{err}");
    std::fs::write(
        &file,
        "[run]\nmodels = -1\n[[process]]\nname = \"a\"\nbinary = \"b\"\n",
    )
    .unwrap();
    let out = Command::new(bin("autodidact"))
        .args(["run", "--config"])
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("run.models"), "{err}");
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

#[test]
fn sim_render_writes_a_labelled_base_frame_cloud_and_sim_truth_the_meshes() {
    let dir = TempDir::new("cli_sim");
    let scene_file = repo_config_dir().join("scenes/table_primitives.toml");
    let scene = sim::scene::load_scene(&scene_file).unwrap();
    let scene_arg = scene_file.to_str().unwrap();
    let pcd = dir.path().join("frame.pcd");
    autodidact(&[
        "sim",
        "render",
        "--scene",
        scene_arg,
        "--out",
        pcd.to_str().unwrap(),
        "--labels",
    ]);
    let cloud = cloud_io::pcd::read(&pcd).unwrap();
    assert_eq!((cloud.width, cloud.height), (640, 480));
    let labels = cloud.labels.as_ref().expect("label field");
    for o in &scene.objects {
        assert!(
            labels.iter().filter(|l| **l == u32::from(o.label)).count() > 300,
            "{}",
            o.name
        );
    }
    // Base frame: the table top is horizontal at its height.
    let table = cloud
        .points
        .iter()
        .zip(labels)
        .filter(|(p, l)| **l == 0 && p.is_finite() && (p.z - scene.table.top_z_m).abs() < 0.01)
        .count();
    assert!(table > 50_000, "{table}");

    let ply = dir.path().join("truth.ply");
    autodidact(&[
        "sim",
        "truth",
        "--scene",
        scene_arg,
        "--out",
        ply.to_str().unwrap(),
    ]);
    let mesh = cloud_io::read_mesh(&ply).unwrap();
    let triangles: usize = scene.objects.iter().map(|o| o.mesh.triangles.len()).sum();
    assert_eq!(mesh.triangles.len(), triangles);
}

#[test]
fn sim_render_refuses_a_bad_scene_naming_it() {
    let dir = TempDir::new("cli_sim_bad");
    let scene = dir.path().join("bad.toml");
    std::fs::write(
        &scene,
        "[[objects]]\nname = \"x\"\nprimitive = { kind = \"sphere\" }\nposition_m = [0.9, 0.0]\n",
    )
    .unwrap();
    let out = Command::new(bin("autodidact"))
        .args(["sim", "render", "--scene", scene.to_str().unwrap(), "--out"])
        .arg(dir.path().join("x.pcd"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("sphere"), "{err}");
    assert!(!dir.path().join("x.pcd").exists());
}

/// `autodidact segment IN --out OUT --json`: the parsed report and its text.
fn segment_json(input: &std::path::Path, out: &std::path::Path) -> (serde_json::Value, String) {
    let json = autodidact(&[
        "segment",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let v = serde_json::from_str(&json).unwrap_or_else(|e| panic!("{e}: {json}"));
    (v, json)
}

#[test]
fn segment_labels_every_point_of_a_sensor_pcd_and_reports_objects_and_stage_times() {
    let Some(input) = data_file("mosd/learn0.pcd") else {
        return;
    };
    let dir = TempDir::new("cli_segment");
    let out = dir.path().join("labels.pcd");
    let (v, json) = segment_json(&input, &out);
    let objects = v["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 2, "{json}");
    assert_eq!(objects[0]["label"], 1);
    for key in ["centroid_m", "bbox_min_m", "bbox_max_m", "points"] {
        assert!(!objects[0][key].is_null(), "{key}: {json}");
    }
    for stage in [
        "downsample_ms",
        "outliers_ms",
        "smoothing_ms",
        "plane_ms",
        "clusters_ms",
        "splits_ms",
        "total_ms",
    ] {
        assert!(v["times_ms"][stage].as_f64().unwrap() >= 0.0, "{stage}");
    }
    let raw = cloud_io::pcd::read(&input).unwrap();
    let labelled = cloud_io::pcd::read(&out).unwrap();
    assert_eq!((labelled.width, labelled.height), (raw.width, raw.height));
    assert!(
        labelled
            .points
            .iter()
            .zip(&raw.points)
            .all(|(a, b)| a.bits_eq(b)),
        "same points, same order"
    );
    let labels = labelled.labels.unwrap();
    let first = labels.iter().filter(|l| **l == 1).count() as u64;
    let second = labels.iter().filter(|l| **l == 2).count() as u64;
    assert_eq!(first, objects[0]["points"].as_u64().unwrap());
    assert!(first >= second && second > 0);
    assert!(labels.iter().all(|l| *l <= 2));
}

#[test]
fn segment_takes_a_sensor_pcd_with_a_rotated_viewpoint_as_camera_frame() {
    // PCL's mug scene says VIEWPOINT 0 0 0 0 1 0 0: the sensor at the origin, turned; it is
    // still the sensor's own frame, and with the defaults the mug must come out.
    let Some(input) = data_file("table_scene_mug_stereo_textured.pcd") else {
        return;
    };
    let dir = TempDir::new("cli_segment_mug");
    let (v, json) = segment_json(&input, &dir.path().join("labels.pcd"));
    assert!(v["frame"].as_str().unwrap().starts_with("camera"), "{json}");
    let objects = v["objects"].as_array().unwrap();
    assert!(
        objects
            .iter()
            .any(|o| (10_000..=22_000).contains(&o["points"].as_u64().unwrap())),
        "no mug-sized object: {json}"
    );
}
