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
//! 1. The jaws reach `depth_fractions` of their length below the top (above the table):
//!    every level is searched, and their candidates are ranked together.
//! 2. Every point above that height, seen from above, is the footprint the jaws must clear.
//! 3. For closing directions every `180°/directions` and grasp lines across the object every
//!    `line_step_m`, the footprint's extent within the jaw's width along the line gives the
//!    contact width; the slope of the outline at each end is the angle between the surface
//!    normal and the closing axis, which must stay inside `max_contact_angle_deg` (a margin
//!    in the friction cone).
//! 4. Along each line the outline splits where a gap could hold a jaw: a grasp may close on
//!    any run of its parts, e.g. on one wall of a cup with a jaw inside it (a rim grasp) as
//!    well as on the whole cup. Edge noise is trimmed from each end before measuring.
//! 5. A grasp line farther than `max_lever_arm_m` from the footprint's centroid is dropped:
//!    the weight would turn the object out of the jaws (fig. 2.8), and far from the centre
//!    an outline is often an occlusion boundary, not the object's side.
//! 6. Candidates are ranked by the lever arm of the footprint's centroid about the closing
//!    line (the thesis' lever argument, fig. 2.8), a quarter of the offset along it, the
//!    contact angles, a clearance under 3 mm a side, and a grip shallower than
//!    `min_grip_depth_m` (the thesis' Φ_g of eq. 2.8 measured from the top of the segment
//!    held, not of the whole object).

use std::collections::HashMap;
use std::f32::consts::PI;

use nalgebra::{Point3, Vector2};

use crate::config::{GripperGeometry, ImprovedParams};
use crate::grasp_points::GraspPoints;

/// A candidate of the footprint search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootprintGrasp {
    pub grasp: GraspPoints,
    /// Extent of the object between the contacts (m), edge noise trimmed.
    pub width_m: f32,
    /// Angles between the outline normals and the closing axis at the two contacts (rad).
    pub contact_angles_rad: [f32; 2],
    /// Distance of the footprint centroid from the grasp's closing line (m): the lever arm
    /// of the object's weight about the grip axis (fig. 2.8).
    pub lever_arm_m: f32,
    /// Distance of the grasp centre from the footprint centroid in x, y (m).
    pub centre_offset_m: f32,
    /// Ranking score, lower is better (m).
    pub rank: f32,
}

/// The ranked candidates and what the search saw.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FootprintSearch {
    pub candidates: Vec<FootprintGrasp>,
    /// Height of the deepest level's jaw tips (m); each candidate's tips carry their own.
    pub tip_z_m: f32,
}

/// Fewest footprint points within a jaw's width for a line to count as crossing the object.
const MIN_STRIP_POINTS: usize = 4;
/// Fraction of a segment's points trimmed at each end as edge noise. The Kinect spreads an
/// edge over millimetres (a 60 mm box's extreme points lie 67–70 mm apart, its 0.5 %
/// quantiles 63–64 mm); trimming more cuts the few points that mark a cylinder's widest
/// chord (2 % makes a 66 mm can look 62 mm wide, and the jaws land on it). A density filter
/// (drop points with few neighbours) was tried instead and thinned cup walls away.
const EDGE_TRIM: f32 = 0.01;

