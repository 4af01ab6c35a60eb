//! `config/grasp.toml`: every parameter of the grasp solver, with units and defaults.
//!
//! `[thesis]` holds the parameters of thesis chapter 4 (the defaults are the values the thesis
//! used for all twelve test configurations), `[gripper]` the PG70 as mounted, `[evaluation]`
//! the 3D collision check, `[improved]` the footprint search that replaces 2.2.2–2.2.4 when
//! `method = "improved"`. Every key is optional.

use serde::{Deserialize, Serialize};
use shared_types::config::{Validate, Validator};

/// Which candidate generator runs before the evaluation (both end in 2.2.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Thesis 2.2.1–2.2.5 as written, with the readings documented in each module.
    Thesis,
    /// The thesis' geometric estimate, then an antipodal search over the object's top-down
    /// footprint ([`crate::improved`]); same evaluation.
    #[default]
    Improved,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Self::Thesis => "thesis",
            Self::Improved => "improved",
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GraspConfig {
    /// `"improved"` (default) or `"thesis"`.
    pub method: Method,
    pub input: InputConfig,
    pub thesis: ThesisParams,
    pub gripper: GripperGeometry,
    pub evaluation: EvaluationConfig,
    pub improved: ImprovedParams,
}

/// What the solver accepts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InputConfig {
    /// Fewer finite points than this: not graspable ("too few points"). Default 30.
    pub min_points: usize,
    /// More points than this are refused, not truncated. Default 400 000.
    pub max_points: usize,
}

impl Default for InputConfig {
    fn default() -> Self {
        Self {
            min_points: 30,
            max_points: 400_000,
        }
    }
}

/// Thesis chapter 2 parameters; defaults from chapter 4 where the thesis gives them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThesisParams {
    /// Grasp Width y_g_max (m): spread of the finger tips in the first estimate (eq. 2.10–2.14)
    /// and in the aligned grasps (algorithm 3). Chapter 4: 7 cm.
    pub grasp_width_m: f32,
    /// Maximal Grasp Depth z_g_max (m): how far below the top the finger tips reach (eq. 2.4);
    /// the length of the PG70's jaws. Default 0.03.
    pub max_grasp_depth_m: f32,
    /// Φ_g: depth of the first estimate's finger tips as a fraction of pc₁ᶜᵘᵗ's depth extent
    /// (eq. 2.8, 2.13). Not given in chapter 4; 0.75 puts them inside the support band of
    /// eq. 2.15 for the default depths.
    pub grasp_depth_fraction: f32,
    /// TCP-Tip-Dst (m): height of the TCP above the finger tips (eq. 2.8). 0: this project's
    /// TCP is the midpoint between the finger tips (the arm's TCP includes the jaws).
    pub tcp_tip_distance_m: f32,
    /// Δ_cut (m): top and bottom cut of eq. 2.15. Chapter 4: 1.5 cm.
    pub delta_cut_m: f32,
    /// Φ_sup: support radius as a fraction of the farthest band point (eq. 2.18–2.19). 0.75.
    pub phi_sup: f32,
    /// Φ_nn: fraction of support points kept, nearest to the tip first (eq. 2.20–2.21). 0.7.
    pub phi_nn: f32,
    /// Voxel edge of the downsizing after Φ_nn (thesis ref. \[20\], fig. 2.13) (m). Not in chapter 4;
    /// default 0.005, a third of the pad width.
    pub downsize_leaf_m: f32,
    /// Radius of the neighbourhood the principal curvatures are fitted over (m). Default 0.01.
    pub curvature_radius_m: f32,
    /// Φ_curv: fraction of downsized points kept, lowest k_res first (fig. 2.15). 0.8.
    pub phi_curv: f32,
    /// Φ_ac: neighbours per grasp point for the angle cloud, as a fraction of n(pc₁ᶜᵘᵗ)
    /// (eq. 2.24–2.25). 0.15.
    pub phi_ac: f32,
    /// n_max: grasp points kept per side after the quality score (fig. 2.23). 10.
    pub n_max: usize,
    /// d_tar (m): clearance between the surface and the finger tip after alignment
    /// (algorithm 3). Not in chapter 4; default 0.01.
    pub d_tar_m: f32,
    /// d1_col (m): half length of a collision area along the closing direction (eq. 2.48).
    /// Chapter 4: 0.25 cm.
    pub d1_col_m: f32,
    /// d2_col (m): half length of a collision area across it (eq. 2.48). Chapter 4: 1.5 cm.
    pub d2_col_m: f32,
    /// Δ_col (m): a point in a collision area collides only if it is this much above the
    /// finger tip (algorithm 4, lines 13 and 24). Not in chapter 4; default 0.005.
    pub delta_col_m: f32,
    /// Seed of the random point that starts algorithm 1.
    pub corner_seed: u64,
}

