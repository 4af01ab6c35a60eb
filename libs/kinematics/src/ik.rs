//! Inverse kinematics of the 7-DOF LWA 4D: damped least squares on the 6-D pose error, the
//! redundant (7th) degree of freedom resolved towards the seed, joint limits respected.
//!
//! Why this design (hardware reference 2.2: an S-R-S arm with ±2.1 rad shoulder/elbow/wrist
//! limits):
//! * **Damped least squares** `Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e` stays bounded at singularities (the
//!   home pose, all zeros, is one: joints 1, 3, 5 and 7 are collinear there). λ² grows with the
//!   pose error (Levenberg–Marquardt: cautious far from the goal, Gauss–Newton near it) and a
//!   little when the manipulability √det(J Jᵀ) drops (Nakamura–Hanafusa), so the answer is
//!   sub-millimetre even for targets at the border of the workspace.
//! * **Null space towards the seed**: the step's null-space part pulls every joint back towards
//!   the seed, weighted by 1/v²ᵢ (seconds at each joint's maximum velocity), so of the
//!   infinitely many solutions the one nearest the current posture is found, and a trajectory
//!   solved sample by sample does not flip its elbow. The pull fades in the last centimetre
//!   (its second-order pose change would fight the task there).
//! * **Polish**: once within the tolerances, one more plain Gauss–Newton step (kept if
//!   better) takes the error from up to the tolerance to microns in most cases, so the
//!   samples of a trajectory do not jitter by the tolerance.
//! * **Limits**: each step is clamped into [lower, upper]; a joint at a limit that the step
//!   pushes further out is taken out of the Jacobian for that step, so the other six do the
//!   work instead of the solver stalling against the limit.
//! * **Restarts**: if the seed does not converge, a few seeds perturbed by a fixed-seed
//!   generator (deterministic: the same call gives the same answer) are tried; of those that
//!   converge the one nearest the seed is returned.
//! * A cheap **reachability test** first: the wrist centre (the TCP minus the tool offset,
//!   where the axes of joints 6 and 7 meet) must be within upper arm + forearm of the shoulder.
//!
//! Everything in the loop is fixed-size (`Matrix6x7`, a 6×6 Cholesky): no allocation.

use nalgebra::{Isometry3, Matrix6, SVector, Vector6};

use crate::jacobian::Matrix6x7;
use crate::model::{ARM_DOF, ArmModel, Joints};

type JointVector = SVector<f64, ARM_DOF>;

/// Solver settings. The defaults give sub-millimetre answers in well under a millisecond.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Converged when the TCP is this close to the target (m). Default 1e-4.
    pub position_tolerance_m: f64,
    /// … and its orientation this close (rad, the angle of the rotation between them).
    /// Default 1e-3.
    pub orientation_tolerance_rad: f64,
    /// Iterations per attempt (seed or restart). Default 100.
    pub max_iterations: u32,
    /// Restarts from perturbed seeds when the seed does not converge. Default 8.
    pub restarts: u32,
    /// Restarts stop once this many have converged (the one nearest the seed wins).
    /// Default 2.
    pub restart_solutions: u32,
    /// Fraction of the (weighted) way back to the seed taken per iteration in the null space.
    /// Default 0.1.
    pub null_space_gain: f64,
    /// Largest change of one joint per iteration (rad). Default 0.4.
    pub max_step_rad: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            position_tolerance_m: 1e-4,
            orientation_tolerance_rad: 1e-3,
            max_iterations: 100,
            restarts: 8,
            restart_solutions: 2,
            null_space_gain: 0.1,
            max_step_rad: 0.4,
        }
    }
}

/// A converged solution, within the joint limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    pub joints: Joints,
    /// Iterations over all attempts.
    pub iterations: u32,
    /// Distance of the solution's TCP from the target (m).
    pub position_error_m: f64,
    /// Angle between the solution's TCP orientation and the target's (rad).
    pub orientation_error_rad: f64,
}

