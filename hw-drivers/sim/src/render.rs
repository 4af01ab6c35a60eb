//! One simulated Kinect v1 frame: what the IR camera sees, what the projector lights, and
//! the depth error model of [`crate::kinect`], into an organized cloud in the base frame.
//!
//! Steps per frame:
//! 1. rasterise the scene from the IR camera ([`crate::rasterize`]): depth, label, colour and
//!    surface normal per pixel;
//! 2. rasterise it again from the IR projector (offset by the baseline): a pixel whose surface
//!    the projector cannot see lies in its shadow and gets no depth (structured light needs
//!    the pattern on the surface);
//! 3. per remaining pixel: drop grazing views (incidence above `max_incidence_deg`), add axial
//!    noise σ_z(Z, θ), snap to the disparity step, drop depths outside the range, jitter
//!    laterally by σ_L px, back-project and move into the base frame.
//!
//! Lateral noise shifts the back-projected point in the image plane rather than resampling the
//! depth at a shifted pixel; on the locally flat surfaces the model was fitted on, the two are
//! the same. The random stream is ChaCha8 from the seed, drawn in pixel order, so a seed
//! gives the same frame on every machine.

use cloud_io::{PointCloud, TriangleMesh, Viewpoint};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use shared_types::PointXYZRGB;

use crate::kinect::{KinectConfig, axial_sigma_m, lateral_sigma_px, quantize_depth};
use crate::rasterize::{DepthImage, Intrinsics, MeshInstance, rasterize};

/// A mesh placed in the base frame, as the renderer takes it.
pub struct RenderItem<'a> {
    pub mesh: &'a TriangleMesh,
    /// Mesh frame → base frame.
    pub pose: Isometry3<f32>,
    /// 0 for the table and other background, k for object k.
    pub label: u16,
    /// Packed `0x00RRGGBB`.
    pub color: u32,
}

/// Why pixels have no data, counted per frame.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct RenderStats {
    pub valid: usize,
    /// No surface in the pixel at all.
    pub empty: usize,
    pub out_of_range: usize,
    pub grazing: usize,
    pub shadow: usize,
}

/// A rendered frame.
#[derive(Debug, Clone)]
pub struct SimFrame {
    /// Organized `width × height`, base frame, NaN where the sensor gives no data; its
    /// viewpoint is the camera pose.
    pub cloud: PointCloud,
    /// True label per pixel: k where a valid point lies on object k, 0 on the table, on other
    /// background and where there is no data.
    pub labels: Vec<u16>,
    pub stats: RenderStats,
}

/// The simulated sensor.
pub struct KinectSim {
    config: KinectConfig,
    rng: ChaCha8Rng,
}

