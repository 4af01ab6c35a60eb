//! The arm as a chain of frames: forward kinematics of the LWA 4D from the robot base to the
//! PG70's TCP (hardware reference 2.1 for the mount and the TCP, 2.2 for the joints).
//!
//! URDF semantics: link *i* = link *i−1* · origin*ᵢ* · Rot(axis*ᵢ*, q*ᵢ*), the origin a
//! translation then fixed-axis roll, pitch, yaw. Everything is precomputed in
//! [`ArmModel::new`] so that a pose costs 7 small rotations and compositions, no allocation:
//! IK evaluates it every iteration.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::config::{JointConfig, KinematicsConfig};
use crate::error::{ConfigProblem, KinematicsError};

/// Joints of the LWA 4D.
pub const ARM_DOF: usize = 7;

/// One angle per joint, `arm_1_joint` first (rad).
pub type Joints = [f64; ARM_DOF];

/// The home pose of Care-O-bot 3.9 (reference 2.2, named poses): all zeros, the arm straight
/// along `arm_base_link`'s z axis.
pub const HOME: Joints = [0.0; ARM_DOF];

/// One joint as the model uses it: limits for planners and the joint's place in the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    /// The URDF name (`arm_4_joint`).
    pub name: String,
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub max_velocity_rad_s: f64,
    pub max_acceleration_rad_s2: f64,
    /// The joint frame in the previous link's frame (at q = 0).
    pub origin: Isometry3<f64>,
    /// The rotation axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
}

impl JointSpec {
    /// `value` clamped into [lower, upper].
    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.lower_rad, self.upper_rad)
    }

    fn from_config(j: &JointConfig) -> Self {
        let [r, p, y] = j.origin_rpy_rad;
        Self {
            name: j.name.clone(),
            lower_rad: j.lower_rad,
            upper_rad: j.upper_rad,
            max_velocity_rad_s: j.max_velocity_rad_s,
            max_acceleration_rad_s2: j.max_acceleration_rad_s2,
            origin: Isometry3::from_parts(
                Translation3::from(Vector3::from(j.origin_xyz_m)),
                UnitQuaternion::from_euler_angles(r, p, y),
            ),
            axis: Unit::new_normalize(Vector3::from(j.axis)),
        }
    }
}

/// How far the wrist centre (the `arm_7_link` origin, where the axes of joints 6 and 7 meet)
/// can be from the shoulder: the IK's cheap reachability test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristReach {
    /// The shoulder (joint 2 origin), robot base frame. It does not move with joint 1: the
    /// joint 2 origin lies on joint 1's axis.
    pub shoulder: Point3<f64>,
    /// Longest shoulder → wrist distance (m): upper arm + forearm, 0.328 + 0.323.
    pub max_m: f64,
    /// Shortest by the link lengths alone (m): |0.328 − 0.323|. The elbow's limit keeps the
    /// real minimum larger; the solver finds that out and names the joint.
    pub min_m: f64,
}

/// The kinematic model of the arm as mounted, with the PG70's TCP. Built once from a
/// validated [`KinematicsConfig`]; every method is a pure function of the joints.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    pub(crate) joints: [JointSpec; ARM_DOF],
    pub(crate) mount: Isometry3<f64>,
    pub(crate) tool: Vector3<f64>,
    pub(crate) wrist: WristReach,
    config: KinematicsConfig,
}

impl Default for ArmModel {
    /// Care-O-bot 3.9: [`KinematicsConfig::default`].
    fn default() -> Self {
        Self::new(&KinematicsConfig::default()).expect("the built-in cob3-9 config is valid")
    }
}

impl ArmModel {
    /// Validates `config` (errors name the field, e.g. `joints[3].lower_rad`) and precomputes
    /// the chain.
    pub fn new(config: &KinematicsConfig) -> Result<Self, KinematicsError> {
        config.check("kinematics config", "")?;
        let joints: [JointSpec; ARM_DOF] = config
            .joints
            .iter()
            .map(JointSpec::from_config)
            .collect::<Vec<_>>()
            .try_into()
            .map_err(|_| KinematicsError::Invalid {
                source_name: "kinematics config".into(),
                problems: vec![ConfigProblem {
                    key: "joints".into(),
                    value: config.joints.len().to_string(),
                    reason: format!("exactly {ARM_DOF} joints are needed"),
                }],
            })?;
        let [r, p, y] = config.mount.rpy_rad;
        let mount = Isometry3::from_parts(
            Translation3::from(Vector3::from(config.mount.translation_m)),
            UnitQuaternion::from_euler_angles(r, p, y),
        );
        let mut model = Self {
            joints,
            mount,
            tool: Vector3::from(config.tool_offset_m),
            wrist: WristReach {
                shoulder: Point3::origin(),
                max_m: 0.0,
                min_m: 0.0,
            },
            config: config.clone(),
        };
        model.wrist = model.compute_wrist_reach();
        Ok(model)
    }

