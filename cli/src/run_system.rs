//! `autodidact run [--config config/sim.toml]`: starts every process of the system
//! ([`crate::run_config`]), keeps them running (a process that exits is started again,
//! within a budget), follows the supervisor and the reconstruction, prints each model as it
//! is built, and stops everything on Ctrl-C, after `--duration` or after `[run] models`.
//!
//! In simulation it also scores each model against the scene's truth: the simulator's pose
//! of the object in view 1's frame (`sim/truth`) puts the scene's mesh where the model is; that mesh is written to `LIBRARY/sim-truth/<session>.ply` (for `autodidact eval-mesh`)
//! and the Chamfer distance and F-scores are printed with the model.

use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use process_guard::{ChildGuard, sibling_binary};
use serde::Serialize;
use shared_types::CloudHeader;
use shared_types::msg::reconstruct::{ReconstructPhase, ReconstructStatus};
use shared_types::msg::supervisor::SupervisorState;
use shared_types::pose::Pose;
use shared_types::services::{CAMERA_POINTS, RECONSTRUCT_STATUS, SIM_TRUTH, SUPERVISOR_STATE};
use shared_types::session::Manifest;
use transport::{CloudSubscriber, LabelSubscriber, MessageSubscriber, Transport};

use crate::run_config::{ProcessEntry, RestartBudget, RunConfig};

pub struct RunOptions {
    /// The run file (`config/sim.toml`).
    pub config: PathBuf,
    pub prefix: Option<String>,
    pub duration: Option<Duration>,
    pub json: bool,
    /// Simulate this scene (the capture process's `--scene`).
    pub scene: Option<PathBuf>,
    /// Overrides `[run] models`.
    pub models: Option<u32>,
    /// Print nothing (another command reports: `autodidact latency --sim`).
    pub quiet: bool,
    /// Stops the run when set (from another thread).
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// A model's distance to the simulator's truth.
#[derive(Debug, Clone, Serialize)]
pub struct TruthScore {
    /// The scene's mesh where the simulator held the object in view 1.
    pub truth_mesh: String,
    pub chamfer_mm: f64,
    pub fscore_5mm: f64,
    pub fscore_10mm: f64,
    /// Per view: the object's true turn relative to view 1 (about the vertical, deg) and how
    /// far the registration's turn is from it.
    pub true_turn_deg: Vec<f64>,
    pub turn_error_deg: Vec<f64>,
    /// The true turns' deviation from the nominal k·360/n (deg), to tell what the arm did
    /// from what the registration found.
    pub turn_vs_nominal_deg: Vec<f64>,
}

/// One model built during the run.
#[derive(Debug, Clone, Serialize)]
pub struct ModelReport {
    pub model_dir: String,
    pub session_dir: String,
    pub summary: String,
    pub views: u32,
    pub registration_ms: f32,
    pub mesh_ms: f32,
    pub reconstruct_ms: f32,
    /// From the run's start: the first view stored, the last view stored, the model built.
    pub first_view_s: Option<f64>,
    pub last_view_s: Option<f64>,
    pub model_s: f64,
    pub truth: Option<TruthScore>,
    /// Why there is no truth score (not simulated, no truth for view 1, …).
    pub truth_note: Option<String>,
}

/// What the run did.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    pub seconds: f64,
    pub frames: u64,
    pub models: Vec<ModelReport>,
    /// Restarts per process.
    pub restarts: BTreeMap<String, usize>,
    /// Why it stopped: "models", "duration", "interrupted".
    pub stopped_by: String,
}

/// One supervised process.
struct Proc {
    entry: ProcessEntry,
    exe: PathBuf,
    child: Option<ChildGuard>,
    budget: RestartBudget,
    restart_at: Option<Instant>,
}

/// How a child is started.
struct Launch<'a> {
    base: &'a Path,
    transport_file: &'a Path,
    prefix: &'a str,
    log_dir: Option<&'a Path>,
}

