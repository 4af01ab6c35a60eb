//! The world model: where the objects are, where the gripper is, and whether a grasp holds.
//!
//! Object poses change only through the calls below (no clock, no randomness), so a script of
//! calls always gives the same world. The gripper pose and opening come from the arm's forward
//! kinematics and the gripper's jaw distance (later fed by the emulated modules; today the
//! caller sets them). Everything is in metres, kilograms, newtons and seconds; poses are
//! `nalgebra::Isometry3<f32>` mapping the named frame into the base frame (+z up, gravity
//! along −z).
//!
//! # Gripper frame (TCP)
//!
//! ```text
//!                       palm (z < -L)
//!         +---------------------------------------+
//!         +---+----+---------------------+----+---+
//!             |    |                     |    |     ^
//!             | f2 |   --->       <---   | f1 |     |  pads: length L along z,
//!             |    |      closing        |    |     |  width w along x (into the page)
//!             |    |                     |    |     v
//!             +----+----------o----------+----+        z = 0: fingertips
//!               y = -o/2     TCP     y = +o/2
//!                             |
//!          -y <---------------+---------------> +y    (o: opening)
//!                             |
//!                             v +z  approach, palm -> object
//! ```
//!
//! * origin (TCP): midway between the fingertips;
//! * +z: the approach direction, from the palm towards the object; the pads span
//!   z ∈ [−L, 0] and end at the TCP;
//! * +y: the closing axis; finger 1's pad lies at y = +o/2, finger 2's at −o/2, and closing
//!   moves both towards y = 0 (the PG70's jaws are coupled and move together);
//! * x = y × z; the pads span x ∈ [−w/2, w/2].
//!
//! A top-down grasp (approach along base −z, closing along base y) is the rotation by π about
//! base y: gripper x = base −x.
//!
//! # Contact model
//!
//! **Touching.** Each pad carries a grid of 5 × 7 sample rays ([`PAD_SAMPLES_X`] ×
//! [`PAD_SAMPLES_Z`]) cast along its closing direction across the whole gap, against each
//! object's mesh (parry3d `TriMesh`, in the object frame, the rays transformed into it). The
//! first front-facing triangle a ray meets is a hit, at the distance the finger must travel to
//! touch there. Rays run across the whole gap because the jaws move together: the first pad
//! to touch pushes the object until the second touches ([`Grasp::pushed_m`]); the object
//! ends centred between the pads at the opening `o − d1 − d2` ([`Grasp::width_m`]), `d1`,
//! `d2` the two fingers' first touches. A finger's first touch is searched between the
//! samples too, in 0.5 mm steps along the pad's length through the nearest hit's column,
//! then across the pad at that height, twice: a feature narrower than the 5 mm between rows,
//! such as a can's rolled rim, is otherwise met on its flank. Of several objects, the one
//! whose two contacts are reached at the widest opening is clamped first. The first touch and
//! the hits within [`CONTACT_BAND_M`] (1 mm of pad compliance) of it form a finger's contact
//! patch: a face under the pad gives a patch over the whole overlap; an edge, a corner or a
//! curved surface a small one.
//!
//! **Held?** All of these must hold, checked in this order; the first that does not is the
//! [`GraspFailure`], with its numbers:
//!
//! 1. No pad is inside an object ([`TooWide`](GraspFailure::TooWide) if the object is wider
//!    across the pads than the gripper can open, else
//!    [`FingerInsideObject`](GraspFailure::FingerInsideObject)).
//! 2. Something is between the pads ([`NoObjectBetweenFingers`](GraspFailure::NoObjectBetweenFingers)),
//!    and both pads touch it ([`FingerMissing`](GraspFailure::FingerMissing)).
//! 3. Friction cone, per finger: the surface normal at the first touch (out of the object)
//!    is within `atan(μ)` of the reversed push direction of that finger
//!    ([`OutsideFrictionCone`](GraspFailure::OutsideFrictionCone)). A box gripped across two
//!    vertical edges has normals 45° off: refused (26.6° for μ = 0.5). Where the first touch
//!    lies strictly inside the pad's length, the surface is tangent to the pad there or a
//!    ridge across it (a rim), and the push meets it with no component along the pad: the
//!    normal's component along gripper z is dropped. A surface that widens towards the
//!    fingertips (a cone, a sphere above its equator) is touched by the tip row and keeps
//!    its tilt.
//! 4. Slip: the weight component in the pad planes, `m·g·sin θ` (θ between the grip axis
//!    and the vertical), is at most the pads' friction `2·μ·F`. The grip axis is the closing
//!    axis (the pads push along it) through the midpoint of the two patch centres
//!    ([`WouldSlip`](GraspFailure::WouldSlip)). The component along the axis presses into the
//!    lower pad and is carried by it.
//! 5. Rotation (thesis fig. 2.8): the fingertips are the pivot of a lever. Gravity at the
//!    centre of mass exerts the torque `m·g·d` about the grip axis, `d` the horizontal lever
//!    arm; only the torsional friction of the two patches resists it,
//!    `μ·F·(ρ1 + ρ2)`, ρ a patch's mean distance from its centre (uniform pressure), at least
//!    `2/3·r` of a soft point contact of radius `r` ([`ContactParams::contact_patch_radius_m`])
//!    ([`WouldRotateOut`](GraspFailure::WouldRotateOut)). A long heavy bar gripped near one
//!    end is refused, the same bar gripped over its centre of mass held.
//!
//! Simplifications: pads and objects are rigid, the pads push with the configured force
//! whatever the width, checks 4 and 5 are independent (a combined load would fail a little
//! earlier), and the gripper's motions are not checked for collisions: a pad moved into an
//! object is only noticed when it closes, a held object may be moved into the table (it
//! rests on the table when let go). Objects do not touch each other.
//!
//! **Refused grasps change nothing**: the fingers stay at their opening and the object where
//! it was, as if the controller had seen the failure and reopened. A held object keeps its
//! pose in the gripper frame and moves rigidly with it.
//!
//! # Release
//!
//! [`World::open_gripper`] lets go ([`Release`]). The support is the table top if the
//! object's centre of mass is over the table, the floor otherwise.
//!
//! * **Put down**: its lowest point at most [`PLACE_TOLERANCE_M`] (2 mm) above the table top
//!   (or below it): it rests on the top with its pose otherwise as held
//!   ([`Release::Placed`]), provided its centre of mass is over the hull of the vertices it
//!   stands on; if not (put down on an edge) it settles as below ([`Release::Toppled`]).
//! * **Released in the air**: it falls straight down ([`Release::Fell`], or
//!   [`Release::FellOffTable`] to the floor) and settles in one step, turning about its
//!   centre of mass: if its up axis (object +z) is within 45° of base +z it stands upright
//!   (roll and pitch zeroed, heading kept), within 45° of −z on its head, else on its side
//!   (up axis laid horizontal along its heading, rolled to the nearest quarter turn so a box
//!   lies on a face); then it is lowered until its lowest vertex rests on the support.
//!
//! Meshes must be closed with outward counter-clockwise triangles (as scene objects are):
//! the winding tells a pad outside an object from one inside.