/// Runs the search over `points` (the object, base frame, finite) standing on `table_z_m`.
pub fn footprint_search(
    points: &[Point3<f32>],
    z_max: f32,
    table_z_m: f32,
    table_clearance_m: f32,
    gripper: &GripperGeometry,
    params: &ImprovedParams,
) -> FootprintSearch {
    let floor_z = table_z_m + table_clearance_m + 0.001;
    let tip_of = |f: f32| (z_max - f * gripper.finger_length_m).max(floor_z);
    let deepest = params
        .depth_fractions
        .iter()
        .map(|&f| tip_of(f))
        .fold(f32::INFINITY, f32::min);
    let mut search = FootprintSearch {
        candidates: Vec::new(),
        tip_z_m: deepest,
    };
    // One level per tip height (levels the table clearance made one are searched once): its
    // footprint's centroid and outline.
    let mut levels: Vec<Level> = Vec::with_capacity(params.depth_fractions.len());
    for &f in &params.depth_fractions {
        let tip_z = tip_of(f);
        if levels.iter().any(|l| (l.tip_z - tip_z).abs() < 1e-4) {
            continue;
        }
        let footprint: Vec<Vector2<f32>> = points
            .iter()
            .filter(|p| p.z >= tip_z)
            .map(|p| Vector2::new(p.x, p.y))
            .collect();
        if footprint.len() < MIN_STRIP_POINTS {
            continue;
        }
        levels.push(Level {
            tip_z,
            penalty: params.shallow_penalty * (tip_z - deepest),
            centroid: cell_centroid(&footprint, params.footprint_cell_m),
            outline: Outline::new(&footprint),
        });
    }
    // Deepest first. A shallower level is searched only while the best candidate so far is
    // wanting: none, less than a comfortable clearance a side (an object that barely fits,
    // where higher up it may be narrower), or contacts past half the angle limit (a wall
    // that leans). A grasp the deepest level holds well costs one level.
    levels.sort_by(|a, b| a.tip_z.total_cmp(&b.tip_z));
    if levels.is_empty() {
        return search;
    }
    let max_angle = params.max_contact_angle_deg.to_radians();
    search_levels(
        points,
        &mut levels[..1],
        params.directions,
        gripper,
        params,
        &mut search.candidates,
    );
    let best = search
        .candidates
        .iter()
        .min_by(|a, b| a.rank.total_cmp(&b.rank));
    let good = best.is_some_and(|c| {
        c.grasp.opening_m() - c.width_m >= 2.0 * COMFORTABLE_CLEARANCE_M
            && c.contact_angles_rad.iter().all(|a| *a <= 0.5 * max_angle)
    });
    if !good && levels.len() > 1 {
        // Every other closing direction: the narrower top these levels are for is found
        // as well, at half the cost.
        search_levels(
            points,
            &mut levels[1..],
            params.directions.div_ceil(2),
            gripper,
            params,
            &mut search.candidates,
        );
    }
    search.candidates.sort_by(|a, b| a.rank.total_cmp(&b.rank));
    search
}

