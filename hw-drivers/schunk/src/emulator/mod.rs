//! `autodidact-schunk-sim`'s logic: the Care-O-bot 3.9's Schunk modules answering on a bus.
//!
//! An [`Emulator`] owns the modules of one bus. Each [`Module`] is an [`axis::Axis`] (the
//! motion) and a protocol personality ([`NodeBehaviour`]: CANopen CiA 402 or SMP) that turns
//! frames addressed to it into motion and answers. [`Emulator::run_for`] is the loop: receive
//! with a timeout up to the next tick, dispatch, step every axis, let every personality emit
//! what is due (heartbeats, PDOs after a SYNC, impulse messages, EMCY), and send, through the
//! [`faults`] that drop, delay or silence frames and put the bus off.

pub mod axis;
pub mod build;
pub mod canopen_node;
pub mod config;
pub mod faults;
pub mod smp_node;

use std::time::{Duration, Instant};

use crate::bus::{BusError, CanBus, Received};
use crate::frame::CanFrame;
use axis::Axis;
use faults::{FaultPlan, Outbox};

/// Which protocol a module speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protocol {
    CanOpen,
    Smp,
}

impl Protocol {
    pub fn name(self) -> &'static str {
        match self {
            Self::CanOpen => "canopen",
            Self::Smp => "smp",
        }
    }
}

/// What a module is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModuleKind {
    /// A PRL rotary joint of the LWA 4D (rad); absolute encoder, starts referenced.
    Joint,
    /// The PG70 (jaw distance, m); needs referencing (homing) after power-up.
    Gripper,
}

/// One module's personality: everything protocol-specific.
pub trait NodeBehaviour {
    /// The node / module id it answers to.
    fn node(&self) -> u8;
    fn protocol(&self) -> Protocol;
    /// A frame from the bus (any id: the personality decides what is addressed to it).
    fn on_frame(&mut self, axis: &mut Axis, frame: &CanFrame, now_s: f64, out: &mut Vec<CanFrame>);
    /// Called every tick after the axis stepped; `event` is what the motion reported.
    fn on_tick(
        &mut self,
        axis: &mut Axis,
        event: Option<axis::MotionEvent>,
        now_s: f64,
        out: &mut Vec<CanFrame>,
    );
    /// Raises a device fault (fault injection): over-temperature, motor voltage, …, given as
    /// the protocol's own error code (CANopen EMCY code / SMP error byte).
    fn raise_fault(&mut self, axis: &mut Axis, code: u16, now_s: f64, out: &mut Vec<CanFrame>);
    /// A short state for logs and the published state (e.g. "operation enabled", "0x21").
    fn state_name(&self) -> String;
}

/// One emulated module.
pub struct Module {
    pub name: String,
    pub kind: ModuleKind,
    pub axis: Axis,
    pub behaviour: Box<dyn NodeBehaviour>,
}

/// The modules of one bus and the faults to apply.
pub struct Emulator {
    pub modules: Vec<Module>,
    pub faults: FaultPlan,
    /// Integration step of the axes.
    pub tick: Duration,
    outbox: Outbox,
    start: Instant,
    last_tick: Instant,
    scratch: Vec<CanFrame>,
}

impl Emulator {
    pub fn new(modules: Vec<Module>, faults: FaultPlan, tick: Duration) -> Self {
        let now = Instant::now();
        Self {
            modules,
            outbox: Outbox::new(faults.seed),
            faults,
            tick,
            start: now,
            last_tick: now,
            scratch: Vec::new(),
        }
    }

    /// Seconds since the emulator started.
    pub fn now_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Runs the loop on `bus` for `duration` (or until the bus fails).
    pub fn run_for(&mut self, bus: &dyn CanBus, duration: Duration) -> Result<(), BusError> {
        let end = Instant::now() + duration;
        while Instant::now() < end {
            self.run_once(bus)?;
        }
        Ok(())
    }

    /// One pass: frames until the next tick, then the tick.
    pub fn run_once(&mut self, bus: &dyn CanBus) -> Result<(), BusError> {
        let next_tick = self.last_tick + self.tick;
        loop {
            let left = next_tick.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            match bus.recv(left)? {
                Received::Frame(f) => self.dispatch(&f),
                Received::Error(_) | Received::Timeout => {}
            }
            self.flush(bus)?;
        }
        let now = Instant::now();
        let dt = (now - self.last_tick).as_secs_f32();
        self.last_tick = now;
        self.step(dt);
        self.flush(bus)
    }

    /// Hands a received frame to every module (each decides if it is addressed to it).
    pub fn dispatch(&mut self, frame: &CanFrame) {
        let now = self.now_s();
        for m in &mut self.modules {
            if self.faults.is_silent(m.behaviour.node(), now) {
                continue;
            }
            self.scratch.clear();
            m.behaviour
                .on_frame(&mut m.axis, frame, now, &mut self.scratch);
            self.outbox.queue(&self.faults, &self.scratch, now);
        }
    }

    /// Steps every axis by `dt` and lets the personalities emit what is due; applies the
    /// scheduled faults.
    pub fn step(&mut self, dt: f32) {
        let now = self.now_s();
        for (node, code) in self.faults.due_device_faults(now) {
            if let Some(m) = self.modules.iter_mut().find(|m| m.behaviour.node() == node) {
                self.scratch.clear();
                m.behaviour
                    .raise_fault(&mut m.axis, code, now, &mut self.scratch);
                self.outbox.queue(&self.faults, &self.scratch, now);
            }
        }
        for m in &mut self.modules {
            let event = m.axis.step(dt);
            if self.faults.is_silent(m.behaviour.node(), now) {
                continue;
            }
            self.scratch.clear();
            m.behaviour
                .on_tick(&mut m.axis, event, now, &mut self.scratch);
            self.outbox.queue(&self.faults, &self.scratch, now);
        }
    }

    /// Sends what is due (delayed frames when their time has come).
    fn flush(&mut self, bus: &dyn CanBus) -> Result<(), BusError> {
        let now = self.now_s();
        for f in self.outbox.due(now) {
            match bus.send(&f) {
                Ok(()) => {}
                // The bus is off (injected or real): the frame is lost, as on a real bus.
                Err(BusError::BusOff { .. }) | Err(BusError::TxFull { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    /// Positions of the modules, in module order (rad for joints, m for the gripper).
    pub fn positions(&self) -> Vec<f32> {
        self.modules.iter().map(|m| m.axis.position).collect()
    }
}
