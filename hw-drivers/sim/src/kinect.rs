//! The Kinect v1 as a measuring instrument: intrinsics, mount, range, and the depth error
//! model of `../shared/docs/hardware-reference.md` §3.
//!
//! A simulated depth pixel (§3.5) is
//!
//! ```text
//! Z_noisy = quantise(Z + N(0, σ_z(Z, θ)²))          axial
//! σ_z(Z, θ) = 0.0012 + 0.0019 (Z − 0.4)²  [+ 0.0001/√Z · θ² / (π/2 − θ)²]   (Nguyen et al.)
//! quantise: Z → raw = round((3.3309495161 − 1/Z) / 0.0030711016) → 1 / (3.3309495161 − 0.0030711016 raw)
//! (u, v) jittered by N(0, σ_L²) px, σ_L = 0.8 + 0.035 θ/(π/2 − θ)        lateral
//! ```
//!
//! so the depth step between neighbouring raw values grows with Z² (0.8 mm at 0.5 m, 12 mm at
//! 2 m) and the noise too (1.9 mm at 1 m, 6.1 mm at 2 m). A pixel is NaN (no data) when its
//! depth is outside `[min_range_m, max_range_m]`, when the surface is seen at more than
//! `max_incidence_deg` from its normal, or when the IR projector, offset from the IR camera by
//! the stereo baseline (≈ 7.5 cm), cannot light it (its shadow).

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use shared_types::Pose;
use shared_types::config::{Extrinsics, Validator};

/// Raw-disparity fit of the hardware reference §3.3: `Z [m] = 1 / (A − B·raw)`.
pub const DISPARITY_A: f64 = 3.330_949_516_1;
pub const DISPARITY_B: f64 = 0.003_071_101_6;
/// Raw 2047 means "no data"; valid raw values are below it.
pub const RAW_NO_DATA: u16 = 2047;

/// The simulated camera: the `[camera]` table of a scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KinectConfig {
    /// Image size (px).
    pub width: u32,
    pub height: u32,
    /// Depth camera intrinsics (px). Default: ROS's Kinect depth/IR defaults (f = ZPD/ZPPS =
    /// 575.8157, principal point = RGB default − (5, 4)).
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Pose of the optical frame (z forward, x right, y down) in the base frame.
    pub translation_m: [f64; 3],
    pub rpy_rad: [f64; 3],
    /// IR projector position in the optical frame (m): the stereo baseline.
    pub projector_offset_m: [f64; 3],
    /// Valid depth window (m).
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Surfaces seen at a larger angle from their normal give no data (deg).
    pub max_incidence_deg: f64,
    /// Axial and lateral noise on/off (off: exact geometry, for tests of the geometry).
    pub noise: bool,
    /// Disparity quantisation on/off.
    pub quantize: bool,
    /// Projector shadows on/off.
    pub shadows: bool,
}

impl Default for KinectConfig {
    fn default() -> Self {
        let e = Extrinsics::default();
        Self {
            width: 640,
            height: 480,
            fx: 575.8157,
            fy: 575.8157,
            cx: 314.5,
            cy: 235.5,
            translation_m: e.translation_m,
            rpy_rad: e.rpy_rad,
            projector_offset_m: [-0.075, 0.0, 0.0],
            min_range_m: 0.5,
            max_range_m: 5.0,
            max_incidence_deg: 78.0,
            noise: true,
            quantize: true,
            shadows: true,
        }
    }
}

impl KinectConfig {
    /// Optical frame → base frame.
    pub fn camera_pose(&self) -> Isometry3<f32> {
        Pose::from_translation_rpy(self.translation_m, self.rpy_rad).to_isometry()
    }

    /// Projector frame → base frame (same orientation as the camera, offset by the baseline).
    pub fn projector_pose(&self) -> Isometry3<f32> {
        let [x, y, z] = self.projector_offset_m;
        self.camera_pose() * Isometry3::translation(x as f32, y as f32, z as f32)
    }

    /// Checks the values; keys are relative to the `[camera]` section.
    pub fn validate(&self, v: &mut Validator) {
        v.in_range("width", self.width, 1, 4096);
        v.in_range("height", self.height, 1, 4096);
        v.in_range("fx", self.fx, 1.0, 10_000.0);
        v.in_range("fy", self.fy, 1.0, 10_000.0);
        v.in_range("cx", self.cx, -1.0, f64::from(self.width));
        v.in_range("cy", self.cy, -1.0, f64::from(self.height));
        v.finite_within("translation_m", &self.translation_m, 10.0);
        v.finite_within("rpy_rad", &self.rpy_rad, 2.0 * std::f64::consts::PI);
        v.finite_within("projector_offset_m", &self.projector_offset_m, 0.5);
        v.in_range("min_range_m", self.min_range_m, 0.0, 20.0);
        v.in_range("max_range_m", self.max_range_m, 0.0, 20.0);
        if self.min_range_m >= self.max_range_m {
            v.problem(
                "max_range_m",
                self.max_range_m,
                format!("must be greater than min_range_m ({})", self.min_range_m),
            );
        }
        v.in_range("max_incidence_deg", self.max_incidence_deg, 0.0, 90.0);
    }
}

