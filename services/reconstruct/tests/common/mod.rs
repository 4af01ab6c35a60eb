//! Simulated turntable views: an object on the table in front of the simulated Kinect,
//! turned about a vertical axis through a pivot between views, cropped by the true labels.

#![allow(dead_code)]

use std::path::PathBuf;

use cloud_io::TriangleMesh;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim::kinect::KinectConfig;
use sim::primitives;
use sim::render::{KinectSim, RenderItem};
use sim::scene::{Table, TableKind};

/// An object made of closed meshes, in its frame (bottom centre at the origin, +z up).
pub struct Object {
    pub name: String,
    pub parts: Vec<(TriangleMesh, Isometry3<f32>)>,
}

pub fn box_object() -> Object {
    Object {
        name: "box 6 × 9 × 12 cm".into(),
        parts: vec![(
            primitives::box_mesh([0.06, 0.09, 0.12]).unwrap(),
            Isometry3::identity(),
        )],
    }
}

/// A can (r 4 cm, 12 cm) with three ribs down its side (0°, 120°, 240°: 10, 6 and 3 cm
/// long, 2, 1.2 and 1.6 cm wide) and a knob on its top: round, with features that fix its
/// turn in every view.
pub fn cylinder_with_features() -> Object {
    let rib = |azimuth_deg: f32, size: [f32; 3], z: f32| {
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), azimuth_deg.to_radians());
        let at = yaw * Vector3::new(0.04 + size[0] / 2.0 - 0.005, 0.0, z);
        (
            primitives::box_mesh(size).unwrap(),
            Isometry3::from_parts(Translation3::from(at), yaw),
        )
    };
    Object {
        name: "cylinder with ribs and knob".into(),
        parts: vec![
            (
                primitives::cylinder(0.04, 0.12, 48).unwrap(),
                Isometry3::identity(),
            ),
            rib(0.0, [0.02, 0.02, 0.10], 0.01),
            rib(120.0, [0.017, 0.012, 0.06], 0.03),
            rib(240.0, [0.017, 0.016, 0.03], 0.08),
            (
                primitives::box_mesh([0.03, 0.02, 0.02]).unwrap(),
                Isometry3::translation(-0.01, 0.012, 0.119),
            ),
        ],
    }
}

/// A plain can (r 4 cm, 12 cm).
pub fn plain_cylinder() -> Object {
    Object {
        name: "cylinder".into(),
        parts: vec![(
            primitives::cylinder(0.04, 0.12, 64).unwrap(),
            Isometry3::identity(),
        )],
    }
}

pub fn meshes_dir() -> PathBuf {
    std::env::var_os("AUTODIDACT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        })
        .join("meshes")
}

/// A YCB mesh of the shared data, centred on its footprint; `None` (with a message) when
/// the file is absent.
pub fn ycb(file: &str) -> Option<Object> {
    let path = meshes_dir().join(file);
    if !path.exists() {
        eprintln!("skipping {file}: {} not found", path.display());
        return None;
    }
    let mut mesh = cloud_io::read_mesh(&path).unwrap();
    let (lo, hi) = mesh.bounding_box().unwrap();
    let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]];
    for v in &mut mesh.vertices {
        *v = [v[0] - c[0], v[1] - c[1], v[2] - c[2]];
    }
    Some(Object {
        name: file.into(),
        parts: vec![(mesh, Isometry3::identity())],
    })
}

/// The turntable set-up: the default camera (1.1 m up at the origin, 45° down), the table
/// top at z = 0.5, the object standing at `position`, turned about the vertical through
/// `pivot`.
pub struct Turntable {
    pub camera: KinectConfig,
    pub table: Table,
    /// Object frame → base frame in view 0.
    pub base: Isometry3<f32>,
    pub pivot: Point3<f64>,
    pub seed: u64,
}