impl Default for ThesisParams {
    fn default() -> Self {
        Self {
            grasp_width_m: 0.07,
            max_grasp_depth_m: 0.03,
            grasp_depth_fraction: 0.75,
            tcp_tip_distance_m: 0.0,
            delta_cut_m: 0.015,
            phi_sup: 0.75,
            phi_nn: 0.7,
            downsize_leaf_m: 0.005,
            curvature_radius_m: 0.01,
            phi_curv: 0.8,
            phi_ac: 0.15,
            n_max: 10,
            d_tar_m: 0.01,
            d1_col_m: 0.0025,
            d2_col_m: 0.015,
            delta_col_m: 0.005,
            corner_seed: 1,
        }
    }
}

/// The PG70 with its jaws, as the 3D collision check models it (hardware reference 2.4):
/// gripper frame as in `sim::world` (+z approach, +y closing, origin between the finger tips).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GripperGeometry {
    /// Largest jaw distance (m). PG70: 0–69 mm, the SMP driver's range (hardware reference
    /// 2.4), itself a millimetre inside the 70 mm nominal stroke the thesis' grasp width is.
    pub max_opening_m: f32,
    /// Jaw length along the approach axis (m), from the palm to the tip. Default 0.03.
    pub finger_length_m: f32,
    /// Jaw width along gripper x (m). Default 0.016.
    pub finger_width_m: f32,
    /// Jaw thickness along the closing axis (m). Default 0.01 (URDF finger link).
    pub finger_thickness_m: f32,
    /// Palm box (x, y, z extent, m), above the jaws. URDF `pg70_palm_link`: 0.082 × 0.114 ×
    /// 0.080.
    pub palm_size_m: [f32; 3],
}

impl Default for GripperGeometry {
    fn default() -> Self {
        Self {
            max_opening_m: 0.069,
            finger_length_m: 0.03,
            finger_width_m: 0.016,
            finger_thickness_m: 0.01,
            palm_size_m: [0.082, 0.114, 0.080],
        }
    }
}

/// The 3D check of thesis 2.2.5's verdict: the gripper's cuboids against the cloud and table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvaluationConfig {
    /// Run the cuboid check after algorithm 4 (default true). Off: algorithm 4 only.
    pub gripper_check: bool,
    /// The jaws come down from this high above the grasp (m): their path down is checked too.
    /// Default 0.10.
    pub approach_height_m: f32,
    /// Finger tips must stay this far above the table (m). Default 0.005.
    pub table_clearance_m: f32,
    /// Sensor noise allowance (m): points less than this inside a jaw's inner face, or its
    /// collision area (algorithm 4), are taken for edge noise of the surface the jaw closes
    /// on. Default 0.002 (the Kinect's depth noise is 1.5–3 mm at 1 m).
    pub noise_allowance_m: f32,
    /// Points inside the cuboids tolerated before a candidate is refused (isolated noise).
    /// Default 2.
    pub max_points_inside: usize,
}

