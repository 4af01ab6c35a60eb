//! `autodidact-supervisor`: perception/tracked, grasp/pose and arm/state in; arm/goal,
//! arm/heartbeat and supervisor/state out; the view store on disk. The scheduler's logic is
//! the library's ([`supervisor::machine`], [`supervisor::observer`]); this file turns messages
//! into observations and carries out the machine's actions.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Parser;
use cloud_io::PointCloud;
use shared_types::clock::monotonic_ns;
use shared_types::msg::FixedText;
use shared_types::msg::arm::{ArmCommand, ArmGoal, ArmGoalReply, ArmState, Heartbeat};
use shared_types::msg::grasp::{GraspResult, GraspVerdict};
use shared_types::msg::reconstruct::{
    ReconstructPhase, ReconstructReply, ReconstructRequest, ReconstructStatus,
};
use shared_types::msg::supervisor::{SupervisorPhase, SupervisorState};
use shared_types::msg::tracked::{TrackStatus, TrackedHeader};
use shared_types::services::{
    ARM_GOAL, ARM_HEARTBEAT, ARM_STATE, GRASP_POSE, PERCEPTION_TRACKED, RECONSTRUCT_REQUEST,
    RECONSTRUCT_STATUS, SUPERVISOR_STATE,
};
use shared_types::{PointXYZRGB, StageId};
use supervisor::config::SupervisorConfig;
use supervisor::machine::{Action, Event, Machine, State};
use supervisor::observer::{GraspSeen, Limits, Observer, TrackedSeen};
use supervisor::view_store::{
    ArmSnapshot, PendingGoal, Session, SessionState, ViewClouds, ViewEntry,
};
use tracing::{error, info, warn};
use transport::service_main::MainError;
use transport::{
    CloudSubscriber, Health, MessagePublisher, MessageSubscriber, RequestClient, Transport,
};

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
    /// The object library, overriding `library` (the systemd units give the state
    /// directory, /var/lib/autodidact/library).
    #[arg(long)]
    library: Option<PathBuf>,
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
    table_plane: [f32; 4],
    full: Vec<PointXYZRGB>,
    low: Vec<PointXYZRGB>,
}

/// Motion goals the arm may refuse in a row before the attempt counts as failed.
const MAX_REFUSED_GOALS: u32 = 10;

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

/// The reconstruction asked for the current session.
struct ReconstructJob {
    request_id: u64,
    accepted: bool,
    last_try: Instant,
}

/// How often an unanswered reconstruction request is sent again.
const RECONSTRUCT_RETRY: Duration = Duration::from_secs(5);

