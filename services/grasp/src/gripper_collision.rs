//! The 3D half of the grasp evaluation (an addition to thesis 2.2.5): the PG70's palm and
//! jaws as parry3d cuboids, swept down from the approach height to the grasp, against every
//! point of the object cloud and against the table.
//!
//! Algorithm 4 only looks at two small rectangles around the tips; it misses the jaw's
//! thickness, the palm, and the table under a low grasp. Here the jaws are opened to the
//! grasp's opening; a point inside the swept palm or jaws is a collision (less than the noise
//! allowance inside a jaw's inner face is edge noise), points between the jaws are the object
//! being grasped.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::math::{Pose, Vector as GlamVec};
use parry3d::query::PointQuery;
use parry3d::shape::{Cuboid, HalfSpace};

use crate::config::{EvaluationConfig, GripperGeometry};

/// Which part of the gripper was hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Finger1,
    Finger2,
    Palm,
}

impl Part {
    pub fn name(self) -> &'static str {
        match self {
            Self::Finger1 => "finger 1",
            Self::Finger2 => "finger 2",
            Self::Palm => "palm",
        }
    }
}

/// Why a grasp pose collides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GripperCollision {
    /// `count` cloud points inside `part` on its way down (the first one given).
    Cloud {
        part: Part,
        count: usize,
        point: Point3<f32>,
    },
    /// The jaw tips would be below the table top plus clearance.
    Table { tip_z_m: f32, table_z_m: f32 },
    /// The opening is wider than the gripper opens.
    TooWide { opening_m: f32, max_opening_m: f32 },
}

/// The gripper's cuboids in the gripper frame for an opening, swept `approach_height_m` up.
pub struct GripperBody {
    parts: [(Part, Vector3<f32>, Cuboid); 3],
}

impl GripperBody {
    /// Jaws with their inner faces `opening_m` apart, each cut back from its inner face by
    /// `noise_allowance_m` (edge noise of the surface it closes on is not a collision), and
    /// every box stretched upward (gripper −z) by `sweep_m`.
    pub fn new(g: &GripperGeometry, opening_m: f32, noise_allowance_m: f32, sweep_m: f32) -> Self {
        let l = g.finger_length_m;
        let half = |x: f32, y: f32, z: f32| Cuboid::new(GlamVec::new(x, y, z));
        let allowance = noise_allowance_m.clamp(0.0, 0.9 * g.finger_thickness_m);
        let thickness = g.finger_thickness_m - allowance;
        let finger = half(0.5 * g.finger_width_m, 0.5 * thickness, 0.5 * (l + sweep_m));
        let finger_z = -0.5 * (l + sweep_m);
        let y = 0.5 * opening_m + allowance + 0.5 * thickness;
        let [px, py, pz] = g.palm_size_m;
        let palm = half(0.5 * px, 0.5 * py, 0.5 * (pz + sweep_m));
        Self {
            parts: [
                (Part::Finger1, Vector3::new(0.0, y, finger_z), finger),
                (Part::Finger2, Vector3::new(0.0, -y, finger_z), finger),
                (
                    Part::Palm,
                    Vector3::new(0.0, 0.0, -l - 0.5 * (pz + sweep_m)),
                    palm,
                ),
            ],
        }
    }

    /// The parts: which, the box centre in the gripper frame, the box.
    pub fn parts(&self) -> impl Iterator<Item = (Part, Vector3<f32>, &Cuboid)> {
        self.parts.iter().map(|(p, c, b)| (*p, *c, b))
    }

    /// The first part (fingers first) with more than `max_inside` of `points` (base frame)
    /// inside, at gripper pose `pose`.
    pub fn check_points(
        &self,
        pose: &Isometry3<f32>,
        points: &[Point3<f32>],
        max_inside: usize,
    ) -> Option<GripperCollision> {
        let inv = pose.inverse();
        let mut counts = [0usize; 3];
        let mut first = [Point3::origin(); 3];
        for p in points {
            let local = inv.transform_point(p);
            for (k, (_, centre, cuboid)) in self.parts.iter().enumerate() {
                let q = local.coords - centre;
                if cuboid.contains_local_point(GlamVec::new(q.x, q.y, q.z)) {
                    if counts[k] == 0 {
                        first[k] = *p;
                    }
                    counts[k] += 1;
                }
            }
        }
        (0..3)
            .find(|&k| counts[k] > max_inside)
            .map(|k| GripperCollision::Cloud {
                part: self.parts[k].0,
                count: counts[k],
                point: first[k],
            })
    }