impl Turntable {
    pub fn new(position: [f32; 2], yaw: f32, pivot_offset: [f64; 2]) -> Self {
        Self {
            camera: KinectConfig::default(),
            table: Table {
                kind: TableKind::Box,
                top_z_m: 0.5,
                center_m: [0.9, 0.0],
                size_m: [1.0, 1.2],
                thickness_m: 0.04,
                color: 0x00b4_a082,
            },
            base: Isometry3::from_parts(
                Translation3::new(position[0], position[1], 0.5),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ),
            pivot: Point3::new(
                f64::from(position[0]) + pivot_offset[0],
                f64::from(position[1]) + pivot_offset[1],
                0.5,
            ),
            seed: 7,
        }
    }

    /// The camera's position in the base frame.
    pub fn camera_position(&self) -> Point3<f64> {
        let t = self.camera.translation_m;
        Point3::new(t[0], t[1], t[2])
    }

    /// The true pose of view `k` in view 0's frame for the object turned by `angle` (rad)
    /// relative to view 0: the turn back about the vertical through the pivot.
    pub fn true_pose(&self, angle: f64) -> Isometry3<f64> {
        reconstruct::geometry::rotation_about(&self.pivot, &Vector3::z_axis(), -angle)
    }

    /// One rendered view of `object` turned by `angle` (rad) about the pivot, cropped to the
    /// object by the true labels.
    pub fn render(&self, object: &Object, angle: f64, k: usize) -> Vec<Point3<f32>> {
        let turn = reconstruct::geometry::rotation_about(&self.pivot, &Vector3::z_axis(), angle)
            .cast::<f32>();
        let table = self.table.mesh();
        let mut items = vec![RenderItem {
            mesh: &table,
            pose: Isometry3::identity(),
            label: 0,
            color: self.table.color,
        }];
        for (mesh, part) in &object.parts {
            items.push(RenderItem {
                mesh,
                pose: turn * self.base * part,
                label: 1,
                color: 0x00c0_4040,
            });
        }
        let mut sensor = KinectSim::new(self.camera.clone(), self.seed * 1000 + k as u64);
        let frame = sensor.render(&items);
        frame
            .cloud
            .points
            .iter()
            .zip(&frame.labels)
            .filter(|(p, l)| **l == 1 && p.is_finite())
            .map(|(p, _)| Point3::new(p.x, p.y, p.z))
            .collect()
    }
}

/// Renders view k of `object` turned by `angles[k]`, two views at a time (the machine has
/// 2 cores).
pub fn render_all(turntable: &Turntable, object: &Object, angles: &[f64]) -> Vec<Vec<Point3<f32>>> {
    let half = angles.len().div_ceil(2).max(1);
    let mut out = vec![Vec::new(); angles.len()];
    std::thread::scope(|s| {
        for (c, slots) in out.chunks_mut(half).enumerate() {
            s.spawn(move || {
                for (i, view) in slots.iter_mut().enumerate() {
                    let k = c * half + i;
                    *view = turntable.render(object, angles[k], k);
                }
            });
        }
    });
    out
}

/// Nominal angles k · 360° / n and true ones: nominal + uniform noise in ±`noise_deg`
/// (the first view exactly 0), seeded.
pub fn noisy_angles(n: usize, noise_deg: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let nominal: Vec<f64> = (0..n)
        .map(|k| (k as f64 * 360.0 / n as f64).to_radians())
        .collect();
    let truth = nominal
        .iter()
        .enumerate()
        .map(|(k, a)| {
            if k == 0 {
                *a
            } else {
                a + rng.random_range(-noise_deg..=noise_deg).to_radians()
            }
        })
        .collect();
    (nominal, truth)
}

/// Errors of an estimated pose against the truth: the rotation angle (deg) of
/// `truth⁻¹ · estimate`, and how far the estimate puts the view's centroid from where the
/// truth puts it (mm).
pub fn pose_error(
    estimate: &Isometry3<f64>,
    truth: &Isometry3<f64>,
    points: &[Point3<f32>],
) -> (f64, f64) {
    let c = points
        .iter()
        .map(|p| p.coords.cast::<f64>())
        .sum::<Vector3<f64>>()
        / points.len() as f64;
    let c = Point3::from(c);
    let rot = (truth.inverse() * estimate).rotation.angle().to_degrees();
    let shift = (estimate * c - truth * c).norm() * 1e3;
    (rot, shift)
}
