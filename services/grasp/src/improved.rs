//! An antipodal search over the object's top-down footprint: the candidate generator of
//! `method = "improved"`, replacing thesis 2.2.2–2.2.4 (the evaluation of 2.2.5 is shared).
//!
//! Where the thesis is weak: the surface path only looks at points of the band pc₂ᶜᵘᵗ near
//! the two tips of one closing direction, fixed by the corner points of algorithm 1. The
//! object's sides parallel to the view ray are never seen, so the support points usually lie
//! on the one visible face, algorithm 3 aligns one jaw to that face and puts the other a
//! full grasp width across, and the closing direction cannot turn to where the object is
//! narrow or its faces are parallel. The thesis' own assumption of 2.2.3, that the sides
//! continue the outline of the top straight down ("inverted watershed"), applies to every
//! view, so this generator uses it everywhere:
//!
//! 1. The jaws reach `depth_fraction` of their length below the top (above the table).
//! 2. Every point above that height, seen from above, is the footprint the jaws must clear.
//! 3. For closing directions every `180°/directions` and grasp lines across the object every
//!    `line_step_m`, the footprint's extent within the jaw's width along the line gives the
//!    contact width; the slope of the outline at each end is the angle between the surface
//!    normal and the closing axis, which must stay inside `max_contact_angle_deg` (a margin
//!    in the friction cone).
//! 4. Candidates are ranked by the distance of the grasp centre from the footprint's
//!    centroid (the thesis' lever argument, fig. 2.8) plus the contact angles.

use std::f32::consts::PI;

use nalgebra::{Point3, Vector2};

use crate::config::{GripperGeometry, ImprovedParams};
use crate::grasp_points::GraspPoints;

/// A candidate of the footprint search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootprintGrasp {
    pub grasp: GraspPoints,
    /// Extent of the object between the contacts (m).
    pub width_m: f32,
    /// Angles between the outline normals and the closing axis at the two contacts (rad).
    pub contact_angles_rad: [f32; 2],
    /// Distance of the grasp centre from the footprint centroid in x, y (m).
    pub centre_offset_m: f32,
    /// Ranking score, lower is better (m).
    pub rank: f32,
}

/// The ranked candidates and what the search saw.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FootprintSearch {
    pub candidates: Vec<FootprintGrasp>,
    /// Height of the jaw tips (m).
    pub tip_z_m: f32,
}

/// Fewest footprint points within a jaw's width for a line to count as crossing the object.
const MIN_STRIP_POINTS: usize = 4;
/// Slices a jaw's width is divided into to measure the outline's slope.
const SLOPE_SLICES: usize = 4;

/// Runs the search over `points` (the object, base frame, finite) standing on `table_z_m`.
pub fn footprint_search(
    points: &[Point3<f32>],
    z_max: f32,
    table_z_m: f32,
    table_clearance_m: f32,
    gripper: &GripperGeometry,
    params: &ImprovedParams,
) -> FootprintSearch {
    let depth = params.depth_fraction * gripper.finger_length_m;
    let tip_z = (z_max - depth).max(table_z_m + table_clearance_m + 0.001);
    let footprint: Vec<Vector2<f32>> = points
        .iter()
        .filter(|p| p.z >= tip_z)
        .map(|p| Vector2::new(p.x, p.y))
        .collect();
    let mut search = FootprintSearch {
        candidates: Vec::new(),
        tip_z_m: tip_z,
    };
    if footprint.len() < MIN_STRIP_POINTS {
        return search;
    }
    let centroid = cell_centroid(&footprint, params.footprint_cell_m);
    let max_angle = params.max_contact_angle_deg.to_radians();
    let half_jaw = 0.5 * gripper.finger_width_m;
    let slice = gripper.finger_width_m / SLOPE_SLICES as f32;
    let mut proj: Vec<(f32, f32)> = Vec::with_capacity(footprint.len());
    for d in 0..params.directions {
        let theta = PI * d as f32 / params.directions as f32;
        let u = Vector2::new(theta.cos(), theta.sin());
        let w = Vector2::new(-u.y, u.x);
        proj.clear();
        proj.extend(footprint.iter().map(|p| (p.dot(&w), p.dot(&u))));
        proj.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (b_lo, b_hi) = (proj[0].0, proj[proj.len() - 1].0);
        let lines = ((b_hi - b_lo) / params.line_step_m).floor() as i32;
        for k in 0..=lines {
            let b0 = b_lo
                + k as f32 * params.line_step_m
                + 0.5 * ((b_hi - b_lo) - lines as f32 * params.line_step_m);
            let start = proj.partition_point(|q| q.0 < b0 - half_jaw);
            let end = proj.partition_point(|q| q.0 <= b0 + half_jaw);
            if end - start < MIN_STRIP_POINTS {
                continue;
            }
            let strip = &proj[start..end];
            let (a_min, a_max) = strip
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), q| {
                    (lo.min(q.1), hi.max(q.1))
                });
            let width = a_max - a_min;
            let opening = (width + 2.0 * params.clearance_m).min(gripper.max_opening_m);
            if width >= opening {
                continue;
            }
            let angles = [
                outline_angle(strip, b0 - half_jaw, slice, true),
                outline_angle(strip, b0 - half_jaw, slice, false),
            ];
            if angles.iter().any(|a| *a > max_angle) {
                continue;
            }
            let mid_a = 0.5 * (a_min + a_max);
            let centre = u * mid_a + w * b0;
            let half_open = 0.5 * opening;
            let tip1 = centre + u * half_open;
            let tip2 = centre - u * half_open;
            let offset = (centre - centroid).norm();
            search.candidates.push(FootprintGrasp {
                grasp: GraspPoints {
                    tip1: Point3::new(tip1.x, tip1.y, tip_z),
                    tcp: Point3::new(centre.x, centre.y, tip_z),
                    tip2: Point3::new(tip2.x, tip2.y, tip_z),
                },
                width_m: width,
                contact_angles_rad: angles,
                centre_offset_m: offset,
                rank: offset + params.angle_weight_m_per_rad * (angles[0] + angles[1]),
            });
        }
    }
    search.candidates.sort_by(|a, b| a.rank.total_cmp(&b.rank));
    search
}

