//! The grasp pose detection pipeline of thesis fig. 2.4: input check, 2.2.1, the 2.2.2
//! decision, 2.2.3 or 2.2.4 (or the footprint search), and 2.2.5, ending in one verdict.

use std::time::Instant;

use nalgebra::{Isometry3, Point3, Vector2};
use shared_types::msg::Trace;
use shared_types::msg::grasp::{GraspPath, GraspResult, GraspVerdict};

use crate::config::{GraspConfig, Method};
use crate::evaluation::check_collision_areas;
use crate::geometric::{cut_to_grasp_depth, geometric_estimate, z_range};
use crate::grasp_points::GraspPoints;
use crate::gripper_collision::{GripperCollision, check_gripper};
use crate::improved::footprint_search;
use crate::neighbours::Neighbours;
use crate::special_viewpoint::special_viewpoint_candidates;
use crate::support::{cut_top_and_bottom, evaluate_support};
use crate::surface::{StepCounts, SurfaceClouds, surface_grasp_candidates};

/// What the solver is asked: the object's points (base frame, z up) and, when known, the
/// height of the table it stands on (`None`: its lowest point).
#[derive(Debug, Clone, Copy)]
pub struct GraspRequest<'a> {
    pub points: &'a [Point3<f32>],
    pub table_z_m: Option<f32>,
}

/// A grasp that passed the evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasp {
    /// Finger tips and TCP as the thesis writes them (tips `opening_m` apart or wider).
    pub points: GraspPoints,
    /// Gripper pose (origin between the tips, +z down, +y towards tip 1).
    pub pose: Isometry3<f32>,
    /// Jaw opening before closing (m), within the gripper's stroke.
    pub opening_m: f32,
    /// Quality in [0, 1], higher is better.
    pub quality: f32,
    /// The thesis score Q* (eq. 2.46, lower is better) where the path has one.
    pub thesis_score: Option<f32>,
}

/// The solver's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspOutcome {
    pub verdict: GraspVerdict,
    pub path: GraspPath,
    pub grasp: Option<Grasp>,
    /// Candidates put through the evaluation (2.2.5).
    pub candidates_evaluated: usize,
    /// Why there is no grasp (empty when there is one).
    pub reason: String,
    /// The first estimate of 2.2.1, when there was one.
    pub first_estimate: Option<GraspPoints>,
    /// Point counts of the surface path's steps (tip 1, tip 2), when it ran.
    pub surface_steps: Option<(StepCounts, StepCounts)>,
    pub compute_ns: u64,
    /// Where the time went.
    pub stages: StageTimes,
}

/// Time per stage of one solve (ns); a stage not reached is 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct StageTimes {
    /// Input check, finite points, z range.
    pub prepare_ns: u64,
    /// 2.2.1: depth cut, corners, first estimate, too-wide check.
    pub first_estimate_ns: u64,
    /// 2.2.2 and 2.2.3 / 2.2.4, or the footprint search.
    pub candidates_ns: u64,
    /// 2.2.5: algorithm 4 and the gripper cuboids, until the first valid candidate.
    pub evaluation_ns: u64,
}

/// Marks stage boundaries.
struct Clock {
    last: Instant,
}

impl Clock {
    fn lap(&mut self) -> u64 {
        let now = Instant::now();
        let ns = (now - self.last).as_nanos() as u64;
        self.last = now;
        ns
    }
}

impl GraspOutcome {
    fn refused(verdict: GraspVerdict, reason: String) -> Self {
        Self {
            verdict,
            path: GraspPath::GeometricEstimate,
            grasp: None,
            candidates_evaluated: 0,
            reason,
            first_estimate: None,
            surface_steps: None,
            compute_ns: 0,
            stages: StageTimes::default(),
        }
    }

    pub fn is_graspable(&self) -> bool {
        self.verdict == GraspVerdict::Valid && self.grasp.is_some()
    }

    /// The `grasp/pose` message for this outcome.
    pub fn to_message(&self, track_id: u32, trace: Trace) -> GraspResult {
        let mut r = GraspResult {
            trace,
            verdict: self.verdict as u32,
            path: self.path as u32,
            track_id,
            candidates_evaluated: self.candidates_evaluated.min(u32::MAX as usize) as u32,
            compute_time_ns: self.compute_ns,
            ..Default::default()
        };
        if let Some(g) = &self.grasp {
            r.quality = g.quality;
            r.tcp_position_m = g.points.tcp.coords.into();
            let q = g.pose.rotation;
            r.orientation_xyzw = [q.i, q.j, q.k, q.w];
            r.finger_tips_m = [g.points.tip1.coords.into(), g.points.tip2.coords.into()];
            r.opening_width_m = g.opening_m;
        }
        r
    }
}

