//! `autodidact record` → replay through the capture process → the same perception and grasp
//! results, bit for bit: a recorded session is a test case.
//!
//! A live simulated session (capture, perception, grasp) is recorded; its camera frames are
//! replayed by `autodidact-capture --source RECORDING` (base frame, recorded timing) into a
//! fresh perception and grasp, recorded again, and every frame both runs processed is
//! compared: the objects, the tracked object's header and clouds, the grasp. Only times and
//! sequence numbers may differ.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use autodidact_tests::*;
use serde_json::Value;

const FRAMES: u64 = 12;

/// The lines of a recording's `.jsonl`.
fn lines(rec: &Path, file: &str) -> Vec<Value> {
    std::fs::read_to_string(rec.join(file))
        .unwrap_or_else(|e| panic!("{}: {e}", rec.join(file).display()))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Capture stamp → camera sequence, per run (stamps are the run's own clock).
fn frames(rec: &Path) -> BTreeMap<u64, u64> {
    lines(rec, "camera_points.jsonl")
        .iter()
        .map(|l| {
            (
                l["message"]["capture_stamp_ns"].as_u64().unwrap(),
                l["message"]["sequence"].as_u64().unwrap(),
            )
        })
        .collect()
}

/// Removes what may differ between runs: times, sequence numbers, stamps.
fn strip(v: &mut Value) {
    if let Value::Object(m) = v {
        for key in [
            "trace",
            "stamps",
            "sequence",
            "capture_stamp_ns",
            "origin_stamp_ns",
            "last_seen_ns",
            "compute_time_ns",
        ] {
            m.remove(key);
        }
        for (_, x) in m.iter_mut() {
            strip(x);
        }
    }
}

/// Per camera frame, the stripped messages of `file` (the frame found by `stamp`).
fn by_frame(rec: &Path, file: &str, stamp: &[&str]) -> BTreeMap<u64, Vec<Value>> {
    let f = frames(rec);
    let mut out: BTreeMap<u64, Vec<Value>> = BTreeMap::new();
    for l in lines(rec, file) {
        let mut m = l["message"].clone();
        let s = stamp.iter().fold(&m, |v, k| &v[*k]).as_u64().unwrap();
        let Some(&frame) = f.get(&s) else { continue };
        strip(&mut m);
        if let Some(file) = l["file"].as_str() {
            // The clouds themselves, bit for bit (the file's header carries the sensor pose).
            let cloud = cloud_io::read_cloud(&rec.join(file)).unwrap();
            let bits: Vec<u32> = cloud
                .points
                .iter()
                .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits(), p.rgb])
                .collect();
            m["points_bits_hash"] = Value::from(fnv(&bits));
            m["points"] = Value::from(cloud.points.len());
        }
        out.entry(frame).or_default().push(m);
    }
    out
}

fn fnv(words: &[u32]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for w in words {
        for b in w.to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x100000001b3);
        }
    }
    h
}

fn record(dir: &Path, out: &Path) -> ChildGuard {
    ChildGuard::spawn(
        "autodidact record",
        Command::new(bin("autodidact"))
            .args(["record", "--config-dir"])
            .arg(dir)
            .arg("--out")
            .arg(out)
            .args([
                "--frames",
                &FRAMES.to_string(),
                "--linger",
                "2",
                "--duration",
                "120",
                "--json",
            ])
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(dir.join("record.log")).unwrap()),
    )
    .unwrap()
}

/// Runs perception and grasp behind a capture config; records FRAMES frames into `out`.
fn session(dir: &Path, capture_toml: &str, out: &Path) {
    let config = write_configs(dir, &unique_prefix_of(dir), 400_000, capture_toml);
    let mut rec = record(dir, out);
    let _perception = spawn_service(
        dir,
        "autodidact-perception",
        "perception.toml",
        "perception.log",
    );
    let _grasp = spawn_service(dir, "autodidact-grasp", "grasp.toml", "grasp.log");
    let mut capture = spawn_capture(dir, &config, &[]);
    let status = rec
        .wait_timeout(Duration::from_secs(150))
        .expect("record ends after its frames");
    let log = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap_or_default();
    assert!(
        status.success(),
        "record failed:\n{}\ncapture:\n{}",
        log("record.log"),
        capture_log(dir)
    );
    capture.terminate(Duration::from_secs(5));
}

