//! Simulator backend: the simulated Kinect renders the scene each frame, in the base frame,
//! and hands the ground truth (labels per pixel, true poses) along.
//!
//! Object poses come from the scene until something moves them ([`SimSource::set_poses`]);
//! the world model, driven by the emulated arm, does that in the closed loop.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use shared_types::Pose;
use shared_types::msg::truth::TruthObject;
use sim::render::KinectSim;
use sim::scene::{Scene, load_scene};
use sim::truth::{render_scene, scene_poses};

use crate::error::CaptureError;
use crate::source::{Frame, FrameSource, FrameTruth};

pub struct SimSource {
    scene: Scene,
    sensor: KinectSim,
    poses: Vec<Isometry3<f32>>,
    held: Option<usize>,
    file: PathBuf,
}

impl SimSource {
    /// Loads `scene_file`; `seed` overrides the scene's noise seed.
    pub fn open(scene_file: &Path, seed: Option<u64>) -> Result<Self, CaptureError> {
        let scene = load_scene(scene_file).map_err(|e| CaptureError::Scene(Box::new(e)))?;
        Ok(Self::from_scene(scene, seed))
    }

    pub fn from_scene(scene: Scene, seed: Option<u64>) -> Self {
        let sensor = KinectSim::new(scene.camera.clone(), seed.unwrap_or(scene.seed));
        Self {
            poses: scene_poses(&scene),
            file: scene.source.clone(),
            scene,
            sensor,
            held: None,
        }
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Moves the objects (base frame, label order); `held` is the index of the object in the
    /// gripper, reported in the truth.
    pub fn set_poses(&mut self, poses: Vec<Isometry3<f32>>, held: Option<usize>) {
        self.poses = poses;
        self.held = held;
    }
}

impl FrameSource for SimSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, CaptureError> {
        let frame = render_scene(&mut self.sensor, &self.scene, &self.poses);
        let objects = self
            .scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| TruthObject {
                label: u32::from(o.label),
                held: u8::from(self.held == Some(i)),
                reserved: [0; 3],
                pose: Pose::from_isometry(&self.poses.get(i).copied().unwrap_or(o.pose)),
            })
            .collect();
        Ok(Some(Frame {
            cloud: frame.cloud,
            origin: self.file.clone(),
            origin_stamp_ns: 0,
            truth: Some(FrameTruth {
                labels: frame.labels,
                objects,
            }),
        }))
    }

    fn describe(&self) -> String {
        format!(
            "simulated Kinect, scene {} ({} objects)",
            self.file.display(),
            self.scene.objects.len()
        )
    }

    fn in_base_frame(&self) -> bool {
        true
    }
}
