//! `autodidact-supervisor`: perception/tracked, grasp/pose and arm/state in; arm/goal,
//! arm/heartbeat and supervisor/state out; the view store on disk. The scheduler's logic is
//! the library's ([`supervisor::machine`], [`supervisor::observer`]); this file turns messages
//! into observations and carries out the machine's actions.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Parser;
use cloud_io::PointCloud;
use shared_types::PointXYZRGB;
use shared_types::clock::monotonic_ns;
use shared_types::msg::FixedText;
use shared_types::msg::arm::{ArmCommand, ArmGoal, ArmGoalReply, ArmState, Heartbeat};
use shared_types::msg::grasp::{GraspResult, GraspVerdict};
use shared_types::msg::supervisor::{SupervisorPhase, SupervisorState};
use shared_types::msg::tracked::{TrackStatus, TrackedHeader};
use shared_types::services::{
    ARM_GOAL, ARM_HEARTBEAT, ARM_STATE, GRASP_POSE, PERCEPTION_TRACKED, SUPERVISOR_STATE,
};
use supervisor::config::SupervisorConfig;
use supervisor::machine::{Action, Event, Machine, State};
use supervisor::observer::{GraspSeen, Limits, Observer, TrackedSeen};
use supervisor::view_store::{
    ArmSnapshot, PendingGoal, Session, SessionState, ViewClouds, ViewEntry,
};
use tracing::{error, info, warn};
use transport::service_main::MainError;
use transport::{CloudSubscriber, MessagePublisher, MessageSubscriber, RequestClient, Transport};

/// Runs the scheduler of thesis 3.1.
#[derive(Debug, Parser)]
#[command(name = "autodidact-supervisor", version)]
struct Args {
    /// Supervisor config (default: CONFIG_DIR/supervisor.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Transport config (default: transport.toml next to the supervisor config).
    #[arg(long)]
    transport: Option<PathBuf>,
    /// iceoryx2 prefix, overriding transport.toml.
    #[arg(long)]
    prefix: Option<String>,
}

fn main() -> std::process::ExitCode {
    transport::service_main::run_service("autodidact-supervisor", || run(Args::parse()))
}

/// The newest tracked frame that showed the object, with its clouds copied out.
struct Latest {
    seen: TrackedSeen,
    centroid: [f32; 3],
    sensor_position: [f64; 3],
    cloud_sequence: u64,
    full: Vec<PointXYZRGB>,
    low: Vec<PointXYZRGB>,
}

/// Retired objects are ignored within this distance of where they were (m).
const RETIRED_RADIUS_M: f32 = 0.05;

fn phase_of(s: State) -> SupervisorPhase {
    match s {
        State::WaitObject => SupervisorPhase::WaitingForObject,
        State::AwaitGrasp => SupervisorPhase::WaitingForGrasp,
        State::FirstManipulation => SupervisorPhase::Grasping,
        State::AwaitView | State::StoringView => SupervisorPhase::CapturingView,
        State::Manipulating => SupervisorPhase::Manipulating,
        State::Reconstructing => SupervisorPhase::Reconstructing,
        State::ArmFault => SupervisorPhase::Fault,
    }
}

struct Wiring {
    cfg: SupervisorConfig,
    goals: RequestClient<ArmGoal, ArmGoalReply>,
    machine: Machine,
    observer: Observer,
    session: Option<Session>,
    timeline: u64,
    next_goal: u64,
    retired: Vec<[f32; 3]>,
    last_error: String,
    /// Events to feed before the next observation (a refused goal, a stored view).
    pending: Vec<Event>,
}