/// Raw 11-bit disparity of a depth (m), [`RAW_NO_DATA`] outside what the fit can express.
pub fn depth_to_raw(z_m: f64) -> u16 {
    if z_m.is_nan() || z_m <= 0.0 {
        return RAW_NO_DATA;
    }
    let raw = ((DISPARITY_A - 1.0 / z_m) / DISPARITY_B).round();
    if (0.0..f64::from(RAW_NO_DATA)).contains(&raw) {
        raw as u16
    } else {
        RAW_NO_DATA
    }
}

/// Depth (m) of a raw disparity; `None` for "no data" or values past the fit's pole.
pub fn raw_to_depth(raw: u16) -> Option<f64> {
    if raw >= RAW_NO_DATA {
        return None;
    }
    let d = DISPARITY_A - DISPARITY_B * f64::from(raw);
    (d > 0.0).then(|| 1.0 / d)
}

/// Depth as the sensor reports it: snapped to the nearest raw disparity step.
pub fn quantize_depth(z_m: f64) -> Option<f64> {
    raw_to_depth(depth_to_raw(z_m))
}

/// Axial noise σ_z (m) at depth `z_m` for a surface seen at `incidence_rad` from its normal
/// (Nguyen, Izadi, Lovell 2012; valid for 10°–60°, the large-angle term beyond).
pub fn axial_sigma_m(z_m: f64, incidence_rad: f64) -> f64 {
    let base = 0.0012 + 0.0019 * (z_m - 0.4).powi(2);
    let theta = incidence_rad.clamp(0.0, std::f64::consts::FRAC_PI_2 - 1e-3);
    let grazing = 0.0001 / z_m.max(1e-3).sqrt() * theta.powi(2)
        / (std::f64::consts::FRAC_PI_2 - theta).powi(2);
    base + grazing
}

/// Lateral noise σ_L (px) for a surface seen at `incidence_rad` from its normal.
pub fn lateral_sigma_px(base_px: f64, incidence_rad: f64) -> f64 {
    let theta = incidence_rad.clamp(0.0, std::f64::consts::FRAC_PI_2 - 1e-3);
    base_px + 0.035 * theta / (std::f64::consts::FRAC_PI_2 - theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_disparity_matches_the_reference_table() {
        // hardware-reference §3.3: Z → raw
        for (z, raw) in [(0.5, 433), (1.0, 759), (2.0, 922), (4.0, 1003)] {
            let got = depth_to_raw(z);
            assert!(
                (i32::from(got) - raw).abs() <= 1,
                "Z = {z}: raw {got}, table {raw}"
            );
        }
        assert_eq!(depth_to_raw(f64::NAN), RAW_NO_DATA);
        assert_eq!(depth_to_raw(0.1), RAW_NO_DATA);
        assert_eq!(raw_to_depth(RAW_NO_DATA), None);
    }

    #[test]
    fn quantisation_step_grows_with_depth_squared() {
        let step = |z: f64| {
            let raw = depth_to_raw(z);
            raw_to_depth(raw + 1).unwrap() - raw_to_depth(raw).unwrap()
        };
        // 0.0030711 · Z² per raw unit: 3.1 mm at 1 m, 12.3 mm at 2 m.
        assert!((step(1.0) - 0.0031).abs() < 0.0002, "{}", step(1.0));
        assert!((step(2.0) - 0.0123).abs() < 0.0008, "{}", step(2.0));
        let q = quantize_depth(1.234).unwrap();
        assert!((q - 1.234).abs() <= step(1.234) / 2.0 + 1e-9);
    }

    #[test]
    fn noise_model_values_of_the_reference() {
        assert!((axial_sigma_m(1.0, 0.0) - 0.001884).abs() < 1e-6);
        assert!((axial_sigma_m(2.0, 0.0) - 0.006064).abs() < 1e-6);
        assert!(axial_sigma_m(1.0, 1.3) > 2.0 * axial_sigma_m(1.0, 0.3));
        assert_eq!(lateral_sigma_px(0.8, 0.0), 0.8);
    }

    #[test]
    fn default_camera_is_valid_and_projector_is_beside_it() {
        let c = KinectConfig::default();
        let mut v = Validator::default();
        c.validate(&mut v);
        v.finish(std::path::Path::new("scene.toml")).unwrap();
        let d = (c.projector_pose().translation.vector - c.camera_pose().translation.vector).norm();
        assert!((d - 0.075).abs() < 1e-6);
    }

    #[test]
    fn inverted_range_is_refused() {
        let c = KinectConfig {
            min_range_m: 3.0,
            max_range_m: 1.0,
            ..Default::default()
        };
        let mut v = Validator::default();
        v.section("camera", |v| c.validate(v));
        let err = v
            .finish(std::path::Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("camera.max_range_m = 1.0: must be greater than min_range_m (3)"),
            "{err}"
        );
    }
}
