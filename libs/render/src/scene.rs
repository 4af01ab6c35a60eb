//! What a picture shows, in world coordinates: point splats, triangles, line segments.
//! Boxes, meshes and axes are added as triangles and segments.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::colour::Rgb;

/// A square of `size` pixels (1–3 are useful) at a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Splat {
    pub at: Point3<f32>,
    pub colour: Rgb,
    pub size: u8,
    /// Drawn this much (m) farther than it is: a context layer that never covers the
    /// highlighted points it surrounds.
    pub push_back_m: f32,
}

/// A flat-coloured face, shaded by its normal (both sides lit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    pub corners: [Point3<f32>; 3],
    pub colour: Rgb,
}

/// A line `width` pixels wide; `on_top` ones ignore depth (axes that must stay visible).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub from: Point3<f32>,
    pub to: Point3<f32>,
    pub colour: Rgb,
    pub width: u8,
    pub on_top: bool,
}

/// Axis colours of [`Scene::add_axes`]: x red, y green, z blue.
pub const AXIS_COLOURS: [Rgb; 3] = [[230, 30, 30], [20, 180, 20], [30, 60, 230]];

/// Everything to draw.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    pub splats: Vec<Splat>,
    pub triangles: Vec<Triangle>,
    pub segments: Vec<Segment>,
}

impl Scene {
    pub fn new() -> Self {
        Self::default()
    }

    /// One point; non-finite points are skipped (an organized cloud's empty pixels).
    pub fn add_point(&mut self, at: Point3<f32>, colour: Rgb, size: u8) {
        if at.iter().all(|v| v.is_finite()) {
            self.splats.push(Splat {
                at,
                colour,
                size: size.max(1),
                push_back_m: 0.0,
            });
        }
    }

    /// Points with their colours, all `size` pixels; returns how many were finite.
    pub fn add_points(
        &mut self,
        points: impl IntoIterator<Item = (Point3<f32>, Rgb)>,
        size: u8,
    ) -> usize {
        let before = self.splats.len();
        for (p, c) in points {
            self.add_point(p, c, size);
        }
        self.splats.len() - before
    }

    /// Points as [`add_points`](Self::add_points), drawn `push_back_m` farther than they are
    /// (a dimmed scene behind a highlighted object that shares its points).
    pub fn add_points_behind(
        &mut self,
        points: impl IntoIterator<Item = (Point3<f32>, Rgb)>,
        size: u8,
        push_back_m: f32,
    ) -> usize {
        let before = self.splats.len();
        let n = self.add_points(points, size);
        for s in &mut self.splats[before..] {
            s.push_back_m = push_back_m;
        }
        n
    }

    pub fn add_triangle(&mut self, corners: [Point3<f32>; 3], colour: Rgb) {
        if corners.iter().all(|p| p.iter().all(|v| v.is_finite())) {
            self.triangles.push(Triangle { corners, colour });
        }
    }

    /// A triangle mesh in one colour; with `edges`, every triangle's outline too (for small
    /// meshes: on a dense one the edges cover the faces). Triangles that index past
    /// `vertices` are skipped; returns how many were added.
    pub fn add_mesh(
        &mut self,
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
        colour: Rgb,
        edges: Option<Rgb>,
    ) -> usize {
        let before = self.triangles.len();
        for t in triangles {
            let Some(c) = t
                .iter()
                .map(|&i| vertices.get(i as usize).map(|v| Point3::from(*v)))
                .collect::<Option<Vec<_>>>()
            else {
                continue;
            };
            self.add_triangle([c[0], c[1], c[2]], colour);
            if let Some(e) = edges {
                for k in 0..3 {
                    self.add_line(c[k], c[(k + 1) % 3], e, 1);
                }
            }
        }
        self.triangles.len() - before
    }

    /// A cuboid of `half_extents` centred at `pose` (its axes the box's), as 12 triangles;
    /// with `edges`, its 12 edges outlined.
    pub fn add_box(
        &mut self,
        pose: &Isometry3<f32>,
        half_extents: &Vector3<f32>,
        colour: Rgb,
        edges: Option<Rgb>,
    ) {
        let v: Vec<Point3<f32>> = (0..8).map(|c| box_corner(pose, half_extents, c)).collect();
        const FACES: [[usize; 4]; 6] = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        for q in FACES {
            self.add_triangle([v[q[0]], v[q[1]], v[q[2]]], colour);
            self.add_triangle([v[q[0]], v[q[2]], v[q[3]]], colour);
        }
        if let Some(e) = edges {
            self.box_edges(&v, e);
        }
    }

