//! `autodidact record --out DIR`: every cloud and message of a live session to disk, with
//! when it arrived, so the session can be replayed (`autodidact-capture --source DIR`, at
//! the recorded timing) and its results compared.
//!
//! Layout of a recording:
//! * `recording.json`: what was recorded (services, counts, lost and dropped messages, when);
//!   written at the start with `"complete": false` and again at the end.
//! * `camera_points/frame_<sequence>_<unix µs>.pcd`: every camera frame (binary PCD, base
//!   frame, `VIEWPOINT` = the sensor pose); the name's time is the capture time, which the
//!   replay backend reads to keep the recorded timing.
//! * `perception_tracked/tracked_<sequence>.pcd`: every tracked object's clouds (full
//!   resolution then low resolution, as on the service).
//! * `<service>.jsonl` (`/` → `_`): one line per message, `{"recv_ns", "unix_ns", "message"}`,
//!   the message as JSON; the cloud services' headers too (with `"file"`).
//!
//! Files are written by a thread of their own, so a slow disk does not make the subscribers
//! miss messages; what could not be queued is counted in `recording.json`, never dropped
//! silently.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use cloud_io::{PointCloud, Viewpoint};
use crossbeam::channel::{self, TrySendError};
use serde::Serialize;
use shared_types::clock::monotonic_ns;
use shared_types::msg::arm::ArmState;
use shared_types::msg::grasp::GraspResult;
use shared_types::msg::health::ProcessHealth;
use shared_types::msg::reconstruct::ReconstructStatus;
use shared_types::msg::supervisor::SupervisorState;
use shared_types::msg::tracked::{ObjectList, TrackedHeader};
use shared_types::services::{
    ARM_STATE, CAMERA_POINTS, GRASP_POSE, HEALTH_PREFIX, PERCEPTION_OBJECTS, PERCEPTION_TRACKED,
    RECONSTRUCT_STATUS, SUPERVISOR_STATE,
};
use shared_types::{CloudHeader, PointXYZRGB};
use transport::{CloudSubscriber, CloudUserHeader, Message, MessageSubscriber, Transport};

/// The recording's description file.
pub const RECORDING_FILE: &str = "recording.json";
/// The folder of the camera frames.
pub const CAMERA_DIR: &str = "camera_points";
/// Jobs queued for the writer before the recorder counts drops (a second of 30 Hz frames).
const QUEUE: usize = 32;

/// What to record, and until when.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    pub out: PathBuf,
    pub duration: Option<Duration>,
    /// Stop `linger` after this many camera frames.
    pub frames: Option<u64>,
    /// How long to go on after the last wanted frame, for the results derived from it.
    pub linger: Duration,
}

/// One service's account in `recording.json`.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ServiceRecord {
    pub service: String,
    /// `cloud` or `message`.
    pub kind: &'static str,
    pub messages: u64,
    /// Gaps in the publisher's sequence numbers (the recorder was too slow, or the
    /// publisher overwrote them).
    pub lost: u64,
    /// Messages the writer could not take (the disk too slow).
    pub dropped: u64,
    /// The `.jsonl` file, and for clouds the folder of the PCDs.
    pub file: String,
    pub folder: Option<String>,
}

/// `recording.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Recording {
    pub format: &'static str,
    pub version: u32,
    pub prefix: String,
    pub complete: bool,
    pub started_unix_ns: u64,
    /// The monotonic clock at the start: `unix_ns - recv_ns` relates the two.
    pub started_mono_ns: u64,
    pub seconds: f64,
    pub services: Vec<ServiceRecord>,
    /// Why it stopped: `frames`, `duration`, `interrupted`.
    pub stopped_by: String,
}

enum Job {
    Line { file: String, line: String },
    Cloud { path: PathBuf, cloud: PointCloud },
    Flush,
}