fn spawn(p: &Proc, l: &Launch<'_>) -> Result<ChildGuard, String> {
    let mut cmd = Command::new(&p.exe);
    cmd.current_dir(l.base);
    if !p.entry.config.is_empty() {
        cmd.arg("--config").arg(&p.entry.config);
    }
    cmd.arg("--transport")
        .arg(l.transport_file)
        .args(["--prefix", l.prefix])
        .args(&p.entry.args);
    if let Some(dir) = l.log_dir {
        let path = dir.join(format!("{}.log", p.entry.name));
        let file = File::options()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| format!("{}: cannot open the log: {e}", path.display()))?;
        let err = file
            .try_clone()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        cmd.stdout(Stdio::from(file)).stderr(Stdio::from(err));
    }
    // SAFETY: prctl is async-signal-safe; it only asks the kernel to send SIGTERM to the
    // child when this process dies, so a killed `autodidact run` leaves nothing behind.
    unsafe {
        cmd.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    ChildGuard::spawn(&p.entry.name, &mut cmd).map_err(|e| e.to_string())
}

/// Lines for people, or JSON objects for programs.
struct Out {
    json: bool,
    quiet: bool,
}

impl Out {
    fn event(&self, event: &str, text: &str, fields: serde_json::Value) {
        if self.quiet {
            return;
        }
        if self.json {
            let mut v = serde_json::json!({ "event": event });
            if let (Some(m), serde_json::Value::Object(f)) = (v.as_object_mut(), fields) {
                m.extend(f);
            }
            println!("{v}");
        } else {
            println!("{text}");
        }
    }
}

/// Every object's true pose (label, object frame → base) per `camera/points` sequence
/// (simulation only).
#[derive(Default)]
struct TruthLog {
    frames: VecDeque<(u64, Vec<(u32, Pose)>)>,
}

/// Frames of truth kept (about 15 minutes at 30 Hz).
const TRUTH_FRAMES: usize = 27_000;

impl TruthLog {
    fn record(&mut self, sequence: u64, objects: impl Iterator<Item = (u32, Pose)>) {
        // Full: the oldest frame's vector is reused, so a long run stops allocating.
        let mut v = if self.frames.len() == TRUTH_FRAMES {
            self.frames.pop_front().map(|(_, v)| v).unwrap_or_default()
        } else {
            Vec::new()
        };
        v.clear();
        v.extend(objects);
        self.frames.push_back((sequence, v));
    }

    /// The object of frame `sequence` standing nearest (across the vertical) to `centroid`.
    fn nearest(&self, sequence: u64, centroid: [f32; 3]) -> Option<(u32, Pose)> {
        let i = self
            .frames
            .binary_search_by_key(&sequence, |(s, _)| *s)
            .ok()?;
        let d = |p: &Pose| {
            let t = p.translation_m;
            (t[0] - centroid[0]).powi(2) + (t[1] - centroid[1]).powi(2)
        };
        self.frames[i]
            .1
            .iter()
            .min_by(|a, b| d(&a.1).total_cmp(&d(&b.1)))
            .copied()
    }
}

/// The scene the capture process simulates, if it simulates one.
fn scene_of(cfg: &RunConfig, base: &Path) -> Option<PathBuf> {
    let capture = cfg
        .process
        .iter()
        .find(|p| p.binary == "autodidact-capture")?;
    if let Some(s) = RunConfig::arg_value(capture, "--scene") {
        return Some(base.join(s));
    }
    let file = base.join(&capture.config);
    let c: shared_types::config::capture::CaptureConfig = shared_types::config::load(&file).ok()?;
    (c.backend == shared_types::config::capture::Backend::Sim)
        .then(|| shared_types::config::resolve_relative(&file, &c.sim.scene))
}

