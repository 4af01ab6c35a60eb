//! `sim/arm_modules` and `sim/schunk_faults`: the emulated Schunk modules' state, for the
//! simulated world (it moves the gripper with them), and fault injection into the emulator.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Most modules one emulator reports.
pub const MAX_MODULES: usize = 16;

/// Every emulated module's position, in module order of the emulator's config.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::ModuleStates")]
#[repr(C)]
pub struct ModuleStates {
    /// Monotonic ns when sampled.
    pub stamp_ns: u64,
    /// Modules in use (the rest of the arrays is zero).
    pub count: u32,
    /// CAN node / module ids.
    pub nodes: [u8; MAX_MODULES],
    /// 1 for a gripper (position is the jaw distance in m), 0 for a joint (rad).
    pub gripper: [u8; MAX_MODULES],
    /// 1 while the module is in a fault state.
    pub fault: [u8; MAX_MODULES],
    pub positions: [f32; MAX_MODULES],
    pub velocities: [f32; MAX_MODULES],
}

impl Default for ModuleStates {
    fn default() -> Self {
        Self {
            stamp_ns: 0,
            count: 0,
            nodes: [0; MAX_MODULES],
            gripper: [0; MAX_MODULES],
            fault: [0; MAX_MODULES],
            positions: [0.0; MAX_MODULES],
            velocities: [0.0; MAX_MODULES],
        }
    }
}

/// What a [`FaultCommand`] does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum FaultKind {
    /// Raise device fault `code` on `node` (CANopen EMCY code / SMP error byte).
    DeviceFault = 1,
    /// `node` stops answering for `duration_ms`.
    Silence = 2,
    /// Lose this fraction (`value`, 0..1) of the frames the modules send.
    DropFrames = 3,
    /// Delay every frame the modules send by `value` ms.
    DelayFrames = 4,
    /// Put the bus off for `duration_ms` (shared-memory buses only).
    BusOff = 5,
    /// Not a fault: the simulated world tells the gripper `node` that its jaws meet an object
    /// at the jaw distance `value` (m) while closing; a negative `value` clears it.
    Obstacle = 6,
}

impl FaultKind {
    pub fn from_raw(raw: u32) -> Option<Self> {
        match raw {
            1 => Some(Self::DeviceFault),
            2 => Some(Self::Silence),
            3 => Some(Self::DropFrames),
            4 => Some(Self::DelayFrames),
            5 => Some(Self::BusOff),
            6 => Some(Self::Obstacle),
            _ => None,
        }
    }
}

/// `sim/schunk_faults`: a fault to inject now.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::FaultCommand")]
#[repr(C)]
pub struct FaultCommand {
    /// Raw [`FaultKind`].
    pub kind: u32,
    pub node: u32,
    pub code: u32,
    pub duration_ms: u32,
    pub value: f32,
    pub reserved: u32,
}