    /// [`crate::load_kinematics_section`] of `path` (`config/arm.toml`), then [`Self::new`].
    pub fn from_arm_toml(path: &std::path::Path) -> Result<Self, KinematicsError> {
        Self::new(&crate::config::load_kinematics_section(path)?)
    }

    /// The config this model was built from.
    pub fn config(&self) -> &KinematicsConfig {
        &self.config
    }

    /// The 7 joints, base to tip: names, limits, velocities, accelerations.
    pub fn joints(&self) -> &[JointSpec] {
        &self.joints
    }

    /// Joint `i` (0-based: `joint(0)` is `arm_1_joint`). Panics if `i >= 7`.
    pub fn joint(&self, i: usize) -> &JointSpec {
        &self.joints[i]
    }

    /// Pose of `arm_base_link` in the robot base frame.
    pub fn mount(&self) -> &Isometry3<f64> {
        &self.mount
    }

    /// The TCP in the `arm_7_link` frame (m).
    pub fn tool_offset(&self) -> Vector3<f64> {
        self.tool
    }

    /// `q` with every joint clamped into its limits.
    pub fn clamp(&self, q: &Joints) -> Joints {
        std::array::from_fn(|i| self.joints[i].clamp(q[i]))
    }

    /// TCP pose in the robot base frame.
    pub fn fk(&self, q: &Joints) -> Isometry3<f64> {
        self.mount * self.fk_in_mount_frame(q)
    }