impl Default for EvaluationConfig {
    fn default() -> Self {
        Self {
            gripper_check: true,
            approach_height_m: 0.10,
            table_clearance_m: 0.005,
            noise_allowance_m: 0.002,
            max_points_inside: 2,
        }
    }
}

/// The footprint search of [`crate::improved`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImprovedParams {
    /// Closing directions tried over 180° (default 36: every 5°).
    pub directions: usize,
    /// Spacing of grasp lines across the object along each direction (m). Default 0.005.
    pub line_step_m: f32,
    /// Grid cell of the top-down footprint (m). Default 0.003.
    pub footprint_cell_m: f32,
    /// Clearance wanted between each jaw and the object before closing (m). Default 0.01.
    pub clearance_m: f32,
    /// Least clearance accepted when the gripper cannot open wider (m). Default 0.002: the
    /// jaws' 68–69 mm hold a 66 mm can only below 3 mm, and the footprint's trimmed edges
    /// already read 1–3 mm wide (`grasp-eval`, 50 poses: 6.6 cm can 58 % at 0.003, 86 % at
    /// 0.002, 74 % at 0.001, where the jaws start to land on the rim).
    pub min_clearance_m: f32,
    /// Largest angle between a contact's outline normal and the closing axis (deg), a margin
    /// inside the friction cone (26.6° for μ = 0.5). Default 15.
    pub max_contact_angle_deg: f32,
    /// Depths of the finger tips below the object's top as fractions of the jaw length,
    /// each bounded by the table clearance. The deepest is searched first; the others
    /// (with every other closing direction) only when its best grasp leaves less than 3 mm
    /// a side or leans, and their candidates are ranked with its own. Default [0.75, 0.5,
    /// 0.3]: a cap on a shoulder, a can that barely fits or a box's lid are held above
    /// where the object widens (`grasp-eval`, 50 poses × 11 objects, seeds 1 and 2: 0.75
    /// alone 72.2 / 74.4 %, the three levels 80.4 / 81.8 %; `bench grasp` side by side:
    /// p50 5.7 → 7.6 ms).
    pub depth_fractions: Vec<f32>,
    /// Rank penalty per metre the tips stay above the deepest level (m/m): deeper grasps
    /// hold more of the object. Default 0.5 (0, 0.5, 1 and 2 swept: 0.5 was best on both
    /// seeds, by 1–2 points).
    pub shallow_penalty: f32,
    /// Largest distance of the grasp line from the footprint's centroid (m). Default 0.04:
    /// 40 N jaws with μ = 0.5 hold about 0.3 N·m against turning, a 0.8 kg object's weight at
    /// 4 cm.
    pub max_lever_arm_m: f32,
    /// Weight of the contact angles against the distance from the centre (m per rad) in the
    /// ranking. Default 0.02.
    pub angle_weight_m_per_rad: f32,
    /// Rank penalty per metre of clearance a side under 3 mm (m/m): where the object barely
    /// fits, a line further off its centre that leaves the jaws more room is preferred. The
    /// footprint reads a can's top 3–5 mm narrow (its far rim and its silhouette lose
    /// points), so a centred line on a can that barely fits lands a jaw on its rim.
    /// Default 10: 1 mm of clearance is worth 1 cm of lever arm (`grasp-eval`, 50 poses ×
    /// 11 objects, side by side with 0 on seeds 1–4: 80.7 → 81.6, 82.4 → 82.7,
    /// 79.5 → 80.5, 77.3 → 78.7 %; the 6.6 cm can 86 → 94, 88 → 90, 94 → 96, 80 → 84 %,
    /// the soup can 42 → 44, 42 → 46, 34 → 42, 22 → 30 %).
    pub tight_clearance_weight: f32,
    /// How far the grasped segment should rise above the jaw tips (m), the jaws' grip on it.
    /// The tips are placed below the object's top (`depth_fractions`), but a segment that
    /// tops out lower (the bunny's shorter ear, 11 mm above the tips where the taller one
    /// rises 20 mm) is held by its rounded top only, and the pads' tip row meets it where it
    /// narrows. Default 0.015, half the jaw.
    pub min_grip_depth_m: f32,
    /// Rank penalty per metre the segment rises less than `min_grip_depth_m` above the tips
    /// (m/m). Default 1 (`grasp-eval`, 50 poses × 11 objects, side by side with 0 on seeds
    /// 1–5: 84.0 → 85.8, 85.3 → 85.5, 84.2 → 84.4, 82.7 → 82.9, 83.8 → 84.4 %; the bunny
    /// 62 → 72, 66 → 62, 66 → 72, 56 → 62, 64 → 64 %. Weight 2, a 20 mm depth, or refusing
    /// segments under 10–12 mm instead did less on seed 1: 84.4–84.7 %).
    pub grip_depth_weight: f32,
    /// When the footprint search finds no candidate, take the thesis method's (2.2.2–2.2.4),
    /// checked the same way. Default true (`grasp-eval`, 50 poses: the mustard bottle 14 %
    /// without, the thesis method alone 46 %).
    pub thesis_fallback: bool,
}