/// A candidate before evaluation.
struct Candidate {
    points: GraspPoints,
    opening_m: f32,
    quality: f32,
    thesis_score: Option<f32>,
}

/// The solver; holds its configuration (validated by the caller's config loading).
#[derive(Debug, Clone)]
pub struct GraspSolver {
    config: GraspConfig,
}

impl GraspSolver {
    pub fn new(config: GraspConfig) -> Self {
        Self { config }
    }

    pub fn config(&self) -> &GraspConfig {
        &self.config
    }

    /// Detects a grasp; every refusal is a verdict with its reason, never a panic.
    pub fn solve(&self, request: &GraspRequest<'_>) -> GraspOutcome {
        self.solve_with_alternatives(request, 0).0
    }

    /// [`solve`](Self::solve), and the next `n` candidates after the chosen one that pass the
    /// same evaluation, in rank order: what a caller may try when the first grasp fails. The
    /// outcome's compute time ends at the chosen grasp, as `solve`'s does.
    pub fn solve_with_alternatives(
        &self,
        request: &GraspRequest<'_>,
        n: usize,
    ) -> (GraspOutcome, Vec<Grasp>) {
        let start = Instant::now();
        let mut clock = Clock { last: start };
        let mut stages = StageTimes::default();
        let mut alternatives = Vec::new();
        let mut outcome = self.solve_inner(request, &mut clock, &mut stages, &mut alternatives, n);
        let end = if outcome.grasp.is_some() && n > 0 {
            // The clock's last lap is the choice; what follows is the alternatives.
            clock.last
        } else {
            Instant::now()
        };
        outcome.stages = stages;
        outcome.compute_ns = (end - start).as_nanos() as u64;
        (outcome, alternatives)
    }