mod arm_follower;
mod contact;
mod from_scene;
mod model;
mod settle;

use cloud_io::TriangleMesh;
use nalgebra::{Isometry3, Point3};
use parry3d::math::Vector as GlamVec;
use parry3d::shape::TriMesh;
use thiserror::Error;

pub use arm_follower::{ArmFollower, FollowError, FollowEvent};
pub use contact::{CONTACT_BAND_M, Contact, Grasp, GraspFailure, PAD_SAMPLES_X, PAD_SAMPLES_Z};
pub use from_scene::SCENE_FLOOR_Z_M;
pub use model::{ContactParams, GripperModel, TableSurface};
pub use settle::{PLACE_TOLERANCE_M, Posture, Release, SUPPORT_BAND_M, UPRIGHT_LIMIT_DEG};

use contact::Body;

/// While an object is held, [`World::set_gripper`] accepts openings up to this much (m)
/// wider than the object (a jaw position sensor's noise) without letting go.
pub const HOLD_TOLERANCE_M: f32 = 0.001;

/// An object as the world takes it; a scene object converts into it field by field.
#[derive(Debug, Clone)]
pub struct WorldObject {
    pub name: String,
    /// Object frame: closed, outward counter-clockwise triangles, metres. Scene objects have
    /// their origin at the bottom centre with +z up, which makes "upright" mean object +z up.
    pub mesh: TriangleMesh,
    /// Object → base. Kept current by the world.
    pub pose: Isometry3<f32>,
    /// Mass (kg), positive.
    pub mass_kg: f32,
    /// Centre of mass in the object frame (m), within the mesh's bounding box.
    pub center_of_mass_m: [f32; 3],
}

