//! What the supervisor sees, turned into [`Event`]s for the [`Machine`]: the latest tracked
//! frame, grasp and arm state, each with the time it was taken, judged against what the
//! current state waits for. Pure functions of their inputs (no clock, no IPC), so the
//! freshness rules are unit-tested.
//!
//! Freshness is the heart of it: a view or a grasp counts only if its frame was *captured*
//! after the moment the state started waiting (the arm reached home, the previous view was
//! stored), because a frame taken while the arm was still in the camera's view (fig. 3.6), or
//! before the object was turned, would be the wrong view.

use shared_types::msg::arm::{ArmPhase, ArmState, StepStatus};
use shared_types::msg::grasp::GraspVerdict;
use shared_types::msg::tracked::TrackStatus;

use crate::machine::{Event, Machine, State};

/// How long a new goal may take to appear in `arm/state` (ns).
const GOAL_GRACE_NS: u64 = 2_000_000_000;

/// A new track this close (across the vertical, m) to where the timeline's object was last
/// tracked is that object again: the tracker lost it (the arm hid it, or it moved when put
/// down) and locked it under a new id.
pub const RELOCK_RADIUS_M: f32 = 0.05;

/// The latest tracked frame's summary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedSeen {
    pub capture_stamp_ns: u64,
    pub status: TrackStatus,
    pub track_id: u32,
    pub full_points: u32,
    /// The tracked object's centroid (base frame, m).
    pub centroid_m: [f32; 3],
}

/// The latest grasp answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspSeen {
    /// Capture stamp of the frame the grasp was computed from.
    pub capture_stamp_ns: u64,
    pub verdict: GraspVerdict,
    pub track_id: u32,
}

/// What the observer remembers between calls.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Observer {
    /// Frames (capture stamps) before this do not count for the current wait.
    pub fresh_after_ns: u64,
    /// When the current wait started (monotonic ns), for its timeout.
    pub waiting_since_ns: u64,
    /// The goal the arm is running for us.
    pub goal_id: Option<u64>,
    /// Not-graspable answers from fresh frames in a row.
    pub refusals: u32,
    /// The track of the timeline (0 until locked).
    pub track_id: u32,
    /// Where the timeline's object was last tracked while at rest (x, y in the base frame).
    pub object_xy: Option<[f32; 2]>,
    /// Capture stamp of the last grasp answer counted (each frame counts once).
    last_grasp_ns: u64,
}

/// Limits of the waits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Not-graspable answers from fresh frames before [`Event::NoGrasp`].
    pub refusals: u32,
    pub grasp_ns: u64,
    pub retrack_ns: u64,
    pub arm_goal_ns: u64,
    pub reconstruct_ns: u64,
}

impl Observer {
    /// A new wait starts now: only frames captured after `now_ns` count.
    pub fn restart_wait(&mut self, now_ns: u64) {
        self.fresh_after_ns = now_ns;
        self.waiting_since_ns = now_ns;
        self.refusals = 0;
    }

    /// Keeps the timeline's track: where its object rests, and a new track id for it when
    /// the tracker re-locked it there (its grasps would otherwise be ignored until the
    /// grasp timeout gave the object up).
    fn follow_relock(&mut self, t: &TrackedSeen) {
        let xy = [t.centroid_m[0], t.centroid_m[1]];
        if t.track_id == self.track_id || self.track_id == 0 {
            self.object_xy = Some(xy);
            return;
        }
        if let Some(at) = self.object_xy
            && (at[0] - xy[0]).hypot(at[1] - xy[1]) <= RELOCK_RADIUS_M
        {
            tracing::info!(
                from = self.track_id,
                to = t.track_id,
                "the object was re-locked under a new track id"
            );
            self.track_id = t.track_id;
            self.object_xy = Some(xy);
        }
    }

    fn timed_out(&self, now_ns: u64, limit_ns: u64) -> bool {
        now_ns.saturating_sub(self.waiting_since_ns) > limit_ns
    }

