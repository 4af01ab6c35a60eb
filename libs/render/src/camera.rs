//! The camera: a look-at basis, perspective or orthographic projection, and framing that
//! fits everything drawn into a rectangle of the image.
//!
//! Camera coordinates are the optical convention of the Kinect's own frame: x right, y down,
//! z forward (depth). Image coordinates are pixels, x right, y down, origin at the top left.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

/// How the picture looks at the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// From a sensor pose (its optical frame: z forward, x right, y down), in perspective:
    /// what the Kinect saw, cropped to what is drawn.
    Sensor(Isometry3<f32>),
    /// Three-quarter view from above (orthographic): the eye at azimuth 205°, elevation 35°
    /// around the scene, i.e. in front of and left of a robot looking along +x, z up.
    Iso,
    /// Straight down (orthographic), +x up in the image.
    Top,
    /// Orthographic from a direction around the scene: azimuth of the eye from +x towards +y
    /// and elevation above the xy plane (degrees), z up.
    Orbit {
        azimuth_deg: f32,
        elevation_deg: f32,
    },
}

/// Azimuth and elevation of [`View::Iso`] (degrees).
const ISO: (f32, f32) = (205.0, 35.0);

/// Perspective points nearer than this (m) to the eye are not drawn.
pub const NEAR_M: f32 = 0.01;

/// A pixel rectangle: `x0 ≤ x < x1`, `y0 ≤ y < y1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub x0: f32,
    pub y0: f32,
    pub x1: f32,
    pub y1: f32,
}

/// A framed camera: projects world points to pixels and depth.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Rows: the camera's x (right), y (down), z (forward) in world coordinates.
    rotation: Matrix3<f32>,
    eye: Point3<f32>,
    perspective: bool,
    scale: f32,
    offset: [f32; 2],
}

