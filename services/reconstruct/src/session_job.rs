//! One session folder in, one model folder out (thesis 1.2.4–1.2.6, plus the mesh the thesis
//! left for later): read the manifest the view store wrote, load every view's full- and
//! low-resolution cloud, register them ([`register()`](crate::register())), assemble the
//! watertight mesh ([`mesh::assemble`]), and write the model folder.
//!
//! ```text
//! LIBRARY/models/<session>/
//!   mesh.ply       watertight triangle mesh (binary PLY, metres)
//!   merged.pcd     the registered, merged cloud (binary PCD)
//!   model.json     the record: views, registration quality, dimensions, timings
//! ```
//!
//! Everything is in the base frame of the first view (where the arm held the object then).
//! The folder is written as `models/.<session>.partial/` and renamed into place, so a model
//! folder is complete or absent; a job that finds `model.json` already there returns it
//! without rebuilding (the supervisor may ask again after a restart).

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use cloud_io::PointCloud;
use mesh::{MeshConfig, MeshError};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use shared_types::PointXYZRGB;
use shared_types::session::{MANIFEST_FILE, Manifest, SessionState, model_dir_for};
use thiserror::Error;

use crate::support::{SupportConfig, SupportReport, extend_to_support};
use crate::{RegistrationConfig, RegistrationError, View, register};

/// The record's file name in a model folder.
pub const RECORD_FILE: &str = "model.json";
/// The mesh's and the merged cloud's file names.
pub const MESH_FILE: &str = "mesh.ply";
pub const CLOUD_FILE: &str = "merged.pcd";

/// What a job needs besides the session.
#[derive(Debug, Clone, Default)]
pub struct JobConfig {
    pub registration: RegistrationConfig,
    pub support: SupportConfig,
    pub mesh: MeshConfig,
}

/// Why a session gave no model.
#[derive(Debug, Error)]
pub enum JobError {
    #[error("{}: {what}: {source}", .path.display())]
    Io {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: manifest is not valid: {reason}", .path.display())]
    BadManifest { path: PathBuf, reason: String },
    #[error("{}: not a session folder (expected LIBRARY/sessions/<name>)", .0.display())]
    NotASession(PathBuf),
    #[error("session {session}: {stored} of {total} views stored, nothing to reconstruct yet")]
    Incomplete {
        session: String,
        stored: usize,
        total: u32,
    },
    #[error("session {session}: view {index}: {}: {reason}", .path.display())]
    View {
        session: String,
        index: u32,
        path: PathBuf,
        reason: String,
    },
    #[error("session {session}: registration: {source}")]
    Registration {
        session: String,
        #[source]
        source: RegistrationError,
    },
    #[error("session {session}: mesh assembly: {source}")]
    Mesh {
        session: String,
        #[source]
        source: MeshError,
    },
    #[error("{}: {reason}", .path.display())]
    Write { path: PathBuf, reason: String },
}

/// One view in the record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelView {
    pub index: u32,
    /// The full-resolution file in the session folder.
    pub file: String,
    pub points: usize,
    pub nominal_deg: f64,
    /// The turn relative to view 1 the registration found.
    pub found_deg: f64,
    /// Leave-one-out RMS point-to-plane distance to the other views (mm) and the fraction
    /// of points within 5 mm of them.
    pub rms_mm: f64,
    pub inlier_fraction: f64,
    /// The view's pose into view 1's frame: quaternion [x, y, z, w] and translation (m).
    pub rotation: [f64; 4],
    pub translation: [f64; 3],
}

/// The mesh in the record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelMesh {
    pub vertices: usize,
    pub triangles: usize,
    pub watertight: bool,
    pub volume_cm3: f64,
    pub area_cm2: f64,
}

/// Time of each step (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ModelTimings {
    pub load_ms: f64,
    pub registration_ms: f64,
    pub mesh_ms: f64,
    pub write_ms: f64,
    pub total_ms: f64,
}

/// `model.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelRecord {
    pub session: String,
    /// The session folder the model came from.
    pub session_dir: String,
    pub created_unix_ns: u64,
    /// "base frame at view 1": where the arm held the object when view 1 was taken.
    pub frame: String,
    /// Where the registration started: "arm turns" (each view's pose composed from the
    /// arm's turns about its grasps) or "thesis axis" (thesis 1.2.5: one axis on the camera
    /// ray, the nominal angles), then refined.
    pub start: String,
    pub mesh_file: String,
    pub cloud_file: String,
    pub views: Vec<ModelView>,
    /// Worst leave-one-out RMS (mm) and lowest inlier fraction over the views.
    pub worst_rms_mm: f64,
    pub lowest_inlier_fraction: f64,
    pub merged_points: usize,
    /// The strip between the lowest seen points and the table, filled for the mesh
    /// ([`crate::support`]).
    pub support: SupportReport,
    /// Extent of the mesh along x, y, z of the frame (m), and its bounds.
    pub dimensions_m: [f32; 3],
    pub min_m: [f32; 3],
    pub max_m: [f32; 3],
    pub mesh: ModelMesh,
    pub timings: ModelTimings,
}