/// Why there is no solution, worded for the operator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// A NaN or infinite number in the target or the seed, or a non-unit rotation.
    #[error("invalid IK request: {reason}")]
    InvalidTarget { reason: String },
    /// The wrist centre is farther from the shoulder than upper arm + forearm (or closer than
    /// their difference): no joint values can place the TCP there.
    #[error("{}", out_of_reach_message(*.distance_m, *.reach_m, *.min_reach_m))]
    OutOfReach {
        /// Shoulder → wrist centre of the target (m).
        distance_m: f64,
        /// The most it can be (m).
        reach_m: f64,
        /// The least it can be (m).
        min_reach_m: f64,
    },
    /// The pose needs a joint beyond its limit: the solver converges only outside the limits,
    /// or its best attempt ends with this joint held at its limit.
    #[error(
        "target blocked by a joint limit: {name} would have to go beyond {limit_rad:.3} rad \
         (nearest pose within the limits is {} off)",
        offset(*.position_error_m, *.orientation_error_rad)
    )]
    JointLimits {
        /// 0-based index of the joint.
        joint: usize,
        name: String,
        /// The limit it is held at (rad).
        limit_rad: f64,
        position_error_m: f64,
        orientation_error_rad: f64,
    },
    /// No attempt got within the tolerances (typically a pose at the border of the
    /// workspace or a singularity).
    #[error(
        "IK did not converge in {iterations} iterations: the nearest pose found is {} off the \
         target (at the border of the workspace?)",
        offset(*.position_error_m, *.orientation_error_rad)
    )]
    NotConverged {
        position_error_m: f64,
        orientation_error_rad: f64,
        iterations: u32,
    },
}

/// "12.3 mm and 0.045 rad", small values in µm and µrad so that they do not read as zero.
fn offset(position_m: f64, orientation_rad: f64) -> String {
    let position = if position_m >= 1e-3 {
        format!("{:.1} mm", position_m * 1e3)
    } else {
        format!("{:.1} µm", position_m * 1e6)
    };
    let orientation = if orientation_rad >= 1e-3 {
        format!("{orientation_rad:.3} rad")
    } else {
        format!("{:.1} µrad", orientation_rad * 1e6)
    };
    format!("{position} and {orientation}")
}

fn out_of_reach_message(distance_m: f64, reach_m: f64, min_reach_m: f64) -> String {
    if distance_m > reach_m {
        format!(
            "target out of reach: its wrist centre is {distance_m:.3} m from the shoulder, \
             {:.3} m beyond the arm's reach of {reach_m:.3} m (upper arm + forearm)",
            distance_m - reach_m
        )
    } else {
        format!(
            "target out of reach: its wrist centre is {distance_m:.3} m from the shoulder, \
             {:.3} m closer than the {min_reach_m:.3} m the arm can fold to",
            min_reach_m - distance_m
        )
    }
}

/// Damping λ² = ERROR_DAMPING·|e|² + MIN_DAMPING_SQ, plus SINGULAR_DAMPING_SQ·(1 − w/w₀)² when
/// the manipulability w is below w₀. ½|e|² is Sugihara's Levenberg–Marquardt choice; it did
/// best from the home pose (p99 48 µs against 109 µs with 0.1). The singular term is small and
/// acts only very close to a singularity: larger (1e-3 below 2e-3) it slowed targets at the
/// border of the workspace (elbow straight) so much that some ended 0.1–0.6 mm off, and 1e-5
/// still failed 0.2 % of such targets with 1e-7 m tolerance.
const ERROR_DAMPING: f64 = 0.5;
const MIN_DAMPING_SQ: f64 = 1e-8;
const SINGULAR_DAMPING_SQ: f64 = 1e-6;
/// Manipulability √det(J Jᵀ) below which the singular damping sets in; the LWA 4D's is about
/// 0.03 in the median random posture, below 0.005 in one of ten, below 3e-4 in one of a
/// hundred.
const MANIPULABILITY_THRESHOLD: f64 = 2e-4;
/// Regularisation of the null-space projector I − J⁺J (J Jᵀ's eigenvalues are 1e-7–1 here).
const PROJECTOR_DAMPING_SQ: f64 = 1e-10;
/// Pose error (m and rad together) below which the null-space pull fades out: from the home
/// pose this cut the worst case from 42 to 25 iterations.
const PULL_FADE_ERROR: f64 = 0.01;
/// Errors below these need no polishing step (m, rad).
const POLISHED_M: f64 = 1e-7;
const POLISHED_RAD: f64 = 1e-6;
/// A joint this close to a limit counts as on it (rad).
const AT_LIMIT: f64 = 1e-9;

