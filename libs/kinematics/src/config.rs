//! The `[kinematics]` table of `config/arm.toml`: where the arm is mounted, its joint chain and
//! the tool centre point, with the Care-O-bot 3.9 values as defaults.
//!
//! Sources (hardware reference 2.1/2.2): the mount is `arm_base_joint` with the cob3-9
//! calibration applied; the joints are the `lwa4d.urdf.xacro` table in the DH setting
//! (`use_factory_settings:=false`, every axis +z) with its `safety_offset` already subtracted
//! from the limits; 0.8 rad/s² is what the LWA driver accelerated with (no acceleration limit is
//! in the URDF). Every key is optional; unknown keys inside `kinematics` are errors, other
//! top-level tables of the file belong to other parts of the arm controller and are ignored.

use std::f64::consts::FRAC_PI_2;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::{ConfigProblem, KinematicsError};
use crate::model::ARM_DOF;

/// The whole kinematic description of the arm as mounted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KinematicsConfig {
    /// Pose of `arm_base_link` in the robot base frame.
    pub mount: MountConfig,
    /// The TCP in the `arm_7_link` frame (m), same orientation as `arm_7_link`: midway between
    /// the PG70's fingertips, +z the approach direction, +y the closing axis. Default
    /// [0, 0, 0.1839]: palm 0.075 + finger joint origins 0.0789 + 0.03 finger pads (the pads
    /// are not in the URDF; 0.03 m is the jaw length `grasp.toml` uses).
    pub tool_offset_m: [f64; 3],
    /// `arm_1_joint` … `arm_7_joint`, base to tip. Exactly 7.
    pub joints: Vec<JointConfig>,
}

/// A pose as URDF writes it: translation, then fixed-axis roll, pitch, yaw
/// (`UnitQuaternion::from_euler_angles(roll, pitch, yaw)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MountConfig {
    pub translation_m: [f64; 3],
    pub rpy_rad: [f64; 3],
}

/// One revolute joint: its frame relative to the previous link's, its axis and limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointConfig {
    /// The URDF name (`arm_1_joint`), used in every message about this joint.
    pub name: String,
    /// Joint origin in the previous link frame (m).
    pub origin_xyz_m: [f64; 3],
    /// Joint origin orientation, URDF roll, pitch, yaw (rad).
    pub origin_rpy_rad: [f64; 3],
    /// Rotation axis in the joint frame; normalised on load. Default +z (DH setting).
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub max_velocity_rad_s: f64,
    /// Default 0.8 rad/s² (the LWA driver's acceleration; the URDF has none).
    #[serde(default = "default_acceleration")]
    pub max_acceleration_rad_s2: f64,
}

fn default_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

fn default_acceleration() -> f64 {
    DEFAULT_MAX_ACCELERATION_RAD_S2
}

/// The LWA driver's acceleration (hardware reference 2.2, "Older LWA on M5"): 0.8 rad/s².
pub const DEFAULT_MAX_ACCELERATION_RAD_S2: f64 = 0.8;

/// π − 0.02 (the URDF's `safety_offset`) as the reference and `schunk-sim.toml` write it.
const PI_LIMIT: f64 = 3.12159;

impl Default for MountConfig {
    fn default() -> Self {
        // Reference 2.1: default xyz (−0.004, −0.065, 0.83357), rpy (0, 0.785398, −2.1) plus
        // the cob3-9 calibration offsets.
        Self {
            translation_m: [0.0053295, -0.0573569, 0.8531514],
            rpy_rad: [-0.0141303, 0.8247933, -2.0831349],
        }
    }
}

