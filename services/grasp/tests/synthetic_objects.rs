//! Grasps of synthetic object clouds whose answer is known (thesis chapter 4 shapes), with
//! both methods, and clouds that must be refused with a clear verdict.
//!
//! Clouds are what a camera looking along +x from above sees of an object standing on a
//! table at z = 0.5: the top face and the face towards the camera (−x), 2 mm apart, with
//! ±1 mm of deterministic noise.

use grasp::config::{GraspConfig, GripperGeometry, Method};
use grasp::gripper_collision::GripperBody;
use grasp::solver::{GraspOutcome, GraspRequest, GraspSolver};
use nalgebra::{Point3, Vector3};
use shared_types::msg::grasp::{GraspPath, GraspVerdict};

const TABLE_Z: f32 = 0.5;

fn jitter(i: usize) -> f32 {
    // A fixed, zero-mean ±1 mm sequence.
    (((i * 7919) % 2001) as f32 / 1000.0 - 1.0) * 0.001
}

/// Top and front (−x) face of a box centred at (cx, cy), `dx` deep along the view, `dy` wide.
fn box_view(cx: f32, cy: f32, dx: f32, dy: f32, h: f32) -> Vec<Point3<f32>> {
    let mut pts = Vec::new();
    let step = 0.002;
    let (nx, ny, nz) = (
        (dx / step) as usize,
        (dy / step) as usize,
        (h / step) as usize,
    );
    for j in 0..=ny {
        let y = cy - dy / 2.0 + j as f32 * step;
        for i in 0..=nx {
            let x = cx - dx / 2.0 + i as f32 * step;
            pts.push(Point3::new(x, y, TABLE_Z + h + jitter(pts.len())));
        }
        for k in 0..nz {
            let z = TABLE_Z + k as f32 * step;
            pts.push(Point3::new(cx - dx / 2.0 + jitter(pts.len()), y, z));
        }
    }
    pts
}

/// A can: the top disc and the half of its side towards the camera.
fn can_view(cx: f32, cy: f32, r: f32, h: f32) -> Vec<Point3<f32>> {
    let mut pts = Vec::new();
    let step = 0.002;
    let n = (r / step) as i32;
    for i in -n..=n {
        for j in -n..=n {
            let (x, y) = (i as f32 * step, j as f32 * step);
            if x * x + y * y <= r * r {
                pts.push(Point3::new(cx + x, cy + y, TABLE_Z + h + jitter(pts.len())));
            }
        }
    }
    let around = (std::f32::consts::PI * r / step) as usize;
    for a in 0..=around {
        let phi = std::f32::consts::FRAC_PI_2 + std::f32::consts::PI * a as f32 / around as f32;
        for k in 0..(h / step) as usize {
            let rr = r + jitter(pts.len());
            pts.push(Point3::new(
                cx + rr * phi.cos(),
                cy + rr * phi.sin(),
                TABLE_Z + k as f32 * step,
            ));
        }
    }
    pts
}

fn solve(points: &[Point3<f32>], method: Method) -> GraspOutcome {
    let config = GraspConfig {
        method,
        ..Default::default()
    };
    GraspSolver::new(config).solve(&GraspRequest {
        points,
        table_z_m: Some(TABLE_Z),
    })
}