impl Wiring {
    fn send_goal(&mut self, command: ArmCommand, grasp: Option<&GraspResult>) -> bool {
        self.next_goal += 1;
        // Write-ahead: a restarted supervisor must know the arm may be turning the object.
        if command == ArmCommand::Manipulate
            && let Some(session) = &mut self.session
            && let Err(e) = session.set_pending_goal(Some(PendingGoal {
                goal_id: self.next_goal,
                command: command.name().into(),
            }))
        {
            self.last_error = e.to_string();
            error!("{}", self.last_error);
            return false;
        }
        let mut goal = ArmGoal {
            goal_id: self.next_goal,
            command: command as u32,
            rotation_rad: self.machine.rotation_rad() as f32,
            ..Default::default()
        };
        if let Some(g) = grasp {
            goal.trace = g.trace;
            goal.tcp_pose.translation_m = g.tcp_position_m;
            goal.tcp_pose.rotation_xyzw = g.orientation_xyzw;
            goal.opening_width_m = g.opening_width_m;
        }
        match self.goals.request(goal, Duration::from_secs(5)) {
            Ok(r) if r.accepted == 1 => {
                info!(
                    goal = goal.goal_id,
                    command = command.name(),
                    "arm goal accepted"
                );
                self.observer.goal_id = Some(goal.goal_id);
                true
            }
            Ok(r) => {
                self.last_error = format!("arm refused {}: {}", command.name(), r.reason.as_str());
                warn!("{}", self.last_error);
                false
            }
            Err(e) => {
                self.last_error = format!("arm/goal: {e}");
                warn!("{}", self.last_error);
                false
            }
        }
    }

    fn store_view(&mut self, latest: Option<&Latest>, arm: Option<&ArmState>) -> Event {
        let Some(l) = latest else {
            self.last_error = "no tracked frame to store".into();
            return Event::StoreFailed;
        };
        if self.session.is_none() {
            let name = format!(
                "{}_track{}",
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_secs()),
                l.seen.track_id
            );
            match Session::create(
                &self.cfg.library,
                &name,
                self.machine.views_total(),
                l.seen.track_id,
                l.sensor_position,
            ) {
                Ok(s) => {
                    info!(session = %s.dir().display(), "new session");
                    self.session = Some(s);
                }
                Err(e) => {
                    self.last_error = e.to_string();
                    error!("{}", self.last_error);
                    return Event::StoreFailed;
                }
            }
        }
        let session = self.session.as_mut().expect("just created");
        let index = session.views_stored() + 1;
        let entry = ViewEntry {
            index,
            nominal_angle_rad: f64::from(index - 1) * self.machine.rotation_rad(),
            capture_stamp_ns: l.seen.capture_stamp_ns,
            cloud_sequence: l.cloud_sequence,
            stored_unix_ns: 0,
            full: String::new(),
            low: String::new(),
            full_points: 0,
            low_points: 0,
            centroid_m: l.centroid,
            arm: arm
                .map(|a| ArmSnapshot {
                    joints_rad: a.joint_position_rad,
                    gripper_width_m: a.gripper_width_m,
                    phase: a.phase().map_or("unknown", |p| p.name()).into(),
                })
                .unwrap_or_default(),
        };
        let full = PointCloud::unorganized(l.full.clone());
        let low = PointCloud::unorganized(l.low.clone());
        match session.store_view(
            entry,
            ViewClouds {
                full: &full,
                low: &low,
            },
        ) {
            Ok(v) => {
                info!(view = v.index, points = v.full_points, "view stored");
                Event::ViewStored
            }
            Err(e) => {
                self.last_error = e.to_string();
                error!("{}", self.last_error);
                Event::StoreFailed
            }
        }
    }

    fn end_timeline(&mut self) {
        if let Some(mut s) = self.session.take() {
            let state = s.manifest().state;
            if state == SessionState::Collecting {
                let reason = if self.last_error.is_empty() {
                    "timeline ended".to_string()
                } else {
                    self.last_error.clone()
                };
                if let Err(e) = s.close(SessionState::Abandoned, &reason) {
                    error!("{e}");
                }
            }
            info!(session = %s.dir().display(), state = s.manifest().state.name(), "timeline ended");
        }
        self.timeline += 1;
        self.observer = Observer::default();
        self.machine = Machine::new(self.cfg.views, self.cfg.max_retries);
    }
}

