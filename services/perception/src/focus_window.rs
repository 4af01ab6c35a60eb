//! The tracked neighbourhood of thesis fig. 1.9 as an image rectangle.
//!
//! Once the tracker is locked, preprocessing needs only the points near the tracked centroid
//! (1.2.3: "no need to use the whole point cloud while only a certain area is significant").
//! Cropping by coordinates still reads every point of the frame; an organized frame knows where
//! its points can be, so only the pixels whose rays can meet the focus box are read.
//!
//! The map from a viewing ray to its pixel is fitted to the frame itself, so it needs neither
//! the intrinsics nor the sensor's rotation, only its centre `c` (the origin for camera-frame
//! input, the header's sensor position for base-frame input): `[u, v, 1] ~ H · (p − c)`, a 3×3
//! homography (the camera matrix times the rotation) found by the direct linear transform from
//! a grid of sample pixels. Rays, unlike points, are never degenerate when most of the view is
//! the table plane. The projection of a box lying in front of the camera is the convex hull of
//! its projected corners, so the corners' pixel bounding box, widened by the fit's error, holds
//! every pixel that can see the box.
//!
//! Nothing is trusted blindly: a fit with a large error is refused (unorganized or resampled
//! clouds), every use first checks a few pixels of the current frame against the map, and the
//! caller checks the window's border (a point of the box seen on the border means the window
//! was too small) and reads the whole frame instead.

use nalgebra::{Matrix3, Point3, SMatrix, SymmetricEigen, Vector3};
use shared_types::PointXYZRGB;

use crate::voxel_grid::Aabb;

/// Sample grid of a fit: this many columns and rows of pixels.
const FIT_GRID: (usize, usize) = (40, 30);
/// Least finite samples a fit needs.
const MIN_SAMPLES: usize = 60;
/// Largest RMS error (pixels) of a fit that is used: the simulated Kinect's lateral noise is
/// 0.8 px; a cloud that is not a pinhole image is off by tens of pixels.
const MAX_RMS_PX: f64 = 2.0;
/// A pixel that disagrees with the map by more than this is a changed camera.
const CHECK_TOLERANCE_PX: f64 = 6.0;

/// A rectangle of pixels, `u0..u1` × `v0..v1` (exclusive ends).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PixelWindow {
    pub u0: usize,
    pub v0: usize,
    pub u1: usize,
    pub v1: usize,
}

impl PixelWindow {
    /// The whole `width × height` image.
    pub fn full(width: usize, height: usize) -> Self {
        Self {
            u0: 0,
            v0: 0,
            u1: width,
            v1: height,
        }
    }

    pub fn width(&self) -> usize {
        self.u1 - self.u0
    }

    pub fn height(&self) -> usize {
        self.v1 - self.v0
    }

    pub fn area(&self) -> usize {
        self.width() * self.height()
    }

    pub fn contains(&self, u: usize, v: usize) -> bool {
        (self.u0..self.u1).contains(&u) && (self.v0..self.v1).contains(&v)
    }

    /// Raw indices (row-major in a frame `frame_width` wide) of the window's rows.
    pub fn rows(&self, frame_width: usize) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        (self.v0..self.v1).map(move |v| v * frame_width + self.u0..v * frame_width + self.u1)
    }

    /// Raw indices of the window's border pixels that are not on the image's edge (`width ×
    /// height`): where a point of the box would show that the window is too small.
    pub fn inner_border(&self, width: usize, height: usize) -> impl Iterator<Item = usize> + '_ {
        let (u0, v0, u1, v1) = (self.u0, self.v0, self.u1, self.v1);
        let top = (v0 > 0).then_some(v0);
        let bottom = (v1 < height && v1 > v0 + 1).then(|| v1 - 1);
        let left = (u0 > 0).then_some(u0);
        let right = (u1 < width && u1 > u0 + 1).then(|| u1 - 1);
        let rows = [top, bottom]
            .into_iter()
            .flatten()
            .flat_map(move |v| (u0..u1).map(move |u| v * width + u));
        let cols = [left, right]
            .into_iter()
            .flatten()
            .flat_map(move |u| (v0..v1).map(move |v| v * width + u));
        rows.chain(cols)
    }
}