/// Scores a model against the scene's truth; the reason when it cannot.
fn score(
    model_dir: &Path,
    manifest: Result<&Manifest, &String>,
    scene: Option<&Path>,
    truth: &TruthLog,
) -> Result<TruthScore, String> {
    let scene = scene.ok_or("not simulated")?;
    let m = manifest.map_err(String::clone)?;
    let first = m.views.first().ok_or("the session has no views")?;
    let (label, pose) = truth
        .nearest(first.cloud_sequence, first.centroid_m)
        .ok_or_else(|| {
            format!(
                "no truth for frame {} of view 1 (sim/truth not seen then)",
                first.cloud_sequence
            )
        })?;
    let scene = sim::scene::load_scene(scene).map_err(|e| e.to_string())?;
    let object = scene
        .objects
        .iter()
        .find(|o| u32::from(o.label) == label)
        .ok_or_else(|| format!("the scene has no object {label}"))?;
    let iso = pose.to_isometry();
    let mut truth_mesh = object.mesh.clone();
    for v in &mut truth_mesh.vertices {
        let p = iso * nalgebra::Point3::from(*v);
        *v = [p.x, p.y, p.z];
    }
    let library = model_dir
        .parent()
        .and_then(Path::parent)
        .ok_or("model folder without a library")?;
    let dir = library.join("sim-truth");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let name = model_dir.file_name().unwrap_or_default().to_string_lossy();
    let truth_path = dir.join(format!("{name}.ply"));
    cloud_io::ply::write_mesh(
        &truth_path,
        &truth_mesh,
        cloud_io::ply::PlyEncoding::BinaryLittleEndian,
    )
    .map_err(|e| e.to_string())?;
    let model = cloud_io::read_mesh(&model_dir.join(reconstruct::session_job::MESH_FILE))
        .map_err(|e| e.to_string())?;
    let e = mesh::evaluate(&model, &truth_mesh, &mesh::EvalConfig::default())
        .map_err(|e| e.to_string())?;
    let record = reconstruct::session_job::read_record(model_dir);
    let yaw = |p: &Pose| {
        let r = p.to_isometry().rotation;
        let x = r * nalgebra::Vector3::x();
        f64::from(x.y.atan2(x.x)).to_degrees()
    };
    let wrap = |d: f64| (d + 540.0).rem_euclid(360.0) - 180.0;
    let yaw0 = yaw(&pose);
    let (mut true_turn_deg, mut turn_error_deg, mut turn_vs_nominal_deg) =
        (Vec::new(), Vec::new(), Vec::new());
    for (k, v) in m.views.iter().enumerate() {
        let Some((_, p)) = truth.nearest(v.cloud_sequence, v.centroid_m) else {
            continue;
        };
        let turn = wrap(yaw(&p) - yaw0).rem_euclid(360.0);
        let turn = if k == 0 { 0.0 } else { turn };
        true_turn_deg.push(turn);
        turn_vs_nominal_deg.push(wrap(turn - v.nominal_angle_rad.to_degrees()));
        if let Some(found) = record.as_ref().and_then(|r| r.views.get(k)) {
            turn_error_deg.push(wrap(found.found_deg - turn));
        }
    }
    Ok(TruthScore {
        truth_mesh: truth_path.display().to_string(),
        chamfer_mm: e.chamfer_mm,
        fscore_5mm: e.at(5.0).map_or(0.0, |f| f.fscore),
        fscore_10mm: e.at(10.0).map_or(0.0, |f| f.fscore),
        true_turn_deg,
        turn_error_deg,
        turn_vs_nominal_deg,
    })
}

/// Seconds since `start` of a wall-clock stamp (ns since the Unix epoch).
fn since(start_unix_ns: u64, stamp_unix_ns: u64) -> Option<f64> {
    (stamp_unix_ns >= start_unix_ns).then(|| (stamp_unix_ns - start_unix_ns) as f64 * 1e-9)
}

/// Lazily opened subscribers: the services appear as their processes start.
struct Watch {
    supervisor: Option<MessageSubscriber<SupervisorState>>,
    reconstruct: Option<MessageSubscriber<ReconstructStatus>>,
    truth: Option<LabelSubscriber>,
    camera: Option<CloudSubscriber<CloudHeader>>,
    last_try: Instant,
}

