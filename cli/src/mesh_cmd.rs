//! `autodidact mesh IN.pcd --out mesh.ply`: a watertight mesh from a registered object cloud
//! (PCD or PLY points, metres, z up: the unseen bottom is closed flat).
//!
//! `--json` prints `input`, `output`, `points`, `skipped_nonfinite`, `vertices`,
//! `triangles`, `watertight`, `boundary_edges`, `non_manifold_edges`, `components`,
//! `volume_cm3`, `voxel_mm`, `time_ms` and the whole `report` of the assembly.

use std::path::Path;

use mesh::{MeshConfig, MeshReport};
use serde::Serialize;

/// What `--voxel-mm` and friends change in the config.
#[derive(Debug, Default)]
pub struct Overrides {
    pub voxel_mm: Option<f32>,
    pub max_triangles: Option<usize>,
    pub open_bottom: bool,
}

#[derive(Debug, Serialize)]
pub struct MeshSummary {
    pub input: String,
    pub output: String,
    pub points: usize,
    pub skipped_nonfinite: usize,
    pub vertices: usize,
    pub triangles: usize,
    pub watertight: bool,
    pub boundary_edges: usize,
    pub non_manifold_edges: usize,
    pub components: usize,
    pub volume_cm3: f64,
    pub voxel_mm: f32,
    pub time_ms: f64,
    pub report: MeshReport,
}

/// The config: the `[mesh]` table of `config` (default: the built-in defaults), then the
/// command-line overrides, validated.
pub fn load_config(config: Option<&Path>, o: &Overrides) -> Result<MeshConfig, String> {
    let mut c = match config {
        Some(f) => mesh::config::load(f).map_err(|e| e.to_string())?,
        None => MeshConfig::default(),
    };
    if let Some(v) = o.voxel_mm {
        c.voxel_m = v / 1000.0;
    }
    if let Some(t) = o.max_triangles {
        c.max_triangles = t;
    }
    if o.open_bottom {
        c.close_bottom = false;
    }
    let mut v = shared_types::config::Validator::default();
    shared_types::config::Validate::validate(&c, &mut v);
    v.finish(Path::new("mesh options"))
        .map_err(|e| e.to_string())?;
    Ok(c)
}

/// Meshes `input` into `output` (PLY); the JSON summary or one line of text.
pub fn mesh(
    input: &Path,
    output: &Path,
    config: &MeshConfig,
    ascii: bool,
    json: bool,
) -> Result<String, String> {
    let ext = output
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if ext.as_deref() != Some("ply") {
        return Err(format!(
            "{}: the mesh is written as PLY: give --out a .ply name",
            output.display()
        ));
    }
    let cloud = cloud_io::read_cloud(input).map_err(|e| e.to_string())?;
    let out =
        mesh::assemble_cloud(&cloud, config).map_err(|e| format!("{}: {e}", input.display()))?;
    let encoding = if ascii {
        cloud_io::ply::PlyEncoding::Ascii
    } else {
        cloud_io::ply::PlyEncoding::BinaryLittleEndian
    };
    cloud_io::ply::write_mesh(output, &out.mesh, encoding).map_err(|e| e.to_string())?;
    let r = out.report;
    let t = r.topology;
    if !r.watertight {
        eprintln!(
            "warning: {}: the mesh is not watertight: {} boundary, {} non-manifold, {} inconsistently oriented edges, {} degenerate triangles",
            output.display(),
            t.boundary_edges,
            t.non_manifold_edges,
            t.inconsistent_edges,
            t.degenerate_triangles
        );
    }
    let summary = MeshSummary {
        input: input.display().to_string(),
        output: output.display().to_string(),
        points: r.points,
        skipped_nonfinite: r.skipped_nonfinite,
        vertices: t.vertices,
        triangles: t.triangles,
        watertight: r.watertight,
        boundary_edges: t.boundary_edges,
        non_manifold_edges: t.non_manifold_edges,
        components: t.components,
        volume_cm3: r.volume_m3 * 1e6,
        voxel_mm: r.voxel_m * 1000.0,
        time_ms: r.total_ms,
        report: r,
    };
    if json {
        return serde_json::to_string_pretty(&summary).map_err(|e| e.to_string());
    }
    Ok(format!(
        "{}: {} vertices, {} triangles, {}, {} piece(s), {:.1} cm³, from {} points ({} non-finite skipped) on a {:.1} mm grid in {:.0} ms",
        summary.output,
        summary.vertices,
        summary.triangles,
        if summary.watertight {
            "watertight".to_string()
        } else {
            format!("NOT watertight ({} boundary edges)", summary.boundary_edges)
        },
        summary.components,
        summary.volume_cm3,
        summary.points,
        summary.skipped_nonfinite,
        summary.voxel_mm,
        summary.time_ms
    ))
}