/// What a job produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub model_dir: PathBuf,
    pub record: ModelRecord,
    /// The model was already there (nothing rebuilt).
    pub existed: bool,
}

fn io(path: &Path, what: &'static str) -> impl FnOnce(std::io::Error) -> JobError {
    let path = path.to_path_buf();
    move |source| JobError::Io { path, what, source }
}

/// Reads and checks a session's manifest.
pub fn read_manifest(session_dir: &Path) -> Result<Manifest, JobError> {
    let path = session_dir.join(MANIFEST_FILE);
    let text = fs::read_to_string(&path).map_err(io(&path, "read"))?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| JobError::BadManifest {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    if m.state == SessionState::Collecting || m.views.len() < m.views_total as usize {
        return Err(JobError::Incomplete {
            session: m.session,
            stored: m.views.len(),
            total: m.views_total,
        });
    }
    if let Some(bad) = m.camera_position_m.iter().find(|v| !v.is_finite()) {
        return Err(JobError::BadManifest {
            path,
            reason: format!("camera_position_m has {bad}"),
        });
    }
    Ok(m)
}

fn points_of(cloud: &PointCloud) -> Vec<Point3<f32>> {
    cloud
        .points
        .iter()
        .map(|p| Point3::new(p.x, p.y, p.z))
        .collect()
}

/// Each view's step into the previous view's frame from the arm's turn (about the vertical
/// through its grasp), when every view after the first has its turn; view 1's is the
/// identity.
pub fn arm_steps(m: &Manifest, axis: &Unit<Vector3<f64>>) -> Option<Vec<Isometry3<f64>>> {
    let mut steps = vec![Isometry3::identity()];
    for v in m.views.iter().skip(1) {
        let t = v.turn?;
        if !t.angle_rad.is_finite() || !t.about_m.iter().all(|c| c.is_finite()) {
            return None;
        }
        let c = Vector3::from(t.about_m);
        let turn = Translation3::from(c)
            * UnitQuaternion::from_axis_angle(axis, t.angle_rad)
            * Translation3::from(-c);
        // The object turned by `turn`: a point of this view was at turn⁻¹ · p before.
        steps.push(turn.inverse());
    }
    Some(steps)
}

fn load_views(session_dir: &Path, m: &Manifest) -> Result<Vec<View>, JobError> {
    let mut views = Vec::with_capacity(m.views.len());
    for v in &m.views {
        let read = |file: &str| {
            let path = session_dir.join(file);
            cloud_io::read_cloud(&path).map_err(|e| JobError::View {
                session: m.session.clone(),
                index: v.index,
                path,
                reason: e.to_string(),
            })
        };
        let full = read(&v.full)?;
        let low = read(&v.low)?;
        if !v.nominal_angle_rad.is_finite() {
            return Err(JobError::View {
                session: m.session.clone(),
                index: v.index,
                path: session_dir.join(MANIFEST_FILE),
                reason: format!("nominal_angle_rad is {}", v.nominal_angle_rad),
            });
        }
        views.push(
            View::new(
                format!("view {} ({})", v.index, v.full),
                points_of(&full),
                v.nominal_angle_rad,
            )
            .with_low_res(points_of(&low)),
        );
    }
    Ok(views)
}

/// Reads the record of a model folder, if it has a valid one.
pub fn read_record(model_dir: &Path) -> Option<ModelRecord> {
    let text = fs::read_to_string(model_dir.join(RECORD_FILE)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Builds the model of the complete session at `session_dir` (see the module docs), or
/// returns the one already built.
pub fn reconstruct_session(session_dir: &Path, config: &JobConfig) -> Result<Outcome, JobError> {
    let start = Instant::now();
    let model_dir =
        model_dir_for(session_dir).ok_or_else(|| JobError::NotASession(session_dir.into()))?;
    if let Some(record) = read_record(&model_dir) {
        return Ok(Outcome {
            model_dir,
            record,
            existed: true,
        });
    }
    let m = read_manifest(session_dir)?;
    let mut views = load_views(session_dir, &m)?;
    let arm = arm_steps(&m, &config.registration.axis.vector());
    if let Some(steps) = &arm {
        for (v, s) in views.iter_mut().zip(steps).skip(1) {
            v.step_from_previous = Some(*s);
        }
    }
    let load_ms = start.elapsed().as_secs_f64() * 1e3;

    let t = Instant::now();
    let camera = Point3::from(m.camera_position_m);
    let r = register(&views, &camera, &config.registration).map_err(|source| {
        JobError::Registration {
            session: m.session.clone(),
            source,
        }
    })?;
    let registration_ms = t.elapsed().as_secs_f64() * 1e3;

    let t = Instant::now();
    let (mesh_input, support) = match m.views[0].table_plane {
        Some(plane) => extend_to_support(&r.merged, plane, &config.support),
        None => (r.merged.clone(), SupportReport::default()),
    };
    let out = mesh::assemble(&mesh_input, &config.mesh).map_err(|source| JobError::Mesh {
        session: m.session.clone(),
        source,
    })?;
    let mesh_ms = t.elapsed().as_secs_f64() * 1e3;

    let t = Instant::now();
    let name = model_dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let models = model_dir.parent().expect("model_dir_for gives a parent");
    let partial = models.join(format!(".{name}.partial"));
    if partial.exists() {
        fs::remove_dir_all(&partial).map_err(io(&partial, "remove the unfinished folder"))?;
    }
    fs::create_dir_all(&partial).map_err(io(&partial, "create"))?;
    let write_err = |path: PathBuf| {
        move |e: cloud_io::CloudIoError| JobError::Write {
            path,
            reason: e.to_string(),
        }
    };
    let mesh_path = partial.join(MESH_FILE);
    cloud_io::ply::write_mesh(
        &mesh_path,
        &out.mesh,
        cloud_io::ply::PlyEncoding::BinaryLittleEndian,
    )
    .map_err(write_err(mesh_path.clone()))?;
    let merged = PointCloud {
        has_color: false,
        ..PointCloud::unorganized(
            r.merged
                .iter()
                .map(|p| PointXYZRGB::new(p.x, p.y, p.z, 0))
                .collect(),
        )
    };
    let cloud_path = partial.join(CLOUD_FILE);
    cloud_io::pcd::write(&cloud_path, &merged, cloud_io::pcd::Encoding::Binary)
        .map_err(write_err(cloud_path.clone()))?;

    let rep = &out.report;
    let model_views: Vec<ModelView> = m
        .views
        .iter()
        .zip(&r.views)
        .map(|(e, v)| {
            let q: &UnitQuaternion<f64> = &v.pose.rotation;
            let tr = v.pose.translation.vector;
            ModelView {
                index: e.index,
                file: e.full.clone(),
                points: v.points,
                nominal_deg: v.nominal_angle_rad.to_degrees(),
                found_deg: v.angle_rad.to_degrees(),
                rms_mm: v.rms_m * 1e3,
                inlier_fraction: v.inlier_fraction,
                rotation: [q.i, q.j, q.k, q.w],
                translation: [tr.x, tr.y, tr.z],
            }
        })
        .collect();
    let mut record = ModelRecord {
        session: m.session.clone(),
        session_dir: session_dir.display().to_string(),
        created_unix_ns: shared_types::clock::realtime_ns(),
        frame: "base frame at view 1".into(),
        start: if arm.is_some() {
            "arm turns".into()
        } else {
            "thesis axis".into()
        },
        mesh_file: MESH_FILE.into(),
        cloud_file: CLOUD_FILE.into(),
        worst_rms_mm: model_views.iter().map(|v| v.rms_mm).fold(0.0, f64::max),
        lowest_inlier_fraction: model_views
            .iter()
            .skip(1)
            .map(|v| v.inlier_fraction)
            .fold(1.0, f64::min),
        views: model_views,
        merged_points: r.merged.len(),
        support,
        dimensions_m: std::array::from_fn(|i| rep.max_m[i] - rep.min_m[i]),
        min_m: rep.min_m,
        max_m: rep.max_m,
        mesh: ModelMesh {
            vertices: out.mesh.vertices.len(),
            triangles: out.mesh.triangles.len(),
            watertight: rep.watertight,
            volume_cm3: rep.volume_m3 * 1e6,
            area_cm2: rep.area_m2 * 1e4,
        },
        timings: ModelTimings {
            load_ms,
            registration_ms,
            mesh_ms,
            write_ms: 0.0,
            total_ms: 0.0,
        },
    };
    record.timings.write_ms = t.elapsed().as_secs_f64() * 1e3;
    record.timings.total_ms = start.elapsed().as_secs_f64() * 1e3;
    let record_path = partial.join(RECORD_FILE);
    let text = serde_json::to_string_pretty(&record).map_err(|e| JobError::Write {
        path: record_path.clone(),
        reason: e.to_string(),
    })?;
    fs::write(&record_path, text + "\n").map_err(io(&record_path, "write"))?;
    for f in [&mesh_path, &cloud_path, &record_path] {
        fs::File::open(f)
            .and_then(|f| f.sync_all())
            .map_err(io(f, "sync"))?;
    }
    fs::rename(&partial, &model_dir).map_err(io(&model_dir, "rename into place"))?;
    fs::File::open(models)
        .and_then(|d| d.sync_all())
        .map_err(io(models, "sync the folder"))?;
    Ok(Outcome {
        model_dir,
        record,
        existed: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::session::{ArmSnapshot, Turn, ViewEntry};

    fn entry(index: u32, turn: Option<Turn>) -> ViewEntry {
        ViewEntry {
            index,
            nominal_angle_rad: 0.0,
            capture_stamp_ns: 0,
            cloud_sequence: 0,
            stored_unix_ns: 0,
            full: String::new(),
            low: String::new(),
            full_points: 0,
            low_points: 0,
            centroid_m: [0.0; 3],
            arm: ArmSnapshot::default(),
            turn,
            table_plane: None,
        }
    }

    fn manifest(views: Vec<ViewEntry>) -> Manifest {
        Manifest {
            session: "s".into(),
            state: SessionState::Complete,
            views_total: views.len() as u32,
            camera_position_m: [0.0, 0.0, 1.1],
            track_id: 1,
            views,
            reason: String::new(),
            model: String::new(),
            pending_goal: None,
        }
    }

    #[test]
    fn turns_about_different_grasps_compose_into_each_views_pose() {
        let z = Vector3::z_axis();
        let turn = |about: [f64; 3], angle: f64| Turn {
            goal_id: 1,
            about_m: about,
            angle_rad: angle,
        };
        let (a, b) = ([0.45, -0.2, 0.55], [0.46, -0.19, 0.55]);
        let m = manifest(vec![
            entry(1, None),
            entry(2, Some(turn(a, 0.5))),
            entry(3, Some(turn(b, 0.5))),
        ]);
        let steps = arm_steps(&m, &z).unwrap();
        // A point of the object in view 1, moved by both turns, seen in view 3.
        let p1 = Point3::new(0.47, -0.21, 0.6);
        let rot = |c: [f64; 3], p: Point3<f64>| {
            let c = Point3::from(c);
            c + UnitQuaternion::from_axis_angle(&z, 0.5) * (p - c)
        };
        let p3 = rot(b, rot(a, p1));
        let pose3 = steps[0] * steps[1] * steps[2];
        assert!((pose3 * p3 - p1).norm() < 1e-12);
        // A view without its turn: no steps (the thesis axis is used).
        let m = manifest(vec![entry(1, None), entry(2, None)]);
        assert!(arm_steps(&m, &z).is_none());
    }

    #[test]
    fn incomplete_or_broken_sessions_are_refused_with_the_reason() {
        let dir = std::env::temp_dir().join(format!("adt_job_{}", std::process::id()));
        let session = dir.join("sessions").join("s1");
        fs::create_dir_all(&session).unwrap();
        let mut m = manifest(vec![entry(1, None)]);
        m.state = SessionState::Collecting;
        m.views_total = 4;
        fs::write(
            session.join(MANIFEST_FILE),
            serde_json::to_string(&m).unwrap(),
        )
        .unwrap();
        let e = reconstruct_session(&session, &JobConfig::default()).unwrap_err();
        assert!(e.to_string().contains("1 of 4 views"), "{e}");
        fs::write(session.join(MANIFEST_FILE), b"{\"session\": 3}").unwrap();
        let e = reconstruct_session(&session, &JobConfig::default()).unwrap_err();
        assert!(e.to_string().contains("manifest is not valid"), "{e}");
        let mut m = manifest(vec![entry(1, None), entry(2, None)]);
        m.views[0].full = "view_01_full.pcd".into();
        fs::write(
            session.join(MANIFEST_FILE),
            serde_json::to_string(&m).unwrap(),
        )
        .unwrap();
        let e = reconstruct_session(&session, &JobConfig::default()).unwrap_err();
        assert!(
            e.to_string().contains("view 1") && e.to_string().contains("view_01_full.pcd"),
            "{e}"
        );
        assert!(
            !dir.join("models").join("s1").exists(),
            "no model for a failed job"
        );
        let _ = fs::remove_dir_all(&dir);
    }
}
