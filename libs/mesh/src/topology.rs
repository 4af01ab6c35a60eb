//! Watertightness, orientation, components and volume of triangle meshes.

use std::collections::HashMap;

use cloud_io::TriangleMesh;
use serde::Serialize;

/// Twice the area (m²) below which a triangle counts as degenerate: 1e-12 m² is a
/// triangle of 1 µm × 2 µm.
pub const DEGENERATE_AREA_M2: f64 = 1e-12;

/// What [`check`] found. Watertight means every edge is shared by exactly two triangles;
/// the orientation is consistent when those two use it in opposite directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Topology {
    pub vertices: usize,
    pub triangles: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges of exactly one triangle (holes). 0 for a watertight mesh.
    pub boundary_edges: usize,
    /// Edges of three or more triangles.
    pub non_manifold_edges: usize,
    /// Edges of two triangles that run it the same way (flipped neighbours).
    pub inconsistent_edges: usize,
    /// Triangles with a repeated vertex or (twice) an area below [`DEGENERATE_AREA_M2`].
    pub degenerate_triangles: usize,
    /// Connected pieces (by shared vertices).
    pub components: usize,
    /// V − E + F; 2 per closed piece of genus 0.
    pub euler_characteristic: i64,
}

impl Topology {
    /// Every edge in exactly two triangles, oriented consistently, no degenerate triangle,
    /// at least one triangle.
    pub fn is_watertight(&self) -> bool {
        self.triangles > 0
            && self.boundary_edges == 0
            && self.non_manifold_edges == 0
            && self.inconsistent_edges == 0
            && self.degenerate_triangles == 0
    }
}

/// Counts boundary, non-manifold and inconsistently oriented edges, degenerate triangles and
/// components.
pub fn check(mesh: &TriangleMesh) -> Topology {
    // Per undirected edge: uses in the (lo → hi) and (hi → lo) directions.
    let mut edges: HashMap<(u32, u32), [u32; 2]> = HashMap::with_capacity(mesh.triangles.len() * 2);
    let mut degenerate = 0;
    for t in &mesh.triangles {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || twice_area(mesh, t) < DEGENERATE_AREA_M2
        {
            degenerate += 1;
        }
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if a == b {
                continue;
            }
            let entry = edges.entry((a.min(b), a.max(b))).or_default();
            entry[usize::from(a > b)] += 1;
        }
    }
    let mut topo = Topology {
        vertices: mesh.vertices.len(),
        triangles: mesh.triangles.len(),
        edges: edges.len(),
        degenerate_triangles: degenerate,
        ..Topology::default()
    };
    for [forward, backward] in edges.values() {
        match forward + backward {
            1 => topo.boundary_edges += 1,
            2 if *forward != 1 => topo.inconsistent_edges += 1,
            2 => {}
            _ => topo.non_manifold_edges += 1,
        }
    }
    topo.components = components(mesh).1;
    topo.euler_characteristic =
        mesh.vertices.len() as i64 - edges.len() as i64 + mesh.triangles.len() as i64;
    topo
}

/// Signed volume (m³) enclosed by the mesh: positive when the triangles face outwards.
pub fn signed_volume(mesh: &TriangleMesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertex(mesh, i));
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum()
}

/// Total surface area (m²).
pub fn surface_area(mesh: &TriangleMesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| 0.5 * twice_area(mesh, t))
        .sum()
}

/// Twice the area of one triangle (m²).
pub(crate) fn twice_area(mesh: &TriangleMesh, t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|i| vertex(mesh, i));
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let x = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

fn vertex(mesh: &TriangleMesh, i: u32) -> [f64; 3] {
    mesh.vertices[i as usize].map(f64::from)
}

/// Component label per triangle and the number of components (triangles connected through
/// shared vertices).
pub(crate) fn components(mesh: &TriangleMesh) -> (Vec<u32>, usize) {
    let mut parent: Vec<u32> = (0..mesh.vertices.len() as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            let up = parent[parent[x as usize] as usize];
            parent[x as usize] = up;
            x = up;
        }
        x
    }
    for t in &mesh.triangles {
        let r0 = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let r = find(&mut parent, v);
            if r != r0 {
                parent[r as usize] = r0;
            }
        }
    }
    let mut label: HashMap<u32, u32> = HashMap::new();
    let labels = mesh
        .triangles
        .iter()
        .map(|t| {
            let root = find(&mut parent, t[0]);
            let next = label.len() as u32;
            *label.entry(root).or_insert(next)
        })
        .collect();
    (labels, label.len())
}

