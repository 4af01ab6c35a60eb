//! Edge-collapse simplification (Garland & Heckbert's quadric error metric) that keeps a
//! closed manifold closed.
//!
//! Edges shorter than `min_edge` go first whatever their error (they are the slivers
//! marching tetrahedra leaves where the function vanishes near a node); then the cheapest
//! edges while the error stays below `max_error` or the mesh has more than `max_triangles`.
//! A collapse is refused when it would change the topology (the link condition: the two
//! vertices share exactly the two neighbours opposite the edge, and both of those keep at
//! least three neighbours), flip a triangle (its normal turns by more than ~78°), or make a
//! needle (a triangle's quality `4√3·area / Σ edge²` below 0.05 and worse than before).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// A symmetric 4 × 4 quadric, upper triangle: a² ab ac ad b² bc bd c² cd d².
type Quadric = [f64; 10];

/// Lowest cosine between a triangle's normal before and after a collapse.
const MIN_NORMAL_COS: f64 = 0.2;
/// Triangle quality below which a collapse must not make a triangle worse.
const MIN_QUALITY: f64 = 0.05;

pub(crate) struct Params {
    /// Error bound (m), compared with the square root of the quadric error.
    pub max_error: f64,
    pub max_triangles: usize,
    /// Edges shorter than this (m) are collapsed first, whatever their error.
    pub min_edge: f64,
}

pub(crate) struct Stats {
    pub collapses: usize,
}

#[derive(PartialEq)]
struct Candidate {
    key: f64,
    a: u32,
    b: u32,
    stamp_a: u32,
    stamp_b: u32,
}

impl Eq for Candidate {}

impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on the key.
        other.key.total_cmp(&self.key)
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

struct Mesh<'a> {
    pos: &'a mut Vec<[f64; 3]>,
    tris: &'a mut Vec<[u32; 3]>,
    alive: Vec<bool>,
    faces_of: Vec<Vec<u32>>,
    quadric: Vec<Quadric>,
    stamp: Vec<u32>,
    removed: Vec<bool>,
    live_triangles: usize,
}

/// Simplifies the mesh in place (dead triangles and vertices removed at the end).
pub(crate) fn simplify(
    pos: &mut Vec<[f64; 3]>,
    tris: &mut Vec<[u32; 3]>,
    params: &Params,
) -> Stats {
    let nv = pos.len();
    let mut faces_of: Vec<Vec<u32>> = vec![Vec::new(); nv];
    let mut quadric = vec![[0f64; 10]; nv];
    for (f, t) in tris.iter().enumerate() {
        for &v in t {
            faces_of[v as usize].push(f as u32);
        }
        if let Some(q) = plane_quadric(
            &pos[t[0] as usize],
            &pos[t[1] as usize],
            &pos[t[2] as usize],
        ) {
            for &v in t {
                add_quadric(&mut quadric[v as usize], &q);
            }
        }
    }
    let live = tris.len();
    let mut m = Mesh {
        pos,
        tris,
        alive: vec![true; live],
        faces_of,
        quadric,
        stamp: vec![0; nv],
        removed: vec![false; nv],
        live_triangles: live,
    };
    let max_error2 = params.max_error * params.max_error;
    let min_edge2 = params.min_edge * params.min_edge;
    let mut initial = Vec::with_capacity(m.tris.len() * 3 / 2);
    for t in m.tris.iter() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if a < b
                && let Some(c) = m.candidate(a, b, min_edge2)
            {
                initial.push(c);
            }
        }
    }
    let mut heap = BinaryHeap::from(initial);
    let mut collapses = 0;
    while let Some(c) = heap.pop() {
        if c.key > max_error2 && m.live_triangles <= params.max_triangles {
            break;
        }
        let (a, b) = (c.a as usize, c.b as usize);
        if m.removed[a] || m.removed[b] || m.stamp[a] != c.stamp_a || m.stamp[b] != c.stamp_b {
            continue;
        }
        let Some(target) = m.target(a, b) else {
            continue;
        };
        if !m.collapse(a, b, target) {
            continue;
        }
        collapses += 1;
        // New candidates around the merged vertex.
        let mut around: Vec<u32> = Vec::new();
        for &f in &m.faces_of[a] {
            for &v in &m.tris[f as usize] {
                if v as usize != a && !around.contains(&v) {
                    around.push(v);
                }
            }
        }
        for v in around {
            if let Some(c) = m.candidate(a as u32, v, min_edge2) {
                heap.push(c);
            }
        }
    }
    m.compact();
    Stats { collapses }
}

