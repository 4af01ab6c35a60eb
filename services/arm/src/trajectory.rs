//! Trajectories for interpolated position mode: joint-space and straight-line Cartesian
//! segments, time-parameterised within the joints' velocity and acceleration limits and
//! sampled at the CANopen SYNC period (10 ms on the Care-O-bot 3.9).
//!
//! Every segment follows one normalised trapezoid `s(t)` from 0 to 1, so all joints (or the
//! TCP's translation and rotation) start and stop together and the path is the straight line
//! in joint space (or in Cartesian space). A segment is planned whole before any of it is
//! sent: the safety checks see every sample, and nothing starts that cannot be finished.

use kinematics::{ArmModel, IkOptions, Joints};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use thiserror::Error;

/// How fast the planner may go, as fractions of the joints' limits and as Cartesian limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    /// Fraction (0, 1] of every joint's velocity limit used by the plan: the margin the drive's
    /// following-error window needs.
    pub velocity_scale: f64,
    /// Fraction (0, 1] of every joint's acceleration limit.
    pub acceleration_scale: f64,
    /// TCP speed and acceleration along straight lines (m/s, m/s²).
    pub linear_speed_m_s: f64,
    pub linear_acceleration_m_s2: f64,
    /// TCP rotation speed and acceleration (rad/s, rad/s²).
    pub angular_speed_rad_s: f64,
    pub angular_acceleration_rad_s2: f64,
}

impl Default for MotionLimits {
    fn default() -> Self {
        Self {
            velocity_scale: 0.8,
            acceleration_scale: 0.8,
            linear_speed_m_s: 0.05,
            linear_acceleration_m_s2: 0.1,
            angular_speed_rad_s: 0.3,
            angular_acceleration_rad_s2: 0.5,
        }
    }
}

/// Why a segment could not be planned.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    #[error("the straight line is not reachable at {percent:.0} % of the way: {reason}")]
    LineUnreachable { percent: f64, reason: String },
    #[error(
        "the straight line passes near a singularity: {joint} would jump {jump_rad:.3} rad \
         in one {period_ms} ms step at {percent:.0} % of the way"
    )]
    Discontinuous {
        joint: String,
        jump_rad: f64,
        period_ms: f64,
        percent: f64,
    },
    #[error(
        "the straight line needs {joint} faster than its limit even at {factor:.0}x slower \
         (near a singularity)"
    )]
    TooFast { joint: String, factor: f64 },
    #[error("invalid motion limits: {0}")]
    InvalidLimits(String),
}

/// A planned segment: joint positions every `period_s`, the first one period after the start
/// (the start itself is where the arm already is), the last exactly the goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub period_s: f64,
    pub start: Joints,
    pub samples: Vec<Joints>,
}

impl Trajectory {
    /// A segment that stays at `at` (no samples).
    pub fn still(at: Joints, period_s: f64) -> Self {
        Self {
            period_s,
            start: at,
            samples: Vec::new(),
        }
    }

    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 * self.period_s
    }

    /// Where the segment ends.
    pub fn end(&self) -> Joints {
        self.samples.last().copied().unwrap_or(self.start)
    }

    /// Every position of the segment, the start included.
    pub fn positions(&self) -> impl Iterator<Item = &Joints> {
        std::iter::once(&self.start).chain(self.samples.iter())
    }

    /// The largest joint velocity of the segment as a fraction of each joint's limit, and the
    /// joint (from finite differences of the samples).
    pub fn peak_velocity_ratio(&self, model: &ArmModel) -> (f64, usize) {
        let mut worst = (0.0, 0);
        let mut prev = &self.start;
        for q in &self.samples {
            for (i, j) in model.joints().iter().enumerate() {
                let r = (q[i] - prev[i]).abs() / self.period_s / j.max_velocity_rad_s;
                if r > worst.0 {
                    worst = (r, i);
                }
            }
            prev = q;
        }
        worst
    }

    /// The largest joint acceleration as a fraction of each joint's limit, and the joint
    /// (second differences; the segment starts and ends at rest).
    pub fn peak_acceleration_ratio(&self, model: &ArmModel) -> (f64, usize) {
        let end = self.end();
        let all: Vec<&Joints> = [&self.start, &self.start]
            .into_iter()
            .chain(self.samples.iter())
            .chain([&end, &end])
            .collect();
        let t2 = self.period_s * self.period_s;
        let mut worst = (0.0, 0);
        for w in all.windows(3) {
            for (i, j) in model.joints().iter().enumerate() {
                let a = (w[2][i] - 2.0 * w[1][i] + w[0][i]).abs() / t2;
                let r = a / j.max_acceleration_rad_s2;
                if r > worst.0 {
                    worst = (r, i);
                }
            }
        }
        worst
    }
}