/// The angle between the closing axis and the outline normal at one end of a strip: the
/// outline's extreme per slice across the jaw, fitted by a line; its slope is the tangent of
/// the angle. Slices with no points are skipped; fewer than two slices give 0 (a point
/// contact centred on the jaw).
fn outline_angle(strip: &[(f32, f32)], b_start: f32, slice: f32, max_end: bool) -> f32 {
    let mut ext = [f32::NAN; SLOPE_SLICES];
    for &(b, a) in strip {
        let i = (((b - b_start) / slice) as usize).min(SLOPE_SLICES - 1);
        let v = if max_end { a } else { -a };
        if ext[i].is_nan() || v > ext[i] {
            ext[i] = v;
        }
    }
    let pts: Vec<(f32, f32)> = ext
        .iter()
        .enumerate()
        .filter(|(_, v)| !v.is_nan())
        .map(|(i, v)| ((i as f32 + 0.5) * slice, *v))
        .collect();
    if pts.len() < 2 {
        return 0.0;
    }
    let n = pts.len() as f32;
    let mb = pts.iter().map(|p| p.0).sum::<f32>() / n;
    let ma = pts.iter().map(|p| p.1).sum::<f32>() / n;
    let sbb: f32 = pts.iter().map(|p| (p.0 - mb).powi(2)).sum();
    let sba: f32 = pts.iter().map(|p| (p.0 - mb) * (p.1 - ma)).sum();
    (sba / sbb).atan().abs()
}

/// Centroid of the occupied cells of a grid: the footprint's centre of area, not of point
/// density (the near face of an object is sampled much more densely than its top).
pub fn cell_centroid(points: &[Vector2<f32>], cell_m: f32) -> Vector2<f32> {
    let mut cells: Vec<(i32, i32)> = points
        .iter()
        .map(|p| ((p.x / cell_m).floor() as i32, (p.y / cell_m).floor() as i32))
        .collect();
    cells.sort_unstable();
    cells.dedup();
    let n = cells.len().max(1) as f32;
    let sum = cells.iter().fold(Vector2::zeros(), |s, c| {
        s + Vector2::new((c.0 as f32 + 0.5) * cell_m, (c.1 as f32 + 0.5) * cell_m)
    });
    sum / n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box's top face (every 2 mm) and its front face, standing on z = 0.5.
    fn box_cloud(len: f32, depth: f32, height: f32) -> Vec<Point3<f32>> {
        let mut pts = Vec::new();
        let (nx, ny, nz) = (
            (len / 0.002) as i32,
            (depth / 0.002) as i32,
            (height / 0.002) as i32,
        );
        for i in 0..=nx {
            let x = 0.7 - len / 2.0 + i as f32 * 0.002;
            for j in 0..=ny {
                pts.push(Point3::new(
                    x,
                    -depth / 2.0 + j as f32 * 0.002,
                    0.5 + height,
                ));
            }
            for k in 0..=nz {
                pts.push(Point3::new(x, -depth / 2.0, 0.5 + k as f32 * 0.002));
            }
        }
        pts
    }

    #[test]
    fn a_box_is_grasped_across_its_narrow_side_at_its_centre() {
        let pts = box_cloud(0.12, 0.05, 0.1);
        let s = footprint_search(
            &pts,
            0.6,
            0.5,
            0.005,
            &GripperGeometry::default(),
            &ImprovedParams::default(),
        );
        let best = s.candidates.first().expect("a candidate");
        let axis = best.grasp.closing_axis().unwrap();
        assert!(axis.y.abs() > 0.99, "closes along y: {axis}");
        assert!(
            (best.grasp.tcp.x - 0.7).abs() < 0.005 && best.grasp.tcp.y.abs() < 0.005,
            "{best:?}"
        );
        assert!((best.width_m - 0.05).abs() < 0.003);
        assert!((best.grasp.tcp.z - (0.6 - 0.0225)).abs() < 1e-5);
    }

    #[test]
    fn a_wide_object_has_no_candidate() {
        let pts = box_cloud(0.12, 0.09, 0.1);
        let s = footprint_search(
            &pts,
            0.6,
            0.5,
            0.005,
            &GripperGeometry::default(),
            &ImprovedParams::default(),
        );
        assert!(s.candidates.is_empty(), "{:?}", s.candidates.first());
    }

    #[test]
    fn a_disc_is_grasped_through_its_centre_not_off_it() {
        let mut pts = Vec::new();
        for i in -20..=20 {
            for j in -20..=20 {
                let (x, y) = (i as f32 * 0.0015, j as f32 * 0.0015);
                if x * x + y * y <= 0.03 * 0.03 {
                    pts.push(Point3::new(0.6 + x, 0.1 + y, 0.62));
                }
            }
        }
        let s = footprint_search(
            &pts,
            0.62,
            0.5,
            0.005,
            &GripperGeometry::default(),
            &ImprovedParams::default(),
        );
        let best = s.candidates.first().unwrap();
        assert!(
            (best.grasp.tcp - Point3::new(0.6, 0.1, best.grasp.tcp.z)).norm() < 0.004,
            "{best:?}"
        );
        // Lines 2 cm off the centre meet the rim at ~42°: never candidates.
        assert!(
            s.candidates.iter().all(|c| c.centre_offset_m < 0.015),
            "{:?}",
            s.candidates.last()
        );
    }
}
