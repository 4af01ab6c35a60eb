//! Kinematics of the Care-O-bot 3.9 arm: a Schunk LWA 4D (7 revolute joints, S-R-S) with the
//! PG70 gripper, mounted on the robot base.
//!
//! * [`config`]: the `[kinematics]` table of `config/arm.toml`; the defaults are the cob3-9
//!   mount (hardware reference 2.1, calibrated) and the LWA 4D chain in the DH setting (2.2).
//! * [`model`]: [`ArmModel`], forward kinematics of every link and the TCP.
//! * [`jacobian`]: the geometric Jacobian.
//! * [`limits`]: joint limit checks.
//! * [`ik`]: inverse kinematics (damped least squares, null space towards the current posture).
//!
//! Frames: poses are in the robot base frame (`base_link`: x forward, z up) unless a name says
//! otherwise; the TCP is midway between the fingertips, +z the approach direction, +y the
//! closing axis. Angles in rad, lengths in m.

pub mod config;
pub mod error;
pub mod ik;
pub mod jacobian;
pub mod limits;
pub mod model;

pub use config::{
    JointConfig, KinematicsConfig, MountConfig, kinematics_section_from_str,
    load_kinematics_section,
};
pub use error::{ConfigProblem, KinematicsError};
pub use ik::{IkError, IkOptions, IkSolution};
pub use jacobian::Matrix6x7;
pub use limits::LimitViolation;
pub use model::{ARM_DOF, ArmModel, HOME, JointSpec, Joints, WristReach};