/// The normalised trapezoid: `s` from 0 to 1 with peak rate `v` (1/s) and acceleration `a`
/// (1/s²); triangular when 1 is too short to reach `v`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trapezoid {
    v: f64,
    a: f64,
    t_acc: f64,
    total: f64,
}

impl Trapezoid {
    pub fn new(v: f64, a: f64) -> Self {
        let (v, t_acc, total) = if v * v / a >= 1.0 {
            let v = a.sqrt();
            (v, v / a, 2.0 * v / a)
        } else {
            let t_acc = v / a;
            (v, t_acc, 2.0 * t_acc + (1.0 - v * v / a) / v)
        };
        Self { v, a, t_acc, total }
    }

    pub fn duration_s(&self) -> f64 {
        self.total
    }

    /// s(t), clamped to [0, 1].
    pub fn at(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.total);
        let s = if t < self.t_acc {
            0.5 * self.a * t * t
        } else if t <= self.total - self.t_acc {
            0.5 * self.a * self.t_acc * self.t_acc + self.v * (t - self.t_acc)
        } else {
            let r = self.total - t;
            1.0 - 0.5 * self.a * r * r
        };
        s.clamp(0.0, 1.0)
    }

    /// The sample times k·period, k = 1.., the last moved onto the end.
    fn sample_count(&self, period_s: f64) -> usize {
        ((self.total / period_s).ceil() as usize).max(1)
    }
}

fn check_limits(l: &MotionLimits) -> Result<(), PlanError> {
    let fields = [
        ("velocity_scale", l.velocity_scale),
        ("acceleration_scale", l.acceleration_scale),
        ("linear_speed_m_s", l.linear_speed_m_s),
        ("linear_acceleration_m_s2", l.linear_acceleration_m_s2),
        ("angular_speed_rad_s", l.angular_speed_rad_s),
        ("angular_acceleration_rad_s2", l.angular_acceleration_rad_s2),
    ];
    for (name, v) in fields {
        if !(v.is_finite() && v > 0.0) {
            return Err(PlanError::InvalidLimits(format!(
                "{name} is {v}; it must be positive"
            )));
        }
    }
    if l.velocity_scale > 1.0 || l.acceleration_scale > 1.0 {
        return Err(PlanError::InvalidLimits(
            "velocity_scale and acceleration_scale are fractions of the joint limits (at most 1)"
                .into(),
        ));
    }
    Ok(())
}

/// A straight line in joint space from `from` to `to`, every joint within its scaled velocity
/// and acceleration limits, all arriving together.
pub fn joint_move(
    model: &ArmModel,
    from: &Joints,
    to: &Joints,
    limits: &MotionLimits,
    period_s: f64,
) -> Result<Trajectory, PlanError> {
    check_limits(limits)?;
    let mut v = f64::INFINITY;
    let mut a = f64::INFINITY;
    for (i, j) in model.joints().iter().enumerate() {
        let d = (to[i] - from[i]).abs();
        if d > 1e-9 {
            v = v.min(limits.velocity_scale * j.max_velocity_rad_s / d);
            a = a.min(limits.acceleration_scale * j.max_acceleration_rad_s2 / d);
        }
    }
    if !v.is_finite() {
        return Ok(Trajectory::still(*to, period_s));
    }
    let profile = Trapezoid::new(v, a);
    let n = profile.sample_count(period_s);
    let samples = (1..=n)
        .map(|k| {
            if k == n {
                return *to;
            }
            let s = profile.at(k as f64 * period_s);
            std::array::from_fn(|i| from[i] + s * (to[i] - from[i]))
        })
        .collect();
    Ok(Trajectory {
        period_s,
        start: *from,
        samples,
    })
}