/// The writer thread: appends lines, writes PCDs; the first error ends it (and the
/// recording, with that error).
fn writer(dir: PathBuf, jobs: channel::Receiver<Job>) -> Result<(), String> {
    let mut files: HashMap<String, std::io::BufWriter<std::fs::File>> = HashMap::new();
    for job in jobs {
        match job {
            Job::Line { file, line } => {
                let w = match files.get_mut(&file) {
                    Some(w) => w,
                    None => {
                        let path = dir.join(&file);
                        let f = std::fs::File::create(&path)
                            .map_err(|e| format!("{}: {e}", path.display()))?;
                        files
                            .entry(file.clone())
                            .or_insert(std::io::BufWriter::new(f))
                    }
                };
                writeln!(w, "{line}").map_err(|e| format!("{file}: {e}"))?;
            }
            Job::Cloud { path, cloud } => {
                cloud_io::pcd::write(&path, &cloud, cloud_io::pcd::Encoding::Binary)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
            }
            Job::Flush => {
                for (name, w) in &mut files {
                    w.flush().map_err(|e| format!("{name}: {e}"))?;
                }
            }
        }
    }
    for (name, mut w) in files {
        w.flush().map_err(|e| format!("{name}: {e}"))?;
        w.get_ref().sync_all().map_err(|e| format!("{name}: {e}"))?;
    }
    Ok(())
}

fn file_name(service: &str) -> String {
    service.replace('/', "_")
}

/// A subscriber opened once its service exists, with its account.
struct Port<S> {
    sub: Option<S>,
    record: ServiceRecord,
    last_sequence: Option<u64>,
}

impl<S> Port<S> {
    fn new(service: &str, kind: &'static str, folder: Option<&str>) -> Self {
        Self {
            sub: None,
            record: ServiceRecord {
                service: service.into(),
                kind,
                file: format!("{}.jsonl", file_name(service)),
                folder: folder.map(str::to_string),
                ..Default::default()
            },
            last_sequence: None,
        }
    }

    /// Counts a gap in the publisher's sequence.
    #[cfg(test)]
    fn sequence(&mut self, sequence: u64) {
        count_gap(&mut self.record, &mut self.last_sequence, sequence);
    }
}

/// Counts a gap in a publisher's sequence as lost messages.
fn count_gap(record: &mut ServiceRecord, last: &mut Option<u64>, sequence: u64) {
    if let Some(l) = *last
        && sequence > l + 1
    {
        record.lost += sequence - l - 1;
    }
    *last = Some(sequence);
}

/// Hands a job to the writer; a full queue counts a drop.
fn queue(jobs: &channel::Sender<Job>, job: Job, record: &mut ServiceRecord) -> Result<(), String> {
    match jobs.try_send(job) {
        Ok(()) => Ok(()),
        Err(TrySendError::Full(_)) => {
            record.dropped += 1;
            Ok(())
        }
        Err(TrySendError::Disconnected(_)) => Err("the file writer stopped".into()),
    }
}

#[derive(Serialize)]
struct Line<'a, T: Serialize> {
    recv_ns: u64,
    unix_ns: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    file: Option<&'a str>,
    message: &'a T,
}

struct Clock {
    /// Unix ns minus monotonic ns at the start.
    offset: i128,
}

impl Clock {
    fn unix(&self, mono_ns: u64) -> u64 {
        (mono_ns as i128 + self.offset).max(0) as u64
    }
}

fn line<T: Serialize>(clock: &Clock, recv_ns: u64, file: Option<&str>, message: &T) -> String {
    serde_json::to_string(&Line {
        recv_ns,
        unix_ns: clock.unix(recv_ns),
        file,
        message,
    })
    .unwrap_or_else(|e| format!("{{\"error\":\"cannot serialize: {e}\"}}"))
}

/// Takes every message of `port`'s service.
fn drain_messages<T: Message + Serialize>(
    t: &Transport,
    port: &mut Port<MessageSubscriber<T>>,
    clock: &Clock,
    jobs: &channel::Sender<Job>,
) -> Result<(), String> {
    if port.sub.is_none() {
        port.sub = MessageSubscriber::new(t, &port.record.service, Duration::ZERO).ok();
    }
    let Some(sub) = &port.sub else { return Ok(()) };
    while let Some(m) = sub
        .try_recv()
        .map_err(|e| format!("{}: {e}", port.record.service))?
    {
        port.record.messages += 1;
        let l = line(clock, m.received_ns, None, &m.message);
        queue(
            jobs,
            Job::Line {
                file: port.record.file.clone(),
                line: l,
            },
            &mut port.record,
        )?;
    }
    Ok(())
}

