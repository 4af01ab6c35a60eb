//! Closing the fingers: where the pads touch an object, and whether the grip holds.
//!
//! Everything here is a pure function of the gripper pose, the opening and the objects; the
//! [`World`](super::World) applies the result. The model is explained in the
//! [module docs](super).

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use parry3d::math::Vector as GlamVec;
use parry3d::query::{Ray, RayCast, RayCullingMode};
use parry3d::shape::TriMesh;
use thiserror::Error;

use super::model::{ContactParams, GripperModel};

/// Pad sample rays across the pad width (x). 5 over the PG70's 16 mm: one every 4 mm, and one
/// on the centre line, so a contact on a vertical edge straight ahead is sampled exactly.
pub const PAD_SAMPLES_X: usize = 5;
/// Pad sample rays along the pad length (z), fingertip row included: one every 5 mm over 30 mm.
pub const PAD_SAMPLES_Z: usize = 7;
/// Sample rays start this far behind the pad surface (m), so that a pad resting on a face, or
/// pressed up to this much into it (a compliant pad), still finds that face ahead.
const RAY_BACKOFF_M: f32 = 0.001;
/// Hits no more than this much (m) behind a finger's first touch belong to its contact patch:
/// the pad's compliance. A flat face under the pad is one patch; a curved or slanted surface
/// gives a narrower patch around the first touch.
pub const CONTACT_BAND_M: f32 = 0.001;

/// One pad's contact with the grasped object, in the base frame at the moment of the grasp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// 1: the finger at gripper +y, 2: the finger at −y.
    pub finger: u8,
    /// Centre of the contact patch (m, base frame): mean of the sample hits in the patch.
    pub point_m: Point3<f32>,
    /// Unit surface normal out of the object at the pad's first touch (base frame), without
    /// its component along the pad where the touch lies inside the pad's length (the
    /// [module docs](super), check 3).
    pub normal: Vector3<f32>,
    /// Angle between `normal` and the reversed push direction of this finger (deg): 0 for a
    /// face square to the closing axis. Held only if ≤ `atan(mu)`.
    pub angle_deg: f32,
    /// Pad sample rays in the patch (1 for a point contact, up to 35 for a face).
    pub samples: usize,
    /// Lever arm of the patch's torsional friction (m): the mean distance of the patch samples
    /// from the patch centre, at least `2/3 · contact_patch_radius_m` (a soft point contact).
    pub torsion_radius_m: f32,
}

/// A grasp that holds, with the numbers that decided it.
#[derive(Debug, Clone, PartialEq)]
pub struct Grasp {
    /// Index of the held object in [`World::objects`](super::World::objects).
    pub object: usize,
    /// Opening at which both pads press on the object (m): the object's width across the pads.
    pub width_m: f32,
    /// How far the first finger to touch pushed the object along gripper +y (m) before the
    /// second touched: the self-centring of a parallel gripper whose jaws move together.
    pub pushed_m: f32,
    /// Finger 1 and finger 2.
    pub contacts: [Contact; 2],
    /// Part of the weight that lies in the pad planes and must be carried by friction (N):
    /// `m·g·sin θ`, θ the angle between the grip axis and the vertical.
    pub tangential_load_n: f32,
    /// Friction force both pads can hold (N): `2·mu·F`.
    pub friction_n: f32,
    /// Torque of gravity about the grip axis (N·m): `m·g·d`, `d` the horizontal lever arm of
    /// the centre of mass about the axis.
    pub gravity_torque_nm: f32,
    /// Torsional friction both pads can hold about the grip axis (N·m): `mu·F·(ρ1 + ρ2)`, ρ the
    /// contacts' [`torsion_radius_m`](Contact::torsion_radius_m).
    pub friction_torque_nm: f32,
}