impl Camera {
    /// The camera of `view`, framed so every point of `points` that it can see lands inside
    /// `rect` (centred, aspect kept). Without points it looks at the origin, 1 m across.
    pub fn fit<'a>(
        view: &View,
        points: impl Iterator<Item = &'a Point3<f32>> + Clone,
        rect: Rect,
    ) -> Self {
        let (lo, hi) = bounds(points.clone())
            .unwrap_or((Point3::new(-0.5, -0.5, -0.5), Point3::new(0.5, 0.5, 0.5)));
        let centre = nalgebra::center(&lo, &hi);
        let radius = (0.5 * (hi - lo).norm()).max(1e-3);
        let (rotation, eye, perspective) = match *view {
            View::Sensor(pose) => {
                let r = pose.rotation.to_rotation_matrix();
                (
                    r.matrix().transpose(),
                    Point3::from(pose.translation.vector),
                    true,
                )
            }
            View::Iso => orbit(ISO.0, ISO.1, &centre, radius),
            View::Top => {
                let forward = -Vector3::z();
                let down = -Vector3::x();
                let right = down.cross(&forward);
                (
                    Matrix3::from_rows(&[right.transpose(), down.transpose(), forward.transpose()]),
                    centre + Vector3::z() * 3.0 * radius,
                    false,
                )
            }
            View::Orbit {
                azimuth_deg,
                elevation_deg,
            } => orbit(azimuth_deg, elevation_deg, &centre, radius),
        };
        let mut cam = Self {
            rotation,
            eye,
            perspective,
            scale: 1.0,
            offset: [0.0; 2],
        };
        // The extent of what is seen on the unit image plane (perspective) or in metres.
        let mut ext = [
            f32::INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NEG_INFINITY,
        ];
        for p in points {
            if let Some((a, b, _)) = cam.plane(p) {
                ext = [ext[0].min(a), ext[1].min(b), ext[2].max(a), ext[3].max(b)];
            }
        }
        // Nothing in view (the extent stayed inverted).
        if ext[0] > ext[2] {
            ext = [-0.5, -0.5, 0.5, 0.5];
        }
        let (w, h) = ((rect.x1 - rect.x0).max(1.0), (rect.y1 - rect.y0).max(1.0));
        let (ew, eh) = ((ext[2] - ext[0]).max(1e-6), (ext[3] - ext[1]).max(1e-6));
        cam.scale = (w / ew).min(h / eh);
        let mid = [0.5 * (ext[0] + ext[2]), 0.5 * (ext[1] + ext[3])];
        cam.offset = [
            0.5 * (rect.x0 + rect.x1) - cam.scale * mid[0],
            0.5 * (rect.y0 + rect.y1) - cam.scale * mid[1],
        ];
        cam
    }

    /// Whether depths come from a perspective projection (interpolate 1/z across a face).
    pub fn is_perspective(&self) -> bool {
        self.perspective
    }

    /// Camera coordinates of a world point (x right, y down, z forward, m).
    pub fn to_camera(&self, p: &Point3<f32>) -> Vector3<f32> {
        self.rotation * (p - self.eye)
    }

    /// World direction of a camera-frame direction.
    pub fn to_world_dir(&self, v: &Vector3<f32>) -> Vector3<f32> {
        self.rotation.transpose() * v
    }

    /// Image-plane coordinates before scaling, and depth; `None` behind the near plane.
    fn plane(&self, p: &Point3<f32>) -> Option<(f32, f32, f32)> {
        self.plane_of(&self.to_camera(p))
    }

    fn plane_of(&self, c: &Vector3<f32>) -> Option<(f32, f32, f32)> {
        if !(c.x.is_finite() && c.y.is_finite() && c.z.is_finite()) {
            return None;
        }
        if self.perspective {
            (c.z >= NEAR_M).then(|| (c.x / c.z, c.y / c.z, c.z))
        } else {
            Some((c.x, c.y, c.z))
        }
    }

    /// Pixel x, y and depth z (m along the view direction) of a camera-frame point.
    pub fn project_camera(&self, c: &Vector3<f32>) -> Option<[f32; 3]> {
        let (a, b, z) = self.plane_of(c)?;
        Some([
            self.offset[0] + self.scale * a,
            self.offset[1] + self.scale * b,
            z,
        ])
    }

    /// Pixel x, y and depth of a world point; `None` behind the near plane or not finite.
    pub fn project(&self, p: &Point3<f32>) -> Option<[f32; 3]> {
        self.project_camera(&self.to_camera(p))
    }
}

/// An orthographic camera at azimuth / elevation (degrees) around `centre`, z up.
fn orbit(
    azimuth_deg: f32,
    elevation_deg: f32,
    centre: &Point3<f32>,
    radius: f32,
) -> (Matrix3<f32>, Point3<f32>, bool) {
    let (az, el) = (
        azimuth_deg.to_radians(),
        elevation_deg.to_radians().clamp(-1.55, 1.55),
    );
    let to_eye = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    let forward = -to_eye;
    // Right-handed optical frame: right = forward × up, down = forward × right.
    let right = forward.cross(&Vector3::z()).normalize();
    let down = forward.cross(&right);
    (
        Matrix3::from_rows(&[right.transpose(), down.transpose(), forward.transpose()]),
        centre + to_eye * 3.0 * radius,
        false,
    )
}

