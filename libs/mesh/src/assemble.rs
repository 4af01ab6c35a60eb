//! The pipeline from a registered object cloud to a watertight mesh.

use std::time::Instant;

use cloud_io::{PointCloud, TriangleMesh};
use nalgebra::{Point3, Vector3};
use serde::Serialize;

use crate::config::{MeshConfig, check};
use crate::topology::{self, Topology};
use crate::{MeshError, cubes, implicit, normals, simplify};

/// What one assembly did, with its figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshReport {
    /// Points handed in.
    pub input_points: usize,
    /// Finite points used.
    pub points: usize,
    /// Points after averaging per cell (`downsample_voxels`).
    pub cell_points: usize,
    /// Of those, dropped as stray (`outlier_spacing_factor`).
    pub outliers: usize,
    /// NaN / infinite points skipped.
    pub skipped_nonfinite: usize,
    /// Grid spacing used (m): `voxel_m`, or coarser for a large cloud.
    pub voxel_m: f32,
    /// Grid nodes per axis.
    pub grid: [usize; 3],
    /// Kernel radius of the implicit function (m).
    pub support_radius_m: f32,
    /// Hole closing distance used (m).
    pub hole_closing_m: f32,
    /// The flat bottom's height (m), with `close_bottom`.
    pub bottom_z_m: Option<f32>,
    /// Normals turned around by the orientation step; of those oriented by the centroid.
    pub flipped_normals: usize,
    pub ambiguous_normals: usize,
    /// Triangles from marching tetrahedra, before simplification.
    pub extracted_triangles: usize,
    /// Small pieces dropped (`min_component_fraction`).
    pub dropped_components: usize,
    /// Edge collapses of the simplification.
    pub collapses: usize,
    /// The result's topology: `topology.is_watertight()` (also in `watertight`).
    pub topology: Topology,
    pub watertight: bool,
    /// Enclosed volume (m³) and area (m²) of the result.
    pub volume_m3: f64,
    pub area_m2: f64,
    /// Axis-aligned bounds of the result (m).
    pub min_m: [f32; 3],
    pub max_m: [f32; 3],
    /// Wall time per stage (ms): normals, field, extraction, simplification, total.
    pub normals_ms: f64,
    pub field_ms: f64,
    pub extract_ms: f64,
    pub simplify_ms: f64,
    pub total_ms: f64,
}

/// The mesh and its report.
#[derive(Debug, Clone)]
pub struct MeshOutput {
    /// Vertices in metres, triangles counter-clockwise seen from outside.
    pub mesh: TriangleMesh,
    pub report: MeshReport,
}

/// Assembles a watertight mesh from a registered object cloud (metres, z up when
/// `close_bottom`). Normals are estimated (k-NN PCA) and oriented outwards. NaN points are
/// skipped and counted. The result may still fail [`Topology::is_watertight`] only for
/// reasons the report shows (it never has in the tests); check `report.watertight`.
pub fn assemble(points: &[Point3<f32>], config: &MeshConfig) -> Result<MeshOutput, MeshError> {
    run(points, None, config)
}

/// [`assemble`] with normals given per point (their direction is kept; they are oriented
/// outwards by the same test as estimated ones). Points or normals that are not finite are
/// skipped together.
pub fn assemble_with_normals(
    points: &[Point3<f32>],
    normals: &[Vector3<f32>],
    config: &MeshConfig,
) -> Result<MeshOutput, MeshError> {
    if normals.len() != points.len() {
        return Err(MeshError::NormalCount {
            points: points.len(),
            normals: normals.len(),
        });
    }
    run(points, Some(normals), config)
}

/// [`assemble`] on a cloud as cloud-io reads it.
pub fn assemble_cloud(cloud: &PointCloud, config: &MeshConfig) -> Result<MeshOutput, MeshError> {
    let points: Vec<Point3<f32>> = cloud
        .points
        .iter()
        .map(|p| Point3::new(p.x, p.y, p.z))
        .collect();
    assemble(&points, config)
}