/// Takes every cloud of `port`'s service: the points to a PCD, the header to the lines.
/// Returns how many arrived.
fn drain_clouds<H: CloudUserHeader + Serialize>(
    t: &Transport,
    out: &Path,
    port: &mut Port<CloudSubscriber<H>>,
    clock: &Clock,
    jobs: &channel::Sender<Job>,
    name: impl Fn(&CloudHeader, &Clock) -> String,
) -> Result<u64, String> {
    if port.sub.is_none() {
        port.sub = CloudSubscriber::new(t, &port.record.service, Duration::ZERO).ok();
    }
    let Port {
        sub,
        record,
        last_sequence,
    } = port;
    let Some(sub) = sub else { return Ok(0) };
    let folder = record.folder.clone().unwrap_or_default();
    let mut n = 0;
    while let Some(s) = sub
        .try_recv()
        .map_err(|e| format!("{}: {e}", record.service))?
    {
        n += 1;
        let h = *s.cloud_header();
        count_gap(record, last_sequence, h.sequence);
        record.messages += 1;
        let file = format!("{folder}/{}", name(&h, clock));
        let cloud = cloud_of(&h, s.points())
            .map_err(|e| format!("{} sequence {}: {e}", record.service, h.sequence))?;
        let l = line(clock, s.received_ns(), Some(&file), s.header());
        queue(
            jobs,
            Job::Cloud {
                path: out.join(&file),
                cloud,
            },
            record,
        )?;
        let file = record.file.clone();
        queue(jobs, Job::Line { file, line: l }, record)?;
    }
    Ok(n)
}

/// The sample's points as a cloud file holds them: organized when the header says so, the
/// sensor pose as its viewpoint.
fn cloud_of(h: &CloudHeader, points: &[PointXYZRGB]) -> Result<PointCloud, String> {
    let mut cloud = if h.height > 1 && (h.width as usize) * (h.height as usize) == points.len() {
        PointCloud::organized(h.width, h.height, points.to_vec()).map_err(|e| e.to_string())?
    } else {
        PointCloud::unorganized(points.to_vec())
    };
    let [qx, qy, qz, qw] = h.sensor_pose.rotation_xyzw;
    cloud.viewpoint = Viewpoint {
        translation: h.sensor_pose.translation_m,
        quaternion: [qw, qx, qy, qz],
    };
    Ok(cloud)
}

