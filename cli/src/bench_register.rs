//! `autodidact bench register [--views N] [--repeat R] [--seed S] [--json]`: registration
//! time of N simulated Kinect views (default 8) of a can with ribs and a knob turned about
//! a vertical axis 6 mm beside its centre, the true turns off the nominal k·360°/N by up
//! to ±5°; the thesis step and the refinement separately, and how far the worst view is
//! from the truth.

use std::time::Instant;

use cloud_io::TriangleMesh;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reconstruct::geometry::rotation_about;
use reconstruct::{RegistrationConfig, View, register};
use serde::Serialize;
use sim::kinect::KinectConfig;
use sim::render::{KinectSim, RenderItem};
use sim::scene::{Table, TableKind};

/// Milliseconds: median and maximum over the repeats.
#[derive(Debug, Serialize)]
pub struct Span {
    pub p50_ms: f64,
    pub max_ms: f64,
}

fn span(mut v: Vec<f64>) -> Span {
    v.sort_by(f64::total_cmp);
    Span {
        p50_ms: v[v.len() / 2] * 1e3,
        max_ms: v[v.len() - 1] * 1e3,
    }
}

/// The report.
#[derive(Debug, Serialize)]
pub struct RegisterBench {
    pub object: &'static str,
    pub views: usize,
    pub repeat: usize,
    pub points_per_view: usize,
    pub render_ms: f64,
    pub thesis: Span,
    pub refine: Span,
    pub merge: Span,
    pub quality: Span,
    pub total: Span,
    /// The worst view against the truth: rotation (deg) and the shift of its centroid (mm).
    pub refined_error_deg: f64,
    pub refined_error_mm: f64,
    pub thesis_error_deg: f64,
    pub thesis_error_mm: f64,
}

const OBJECT: &str = "can (r 4 cm, 12 cm) with three ribs and a knob";

/// The bench object, in its frame (bottom centre at the origin).
fn object() -> Result<Vec<(TriangleMesh, Isometry3<f32>)>, String> {
    let e = |e: sim::primitives::PrimitiveError| e.to_string();
    let rib = |azimuth_deg: f32, size: [f32; 3], z: f32| {
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), azimuth_deg.to_radians());
        let at = yaw * Vector3::new(0.04 + size[0] / 2.0 - 0.005, 0.0, z);
        sim::primitives::box_mesh(size)
            .map(|m| (m, Isometry3::from_parts(Translation3::from(at), yaw)))
            .map_err(e)
    };
    Ok(vec![
        (
            sim::primitives::cylinder(0.04, 0.12, 48).map_err(e)?,
            Isometry3::identity(),
        ),
        rib(0.0, [0.02, 0.02, 0.10], 0.01)?,
        rib(120.0, [0.017, 0.012, 0.06], 0.03)?,
        rib(240.0, [0.017, 0.016, 0.03], 0.08)?,
        (
            sim::primitives::box_mesh([0.03, 0.02, 0.02]).map_err(e)?,
            Isometry3::translation(-0.01, 0.012, 0.119),
        ),
    ])
}

/// The worst view's rotation error (deg) and centroid shift (mm).
fn worst(
    poses: impl Iterator<Item = Isometry3<f64>>,
    truth: &[Isometry3<f64>],
    clouds: &[Vec<Point3<f32>>],
) -> (f64, f64) {
    let mut w = (0.0f64, 0.0f64);
    for ((p, t), c) in poses.zip(truth).zip(clouds) {
        let centre = Point3::from(
            c.iter()
                .map(|q| q.coords.cast::<f64>())
                .sum::<Vector3<f64>>()
                / c.len().max(1) as f64,
        );
        w.0 = w.0.max((t.inverse() * p).rotation.angle().to_degrees());
        w.1 = w.1.max((p * centre - t * centre).norm() * 1e3);
    }
    w
}