fn run(
    input: &[Point3<f32>],
    given_normals: Option<&[Vector3<f32>]>,
    config: &MeshConfig,
) -> Result<MeshOutput, MeshError> {
    let start = Instant::now();
    check(config)?;
    if input.is_empty() {
        return Err(MeshError::EmptyCloud);
    }
    let mut points = Vec::with_capacity(input.len());
    let mut given = Vec::new();
    for (i, p) in input.iter().enumerate() {
        let n = given_normals.map(|n| n[i]);
        let finite = p.iter().all(|x| x.is_finite())
            && n.is_none_or(|n| n.iter().all(|x| x.is_finite()) && n.norm() > 0.0);
        if finite {
            points.push([p.x, p.y, p.z]);
            if let Some(n) = n {
                let n = n.normalize();
                given.push([n.x, n.y, n.z]);
            }
        }
    }
    let skipped = input.len() - points.len();
    let finite = points.len();
    if points.len() < config.min_points {
        return Err(MeshError::TooFewPoints {
            finite: points.len(),
            required: config.min_points,
            skipped_nonfinite: skipped,
        });
    }
    if points.len() > config.max_points {
        return Err(MeshError::TooManyPoints {
            points: points.len(),
            limit: config.max_points,
        });
    }

    // Cell averages: fewer points, less noise across the surface.
    let t = Instant::now();
    let cell = config.downsample_voxels * config.voxel_m;
    let (mut points, given, mut weights) = if cell > 0.0 {
        downsample(&points, &given, cell)
    } else {
        let w = vec![1.0; points.len()];
        (points, given, w)
    };
    if points.len() < 4 {
        return Err(MeshError::DegenerateCloud {
            extent_m: extent(&points),
        });
    }

    // Normals (estimated even when given: the spacing sets the kernel's least radius).
    let estimate =
        normals::estimate(&points, config.normal_neighbours).ok_or(MeshError::DegenerateCloud {
            extent_m: extent(&points),
        })?;
    let mut normals = if given_normals.is_some() {
        given
    } else {
        estimate.normals
    };
    let spacing = median(estimate.kth_distance.clone());
    // Stray points: far from their neighbours (they would stretch the grid over empty space).
    let mut outliers = 0;
    if config.outlier_spacing_factor > 0.0 {
        let limit = config.outlier_spacing_factor * spacing;
        let keep: Vec<bool> = estimate.kth_distance.iter().map(|&d| d <= limit).collect();
        outliers = keep.iter().filter(|k| !**k).count();
        if outliers > 0 {
            retain_by(&mut points, &keep);
            retain_by(&mut normals, &keep);
            retain_by(&mut weights, &keep);
        }
    }
    let normals_ms = ms(t);

    let t = Instant::now();
    let field = implicit::build(&points, &weights, &mut normals, spacing, config)?;
    let field_ms = ms(t);

    let t = Instant::now();
    let surface = cubes::extract(&field.grid, &field.values);
    let extracted = surface.triangles.len();
    let mut mesh = topology::to_mesh(&surface.vertices, &surface.triangles);
    let dropped = topology::keep_large_components(&mut mesh, config.min_component_fraction as f64);
    let extract_ms = ms(t);
    if mesh.triangles.is_empty() {
        return Err(MeshError::NoSurface {
            detail: "marching tetrahedra found no triangles".into(),
        });
    }

    let t = Instant::now();
    let mut vertices: Vec<[f64; 3]> = if dropped == 0 {
        surface.vertices
    } else {
        mesh.vertices.iter().map(|v| v.map(f64::from)).collect()
    };
    let mut triangles = std::mem::take(&mut mesh.triangles);
    let stats = simplify::simplify(
        &mut vertices,
        &mut triangles,
        &simplify::Params {
            max_error: config.max_simplify_error_m as f64,
            max_triangles: config.max_triangles,
            min_edge: 0.05 * field.grid.h as f64,
        },
    );
    let mesh = topology::to_mesh(&vertices, &triangles);
    let simplify_ms = ms(t);

    let topo = topology::check(&mesh);
    let (min_m, max_m) = mesh.bounding_box().unwrap_or(([0.0; 3], [0.0; 3]));
    let report = MeshReport {
        input_points: input.len(),
        points: finite,
        cell_points: points.len() + outliers,
        outliers,
        skipped_nonfinite: skipped,
        voxel_m: field.grid.h,
        grid: field.grid.dims,
        support_radius_m: field.support_radius,
        hole_closing_m: field.hole_closing,
        bottom_z_m: field.bottom_z,
        flipped_normals: field.flipped_normals,
        ambiguous_normals: field.ambiguous_normals,
        extracted_triangles: extracted,
        dropped_components: dropped,
        collapses: stats.collapses,
        topology: topo,
        watertight: topo.is_watertight(),
        volume_m3: topology::signed_volume(&mesh),
        area_m2: topology::surface_area(&mesh),
        min_m,
        max_m,
        normals_ms,
        field_ms,
        extract_ms,
        simplify_ms,
        total_ms: ms(start),
    };
    Ok(MeshOutput { mesh, report })
}

/// Averages the points (and normals, if any) per cubic cell of side `cell` (m); the weight
/// of each average is its point count.
fn downsample(
    points: &[[f32; 3]],
    normals: &[[f32; 3]],
    cell: f32,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<f32>) {
    use std::collections::HashMap;
    let mut slot: HashMap<[i32; 3], usize> = HashMap::with_capacity(points.len() / 2);
    let mut sums: Vec<([f64; 3], [f64; 3], u32)> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let key = p.map(|x| (x / cell).floor() as i32);
        let at = *slot.entry(key).or_insert_with(|| {
            sums.push(([0.0; 3], [0.0; 3], 0));
            sums.len() - 1
        });
        let s = &mut sums[at];
        for a in 0..3 {
            s.0[a] += p[a] as f64;
            if let Some(n) = normals.get(i) {
                s.1[a] += n[a] as f64;
            }
        }
        s.2 += 1;
    }
    let mut out_p = Vec::with_capacity(sums.len());
    let mut out_n = Vec::new();
    let mut out_w = Vec::with_capacity(sums.len());
    for (p, n, count) in sums {
        out_p.push(p.map(|x| (x / count as f64) as f32));
        out_w.push(count as f32);
        if !normals.is_empty() {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            // Opposite normals in one cell cancel: keep +z, the orientation step decides.
            out_n.push(if len > 1e-9 {
                n.map(|x| (x / len) as f32)
            } else {
                [0.0, 0.0, 1.0]
            });
        }
    }
    (out_p, out_n, out_w)
}

/// Keeps the items whose `keep` entry is set.
fn retain_by<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut flags = keep.iter();
    v.retain(|_| *flags.next().unwrap_or(&true));
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f32::total_cmp).1
}

fn extent(points: &[[f32; 3]]) -> [f32; 3] {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    [0, 1, 2].map(|a| hi[a] - lo[a])
}
