//! The z-buffered canvas and the rasterisers: splats, triangles (flat Lambert + ambient,
//! both sides lit), lines. One thread, fixed order: the same scene gives the same pixels.

use nalgebra::Vector3;

use crate::camera::{Camera, NEAR_M};
use crate::colour::{Rgb, shade};
use crate::scene::{Scene, Segment, Triangle};

/// Light not from a direction (so faces turned away are not black).
const AMBIENT: f32 = 0.35;
const DIFFUSE: f32 = 0.65;
/// Lines are drawn this much (m) nearer than they are, so edges on a face show.
const LINE_BIAS_M: f32 = 0.003;

/// RGB pixels and a depth per pixel (m along the view direction; infinity: nothing yet).
#[derive(Debug, Clone)]
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Rgb>,
    depth: Vec<f32>,
}

/// How many primitives reached the canvas (in front of the camera, at least partly inside).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Drawn {
    pub points: usize,
    pub triangles: usize,
    pub segments: usize,
}

impl Canvas {
    pub fn new(width: u32, height: u32, background: Rgb) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            pixels: vec![background; n],
            depth: vec![f32::INFINITY; n],
        }
    }

    /// Colours pixel `x`, `y` if `depth` is nearer than what is there.
    #[inline]
    fn plot(&mut self, x: i64, y: i64, depth: f32, colour: Rgb) -> bool {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return false;
        }
        let i = y as usize * self.width as usize + x as usize;
        if depth < self.depth[i] {
            self.depth[i] = depth;
            self.pixels[i] = colour;
            true
        } else {
            false
        }
    }

    /// Colours a pixel regardless of depth (overlays: text, legend, axes on top).
    #[inline]
    pub fn paint(&mut self, x: i64, y: i64, colour: Rgb) {
        if x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height) {
            let i = y as usize * self.width as usize + x as usize;
            self.pixels[i] = colour;
        }
    }

    /// A filled pixel rectangle, over everything.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, colour: Rgb) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.paint(xx, yy, colour);
            }
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> Option<Rgb> {
        (x < self.width && y < self.height)
            .then(|| self.pixels[y as usize * self.width as usize + x as usize])
    }

    /// Draws `scene` through `camera`: triangles, then points, then lines, then the lines
    /// that go on top.
    pub fn draw(&mut self, scene: &Scene, camera: &Camera) -> Drawn {
        let mut drawn = Drawn::default();
        // Headlight from above left of the eye, towards the scene.
        let light = camera.to_world_dir(&Vector3::new(-0.4, -0.6, -1.0).normalize());
        for t in &scene.triangles {
            drawn.triangles += usize::from(self.triangle(t, camera, &light));
        }
        for s in &scene.splats {
            let Some([u, v, z]) = camera.project(&s.at) else {
                continue;
            };
            let size = i64::from(s.size);
            let x0 = (u - 0.5 * size as f32).round() as i64;
            let y0 = (v - 0.5 * size as f32).round() as i64;
            let mut any = false;
            for y in y0..y0 + size {
                for x in x0..x0 + size {
                    any |= self.plot(x, y, z + s.push_back_m, s.colour);
                }
            }
            drawn.points += usize::from(any || self.covers(x0, y0, size));
        }
        for pass_on_top in [false, true] {
            for s in scene.segments.iter().filter(|s| s.on_top == pass_on_top) {
                drawn.segments += usize::from(self.segment(s, camera));
            }
        }
        drawn
    }

    /// Whether a square of `size` at `x0`, `y0` overlaps the canvas (a splat hidden behind
    /// nearer ones still counts as drawn).
    fn covers(&self, x0: i64, y0: i64, size: i64) -> bool {
        x0 + size > 0 && y0 + size > 0 && x0 < i64::from(self.width) && y0 < i64::from(self.height)
    }

    /// Fills one triangle; false when it is behind the eye (any corner), degenerate or off
    /// the canvas. Not clipped at the near plane: framing keeps the eye outside what is drawn.
    fn triangle(&mut self, t: &Triangle, camera: &Camera, light: &Vector3<f32>) -> bool {
        let mut p = [[0.0f32; 3]; 3];
        for (k, c) in t.corners.iter().enumerate() {
            match camera.project(c) {
                Some(q) => p[k] = q,
                None => return false,
            }
        }
        let [a, b, c] = t.corners;
        let n = (b - a).cross(&(c - a));
        let norm = n.norm();
        if norm == 0.0 || !norm.is_finite() {
            return false;
        }
        let intensity = AMBIENT + DIFFUSE * (n / norm).dot(light).abs();
        let colour = shade(t.colour, intensity);
        let edge = |a: [f32; 3], b: [f32; 3], x: f32, y: f32| {
            (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
        };
        let area = edge(p[0], p[1], p[2][0], p[2][1]);
        if area.abs() < 1e-12 {
            return false;
        }
        let perspective = camera.is_perspective();
        // Depth is affine in screen space as 1/z under perspective, as z otherwise.
        let key = |z: f32| if perspective { 1.0 / z } else { z };
        let k = [key(p[0][2]), key(p[1][2]), key(p[2][2])];
        let (w, h) = (self.width as f32, self.height as f32);
        let xmin = p
            .iter()
            .map(|q| q[0])
            .fold(f32::INFINITY, f32::min)
            .floor()
            .max(0.0);
        let xmax = p
            .iter()
            .map(|q| q[0])
            .fold(f32::NEG_INFINITY, f32::max)
            .ceil()
            .min(w - 1.0);
        let ymin = p
            .iter()
            .map(|q| q[1])
            .fold(f32::INFINITY, f32::min)
            .floor()
            .max(0.0);
        let ymax = p
            .iter()
            .map(|q| q[1])
            .fold(f32::NEG_INFINITY, f32::max)
            .ceil()
            .min(h - 1.0);
        if xmin > xmax || ymin > ymax {
            return false;
        }
        for y in ymin as i64..=ymax as i64 {
            let py = y as f32 + 0.5;
            for x in xmin as i64..=xmax as i64 {
                let px = x as f32 + 0.5;
                let b0 = edge(p[1], p[2], px, py) / area;
                let b1 = edge(p[2], p[0], px, py) / area;
                let b2 = 1.0 - b0 - b1;
                if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                    continue;
                }
                let kk = b0 * k[0] + b1 * k[1] + b2 * k[2];
                let z = if perspective { 1.0 / kk } else { kk };
                self.plot(x, y, z, colour);
            }
        }
        true
    }

    /// One line, clipped at the near plane; false when nothing of it is in front.
    fn segment(&mut self, s: &Segment, camera: &Camera) -> bool {
        let (mut a, mut b) = (camera.to_camera(&s.from), camera.to_camera(&s.to));
        if camera.is_perspective() {
            if a.z < NEAR_M && b.z < NEAR_M {
                return false;
            }
            let clip =
                |p: Vector3<f32>, q: Vector3<f32>| p + (q - p) * ((NEAR_M - p.z) / (q.z - p.z));
            if a.z < NEAR_M {
                a = clip(a, b);
            } else if b.z < NEAR_M {
                b = clip(b, a);
            }
        }
        let (Some(pa), Some(pb)) = (camera.project_camera(&a), camera.project_camera(&b)) else {
            return false;
        };
        let perspective = camera.is_perspective();
        let key = |z: f32| if perspective { 1.0 / z } else { z };
        let (ka, kb) = (key(pa[2]), key(pb[2]));
        let steps = (pb[0] - pa[0])
            .abs()
            .max((pb[1] - pa[1]).abs())
            .ceil()
            .max(1.0);
        if !steps.is_finite() || steps > 1e5 {
            return false;
        }
        let w = i64::from(s.width);
        let half = (w - 1) / 2;
        for i in 0..=steps as i64 {
            let t = i as f32 / steps;
            let x = (pa[0] + t * (pb[0] - pa[0])).floor() as i64;
            let y = (pa[1] + t * (pb[1] - pa[1])).floor() as i64;
            let kk = ka + t * (kb - ka);
            let z = if perspective { 1.0 / kk } else { kk };
            for dy in 0..w {
                for dx in 0..w {
                    let (xx, yy) = (x + dx - half, y + dy - half);
                    if s.on_top {
                        self.paint(xx, yy, s.colour);
                    } else {
                        self.plot(xx, yy, z - LINE_BIAS_M, s.colour);
                    }
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Rect, View};
    use nalgebra::{Isometry3, Point3};

    /// A top-down camera on which world x, y map to known pixels: the framing points are
    /// the corners of [0, 10] × [0, 10] (m) and the rect is 10 × 10 px, so 1 px per metre,
    /// image x = 10 − world y, image y = 10 − world x.
    fn unit_camera() -> Camera {
        let frame = [Point3::new(0.0, 0.0, 0.0), Point3::new(10.0, 10.0, 0.0)];
        Camera::fit(
            &View::Top,
            frame.iter(),
            Rect {
                x0: 0.0,
                y0: 0.0,
                x1: 10.0,
                y1: 10.0,
            },
        )
    }

    fn lit(c: &Canvas) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for y in 0..c.height {
            for x in 0..c.width {
                if c.pixel(x, y) != Some([0, 0, 0]) {
                    v.push((x, y));
                }
            }
        }
        v
    }

    #[test]
    fn a_triangle_fills_the_pixels_whose_centres_it_covers() {
        let cam = unit_camera();
        let mut scene = Scene::new();
        // In pixels: corners (10, 10), (0, 10), (10, 0): the lower-right half of the image.
        scene.add_triangle(
            [
                Point3::new(0.0, 0.0, 0.0),
                Point3::new(0.0, 10.0, 0.0),
                Point3::new(10.0, 0.0, 0.0),
            ],
            [255, 255, 255],
        );
        let mut c = Canvas::new(10, 10, [0, 0, 0]);
        let d = c.draw(&scene, &cam);
        assert_eq!(d.triangles, 1);
        let px = lit(&c);
        // Pixel (x, y) has its centre inside when x + y + 1 ≥ 10 (on the diagonal included).
        let expected: Vec<(u32, u32)> = (0..10)
            .flat_map(|y| (0..10).map(move |x| (x, y)))
            .filter(|(x, y)| x + y + 1 >= 10)
            .collect();
        assert_eq!(px, expected);
        // Seen straight on: full light (ambient + diffuse · |n·l|).
        let expect = shade(
            [255, 255, 255],
            AMBIENT + DIFFUSE * Vector3::new(-0.4f32, -0.6, -1.0).normalize().z.abs(),
        );
        assert_eq!(c.pixel(9, 9), Some(expect));
    }

    #[test]
    fn the_z_buffer_keeps_the_nearer_point_in_either_order() {
        let cam = unit_camera();
        for near_first in [true, false] {
            let mut scene = Scene::new();
            let near = (Point3::new(5.0, 5.0, 1.0), [0, 255, 0]);
            let far = (Point3::new(5.0, 5.0, -1.0), [255, 0, 0]);
            let order = if near_first { [near, far] } else { [far, near] };
            scene.add_points(order, 1);
            let mut c = Canvas::new(10, 10, [0, 0, 0]);
            assert_eq!(c.draw(&scene, &cam).points, 2);
            assert_eq!(lit(&c).len(), 1);
            let (x, y) = lit(&c)[0];
            assert_eq!(c.pixel(x, y), Some([0, 255, 0]), "near first: {near_first}");
        }
    }

    #[test]
    fn points_pushed_back_stay_behind_the_points_they_share() {
        let cam = unit_camera();
        let mut scene = Scene::new();
        let p = Point3::new(5.0, 5.0, 0.0);
        scene.add_points_behind([(p + Vector3::new(0.0, 0.0, 0.005), [1, 1, 1])], 1, 0.01);
        scene.add_points([(p, [9, 9, 9])], 1);
        let mut c = Canvas::new(10, 10, [0, 0, 0]);
        c.draw(&scene, &cam);
        assert_eq!(c.pixel(lit(&c)[0].0, lit(&c)[0].1), Some([9, 9, 9]));
    }

    #[test]
    fn splats_have_their_size_and_lines_show_over_the_face_they_lie_on() {
        let cam = unit_camera();
        let mut scene = Scene::new();
        scene.add_point(Point3::new(5.0, 5.0, 0.0), [9, 9, 9], 3);
        let mut c = Canvas::new(10, 10, [0, 0, 0]);
        c.draw(&scene, &cam);
        assert_eq!(lit(&c).len(), 9);

        let mut scene = Scene::new();
        scene.add_box(
            &Isometry3::translation(5.0, 5.0, -0.5),
            &Vector3::new(4.0, 4.0, 0.5),
            [200, 200, 200],
            Some([1, 2, 3]),
        );
        let mut c = Canvas::new(10, 10, [0, 0, 0]);
        c.draw(&scene, &cam);
        // The top face's outline: 1..=9 on both axes.
        assert_eq!(c.pixel(1, 5), Some([1, 2, 3]));
        assert_eq!(c.pixel(5, 9), Some([1, 2, 3]));
        assert_ne!(c.pixel(5, 5), Some([1, 2, 3]));
    }
}