/// The TCP pose at fraction `s` of the straight line from `a` to `b`: translation linear,
/// rotation along the shortest arc (slerp).
fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    let t = a.translation.vector.lerp(&b.translation.vector, s);
    let r = a
        .rotation
        .try_slerp(&b.rotation, s, 1e-9)
        .unwrap_or(b.rotation);
    Isometry3::from_parts(Translation3::from(t), r)
}

/// Largest single-step joint change accepted on a Cartesian line before it is called a jump
/// (an IK branch switch near a singularity): well above what any limit allows in 10 ms.
const MAX_STEP_RAD: f64 = 0.1;

/// A straight line of the TCP from where `from` puts it to `target`, at the Cartesian limits,
/// each sample solved by inverse kinematics seeded with the previous one (so the posture, and
/// the 7th degree of freedom, change smoothly). If the joints would exceed their scaled limits
/// (near a singularity) the line is re-timed slower, up to 16×.
pub fn cartesian_move(
    model: &ArmModel,
    from: &Joints,
    target: &Isometry3<f64>,
    limits: &MotionLimits,
    period_s: f64,
) -> Result<Trajectory, PlanError> {
    check_limits(limits)?;
    let start = model.fk(from);
    let distance = (target.translation.vector - start.translation.vector).norm();
    let angle = start.rotation.angle_to(&target.rotation);
    if distance < 1e-7 && angle < 1e-7 {
        return Ok(Trajectory::still(*from, period_s));
    }
    let mut v = f64::INFINITY;
    let mut a = f64::INFINITY;
    if distance >= 1e-7 {
        v = v.min(limits.linear_speed_m_s / distance);
        a = a.min(limits.linear_acceleration_m_s2 / distance);
    }
    if angle >= 1e-7 {
        v = v.min(limits.angular_speed_rad_s / angle);
        a = a.min(limits.angular_acceleration_rad_s2 / angle);
    }
    // Tight tolerances: the solver's residual differs from sample to sample, and at 10 ms a
    // jitter of 1e-4 rad already reads as 1 rad/s² in the acceleration check.
    let opts = IkOptions {
        position_tolerance_m: 1e-7,
        orientation_tolerance_rad: 1e-6,
        ..IkOptions::default()
    };
    let mut slowdown = 1.0;
    loop {
        let profile = Trapezoid::new(v / slowdown, a / (slowdown * slowdown));
        let n = profile.sample_count(period_s);
        let mut samples = Vec::with_capacity(n);
        let mut seed = *from;
        for k in 1..=n {
            let s = if k == n {
                1.0
            } else {
                profile.at(k as f64 * period_s)
            };
            let pose = if k == n {
                *target
            } else {
                interpolate(&start, target, s)
            };
            let q = model
                .ik(&pose, &seed, &opts)
                .map_err(|e| PlanError::LineUnreachable {
                    percent: 100.0 * s,
                    reason: e.to_string(),
                })?
                .joints;
            for (i, j) in model.joints().iter().enumerate() {
                let jump = (q[i] - seed[i]).abs();
                if jump > MAX_STEP_RAD {
                    return Err(PlanError::Discontinuous {
                        joint: j.name.clone(),
                        jump_rad: jump,
                        period_ms: period_s * 1e3,
                        percent: 100.0 * s,
                    });
                }
            }
            samples.push(q);
            seed = q;
        }
        let trajectory = Trajectory {
            period_s,
            start: *from,
            samples,
        };
        let (rv, jv) = trajectory.peak_velocity_ratio(model);
        let (ra, ja) = trajectory.peak_acceleration_ratio(model);
        let over_v = rv / limits.velocity_scale;
        let over_a = (ra / limits.acceleration_scale).sqrt();
        if over_v <= 1.0 && over_a <= 1.0 {
            return Ok(trajectory);
        }
        let (factor, joint) = if over_v >= over_a {
            (over_v, jv)
        } else {
            (over_a, ja)
        };
        slowdown *= factor * 1.05;
        if slowdown > 16.0 {
            return Err(PlanError::TooFast {
                joint: model.joints()[joint].name.clone(),
                factor: slowdown,
            });
        }
    }
}

