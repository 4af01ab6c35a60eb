//! The capture loop (thesis 1.1): take a frame from the backend, bring it into the base
//! frame, publish it at the configured pace.
//!
//! The loop knows neither iceoryx2 nor the clock's sleeping: it talks to a [`CloudSink`]
//! (the cloud publisher in the service, a vector in tests) and a [`Waiter`] (a signal-aware
//! sleep in the service, a recorder in tests).

use nalgebra::Isometry3;
use shared_types::clock::monotonic_ns;
use shared_types::{CloudHeader, FrameId, PointXYZRGB, Pose};
use tracing::{debug, info};

use crate::error::CaptureError;
use crate::frame_transform::FrameTransform;
use crate::pacing::{Pacing, Schedule};
use crate::source::{FrameSource, FrameTruth};

/// Where published clouds go.
pub trait CloudSink {
    /// Most points one cloud may have.
    fn capacity(&self) -> usize;

    /// Publishes a cloud of `points` points whose `i`-th point is `fill(i)`, written in place.
    /// Returns the sequence number it was sent with.
    fn publish(
        &mut self,
        header: CloudHeader,
        points: usize,
        fill: &mut dyn FnMut(usize) -> PointXYZRGB,
    ) -> Result<u64, CaptureError>;
}

/// Where the ground truth of simulated frames goes.
pub trait TruthSink {
    /// Publishes the truth of the cloud sent as `cloud_sequence`.
    fn publish_truth(
        &mut self,
        cloud_sequence: u64,
        capture_stamp_ns: u64,
        width: u32,
        height: u32,
        truth: &FrameTruth,
    ) -> Result<(), CaptureError>;
}

/// Whether to go on after waiting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Proceed {
    Continue,
    /// A termination request (SIGINT/SIGTERM) arrived.
    Stop,
}

/// Sleeps until a monotonic deadline, or learns that the process should stop.
pub trait Waiter {
    fn wait_until(&mut self, deadline_ns: u64) -> Proceed;
}

/// How the loop transforms and labels frames.
#[derive(Debug, Clone, Copy)]
pub struct CaptureSettings {
    /// Camera pose in the base frame; `Some` transforms camera-frame frames into the base
    /// frame, `None` publishes the points as the files hold them (already base frame).
    pub camera_in_base: Option<Isometry3<f32>>,
    pub pacing: Pacing,
    /// Stop after this many frames.
    pub max_frames: Option<u64>,
}

/// What a run did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CaptureStats {
    pub frames: u64,
    pub points: u64,
    pub overruns: u64,
    /// The run ended on a termination request rather than the end of the source.
    pub stopped: bool,
}

fn viewpoint_pose(v: &cloud_io::Viewpoint) -> Isometry3<f32> {
    let [qw, qx, qy, qz] = v.quaternion;
    Pose {
        translation_m: v.translation,
        rotation_xyzw: [qx, qy, qz, qw],
    }
    .to_isometry()
}

