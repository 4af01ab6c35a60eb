//! `autodidact bench mesh`: time of mesh assembly for the merged cloud of 8 views of a 15 cm
//! object, per stage, with the result's quality against the object.
//!
//! The cloud: area-uniform samples of the object (default a closed cylinder, 15 cm tall, 4 cm
//! radius, standing at the origin; or `--object MESH`), kept where one of 8 viewpoints on a
//! ring around it (45° apart, 35° up, 0.8 m away) sees them, so there is no bottom; 1 mm
//! Gaussian noise; exactly `--points` points.

use std::path::Path;

use cloud_io::TriangleMesh;
use mesh::{EvalConfig, MeshConfig, sample, shapes};
use nalgebra::Point3;
use serde::Serialize;

#[derive(Debug, Serialize)]
pub struct Stat {
    pub min: f64,
    pub p50: f64,
    pub max: f64,
}

impl Stat {
    fn of(mut v: Vec<f64>) -> Self {
        v.sort_by(f64::total_cmp);
        Self {
            min: v[0],
            p50: v[v.len() / 2],
            max: v[v.len() - 1],
        }
    }
}

#[derive(Debug, Serialize)]
pub struct BenchMeshReport {
    pub object: String,
    pub points: usize,
    pub repeat: usize,
    pub total_ms: Stat,
    pub normals_ms: Stat,
    pub field_ms: Stat,
    pub extract_ms: Stat,
    pub simplify_ms: Stat,
    pub grid: [usize; 3],
    pub voxel_mm: f32,
    pub extracted_triangles: usize,
    pub triangles: usize,
    pub watertight: bool,
    pub chamfer_mm: f64,
    pub fscore_5mm: f64,
    pub fscore_10mm: f64,
}

pub fn bench_mesh(
    points: usize,
    repeat: usize,
    object: Option<&Path>,
    config: &MeshConfig,
) -> Result<BenchMeshReport, String> {
    if points < 100 {
        return Err(format!("--points {points}: at least 100"));
    }
    let (truth, name): (TriangleMesh, String) = match object {
        Some(p) => (
            cloud_io::read_mesh(p).map_err(|e| e.to_string())?,
            p.display().to_string(),
        ),
        None => (
            shapes::cylinder([0.0, 0.0, 0.0], 0.04, 0.15, 128),
            "cylinder r 40 mm, h 150 mm".into(),
        ),
    };
    let (lo, hi) = truth
        .bounding_box()
        .ok_or_else(|| format!("{name}: no vertices"))?;
    let centre = [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a]));
    let views = sample::ring_viewpoints(centre, 0.8, 35.0, 8, 11.5);
    // Draw more than needed: the views miss the bottom and whatever they cannot see.
    let mut seen = Vec::new();
    let mut draw = points + points / 4;
    for _ in 0..4 {
        seen = sample::sample_visible(&truth, &views, draw, 1, &name).map_err(|e| e.to_string())?;
        if seen.len() >= points {
            break;
        }
        draw *= 2;
    }
    if seen.len() < points {
        return Err(format!("{name}: the views see only {} points", seen.len()));
    }
    seen.truncate(points);
    let cloud: Vec<Point3<f32>> = sample::jitter(&seen, 0.001, 2)
        .into_iter()
        .map(Point3::from)
        .collect();

    let mut runs = Vec::new();
    let mut last = None;
    for _ in 0..repeat.max(1) {
        let out = mesh::assemble(&cloud, config).map_err(|e| e.to_string())?;
        runs.push(out.report.clone());
        last = Some(out);
    }
    let out = last.expect("at least one run");
    let e = mesh::evaluate(
        &out.mesh,
        &truth,
        &EvalConfig {
            samples: 50_000,
            ..EvalConfig::default()
        },
    )
    .map_err(|e| e.to_string())?;
    let stat = |f: fn(&mesh::MeshReport) -> f64| Stat::of(runs.iter().map(f).collect());
    let r = &out.report;
    Ok(BenchMeshReport {
        object: name,
        points,
        repeat: runs.len(),
        total_ms: stat(|r| r.total_ms),
        normals_ms: stat(|r| r.normals_ms),
        field_ms: stat(|r| r.field_ms),
        extract_ms: stat(|r| r.extract_ms),
        simplify_ms: stat(|r| r.simplify_ms),
        grid: r.grid,
        voxel_mm: r.voxel_m * 1000.0,
        extracted_triangles: r.extracted_triangles,
        triangles: r.topology.triangles,
        watertight: r.watertight,
        chamfer_mm: e.chamfer_mm,
        fscore_5mm: e.at(5.0).map_or(0.0, |f| f.fscore),
        fscore_10mm: e.at(10.0).map_or(0.0, |f| f.fscore),
    })
}

pub fn render(r: &BenchMeshReport) -> String {
    let line = |name: &str, s: &Stat| {
        format!(
            "  {name:<10} p50 {:8.1} ms   min {:8.1}   max {:8.1}\n",
            s.p50, s.min, s.max
        )
    };
    let mut out = format!(
        "mesh assembly, {} points of {} (8 views, 1 mm noise), {} runs on one thread:\n",
        r.points, r.object, r.repeat
    );
    out += &line("total", &r.total_ms);
    out += &line("normals", &r.normals_ms);
    out += &line("field", &r.field_ms);
    out += &line("extract", &r.extract_ms);
    out += &line("simplify", &r.simplify_ms);
    out += &format!(
        "  grid {}×{}×{} of {:.1} mm, {} triangles extracted, {} kept, {}\n  against the object: Chamfer {:.3} mm, F@5mm {:.4}, F@10mm {:.4}\n",
        r.grid[0],
        r.grid[1],
        r.grid[2],
        r.voxel_mm,
        r.extracted_triangles,
        r.triangles,
        if r.watertight {
            "watertight"
        } else {
            "NOT watertight"
        },
        r.chamfer_mm,
        r.fscore_5mm,
        r.fscore_10mm
    );
    out
}