/// The candidates of `levels` (their ranks raised by each level's penalty), appended to
/// `candidates`.
fn search_levels(
    points: &[Point3<f32>],
    levels: &mut [Level],
    directions: usize,
    gripper: &GripperGeometry,
    params: &ImprovedParams,
    candidates: &mut Vec<FootprintGrasp>,
) {
    let max_angle = params.max_contact_angle_deg.to_radians();
    let half_jaw = 0.5 * gripper.finger_width_m;
    // A jaw fits into a gap of the outline that holds its thickness and a clearance each side.
    let gap_min = gripper.finger_thickness_m + 2.0 * params.min_clearance_m;
    // The strip points (above the deepest tips: every level's footprint) and the floor
    // points (well below some level's tips: where a gap is seen open), apart. The floor is
    // only asked "is anything there", so one point per FLOOR_CELL_M cell of the view from
    // above stands for it, the cell's lowest (in the floor of every level any of the cell's
    // points is): a wall seen from above is hundreds of points on a few cells, and the
    // floor was most of the points the search moved.
    let deepest_tip = levels.iter().map(|l| l.tip_z).fold(f32::INFINITY, f32::min);
    let highest_tip = levels
        .iter()
        .map(|l| l.tip_z)
        .fold(f32::NEG_INFINITY, f32::max);
    let strip_points: Vec<Point3<f32>> = points
        .iter()
        .filter(|p| p.z >= deepest_tip)
        .copied()
        .collect();
    let floor_points = floor_cells(points, highest_tip - DEEP_BELOW_TIPS_M);
    // Per direction, (a along the closing axis, b across, z), ordered by a and dealt to
    // the grasp lines whose jaw width holds them.
    let mut proj: Vec<(f32, f32, f32)> = Vec::with_capacity(strip_points.len());
    let mut scratch: Vec<(f32, f32, f32)> = Vec::new();
    let mut strip: Vec<(f32, f32, f32)> = Vec::new();
    let mut floor: Vec<(f32, f32)> = Vec::new();
    let mut by_line: Vec<Vec<(f32, f32, f32)>> = Vec::new();
    let mut floor_by_line: Vec<Vec<(f32, f32, f32)>> = Vec::new();
    for d in 0..directions {
        let theta = PI * d as f32 / directions as f32;
        let u = Vector2::new(theta.cos(), theta.sin());
        let w = Vector2::new(-u.y, u.x);
        let project = |p: &Point3<f32>| {
            let f = Vector2::new(p.x, p.y);
            (f.dot(&u), f.dot(&w), p.z)
        };
        proj.clear();
        proj.extend(strip_points.iter().map(project));
        // Lines every `line_step_m` across the deepest level's footprint (it holds every
        // shallower one).
        let (b_lo, b_hi) = proj
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(q.1), hi.max(q.1))
            });
        if b_lo > b_hi {
            continue;
        }
        let lines = ((b_hi - b_lo) / params.line_step_m).floor() as i32;
        let first = b_lo + 0.5 * ((b_hi - b_lo) - lines as f32 * params.line_step_m);
        // In order along the closing axis into the lines: each line's points come out
        // sorted by a without sorting them again.
        let deal = |proj: &mut Vec<(f32, f32, f32)>,
                    scratch: &mut Vec<(f32, f32, f32)>,
                    by_line: &mut Vec<Vec<(f32, f32, f32)>>| {
            sort_by_key_binned(proj, scratch, |q| q.0);
            by_line.resize_with(lines as usize + 1, Vec::new);
            by_line.iter_mut().for_each(Vec::clear);
            for &q in proj.iter() {
                let b = q.1;
                let k0 = ((b - half_jaw - first) / params.line_step_m)
                    .ceil()
                    .max(0.0) as i32;
                let k1 = (((b + half_jaw - first) / params.line_step_m).floor() as i32).min(lines);
                for k in k0..=k1 {
                    by_line[k as usize].push(q);
                }
            }
        };
        deal(&mut proj, &mut scratch, &mut by_line);
        proj.clear();
        proj.extend(floor_points.iter().map(project));
        deal(&mut proj, &mut scratch, &mut floor_by_line);
        for (k, (window, floor_window)) in by_line.iter().zip(&floor_by_line).enumerate() {
            let b0 = first + k as f32 * params.line_step_m;
            for level in levels.iter_mut() {
                let tip_z = level.tip_z;
                let deep_z = tip_z - DEEP_BELOW_TIPS_M;
                let jaw_mid_z = tip_z + 0.5 * gripper.finger_length_m;
                // The strip above the tips and the floor well below them, both by a.
                strip.clear();
                strip.extend(window.iter().filter(|q| q.2 >= tip_z));
                floor.clear();
                floor.extend(
                    floor_window
                        .iter()
                        .filter(|q| q.2 < deep_z)
                        .map(|q| (q.0, q.1)),
                );
                if strip.len() < MIN_STRIP_POINTS {
                    continue;
                }
                let c_a = level.centroid.dot(&u);
                let c_b = level.centroid.dot(&w);
                for seg in segments(&strip, gap_min, &floor) {
                    let Some(c) = segment_candidate(
                        &mut level.outline,
                        &strip,
                        seg,
                        (u, w, jaw_mid_z),
                        gripper,
                        params,
                        max_angle,
                    ) else {
                        continue;
                    };
                    let mid_a = 0.5 * (c.lo + c.hi);
                    let centre = u * mid_a + w * b0;
                    let half_open = 0.5 * c.opening;
                    let tip1 = centre + u * half_open;
                    let tip2 = centre - u * half_open;
                    let lever = (b0 - c_b).abs();
                    if lever > params.max_lever_arm_m {
                        continue;
                    }
                    let along = (mid_a - c_a).abs();
                    candidates.push(FootprintGrasp {
                        grasp: GraspPoints {
                            tip1: Point3::new(tip1.x, tip1.y, tip_z),
                            tcp: Point3::new(centre.x, centre.y, tip_z),
                            tip2: Point3::new(tip2.x, tip2.y, tip_z),
                        },
                        width_m: c.hi - c.lo,
                        contact_angles_rad: c.angles,
                        lever_arm_m: lever,
                        centre_offset_m: (centre - level.centroid).norm(),
                        rank: lever
                            + 0.25 * along
                            + params.angle_weight_m_per_rad * (c.angles[0] + c.angles[1])
                            + params.tight_clearance_weight
                                * (COMFORTABLE_CLEARANCE_M - c.clearance()).max(0.0)
                            + params.grip_depth_weight
                                * (params.min_grip_depth_m - c.grip_depth).max(0.0)
                            + level.penalty,
                    });
                }
            }
        }
    }
}

/// Cell of the floor's view from above (m): well inside the [`GAP_EDGE_M`] a floor point
/// may lie off a gap and still show it open.
const FLOOR_CELL_M: f32 = 0.002;

/// One point per [`FLOOR_CELL_M`] cell (seen from above) of the points below `below_z`:
/// the cell's lowest.
fn floor_cells(points: &[Point3<f32>], below_z: f32) -> Vec<Point3<f32>> {
    // Sorted, not hashed: the order must not depend on a hasher's seed (replays are bit
    // for bit).
    let mut keyed: Vec<((i32, i32), Point3<f32>)> = points
        .iter()
        .filter(|p| p.z < below_z)
        .map(|p| {
            let cell = (
                (p.x / FLOOR_CELL_M).floor() as i32,
                (p.y / FLOOR_CELL_M).floor() as i32,
            );
            (cell, *p)
        })
        .collect();
    keyed.sort_unstable_by(|(c, p), (d, q)| {
        c.cmp(d)
            .then(p.z.total_cmp(&q.z))
            .then(p.x.total_cmp(&q.x))
            .then(p.y.total_cmp(&q.y))
    });
    keyed.dedup_by_key(|(c, _)| *c);
    keyed.into_iter().map(|(_, p)| p).collect()
}

