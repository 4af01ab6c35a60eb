//! The scheduler of thesis 3.1 (fig. 3.3 / 3.4) as an explicit state machine: the states, the
//! events and every transition written as data ([`TRANSITIONS`]), so the table is the
//! documentation and a test checks that every state has a way out of every failure.
//!
//! One *timeline* is one object: first manipulation (fig. 3.1: grasp and put back, so the
//! object sits in the gripper's frame the same way for every later grasp), then n views, each
//! after turning the object by 2π/n (fig. 3.2), then reconstruction; then a new timeline.
//!
//! [`Machine::handle`] takes an event and returns the actions for the wiring to carry out
//! (send an arm goal, store a view, start the reconstruction); it never blocks and does no
//! I/O, so every path, failures included, is unit-tested.

use std::fmt;

/// Where the scheduler is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum State {
    /// Waiting for perception to lock an object and the grasp solver to find a grasp for it.
    WaitObject,
    /// The arm runs the first manipulation (grasp, lift, put back, release, idle).
    FirstManipulation,
    /// The arm is home: waiting for a frame taken after it got there, with the object
    /// tracked, to store as the next view.
    AwaitView,
    /// The view is being written durably; the machine moves on when it is on disk.
    StoringView,
    /// Waiting for a valid grasp computed from a frame taken after the last view.
    AwaitGrasp,
    /// The arm turns the object by 2π/n.
    Manipulating,
    /// n views stored; the reconstruction runs.
    Reconstructing,
    /// The arm reported a fault: stopped until it is reset (or the operator intervenes).
    ArmFault,
}

impl State {
    pub const ALL: [State; 8] = [
        State::WaitObject,
        State::FirstManipulation,
        State::AwaitView,
        State::StoringView,
        State::AwaitGrasp,
        State::Manipulating,
        State::Reconstructing,
        State::ArmFault,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::WaitObject => "wait_object",
            Self::FirstManipulation => "first_manipulation",
            Self::AwaitView => "await_view",
            Self::StoringView => "storing_view",
            Self::AwaitGrasp => "await_grasp",
            Self::Manipulating => "manipulating",
            Self::Reconstructing => "reconstructing",
            Self::ArmFault => "arm_fault",
        }
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What happened, as the wiring saw it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Event {
    /// A valid grasp for the tracked object, from a frame newer than what the state waits for.
    GraspReady,
    /// The grasp solver answered "not graspable" (or nothing) for the configured number of
    /// fresh frames.
    NoGrasp,
    /// The arm finished its goal.
    ArmDone,
    /// The arm's goal failed without a fault (stopped, nothing grasped, a step failed).
    ArmFailed,
    /// The arm refused the goal before moving (the grasp is out of reach, a joint limit or a
    /// singularity on the way): nothing happened, wait for another grasp. The wiring turns
    /// repeated refusals into `ArmFailed`.
    GoalRefused,
    /// The arm reports a fault or an emergency stop.
    ArmFault,
    /// The arm is out of fault (reset by an operator or by the supervisor's retry).
    ArmRecovered,
    /// During the manipulation the jaws closed without holding the object.
    GraspSlipped,
    /// A frame taken after the arm reached idle, the object tracked in it.
    FreshView,
    /// The object was not tracked again within the re-track timeout (upset, pushed off).
    ObjectLost,
    /// The view is on disk (PCDs and manifest, renamed into place).
    ViewStored,
    /// Writing the view failed (disk full, permissions).
    StoreFailed,
    /// The reconstruction wrote the model.
    Reconstructed,
    /// The reconstruction failed.
    ReconstructFailed,
    /// A process the state depends on died (iceoryx2 dead-node event) or stopped answering.
    PeerDied,
    /// The state's own deadline passed.
    Timeout,
}

impl Event {
    pub const ALL: [Event; 16] = [
        Event::GraspReady,
        Event::NoGrasp,
        Event::ArmDone,
        Event::ArmFailed,
        Event::GoalRefused,
        Event::ArmFault,
        Event::ArmRecovered,
        Event::GraspSlipped,
        Event::FreshView,
        Event::ObjectLost,
        Event::ViewStored,
        Event::StoreFailed,
        Event::Reconstructed,
        Event::ReconstructFailed,
        Event::PeerDied,
        Event::Timeout,
    ];
}

/// What the wiring must do after a transition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Action {
    /// Send the first manipulation (grasp without rotation) with the latest grasp.
    StartFirstManipulation,
    /// Send the manipulation (rotate 2π/n) with the latest grasp.
    StartManipulation,
    /// Write the current frame's object clouds as the next view.
    StoreView,
    /// Start the reconstruction of the session.
    StartReconstruction,
    /// Send the arm home (go_idle), e.g. after a failed goal.
    SendArmHome,
    /// The object is done (model built) or given up: ignore it when looking for the next one.
    RetireObject,
    /// Close the session folder (model or reason recorded) and start a new timeline.
    EndTimeline,
    /// Count a failed attempt; after the configured number the object is given up.
    CountRetry,
}

