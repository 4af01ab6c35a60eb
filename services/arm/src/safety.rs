//! What the arm refuses before any frame is sent: targets outside the joint limits, outside
//! the configured workspace box or below the table, and trajectories that would pass through
//! the table or exceed the joints' velocity and acceleration limits.
//!
//! The checks run on the whole plan of a goal (every Cartesian target and every 10 ms sample
//! of every segment) before the first set-point goes out, so a goal is either refused whole
//! or started with nothing unsafe in it.

use kinematics::{ArmModel, Joints};
use nalgebra::{Isometry3, Point3};
use thiserror::Error;

use crate::config::SafetyConfig;
use crate::trajectory::{MotionLimits, Trajectory};

/// Why a target or a trajectory is unsafe. Every message names the step, the point and the
/// limit.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Unsafe {
    #[error(
        "{step}: TCP target ({:.3}, {:.3}, {:.3}) m is outside the workspace box \
         [{:.3}, {:.3}] x [{:.3}, {:.3}] x [{:.3}, {:.3}] ({axis} = {value:.3})",
        p[0], p[1], p[2], min[0], max[0], min[1], max[1], min[2], max[2]
    )]
    OutsideWorkspace {
        step: &'static str,
        p: [f64; 3],
        min: [f64; 3],
        max: [f64; 3],
        axis: &'static str,
        value: f64,
    },
    #[error(
        "{step}: {what} at z = {z:.3} m is below the table top {table:.3} m plus the clearance \
         {clearance:.3} m"
    )]
    BelowTable {
        step: &'static str,
        what: String,
        z: f64,
        table: f64,
        clearance: f64,
    },
    #[error("{step}: {0}", .violation)]
    JointLimit {
        step: &'static str,
        violation: String,
    },
    #[error(
        "{step}: {joint} would move at {ratio:.0} % of its {kind} limit (the plan may use \
         {allowed:.0} %)"
    )]
    TooFast {
        step: &'static str,
        joint: String,
        kind: &'static str,
        ratio: f64,
        allowed: f64,
    },
    #[error("{step}: the target pose is not finite or its quaternion is not a rotation")]
    InvalidPose { step: &'static str },
}

/// The safety envelope of one arm.
#[derive(Debug, Clone)]
pub struct SafetyEnvelope {
    config: SafetyConfig,
}

impl SafetyEnvelope {
    pub fn new(config: SafetyConfig) -> Self {
        Self { config }
    }

    pub fn config(&self) -> &SafetyConfig {
        &self.config
    }

    fn over_table(&self, p: &Point3<f64>) -> bool {
        let c = &self.config;
        (p.x - c.table_center_m[0]).abs() <= c.table_size_m[0] / 2.0
            && (p.y - c.table_center_m[1]).abs() <= c.table_size_m[1] / 2.0
    }

    /// A Cartesian target of a sequence: finite, inside the workspace box, the TCP above the
    /// table.
    pub fn check_target(&self, step: &'static str, tcp: &Isometry3<f64>) -> Result<(), Unsafe> {
        let t = tcp.translation.vector;
        let q = tcp.rotation.quaternion();
        if !(t.iter().all(|v| v.is_finite()) && q.coords.iter().all(|v| v.is_finite())) {
            return Err(Unsafe::InvalidPose { step });
        }
        let c = &self.config;
        let p = [t.x, t.y, t.z];
        for (i, axis) in ["x", "y", "z"].into_iter().enumerate() {
            if p[i] < c.workspace_min_m[i] || p[i] > c.workspace_max_m[i] {
                return Err(Unsafe::OutsideWorkspace {
                    step,
                    p,
                    min: c.workspace_min_m,
                    max: c.workspace_max_m,
                    axis,
                    value: p[i],
                });
            }
        }
        if t.z < c.table_top_z_m + c.tcp_clearance_m {
            return Err(Unsafe::BelowTable {
                step,
                what: "the TCP".into(),
                z: t.z,
                table: c.table_top_z_m,
                clearance: c.tcp_clearance_m,
            });
        }
        Ok(())
    }

