//! The `[registration]` table (later in `config/reconstruct.toml`): every parameter of the
//! registration with its unit and default. Every key is optional.
//!
//! ```toml
//! [registration]
//! axis = "z"                      # the turning axis in the views' frame
//! min_points_per_view = 50
//!
//! [registration.thesis]           # thesis 1.2.5
//! iterations = 100                # ΔR
//! span_object_sizes = 1.0         # r range: the centroid moves ± this many object sizes
//! low_res_leaf_m = 0.005          # low-resolution views made when none are given
//!
//! [registration.refine]           # ICP point-to-plane, beyond the thesis
//! enabled = true
//! leaf_m = 0.0025
//! normal_neighbours = 20
//! axis_iterations = 30            # stage 1: axis position and turns jointly
//! constrained_iterations = 20     # stage 2: each view against the growing model
//! full_iterations = 20
//! max_correspondence_m = 0.02
//! min_correspondence_m = 0.005
//!
//! [registration.merge]
//! leaf_m = 0.002
//! statistical_neighbours = 16
//! radius_m = 0.006
//! ```

use serde::{Deserialize, Serialize};
use shared_types::config::{Validate, Validator};

use crate::RegistrationError;

/// A coordinate axis of the views' frame; the object turns right-handed about its `+`
/// direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    X,
    Y,
    /// Vertical in the robot base frame (the simulator's and the arm's frame).
    #[default]
    Z,
}

impl Axis {
    /// The unit vector.
    pub fn vector(self) -> nalgebra::Unit<nalgebra::Vector3<f64>> {
        match self {
            Axis::X => nalgebra::Vector3::x_axis(),
            Axis::Y => nalgebra::Vector3::y_axis(),
            Axis::Z => nalgebra::Vector3::z_axis(),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }

    /// `"x"`, `"y"` or `"z"` (either case).
    pub fn parse(s: &str) -> Option<Self> {
        match s.to_ascii_lowercase().as_str() {
            "x" => Some(Axis::X),
            "y" => Some(Axis::Y),
            "z" => Some(Axis::Z),
            _ => None,
        }
    }
}

/// The whole registration configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RegistrationConfig {
    /// The axis the object is turned about, in the views' frame (`"x"`, `"y"`, `"z"`).
    /// Default `"z"`: vertical in the robot base frame (thesis: "the rotation axis is always
    /// in direction of the gravity").
    pub axis: Axis,
    /// A view (and its low-resolution cloud, if given) needs at least this many finite
    /// points; fewer is an error naming the view. Default 50.
    pub min_points_per_view: usize,
    pub thesis: ThesisConfig,
    pub refine: RefineConfig,
    pub merge: MergeConfig,
}

impl Default for RegistrationConfig {
    fn default() -> Self {
        Self {
            axis: Axis::Z,
            min_points_per_view: 50,
            thesis: ThesisConfig::default(),
            refine: RefineConfig::default(),
            merge: MergeConfig::default(),
        }
    }
}

/// Thesis 1.2.5: the search of the rotation point along the camera ray.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThesisConfig {
    /// ΔR: how many scalings r are tried. Thesis: 100 (fig. 1.14). Default 100.
    pub iterations: usize,
    /// Half-width of the r range in object sizes: r runs over
    /// `1 ± span_object_sizes · size / ‖v_init‖`, so the shifted centroid moves by
    /// `± span_object_sizes · size` along the camera ray, where `size` is the largest extent
    /// of all (low-resolution) points across the axis. The visible surface's centroid lies
    /// less than one object size in front of the true axis, so 1.0 (the default) brackets
    /// it; with ΔR = 100 a 7 cm object is searched in 1.4 mm steps. The thesis does not give
    /// its range (fig. 1.13 shows r = 1.002925).
    pub span_object_sizes: f64,
    /// Voxel leaf (m) of the low-resolution view made from the full-resolution one when a
    /// view comes without one (the thesis' low-resolution clouds are perception's reduced
    /// clouds). Default 0.005.
    pub low_res_leaf_m: f64,
}

impl Default for ThesisConfig {
    fn default() -> Self {
        Self {
            iterations: 100,
            span_object_sizes: 1.0,
            low_res_leaf_m: 0.005,
        }
    }
}

