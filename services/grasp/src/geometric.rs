//! Thesis 2.2.1, geometrical grasp pose estimation: the first, coarse grasp from the outline
//! of the object's top (eq. 2.4–2.14, algorithm 1).
//!
//! The grasping vector is base −z: the gripper comes from above, so everything here works in
//! x, y except the depth of the finger tips.

use nalgebra::{Point3, Vector2, Vector3};

use crate::grasp_points::GraspPoints;

/// Points of the object cloud whose depth below the top is within the jaws' reach (eq. 2.4):
/// `pc₁ᶜᵘᵗ = {p ∈ pc_init | z_max − p.z < z_g_max}`.
pub fn cut_to_grasp_depth(
    points: &[Point3<f32>],
    z_max: f32,
    max_grasp_depth_m: f32,
) -> Vec<Point3<f32>> {
    points
        .iter()
        .filter(|p| z_max - p.z < max_grasp_depth_m)
        .copied()
        .collect()
}

/// The lowest and highest z of a cloud; `None` when it is empty.
pub fn z_range(points: &[Point3<f32>]) -> Option<(f32, f32)> {
    points.iter().fold(None, |acc, p| match acc {
        None => Some((p.z, p.z)),
        Some((lo, hi)) => Some((lo.min(p.z), hi.max(p.z))),
    })
}

fn xy_dist(a: &Point3<f32>, b: &Point3<f32>) -> f32 {
    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt()
}

/// The point of `points` that maximises `score`; `points` must not be empty.
fn argmax(points: &[Point3<f32>], score: impl Fn(&Point3<f32>) -> f32) -> Point3<f32> {
    let mut best = points[0];
    let mut best_score = f32::NEG_INFINITY;
    for p in points {
        let s = score(p);
        if s > best_score {
            best_score = s;
            best = *p;
        }
    }
    best
}

/// Algorithm 1: four points of pc₁ᶜᵘᵗ spread as far apart as possible in x, y.
///
/// p₁ is the farthest from a random point, p₂ the farthest from p₁, p₃ maximises the summed
/// distance to p₁ and p₂, p₄ the summed distance to p₁, p₂, p₃. The "random point" is drawn
/// from `seed` so that a cloud always gives the same corners (the thesis does not say how it
/// is drawn). `points` must not be empty.
pub fn corner_points(points: &[Point3<f32>], seed: u64) -> [Point3<f32>; 4] {
    let random = points[(splitmix64(seed) % points.len() as u64) as usize];
    let c1 = argmax(points, |p| xy_dist(&random, p));
    let c2 = argmax(points, |p| xy_dist(&c1, p));
    let c3 = argmax(points, |p| xy_dist(&c1, p) + xy_dist(&c2, p));
    let c4 = argmax(points, |p| {
        xy_dist(&c1, p) + xy_dist(&c2, p) + xy_dist(&c3, p)
    });
    [c1, c2, c3, c4]
}

/// SplitMix64: a seed to a well-mixed index without pulling in a random number crate.
fn splitmix64(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Eq. 2.5–2.7, 2.9: the corners paired with their nearest neighbour give the support points
/// p₁₂ˢᵘᵖ, p₃₄ˢᵘᵖ (midpoints of the pairs), v₅ˢᵘᵖ joins them, the TCP is its midpoint (x, y),
/// and v_gripper is v₅ˢᵘᵖ turned by +90° (eq. 2.9: `v_gripper(x, y) = v₅(−y, x)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportAxis {
    pub support_12: Vector2<f32>,
    pub support_34: Vector2<f32>,
    /// v₅ˢᵘᵖ, from p₁₂ˢᵘᵖ to p₃₄ˢᵘᵖ.
    pub v5: Vector2<f32>,
    /// p_TCP(x, y), eq. 2.7.
    pub tcp_xy: Vector2<f32>,
    /// v_gripper, eq. 2.9 (length ‖v₅‖).
    pub v_gripper: Vector2<f32>,
}

/// Eq. 2.5–2.9 from the four corners; `None` when the outline is a point (‖v₅‖ ≈ 0, no
/// direction to close along).
pub fn support_axis(corners: &[Point3<f32>; 4]) -> Option<SupportAxis> {
    let xy = |p: &Point3<f32>| Vector2::new(p.x, p.y);
    // Pair corner 1 with its nearest neighbour among 2, 3, 4; the other two form the 2nd pair.
    let nearest = (1..4)
        .min_by(|&a, &b| {
            xy_dist(&corners[0], &corners[a]).total_cmp(&xy_dist(&corners[0], &corners[b]))
        })
        .unwrap_or(1);
    let others: Vec<usize> = (1..4).filter(|&i| i != nearest).collect();
    let (a1, a2) = (xy(&corners[0]), xy(&corners[nearest]));
    let (b1, b2) = (xy(&corners[others[0]]), xy(&corners[others[1]]));
    // Eq. 2.5, 2.6: p₁₂ˢᵘᵖ = p₁ + 0.5·v₁₂ˢᵘᵖ, v₁₂ˢᵘᵖ = p₂ − p₁ (the midpoint).
    let support_12 = a1 + 0.5 * (a2 - a1);
    let support_34 = b1 + 0.5 * (b2 - b1);
    let v5 = support_34 - support_12;
    if v5.norm() < 1e-6 {
        return None;
    }
    // Eq. 2.7.
    let tcp_xy = support_12 + 0.5 * v5;
    // Eq. 2.9.
    let v_gripper = Vector2::new(-v5.y, v5.x);
    Some(SupportAxis {
        support_12,
        support_34,
        v5,
        tcp_xy,
        v_gripper,
    })
}

