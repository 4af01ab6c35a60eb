//! IK against FK on the cob3-9 arm: random postures from a perturbed seed, top-down table
//! targets from the home pose, trajectories sample by sample, and every refusal.

use std::f64::consts::PI;

use kinematics::{ArmModel, HOME, IkError, IkOptions, Joints, KinematicsConfig};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_joints(arm: &ArmModel, rng: &mut ChaCha8Rng) -> Joints {
    std::array::from_fn(|i| {
        let j = arm.joint(i);
        rng.random_range(j.lower_rad..j.upper_rad)
    })
}

/// The solution's own FK against the target, independent of what the solver reports.
fn assert_reaches(arm: &ArmModel, target: &Isometry3<f64>, q: &Joints) {
    arm.check_limits(q).expect("solution within the limits");
    let pose = arm.fk(q);
    let dp = (pose.translation.vector - target.translation.vector).norm();
    let da = pose.rotation.angle_to(&target.rotation);
    assert!(dp < 5e-4, "{dp} m off at {q:?}");
    assert!(da < 1e-3, "{da} rad off at {q:?}");
}

#[test]
fn random_postures_round_trip_from_a_perturbed_seed() {
    let arm = ArmModel::default();
    let opts = IkOptions::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let n = 1000;
    let mut solved = 0;
    let mut failures = Vec::new();
    for _ in 0..n {
        let q = random_joints(&arm, &mut rng);
        let target = arm.fk(&q);
        let seed = arm.clamp(&std::array::from_fn(|i| q[i] + rng.random_range(-0.3..0.3)));
        match arm.ik(&target, &seed, &opts) {
            Ok(s) => {
                assert_reaches(&arm, &target, &s.joints);
                assert!(s.position_error_m < opts.position_tolerance_m);
                assert!(s.orientation_error_rad < opts.orientation_tolerance_rad);
                solved += 1;
            }
            Err(e) => failures.push(format!("{q:?}: {e}")),
        }
    }
    let rate = solved as f64 / n as f64;
    assert!(rate >= 0.99, "{solved}/{n} solved; failures: {failures:#?}");
    eprintln!("perturbed seed: {solved}/{n} solved");
}

/// Top-down (approach −z, any yaw) over the part of the table in front of the robot the
/// cob3-9 arm reaches (x 0.2–0.4 m, y −0.4–−0.1 m, objects 5–15 cm above a 0.5 m table).
fn table_target(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let yaw = rng.random_range(-PI..PI);
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    Isometry3::from_parts(
        Translation3::new(
            rng.random_range(0.2..0.4),
            rng.random_range(-0.4..-0.1),
            rng.random_range(0.55..0.65),
        ),
        rotation,
    )
}

#[test]
fn top_down_table_targets_are_solved_from_the_home_pose() {
    let arm = ArmModel::default();
    let opts = IkOptions::default();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = 500;
    let mut solved = 0;
    for _ in 0..n {
        let target = table_target(&mut rng);
        if let Ok(s) = arm.ik(&target, &HOME, &opts) {
            assert_reaches(&arm, &target, &s.joints);
            // Approach straight down: the TCP's z points at the table.
            let z = arm.fk(&s.joints).rotation * Vector3::z();
            assert!(z.z < -0.999, "{z:?}");
            solved += 1;
        }
    }
    assert!(solved as f64 >= 0.99 * n as f64, "{solved}/{n} solved");
    eprintln!("home seed, table: {solved}/{n} solved");
}

#[test]
fn the_seed_itself_is_returned_when_it_is_a_solution() {
    let arm = ArmModel::default();
    let q = [0.4, -0.7, 0.3, 1.2, -0.5, 0.8, 0.2];
    let s = arm.ik(&arm.fk(&q), &q, &IkOptions::default()).unwrap();
    assert_eq!(s.iterations, 0);
    assert_eq!(s.joints, q);
}

#[test]
fn a_trajectory_solved_sample_by_sample_stays_near_each_previous_posture() {
    // 1 cm and 0.02 rad per sample: the redundancy (elbow angle) must not flip between samples.
    let arm = ArmModel::default();
    let opts = IkOptions::default();
    let start = [0.2, -0.9, 0.4, 1.4, -0.3, 0.9, 0.1];
    let mut q = start;
    let mut target = arm.fk(&start);
    let step = Isometry3::from_parts(
        Translation3::new(0.01, 0.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.02),
    );
    for k in 0..30 {
        // Along the TCP's own x: a curve through the workspace.
        target *= step;
        let s = arm
            .ik(&target, &q, &opts)
            .unwrap_or_else(|e| panic!("sample {k}: {e}"));
        assert_reaches(&arm, &target, &s.joints);
        let jump = s
            .joints
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(jump < 0.1, "sample {k}: a joint moved {jump} rad");
        q = s.joints;
    }
}