/// Why closing the fingers did not end with a held object.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GraspFailure {
    /// Neither pad touches anything while closing from the current opening to zero.
    #[error("no object between the fingers: the pads closed on nothing")]
    NoObjectBetweenFingers,
    /// Only one pad reaches the object. With two identical pads and a closed mesh this needs a
    /// mesh that is not closed (a scanned shell), since both pads sweep the same lines.
    #[error(
        "finger {finger} does not touch object {object} within the stroke; only the other one does"
    )]
    FingerMissing { object: usize, finger: u8 },
    /// A pad is inside the object and the object is wider across the pads than the gripper
    /// can open: it cannot be grasped this way at all.
    #[error(
        "object {object} is {width_m:.4} m wide across the fingers, more than the maximum opening {max_opening_m:.4} m"
    )]
    TooWide {
        object: usize,
        width_m: f32,
        max_opening_m: f32,
    },
    /// A pad is inside the object although the gripper could open wide enough: the gripper was
    /// brought there with too small an opening (the world does not check motions for collision).
    #[error(
        "finger {finger} is inside object {object} ({width_m:.4} m wide across the fingers, opening {opening_m:.4} m): open wider before approaching"
    )]
    FingerInsideObject {
        object: usize,
        finger: u8,
        width_m: f32,
        opening_m: f32,
    },
    /// A contact normal lies outside the friction cone: the pad would slide off the surface
    /// (a slanted face, or an edge). Where on the pad it touched first tells which: the
    /// tip row on a surface that widens below the tips, a side edge on one that widens
    /// sideways, inside the pad on a slanted face.
    #[error(
        "finger {finger} on object {object}: the contact normal is {angle_deg:.1}° from the push direction, outside the friction cone of {limit_deg:.1}°; first touch {:.1} mm from the pad's centre line and {:.1} mm up from its tip, surface normal ({:.2}, {:.2}, {:.2}) in the base frame",
        pad_offset_m[0] * 1000.0,
        pad_offset_m[1] * 1000.0,
        normal.x,
        normal.y,
        normal.z
    )]
    OutsideFrictionCone {
        object: usize,
        finger: u8,
        angle_deg: f32,
        limit_deg: f32,
        /// Where the pad touched first: across the pad from its centre line (gripper x) and
        /// from the fingertip towards the palm (m).
        pad_offset_m: [f32; 2],
        /// Unit outward surface normal there, base frame.
        normal: Vector3<f32>,
    },
    /// The weight along the pads exceeds what friction holds: the object slides out.
    #[error(
        "object {object} would slip: {weight_n:.2} N of its weight lie along the pads, friction holds {friction_n:.2} N"
    )]
    WouldSlip {
        object: usize,
        /// `m·g·sin θ` (N), see [`Grasp::tangential_load_n`].
        weight_n: f32,
        friction_n: f32,
    },
    /// Gripped too far from the centre of mass: gravity turns the object about the grip axis
    /// (thesis fig. 2.8 B).
    #[error(
        "object {object} would rotate out of the grip: gravity exerts {gravity_torque_nm:.3} N·m about the grip axis, friction holds {friction_torque_nm:.3} N·m"
    )]
    WouldRotateOut {
        object: usize,
        gravity_torque_nm: f32,
        friction_torque_nm: f32,
    },
}

/// An object as the contact code sees it.
pub(super) struct Body<'a> {
    pub shape: &'a TriMesh,
    /// Object → base.
    pub pose: &'a Isometry3<f32>,
    pub mass_kg: f32,
    /// Centre of mass, object frame.
    pub com: Point3<f32>,
    /// Bounding sphere of the mesh, object frame: bounds how far a ray must reach.
    pub sphere_center: Point3<f32>,
    pub sphere_radius: f32,
}

