//! `autodidact grasp IN.pcd`: the grasp solver on one object cloud in the base frame (z up,
//! the table below it).
//!
//! `--json` prints `verdict` ("graspable" / "not_graspable"), `path`, `tcp` [x, y, z],
//! `orientation` [x, y, z, w], `tip1`, `tip2`, `quality`, `compute_ms`, and beside them
//! `reason`, `detail` (the verdict's name), `method`, `opening_m`, `thesis_score`,
//! `candidates_evaluated` and `points`. Grasp fields are `null` when there is no grasp.

use std::path::Path;

use grasp::config::{GraspConfig, Method};
use grasp::solver::{GraspOutcome, GraspRequest, GraspSolver};
use nalgebra::Point3;
use serde::Serialize;
use shared_types::msg::grasp::{GraspPath, GraspVerdict};

/// The JSON report of one solve.
#[derive(Debug, Serialize)]
pub struct GraspReport {
    pub verdict: &'static str,
    pub detail: &'static str,
    pub path: &'static str,
    pub tcp: Option<[f32; 3]>,
    pub orientation: Option<[f32; 4]>,
    pub tip1: Option<[f32; 3]>,
    pub tip2: Option<[f32; 3]>,
    pub quality: Option<f32>,
    pub thesis_score: Option<f32>,
    pub opening_m: Option<f32>,
    pub compute_ms: f64,
    pub candidates_evaluated: usize,
    pub method: &'static str,
    pub points: usize,
    pub reason: String,
}

pub fn verdict_name(v: GraspVerdict) -> &'static str {
    match v {
        GraspVerdict::Valid => "valid",
        GraspVerdict::NoCandidate => "no_candidate",
        GraspVerdict::Collision => "collision",
        GraspVerdict::TooWide => "too_wide",
        GraspVerdict::Unreachable => "unreachable",
        GraspVerdict::LowQuality => "low_quality",
    }
}

pub fn path_name(o: &GraspOutcome) -> &'static str {
    match o.path {
        GraspPath::SurfaceEstimate => "surface",
        GraspPath::SpecialViewpoint => "special_viewpoint",
        // Refused before 2.2.2 chose a path.
        GraspPath::GeometricEstimate | GraspPath::SupportPoints => "none",
    }
}

impl GraspReport {
    pub fn new(o: &GraspOutcome, method: Method, points: usize) -> Self {
        let g = o.grasp.as_ref();
        Self {
            verdict: if o.is_graspable() {
                "graspable"
            } else {
                "not_graspable"
            },
            detail: verdict_name(o.verdict),
            path: path_name(o),
            tcp: g.map(|g| g.points.tcp.coords.into()),
            orientation: g.map(|g| {
                let q = g.pose.rotation;
                [q.i, q.j, q.k, q.w]
            }),
            tip1: g.map(|g| g.points.tip1.coords.into()),
            tip2: g.map(|g| g.points.tip2.coords.into()),
            quality: g.map(|g| g.quality),
            thesis_score: g.and_then(|g| g.thesis_score),
            opening_m: g.map(|g| g.opening_m),
            compute_ms: o.compute_ns as f64 / 1e6,
            candidates_evaluated: o.candidates_evaluated,
            method: method.name(),
            points,
            reason: o.reason.clone(),
        }
    }
}

/// Loads the grasp config (`None`: the defaults) and applies a `--method` override.
pub fn load_config(config: Option<&Path>, method: Option<&str>) -> Result<GraspConfig, String> {
    let mut c: GraspConfig = match config {
        Some(f) => shared_types::config::load(f).map_err(|e| e.to_string())?,
        None => GraspConfig::default(),
    };
    match method {
        None => {}
        Some("thesis") => c.method = Method::Thesis,
        Some("improved") => c.method = Method::Improved,
        Some(other) => return Err(format!("--method {other}: expected thesis or improved")),
    }
    Ok(c)
}

/// Solves for the object in `input`; the JSON report or a text summary.
pub fn grasp(
    input: &Path,
    config: Option<&Path>,
    method: Option<&str>,
    json: bool,
) -> Result<String, String> {
    let config = load_config(config, method)?;
    let cloud = cloud_io::read_cloud(input).map_err(|e| format!("{}: {e}", input.display()))?;
    let points: Vec<Point3<f32>> = cloud
        .points
        .iter()
        .map(|p| Point3::new(p.x, p.y, p.z))
        .collect();
    let method = config.method;
    let outcome = GraspSolver::new(config).solve(&GraspRequest {
        points: &points,
        table_z_m: None,
    });
    let report = GraspReport::new(&outcome, method, points.len());
    if json {
        return serde_json::to_string_pretty(&report).map_err(|e| e.to_string());
    }
    Ok(match (&outcome.grasp, report.tcp) {
        (Some(g), Some(tcp)) => format!(
            "graspable ({} path, {} method): TCP ({:.3}, {:.3}, {:.3}) m, opening {:.1} mm, quality {:.2}, {} candidates, {:.2} ms",
            report.path,
            report.method,
            tcp[0],
            tcp[1],
            tcp[2],
            g.opening_m * 1000.0,
            g.quality,
            report.candidates_evaluated,
            report.compute_ms
        ),
        _ => format!(
            "not graspable ({}): {} ({:.2} ms)",
            report.detail, report.reason, report.compute_ms
        ),
    })
}