/// Clearance a side (m) that makes the deepest level's best grasp good enough not to search
/// shallower ones, and below which a candidate's rank is raised (`tight_clearance_weight`):
/// a box's edges read 1–3 mm wide, a can's top 3–5 mm narrow.
const COMFORTABLE_CLEARANCE_M: f32 = 0.003;

/// One tip height of the search.
struct Level {
    tip_z: f32,
    /// Rank penalty of its candidates (m).
    penalty: f32,
    centroid: Vector2<f32>,
    outline: Outline,
}

/// Orders `v` by `key` (finite, metres) to within [`SORT_SORT_BIN_M`]: a counting sort into bins,
/// in input order within a bin. The search orders every direction's footprint and every
/// grasp line; a comparison sort was most of its time, and finishing the bins by insertion
/// sort was quadratic where a wall seen edge-on puts hundreds of points in one bin. Nothing
/// downstream needs finer order than a quarter millimetre.
fn sort_by_key_binned<T: Copy + Default>(
    v: &mut Vec<T>,
    scratch: &mut Vec<T>,
    key: impl Fn(&T) -> f32,
) {
    if v.len() < 32 {
        v.sort_unstable_by(|a, b| key(a).total_cmp(&key(b)));
        return;
    }
    let (lo, hi) = v
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
            (l.min(key(p)), h.max(key(p)))
        });
    let bins = (((hi - lo) / SORT_BIN_M) as usize + 1).min(1 << 20);
    let bin = |p: &T| (((key(p) - lo) / SORT_BIN_M) as usize).min(bins - 1);
    let mut starts = vec![0usize; bins + 1];
    for p in v.iter() {
        starts[bin(p) + 1] += 1;
    }
    for i in 0..bins {
        starts[i + 1] += starts[i];
    }
    scratch.clear();
    scratch.resize(v.len(), T::default());
    for p in v.iter() {
        let b = bin(p);
        scratch[starts[b]] = *p;
        starts[b] += 1;
    }
    std::mem::swap(v, scratch);
}

/// How far below the jaw tips a point must be to show the space above it is open (m).
const DEEP_BELOW_TIPS_M: f32 = 0.01;
/// A deep point this close to a gap's edges still shows the gap is open (m).
const GAP_EDGE_M: f32 = 0.003;

/// Bin of [`sort_by_key_binned`] (m).
const SORT_BIN_M: f32 = 0.00025;

/// Index ranges `[first, last]` (inclusive, into the a-sorted strip) of every run of the
/// outline's clusters a grasp could close on: clusters are split where consecutive points
/// are `gap_min` or more apart (room for a jaw) and the gap is seen to be open, and every
/// contiguous run of clusters is a candidate (one wall of a cup, or the whole cup).
///
/// A gap is open when some point deep below the jaw tips (`floor`, a-sorted, of the same
/// grasp line) lies in it or at its edges: the camera looked down into it (a cup's far inner
/// wall). A gap with nothing below is missing data (a dark patch, an occlusion): the jaw
/// would land on unseen surface.
fn segments(strip: &[(f32, f32, f32)], gap_min: f32, floor: &[(f32, f32)]) -> Vec<(usize, usize)> {
    let open = |lo: f32, hi: f32| {
        let i = floor.partition_point(|q| q.0 < lo - GAP_EDGE_M);
        i < floor.len() && floor[i].0 <= hi + GAP_EDGE_M
    };
    let mut clusters = Vec::new();
    let mut begin = 0;
    for i in 1..strip.len() {
        if strip[i].0 - strip[i - 1].0 >= gap_min && open(strip[i - 1].0, strip[i].0) {
            clusters.push((begin, i - 1));
            begin = i;
        }
    }
    clusters.push((begin, strip.len() - 1));
    let mut out = Vec::new();
    for i in 0..clusters.len() {
        for j in i..clusters.len() {
            out.push((clusters[i].0, clusters[j].1));
        }
    }
    out
}

struct SegmentCandidate {
    /// Height of the segment's top above the jaw tips (m).
    grip_depth: f32,
    lo: f32,
    hi: f32,
    opening: f32,
    angles: [f32; 2],
}