    /// Whether a jaw at `pose` reaches into the half-space below `table_z_m`.
    pub fn touches_table(&self, pose: &Isometry3<f32>, table_z_m: f32) -> bool {
        let table = HalfSpace::new(GlamVec::Z);
        let table_pose = Pose::from_translation(GlamVec::new(0.0, 0.0, table_z_m));
        self.parts[..2].iter().any(|(_, centre, cuboid)| {
            let part_pose: Pose = (*pose * nalgebra::Translation3::from(*centre)).into();
            // An unsupported shape pair cannot happen here; count it as touching, the safe side.
            parry3d::query::intersection_test(&part_pose, cuboid, &table_pose, &table)
                .map_or(true, |i| i.intersecting)
        })
    }
}

/// The whole 3D check of one grasp: opening within the stroke, jaws above the table, no cloud
/// point in the swept gripper.
pub fn check_gripper(
    gripper: &GripperGeometry,
    eval: &EvaluationConfig,
    pose: &Isometry3<f32>,
    opening_m: f32,
    points: &[Point3<f32>],
    table_z_m: f32,
) -> Result<(), GripperCollision> {
    if opening_m > gripper.max_opening_m + 1e-6 {
        return Err(GripperCollision::TooWide {
            opening_m,
            max_opening_m: gripper.max_opening_m,
        });
    }
    let tip_z = pose.translation.z;
    if tip_z < table_z_m + eval.table_clearance_m {
        return Err(GripperCollision::Table {
            tip_z_m: tip_z,
            table_z_m,
        });
    }
    let body = GripperBody::new(
        gripper,
        opening_m,
        eval.noise_allowance_m,
        eval.approach_height_m,
    );
    // The table test on the unswept, ungrown jaws: the sweep only goes up.
    let bare = GripperBody::new(gripper, opening_m, 0.0, 0.0);
    if bare.touches_table(pose, table_z_m + eval.table_clearance_m) {
        return Err(GripperCollision::Table {
            tip_z_m: tip_z,
            table_z_m,
        });
    }
    match body.check_points(pose, points, eval.max_points_inside) {
        Some(c) => Err(c),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp_points::GraspPoints;

    fn top_down(centre: Point3<f32>) -> Isometry3<f32> {
        GraspPoints {
            tip1: centre + Vector3::new(0.0, 0.03, 0.0),
            tcp: centre,
            tip2: centre - Vector3::new(0.0, 0.03, 0.0),
        }
        .gripper_pose()
        .unwrap()
    }

    /// A 4 cm cube's surface points (every 2 mm) resting on a table at z = 0.5.
    fn cube(centre_xy: (f32, f32), side: f32) -> Vec<Point3<f32>> {
        let n = (side / 0.002) as i32;
        let mut pts = Vec::new();
        for i in 0..=n {
            for j in 0..=n {
                let (u, v) = (i as f32 * 0.002 - side / 2.0, j as f32 * 0.002 - side / 2.0);
                pts.push(Point3::new(centre_xy.0 + u, centre_xy.1 + v, 0.5 + side));
                pts.push(Point3::new(
                    centre_xy.0 + u,
                    centre_xy.1 - side / 2.0,
                    0.5 + side / 2.0 + v,
                ));
            }
        }
        pts
    }

    #[test]
    fn a_cube_between_the_jaws_is_free_a_wide_block_is_hit() {
        let g = GripperGeometry::default();
        let e = EvaluationConfig::default();
        let pts = cube((0.7, 0.0), 0.04);
        let pose = top_down(Point3::new(0.7, 0.0, 0.52));
        assert_eq!(check_gripper(&g, &e, &pose, 0.06, &pts, 0.5), Ok(()));
        // 7 cm block with 6 cm opening: the jaws land on it.
        let wide = cube((0.7, 0.0), 0.07);
        match check_gripper(&g, &e, &pose, 0.06, &wide, 0.5) {
            Err(GripperCollision::Cloud { part, .. }) => assert_ne!(part, Part::Palm),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn jaws_below_the_table_and_too_wide_openings_are_refused() {
        let g = GripperGeometry::default();
        let e = EvaluationConfig::default();
        let pose = top_down(Point3::new(0.7, 0.0, 0.502));
        assert!(matches!(
            check_gripper(&g, &e, &pose, 0.05, &[], 0.5),
            Err(GripperCollision::Table { .. })
        ));
        let pose = top_down(Point3::new(0.7, 0.0, 0.6));
        assert!(matches!(
            check_gripper(&g, &e, &pose, 0.08, &[], 0.5),
            Err(GripperCollision::TooWide { .. })
        ));
        // The table test on its own, on a tilted pose whose jaw corner dips below.
        let body = GripperBody::new(&g, 0.05, 0.0, 0.0);
        let tilted = Isometry3::from_parts(
            nalgebra::Translation3::new(0.7, 0.0, 0.503),
            nalgebra::UnitQuaternion::from_euler_angles(std::f32::consts::PI, 0.6, 0.0),
        );
        assert!(body.touches_table(&tilted, 0.5));
        assert!(!body.touches_table(&top_down(Point3::new(0.7, 0.0, 0.503)), 0.5));
    }
}