    /// One posture: joint limits, the TCP above the table (anywhere over it), every joint
    /// frame at least the link clearance above it.
    pub fn check_posture(
        &self,
        step: &'static str,
        model: &ArmModel,
        q: &Joints,
    ) -> Result<(), Unsafe> {
        model.check_limits(q).map_err(|v| Unsafe::JointLimit {
            step,
            violation: v.to_string(),
        })?;
        let c = &self.config;
        let frames = model.fk_frames(q);
        let (tcp, joints) = frames.split_last().expect("fk_frames has the TCP last");
        let p = Point3::from(tcp.translation.vector);
        if self.over_table(&p) && p.z < c.table_top_z_m + c.tcp_clearance_m {
            return Err(Unsafe::BelowTable {
                step,
                what: "the TCP".into(),
                z: p.z,
                table: c.table_top_z_m,
                clearance: c.tcp_clearance_m,
            });
        }
        for (i, f) in joints.iter().enumerate() {
            let p = Point3::from(f.translation.vector);
            if self.over_table(&p) && p.z < c.table_top_z_m + c.link_clearance_m {
                return Err(Unsafe::BelowTable {
                    step,
                    what: model.joints()[i].name.clone(),
                    z: p.z,
                    table: c.table_top_z_m,
                    clearance: c.link_clearance_m,
                });
            }
        }
        Ok(())
    }

    /// A whole segment: every sample's posture, and the joints' velocity and acceleration
    /// within the planning limits.
    pub fn check_trajectory(
        &self,
        step: &'static str,
        model: &ArmModel,
        trajectory: &Trajectory,
        limits: &MotionLimits,
    ) -> Result<(), Unsafe> {
        for q in trajectory.positions() {
            self.check_posture(step, model, q)?;
        }
        let (rv, jv) = trajectory.peak_velocity_ratio(model);
        // 2 % over the scaled limit is discretisation of the profile's corners; more is a bug.
        if rv > limits.velocity_scale * 1.02 {
            return Err(Unsafe::TooFast {
                step,
                joint: model.joints()[jv].name.clone(),
                kind: "velocity",
                ratio: 100.0 * rv,
                allowed: 100.0 * limits.velocity_scale,
            });
        }
        let (ra, ja) = trajectory.peak_acceleration_ratio(model);
        if ra > 1.0 {
            return Err(Unsafe::TooFast {
                step,
                joint: model.joints()[ja].name.clone(),
                kind: "acceleration",
                ratio: 100.0 * ra,
                allowed: 100.0 * limits.acceleration_scale,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn down(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        )
    }

    #[test]
    fn targets_outside_the_box_or_below_the_table_are_named() {
        let s = SafetyEnvelope::new(SafetyConfig::default());
        assert!(s.check_target("descend", &down(0.45, -0.2, 0.55)).is_ok());
        let e = s
            .check_target("descend", &down(0.45, -0.9, 0.55))
            .unwrap_err();
        assert!(
            matches!(e, Unsafe::OutsideWorkspace { axis: "y", .. }),
            "{e}"
        );
        assert!(e.to_string().contains("descend"));
        let e = s
            .check_target("lower", &down(0.45, -0.2, 0.501))
            .unwrap_err();
        assert!(matches!(e, Unsafe::BelowTable { .. }), "{e}");
        let mut bad = down(0.45, -0.2, 0.6);
        bad.translation.vector.x = f64::NAN;
        assert!(matches!(
            s.check_target("descend", &bad),
            Err(Unsafe::InvalidPose { .. })
        ));
    }

    #[test]
    fn postures_through_the_table_or_beyond_limits_are_refused() {
        let model = ArmModel::default();
        let s = SafetyEnvelope::new(SafetyConfig::default());
        assert!(s.check_posture("idle", &model, &[0.0; 7]).is_ok());
        let mut q = [0.0; 7];
        q[3] = 2.5;
        let e = s.check_posture("idle", &model, &q).unwrap_err();
        assert!(e.to_string().contains("arm_4_joint"), "{e}");
        // A table raised to the height of the idle pose's wrist: the wrist is in it.
        let mut c = SafetyConfig::default();
        let wrist = model.fk_frames(&[0.0; 7])[5].translation.vector;
        c.table_center_m = [wrist.x, wrist.y];
        c.table_top_z_m = wrist.z - 0.01;
        let e = SafetyEnvelope::new(c)
            .check_posture("idle", &model, &[0.0; 7])
            .unwrap_err();
        assert!(matches!(e, Unsafe::BelowTable { .. }), "{e}");
    }
}
