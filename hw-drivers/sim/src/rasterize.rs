//! Z-buffer rasterisation of triangle meshes into a pinhole camera's image.
//!
//! Chosen over ray casting through a BVH for speed: a 640×480 ray cast costs 307k BVH
//! traversals, while rasterising walks each triangle once and touches only the pixels it
//! covers (a 16k-triangle object covers a few pixels per triangle). Pixel `(u, v)` has its
//! centre at integer coordinates, matching the back-projection `X = (u − cx)·Z/fx` used for
//! organized clouds. Depth is interpolated as 1/z (perspective-correct); triangles crossing the
//! near plane are clipped against it.

use cloud_io::TriangleMesh;
use nalgebra::{Isometry3, Point3, Vector3};

/// Pinhole intrinsics of an image `width × height` (px).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
}

impl Intrinsics {
    /// Pixel coordinates of a camera-frame point (z forward), `None` behind the camera.
    pub fn project(&self, p: &Point3<f32>) -> Option<(f32, f32)> {
        (p.z > 0.0).then(|| (self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// Unit ray through pixel `(u, v)` in the camera frame.
    pub fn ray(&self, u: f32, v: f32) -> Vector3<f32> {
        Vector3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0).normalize()
    }

    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// Surfaces closer than this (m) are clipped: nothing physical sits on the lens.
pub const NEAR_PLANE_M: f32 = 0.05;

/// One mesh placed in the camera frame.
pub struct MeshInstance<'a> {
    pub mesh: &'a TriangleMesh,
    /// Mesh frame → camera frame.
    pub pose: Isometry3<f32>,
    /// Written into the label image where this mesh is the nearest surface.
    pub label: u16,
    pub color: u32,
}

/// What the camera sees per pixel, row-major. `depth` is the optical-axis distance z (m),
/// `f32::INFINITY` where no surface is seen.
#[derive(Debug, Clone)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub depth: Vec<f32>,
    pub label: Vec<u16>,
    pub color: Vec<u32>,
    /// Unit normal of the visible surface in the camera frame, facing the camera.
    pub normal: Vec<[f32; 3]>,
}

impl DepthImage {
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            depth: vec![f32::INFINITY; n],
            label: vec![0; n],
            color: vec![0; n],
            normal: vec![[0.0; 3]; n],
        }
    }

    /// Depth at pixel `(u, v)`, `None` outside the image.
    pub fn depth_at(&self, u: i64, v: i64) -> Option<f32> {
        (u >= 0 && v >= 0 && u < i64::from(self.width) && v < i64::from(self.height))
            .then(|| self.depth[v as usize * self.width as usize + u as usize])
    }
}