/// Where the gripper is and how far it is open.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperState {
    /// Gripper (TCP) frame → base, see the [module docs](self).
    pub pose: Isometry3<f32>,
    /// Distance between the pads (m), 0 ..= [`GripperModel::max_opening_m`].
    pub opening_m: f32,
}

/// Bad input to the world. Grasps that do not hold are [`GraspFailure`]s, not errors.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WorldError {
    #[error("{field} must be {expected}, got {value}")]
    InvalidParameter {
        field: String,
        value: f32,
        expected: &'static str,
    },
    #[error("{what}: invalid pose: {reason}")]
    InvalidPose { what: String, reason: String },
    #[error("object {name:?}: invalid mesh: {reason}")]
    InvalidMesh { name: String, reason: String },
    #[error("opening {opening_m} m is outside the gripper's stroke 0 ..= {max_opening_m} m")]
    OpeningOutOfRange { opening_m: f32, max_opening_m: f32 },
    #[error("no object {index}: the world has {count}")]
    NoSuchObject { index: usize, count: usize },
    #[error("object {index} is held by the gripper: open the gripper before moving it")]
    ObjectHeld { index: usize },
    #[error(
        "opening {opening_m} m would let go of object {object}, held at {width_m} m: use open_gripper"
    )]
    WouldRelease {
        object: usize,
        opening_m: f32,
        width_m: f32,
    },
    #[error(
        "opening {opening_m} m does not let go of object {object}, held at {width_m} m: open wider"
    )]
    StillHolding {
        object: usize,
        opening_m: f32,
        width_m: f32,
    },
}

/// Collision shape and fixed facts of one object, next to its [`WorldObject`].
#[derive(Debug, Clone)]
struct Shape {
    mesh: TriMesh,
    com: Point3<f32>,
    sphere_center: Point3<f32>,
    sphere_radius: f32,
}

#[derive(Debug, Clone)]
struct Hold {
    grasp: Grasp,
    /// Object → gripper, fixed while held.
    object_in_gripper: Isometry3<f32>,
}

/// The table, the objects and the gripper. See the [module docs](self) for the model.
///
/// `Clone` is cheap enough (meshes and their BVHs) for a planner to try a grasp on a copy.
#[derive(Debug, Clone)]
pub struct World {
    table: TableSurface,
    model: GripperModel,
    params: ContactParams,
    objects: Vec<WorldObject>,
    shapes: Vec<Shape>,
    gripper: GripperState,
    hold: Option<Hold>,
}

