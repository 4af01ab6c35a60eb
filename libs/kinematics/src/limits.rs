//! Joint limits: whether a joint vector is one the arm can be in (hardware reference 2.2: the
//! URDF limits, `safety_offset` already taken off the hardware's).

use std::fmt;

use crate::model::{ArmModel, Joints};

/// A joint outside its limits (or not a number).
#[derive(Debug, Clone, PartialEq)]
pub struct LimitViolation {
    /// 0-based index (`0` is `arm_1_joint`).
    pub joint: usize,
    pub name: String,
    pub value_rad: f64,
    pub lower_rad: f64,
    pub upper_rad: f64,
}

impl fmt::Display for LimitViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} at {:.3} rad is outside [{:.3}, {:.3}]",
            self.name, self.value_rad, self.lower_rad, self.upper_rad
        )
    }
}

impl std::error::Error for LimitViolation {}

impl ArmModel {
    /// `Ok` if every joint is within [lower, upper] (limits included); else the first joint
    /// that is not (NaN is never within).
    pub fn check_limits(&self, q: &Joints) -> Result<(), LimitViolation> {
        for (i, (j, &v)) in self.joints().iter().zip(q).enumerate() {
            if !(v >= j.lower_rad && v <= j.upper_rad) {
                return Err(LimitViolation {
                    joint: i,
                    name: j.name.clone(),
                    value_rad: v,
                    lower_rad: j.lower_rad,
                    upper_rad: j.upper_rad,
                });
            }
        }
        Ok(())
    }

    /// The joint farthest outside its limits and by how much (rad), `None` if all are within.
    pub fn worst_violation(&self, q: &Joints) -> Option<(LimitViolation, f64)> {
        let mut worst: Option<(LimitViolation, f64)> = None;
        for (i, (j, &v)) in self.joints().iter().zip(q).enumerate() {
            let excess = if v.is_nan() {
                f64::INFINITY
            } else {
                (j.lower_rad - v).max(v - j.upper_rad)
            };
            if excess > 0.0 && worst.as_ref().is_none_or(|(_, w)| excess > *w) {
                let violation = LimitViolation {
                    joint: i,
                    name: j.name.clone(),
                    value_rad: v,
                    lower_rad: j.lower_rad,
                    upper_rad: j.upper_rad,
                };
                worst = Some((violation, excess));
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::HOME;

    #[test]
    fn a_violation_names_the_joint_value_and_range() {
        let arm = ArmModel::default();
        assert!(arm.check_limits(&HOME).is_ok());
        let mut q = HOME;
        q[3] = 2.3;
        let v = arm.check_limits(&q).unwrap_err();
        assert_eq!((v.joint, v.name.as_str()), (3, "arm_4_joint"));
        assert_eq!(
            v.to_string(),
            "arm_4_joint at 2.300 rad is outside [-2.160, 2.160]"
        );
        // The limits themselves are allowed.
        q[3] = 2.16;
        assert!(arm.check_limits(&q).is_ok());
        q[5] = f64::NAN;
        assert_eq!(arm.check_limits(&q).unwrap_err().name, "arm_6_joint");
    }

    #[test]
    fn the_worst_violation_is_the_largest_excess() {
        let arm = ArmModel::default();
        assert!(arm.worst_violation(&HOME).is_none());
        let mut q = HOME;
        q[1] = 2.2; // 0.08 beyond
        q[6] = -3.1; // 0.16 beyond
        let (v, excess) = arm.worst_violation(&q).unwrap();
        assert_eq!(v.name, "arm_7_joint");
        assert!((excess - 0.16).abs() < 1e-12);
    }
}
