//! `autodidact register VIEW... [--angles DEG,...] [--axis x|y|z] --out merged.pcd
//! [--poses poses.json]`: the registration library on view files (PCD or PLY).
//!
//! The views are in one fixed frame (the object turned between them): the robot base frame
//! (`--axis z`, `--camera` where the extrinsics put the camera) or the sensor frame (the
//! camera at the origin, the default; `--axis` the one that is vertical). `--poses` writes
//! a JSON array, one object per view in the order given: `view` (the path as given),
//! `rotation` [x, y, z, w] and `translation` [x, y, z] (m), mapping that view into the
//! first view's frame. `--json` prints the summary as JSON.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3};
use reconstruct::{Axis, Registration, RegistrationConfig, View, nominal_angles, register};
use serde::{Deserialize, Serialize};
use shared_types::PointXYZRGB;
use shared_types::config::{Validate, Validator};

/// What `register` was asked to do.
pub struct RegisterOptions<'a> {
    pub views: &'a [PathBuf],
    /// `--angles` as given: degrees, comma-separated.
    pub angles: Option<&'a str>,
    pub axis: Option<&'a str>,
    /// `--camera X,Y,Z` (m) in the views' frame.
    pub camera: Option<&'a str>,
    pub out: &'a Path,
    pub poses: Option<&'a Path>,
    /// A TOML file with a `[registration]` table.
    pub config: Option<&'a Path>,
    /// The thesis' registration only (no ICP).
    pub thesis_only: bool,
    pub json: bool,
}

/// A file whose `[registration]` table is read; other tables are left to their owners.
#[derive(Debug, Default, Deserialize)]
struct ConfigFile {
    #[serde(default)]
    registration: RegistrationConfig,
}

impl Validate for ConfigFile {
    fn validate(&self, v: &mut Validator) {
        v.section("registration", |v| self.registration.validate(v));
    }
}

/// One entry of `--poses`.
#[derive(Debug, Serialize)]
pub struct PoseEntry {
    pub view: String,
    /// Quaternion [x, y, z, w].
    pub rotation: [f64; 4],
    /// Metres.
    pub translation: [f64; 3],
}

/// One view of the summary.
#[derive(Debug, Serialize)]
pub struct ViewSummary {
    pub view: String,
    pub points: usize,
    pub skipped_non_finite: usize,
    pub nominal_deg: f64,
    pub found_deg: f64,
    pub rms_mm: f64,
    pub inlier_fraction: f64,
    pub thesis_rms_mm: f64,
    pub thesis_inlier_fraction: f64,
    /// How well the joint axis fit constrains this view's turn: its formal standard error
    /// (deg; several times smaller than the true error), `null` without refinement.
    pub angle_sigma_deg: Option<f64>,
    /// Whether the per-view stage replaced the joint axis fit for this view.
    pub per_view_refined: bool,
}

/// The `--json` summary.
#[derive(Debug, Serialize)]
pub struct RegisterSummary {
    pub axis: &'static str,
    pub camera: [f64; 3],
    pub refined: bool,
    /// Thesis 1.2.5: the centroid, `r_opt` and the rotation point.
    pub centroid: [f64; 3],
    pub r_opt: f64,
    pub p_rot: [f64; 3],
    /// The refinement's fitted axis point, if it ran.
    pub axis_point: Option<[f64; 3]>,
    pub views: Vec<ViewSummary>,
    pub merged_points: usize,
    pub out: String,
    pub thesis_ms: f64,
    pub refine_ms: f64,
    pub merge_ms: f64,
    pub quality_ms: f64,
    pub load_ms: f64,
    pub total_ms: f64,
}

fn parse_list(what: &str, text: &str) -> Result<Vec<f64>, String> {
    text.split(',')
        .map(|s| {
            let s = s.trim();
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{what}: {s:?} is not a number"))
        })
        .collect()
}

fn camera(text: Option<&str>) -> Result<Point3<f64>, String> {
    let Some(text) = text else {
        return Ok(Point3::origin());
    };
    match parse_list("--camera", text)?.as_slice() {
        [x, y, z] => Ok(Point3::new(*x, *y, *z)),
        v => Err(format!(
            "--camera: expected X,Y,Z (3 numbers, m), got {} numbers",
            v.len()
        )),
    }
}

fn config(opts: &RegisterOptions<'_>) -> Result<RegistrationConfig, String> {
    let mut c = match opts.config {
        Some(f) => {
            shared_types::config::load::<ConfigFile>(f)
                .map_err(|e| e.to_string())?
                .registration
        }
        None => RegistrationConfig::default(),
    };
    if let Some(a) = opts.axis {
        c.axis = Axis::parse(a).ok_or_else(|| format!("--axis {a}: expected x, y or z"))?;
    }
    if opts.thesis_only {
        c.refine.enabled = false;
    }
    Ok(c)
}

fn pose_entry(view: &str, pose: &Isometry3<f64>) -> PoseEntry {
    let q = pose.rotation.quaternion();
    let t = pose.translation.vector;
    PoseEntry {
        view: view.to_owned(),
        rotation: [q.i, q.j, q.k, q.w],
        translation: [t.x, t.y, t.z],
    }
}

/// The `--poses` array.
pub fn poses_json(r: &Registration) -> Vec<PoseEntry> {
    r.views
        .iter()
        .map(|v| pose_entry(&v.name, &v.pose))
        .collect()
}

