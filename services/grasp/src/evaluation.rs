//! Thesis 2.2.5, grasp pose evaluation: the collision areas around the finger tips
//! (eq. 2.48–2.51) checked against pc₁ᶜᵘᵗ row by row of M^spe (algorithm 4).

use nalgebra::{Point3, Vector2};

use crate::grasp_points::GraspPoints;

/// The collision area of one finger tip (eq. 2.48): a rectangle in x, y centred on the tip,
/// `2·d1` along the closing axis and `2·d2` across it (d1 = 0.5‖v₁ᶜᵒˡ‖, d2 = 0.5‖v₂ᶜᵒˡ‖).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionArea {
    pub centre: Vector2<f32>,
    /// Unit closing axis (v_e^gripper / ‖v_e^gripper‖).
    pub along: Vector2<f32>,
    pub half_along: f32,
    pub half_across: f32,
}

impl CollisionArea {
    pub fn new(tip: &Point3<f32>, closing: Vector2<f32>, d1_col_m: f32, d2_col_m: f32) -> Self {
        Self {
            centre: Vector2::new(tip.x, tip.y),
            along: closing.normalize(),
            half_along: d1_col_m,
            half_across: d2_col_m,
        }
    }

    /// Eq. 2.48: the corners a, b, c, d, in order around the rectangle.
    pub fn corners(&self) -> [Vector2<f32>; 4] {
        let a = self.along * self.half_along;
        let c = Vector2::new(-self.along.y, self.along.x) * self.half_across;
        [
            self.centre + a + c,
            self.centre - a + c,
            self.centre - a - c,
            self.centre + a - c,
        ]
    }

    /// Whether `p` (x, y) lies in the rectangle.
    ///
    /// Eq. 2.49–2.51 decide this by comparing four Heron triangle areas with the rectangle's
    /// for equality: in floating point the sum is never exactly equal, and Heron's formula
    /// loses all digits for the thin triangles of a point near an edge. The same set is the
    /// point's coordinates along and across the closing axis within the half lengths, which is
    /// exact up to one rounding.
    pub fn contains(&self, p: &Point3<f32>) -> bool {
        let d = Vector2::new(p.x, p.y) - self.centre;
        let along = d.dot(&self.along);
        let across = d.perp(&self.along);
        along.abs() <= self.half_along && across.abs() <= self.half_across
    }
}

/// Eq. 2.49–2.51 as written (for comparison with [`CollisionArea::contains`] in tests): the sum
/// of the triangle areas between `p` and each side, and the rectangle's area (2.50).
pub fn heron_area_test(corners: &[Vector2<f32>; 4], p: Vector2<f32>) -> (f32, f32) {
    let tri = |a: Vector2<f32>, b: Vector2<f32>, c: Vector2<f32>| {
        let (ab, ac, bc) = ((b - a).norm(), (c - a).norm(), (c - b).norm());
        let s = 0.5 * (ab + ac + bc);
        (s * (s - ab) * (s - ac) * (s - bc)).max(0.0).sqrt()
    };
    let [a, b, c, d] = *corners;
    let sum = tri(a, b, p) + tri(b, c, p) + tri(c, d, p) + tri(d, a, p);
    (sum, (b - a).norm() * (d - a).norm())
}

/// Why algorithm 4 refused a row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaCollision {
    /// 1 or 2.
    pub finger: u8,
    /// The first point of pc₁ᶜᵘᵗ found in that finger's area, more than Δ_col above its tip.
    pub point: Point3<f32>,
}

/// Algorithm 4 for one row of M^spe: a point of pc₁ᶜᵘᵗ inside a finger's collision area and
/// higher than that finger's tip plus Δ_col (line 13: `tip.z < p.z − Δ_col`) is in the way of
/// the finger coming down.
///
/// Where the area lies: eq. 2.48 centres it on the tip point. Here a tip is the jaw's inner
/// face, the side that touches the object (see [`GraspPoints`]), so the area is the jaw's
/// footprint outside it: `2·d1` long along the closing axis, starting `noise_allowance_m`
/// outside the tip (an edge seen by the Kinect is spread over millimetres; a jaw placed 3 mm
/// clear of a box would otherwise always collide with its own box's noise).
pub fn check_collision_areas(
    grasp: &GraspPoints,
    cut1: &[Point3<f32>],
    d1_col_m: f32,
    d2_col_m: f32,
    delta_col_m: f32,
    noise_allowance_m: f32,
) -> Result<(), AreaCollision> {
    let Some(axis) = grasp.closing_axis() else {
        return Err(AreaCollision {
            finger: 1,
            point: grasp.tip1,
        });
    };
    let closing = Vector2::new(axis.x, axis.y);
    for (finger, tip, out) in [(1u8, &grasp.tip1, 1.0f32), (2, &grasp.tip2, -1.0)] {
        let shift = closing * (out * (noise_allowance_m + d1_col_m));
        let centre = Point3::new(tip.x + shift.x, tip.y + shift.y, tip.z);
        let area = CollisionArea::new(&centre, closing, d1_col_m, d2_col_m);
        if let Some(p) = cut1
            .iter()
            .find(|p| tip.z < p.z - delta_col_m && area.contains(p))
        {
            return Err(AreaCollision { finger, point: *p });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grasp() -> GraspPoints {
        GraspPoints {
            tip1: Point3::new(0.7, 0.035, 0.55),
            tcp: Point3::new(0.7, 0.0, 0.55),
            tip2: Point3::new(0.7, -0.035, 0.55),
        }
    }

    #[test]
    fn the_area_matches_the_heron_test_away_from_the_edges() {
        let area = CollisionArea::new(
            &Point3::new(0.7, 0.035, 0.0),
            Vector2::new(0.0, 1.0),
            0.0025,
            0.015,
        );
        let corners = area.corners();
        for (x, y, inside) in [
            (0.7, 0.035, true),
            (0.71, 0.036, true),
            (0.72, 0.035, false),
            (0.7, 0.04, false),
        ] {
            assert_eq!(area.contains(&Point3::new(x, y, 0.0)), inside, "{x} {y}");
            let (sum, rect) = heron_area_test(&corners, Vector2::new(x, y));
            assert_eq!(
                (sum - rect).abs() < 1e-4 * rect.max(1e-9) * 10.0,
                inside,
                "{x} {y}: {sum} {rect}"
            );
        }
        // Heron's equality fails for a point right inside an edge at these magnitudes; the
        // coordinate test does not.
        assert!(area.contains(&Point3::new(0.7149, 0.035, 0.0)));
    }

    #[test]
    fn a_point_above_a_tip_in_its_area_collides_below_it_does_not() {
        let g = grasp();
        // Finger 2's jaw lies outside its tip (y < -0.035): from -0.037 to -0.042.
        let high = [Point3::new(0.705, -0.039, 0.56)];
        let e = check_collision_areas(&g, &high, 0.0025, 0.015, 0.005, 0.002).unwrap_err();
        assert_eq!(e.finger, 2);
        let low = [Point3::new(0.705, -0.039, 0.553)];
        assert!(check_collision_areas(&g, &low, 0.0025, 0.015, 0.005, 0.002).is_ok());
        // Edge noise just inside the allowance, and the object between the jaws: no collision.
        let noise = [
            Point3::new(0.705, -0.0365, 0.6),
            Point3::new(0.705, 0.0, 0.6),
        ];
        assert!(check_collision_areas(&g, &noise, 0.0025, 0.015, 0.005, 0.002).is_ok());
    }
}