impl SegmentCandidate {
    /// Clearance a side between the open jaws and the object (m).
    fn clearance(&self) -> f32 {
        0.5 * (self.opening - (self.hi - self.lo))
    }
}

/// The grasp on one segment of a strip, if the jaws fit around it with clearance, the
/// neighbouring clusters leave room for them, and the contacts are within the angle limit.
fn segment_candidate(
    outline: &mut Outline,
    strip: &[(f32, f32, f32)],
    (first, last): (usize, usize),
    (u, w, jaw_mid_z): (Vector2<f32>, Vector2<f32>, f32),
    gripper: &GripperGeometry,
    params: &ImprovedParams,
    max_angle: f32,
) -> Option<SegmentCandidate> {
    let n = last - first + 1;
    if n < MIN_STRIP_POINTS {
        return None;
    }
    let trim = ((n as f32 * EDGE_TRIM) as usize).min((n - 1) / 2);
    let (lo_point, hi_point) = (strip[first + trim], strip[last - trim]);
    let (lo, hi) = (lo_point.0, hi_point.0);
    let width = hi - lo;
    let opening = (width + 2.0 * params.clearance_m).min(gripper.max_opening_m);
    let clearance = 0.5 * (opening - width);
    if clearance < params.min_clearance_m {
        return None;
    }
    // Room for each jaw's thickness before the next cluster out (a cup's other wall).
    let room = clearance + gripper.finger_thickness_m + params.min_clearance_m;
    if first > 0 && lo - strip[first - 1].0 < room {
        return None;
    }
    if last + 1 < strip.len() && strip[last + 1].0 - hi < room {
        return None;
    }
    let xy = |p: (f32, f32, f32)| u * p.0 + w * p.1;
    let seg = &strip[first..=last];
    let angles = [
        combine(
            outline.contact_angle(xy(lo_point), -u),
            wall_tilt(seg, lo, jaw_mid_z, false),
        ),
        combine(
            outline.contact_angle(xy(hi_point), u),
            wall_tilt(seg, hi, jaw_mid_z, true),
        ),
    ];
    if angles.iter().any(|a| *a > max_angle) {
        return None;
    }
    // How much of the segment the jaws hold: its top above the tips.
    let tip_z = jaw_mid_z - 0.5 * gripper.finger_length_m;
    let top = seg.iter().map(|p| p.2).fold(f32::NEG_INFINITY, f32::max);
    Some(SegmentCandidate {
        grip_depth: top - tip_z,
        lo,
        hi,
        opening,
        angles,
    })
}

/// Points within this of a segment's end are the wall there (m), for [`wall_tilt`].
const WALL_BAND_M: f32 = 0.005;

/// How far the surface at one end of a segment leans out of the vertical (rad): the wall's
/// points near that end are split at the jaw's mid-height and the extremes of the two halves
/// compared. A cone (a bottle's shoulder, a cap) reaches further out low than high: its normal
/// tilts up, and a jaw closing horizontally presses on it at that angle. 0 when either half
/// has too few points to tell (the unseen back: the prism assumption of 2.2.3).
fn wall_tilt(seg: &[(f32, f32, f32)], end_a: f32, mid_z: f32, hi: bool) -> f32 {
    let out = |p: &(f32, f32, f32)| if hi { p.0 } else { -p.0 };
    let end = if hi { end_a } else { -end_a };
    let mut low = (f32::NEG_INFINITY, 0.0f32, 0usize);
    let mut high = (f32::NEG_INFINITY, 0.0f32, 0usize);
    for p in seg.iter().filter(|p| out(p) >= end - WALL_BAND_M) {
        let band = if p.2 < mid_z { &mut low } else { &mut high };
        band.0 = band.0.max(out(p));
        band.1 += p.2;
        band.2 += 1;
    }
    if low.2 >= 3 && high.2 < 3 {
        // Nothing high near the end, but the object is seen higher up further in: it widens
        // downwards by more than the band (a cap on a shoulder), so the jaw meets the slope
        // with its lower half. Its upper half's reach is that of the highest points.
        let mut inner = (f32::NEG_INFINITY, 0.0f32, 0usize);
        for p in seg.iter().filter(|p| p.2 >= mid_z) {
            inner.0 = inner.0.max(out(p));
            inner.1 += p.2;
            inner.2 += 1;
        }
        if inner.2 >= 3 {
            high = inner;
        }
    }
    if low.2 < 3 || high.2 < 3 {
        return 0.0;
    }
    let dz = high.1 / high.2 as f32 - low.1 / low.2 as f32;
    if dz < 0.003 {
        return 0.0;
    }
    ((low.0 - high.0).abs() / dz).atan()
}

