//! The arm controller (`autodidact-arm`, thesis 3.2): turns a grasp into motion of the LWA 4D
//! and the PG70 over CAN, and refuses what is unsafe before anything moves.
//!
//! * [`trajectory`]: joint-space and straight-line Cartesian segments within the joints'
//!   velocity and acceleration limits, sampled at the SYNC period;
//! * [`sequence`]: the grasp execution sequence (fig. 3.2 / 3.7) as named steps, planned
//!   whole;
//! * [`safety`]: workspace box, table, joint limits, velocity and acceleration, checked on
//!   every sample of a plan;
//! * [`config`]: the file `config/arm.toml`;
//! * [`drives`]: the modules one SYNC period at a time (CiA 402 over the CANopen master);
//! * [`controller`]: goals, steps, jaws, heartbeat, stops and faults.
//!
//! The library holds no IPC; `main.rs` wires it to `arm/goal`, `arm/state`, `arm/heartbeat`
//! and `arm/emergency_stop`.

pub mod config;
pub mod controller;
pub mod drives;
pub mod safety;
pub mod sequence;
pub mod trajectory;
