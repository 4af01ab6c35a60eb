//! `autodidact pictures frame|model`: PNGs of each stage, for people who would rather look
//! than read.
//!
//! `frame FRAME.pcd`: the perception chain and the grasp solver on one camera frame (as
//! `autodidact segment` and `autodidact grasp` run them) → `1-raw.png`, `2-segmented.png`,
//! `3-tracked.png`, `4-grasp.png`. `model MODEL_DIR`: a model folder the reconstruction
//! wrote → `5-views.png` and `5-views-top.png` (every view moved by its registered pose),
//! `6-mesh.png`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Subcommand;
use grasp::gripper_collision::GripperBody;
use grasp::solver::{GraspOutcome, GraspRequest, GraspSolver};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, InputFrame, Perception};
use reconstruct::session_job::{ModelRecord, read_manifest};
use render::colour::{Rgb, label_colour, mix, ramp_between, unpack_rgb};
use render::{Layout, Scene, View};
use serde::Serialize;
use shared_types::PointXYZRGB;

use crate::grasp_cmd::{self, GraspReport};
use crate::segment_cmd::{self, FrameChoice};

/// The gripper's colour in `4-grasp.png`: a magenta nothing else in the pictures has.
pub const GRIPPER: Rgb = [200, 60, 200];
const GRIPPER_EDGE: Rgb = [70, 20, 70];
/// What dimmed points fade towards (the picture's background).
const BACKGROUND: Rgb = [250, 250, 250];
/// The dimmed frame around a highlighted object is drawn this much farther (m): the object's
/// own raw points in it never cover the highlight.
const CONTEXT_PUSH_BACK_M: f32 = 0.02;
const TIP: Rgb = [20, 20, 20];
const MESH: Rgb = [170, 185, 210];

#[derive(Debug, Subcommand)]
pub enum PicturesCmd {
    /// One camera frame: raw cloud, segmented clusters, tracked object, grasp with the
    /// gripper model (1-raw.png … 4-grasp.png in --out).
    Frame {
        /// A camera frame (PCD or PLY), as `autodidact segment` takes it.
        input: PathBuf,
        /// Folder for the pictures (created).
        #[arg(long)]
        out: PathBuf,
        /// Perception config (default: built-in defaults).
        #[arg(long)]
        perception_config: Option<PathBuf>,
        /// Grasp config (default: built-in defaults).
        #[arg(long)]
        grasp_config: Option<PathBuf>,
        /// Frame of the input: auto, camera or base (as for `autodidact segment`).
        #[arg(long, default_value = "auto", value_parser = ["auto", "camera", "base"])]
        frame: String,
        /// View of every picture (default: camera for 1–3, iso for the grasp).
        #[arg(long, value_parser = ["camera", "iso", "top"])]
        view: Option<String>,
        /// Picture size, WIDTHxHEIGHT pixels.
        #[arg(long, default_value = "800x600")]
        size: String,
        /// Print the files written (size, what was drawn) as JSON.
        #[arg(long)]
        json: bool,
    },
    /// A model folder (LIBRARY/models/NAME): registered views (5-views.png, 5-views-top.png)
    /// and the mesh (6-mesh.png).
    Model {
        /// The model folder (mesh.ply, merged.pcd, model.json).
        model: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// The session folder with the views (default: the one model.json names).
        #[arg(long)]
        session: Option<PathBuf>,
        /// Picture size, WIDTHxHEIGHT pixels.
        #[arg(long, default_value = "800x600")]
        size: String,
        #[arg(long)]
        json: bool,
    },
}

/// One picture written.
#[derive(Debug, Serialize)]
struct Written {
    file: String,
    bytes: u64,
    view: &'static str,
    width: u32,
    height: u32,
    points: usize,
    triangles: usize,
    segments: usize,
    render_ms: f64,
    title: String,
}

/// Renders, writes `out/name`, and records it.
struct Writer {
    out: PathBuf,
    size: (u32, u32),
    written: Vec<Written>,
}