/// One row of the table: in `from`, on `event`, go to `to` and do `actions`. `Guard` rows
/// depend on the views stored so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    pub from: State,
    pub event: Event,
    pub guard: Guard,
    pub to: State,
    pub actions: &'static [Action],
}

/// When a row applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Guard {
    Always,
    /// Fewer than n views stored (after counting the one just stored).
    MoreViews,
    /// n views stored.
    AllViews,
    /// Retries left for this object.
    RetriesLeft,
    /// No retries left: give the object up.
    NoRetriesLeft,
}

use Action::*;
use Event as E;
use State as S;

/// Every transition of the scheduler. An event a state has no row for is ignored (logged):
/// e.g. a grasp arriving while the arm moves.
pub const TRANSITIONS: &[Transition] = &[
    // Waiting for an object with a grasp.
    t(
        S::WaitObject,
        E::GraspReady,
        Guard::Always,
        S::FirstManipulation,
        &[StartFirstManipulation],
    ),
    t(
        S::WaitObject,
        E::NoGrasp,
        Guard::Always,
        S::WaitObject,
        &[RetireObject],
    ),
    t(S::WaitObject, E::ArmFault, Guard::Always, S::ArmFault, &[]),
    // First manipulation (fig. 3.1).
    t(
        S::FirstManipulation,
        E::ArmDone,
        Guard::Always,
        S::AwaitView,
        &[],
    ),
    t(
        S::FirstManipulation,
        E::ArmFailed,
        Guard::RetriesLeft,
        S::WaitObject,
        &[CountRetry, SendArmHome],
    ),
    t(
        S::FirstManipulation,
        E::ArmFailed,
        Guard::NoRetriesLeft,
        S::WaitObject,
        &[RetireObject, SendArmHome, EndTimeline],
    ),
    t(
        S::FirstManipulation,
        E::GraspSlipped,
        Guard::RetriesLeft,
        S::WaitObject,
        &[CountRetry, SendArmHome],
    ),
    t(
        S::FirstManipulation,
        E::GraspSlipped,
        Guard::NoRetriesLeft,
        S::WaitObject,
        &[RetireObject, SendArmHome, EndTimeline],
    ),
    t(
        S::FirstManipulation,
        E::GoalRefused,
        Guard::Always,
        S::WaitObject,
        &[],
    ),
    t(
        S::FirstManipulation,
        E::ArmFault,
        Guard::Always,
        S::ArmFault,
        &[],
    ),
    t(
        S::FirstManipulation,
        E::PeerDied,
        Guard::Always,
        S::ArmFault,
        &[],
    ),
    t(
        S::FirstManipulation,
        E::Timeout,
        Guard::Always,
        S::ArmFault,
        &[],
    ),
    // A fresh view after the arm is home (fig. 3.6: the arm out of the camera's view).
    t(
        S::AwaitView,
        E::FreshView,
        Guard::Always,
        S::StoringView,
        &[StoreView],
    ),
    t(
        S::AwaitView,
        E::ObjectLost,
        Guard::Always,
        S::WaitObject,
        &[EndTimeline],
    ),
    t(
        S::AwaitView,
        E::Timeout,
        Guard::Always,
        S::WaitObject,
        &[EndTimeline],
    ),
    t(S::AwaitView, E::PeerDied, Guard::Always, S::AwaitView, &[]),
    t(S::AwaitView, E::ArmFault, Guard::Always, S::ArmFault, &[]),
    // Storing it durably before moving on.
    t(
        S::StoringView,
        E::ViewStored,
        Guard::MoreViews,
        S::AwaitGrasp,
        &[],
    ),
    t(
        S::StoringView,
        E::ViewStored,
        Guard::AllViews,
        S::Reconstructing,
        &[StartReconstruction],
    ),
    t(
        S::StoringView,
        E::StoreFailed,
        Guard::Always,
        S::WaitObject,
        &[EndTimeline],
    ),
    // A grasp for the next turn, from a frame after the view.
    t(
        S::AwaitGrasp,
        E::GraspReady,
        Guard::Always,
        S::Manipulating,
        &[StartManipulation],
    ),
    t(
        S::AwaitGrasp,
        E::NoGrasp,
        Guard::Always,
        S::WaitObject,
        &[RetireObject, EndTimeline],
    ),
    t(
        S::AwaitGrasp,
        E::ObjectLost,
        Guard::Always,
        S::WaitObject,
        &[EndTimeline],
    ),
    t(
        S::AwaitGrasp,
        E::Timeout,
        Guard::Always,
        S::WaitObject,
        &[EndTimeline],
    ),
    t(S::AwaitGrasp, E::ArmFault, Guard::Always, S::ArmFault, &[]),
    // Turning the object (fig. 3.2).
    t(
        S::Manipulating,
        E::ArmDone,
        Guard::Always,
        S::AwaitView,
        &[],
    ),
    t(
        S::Manipulating,
        E::ArmFailed,
        Guard::RetriesLeft,
        S::AwaitGrasp,
        &[CountRetry, SendArmHome],
    ),
    t(
        S::Manipulating,
        E::ArmFailed,
        Guard::NoRetriesLeft,
        S::WaitObject,
        &[RetireObject, SendArmHome, EndTimeline],
    ),
    t(
        S::Manipulating,
        E::GraspSlipped,
        Guard::RetriesLeft,
        S::AwaitGrasp,
        &[CountRetry, SendArmHome],
    ),
    t(
        S::Manipulating,
        E::GraspSlipped,
        Guard::NoRetriesLeft,
        S::WaitObject,
        &[RetireObject, SendArmHome, EndTimeline],
    ),
    t(
        S::Manipulating,
        E::ArmFault,
        Guard::Always,
        S::ArmFault,
        &[],
    ),
    t(
        S::Manipulating,
        E::PeerDied,
        Guard::Always,
        S::ArmFault,
        &[],
    ),
    t(S::Manipulating, E::Timeout, Guard::Always, S::ArmFault, &[]),
    t(
        S::Manipulating,
        E::GoalRefused,
        Guard::Always,
        S::AwaitGrasp,
        &[],
    ),
    // Reconstruction, then a new timeline.
    t(
        S::Reconstructing,
        E::Reconstructed,
        Guard::Always,
        S::WaitObject,
        &[RetireObject, EndTimeline],
    ),
    t(
        S::Reconstructing,
        E::ReconstructFailed,
        Guard::Always,
        S::WaitObject,
        &[RetireObject, EndTimeline],
    ),
    t(
        S::Reconstructing,
        E::PeerDied,
        Guard::Always,
        S::WaitObject,
        &[EndTimeline],
    ),
    t(
        S::Reconstructing,
        E::Timeout,
        Guard::Always,
        S::WaitObject,
        &[EndTimeline],
    ),
    t(
        S::Reconstructing,
        E::ArmFault,
        Guard::Always,
        S::Reconstructing,
        &[],
    ),
    // Arm fault: the timeline is over; after the reset the arm goes home and the search
    // starts again.
    t(
        S::ArmFault,
        E::ArmRecovered,
        Guard::Always,
        S::WaitObject,
        &[SendArmHome, EndTimeline],
    ),
];