impl World {
    /// Checks every input and builds the objects' collision meshes. The gripper starts at the
    /// base origin (identity pose), fully open, holding nothing; objects stay where they are
    /// put (the world does not settle them).
    pub fn new(
        table: TableSurface,
        objects: Vec<WorldObject>,
        gripper: GripperModel,
        params: ContactParams,
    ) -> Result<Self, WorldError> {
        table.validate()?;
        gripper.validate()?;
        params.validate()?;
        let shapes = objects
            .iter()
            .map(shape_of)
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            table,
            model: gripper,
            params,
            objects,
            shapes,
            gripper: GripperState {
                pose: Isometry3::identity(),
                opening_m: gripper.max_opening_m,
            },
            hold: None,
        })
    }

    pub fn table(&self) -> &TableSurface {
        &self.table
    }

    pub fn gripper_model(&self) -> &GripperModel {
        &self.model
    }

    pub fn contact_params(&self) -> &ContactParams {
        &self.params
    }

    /// The objects in the order given, with their current poses.
    pub fn objects(&self) -> &[WorldObject] {
        &self.objects
    }

    /// Object → base of object `index`.
    pub fn object_pose(&self, index: usize) -> Option<Isometry3<f32>> {
        self.objects.get(index).map(|o| o.pose)
    }

    /// Base z of object `index`'s lowest vertex (m).
    pub fn lowest_point_z_m(&self, index: usize) -> Option<f32> {
        let object = self.objects.get(index)?;
        Some(settle::lowest_z(&object.mesh.vertices, &object.pose))
    }

    /// Moves a free object (a scene reset, a test). Refused while the gripper holds it.
    pub fn set_object_pose(
        &mut self,
        index: usize,
        pose: Isometry3<f32>,
    ) -> Result<(), WorldError> {
        self.check_index(index)?;
        if self.held() == Some(index) {
            return Err(WorldError::ObjectHeld { index });
        }
        check_pose(&format!("object {index} pose"), &pose)?;
        self.objects[index].pose = pose;
        Ok(())
    }

    pub fn gripper(&self) -> GripperState {
        self.gripper
    }

    /// The held object's index.
    pub fn held(&self) -> Option<usize> {
        self.hold.as_ref().map(|h| h.grasp.object)
    }

    /// The grasp that holds the held object.
    pub fn grasp(&self) -> Option<&Grasp> {
        self.hold.as_ref().map(|h| &h.grasp)
    }

    /// Puts the gripper at `pose` (TCP → base) with the pads `opening_m` apart; a held object
    /// moves with it rigidly. While holding, the opening stays the object's width: a smaller
    /// `opening_m` is the jaws pressing on it, a larger one by more than [`HOLD_TOLERANCE_M`]
    /// is refused ([`WorldError::WouldRelease`]): letting go is
    /// [`open_gripper`](Self::open_gripper), which says what happened to the object.
    pub fn set_gripper(&mut self, pose: Isometry3<f32>, opening_m: f32) -> Result<(), WorldError> {
        check_pose("gripper pose", &pose)?;
        self.check_opening(opening_m)?;
        let opening_m = match &self.hold {
            Some(hold) if opening_m > hold.grasp.width_m + HOLD_TOLERANCE_M => {
                return Err(WorldError::WouldRelease {
                    object: hold.grasp.object,
                    opening_m,
                    width_m: hold.grasp.width_m,
                });
            }
            Some(hold) => hold.grasp.width_m,
            None => opening_m,
        };
        self.gripper = GripperState { pose, opening_m };
        if let Some(hold) = &self.hold {
            self.objects[hold.grasp.object].pose = pose * hold.object_in_gripper;
        }
        Ok(())
    }

    /// [`set_gripper`](Self::set_gripper) keeping the current opening.
    pub fn move_gripper(&mut self, pose: Isometry3<f32>) -> Result<(), WorldError> {
        self.set_gripper(pose, self.gripper.opening_m)
    }

    /// Closes the fingers from the current opening until both touch, and decides whether the
    /// object between them is held (see the [module docs](self)). On success the object is
    /// pushed to the centre between the pads, the opening becomes its width, and it moves
    /// with the gripper from now on. A refused grasp changes nothing. Closing while already
    /// holding returns the current grasp.
    pub fn close_gripper(&mut self) -> Result<Grasp, GraspFailure> {
        if let Some(hold) = &self.hold {
            return Ok(hold.grasp.clone());
        }
        let bodies: Vec<Body<'_>> = self
            .objects
            .iter()
            .zip(&self.shapes)
            .map(|(object, shape)| Body {
                shape: &shape.mesh,
                pose: &object.pose,
                mass_kg: object.mass_kg,
                com: shape.com,
                sphere_center: shape.sphere_center,
                sphere_radius: shape.sphere_radius,
            })
            .collect();
        let (grasp, object_pose) = contact::close(
            &bodies,
            &self.gripper.pose,
            self.gripper.opening_m,
            &self.model,
            &self.params,
        )?;
        self.objects[grasp.object].pose = object_pose;
        self.gripper.opening_m = grasp.width_m;
        self.hold = Some(Hold {
            grasp: grasp.clone(),
            object_in_gripper: self.gripper.pose.inverse() * object_pose,
        });
        Ok(grasp)
    }

    /// Opens the pads to `opening_m`. A held object is let go and comes to rest (put down,
    /// or falls and settles, see [`Release`]); that needs `opening_m` wider than the object,
    /// else [`WorldError::StillHolding`].
    pub fn open_gripper(&mut self, opening_m: f32) -> Result<Release, WorldError> {
        self.check_opening(opening_m)?;
        let Some(hold) = &self.hold else {
            self.gripper.opening_m = opening_m;
            return Ok(Release::NothingHeld);
        };
        let object = hold.grasp.object;
        if opening_m <= hold.grasp.width_m {
            return Err(WorldError::StillHolding {
                object,
                opening_m,
                width_m: hold.grasp.width_m,
            });
        }
        self.hold = None;
        self.gripper.opening_m = opening_m;
        let body = &self.objects[object];
        let (pose, release) = settle::release(
            object,
            &body.mesh.vertices,
            &self.shapes[object].com,
            &body.pose,
            &self.table,
        );
        self.objects[object].pose = pose;
        Ok(release)
    }

    fn check_index(&self, index: usize) -> Result<(), WorldError> {
        if index < self.objects.len() {
            Ok(())
        } else {
            Err(WorldError::NoSuchObject {
                index,
                count: self.objects.len(),
            })
        }
    }

    fn check_opening(&self, opening_m: f32) -> Result<(), WorldError> {
        if (0.0..=self.model.max_opening_m).contains(&opening_m) {
            Ok(())
        } else {
            Err(WorldError::OpeningOutOfRange {
                opening_m,
                max_opening_m: self.model.max_opening_m,
            })
        }
    }
}