    /// TCP pose in `arm_base_link` (the mount left out).
    pub fn fk_in_mount_frame(&self, q: &Joints) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for (j, &angle) in self.joints.iter().zip(q) {
            t = t * j.origin * UnitQuaternion::from_axis_angle(&j.axis, angle);
        }
        t * Translation3::from(self.tool)
    }

    /// Link frames 1–7 (each after its joint's rotation, origin on the joint axis) and the
    /// TCP, robot base frame: for collision checks and visuals, and the Jacobian.
    pub fn fk_frames(&self, q: &Joints) -> [Isometry3<f64>; ARM_DOF + 1] {
        let mut frames = [Isometry3::identity(); ARM_DOF + 1];
        let mut t = self.mount;
        for (i, (j, &angle)) in self.joints.iter().zip(q).enumerate() {
            t = t * j.origin * UnitQuaternion::from_axis_angle(&j.axis, angle);
            frames[i] = t;
        }
        frames[ARM_DOF] = t * Translation3::from(self.tool);
        frames
    }

    /// The shoulder (joint 2 origin), robot base frame.
    pub fn shoulder_position(&self) -> Point3<f64> {
        self.wrist.shoulder
    }

    /// How far the wrist centre can be from the shoulder.
    pub fn wrist_reach(&self) -> WristReach {
        self.wrist
    }

    /// Longest shoulder → TCP distance (m): upper arm + forearm + wrist → TCP
    /// (0.328 + 0.323 + 0.1839 = 0.8349 for cob3-9).
    pub fn reach_m(&self) -> f64 {
        self.wrist.max_m + self.tool.norm()
    }

    /// The wrist centre for a TCP pose: the `arm_7_link` origin, `tool_offset` behind the TCP
    /// (along the target's z for the PG70's straight offset).
    pub fn wrist_centre(&self, tcp: &Isometry3<f64>) -> Point3<f64> {
        Point3::from(tcp.translation.vector - tcp.rotation * self.tool)
    }

    /// Shoulder and link lengths. A link's length (|origin_xyz|) does not change with the
    /// joints, so the triangle inequality bounds shoulder → wrist for any chain; for the
    /// S-R-S LWA 4D the bound is attained with the elbow straight.
    fn compute_wrist_reach(&self) -> WristReach {
        let origins = self.fk_frames(&HOME);
        let offset = |i: usize| self.joints[i].origin.translation.vector;
        // Joint 2's origin on joint 1's axis: the shoulder is fixed. Otherwise the shoulder
        // is joint 1's origin and the first link counts towards the reach.
        let on_axis = offset(1).cross(&self.joints[0].axis).norm() < 1e-9;
        let (shoulder, first) = if on_axis {
            (origins[1].translation.vector, 2)
        } else {
            (origins[0].translation.vector, 1)
        };
        let lengths: Vec<f64> = (first..ARM_DOF).map(|i| offset(i).norm()).collect();
        let sum: f64 = lengths.iter().sum();
        let longest = lengths.iter().copied().fold(0.0, f64::max);
        WristReach {
            shoulder: Point3::from(shoulder),
            max_m: sum,
            min_m: (2.0 * longest - sum).max(0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bare arm in `arm_base_link`: identity mount, the flange `arm_ee_link` (0.0824) as
    /// the tool, to compare with the reference's zero-pose check.
    fn bare_arm() -> ArmModel {
        let mut c = KinematicsConfig::default();
        c.mount.translation_m = [0.0; 3];
        c.mount.rpy_rad = [0.0; 3];
        c.tool_offset_m = [0.0, 0.0, 0.0824];
        ArmModel::new(&c).unwrap()
    }

    fn assert_near(p: &Vector3<f64>, expected: [f64; 3], tol: f64) {
        let e = Vector3::from(expected);
        assert!((p - e).norm() < tol, "{p:?} != {e:?}");
    }

    #[test]
    fn the_flange_matches_the_reference_zero_pose_check() {
        let arm = bare_arm();
        let zero = arm.fk(&HOME);
        assert_near(&zero.translation.vector, [0.0, 0.0, 0.9734], 1e-4);
        assert!(zero.rotation.angle() < 1e-9, "identity at zero");
        let mut q = HOME;
        q[1] = 0.5;
        assert_near(&arm.fk(&q).translation.vector, [0.3516, 0.0, 0.8836], 1e-4);
        q[0] = 0.5;
        assert_near(
            &arm.fk(&q).translation.vector,
            [0.3086, 0.1686, 0.8836],
            1e-4,
        );
    }

    #[test]
    fn joint_axes_and_frame_heights_at_zero_are_the_references() {
        // Reference 2.2: axes z, y, z, y, z, y, z; shoulder 0.240, elbow 0.568, wrist 0.891.
        let frames = bare_arm().fk_frames(&HOME);
        let axes = [
            Vector3::z(),
            Vector3::y(),
            Vector3::z(),
            Vector3::y(),
            Vector3::z(),
            Vector3::y(),
            Vector3::z(),
        ];
        for (i, a) in axes.iter().enumerate() {
            let axis = frames[i].rotation * Vector3::z();
            assert!(
                axis.cross(a).norm() < 1e-12,
                "joint {} axis {axis:?}",
                i + 1
            );
        }
        assert_near(&frames[1].translation.vector, [0.0, 0.0, 0.240], 1e-12);
        assert_near(&frames[3].translation.vector, [0.0, 0.0, 0.568], 1e-12);
        assert_near(&frames[5].translation.vector, [0.0, 0.0, 0.891], 1e-12);
        assert_near(&frames[7].translation.vector, [0.0, 0.0, 0.9734], 1e-12);
    }

    #[test]
    fn the_mounted_tcp_is_the_mount_times_the_straight_arm() {
        let arm = ArmModel::default();
        let expected = arm.mount() * Point3::new(0.0, 0.0, 0.240 + 0.328 + 0.323 + 0.1839);
        let tcp = arm.fk(&HOME);
        assert!((tcp.translation.vector - expected.coords).norm() < 1e-12);
        assert!(tcp.rotation.angle_to(&arm.mount().rotation) < 1e-12);
        let frames = arm.fk_frames(&[0.3, -0.2, 0.1, 0.9, -0.4, 0.5, 0.7]);
        let direct = arm.fk(&[0.3, -0.2, 0.1, 0.9, -0.4, 0.5, 0.7]);
        assert!((frames[7].translation.vector - direct.translation.vector).norm() < 1e-12);
    }

    #[test]
    fn shoulder_and_reach_are_the_link_lengths() {
        let arm = ArmModel::default();
        let w = arm.wrist_reach();
        assert!((w.max_m - 0.651).abs() < 1e-12 && (w.min_m - 0.005).abs() < 1e-12);
        assert!((arm.reach_m() - 0.8349).abs() < 1e-12);
        let expected = arm.mount() * Point3::new(0.0, 0.0, 0.240);
        assert!((arm.shoulder_position() - expected).norm() < 1e-12);
        // The wrist centre of a pose is the arm_7_link origin.
        let q = [0.3, -0.2, 0.1, 0.9, -0.4, 0.5, 0.7];
        let frames = arm.fk_frames(&q);
        let wc = arm.wrist_centre(&frames[7]);
        assert!((wc.coords - frames[6].translation.vector).norm() < 1e-12);
    }

    #[test]
    fn accessors_expose_the_limits() {
        let arm = ArmModel::default();
        assert_eq!(arm.joints().len(), ARM_DOF);
        assert_eq!(arm.joint(3).name, "arm_4_joint");
        assert_eq!(arm.joint(3).upper_rad, 2.16);
        assert_eq!(arm.joint(0).max_velocity_rad_s, 0.43633);
        assert_eq!(arm.joint(6).max_acceleration_rad_s2, 0.8);
        assert_eq!(arm.clamp(&[9.0; 7])[3], 2.16);
    }
}
