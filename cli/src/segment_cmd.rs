//! `autodidact segment IN.pcd --out OUT.pcd`: the perception library on one file.
//!
//! OUT.pcd has IN's width × height and point order, and a `label` per point: 0 for every
//! point that is not part of an object (invalid, table, wall, outlier, too small), 1..k for
//! the k objects, largest first.

use std::borrow::Cow;
use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, InputFrame, Object, Perception, StageTimes};
use serde::Serialize;
use shared_types::PointXYZRGB;

/// Which frame IN is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameChoice {
    /// A VIEWPOINT at the origin (a sensor's own frame, whatever rotation the driver wrote:
    /// PCL's mug scene says `0 0 0 0 1 0 0`): camera; otherwise the base frame with the
    /// sensor at the VIEWPOINT (as `autodidact sim render` writes).
    Auto,
    Camera,
    Base,
}

#[derive(Debug, Serialize)]
struct ObjectOut<'a> {
    label: usize,
    #[serde(flatten)]
    object: &'a Object,
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    input: String,
    frame: &'static str,
    objects: Vec<ObjectOut<'a>>,
    /// Table plane in the working frame: [nx, ny, nz, d].
    table: Option<[f32; 4]>,
    times_ms: StageTimes,
}

/// IN's points as the perception chain takes them, the frame they are in, and the sensor's
/// pose in that frame: camera-frame input is moved into the base frame when the config has
/// extrinsics; base-frame input has the sensor at its VIEWPOINT.
/// Where the sensor was in the input's frame, when known: a base-frame cloud with PCD's
/// default `VIEWPOINT` (identity) says nothing about it.
pub fn viewpoint_of(frame: InputFrame, sensor_in_input: &Isometry3<f32>) -> Option<[f32; 3]> {
    (frame == InputFrame::Camera || *sensor_in_input != Isometry3::identity())
        .then(|| sensor_in_input.translation.vector.into())
}

pub fn perception_input<'a>(
    cloud: &'a cloud_io::PointCloud,
    config: &PerceptionConfig,
    frame: FrameChoice,
) -> (Cow<'a, [PointXYZRGB]>, InputFrame, Isometry3<f32>) {
    let in_camera = match frame {
        FrameChoice::Camera => true,
        FrameChoice::Base => false,
        FrameChoice::Auto => cloud.viewpoint.translation == [0.0; 3],
    };
    match (&config.extrinsics, in_camera) {
        (Some(e), true) => {
            let iso = e.pose().to_isometry();
            let moved = cloud
                .points
                .iter()
                .map(|p| {
                    if p.is_finite() {
                        let q = iso * nalgebra::Point3::new(p.x, p.y, p.z);
                        PointXYZRGB::new(q.x, q.y, q.z, p.rgb)
                    } else {
                        *p
                    }
                })
                .collect();
            (Cow::Owned(moved), InputFrame::Base, iso)
        }
        (None, true) => (
            Cow::Borrowed(&cloud.points[..]),
            InputFrame::Camera,
            Isometry3::identity(),
        ),
        (_, false) => {
            let v = cloud.viewpoint;
            let [w, i, j, k] = v.quaternion;
            let q = UnitQuaternion::from_quaternion(Quaternion::new(w, i, j, k));
            let t = Translation3::new(v.translation[0], v.translation[1], v.translation[2]);
            (
                Cow::Borrowed(&cloud.points[..]),
                InputFrame::Base,
                Isometry3::from_parts(t, q),
            )
        }
    }
}

/// Runs the chain on `input`, writes `output`; returns the JSON report or a text summary.
pub fn segment(
    input: &Path,
    output: &Path,
    config: Option<&Path>,
    frame: FrameChoice,
    json: bool,
) -> Result<String, String> {
    let config: PerceptionConfig = match config {
        Some(f) => shared_types::config::load(f).map_err(|e| e.to_string())?,
        None => PerceptionConfig::default(),
    };
    let mut cloud = cloud_io::read_cloud(input).map_err(|e| e.to_string())?;
    let (points, frame_used, sensor) = perception_input(&cloud, &config, frame);
    let mut perception = Perception::new(config);
    let result = perception
        .segment(&FrameInput {
            points: &points,
            width: cloud.width,
            height: cloud.height,
            frame: frame_used,
            viewpoint: viewpoint_of(frame_used, &sensor),
        })
        .map_err(|e| format!("{}: {e}", input.display()))?;
    let mut labels = Vec::new();
    perception.raw_labels(cloud.points.len(), &mut labels);
    cloud.labels = Some(labels.iter().map(|&l| u32::from(l)).collect());
    cloud_io::pcd::write(output, &cloud, cloud_io::pcd::Encoding::BinaryCompressed)
        .map_err(|e| e.to_string())?;
    let report = Report {
        input: input.display().to_string(),
        frame: match frame_used {
            InputFrame::Camera => "camera (up from the table)",
            InputFrame::Base => "base",
        },
        objects: result
            .objects
            .iter()
            .enumerate()
            .map(|(k, o)| ObjectOut {
                label: k + 1,
                object: o,
            })
            .collect(),
        table: result
            .table
            .map(|p| [p.normal.x, p.normal.y, p.normal.z, p.d]),
        times_ms: result.times,
    };
    if json {
        return serde_json::to_string_pretty(&report).map_err(|e| e.to_string());
    }
    let mut text = format!(
        "{}: {} objects ({}), {:.1} ms; labels written to {}",
        report.input,
        report.objects.len(),
        report.frame,
        result.times.total_ms,
        output.display()
    );
    for o in &report.objects {
        text.push_str(&format!(
            "\n  {}: {} points, centroid [{:.3}, {:.3}, {:.3}] m",
            o.label,
            o.object.points,
            o.object.centroid_m[0],
            o.object.centroid_m[1],
            o.object.centroid_m[2]
        ));
    }
    Ok(text)
}