pub fn run(views: usize, repeat: usize, seed: u64) -> Result<RegisterBench, String> {
    if !(2..=72).contains(&views) {
        return Err(format!("--views must be in [2, 72], got {views}"));
    }
    if repeat == 0 {
        return Err("--repeat must be at least 1".into());
    }
    let parts = object()?;
    let camera = KinectConfig::default();
    let table = Table {
        kind: TableKind::Box,
        top_z_m: 0.5,
        center_m: [0.9, 0.0],
        size_m: [1.0, 1.2],
        thickness_m: 0.04,
        color: 0x00b4_a082,
    };
    let table_mesh = table.mesh();
    let base = Isometry3::translation(0.72f32, -0.03, 0.5);
    let pivot = Point3::new(0.715, -0.027, 0.5);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let nominal: Vec<f64> = (0..views)
        .map(|k| (k as f64 * 360.0 / views as f64).to_radians())
        .collect();
    let truth: Vec<f64> = nominal
        .iter()
        .enumerate()
        .map(|(k, a)| {
            if k == 0 {
                *a
            } else {
                a + rng.random_range(-5.0f64..=5.0).to_radians()
            }
        })
        .collect();
    let start = Instant::now();
    let clouds: Vec<Vec<Point3<f32>>> = truth
        .iter()
        .enumerate()
        .map(|(k, &a)| {
            let turn = rotation_about(&pivot, &Vector3::z_axis(), a).cast::<f32>();
            let mut items = vec![RenderItem {
                mesh: &table_mesh,
                pose: Isometry3::identity(),
                label: 0,
                color: table.color,
            }];
            for (mesh, part) in &parts {
                items.push(RenderItem {
                    mesh,
                    pose: turn * base * part,
                    label: 1,
                    color: 0x00c0_4040,
                });
            }
            let frame = KinectSim::new(camera.clone(), seed * 1000 + k as u64).render(&items);
            frame
                .cloud
                .points
                .iter()
                .zip(&frame.labels)
                .filter(|(p, l)| **l == 1 && p.is_finite())
                .map(|(p, _)| Point3::new(p.x, p.y, p.z))
                .collect()
        })
        .collect();
    let render_ms = start.elapsed().as_secs_f64() * 1e3;
    let input: Vec<View> = clouds
        .iter()
        .zip(&nominal)
        .enumerate()
        .map(|(k, (c, &a))| View::new(format!("view {k}"), c.clone(), a))
        .collect();
    let t = camera.translation_m;
    let eye = Point3::new(t[0], t[1], t[2]);
    let config = RegistrationConfig::default();
    let (mut th, mut rf, mut mg, mut ql, mut tot) = (vec![], vec![], vec![], vec![], vec![]);
    let mut last = None;
    for _ in 0..repeat {
        let r = register(&input, &eye, &config).map_err(|e| e.to_string())?;
        th.push(r.timings.thesis_s);
        rf.push(r.timings.refine_s);
        mg.push(r.timings.merge_s);
        ql.push(r.timings.quality_s);
        tot.push(r.timings.total_s);
        last = Some(r);
    }
    let r = last.ok_or("no registration ran")?;
    let true_poses: Vec<Isometry3<f64>> = truth
        .iter()
        .map(|&a| rotation_about(&pivot, &Vector3::z_axis(), -a))
        .collect();
    let (refined_error_deg, refined_error_mm) =
        worst(r.views.iter().map(|v| v.pose), &true_poses, &clouds);
    let (thesis_error_deg, thesis_error_mm) =
        worst(r.views.iter().map(|v| v.thesis_pose), &true_poses, &clouds);
    Ok(RegisterBench {
        object: OBJECT,
        views,
        repeat,
        points_per_view: clouds.iter().map(Vec::len).sum::<usize>() / views,
        render_ms,
        thesis: span(th),
        refine: span(rf),
        merge: span(mg),
        quality: span(ql),
        total: span(tot),
        refined_error_deg,
        refined_error_mm,
        thesis_error_deg,
        thesis_error_mm,
    })
}

pub fn render(r: &RegisterBench) -> String {
    format!(
        "{} simulated views of a {}, {} points each, ±5° turn noise; {} runs (p50 / max ms):\n\
         \x20 thesis 1.2.5   {:7.1} / {:7.1}\n\
         \x20 refinement     {:7.1} / {:7.1}\n\
         \x20 merge          {:7.1} / {:7.1}\n\
         \x20 quality        {:7.1} / {:7.1}\n\
         \x20 total          {:7.1} / {:7.1}\n\
         worst view against the truth: refined {:.2}° {:.2} mm, thesis alone {:.2}° {:.2} mm\n",
        r.views,
        r.object,
        r.points_per_view,
        r.repeat,
        r.thesis.p50_ms,
        r.thesis.max_ms,
        r.refine.p50_ms,
        r.refine.max_ms,
        r.merge.p50_ms,
        r.merge.max_ms,
        r.quality.p50_ms,
        r.quality.max_ms,
        r.total.p50_ms,
        r.total.max_ms,
        r.refined_error_deg,
        r.refined_error_mm,
        r.thesis_error_deg,
        r.thesis_error_mm
    )
}
