//! Letting go: an object put down stays, one released in the air falls and settles.
//!
//! No dynamics: the outcome is decided from the pose at release, in one step, as described
//! in the [module docs](super).

use std::f32::consts::FRAC_PI_2;

use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};

use super::model::TableSurface;

/// A released object whose lowest point is at most this far (m) above its support is put
/// down, not dropped.
pub const PLACE_TOLERANCE_M: f32 = 0.002;
/// Vertices up to this far (m) above the lowest one touch the support (for the stability
/// test of a put-down object): a slightly tilted box still stands on its face.
pub const SUPPORT_BAND_M: f32 = 0.002;
/// An object landing with its up axis within this angle (deg) of base +z stands upright,
/// within this angle of −z on its head, otherwise it lies on its side.
pub const UPRIGHT_LIMIT_DEG: f32 = 45.0;

/// How a fallen or toppled object came to rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Posture {
    /// Object +z along base +z (roll and pitch zeroed, heading kept).
    Upright,
    /// On its side: object +z horizontal, rolled about it to the nearest quarter turn, which
    /// puts a box on a face and leaves a cylinder as it lands.
    Tipped,
    /// Object +z along base −z.
    UpsideDown,
}

/// What opening the gripper did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Release {
    /// Nothing was held; only the opening changed.
    NothingHeld,
    /// Put down on the table: it stays as it was held, moved down by at most
    /// [`PLACE_TOLERANCE_M`] (or up, out of the table, if it was pressed in) to rest on it.
    Placed { object: usize },
    /// Put down on the table, but its centre of mass was not over the vertices it stood on
    /// (an edge, a corner): it toppled and settled.
    Toppled { object: usize, posture: Posture },
    /// Released above the table: fell `drop_m` (m, lowest point) onto it and settled.
    Fell {
        object: usize,
        drop_m: f32,
        posture: Posture,
    },
    /// Released with its centre of mass outside the table: fell `drop_m` (m) to the floor
    /// (`TableSurface::floor_z_m`) and lies there, settled like any fallen object. It stays
    /// in the world and could be grasped again.
    FellOffTable {
        object: usize,
        drop_m: f32,
        posture: Posture,
    },
}

impl Release {
    /// The released object, if any.
    pub fn object(&self) -> Option<usize> {
        match *self {
            Release::NothingHeld => None,
            Release::Placed { object }
            | Release::Toppled { object, .. }
            | Release::Fell { object, .. }
            | Release::FellOffTable { object, .. } => Some(object),
        }
    }

    /// How it settled, if it fell or toppled.
    pub fn posture(&self) -> Option<Posture> {
        match *self {
            Release::NothingHeld | Release::Placed { .. } => None,
            Release::Toppled { posture, .. }
            | Release::Fell { posture, .. }
            | Release::FellOffTable { posture, .. } => Some(posture),
        }
    }
}

/// Where the object at `pose` comes to rest when let go, and how.
pub(super) fn release(
    object: usize,
    vertices: &[[f32; 3]],
    com: &Point3<f32>,
    pose: &Isometry3<f32>,
    table: &TableSurface,
) -> (Isometry3<f32>, Release) {
    let com_base = pose * com;
    // The support under the centre of mass decides: an object hanging over the table edge
    // with its centre of mass beyond it goes to the floor.
    let on_table = table.covers(com_base.x, com_base.y);
    let support_z = if on_table {
        table.top_z_m
    } else {
        table.floor_z_m
    };
    let gap = lowest_z(vertices, pose) - support_z;

    if on_table && gap <= PLACE_TOLERANCE_M {
        let mut rest = *pose;
        rest.translation.vector.z -= gap;
        if stands(vertices, com, &rest) {
            return (rest, Release::Placed { object });
        }
        let (settled, posture) = settle(vertices, com, &rest, support_z);
        return (settled, Release::Toppled { object, posture });
    }
    let drop_m = gap.max(0.0);
    let (settled, posture) = settle(vertices, com, pose, support_z);
    let outcome = if on_table {
        Release::Fell {
            object,
            drop_m,
            posture,
        }
    } else {
        Release::FellOffTable {
            object,
            drop_m,
            posture,
        }
    };
    (settled, outcome)
}

/// Lowest base z of the mesh at `pose` (m). `vertices` is not empty (checked by the world).
pub(super) fn lowest_z(vertices: &[[f32; 3]], pose: &Isometry3<f32>) -> f32 {
    vertices
        .iter()
        .map(|v| (pose * Point3::from(*v)).z)
        .fold(f32::INFINITY, f32::min)
}

