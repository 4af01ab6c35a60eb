//! Marching cubes with a table that is generated, not typed in, and consistent by
//! construction: the zero set of a grid function as a closed, consistently oriented mesh.
//!
//! For each of the 256 inside/outside patterns of a cube's corners the table holds closed
//! loops of edge crossings, built face by face: on every face (corners counter-clockwise seen
//! from outside the cube) each run of inside corners gives one segment, from the edge where
//! the run is entered to the edge where it is left. A face with two diagonal inside corners
//! (the classic ambiguous case) therefore always separates them, and so does the neighbouring
//! cube on the same face: the surface has no cracks, which the original 15-case table cannot
//! promise. Every crossing starts one segment and ends one, so the segments chain into loops;
//! a loop of 3 is a triangle, of 4 two triangles along the shorter diagonal, of 5 or more a
//! fan around its centroid. The result is a closed 2-manifold whenever the function is
//! positive on the grid's border; values `≥ 0` count as outside, and triangles are
//! counter-clockwise seen from the outside.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::OnceLock;

use crate::grid::Grid;

/// Cube faces, corners counter-clockwise seen from outside; corner `c` is at offset
/// `(c & 1, c >> 1 & 1, c >> 2 & 1)`.
const FACES: [[usize; 4]; 6] = [
    [0, 2, 3, 1],
    [4, 5, 7, 6],
    [0, 1, 5, 4],
    [2, 6, 7, 3],
    [0, 4, 6, 2],
    [1, 3, 7, 5],
];

/// Where along an edge a vertex may sit, as a fraction of the edge: keeps the vertices of
/// neighbouring edges apart when the function vanishes at a node (the simplification then
/// removes the short edges this leaves).
const MIN_FRACTION: f32 = 1e-3;

/// The 12 edges as (lower corner, axis); the upper corner is `lower | 1 << axis`.
fn edge_corners(e: usize) -> (usize, usize) {
    let axis = e / 4;
    let others: [usize; 2] = match axis {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    };
    let i = e % 4;
    let lower = (i & 1) << others[0] | (i >> 1 & 1) << others[1];
    (lower, lower | 1 << axis)
}

fn edge_between(a: usize, b: usize) -> usize {
    let (lo, hi) = (a.min(b), a.max(b));
    let axis = (hi ^ lo).trailing_zeros() as usize;
    (0..12)
        .filter(|&e| e / 4 == axis)
        .find(|&e| edge_corners(e).0 == lo)
        .unwrap_or(0)
}

/// Loops of edge ids per inside-corner mask.
fn table() -> &'static Vec<Vec<Vec<u8>>> {
    static TABLE: OnceLock<Vec<Vec<Vec<u8>>>> = OnceLock::new();
    TABLE.get_or_init(|| (0..256).map(loops_for).collect())
}

fn loops_for(mask: usize) -> Vec<Vec<u8>> {
    let inside = |c: usize| mask >> c & 1 == 1;
    let mut next = [u8::MAX; 12];
    for face in &FACES {
        for i in 0..4 {
            let (a, b) = (face[i], face[(i + 1) % 4]);
            if inside(a) || !inside(b) {
                continue;
            }
            // Entered at (a, b): walk the run of inside corners to where it is left.
            let enter = edge_between(a, b);
            let mut k = (i + 1) % 4;
            while inside(face[(k + 1) % 4]) {
                k = (k + 1) % 4;
            }
            let leave = edge_between(face[k], face[(k + 1) % 4]);
            next[enter] = leave as u8;
        }
    }
    let mut seen = [false; 12];
    let mut loops = Vec::new();
    for start in 0..12 {
        if next[start] == u8::MAX || seen[start] {
            continue;
        }
        let mut l = Vec::new();
        let mut e = start;
        while !seen[e] {
            seen[e] = true;
            l.push(e as u8);
            e = next[e] as usize;
        }
        loops.push(l);
    }
    loops
}

/// The extracted surface: vertex positions and triangles (indices).
pub(crate) struct Surface {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

pub(crate) fn extract(grid: &Grid, values: &[f32]) -> Surface {
    let table = table();
    let [nx, ny, nz] = grid.dims;
    let corner_offset: [usize; 8] =
        std::array::from_fn(|c| (c & 1) + (c >> 1 & 1) * nx + (c >> 2 & 1) * nx * ny);
    let mut edges: HashMap<u64, u32, BuildHasherDefault<MixHasher>> = HashMap::default();
    let mut s = Surface {
        vertices: Vec::new(),
        triangles: Vec::new(),
    };
    let mut ring: Vec<u32> = Vec::with_capacity(12);
    for k in 0..nz.saturating_sub(1) {
        for j in 0..ny.saturating_sub(1) {
            for i in 0..nx.saturating_sub(1) {
                let base = grid.index(i, j, k);
                let mut mask = 0;
                for (c, off) in corner_offset.iter().enumerate() {
                    if values[base + off] < 0.0 {
                        mask |= 1 << c;
                    }
                }
                if mask == 0 || mask == 255 {
                    continue;
                }
                for l in &table[mask] {
                    ring.clear();
                    for &e in l {
                        let (lo, hi) = edge_corners(e as usize);
                        let (na, nb) = (base + corner_offset[lo], base + corner_offset[hi]);
                        let key = na as u64 * 3 + (e / 4) as u64;
                        let v = *edges.entry(key).or_insert_with(|| {
                            let (fa, fb) = (values[na], values[nb]);
                            let t = (fa / (fa - fb)).clamp(MIN_FRACTION, 1.0 - MIN_FRACTION);
                            let [ia, ja, ka] = grid.coords(na);
                            let pa = grid.position(ia, ja, ka);
                            let axis = (e / 4) as usize;
                            let mut p = pa.map(f64::from);
                            p[axis] += t as f64 * grid.h as f64;
                            s.vertices.push(p);
                            (s.vertices.len() - 1) as u32
                        });
                        ring.push(v);
                    }
                    triangulate(&ring, &mut s);
                }
            }
        }
    }
    s
}

/// Triangles of one loop, keeping its orientation.
fn triangulate(ring: &[u32], s: &mut Surface) {
    let p = |v: u32| s.vertices[v as usize];
    match ring.len() {
        3 => s.triangles.push([ring[0], ring[1], ring[2]]),
        4 => {
            if dist2(&p(ring[0]), &p(ring[2])) <= dist2(&p(ring[1]), &p(ring[3])) {
                s.triangles.push([ring[0], ring[1], ring[2]]);
                s.triangles.push([ring[0], ring[2], ring[3]]);
            } else {
                s.triangles.push([ring[0], ring[1], ring[3]]);
                s.triangles.push([ring[1], ring[2], ring[3]]);
            }
        }
        n => {
            let mut c = [0f64; 3];
            for &v in ring {
                let q = p(v);
                for a in 0..3 {
                    c[a] += q[a] / n as f64;
                }
            }
            let centre = s.vertices.len() as u32;
            s.vertices.push(c);
            for i in 0..n {
                s.triangles.push([centre, ring[i], ring[(i + 1) % n]]);
            }
        }
    }
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// A multiplicative hash for the integer edge keys (the std SipHash is several times slower
/// here and the keys are not attacker-controlled).
#[derive(Default)]
pub(crate) struct MixHasher(u64);

impl Hasher for MixHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }

