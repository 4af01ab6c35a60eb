//! The autonomous loop without reconstruction: the simulated Kinect, perception, grasp, the
//! arm on the emulated modules and the supervisor, as processes. The supervisor finds the
//! block of `table_arm.toml`, runs the first manipulation, stores view 1 — and is killed; the
//! restarted supervisor resumes the session: turns the block by 2π/3, stores view 2, turns it
//! again, stores view 3. The session folder holds the three views with the manifest complete.

use std::time::{Duration, Instant};

use arm::config::ArmConfig;
use autodidact_tests::*;
use schunk::emulator::config::SimConfig;

const FAST_VELOCITY: f64 = 1.5;
const FAST_ACCELERATION: f64 = 4.0;

fn write_arm_configs(dir: &std::path::Path) {
    let mut sim = SimConfig::default();
    for m in &mut sim.modules {
        if m.name.starts_with("arm_") {
            m.max_velocity = FAST_VELOCITY as f32;
            m.max_acceleration = FAST_ACCELERATION as f32;
        }
    }
    std::fs::write(dir.join("schunk-sim.toml"), toml::to_string(&sim).unwrap()).unwrap();
    let mut arm = ArmConfig::default();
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
    arm.motion.goal_time_s = 3.0;
    // The table of table_arm.toml.
    arm.safety.table_center_m = [0.6, -0.2];
    arm.safety.table_size_m = [0.8, 0.9];
    std::fs::write(dir.join("arm.toml"), toml::to_string(&arm).unwrap()).unwrap();
}

fn manifest(library: &std::path::Path) -> Option<serde_json::Value> {
    let sessions = std::fs::read_dir(library.join("sessions")).ok()?;
    let dir = sessions.filter_map(|e| e.ok()).map(|e| e.path()).max()?;
    let text = std::fs::read_to_string(dir.join("manifest.json")).ok()?;
    let mut v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["dir"] = serde_json::Value::String(dir.display().to_string());
    Some(v)
}

#[test]
fn the_supervisor_turns_the_block_and_stores_its_views() {
    let dir = TempDir::new("supervisor_loop");
    let prefix = unique_prefix("supervisor_loop");
    let capture = format!(
        "{}arm_config = {:?}\n",
        sim_capture_toml("scenes/table_arm.toml", 10.0),
        dir.path().join("arm.toml").display().to_string()
    );
    let config = write_configs(dir.path(), &prefix, 400_000, &capture);
    write_arm_configs(dir.path());
    let library = dir.path().join("library");
    std::fs::write(
        dir.path().join("supervisor.toml"),
        format!(
            "views = 3\nlibrary = {:?}\n[timeouts]\ngrasp_s = 30.0\nretrack_s = 20.0\narm_goal_s = 60.0\nreconstruct_s = 5.0\n",
            library.display().to_string()
        ),
    )
    .unwrap();
    let _sim = spawn_service(
        dir.path(),
        "autodidact-schunk-sim",
        "schunk-sim.toml",
        "sim.log",
    );
    let _arm = spawn_service(dir.path(), "autodidact-arm", "arm.toml", "arm.log");
    let _capture = spawn_capture(dir.path(), &config, &[]);
    let _perception = spawn_service(
        dir.path(),
        "autodidact-perception",
        "perception.toml",
        "perception.log",
    );
    let _grasp = spawn_service(dir.path(), "autodidact-grasp", "grasp.toml", "grasp.log");
    let mut supervisor = spawn_service(
        dir.path(),
        "autodidact-supervisor",
        "supervisor.toml",
        "supervisor.log",
    );
    let log = || {
        ["supervisor", "arm", "grasp", "perception"]
            .iter()
            .map(|n| {
                format!(
                    "--- {n}.log\n{}",
                    std::fs::read_to_string(dir.path().join(format!("{n}.log")))
                        .unwrap_or_default()
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n--- capture.log\n"
            + &capture_log(dir.path())
    };
    // Killed once view 1 is on disk; the new process resumes the session.
    let end = Instant::now() + Duration::from_secs(120);
    while manifest(&library).is_none_or(|v| v["views"].as_array().is_none_or(|a| a.is_empty())) {
        assert!(Instant::now() < end, "no first view\n{}", log());
        std::thread::sleep(Duration::from_millis(200));
    }
    supervisor.kill_hard();
    let first = manifest(&library).unwrap();
    let _ = std::fs::rename(
        dir.path().join("supervisor.log"),
        dir.path().join("supervisor.1.log"),
    );
    let _supervisor = spawn_service(
        dir.path(),
        "autodidact-supervisor",
        "supervisor.toml",
        "supervisor.log",
    );
    let end = Instant::now() + Duration::from_secs(180);
    let mut m = None;
    while Instant::now() < end {
        if let Some(v) = manifest(&library)
            && v["state"] != "collecting"
        {
            m = Some(v);
            break;
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    let m = m.unwrap_or_else(|| panic!("no complete session\n{}", log()));
    assert_eq!(m["state"], "complete", "{m}\n{}", log());
    let views = m["views"].as_array().unwrap();
    assert_eq!(views.len(), 3, "{m}");
    assert_eq!(
        m["session"], first["session"],
        "a new session instead of the resumed one"
    );
    assert!(
        std::fs::read_to_string(dir.path().join("supervisor.log"))
            .unwrap_or_default()
            .contains("resuming"),
        "{}",
        log()
    );
    for (k, v) in views.iter().enumerate() {
        let angle = v["nominal_angle_rad"].as_f64().unwrap();
        assert!(
            (angle - k as f64 * std::f64::consts::TAU / 3.0).abs() < 1e-9,
            "{m}"
        );
    }
    // Both views were taken after the arm was home: the block stands where it stood.
    let c0: Vec<f64> = views[0]["centroid_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let c1: Vec<f64> = views[1]["centroid_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let d = ((c0[0] - c1[0]).powi(2) + (c0[1] - c1[1]).powi(2)).sqrt();
    assert!(d < 0.02, "the block moved {d} m between the views\n{m}");
    let session = std::path::Path::new(m["dir"].as_str().unwrap());
    for v in views {
        for key in ["full", "low"] {
            let file = session.join(v[key].as_str().unwrap());
            let cloud = cloud_io::read_cloud(&file).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                cloud.finite_count() > 50,
                "{}: {} points",
                file.display(),
                cloud.len()
            );
        }
    }
    remove_prefix_leftovers(&prefix);
}