/// The angle between the closing axis and a normal that is `in_plane` off it seen from above
/// and tilted `tilt` out of the horizontal.
fn combine(in_plane: f32, tilt: f32) -> f32 {
    (in_plane.cos() * tilt.cos()).clamp(-1.0, 1.0).acos()
}

/// The footprint hashed into cells of [`NORMAL_RADIUS_M`], for the outline normal at a
/// contact.
struct Outline {
    cells: HashMap<(i32, i32), Vec<Vector2<f32>>>,
    /// Normals already computed, per [`NORMAL_MEMO_M`] cell of the contact: lines of many
    /// directions end on the same stretch of outline.
    memo: HashMap<(i32, i32), Option<Vector2<f32>>>,
}

/// Cell of the normal memo (m).
const NORMAL_MEMO_M: f32 = 0.0015;

/// Neighbourhood radius of the outline normal (m): wide enough that the Kinect's lateral noise
/// (≈ 1.2 mm at 0.9 m) moves the normal by a few degrees only.
const NORMAL_RADIUS_M: f32 = 0.01;
/// Least ratio of the major to the minor spread of a contact's neighbourhood for it to count
/// as a face: a half disc has 3.6, a quarter disc (a corner) about 1.6.
const MIN_ELONGATION: f32 = 2.5;

impl Outline {
    fn new(points: &[Vector2<f32>]) -> Self {
        let mut cells: HashMap<(i32, i32), Vec<Vector2<f32>>> = HashMap::new();
        for p in points {
            cells.entry(Self::cell(p)).or_default().push(*p);
        }
        Self {
            cells,
            memo: HashMap::new(),
        }
    }

    fn cell(p: &Vector2<f32>) -> (i32, i32) {
        (
            (p.x / NORMAL_RADIUS_M).floor() as i32,
            (p.y / NORMAL_RADIUS_M).floor() as i32,
        )
    }

    /// The angle between the direction a jaw pushes from (`outward`, unit, x, y) and the
    /// outline's outward normal at `contact`.
    ///
    /// The footprint within [`NORMAL_RADIUS_M`] of the contact is a half disc at a straight
    /// edge, a cap on a disc's rim, an arc on a thin wall: elongated along the outline, so its
    /// least principal axis is the normal (turned outward, away from its centroid). At a corner
    /// it is a quarter disc, nearly isotropic: no face to press on, reported as 90° (a plain
    /// centroid direction would point along the corner's bisector and let a jaw press on a
    /// box's corner diagonally).
    fn contact_angle(&mut self, contact: Vector2<f32>, outward: Vector2<f32>) -> f32 {
        let key = (
            (contact.x / NORMAL_MEMO_M).floor() as i32,
            (contact.y / NORMAL_MEMO_M).floor() as i32,
        );
        let normal = match self.memo.get(&key) {
            Some(n) => *n,
            None => {
                let n = self.normal_at(contact);
                self.memo.insert(key, n);
                n
            }
        };
        match normal {
            Some(n) => outward.dot(&n).clamp(-1.0, 1.0).acos(),
            None => PI / 2.0,
        }
    }