/// Whether the object resting at `pose` stands: its centre of mass lies over the convex hull
/// of the vertices within [`SUPPORT_BAND_M`] of the lowest one (its support polygon).
fn stands(vertices: &[[f32; 3]], com: &Point3<f32>, pose: &Isometry3<f32>) -> bool {
    let bottom = lowest_z(vertices, pose);
    let support: Vec<[f32; 2]> = vertices
        .iter()
        .map(|v| pose * Point3::from(*v))
        .filter(|p| p.z <= bottom + SUPPORT_BAND_M)
        .map(|p| [p.x, p.y])
        .collect();
    let hull = convex_hull(support);
    // A point or an edge is no base to stand on.
    if hull.len() < 3 {
        return false;
    }
    let c = pose * com;
    (0..hull.len()).all(|i| {
        let a = hull[i];
        let b = hull[(i + 1) % hull.len()];
        cross(a, b, [c.x, c.y]) >= 0.0
    })
}

/// Turns the object into its resting orientation about its centre of mass (which keeps its
/// x and y: it drops straight down), then lowers it onto the support at `support_z`.
fn settle(
    vertices: &[[f32; 3]],
    com: &Point3<f32>,
    pose: &Isometry3<f32>,
    support_z: f32,
) -> (Isometry3<f32>, Posture) {
    let up = pose.rotation * Vector3::z();
    let tilt_deg = up.z.clamp(-1.0, 1.0).acos().to_degrees();
    let (turn, posture) = if tilt_deg <= UPRIGHT_LIMIT_DEG {
        (between(&up, &Vector3::z()), Posture::Upright)
    } else if tilt_deg >= 180.0 - UPRIGHT_LIMIT_DEG {
        (between(&up, &-Vector3::z()), Posture::UpsideDown)
    } else {
        // Lay the up axis down along its own heading; it is ≥ 45° from vertical, so its
        // horizontal part is well defined.
        let heading = Vector3::new(up.x, up.y, 0.0).normalize();
        let lay = between(&up, &heading);
        (
            roll_to_face(&heading, &(lay * pose.rotation)) * lay,
            Posture::Tipped,
        )
    };
    let rotation = turn * pose.rotation;
    let com_base = pose * com;
    let mut rest =
        Isometry3::from_parts((com_base.coords - rotation * com.coords).into(), rotation);
    rest.translation.vector.z -= lowest_z(vertices, &rest) - support_z;
    (rest, posture)
}

/// The rotation about the horizontal `axis` (the object's up axis, lying down) that turns the
/// object's x axis to the nearest of vertical or horizontal.
fn roll_to_face(axis: &Vector3<f32>, rotation: &UnitQuaternion<f32>) -> UnitQuaternion<f32> {
    let x = rotation * Vector3::x();
    let e1 = Vector3::z();
    let e2 = axis.cross(&e1);
    let angle = x.dot(&e2).atan2(x.dot(&e1));
    let snapped = (angle / FRAC_PI_2).round() * FRAC_PI_2;
    // A rotation by δ about `axis` carries e1 to cos δ·e1 + sin δ·e2: it adds δ to `angle`.
    UnitQuaternion::from_axis_angle(&Unit::new_unchecked(*axis), snapped - angle)
}

/// Shortest rotation from `a` to `b`; the callers never pass opposite vectors, for which it
/// is undefined (then no rotation).
fn between(a: &Vector3<f32>, b: &Vector3<f32>) -> UnitQuaternion<f32> {
    UnitQuaternion::rotation_between(a, b).unwrap_or_else(UnitQuaternion::identity)
}

/// Counter-clockwise convex hull (Andrew's monotone chain), collinear points dropped.
fn convex_hull(mut points: Vec<[f32; 2]>) -> Vec<[f32; 2]> {
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let mut hull: Vec<[f32; 2]> = Vec::with_capacity(2 * points.len());
    for pass in [
        &points[..],
        &points.iter().rev().copied().collect::<Vec<_>>()[..],
    ] {
        let start = hull.len();
        for &p in pass {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        // The last point of each chain is the first of the other.
        hull.pop();
    }
    hull
}

/// z of `(b − a) × (p − a)`: > 0 when `p` is left of `a → b`.
fn cross(a: [f32; 2], b: [f32; 2], p: [f32; 2]) -> f32 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}