const fn t(
    from: State,
    event: Event,
    guard: Guard,
    to: State,
    actions: &'static [Action],
) -> Transition {
    Transition {
        from,
        event,
        guard,
        to,
        actions,
    }
}

/// The scheduler's memory between events.
#[derive(Debug, Clone, PartialEq)]
pub struct Machine {
    state: State,
    views_stored: u32,
    views_total: u32,
    retries: u32,
    max_retries: u32,
}

/// What one event did.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    pub from: State,
    pub event: Event,
    pub to: State,
    pub actions: Vec<Action>,
}

impl Machine {
    /// A new timeline aiming for `views_total` views (n of thesis 3.2), at most `max_retries`
    /// failed grasps per object.
    pub fn new(views_total: u32, max_retries: u32) -> Self {
        Self {
            state: State::WaitObject,
            views_stored: 0,
            views_total: views_total.max(1),
            retries: 0,
            max_retries,
        }
    }

    /// A machine resumed from a session on disk: `views_stored` views written. The arm may be
    /// anywhere: the wiring sends it home first; the next step is a fresh view.
    pub fn resumed(views_total: u32, max_retries: u32, views_stored: u32) -> Self {
        let mut m = Self::new(views_total, max_retries);
        m.views_stored = views_stored.min(m.views_total);
        m.state = if views_stored == 0 {
            State::WaitObject
        } else if views_stored >= m.views_total {
            State::Reconstructing
        } else {
            State::AwaitGrasp
        };
        m
    }