fn assert_graspable(o: &GraspOutcome, centre: Point3<f32>, tolerance_m: f32) {
    assert!(o.is_graspable(), "{:?}: {}", o.verdict, o.reason);
    let g = o.grasp.unwrap();
    let d = g.points.tcp - centre;
    assert!(
        (d.x * d.x + d.y * d.y).sqrt() < tolerance_m,
        "TCP {} is {:.1} mm from the centre {centre}",
        g.points.tcp,
        (d.x * d.x + d.y * d.y).sqrt() * 1000.0
    );
    assert!(g.opening_m <= 0.069 + 1e-6);
    assert!(g.points.tcp.z > TABLE_Z + 0.005 && g.points.tcp.z < TABLE_Z + 0.2);
    let q = g.pose.rotation;
    assert!((q.norm() - 1.0).abs() < 1e-4);
    // Approach straight down.
    let approach = g.pose.rotation * Vector3::z();
    assert!((approach - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-4);
}

#[test]
fn a_deep_box_seen_from_the_front_takes_the_special_viewpoint_path() {
    // 16 cm along the view, 5 cm across: only the top and the narrow front are visible.
    let pts = box_view(0.75, 0.0, 0.16, 0.05, 0.1);
    for method in [Method::Thesis, Method::Improved] {
        let o = solve(&pts, method);
        assert_eq!(o.path, GraspPath::SpecialViewpoint, "{method:?}: {o:?}");
        assert_graspable(&o, Point3::new(0.75, 0.0, 0.0), 0.01);
        let g = o.grasp.unwrap();
        let axis = g.points.closing_axis().unwrap();
        assert!(
            axis.y.abs() > 0.98,
            "{method:?}: closes across the narrow side, {axis}"
        );
    }
    // The thesis path has no quality score here (table 4.2, note *1).
    assert_eq!(
        solve(&pts, Method::Thesis).grasp.unwrap().thesis_score,
        None
    );
}

#[test]
fn a_box_seen_from_its_long_side_gets_a_surface_grasp_near_its_centre() {
    // 5 cm along the view, 12 cm across: the long face is visible.
    let pts = box_view(0.7, 0.05, 0.05, 0.12, 0.1);
    for method in [Method::Thesis, Method::Improved] {
        let o = solve(&pts, method);
        assert_eq!(
            o.path,
            GraspPath::SurfaceEstimate,
            "{method:?}: {}",
            o.reason
        );
        assert_graspable(&o, Point3::new(0.7, 0.05, 0.0), 0.015);
        let axis = o.grasp.unwrap().points.closing_axis().unwrap();
        assert!(
            axis.x.abs() > 0.98,
            "{method:?}: closes across the 5 cm, {axis}"
        );
    }
    let thesis = solve(&pts, Method::Thesis);
    let score = thesis.grasp.unwrap().thesis_score.expect("a surface score");
    assert!((0.0..1.5).contains(&score), "{score}");
    let (s1, s2) = thesis.surface_steps.unwrap();
    assert!(
        s1.support > 0 && s2.support > 0 && s1.kept > 0,
        "{s1:?} {s2:?}"
    );
}

#[test]
fn a_can_gets_a_surface_grasp_through_its_axis() {
    let pts = can_view(0.65, -0.1, 0.03, 0.11);
    // Algorithm 3 keeps only the direction of the first estimate's closing axis: the jaws
    // move sideways with the surface point chosen, up to about half the radius here.
    for (method, tolerance) in [(Method::Thesis, 0.02), (Method::Improved, 0.006)] {
        let o = solve(&pts, method);
        assert_graspable(&o, Point3::new(0.65, -0.1, 0.0), tolerance);
    }
    assert_eq!(solve(&pts, Method::Thesis).path, GraspPath::SurfaceEstimate);
}

#[test]
fn an_object_wider_than_the_gripper_is_too_wide() {
    let pts = box_view(0.7, 0.0, 0.09, 0.1, 0.08);
    for method in [Method::Thesis, Method::Improved] {
        let o = solve(&pts, method);
        assert_eq!(o.verdict, GraspVerdict::TooWide, "{method:?}: {o:?}");
        assert!(o.reason.contains("wide"), "{}", o.reason);
        assert!(o.grasp.is_none());
    }
}

#[test]
fn a_fin_over_a_finger_is_refused_by_the_collision_check() {
    // A 4 cm × 12 cm box (long side across the view) with a 2 cm fin sticking out 1.8 cm
    // from its top at the back (+x), over where the first estimate puts finger 1.
    let mut pts = box_view(0.7, 0.0, 0.04, 0.12, 0.1);
    let fin: Vec<Point3<f32>> = (0..10)
        .flat_map(|i| (0..10).map(move |j| (i, j)))
        .map(|(i, j)| {
            Point3::new(
                0.72 + i as f32 * 0.0018,
                -0.01 + j as f32 * 0.002,
                TABLE_Z + 0.1,
            )
        })
        .collect();
    pts.extend(&fin);
    // The first estimate's finger 1 would come down on the fin: algorithm 4 refuses it.
    let thesis = solve(&pts, Method::Thesis);
    let first = thesis.first_estimate.unwrap();
    let hit = grasp::evaluation::check_collision_areas(&first, &pts, 0.0025, 0.015, 0.005, 0.002)
        .expect_err("the fin is in finger 1's collision area");
    assert!(fin.contains(&hit.point), "{hit:?}");
    for method in [Method::Thesis, Method::Improved] {
        let o = solve(&pts, method);
        let g = o
            .grasp
            .unwrap_or_else(|| panic!("{method:?}: {}", o.reason));
        // Whatever was chosen, no jaw comes down through the fin.
        let body = GripperBody::new(&GripperGeometry::default(), g.opening_m, 0.0, 0.1);
        assert_eq!(
            body.check_points(&g.pose, &fin, 0),
            None,
            "{method:?}: {g:?}"
        );
    }
}

#[test]
fn empty_tiny_nan_and_flat_clouds_get_clear_verdicts() {
    for method in [Method::Thesis, Method::Improved] {
        let o = solve(&[], method);
        assert_eq!(o.verdict, GraspVerdict::NoCandidate);
        assert!(o.reason.contains("0 finite points"), "{}", o.reason);

        let tiny: Vec<_> = (0..5)
            .map(|i| Point3::new(0.7, i as f32 * 0.001, 0.6))
            .collect();
        let o = solve(&tiny, method);
        assert_eq!(o.verdict, GraspVerdict::NoCandidate);
        assert!(o.reason.contains("5 finite points"), "{}", o.reason);

        let mut nan = box_view(0.7, 0.0, 0.04, 0.08, 0.1);
        let n = nan.len();
        for p in nan.iter_mut().step_by(3) {
            *p = Point3::new(f32::NAN, 0.0, f32::INFINITY);
        }
        let o = solve(&nan, method);
        assert!(o.is_graspable(), "NaN points are skipped: {}", o.reason);
        let all_nan = vec![Point3::new(f32::NAN, f32::NAN, f32::NAN); n];
        let o = solve(&all_nan, method);
        assert_eq!(o.verdict, GraspVerdict::NoCandidate);
        assert!(o.reason.contains("only 0 finite points"), "{}", o.reason);

        // A sheet of paper: nothing reaches above the table's clearance.
        let sheet: Vec<_> = (0..400)
            .map(|i| {
                Point3::new(
                    0.7 + (i % 20) as f32 * 0.002,
                    (i / 20) as f32 * 0.002,
                    TABLE_Z + 0.002,
                )
            })
            .collect();
        let o = solve(&sheet, method);
        assert_eq!(
            o.verdict,
            GraspVerdict::NoCandidate,
            "{method:?}: {}",
            o.reason
        );
        assert!(o.reason.contains("above the table"), "{}", o.reason);

        // A single vertical line: its top is a spot.
        let pole: Vec<_> = (0..100)
            .map(|i| Point3::new(0.7, 0.0, TABLE_Z + i as f32 * 0.001))
            .collect();
        let o = solve(&pole, method);
        assert_eq!(
            o.verdict,
            GraspVerdict::NoCandidate,
            "{method:?}: {}",
            o.reason
        );
    }
}

#[test]
fn an_object_shallower_than_the_grasp_depth_is_cut_at_the_bottom_and_still_answered() {
    // 2.5 cm tall: all of it lies within the jaws' 3 cm reach (eq. 2.4), and eq. 2.15's
    // bottom and top cuts leave no band, so there are no support points: 2.2.3.
    let pts = box_view(0.7, 0.0, 0.04, 0.1, 0.025);
    let thesis = solve(&pts, Method::Thesis);
    assert_eq!(
        thesis.path,
        GraspPath::SpecialViewpoint,
        "{}",
        thesis.reason
    );
    assert!(thesis.is_graspable(), "{}", thesis.reason);
    let improved = solve(&pts, Method::Improved);
    assert!(improved.is_graspable(), "{}", improved.reason);
    for o in [thesis, improved] {
        let g = o.grasp.unwrap();
        // The jaw tips stay clear of the table.
        assert!(g.points.tcp.z >= TABLE_Z + 0.005, "{}", g.points.tcp);
    }
}

#[test]
fn an_oversize_cloud_is_refused_not_truncated() {
    let config = GraspConfig {
        input: grasp::config::InputConfig {
            max_points: 1000,
            ..Default::default()
        },
        ..Default::default()
    };
    let pts = box_view(0.7, 0.0, 0.04, 0.08, 0.1);
    let o = GraspSolver::new(config).solve(&GraspRequest {
        points: &pts,
        table_z_m: None,
    });
    assert_eq!(o.verdict, GraspVerdict::NoCandidate);
    assert!(
        o.reason.contains("more than input.max_points = 1000"),
        "{}",
        o.reason
    );
}

#[test]
fn the_message_carries_the_grasp() {
    let pts = box_view(0.7, 0.05, 0.05, 0.12, 0.1);
    let o = solve(&pts, Method::Improved);
    let m = o.to_message(7, Default::default());
    assert!(m.is_executable());
    assert_eq!(m.track_id, 7);
    assert_eq!(m.verdict(), Some(GraspVerdict::Valid));
    assert!(m.candidates_evaluated >= 1);
    assert!(m.compute_time_ns > 0);
    let g = o.grasp.unwrap();
    assert_eq!(m.finger_tips_m[0], <[f32; 3]>::from(g.points.tip1.coords));
    assert!((0.0..=1.0).contains(&m.quality));
}

#[test]
fn where_the_footprint_search_finds_nothing_the_thesis_candidates_are_tried() {
    // A can, with the footprint search's contact-angle limit so tight that no line across
    // the (noisy) outline passes it: the search finds nothing, and with the fallback the
    // thesis method's grasp is what comes out, checked the same way.
    let points = can_view(0.8, 0.0, 0.03, 0.1);
    let strict = |thesis_fallback| {
        GraspSolver::new(GraspConfig {
            method: Method::Improved,
            improved: grasp::config::ImprovedParams {
                max_contact_angle_deg: 1e-4,
                thesis_fallback,
                ..Default::default()
            },
            ..Default::default()
        })
        .solve(&GraspRequest {
            points: &points,
            table_z_m: Some(TABLE_Z),
        })
    };
    let alone = strict(false);
    assert_eq!(alone.verdict, GraspVerdict::NoCandidate, "{}", alone.reason);
    let thesis = solve(&points, Method::Thesis);
    assert!(
        thesis.is_graspable(),
        "{:?}: {}",
        thesis.verdict,
        thesis.reason
    );
    let with_fallback = strict(true);
    assert_graspable(&with_fallback, Point3::new(0.8, 0.0, TABLE_Z), 0.01);
    assert_eq!(with_fallback.path, thesis.path);
    assert_eq!(
        with_fallback.grasp.unwrap().points.tcp,
        thesis.grasp.unwrap().points.tcp
    );
}

#[test]
fn alternatives_are_further_valid_grasps_after_the_chosen_one() {
    // A 5 cm wide box seen from its long side: many lines across it hold.
    let pts = box_view(0.7, 0.05, 0.05, 0.12, 0.1);
    let request = GraspRequest {
        points: &pts,
        table_z_m: Some(TABLE_Z),
    };
    for method in [Method::Thesis, Method::Improved] {
        let solver = GraspSolver::new(GraspConfig {
            method,
            ..Default::default()
        });
        let first = solver.solve(&request);
        let (outcome, none) = solver.solve_with_alternatives(&request, 0);
        assert!(none.is_empty(), "{method:?}: asked for none");
        assert_eq!(outcome.grasp, first.grasp, "{method:?}");
        let (outcome, alternatives) = solver.solve_with_alternatives(&request, 4);
        assert_eq!(
            outcome.grasp, first.grasp,
            "{method:?}: the chosen grasp is the same"
        );
        assert_eq!(
            outcome.candidates_evaluated, first.candidates_evaluated,
            "{method:?}: counted up to the chosen one"
        );
        assert!(
            !alternatives.is_empty() && alternatives.len() <= 4,
            "{method:?}: {} alternatives",
            alternatives.len()
        );
        let chosen = first.grasp.unwrap();
        for a in &alternatives {
            assert_ne!(
                a.points, chosen.points,
                "{method:?}: an alternative repeats the choice"
            );
            assert!(a.opening_m <= 0.069 + 1e-6);
        }
    }
}