/// Runs until the source ends, `max_frames` are sent, or the waiter says stop.
pub fn run_capture(
    source: &mut dyn FrameSource,
    sink: &mut dyn CloudSink,
    mut truth_sink: Option<&mut dyn TruthSink>,
    waiter: &mut dyn Waiter,
    settings: &CaptureSettings,
) -> Result<CaptureStats, CaptureError> {
    info!(source = %source.describe(), pacing = ?settings.pacing, "capture starts");
    // A source that renders in the base frame needs no extrinsics.
    let transform = settings
        .camera_in_base
        .filter(|_| !source.in_base_frame())
        .map(FrameTransform::new);
    let mut schedule = Schedule::new(settings.pacing);
    let mut stats = CaptureStats::default();
    while settings.max_frames.is_none_or(|max| stats.frames < max) {
        let Some(frame) = source.next_frame()? else {
            break;
        };
        let cloud = &frame.cloud;
        if cloud.points.len() > sink.capacity() {
            return Err(CaptureError::Oversize {
                file: frame.origin.clone(),
                points: cloud.points.len(),
                capacity: sink.capacity(),
            });
        }
        let viewpoint = viewpoint_pose(&cloud.viewpoint);
        let (frame_id, sensor_pose) = match &transform {
            Some(t) => (FrameId::Base, t.isometry() * viewpoint),
            None => (FrameId::Base, viewpoint),
        };
        // As fast as possible still asks the waiter (a zero wait), so a termination request
        // is seen between frames.
        let now = monotonic_ns();
        if schedule.needs_origin() && frame.origin_stamp_ns == 0 {
            return Err(CaptureError::NoRecordedTime {
                file: frame.origin.clone(),
            });
        }
        let due = schedule
            .due_for_recorded(now, frame.origin_stamp_ns)
            .unwrap_or(now);
        if waiter.wait_until(due) == Proceed::Stop {
            stats.stopped = true;
            break;
        }
        // A replayed frame is "captured" when it is due, not when its file was read.
        let capture_stamp_ns = monotonic_ns();
        let header = CloudHeader {
            capture_stamp_ns,
            origin_stamp_ns: frame.origin_stamp_ns,
            frame_id: frame_id as u32,
            width: cloud.width,
            height: cloud.height,
            sensor_pose: Pose::from_isometry(&sensor_pose),
            ..Default::default()
        };
        let points = &cloud.points;
        let sequence = match &transform {
            Some(t) => sink.publish(header, points.len(), &mut |i| t.apply(&points[i]))?,
            None => sink.publish(header, points.len(), &mut |i| points[i])?,
        };
        if let (Some(truth), Some(truth_sink)) = (&frame.truth, truth_sink.as_deref_mut()) {
            truth_sink.publish_truth(
                sequence,
                capture_stamp_ns,
                cloud.width,
                cloud.height,
                truth,
            )?;
        }
        debug!(sequence, file = %frame.origin.display(), points = points.len(), "frame sent");
        stats.frames += 1;
        stats.points += points.len() as u64;
    }
    stats.overruns = schedule.overruns;
    info!(?stats, "capture ends");
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::Frame;
    use cloud_io::PointCloud;
    use std::path::PathBuf;

    struct Frames(Vec<PointCloud>);
    impl FrameSource for Frames {
        fn next_frame(&mut self) -> Result<Option<Frame>, CaptureError> {
            Ok((!self.0.is_empty()).then(|| Frame {
                cloud: self.0.remove(0),
                origin: PathBuf::from("mem.pcd"),
                origin_stamp_ns: 77,
                truth: None,
            }))
        }
        fn describe(&self) -> String {
            "memory".into()
        }
    }

    #[derive(Default)]
    struct Collect {
        capacity: usize,
        sent: Vec<(CloudHeader, Vec<PointXYZRGB>)>,
    }
    impl CloudSink for Collect {
        fn capacity(&self) -> usize {
            self.capacity
        }
        fn publish(
            &mut self,
            header: CloudHeader,
            points: usize,
            fill: &mut dyn FnMut(usize) -> PointXYZRGB,
        ) -> Result<u64, CaptureError> {
            self.sent.push((header, (0..points).map(fill).collect()));
            Ok(self.sent.len() as u64 - 1)
        }
    }

    struct Record(Vec<u64>, Option<usize>);
    impl Waiter for Record {
        fn wait_until(&mut self, deadline_ns: u64) -> Proceed {
            self.0.push(deadline_ns);
            if Some(self.0.len()) == self.1 {
                Proceed::Stop
            } else {
                Proceed::Continue
            }
        }
    }

    fn organized(z: f32) -> PointCloud {
        let mut pts = vec![PointXYZRGB::new(0.0, 0.0, z, 3); 6];
        pts[4] = PointXYZRGB::INVALID;
        PointCloud::organized(3, 2, pts).unwrap()
    }

    fn settings(pacing: Pacing, transform: bool) -> CaptureSettings {
        CaptureSettings {
            camera_in_base: transform.then(|| {
                Isometry3::translation(0.0, 0.0, 1.0)
                    * nalgebra::UnitQuaternion::from_euler_angles(std::f32::consts::PI, 0.0, 0.0)
            }),
            pacing,
            max_frames: None,
        }
    }

    #[test]
    fn frames_are_transformed_into_the_base_frame_keeping_the_grid() {
        let mut src = Frames(vec![organized(0.25)]);
        let mut sink = Collect {
            capacity: 100,
            ..Default::default()
        };
        let stats = run_capture(
            &mut src,
            &mut sink,
            None,
            &mut Record(vec![], None),
            &settings(Pacing::AsFastAsPossible, true),
        )
        .unwrap();
        assert_eq!(stats.frames, 1);
        let (h, pts) = &sink.sent[0];
        assert_eq!((h.width, h.height), (3, 2));
        assert_eq!(h.frame(), Some(FrameId::Base));
        assert_eq!(h.origin_stamp_ns, 77);
        // Camera 1 m up, looking straight down: z = 0.25 in front becomes 0.75 above ground.
        assert!((pts[0].z - 0.75).abs() < 1e-6, "{:?}", pts[0]);
        assert!(!pts[4].is_finite());
        assert!((h.sensor_pose.translation_m[2] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn base_frame_input_is_published_unchanged() {
        let cloud = organized(0.5);
        let mut src = Frames(vec![cloud.clone()]);
        let mut sink = Collect {
            capacity: 100,
            ..Default::default()
        };
        run_capture(
            &mut src,
            &mut sink,
            None,
            &mut Record(vec![], None),
            &settings(Pacing::AsFastAsPossible, false),
        )
        .unwrap();
        assert!(
            sink.sent[0]
                .1
                .iter()
                .zip(&cloud.points)
                .all(|(a, b)| a.bits_eq(b))
        );
    }

    #[test]
    fn an_oversize_frame_is_refused_not_truncated() {
        let mut src = Frames(vec![organized(0.5)]);
        let mut sink = Collect {
            capacity: 5,
            ..Default::default()
        };
        let err = run_capture(
            &mut src,
            &mut sink,
            None,
            &mut Record(vec![], None),
            &settings(Pacing::AsFastAsPossible, false),
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "mem.pcd: 6 points exceed the cloud capacity of 5 (raise clouds.max_points in transport.toml)"
        );
        assert!(sink.sent.is_empty());
    }

    #[test]
    fn rate_pacing_waits_one_period_per_frame_and_stops_on_request() {
        let mut src = Frames((0..10).map(|i| organized(i as f32)).collect());
        let mut sink = Collect {
            capacity: 100,
            ..Default::default()
        };
        let mut waiter = Record(vec![], Some(4));
        let stats = run_capture(
            &mut src,
            &mut sink,
            None,
            &mut waiter,
            &settings(Pacing::Rate { hz: 20.0 }, false),
        )
        .unwrap();
        assert!(stats.stopped);
        assert_eq!(stats.frames, 3);
        let gaps: Vec<u64> = waiter.0.windows(2).map(|w| w[1] - w[0]).collect();
        assert_eq!(gaps, [50_000_000; 3]);
    }

    #[test]
    fn max_frames_limits_the_run() {
        let mut src = Frames((0..10).map(|i| organized(i as f32)).collect());
        let mut sink = Collect {
            capacity: 100,
            ..Default::default()
        };
        let mut s = settings(Pacing::AsFastAsPossible, false);
        s.max_frames = Some(4);
        let stats = run_capture(&mut src, &mut sink, None, &mut Record(vec![], None), &s).unwrap();
        assert_eq!(stats.frames, 4);
        assert_eq!(sink.sent[3].1[0].z, 3.0);
    }
}
