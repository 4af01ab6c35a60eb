//! A frame in steady state allocates nothing (issue 4: "no allocation per frame in steady
//! state"): the chain with tracking, through `process_into` with the caller's result, on
//! simulated frames whose objects are tracked, split and carved at full resolution, counted by
//! a global allocator on this test's thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use perception::config::PerceptionConfig;
use perception::pipeline::{FrameResult, Perception};
use sim::render::{KinectSim, SimFrame};
use sim::scene::parse_scene;
use sim::truth::{render_scene, scene_poses};

mod common;

use common::base_frame;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|a| a.set(a.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|a| a.set(a.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Allocations `f` makes on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    ALLOCATIONS.with(|a| a.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(Cell::get)
}

/// A can against a box (side by side: the convexity split cuts them apart) and a mug; the
/// stacked split looks for support faces in all of them.
const SCENE: &str = r#"
seed = 2
[table]
kind = "box"
top_z_m = 0.5
center_m = [0.9, 0.0]
size_m = [1.0, 1.2]
color = [180, 160, 130]

[[objects]]
name = "box"
primitive = { kind = "box", size_m = [0.06, 0.1, 0.16] }
position_m = [0.75, -0.081]
color = [230, 170, 30]

[[objects]]
name = "can"
primitive = { kind = "cylinder", radius_m = 0.033, height_m = 0.12 }
position_m = [0.75, 0.004]
color = [200, 40, 40]

[[objects]]
name = "mug"
primitive = { kind = "cup", outer_radius_m = 0.04, height_m = 0.09, wall_m = 0.004, handle = true, segments = 64 }
position_m = [0.8, 0.2]
yaw_rad = 2.4
color = [60, 170, 70]

"#;

fn frames() -> Vec<SimFrame> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenes/alloc.toml");
    let scene = parse_scene(SCENE, &path).unwrap();
    let poses = scene_poses(&scene);
    (0..4)
        .map(|seed| {
            render_scene(
                &mut KinectSim::new(scene.camera.clone(), seed),
                &scene,
                &poses,
            )
        })
        .collect()
}

#[test]
fn a_frame_in_steady_state_allocates_nothing() {
    let frames = frames();
    let mut p = Perception::new(PerceptionConfig::default());
    let mut result = FrameResult::default();
    // Warm up: the buffers grow to what these frames need.
    for _ in 0..3 {
        for f in &frames {
            p.process_into(&base_frame(f), &mut result).unwrap();
        }
    }
    let track = result.track.expect("tracking ran");
    assert!(track.candidate.is_some(), "an object is tracked");
    // The box and the can, apart, near the tracked one (the focus of fig. 1.9).
    let near_pair = |o: &&perception::pipeline::Object| {
        (0.7..0.8).contains(&o.centroid_m[0]) && (-0.15..0.05).contains(&o.centroid_m[1])
    };
    assert_eq!(
        result.objects.iter().filter(near_pair).count(),
        2,
        "{:?}",
        result.objects
    );
    assert!(!p.full_resolution().is_empty());
    let counted = allocations(|| {
        for f in &frames {
            p.process_into(&base_frame(f), &mut result).unwrap();
        }
    });
    assert_eq!(counted, 0, "allocations in {} frames", frames.len());
    // The counter does count: a frame through `process`, which returns a new result, does.
    let counted = allocations(|| {
        let r = p.process(&base_frame(&frames[0])).unwrap();
        assert!(!r.objects.is_empty());
    });
    assert!(counted > 0);
}