impl Default for ImprovedParams {
    fn default() -> Self {
        Self {
            directions: 36,
            line_step_m: 0.005,
            footprint_cell_m: 0.003,
            clearance_m: 0.01,
            min_clearance_m: 0.002,
            max_contact_angle_deg: 15.0,
            depth_fractions: vec![0.75, 0.5, 0.3],
            shallow_penalty: 0.5,
            max_lever_arm_m: 0.04,
            angle_weight_m_per_rad: 0.02,
            tight_clearance_weight: 10.0,
            min_grip_depth_m: 0.015,
            grip_depth_weight: 1.0,
            thesis_fallback: true,
        }
    }
}

impl Validate for GraspConfig {
    fn validate(&self, v: &mut Validator) {
        v.section("input", |v| {
            v.in_range("min_points", self.input.min_points, 4, 1_000_000);
            v.in_range("max_points", self.input.max_points, 100, 50_000_000);
        });
        v.section("thesis", |v| {
            let t = &self.thesis;
            v.in_range("grasp_width_m", t.grasp_width_m, 0.005, 0.5);
            v.in_range("max_grasp_depth_m", t.max_grasp_depth_m, 0.002, 0.5);
            v.in_range("grasp_depth_fraction", t.grasp_depth_fraction, 0.0, 1.0);
            v.in_range("tcp_tip_distance_m", t.tcp_tip_distance_m, 0.0, 0.5);
            v.in_range("delta_cut_m", t.delta_cut_m, 0.0, 0.5);
            v.in_range("phi_sup", t.phi_sup, 0.0, 1.0);
            v.in_range("phi_nn", t.phi_nn, 0.0, 1.0);
            v.in_range("downsize_leaf_m", t.downsize_leaf_m, 0.0005, 0.1);
            v.in_range("curvature_radius_m", t.curvature_radius_m, 0.002, 0.1);
            v.in_range("phi_curv", t.phi_curv, 0.0, 1.0);
            v.in_range("phi_ac", t.phi_ac, 0.0, 1.0);
            v.in_range("n_max", t.n_max, 1, 10_000);
            v.in_range("d_tar_m", t.d_tar_m, 0.0, 0.1);
            v.in_range("d1_col_m", t.d1_col_m, 0.0, 0.1);
            v.in_range("d2_col_m", t.d2_col_m, 0.0, 0.1);
            v.in_range("delta_col_m", t.delta_col_m, 0.0, 0.1);
            if t.delta_cut_m >= t.max_grasp_depth_m {
                // Eq. 2.15 keeps z_max − z_g_max < z < z_max − Δ_cut: empty when Δ_cut ≥ z_g_max.
                v.problem(
                    "delta_cut_m",
                    t.delta_cut_m,
                    format!(
                        "must be below thesis.max_grasp_depth_m ({}), or no support band is left",
                        t.max_grasp_depth_m
                    ),
                );
            }
        });
        v.section("gripper", |v| {
            let g = &self.gripper;
            v.in_range("max_opening_m", g.max_opening_m, 0.005, 0.5);
            v.in_range("finger_length_m", g.finger_length_m, 0.002, 0.5);
            v.in_range("finger_width_m", g.finger_width_m, 0.001, 0.2);
            v.in_range("finger_thickness_m", g.finger_thickness_m, 0.001, 0.1);
            for (i, s) in g.palm_size_m.iter().enumerate() {
                v.in_range(&format!("palm_size_m[{i}]"), *s, 0.001, 1.0);
            }
        });
        v.section("evaluation", |v| {
            let e = &self.evaluation;
            v.in_range("approach_height_m", e.approach_height_m, 0.0, 1.0);
            v.in_range("table_clearance_m", e.table_clearance_m, 0.0, 0.1);
            v.in_range("noise_allowance_m", e.noise_allowance_m, 0.0, 0.005);
            v.in_range("max_points_inside", e.max_points_inside, 0, 10_000);
        });
        v.section("improved", |v| {
            let i = &self.improved;
            v.in_range("directions", i.directions, 1, 3600);
            v.in_range("line_step_m", i.line_step_m, 0.0005, 0.1);
            v.in_range("footprint_cell_m", i.footprint_cell_m, 0.0005, 0.05);
            v.in_range("clearance_m", i.clearance_m, 0.0, 0.1);
            v.in_range("min_clearance_m", i.min_clearance_m, 0.0, 0.05);
            if i.min_clearance_m > i.clearance_m {
                v.problem(
                    "min_clearance_m",
                    i.min_clearance_m,
                    format!("must not exceed improved.clearance_m ({})", i.clearance_m),
                );
            }
            v.in_range("max_contact_angle_deg", i.max_contact_angle_deg, 0.0, 89.0);
            if i.depth_fractions.is_empty() {
                v.problem(
                    "depth_fractions",
                    &i.depth_fractions,
                    "needs at least one depth",
                );
            }
            for f in &i.depth_fractions {
                v.in_range("depth_fractions", *f, 0.05, 1.0);
            }
            v.in_range("shallow_penalty", i.shallow_penalty, 0.0, 100.0);
            v.in_range("max_lever_arm_m", i.max_lever_arm_m, 0.0, 1.0);
            v.in_range("min_grip_depth_m", i.min_grip_depth_m, 0.0, 0.2);
            v.in_range("grip_depth_weight", i.grip_depth_weight, 0.0, 100.0);
            v.in_range(
                "angle_weight_m_per_rad",
                i.angle_weight_m_per_rad,
                0.0,
                10.0,
            );
            v.in_range(
                "tight_clearance_weight",
                i.tight_clearance_weight,
                0.0,
                1000.0,
            );
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn defaults_are_valid_and_the_chapter_4_values() {
        let c: GraspConfig = shared_types::config::parse("", Path::new("grasp.toml")).unwrap();
        assert_eq!(c, GraspConfig::default());
        let t = &c.thesis;
        assert_eq!(
            (t.grasp_width_m, t.delta_cut_m, t.phi_sup, t.phi_nn),
            (0.07, 0.015, 0.75, 0.7)
        );
        assert_eq!((t.phi_curv, t.phi_ac, t.n_max), (0.8, 0.15, 10));
        assert_eq!((t.d1_col_m, t.d2_col_m), (0.0025, 0.015));
    }

    #[test]
    fn a_bad_value_names_its_key() {
        let e = shared_types::config::parse::<GraspConfig>(
            "method = \"thesis\"\n[thesis]\nphi_nn = 1.5\n",
            Path::new("grasp.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("thesis.phi_nn"), "{e}");
        let e = shared_types::config::parse::<GraspConfig>(
            "method = \"magic\"\n",
            Path::new("grasp.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("method"), "{e}");
    }
}
