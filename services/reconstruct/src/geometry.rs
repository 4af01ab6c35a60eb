//! Rotations about an axis through a point, and the parts of a rotation about and across an
//! axis.

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

/// The rotation by `angle_rad` (right-handed) about the line through `point` along `axis`:
/// `x ↦ point + R (x − point)`.
pub fn rotation_about(
    point: &Point3<f64>,
    axis: &Unit<Vector3<f64>>,
    angle_rad: f64,
) -> Isometry3<f64> {
    let rotation = UnitQuaternion::from_axis_angle(axis, angle_rad);
    let t = point.coords - rotation * point.coords;
    Isometry3::from_parts(Translation3::from(t), rotation)
}

/// The twist of `rotation` about `axis` (swing–twist decomposition), in (−π, π].
pub fn twist_angle(rotation: &UnitQuaternion<f64>, axis: &Unit<Vector3<f64>>) -> f64 {
    let q = rotation.quaternion();
    let along = q.imag().dot(axis);
    if along == 0.0 && q.w == 0.0 {
        // A half turn about a perpendicular axis: no defined twist.
        return 0.0;
    }
    wrap_angle(2.0 * along.atan2(q.w))
}

/// How far `rotation` tilts `axis` (rad): the angle between `axis` and `rotation · axis`.
pub fn tilt_angle(rotation: &UnitQuaternion<f64>, axis: &Unit<Vector3<f64>>) -> f64 {
    (rotation * axis.into_inner())
        .dot(axis)
        .clamp(-1.0, 1.0)
        .acos()
}

/// `a` moved into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r == -PI { PI } else { r }
}

/// Two unit vectors that span the plane across `axis`.
pub(crate) fn plane_basis(axis: &Unit<Vector3<f64>>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = axis.cross(&helper).normalize();
    let e2 = axis.cross(&e1);
    (e1, e2)
}

pub(crate) fn to_f64(p: &Point3<f32>) -> Point3<f64> {
    p.cast::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_about_keeps_the_axis_fixed() {
        let c = Point3::new(0.7, 0.1, 0.5);
        let t = rotation_about(&c, &Vector3::z_axis(), 0.3);
        assert!((t * Point3::new(0.7, 0.1, 2.0) - Point3::new(0.7, 0.1, 2.0)).norm() < 1e-12);
        let p = t * Point3::new(0.8, 0.1, 0.5);
        assert!(
            (p - Point3::new(0.7 + 0.1 * 0.3f64.cos(), 0.1 + 0.1 * 0.3f64.sin(), 0.5)).norm()
                < 1e-12
        );
    }

    #[test]
    fn twist_and_tilt() {
        let z = Vector3::z_axis();
        let r = UnitQuaternion::from_axis_angle(&z, 2.5)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.0);
        assert!((twist_angle(&r, &z) - 2.5).abs() < 1e-12);
        let r = UnitQuaternion::from_axis_angle(&z, -3.0);
        assert!((twist_angle(&r, &z) + 3.0).abs() < 1e-12);
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.05);
        assert!((tilt_angle(&(tilt * r), &z) - 0.05).abs() < 1e-9);
        assert!((twist_angle(&(r * tilt), &z) + 3.0).abs() < 1e-3);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
    }
}