#[test]
fn the_answer_is_deterministic() {
    let arm = ArmModel::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..20 {
        let target = table_target(&mut rng);
        let a = arm.ik(&target, &HOME, &IkOptions::default());
        let b = arm.ik(&target, &HOME, &IkOptions::default());
        assert_eq!(a, b);
    }
}

#[test]
fn a_target_3_m_away_is_out_of_reach_with_the_distance_in_the_message() {
    let arm = ArmModel::default();
    let target = Isometry3::translation(3.0, 0.0, 0.8);
    let e = arm.ik(&target, &HOME, &IkOptions::default()).unwrap_err();
    let IkError::OutOfReach {
        distance_m,
        reach_m,
        ..
    } = e
    else {
        panic!("{e:?}");
    };
    assert!((reach_m - 0.651).abs() < 1e-9);
    assert!(distance_m > 2.8 && distance_m < 3.3, "{distance_m}");
    let text = e.to_string();
    assert!(text.contains("out of reach"), "{text}");
    assert!(text.contains(&format!("{distance_m:.3} m")), "{text}");
    assert!(
        text.contains(&format!("{:.3} m beyond", distance_m - reach_m)),
        "{text}"
    );
}

#[test]
fn a_wrist_centre_on_the_shoulder_is_out_of_reach_too() {
    let arm = ArmModel::default();
    // The TCP 0.1839 m in front of the shoulder, pointing away: the wrist is on the shoulder.
    let shoulder = arm.shoulder_position();
    let target = Isometry3::from_parts(
        Translation3::from(shoulder.coords + Vector3::new(0.0, 0.0, 0.1839)),
        UnitQuaternion::identity(),
    );
    let e = arm.ik(&target, &HOME, &IkOptions::default()).unwrap_err();
    assert!(matches!(e, IkError::OutOfReach { .. }), "{e:?}");
    assert!(e.to_string().contains("closer than"), "{e}");
}

#[test]
fn a_pose_needing_the_elbow_beyond_its_limit_names_arm_4_joint() {
    let arm = ArmModel::default();
    // Elbow folded to 2.6 rad (limit 2.16): the wrist is 0.17 m from the shoulder, which only
    // |q4| = 2.6 gives (either sign). Within the link lengths, so the reach test lets it
    // through.
    let q = [0.3, 0.4, 0.2, 2.6, 0.1, 0.5, 0.0];
    let e = arm
        .ik(&arm.fk(&q), &HOME, &IkOptions::default())
        .unwrap_err();
    let IkError::JointLimits {
        ref name,
        limit_rad,
        ..
    } = e
    else {
        panic!("{e:?}");
    };
    assert_eq!(name, "arm_4_joint");
    assert_eq!(limit_rad.abs(), 2.16);
    let text = e.to_string();
    assert!(
        text.contains("arm_4_joint would have to go beyond") && text.contains("2.160 rad"),
        "{text}"
    );

    // The same with narrowed limits in the config: an elbow that may bend only 0.5 rad.
    let mut c = KinematicsConfig::default();
    c.joints[3].lower_rad = -0.5;
    c.joints[3].upper_rad = 0.5;
    let narrow = ArmModel::new(&c).unwrap();
    let q = [0.0, 0.5, 0.0, -1.4, 0.0, 0.3, 0.0];
    let e = narrow
        .ik(&narrow.fk(&q), &HOME, &IkOptions::default())
        .unwrap_err();
    assert!(
        matches!(e, IkError::JointLimits { ref name, limit_rad, .. }
            if name == "arm_4_joint" && limit_rad.abs() == 0.5),
        "{e:?}"
    );
}

#[test]
fn non_finite_targets_and_seeds_are_invalid() {
    let arm = ArmModel::default();
    let opts = IkOptions::default();
    let e = arm
        .ik(&Isometry3::translation(f64::NAN, 0.0, 0.5), &HOME, &opts)
        .unwrap_err();
    assert!(matches!(e, IkError::InvalidTarget { .. }), "{e:?}");
    assert!(e.to_string().contains("not finite"), "{e}");
    let target = arm.fk(&[0.1; 7]);
    let mut seed = HOME;
    seed[2] = f64::INFINITY;
    let e = arm.ik(&target, &seed, &opts).unwrap_err();
    assert!(e.to_string().contains("arm_3_joint"), "{e}");
}

#[test]
fn an_unsolvable_pose_within_reach_and_limits_does_not_converge_readably() {
    // A single iteration cannot get there: NotConverged with the distance left.
    let arm = ArmModel::default();
    let opts = IkOptions {
        max_iterations: 1,
        restarts: 0,
        ..IkOptions::default()
    };
    let target = arm.fk(&[1.0, -1.0, 0.5, 1.5, -0.5, 1.0, 0.5]);
    let e = arm.ik(&target, &HOME, &opts).unwrap_err();
    assert!(
        matches!(e, IkError::NotConverged { iterations, .. } if iterations >= 1),
        "{e:?}"
    );
    assert!(e.to_string().contains("did not converge"), "{e}");
}
