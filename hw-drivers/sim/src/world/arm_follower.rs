//! The world follows the emulated arm: every `sim/arm_modules` sample puts the gripper where
//! the joints put the TCP (forward kinematics of `libs/kinematics`) with the jaws as far apart
//! as the emulated PG70 reports, and the jaws starting to close grasp what is between them.
//!
//! The emulator knows nothing of objects, so the follower tells it where the jaws meet one
//! ([`FollowEvent::Grasped`] carries the width; the capture process sends it on
//! `sim/schunk_faults` as an `Obstacle`): the emulated jaws stop there, and the arm controller
//! sees its gripper stop on the object as on the robot. A refused grasp (see
//! [`super::GraspFailure`]) leaves the jaws free to close fully, which the controller reports
//! as nothing grasped.

use kinematics::{ARM_DOF, ArmModel, Joints};
use nalgebra::Isometry3;
use shared_types::msg::modules::ModuleStates;

use super::{GraspFailure, Release, World, WorldError};

/// The jaws count as closing when they narrow by more than this between two samples (m).
const CLOSING_M: f32 = 0.0001;
/// … and as opening (letting go) when wider than the held width by more than this (m).
const OPENING_M: f32 = 0.002;

/// What changed in the world.
#[derive(Debug, Clone, PartialEq)]
pub enum FollowEvent {
    /// The jaws closed on an object: they stop at `width_m`.
    Grasped { object: usize, width_m: f32 },
    /// The jaws closed but nothing is held, and why.
    GraspRefused(GraspFailure),
    /// The jaws opened and let go.
    Released(Release),
}

/// Why a sample could not be followed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FollowError {
    #[error("sim/arm_modules does not describe the arm: {0}")]
    Modules(String),
    #[error("the world refused the gripper pose: {0}")]
    World(#[from] WorldError),
}

/// Moves a [`World`]'s gripper with the emulated modules.
pub struct ArmFollower {
    model: ArmModel,
    last_width: Option<f32>,
    /// A grasp was tried on this closing motion; no second try until the jaws stop or open.
    tried: bool,
}

impl ArmFollower {
    /// The joints are the first seven modules of `sim/arm_modules` that are not the gripper,
    /// in the emulator's module order (arm_1 … arm_7), the gripper the one flagged as such.
    pub fn new(model: ArmModel) -> Self {
        Self {
            model,
            last_width: None,
            tried: false,
        }
    }

    /// The joints (rad) and the jaw distance (m) of a sample.
    pub fn read(states: &ModuleStates) -> Result<(Joints, f32), FollowError> {
        let n = (states.count as usize).min(states.nodes.len());
        let mut q: Joints = [0.0; ARM_DOF];
        let mut joints = 0;
        let mut gripper = None;
        for i in 0..n {
            if states.gripper[i] == 1 {
                gripper.get_or_insert(states.positions[i]);
            } else if joints < ARM_DOF {
                q[joints] = f64::from(states.positions[i]);
                joints += 1;
            }
        }
        if joints < ARM_DOF {
            return Err(FollowError::Modules(format!(
                "{joints} joints, the arm has {ARM_DOF}"
            )));
        }
        let g = gripper.ok_or_else(|| FollowError::Modules("no gripper".into()))?;
        Ok((q, g))
    }

    /// The TCP pose for joints `q` (base frame).
    pub fn tcp(&self, q: &Joints) -> Isometry3<f32> {
        self.model.fk(q).cast::<f32>()
    }