    /// Only the 12 edges of a cuboid (a frame around something, over its points).
    pub fn add_wire_box(
        &mut self,
        pose: &Isometry3<f32>,
        half_extents: &Vector3<f32>,
        colour: Rgb,
    ) {
        let v: Vec<Point3<f32>> = (0..8).map(|c| box_corner(pose, half_extents, c)).collect();
        self.box_edges(&v, colour);
    }

    fn box_edges(&mut self, v: &[Point3<f32>], colour: Rgb) {
        for (a, b) in [
            (0, 1),
            (2, 3),
            (4, 5),
            (6, 7),
            (0, 2),
            (1, 3),
            (4, 6),
            (5, 7),
            (0, 4),
            (1, 5),
            (2, 6),
            (3, 7),
        ] {
            self.add_line(v[a], v[b], colour, 1);
        }
    }

    /// A depth-tested line.
    pub fn add_line(&mut self, from: Point3<f32>, to: Point3<f32>, colour: Rgb, width: u8) {
        self.push_segment(from, to, colour, width, false);
    }

    /// A frame's x, y, z axes, `length_m` long, drawn over everything.
    pub fn add_axes(&mut self, pose: &Isometry3<f32>, length_m: f32, width: u8) {
        let o = pose * Point3::origin();
        for (k, colour) in AXIS_COLOURS.iter().enumerate() {
            let mut d = Vector3::zeros();
            d[k] = length_m;
            self.push_segment(o, pose * Point3::from(d), *colour, width, true);
        }
    }

    /// A cross of three on-top lines, `size_m` across, along the world axes: marks a point
    /// that would otherwise sit inside other points.
    pub fn add_marker(&mut self, at: Point3<f32>, size_m: f32, colour: Rgb) {
        for k in 0..3 {
            let mut d = Vector3::zeros();
            d[k] = 0.5 * size_m;
            self.push_segment(at - d, at + d, colour, 2, true);
        }
    }

    fn push_segment(
        &mut self,
        from: Point3<f32>,
        to: Point3<f32>,
        colour: Rgb,
        width: u8,
        on_top: bool,
    ) {
        let finite = |p: &Point3<f32>| p.iter().all(|v| v.is_finite());
        if finite(&from) && finite(&to) {
            self.segments.push(Segment {
                from,
                to,
                colour,
                width: width.max(1),
                on_top,
            });
        }
    }

    /// Every position drawn (splat centres, corners, segment ends): what framing fits.
    pub fn positions(&self) -> impl Iterator<Item = &Point3<f32>> + Clone {
        self.splats
            .iter()
            .map(|s| &s.at)
            .chain(self.triangles.iter().flat_map(|t| t.corners.iter()))
            .chain(self.segments.iter().flat_map(|s| [&s.from, &s.to]))
    }

    pub fn is_empty(&self) -> bool {
        self.splats.is_empty() && self.triangles.is_empty() && self.segments.is_empty()
    }
}

/// Corner `c` (bit k set: + along axis k) of a cuboid.
fn box_corner(pose: &Isometry3<f32>, h: &Vector3<f32>, c: usize) -> Point3<f32> {
    let s = |bit: usize| if c >> bit & 1 == 1 { 1.0 } else { -1.0 };
    pose * Point3::new(s(0) * h.x, s(1) * h.y, s(2) * h.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_meshes_and_axes_become_primitives() {
        let mut s = Scene::new();
        s.add_box(
            &Isometry3::identity(),
            &Vector3::new(1.0, 2.0, 3.0),
            [1, 2, 3],
            Some([0, 0, 0]),
        );
        assert_eq!((s.triangles.len(), s.segments.len()), (12, 12));
        let max = s.positions().fold(f32::MIN, |m, p| m.max(p.z));
        assert_eq!(max, 3.0);
        let n = s.add_mesh(
            &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            &[[0, 1, 2], [0, 1, 7]],
            [9, 9, 9],
            None,
        );
        assert_eq!(n, 1, "the triangle indexing past the vertices is skipped");
        s.add_axes(&Isometry3::identity(), 0.1, 2);
        assert!(s.segments.iter().rev().take(3).all(|l| l.on_top));
        s.add_point(Point3::new(f32::NAN, 0.0, 0.0), [0; 3], 2);
        assert!(s.splats.is_empty());
    }
}
