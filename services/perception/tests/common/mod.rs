//! Inputs and scoring shared by the simulated-scene tests.

use std::collections::HashMap;
use std::path::Path;

use perception::pipeline::{FrameInput, InputFrame};
use sim::render::SimFrame;
use sim::scene::{Scene, load_scene};

/// A scene of `config/scenes`.
#[allow(dead_code)]
pub fn scene(name: &str) -> Scene {
    load_scene(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenes")
            .join(name),
    )
    .unwrap()
}

/// A simulated frame as capture publishes it: base frame, the camera as viewpoint.
#[allow(dead_code)] // not every test binary that shares this module uses it
pub fn base_frame(frame: &SimFrame) -> FrameInput<'_> {
    FrameInput {
        points: &frame.cloud.points,
        width: frame.cloud.width,
        height: frame.cloud.height,
        frame: InputFrame::Base,
        viewpoint: Some(frame.cloud.viewpoint.translation),
    }
}

#[allow(dead_code)]
/// For each true label (> 0) of `truth`, the best IoU any predicted cluster label (> 0) of
/// `predicted` reaches with it (per pixel, both slices in the same order).
pub fn best_ious(truth: &[u16], predicted: &[u16]) -> HashMap<u16, f64> {
    let mut inter: HashMap<(u16, u16), usize> = HashMap::new();
    let mut pred: HashMap<u16, usize> = HashMap::new();
    let mut gt: HashMap<u16, usize> = HashMap::new();
    for (&t, &l) in truth.iter().zip(predicted) {
        if t > 0 {
            *gt.entry(t).or_default() += 1;
        }
        if l > 0 {
            *pred.entry(l).or_default() += 1;
            if t > 0 {
                *inter.entry((t, l)).or_default() += 1;
            }
        }
    }
    gt.iter()
        .map(|(&t, &g)| {
            let best = pred
                .iter()
                .map(|(&k, &n)| {
                    let i = inter.get(&(t, k)).copied().unwrap_or(0);
                    i as f64 / (g + n - i) as f64
                })
                .fold(0.0, f64::max);
            (t, best)
        })
        .collect()
}