/// ICP refinement (beyond the thesis, see [`crate::refine`]): point-to-plane, stage 1 the
/// axis position and all turns fitted jointly, stage 2 each view against the growing model
/// (constrained, then 6-DoF).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RefineConfig {
    /// `false`: the thesis result only. Default true.
    pub enabled: bool,
    /// Voxel leaf (m) of the views ICP works on (the full-resolution views are moved by the
    /// result). Default 0.0025.
    pub leaf_m: f64,
    /// Neighbours for the PCA normals (k nearest, including the point). Default 20.
    pub normal_neighbours: usize,
    /// Move every ICP point onto the plane of its neighbours (first-order moving least
    /// squares): removes the Kinect's disparity steps, which are fixed to the camera and
    /// bias the registration towards the same pose for every view. Default true.
    pub smooth: bool,
    /// ICP points seen at more than this angle (deg) between their normal and the ray to
    /// the camera are left out (their depth error is largest). Default 75.
    pub max_incidence_deg: f64,
    /// Each point weighs `cos^incidence_power` of that angle (a pair: the product of its
    /// two ends); 0 weighs all alike. Default 1.
    pub incidence_power: f64,
    /// ICP matches at most this many points of each view (evenly strided) against the
    /// others (all points serve as targets); 0: all. Default 1000.
    pub max_source_points: usize,
    /// Iteration limit of stage 1, the joint fit of the axis position and every view's
    /// turn about it; 0 switches it off (the thesis' axis and angles go to stage 2).
    /// Default 30.
    pub axis_iterations: usize,
    /// Stage 1 matches each view against the views whose nominal angle is within this
    /// (deg) of its own (at least the nearest one). Default 100: with 8 views at 45° the two
    /// neighbours on each side.
    pub pair_max_angle_deg: f64,
    /// Iteration limit of stage 2's constrained step (a turn about the axis + a shift across
    /// it, each view against the growing model); 0 skips it. Default 20.
    pub constrained_iterations: usize,
    /// Iteration limit of stage 2's 6-DoF step; 0 switches it off. Default 20.
    pub full_iterations: usize,
    /// A view's stage-2 pose replaces its stage-1 pose only if it lowers the view's RMS
    /// residual against all the other views by at least this fraction without losing
    /// inliers (stage 2 has 3 or 6 unknowns per view where stage 1 shares the axis).
    /// Default 0.05.
    pub view_min_gain: f64,
    /// The 6-DoF result is kept only if it lowers the view's RMS residual by at least this
    /// fraction (3 more unknowns always fit the noise a little better). Default 0.05.
    pub full_min_gain: f64,
    /// Eigen-directions of the normal equations (unknowns scaled to lengths) whose
    /// eigenvalue is below this fraction of the largest are not moved: what the surfaces
    /// do not constrain keeps its estimate. Default 0.001.
    pub degeneracy_ratio: f64,
    /// Correspondence distance (m) of the first iteration. Default 0.02.
    pub max_correspondence_m: f64,
    /// The distance shrinks by this factor per iteration … Default 0.8.
    pub shrink: f64,
    /// … down to this (m); the stage converges only there. Default 0.005.
    pub min_correspondence_m: f64,
    /// Pairs whose normals differ by more than this (deg) are not matched (front against
    /// back of a thin part). Default 60.
    pub max_normal_angle_deg: f64,
    /// Huber threshold in robust standard deviations (1.4826 × median |residual|).
    /// Default 1.345 (95 % efficiency on Gaussian noise).
    pub huber_k: f64,
    /// Floor (m) of the robust standard deviation, so noise-free data do not get a zero
    /// Huber threshold. Default 0.0005.
    pub sigma_floor_m: f64,
    /// Converged when an iteration turns by less than this (rad) … Default 1e-4.
    pub converge_rotation_rad: f64,
    /// … and shifts by less than this (m), at the smallest correspondence distance.
    /// Default 1e-5.
    pub converge_translation_m: f64,
    /// The 6-DoF stage is discarded (the constrained result kept) when it tilts the view's
    /// rotation away from the axis by more than this (deg). Default 3.
    pub max_tilt_deg: f64,
    /// A view needs at least this fraction of its ICP points matched, else its result is
    /// discarded (the starting pose kept) and it is flagged. Default 0.2.
    pub min_inlier_fraction: f64,
}

impl Default for RefineConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            leaf_m: 0.0025,
            normal_neighbours: 20,
            smooth: true,
            max_incidence_deg: 75.0,
            incidence_power: 1.0,
            max_source_points: 1000,
            axis_iterations: 30,
            pair_max_angle_deg: 100.0,
            constrained_iterations: 20,
            full_iterations: 20,
            view_min_gain: 0.05,
            full_min_gain: 0.05,
            degeneracy_ratio: 1e-3,
            max_correspondence_m: 0.02,
            shrink: 0.8,
            min_correspondence_m: 0.005,
            max_normal_angle_deg: 60.0,
            huber_k: 1.345,
            sigma_floor_m: 0.0005,
            converge_rotation_rad: 1e-4,
            converge_translation_m: 1e-5,
            max_tilt_deg: 3.0,
            min_inlier_fraction: 0.2,
        }
    }
}

/// The merged cloud.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MergeConfig {
    /// Voxel leaf (m): one point (the centroid) per occupied voxel; 0 keeps every point.
    /// Default 0.002.
    pub leaf_m: f64,
    /// Statistical outlier removal: mean distance to this many neighbours; 0 switches it
    /// off. Default 16.
    pub statistical_neighbours: usize,
    /// … a point whose mean distance exceeds the cloud's mean by this many standard
    /// deviations is removed. Default 2.0.
    pub statistical_std_ratio: f64,
    /// Radius outlier removal (m): points with fewer than `radius_min_neighbours` others
    /// within this radius are removed; 0 switches it off. Default 0.006.
    pub radius_m: f64,
    /// See `radius_m`. Default 3.
    pub radius_min_neighbours: usize,
}

