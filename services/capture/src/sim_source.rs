//! Simulator backend: the simulated Kinect renders the scene each frame, in the base frame,
//! and hands the ground truth (labels per pixel, true poses) along.
//!
//! Object poses come from the world model ([`sim::world::World`]): they stay as the scene put
//! them until the gripper (driven by the emulated arm in the closed loop, by tests today)
//! grasps and moves them.

use std::path::{Path, PathBuf};

use shared_types::Pose;
use shared_types::msg::truth::TruthObject;
use sim::render::KinectSim;
use sim::scene::{Scene, load_scene};
use sim::truth::render_scene;
use sim::world::World;

use crate::error::CaptureError;
use crate::source::{Frame, FrameSource, FrameTruth};

/// Moves the world before each frame is rendered (the emulated arm's gripper, in the closed
/// loop). Implemented by the capture binary, which owns the IPC.
pub trait WorldDriver {
    fn drive(&mut self, world: &mut World);
}

pub struct SimSource {
    scene: Scene,
    sensor: KinectSim,
    world: World,
    file: PathBuf,
    driver: Option<Box<dyn WorldDriver>>,
}

impl SimSource {
    /// Loads `scene_file`; `seed` overrides the scene's noise seed.
    pub fn open(scene_file: &Path, seed: Option<u64>) -> Result<Self, CaptureError> {
        let scene = load_scene(scene_file).map_err(|e| CaptureError::Scene(Box::new(e)))?;
        Self::from_scene(scene, seed)
    }

    pub fn from_scene(scene: Scene, seed: Option<u64>) -> Result<Self, CaptureError> {
        let sensor = KinectSim::new(scene.camera.clone(), seed.unwrap_or(scene.seed));
        let world = World::from_scene(&scene).map_err(|e| CaptureError::World(e.to_string()))?;
        Ok(Self {
            file: scene.source.clone(),
            scene,
            sensor,
            world,
            driver: None,
        })
    }

    /// Lets `driver` move the world before every frame.
    pub fn set_driver(&mut self, driver: Box<dyn WorldDriver>) {
        self.driver = Some(driver);
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// The world, to move the gripper (and what it holds).
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }
}

impl FrameSource for SimSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, CaptureError> {
        if let Some(d) = &mut self.driver {
            d.drive(&mut self.world);
        }
        let poses: Vec<_> = self.world.objects().iter().map(|o| o.pose).collect();
        let frame = render_scene(&mut self.sensor, &self.scene, &poses);
        let held = self.world.held();
        let objects = self
            .scene
            .objects
            .iter()
            .zip(&poses)
            .enumerate()
            .map(|(i, (o, pose))| TruthObject {
                label: u32::from(o.label),
                held: u8::from(held == Some(i)),
                reserved: [0; 3],
                pose: Pose::from_isometry(pose),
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