    fn solve_inner(
        &self,
        request: &GraspRequest<'_>,
        clock: &mut Clock,
        stages: &mut StageTimes,
        alternatives: &mut Vec<Grasp>,
        max_alternatives: usize,
    ) -> GraspOutcome {
        let c = &self.config;
        let t = &c.thesis;
        if request.points.len() > c.input.max_points {
            return GraspOutcome::refused(
                GraspVerdict::NoCandidate,
                format!(
                    "the cloud has {} points, more than input.max_points = {}",
                    request.points.len(),
                    c.input.max_points
                ),
            );
        }
        let init: Vec<Point3<f32>> = request
            .points
            .iter()
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .copied()
            .collect();
        if init.len() < c.input.min_points {
            return GraspOutcome::refused(
                GraspVerdict::NoCandidate,
                format!(
                    "only {} finite points of {} (need at least input.min_points = {})",
                    init.len(),
                    request.points.len(),
                    c.input.min_points
                ),
            );
        }
        let Some((z_min, z_max)) = z_range(&init) else {
            unreachable!("init has at least min_points >= 4 points");
        };
        let table_z = match request.table_z_m {
            Some(z) if z.is_finite() => z,
            _ => z_min,
        };
        if z_max <= table_z + c.evaluation.table_clearance_m {
            return GraspOutcome::refused(
                GraspVerdict::NoCandidate,
                format!(
                    "the object reaches only {:.1} mm above the table (z {z_max:.3} m, table {table_z:.3} m)",
                    (z_max - table_z) * 1000.0
                ),
            );
        }

        stages.prepare_ns = clock.lap();

        // 2.2.1, eq. 2.4.
        let cut1 = cut_to_grasp_depth(&init, z_max, t.max_grasp_depth_m);
        let Some((first, axis)) = geometric_estimate(&cut1, z_max, t) else {
            return GraspOutcome::refused(
                GraspVerdict::NoCandidate,
                "the top of the object is a single spot: no direction to close along".into(),
            );
        };
        // 2.2.5's "is the object small enough to be grasped", checked once up front for the
        // thesis method; the footprint search may still find a rim grasp on a wide cup, so
        // there it only names the verdict when nothing else fits.
        let least_width = least_width(&cut1);
        if c.method == Method::Thesis && least_width > c.gripper.max_opening_m {
            let mut o = GraspOutcome::refused(
                GraspVerdict::TooWide,
                format!(
                    "the object is at least {:.1} mm wide across its top in every direction; the gripper opens {:.1} mm",
                    least_width * 1000.0,
                    c.gripper.max_opening_m * 1000.0
                ),
            );
            o.first_estimate = Some(first);
            return o;
        }

        stages.first_estimate_ns = clock.lap();

        // 2.2.2.
        let cut2 = cut_top_and_bottom(&cut1, z_min, z_max, t.delta_cut_m);
        let support = evaluate_support(&cut2, &first.tip1, &first.tip2, t.phi_sup);
        let path = if support.usable() {
            GraspPath::SurfaceEstimate
        } else {
            GraspPath::SpecialViewpoint
        };
        let mut surface_steps = None;
        // 2.2.2–2.2.4 as the thesis writes them; 2.2.3 also when the surface path left no
        // candidate (the thesis does not say what happens then; the first estimate is the
        // grasp it still has).
        let thesis_candidates =
            |surface_steps: &mut Option<_>| {
                let mut cands = Vec::new();
                if path == GraspPath::SurfaceEstimate
                    && let (Some(cut1_tree), Some(cut2_tree)) =
                        (Neighbours::new(&cut1), Neighbours::new(&cut2))
                {
                    let clouds = SurfaceClouds {
                        cut1: &cut1,
                        cut1_tree: &cut1_tree,
                        cut2: &cut2,
                        cut2_tree: &cut2_tree,
                    };
                    let result = surface_grasp_candidates(&clouds, &support, &first, &axis, t);
                    *surface_steps = Some((result.tip1, result.tip2));
                    cands.extend(result.candidates.iter().map(|s| Candidate {
                        points: s.grasp,
                        opening_m: s.grasp.opening_m(),
                        quality: (1.0 - s.score / 1.5).clamp(0.0, 1.0),
                        thesis_score: Some(s.score),
                    }));
                }
                let mut taken = path;
                if cands.is_empty() {
                    taken = GraspPath::SpecialViewpoint;
                    cands.extend(special_viewpoint_candidates(&first).into_iter().map(|g| {
                        Candidate {
                            points: g,
                            opening_m: g.opening_m(),
                            quality: 0.0,
                            thesis_score: None,
                        }
                    }));
                }
                (cands, taken)
            };
        let (candidates, path): (Vec<Candidate>, GraspPath) = match c.method {
            Method::Thesis => thesis_candidates(&mut surface_steps),
            Method::Improved => {
                let search = footprint_search(
                    &init,
                    z_max,
                    table_z,
                    c.evaluation.table_clearance_m,
                    &c.gripper,
                    &c.improved,
                );
                let max_angle = c.improved.max_contact_angle_deg.to_radians().max(1e-6);
                let cands: Vec<Candidate> = search
                    .candidates
                    .iter()
                    .map(|f| Candidate {
                        points: f.grasp,
                        opening_m: f.grasp.opening_m(),
                        quality: (1.0
                            - 0.5 * (f.centre_offset_m / 0.03).min(1.0)
                            - 0.25 * (f.contact_angles_rad[0] + f.contact_angles_rad[1])
                                / max_angle)
                            .clamp(0.0, 1.0),
                        thesis_score: None,
                    })
                    .collect();
                if cands.is_empty()
                    && c.improved.thesis_fallback
                    && least_width <= c.gripper.max_opening_m - 2.0 * c.improved.min_clearance_m
                {
                    // No line across the footprint holds: an outline the prism assumption
                    // reads wrong (a bottle's cap and shoulder). The thesis' candidates then
                    // still go through the same checks; not on an object too wide for the
                    // jaws everywhere, where they would only come down on it.
                    thesis_candidates(&mut surface_steps)
                } else {
                    (cands, path)
                }
            }
        };

        stages.candidates_ns = clock.lap();

        // 2.2.5: algorithm 4, then the gripper's cuboids.
        let mut evaluated = 0;
        let mut first_refusal: Option<String> = None;
        let mut chosen: Option<(Grasp, usize)> = None;
        for cand in &candidates {
            evaluated += 1;
            if let Err(hit) = check_collision_areas(
                &cand.points,
                &cut1,
                t.d1_col_m,
                t.d2_col_m,
                t.delta_col_m,
                c.evaluation.noise_allowance_m,
            ) {
                first_refusal.get_or_insert_with(|| {
                    format!(
                        "finger {} collision area: point ({:.3}, {:.3}, {:.3}) above the tip (algorithm 4)",
                        hit.finger, hit.point.x, hit.point.y, hit.point.z
                    )
                });
                continue;
            }
            let Some(pose) = cand.points.gripper_pose() else {
                continue;
            };
            // The thesis' 7 cm grasp width is wider than the PG70's 69 mm: its jaws open as far as
            // they go, centred on the same TCP.
            let opening = cand.opening_m.min(c.gripper.max_opening_m);
            if c.evaluation.gripper_check
                && let Err(e) =
                    check_gripper(&c.gripper, &c.evaluation, &pose, opening, &init, table_z)
            {
                first_refusal.get_or_insert_with(|| describe(&e));
                continue;
            }
            let grasp = Grasp {
                points: cand.points,
                pose,
                opening_m: opening,
                quality: cand.quality,
                thesis_score: cand.thesis_score,
            };
            if chosen.is_none() {
                stages.evaluation_ns = clock.lap();
                chosen = Some((grasp, evaluated));
            } else {
                alternatives.push(grasp);
            }
            if alternatives.len() >= max_alternatives {
                break;
            }
        }
        if let Some((grasp, evaluated)) = chosen {
            return GraspOutcome {
                verdict: GraspVerdict::Valid,
                path,
                grasp: Some(grasp),
                candidates_evaluated: evaluated,
                reason: String::new(),
                first_estimate: Some(first),
                surface_steps,
                compute_ns: 0,
                stages: StageTimes::default(),
            };
        }
        stages.evaluation_ns = clock.lap();
        let (verdict, reason) = if candidates.is_empty()
            && least_width > c.gripper.max_opening_m - 2.0 * c.improved.min_clearance_m
        {
            (
                GraspVerdict::TooWide,
                format!(
                    "the object is at least {:.1} mm wide across its top in every direction and offers no rim; the gripper opens {:.1} mm",
                    least_width * 1000.0,
                    c.gripper.max_opening_m * 1000.0
                ),
            )
        } else if candidates.is_empty() {
            (
                GraspVerdict::NoCandidate,
                format!(
                    "no candidate: no line across the top is narrower than the gripper's {:.1} mm with contacts within {}° of the closing axis",
                    c.gripper.max_opening_m * 1000.0,
                    c.improved.max_contact_angle_deg
                ),
            )
        } else {
            (
                GraspVerdict::Collision,
                format!(
                    "all {} candidates collide; the best: {}",
                    candidates.len(),
                    first_refusal.unwrap_or_default()
                ),
            )
        };
        GraspOutcome {
            verdict,
            path,
            grasp: None,
            candidates_evaluated: evaluated,
            reason,
            first_estimate: Some(first),
            surface_steps,
            compute_ns: 0,
            stages: StageTimes::default(),
        }
    }
}