impl Default for KinematicsConfig {
    fn default() -> Self {
        let joint = |i: usize, z: f64, rpy: [f64; 3], limit: f64, velocity: f64| JointConfig {
            name: format!("arm_{i}_joint"),
            origin_xyz_m: [0.0, 0.0, z],
            origin_rpy_rad: rpy,
            axis: default_axis(),
            lower_rad: -limit,
            upper_rad: limit,
            max_velocity_rad_s: velocity,
            max_acceleration_rad_s2: DEFAULT_MAX_ACCELERATION_RAD_S2,
        };
        // Reference 2.2: the frames alternate between these two turns, so the axes at the zero
        // pose are z, y, z, y, z, y, z in arm_base_link.
        let down = [-FRAC_PI_2, -FRAC_PI_2, 0.0];
        let up = [FRAC_PI_2, 0.0, FRAC_PI_2];
        Self {
            mount: MountConfig::default(),
            tool_offset_m: [0.0, 0.0, 0.1839],
            joints: vec![
                joint(1, 0.0, [0.0; 3], PI_LIMIT, 0.43633),
                joint(2, 0.240, down, 2.12, 0.43633),
                joint(3, 0.0, up, PI_LIMIT, 0.4189),
                joint(4, 0.328, down, 2.16, 0.4189),
                joint(5, 0.0, up, PI_LIMIT, 0.43633),
                joint(6, 0.323, down, 2.07, 1.2566),
                joint(7, 0.0, up, 2.94, 1.2566),
            ],
        }
    }
}

impl KinematicsConfig {
    /// Reads a file whose top level is a kinematics config (`mount`, `tool_offset_m`,
    /// `joints`), and validates it. For `config/arm.toml` use [`load_kinematics_section`].
    pub fn load(path: &Path) -> Result<Self, KinematicsError> {
        let text = read(path)?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and validates a kinematics config; `source_name` (a file name) is used in
    /// messages only.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, KinematicsError> {
        let config: Self = parse(text, source_name)?;
        config.check(source_name, "")?;
        Ok(config)
    }

    /// Every problem of the config, with dotted keys relative to it (`joints[3].lower_rad`).
    pub fn problems(&self) -> Vec<ConfigProblem> {
        let mut p = Problems(Vec::new());
        p.finite("mount.translation_m", &self.mount.translation_m);
        p.finite("mount.rpy_rad", &self.mount.rpy_rad);
        p.finite("tool_offset_m", &self.tool_offset_m);
        if self.joints.len() != ARM_DOF {
            p.push(
                "joints",
                format!("{} entries", self.joints.len()),
                format!("the LWA 4D has exactly {ARM_DOF} joints"),
            );
        }
        for (i, j) in self.joints.iter().enumerate() {
            let key = |field: &str| format!("joints[{i}].{field}");
            if j.name.trim().is_empty() {
                p.push(&key("name"), format!("{:?}", j.name), "must not be empty");
            } else if self.joints[..i].iter().any(|o| o.name == j.name) {
                p.push(&key("name"), format!("{:?}", j.name), "is used twice");
            }
            p.finite(&key("origin_xyz_m"), &j.origin_xyz_m);
            p.finite(&key("origin_rpy_rad"), &j.origin_rpy_rad);
            let norm = j.axis.iter().map(|a| a * a).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 1e-9) {
                p.push(
                    &key("axis"),
                    format!("{:?}", j.axis),
                    "must be a finite, non-zero vector",
                );
            }
            let lower_ok = j.lower_rad.is_finite();
            let upper_ok = j.upper_rad.is_finite();
            if !lower_ok {
                p.push(&key("lower_rad"), j.lower_rad, "must be a finite angle");
            }
            if !upper_ok {
                p.push(&key("upper_rad"), j.upper_rad, "must be a finite angle");
            }
            if lower_ok && upper_ok && j.lower_rad >= j.upper_rad {
                p.push(
                    &key("lower_rad"),
                    j.lower_rad,
                    format!("must be below upper_rad ({})", j.upper_rad),
                );
            }
            if !(j.max_velocity_rad_s.is_finite() && j.max_velocity_rad_s > 0.0) {
                p.push(
                    &key("max_velocity_rad_s"),
                    j.max_velocity_rad_s,
                    "must be positive and finite",
                );
            }
            if !(j.max_acceleration_rad_s2.is_finite() && j.max_acceleration_rad_s2 > 0.0) {
                p.push(
                    &key("max_acceleration_rad_s2"),
                    j.max_acceleration_rad_s2,
                    "must be positive and finite",
                );
            }
        }
        p.0
    }

    /// [`Self::problems`] as an error naming `source_name`, keys prefixed with `prefix`.
    pub(crate) fn check(&self, source_name: &str, prefix: &str) -> Result<(), KinematicsError> {
        let mut problems = self.problems();
        if problems.is_empty() {
            return Ok(());
        }
        for p in &mut problems {
            p.key.insert_str(0, prefix);
        }
        Err(KinematicsError::Invalid {
            source_name: source_name.to_string(),
            problems,
        })
    }
}