    /// Applies one sample: gripper pose and opening, grasp on closing, release on opening.
    pub fn apply(
        &mut self,
        world: &mut World,
        states: &ModuleStates,
    ) -> Result<Option<FollowEvent>, FollowError> {
        let (q, width) = Self::read(states)?;
        let pose = self.tcp(&q);
        let width = width.clamp(0.0, world.gripper_model().max_opening_m);
        let last = self.last_width.replace(width);
        if let Some(grasp) = world.grasp() {
            let held = grasp.width_m;
            // Letting go is the jaws opening past the object; right after the world's grasp
            // the emulated jaws are still closing on to it from wider.
            let opening = last.is_some_and(|l| width > l + CLOSING_M);
            if opening && width > held + OPENING_M {
                let release = world.open_gripper(width)?;
                self.tried = false;
                world.move_gripper(pose)?;
                return Ok(Some(FollowEvent::Released(release)));
            }
            // Pressing (or not yet opened past the object): the object moves with the pads.
            world.set_gripper(pose, width.min(held))?;
            return Ok(None);
        }
        let closing = last.is_some_and(|l| width < l - CLOSING_M);
        if !closing {
            // One try per closing motion: the next one may be on an object.
            self.tried = false;
            world.set_gripper(pose, width)?;
            return Ok(None);
        }
        // The jaws started closing: the world closes them from where they were.
        world.set_gripper(pose, last.unwrap_or(width).max(width))?;
        if self.tried {
            world.set_gripper(pose, width)?;
            return Ok(None);
        }
        self.tried = true;
        match world.close_gripper() {
            Ok(g) => Ok(Some(FollowEvent::Grasped {
                object: g.object,
                width_m: g.width_m,
            })),
            Err(f) => {
                world.set_gripper(pose, width)?;
                Ok(Some(FollowEvent::GraspRefused(f)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use kinematics::IkOptions;
    use nalgebra::{Translation3, UnitQuaternion};

    fn states(q: &Joints, jaws: f32) -> ModuleStates {
        let mut s = ModuleStates {
            count: 8,
            ..Default::default()
        };
        for (i, v) in q.iter().enumerate() {
            s.nodes[i] = 3 + i as u8;
            s.positions[i] = *v as f32;
        }
        s.nodes[7] = 10;
        s.gripper[7] = 1;
        s.positions[7] = jaws;
        s
    }

    #[test]
    fn the_world_grasps_lifts_and_puts_down_with_the_modules() {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenes/table_arm.toml");
        let scene = crate::scene::load_scene(&file).unwrap();
        let mut world = World::from_scene(&scene).unwrap();
        let model = ArmModel::default();
        let mut f = ArmFollower::new(model.clone());
        let start = world.object_pose(0).unwrap();
        // Top-down, closing across the block's 40 mm side (object x), 2 cm below its top.
        let yaw = 0.3 + std::f64::consts::FRAC_PI_2;
        let at = |dz: f64, turn: f64| {
            Isometry3::from_parts(
                Translation3::new(0.45, -0.2, 0.58 + dz),
                UnitQuaternion::from_euler_angles(0.0, 0.0, yaw + turn)
                    * UnitQuaternion::from_euler_angles(0.0, std::f64::consts::PI, 0.0),
            )
        };
        let ik = |p: &Isometry3<f64>| {
            model
                .ik(p, &[0.0; 7], &IkOptions::default())
                .unwrap()
                .joints
        };
        let q = ik(&at(0.0, 0.0));
        assert_eq!(f.apply(&mut world, &states(&q, 0.06)).unwrap(), None);
        let e = f.apply(&mut world, &states(&q, 0.059)).unwrap();
        let Some(FollowEvent::Grasped { object: 0, width_m }) = e else {
            panic!("{e:?}");
        };
        assert!((width_m - 0.04).abs() < 2e-3, "{width_m}");
        // The jaws close on to it (the emulator stops them there), then lift and turn 60°.
        f.apply(&mut world, &states(&q, 0.04)).unwrap();
        let turn = std::f64::consts::FRAC_PI_3;
        let q = ik(&at(0.08, turn));
        f.apply(&mut world, &states(&q, 0.04)).unwrap();
        assert!(world.object_pose(0).unwrap().translation.z > start.translation.z + 0.07);
        let q = ik(&at(0.005, turn));
        f.apply(&mut world, &states(&q, 0.04)).unwrap();
        let e = f.apply(&mut world, &states(&q, 0.05)).unwrap();
        // Let go ε = 5 mm above the table (thesis 3.2): it drops those 5 mm and stands.
        assert!(
            matches!(
                e,
                Some(FollowEvent::Released(Release::Fell {
                    object: 0,
                    drop_m,
                    posture: crate::world::Posture::Upright
                })) if drop_m < 0.006
            ),
            "{e:?}"
        );
        let end = world.object_pose(0).unwrap();
        let d = (end.rotation * start.rotation.inverse()).scaled_axis();
        assert!((d.z - turn as f32).abs() < 0.01, "{d:?}");
        let moved = (end.translation.vector - start.translation.vector)
            .xy()
            .norm();
        assert!(moved < 0.003, "moved {moved} m");
    }
}
