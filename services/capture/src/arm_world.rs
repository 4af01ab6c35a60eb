//! The simulated world follows the emulated arm (`[sim] arm_config`): every
//! `sim/arm_modules` sample moves the world's gripper ([`sim::world::ArmFollower`]), and where
//! the jaws meet an object is sent back to the emulator on `sim/schunk_faults` so its jaws
//! stop there. The emulator may start after capture: its service is looked for once a second.

use std::time::{Duration, Instant};

use capture::sim_source::WorldDriver;
use kinematics::ArmModel;
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared_types::msg::modules::{FaultCommand, FaultKind, ModuleStates};
use sim::world::{ArmFollower, FollowEvent, Posture, Release, World};
use tracing::{info, warn};

use transport::{MessagePublisher, MessageSubscriber, Transport, TransportError};

pub struct ArmWorldDriver {
    transport: Transport,
    follower: ArmFollower,
    modules_service: String,
    faults_service: String,
    states: Option<MessageSubscriber<ModuleStates>>,
    faults: Option<MessagePublisher<FaultCommand>>,
    gripper_node: u32,
    next_try: Instant,
    warned: bool,
    /// `[sim] release_turn_noise_deg`, in rad, and its random stream.
    release_noise_rad: f32,
    rng: ChaCha8Rng,
}

impl ArmWorldDriver {
    pub fn new(
        transport: Transport,
        model: ArmModel,
        modules_service: &str,
        faults_service: &str,
        release_turn_noise_deg: f64,
        seed: u64,
    ) -> Self {
        Self {
            transport,
            follower: ArmFollower::new(model),
            modules_service: modules_service.into(),
            faults_service: faults_service.into(),
            states: None,
            faults: None,
            gripper_node: 0,
            next_try: Instant::now(),
            warned: false,
            release_noise_rad: release_turn_noise_deg.to_radians() as f32,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The object turns about its own vertical by a random angle as the jaws open.
    fn slip(&mut self, world: &mut World, object: usize) {
        if self.release_noise_rad <= 0.0 {
            return;
        }
        let Some(pose) = world.object_pose(object) else {
            return;
        };
        let angle = self
            .rng
            .random_range(-self.release_noise_rad..=self.release_noise_rad);
        let about = Translation3::from(pose.translation.vector);
        let turned = about
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
            * about.inverse()
            * pose;
        match world.set_object_pose(object, turned) {
            Ok(()) => info!(object, turn_deg = angle.to_degrees(), "slipped on release"),
            Err(e) => warn!("cannot turn the released object: {e}"),
        }
    }

    fn connect(&mut self) {
        if self.states.is_some() || Instant::now() < self.next_try {
            return;
        }
        self.next_try = Instant::now() + Duration::from_secs(1);
        match MessageSubscriber::<ModuleStates>::new(
            &self.transport,
            &self.modules_service,
            Duration::ZERO,
        ) {
            Ok(s) => {
                info!(service = %self.modules_service, "the world follows the emulated arm");
                self.states = Some(s);
            }
            Err(TransportError::NotAvailable { .. }) => {}
            Err(e) => warn!("{}: {e}", self.modules_service),
        }
        if self.faults.is_none() {
            match MessagePublisher::<FaultCommand>::new(&self.transport, &self.faults_service) {
                Ok(p) => self.faults = Some(p),
                Err(e) => warn!("{}: {e}", self.faults_service),
            }
        }
    }

    fn obstacle(&mut self, width_m: f32) {
        let Some(p) = &mut self.faults else { return };
        let cmd = FaultCommand {
            kind: FaultKind::Obstacle as u32,
            node: self.gripper_node,
            value: width_m,
            ..Default::default()
        };
        if let Err(e) = p.send(cmd) {
            warn!("{}: {e}", self.faults_service);
        }
    }
}

impl WorldDriver for ArmWorldDriver {
    fn drive(&mut self, world: &mut World) {
        self.connect();
        let mut samples = Vec::new();
        if let Some(s) = &self.states {
            loop {
                match s.try_recv() {
                    Ok(Some(m)) => samples.push(m.message),
                    Ok(None) => break,
                    Err(e) => {
                        warn!("{}: {e}", self.modules_service);
                        break;
                    }
                }
            }
        }
        for m in samples {
            let n = (m.count as usize).min(m.nodes.len());
            if let Some(i) = (0..n).find(|&i| m.gripper[i] == 1) {
                self.gripper_node = u32::from(m.nodes[i]);
            }
            let r = self.follower.apply(world, &m);
            tracing::debug!(
                jaws_mm = m.positions[7] * 1e3,
                z = world.gripper().pose.translation.z,
                held = ?world.held(),
                "followed"
            );
            match r {
                Ok(Some(FollowEvent::Grasped { object, width_m })) => {
                    info!(
                        object,
                        width_mm = width_m * 1e3,
                        "the jaws closed on an object"
                    );
                    self.obstacle(width_m);
                }
                Ok(Some(FollowEvent::GraspRefused(why))) => {
                    info!("the jaws closed, nothing held: {why}");
                }
                Ok(Some(FollowEvent::Released(r))) => {
                    info!("released: {r:?}");
                    self.obstacle(-1.0);
                    // Put down (or let go just above the table): it stands where it was
                    // held, up to the slip.
                    if let Release::Placed { object }
                    | Release::Fell {
                        object,
                        posture: Posture::Upright,
                        ..
                    } = r
                    {
                        self.slip(world, object);
                    }
                }
                Ok(None) => {}
                Err(e) if !self.warned => {
                    warn!("the world cannot follow the arm: {e}");
                    self.warned = true;
                }
                Err(_) => {}
            }
        }
    }
}
