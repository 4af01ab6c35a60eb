//! `autodidact sim render` / `sim truth`: one simulated frame, or the true object meshes,
//! written to files in the robot base frame; `sim fakenect`: simulated frames as a fakenect
//! recording; and `autodidact bench sim`.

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

/// Records `frames` frames of `scene_file` into `out` in fakenect's format
/// (`capture::fakenect`), timed at `rate` Hz from now.
pub fn fakenect(
    scene_file: &Path,
    frames: usize,
    out: &Path,
    seed: Option<u64>,
    rate: f64,
) -> Result<String, String> {
    if frames == 0 {
        return Err("--frames must be at least 1".into());
    }
    let scene = scene(scene_file)?;
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_err(|e| format!("system clock before 1970: {e}"))?
        .as_secs_f64();
    let summary = capture::fakenect::record_scene(
        &scene,
        seed.unwrap_or(scene.seed),
        frames,
        rate,
        now,
        out,
    )?;
    let c = &scene.camera;
    let mean_valid = summary.valid.iter().sum::<usize>() / summary.valid.len().max(1);
    Ok(format!(
        "{}: {} frames of {} in fakenect's format (INDEX.txt, d-*.pgm raw 11-bit depth, \
         r-*.ppm RGB), {mean_valid} valid depth pixels per frame on average\n\
         replay with [kinect] depth_mode = \"11bit\", fx = {}, fy = {}, cx = {}, cy = {} and \
         FAKENECT_PATH={} LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/fakenect (a capture built \
         with --features autodidact-capture/kinect)",
        out.display(),
        summary.frames,
        scene_file.display(),
        c.fx,
        c.fy,
        c.cx,
        c.cy,
        out.display()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fakenect_writes_a_recording_and_refuses_to_overwrite_one() {
        let scene = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/scenes/table_primitives.toml"
        ));
        let out = std::env::temp_dir().join(format!("adt_cli_fakenect_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let msg = fakenect(scene, 2, &out, Some(1), 30.0).unwrap();
        assert!(
            msg.contains("2 frames") && msg.contains("depth_mode = \"11bit\""),
            "{msg}"
        );
        let records = capture::fakenect::read_recording(&out).unwrap();
        let kinds: String = records.iter().map(|r| r.kind).collect();
        assert_eq!(kinds, "rdrd");
        assert!((records[2].time_s - records[0].time_s - 1.0 / 30.0).abs() < 2e-6);
        let err = fakenect(scene, 1, &out, None, 30.0).unwrap_err();
        assert!(err.contains("already exists"), "{err}");
        assert!(
            fakenect(scene, 0, &out, None, 30.0)
                .unwrap_err()
                .contains("--frames")
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
}