/// `pose` turned by `angle` about the vertical (base z) through its own origin: the thesis'
/// rotation of the held object about the z axis through the grasp (3.2).
pub fn turned_about_vertical(pose: &Isometry3<f64>, angle: f64) -> Isometry3<f64> {
    let turn = UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), angle);
    Isometry3::from_parts(pose.translation, turn * pose.rotation)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_reaches_one_and_respects_its_limits() {
        for (v, a) in [(0.5, 0.8), (10.0, 0.5), (0.2, 100.0)] {
            let p = Trapezoid::new(v, a);
            assert!((p.at(p.duration_s()) - 1.0).abs() < 1e-12);
            assert_eq!(p.at(0.0), 0.0);
            let dt = 1e-3;
            let mut prev = 0.0;
            let mut prev_rate = 0.0;
            let mut t = dt;
            while t <= p.duration_s() {
                let s = p.at(t);
                let rate = (s - prev) / dt;
                assert!(rate <= v.min(a.sqrt()) * 1.0001 + 1e-9, "rate {rate} v {v}");
                assert!(((rate - prev_rate) / dt).abs() <= a * 1.01 + 1e-6);
                assert!(s >= prev);
                prev = s;
                prev_rate = rate;
                t += dt;
            }
        }
    }

    #[test]
    fn joint_move_is_within_limits_and_ends_at_the_goal() {
        let model = ArmModel::default();
        let from = [0.0; 7];
        let to = [1.0, -0.5, 0.3, 1.2, -0.2, 0.8, 2.0];
        let l = MotionLimits::default();
        let t = joint_move(&model, &from, &to, &l, 0.01).unwrap();
        assert_eq!(t.end(), to);
        let (rv, _) = t.peak_velocity_ratio(&model);
        let (ra, _) = t.peak_acceleration_ratio(&model);
        assert!(rv <= l.velocity_scale * 1.01, "{rv}");
        assert!(ra <= l.acceleration_scale * 1.1, "{ra}");
        // The slowest joint sets the pace: arm_4 (0.4189 rad/s) over 1.2 rad.
        assert!(t.duration_s() > 1.2 / (0.4189 * 0.8));
        assert!(
            joint_move(&model, &to, &to, &l, 0.01)
                .unwrap()
                .samples
                .is_empty()
        );
    }

    #[test]
    fn cartesian_line_keeps_the_tcp_on_the_line() {
        let model = ArmModel::default();
        // A posture in front of the arm, then 10 cm along a straight line.
        let from = [0.3, 0.6, 0.0, 1.2, 0.0, 0.8, 0.0];
        let start = model.fk(&from);
        let mut target = start;
        target.translation.vector += nalgebra::Vector3::new(0.05, -0.05, -0.06);
        let l = MotionLimits::default();
        let t = cartesian_move(&model, &from, &target, &l, 0.01).unwrap();
        let dir = (target.translation.vector - start.translation.vector).normalize();
        for q in t.positions() {
            let p = model.fk(q);
            let d = p.translation.vector - start.translation.vector;
            let off_line = (d - dir * d.dot(&dir)).norm();
            assert!(off_line < 5e-4, "{off_line}");
            assert!(p.rotation.angle_to(&start.rotation) < 2e-3);
        }
        let end = model.fk(&t.end());
        assert!((end.translation.vector - target.translation.vector).norm() < 5e-4);
        let (rv, _) = t.peak_velocity_ratio(&model);
        assert!(rv <= l.velocity_scale * 1.01);
    }

    #[test]
    fn turning_about_the_vertical_keeps_the_position() {
        let pose = Isometry3::from_parts(
            Translation3::new(0.4, -0.2, 0.6),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.3),
        );
        let turned = turned_about_vertical(&pose, 0.5);
        assert_eq!(turned.translation, pose.translation);
        let z0 = pose.rotation * nalgebra::Vector3::z();
        let z1 = turned.rotation * nalgebra::Vector3::z();
        assert!((z0 - z1).norm() < 1e-12);
        let y0 = pose.rotation * nalgebra::Vector3::y();
        let y1 = turned.rotation * nalgebra::Vector3::y();
        assert!((y0.y.atan2(y0.x) + 0.5 - y1.y.atan2(y1.x)).abs() < 1e-9);
    }
}