    /// The event the observations give for `machine`'s state, if any.
    pub fn event(
        &mut self,
        machine: &Machine,
        tracked: Option<&TrackedSeen>,
        grasp: Option<&GraspSeen>,
        arm: Option<&ArmState>,
        now_ns: u64,
        limits: &Limits,
    ) -> Option<Event> {
        // An arm fault matters in every state.
        if let Some(a) = arm
            && a.is_faulted()
            && machine.state() != State::ArmFault
        {
            return Some(Event::ArmFault);
        }
        if matches!(machine.state(), State::AwaitGrasp | State::AwaitView)
            && let Some(t) = tracked
            && t.status == TrackStatus::Tracking
        {
            self.follow_relock(t);
        }
        match machine.state() {
            State::WaitObject | State::AwaitGrasp => {
                // The arm is still on its way (home after a failed grasp, or after a
                // restart): it would refuse a goal, and on the robot it hides the object.
                // Only frames captured once it is done count.
                if arm.is_some_and(|a| a.goal_status() == Some(StepStatus::Running)) {
                    self.fresh_after_ns = self.fresh_after_ns.max(now_ns);
                    if machine.state() == State::AwaitGrasp
                        && self.timed_out(now_ns, limits.grasp_ns)
                    {
                        return Some(Event::Timeout);
                    }
                    return None;
                }
                let track_ok = |t: u32| self.track_id == 0 || t == self.track_id;
                if let Some(g) = grasp
                    && g.capture_stamp_ns > self.fresh_after_ns
                    && g.capture_stamp_ns > self.last_grasp_ns
                    && track_ok(g.track_id)
                {
                    self.last_grasp_ns = g.capture_stamp_ns;
                    if g.verdict == GraspVerdict::Valid {
                        self.track_id = g.track_id;
                        return Some(Event::GraspReady);
                    }
                    self.refusals += 1;
                    if self.refusals >= limits.refusals {
                        return Some(Event::NoGrasp);
                    }
                }
                if machine.state() == State::AwaitGrasp {
                    let lost = tracked.is_some_and(|t| {
                        t.capture_stamp_ns > self.fresh_after_ns
                            && t.status != TrackStatus::Tracking
                    });
                    if lost && self.timed_out(now_ns, limits.retrack_ns) {
                        return Some(Event::ObjectLost);
                    }
                    if self.timed_out(now_ns, limits.grasp_ns) {
                        return Some(Event::Timeout);
                    }
                }
                None
            }
            State::FirstManipulation | State::Manipulating => {
                // The arm runs another goal or none (it restarted, or a goal this process
                // resumed waiting for is unknown to it): after a grace period for the first
                // state message of a new goal, that goal has failed.
                if let Some(a) = arm
                    && Some(a.goal_id) != self.goal_id
                    && a.goal_status() != Some(StepStatus::Running)
                    && self.timed_out(now_ns, GOAL_GRACE_NS)
                {
                    return Some(Event::ArmFailed);
                }
                if let Some(a) = arm
                    && Some(a.goal_id) == self.goal_id
                {
                    // Jaws closed without holding while carrying: the grasp did not hold.
                    let carrying = matches!(
                        a.phase(),
                        Some(ArmPhase::Lift | ArmPhase::Rotate | ArmPhase::Lower)
                    );
                    if carrying && a.holding_object == 0 {
                        return Some(Event::GraspSlipped);
                    }
                    match a.goal_status() {
                        Some(StepStatus::Done) => return Some(Event::ArmDone),
                        Some(StepStatus::Failed) => {
                            let text = a.fault_text.as_str();
                            return Some(if text.contains("nothing grasped") {
                                Event::GraspSlipped
                            } else {
                                Event::ArmFailed
                            });
                        }
                        _ => {}
                    }
                }
                self.timed_out(now_ns, limits.arm_goal_ns)
                    .then_some(Event::Timeout)
            }
            State::AwaitView => {
                if let Some(t) = tracked
                    && t.capture_stamp_ns > self.fresh_after_ns
                {
                    if t.status == TrackStatus::Tracking && t.full_points > 0 {
                        return Some(Event::FreshView);
                    }
                    if self.timed_out(now_ns, limits.retrack_ns) {
                        return Some(Event::ObjectLost);
                    }
                }
                self.timed_out(now_ns, limits.retrack_ns)
                    .then_some(Event::Timeout)
            }
            State::Reconstructing => self
                .timed_out(now_ns, limits.reconstruct_ns)
                .then_some(Event::Timeout),
            State::ArmFault => arm.filter(|a| !a.is_faulted()).map(|_| Event::ArmRecovered),
            // The store answers synchronously (ViewStored / StoreFailed).
            State::StoringView => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::msg::FixedText;

    const S: u64 = 1_000_000_000;

    fn limits() -> Limits {
        Limits {
            refusals: 3,
            grasp_ns: 20 * S,
            retrack_ns: 10 * S,
            arm_goal_ns: 180 * S,
            reconstruct_ns: 120 * S,
        }
    }

    fn grasp(at: u64, verdict: GraspVerdict) -> GraspSeen {
        GraspSeen {
            capture_stamp_ns: at,
            verdict,
            track_id: 4,
        }
    }

    fn tracked(at: u64, status: TrackStatus) -> TrackedSeen {
        TrackedSeen {
            capture_stamp_ns: at,
            status,
            track_id: 4,
            full_points: 900,
            centroid_m: [0.6, -0.2, 0.55],
        }
    }

    fn arm(goal: u64, phase: ArmPhase, status: StepStatus, holding: bool) -> ArmState {
        ArmState {
            goal_id: goal,
            phase: phase as u32,
            goal_status: status as u8,
            holding_object: u8::from(holding),
            ..Default::default()
        }
    }

    #[test]
    fn only_grasps_and_views_from_fresh_frames_count() {
        let m = Machine::new(8, 2);
        let mut o = Observer::default();
        o.restart_wait(100 * S);
        let old = grasp(99 * S, GraspVerdict::Valid);
        assert_eq!(
            o.event(&m, None, Some(&old), None, 101 * S, &limits()),
            None
        );
        let new = grasp(101 * S, GraspVerdict::Valid);
        assert_eq!(
            o.event(&m, None, Some(&new), None, 102 * S, &limits()),
            Some(Event::GraspReady)
        );
        assert_eq!(o.track_id, 4);
        // A view: a frame captured after the arm was home.
        let m = Machine::resumed(8, 2, 0);
        let mut m2 = m.clone();
        for e in [Event::GraspReady, Event::ArmDone] {
            m2.handle(e).unwrap();
        }
        assert_eq!(m2.state(), State::AwaitView);
        o.restart_wait(200 * S);
        let before = tracked(199 * S, TrackStatus::Tracking);
        assert_eq!(
            o.event(&m2, Some(&before), None, None, 201 * S, &limits()),
            None
        );
        let after = tracked(201 * S, TrackStatus::Tracking);
        assert_eq!(
            o.event(&m2, Some(&after), None, None, 202 * S, &limits()),
            Some(Event::FreshView)
        );
    }

    #[test]
    fn no_grasp_counts_while_the_arm_is_moving_nor_from_frames_before_it_stopped() {
        let mut m = Machine::new(8, 2);
        m.handle(Event::GraspReady).unwrap();
        m.handle(Event::GraspSlipped).unwrap();
        assert_eq!(m.state(), State::WaitObject, "a retry, the arm sent home");
        let mut o = Observer::default();
        o.restart_wait(100 * S);
        let homing = arm(9, ArmPhase::Homing, StepStatus::Running, false);
        let g = grasp(101 * S, GraspVerdict::Valid);
        assert_eq!(
            o.event(&m, None, Some(&g), Some(&homing), 102 * S, &limits()),
            None
        );
        let idle = arm(9, ArmPhase::Idle, StepStatus::Done, false);
        // Computed from a frame the camera took while the arm was still moving.
        assert_eq!(
            o.event(&m, None, Some(&g), Some(&idle), 103 * S, &limits()),
            None
        );
        let fresh = grasp(103 * S, GraspVerdict::Valid);
        assert_eq!(
            o.event(&m, None, Some(&fresh), Some(&idle), 104 * S, &limits()),
            Some(Event::GraspReady)
        );
    }

    #[test]
    fn the_object_relocked_where_it_rests_keeps_its_timeline_another_does_not() {
        // After view 1: waiting for a grasp of track 4.
        let mut m = Machine::new(8, 2);
        for e in [
            Event::GraspReady,
            Event::ArmDone,
            Event::FreshView,
            Event::ViewStored,
        ] {
            m.handle(e).unwrap();
        }
        assert_eq!(m.state(), State::AwaitGrasp);
        let mut o = Observer {
            track_id: 4,
            ..Default::default()
        };
        o.restart_wait(100 * S);
        let here = tracked(101 * S, TrackStatus::Tracking);
        assert_eq!(
            o.event(&m, Some(&here), None, None, 101 * S, &limits()),
            None
        );
        assert_eq!(o.object_xy, Some([0.6, -0.2]));
        // Elsewhere on the table a new track: another object, its grasps do not count.
        let mut other = tracked(102 * S, TrackStatus::Tracking);
        other.track_id = 5;
        other.centroid_m = [0.8, 0.1, 0.55];
        let g5 = GraspSeen {
            track_id: 5,
            ..grasp(102 * S, GraspVerdict::Valid)
        };
        assert_eq!(
            o.event(&m, Some(&other), Some(&g5), None, 102 * S, &limits()),
            None
        );
        assert_eq!(o.track_id, 4);
        // The same object 2 cm from where it rested, re-locked as track 6: its grasp counts.
        let mut relocked = tracked(103 * S, TrackStatus::Tracking);
        relocked.track_id = 6;
        relocked.centroid_m = [0.62, -0.2, 0.55];
        let g6 = GraspSeen {
            track_id: 6,
            ..grasp(103 * S, GraspVerdict::Valid)
        };
        assert_eq!(
            o.event(&m, Some(&relocked), Some(&g6), None, 103 * S, &limits()),
            Some(Event::GraspReady)
        );
        assert_eq!(o.track_id, 6);
    }

    #[test]
    fn refusals_from_distinct_fresh_frames_make_no_grasp() {
        let m = Machine::new(8, 2);
        let mut o = Observer::default();
        o.restart_wait(0);
        let mut events = vec![];
        for k in 1..=3 {
            let g = grasp(k * S, GraspVerdict::Collision);
            // The same answer seen twice counts once.
            events.push(o.event(&m, None, Some(&g), None, k * S, &limits()));
            events.push(o.event(&m, None, Some(&g), None, k * S, &limits()));
        }
        assert_eq!(events.iter().filter(|e| e.is_some()).count(), 1);
        assert_eq!(events[4], Some(Event::NoGrasp));
    }

    #[test]
    fn the_arm_decides_the_manipulation_states() {
        let mut m = Machine::new(8, 2);
        m.handle(Event::GraspReady).unwrap();
        let mut o = Observer {
            goal_id: Some(7),
            ..Default::default()
        };
        let l = limits();
        let other = arm(6, ArmPhase::Idle, StepStatus::Done, false);
        assert_eq!(o.event(&m, None, None, Some(&other), S, &l), None);
        // Still another goal after the grace period: ours is not running anywhere.
        assert_eq!(
            o.event(&m, None, None, Some(&other), 3 * S, &l),
            Some(Event::ArmFailed)
        );
        let slipped = arm(7, ArmPhase::Lift, StepStatus::Running, false);
        assert_eq!(
            o.event(&m, None, None, Some(&slipped), S, &l),
            Some(Event::GraspSlipped)
        );
        let done = arm(7, ArmPhase::Idle, StepStatus::Done, false);
        assert_eq!(
            o.event(&m, None, None, Some(&done), S, &l),
            Some(Event::ArmDone)
        );
        let mut failed = arm(7, ArmPhase::Stopped, StepStatus::Failed, false);
        failed.fault_text = FixedText::new("close: nothing grasped: the jaws closed to 0.4 mm").0;
        assert_eq!(
            o.event(&m, None, None, Some(&failed), S, &l),
            Some(Event::GraspSlipped)
        );
        let mut fault = arm(7, ArmPhase::Fault, StepStatus::Failed, false);
        fault.fault_code = 0x4310;
        assert_eq!(
            o.event(&m, None, None, Some(&fault), S, &l),
            Some(Event::ArmFault)
        );
        assert_eq!(
            o.event(&m, None, None, None, 181 * S, &l),
            Some(Event::Timeout)
        );
    }

    #[test]
    fn a_lost_object_and_silence_time_out() {
        let mut m = Machine::new(8, 2);
        for e in [Event::GraspReady, Event::ArmDone] {
            m.handle(e).unwrap();
        }
        let mut o = Observer::default();
        o.restart_wait(10 * S);
        let lost = tracked(11 * S, TrackStatus::Lost);
        assert_eq!(
            o.event(&m, Some(&lost), None, None, 15 * S, &limits()),
            None
        );
        assert_eq!(
            o.event(&m, Some(&lost), None, None, 21 * S, &limits()),
            Some(Event::ObjectLost)
        );
        assert_eq!(
            o.event(&m, None, None, None, 21 * S, &limits()),
            Some(Event::Timeout)
        );
    }
}