/// Reads the `[kinematics]` table of a file (`config/arm.toml`) and validates it. Other
/// top-level tables are ignored (they configure the rest of the arm controller); inside
/// `kinematics` unknown keys are errors. No `[kinematics]` table: the defaults.
pub fn load_kinematics_section(path: &Path) -> Result<KinematicsConfig, KinematicsError> {
    let text = read(path)?;
    kinematics_section_from_str(&text, &path.display().to_string())
}

/// [`load_kinematics_section`] on text; `source_name` is used in messages only.
pub fn kinematics_section_from_str(
    text: &str,
    source_name: &str,
) -> Result<KinematicsConfig, KinematicsError> {
    /// No `deny_unknown_fields`: the other tables of the file are not ours.
    #[derive(Deserialize)]
    struct Section {
        #[serde(default)]
        kinematics: KinematicsConfig,
    }
    let section: Section = parse(text, source_name)?;
    section.kinematics.check(source_name, "kinematics.")?;
    Ok(section.kinematics)
}

fn read(path: &Path) -> Result<String, KinematicsError> {
    std::fs::read_to_string(path).map_err(|source| KinematicsError::Read {
        file: path.to_path_buf(),
        source,
    })
}

/// TOML into `T`, a failure naming the line and the dotted key (toml alone gives a byte span).
fn parse<T: DeserializeOwned>(text: &str, source_name: &str) -> Result<T, KinematicsError> {
    serde_path_to_error::deserialize(toml::Deserializer::new(text)).map_err(|e| {
        let key = e.path().to_string();
        let inner = e.into_inner();
        let line = inner.span().map_or(0, |s| {
            text.as_bytes()[..s.start.min(text.len())]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1
        });
        KinematicsError::Parse {
            source_name: source_name.to_string(),
            line,
            key: if key == "." {
                "(top level)".into()
            } else {
                key
            },
            reason: inner.message().trim().to_string(),
        }
    })
}

struct Problems(Vec<ConfigProblem>);

impl Problems {
    fn push(&mut self, key: &str, value: impl std::fmt::Debug, reason: impl Into<String>) {
        self.0.push(ConfigProblem {
            key: key.to_string(),
            value: format!("{value:?}"),
            reason: reason.into(),
        });
    }