impl Watch {
    fn open(&mut self, t: &Transport, simulated: bool) {
        if self.last_try.elapsed() < Duration::from_millis(500) {
            return;
        }
        self.last_try = Instant::now();
        let z = Duration::ZERO;
        if self.supervisor.is_none() {
            self.supervisor = MessageSubscriber::new(t, SUPERVISOR_STATE, z).ok();
        }
        if self.reconstruct.is_none() {
            self.reconstruct = MessageSubscriber::new(t, RECONSTRUCT_STATUS, z).ok();
        }
        if simulated && self.truth.is_none() {
            self.truth = LabelSubscriber::new(t, SIM_TRUTH, z).ok();
        }
        if self.camera.is_none() {
            self.camera = CloudSubscriber::new(t, CAMERA_POINTS, z).ok();
        }
    }
}

/// Starts the system, runs it until it is done, stops it.
pub fn run_system(opts: &RunOptions) -> Result<RunSummary, String> {
    let mut cfg = RunConfig::load(&opts.config).map_err(|e| e.to_string())?;
    let base = RunConfig::base_dir(&opts.config);
    if let Some(scene) = &opts.scene {
        let scene = std::fs::canonicalize(scene)
            .map_err(|e| format!("--scene {}: {e}", scene.display()))?;
        let capture = cfg
            .process
            .iter_mut()
            .find(|p| p.binary == "autodidact-capture")
            .ok_or("--scene: the run file starts no autodidact-capture")?;
        match capture.args.iter().position(|a| a == "--scene") {
            Some(i) if i + 1 < capture.args.len() => {
                capture.args[i + 1] = scene.display().to_string();
            }
            _ => capture
                .args
                .extend(["--scene".to_string(), scene.display().to_string()]),
        }
    }
    let mut procs = Vec::with_capacity(cfg.process.len());
    for entry in &cfg.process {
        procs.push(Proc {
            exe: sibling_binary(&entry.binary)?,
            entry: entry.clone(),
            child: None,
            budget: RestartBudget::default(),
            restart_at: None,
        });
    }
    let models_wanted = opts.models.unwrap_or(cfg.run.models);
    let transport_file = base.join(&cfg.transport);
    let transport_cfg = transport::load_config(&transport_file, opts.prefix.as_deref())
        .map_err(|e| e.to_string())?;
    let log_dir = (!cfg.run.log_dir.is_empty()).then(|| base.join(&cfg.run.log_dir));
    let log_dir = match log_dir {
        Some(d) => {
            std::fs::create_dir_all(&d).map_err(|e| format!("{}: {e}", d.display()))?;
            Some(std::fs::canonicalize(&d).unwrap_or(d))
        }
        None => None,
    };
    let scene = scene_of(&cfg, &base);
    let out = Out {
        json: opts.json,
        quiet: opts.quiet,
    };
    let launch = Launch {
        base: &base,
        transport_file: &transport_file,
        prefix: &transport_cfg.prefix,
        log_dir: log_dir.as_deref(),
    };
    let t = Transport::open("run", &transport_cfg).map_err(|e| e.to_string())?;
    let start = Instant::now();
    let start_unix = shared_types::clock::realtime_ns();
    for p in &mut procs {
        let child = spawn(p, &launch)?;
        out.event(
            "started",
            &format!(
                "run: {} started (pid {}){}",
                p.entry.name,
                child.pid(),
                log_dir
                    .as_ref()
                    .map(|d| format!(
                        ", log {}",
                        d.join(format!("{}.log", p.entry.name)).display()
                    ))
                    .unwrap_or_default()
            ),
            serde_json::json!({ "process": p.entry.name, "pid": child.pid() }),
        );
        p.child = Some(child);
    }

    let mut watch = Watch {
        supervisor: None,
        reconstruct: None,
        truth: None,
        camera: None,
        last_try: Instant::now() - Duration::from_secs(1),
    };
    let mut truth = TruthLog::default();
    let mut summary = RunSummary {
        seconds: 0.0,
        frames: 0,
        models: Vec::new(),
        restarts: BTreeMap::new(),
        stopped_by: String::new(),
    };
    let mut last_phase = None;
    let mut seen_requests = Vec::new();
    let mut failure = None;
    let mut last_status = Instant::now();
    let mut frames_at_status = 0;
    loop {
        if !t.sleep(Duration::from_millis(20)) {
            summary.stopped_by = "interrupted".into();
            break;
        }
        if opts.duration.is_some_and(|d| start.elapsed() >= d) {
            summary.stopped_by = "duration".into();
            break;
        }
        if opts
            .stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
        {
            summary.stopped_by = "stopped".into();
            break;
        }
        let now_s = start.elapsed().as_secs_f64();
        // Exited processes: start them again, within the budget.
        for p in &mut procs {
            if let Some(at) = p.restart_at
                && Instant::now() >= at
            {
                p.restart_at = None;
                match spawn(p, &launch) {
                    Ok(c) => {
                        out.event(
                            "restarted",
                            &format!("run: {} restarted (pid {})", p.entry.name, c.pid()),
                            serde_json::json!({ "process": p.entry.name, "pid": c.pid() }),
                        );
                        p.child = Some(c);
                    }
                    Err(e) => failure = Some(e),
                }
            }
            let Some(child) = &mut p.child else { continue };
            let Ok(Some(status)) = child.try_wait() else {
                continue;
            };
            p.child = None;
            let allowed = p.entry.restart
                && p.budget
                    .allow(now_s, cfg.run.max_restarts, cfg.run.restart_window_s);
            out.event(
                "exited",
                &format!(
                    "run: {} exited ({status}){}",
                    p.entry.name,
                    if allowed { ", starting it again" } else { "" }
                ),
                serde_json::json!({ "process": p.entry.name, "status": status.to_string(),
                    "restart": allowed }),
            );
            *summary.restarts.entry(p.entry.name.clone()).or_default() += usize::from(allowed);
            if allowed {
                p.restart_at =
                    Some(Instant::now() + Duration::from_secs_f64(cfg.run.restart_delay_s));
            } else {
                failure = Some(format!(
                    "{} exited ({status}){}; see its log{}",
                    p.entry.name,
                    if p.entry.restart {
                        format!(
                            " more than {} times in {} s",
                            cfg.run.max_restarts, cfg.run.restart_window_s
                        )
                    } else {
                        String::new()
                    },
                    log_dir
                        .as_ref()
                        .map(|d| format!(" {}", d.join(format!("{}.log", p.entry.name)).display()))
                        .unwrap_or_default()
                ));
            }
        }
        if failure.is_some() {
            break;
        }

        watch.open(&t, scene.is_some());
        if let Some(cam) = &watch.camera {
            while let Ok(Some(_)) = cam.try_recv() {
                summary.frames += 1;
            }
        }
        if let Some(sub) = &watch.truth {
            while let Ok(Some(s)) = sub.try_recv() {
                let h = s.header();
                truth.record(
                    h.cloud_sequence,
                    h.objects().iter().map(|o| (o.label, o.pose)),
                );
            }
        }
        if let Some(sub) = &watch.supervisor
            && let Ok(Some(m)) = sub.latest()
        {
            let s = m.message;
            let key = (s.phase, s.views_stored, s.timeline_id);
            if last_phase != Some(key) {
                last_phase = Some(key);
                let phase = s.phase().map_or("unknown", |p| p.name());
                let err = s.last_error.as_str();
                out.event(
                    "supervisor",
                    &format!(
                        "supervisor: {phase}, {}/{} views (timeline {}){}",
                        s.views_stored,
                        s.views_total,
                        s.timeline_id,
                        if err.is_empty() {
                            String::new()
                        } else {
                            format!(": {err}")
                        }
                    ),
                    serde_json::json!({ "phase": phase, "views_stored": s.views_stored,
                        "views_total": s.views_total, "timeline": s.timeline_id,
                        "last_error": err, "t_s": now_s }),
                );
            }
        }
        let mut done = Vec::new();
        if let Some(sub) = &watch.reconstruct {
            while let Ok(Some(m)) = sub.try_recv() {
                let s = m.message;
                if matches!(
                    s.phase(),
                    Some(ReconstructPhase::Done | ReconstructPhase::Failed)
                ) && !seen_requests.contains(&s.request_id)
                {
                    seen_requests.push(s.request_id);
                    done.push(s);
                }
            }
        }
        for s in done {
            let session_dir = PathBuf::from(s.session_dir.as_str().as_ref());
            if s.phase() == Some(ReconstructPhase::Failed) {
                out.event(
                    "reconstruct_failed",
                    &format!(
                        "run: no model for {}: {}",
                        session_dir.display(),
                        s.message.as_str()
                    ),
                    serde_json::json!({ "session_dir": session_dir, "reason": s.message.as_str() }),
                );
                continue;
            }
            let model_dir = PathBuf::from(s.model_dir.as_str().as_ref());
            // Read once: the score and the view times both come from it.
            let manifest =
                reconstruct::session_job::read_manifest(&session_dir).map_err(|e| e.to_string());
            let (truth_score, truth_note) =
                match score(&model_dir, manifest.as_ref(), scene.as_deref(), &truth) {
                    Ok(t) => (Some(t), None),
                    Err(e) => (None, Some(e)),
                };
            let view_s = |last: bool| {
                let m = manifest.as_ref().ok()?;
                let v = if last {
                    m.views.last()
                } else {
                    m.views.first()
                }?;
                since(start_unix, v.stored_unix_ns)
            };
            let report = ModelReport {
                model_dir: model_dir.display().to_string(),
                session_dir: session_dir.display().to_string(),
                summary: s.message.as_str().into_owned(),
                views: s.views,
                registration_ms: s.registration_ms,
                mesh_ms: s.mesh_ms,
                reconstruct_ms: s.total_ms,
                first_view_s: view_s(false),
                last_view_s: view_s(true),
                model_s: start.elapsed().as_secs_f64(),
                truth: truth_score,
                truth_note,
            };
            let truth_text = match (&report.truth, &report.truth_note) {
                (Some(t), _) => format!(
                    "\n     against the simulator's truth: Chamfer {:.2} mm, F-score {:.3} at 5 mm, {:.3} at 10 mm ({}); worst turn error {:.2}°",
                    t.chamfer_mm,
                    t.fscore_5mm,
                    t.fscore_10mm,
                    t.truth_mesh,
                    t.turn_error_deg.iter().fold(0.0f64, |a, e| a.max(e.abs()))
                ),
                (None, Some(n)) if scene.is_some() => format!("\n     no truth score: {n}"),
                _ => String::new(),
            };
            out.event(
                "model",
                &format!(
                    "model {}: {}\n     {}; registration {:.0} ms, mesh {:.0} ms{truth_text}",
                    summary.models.len() + 1,
                    report.model_dir,
                    report.summary,
                    report.registration_ms,
                    report.mesh_ms
                ),
                serde_json::to_value(&report).unwrap_or_default(),
            );
            summary.models.push(report);
        }
        if models_wanted > 0 && summary.models.len() >= models_wanted as usize {
            summary.stopped_by = "models".into();
            break;
        }
        if opts.json && last_status.elapsed() >= Duration::from_secs(1) {
            let dt = last_status.elapsed().as_secs_f64();
            last_status = Instant::now();
            let alive: Vec<&str> = procs
                .iter()
                .filter(|p| p.child.is_some())
                .map(|p| p.entry.name.as_str())
                .collect();
            out.event(
                "status",
                "",
                serde_json::json!({ "t_s": now_s, "frames": summary.frames,
                    "camera_hz": (summary.frames - frames_at_status) as f64 / dt,
                    "alive": alive }),
            );
            frames_at_status = summary.frames;
        }
    }

    // Stop in the reverse order of the start: the supervisor first, the modules last.
    let grace = Duration::from_secs_f64(cfg.run.stop_timeout_s);
    for p in procs.iter_mut().rev() {
        if let Some(mut c) = p.child.take() {
            c.terminate(grace);
        }
    }
    summary.seconds = start.elapsed().as_secs_f64();
    if let Some(e) = failure {
        return Err(e);
    }
    Ok(summary)
}
