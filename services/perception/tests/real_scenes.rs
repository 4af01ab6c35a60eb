//! Segmentation of real recorded Kinect scenes against their ground truth (test tier 2).
//!
//! mOSD scenes: labels 0 = invalid, 1–9 = table, 10·k + j = part j of object k (README of
//! the shared data). Every object must come out as its own cluster with IoU ≥ 0.5, with at
//! most one spurious cluster per scene.

use std::collections::HashMap;
use std::path::PathBuf;

use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, InputFrame, Perception};

fn data(file: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("AUTODIDACT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        });
    let path = dir.join(file);
    if path.is_file() {
        Some(path)
    } else {
        eprintln!(
            "skipping: {} not found (set AUTODIDACT_DATA_DIR)",
            path.display()
        );
        None
    }
}

/// Per ground-truth object its best IoU; spurious clusters; clusters found.
type Score = (Vec<(u32, f64)>, usize, usize);

fn score(file: &str) -> Option<Score> {
    let path = data(file)?;
    let cloud = cloud_io::pcd::read(&path).unwrap();
    let truth = cloud.labels.clone().expect("mOSD files carry labels");
    let mut p = Perception::new(PerceptionConfig::default());
    let result = p
        .segment(&FrameInput {
            points: &cloud.points,
            width: cloud.width,
            height: cloud.height,
            frame: InputFrame::Camera,
            viewpoint: None,
        })
        .unwrap();
    let mut labels = Vec::new();
    p.raw_labels(cloud.points.len(), &mut labels);
    // Overlaps between ground-truth objects and clusters.
    let mut gt_size: HashMap<u32, usize> = HashMap::new();
    let mut pred_size: HashMap<u16, usize> = HashMap::new();
    let mut both: HashMap<(u32, u16), usize> = HashMap::new();
    for (t, &l) in truth.iter().zip(&labels) {
        let object = if *t >= 20 { t / 10 } else { 0 };
        if object > 0 {
            *gt_size.entry(object).or_default() += 1;
        }
        if l > 0 {
            *pred_size.entry(l).or_default() += 1;
            if object > 0 {
                *both.entry((object, l)).or_default() += 1;
            }
        }
    }
    let mut ious: Vec<(u32, f64)> = gt_size
        .iter()
        .map(|(&g, &gs)| {
            let best = pred_size
                .iter()
                .map(|(&k, &ks)| {
                    let inter = both.get(&(g, k)).copied().unwrap_or(0);
                    inter as f64 / (gs + ks - inter) as f64
                })
                .fold(0.0, f64::max);
            (g, best)
        })
        .collect();
    ious.sort_by_key(|(g, _)| *g);
    let spurious = pred_size
        .iter()
        .filter(|(k, ks)| {
            let on_objects: usize = gt_size
                .keys()
                .map(|g| both.get(&(*g, **k)).copied().unwrap_or(0))
                .sum();
            on_objects * 2 < **ks
        })
        .count();
    eprintln!(
        "{file}: {} clusters, IoU per object {ious:?}, {spurious} spurious, {:.1} ms",
        result.objects.len(),
        result.times.total_ms
    );
    Some((ious, spurious, result.objects.len()))
}

fn check(file: &str) {
    let Some((ious, spurious, _)) = score(file) else {
        return;
    };
    assert!(!ious.is_empty());
    for (object, iou) in &ious {
        assert!(*iou >= 0.5, "{file}: object {object} IoU {iou:.2}");
    }
    assert!(spurious <= 1, "{file}: {spurious} spurious clusters");
}

#[test]
fn mosd_learn0_boxes() {
    check("mosd/learn0.pcd");
}

#[test]
fn mosd_learn5_boxes() {
    check("mosd/learn5.pcd");
}

#[test]
fn mosd_learn17_stacked_boxes() {
    check("mosd/learn17.pcd");
}

#[test]
fn mosd_learn25_occluded_objects() {
    check("mosd/learn25.pcd");
}

#[test]
fn mosd_learn33_cylinders() {
    check("mosd/learn33.pcd");
}

#[test]
fn mosd_learn40_cylinders() {
    check("mosd/learn40.pcd");
}

#[test]
fn the_mug_of_pcls_tabletop_scene_is_one_cluster_of_pcls_size() {
    let Some(path) = data("table_scene_mug_stereo_textured.pcd") else {
        return;
    };
    let cloud = cloud_io::pcd::read(&path).unwrap();
    let mut p = Perception::new(PerceptionConfig::default());
    let result = p
        .segment(&FrameInput {
            points: &cloud.points,
            width: cloud.width,
            height: cloud.height,
            frame: InputFrame::Camera,
            viewpoint: None,
        })
        .unwrap();
    eprintln!("mug scene: {:?}", result.objects);
    // PCL's cluster extraction finds the mug as about 15.7k points with a 2 cm tolerance.
    let mug = result
        .objects
        .iter()
        .find(|o| (10_000..=22_000).contains(&o.points))
        .unwrap_or_else(|| panic!("no mug-sized cluster: {:?}", result.objects));
    let size: Vec<f32> = (0..3)
        .map(|k| mug.bbox_max_m[k] - mug.bbox_min_m[k])
        .collect();
    // A mug: about 8 cm across (radius ≈ 4 cm per PCL's cylinder fit), 10 cm high.
    assert!(size.iter().all(|s| (0.04..0.2).contains(s)), "{size:?}");
}
