//! The Kinect backend against libfreenect itself: frames of the simulated Kinect recorded in
//! fakenect's format and replayed through fakenect's stand-in `libfreenect.so` (the code path
//! of a real device down to the C callbacks), and the real libfreenect without a device.
//!
//! fakenect replaces libfreenect through the dynamic linker, so the replay runs in a child:
//! this test binary again, with `LD_LIBRARY_PATH` starting at fakenect's folder (what the
//! `fakenect` script does), running only `fakenect_child`, which writes the clouds it got as
//! PCD files. Without fakenect installed the replay test skips with a message, unless
//! `AUTODIDACT_REQUIRE_KINECT=1` (CI), where it fails.
#![cfg(feature = "kinect")]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use capture::fakenect::record_scene;
use capture::kinect::{KinectSource, Sleeper};
use capture::kinect_device::LibfreenectDriver;
use capture::source::FrameSource;
use nalgebra::Point3;
use shared_types::config::{KinectDepthMode, KinectSourceConfig};
use sim::kinect::{depth_to_raw, raw_to_depth};
use sim::render::KinectSim;
use sim::scene::{Scene, load_scene};
use sim::truth::{render_scene, scene_poses};

const RECORDED: usize = 4;
/// Fewer than recorded: the packaged fakenect does not loop, it ends the event loop.
const REPLAYED: usize = 3;

/// Where Debian puts fakenect's `libfreenect.so.0.5` (package libfreenect0.5).
fn fakenect_dir() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("AUTODIDACT_FAKENECT_DIR").map(PathBuf::from),
        Some(PathBuf::from("/usr/lib/x86_64-linux-gnu/fakenect")),
        Some(PathBuf::from("/usr/lib/aarch64-linux-gnu/fakenect")),
        Some(PathBuf::from("/usr/lib/fakenect")),
        Some(PathBuf::from("/usr/local/lib/fakenect")),
    ];
    candidates
        .into_iter()
        .flatten()
        .find(|d| d.join("libfreenect.so.0.5").exists())
}

fn scene() -> Scene {
    let mut scene = load_scene(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenes/table_can.toml"),
    )
    .unwrap();
    // Exact geometry: the recorder's raw disparity is then the only error, so the replayed
    // depth can be held to the quantisation.
    scene.camera.noise = false;
    scene.camera.quantize = false;
    scene
}

