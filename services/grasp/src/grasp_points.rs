//! A top-down grasp as the thesis writes it: two finger tips and the TCP (a row of M^spe,
//! eq. 2.47), and the gripper pose it stands for.
//!
//! Gripper frame as in `sim::world` and the arm's TCP: origin midway between the finger tips,
//! +z the approach (base −z for a grasp from above), +y the closing axis pointing at finger 1,
//! x = y × z.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// p₁ᵗⁱᵖ, p_TCP, p₂ᵗⁱᵖ (base frame, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspPoints {
    pub tip1: Point3<f32>,
    pub tcp: Point3<f32>,
    pub tip2: Point3<f32>,
}

impl GraspPoints {
    /// Distance between the finger tips in x, y (m): the jaw opening before closing.
    pub fn opening_m(&self) -> f32 {
        let d = self.tip1 - self.tip2;
        (d.x * d.x + d.y * d.y).sqrt()
    }

    /// Unit closing axis in x, y, from finger 2 towards finger 1 (gripper +y); `None` when the
    /// tips coincide in x, y.
    pub fn closing_axis(&self) -> Option<Vector3<f32>> {
        crate::geometric::horizontal_unit(self.tip1 - self.tip2)
    }

    /// The midpoint between the finger tips: where the gripper frame's origin goes.
    pub fn tip_centre(&self) -> Point3<f32> {
        nalgebra::center(&self.tip1, &self.tip2)
    }

    /// Gripper pose in the base frame: origin at the tip centre, approach straight down,
    /// closing along [`closing_axis`](Self::closing_axis).
    pub fn gripper_pose(&self) -> Option<Isometry3<f32>> {
        let y = self.closing_axis()?;
        let z = Vector3::new(0.0, 0.0, -1.0);
        let x = y.cross(&z);
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        Some(Isometry3::from_parts(
            Translation3::from(self.tip_centre().coords),
            UnitQuaternion::from_rotation_matrix(&rot),
        ))
    }

    /// Every coordinate finite.
    pub fn is_finite(&self) -> bool {
        [self.tip1, self.tcp, self.tip2]
            .iter()
            .all(|p| p.iter().all(|v| v.is_finite()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closing_along_base_y_is_a_half_turn_about_y() {
        let g = GraspPoints {
            tip1: Point3::new(0.7, 0.03, 0.55),
            tcp: Point3::new(0.7, 0.0, 0.55),
            tip2: Point3::new(0.7, -0.03, 0.55),
        };
        let pose = g.gripper_pose().unwrap();
        let expected = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f32::consts::PI);
        assert!(pose.rotation.angle_to(&expected) < 1e-5);
        // Finger 1 sits at gripper +y.
        let tip1_local = pose.inverse_transform_point(&g.tip1);
        assert!((tip1_local - Point3::new(0.0, 0.03, 0.0)).norm() < 1e-6);
        assert!((g.opening_m() - 0.06).abs() < 1e-6);
    }
}