fn write_recording(out: &Path, r: &Recording) -> Result<(), String> {
    let path = out.join(RECORDING_FILE);
    let tmp = out.join(format!(".{RECORDING_FILE}.tmp"));
    let text = serde_json::to_string_pretty(r).map_err(|e| e.to_string())?;
    std::fs::write(&tmp, text + "\n")
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Records until `opts` says stop (or Ctrl-C).
pub fn record(t: &Transport, opts: &RecordOptions) -> Result<Recording, String> {
    let out = &opts.out;
    if out.join(RECORDING_FILE).exists() {
        return Err(format!(
            "{}: already holds a recording; choose another --out",
            out.display()
        ));
    }
    for sub in ["", CAMERA_DIR, "perception_tracked"] {
        let d = out.join(sub);
        std::fs::create_dir_all(&d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    let started_mono_ns = monotonic_ns();
    let started_unix_ns = shared_types::clock::realtime_ns();
    let clock = Clock {
        offset: started_unix_ns as i128 - started_mono_ns as i128,
    };
    let mut rec = Recording {
        format: "autodidact-recording",
        version: 1,
        prefix: t.config().prefix.clone(),
        complete: false,
        started_unix_ns,
        started_mono_ns,
        seconds: 0.0,
        services: Vec::new(),
        stopped_by: String::new(),
    };
    write_recording(out, &rec)?;

    let (jobs, rx) = channel::bounded::<Job>(QUEUE);
    let dir = out.clone();
    let writer = std::thread::Builder::new()
        .name("record-writer".into())
        .spawn(move || writer(dir, rx))
        .map_err(|e| format!("cannot start the writer: {e}"))?;

    let mut camera =
        Port::<CloudSubscriber<CloudHeader>>::new(CAMERA_POINTS, "cloud", Some(CAMERA_DIR));
    let mut tracked = Port::<CloudSubscriber<TrackedHeader>>::new(
        PERCEPTION_TRACKED,
        "cloud",
        Some("perception_tracked"),
    );
    let mut objects =
        Port::<MessageSubscriber<ObjectList>>::new(PERCEPTION_OBJECTS, "message", None);
    let mut grasps = Port::<MessageSubscriber<GraspResult>>::new(GRASP_POSE, "message", None);
    let mut arm = Port::<MessageSubscriber<ArmState>>::new(ARM_STATE, "message", None);
    let mut supervisor =
        Port::<MessageSubscriber<SupervisorState>>::new(SUPERVISOR_STATE, "message", None);
    let mut reconstruct =
        Port::<MessageSubscriber<ReconstructStatus>>::new(RECONSTRUCT_STATUS, "message", None);
    let mut health: Vec<Port<MessageSubscriber<ProcessHealth>>> = Vec::new();
    let mut last_listing = Instant::now() - Duration::from_secs(1);

    let start = Instant::now();
    let mut frames = 0u64;
    let mut frames_done_at: Option<Instant> = None;
    let result = loop {
        // Health services come and go with their processes: look for new ones each second.
        if last_listing.elapsed() >= Duration::from_secs(1) {
            last_listing = Instant::now();
            if let Ok(services) = t.list_services() {
                for s in services {
                    if s.name.starts_with(HEALTH_PREFIX)
                        && s.pattern == "publish_subscribe"
                        && !health.iter().any(|p| p.record.service == s.name)
                    {
                        health.push(Port::new(&s.name, "message", None));
                    }
                }
            }
        }
        let step = (|| -> Result<(), String> {
            frames += drain_clouds(t, out, &mut camera, &clock, &jobs, |h, c| {
                format!(
                    "frame_{:08}_{:016}.pcd",
                    h.sequence,
                    c.unix(h.capture_stamp_ns) / 1000
                )
            })?;
            drain_clouds(t, out, &mut tracked, &clock, &jobs, |h, _| {
                format!("tracked_{:08}.pcd", h.sequence)
            })?;
            drain_messages(t, &mut objects, &clock, &jobs)?;
            drain_messages(t, &mut grasps, &clock, &jobs)?;
            drain_messages(t, &mut arm, &clock, &jobs)?;
            drain_messages(t, &mut supervisor, &clock, &jobs)?;
            drain_messages(t, &mut reconstruct, &clock, &jobs)?;
            for h in &mut health {
                drain_messages(t, h, &clock, &jobs)?;
            }
            Ok(())
        })();
        if let Err(e) = step {
            break Err(e);
        }
        if let Some(n) = opts.frames
            && frames >= n
            && frames_done_at.is_none()
        {
            frames_done_at = Some(Instant::now());
        }
        if frames_done_at.is_some_and(|at| at.elapsed() >= opts.linger) {
            rec.stopped_by = "frames".into();
            break Ok(());
        }
        if opts.duration.is_some_and(|d| start.elapsed() >= d) {
            rec.stopped_by = "duration".into();
            break Ok(());
        }
        if !t.sleep(Duration::from_millis(2)) {
            rec.stopped_by = "interrupted".into();
            break Ok(());
        }
    };
    let _ = jobs.send(Job::Flush);
    drop(jobs);
    let written = writer
        .join()
        .map_err(|_| "the file writer panicked".to_string())?;
    rec.seconds = start.elapsed().as_secs_f64();
    rec.services = [camera.record, tracked.record, objects.record, grasps.record]
        .into_iter()
        .chain([arm.record, supervisor.record, reconstruct.record])
        .chain(health.into_iter().map(|h| h.record))
        .filter(|r| r.messages > 0)
        .collect();
    // The writer's own error first: when it stops, the loop only sees "the file writer
    // stopped", and the cause is what the user needs.
    written?;
    result?;
    rec.complete = true;
    write_recording(out, &rec)?;
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::Pose;

    #[test]
    fn a_frame_keeps_its_image_shape_and_sensor_pose() {
        let h = CloudHeader {
            width: 2,
            height: 2,
            sensor_pose: Pose {
                translation_m: [0.0, 0.0, 1.1],
                rotation_xyzw: [0.0, 0.0, 0.6, 0.8],
            },
            ..Default::default()
        };
        let points = vec![PointXYZRGB::new(1.0, 2.0, 3.0, 0); 4];
        let c = cloud_of(&h, &points).unwrap();
        assert!(c.is_organized());
        assert_eq!(c.viewpoint.quaternion, [0.8, 0.0, 0.0, 0.6]);
        assert_eq!(c.viewpoint.translation, [0.0, 0.0, 1.1]);
        // A header that does not match its points is written unorganized, not cut.
        let c = cloud_of(&h, &points[..3]).unwrap();
        assert_eq!((c.width, c.height, c.len()), (3, 1, 3));
    }

    #[test]
    fn sequence_gaps_are_counted_as_lost() {
        let mut p = Port::<()>::new("camera/points", "cloud", Some(CAMERA_DIR));
        for s in [0, 1, 2, 5, 6, 9] {
            p.sequence(s);
        }
        assert_eq!(p.record.lost, 4);
        assert_eq!(p.record.file, "camera_points.jsonl");
    }
}
