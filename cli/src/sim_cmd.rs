//! `autodidact sim render` / `sim truth`: one simulated frame, or the true object meshes,
//! written to files in the robot base frame; and `autodidact bench sim`.

use std::path::Path;
use std::time::Instant;

use cloud_io::pcd::Encoding;
use serde::Serialize;
use sim::render::KinectSim;
use sim::scene::{Scene, load_scene};
use sim::truth::{objects_in_base, render_scene, scene_poses};

use crate::latency_stats::percentiles;

fn scene(file: &Path) -> Result<Scene, String> {
    load_scene(file).map_err(|e| e.to_string())
}

/// Renders one frame of `scene_file` and writes it as PCD (with a `label` field when asked).
pub fn render(
    scene_file: &Path,
    out: &Path,
    labels: bool,
    seed: Option<u64>,
    encoding: Encoding,
) -> Result<String, String> {
    let scene = scene(scene_file)?;
    let mut sensor = KinectSim::new(scene.camera.clone(), seed.unwrap_or(scene.seed));
    let frame = render_scene(&mut sensor, &scene, &scene_poses(&scene));
    let mut cloud = frame.cloud;
    if labels {
        cloud = cloud
            .with_labels(frame.labels.iter().map(|&l| u32::from(l)).collect())
            .map_err(|e| e.to_string())?;
    }
    cloud_io::pcd::write(out, &cloud, encoding).map_err(|e| e.to_string())?;
    let s = frame.stats;
    Ok(format!(
        "{}: {}x{} in the base frame, {} valid points (no data: {} empty, {} out of range, {} grazing, {} shadow)",
        out.display(),
        cloud.width,
        cloud.height,
        s.valid,
        s.empty,
        s.out_of_range,
        s.grazing,
        s.shadow
    ))
}

/// Writes the scene's object meshes, at their poses in the base frame, as one PLY.
pub fn truth(scene_file: &Path, out: &Path, ascii: bool) -> Result<String, String> {
    let scene = scene(scene_file)?;
    let mesh = objects_in_base(&scene, &scene_poses(&scene));
    let encoding = if ascii {
        cloud_io::ply::PlyEncoding::Ascii
    } else {
        cloud_io::ply::PlyEncoding::BinaryLittleEndian
    };
    cloud_io::ply::write_mesh(out, &mesh, encoding).map_err(|e| e.to_string())?;
    Ok(format!(
        "{}: {} objects, {} vertices, {} triangles in the base frame",
        out.display(),
        scene.objects.len(),
        mesh.vertices.len(),
        mesh.triangles.len()
    ))
}

/// `bench sim` figures (ms per frame, one thread).
#[derive(Debug, Serialize)]
pub struct SimBench {
    pub scene: String,
    pub triangles: usize,
    pub frames: usize,
    pub frame_p50_ms: f64,
    pub frame_p99_ms: f64,
    pub frame_max_ms: f64,
    pub valid_points: usize,
}

/// Renders `frames` frames of `scene_file` on this thread and reports the time per frame.
pub fn bench(scene_file: &Path, frames: usize) -> Result<SimBench, String> {
    let scene = scene(scene_file)?;
    let poses = scene_poses(&scene);
    let triangles = scene.table.mesh().triangles.len()
        + scene
            .objects
            .iter()
            .map(|o| o.mesh.triangles.len())
            .sum::<usize>();
    let mut sensor = KinectSim::new(scene.camera.clone(), scene.seed);
    let mut times = Vec::with_capacity(frames);
    let mut valid = 0;
    // One frame first: page in the meshes and the image buffers.
    render_scene(&mut sensor, &scene, &poses);
    for _ in 0..frames {
        let start = Instant::now();
        let frame = render_scene(&mut sensor, &scene, &poses);
        times.push(start.elapsed().as_nanos() as u64);
        valid = frame.stats.valid;
    }
    let p = percentiles(&times).ok_or("no frames rendered")?;
    Ok(SimBench {
        scene: scene_file.display().to_string(),
        triangles,
        frames,
        frame_p50_ms: p.p50_us / 1000.0,
        frame_p99_ms: p.p99_us / 1000.0,
        frame_max_ms: p.max_us / 1000.0,
        valid_points: valid,
    })
}
