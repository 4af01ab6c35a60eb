//! Where objects stand on the table: footprints, the overlap test, and seeded random placement.

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::spec::RandomPlacement;

/// Footprints closer than this still count as apart, so that objects given exactly side by
/// side (touching bounding boxes) are accepted despite rounding.
const TOUCH_TOLERANCE_M: f64 = 1e-4;

/// Random draws per object before giving up on a free spot.
pub(super) const PLACEMENT_ATTEMPTS: u32 = 1000;

/// An object's bounding rectangle on the table: the object-frame bounding box in `x, y`
/// (centred on the object origin), turned by the yaw and moved to the position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Footprint {
    pub centre: [f64; 2],
    pub half_extent: [f64; 2],
    pub yaw: f64,
}

impl Footprint {
    /// The rectangle's two unit axes in the table plane.
    fn axes(&self) -> [[f64; 2]; 2] {
        let (s, c) = self.yaw.sin_cos();
        [[c, s], [-s, c]]
    }

    /// Half the rectangle's width along the unit direction `d`.
    fn radius_along(&self, d: [f64; 2]) -> f64 {
        self.axes()
            .iter()
            .zip(self.half_extent)
            .map(|(a, h)| h * (a[0] * d[0] + a[1] * d[1]).abs())
            .sum()
    }

    /// Whether two rectangles overlap (by more than [`TOUCH_TOLERANCE_M`]): the separating
    /// axis test, with the four edge directions of the two rectangles as candidate axes.
    pub fn overlaps(&self, other: &Footprint) -> bool {
        let d = [
            other.centre[0] - self.centre[0],
            other.centre[1] - self.centre[1],
        ];
        self.axes().into_iter().chain(other.axes()).all(|axis| {
            let distance = (d[0] * axis[0] + d[1] * axis[1]).abs();
            distance + TOUCH_TOLERANCE_M < self.radius_along(axis) + other.radius_along(axis)
        })
    }
}

/// Draws positions (and yaws, when asked) for one object until its footprint overlaps none
/// of `placed`. The stream is ChaCha8 seeded with the scene `seed`, stream number `index`
/// (the object's position in the file), so each object's draws depend on the seed and on
/// which object it is, not on how many draws the objects before it needed.
///
/// Returns the footprint found (yaw included), or `None` after [`PLACEMENT_ATTEMPTS`].
pub(super) fn place_randomly(
    seed: u64,
    index: usize,
    region: &RandomPlacement,
    half_extent: [f64; 2],
    fixed_yaw: f64,
    placed: &[Footprint],
) -> Option<Footprint> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    let [x0, x1] = region.x_range_m;
    let [y0, y1] = region.y_range_m;
    (0..PLACEMENT_ATTEMPTS).find_map(|_| {
        let candidate = Footprint {
            centre: [rng.random_range(x0..=x1), rng.random_range(y0..=y1)],
            half_extent,
            yaw: if region.yaw {
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
            } else {
                fixed_yaw
            },
        };
        (!placed.iter().any(|p| p.overlaps(&candidate))).then_some(candidate)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x: f64, y: f64, hx: f64, hy: f64, yaw: f64) -> Footprint {
        Footprint {
            centre: [x, y],
            half_extent: [hx, hy],
            yaw,
        }
    }

    #[test]
    fn overlap_of_rectangles() {
        let a = rect(0.0, 0.0, 0.05, 0.05, 0.0);
        assert!(a.overlaps(&rect(0.09, 0.0, 0.05, 0.05, 0.0)));
        assert!(!a.overlaps(&rect(0.11, 0.0, 0.05, 0.05, 0.0)));
        // Touching exactly is not an overlap.
        assert!(!a.overlaps(&rect(0.1, 0.0, 0.05, 0.05, 0.0)));
        // Turned by 45° the square reaches 0.0707 along x.
        let turned = rect(0.115, 0.0, 0.05, 0.05, std::f64::consts::FRAC_PI_4);
        assert!(a.overlaps(&turned));
        // Diagonal neighbours whose axis-aligned boxes would intersect but rectangles don't:
        // a long thin bar at 45° next to a small square off its side.
        let bar = rect(0.0, 0.0, 0.2, 0.01, std::f64::consts::FRAC_PI_4);
        assert!(!bar.overlaps(&rect(0.1, -0.1, 0.02, 0.02, 0.0)));
        assert!(bar.overlaps(&rect(0.1, 0.1, 0.02, 0.02, 0.0)));
    }

    #[test]
    fn random_placement_is_seeded_and_avoids_others() {
        let region = RandomPlacement {
            x_range_m: [0.0, 0.3],
            y_range_m: [-0.1, 0.1],
            yaw: true,
        };
        let blocker = [rect(0.1, 0.0, 0.05, 0.2, 0.0)];
        let a = place_randomly(1, 0, &region, [0.02, 0.02], 0.0, &blocker).unwrap();
        let b = place_randomly(1, 0, &region, [0.02, 0.02], 0.0, &blocker).unwrap();
        let c = place_randomly(2, 0, &region, [0.02, 0.02], 0.0, &blocker).unwrap();
        let d = place_randomly(1, 1, &region, [0.02, 0.02], 0.0, &blocker).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
        assert!(!a.overlaps(&blocker[0]));
        // No room at all: the blocker covers the whole region.
        let wall = [rect(0.15, 0.0, 0.3, 0.3, 0.0)];
        assert_eq!(
            place_randomly(1, 0, &region, [0.02, 0.02], 0.0, &wall),
            None
        );
    }
}