impl Writer {
    fn new(out: &Path, size: &str) -> Result<Self, String> {
        let size = parse_size(size)?;
        std::fs::create_dir_all(out)
            .map_err(|e| format!("{}: cannot create the folder: {e}", out.display()))?;
        Ok(Self {
            out: out.to_path_buf(),
            size,
            written: Vec::new(),
        })
    }

    fn layout(&self, title: &str) -> Layout {
        Layout::new(self.size.0, self.size.1, title)
    }

    fn write(
        &mut self,
        name: &str,
        scene: &Scene,
        view: &View,
        layout: &Layout,
    ) -> Result<(), String> {
        let t = Instant::now();
        let (image, drawn) = render::render(scene, view, layout);
        let path = self.out.join(name);
        let description = layout.captions.join("\n");
        let bytes = render::png_file::write(
            &path,
            &image,
            &[
                ("Title", layout.title.as_str()),
                ("Description", description.as_str()),
                ("Software", "autodidact pictures"),
            ],
        )
        .map_err(|e| e.to_string())?;
        self.written.push(Written {
            file: path.display().to_string(),
            bytes,
            view: view_name(view),
            width: image.width,
            height: image.height,
            points: drawn.points,
            triangles: drawn.triangles,
            segments: drawn.segments,
            render_ms: t.elapsed().as_secs_f64() * 1e3,
            title: layout.title.clone(),
        });
        Ok(())
    }

