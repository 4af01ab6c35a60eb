//! `autodidact arm fk` and `autodidact arm ik`: the arm's kinematics offline (robot base
//! frame, rad, m).
//!
//! `fk --json` prints `position` [x, y, z], `orientation` [x, y, z, w], `rpy_rad` and the
//! `joints`; `ik --json` prints `joints`, `iterations`, `position_error_m` and
//! `orientation_error_rad`, or `{"error": "..."}` when there is no solution (the command then
//! fails, the reason on stderr too).

use std::path::Path;

use kinematics::{ARM_DOF, ArmModel, HOME, IkOptions, Joints};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::Serialize;

/// A quaternion whose norm is this close to 1 is normalised; farther, it is refused (a typo,
/// or a different convention).
const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

#[derive(Debug, Serialize)]
struct PoseOut {
    position: [f64; 3],
    orientation: [f64; 4],
    rpy_rad: [f64; 3],
    joints: Joints,
}

#[derive(Debug, Serialize)]
struct IkOut {
    joints: Joints,
    iterations: u32,
    position_error_m: f64,
    orientation_error_rad: f64,
}

/// The model of `--config FILE`'s `[kinematics]` table, else the built-in cob3-9 defaults
/// (what `config/arm.toml` ships).
pub fn load_model(config: Option<&Path>) -> Result<ArmModel, String> {
    match config {
        Some(path) => ArmModel::from_arm_toml(path).map_err(|e| e.to_string()),
        None => Ok(ArmModel::default()),
    }
}

fn joints_from(values: &[f64], what: &str) -> Result<Joints, String> {
    values.try_into().map_err(|_| {
        format!(
            "{what} needs {ARM_DOF} joint angles (rad), got {}",
            values.len()
        )
    })
}

/// `arm fk J1 … J7`: the TCP pose; joints outside their limits are refused (the arm cannot be
/// there).
pub fn fk(joints: &[f64], config: Option<&Path>, json: bool) -> Result<String, String> {
    let arm = load_model(config)?;
    let q = joints_from(joints, "fk")?;
    arm.check_limits(&q).map_err(|v| v.to_string())?;
    let pose = arm.fk(&q);
    let p = pose.translation.vector;
    let r = pose.rotation;
    let (roll, pitch, yaw) = r.euler_angles();
    let out = PoseOut {
        position: [p.x, p.y, p.z],
        orientation: [r.i, r.j, r.k, r.w],
        rpy_rad: [roll, pitch, yaw],
        joints: q,
    };
    if json {
        return serde_json::to_string_pretty(&out).map_err(|e| e.to_string());
    }
    Ok(format!(
        "TCP in the robot base frame:\n  position     [{:.6}, {:.6}, {:.6}] m\n  orientation  [{:.6}, {:.6}, {:.6}, {:.6}] (x, y, z, w)\n  rpy          [{:.6}, {:.6}, {:.6}] rad",
        p.x, p.y, p.z, r.i, r.j, r.k, r.w, roll, pitch, yaw
    ))
}

/// `--seed`: 7 angles separated by commas and/or spaces.
fn parse_seed(text: &str) -> Result<Joints, String> {
    let values = text
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|v| !v.is_empty())
        .map(|v| {
            v.parse::<f64>()
                .map_err(|_| format!("--seed {text:?}: {v:?} is not a number"))
        })
        .collect::<Result<Vec<f64>, String>>()?;
    joints_from(&values, "--seed")
}