fn run(args: Args) -> Result<(), MainError> {
    let (config_file, transport_file) = transport::service_main::config_files(
        args.config.as_deref(),
        "supervisor.toml",
        args.transport.as_deref(),
    );
    let cfg = SupervisorConfig::load(&config_file)?;
    let transport = Transport::from_file("supervisor", &transport_file, args.prefix.as_deref())?;
    let mut heartbeat = MessagePublisher::<Heartbeat>::new(&transport, ARM_HEARTBEAT)?;
    let mut states = MessagePublisher::<SupervisorState>::new(&transport, SUPERVISOR_STATE)?;
    let goals = RequestClient::<ArmGoal, ArmGoalReply>::new(&transport, ARM_GOAL)?;
    let wait = Duration::from_secs(60);
    info!("waiting for perception, grasp and arm");
    let tracked = CloudSubscriber::<TrackedHeader>::new(&transport, PERCEPTION_TRACKED, wait)?;
    let grasps = MessageSubscriber::<GraspResult>::new(&transport, GRASP_POSE, wait)?;
    let arm_states = MessageSubscriber::<ArmState>::new(&transport, ARM_STATE, wait)?;

    let mut machine = Machine::new(cfg.views, cfg.max_retries);
    let mut session = None;
    let mut resumed_goal = None;
    if cfg.resume {
        match Session::find_resumable(&cfg.library) {
            Ok(Some(s)) => {
                let (n, stored) = (s.manifest().views_total, s.views_stored());
                resumed_goal = s.manifest().pending_goal.clone();
                info!(
                    session = %s.dir().display(),
                    views = stored,
                    pending_goal = ?resumed_goal,
                    "resuming"
                );
                machine = match &resumed_goal {
                    Some(_) => Machine::resumed_manipulating(n, cfg.max_retries, stored),
                    None => Machine::resumed(n, cfg.max_retries, stored),
                };
                session = Some(s);
            }
            Ok(None) => {}
            Err(e) => warn!("not resuming: {e}"),
        }
    }
    let t = &cfg.timeouts;
    let limits = Limits {
        refusals: 10,
        grasp_ns: (t.grasp_s * 1e9) as u64,
        retrack_ns: (t.retrack_s * 1e9) as u64,
        arm_goal_ns: (t.arm_goal_s * 1e9) as u64,
        reconstruct_ns: (t.reconstruct_s * 1e9) as u64,
    };
    let heartbeat_every = Duration::from_millis(cfg.heartbeat_period_ms);
    let mut w = Wiring {
        cfg,
        goals,
        machine,
        observer: Observer::default(),
        session,
        timeline: 1,
        next_goal: monotonic_ns(),
        retired: Vec::new(),
        last_error: String::new(),
        pending: Vec::new(),
    };
    w.observer.restart_wait(monotonic_ns());
    match (&resumed_goal, w.machine.state()) {
        // Resumed while the arm turned the object: wait for that goal.
        (Some(g), State::Manipulating) => w.observer.goal_id = Some(g.goal_id),
        // Resumed between views: the arm may be anywhere; home first.
        (_, s) if s != State::WaitObject => {
            w.send_goal(ArmCommand::GoIdle, None);
        }
        _ => {}
    }
    let mut latest: Option<Latest> = None;
    let mut grasp: Option<GraspResult> = None;
    let mut arm: Option<ArmState> = None;
    let mut last_beat = Instant::now() - heartbeat_every;
    let mut last_state = Instant::now() - Duration::from_secs(1);
    let mut beats = 0;
    loop {
        if !transport.sleep(Duration::from_millis(10)) {
            w.end_timeline();
            info!("terminated");
            return Ok(());
        }
        if last_beat.elapsed() >= heartbeat_every {
            last_beat = Instant::now();
            beats += 1;
            heartbeat.send(Heartbeat {
                sequence: beats,
                stamp_ns: monotonic_ns(),
                sender: FixedText::new("autodidact-supervisor").0,
            })?;
        }
        while let Some(s) = tracked.try_recv()? {
            let h = s.header();
            let Some(status) = h.status() else { continue };
            let seen = TrackedSeen {
                capture_stamp_ns: h.cloud.capture_stamp_ns,
                status,
                track_id: h.object.track_id,
                full_points: h.full_resolution_points,
            };
            if status == TrackStatus::Tracking
                && let Some((full, low)) = h.split(s.points())
            {
                let p = h.cloud.sensor_pose.translation_m;
                latest = Some(Latest {
                    seen,
                    centroid: h.object.centroid_m,
                    sensor_position: p.map(f64::from),
                    cloud_sequence: h.cloud.sequence,
                    full: full.to_vec(),
                    low: low.to_vec(),
                });
            } else if let Some(l) = &mut latest {
                l.seen = seen;
            }
        }
        if let Some(g) = grasps.latest()? {
            grasp = Some(g.message);
        }
        if let Some(a) = arm_states.latest()? {
            arm = Some(a.message);
        }
        // Grasps of retired objects do not start a timeline.
        let retired = latest.as_ref().is_some_and(|l| {
            w.retired.iter().any(|r| {
                let d: f32 = (0..3).map(|i| (r[i] - l.centroid[i]).powi(2)).sum();
                d.sqrt() < RETIRED_RADIUS_M
            })
        });
        let grasp_seen = grasp
            .filter(|_| !(retired && w.machine.state() == State::WaitObject))
            .map(|g| GraspSeen {
                capture_stamp_ns: g.trace.capture_stamp_ns,
                verdict: g.verdict().unwrap_or(GraspVerdict::NoCandidate),
                track_id: g.track_id,
            });
        let now = monotonic_ns();
        let event = if w.pending.is_empty() {
            w.observer.event(
                &w.machine,
                latest.as_ref().map(|l| &l.seen),
                grasp_seen.as_ref(),
                arm.as_ref(),
                now,
                &limits,
            )
        } else {
            Some(w.pending.remove(0))
        };
        let Some(event) = event else {
            if last_state.elapsed() >= Duration::from_millis(500) {
                last_state = Instant::now();
                states.send(state_msg(&w))?;
            }
            continue;
        };
        let Some(step) = w.machine.handle(event) else {
            continue;
        };
        info!(
            from = step.from.name(),
            event = ?step.event,
            to = step.to.name(),
            actions = ?step.actions,
            views = w.machine.views_stored(),
            "transition"
        );
        w.observer.restart_wait(now);
        for a in &step.actions {
            match a {
                Action::StartFirstManipulation | Action::StartManipulation => {
                    let command = if *a == Action::StartFirstManipulation {
                        ArmCommand::FirstManipulation
                    } else {
                        ArmCommand::Manipulate
                    };
                    if !w.send_goal(command, grasp.as_ref()) {
                        w.pending.push(Event::ArmFailed);
                    }
                }
                Action::StoreView => {
                    let e = w.store_view(latest.as_ref(), arm.as_ref());
                    w.pending.push(e);
                }
                Action::StartReconstruction => {
                    // The reconstruction process reads complete sessions; until it answers,
                    // the state waits (and times out into a new timeline).
                    if let Some(s) = &w.session {
                        info!(session = %s.dir().display(), "session complete: reconstruction requested");
                    }
                }
                Action::SendArmHome => {
                    w.send_goal(ArmCommand::GoIdle, None);
                }
                Action::RetireObject => {
                    if let Some(l) = &latest {
                        w.retired.push(l.centroid);
                    }
                }
                Action::EndTimeline => w.end_timeline(),
                Action::CountRetry => {}
            }
        }
        last_state = Instant::now();
        states.send(state_msg(&w))?;
    }
}

fn state_msg(w: &Wiring) -> SupervisorState {
    SupervisorState {
        stamp_ns: monotonic_ns(),
        timeline_id: w.timeline,
        phase: phase_of(w.machine.state()) as u32,
        views_stored: w.machine.views_stored(),
        views_total: w.machine.views_total(),
        track_id: w.observer.track_id,
        last_error: FixedText::new(&w.last_error).0,
        ..Default::default()
    }
}
