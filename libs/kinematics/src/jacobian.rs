//! The geometric Jacobian of the TCP in the robot base frame: the IK's linearisation and the
//! velocity map for the trajectory code.

use nalgebra::{Isometry3, SMatrix, Vector3};

use crate::model::{ARM_DOF, ArmModel, Joints};

/// 6 × 7: a Jacobian of the arm (nalgebra names fixed sizes only up to 6).
pub type Matrix6x7<T> = SMatrix<T, 6, ARM_DOF>;

impl ArmModel {
    /// ∂(TCP twist)/∂q in the robot base frame: rows 0–2 the TCP's linear velocity (m/rad),
    /// rows 3–5 its angular velocity (rad/rad). Column i = [aᵢ × (p_tcp − pᵢ); aᵢ] with aᵢ the
    /// joint axis and pᵢ a point on it, both in the base frame.
    pub fn jacobian(&self, q: &Joints) -> Matrix6x7<f64> {
        self.jacobian_from_frames(&self.fk_frames(q))
    }

    /// [`Self::jacobian`] from [`Self::fk_frames`] already computed (the IK has them).
    pub fn jacobian_from_frames(&self, frames: &[Isometry3<f64>; ARM_DOF + 1]) -> Matrix6x7<f64> {
        let tcp = frames[ARM_DOF].translation.vector;
        let mut j = Matrix6x7::zeros();
        for (i, joint) in self.joints.iter().enumerate() {
            // The joint's rotation is about its own axis, so the link frame carries the axis.
            let axis: Vector3<f64> = frames[i].rotation * joint.axis.into_inner();
            let linear = axis.cross(&(tcp - frames[i].translation.vector));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&axis);
        }
        j
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_jacobian_matches_finite_differences() {
        let arm = ArmModel::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let h = 1e-6;
        for _ in 0..50 {
            let q: Joints = std::array::from_fn(|i| {
                let j = arm.joint(i);
                rng.random_range(j.lower_rad..j.upper_rad)
            });
            let jac = arm.jacobian(&q);
            for i in 0..ARM_DOF {
                let (mut plus, mut minus) = (q, q);
                plus[i] += h;
                minus[i] -= h;
                let (p, m) = (arm.fk(&plus), arm.fk(&minus));
                let linear = (p.translation.vector - m.translation.vector) / (2.0 * h);
                // Angular velocity: the rotation from minus to plus, in the base frame.
                let angular = (p.rotation * m.rotation.inverse()).scaled_axis() / (2.0 * h);
                let numeric = Vector6::new(
                    linear.x, linear.y, linear.z, angular.x, angular.y, angular.z,
                );
                let column = jac.column(i);
                assert!(
                    (column - numeric).norm() < 1e-6,
                    "joint {i} at {q:?}: {column} vs {numeric}"
                );
            }
        }
    }
}