    /// A machine resumed while the arm turns the object for view `views_stored + 1` (the
    /// goal recorded in the session before it was sent): it waits for that goal.
    pub fn resumed_manipulating(views_total: u32, max_retries: u32, views_stored: u32) -> Self {
        let mut m = Self::resumed(views_total, max_retries, views_stored);
        if m.state == State::AwaitGrasp {
            m.state = State::Manipulating;
        }
        m
    }

    pub fn state(&self) -> State {
        self.state
    }

    pub fn views_stored(&self) -> u32 {
        self.views_stored
    }

    pub fn views_total(&self) -> u32 {
        self.views_total
    }

    /// The rotation of the next manipulation: 2π/n.
    pub fn rotation_rad(&self) -> f64 {
        std::f64::consts::TAU / f64::from(self.views_total)
    }

    fn guard_holds(&self, g: Guard) -> bool {
        match g {
            Guard::Always => true,
            Guard::MoreViews => self.views_stored < self.views_total,
            Guard::AllViews => self.views_stored >= self.views_total,
            Guard::RetriesLeft => self.retries < self.max_retries,
            Guard::NoRetriesLeft => self.retries >= self.max_retries,
        }
    }

    /// Applies `event`; `None` when the state has no row for it (the event is ignored).
    pub fn handle(&mut self, event: Event) -> Option<Step> {
        if event == Event::ViewStored && self.state == State::StoringView {
            self.views_stored += 1;
        }
        let row = TRANSITIONS
            .iter()
            .find(|r| r.from == self.state && r.event == event && self.guard_holds(r.guard));
        let Some(row) = row else {
            if event == Event::ViewStored && self.state == State::StoringView {
                self.views_stored -= 1;
            }
            return None;
        };
        let from = self.state;
        self.state = row.to;
        for a in row.actions {
            match a {
                CountRetry => self.retries += 1,
                EndTimeline => {
                    self.views_stored = 0;
                    self.retries = 0;
                }
                _ => {}
            }
        }
        Some(Step {
            from,
            event,
            to: row.to,
            actions: row.actions.to_vec(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(m: &mut Machine, events: &[Event]) -> Vec<State> {
        events
            .iter()
            .map(|e| {
                m.handle(*e)
                    .unwrap_or_else(|| panic!("{e:?} ignored in {}", m.state()))
                    .to
            })
            .collect()
    }

    #[test]
    fn a_timeline_stores_n_views_and_reconstructs() {
        let mut m = Machine::new(3, 2);
        let mut events = vec![E::GraspReady, E::ArmDone, E::FreshView, E::ViewStored];
        for _ in 1..3 {
            events.extend([E::GraspReady, E::ArmDone, E::FreshView, E::ViewStored]);
        }
        let states = run(&mut m, &events);
        assert_eq!(states.last(), Some(&S::Reconstructing));
        assert_eq!(m.views_stored(), 3);
        assert_eq!(
            states[..8],
            [
                S::FirstManipulation,
                S::AwaitView,
                S::StoringView,
                S::AwaitGrasp,
                S::Manipulating,
                S::AwaitView,
                S::StoringView,
                S::AwaitGrasp
            ]
        );
        let s = m.handle(E::Reconstructed).unwrap();
        assert_eq!(s.to, S::WaitObject);
        assert!(s.actions.contains(&EndTimeline) && s.actions.contains(&RetireObject));
        assert_eq!(m.views_stored(), 0);
        assert!((Machine::new(8, 0).rotation_rad() - std::f64::consts::TAU / 8.0).abs() < 1e-12);
    }

    #[test]
    fn failed_grasps_are_retried_then_the_object_is_given_up() {
        let mut m = Machine::new(4, 1);
        run(
            &mut m,
            &[
                E::GraspReady,
                E::ArmDone,
                E::FreshView,
                E::ViewStored,
                E::GraspReady,
            ],
        );
        assert_eq!(m.state(), S::Manipulating);
        let s = m.handle(E::GraspSlipped).unwrap();
        assert_eq!(
            (s.to, s.actions.as_slice()),
            (S::AwaitGrasp, &[CountRetry, SendArmHome][..])
        );
        m.handle(E::GraspReady).unwrap();
        let s = m.handle(E::ArmFailed).unwrap();
        assert_eq!(s.to, S::WaitObject);
        assert!(s.actions.contains(&RetireObject));
    }

    #[test]
    fn a_refused_goal_waits_for_another_grasp_without_spending_a_retry() {
        let mut m = Machine::new(4, 2);
        m.handle(E::GraspReady).unwrap();
        let s = m.handle(E::GoalRefused).unwrap();
        assert_eq!((s.to, s.actions.as_slice()), (S::WaitObject, &[][..]));
        let mut m = Machine::resumed(4, 2, 2);
        m.handle(E::GraspReady).unwrap();
        let s = m.handle(E::GoalRefused).unwrap();
        assert_eq!((s.to, s.actions.as_slice()), (S::AwaitGrasp, &[][..]));
        assert_eq!((m.views_stored(), m.retries), (2, 0));
    }

    #[test]
    fn faults_losses_and_timeouts_have_a_way_out_of_every_state() {
        // Every state has a row for the failures that can reach it, and ArmFault leads out.
        for state in State::ALL {
            let events: &[Event] = match state {
                S::WaitObject => &[E::NoGrasp, E::ArmFault],
                S::FirstManipulation | S::Manipulating => &[
                    E::ArmFailed,
                    E::GoalRefused,
                    E::GraspSlipped,
                    E::ArmFault,
                    E::PeerDied,
                    E::Timeout,
                ],
                S::AwaitView => &[E::ObjectLost, E::Timeout, E::ArmFault],
                S::StoringView => &[E::StoreFailed],
                S::AwaitGrasp => &[E::NoGrasp, E::ObjectLost, E::Timeout, E::ArmFault],
                S::Reconstructing => &[E::ReconstructFailed, E::PeerDied, E::Timeout],
                S::ArmFault => &[E::ArmRecovered],
            };
            for e in events {
                for retries in [0, 5] {
                    let mut m = Machine {
                        state,
                        views_stored: 1,
                        views_total: 4,
                        retries,
                        max_retries: 2,
                    };
                    assert!(m.handle(*e).is_some(), "{state} has no row for {e:?}");
                }
            }
        }
    }

    #[test]
    fn the_table_is_deterministic() {
        // No two rows for the same state, event and overlapping guards.
        for (i, a) in TRANSITIONS.iter().enumerate() {
            for b in &TRANSITIONS[i + 1..] {
                if a.from == b.from && a.event == b.event {
                    let exclusive = matches!(
                        (a.guard, b.guard),
                        (Guard::MoreViews, Guard::AllViews)
                            | (Guard::AllViews, Guard::MoreViews)
                            | (Guard::RetriesLeft, Guard::NoRetriesLeft)
                            | (Guard::NoRetriesLeft, Guard::RetriesLeft)
                    );
                    assert!(exclusive, "{:?} / {:?} overlap", a, b);
                }
            }
        }
    }

    #[test]
    fn unexpected_events_are_ignored_and_change_nothing() {
        let mut m = Machine::new(4, 2);
        assert!(m.handle(E::ViewStored).is_none());
        assert!(m.handle(E::FreshView).is_none());
        assert_eq!((m.state(), m.views_stored()), (S::WaitObject, 0));
    }

    #[test]
    fn a_resumed_session_continues_with_the_next_turn() {
        let m = Machine::resumed(8, 2, 3);
        assert_eq!((m.state(), m.views_stored()), (S::AwaitGrasp, 3));
        assert_eq!(Machine::resumed(8, 2, 8).state(), S::Reconstructing);
        assert_eq!(Machine::resumed(8, 2, 0).state(), S::WaitObject);
    }
}