/// The prefix of a session folder (each session has its own).
fn unique_prefix_of(dir: &Path) -> String {
    unique_prefix(&dir.file_name().unwrap().to_string_lossy())
}

#[test]
fn a_replayed_recording_gives_the_same_perception_and_grasps_bit_for_bit() {
    let live_dir = TempDir::new("rr_live");
    let replay_dir = TempDir::new("rr_replay");
    let live = live_dir.path().join("recording");
    let replayed = replay_dir.path().join("recording");
    let scene = repo_config_dir().join("scenes/table_primitives.toml");
    session(
        live_dir.path(),
        &format!(
            "backend = \"sim\"\nrate_hz = 5.0\nmax_frames = {FRAMES}\nwait_for_subscribers = 2\n[sim]\nscene = {:?}\narm_config = \"\"\n",
            scene.display().to_string()
        ),
        &live,
    );
    session(
        replay_dir.path(),
        &format!(
            "backend = \"replay\"\nwait_for_subscribers = 2\n[replay]\nsource = {:?}\n",
            live.display().to_string()
        ),
        &replayed,
    );
    let meta: Value =
        serde_json::from_str(&std::fs::read_to_string(replayed.join("recording.json")).unwrap())
            .unwrap();
    assert_eq!(meta["complete"], true, "{meta}");

    // Recorded timing: the replay's frames as far apart as the live ones (5 Hz).
    let span = |rec: &Path| {
        let l = lines(rec, "camera_points.jsonl");
        let t = |i: usize| l[i]["message"]["capture_stamp_ns"].as_u64().unwrap() as f64 / 1e9;
        (l.len(), t(l.len() - 1) - t(0))
    };
    let ((n_live, s_live), (n_replay, s_replay)) = (span(&live), span(&replayed));
    assert_eq!(n_live as u64, FRAMES);
    assert_eq!(n_replay, n_live, "the replay sent every recorded frame");
    assert!(
        (s_replay - s_live).abs() < 0.25 * s_live,
        "replayed over {s_replay:.2} s, recorded over {s_live:.2} s"
    );

    // Results per frame. Perception's tracker carries state from frame to frame: compare the
    // frames both runs processed, up to the first one either skipped.
    let objects = (
        by_frame(
            &live,
            "perception_objects.jsonl",
            &["trace", "capture_stamp_ns"],
        ),
        by_frame(
            &replayed,
            "perception_objects.jsonl",
            &["trace", "capture_stamp_ns"],
        ),
    );
    let tracked = (
        by_frame(
            &live,
            "perception_tracked.jsonl",
            &["cloud", "capture_stamp_ns"],
        ),
        by_frame(
            &replayed,
            "perception_tracked.jsonl",
            &["cloud", "capture_stamp_ns"],
        ),
    );
    let grasps = (
        by_frame(&live, "grasp_pose.jsonl", &["trace", "capture_stamp_ns"]),
        by_frame(
            &replayed,
            "grasp_pose.jsonl",
            &["trace", "capture_stamp_ns"],
        ),
    );
    let mut compared = 0;
    let mut grasps_compared = 0;
    for frame in 0..FRAMES {
        let (Some(a), Some(b)) = (objects.0.get(&frame), objects.1.get(&frame)) else {
            break;
        };
        assert_eq!(a, b, "frame {frame}: perception/objects differ");
        assert_eq!(
            tracked.0.get(&frame),
            tracked.1.get(&frame),
            "frame {frame}: perception/tracked differs"
        );
        if let (Some(a), Some(b)) = (grasps.0.get(&frame), grasps.1.get(&frame)) {
            assert_eq!(a, b, "frame {frame}: grasp/pose differs");
            grasps_compared += 1;
        }
        compared += 1;
    }
    assert!(
        compared >= 8,
        "only {compared} frames processed by both runs (live {:?}, replay {:?})",
        objects.0.keys().collect::<Vec<_>>(),
        objects.1.keys().collect::<Vec<_>>()
    );
    assert!(grasps_compared >= 5, "{grasps_compared} grasps compared");
    eprintln!(
        "record/replay: {compared} of {FRAMES} frames and {grasps_compared} grasps identical; \
         recorded over {s_live:.2} s, replayed over {s_replay:.2} s"
    );
}