/// The result of one attempt from one start.
#[derive(Debug, Clone, Copy)]
struct Attempt {
    q: Joints,
    iterations: u32,
    position_error: f64,
    orientation_error: f64,
    converged: bool,
    /// A joint the last step held at its limit.
    blocked: Option<usize>,
}

impl Attempt {
    /// Orders failed attempts: metres plus radians scaled to the arm's size.
    fn score(&self) -> f64 {
        self.position_error + 0.3 * self.orientation_error
    }
}

/// SplitMix64: a tiny deterministic generator for restart seeds (no global RNG, no
/// dependency; quality is irrelevant here).
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Position error and rotation error (axis · angle), both in the base frame.
fn pose_error(target: &Isometry3<f64>, current: &Isometry3<f64>) -> Vector6<f64> {
    let ep = target.translation.vector - current.translation.vector;
    let eo = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(ep.x, ep.y, ep.z, eo.x, eo.y, eo.z)
}

impl ArmModel {
    /// Joint values that put the TCP at `target` (robot base frame), nearest to `seed` (the
    /// current posture; clamped into the limits first). The solution satisfies
    /// [`ArmModel::check_limits`] and is within `opts`' tolerances.
    pub fn ik(
        &self,
        target: &Isometry3<f64>,
        seed: &Joints,
        opts: &IkOptions,
    ) -> Result<IkSolution, IkError> {
        self.check_request(target, seed)?;
        let reach = self.wrist_reach();
        let distance_m = (self.wrist_centre(target) - reach.shoulder).norm();
        if distance_m > reach.max_m + 1e-9 || distance_m < reach.min_m - 1e-9 {
            return Err(IkError::OutOfReach {
                distance_m,
                reach_m: reach.max_m,
                min_reach_m: reach.min_m,
            });
        }
        let seed = self.clamp(seed);
        let weights = self.posture_weights();
        let first = self.attempt(target, &seed, &seed, &weights, opts, true);
        let mut iterations = first.iterations;
        if first.converged {
            return Ok(solution(&first, iterations));
        }

        let mut best_failure = first;
        let mut best: Option<(Attempt, f64)> = None;
        let mut converged = 0;
        let mut rng = SplitMix64(0x4c57_4134_4421_4b21);
        for k in 0..opts.restarts {
            let start = self.restart_seed(&seed, k, opts.restarts, &mut rng);
            let a = self.attempt(target, &start, &seed, &weights, opts, true);
            iterations += a.iterations;
            if a.converged {
                let d = self.posture_distance_s(&a.q, &seed);
                if best.as_ref().is_none_or(|(_, bd)| d < *bd) {
                    best = Some((a, d));
                }
                converged += 1;
                if converged >= opts.restart_solutions.max(1) {
                    break;
                }
            } else if a.score() < best_failure.score() {
                best_failure = a;
            }
        }
        if let Some((a, _)) = best {
            return Ok(solution(&a, iterations));
        }

        // Why not: would the pose be reached without the limits?
        let free = self.attempt(target, &seed, &seed, &weights, opts, false);
        iterations += free.iterations;
        // The joint the free solution takes farthest out, else the one the best attempt
        // ended held at; the limit is the one nearer to where that joint wanted to go.
        let blocked = free
            .converged
            .then(|| self.worst_violation(&free.q))
            .flatten()
            .map(|(v, _)| (v.joint, free.q[v.joint]))
            .or(best_failure.blocked.map(|i| (i, best_failure.q[i])));
        if let Some((joint, wanted)) = blocked {
            let j = self.joint(joint);
            let limit_rad = if wanted < 0.5 * (j.lower_rad + j.upper_rad) {
                j.lower_rad
            } else {
                j.upper_rad
            };
            return Err(IkError::JointLimits {
                joint,
                name: j.name.clone(),
                limit_rad,
                position_error_m: best_failure.position_error,
                orientation_error_rad: best_failure.orientation_error,
            });
        }
        Err(IkError::NotConverged {
            position_error_m: best_failure.position_error,
            orientation_error_rad: best_failure.orientation_error,
            iterations,
        })
    }