    fn write_u64(&mut self, x: u64) {
        let h = (self.0 ^ x).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 29);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::{check, signed_volume, to_mesh};
    use rand::{Rng, SeedableRng};

    fn field(n: usize, f: impl Fn([f32; 3]) -> f32) -> (Grid, Vec<f32>) {
        let grid = Grid {
            origin: [-1.0; 3],
            h: 2.0 / (n - 1) as f32,
            dims: [n; 3],
        };
        let values = (0..grid.len())
            .map(|m| {
                let [i, j, k] = grid.coords(m);
                f(grid.position(i, j, k))
            })
            .collect();
        (grid, values)
    }

    #[test]
    fn the_table_has_one_loop_per_corner_and_edges_used_once() {
        let t = table();
        assert!(t[0].is_empty() && t[255].is_empty());
        assert_eq!(t[1], vec![vec![0, 4, 8]]);
        for (mask, loops) in t.iter().enumerate() {
            let mut used = [0; 12];
            for l in loops {
                assert!(l.len() >= 3, "mask {mask}: {loops:?}");
                for &e in l {
                    used[e as usize] += 1;
                }
            }
            for (e, &u) in used.iter().enumerate() {
                let (a, b) = edge_corners(e);
                let crossing = (mask >> a & 1) != (mask >> b & 1);
                assert_eq!(u, usize::from(crossing), "mask {mask} edge {e}");
            }
        }
        // Two diagonal corners of one face are separated: two triangles.
        assert_eq!(t[1 | 8].len(), 2);
    }

    #[test]
    fn a_sphere_is_closed_and_outward() {
        let (grid, values) = field(24, |p| {
            (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - 0.7
        });
        let s = extract(&grid, &values);
        let mesh = to_mesh(&s.vertices, &s.triangles);
        let t = check(&mesh);
        assert!(t.is_watertight(), "{t:?}");
        assert_eq!((t.components, t.euler_characteristic), (1, 2));
        let v = signed_volume(&mesh);
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.7f64.powi(3);
        assert!((v - exact).abs() < 0.03 * exact, "{v} vs {exact}");
    }

    #[test]
    fn random_fields_give_closed_consistent_meshes() {
        // Every ambiguous configuration shows up in noise; positive border: closed.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for round in 0..20 {
            let n = 9;
            let (grid, mut values) = field(n, |_| 0.0);
            for (m, v) in values.iter_mut().enumerate() {
                let [i, j, k] = grid.coords(m);
                *v = if grid.on_border(i, j, k) {
                    1.0
                } else {
                    rng.random::<f32>() - 0.5
                };
            }
            let s = extract(&grid, &values);
            let mesh = to_mesh(&s.vertices, &s.triangles);
            let t = check(&mesh);
            assert_eq!(
                (t.boundary_edges, t.non_manifold_edges, t.inconsistent_edges),
                (0, 0, 0),
                "round {round}: {t:?}"
            );
            assert!(signed_volume(&mesh) > 0.0);
        }
    }

    #[test]
    fn values_exactly_zero_at_nodes_stay_closed() {
        // A box with its faces on grid planes: every face node is exactly 0.
        let grid = Grid {
            origin: [0.0; 3],
            h: 1.0,
            dims: [8; 3],
        };
        let values: Vec<f32> = (0..grid.len())
            .map(|m| {
                let c = grid.coords(m);
                c.iter()
                    .map(|&x| (x as f32 - 3.5).abs() - 2.5)
                    .fold(f32::NEG_INFINITY, f32::max)
                    .round()
            })
            .collect();
        let s = extract(&grid, &values);
        let mesh = to_mesh(&s.vertices, &s.triangles);
        let t = check(&mesh);
        assert_eq!(
            (t.boundary_edges, t.non_manifold_edges, t.inconsistent_edges),
            (0, 0, 0),
            "{t:?}"
        );
        assert!(signed_volume(&mesh) > 0.0);
    }
}