fn kinect_config(scene: &Scene) -> KinectSourceConfig {
    let c = &scene.camera;
    KinectSourceConfig {
        depth_mode: KinectDepthMode::Raw11Bit,
        fx: Some(c.fx),
        fy: Some(c.fy),
        cx: Some(c.cx),
        cy: Some(c.cy),
        min_depth_m: c.min_range_m,
        max_depth_m: c.max_range_m,
        retry_interval_s: 0.1,
        frame_timeout_s: 5.0,
        ..Default::default()
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("adt_kinect_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Half the larger of the depth steps to the raw disparities beside the one nearest `z`
/// (m): the most a depth snapped to the nearest raw value can be off.
fn half_step(z: f64) -> f64 {
    let raw = depth_to_raw(z);
    let mid = raw_to_depth(raw).unwrap();
    let lo = raw_to_depth(raw.saturating_sub(1)).unwrap();
    let hi = raw_to_depth(raw + 1).unwrap();
    (hi - mid).max(mid - lo) / 2.0
}

#[test]
fn fakenect_replay_of_simulated_frames_matches_the_truth() {
    let Some(lib_dir) = fakenect_dir() else {
        let msg = "fakenect's libfreenect.so.0.5 not found (Debian package libfreenect0.5, \
                   pulled in by libfreenect-dev; or set AUTODIDACT_FAKENECT_DIR)";
        if std::env::var("AUTODIDACT_REQUIRE_KINECT").as_deref() == Ok("1") {
            panic!("{msg}, and AUTODIDACT_REQUIRE_KINECT=1");
        }
        eprintln!("skipped: {msg}");
        return;
    };
    let scene = scene();
    let recording = temp_dir("recording");
    let clouds = temp_dir("clouds");
    std::fs::create_dir_all(&clouds).unwrap();
    let summary = record_scene(&scene, 1, RECORDED, 30.0, 1_700_000_000.0, &recording).unwrap();
    assert_eq!(summary.frames, RECORDED);

    let mut path = lib_dir.into_os_string();
    if let Some(old) = std::env::var_os("LD_LIBRARY_PATH") {
        path.push(":");
        path.push(old);
    }
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["fakenect_child", "--exact", "--ignored", "--nocapture"])
        .env("LD_LIBRARY_PATH", path)
        .env("FAKENECT_PATH", &recording)
        .env("AUTODIDACT_FAKENECT_OUT", &clouds)
        .output()
        .unwrap();
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "child failed: {log}");
    assert!(
        log.contains("1 passed"),
        "the child test did not run: {log}"
    );

    // The truth: the same scene rendered by the simulator, into the camera frame.
    let camera = scene.camera.clone();
    let to_camera = camera.camera_pose().inverse();
    let truth = render_scene(
        &mut KinectSim::new(camera.clone(), 1),
        &scene,
        &scene_poses(&scene),
    );
    let (mut max_dz, mut max_ratio, mut max_dp, mut valid, mut no_data) = (0f64, 0f64, 0f64, 0, 0);
    for k in 0..REPLAYED {
        let file = clouds.join(format!("frame_{k}.pcd"));
        let cloud = cloud_io::pcd::read(&file).unwrap();
        assert_eq!(
            (cloud.width, cloud.height),
            (640, 480),
            "{}",
            file.display()
        );
        assert_eq!(cloud.points.len(), 640 * 480);
        for (i, (p, t)) in cloud.points.iter().zip(&truth.cloud.points).enumerate() {
            assert_eq!(
                p.is_finite(),
                t.is_finite(),
                "frame {k} pixel ({}, {}): replayed {p:?}, truth {t:?}",
                i % 640,
                i / 640
            );
            if !t.is_finite() {
                no_data += 1;
                continue;
            }
            valid += 1;
            let t_cam = to_camera * Point3::new(t.x, t.y, t.z);
            let z_true = f64::from(t_cam.z);
            let dz = (f64::from(p.z) - z_true).abs();
            // The ray through the pixel scales the depth error into the point's error.
            let ray = (t_cam.coords / t_cam.z).norm() as f64;
            let dp = f64::from((Point3::new(p.x, p.y, p.z) - t_cam).norm());
            max_dz = max_dz.max(dz);
            max_ratio = max_ratio.max(dz / half_step(z_true));
            max_dp = max_dp.max(dp / ray);
            assert!(
                dz <= half_step(z_true) + 2e-6,
                "frame {k} pixel {i}: depth {} vs truth {z_true}: off by {dz} m, more than half \
                 a disparity step ({} m)",
                p.z,
                half_step(z_true)
            );
            assert!(
                dp <= (half_step(z_true) + 2e-6) * ray,
                "frame {k} pixel {i}: {dp} m"
            );
            assert_eq!(p.rgb, t.rgb, "frame {k} pixel {i}: colour");
        }
    }
    eprintln!(
        "fakenect replay, {REPLAYED} frames: {} valid points, {} no data; depth vs truth: \
         max {:.3} mm = {:.3} of half a disparity step; point error / ray length max {:.3} mm",
        valid,
        no_data,
        max_dz * 1000.0,
        max_ratio,
        max_dp * 1000.0
    );
    assert!(valid > 100_000 * REPLAYED, "{valid}");
    assert!(
        no_data > 10_000 * REPLAYED,
        "the scene has no return above the table: {no_data}"
    );
    let _ = std::fs::remove_dir_all(&recording);
    let _ = std::fs::remove_dir_all(&clouds);
}

/// The child of the replay test: the Kinect source on whatever `libfreenect.so.0.5` the
/// dynamic linker found (fakenect's), `REPLAYED` frames as PCD files.
#[test]
#[ignore = "run by fakenect_replay_of_simulated_frames_matches_the_truth in a child process"]
fn fakenect_child() {
    let Some(out) = std::env::var_os("AUTODIDACT_FAKENECT_OUT") else {
        return;
    };
    let out = PathBuf::from(out);
    let sleeper: Sleeper = Box::new(|d| {
        std::thread::sleep(d);
        false
    });
    let mut source = KinectSource::new(
        &kinect_config(&scene()),
        Box::new(LibfreenectDriver),
        sleeper,
    );
    assert!(!source.in_base_frame());
    for k in 0..REPLAYED {
        let frame = source
            .next_frame()
            .unwrap()
            .unwrap_or_else(|| panic!("frame {k}: {:?}", source.last_error()));
        cloud_io::pcd::write(
            &out.join(format!("frame_{k}.pcd")),
            &frame.cloud,
            cloud_io::pcd::Encoding::Binary,
        )
        .unwrap();
    }
}

#[test]
fn without_a_device_the_source_says_no_kinect_found_and_retries() {
    let sleeps = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    let recorded = sleeps.clone();
    let config = KinectSourceConfig {
        // No machine has 64 Kinects: this holds on a developer's machine with one plugged in.
        device_index: 63,
        retry_interval_s: 0.05,
        ..Default::default()
    };
    let mut source = KinectSource::new(
        &config,
        Box::new(LibfreenectDriver),
        Box::new(move |d: Duration| {
            recorded.borrow_mut().push(d);
            recorded.borrow().len() < 3
        }),
    );
    assert!(source.next_frame().unwrap().is_none());
    assert_eq!(*sleeps.borrow(), vec![Duration::from_millis(50); 3]);
    let err = source.last_error().unwrap();
    assert!(
        err.starts_with(
            "no Kinect found (device index 63): is it plugged in and is the user in the \
             plugdev group?"
        ),
        "{err}"
    );
    eprintln!("{err}");
}