impl Mesh<'_> {
    fn candidate(&self, a: u32, b: u32, min_edge2: f64) -> Option<Candidate> {
        let (ai, bi) = (a as usize, b as usize);
        let (_, cost) = self.target_and_cost(ai, bi)?;
        let len2 = dist2(&self.pos[ai], &self.pos[bi]);
        // Short edges first, shortest first.
        let key = if len2 < min_edge2 {
            -1.0 / (1.0 + len2)
        } else {
            cost
        };
        Some(Candidate {
            key,
            a,
            b,
            stamp_a: self.stamp[ai],
            stamp_b: self.stamp[bi],
        })
    }

    fn target(&self, a: usize, b: usize) -> Option<[f64; 3]> {
        self.target_and_cost(a, b).map(|(p, _)| p)
    }

    /// The position minimising the summed quadric (among the optimum, if it lies near the
    /// edge, and the two ends and the midpoint), and its error (m²).
    fn target_and_cost(&self, a: usize, b: usize) -> Option<([f64; 3], f64)> {
        let mut q = self.quadric[a];
        add_quadric(&mut q, &self.quadric[b]);
        let (pa, pb) = (self.pos[a], self.pos[b]);
        let mid = [
            0.5 * (pa[0] + pb[0]),
            0.5 * (pa[1] + pb[1]),
            0.5 * (pa[2] + pb[2]),
        ];
        let mut best = (mid, error(&q, &mid));
        for p in [pa, pb] {
            let e = error(&q, &p);
            if e < best.1 {
                best = (p, e);
            }
        }
        if let Some(p) = optimum(&q) {
            let len2 = dist2(&pa, &pb);
            if dist2(&p, &mid) <= len2 {
                let e = error(&q, &p);
                if e < best.1 {
                    best = (p, e);
                }
            }
        }
        best.1.is_finite().then_some((best.0, best.1.max(0.0)))
    }

    /// Collapses b into a at `target`, if that keeps the mesh a manifold without flips.
    fn collapse(&mut self, a: usize, b: usize, target: [f64; 3]) -> bool {
        // The two triangles on the edge and their third vertices.
        let mut shared = [0u32; 2];
        let mut opposite = [0u32; 2];
        let mut count = 0;
        for &f in &self.faces_of[a] {
            let t = self.tris[f as usize];
            if t.contains(&(b as u32)) {
                if count == 2 {
                    return false;
                }
                shared[count] = f;
                opposite[count] = *t
                    .iter()
                    .find(|&&v| v as usize != a && v as usize != b)
                    .unwrap_or(&t[0]);
                count += 1;
            }
        }
        if count != 2 || opposite[0] == opposite[1] {
            return false;
        }
        // Link condition.
        let na = self.neighbours(a);
        let nb = self.neighbours(b);
        let common = na.iter().filter(|v| nb.contains(v)).count();
        if common != 2 || !na.contains(&opposite[0]) || !na.contains(&opposite[1]) {
            return false;
        }
        if na.len() + nb.len() < 7 {
            return false;
        }
        for &o in &opposite {
            if self.faces_of[o as usize].len() <= 3 {
                return false;
            }
        }
        // No flips, no new needles.
        for &v in &[a, b] {
            for &f in &self.faces_of[v] {
                if f == shared[0] || f == shared[1] {
                    continue;
                }
                let t = self.tris[f as usize];
                let old = t.map(|i| self.pos[i as usize]);
                let new = t.map(|i| {
                    if i as usize == a || i as usize == b {
                        target
                    } else {
                        self.pos[i as usize]
                    }
                });
                let (n_old, q_old) = normal_and_quality(&old);
                let (n_new, q_new) = normal_and_quality(&new);
                let Some(n_new) = n_new else {
                    return false;
                };
                if let Some(n_old) = n_old
                    && dot(&n_old, &n_new) < MIN_NORMAL_COS
                {
                    return false;
                }
                if q_new < MIN_QUALITY && q_new < q_old {
                    return false;
                }
            }
        }
        // Apply.
        for &f in &shared {
            self.alive[f as usize] = false;
            self.live_triangles -= 1;
            for &v in &self.tris[f as usize] {
                let list = &mut self.faces_of[v as usize];
                if let Some(at) = list.iter().position(|&x| x == f) {
                    list.swap_remove(at);
                }
            }
        }
        let moved = std::mem::take(&mut self.faces_of[b]);
        for f in moved {
            for v in self.tris[f as usize].iter_mut() {
                if *v as usize == b {
                    *v = a as u32;
                }
            }
            self.faces_of[a].push(f);
        }
        self.pos[a] = target;
        let qb = self.quadric[b];
        add_quadric(&mut self.quadric[a], &qb);
        self.removed[b] = true;
        self.stamp[a] += 1;
        true
    }

    fn neighbours(&self, v: usize) -> Vec<u32> {
        let mut out: Vec<u32> = Vec::with_capacity(8);
        for &f in &self.faces_of[v] {
            for &w in &self.tris[f as usize] {
                if w as usize != v && !out.contains(&w) {
                    out.push(w);
                }
            }
        }
        out
    }

    fn compact(&mut self) {
        let mut map = vec![u32::MAX; self.pos.len()];
        let mut pos = Vec::new();
        let mut tris = Vec::with_capacity(self.live_triangles);
        for (f, t) in self.tris.iter().enumerate() {
            if !self.alive[f] {
                continue;
            }
            let mut nt = [0u32; 3];
            for (k, &v) in t.iter().enumerate() {
                if map[v as usize] == u32::MAX {
                    map[v as usize] = pos.len() as u32;
                    pos.push(self.pos[v as usize]);
                }
                nt[k] = map[v as usize];
            }
            tris.push(nt);
        }
        *self.pos = pos;
        *self.tris = tris;
    }
}

