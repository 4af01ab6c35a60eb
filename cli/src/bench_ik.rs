//! `autodidact bench ik`: time per IK solve on one thread, three cases side by side.
//!
//! * `trajectory`: random walks through the workspace (100 samples each, from random
//!   postures): each target is 1 cm and 0.02 rad from the previous one, the seed is the previous
//!   solution, as when a Cartesian path is sampled for the arm controller.
//! * `home`: the same targets, each solved from the home pose (all zeros, a singularity).
//! * `table`: top-down grasps (approach straight down, any yaw) over the part of the table the
//!   cob3-9 arm reaches (x 0.2–0.4 m, y −0.4–−0.1 m, z 0.55–0.65 m), from the home pose.
//!
//! Targets come from FK of postures within the limits (or the table region, reachable
//! throughout), so every one has a solution. Goal: p99 ≤ 1 ms.

use std::f64::consts::PI;
use std::time::Instant;

use kinematics::{ARM_DOF, ArmModel, HOME, IkOptions, Joints};
use nalgebra::{Isometry3, Matrix6, SVector, Translation3, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::latency_stats::{Percentiles, percentiles};

/// Samples per random walk before it starts again from a new random posture.
const WALK_LENGTH: usize = 100;
/// Per sample: 1 cm and 0.02 rad.
const STEP_M: f64 = 0.01;
const STEP_RAD: f64 = 0.02;
/// The goal for one solve (µs).
pub const GOAL_P99_US: f64 = 1000.0;

/// One case's figures.
#[derive(Debug, Serialize)]
pub struct CaseReport {
    pub case: &'static str,
    pub seed: &'static str,
    pub samples: usize,
    pub solved: usize,
    pub success_rate: f64,
    /// Time per solve, solved or not.
    pub time: Option<Percentiles>,
    pub iterations_p50: u32,
    pub iterations_max: u32,
    pub median_position_error_m: f64,
    pub max_position_error_m: f64,
    pub max_orientation_error_rad: f64,
    /// The first refusals, for a look.
    pub failures: Vec<String>,
}

#[derive(Debug, Serialize)]
pub struct IkBenchReport {
    pub samples: usize,
    pub seed: u64,
    pub goal_p99_us: f64,
    pub cases: Vec<CaseReport>,
}

fn random_joints(arm: &ArmModel, rng: &mut ChaCha8Rng) -> Joints {
    std::array::from_fn(|i| {
        let j = arm.joint(i);
        rng.random_range(j.lower_rad..j.upper_rad)
    })
}

fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

/// Walks of [`WALK_LENGTH`] targets: a reference posture moved by the damped pseudo-inverse of
/// a random 1 cm / 0.02 rad twist per sample, kept within the limits. Returns (target, the
/// reference posture one sample before): where the robot is when the walk starts, or after a
/// failed solve.
fn trajectory_targets(
    arm: &ArmModel,
    n: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<(Isometry3<f64>, Joints)> {
    let mut out = Vec::with_capacity(n);
    let mut q = HOME;
    for k in 0..n {
        if k % WALK_LENGTH == 0 {
            q = random_joints(arm, rng);
        }
        let before = q;
        let v = random_unit(rng) * STEP_M;
        let w = random_unit(rng) * STEP_RAD;
        let twist = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
        let j = arm.jacobian(&q);
        let a = j * j.transpose() + Matrix6::identity() * 1e-4;
        let dq: SVector<f64, ARM_DOF> = a
            .cholesky()
            .map_or(SVector::zeros(), |c| j.transpose() * c.solve(&twist));
        q = arm.clamp(&std::array::from_fn(|i| q[i] + dq[i]));
        out.push((arm.fk(&q), before));
    }
    out
}

fn table_target(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let yaw = rng.random_range(-PI..PI);
    Isometry3::from_parts(
        Translation3::new(
            rng.random_range(0.2..0.4),
            rng.random_range(-0.4..-0.1),
            rng.random_range(0.55..0.65),
        ),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
    )
}

/// Solves every target from the seed `seed_for` gives (given the previous solution), timing each.
fn run_case(
    arm: &ArmModel,
    case: &'static str,
    seed_name: &'static str,
    targets: &[Isometry3<f64>],
    mut seed_for: impl FnMut(usize, Option<Joints>) -> Joints,
) -> CaseReport {
    let opts = IkOptions::default();
    let mut times = Vec::with_capacity(targets.len());
    let mut iterations = Vec::with_capacity(targets.len());
    let mut position_errors = Vec::with_capacity(targets.len());
    let mut max_o = 0.0_f64;
    let mut failures = Vec::new();
    let mut previous = None;
    for (k, target) in targets.iter().enumerate() {
        let seed = seed_for(k, previous);
        let start = Instant::now();
        let result = arm.ik(target, &seed, &opts);
        times.push(start.elapsed().as_nanos() as u64);
        match result {
            Ok(s) => {
                // The solution's own FK, not what the solver reports.
                let pose = arm.fk(&s.joints);
                position_errors.push((pose.translation.vector - target.translation.vector).norm());
                max_o = max_o.max(pose.rotation.angle_to(&target.rotation));
                iterations.push(s.iterations);
                previous = Some(s.joints);
            }
            Err(e) => {
                if failures.len() < 5 {
                    failures.push(format!("sample {k}: {e}"));
                }
                previous = None;
            }
        }
    }
    iterations.sort_unstable();
    position_errors.sort_by(f64::total_cmp);
    let solved = iterations.len();
    CaseReport {
        case,
        seed: seed_name,
        samples: targets.len(),
        solved,
        success_rate: solved as f64 / targets.len().max(1) as f64,
        time: percentiles(&times),
        iterations_p50: iterations.get(solved / 2).copied().unwrap_or(0),
        iterations_max: iterations.last().copied().unwrap_or(0),
        median_position_error_m: position_errors.get(solved / 2).copied().unwrap_or(0.0),
        max_position_error_m: position_errors.last().copied().unwrap_or(0.0),
        max_orientation_error_rad: max_o,
        failures,
    }
}

pub fn run(samples: usize, seed: u64) -> Result<IkBenchReport, String> {
    if samples == 0 {
        return Err("--samples must be at least 1".into());
    }
    let arm = ArmModel::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let walk = trajectory_targets(&arm, samples, &mut rng);
    let targets: Vec<Isometry3<f64>> = walk.iter().map(|(t, _)| *t).collect();
    let table: Vec<Isometry3<f64>> = (0..samples).map(|_| table_target(&mut rng)).collect();
    // Warm the caches and the branch predictors.
    for t in targets.iter().take(50) {
        let _ = arm.ik(t, &HOME, &IkOptions::default());
    }
    let trajectory = run_case(
        &arm,
        "trajectory",
        "previous sample",
        &targets,
        |k, previous| match previous {
            Some(q) if k % WALK_LENGTH != 0 => q,
            // A walk's first sample, or after a failure: where the robot is.
            _ => walk[k].1,
        },
    );
    let home = run_case(&arm, "home", "home pose", &targets, |_, _| HOME);
    let table = run_case(&arm, "table", "home pose", &table, |_, _| HOME);
    Ok(IkBenchReport {
        samples,
        seed,
        goal_p99_us: GOAL_P99_US,
        cases: vec![trajectory, home, table],
    })
}

pub fn render(r: &IkBenchReport) -> String {
    let mut rows: Vec<(String, Vec<String>)> = vec![
        ("case".into(), vec![]),
        ("seed".into(), vec![]),
        ("solved".into(), vec![]),
        ("p50 / p99 / max µs".into(), vec![]),
        ("iterations p50 / max".into(), vec![]),
        ("position error p50".into(), vec![]),
        ("worst error".into(), vec![]),
    ];
    for c in &r.cases {
        let cells = [
            c.case.to_string(),
            c.seed.to_string(),
            format!(
                "{}/{} ({:.1} %)",
                c.solved,
                c.samples,
                100.0 * c.success_rate
            ),
            c.time.map_or("-".into(), |p| {
                format!("{:.0} / {:.0} / {:.0}", p.p50_us, p.p99_us, p.max_us)
            }),
            format!("{} / {}", c.iterations_p50, c.iterations_max),
            format!("{:.4} mm", c.median_position_error_m * 1000.0),
            format!(
                "{:.3} mm, {:.5} rad",
                c.max_position_error_m * 1000.0,
                c.max_orientation_error_rad
            ),
        ];
        for (row, cell) in rows.iter_mut().zip(cells) {
            row.1.push(cell);
        }
    }
    let mut s = format!(
        "bench ik: {} targets per case, seed {}, one thread (goal: p99 <= {:.0} µs)\n",
        r.samples, r.seed, r.goal_p99_us
    );
    for (label, cells) in &rows {
        s.push_str(&format!("  {label:<22}"));
        for cell in cells {
            s.push_str(&format!("{cell:<26}"));
        }
        s.truncate(s.trim_end().len());
        s.push('\n');
    }
    for c in &r.cases {
        for f in &c.failures {
            s.push_str(&format!("  {} failed: {f}\n", c.case));
        }
    }
    let met = r
        .cases
        .iter()
        .all(|c| c.time.is_some_and(|p| p.p99_us <= r.goal_p99_us));
    s.push_str(if met {
        "  p99 within the goal in every case\n"
    } else {
        "  p99 OVER the goal in some case\n"
    });
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_bench_solves_everything_and_renders() {
        let r = run(60, 1).unwrap();
        assert_eq!(r.cases.len(), 3);
        for c in &r.cases {
            assert_eq!(c.solved, c.samples, "{}: {:?}", c.case, c.failures);
            assert!(c.max_position_error_m < 5e-4);
        }
        let text = render(&r);
        assert!(
            text.contains("trajectory") && text.contains("p50 / p99 / max"),
            "{text}"
        );
    }

    #[test]
    fn walk_steps_are_about_a_centimetre() {
        let arm = ArmModel::default();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let walk = trajectory_targets(&arm, WALK_LENGTH, &mut rng);
        let steps: Vec<f64> = walk
            .iter()
            .map(|(target, before)| {
                (target.translation.vector - arm.fk(before).translation.vector).norm()
            })
            .collect();
        let mean = steps.iter().sum::<f64>() / steps.len() as f64;
        assert!(mean > 0.005 && mean < 0.015, "{mean}");
    }
}
