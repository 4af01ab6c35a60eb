//! Preprocessing 2 (thesis 1.2.6) keeps the tracked object's extent: a YCB cracker box standing
//! on the simulated table, at several places and turns, is measured along 24 horizontal
//! directions (every 15°) in `Perception::full_resolution()` against the truth.
//!
//! **Which truth.** The object's pixels of the frame (`frame.labels`) are what the sensor measured,
//! and their extreme points are noise: the simulated Kinect's axial noise along the camera ray is
//! 2–3 mm σ on the box top at 0.75 m (seen ~60° from its normal) and grows towards grazing, so
//! along a direction the outermost measured pixel lies up to ~1 cm outside the surface it samples.
//! The organized outlier filter removes a few such pixels per frame (mostly a centimetre or more
//! off their surface): against the measured pixels the crop then looks up to ~12 mm narrower on the
//! box top's far side, against the box it is not. So the reference is, per direction, the smaller
//! of the measured pixels' extent and the extent of the same pixels rendered without noise (the
//! surface they sample): the crop must reach it within [`TOLERANCE_M`]. The shortfall against the
//! measured pixels alone, and the excess over the noise-free extent (the noise the filters keep),
//! are printed beside it.
//!
//! (The box's 7.18 cm is its bounding box, reached near its bottom: the scanned mesh is 6.1 cm
//! across within 2 mm of its highest point, 6.6 cm within 1 cm, and the noise-free pixels of
//! the top are ~6 cm across.)
//!
//! Pixels are followed through the chain by their index, carried in the colour (the chain
//! only averages colours), so the crop's points are compared with the same pixels of the
//! truth, the table pixels among them are counted, and injected noise is traced.

use std::path::{Path, PathBuf};

use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, InputFrame, Perception};
use shared_types::PointXYZRGB;
use sim::render::{KinectSim, SimFrame};
use sim::scene::{Scene, parse_scene};
use sim::truth::{render_scene, scene_poses};

/// Largest allowed shortfall of the crop's extent along any direction (m).
const TOLERANCE_M: f32 = 0.002;
/// Largest allowed excess over the noise-free extent (m): the noise the filters leave.
const MAX_EXCESS_M: f32 = 0.012;
/// Where the sensor's noise alone decides (see [`noise_limited`]), the shortfall allowed (m).
const NOISE_LIMITED_M: f32 = 0.005;
/// Table top of the default scene (m).
const TABLE_Z: f32 = 0.5;
/// Object pixels at least this far above the table are measured (m): clear of the chain's
/// table margin (1.5 cm) by more than the noise.
const ABOVE_TABLE_M: f32 = 0.02;

fn mesh_path() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/meshes/ycb_003_cracker_box.obj");
    if p.is_file() {
        Some(p)
    } else {
        eprintln!(
            "skipping: {} not found (the shared data ../shared/data is absent)",
            p.display()
        );
        None
    }
}

/// The default table and camera, the box standing at (x, y) turned by `yaw`.
fn cracker_scene(mesh: &Path, x: f32, y: f32, yaw: f32) -> Scene {
    let text = format!(
        r#"
[[objects]]
name = "cracker_box"
mesh = "{}"
position_m = [{x}, {y}]
yaw_rad = {yaw}
color = [200, 160, 40]
"#,
        mesh.display()
    );
    parse_scene(&text, Path::new("cracker_box.toml")).unwrap()
}

/// (x, y, yaw, sensor seed) of the box.
type Pose = (f32, f32, f32, u64);

/// Two places, a turn every 45° or 90° (the box is not symmetric), a sensor seed each; and
/// three poses from a scan of 150 random ones (x 0.55–0.85 m, y ±0.2 m, any yaw) where the
/// plain neighbour count (`keep_borders = false`) left the crop 2.0–2.5 mm short of the
/// reference (on the grid it was 2.1 mm short at (0.62, −0.10), 270°).
fn poses() -> Vec<Pose> {
    let mut out = Vec::new();
    for (k, (x, y)) in [(0.62, -0.1), (0.78, 0.12)].into_iter().enumerate() {
        // The second place every 90° only: a pose takes 2.5 s in a debug build.
        for j in (0..8).step_by(k + 1) {
            let yaw = (j as f32 * 45.0 + 10.0 * k as f32).to_radians();
            out.push((x, y, yaw, 10 * k as u64 + j as u64 + 1));
        }
    }
    out.extend([
        (0.5954099, -0.09123676, 3.3140836, 218),
        (0.8118974, -0.15670341, 5.69063, 225),
        (0.7948845, 0.18108438, 5.66889, 237),
    ]);
    out
}