/// Validates an object and builds its collision mesh.
fn shape_of(object: &WorldObject) -> Result<Shape, WorldError> {
    let name = &object.name;
    let invalid_mesh = |reason: String| WorldError::InvalidMesh {
        name: name.clone(),
        reason,
    };
    model::positive(&format!("object {name:?} mass_kg"), object.mass_kg)?;
    for (axis, value) in ["x", "y", "z"].iter().zip(object.center_of_mass_m) {
        model::finite(&format!("object {name:?} center_of_mass_m.{axis}"), value)?;
    }
    check_pose(&format!("object {name:?} pose"), &object.pose)?;
    object
        .mesh
        .validate()
        .map_err(|e| invalid_mesh(e.to_string()))?;
    if let Some(v) = object
        .mesh
        .vertices
        .iter()
        .find(|v| !v.iter().all(|c| c.is_finite()))
    {
        return Err(invalid_mesh(format!("vertex {v:?} is not finite")));
    }
    let Some((lo, hi)) = object.mesh.bounding_box() else {
        return Err(invalid_mesh("no vertices".into()));
    };
    // A centre of mass outside the bounding box is a unit or frame mistake, not an object.
    let slack = 0.001;
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let value = object.center_of_mass_m[i];
        if value < lo[i] - slack || value > hi[i] + slack {
            return Err(WorldError::InvalidParameter {
                field: format!("object {name:?} center_of_mass_m.{axis}"),
                value,
                expected: "within the mesh's bounding box",
            });
        }
    }
    let com = Point3::from(object.center_of_mass_m);
    let vertices = object
        .mesh
        .vertices
        .iter()
        .map(|v| GlamVec::new(v[0], v[1], v[2]))
        .collect();
    let mesh = TriMesh::new(vertices, object.mesh.triangles.clone())
        .map_err(|e| invalid_mesh(e.to_string()))?;
    let sphere_center = Point3::from((Point3::from(lo).coords + Point3::from(hi).coords) * 0.5);
    let sphere_radius = (Point3::from(hi) - sphere_center).norm();
    Ok(Shape {
        mesh,
        com,
        sphere_center,
        sphere_radius,
    })
}

/// Finite translation and a unit rotation quaternion (an `Isometry3` built from raw parts can
/// carry NaN or an unnormalised quaternion; both would poison every later pose).
fn check_pose(what: &str, pose: &Isometry3<f32>) -> Result<(), WorldError> {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion().coords;
    let reason = if !t.iter().all(|c| c.is_finite()) {
        format!("translation ({}, {}, {}) is not finite", t.x, t.y, t.z)
    } else if !q.iter().all(|c| c.is_finite()) {
        format!("rotation quaternion {:?} is not finite", q.as_slice())
    } else if (q.norm() - 1.0).abs() > 1e-3 {
        format!("rotation quaternion has norm {}, not 1", q.norm())
    } else {
        return Ok(());
    };
    Err(WorldError::InvalidPose {
        what: what.into(),
        reason,
    })
}