fn describe(e: &GripperCollision) -> String {
    match e {
        GripperCollision::Cloud { part, count, point } => format!(
            "{} would hit {count} points on its way down, e.g. ({:.3}, {:.3}, {:.3})",
            part.name(),
            point.x,
            point.y,
            point.z
        ),
        GripperCollision::Table { tip_z_m, table_z_m } => {
            format!("jaw tips at z {tip_z_m:.3} m would touch the table at {table_z_m:.3} m")
        }
        GripperCollision::TooWide {
            opening_m,
            max_opening_m,
        } => format!(
            "needs an opening of {:.1} mm, the gripper opens {:.1} mm",
            opening_m * 1000.0,
            max_opening_m * 1000.0
        ),
    }
}

/// The object's least width in x, y: over closing directions every 5°, the extent of the
/// points along it with 1 % trimmed at each end (a hull would count every stray edge point:
/// a 60 mm box seen by the Kinect has a 67 mm hull). No direction sees it narrower.
pub fn least_width(points: &[Point3<f32>]) -> f32 {
    if points.len() < 3 {
        return 0.0;
    }
    let trim = points.len() / 100;
    let mut proj = Vec::with_capacity(points.len());
    let mut best = f32::INFINITY;
    for d in 0..36 {
        let theta = std::f32::consts::PI * d as f32 / 36.0;
        let u = Vector2::new(theta.cos(), theta.sin());
        proj.clear();
        proj.extend(points.iter().map(|p| p.x * u.x + p.y * u.y));
        let lo = *proj.select_nth_unstable_by(trim, f32::total_cmp).1;
        let hi_index = proj.len() - 1 - trim;
        let hi = *proj.select_nth_unstable_by(hi_index, f32::total_cmp).1;
        best = best.min(hi - lo);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_width_of_a_rectangle_is_its_short_side() {
        let mut pts = Vec::new();
        for i in 0..=60 {
            for j in 0..=20 {
                pts.push(Point3::new(i as f32 * 0.002, j as f32 * 0.002, 0.0));
            }
        }
        assert!(
            (least_width(&pts) - 0.04).abs() < 0.001,
            "{}",
            least_width(&pts)
        );
        assert_eq!(least_width(&pts[..2]), 0.0);
    }
}