/// Poses of the same scan where the crop stays 2.7–4.4 mm short of the reference whatever the
/// filter keeps of the borders: a 3-pixel sliver of a side face seen nearly edge-on (fewer
/// candidates than `min_neighbors`, no surface pixel beside it), and silhouette pixels the
/// noise put more than the radius from every neighbour (a far corner of the top 9 mm off its
/// surface: kept, it would make the box 8 mm too wide there).
fn noise_limited() -> Vec<Pose> {
    vec![
        (0.55246496, 0.17488943, 5.126428, 155),
        (0.64707124, 0.18637507, 0.03310185, 180),
        (0.6757748, -0.15793793, 5.902128, 249),
    ]
}

fn input<'a>(points: &'a [PointXYZRGB], frame: &SimFrame) -> FrameInput<'a> {
    FrameInput {
        points,
        width: frame.cloud.width,
        height: frame.cloud.height,
        frame: InputFrame::Base,
        viewpoint: Some(frame.cloud.viewpoint.translation),
    }
}

/// Along direction `d` (horizontal unit vector), the farthest of `points`.
fn extent_of<'a>(points: impl Iterator<Item = &'a PointXYZRGB>, d: [f32; 2]) -> f32 {
    points.fold(f32::NEG_INFINITY, |m, p| m.max(p.x * d[0] + p.y * d[1]))
}

/// One pose's measurement.
struct Measurement {
    /// Per direction (deg): shortfall against the reference, against the measured pixels,
    /// and excess over the noise-free extent (m).
    directions: Vec<(u32, f32, f32, f32)>,
    object_pixels: usize,
    crop_points: usize,
    /// Crop points that are table pixels near the table's height.
    table_points: usize,
    /// Object pixels the chain dropped, and the median distance of those and of the kept ones
    /// from their noise-free position (m).
    dropped: usize,
    dropped_noise_m: f32,
    kept_noise_m: f32,
    /// Injected noise points, those inside the crop box (so the filters, not the crop, had to
    /// remove them), and those left in the crop.
    injected: usize,
    injected_in_box: usize,
    injected_kept: usize,
    full_resolution_ms: f64,
}