/// Eq. 2.8, 2.10–2.13: the first estimate's TCP and finger tips.
///
/// Eq. 2.8 and 2.13 read `(1 − Φ_g)·z_max − Φ_g·z_min`: with the minus the tips would sink
/// below the table for any z_min > 0 (the base frame's table is at z ≈ 0.5 m). The sound
/// reading, used here, is the point a fraction Φ_g down the depth extent of pc₁ᶜᵘᵗ:
/// `(1 − Φ_g)·z_max + Φ_g·z_min`. Eq. 2.8 then adds TCP-Tip-Dst to the TCP only (eq. 2.13
/// gives the tips without it); the two equations agree under this reading.
pub fn finger_tips(
    axis: &SupportAxis,
    z_min_cut: f32,
    z_max: f32,
    grasp_width_m: f32,
    grasp_depth_fraction: f32,
    tcp_tip_distance_m: f32,
) -> GraspPoints {
    let tip_z = (1.0 - grasp_depth_fraction) * z_max + grasp_depth_fraction * z_min_cut;
    // Eq. 2.10: r_gripper = 0.5·GraspWidth / ‖v_gripper‖, so the tips are GraspWidth apart
    // (eq. 2.14).
    let r_gripper = 0.5 * grasp_width_m / axis.v_gripper.norm();
    let offset = r_gripper * axis.v_gripper;
    let tcp = Point3::new(axis.tcp_xy.x, axis.tcp_xy.y, tip_z + tcp_tip_distance_m);
    GraspPoints {
        tip1: Point3::new(tcp.x + offset.x, tcp.y + offset.y, tip_z),
        tcp,
        tip2: Point3::new(tcp.x - offset.x, tcp.y - offset.y, tip_z),
    }
}

/// The whole of 2.2.1 on pc₁ᶜᵘᵗ: corners, support axis, tips.
pub fn geometric_estimate(
    cut: &[Point3<f32>],
    z_max: f32,
    params: &crate::config::ThesisParams,
) -> Option<(GraspPoints, SupportAxis)> {
    let (z_min_cut, _) = z_range(cut)?;
    let corners = corner_points(cut, params.corner_seed);
    let axis = support_axis(&corners)?;
    let tips = finger_tips(
        &axis,
        z_min_cut,
        z_max,
        params.grasp_width_m,
        params.grasp_depth_fraction,
        params.tcp_tip_distance_m,
    );
    Some((tips, axis))
}

/// Unit vector along base x, y from `v` (z dropped); `None` for a vertical or zero vector.
pub fn horizontal_unit(v: Vector3<f32>) -> Option<Vector3<f32>> {
    let h = Vector3::new(v.x, v.y, 0.0);
    let n = h.norm();
    (n > 1e-9).then(|| h / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The top of a 10 cm × 4 cm box, long side along x, sampled every 2 mm, at z = 0.6.
    fn box_top() -> Vec<Point3<f32>> {
        let mut pts = Vec::new();
        for i in 0..=50 {
            for j in 0..=20 {
                pts.push(Point3::new(
                    0.7 + i as f32 * 0.002 - 0.05,
                    j as f32 * 0.002 - 0.02,
                    0.6,
                ));
            }
        }
        pts
    }

    #[test]
    fn corners_of_a_rectangle_are_its_corners() {
        let pts = box_top();
        for seed in 0..5 {
            let c = corner_points(&pts, seed);
            for p in &c {
                assert!(
                    (p.x - 0.65).abs() < 1e-4 || (p.x - 0.75).abs() < 1e-4,
                    "{p}"
                );
                assert!((p.y.abs() - 0.02).abs() < 1e-4, "{p}");
            }
            // Four different corners.
            for a in 0..4 {
                for b in a + 1..4 {
                    assert!(xy_dist(&c[a], &c[b]) > 0.03, "{seed}: {c:?}");
                }
            }
        }
    }

    #[test]
    fn a_box_is_closed_across_its_narrow_side_at_its_centre() {
        let pts = box_top();
        let c = corner_points(&pts, 3);
        let axis = support_axis(&c).unwrap();
        assert!((axis.tcp_xy - Vector2::new(0.7, 0.0)).norm() < 1e-4);
        // v5 along the long side (x), v_gripper across it (y).
        assert!(axis.v5.y.abs() < 1e-4 && (axis.v5.x.abs() - 0.1).abs() < 1e-3);
        let g = finger_tips(&axis, 0.57, 0.6, 0.07, 0.75, 0.0);
        assert!(((g.tip1 - g.tip2).norm() - 0.07).abs() < 1e-5, "eq. 2.14");
        assert!((g.tip1.x - 0.7).abs() < 1e-4 && (g.tip1.y.abs() - 0.035).abs() < 1e-4);
        assert!((g.tip1.z - 0.5775).abs() < 1e-5, "(1-0.75)*0.6 + 0.75*0.57");
        assert_eq!(g.tcp.z, g.tip1.z);
    }

    #[test]
    fn depth_cut_keeps_the_reachable_top() {
        let pts: Vec<_> = (0..100)
            .map(|i| Point3::new(0.0, 0.0, 0.5 + i as f32 * 0.001))
            .collect();
        let cut = cut_to_grasp_depth(&pts, 0.599, 0.0305);
        assert_eq!(cut.len(), 31);
        assert!(cut.iter().all(|p| p.z > 0.5685));
    }

    #[test]
    fn a_single_spot_has_no_axis() {
        let pts = vec![Point3::new(0.5, 0.1, 0.6); 10];
        assert!(support_axis(&corner_points(&pts, 0)).is_none());
    }
}
