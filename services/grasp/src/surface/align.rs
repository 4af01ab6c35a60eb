//! Algorithm 3: the n_max best grasp points of each side turned into full grasps (M^spe,
//! eq. 2.47), the jaw on that side d_tar clear of the surface, the closing axis parallel to the
//! first estimate's.

use nalgebra::Point3;

use crate::grasp_points::GraspPoints;

/// One side of the grasp: which finger of the first estimate a grasp point belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Tip1,
    Tip2,
}

/// Aligns the first estimate to a surface point `s` of `side`.
///
/// Line 3 writes `p₁,ₑ = s + (p₁ᵗⁱᵖ − p_TCP)·(d_tar / ‖p_TCP − p₁ᵗⁱᵖ‖ + 1)`: with the `+ 1`
/// the jaw lands a whole half grasp width (3.5 cm) plus d_tar outside the surface and the
/// TCP right at it, contradicting the text and fig. 2.24 ("shifting p₁ˢᵖᵉ by d_tar in the
/// direction of v_gripper"). Without it, `p₁,ₑ = s + d_tar·û`: the jaw is d_tar clear of the
/// surface; lines 4 and 5 then place the TCP and the other jaw at the full grasp width across.
/// The offset is horizontal (in x, y): the jaws close horizontally, and the first estimate's
/// tips and TCP differ in z by TCP-Tip-Dst, which the TCP keeps. Line 13 writes the second
/// side's result into column 1 as "p₁,ₑ"; here finger 1 always sits on the first estimate's
/// tip-1 side, so the closing axis keeps its direction.
pub fn align_to_surface(
    first: &GraspPoints,
    side: Side,
    s: &Point3<f32>,
    d_tar_m: f32,
) -> Option<GraspPoints> {
    let tip = match side {
        Side::Tip1 => first.tip1,
        Side::Tip2 => first.tip2,
    };
    let out = crate::geometric::horizontal_unit(tip - first.tcp)?;
    let half_width = {
        let d = tip - first.tcp;
        (d.x * d.x + d.y * d.y).sqrt()
    };
    let tcp_above_tips = first.tcp.z - first.tip1.z;
    let near = s + out * d_tar_m;
    let tcp_xy = near - out * half_width;
    let far = near - out * (2.0 * half_width);
    let tcp = Point3::new(tcp_xy.x, tcp_xy.y, near.z + tcp_above_tips);
    Some(match side {
        Side::Tip1 => GraspPoints {
            tip1: near,
            tcp,
            tip2: far,
        },
        Side::Tip2 => GraspPoints {
            tip1: far,
            tcp,
            tip2: near,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_jaw_is_d_tar_outside_the_surface_and_the_width_kept() {
        let first = GraspPoints {
            tip1: Point3::new(0.7, 0.035, 0.55),
            tcp: Point3::new(0.7, 0.0, 0.55),
            tip2: Point3::new(0.7, -0.035, 0.55),
        };
        let s = Point3::new(0.71, 0.02, 0.552);
        let g = align_to_surface(&first, Side::Tip1, &s, 0.01).unwrap();
        assert!((g.tip1 - Point3::new(0.71, 0.03, 0.552)).norm() < 1e-6);
        assert!((g.tcp - Point3::new(0.71, -0.005, 0.552)).norm() < 1e-6);
        assert!((g.opening_m() - 0.07).abs() < 1e-6);
        let g2 =
            align_to_surface(&first, Side::Tip2, &Point3::new(0.7, -0.02, 0.55), 0.01).unwrap();
        assert!((g2.tip2 - Point3::new(0.7, -0.03, 0.55)).norm() < 1e-6);
        assert!(g2.tip1.y > g2.tip2.y, "finger 1 stays on the +y side");
    }
}