impl Measurement {
    fn worst_shortfall(&self) -> f32 {
        self.directions.iter().map(|d| d.1).fold(f32::MIN, f32::max)
    }
    fn worst_against_pixels(&self) -> f32 {
        self.directions.iter().map(|d| d.2).fold(f32::MIN, f32::max)
    }
    fn worst_excess(&self) -> f32 {
        self.directions.iter().map(|d| d.3).fold(f32::MIN, f32::max)
    }
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

fn dist(a: &PointXYZRGB, b: &PointXYZRGB) -> f32 {
    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt()
}

/// Isolated noise put into `points`: next to every third pixel of the box top's silhouette
/// (the pixel above it in the image, which sees past the top), a point on that pixel's ray
/// 3 cm nearer than the top's edge, or 3 or 5 cm farther (a "flying pixel" between the edge
/// and the background). Returns the pixels changed.
fn inject_noise(
    points: &mut [PointXYZRGB],
    frame: &SimFrame,
    clean: &SimFrame,
    eye: [f32; 3],
    top_z: f32,
) -> Vec<usize> {
    let w = frame.cloud.width as usize;
    let mut changed = Vec::new();
    let mut n = 0usize;
    for i in w..points.len() {
        let c = &clean.cloud.points[i];
        let up = i - w;
        if frame.labels[i] != 1 || !c.is_finite() || c.z < top_z - 0.003 || frame.labels[up] == 1 {
            continue;
        }
        n += 1;
        if !n.is_multiple_of(3) {
            continue;
        }
        let offset = [-0.03, 0.03, 0.05][n / 3 % 3];
        let p = &frame.cloud.points[i];
        let range = dist(p, &PointXYZRGB::new(eye[0], eye[1], eye[2], 0));
        // The ray of pixel `up`: through its noise-free point, or the edge pixel's if it sees
        // nothing.
        let q = if clean.cloud.points[up].is_finite() {
            clean.cloud.points[up]
        } else {
            *c
        };
        let r = [q.x - eye[0], q.y - eye[1], q.z - eye[2]];
        let s = (range + offset) / (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        points[up] = PointXYZRGB::new(eye[0] + r[0] * s, eye[1] + r[1] * s, eye[2] + r[2] * s, 0);
        changed.push(up);
    }
    changed
}

fn measure(scene: &Scene, seed: u64, config: &PerceptionConfig, inject: bool) -> Measurement {
    let poses = scene_poses(scene);
    let mut sensor = KinectSim::new(scene.camera.clone(), seed);
    let first = render_scene(&mut sensor, scene, &poses);
    let frame = render_scene(&mut sensor, scene, &poses);
    let mut quiet = scene.camera.clone();
    quiet.noise = false;
    quiet.quantize = false;
    let clean = render_scene(&mut KinectSim::new(quiet, seed), scene, &poses);
    let top_z = scene.objects[0]
        .mesh_in_base()
        .vertices
        .iter()
        .map(|v| v[2])
        .fold(f32::MIN, f32::max);
    let eye = scene.camera.camera_pose().translation.vector;

    // Each pixel carries its index in the colour.
    let mut points = frame.cloud.points.clone();
    let injected = if inject {
        inject_noise(&mut points, &frame, &clean, eye.into(), top_z)
    } else {
        Vec::new()
    };
    for (i, p) in points.iter_mut().enumerate() {
        p.rgb = i as u32;
    }
    let mut chain = Perception::new(config.clone());
    // The first frame locks the track; the second is cut with the tracker's focus box.
    chain.process(&input(&first.cloud.points, &first)).unwrap();
    let result = chain.process(&input(&points, &frame)).unwrap();
    let crop = chain.full_resolution();
    let mut in_crop = vec![None; points.len()];
    for (k, p) in crop.iter().enumerate() {
        in_crop[p.rgb as usize] = Some(k);
    }

    // The object's pixels well above the table, with a noise-free point.
    let object: Vec<usize> = (0..points.len())
        .filter(|&i| {
            frame.labels[i] == 1
                && frame.cloud.points[i].is_finite()
                && clean.cloud.points[i].is_finite()
                && clean.cloud.points[i].z >= TABLE_Z + ABOVE_TABLE_M
        })
        .collect();
    let directions = (0..24)
        .map(|k| {
            let t = (k as f32 * 15.0).to_radians();
            let d = [t.cos(), t.sin()];
            let measured = extent_of(object.iter().map(|&i| &frame.cloud.points[i]), d);
            let noise_free = extent_of(object.iter().map(|&i| &clean.cloud.points[i]), d);
            let got = extent_of(
                object.iter().filter_map(|&i| in_crop[i]).map(|k| &crop[k]),
                d,
            );
            (
                k * 15,
                measured.min(noise_free) - got,
                measured - got,
                got - noise_free,
            )
        })
        .collect();
    let table_points = crop
        .iter()
        .filter(|p| {
            let i = p.rgb as usize;
            frame.labels[i] == 0
                && !injected.contains(&i)
                && (frame.cloud.points[i].z - TABLE_Z).abs() < 0.005
        })
        .count();
    let noise = |i: usize| dist(&frame.cloud.points[i], &clean.cloud.points[i]);
    let dropped: Vec<usize> = object
        .iter()
        .copied()
        .filter(|&i| in_crop[i].is_none())
        .collect();
    let kept_noise_m = median(
        object
            .iter()
            .copied()
            .filter(|&i| in_crop[i].is_some())
            .map(noise)
            .collect(),
    );
    // The crop box: the tracked cluster's box plus the margin, above the table margin.
    let low = chain.low_resolution();
    let m = config.full_resolution.margin_m;
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in low {
        for (k, v) in [p.x, p.y, p.z].into_iter().enumerate() {
            lo[k] = lo[k].min(v - m);
            hi[k] = hi[k].max(v + m);
        }
    }
    let in_box = |p: &PointXYZRGB| {
        [p.x, p.y, p.z]
            .into_iter()
            .enumerate()
            .all(|(k, v)| (lo[k]..=hi[k]).contains(&v))
            && p.z >= TABLE_Z + config.plane.table_margin_m
    };
    Measurement {
        directions,
        object_pixels: object.len(),
        crop_points: crop.len(),
        table_points,
        dropped: dropped.len(),
        dropped_noise_m: median(dropped.iter().map(|&i| noise(i)).collect()),
        kept_noise_m,
        injected: injected.len(),
        injected_in_box: injected.iter().filter(|&&i| in_box(&points[i])).count(),
        injected_kept: injected.iter().filter(|&&i| in_crop[i].is_some()).count(),
        full_resolution_ms: result.times.full_resolution_ms,
    }
}

fn print(pose: Pose, m: &Measurement) {
    let (x, y, yaw, seed) = pose;
    println!(
        "box at ({x:.2}, {y:.2}) yaw {:3.0}° seed {seed}: shortfall {:4.1} mm (against the \
         measured pixels {:4.1} mm), excess {:4.1} mm; {} object pixels, {} dropped (noise \
         {:.1} mm, kept {:.1} mm); crop {} points, {} table; {:.1} ms",
        yaw.to_degrees(),
        m.worst_shortfall() * 1e3,
        m.worst_against_pixels() * 1e3,
        m.worst_excess() * 1e3,
        m.object_pixels,
        m.dropped,
        m.dropped_noise_m * 1e3,
        m.kept_noise_m * 1e3,
        m.crop_points,
        m.table_points,
        m.full_resolution_ms,
    );
    let row = |f: fn(&(u32, f32, f32, f32)) -> f32| {
        m.directions
            .iter()
            .map(|d| format!("{:5.1}", f(d) * 1e3))
            .collect::<Vec<_>>()
            .join("")
    };
    println!(
        "  deg        {}",
        m.directions
            .iter()
            .map(|d| format!("{:5}", d.0))
            .collect::<String>()
    );
    println!("  shortfall  {}", row(|d| d.1));
    println!("  vs pixels  {}", row(|d| d.2));
    println!("  excess     {}", row(|d| d.3));
}

#[test]
fn the_full_resolution_crop_keeps_the_cracker_box_extent() {
    let Some(mesh) = mesh_path() else { return };
    let config = PerceptionConfig::default();
    let mut failures = Vec::new();
    for pose in poses() {
        let (x, y, yaw, seed) = pose;
        let m = measure(&cracker_scene(&mesh, x, y, yaw), seed, &config, false);
        print(pose, &m);
        if m.worst_shortfall() > TOLERANCE_M {
            failures.push(format!(
                "({x}, {y}) yaw {:.0}°: {:.1} mm short",
                yaw.to_degrees(),
                m.worst_shortfall() * 1e3
            ));
        }
        if m.worst_excess() > MAX_EXCESS_M {
            failures.push(format!(
                "({x}, {y}) yaw {:.0}°: {:.1} mm too wide",
                yaw.to_degrees(),
                m.worst_excess() * 1e3
            ));
        }
        assert!(
            m.table_points * 100 <= m.crop_points,
            "{} of {} crop points are table",
            m.table_points,
            m.crop_points
        );
    }
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn where_the_noise_decides_the_crop_is_short_by_a_few_millimetres_at_most() {
    let Some(mesh) = mesh_path() else { return };
    let config = PerceptionConfig::default();
    for pose in noise_limited() {
        let (x, y, yaw, seed) = pose;
        let m = measure(&cracker_scene(&mesh, x, y, yaw), seed, &config, false);
        print(pose, &m);
        assert!(
            m.worst_shortfall() <= NOISE_LIMITED_M,
            "({x}, {y}) yaw {:.0}°: {:.1} mm short",
            yaw.to_degrees(),
            m.worst_shortfall() * 1e3
        );
    }
}

#[test]
fn isolated_points_near_the_box_are_removed() {
    let Some(mesh) = mesh_path() else { return };
    let config = PerceptionConfig::default();
    let (mut injected, mut in_box, mut kept) = (0, 0, 0);
    for pose in poses().into_iter().step_by(4) {
        let (x, y, yaw, seed) = pose;
        let m = measure(&cracker_scene(&mesh, x, y, yaw), seed, &config, true);
        print(pose, &m);
        injected += m.injected;
        in_box += m.injected_in_box;
        kept += m.injected_kept;
        assert!(m.worst_shortfall() <= TOLERANCE_M);
    }
    println!("{injected} points injected, {in_box} of them in the crop box, {kept} kept");
    assert!(
        in_box >= 20,
        "only {in_box} injected points reached the filters"
    );
    assert_eq!(kept, 0, "isolated points left in the crop");
}
