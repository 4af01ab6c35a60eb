//! A rigid transform that fits in shared memory.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// Translation in metres and a unit quaternion `[x, y, z, w]`: the pose of a child frame
/// (e.g. the camera) expressed in a parent frame (e.g. the robot base).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("autodidact::Pose")]
#[repr(C)]
pub struct Pose {
    pub translation_m: [f32; 3],
    pub rotation_xyzw: [f32; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    pub const IDENTITY: Self = Self {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };

    /// From roll, pitch, yaw (rad, applied as R = Rz(yaw)·Ry(pitch)·Rx(roll), the URDF
    /// convention) and a translation in metres.
    pub fn from_translation_rpy(translation_m: [f64; 3], rpy_rad: [f64; 3]) -> Self {
        let iso = Isometry3::from_parts(
            Translation3::new(translation_m[0], translation_m[1], translation_m[2]),
            UnitQuaternion::from_euler_angles(rpy_rad[0], rpy_rad[1], rpy_rad[2]),
        );
        Self::from_isometry(&iso.cast::<f32>())
    }

    pub fn from_isometry(iso: &Isometry3<f32>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.quaternion();
        Self {
            translation_m: [t.x, t.y, t.z],
            rotation_xyzw: [q.i, q.j, q.k, q.w],
        }
    }

    /// The isometry; the quaternion is renormalised because a message may come from a peer
    /// that rounded it.
    pub fn to_isometry(&self) -> Isometry3<f32> {
        let [x, y, z, w] = self.rotation_xyzw;
        let [tx, ty, tz] = self.translation_m;
        Isometry3::from_parts(
            Translation3::from(Vector3::new(tx, ty, tz)),
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        )
    }

    pub fn is_finite(&self) -> bool {
        self.translation_m.iter().all(|v| v.is_finite())
            && self.rotation_xyzw.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn rpy_yaw_quarter_turn_maps_x_to_y() {
        let p = Pose::from_translation_rpy([1.0, 2.0, 3.0], [0.0, 0.0, FRAC_PI_2]);
        let v = p.to_isometry() * nalgebra::Point3::new(1.0f32, 0.0, 0.0);
        assert!(
            (v - nalgebra::Point3::new(1.0, 3.0, 3.0)).norm() < 1e-6,
            "{v}"
        );
    }

    #[test]
    fn isometry_round_trip_keeps_pose() {
        let p = Pose::from_translation_rpy([0.1, -0.2, 1.3], [0.3, -0.7, 2.1]);
        let q = Pose::from_isometry(&p.to_isometry());
        for (a, b) in p.rotation_xyzw.iter().zip(q.rotation_xyzw) {
            assert!((a - b).abs() < 1e-6);
        }
        assert_eq!(p.translation_m, q.translation_m);
        assert!(p.is_finite());
        assert!(
            !Pose {
                translation_m: [f32::NAN, 0.0, 0.0],
                ..p
            }
            .is_finite()
        );
    }
}