struct Wiring {
    cfg: SupervisorConfig,
    /// When the grasp a goal is made from arrived: the supervisor's stage stamp begins there.
    grasp_received_ns: u64,
    goals: RequestClient<ArmGoal, ArmGoalReply>,
    reconstruct: RequestClient<ReconstructRequest, ReconstructReply>,
    /// Opened once the reconstruction process has created the service.
    reconstruct_status: Option<MessageSubscriber<ReconstructStatus>>,
    job: Option<ReconstructJob>,
    machine: Machine,
    observer: Observer,
    session: Option<Session>,
    timeline: u64,
    next_goal: u64,
    retired: Vec<[f32; 3]>,
    last_error: String,
    /// Events to feed before the next observation (a refused goal, a stored view).
    pending: Vec<Event>,
    /// Motion goals refused in a row (reset when one is accepted).
    refused_goals: u32,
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
                turn_about_m: grasp.map(|g| g.tcp_position_m.map(f64::from)),
                angle_rad: self.machine.rotation_rad(),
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
            if goal
                .trace
                .stamps
                .record(StageId::Supervisor, self.grasp_received_ns, monotonic_ns())
                .is_err()
            {
                warn!("arm/goal: stage stamps full");
            }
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
                self.last_error.clear();
                self.observer.goal_id = Some(goal.goal_id);
                true
            }
            Ok(r) => {
                self.last_error = format!("arm refused {}: {}", command.name(), r.reason.as_str());
                warn!("{}", self.last_error);
                self.forget_pending_goal();
                false
            }
            Err(e) => {
                self.last_error = format!("arm/goal: {e}");
                warn!("{}", self.last_error);
                self.forget_pending_goal();
                false
            }
        }
    }

    /// The write-ahead goal was not taken: a restart must not wait for it.
    fn forget_pending_goal(&mut self) {
        if let Some(s) = &mut self.session
            && s.manifest().pending_goal.is_some()
            && let Err(e) = s.set_pending_goal(None)
        {
            error!("{e}");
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
                shared_types::clock::realtime_ns() / 1_000_000_000,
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
            turn: None,
            // All zero: perception found no table.
            table_plane: (l.table_plane[2] > 0.0).then_some(l.table_plane),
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

    /// Asks the reconstruction process for the current session's model (again, when the
    /// last request went unanswered).
    fn request_reconstruction(&mut self) {
        let Some(session) = &self.session else {
            self.last_error = "no session to reconstruct".into();
            self.pending.push(Event::ReconstructFailed);
            return;
        };
        let dir = std::fs::canonicalize(session.dir()).unwrap_or_else(|_| session.dir().into());
        let request_id = match &self.job {
            Some(j) => j.request_id,
            None => {
                self.next_goal += 1;
                self.next_goal
            }
        };
        self.job = Some(ReconstructJob {
            request_id,
            accepted: false,
            last_try: Instant::now(),
        });
        let (text, cut) = FixedText::new(&dir.display().to_string());
        if cut {
            self.last_error = format!("{}: path too long for a request", dir.display());
            error!("{}", self.last_error);
            self.pending.push(Event::ReconstructFailed);
            return;
        }
        let request = ReconstructRequest {
            request_id,
            session_dir: text,
        };
        // The server answers at once (its loop serves every 20 ms); a short wait keeps the
        // heartbeat (every 100 ms, the arm's timeout 500 ms) going when no server is up. A
        // miss is asked again after RECONSTRUCT_RETRY.
        match self
            .reconstruct
            .request(request, Duration::from_millis(250))
        {
            Ok(r) if r.accepted == 1 => {
                info!(request = request_id, session = %dir.display(), "reconstruction accepted");
                if let Some(j) = &mut self.job {
                    j.accepted = true;
                }
            }
            Ok(r) => {
                self.last_error = format!("reconstruction refused: {}", r.reason.as_str());
                warn!("{}", self.last_error);
                self.pending.push(Event::ReconstructFailed);
            }
            Err(e) => warn!("{RECONSTRUCT_REQUEST}: {e} (asking again)"),
        }
    }

    /// The job's outcome from `reconstruct/status`, once it is there.
    fn watch_reconstruction(&mut self, transport: &Transport) -> Result<(), MainError> {
        let Some(job) = &self.job else { return Ok(()) };
        if !job.accepted {
            if job.last_try.elapsed() >= RECONSTRUCT_RETRY {
                self.request_reconstruction();
            }
            return Ok(());
        }
        if self.reconstruct_status.is_none() {
            self.reconstruct_status =
                MessageSubscriber::new(transport, RECONSTRUCT_STATUS, Duration::ZERO).ok();
        }
        let Some(sub) = &self.reconstruct_status else {
            return Ok(());
        };
        let id = job.request_id;
        let mut outcome = None;
        while let Some(m) = sub.try_recv()? {
            let s = m.message;
            if s.request_id == id
                && matches!(
                    s.phase(),
                    Some(ReconstructPhase::Done | ReconstructPhase::Failed)
                )
            {
                outcome = Some(s);
            }
        }
        let Some(s) = outcome else { return Ok(()) };
        self.job = None;
        let session = self.session.as_mut();
        if s.phase() == Some(ReconstructPhase::Done) {
            let model = s.model_dir.as_str().into_owned();
            info!(model = %model, "model built: {}", s.message.as_str());
            if let Some(session) = session
                && let Err(e) = session.close(SessionState::Reconstructed, &model)
            {
                error!("{e}");
            }
            self.last_error.clear();
            self.pending.push(Event::Reconstructed);
        } else {
            self.last_error = format!("reconstruction failed: {}", s.message.as_str());
            error!("{}", self.last_error);
            if let Some(session) = session
                && let Err(e) = session.close(SessionState::Abandoned, &self.last_error)
            {
                error!("{e}");
            }
            self.pending.push(Event::ReconstructFailed);
        }
        Ok(())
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
        self.job = None;
        self.observer = Observer::default();
        self.machine = Machine::new(self.cfg.views, self.cfg.max_retries);
    }
}

/// The phase and view count for `autodidact status`.
fn supervisor_health_state(w: &Wiring) -> String {
    format!(
        "{} (view {}/{})",
        w.machine.state().name(),
        w.machine.views_stored(),
        w.cfg.views
    )
}

fn run(args: Args) -> Result<(), MainError> {
    let (config_file, transport_file) = transport::service_main::config_files(
        args.config.as_deref(),
        "supervisor.toml",
        args.transport.as_deref(),
    );
    let mut cfg = SupervisorConfig::load(&config_file)?;
    if let Some(l) = args.library {
        if !l.is_absolute() {
            return Err(format!("--library {}: must be an absolute path", l.display()).into());
        }
        cfg.library = l;
    }
    let transport = Transport::from_file("supervisor", &transport_file, args.prefix.as_deref())?;
    let mut heartbeat = MessagePublisher::<Heartbeat>::new(&transport, ARM_HEARTBEAT)?;
    let mut states = MessagePublisher::<SupervisorState>::new(&transport, SUPERVISOR_STATE)?;
    let goals = RequestClient::<ArmGoal, ArmGoalReply>::new(&transport, ARM_GOAL)?;
    let reconstruct = RequestClient::new(&transport, RECONSTRUCT_REQUEST)?;
    let mut health = Health::new(&transport, "supervisor")?;
    health.ready("waiting for perception, grasp and arm")?;
    info!("waiting for perception, grasp and arm");
    let wait = Duration::from_secs(1);
    let Some(tracked) = health.open_patiently(&transport, || {
        CloudSubscriber::<TrackedHeader>::new(&transport, PERCEPTION_TRACKED, wait)
    })?
    else {
        return Ok(());
    };
    let Some(grasps) = health.open_patiently(&transport, || {
        MessageSubscriber::<GraspResult>::new(&transport, GRASP_POSE, wait)
    })?
    else {
        return Ok(());
    };
    let Some(arm_states) = health.open_patiently(&transport, || {
        MessageSubscriber::<ArmState>::new(&transport, ARM_STATE, wait)
    })?
    else {
        return Ok(());
    };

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
        grasp_received_ns: 0,
        goals,
        reconstruct,
        reconstruct_status: None,
        job: None,
        machine,
        observer: Observer::default(),
        session,
        timeline: 1,
        next_goal: monotonic_ns(),
        retired: Vec::new(),
        last_error: String::new(),
        pending: Vec::new(),
        refused_goals: 0,
    };
    w.observer.restart_wait(monotonic_ns());
    let mut beats = 0;
    let mut beat = |beats: &mut u64| {
        *beats += 1;
        heartbeat.send(Heartbeat {
            sequence: *beats,
            stamp_ns: monotonic_ns(),
            sender: FixedText::new("autodidact-supervisor").0,
        })
    };
    // The arm refuses goals without a recent heartbeat: beat before the first one (a fresh
    // start can have a grasp within a frame, a resumed session sends the arm home at once).
    for _ in 0..3 {
        beat(&mut beats)?;
        std::thread::sleep(heartbeat_every.min(Duration::from_millis(100)));
    }
    match (&resumed_goal, w.machine.state()) {
        // Resumed while the arm turned the object: wait for that goal.
        (Some(g), State::Manipulating) => w.observer.goal_id = Some(g.goal_id),
        // Resumed between views (or with every view stored): the arm may be anywhere;
        // home first.
        (_, s) if s != State::WaitObject => {
            w.send_goal(ArmCommand::GoIdle, None);
            if s == State::Reconstructing {
                w.request_reconstruction();
            }
        }
        _ => {}
    }
    let mut latest: Option<Latest> = None;
    let mut grasp: Option<GraspResult> = None;
    let mut arm: Option<ArmState> = None;
    let mut last_beat = Instant::now();
    let mut last_state = Instant::now() - Duration::from_secs(1);
    loop {
        health.tick()?;
        if !transport.sleep(Duration::from_millis(10)) {
            w.end_timeline();
            info!("terminated");
            health.stopping();
            return Ok(());
        }
        if last_beat.elapsed() >= heartbeat_every {
            last_beat = Instant::now();
            beat(&mut beats)?;
        }
        while let Some(s) = tracked.try_recv()? {
            health.add_inputs(1);
            let h = s.header();
            let Some(status) = h.status() else { continue };
            let seen = TrackedSeen {
                capture_stamp_ns: h.cloud.capture_stamp_ns,
                status,
                track_id: h.object.track_id,
                full_points: h.full_resolution_points,
                centroid_m: h.object.centroid_m,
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
                    table_plane: h.table_plane,
                    full: full.to_vec(),
                    low: low.to_vec(),
                });
            } else if let Some(l) = &mut latest {
                l.seen = seen;
            }
        }
        if let Some(g) = grasps.latest()? {
            grasp = Some(g.message);
            w.grasp_received_ns = g.received_ns;
        }
        if let Some(a) = arm_states.latest()? {
            arm = Some(a.message);
        }
        if w.machine.state() == State::Reconstructing {
            w.watch_reconstruction(&transport)?;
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
                health.add_outputs(1);
                health.set_state(&supervisor_health_state(&w));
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
                    if w.send_goal(command, grasp.as_ref()) {
                        w.refused_goals = 0;
                    } else {
                        // Refused before anything moved: another grasp may do; many in a row
                        // count as a failed attempt.
                        w.refused_goals += 1;
                        w.pending.push(if w.refused_goals >= MAX_REFUSED_GOALS {
                            w.refused_goals = 0;
                            Event::ArmFailed
                        } else {
                            Event::GoalRefused
                        });
                    }
                }
                Action::StoreView => {
                    let e = w.store_view(latest.as_ref(), arm.as_ref());
                    w.pending.push(e);
                }
                Action::StartReconstruction => {
                    // The reconstruction process reads the complete session folder; the
                    // state waits for its status (and times out into a new timeline, the
                    // session left complete for a later run).
                    if let Some(s) = &w.session {
                        info!(session = %s.dir().display(), "session complete: reconstruction requested");
                    }
                    w.request_reconstruction();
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