    /// Weighted distance between two postures: √Σ((aᵢ − bᵢ)/vᵢ)², in seconds at each joint's
    /// maximum velocity (a slow shoulder joint's radian counts more than a fast wrist's).
    pub fn posture_distance_s(&self, a: &Joints, b: &Joints) -> f64 {
        self.joints()
            .iter()
            .zip(a.iter().zip(b))
            .map(|(j, (x, y))| ((x - y) / j.max_velocity_rad_s).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    fn check_request(&self, target: &Isometry3<f64>, seed: &Joints) -> Result<(), IkError> {
        let t = &target.translation.vector;
        let r = target.rotation.quaternion();
        if !t.iter().all(|v| v.is_finite()) {
            return Err(IkError::InvalidTarget {
                reason: format!("the target position {:?} is not finite", t.as_slice()),
            });
        }
        if !r.coords.iter().all(|v| v.is_finite()) || (r.norm() - 1.0).abs() > 1e-6 {
            return Err(IkError::InvalidTarget {
                reason: format!(
                    "the target orientation {:?} is not a unit quaternion",
                    r.coords.as_slice()
                ),
            });
        }
        if let Some(i) = seed.iter().position(|v| !v.is_finite()) {
            return Err(IkError::InvalidTarget {
                reason: format!("the seed's {} is {}", self.joint(i).name, seed[i]),
            });
        }
        Ok(())
    }

    /// 1/v²ᵢ normalised to at most 1: the metric of [`Self::posture_distance_s`].
    fn posture_weights(&self) -> JointVector {
        let w = JointVector::from_fn(|i, _| self.joint(i).max_velocity_rad_s.powi(-2));
        w / w.max()
    }

    /// Restart `k` of `n`: the seed perturbed by up to 0.5, 1.0, … rad per joint; the last
    /// third anywhere within the limits.
    fn restart_seed(&self, seed: &Joints, k: u32, n: u32, rng: &mut SplitMix64) -> Joints {
        let anywhere = 3 * k >= 2 * n;
        std::array::from_fn(|i| {
            let j = self.joint(i);
            let u = rng.next_unit();
            if anywhere {
                j.lower_rad + u * (j.upper_rad - j.lower_rad)
            } else {
                let spread = 0.5 * f64::from(k + 1);
                j.clamp(seed[i] + (2.0 * u - 1.0) * spread)
            }
        })
    }

    /// Damped least squares from `start`, the null space pulling towards `seed`.
    fn attempt(
        &self,
        target: &Isometry3<f64>,
        start: &Joints,
        seed: &Joints,
        weights: &JointVector,
        opts: &IkOptions,
        limits: bool,
    ) -> Attempt {
        let mut q = JointVector::from(*start);
        let seed = JointVector::from(*seed);
        let mut blocked = None;
        let mut iterations = 0;
        let mut within_tolerance: Option<Attempt> = None;
        loop {
            let frames = self.fk_frames(&q.into());
            let e = pose_error(target, &frames[ARM_DOF]);
            let position_error = e.fixed_rows::<3>(0).norm();
            let orientation_error = e.fixed_rows::<3>(3).norm();
            let converged = position_error < opts.position_tolerance_m
                && orientation_error < opts.orientation_tolerance_rad;
            let here = Attempt {
                q: q.into(),
                iterations,
                position_error,
                orientation_error,
                converged,
                blocked,
            };
            if let Some(before) = within_tolerance {
                // After the polishing step: the better of the two.
                return if converged && here.score() <= before.score() {
                    here
                } else {
                    Attempt {
                        iterations,
                        ..before
                    }
                };
            }
            if converged {
                if position_error < POLISHED_M && orientation_error < POLISHED_RAD {
                    return here;
                }
                // Within tolerance: one more step. Convergence is quadratic by now, so it
                // takes e.g. 0.1 mm to microns for a fraction of a microsecond; a trajectory
                // solved sample by sample would otherwise carry tolerance-sized jitter.
                within_tolerance = Some(here);
            } else if iterations >= opts.max_iterations {
                return here;
            }
            iterations += 1;
            let jac = self.jacobian_from_frames(&frames);
            let damping = damping_sq(&jac, &e);
            // The pull's own (second-order) pose change fights the last millimetres: it fades
            // below PULL_FADE_ERROR, and the polishing step is pure Gauss–Newton.
            let pull = if within_tolerance.is_some() {
                JointVector::zeros()
            } else {
                let fade = (e.norm() / PULL_FADE_ERROR).min(1.0);
                (seed - q).component_mul(weights) * (opts.null_space_gain * fade)
            };
            let mut free = [true; ARM_DOF];
            let mut dq = JointVector::zeros();
            blocked = None;
            // At most one pass per joint: each pass either takes a joint out or ends.
            for _ in 0..ARM_DOF {
                dq = dls_step(&jac, &e, &pull, &free, damping);
                if !limits {
                    break;
                }
                let mut changed = false;
                for i in 0..ARM_DOF {
                    let j = self.joint(i);
                    let pushes_out = (q[i] >= j.upper_rad - AT_LIMIT && dq[i] > 0.0)
                        || (q[i] <= j.lower_rad + AT_LIMIT && dq[i] < 0.0);
                    if free[i] && pushes_out {
                        free[i] = false;
                        blocked = Some(i);
                        changed = true;
                    }
                }
                if !changed {
                    break;
                }
            }
            let largest = dq.amax();
            if largest > opts.max_step_rad {
                dq *= opts.max_step_rad / largest;
            }
            q += dq;
            if limits {
                for i in 0..ARM_DOF {
                    q[i] = self.joint(i).clamp(q[i]);
                }
            }
        }
    }
}

fn solution(a: &Attempt, iterations: u32) -> IkSolution {
    IkSolution {
        joints: a.q,
        iterations,
        position_error_m: a.position_error,
        orientation_error_rad: a.orientation_error,
    }
}

/// λ² from the pose error and the manipulability √det(J Jᵀ).
fn damping_sq(jac: &Matrix6x7<f64>, e: &Vector6<f64>) -> f64 {
    let jjt = jac * jac.transpose();
    let manipulability: f64 = (jjt + Matrix6::identity() * 1e-12)
        .cholesky()
        .map_or(0.0, |c| c.l_dirty().diagonal().product());
    let singular = if manipulability < MANIPULABILITY_THRESHOLD {
        SINGULAR_DAMPING_SQ * (1.0 - manipulability / MANIPULABILITY_THRESHOLD).powi(2)
    } else {
        0.0
    };
    ERROR_DAMPING * e.norm_squared() + MIN_DAMPING_SQ + singular
}

/// One damped least-squares step with the null-space term, joints not `free` held still:
/// Δq = J⁺e + (I − J⁺J)·pull with J⁺ = Jᵀ(J Jᵀ + λ²I)⁻¹.
fn dls_step(
    jac: &Matrix6x7<f64>,
    e: &Vector6<f64>,
    pull: &JointVector,
    free: &[bool; ARM_DOF],
    damping_sq: f64,
) -> JointVector {
    let mut j = *jac;
    let mut pull = *pull;
    for i in 0..ARM_DOF {
        if !free[i] {
            j.column_mut(i).fill(0.0);
            pull[i] = 0.0;
        }
    }
    let jjt = j * j.transpose();
    // λ² > 0 makes both matrices positive definite; the fallbacks only guard against NaN.
    let Some(damped) = (jjt + Matrix6::identity() * damping_sq).cholesky() else {
        return JointVector::zeros();
    };
    let task = j.transpose() * damped.solve(e);
    // The projector uses (almost) no damping: with λ² it would let the pull leak into the
    // task directions that are weak near a singularity, and fight the task there.
    let Some(exact) = (jjt + Matrix6::identity() * PROJECTOR_DAMPING_SQ).cholesky() else {
        return task;
    };
    let null = pull - j.transpose() * exact.solve(&(j * pull));
    task + null
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_offsets_do_not_read_as_zero() {
        assert_eq!(offset(0.0123, 0.045), "12.3 mm and 0.045 rad");
        assert_eq!(offset(2.5e-7, 3e-6), "0.2 µm and 3.0 µrad");
    }

    #[test]
    fn restart_seeds_are_within_the_limits_and_repeatable() {
        let arm = ArmModel::default();
        let seed = [3.0, 2.0, -3.0, 2.1, 0.0, -2.0, 2.9];
        let seeds = || {
            let mut rng = SplitMix64(1);
            (0..8)
                .map(|k| arm.restart_seed(&seed, k, 8, &mut rng))
                .collect::<Vec<_>>()
        };
        let a = seeds();
        assert_eq!(a, seeds());
        for s in &a {
            arm.check_limits(s).unwrap();
        }
    }
}