/// Renders `instances` into a new image.
pub fn rasterize(intr: &Intrinsics, instances: &[MeshInstance<'_>]) -> DepthImage {
    let mut img = DepthImage::new(intr.width, intr.height);
    let mut cam = Vec::new();
    for inst in instances {
        cam.clear();
        cam.extend(
            inst.mesh
                .vertices
                .iter()
                .map(|v| inst.pose * Point3::new(v[0], v[1], v[2])),
        );
        for t in &inst.mesh.triangles {
            let (Some(a), Some(b), Some(c)) = (
                cam.get(t[0] as usize),
                cam.get(t[1] as usize),
                cam.get(t[2] as usize),
            ) else {
                continue; // a validated mesh has no such index; never index out of bounds
            };
            let n = (b - a).cross(&(c - a));
            let len = n.norm();
            if len.is_nan() || len <= 0.0 {
                continue; // degenerate
            }
            let mut n = n / len;
            // The normal faces the camera: single-sided surfaces (the table plane) are seen
            // from both sides, and the incidence angle only needs the facing side.
            if n.dot(&a.coords) > 0.0 {
                n = -n;
            }
            for tri in clip_near([*a, *b, *c]).iter().flatten() {
                draw_triangle(intr, &mut img, tri, [n.x, n.y, n.z], inst.label, inst.color);
            }
        }
    }
    img
}

/// Clips a triangle against `z = NEAR_PLANE_M`; up to two triangles remain.
fn clip_near(tri: [Point3<f32>; 3]) -> [Option<[Point3<f32>; 3]>; 2] {
    let inside: Vec<bool> = tri.iter().map(|p| p.z >= NEAR_PLANE_M).collect();
    let count = inside.iter().filter(|i| **i).count();
    if count == 3 {
        return [Some(tri), None];
    }
    if count == 0 {
        return [None, None];
    }
    let cut = |p: &Point3<f32>, q: &Point3<f32>| {
        let t = (NEAR_PLANE_M - p.z) / (q.z - p.z);
        p + (q - p) * t
    };
    let mut poly = Vec::with_capacity(4);
    for i in 0..3 {
        let (p, q) = (&tri[i], &tri[(i + 1) % 3]);
        if inside[i] {
            poly.push(*p);
        }
        if inside[i] != inside[(i + 1) % 3] {
            poly.push(cut(p, q));
        }
    }
    match poly.len() {
        3 => [Some([poly[0], poly[1], poly[2]]), None],
        4 => [
            Some([poly[0], poly[1], poly[2]]),
            Some([poly[0], poly[2], poly[3]]),
        ],
        _ => [None, None],
    }
}

fn draw_triangle(
    intr: &Intrinsics,
    img: &mut DepthImage,
    tri: &[Point3<f32>; 3],
    normal: [f32; 3],
    label: u16,
    color: u32,
) {
    let mut s = [(0.0f32, 0.0f32); 3];
    let mut inv_z = [0.0f32; 3];
    for i in 0..3 {
        let Some(uv) = intr.project(&tri[i]) else {
            return;
        };
        s[i] = uv;
        inv_z[i] = 1.0 / tri[i].z;
    }
    let area = edge(s[0], s[1], s[2]);
    if area.is_nan() || area.abs() <= 1e-12 {
        return; // seen edge-on
    }
    let (w, h) = (intr.width as f32, intr.height as f32);
    let min_u = s
        .iter()
        .map(|p| p.0)
        .fold(f32::INFINITY, f32::min)
        .ceil()
        .max(0.0);
    let max_u = s
        .iter()
        .map(|p| p.0)
        .fold(f32::NEG_INFINITY, f32::max)
        .floor()
        .min(w - 1.0);
    let min_v = s
        .iter()
        .map(|p| p.1)
        .fold(f32::INFINITY, f32::min)
        .ceil()
        .max(0.0);
    let max_v = s
        .iter()
        .map(|p| p.1)
        .fold(f32::NEG_INFINITY, f32::max)
        .floor()
        .min(h - 1.0);
    if !(min_u <= max_u && min_v <= max_v) {
        return;
    }
    let width = intr.width as usize;
    for v in min_v as usize..=max_v as usize {
        for u in min_u as usize..=max_u as usize {
            let p = (u as f32, v as f32);
            let w0 = edge(s[1], s[2], p) / area;
            let w1 = edge(s[2], s[0], p) / area;
            let w2 = edge(s[0], s[1], p) / area;
            // Inclusive edges: a pixel on a shared edge is drawn by both triangles, which is
            // harmless for a z-buffer and leaves no cracks.
            if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                continue;
            }
            let z = 1.0 / (w0 * inv_z[0] + w1 * inv_z[1] + w2 * inv_z[2]);
            let i = v * width + u;
            if z < img.depth[i] {
                img.depth[i] = z;
                img.label[i] = label;
                img.color[i] = color;
                img.normal[i] = normal;
            }
        }
    }
}