impl Default for MergeConfig {
    fn default() -> Self {
        Self {
            leaf_m: 0.002,
            statistical_neighbours: 16,
            statistical_std_ratio: 2.0,
            radius_m: 0.006,
            radius_min_neighbours: 3,
        }
    }
}

impl Validate for RegistrationConfig {
    fn validate(&self, v: &mut Validator) {
        v.in_range(
            "min_points_per_view",
            self.min_points_per_view,
            3,
            10_000_000,
        );
        v.section("thesis", |v| {
            let t = &self.thesis;
            v.in_range("iterations", t.iterations, 2, 100_000);
            v.in_range("span_object_sizes", t.span_object_sizes, 0.01, 100.0);
            v.in_range("low_res_leaf_m", t.low_res_leaf_m, 0.0, 0.1);
        });
        v.section("refine", |v| {
            let r = &self.refine;
            v.in_range("leaf_m", r.leaf_m, 0.0, 0.05);
            v.in_range("normal_neighbours", r.normal_neighbours, 3, 100);
            v.in_range("max_incidence_deg", r.max_incidence_deg, 1.0, 90.0);
            v.in_range("incidence_power", r.incidence_power, 0.0, 10.0);
            v.in_range("max_source_points", r.max_source_points, 0, 10_000_000);
            v.in_range("view_min_gain", r.view_min_gain, 0.0, 1.0);
            v.in_range("axis_iterations", r.axis_iterations, 0, 10_000);
            v.in_range("pair_max_angle_deg", r.pair_max_angle_deg, 0.0, 180.0);
            v.in_range(
                "constrained_iterations",
                r.constrained_iterations,
                0,
                10_000,
            );
            v.in_range("full_iterations", r.full_iterations, 0, 10_000);
            v.in_range("full_min_gain", r.full_min_gain, 0.0, 1.0);
            v.in_range("degeneracy_ratio", r.degeneracy_ratio, 0.0, 1.0);
            v.in_range("max_correspondence_m", r.max_correspondence_m, 1e-4, 1.0);
            v.in_range("shrink", r.shrink, 0.1, 1.0);
            v.in_range("min_correspondence_m", r.min_correspondence_m, 1e-4, 1.0);
            if r.min_correspondence_m > r.max_correspondence_m {
                v.problem(
                    "min_correspondence_m",
                    r.min_correspondence_m,
                    format!(
                        "must not exceed max_correspondence_m ({})",
                        r.max_correspondence_m
                    ),
                );
            }
            v.in_range("max_normal_angle_deg", r.max_normal_angle_deg, 1.0, 180.0);
            v.in_range("huber_k", r.huber_k, 0.1, 100.0);
            v.in_range("sigma_floor_m", r.sigma_floor_m, 1e-6, 0.1);
            v.in_range("converge_rotation_rad", r.converge_rotation_rad, 0.0, 0.1);
            v.in_range("converge_translation_m", r.converge_translation_m, 0.0, 0.1);
            v.in_range("max_tilt_deg", r.max_tilt_deg, 0.0, 180.0);
            v.in_range("min_inlier_fraction", r.min_inlier_fraction, 0.0, 1.0);
        });
        v.section("merge", |v| {
            let m = &self.merge;
            v.in_range("leaf_m", m.leaf_m, 0.0, 0.1);
            v.in_range("statistical_neighbours", m.statistical_neighbours, 0, 100);
            v.in_range("statistical_std_ratio", m.statistical_std_ratio, 0.0, 100.0);
            v.in_range("radius_m", m.radius_m, 0.0, 0.1);
            v.in_range("radius_min_neighbours", m.radius_min_neighbours, 0, 100);
        });
    }
}

impl RegistrationConfig {
    /// Validates the values, keys named as in the `[registration]` table
    /// (`registration.refine.shrink = 1.5: must be in [0.1, 1]`).
    pub fn check(&self) -> Result<(), RegistrationError> {
        let mut v = Validator::default();
        v.section("registration", |v| self.validate(v));
        v.finish(std::path::Path::new("registration config"))
            .map_err(|e| RegistrationError::Config(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_pass_and_bad_values_are_named() {
        RegistrationConfig::default().check().unwrap();
        let mut c = RegistrationConfig::default();
        c.refine.shrink = 1.5;
        c.refine.min_correspondence_m = 0.5;
        let e = c.check().unwrap_err().to_string();
        assert!(e.contains("registration.refine.shrink = 1.5"), "{e}");
        assert!(
            e.contains("registration.refine.min_correspondence_m = 0.5: must not exceed"),
            "{e}"
        );
        let mut c = RegistrationConfig::default();
        c.thesis.iterations = 1;
        assert!(
            c.check()
                .unwrap_err()
                .to_string()
                .contains("registration.thesis.iterations = 1")
        );
    }

    #[test]
    fn axis_names() {
        for a in [Axis::X, Axis::Y, Axis::Z] {
            assert_eq!(Axis::parse(a.name()), Some(a));
        }
        assert_eq!(Axis::parse("Z"), Some(Axis::Z));
        assert_eq!(Axis::parse("w"), None);
    }
}
