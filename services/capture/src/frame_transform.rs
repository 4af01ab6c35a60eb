//! Camera frame → robot base frame, applied as the cloud is written into shared memory.
//!
//! Every process after capture works in the base frame (z up, table horizontal), so the
//! transform is done once, here. Invalid (NaN) pixels stay NaN and keep their slot.

use nalgebra::{Isometry3, Point3};
use shared_types::PointXYZRGB;

/// Applies a rigid transform to points.
#[derive(Debug, Clone, Copy)]
pub struct FrameTransform {
    iso: Isometry3<f32>,
}

impl FrameTransform {
    /// `camera_in_base`: pose of the camera frame in the base frame (the extrinsics).
    pub fn new(camera_in_base: Isometry3<f32>) -> Self {
        Self {
            iso: camera_in_base,
        }
    }

    pub fn isometry(&self) -> &Isometry3<f32> {
        &self.iso
    }

    #[inline]
    pub fn apply(&self, p: &PointXYZRGB) -> PointXYZRGB {
        if !p.is_finite() {
            // NaN stays NaN bit for bit; ±∞ (never a valid measurement) becomes NaN too.
            return PointXYZRGB {
                rgb: p.rgb,
                ..PointXYZRGB::INVALID
            };
        }
        let q = self.iso * Point3::new(p.x, p.y, p.z);
        PointXYZRGB::new(q.x, q.y, q.z, p.rgb)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::config::Extrinsics;

    #[test]
    fn a_point_straight_ahead_of_the_default_camera_lands_in_front_and_below() {
        let t = FrameTransform::new(Extrinsics::default().pose().to_isometry());
        // 1 m along the optical axis, camera 1.1 m up looking 45° down.
        let p = t.apply(&PointXYZRGB::new(0.0, 0.0, 1.0, 9));
        let s = std::f32::consts::FRAC_1_SQRT_2;
        assert!(
            (p.x - s).abs() < 1e-5 && p.y.abs() < 1e-5 && (p.z - (1.1 - s)).abs() < 1e-5,
            "{p:?}"
        );
        assert_eq!(p.rgb, 9);
    }

    #[test]
    fn invalid_pixels_stay_invalid_with_their_colour() {
        let t = FrameTransform::new(Extrinsics::default().pose().to_isometry());
        let p = t.apply(&PointXYZRGB {
            rgb: 5,
            ..PointXYZRGB::INVALID
        });
        assert!(!p.is_finite());
        assert_eq!(p.rgb, 5);
        let q = t.apply(&PointXYZRGB::new(f32::INFINITY, 0.0, 1.0, 0));
        assert!(q.x.is_nan());
    }
}