    fn finite(&mut self, key: &str, values: &[f64]) {
        if !values.iter().all(|v| v.is_finite()) {
            self.push(key, values, "every component must be finite");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(text: &str) -> String {
        KinematicsConfig::from_toml_str(text, "test.toml")
            .unwrap_err()
            .to_string()
    }

    /// The default joints as TOML, `edit` applied to the `i`-th entry's lines.
    fn joints_toml(count: usize, edit: impl Fn(usize, String) -> String) -> String {
        KinematicsConfig::default()
            .joints
            .iter()
            .take(count)
            .enumerate()
            .map(|(i, j)| {
                let entry = format!(
                    "[[joints]]\nname = {:?}\norigin_xyz_m = {:?}\norigin_rpy_rad = {:?}\n\
                     lower_rad = {:?}\nupper_rad = {:?}\nmax_velocity_rad_s = {:?}\n",
                    j.name,
                    j.origin_xyz_m,
                    j.origin_rpy_rad,
                    j.lower_rad,
                    j.upper_rad,
                    j.max_velocity_rad_s
                );
                edit(i, entry)
            })
            .collect()
    }

    #[test]
    fn empty_text_is_the_cob3_9_defaults() {
        let c = KinematicsConfig::from_toml_str("", "test.toml").unwrap();
        assert_eq!(c, KinematicsConfig::default());
        assert!(c.problems().is_empty());
        assert_eq!(c.joints.len(), 7);
        assert_eq!(c.joints[3].upper_rad, 2.16);
        assert_eq!(c.joints[6].max_velocity_rad_s, 1.2566);
    }

    #[test]
    fn the_default_joints_written_out_parse_back_to_the_defaults() {
        let text = joints_toml(7, |_, e| e);
        let c = KinematicsConfig::from_toml_str(&text, "test.toml").unwrap();
        assert_eq!(c, KinematicsConfig::default());
    }

    #[test]
    fn six_joints_are_refused() {
        let e = error(&joints_toml(6, |_, e| e));
        assert!(e.contains("test.toml") && e.contains("joints"), "{e}");
        assert!(e.contains("exactly 7 joints"), "{e}");
    }

    #[test]
    fn lower_above_upper_names_the_joint_and_field() {
        let e = error(&joints_toml(7, |i, e| {
            if i == 3 {
                e.replace("lower_rad = -2.16", "lower_rad = 2.5")
            } else {
                e
            }
        }));
        assert!(e.contains("joints[3].lower_rad"), "{e}");
        assert!(e.contains("must be below upper_rad"), "{e}");
    }

    #[test]
    fn nan_and_zero_axis_and_bad_velocity_name_their_fields() {
        let e = error(&joints_toml(7, |i, e| match i {
            1 => e.replace("upper_rad = 2.12", "upper_rad = nan"),
            2 => e + "axis = [0.0, 0.0, 0.0]\n",
            5 => e.replace("max_velocity_rad_s = 1.2566", "max_velocity_rad_s = -1.0"),
            _ => e,
        }));
        assert!(
            e.contains("joints[1].upper_rad = NaN: must be a finite"),
            "{e}"
        );
        assert!(e.contains("joints[2].axis"), "{e}");
        assert!(e.contains("joints[5].max_velocity_rad_s = -1.0"), "{e}");
        let e = error("tool_offset_m = [0.0, nan, 0.1]\n");
        assert!(e.contains("tool_offset_m"), "{e}");
    }

    #[test]
    fn unknown_and_mistyped_keys_name_the_dotted_key_and_line() {
        let e = error("[mount]\ntranslation_m = [0.0, 0.0, 1.0]\nrpy = [0.0, 0.0, 0.0]\n");
        assert!(
            e.contains("mount.rpy") && e.contains("unknown field"),
            "{e}"
        );
        assert!(e.contains("line 3"), "{e}");
        let e = error(&joints_toml(7, |i, e| {
            if i == 4 {
                e.replace("lower_rad = ", "lower_rad = \"a lot\" #")
            } else {
                e
            }
        }));
        assert!(e.contains("joints[4].lower_rad"), "{e}");
        let e = error(&joints_toml(7, |i, e| {
            if i == 0 {
                e.replace("name = ", "nmae = ")
            } else {
                e
            }
        }));
        assert!(e.contains("joints[0]") && e.contains("nmae"), "{e}");
    }

    #[test]
    fn the_section_reader_ignores_other_tables_but_not_unknown_keys_in_its_own() {
        let text = "[safety]\nanything = 1\n[kinematics]\ntool_offset_m = [0.0, 0.0, 0.2]\n\
                    [sequence]\nsteps = [\"a\"]\n";
        let c = kinematics_section_from_str(text, "arm.toml").unwrap();
        assert_eq!(c.tool_offset_m, [0.0, 0.0, 0.2]);
        assert_eq!(c.joints, KinematicsConfig::default().joints);
        let e = kinematics_section_from_str("[kinematics]\ntool_offset = 1\n", "arm.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("arm.toml") && e.contains("kinematics.tool_offset"),
            "{e}"
        );
        let e = kinematics_section_from_str(
            "[kinematics]\ntool_offset_m = [0.0, 0.0, inf]\n",
            "arm.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("kinematics.tool_offset_m"), "{e}");
        assert_eq!(
            kinematics_section_from_str("", "arm.toml").unwrap(),
            KinematicsConfig::default()
        );
    }

    #[test]
    fn a_missing_file_is_named() {
        let e = load_kinematics_section(Path::new("/nonexistent/arm.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nonexistent/arm.toml") && e.contains("cannot read"),
            "{e}"
        );
    }

    #[test]
    fn the_shipped_arm_toml_is_the_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/arm.toml");
        assert_eq!(
            load_kinematics_section(&path).unwrap(),
            KinematicsConfig::default()
        );
    }
}