/// `[u, v, 1] ~ H · (p − centre)` for the pixels of one organized frame layout.
#[derive(Debug, Clone, PartialEq)]
pub struct RayProjection {
    h: Matrix3<f64>,
    centre: Point3<f64>,
    width: usize,
    height: usize,
    rms_px: f64,
}

impl RayProjection {
    /// Fits the map to a `width × height` organized frame seen from `centre` (same frame as
    /// the points). `None` when the frame is not organized, has too few valid samples, or is
    /// not a pinhole image (error above 2 px).
    pub fn fit(
        points: &[PointXYZRGB],
        width: usize,
        height: usize,
        centre: Point3<f32>,
    ) -> Option<Self> {
        if height < 2 || width < 2 || points.len() != width * height {
            return None;
        }
        let centre = centre.cast::<f64>();
        if !centre.coords.iter().all(|v| v.is_finite()) {
            return None;
        }
        // Normalised pixels (Hartley): the normal equations stay well conditioned.
        let (su, sv) = (2.0 / width as f64, 2.0 / height as f64);
        let norm_px = |u: f64, v: f64| (u * su - 1.0, v * sv - 1.0);
        let mut ata = SMatrix::<f64, 9, 9>::zeros();
        let mut samples = 0usize;
        let step_u = (width / FIT_GRID.0).max(1);
        let step_v = (height / FIT_GRID.1).max(1);
        let each_sample = |f: &mut dyn FnMut(f64, f64, Vector3<f64>)| {
            for v in (step_v / 2..height).step_by(step_v) {
                for u in (step_u / 2..width).step_by(step_u) {
                    let p = &points[v * width + u];
                    if !p.is_finite() {
                        continue;
                    }
                    let d = Vector3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z))
                        - centre.coords;
                    let n = d.norm();
                    if n < 1e-6 {
                        continue;
                    }
                    f(u as f64, v as f64, d / n);
                }
            }
        };
        each_sample(&mut |u, v, d| {
            let (x, y) = norm_px(u, v);
            // u·(h3·d) − h1·d = 0 and v·(h3·d) − h2·d = 0.
            let r1 = [-d.x, -d.y, -d.z, 0.0, 0.0, 0.0, x * d.x, x * d.y, x * d.z];
            let r2 = [0.0, 0.0, 0.0, -d.x, -d.y, -d.z, y * d.x, y * d.y, y * d.z];
            for r in [r1, r2] {
                for i in 0..9 {
                    for j in i..9 {
                        ata[(i, j)] += r[i] * r[j];
                    }
                }
            }
            samples += 1;
        });
        if samples < MIN_SAMPLES {
            return None;
        }
        for i in 0..9 {
            for j in 0..i {
                ata[(i, j)] = ata[(j, i)];
            }
        }
        let eig = SymmetricEigen::new(ata);
        let k = eig.eigenvalues.imin();
        let x = eig.eigenvectors.column(k);
        let hn = Matrix3::new(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]);
        // Undo the pixel normalisation: pixel = N⁻¹ · normalised.
        let n_inv = Matrix3::new(
            1.0 / su,
            0.0,
            1.0 / su,
            0.0,
            1.0 / sv,
            1.0 / sv,
            0.0,
            0.0,
            1.0,
        );
        let mut h = n_inv * hn;
        // The sign that puts the sampled rays in front (w > 0).
        let mut front = 0i64;
        each_sample(&mut |_, _, d| {
            front += if (h.row(2) * d)[0] > 0.0 { 1 } else { -1 };
        });
        if front < 0 {
            h = -h;
        }
        let mut proj = Self {
            h,
            centre,
            width,
            height,
            rms_px: 0.0,
        };
        let (mut sum_sq, mut n) = (0.0, 0usize);
        let mut behind = false;
        each_sample(&mut |u, v, d| match proj.project_ray(&d) {
            Some((pu, pv)) => {
                sum_sq += (pu - u).powi(2) + (pv - v).powi(2);
                n += 1;
            }
            None => behind = true,
        });
        proj.rms_px = (sum_sq / n.max(1) as f64).sqrt();
        (!behind && proj.rms_px.is_finite() && proj.rms_px <= MAX_RMS_PX).then_some(proj)
    }

    /// RMS error of the fit over its samples (pixels).
    pub fn rms_px(&self) -> f64 {
        self.rms_px
    }

    /// Whether this map was fitted for a frame of this layout seen from (nearly) `centre`.
    pub fn fits_layout(&self, width: usize, height: usize, centre: &Point3<f32>) -> bool {
        self.width == width
            && self.height == height
            && (centre.cast::<f64>() - self.centre).norm() < 1e-3
    }

    fn project_ray(&self, d: &Vector3<f64>) -> Option<(f64, f64)> {
        let q = self.h * d;
        (q.z > 1e-9).then(|| (q.x / q.z, q.y / q.z))
    }

    /// The pixel `p` (input frame) falls on, unclipped; `None` behind the camera.
    pub fn project(&self, p: &Point3<f32>) -> Option<(f64, f64)> {
        self.project_ray(&(p.cast::<f64>() - self.centre))
    }

    /// Whether the frame still agrees with the map: 16 pixels spread over `window`, each
    /// valid one within a few pixels of where the map puts its point.
    pub fn agrees(&self, points: &[PointXYZRGB], window: &PixelWindow) -> bool {
        if points.len() != self.width * self.height {
            return false;
        }
        let mut seen = 0;
        for a in 0..4 {
            for b in 0..4 {
                let u = window.u0 + (2 * a + 1) * window.width() / 8;
                let v = window.v0 + (2 * b + 1) * window.height() / 8;
                let p = &points[v * self.width + u];
                if !p.is_finite() {
                    continue;
                }
                match self.project(&Point3::new(p.x, p.y, p.z)) {
                    Some((pu, pv))
                        if (pu - u as f64).abs() <= CHECK_TOLERANCE_PX
                            && (pv - v as f64).abs() <= CHECK_TOLERANCE_PX =>
                    {
                        seen += 1
                    }
                    _ => return false,
                }
            }
        }
        seen > 0
    }

    /// The pixels that can see `bounds`, a box given by its corners' map `to_input` into the
    /// input frame. `None` when the box is not wholly in front of the camera (the window
    /// would be unbounded); an empty window when it is outside the image.
    pub fn window(
        &self,
        bounds: &Aabb,
        to_input: impl Fn(Point3<f32>) -> Point3<f32>,
    ) -> Option<PixelWindow> {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for k in 0..8 {
            let c = Point3::new(
                if k & 1 == 0 {
                    bounds.min[0]
                } else {
                    bounds.max[0]
                },
                if k & 2 == 0 {
                    bounds.min[1]
                } else {
                    bounds.max[1]
                },
                if k & 4 == 0 {
                    bounds.min[2]
                } else {
                    bounds.max[2]
                },
            );
            let (u, v) = self.project(&to_input(c))?;
            lo = [lo[0].min(u), lo[1].min(v)];
            hi = [hi[0].max(u), hi[1].max(v)];
        }
        // The fit's error three times over, and two pixels for rounding.
        let m = 2.0 + 3.0 * self.rms_px;
        let clip = |x: f64, n: usize| x.clamp(0.0, n as f64) as usize;
        let u0 = clip((lo[0] - m).floor(), self.width);
        let u1 = clip((hi[0] + m).ceil() + 1.0, self.width);
        let v0 = clip((lo[1] - m).floor(), self.height);
        let v1 = clip((hi[1] + m).ceil() + 1.0, self.height);
        Some(PixelWindow {
            u0,
            v0,
            u1: u1.max(u0),
            v1: v1.max(v0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    const W: usize = 640;
    const H: usize = 480;
    const F: f32 = 525.0;

    /// A pinhole frame: a plane 1 m below the camera's view, seen from `pose` (camera →
    /// frame), with a box standing on it.
    fn frame(pose: &Isometry3<f32>) -> Vec<PointXYZRGB> {
        let mut points = Vec::with_capacity(W * H);
        for v in 0..H {
            for u in 0..W {
                let ray = Vector3::new((u as f32 - 319.5) / F, (v as f32 - 239.5) / F, 1.0);
                // Depth varies across the image like a tilted table, 0.8–2.0 m.
                let z = 0.8 + 1.2 * (1.0 - v as f32 / H as f32);
                let p = pose * Point3::from(ray * z);
                points.push(PointXYZRGB::new(p.x, p.y, p.z, 0));
            }
        }
        points
    }

    fn pose() -> Isometry3<f32> {
        Isometry3::from_parts(
            Translation3::new(0.2, -0.1, 1.3),
            UnitQuaternion::from_euler_angles(-2.2, 0.1, 0.4),
        )
    }

    #[test]
    fn a_pinhole_frame_is_fitted_exactly_from_any_pose() {
        for pose in [Isometry3::identity(), pose()] {
            let points = frame(&pose);
            let c = pose * Point3::origin();
            let proj = RayProjection::fit(&points, W, H, c).expect("a pinhole frame fits");
            assert!(proj.rms_px() < 0.01, "rms {}", proj.rms_px());
            for (u, v) in [(0, 0), (639, 0), (320, 240), (17, 401), (600, 479)] {
                let p = &points[v * W + u];
                let (pu, pv) = proj.project(&Point3::new(p.x, p.y, p.z)).unwrap();
                assert!((pu - u as f64).abs() < 0.05 && (pv - v as f64).abs() < 0.05);
            }
            assert!(proj.agrees(&points, &PixelWindow::full(W, H)));
        }
    }

    #[test]
    fn the_window_holds_every_pixel_whose_point_lies_in_the_box() {
        let pose = pose();
        let points = frame(&pose);
        let proj = RayProjection::fit(&points, W, H, pose * Point3::origin()).unwrap();
        let to_frame = pose;
        // A box around a point seen at pixel (400, 200), in the camera frame, mapped out.
        let p = points[200 * W + 400];
        let centre = pose.inverse() * Point3::new(p.x, p.y, p.z);
        let b = Aabb {
            min: [centre.x - 0.1, centre.y - 0.08, centre.z - 0.2],
            max: [centre.x + 0.1, centre.y + 0.08, centre.z + 0.2],
        };
        let win = proj.window(&b, |c| to_frame * c).unwrap();
        assert!(win.area() < W * H / 4, "{win:?}");
        let mut inside = 0;
        for (i, q) in points.iter().enumerate() {
            let local = pose.inverse() * Point3::new(q.x, q.y, q.z);
            if b.contains(&[local.x, local.y, local.z]) {
                inside += 1;
                assert!(win.contains(i % W, i / W), "pixel {i} outside {win:?}");
            }
        }
        assert!(inside > 1000);
        // Nothing of the box on the window's border: the check the pipeline makes.
        for i in win.inner_border(W, H) {
            let q = &points[i];
            let local = pose.inverse() * Point3::new(q.x, q.y, q.z);
            assert!(!b.contains(&[local.x, local.y, local.z]));
        }
    }

    #[test]
    fn clouds_that_are_not_pinhole_images_are_refused() {
        let mut points = frame(&Isometry3::identity());
        // Rows shuffled: an organized-looking cloud whose pixels are not where its rays are.
        for v in 0..H / 2 {
            for u in 0..W {
                points.swap(v * W + u, (H - 1 - v) * W + u);
            }
        }
        let half = H / 2;
        points[..half * W].reverse();
        assert!(RayProjection::fit(&points, W, H, Point3::origin()).is_none());
        // Unorganized, and all invalid.
        let row = frame(&Isometry3::identity());
        assert!(RayProjection::fit(&row, W * H, 1, Point3::origin()).is_none());
        let nan = vec![PointXYZRGB::new(f32::NAN, 0.0, 0.0, 0); W * H];
        assert!(RayProjection::fit(&nan, W, H, Point3::origin()).is_none());
    }

    #[test]
    fn a_camera_that_turned_no_longer_agrees() {
        let points = frame(&Isometry3::identity());
        let proj = RayProjection::fit(&points, W, H, Point3::origin()).unwrap();
        let turned = frame(&Isometry3::rotation(Vector3::y() * 0.05));
        assert!(!proj.agrees(&turned, &PixelWindow::full(W, H)));
    }

    #[test]
    fn a_box_behind_the_camera_has_no_window() {
        let points = frame(&Isometry3::identity());
        let proj = RayProjection::fit(&points, W, H, Point3::origin()).unwrap();
        let b = Aabb {
            min: [-0.1, -0.1, -0.5],
            max: [0.1, 0.1, 0.5],
        };
        assert!(proj.window(&b, |c| c).is_none());
    }
}