/// The TCP pose of `X Y Z QX QY QZ QW`, the quaternion normalised if nearly unit.
fn target_from(pose: &[f64]) -> Result<Isometry3<f64>, String> {
    let [x, y, z, qx, qy, qz, qw]: [f64; 7] = pose
        .try_into()
        .map_err(|_| format!("ik needs 7 numbers X Y Z QX QY QZ QW, got {}", pose.len()))?;
    if !pose.iter().all(|v| v.is_finite()) {
        return Err(format!(
            "the target {pose:?} has a number that is not finite"
        ));
    }
    let q = Quaternion::new(qw, qx, qy, qz);
    let norm = q.norm();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(format!(
            "the orientation [{qx}, {qy}, {qz}, {qw}] (x, y, z, w) has norm {norm:.4}: give a unit quaternion"
        ));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// `arm ik X Y Z QX QY QZ QW [--seed …]`: joints nearest the seed (default: home).
pub fn ik(
    pose: &[f64],
    seed: Option<&str>,
    config: Option<&Path>,
    json: bool,
) -> Result<String, String> {
    let result = solve(pose, seed, config).and_then(|s| {
        if json {
            serde_json::to_string_pretty(&s).map_err(|e| e.to_string())
        } else {
            Ok(format!(
                "joints [{}] rad\n  {} iterations, {:.3} mm and {:.5} rad off the target",
                s.joints.map(|v| format!("{v:.6}")).join(", "),
                s.iterations,
                s.position_error_m * 1000.0,
                s.orientation_error_rad
            ))
        }
    });
    if let (Err(e), true) = (&result, json) {
        println!("{}", serde_json::json!({ "error": e }));
    }
    result
}

fn solve(pose: &[f64], seed: Option<&str>, config: Option<&Path>) -> Result<IkOut, String> {
    let arm = load_model(config)?;
    let target = target_from(pose)?;
    let seed = match seed {
        Some(s) => parse_seed(s)?,
        None => HOME,
    };
    let s = arm
        .ik(&target, &seed, &IkOptions::default())
        .map_err(|e| e.to_string())?;
    Ok(IkOut {
        joints: s.joints,
        iterations: s.iterations,
        position_error_m: s.position_error_m,
        orientation_error_rad: s.orientation_error_rad,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nearly_unit_quaternion_is_normalised_and_others_refused() {
        let t = target_from(&[0.3, -0.2, 0.6, 0.0, 0.0, 0.0, 1.0005]).unwrap();
        assert!((t.rotation.quaternion().norm() - 1.0).abs() < 1e-12);
        let e = target_from(&[0.3, -0.2, 0.6, 0.0, 0.0, 0.0, 0.5]).unwrap_err();
        assert!(e.contains("norm 0.5000"), "{e}");
        let e = target_from(&[0.3, f64::NAN, 0.6, 0.0, 0.0, 0.0, 1.0]).unwrap_err();
        assert!(e.contains("not finite"), "{e}");
    }

    #[test]
    fn a_seed_is_seven_numbers_separated_by_commas_or_spaces() {
        assert_eq!(parse_seed("-0.1,0.2,0,1,0,0.5,-3").unwrap()[6], -3.0);
        assert_eq!(parse_seed(" -0.1 0.2, 0 1 0 0.5 -3 ").unwrap()[0], -0.1);
        assert!(parse_seed("0,0,0").unwrap_err().contains("7 joint angles"));
        assert!(parse_seed("--json").unwrap_err().contains("not a number"));
    }

    #[test]
    fn fk_refuses_joints_beyond_their_limits() {
        let e = fk(&[0.0, 0.0, 0.0, 2.3, 0.0, 0.0, 0.0], None, false).unwrap_err();
        assert_eq!(e, "arm_4_joint at 2.300 rad is outside [-2.160, 2.160]");
        assert!(fk(&[0.0; 6], None, false).unwrap_err().contains("7 joint"));
    }

    #[test]
    fn ik_inverts_fk() {
        let q = [0.3, -0.6, 0.2, 1.1, -0.4, 0.7, 0.1];
        let arm = ArmModel::default();
        let p = arm.fk(&q);
        let r = p.rotation;
        let t = p.translation.vector;
        let seed = q.map(|v| v.to_string()).join(",");
        let s = solve(&[t.x, t.y, t.z, r.i, r.j, r.k, r.w], Some(&seed), None).unwrap();
        assert_eq!(s.iterations, 0);
        assert!(s.position_error_m < 1e-9);
    }
}
