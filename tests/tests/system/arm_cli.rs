//! `autodidact arm fk` / `arm ik`: the documented JSON, round trips, and refusals that name
//! their reason.

use autodidact_tests::*;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

fn floats(v: &serde_json::Value) -> Vec<f64> {
    serde_json::from_value(v.clone()).unwrap()
}

/// `arm_base_link` in the robot base frame: the calibrated cob3-9 mount (hardware reference
/// 2.1), as `config/arm.toml` ships it.
fn mount() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0053295, -0.0573569, 0.8531514),
        UnitQuaternion::from_euler_angles(-0.0141303, 0.8247933, -2.0831349),
    )
}

fn pose_args(v: &serde_json::Value) -> Vec<String> {
    floats(&v["position"])
        .into_iter()
        .chain(floats(&v["orientation"]))
        .map(|x| x.to_string())
        .collect()
}

#[test]
fn fk_of_home_is_the_straight_arm_above_the_mount() {
    // At zero the arm is straight along arm_base_link's z: shoulder 0.240 + upper arm 0.328 +
    // forearm 0.323 + TCP 0.1839 (palm, finger joints, pads), orientation the mount's.
    let expected = mount() * Point3::new(0.0, 0.0, 0.240 + 0.328 + 0.323 + 0.1839);
    // The same number the kinematics crate computes (checked there against the reference).
    assert!(
        (expected.coords - nalgebra::Vector3::new(-0.368378, -0.752788, 1.582623)).norm() < 1e-6
    );
    let v = autodidact_json(&["arm", "fk", "0", "0", "0", "0", "0", "0", "0", "--json"]);
    let p = floats(&v["position"]);
    for (got, want) in p.iter().zip(expected.coords.iter()) {
        assert!((got - want).abs() < 1e-6, "{v}");
    }
    let q = floats(&v["orientation"]);
    let rotation =
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
    assert!(rotation.angle_to(&mount().rotation) < 1e-6, "{v}");
    assert_eq!(floats(&v["rpy_rad"]).len(), 3);
    // The shipped config/arm.toml gives the same.
    let config = repo_config_dir().join("arm.toml");
    let w = autodidact_json(&[
        "arm",
        "fk",
        "0",
        "0",
        "0",
        "0",
        "0",
        "0",
        "0",
        "--config",
        config.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v, w);
    // Text output names the frame.
    let o = run_autodidact(&["arm", "fk", "0", "0", "0", "0", "0", "0", "0"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("-0.368378, -0.752788, 1.582623"), "{text}");
}

#[test]
fn ik_round_trips_fk() {
    // Home: its own pose from the home seed.
    let home = autodidact_json(&["arm", "fk", "0", "0", "0", "0", "0", "0", "0", "--json"]);
    let mut args = vec!["arm".to_string(), "ik".into()];
    args.extend(pose_args(&home));
    args.push("--json".into());
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let s = autodidact_json(&refs);
    for j in floats(&s["joints"]) {
        assert!(j.abs() < 1e-6, "{s}");
    }

    // A bent posture (negative angles as plain arguments), solved from home, back through fk.
    let q = ["0.3", "-0.6", "0.2", "1.1", "-0.4", "0.7", "0.1"];
    let mut fk_args = vec!["arm", "fk"];
    fk_args.extend(q);
    fk_args.push("--json");
    let pose = autodidact_json(&fk_args);
    let mut args = vec!["arm".to_string(), "ik".into()];
    args.extend(pose_args(&pose));
    args.extend([
        "--seed".into(),
        "0.2,-0.5,0.1,1.0,-0.3,0.6,0".into(),
        "--json".into(),
    ]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let s = autodidact_json(&refs);
    assert_eq!(floats(&s["joints"]).len(), 7);
    assert!(s["iterations"].as_u64().unwrap() >= 1);
    assert!(s["position_error_m"].as_f64().unwrap() < 1e-4, "{s}");
    assert!(s["orientation_error_rad"].as_f64().unwrap() < 1e-3, "{s}");
    let joints: Vec<String> = floats(&s["joints"]).iter().map(|v| v.to_string()).collect();
    let mut back = vec!["arm", "fk"];
    back.extend(joints.iter().map(String::as_str));
    back.push("--json");
    let again = autodidact_json(&back);
    let (a, b) = (floats(&pose["position"]), floats(&again["position"]));
    let d = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(d < 5e-4, "{d} m apart: {pose} {again}");
}

#[test]
fn ik_of_an_unreachable_pose_fails_saying_why() {
    let o = run_autodidact(&["arm", "ik", "3", "0", "0.8", "0", "0", "0", "1"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("reach"), "{err}");
    assert!(err.contains("m from the shoulder"), "{err}");
    // --json: the reason on stdout too.
    let o = run_autodidact(&["arm", "ik", "3", "0", "0.8", "0", "0", "0", "1", "--json"]);
    assert!(!o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["error"].as_str().unwrap().contains("out of reach"), "{v}");
    // A quaternion far from unit is refused, not guessed.
    let o = run_autodidact(&["arm", "ik", "0.3", "-0.2", "0.6", "0", "0", "0", "2"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unit quaternion"));
}

#[test]
fn fk_beyond_a_joint_limit_is_refused_naming_the_joint() {
    let o = run_autodidact(&["arm", "fk", "0", "0", "0", "-2.3", "0", "0", "0"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("arm_4_joint at -2.300 rad is outside [-2.160, 2.160]"),
        "{err}"
    );
    assert!(o.stdout.is_empty());
}

#[test]
fn a_bad_config_names_the_file_and_key() {
    let dir = TempDir::new("arm_cli_config");
    let file = dir.path().join("arm.toml");
    // Other tables of arm.toml are the arm controller's, not the kinematics'.
    std::fs::write(
        &file,
        "[safety]\nwhatever = 1\n[kinematics]\ntool_offset_m = [0.0, 0.0, 0.2]\n",
    )
    .unwrap();
    let args = |f: &str| {
        vec![
            "arm".to_string(),
            "fk".into(),
            "0".into(),
            "0".into(),
            "0".into(),
            "0".into(),
            "0".into(),
            "0".into(),
            "0".into(),
            "--config".into(),
            f.to_string(),
        ]
    };
    let a = args(file.to_str().unwrap());
    let o = run_autodidact(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::write(&file, "[kinematics.mount]\nrpy = [0.0, 0.0, 0.0]\n").unwrap();
    let o = run_autodidact(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("arm.toml") && err.contains("kinematics.mount.rpy"),
        "{err}"
    );
}
