//! Reconstruction, registration part (thesis 1.2.4–1.2.5): the n views of an object that a
//! fixed camera saw while the arm turned the object between them, registered into the
//! first view's frame and merged into one cloud, and a complete session folder turned into a
//! model folder. Logic only: the IPC is the binary's (`src/main.rs`).
//!
//! | module | thesis | job |
//! |---|---|---|
//! | [`view`] | 1.2.4 | the input views, nominal angles, the checks |
//! | [`thesis`] | 1.2.5 | centroid, `v_init`, the ΔR search with eq. 1.1, `p_rot`, the turn by the nominal angles |
//! | [`refine`] | — | point-to-plane ICP: axis and turns jointly, then each view against the growing model |
//! | [`merge`] | — | voxel grid, statistical and radius outlier removal |
//! | [`register()`] | 1.2.5–1.2.6 | the chain, with per-view quality and step times |
//! | [`config`] | — | the `[registration]` table |
//! | [`session_job`] | 1.2.4–1.2.6 | a session folder (the view store's manifest and PCDs) → a model folder: mesh, merged cloud, record |
//! | [`support`] | — | the strip perception cut off above the table, continued down to it before meshing |
//! | [`service_config`] | — | `config/reconstruct.toml`: `[registration]` and `[mesh]` |
//!
//! ```no_run
//! use nalgebra::Point3;
//! use reconstruct::{RegistrationConfig, View, nominal_angles, register};
//! # let clouds: Vec<Vec<Point3<f32>>> = Vec::new();
//! let angles = nominal_angles(clouds.len(), None)?; // k · 2π / n
//! let views: Vec<View> = clouds
//!     .into_iter()
//!     .zip(angles)
//!     .enumerate()
//!     .map(|(k, (points, a))| View::new(format!("view {k}"), points, a))
//!     .collect();
//! // Base-frame views: the camera where the extrinsics put it.
//! let r = register(&views, &Point3::new(0.0, 0.0, 1.1), &RegistrationConfig::default())?;
//! for v in &r.views {
//!     println!("{}: {:.2}° (nominal {:.2}°), RMS {:.2} mm", v.name,
//!         v.angle_rad.to_degrees(), v.nominal_angle_rad.to_degrees(), v.rms_m * 1e3);
//! }
//! # Ok::<(), reconstruct::RegistrationError>(())
//! ```
//!
//! # Input
//!
//! Every view is in one fixed frame (the camera did not move): the robot base frame for
//! the simulator and the perception output (axis `z`, the camera where the extrinsics put
//! it), or the sensor frame for files straight from a camera (the camera at the origin,
//! the axis the one that is vertical there). Each has its full-resolution points
//! (non-finite ones skipped), optionally its low-resolution cloud (made by a 5 mm voxel
//! grid when absent) and the nominal angle the object was turned by relative to the first
//! view (right-handed about the axis).
//!
//! # Thesis 1.2.5 ([`thesis`])
//!
//! The geometric centroid of all low-resolution points of all views; `v_init` from the
//! camera to it (`r = 1`); ΔR = 100 scalings `r` spread over `1 ± size / ‖v_init‖`, so that
//! the shifted centroid `camera + r · v_init` moves by ± the object's size (its largest
//! extent across the axis) along the camera ray; for each, the distances from the shifted
//! centroid to every point, sorted ascending (`f_r`), and eq. 1.1's
//! `Q_r = Σ_j |f_r''(j−1) − f_r''(j)|` with `f''` the central second difference over the rank
//! `j` (so `Q` is the total variation of the sorted distances' curvature); `r_opt = argmin Q`,
//! `p_rot = camera + r_opt · v_init`. Every view is then turned back about the axis through
//! `p_rot` by its nominal angle (the thesis' `k · 2π / n` when no angles are given). The
//! thesis' weak points, documented at [`thesis`]: the true axis is found only if it crosses
//! the camera ray through the centroid (a mirror-symmetric view, an object gripped on its
//! axis); the nominal angle is taken as the true one.
//!
//! # Refinement ([`refine`], beyond the thesis)
//!
//! Point-to-plane ICP on 2.5 mm voxel views, each point with a PCA normal of its 20 nearest
//! neighbours (towards the camera) and moved onto that neighbourhood's plane (removes the
//! Kinect's camera-fixed disparity steps), points seen at more than 75° dropped, the others
//! weighted by the cosine of their incidence; at most 1000 points per view matched.
//!
//! * **Stage 1, constrained** ([`refine::fit_axis`]): the thesis' own model with its
//!   unknowns estimated instead of assumed — one axis (its position across the axis, from
//!   `p_rot`) and every view's turn about it (from the nominal angle), fitted jointly, each
//!   view matched against the views within 100° of it. A view that alone cannot fix a
//!   direction (a box seen on two faces slides along their edge) takes it from the shared
//!   axis.
//! * **Stage 2, per view against the growing model** ([`refine::register_view`]): view 1
//!   against view 0, view 2 against both, …, the k-d tree rebuilt each time; a turn about
//!   the axis plus a shift across it, then 6-DoF (kept only if it tilts the view by at most
//!   3° and lowers its RMS by 5 %). The result replaces the stage-1 pose only if it lowers
//!   the view's RMS against all other views by 5 % without losing inliers — for a re-grasp
//!   that moved the axis between turns; when the object turned about one axis it is
//!   (rightly) refused.
//! * Both: correspondences within a distance shrinking from 2 cm by 0.8 per iteration to
//!   5 mm, normals within 60°, Huber weights at 1.345 robust σ, directions the surfaces do
//!   not constrain left alone (eigenvalues below 1e-3 of the largest, unknowns scaled to
//!   lengths), converged below 1e-4 rad and 1e-5 m at the smallest distance.
//!
//! On 8 simulated Kinect views with the true turns off the nominal ones by up to ±5° (box,
//! can with ribs, YCB sugar box and mustard bottle; 10 noise seeds each) the worst view is
//! 0.3–0.96° and ≤ 0.7 mm off the truth, against ≥ 3.5° and 2–31 mm for the thesis alone
//! (`cargo test --release -p autodidact-reconstruct --test registration_sim -- --ignored`);
//! registering 8 views takes 0.37–0.47 s in release on this 2-core machine, of which the
//! thesis step 30 ms, the refinement 250–280 ms (`autodidact bench register`).
//! [`refine::AxisFit::angle_sigma_rad`] tells how well each turn was constrained.
//!
//! # Merge ([`merge`])
//!
//! The full-resolution views moved by their poses, a 2 mm voxel grid (centroid per voxel),
//! statistical outlier removal (16 neighbours, 2 σ), radius outlier removal (at least 3
//! neighbours within 6 mm).
//!
//! # Output and quality
//!
//! Per view an `Isometry3<f64>` mapping it into the first view's frame, the turn it implies
//! (to compare with the nominal angle), and leave-one-out figures for both the thesis and
//! the refined pose: the RMS point-to-plane distance of the view to all other registered
//! views and the fraction of its points within 5 mm of them. The search itself (r, Q,
//! `r_opt`, `p_rot`), the axis fit (axis point, turns) and the time of each step come
//! along.
//!
//! # Limits
//!
//! * The views must overlap: at 45° steps each view shares most of its surface with its
//!   neighbours; 4 views of a box at 90° share little more than the top, and stage 1 was
//!   found 4–6° off there (its σ several times that of 8 views: a hint). Turn by less,
//!   or take more views.
//! * A turn the surfaces do not fix (a plain can about its own axis) stays near its start;
//!   the merged cloud is right, the pose is not the truth.
//! * The merged cloud carries no colour; the merge does not weigh views by their quality.
//! * Stage 2 is tested only as far as it must not spoil stage 1 (simulated turns all share
//!   one axis); a re-grasp that moves the axis between turns is not simulated yet.
//!
//! # Errors
//!
//! [`RegistrationError`]: fewer than 2 views, an empty view, a view with fewer than
//! `min_points_per_view` finite points (NaN points are skipped, not refused), a non-finite
//! angle, an angle count that does not match the views ([`nominal_angles`]), a camera on the
//! centroid, an invalid configuration (the dotted key). Nothing panics on bad input.

pub mod config;
pub mod error;
pub mod geometry;
mod kdtree;
pub mod merge;
pub mod refine;
pub mod register;
pub mod service_config;
pub mod session_job;
pub mod support;
pub mod thesis;
pub mod view;

pub use config::{Axis, MergeConfig, RefineConfig, RegistrationConfig, ThesisConfig};
pub use error::RegistrationError;
pub use register::{Registration, Timings, ViewResult, register};
pub use view::{View, nominal_angles};