#[inline]
fn edge(a: (f32, f32), b: (f32, f32), p: (f32, f32)) -> f32 {
    (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn intr() -> Intrinsics {
        Intrinsics {
            width: 64,
            height: 48,
            fx: 50.0,
            fy: 50.0,
            cx: 31.5,
            cy: 23.5,
        }
    }

    /// A square of side `s` in the z = 0 plane of its own frame.
    fn square(s: f32) -> TriangleMesh {
        let h = s / 2.0;
        TriangleMesh::new(
            vec![[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap()
    }

    #[test]
    fn a_square_facing_the_camera_is_drawn_at_its_depth_and_size() {
        let mesh = square(0.4);
        let img = rasterize(
            &intr(),
            &[MeshInstance {
                mesh: &mesh,
                pose: Isometry3::translation(0.0, 0.0, 2.0),
                label: 3,
                color: 9,
            }],
        );
        // 0.4 m at 2 m with f = 50 px covers 10 px each way.
        let covered = img.depth.iter().filter(|d| d.is_finite()).count();
        assert!((90..=130).contains(&covered), "{covered}");
        let centre = 23 * 64 + 31;
        assert!((img.depth[centre] - 2.0).abs() < 1e-5);
        assert_eq!(img.label[centre], 3);
        assert_eq!(img.normal[centre], [0.0, 0.0, -1.0]);
        assert!(img.depth[0].is_infinite() && img.label[0] == 0);
    }

    #[test]
    fn the_nearer_surface_wins() {
        let mesh = square(0.4);
        let img = rasterize(
            &intr(),
            &[
                MeshInstance {
                    mesh: &mesh,
                    pose: Isometry3::translation(0.0, 0.0, 1.0),
                    label: 1,
                    color: 0,
                },
                MeshInstance {
                    mesh: &mesh,
                    pose: Isometry3::translation(0.0, 0.0, 0.5),
                    label: 2,
                    color: 0,
                },
            ],
        );
        let centre = 23 * 64 + 31;
        assert_eq!(img.label[centre], 2);
        assert!((img.depth[centre] - 0.5).abs() < 1e-5);
    }

    #[test]
    fn depth_is_perspective_correct_on_a_slanted_plane() {
        let mesh = square(2.0);
        // Tilted 60° about x, centred 2 m ahead: z varies along the image rows.
        let pose = Isometry3::new(
            Vector3::new(0.0, 0.0, 2.0),
            Vector3::new(std::f32::consts::FRAC_PI_3, 0.0, 0.0),
        );
        let img = rasterize(
            &intr(),
            &[MeshInstance {
                mesh: &mesh,
                pose,
                label: 1,
                color: 0,
            }],
        );
        let normal = pose.rotation * Vector3::z();
        for v in [5usize, 23, 30] {
            let z = img.depth[v * 64 + 31];
            assert!(z.is_finite(), "row {v} sees the plane");
            // The back-projected point lies on the plane.
            let p = Point3::new((31.0 - 31.5) * z / 50.0, (v as f32 - 23.5) * z / 50.0, z);
            let off = (p - Point3::new(0.0, 0.0, 2.0)).dot(&normal);
            assert!(off.abs() < 1e-4, "row {v}: {off}");
        }
    }

    #[test]
    fn triangles_behind_the_camera_are_clipped_not_wrapped() {
        let mesh = square(4.0);
        // Floor-like plane passing under and behind the camera.
        let pose = Isometry3::new(
            Vector3::new(0.0, 0.5, 1.0),
            Vector3::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0),
        );
        let img = rasterize(
            &intr(),
            &[MeshInstance {
                mesh: &mesh,
                pose,
                label: 1,
                color: 0,
            }],
        );
        // Only the lower half of the image (y down) sees the floor.
        let top_row_hits = img.depth[..64].iter().filter(|d| d.is_finite()).count();
        let bottom_row_hits = img.depth[47 * 64..]
            .iter()
            .filter(|d| d.is_finite())
            .count();
        assert_eq!(top_row_hits, 0);
        assert_eq!(bottom_row_hits, 64);
        assert!(
            img.depth
                .iter()
                .all(|d| d.is_infinite() || *d >= NEAR_PLANE_M)
        );
    }
}