/// Axis-aligned bounds of the finite points.
pub fn bounds<'a>(
    points: impl Iterator<Item = &'a Point3<f32>>,
) -> Option<(Point3<f32>, Point3<f32>)> {
    let mut lo = Point3::new(f32::INFINITY, f32::INFINITY, f32::INFINITY);
    let mut hi = -lo;
    let mut any = false;
    for p in points.filter(|p| p.iter().all(|v| v.is_finite())) {
        lo = lo.inf(p);
        hi = hi.sup(p);
        any = true;
    }
    any.then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn corners(lo: [f32; 3], hi: [f32; 3]) -> Vec<Point3<f32>> {
        (0..8)
            .map(|c| {
                Point3::new(
                    if c & 1 == 0 { lo[0] } else { hi[0] },
                    if c & 2 == 0 { lo[1] } else { hi[1] },
                    if c & 4 == 0 { lo[2] } else { hi[2] },
                )
            })
            .collect()
    }

    const RECT: Rect = Rect {
        x0: 10.0,
        y0: 30.0,
        x1: 630.0,
        y1: 470.0,
    };

    fn inside(p: [f32; 3]) -> bool {
        p[0] >= RECT.x0 - 1e-3
            && p[0] <= RECT.x1 + 1e-3
            && p[1] >= RECT.y0 - 1e-3
            && p[1] <= RECT.y1 + 1e-3
    }

    #[test]
    fn framing_puts_every_corner_of_a_box_inside_the_rect() {
        let pts = corners([0.6, -0.3, 0.5], [0.8, 0.1, 0.62]);
        // A Kinect 1.1 m up, looking down at the table along +x.
        let f = Vector3::new(1.0, 0.0, -0.8).normalize();
        let x = f.cross(&Vector3::z()).normalize();
        let y = f.cross(&x);
        let r = nalgebra::Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, f]));
        let sensor = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.1),
            UnitQuaternion::from_rotation_matrix(&r),
        );
        for view in [
            View::Iso,
            View::Top,
            View::Sensor(sensor),
            View::Orbit {
                azimuth_deg: 10.0,
                elevation_deg: -20.0,
            },
        ] {
            let cam = Camera::fit(&view, pts.iter(), RECT);
            let px: Vec<[f32; 3]> = pts
                .iter()
                .map(|p| cam.project(p).expect("in front"))
                .collect();
            assert!(px.iter().all(|p| inside(*p)), "{view:?}: {px:?}");
            // Tight: the box touches two opposite sides of the rect.
            let (xs, ys): (Vec<f32>, Vec<f32>) = px.iter().map(|p| (p[0], p[1])).unzip();
            let span_x = xs.iter().cloned().fold(f32::MIN, f32::max)
                - xs.iter().cloned().fold(f32::MAX, f32::min);
            let span_y = ys.iter().cloned().fold(f32::MIN, f32::max)
                - ys.iter().cloned().fold(f32::MAX, f32::min);
            assert!(
                (span_x - 620.0).abs() < 0.5 || (span_y - 440.0).abs() < 0.5,
                "{view:?}: {span_x} × {span_y}"
            );
        }
    }

    #[test]
    fn top_view_has_x_up_and_y_left() {
        let pts = corners([0.0, 0.0, 0.0], [1.0, 1.0, 0.1]);
        let cam = Camera::fit(&View::Top, pts.iter(), RECT);
        let o = cam.project(&Point3::new(0.5, 0.5, 0.0)).unwrap();
        let x = cam.project(&Point3::new(0.9, 0.5, 0.0)).unwrap();
        let y = cam.project(&Point3::new(0.5, 0.9, 0.0)).unwrap();
        assert!(x[1] < o[1] && (x[0] - o[0]).abs() < 1e-3, "{o:?} {x:?}");
        assert!(y[0] < o[0] && (y[1] - o[1]).abs() < 1e-3, "{o:?} {y:?}");
        // Higher is nearer.
        let up = cam.project(&Point3::new(0.5, 0.5, 0.1)).unwrap();
        assert!(up[2] < o[2]);
    }

    #[test]
    fn perspective_skips_points_behind_the_eye() {
        let cam = Camera::fit(
            &View::Sensor(Isometry3::identity()),
            [Point3::new(0.0, 0.0, 1.0)].iter(),
            RECT,
        );
        assert!(cam.project(&Point3::new(0.0, 0.0, -1.0)).is_none());
        assert!(cam.project(&Point3::new(f32::NAN, 0.0, 1.0)).is_none());
        let c = cam.project(&Point3::new(0.0, 0.0, 1.0)).unwrap();
        assert!((c[0] - 320.0).abs() < 1e-3 && (c[1] - 250.0).abs() < 1e-3 && c[2] == 1.0);
    }
}
