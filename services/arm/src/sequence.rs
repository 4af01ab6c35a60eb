//! The grasp execution sequence of thesis 3.2 (fig. 3.2 / 3.7) as a plan of named steps,
//! every motion planned and safety-checked before the first one starts.
//!
//! | step | thesis | motion |
//! |---|---|---|
//! | `above_object` | A → B | joint-space move to the support point p_sup = p_TCP + Δz_sup·ẑ (eq. 3.1), jaws opened |
//! | `descend` | B → C | straight line down to p_TCP |
//! | `close` | D | jaws close until they stop on the object |
//! | `lift` | E | straight line up by the lift height |
//! | `rotate` | E → F | turn by α = 2π/n about the vertical through the TCP |
//! | `lower` | G | straight line down to p_TCP(z) + ε (turned) |
//! | `release` | H | jaws open |
//! | `retreat` | I | straight line up to the (turned) support point |
//! | `homing` | J | joint-space move to the idle pose, the camera's view clear (fig. 3.6) |
//!
//! The first manipulation (fig. 3.1) is the same without `rotate`. `go_idle` rises straight
//! up first when the TCP is near the table, then moves home.

use kinematics::{ArmModel, IkError, IkOptions, Joints};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use shared_types::msg::arm::ArmPhase;
use thiserror::Error;

use crate::config::SequenceConfig;
use crate::safety::{SafetyEnvelope, Unsafe};
use crate::trajectory::{
    MotionLimits, PlanError, Trajectory, cartesian_move, joint_move, turned_about_vertical,
};

/// What the jaws do in a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GripperAction {
    /// Open to this jaw distance (m).
    Open { width_m: f64 },
    /// Close until the jaws stop on an object (or close fully: nothing grasped).
    Close,
}

/// One named step: a segment of arm motion and/or a jaw action, run together.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    pub phase: ArmPhase,
    pub motion: Trajectory,
    pub gripper: Option<GripperAction>,
}

/// The steps of one goal, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub steps: Vec<Step>,
}

impl Plan {
    pub fn duration_s(&self) -> f64 {
        self.steps.iter().map(|s| s.motion.duration_s()).sum()
    }

    pub fn phases(&self) -> Vec<ArmPhase> {
        self.steps.iter().map(|s| s.phase).collect()
    }
}

/// Why a goal is refused (nothing was sent).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Refusal {
    #[error("invalid goal: {0}")]
    InvalidGoal(String),
    #[error("unsafe: {0}")]
    Unsafe(#[from] Unsafe),
    #[error("{step}: unreachable: {error}")]
    Unreachable { step: &'static str, error: IkError },
    #[error("{step}: {error}")]
    Plan {
        step: &'static str,
        error: PlanError,
    },
}

/// Plans goals for one arm.
pub struct Planner<'a> {
    pub model: &'a ArmModel,
    pub safety: &'a SafetyEnvelope,
    pub sequence: &'a SequenceConfig,
    pub limits: MotionLimits,
    pub period_s: f64,
}

fn raised(pose: &Isometry3<f64>, dz: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(pose.translation.vector + Vector3::new(0.0, 0.0, dz)),
        pose.rotation,
    )
}