    fn text(&self) -> String {
        self.written
            .iter()
            .map(|w| {
                format!(
                    "{} ({:.0} kB, {} view, {:.0} ms): {}",
                    w.file,
                    w.bytes as f64 / 1e3,
                    w.view,
                    w.render_ms,
                    w.title
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}

fn view_name(v: &View) -> &'static str {
    match v {
        View::Sensor(_) => "camera",
        View::Iso => "iso",
        View::Top => "top",
        View::Orbit { .. } => "orbit",
    }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("--size {s}: expected WIDTHxHEIGHT, each 64..=8192 pixels");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

pub fn run(cmd: PicturesCmd) -> Result<String, String> {
    match cmd {
        PicturesCmd::Frame {
            input,
            out,
            perception_config,
            grasp_config,
            frame,
            view,
            size,
            json,
        } => {
            let frame = match frame.as_str() {
                "camera" => FrameChoice::Camera,
                "base" => FrameChoice::Base,
                _ => FrameChoice::Auto,
            };
            frame_pictures(&FrameOptions {
                input: &input,
                out: &out,
                perception_config: perception_config.as_deref(),
                grasp_config: grasp_config.as_deref(),
                frame,
                view: view.as_deref(),
                size: &size,
                json,
            })
        }
        PicturesCmd::Model {
            model,
            out,
            session,
            size,
            json,
        } => model_pictures(&model, &out, session.as_deref(), &size, json),
    }
}

struct FrameOptions<'a> {
    input: &'a Path,
    out: &'a Path,
    perception_config: Option<&'a Path>,
    grasp_config: Option<&'a Path>,
    frame: FrameChoice,
    view: Option<&'a str>,
    size: &'a str,
    json: bool,
}

#[derive(Debug, Serialize)]
struct TrackedOut {
    label: usize,
    track_id: u32,
    full_resolution_points: usize,
    centroid_m: [f32; 3],
    table_z_m: Option<f32>,
}

#[derive(Debug, Serialize)]
struct FrameReport {
    input: String,
    frame: &'static str,
    points: usize,
    finite_points: usize,
    objects: usize,
    tracked: Option<TrackedOut>,
    grasp: Option<GraspReport>,
    perception_ms: f64,
    pictures: Vec<Written>,
    total_ms: f64,
}

fn p3(p: &PointXYZRGB) -> Point3<f32> {
    Point3::new(p.x, p.y, p.z)
}

/// The `q`-quantile of `values` (sorts them).
fn quantile(values: &mut [f32], q: f32) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f32::total_cmp);
    values[((values.len() - 1) as f32 * q).round() as usize]
}

fn frame_pictures(o: &FrameOptions<'_>) -> Result<String, String> {
    let start = Instant::now();
    parse_size(o.size)?;
    let pcfg: PerceptionConfig = match o.perception_config {
        Some(f) => shared_types::config::load(f).map_err(|e| e.to_string())?,
        None => PerceptionConfig::default(),
    };
    let gcfg = grasp_cmd::load_config(o.grasp_config, None)?;
    let cloud = cloud_io::read_cloud(o.input).map_err(|e| e.to_string())?;
    if cloud.finite_count() == 0 {
        return Err(format!("{}: no finite point to draw", o.input.display()));
    }
    let mut writer = Writer::new(o.out, o.size)?;

    // Perception as `autodidact segment` runs it, with tracking for the full-resolution crop.
    let t = Instant::now();
    let (points, frame_used, sensor_in_input) =
        segment_cmd::perception_input(&cloud, &pcfg, o.frame);
    let mut perception = Perception::new(pcfg);
    let result = perception
        .process(&FrameInput {
            points: &points,
            width: cloud.width,
            height: cloud.height,
            frame: frame_used,
            viewpoint: segment_cmd::viewpoint_of(frame_used, &sensor_in_input),
        })
        .map_err(|e| format!("{}: {e}", o.input.display()))?;
    let mut labels = Vec::new();
    perception.raw_labels(cloud.points.len(), &mut labels);
    let perception_ms = t.elapsed().as_secs_f64() * 1e3;

    // Everything is drawn in the working frame (z up from the table).
    let to_working = result.working_to_input.inverse();
    let raw: Vec<Point3<f32>> = points.iter().map(|p| to_working * p3(p)).collect();
    let sensor = sensor_view(&(to_working * sensor_in_input), &raw);
    let view_for = |default: View| match o.view {
        Some("camera") => sensor,
        Some("iso") => View::Iso,
        Some("top") => View::Top,
        _ => default,
    };
    let frame_name = match frame_used {
        InputFrame::Camera => "camera (z up from the table)",
        InputFrame::Base => "base",
    };

    // 1. The raw cloud: its colours, or depth from the sensor.
    let sensor_at = Point3::from((to_working * sensor_in_input).translation.vector);
    let depth_of = |p: &Point3<f32>| (p - sensor_at).norm();
    let mut depths: Vec<f32> = raw
        .iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .map(depth_of)
        .collect();
    let finite = depths.len();
    let (near, far) = (quantile(&mut depths, 0.02), quantile(&mut depths, 0.98));
    let splat = splat_size(finite);
    let mut scene = Scene::new();
    let colour_of = |i: usize, p: &Point3<f32>| {
        if cloud.has_color {
            unpack_rgb(cloud.points[i].rgb)
        } else {
            ramp_between(far - depth_of(p), 0.0, far - near)
        }
    };
    scene.add_points(
        raw.iter().enumerate().map(|(i, p)| (*p, colour_of(i, p))),
        splat,
    );
    let mut layout = writer.layout("1 raw cloud").caption(format!(
        "{}: {} x {}, {} points with depth, {} frame",
        file_name(o.input),
        cloud.width,
        cloud.height,
        finite,
        frame_name
    ));
    if !cloud.has_color {
        layout = layout
            .legend_entry(ramp_between(1.0, 0.0, 1.0), format!("near {near:.2} m"))
            .legend_entry(ramp_between(0.0, 0.0, 1.0), format!("far {far:.2} m"));
    }
    writer.write("1-raw.png", &scene, &view_for(sensor), &layout)?;

    // 2. Segmented: background grey, each object its label's colour.
    let mut scene = Scene::new();
    scene.add_points(
        raw.iter()
            .zip(&labels)
            .map(|(p, &l)| (*p, label_colour(u32::from(l)))),
        splat,
    );
    let mut layout = writer.layout("2 segmented").caption(format!(
        "{} objects; table {}",
        result.objects.len(),
        match result.table {
            Some(t) => format!(
                "plane n = [{:.2}, {:.2}, {:.2}], d = {:.3} m",
                t.normal.x, t.normal.y, t.normal.z, t.d
            ),
            None => "not found".into(),
        }
    ));
    layout = layout.legend_entry(label_colour(0), "table / background");
    for (k, obj) in result.objects.iter().enumerate() {
        layout = layout.legend_entry(
            label_colour(k as u32 + 1),
            format!("{}: {} points", k + 1, obj.points),
        );
    }
    writer.write("2-segmented.png", &scene, &view_for(sensor), &layout)?;

    // 3. The tracked object's full-resolution crop over the dimmed scene.
    let candidate = result.track.and_then(|t| t.candidate);
    let crop: Vec<Point3<f32>> = perception.full_resolution().iter().map(p3).collect();
    let mut tracked_out = None;
    let mut scene = Scene::new();
    let mut layout = writer.layout("3 tracked object");
    let mut table_z = None;
    if let (Some(i), Some(update)) = (candidate, result.track) {
        let label = i + 1;
        let obj = &result.objects[i];
        let colour = label_colour(label as u32);
        scene.add_points(crop.iter().map(|p| (*p, colour)), splat + 1);
        let (lo, hi) = (Point3::from(obj.bbox_min_m), Point3::from(obj.bbox_max_m));
        let centre = nalgebra::center(&lo, &hi);
        scene.add_wire_box(
            &Isometry3::translation(centre.x, centre.y, centre.z),
            &((hi - lo) * 0.5),
            [20, 20, 20],
        );
        table_z = result.table.map(|plane| {
            let n = plane.normal;
            let [x, y, _] = obj.centroid_m;
            -(plane.d + n.x * x + n.y * y) / n.z
        });
        layout = layout
            .caption(format!(
                "track {}: object {label} of {}, {} full-resolution points, centroid [{:.3}, {:.3}, {:.3}] m",
                update.track_id,
                result.objects.len(),
                crop.len(),
                obj.centroid_m[0],
                obj.centroid_m[1],
                obj.centroid_m[2]
            ))
            .legend_entry(colour, format!("object {label} (crop)"));
        tracked_out = Some(TrackedOut {
            label,
            track_id: update.track_id,
            full_resolution_points: crop.len(),
            centroid_m: obj.centroid_m,
            table_z_m: table_z,
        });
    } else {
        layout = layout.caption("no object tracked: nothing to grasp");
    }
    let dimmed = |l: u16| mix(label_colour(u32::from(l)), BACKGROUND, 0.75);
    scene.add_points_behind(
        raw.iter().zip(&labels).map(|(p, &l)| (*p, dimmed(l))),
        splat,
        CONTEXT_PUSH_BACK_M,
    );
    layout = layout.legend_entry(dimmed(0), "rest of the frame");
    writer.write("3-tracked.png", &scene, &view_for(sensor), &layout)?;

    // 4. The grasp: the object, the scene around it, the PG70 at the grasp pose.
    let mut grasp_report = None;
    let mut grasp_view = View::Iso;
    let mut scene = Scene::new();
    let mut layout = writer.layout("4 grasp");
    if let Some(tracked) = &tracked_out {
        let method = gcfg.method;
        let solver = GraspSolver::new(gcfg);
        let outcome = solver.solve(&GraspRequest {
            points: &crop,
            table_z_m: table_z,
        });
        let colour = label_colour(tracked.label as u32);
        let object_colour = |p: &PointXYZRGB| {
            if cloud.has_color {
                unpack_rgb(p.rgb)
            } else {
                colour
            }
        };
        scene.add_points(
            perception
                .full_resolution()
                .iter()
                .map(|p| (p3(p), object_colour(p))),
            2,
        );
        // Context: the frame's points within 8 cm of the object, above the table.
        let obj = &result.objects[tracked.label - 1];
        let floor = table_z.unwrap_or(obj.bbox_min_m[2]) - 0.02;
        let near_object = |p: &Point3<f32>| {
            p.x >= obj.bbox_min_m[0] - 0.08
                && p.x <= obj.bbox_max_m[0] + 0.08
                && p.y >= obj.bbox_min_m[1] - 0.08
                && p.y <= obj.bbox_max_m[1] + 0.08
                && p.z >= floor
                && p.z <= obj.bbox_max_m[2] + 0.05
        };
        scene.add_points_behind(
            raw.iter()
                .zip(&labels)
                .filter(|(p, _)| near_object(p))
                .map(|(p, &l)| (*p, dimmed(l))),
            2,
            CONTEXT_PUSH_BACK_M,
        );
        layout = add_grasp(&mut scene, layout, &outcome, &solver, method.name());
        if let Some(g) = &outcome.grasp {
            grasp_view = grasp_orbit(&g.pose, &sensor_at);
        }
        grasp_report = Some(GraspReport::new(&outcome, method, crop.len()));
    } else {
        layout = layout.caption("not graspable: no object tracked");
        scene.add_points(
            raw.iter().zip(&labels).map(|(p, &l)| (*p, dimmed(l))),
            splat,
        );
    }
    writer.write("4-grasp.png", &scene, &view_for(grasp_view), &layout)?;

    let report = FrameReport {
        input: o.input.display().to_string(),
        frame: frame_name,
        points: cloud.points.len(),
        finite_points: finite,
        objects: result.objects.len(),
        tracked: tracked_out,
        grasp: grasp_report,
        perception_ms,
        total_ms: start.elapsed().as_secs_f64() * 1e3,
        pictures: std::mem::take(&mut writer.written),
    };
    if o.json {
        return serde_json::to_string_pretty(&report).map_err(|e| e.to_string());
    }
    writer.written = report.pictures;
    Ok(writer.text())
}

/// The gripper at the grasp (palm and jaws as the collision check models them, opened to
/// the grasp's width), the finger tips and the TCP frame; or why there is no grasp.
fn add_grasp(
    scene: &mut Scene,
    layout: Layout,
    outcome: &GraspOutcome,
    solver: &GraspSolver,
    method: &str,
) -> Layout {
    let Some(g) = &outcome.grasp else {
        return layout
            .caption(format!(
                "NOT GRASPABLE ({}): {}",
                grasp_cmd::verdict_name(outcome.verdict),
                outcome.reason
            ))
            // No times in a picture: the same frame gives the same bytes.
            .caption(format!(
                "{method} method, {} candidates",
                outcome.candidates_evaluated
            ));
    };
    let body = GripperBody::new(&solver.config().gripper, g.opening_m, 0.0, 0.0);
    for (_, centre, cuboid) in body.parts() {
        let h = cuboid.half_extents;
        let pose = g.pose * Translation3::from(centre);
        scene.add_box(
            &pose,
            &Vector3::new(h.x, h.y, h.z),
            GRIPPER,
            Some(GRIPPER_EDGE),
        );
    }
    for tip in [g.points.tip1, g.points.tip2] {
        scene.add_marker(tip, 0.012, TIP);
    }
    let tcp = Isometry3::from_parts(Translation3::from(g.points.tcp.coords), g.pose.rotation);
    scene.add_axes(&tcp, 0.04, 2);
    let t = g.points.tcp;
    layout
        .caption(format!(
            "graspable ({} path, {method} method): opening {:.1} mm, quality {:.2}",
            grasp_cmd::path_name(outcome),
            g.opening_m * 1e3,
            g.quality,
        ))
        .caption(format!(
            "TCP [{:.3}, {:.3}, {:.3}] m; axes x red, y green (closing), z blue (approach)",
            t.x, t.y, t.z
        ))
        .legend_entry(GRIPPER, "PG70 palm and jaws")
        .legend_entry(TIP, "finger tips")
}

/// A view from the sensor's side, along the jaws' width (gripper x) turned by 25°, 20° from
/// above (higher, the palm hides the jaws): both jaws beside the object, the seen side of the object towards the eye.
fn grasp_orbit(pose: &Isometry3<f32>, sensor_at: &Point3<f32>) -> View {
    let x = pose.rotation * Vector3::x();
    let to_sensor = sensor_at - pose.translation.vector;
    let along = if x.xy().dot(&to_sensor.coords.xy()) >= 0.0 {
        x
    } else {
        -x
    };
    if along.xy().norm() < 1e-3 {
        return View::Iso;
    }
    View::Orbit {
        azimuth_deg: along.y.atan2(along.x).to_degrees() + 25.0,
        elevation_deg: 20.0,
    }
}

/// Splat size for a cloud of `n` points in an 800 × 600 picture: dense frames need no gaps
/// filled, sparse clouds need bigger dots to read.
fn splat_size(n: usize) -> u8 {
    if n > 100_000 { 2 } else { 3 }
}

/// The sensor view, or the three-quarter view when the pose is not finite (a zero VIEWPOINT
/// quaternion) or does not face the points.
fn sensor_view(pose: &Isometry3<f32>, points: &[Point3<f32>]) -> View {
    if !(pose.rotation.coords.iter().all(|v| v.is_finite())
        && pose.translation.vector.iter().all(|v| v.is_finite()))
    {
        return View::Iso;
    }
    // A VIEWPOINT that does not look at the cloud (PCL writes `0 0 0 0 1 0 0` for some
    // camera-frame files): most points behind the "sensor".
    let inv = pose.inverse();
    let (front, total) = points
        .iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .fold((0usize, 0usize), |(f, t), p| {
            (f + usize::from((inv * p).z > render::camera::NEAR_M), t + 1)
        });
    if 2 * front < total {
        View::Iso
    } else {
        View::Sensor(*pose)
    }
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

#[derive(Debug, Serialize)]
struct ModelReport {
    model: String,
    session: Option<String>,
    views: usize,
    view_points: usize,
    mesh_triangles: usize,
    pictures: Vec<Written>,
    total_ms: f64,
}

fn model_pictures(
    model: &Path,
    out: &Path,
    session: Option<&Path>,
    size: &str,
    json: bool,
) -> Result<String, String> {
    let start = Instant::now();
    parse_size(size)?;
    let record_path = model.join("model.json");
    let text = std::fs::read_to_string(&record_path).map_err(|e| {
        format!(
            "{}: cannot read the model record: {e}",
            record_path.display()
        )
    })?;
    let record: ModelRecord = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a model record: {e}", record_path.display()))?;
    let mesh_path = model.join(&record.mesh_file);
    let mesh = cloud_io::read_mesh(&mesh_path).map_err(|e| e.to_string())?;
    let mut writer = Writer::new(out, size)?;

    // The session: given, else the one the record names (the views' own files).
    let session_dir = match session {
        Some(s) => Some(s.to_path_buf()),
        None => Some(PathBuf::from(&record.session_dir))
            .filter(|d| d.join(shared_types::session::MANIFEST_FILE).is_file()),
    };
    let mut scene = Scene::new();
    let mut layout;
    let mut view_points = 0;
    if let Some(dir) = &session_dir {
        let manifest = read_manifest(dir).map_err(|e| e.to_string())?;
        layout = writer.layout(format!("5 registered views: {}", record.session).as_str()).caption(format!(
            "{} views moved into view 1's frame ({} start); worst RMS {:.2} mm, lowest inlier fraction {:.2}",
            record.views.len(),
            record.start,
            record.worst_rms_mm,
            record.lowest_inlier_fraction
        ));
        for (k, v) in record.views.iter().enumerate() {
            if !manifest.views.iter().any(|e| e.full == v.file) {
                return Err(format!(
                    "{}: view {} ({}) is not in the session {}",
                    record_path.display(),
                    v.index,
                    v.file,
                    dir.display()
                ));
            }
            let path = dir.join(&v.file);
            let cloud = cloud_io::read_cloud(&path).map_err(|e| e.to_string())?;
            let pose = view_pose(v.rotation, v.translation).ok_or_else(|| {
                format!(
                    "{}: view {} has a pose that is not a rotation and translation",
                    record_path.display(),
                    v.index
                )
            })?;
            let colour = label_colour(k as u32 + 1);
            let n = scene.add_points(cloud.points.iter().map(|p| (pose * p3(p), colour)), 2);
            view_points += n;
            layout = layout.legend_entry(
                colour,
                format!("view {} ({:.0} deg, {n} points)", v.index, v.found_deg),
            );
        }
    } else {
        // No session: the merged cloud by height.
        let path = model.join(&record.cloud_file);
        let cloud = cloud_io::read_cloud(&path).map_err(|e| e.to_string())?;
        let pts: Vec<Point3<f32>> = cloud.points.iter().map(p3).collect();
        let (lo, hi) =
            render::camera::bounds(pts.iter()).unwrap_or((Point3::origin(), Point3::origin()));
        view_points = scene.add_points(pts.iter().map(|p| (*p, ramp_between(p.z, lo.z, hi.z))), 2);
        layout = writer
            .layout(format!("5 merged views: {}", record.session).as_str())
            .caption(format!(
                "session folder {} not found: the merged cloud ({view_points} points) by height",
                record.session_dir
            ))
            .legend_entry(ramp_between(0.0, 0.0, 1.0), format!("z {:.3} m", lo.z))
            .legend_entry(ramp_between(1.0, 0.0, 1.0), format!("z {:.3} m", hi.z));
    }
    writer.write("5-views.png", &scene, &View::Iso, &layout)?;
    writer.write("5-views-top.png", &scene, &View::Top, &layout)?;

    let mut scene = Scene::new();
    // Outlines only where they do not cover the faces.
    let edges = (mesh.triangles.len() <= 3000).then_some([60, 70, 90]);
    let triangles = scene.add_mesh(&mesh.vertices, &mesh.triangles, MESH, edges);
    let d = record.dimensions_m;
    let layout = writer
        .layout(format!("6 mesh: {}", record.session).as_str())
        .caption(format!(
            "{} triangles, {}, {:.0} x {:.0} x {:.0} mm, {:.0} cm3",
            triangles,
            if record.mesh.watertight {
                "watertight"
            } else {
                "not watertight"
            },
            d[0] * 1e3,
            d[1] * 1e3,
            d[2] * 1e3,
            record.mesh.volume_cm3
        ));
    writer.write("6-mesh.png", &scene, &View::Iso, &layout)?;

    let report = ModelReport {
        model: model.display().to_string(),
        session: session_dir.map(|d| d.display().to_string()),
        views: record.views.len(),
        view_points,
        mesh_triangles: triangles,
        total_ms: start.elapsed().as_secs_f64() * 1e3,
        pictures: std::mem::take(&mut writer.written),
    };
    if json {
        return serde_json::to_string_pretty(&report).map_err(|e| e.to_string());
    }
    writer.written = report.pictures;
    Ok(writer.text())
}

/// A view's pose into view 1's frame from model.json's quaternion [x, y, z, w] and
/// translation; `None` unless finite with a non-zero quaternion.
fn view_pose(q: [f64; 4], t: [f64; 3]) -> Option<Isometry3<f32>> {
    if !q.iter().chain(&t).all(|v| v.is_finite()) {
        return None;
    }
    let q = Quaternion::new(q[3], q[0], q[1], q[2]);
    if q.norm() < 1e-9 {
        return None;
    }
    let r = UnitQuaternion::from_quaternion(q).cast::<f32>();
    Some(Isometry3::from_parts(
        Translation3::new(t[0] as f32, t[1] as f32, t[2] as f32),
        r,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_poses_are_checked() {
        assert_eq!(parse_size("640x480"), Ok((640, 480)));
        assert!(parse_size("640").is_err());
        assert!(parse_size("10x10").unwrap_err().contains("WIDTHxHEIGHT"));
        assert!(view_pose([0.0; 4], [0.0; 3]).is_none());
        assert!(view_pose([0.0, 0.0, 0.0, f64::NAN], [0.0; 3]).is_none());
        let p = view_pose([0.0, 0.0, 0.0, 2.0], [1.0, 2.0, 3.0]).unwrap();
        assert_eq!(p * Point3::origin(), Point3::new(1.0, 2.0, 3.0));
    }
}
