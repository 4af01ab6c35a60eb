//! Types shared by every Autodidact process: the zero-copy messages (`#[repr(C)]`, no heap,
//! no pointers, [`ZeroCopySend`]), the service names, the clock every stamp uses, and the
//! configuration files.
//!
//! | service | payload | module |
//! |---|---|---|
//! | `camera/points` | `[PointXYZRGB]` + [`CloudHeader`] | [`point`], [`header`] |
//! | `perception/objects` | [`msg::tracked::ObjectList`] | [`msg::tracked`] |
//! | `perception/tracked` | `[PointXYZRGB]` + [`msg::tracked::TrackedHeader`] | [`msg::tracked`] |
//! | `grasp/pose` | [`msg::grasp::GraspResult`] | [`msg::grasp`] |
//! | `arm/goal`, `arm/state` | [`msg::arm::ArmGoal`], [`msg::arm::ArmState`] | [`msg::arm`] |
//! | `supervisor/state` | [`msg::supervisor::SupervisorState`] | [`msg::supervisor`] |
//! | `reconstruct/request`, `reconstruct/status` | [`msg::reconstruct::ReconstructRequest`], [`msg::reconstruct::ReconstructStatus`] | [`msg::reconstruct`] |
//! | `sim/truth` | `[u16]` labels + [`msg::truth::TruthHeader`] | [`msg::truth`] |

pub mod clock;
pub mod config;
pub mod header;
pub mod msg;
pub mod point;
pub mod pose;
pub mod services;
pub mod session;

pub use header::{CloudHeader, FrameId, MAX_STAGES, StageId, StageStamp, StageStamps};
pub use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
pub use point::PointXYZRGB;
pub use pose::Pose;