    /// The unit outward normal at `contact`, `None` where there is no face (see
    /// [`contact_angle`](Self::contact_angle)).
    fn normal_at(&self, contact: Vector2<f32>) -> Option<Vector2<f32>> {
        let (cx, cy) = Self::cell(&contact);
        let mut near: Vec<Vector2<f32>> = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                near.extend(
                    self.cells
                        .get(&(cx + dx, cy + dy))
                        .into_iter()
                        .flatten()
                        .filter(|p| {
                            (*p - contact).norm_squared() <= NORMAL_RADIUS_M * NORMAL_RADIUS_M
                        }),
                );
            }
        }
        if near.len() < 3 {
            return None;
        }
        let n = near.len() as f32;
        let mean = near.iter().sum::<Vector2<f32>>() / n;
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for p in &near {
            let d = p - mean;
            sxx += d.x * d.x;
            sxy += d.x * d.y;
            syy += d.y * d.y;
        }
        let cov = nalgebra::Matrix2::new(sxx / n, sxy / n, sxy / n, syy / n);
        let eig = nalgebra::SymmetricEigen::new(cov);
        let (minor, major) = if eig.eigenvalues[0] <= eig.eigenvalues[1] {
            (0, 1)
        } else {
            (1, 0)
        };
        if eig.eigenvalues[major] < MIN_ELONGATION * eig.eigenvalues[minor].max(1e-12) {
            return None;
        }
        let mut normal: Vector2<f32> = eig.eigenvectors.column(minor).into_owned();
        if normal.dot(&(contact - mean)) < 0.0 {
            normal = -normal;
        }
        Some(normal / normal.norm())
    }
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
    fn the_floor_keeps_each_cells_lowest_point_in_any_input_order() {
        // A wall seen from above: 20 heights on each of 5 cells, and one point above the cut.
        let mut points: Vec<Point3<f32>> = (0..100)
            .map(|i| {
                let cell = (i % 5) as f32;
                Point3::new(0.0005 + cell * FLOOR_CELL_M, 0.0005, 0.001 * (i / 5) as f32)
            })
            .collect();
        points.push(Point3::new(0.02, 0.0005, 0.5));
        let floor = floor_cells(&points, 0.1);
        assert_eq!(floor.len(), 5);
        assert!(floor.iter().all(|p| p.z == 0.0));
        points.reverse();
        assert_eq!(floor_cells(&points, 0.1), floor);
    }

    #[test]
    fn binned_sort_sorts() {
        let mut v: Vec<(f32, f32)> = (0..1000)
            .map(|i| (((i * 7919) % 1000) as f32 * 0.0001, i as f32))
            .collect();
        let mut scratch = Vec::new();
        sort_by_key_binned(&mut v, &mut scratch, |q| q.0);
        assert!(v.windows(2).all(|w| w[0].0 <= w[1].0 + SORT_BIN_M));
        assert_eq!(v.len(), 1000);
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

    /// A bottle's top as the camera sees it from above and in front: a cap (radius 11 mm,
    /// 15 mm tall, its top and front) on a shoulder widening to 28 mm over 20 mm (all of it
    /// faces up), on a body (its front).
    fn capped_bottle(top: f32) -> Vec<Point3<f32>> {
        let (r_cap, h_cap, r_body, h_shoulder) = (0.011f32, 0.015f32, 0.028f32, 0.02f32);
        let mut pts = Vec::new();
        let ring = |pts: &mut Vec<Point3<f32>>, r: f32, z: f32, front_only: bool| {
            let n = ((std::f32::consts::TAU * r) / 0.0015).ceil() as usize;
            for k in 0..n {
                let a = std::f32::consts::TAU * k as f32 / n as f32;
                if front_only && a.cos() > 0.2 {
                    continue;
                }
                pts.push(Point3::new(0.7 + r * a.cos(), r * a.sin(), z));
            }
        };
        let mut r = 0.0;
        while r <= r_cap {
            ring(&mut pts, r.max(0.0005), top, false);
            r += 0.0015;
        }
        let mut z = top;
        while z >= top - h_cap {
            ring(&mut pts, r_cap, z, true);
            z -= 0.0015;
        }
        let mut t = 0.0;
        while t <= 1.0 {
            let z = top - h_cap - t * h_shoulder;
            ring(&mut pts, r_cap + t * (r_body - r_cap), z, false);
            t += 0.05;
        }
        let mut z = top - h_cap - h_shoulder;
        while z >= 0.5 {
            ring(&mut pts, r_body, z, true);
            z -= 0.002;
        }
        pts
    }

    #[test]
    fn a_cap_on_a_shoulder_is_grasped_by_the_cap_at_a_shallower_level() {
        let pts = capped_bottle(0.69);
        let gripper = GripperGeometry::default();
        let only_deep = ImprovedParams {
            depth_fractions: vec![0.75],
            ..ImprovedParams::default()
        };
        // 22.5 mm down the jaws reach the shoulder: its slope is seen (the upper half of the
        // jaw meets only the cap further in), so no line there holds.
        let deep = footprint_search(&pts, 0.69, 0.5, 0.005, &gripper, &only_deep);
        assert!(
            deep.candidates.iter().all(|c| c.width_m < 0.025),
            "a grasp across the shoulder: {:?}",
            deep.candidates.iter().find(|c| c.width_m >= 0.025)
        );
        let levels = ImprovedParams {
            depth_fractions: vec![0.75, 0.5, 0.3],
            ..ImprovedParams::default()
        };
        let s = footprint_search(&pts, 0.69, 0.5, 0.005, &gripper, &levels);
        let best = s.candidates.first().expect("a grasp on the cap");
        assert!((best.width_m - 0.022).abs() < 0.003, "{best:?}");
        assert!(
            best.grasp.tcp.z >= 0.69 - 0.015 - 1e-4,
            "the tips stay on the cap: {best:?}"
        );
        assert!(
            (best.grasp.tcp.xy() - nalgebra::Point2::new(0.7, 0.0)).norm() < 0.004,
            "{best:?}"
        );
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

    /// A block 80 mm long whose one half is 63.5 mm across (2.25 mm a side in jaws opening
    /// 68 mm) and the other 58 mm: the lines of the narrow half are 1 cm off the centre.
    fn stepped_block() -> Vec<Point3<f32>> {
        let mut pts = Vec::new();
        for i in -27..=27 {
            for j in -27..=27 {
                let (a, b) = (i as f32 * 0.0015, j as f32 * 0.0015);
                let half = if b < 0.0 { 0.03175 } else { 0.029 };
                if a.abs() <= half {
                    pts.push(Point3::new(0.6 + a, 0.1 + b, 0.62));
                }
            }
        }
        pts
    }

    #[test]
    fn where_an_object_barely_fits_a_line_with_more_room_wins_over_the_centred_one() {
        let search = |weight: f32| {
            let params = ImprovedParams {
                tight_clearance_weight: weight,
                ..ImprovedParams::default()
            };
            // 68 mm, so the wide half is tight whatever the PG70's default opening.
            let gripper = GripperGeometry {
                max_opening_m: 0.068,
                ..GripperGeometry::default()
            };
            let s = footprint_search(&stepped_block(), 0.62, 0.5, 0.005, &gripper, &params);
            *s.candidates.first().unwrap()
        };
        // Without the penalty: the centred line, on the wide half's 63.5 mm.
        let centred = search(0.0);
        assert!(centred.lever_arm_m < 0.004, "{centred:?}");
        assert!((centred.width_m - 0.0635).abs() < 0.002, "{centred:?}");
        // With it, strong enough to pay for the lever arm: a line on the narrow half only.
        let roomy = search(30.0);
        assert!(roomy.grasp.tcp.y >= 0.1 + 0.008, "{roomy:?}");
        assert!((roomy.width_m - 0.058).abs() < 0.002, "{roomy:?}");
        assert!(roomy.grasp.opening_m() - roomy.width_m >= 2.0 * COMFORTABLE_CLEARANCE_M);
    }

    /// Two posts 20 mm across (x) and 40 mm long (y), 80 mm apart on a low plinth, their tops
    /// at 100 mm (x = 0.74) and 88 mm (x = 0.66) above the table at 0.5: a tall ear and a
    /// short one.
    fn two_posts() -> Vec<Point3<f32>> {
        let mut pts = Vec::new();
        for (cx, top) in [(0.66, 0.588), (0.74, 0.6)] {
            for i in 0..=10 {
                let x = cx - 0.01 + i as f32 * 0.002;
                for j in 0..=20 {
                    pts.push(Point3::new(x, -0.02 + j as f32 * 0.002, top));
                }
                let mut z = 0.52;
                while z < top {
                    pts.push(Point3::new(x, -0.02, z));
                    z += 0.002;
                }
            }
        }
        // The plinth's top between and around them, seen below the jaw tips.
        for i in 0..=60 {
            for j in -10..=10 {
                pts.push(Point3::new(0.64 + i as f32 * 0.002, j as f32 * 0.002, 0.52));
            }
        }
        pts
    }

    #[test]
    fn the_part_that_rises_further_above_the_tips_is_held_rather_than_a_lower_one() {
        let search = |weight: f32| {
            let params = ImprovedParams {
                grip_depth_weight: weight,
                ..ImprovedParams::default()
            };
            let s = footprint_search(
                &two_posts(),
                0.6,
                0.5,
                0.005,
                &GripperGeometry::default(),
                &params,
            );
            let best_on = |short: bool| {
                *s.candidates
                    .iter()
                    .find(|c| (c.grasp.tcp.x < 0.7) == short)
                    .expect("a candidate on each post")
            };
            (s.candidates[0], best_on(true), best_on(false))
        };
        // The tips 22.5 mm under the tall post's top: the short one rises 10.5 mm above
        // them, 4.5 mm less than min_grip_depth_m. Without the penalty the two grasps rank
        // within a millimetre (the footprint's centroid, by 3 mm cells, is not quite midway).
        let (_, short0, tall0) = search(0.0);
        assert!(
            (short0.rank - tall0.rank).abs() < 0.001,
            "{short0:?} {tall0:?}"
        );
        let (best, short1, tall1) = search(1.0);
        assert!(best.grasp.tcp.x > 0.7, "the tall post: {best:?}");
        let raised = (short1.rank - tall1.rank) - (short0.rank - tall0.rank);
        assert!((raised - 0.0045).abs() < 2e-4, "{raised}");
    }
}
