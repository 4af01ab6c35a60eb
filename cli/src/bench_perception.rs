//! `autodidact bench perception`: the perception chain on a recorded 640×480 frame, and in the
//! same run PCL's command-line tools doing the same steps with the same parameters.
//!
//! Ours: every stage timed in-process over `frames` frames (p50 / p99 / max). PCL's: each tool
//! (`pcl_voxel_grid`, `pcl_outlier_removal`, `pcl_mls_smoothing`,
//! `pcl_sac_segmentation_plane`, `pcl_cluster_extraction`) run on the previous tool's output;
//! the compute time each prints (`[done, X ms`) is summed, loading and saving excluded, so
//! process start-up and file I/O do not count against PCL.

use std::path::{Path, PathBuf};
use std::process::Command;

use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, InputFrame, Perception, StageTimes};
use serde::Serialize;

use crate::latency_stats::percentiles;

#[derive(Debug, Serialize)]
pub struct StageFigures {
    pub stage: &'static str,
    pub p50_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
}

#[derive(Debug, Serialize)]
pub struct PclStage {
    pub tool: &'static str,
    pub compute_ms: f64,
    pub points_out: Option<u64>,
}

#[derive(Debug, Serialize)]
pub struct PerceptionBench {
    pub input: String,
    pub frames: usize,
    /// The service's chain (`process`): tracking, and once locked only the pixels that can
    /// see the focus box (fig. 1.9), preprocessing 2 included.
    pub ours: Vec<StageFigures>,
    /// Fraction of the frame's pixels the tracked chain read (median over the frames).
    pub tracked_pixels_fraction: f64,
    /// Every frame read whole (`segment`: no lock, no focus, no preprocessing 2), the same
    /// frames interleaved with the tracked ones.
    pub whole_frame: Vec<StageFigures>,
    pub objects: usize,
    pub pcl: Option<Vec<PclStage>>,
    pub pcl_total_ms: Option<f64>,
    /// PCL's total / our p50 total.
    pub speedup_p50: Option<f64>,
    /// The PCL-equivalent stages of ours (downsample, outliers, smoothing, plane, clusters),
    /// p50 summed, and PCL's total over it.
    pub same_stages_p50_ms: f64,
    pub same_stages_speedup: Option<f64>,
    /// The same five stages reading every frame whole, and PCL's total over them.
    pub whole_frame_same_stages_p50_ms: f64,
    pub whole_frame_same_stages_speedup: Option<f64>,
    /// One read of the frame (every point's coordinates summed where finite), p50 ms: the
    /// least any chain that looks at every point spends, and PCL's total over it, the
    /// largest ratio any implementation could reach.
    pub one_read_p50_ms: f64,
    pub one_read_bound: Option<f64>,
}

type StageTime = fn(&StageTimes) -> f64;

const STAGES: [(&str, StageTime); 10] = [
    ("up (table frame)", |t| t.up_ms),
    ("downsample", |t| t.downsample_ms),
    ("outliers", |t| t.outliers_ms),
    ("smoothing", |t| t.smoothing_ms),
    ("plane", |t| t.plane_ms),
    ("clusters", |t| t.clusters_ms),
    ("splits (ours only)", |t| t.splits_ms),
    ("tracking", |t| t.tracking_ms),
    ("full resolution", |t| t.full_resolution_ms),
    ("total", |t| t.total_ms),
];