impl KinectSim {
    pub fn new(config: KinectConfig, seed: u64) -> Self {
        Self {
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    pub fn config(&self) -> &KinectConfig {
        &self.config
    }

    fn intrinsics(&self) -> Intrinsics {
        let c = &self.config;
        Intrinsics {
            width: c.width,
            height: c.height,
            fx: c.fx as f32,
            fy: c.fy as f32,
            cx: c.cx as f32,
            cy: c.cy as f32,
        }
    }

    /// Renders one frame of `items`.
    pub fn render(&mut self, items: &[RenderItem<'_>]) -> SimFrame {
        let intr = self.intrinsics();
        let camera = self.config.camera_pose();
        // The scene as seen from a sensor at `eye` (its frame → base).
        let view_from = |eye: &Isometry3<f32>| {
            let to_eye = eye.inverse();
            let instances: Vec<MeshInstance<'_>> = items
                .iter()
                .map(|it| MeshInstance {
                    mesh: it.mesh,
                    pose: to_eye * it.pose,
                    label: it.label,
                    color: it.color,
                })
                .collect();
            rasterize(&intr, &instances)
        };
        let seen = view_from(&camera);
        let lit = self.config.shadows.then(|| {
            let projector = self.config.projector_pose();
            (view_from(&projector), projector.inverse() * camera)
        });
        self.measure(&intr, &camera, &seen, lit.as_ref())
    }

    fn measure(
        &mut self,
        intr: &Intrinsics,
        camera: &Isometry3<f32>,
        seen: &DepthImage,
        lit: Option<&(DepthImage, Isometry3<f32>)>,
    ) -> SimFrame {
        let c = &self.config;
        let max_incidence = (c.max_incidence_deg.to_radians()) as f32;
        let mut stats = RenderStats::default();
        let mut points = vec![PointXYZRGB::INVALID; intr.pixels()];
        let mut labels = vec![0u16; intr.pixels()];
        for v in 0..intr.height {
            for u in 0..intr.width {
                let i = (v * intr.width + u) as usize;
                let z = seen.depth[i];
                if !z.is_finite() {
                    stats.empty += 1;
                    continue;
                }
                let ray = intr.ray(u as f32, v as f32);
                let n = Vector3::from(seen.normal[i]);
                let incidence = (-ray.dot(&n)).clamp(-1.0, 1.0).acos();
                if incidence > max_incidence {
                    stats.grazing += 1;
                    continue;
                }
                let p_cam = Point3::from(ray * (z / ray.z));
                if let Some((shadow_map, cam_to_projector)) = lit
                    && in_shadow(intr, shadow_map, &(cam_to_projector * p_cam))
                {
                    stats.shadow += 1;
                    continue;
                }
                let Some((x, y, z_measured)) = self.noisy(f64::from(z), f64::from(incidence), u, v)
                else {
                    stats.out_of_range += 1;
                    continue;
                };
                let p = camera * Point3::new(x, y, z_measured);
                points[i] = PointXYZRGB::new(p.x, p.y, p.z, seen.color[i]);
                labels[i] = seen.label[i];
                stats.valid += 1;
            }
        }
        let t = camera.translation.vector;
        let q = camera.rotation.quaternion();
        let cloud = PointCloud {
            width: intr.width,
            height: intr.height,
            points,
            labels: None,
            has_color: true,
            viewpoint: Viewpoint {
                translation: [t.x, t.y, t.z],
                quaternion: [q.w, q.i, q.j, q.k],
            },
        };
        SimFrame {
            cloud,
            labels,
            stats,
        }
    }

    /// The sensor's reading of a surface at depth `z` seen at `incidence` through pixel
    /// `(u, v)`: camera-frame point, or `None` outside the range.
    fn noisy(&mut self, z: f64, incidence: f64, u: u32, v: u32) -> Option<(f32, f32, f32)> {
        let c = &self.config;
        let (mut z, mut u, mut v) = (z, f64::from(u), f64::from(v));
        if c.noise {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            z += n * axial_sigma_m(z, incidence);
        }
        if c.quantize {
            z = quantize_depth(z)?;
        }
        if !(z >= c.min_range_m && z <= c.max_range_m) {
            return None;
        }
        if c.noise {
            let sigma = lateral_sigma_px(0.8, incidence);
            let du: f64 = StandardNormal.sample(&mut self.rng);
            let dv: f64 = StandardNormal.sample(&mut self.rng);
            u += du * sigma;
            v += dv * sigma;
        }
        let x = (u - c.cx) * z / c.fx;
        let y = (v - c.cy) * z / c.fy;
        Some((x as f32, y as f32, z as f32))
    }
}

/// True when the projector sees something clearly nearer than `p` (projector frame) along
/// its line of sight: `p` is in its shadow. The tolerance absorbs the shadow map's own
/// sampling (one pixel of a slanted surface spans depth).
fn in_shadow(intr: &Intrinsics, map: &DepthImage, p: &Point3<f32>) -> bool {
    let Some((u, v)) = intr.project(p) else {
        return false;
    };
    let Some(lit_depth) = map.depth_at(u.round() as i64, v.round() as i64) else {
        return false; // outside the projector's image: no information, treat as lit
    };
    let tolerance = 0.005f32.max(0.01 * p.z);
    lit_depth < p.z - tolerance
}
