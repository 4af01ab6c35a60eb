//! Grasp pose detection for a top-down antipodal grasp with the Schunk PG70 (thesis chapter 2).
//!
//! The pipeline of thesis fig. 2.4, each step a function named after what it does:
//!
//! | module | thesis | job |
//! |---|---|---|
//! | [`geometric`] | 2.2.1, eq. 2.4–2.14, algorithm 1 | depth cut, corner points, support axis, TCP and finger tips |
//! | [`support`] | 2.2.2, eq. 2.15–2.19 | top/bottom cut, support points near each tip: surface path or special |
//! | [`special_viewpoint`] | 2.2.3 | the first estimate as the grasp when no side is visible |
//! | [`surface`] | 2.2.4, eq. 2.20–2.46, algorithms 2–3 | Φ_nn, downsizing, curvatures, angle cloud, quality, alignment |
//! | [`evaluation`] | 2.2.5, eq. 2.48–2.51, algorithm 4 | collision areas around the tips |
//! | [`gripper_collision`] | (addition to 2.2.5) | the PG70's palm and jaws as parry3d cuboids vs cloud and table |
//! | [`improved`] | (replaces 2.2.2–2.2.4 when selected) | antipodal search over the top-down footprint |
//! | [`solver`] | fig. 2.4 | the whole pipeline, one verdict with its reason |
//! | [`config`] | chapter 4 | parameters and their defaults |
//!
//! Where the thesis is ambiguous or wrong, the reading chosen is documented at the function
//! with the equation number. Input is the tracked object's full-resolution cloud in the base
//! frame (+z up, the table below); output a [`solver::GraspOutcome`], which converts into the
//! `grasp/pose` message.

pub mod config;
pub mod evaluation;
pub mod geometric;
pub mod grasp_points;
pub mod gripper_collision;
pub mod improved;
pub mod neighbours;
pub mod solver;
pub mod special_viewpoint;
pub mod support;
pub mod surface;