pub fn run(input: &Path, frames: usize, with_pcl: bool) -> Result<PerceptionBench, String> {
    let cloud = cloud_io::read_cloud(input).map_err(|e| e.to_string())?;
    let config = PerceptionConfig::default();
    let mut perception = Perception::new(config.clone());
    let mut whole = Perception::new(config.clone());
    let frame = FrameInput {
        points: &cloud.points,
        width: cloud.width,
        height: cloud.height,
        frame: InputFrame::Camera,
        viewpoint: None,
    };
    let mut reads = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = std::time::Instant::now();
        let mut sum = [0.0f32; 3];
        for p in &cloud.points {
            if p.is_finite() {
                sum[0] += p.x;
                sum[1] += p.y;
                sum[2] += p.z;
            }
        }
        std::hint::black_box(sum);
        reads.push(t.elapsed().as_nanos() as u64);
    }
    let one_read_p50_ms = percentiles(&reads).map_or(0.0, |p| p.p50_us / 1e3);
    let mut all = Vec::with_capacity(frames);
    let mut all_whole = Vec::with_capacity(frames);
    let mut fractions = Vec::with_capacity(frames);
    let mut objects = 0;
    // Warm the buffers (and lock).
    perception.process(&frame).map_err(|e| e.to_string())?;
    whole.segment(&frame).map_err(|e| e.to_string())?;
    let mut result = perception::pipeline::FrameResult::default();
    let mut whole_result = perception::pipeline::FrameResult::default();
    for _ in 0..frames {
        // Interleaved: both chains see the machine in the same state.
        whole
            .segment_into(&frame, &mut whole_result)
            .map_err(|e| e.to_string())?;
        all_whole.push(whole_result.times);
        perception
            .process_into(&frame, &mut result)
            .map_err(|e| e.to_string())?;
        objects = result.objects.len();
        fractions.push(result.pixels_read as f64 / cloud.points.len().max(1) as f64);
        all.push(result.times);
    }
    let figures = |all: &[StageTimes]| {
        STAGES
            .iter()
            .map(|(stage, get)| {
                let ns: Vec<u64> = all.iter().map(|t| (get(t) * 1e6) as u64).collect();
                let p = percentiles(&ns).expect("frames > 0");
                StageFigures {
                    stage,
                    p50_ms: p.p50_us / 1e3,
                    p99_ms: p.p99_us / 1e3,
                    max_ms: p.max_us / 1e3,
                }
            })
            .collect::<Vec<_>>()
    };
    let ours = figures(&all);
    let whole_frame = figures(&all_whole);
    fractions.sort_by(f64::total_cmp);
    let tracked_pixels_fraction = fractions.get(fractions.len() / 2).copied().unwrap_or(1.0);
    let pcl = if with_pcl {
        Some(pcl_chain(input, &config)?)
    } else {
        None
    };
    let pcl_total_ms = pcl
        .as_ref()
        .map(|s| s.iter().map(|s| s.compute_ms).sum::<f64>());
    let ours_total = ours.last().map(|s| s.p50_ms).unwrap_or(0.0);
    let same_stages = |figures: &[StageFigures]| {
        figures
            .iter()
            .filter(|s| {
                ["downsample", "outliers", "smoothing", "plane", "clusters"].contains(&s.stage)
            })
            .map(|s| s.p50_ms)
            .sum::<f64>()
    };
    let same_stages_p50_ms = same_stages(&ours);
    let whole_frame_same_stages_p50_ms = same_stages(&whole_frame);
    Ok(PerceptionBench {
        input: input.display().to_string(),
        frames,
        objects,
        speedup_p50: pcl_total_ms.map(|p| p / ours_total),
        same_stages_p50_ms,
        same_stages_speedup: pcl_total_ms.map(|p| p / same_stages_p50_ms),
        whole_frame_same_stages_p50_ms,
        whole_frame_same_stages_speedup: pcl_total_ms.map(|p| p / whole_frame_same_stages_p50_ms),
        tracked_pixels_fraction,
        whole_frame,
        one_read_p50_ms,
        one_read_bound: pcl_total_ms.map(|p| p / one_read_p50_ms),
        pcl_total_ms,
        pcl,
        ours,
    })
}