/// What closing the fingers on `bodies` gives: the grasp and the held object's new pose
/// (object → base, after being pushed to the centre), or why not.
pub(super) fn close(
    bodies: &[Body<'_>],
    gripper_pose: &Isometry3<f32>,
    opening_m: f32,
    model: &GripperModel,
    params: &ContactParams,
) -> Result<(Grasp, Isometry3<f32>), GraspFailure> {
    let samples = pad_samples(model);
    let mut inside: Option<(usize, u8, Isometry3<f32>)> = None;
    // (object, d1 + d2, scans): the object whose two contacts are reached at the widest
    // opening is the one the closing jaws clamp first.
    let mut both: Option<(usize, f32, FingerScan, FingerScan)> = None;
    // (object, missing finger, distance of the finger that touches)
    let mut single: Option<(usize, u8, f32)> = None;

    for (index, body) in bodies.iter().enumerate() {
        let gripper_to_object = body.pose.inverse() * gripper_pose;
        let scan1 = scan_finger(body, &gripper_to_object, 1.0, opening_m, &samples);
        let scan2 = scan_finger(body, &gripper_to_object, -1.0, opening_m, &samples);
        if scan1.inside || scan2.inside {
            if inside.is_none() {
                let finger = if scan1.inside { 1 } else { 2 };
                inside = Some((index, finger, gripper_to_object));
            }
            continue;
        }
        match (scan1.nearest(), scan2.nearest()) {
            (Some(d1), Some(d2)) => {
                if both.as_ref().is_none_or(|b| d1 + d2 < b.1) {
                    both = Some((index, d1 + d2, scan1, scan2));
                }
            }
            (Some(d), None) | (None, Some(d)) => {
                let missing = if scan1.nearest().is_some() { 2 } else { 1 };
                if single.is_none_or(|s| d < s.2) {
                    single = Some((index, missing, d));
                }
            }
            (None, None) => {}
        }
    }

    // A pad inside an object is a state the hardware cannot be in; it is reported before
    // anything else because every other number would be meaningless.
    if let Some((object, finger, gripper_to_object)) = inside {
        let width_m = chord_width(&bodies[object], &gripper_to_object, &samples);
        return Err(if width_m > model.max_opening_m {
            GraspFailure::TooWide {
                object,
                width_m,
                max_opening_m: model.max_opening_m,
            }
        } else {
            GraspFailure::FingerInsideObject {
                object,
                finger,
                width_m,
                opening_m,
            }
        });
    }
    if let Some((object, _, scan1, scan2)) = both {
        return evaluate(
            object,
            &bodies[object],
            gripper_pose,
            opening_m,
            [scan1, scan2],
            model,
            params,
        );
    }
    if let Some((object, finger, _)) = single {
        return Err(GraspFailure::FingerMissing { object, finger });
    }
    Err(GraspFailure::NoObjectBetweenFingers)
}

/// Pad sample positions `(x, z)` in the gripper frame, row by row from the fingertip back.
fn pad_samples(model: &GripperModel) -> Vec<(f32, f32)> {
    let mut samples = Vec::with_capacity(PAD_SAMPLES_X * PAD_SAMPLES_Z);
    for iz in 0..PAD_SAMPLES_Z {
        let z = -model.finger_pad_length_m * iz as f32 / (PAD_SAMPLES_Z - 1) as f32;
        for ix in 0..PAD_SAMPLES_X {
            let x = model.finger_pad_width_m * (ix as f32 / (PAD_SAMPLES_X - 1) as f32 - 0.5);
            samples.push((x, z));
        }
    }
    samples
}

/// One sample ray's hit on the object's surface, gripper frame.
#[derive(Debug, Clone, Copy)]
struct Hit {
    /// How far the finger travels from the current opening until this sample touches (m).
    distance_m: f32,
    point: Point3<f32>,
    /// Unit, out of the object.
    normal: Vector3<f32>,
}

/// One pad's sample rays against one object.
struct FingerScan {
    hits: Vec<Hit>,
    /// Some sample point lies inside the object.
    inside: bool,
}

impl FingerScan {
    fn nearest(&self) -> Option<f32> {
        self.hits.iter().map(|h| h.distance_m).reduce(f32::min)
    }
}

/// Casts the pad's sample rays of the finger at gripper `y = side · opening/2` along its
/// closing direction `−side · y`, across the whole gap: an object anywhere between the pads is
/// reached, because the first pad to touch pushes it on until the second touches.
fn scan_finger(
    body: &Body<'_>,
    gripper_to_object: &Isometry3<f32>,
    side: f32,
    opening_m: f32,
    samples: &[(f32, f32)],
) -> FingerScan {
    let dir_g = Vector3::new(0.0, -side, 0.0);
    let dir_o = gripper_to_object * dir_g;
    let max_toi = opening_m + RAY_BACKOFF_M;
    let mut scan = FingerScan {
        hits: Vec::new(),
        inside: false,
    };
    for &(x, z) in samples {
        let origin_g = Point3::new(x, side * (0.5 * opening_m + RAY_BACKOFF_M), z);
        let origin_o = gripper_to_object * origin_g;
        // Past the gap only to tell inside from outside: rays reach across the whole object.
        let reach = (origin_o - body.sphere_center).norm() + body.sphere_radius + 0.01;
        let Some(first) = cast(body.shape, &origin_o, &dir_o, reach.max(max_toi)) else {
            continue;
        };
        if first.front {
            if first.toi <= max_toi {
                let normal = gripper_to_object.inverse_transform_vector(&first.normal);
                scan.hits.push(Hit {
                    // A pad pressed up to RAY_BACKOFF_M into a face touches it at once.
                    distance_m: (first.toi - RAY_BACKOFF_M).max(0.0),
                    point: origin_g + dir_g * first.toi,
                    normal,
                });
            }
        } else {
            // The first surface ahead faces away: the sample is inside the object or behind a
            // one-sided shell. Only inside does the way back also meet a back face first.
            let back = cast(body.shape, &origin_o, &-dir_o, reach);
            if back.is_some_and(|b| !b.front) {
                scan.inside = true;
            }
        }
    }
    scan
}

struct RayHit {
    toi: f32,
    /// The triangle faces the ray (outward CCW winding): the ray arrives from outside.
    front: bool,
    /// Unit outward normal of the hit triangle, object frame.
    normal: Vector3<f32>,
}

/// First triangle along the ray (object frame), front or back.
fn cast(shape: &TriMesh, origin: &Point3<f32>, dir: &Vector3<f32>, max_toi: f32) -> Option<RayHit> {
    let ray = Ray::new(glam(&origin.coords), glam(dir));
    let hit = shape.cast_local_ray_and_get_normal(&ray, max_toi, false)?;
    // parry flips `hit.normal` towards the ray origin, so the winding is read off the triangle.
    let n = shape.triangle(hit.subshape).scaled_normal();
    let normal = Vector3::new(n.x, n.y, n.z).try_normalize(f32::EPSILON)?;
    Some(RayHit {
        toi: hit.time_of_impact,
        front: normal.dot(dir) < 0.0,
        normal,
    })
}

/// The object's extent along the closing axis (m), the widest over the pad sample lines, from
/// its outermost faces: what the opening would have to be to get the pads around it.
fn chord_width(body: &Body<'_>, gripper_to_object: &Isometry3<f32>, samples: &[(f32, f32)]) -> f32 {
    let axis = gripper_to_object * Vector3::y();
    let mut width = 0.0_f32;
    for &(x, z) in samples {
        let p = gripper_to_object * Point3::new(x, 0.0, z);
        let far = (p - body.sphere_center).norm() + body.sphere_radius + 0.01;
        let from_plus = Ray::new(glam(&(p + axis * far).coords), glam(&-axis));
        let from_minus = Ray::new(glam(&(p - axis * far).coords), glam(&axis));
        let cull = RayCullingMode::IgnoreBackfaces;
        let top = body
            .shape
            .cast_local_ray_with_culling(&from_plus, 2.0 * far, cull);
        let bottom = body
            .shape
            .cast_local_ray_with_culling(&from_minus, 2.0 * far, cull);
        if let (Some(top), Some(bottom)) = (top, bottom) {
            let y_top = far - top.time_of_impact;
            let y_bottom = bottom.time_of_impact - far;
            width = width.max(y_top - y_bottom);
        }
    }
    width
}

/// A pad's contact patch: the hits within [`CONTACT_BAND_M`] of its first touch.
struct Patch {
    /// Gripper frame, before the push.
    center: Point3<f32>,
    /// The first touch, gripper frame.
    first: Point3<f32>,
    normal: Vector3<f32>,
    samples: usize,
    torsion_radius_m: f32,
}

/// The patch around the pad's first touch `first` ([`first_touch`]): it and the sample hits
/// within [`CONTACT_BAND_M`] of it. Its normal is the first touch's, not a mean: on an edge
/// the hits come from both adjacent faces, and their mean would pretend a face square to the
/// pad.
fn patch(scan: &FingerScan, first: &Hit, params: &ContactParams) -> Patch {
    let mut in_patch: Vec<&Hit> = scan
        .hits
        .iter()
        .filter(|h| h.distance_m <= first.distance_m + CONTACT_BAND_M)
        .collect();
    // The first touch is a sample hit unless it was found between the samples.
    if !in_patch
        .iter()
        .any(|h| (h.point - first.point).norm() < 1e-6)
    {
        in_patch.push(first);
    }
    let n = in_patch.len() as f32;
    let center = Point3::from(
        in_patch
            .iter()
            .fold(Vector3::zeros(), |sum, h| sum + h.point.coords)
            / n,
    );
    // Torsional friction of a patch under uniform pressure: mu·F times the mean distance from
    // its centre, measured in the pad plane (x, z). A disc of radius r gives 2/3·r.
    let spread = in_patch
        .iter()
        .map(|h| (h.point.x - center.x).hypot(h.point.z - center.z))
        .sum::<f32>()
        / n;
    Patch {
        center,
        first: first.point,
        normal: first.normal,
        samples: in_patch.len(),
        torsion_radius_m: spread.max(2.0 / 3.0 * params.contact_patch_radius_m),
    }
}

/// Step of [`first_touch`]'s line searches over the pad (m): well under the mesh's facets and
/// the 5 mm between sample rows.
const TOUCH_STEP_M: f32 = 0.0005;

/// The pad's first touch, found between the sample rays, and the contact normal there.
///
/// The sample grid is 4 × 5 mm: a feature narrower than a row spacing, such as a can's
/// rolled rim, is met by the nearest row on its rounded underside, whose normal points
/// 30–50° down although the pad touches the rim where it is widest, square to it. So the
/// touch is searched along the pad's length (z) through the first hit's column, then across
/// its width (x) at that height, and both once more from there, in [`TOUCH_STEP_M`] steps.
///
/// Where the touch lies strictly inside the pad's length, the surface is either tangent to the
/// pad there or a ridge across it (a rim, a lid's edge): either way the pad's push meets it
/// with no component along z, so the normal's z component is dropped. Across the pad (x) the
/// normal is kept as the mesh has it: a vertical edge between two faces (a box gripped across
/// its corners) is still met at its faces' angles, and a surface that widens towards the
/// fingertip (a cone, a sphere above its equator) is touched at the tip row, tilt kept.
fn first_touch(
    body: &Body<'_>,
    gripper_to_object: &Isometry3<f32>,
    side: f32,
    opening_m: f32,
    model: &GripperModel,
    start: &Hit,
) -> Hit {
    let dir_g = Vector3::new(0.0, -side, 0.0);
    let dir_o = gripper_to_object * dir_g;
    let max_toi = opening_m + RAY_BACKOFF_M;
    let half_w = 0.5 * model.finger_pad_width_m;
    let length = model.finger_pad_length_m;
    // The pad's travel to touch at (x, z), and the surface there (object frame).
    let probe = |x: f32, z: f32| -> Option<(f32, Vector3<f32>)> {
        let origin_g = Point3::new(x, side * (0.5 * opening_m + RAY_BACKOFF_M), z);
        let hit = cast(body.shape, &(gripper_to_object * origin_g), &dir_o, max_toi)?;
        hit.front.then_some((hit.toi, hit.normal))
    };
    // The nearest touch on a line of the pad, `at(t)` for t in 0..=n, and its index.
    let search = |n: usize, at: &dyn Fn(usize) -> (f32, f32)| {
        let mut best: Option<(usize, f32, Vector3<f32>)> = None;
        for i in 0..=n {
            let (x, z) = at(i);
            if let Some((toi, normal)) = probe(x, z)
                && best.is_none_or(|b| toi < b.1)
            {
                best = Some((i, toi, normal));
            }
        }
        best
    };
    // At least one step each way: a pad under half a step (validated only as positive)
    // would otherwise divide by zero below.
    let (nz, nx) = (
        ((length / TOUCH_STEP_M).round() as usize).max(1),
        ((2.0 * half_w / TOUCH_STEP_M).round() as usize).max(1),
    );
    let z_at = |i: usize| -length * i as f32 / nz as f32;
    let x_at = |i: usize| -half_w + 2.0 * half_w * i as f32 / nx as f32;
    let mut x = start.point.x;
    let mut z = start.point.z;
    let mut found = None;
    for _ in 0..2 {
        let Some((iz, _, _)) = search(nz, &|i| (x, z_at(i))) else {
            break;
        };
        z = z_at(iz);
        let Some((ix, toi, normal)) = search(nx, &|i| (x_at(i), z)) else {
            break;
        };
        x = x_at(ix);
        found = Some((toi, normal));
    }
    let Some((toi, normal_o)) = found else {
        return *start;
    };
    let point = Point3::new(x, side * (0.5 * opening_m + RAY_BACKOFF_M), z) + dir_g * toi;
    let mut normal = gripper_to_object.inverse_transform_vector(&normal_o);
    let inside_length = z < -0.5 * TOUCH_STEP_M && z > -length + 0.5 * TOUCH_STEP_M;
    if inside_length && let Some(flat) = Vector3::new(normal.x, normal.y, 0.0).try_normalize(0.1) {
        normal = flat;
    }
    Hit {
        distance_m: (toi - RAY_BACKOFF_M).max(0.0),
        point,
        normal,
    }
}

/// The held decision for the object both pads reach.
fn evaluate(
    object: usize,
    body: &Body<'_>,
    gripper_pose: &Isometry3<f32>,
    opening_m: f32,
    scans: [FingerScan; 2],
    model: &GripperModel,
    params: &ContactParams,
) -> Result<(Grasp, Isometry3<f32>), GraspFailure> {
    let [scan1, scan2] = scans;
    let gripper_to_object = body.pose.inverse() * gripper_pose;
    let touch = |scan: &FingerScan, side: f32| {
        let start = scan
            .hits
            .iter()
            .min_by(|a, b| a.distance_m.total_cmp(&b.distance_m))?;
        Some(first_touch(
            body,
            &gripper_to_object,
            side,
            opening_m,
            model,
            start,
        ))
    };
    let (Some(t1), Some(t2)) = (touch(&scan1, 1.0), touch(&scan2, -1.0)) else {
        return Err(GraspFailure::NoObjectBetweenFingers);
    };
    let (d1, d2) = (t1.distance_m, t2.distance_m);
    let width_m = (opening_m - d1 - d2).max(0.0);
    // Finger 1 touches at y = o/2 − d1 and ends at +w/2: the object moves by (d1 − d2)/2.
    let pushed_m = 0.5 * (d1 - d2);
    let push = Translation3::new(0.0, pushed_m, 0.0);

    let limit_deg = params.friction_cone_deg();
    let contact = |scan: &FingerScan, first: &Hit, finger: u8| {
        // Finger 1 sits at +y and pushes along −y: the surface it can push on faces +y.
        let side = if finger == 1 { 1.0 } else { -1.0 };
        let p = patch(scan, first, params);
        let facing = Vector3::new(0.0, side, 0.0);
        let angle_deg = p.normal.dot(&facing).clamp(-1.0, 1.0).acos().to_degrees();
        if angle_deg > limit_deg {
            return Err(GraspFailure::OutsideFrictionCone {
                object,
                finger,
                angle_deg,
                limit_deg,
                // Pad samples run from the tip (z = 0) back towards the palm (z < 0); `0 −`
                // keeps the tip row at +0.
                pad_offset_m: [p.first.x, 0.0 - p.first.z],
                normal: gripper_pose * p.normal,
            });
        }
        Ok(Contact {
            finger,
            point_m: gripper_pose * (push * p.center),
            normal: gripper_pose * p.normal,
            angle_deg,
            samples: p.samples,
            torsion_radius_m: p.torsion_radius_m,
        })
    };
    let c1 = contact(&scan1, &t1, 1)?;
    let c2 = contact(&scan2, &t2, 2)?;

    let object_pose = gripper_pose * push * gripper_pose.inverse() * body.pose;
    let weight_n = body.mass_kg * params.gravity_m_s2;
    let gravity = Vector3::new(0.0, 0.0, -weight_n);
    // Flat pads push along their normal, the closing axis: the grip axis is that direction,
    // through the midpoint of the two patch centres. (Patches at different heights, as on the
    // slanted face of a wedge, would tilt a line drawn through them; the face contact's
    // pressure shifts instead so that the two normal forces line up.)
    let axis = gripper_pose * Vector3::y();
    // Translation: the component of the weight across the grip axis lies in the pad planes and
    // needs friction; the component along the axis presses into the lower pad.
    let tangential_load_n = weight_n * axis.cross(&Vector3::z()).norm();
    let friction_n = 2.0 * params.mu * model.grip_force_n;
    if tangential_load_n > friction_n {
        return Err(GraspFailure::WouldSlip {
            object,
            weight_n: tangential_load_n,
            friction_n,
        });
    }

    // Rotation about the grip axis (thesis fig. 2.8): the pads are the pivot, gravity at the
    // centre of mass the load, torsional friction of the two patches the only resistance.
    let com = object_pose * body.com;
    let pivot = Point3::from((c1.point_m.coords + c2.point_m.coords) * 0.5);
    let gravity_torque_nm = (com - pivot).cross(&gravity).dot(&axis).abs();
    let friction_torque_nm =
        params.mu * model.grip_force_n * (c1.torsion_radius_m + c2.torsion_radius_m);
    if gravity_torque_nm > friction_torque_nm {
        return Err(GraspFailure::WouldRotateOut {
            object,
            gravity_torque_nm,
            friction_torque_nm,
        });
    }

    Ok((
        Grasp {
            object,
            width_m,
            pushed_m,
            contacts: [c1, c2],
            tangential_load_n,
            friction_n,
            gravity_torque_nm,
            friction_torque_nm,
        },
        object_pose,
    ))
}

fn glam(v: &Vector3<f32>) -> GlamVec {
    GlamVec::new(v.x, v.y, v.z)
}