/// Registers the views, writes `--out` (binary PCD) and `--poses`; returns the summary.
pub fn run(opts: &RegisterOptions<'_>) -> Result<String, String> {
    let start = std::time::Instant::now();
    let config = config(opts)?;
    let camera = camera(opts.camera)?;
    let degrees = opts.angles.map(|a| parse_list("--angles", a)).transpose()?;
    let radians: Option<Vec<f64>> = degrees.map(|d| d.iter().map(|v| v.to_radians()).collect());
    let angles = nominal_angles(opts.views.len(), radians.as_deref()).map_err(|e| e.to_string())?;
    let mut views = Vec::with_capacity(opts.views.len());
    for (path, angle) in opts.views.iter().zip(angles) {
        let name = path.display().to_string();
        let cloud = cloud_io::read_cloud(path).map_err(|e| format!("view {name}: {e}"))?;
        let points = cloud
            .points
            .iter()
            .map(|p| Point3::new(p.x, p.y, p.z))
            .collect();
        views.push(View::new(name, points, angle));
    }
    let load_ms = start.elapsed().as_secs_f64() * 1e3;
    let r = register(&views, &camera, &config).map_err(|e| e.to_string())?;

    let merged = cloud_io::PointCloud {
        has_color: false,
        ..cloud_io::PointCloud::unorganized(
            r.merged
                .iter()
                .map(|p| PointXYZRGB::new(p.x, p.y, p.z, 0))
                .collect(),
        )
    };
    cloud_io::pcd::write(opts.out, &merged, cloud_io::pcd::Encoding::Binary)
        .map_err(|e| e.to_string())?;
    if let Some(file) = opts.poses {
        let text = serde_json::to_string_pretty(&poses_json(&r)).map_err(|e| e.to_string())?;
        std::fs::write(file, text + "\n")
            .map_err(|e| format!("{}: cannot write: {e}", file.display()))?;
    }
    let summary = RegisterSummary {
        axis: r.axis.name(),
        camera: [camera.x, camera.y, camera.z],
        refined: config.refine.enabled,
        centroid: r.search.centroid.coords.into(),
        r_opt: r.search.r_opt,
        p_rot: r.search.p_rot.coords.into(),
        axis_point: r.axis_fit.as_ref().map(|f| f.point.coords.into()),
        views: r
            .views
            .iter()
            .enumerate()
            .map(|(k, v)| ViewSummary {
                view: v.name.clone(),
                points: v.points,
                skipped_non_finite: v.skipped_non_finite,
                nominal_deg: v.nominal_angle_rad.to_degrees(),
                found_deg: v.angle_rad.to_degrees(),
                rms_mm: v.rms_m * 1e3,
                inlier_fraction: v.inlier_fraction,
                thesis_rms_mm: v.thesis_rms_m * 1e3,
                thesis_inlier_fraction: v.thesis_inlier_fraction,
                angle_sigma_deg: r
                    .axis_fit
                    .as_ref()
                    .map(|f| f.angle_sigma_rad[k].to_degrees())
                    .filter(|s| s.is_finite()),
                per_view_refined: v.refinement.is_some_and(|f| f.kept),
            })
            .collect(),
        merged_points: r.merged.len(),
        out: opts.out.display().to_string(),
        thesis_ms: r.timings.thesis_s * 1e3,
        refine_ms: r.timings.refine_s * 1e3,
        merge_ms: r.timings.merge_s * 1e3,
        quality_ms: r.timings.quality_s * 1e3,
        load_ms,
        total_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    if opts.json {
        return serde_json::to_string_pretty(&summary).map_err(|e| e.to_string());
    }
    Ok(render(&summary))
}

fn render(s: &RegisterSummary) -> String {
    let mut out = format!(
        "thesis 1.2.5: p_rot ({:.4}, {:.4}, {:.4}) m (r_opt {:.4}){}\n",
        s.p_rot[0],
        s.p_rot[1],
        s.p_rot[2],
        s.r_opt,
        match s.axis_point {
            Some(a) => format!(
                ", refined axis through ({:.4}, {:.4}, {:.4}) m",
                a[0], a[1], a[2]
            ),
            None => ", no refinement".into(),
        }
    );
    for v in &s.views {
        out += &format!(
            "  {}: {:8.2}° (nominal {:8.2}°), RMS {:.2} mm, inliers {:.0} % (thesis alone: RMS {:.2} mm, inliers {:.0} %), {} points{}\n",
            v.view,
            v.found_deg,
            v.nominal_deg,
            v.rms_mm,
            v.inlier_fraction * 100.0,
            v.thesis_rms_mm,
            v.thesis_inlier_fraction * 100.0,
            v.points,
            if v.skipped_non_finite > 0 {
                format!(" ({} non-finite skipped)", v.skipped_non_finite)
            } else {
                String::new()
            }
        );
    }
    out += &format!(
        "{}: {} points; {:.0} ms (load {:.0}, thesis {:.0}, refine {:.0}, merge {:.0}, quality {:.0})",
        s.out,
        s.merged_points,
        s.total_ms,
        s.load_ms,
        s.thesis_ms,
        s.refine_ms,
        s.merge_ms,
        s.quality_ms
    );
    out
}