/// Compute times a PCL tool printed: every `[done, X ms` not on a Loading/Saving line.
fn compute_ms(output: &str) -> (f64, Option<u64>) {
    let mut total = 0.0;
    let mut points = None;
    for line in output.lines() {
        if line.contains("Loading") || line.contains("Saving") {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("[done, ") {
            rest = &rest[i + 7..];
            if let Some(end) = rest.find(" ms") {
                total += rest[..end].trim().parse::<f64>().unwrap_or(0.0);
                let after = &rest[end + 3..];
                points = after
                    .trim_start_matches([' ', ':', ','])
                    .split_whitespace()
                    .next()
                    .and_then(|n| n.parse().ok())
                    .or(points);
            }
        }
    }
    (total, points)
}

fn pcl_chain(input: &Path, c: &PerceptionConfig) -> Result<Vec<PclStage>, String> {
    let dir = std::env::temp_dir().join(format!("adt_bench_pcl_{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let f = |name: &str| -> PathBuf { dir.join(name) };
    let leaf = c.voxel_grid.leaf_m.to_string();
    let radius = c.outliers.radius.clone().unwrap_or_default();
    let r = radius.radius_m;
    let mls_r = c.smoothing.radius_m;
    let steps: Vec<(&'static str, Vec<String>, PathBuf)> = vec![
        (
            "pcl_voxel_grid",
            vec![
                input.display().to_string(),
                f("1.pcd").display().to_string(),
                "-leaf".into(),
                format!("{leaf},{leaf},{leaf}"),
                "-field".into(),
                "z".into(),
                "-fmin".into(),
                "0".into(),
                "-fmax".into(),
                c.workspace.camera_max_depth_m.to_string(),
            ],
            f("1.pcd"),
        ),
        (
            "pcl_outlier_removal",
            vec![
                f("1.pcd").display().to_string(),
                f("2.pcd").display().to_string(),
                "-method".into(),
                "radius".into(),
                "-radius".into(),
                r.to_string(),
                "-min_pts".into(),
                radius.min_neighbors.to_string(),
            ],
            f("2.pcd"),
        ),
        (
            "pcl_mls_smoothing",
            vec![
                f("2.pcd").display().to_string(),
                f("3.pcd").display().to_string(),
                "-radius".into(),
                mls_r.to_string(),
                "-sqr_gauss_param".into(),
                (mls_r * mls_r).to_string(),
                "-polynomial_order".into(),
                "1".into(),
            ],
            f("3.pcd"),
        ),
        (
            "pcl_sac_segmentation_plane",
            vec![
                f("3.pcd").display().to_string(),
                f("4.pcd").display().to_string(),
                "-thresh".into(),
                c.plane.distance_m.to_string(),
                "-max_it".into(),
                c.plane.iterations.to_string(),
                "-neg".into(),
                "1".into(),
            ],
            f("4.pcd"),
        ),
        (
            "pcl_cluster_extraction",
            vec![
                f("4.pcd").display().to_string(),
                f("5.pcd").display().to_string(),
                "-tolerance".into(),
                c.clusters.tolerance_m.to_string(),
                "-min".into(),
                c.clusters.min_points.to_string(),
                "-max".into(),
                c.clusters.max_points.to_string(),
            ],
            f("5.pcd"),
        ),
    ];
    let mut out = Vec::new();
    for (tool, args, _) in &steps {
        let o = Command::new(tool)
            .args(args)
            .output()
            .map_err(|e| format!("{tool}: {e} (install Debian's pcl-tools, or pass --no-pcl)"))?;
        let text =
            String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
        if !o.status.success() {
            return Err(format!("{tool} failed: {text}"));
        }
        let (ms, points) = compute_ms(&text);
        out.push(PclStage {
            tool,
            compute_ms: ms,
            points_out: points,
        });
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(out)
}

pub fn print(b: &PerceptionBench) {
    println!(
        "{}: {} frames on one thread, {} objects",
        b.input, b.frames, b.objects
    );
    println!(
        "  {:<18} {:>29} | {:>29}",
        "",
        "every frame read whole",
        format!(
            "tracked ({:.0} % of the pixels)",
            100.0 * b.tracked_pixels_fraction
        )
    );
    println!(
        "  {:<18} {:>9} {:>9} {:>9} | {:>9} {:>9} {:>9}",
        "stage (ms)", "p50", "p99", "max", "p50", "p99", "max"
    );
    for (w, s) in b.whole_frame.iter().zip(&b.ours) {
        println!(
            "  {:<18} {:>9.2} {:>9.2} {:>9.2} | {:>9.2} {:>9.2} {:>9.2}",
            s.stage, w.p50_ms, w.p99_ms, w.max_ms, s.p50_ms, s.p99_ms, s.max_ms
        );
    }
    if let Some(pcl) = &b.pcl {
        println!("  PCL tools, same parameters (compute time as printed, no I/O):");
        for s in pcl {
            println!(
                "  {:<28} {:>9.2} ms  ({} points out)",
                s.tool,
                s.compute_ms,
                s.points_out.map(|p| p.to_string()).unwrap_or_default()
            );
        }
        println!(
            "  PCL total {:.1} ms; ours tracked, whole chain with preprocessing 2, p50 {:.2} ms: {:.1}x",
            b.pcl_total_ms.unwrap_or(0.0),
            b.ours.last().map(|s| s.p50_ms).unwrap_or(0.0),
            b.speedup_p50.unwrap_or(0.0)
        );
        println!(
            "  the same five stages of ours p50: {:.2} ms reading every frame whole: {:.1}x; {:.2} ms tracked: {:.1}x",
            b.whole_frame_same_stages_p50_ms,
            b.whole_frame_same_stages_speedup.unwrap_or(0.0),
            b.same_stages_p50_ms,
            b.same_stages_speedup.unwrap_or(0.0),
        );
        println!(
            "  one read of the frame p50 {:.2} ms: no chain that reads every point can be more than {:.0}x faster",
            b.one_read_p50_ms,
            b.one_read_bound.unwrap_or(0.0)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcl_compute_times_are_summed_without_io() {
        let out = "> Loading a.pcd [done, 26.7 ms : 307200 points]\n> Computing [done, 11.31 ms : 2711 points]\n> Saving b.pcd [done, 0.8 ms : 2711 points]\n";
        assert_eq!(compute_ms(out), (11.31, Some(2711)));
        let out = "Computing filtered cloud from 9389 points with radius 0.02, min_pts 4 ...[done, 9.3 ms : 9381 points, 8 indices removed]";
        assert_eq!(compute_ms(out), (9.3, Some(9381)));
        assert_eq!(
            compute_ms("[done, 0.42 ms, plane has : 2410 points]").0,
            0.42
        );
    }
}