impl Planner<'_> {
    fn solve(
        &self,
        step: &'static str,
        target: &Isometry3<f64>,
        seed: &Joints,
    ) -> Result<Joints, Refusal> {
        self.safety.check_target(step, target)?;
        let q = self
            .model
            .ik(target, seed, &IkOptions::default())
            .map_err(|error| Refusal::Unreachable { step, error })?
            .joints;
        Ok(q)
    }

    fn checked(
        &self,
        step: &'static str,
        t: Result<Trajectory, PlanError>,
    ) -> Result<Trajectory, Refusal> {
        let t = t.map_err(|error| Refusal::Plan { step, error })?;
        self.safety
            .check_trajectory(step, self.model, &t, &self.limits)?;
        Ok(t)
    }

    fn line(
        &self,
        phase: ArmPhase,
        from: &Joints,
        to: &Isometry3<f64>,
    ) -> Result<Trajectory, Refusal> {
        let step = phase.name();
        self.safety.check_target(step, to)?;
        self.checked(
            step,
            cartesian_move(self.model, from, to, &self.limits, self.period_s),
        )
    }

    fn joints_to(
        &self,
        phase: ArmPhase,
        from: &Joints,
        to: &Joints,
    ) -> Result<Trajectory, Refusal> {
        let step = phase.name();
        self.safety.check_posture(step, self.model, to)?;
        self.checked(
            step,
            joint_move(self.model, from, to, &self.limits, self.period_s),
        )
    }

    /// The grasp execution sequence at `grasp` (the TCP pose of `grasp/pose`), turning the
    /// object by `rotation_rad` (None: the first manipulation), the jaws opened to `opening_m`
    /// (0: the configured pre-grasp opening) plus the margin.
    ///
    /// A parallel gripper holds the same grasp turned by π about its approach axis (the
    /// TCP's z, down for a top-down grasp), with other joints: both are planned and the
    /// quicker one is taken, so a grasp whose first orientation runs the wrist into a limit
    /// or a singularity is not refused for it. When neither can be planned, the refusal is
    /// the one of the orientation given.
    pub fn manipulation(
        &self,
        current: &Joints,
        grasp: &Isometry3<f64>,
        rotation_rad: Option<f64>,
        opening_m: f64,
    ) -> Result<Plan, Refusal> {
        let given = self.manipulation_as_given(current, grasp, rotation_rad, opening_m);
        if matches!(given, Err(Refusal::InvalidGoal(_))) {
            return given;
        }
        let mut twin = *grasp;
        twin.rotation *= UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
        match (
            given,
            self.manipulation_as_given(current, &twin, rotation_rad, opening_m),
        ) {
            (Ok(a), Ok(b)) => Ok(if b.duration_s() < a.duration_s() {
                b
            } else {
                a
            }),
            (Ok(a), Err(_)) => Ok(a),
            (Err(_), Ok(b)) => Ok(b),
            (Err(e), Err(_)) => Err(e),
        }
    }

    fn manipulation_as_given(
        &self,
        current: &Joints,
        grasp: &Isometry3<f64>,
        rotation_rad: Option<f64>,
        opening_m: f64,
    ) -> Result<Plan, Refusal> {
        let seq = self.sequence;
        if !opening_m.is_finite() || opening_m < 0.0 {
            return Err(Refusal::InvalidGoal(format!(
                "opening_width_m is {opening_m}; it must be 0 (default) or a positive width"
            )));
        }
        let opening = if opening_m == 0.0 {
            seq.pregrasp_opening_m
        } else {
            opening_m + seq.opening_margin_m
        };
        // The goal's width travels as f32: 0.068 arrives as 0.06800000369.
        if opening_m > seq.max_opening_m + 1e-6 {
            return Err(Refusal::InvalidGoal(format!(
                "the grasp needs the jaws {:.1} mm apart; the gripper opens {:.1} mm at most",
                opening_m * 1e3,
                seq.max_opening_m * 1e3
            )));
        }
        let opening = opening.min(seq.max_opening_m);
        if let Some(a) = rotation_rad
            && !(a.is_finite() && a.abs() <= std::f64::consts::PI + 1e-6)
        {
            return Err(Refusal::InvalidGoal(format!(
                "rotation_rad is {a}; 2π/n must be within ±π (n ≥ 2)"
            )));
        }
        let support = raised(grasp, seq.support_height_m);
        let lifted = raised(grasp, seq.lift_height_m);
        let alpha = rotation_rad.unwrap_or(0.0);
        let turned_lifted = turned_about_vertical(&lifted, alpha);
        let placed = raised(&turned_about_vertical(grasp, alpha), seq.place_offset_m);
        let turned_support = turned_about_vertical(&support, alpha);

        let mut steps = Vec::new();
        let q_support = self.solve(ArmPhase::AboveObject.name(), &support, current)?;
        let above = self.joints_to(ArmPhase::AboveObject, current, &q_support)?;
        steps.push(Step {
            phase: ArmPhase::AboveObject,
            motion: above,
            gripper: Some(GripperAction::Open { width_m: opening }),
        });
        let mut at = q_support;
        let push_line =
            |steps: &mut Vec<Step>, phase: ArmPhase, to: &Isometry3<f64>, at: &mut Joints| {
                let t = self.line(phase, at, to)?;
                *at = t.end();
                steps.push(Step {
                    phase,
                    motion: t,
                    gripper: None,
                });
                Ok::<(), Refusal>(())
            };
        push_line(&mut steps, ArmPhase::Descend, grasp, &mut at)?;
        steps.push(Step {
            phase: ArmPhase::Close,
            motion: Trajectory::still(at, self.period_s),
            gripper: Some(GripperAction::Close),
        });
        push_line(&mut steps, ArmPhase::Lift, &lifted, &mut at)?;
        if rotation_rad.is_some() {
            push_line(&mut steps, ArmPhase::Rotate, &turned_lifted, &mut at)?;
        }
        push_line(&mut steps, ArmPhase::Lower, &placed, &mut at)?;
        steps.push(Step {
            phase: ArmPhase::Release,
            motion: Trajectory::still(at, self.period_s),
            gripper: Some(GripperAction::Open { width_m: opening }),
        });
        push_line(&mut steps, ArmPhase::Retreat, &turned_support, &mut at)?;
        let home = self.joints_to(ArmPhase::Homing, &at, &seq.idle_joints)?;
        steps.push(Step {
            phase: ArmPhase::Homing,
            motion: home,
            gripper: None,
        });
        Ok(Plan { steps })
    }

    /// To the idle pose; from a TCP lower than the safe height above the table, straight up
    /// first.
    pub fn go_idle(&self, current: &Joints) -> Result<Plan, Refusal> {
        let mut steps = Vec::new();
        let mut at = *current;
        let tcp = self.model.fk(current);
        let safe_z = self.safety.config().table_top_z_m + self.sequence.safe_height_m;
        if tcp.translation.z < safe_z {
            let up = raised(&tcp, safe_z - tcp.translation.z);
            let t = self.checked(
                ArmPhase::Retreat.name(),
                cartesian_move(self.model, &at, &up, &self.limits, self.period_s),
            )?;
            at = t.end();
            steps.push(Step {
                phase: ArmPhase::Retreat,
                motion: t,
                gripper: None,
            });
        }
        let home = self.joints_to(ArmPhase::Homing, &at, &self.sequence.idle_joints)?;
        steps.push(Step {
            phase: ArmPhase::Homing,
            motion: home,
            gripper: None,
        });
        Ok(Plan { steps })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SafetyConfig;
    use nalgebra::UnitQuaternion;

    /// A top-down grasp (approach along −z, closing along base y turned by `yaw`).
    pub(crate) fn top_down(x: f64, y: f64, z: f64, yaw: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
                * UnitQuaternion::from_euler_angles(0.0, std::f64::consts::PI, 0.0),
        )
    }

    fn planner<'a>(
        model: &'a ArmModel,
        safety: &'a SafetyEnvelope,
        seq: &'a SequenceConfig,
    ) -> Planner<'a> {
        Planner {
            model,
            safety,
            sequence: seq,
            limits: MotionLimits::default(),
            period_s: 0.01,
        }
    }

    #[test]
    fn the_sequence_has_the_thesis_steps_and_ends_home() {
        let model = ArmModel::default();
        let safety = SafetyEnvelope::new(SafetyConfig::default());
        let seq = SequenceConfig::default();
        let p = planner(&model, &safety, &seq);
        let grasp = top_down(0.45, -0.2, 0.56, 0.3);
        let plan = p
            .manipulation(&[0.0; 7], &grasp, Some(std::f64::consts::TAU / 6.0), 0.05)
            .unwrap();
        use ArmPhase::*;
        assert_eq!(
            plan.phases(),
            vec![
                AboveObject,
                Descend,
                Close,
                Lift,
                Rotate,
                Lower,
                Release,
                Retreat,
                Homing
            ]
        );
        // The grasp is reached, the object put down turned by 60° at the grasp height + ε.
        let at_grasp = model.fk(&plan.steps[1].motion.end());
        assert!((at_grasp.translation.vector - grasp.translation.vector).norm() < 1e-3);
        let placed = model.fk(&plan.steps[5].motion.end());
        assert!((placed.translation.z - 0.565).abs() < 1e-3);
        // (The grasp as given or its twin, whichever was quicker: turned from where it was.)
        let turn = at_grasp.rotation.inverse() * placed.rotation;
        assert!((turn.angle() - std::f64::consts::TAU / 6.0).abs() < 2e-3);
        assert_eq!(plan.steps.last().unwrap().motion.end(), [0.0; 7]);
        let first = p.manipulation(&[0.0; 7], &grasp, None, 0.05).unwrap();
        assert!(!first.phases().contains(&Rotate));
    }

    #[test]
    fn a_grasp_the_wrist_cannot_reach_is_taken_turned_by_half_a_turn() {
        let model = ArmModel::default();
        let safety = SafetyEnvelope::new(SafetyConfig::default());
        let seq = SequenceConfig::default();
        let p = planner(&model, &safety, &seq);
        let turn = Some(std::f64::consts::FRAC_PI_4);
        let (mut given_failed, mut failed) = (Vec::new(), Vec::new());
        for k in 0..72 {
            let yaw = f64::from(k) * 5f64.to_radians();
            let grasp = top_down(0.45, -0.2, 0.56, yaw);
            if p.manipulation_as_given(&[0.0; 7], &grasp, turn, 0.05)
                .is_err()
            {
                given_failed.push(k * 5);
            }
            match p.manipulation(&[0.0; 7], &grasp, turn, 0.05) {
                Ok(plan) => {
                    // The jaws close on the same line: the grasp as given or its twin.
                    let at = model.fk(&plan.steps[1].motion.end());
                    assert!((at.translation.vector - grasp.translation.vector).norm() < 1e-3);
                    let off = (grasp.rotation.inverse() * at.rotation).angle();
                    assert!(
                        off < 2e-3 || (off - std::f64::consts::PI).abs() < 2e-3,
                        "yaw {}: {off}",
                        k * 5
                    );
                }
                Err(_) => failed.push(k * 5),
            }
        }
        println!("as given, refused at yaw {given_failed:?}; with the twin {failed:?}");
        assert!(
            !given_failed.is_empty(),
            "the sweep no longer needs the twin: widen it"
        );
        assert!(failed.len() <= given_failed.len());
        assert!(failed.is_empty(), "refused at yaw {failed:?}");
    }

    #[test]
    fn unsafe_goals_are_refused_with_the_step() {
        let model = ArmModel::default();
        let safety = SafetyEnvelope::new(SafetyConfig::default());
        let seq = SequenceConfig::default();
        let p = planner(&model, &safety, &seq);
        // Below the table.
        let e = p
            .manipulation(&[0.0; 7], &top_down(0.45, -0.2, 0.501, 0.0), None, 0.05)
            .unwrap_err();
        assert!(e.to_string().contains("table"), "{e}");
        // Out of the box.
        let e = p
            .manipulation(&[0.0; 7], &top_down(1.5, 0.0, 0.6, 0.0), None, 0.05)
            .unwrap_err();
        assert!(e.to_string().contains("workspace"), "{e}");
        // Inside the box but out of reach.
        let e = p
            .manipulation(&[0.0; 7], &top_down(1.1, 0.4, 0.6, 0.0), None, 0.05)
            .unwrap_err();
        assert!(matches!(e, Refusal::Unreachable { .. }), "{e}");
        // Values that travel as f32 (the goal message): the PG70's full 69 mm and n = 2.
        let edge = p.manipulation(
            &[0.0; 7],
            &top_down(0.45, -0.2, 0.56, 0.3),
            Some(f64::from(std::f32::consts::PI)),
            f64::from(0.069_f32),
        );
        assert!(edge.is_ok(), "{edge:?}");
        // Too wide.
        let e = p
            .manipulation(&[0.0; 7], &top_down(0.45, -0.2, 0.56, 0.0), None, 0.09)
            .unwrap_err();
        assert!(e.to_string().contains("opens"), "{e}");
    }
}