/// The plane quadric of a triangle (unit normal, weight 1); `None` for a degenerate one.
fn plane_quadric(a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> Option<Quadric> {
    let (n, _) = normal_and_quality(&[*a, *b, *c]);
    let n = n?;
    let d = -dot(&n, a);
    let [x, y, z] = n;
    Some([
        x * x,
        x * y,
        x * z,
        x * d,
        y * y,
        y * z,
        y * d,
        z * z,
        z * d,
        d * d,
    ])
}

fn add_quadric(q: &mut Quadric, r: &Quadric) {
    for (a, b) in q.iter_mut().zip(r) {
        *a += b;
    }
}

fn error(q: &Quadric, p: &[f64; 3]) -> f64 {
    let [x, y, z] = *p;
    q[0] * x * x
        + 2.0 * q[1] * x * y
        + 2.0 * q[2] * x * z
        + 2.0 * q[3] * x
        + q[4] * y * y
        + 2.0 * q[5] * y * z
        + 2.0 * q[6] * y
        + q[7] * z * z
        + 2.0 * q[8] * z
        + q[9]
}

/// The minimiser of the quadric, when its 3 × 3 part is well conditioned.
fn optimum(q: &Quadric) -> Option<[f64; 3]> {
    let m = [[q[0], q[1], q[2]], [q[1], q[4], q[5]], [q[2], q[5], q[7]]];
    let rhs = [-q[3], -q[6], -q[8]];
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let scale = q[0] + q[4] + q[7];
    if det.is_nan() || det.abs() <= 1e-6 * scale * scale * scale {
        return None;
    }
    let solve = |col: usize| {
        let mut mm = m;
        for r in 0..3 {
            mm[r][col] = rhs[r];
        }
        (mm[0][0] * (mm[1][1] * mm[2][2] - mm[1][2] * mm[2][1])
            - mm[0][1] * (mm[1][0] * mm[2][2] - mm[1][2] * mm[2][0])
            + mm[0][2] * (mm[1][0] * mm[2][1] - mm[1][1] * mm[2][0]))
            / det
    };
    Some([solve(0), solve(1), solve(2)])
}

/// Unit normal (`None` when degenerate) and quality `4√3·area / Σ edge²` (1: equilateral).
fn normal_and_quality(t: &[[f64; 3]; 3]) -> (Option<[f64; 3]>, f64) {
    let u = sub(&t[1], &t[0]);
    let v = sub(&t[2], &t[0]);
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let len = dot(&n, &n).sqrt();
    let edges2 = dist2(&t[0], &t[1]) + dist2(&t[1], &t[2]) + dist2(&t[2], &t[0]);
    let quality = if edges2 > 0.0 {
        2.0 * 3f64.sqrt() * len / edges2
    } else {
        0.0
    };
    let normal = (len > 1e-300 && quality > 1e-9).then(|| n.map(|x| x / len));
    (normal, quality)
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(&d, &d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::topology::{check, signed_volume, to_mesh};

    #[test]
    fn a_box_simplifies_to_few_triangles_and_stays_closed() {
        let grid = Grid {
            origin: [0.0; 3],
            h: 0.01,
            dims: [20; 3],
        };
        let values: Vec<f32> = (0..grid.len())
            .map(|m| {
                let [i, j, k] = grid.coords(m);
                let p = grid.position(i, j, k);
                p.iter()
                    .map(|&x| (x - 0.095).abs() - 0.0613)
                    .fold(f32::NEG_INFINITY, f32::max)
            })
            .collect();
        let s = crate::cubes::extract(&grid, &values);
        let before = s.triangles.len();
        let (mut v, mut t) = (s.vertices, s.triangles);
        let volume_before = signed_volume(&to_mesh(&v, &t));
        simplify(
            &mut v,
            &mut t,
            &Params {
                max_error: 1e-5,
                max_triangles: 1_000_000,
                min_edge: 1e-4,
            },
        );
        let mesh = to_mesh(&v, &t);
        let topo = check(&mesh);
        assert!(topo.is_watertight(), "{topo:?}");
        assert_eq!(topo.euler_characteristic, 2);
        assert!(t.len() * 5 < before, "{} of {before}", t.len());
        let volume = signed_volume(&mesh);
        assert!(
            (volume - volume_before).abs() < 0.01 * volume_before,
            "{volume} {volume_before}"
        );
    }

    #[test]
    fn the_triangle_budget_is_met() {
        let grid = Grid {
            origin: [-1.0; 3],
            h: 0.1,
            dims: [21; 3],
        };
        let values: Vec<f32> = (0..grid.len())
            .map(|m| {
                let [i, j, k] = grid.coords(m);
                let p = grid.position(i, j, k);
                (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - 0.8
            })
            .collect();
        let s = crate::cubes::extract(&grid, &values);
        let (mut v, mut t) = (s.vertices, s.triangles);
        simplify(
            &mut v,
            &mut t,
            &Params {
                max_error: 0.0,
                max_triangles: 500,
                min_edge: 0.0,
            },
        );
        assert!(t.len() <= 500, "{}", t.len());
        let topo = check(&to_mesh(&v, &t));
        assert!(topo.is_watertight(), "{topo:?}");
        assert_eq!(topo.euler_characteristic, 2);
    }
}