/// Drops the pieces with less than `fraction` of the largest piece's area; returns the
/// number dropped. Unused vertices are removed.
pub(crate) fn keep_large_components(mesh: &mut TriangleMesh, fraction: f64) -> usize {
    let (labels, count) = components(mesh);
    if count <= 1 || fraction <= 0.0 {
        return 0;
    }
    let mut area = vec![0f64; count];
    for (t, &l) in mesh.triangles.iter().zip(&labels) {
        area[l as usize] += twice_area(mesh, t);
    }
    let largest = area.iter().copied().fold(0.0, f64::max);
    let keep: Vec<bool> = area.iter().map(|&a| a >= fraction * largest).collect();
    if keep.iter().all(|&k| k) {
        return 0;
    }
    let triangles = mesh
        .triangles
        .iter()
        .zip(&labels)
        .filter(|(_, l)| keep[**l as usize])
        .map(|(t, _)| *t)
        .collect();
    mesh.triangles = triangles;
    remove_unused_vertices(mesh);
    keep.iter().filter(|k| !**k).count()
}

/// Removes vertices no triangle uses, renumbering the triangles.
pub(crate) fn remove_unused_vertices(mesh: &mut TriangleMesh) {
    let mut map = vec![u32::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    for t in &mut mesh.triangles {
        for v in t.iter_mut() {
            if map[*v as usize] == u32::MAX {
                map[*v as usize] = vertices.len() as u32;
                vertices.push(mesh.vertices[*v as usize]);
            }
            *v = map[*v as usize];
        }
    }
    mesh.vertices = vertices;
    mesh.colors = None;
}

/// A mesh from f64 vertices (rounded to f32, metres).
pub(crate) fn to_mesh(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> TriangleMesh {
    TriangleMesh {
        vertices: vertices.iter().map(|v| v.map(|x| x as f32)).collect(),
        triangles: triangles.to_vec(),
        colors: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetrahedron() -> TriangleMesh {
        TriangleMesh::new(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
        .unwrap()
    }

    #[test]
    fn a_tetrahedron_is_watertight_with_positive_volume() {
        let t = tetrahedron();
        let topo = check(&t);
        assert!(topo.is_watertight(), "{topo:?}");
        assert_eq!(
            (topo.edges, topo.components, topo.euler_characteristic),
            (6, 1, 2)
        );
        assert!((signed_volume(&t) - 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn holes_flips_and_degenerates_are_counted() {
        let mut open = tetrahedron();
        open.triangles.pop();
        let topo = check(&open);
        assert_eq!(topo.boundary_edges, 3);
        assert!(!topo.is_watertight());

        let mut flipped = tetrahedron();
        flipped.triangles[3] = [1, 3, 2];
        let topo = check(&flipped);
        assert_eq!(topo.inconsistent_edges, 3);
        assert!(!topo.is_watertight());

        let mut degenerate = tetrahedron();
        degenerate.vertices.push([2.0, 0.0, 0.0]);
        degenerate.triangles.push([0, 1, 4]);
        degenerate.triangles.push([0, 4, 1]);
        let topo = check(&degenerate);
        assert_eq!(topo.degenerate_triangles, 2);
        assert_eq!(topo.non_manifold_edges, 1);
    }

    #[test]
    fn small_components_are_dropped() {
        let mut two = tetrahedron();
        let small = tetrahedron();
        let offset = two.vertices.len() as u32;
        two.vertices
            .extend(small.vertices.iter().map(|v| v.map(|x| x * 0.1 + 5.0)));
        two.triangles
            .extend(small.triangles.iter().map(|t| t.map(|i| i + offset)));
        assert_eq!(check(&two).components, 2);
        assert_eq!(keep_large_components(&mut two, 0.05), 1);
        assert_eq!(two.vertices.len(), 4);
        assert!(check(&two).is_watertight());
    }
}
