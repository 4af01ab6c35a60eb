//! Closed, outward-facing meshes of simple shapes (metres, z up): ground truth for tests and
//! benchmarks.

use cloud_io::TriangleMesh;

/// An axis-aligned box of `size` centred at `center`: 8 vertices, 12 triangles.
pub fn cuboid(center: [f32; 3], size: [f32; 3]) -> TriangleMesh {
    let vertices = (0..8)
        .map(|c| {
            std::array::from_fn(|a| {
                let sign = if c >> a & 1 == 1 { 0.5 } else { -0.5 };
                center[a] + sign * size[a]
            })
        })
        .collect();
    // Corner c has bit a set where coordinate a is high.
    let quads = [
        [0, 2, 3, 1], // z low, facing -z
        [4, 5, 7, 6], // z high
        [0, 1, 5, 4], // y low
        [2, 6, 7, 3], // y high
        [0, 4, 6, 2], // x low
        [1, 3, 7, 5], // x high
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    TriangleMesh {
        vertices,
        triangles,
        colors: None,
    }
}

/// An icosphere: the icosahedron subdivided `levels` times (20·4^levels triangles), its
/// vertices pushed onto the sphere.
pub fn sphere(center: [f32; 3], radius: f32, levels: u32) -> TriangleMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(f.len() * 4);
        let mut midpoint = |a: u32, b: u32, v: &mut Vec<[f64; 3]>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let (p, q) = (v[a as usize], v[b as usize]);
                v.push([
                    (p[0] + q[0]) / 2.0,
                    (p[1] + q[1]) / 2.0,
                    (p[2] + q[2]) / 2.0,
                ]);
                (v.len() - 1) as u32
            })
        };
        for [a, b, c] in f {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, c, &mut v);
            let ca = midpoint(c, a, &mut v);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    let vertices = v
        .iter()
        .map(|p| {
            let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            std::array::from_fn(|a| center[a] + (radius as f64 * p[a] / len) as f32)
        })
        .collect();
    TriangleMesh {
        vertices,
        triangles: f,
        colors: None,
    }
}

/// A closed cylinder about the vertical through `base_center` (its bottom disc's centre):
/// `segments` around, capped by fans.
pub fn cylinder(base_center: [f32; 3], radius: f32, height: f32, segments: u32) -> TriangleMesh {
    let n = segments.max(3);
    let mut vertices = Vec::with_capacity(2 * n as usize + 2);
    for level in [0.0, height] {
        for s in 0..n {
            let a = std::f64::consts::TAU * s as f64 / n as f64;
            vertices.push([
                base_center[0] + (radius as f64 * a.cos()) as f32,
                base_center[1] + (radius as f64 * a.sin()) as f32,
                base_center[2] + level,
            ]);
        }
    }
    let (bottom, top) = (2 * n, 2 * n + 1);
    vertices.push(base_center);
    vertices.push([base_center[0], base_center[1], base_center[2] + height]);
    let mut triangles = Vec::with_capacity(4 * n as usize);
    for s in 0..n {
        let s1 = (s + 1) % n;
        triangles.push([s, s1, n + s1]);
        triangles.push([s, n + s1, n + s]);
        triangles.push([bottom, s1, s]);
        triangles.push([top, n + s, n + s1]);
    }
    TriangleMesh {
        vertices,
        triangles,
        colors: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::{check, signed_volume};

    #[test]
    fn shapes_are_closed_and_outward_with_their_volume() {
        use std::f64::consts::PI;
        let cases = [
            (cuboid([0.1, 0.0, 0.0], [0.1, 0.2, 0.3]), 0.006),
            (sphere([0.0; 3], 0.05, 3), 4.0 / 3.0 * PI * 0.05f64.powi(3)),
            (
                cylinder([0.0, 0.0, 0.0], 0.04, 0.15, 64),
                PI * 0.04f64.powi(2) * 0.15,
            ),
        ];
        for (mesh, volume) in cases {
            let topo = check(&mesh);
            assert!(topo.is_watertight(), "{topo:?}");
            assert_eq!(topo.euler_characteristic, 2);
            let v = signed_volume(&mesh);
            assert!((v - volume).abs() < 0.02 * volume, "{v} vs {volume}");
        }
    }
}
