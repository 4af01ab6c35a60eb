//! A static 3-d tree over a point slice: nearest neighbour within a distance, k nearest,
//! count within a radius; results are indices into the slice.
//!
//! Why not kiddo (the project's k-d tree elsewhere): its queries are generic and are
//! compiled into the calling crate, so in the debug builds the tests run they are not
//! optimised — 17 µs per nearest-neighbour query here, against about 2 µs for this plain
//! tree (and about the same as kiddo in release). Registration makes a few hundred
//! thousand queries per run.

use nalgebra::Point3;

/// Points per leaf.
const LEAF: usize = 8;

#[derive(Debug, Clone, Copy)]
struct Node {
    /// Split axis 0–2, or `LEAF_NODE`.
    axis: u8,
    split: f32,
    /// Internal: the children's node indices. Leaf: the point range `lo..hi` in `order`.
    lo: u32,
    hi: u32,
}

const LEAF_NODE: u8 = 3;

/// The tree.
#[derive(Debug, Clone)]
pub struct KdTree {
    /// The points in tree order.
    pts: Vec<[f32; 3]>,
    /// `order[i]`: index in the input slice of `pts[i]`.
    order: Vec<u32>,
    nodes: Vec<Node>,
}

fn d2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    x * x + y * y + z * z
}

impl KdTree {
    /// `None` for an empty slice, more than `u32::MAX` points, or a non-finite point.
    pub fn new(points: &[Point3<f32>]) -> Option<Self> {
        if points.is_empty()
            || points.len() > u32::MAX as usize
            || !points
                .iter()
                .all(|p| p.coords.iter().all(|c| c.is_finite()))
        {
            return None;
        }
        let mut items: Vec<([f32; 3], u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| ([p.x, p.y, p.z], i as u32))
            .collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF + 1);
        build(&mut items, 0, &mut nodes);
        Some(Self {
            pts: items.iter().map(|(p, _)| *p).collect(),
            order: items.iter().map(|(_, i)| *i).collect(),
            nodes,
        })
    }

    #[cfg(test)]
    fn len(&self) -> usize {
        self.pts.len()
    }

    /// The nearest point to `q` with its squared distance, if one is within `max_d2`
    /// (squared).
    pub fn nearest_within(&self, q: &[f32; 3], max_d2: f32) -> Option<(usize, f32)> {
        let mut best = (u32::MAX, max_d2);
        let mut stack: [(u32, f32); 64] = [(0, 0.0); 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (node, gap) = stack[top];
            if gap > best.1 {
                continue;
            }
            let n = self.nodes[node as usize];
            if n.axis == LEAF_NODE {
                for i in n.lo as usize..n.hi as usize {
                    let d = d2(&self.pts[i], q);
                    if d <= best.1 {
                        best = (i as u32, d);
                    }
                }
                continue;
            }
            let diff = q[n.axis as usize] - n.split;
            let (near, far) = if diff < 0.0 {
                (n.lo, n.hi)
            } else {
                (n.hi, n.lo)
            };
            let far_gap = diff * diff;
            if far_gap <= best.1 && top < stack.len() {
                stack[top] = (far, far_gap);
                top += 1;
            }
            if top < stack.len() {
                stack[top] = (near, 0.0);
                top += 1;
            }
        }
        (best.0 != u32::MAX).then(|| (self.order[best.0 as usize] as usize, best.1))
    }

    /// The `k` nearest points to `q` (fewer if the tree is smaller), nearest first, with
    /// squared distances.
    pub fn nearest_k(&self, q: &[f32; 3], k: usize, out: &mut Vec<(usize, f32)>) {
        out.clear();
        if k == 0 {
            return;
        }
        // Sorted ascending by distance; the bound is the last entry once full.
        let mut found: Vec<(f32, u32)> = Vec::with_capacity(k + 1);
        let mut stack: [(u32, f32); 64] = [(0, 0.0); 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (node, gap) = stack[top];
            let bound = if found.len() == k {
                found[k - 1].0
            } else {
                f32::INFINITY
            };
            if gap > bound {
                continue;
            }
            let n = self.nodes[node as usize];
            if n.axis == LEAF_NODE {
                for i in n.lo as usize..n.hi as usize {
                    let d = d2(&self.pts[i], q);
                    if found.len() == k && d >= found[k - 1].0 {
                        continue;
                    }
                    let at = found.partition_point(|e| e.0 <= d);
                    found.insert(at, (d, i as u32));
                    found.truncate(k);
                }
                continue;
            }
            let diff = q[n.axis as usize] - n.split;
            let (near, far) = if diff < 0.0 {
                (n.lo, n.hi)
            } else {
                (n.hi, n.lo)
            };
            let far_gap = diff * diff;
            if far_gap <= bound && top < stack.len() {
                stack[top] = (far, far_gap);
                top += 1;
            }
            if top < stack.len() {
                stack[top] = (near, 0.0);
                top += 1;
            }
        }
        out.extend(
            found
                .iter()
                .map(|&(d, i)| (self.order[i as usize] as usize, d)),
        );
    }

    /// How many points lie within `radius` of `q` (`q` itself included if it is one).
    pub fn count_within(&self, q: &[f32; 3], radius: f32) -> usize {
        let r2 = radius * radius;
        let mut count = 0;
        let mut stack: [(u32, f32); 64] = [(0, 0.0); 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (node, gap) = stack[top];
            if gap > r2 {
                continue;
            }
            let n = self.nodes[node as usize];
            if n.axis == LEAF_NODE {
                count += (n.lo as usize..n.hi as usize)
                    .filter(|&i| d2(&self.pts[i], q) <= r2)
                    .count();
                continue;
            }
            let diff = q[n.axis as usize] - n.split;
            let (near, far) = if diff < 0.0 {
                (n.lo, n.hi)
            } else {
                (n.hi, n.lo)
            };
            if diff * diff <= r2 && top < stack.len() {
                stack[top] = (far, diff * diff);
                top += 1;
            }
            if top < stack.len() {
                stack[top] = (near, 0.0);
                top += 1;
            }
        }
        count
    }
}

/// Builds the subtree over `items` (which start at `offset` in the final order) and returns
/// its node index.
fn build(items: &mut [([f32; 3], u32)], offset: usize, nodes: &mut Vec<Node>) -> u32 {
    let index = nodes.len() as u32;
    if items.len() <= LEAF {
        nodes.push(Node {
            axis: LEAF_NODE,
            split: 0.0,
            lo: offset as u32,
            hi: (offset + items.len()) as u32,
        });
        return index;
    }
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for (p, _) in items.iter() {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0);
    if hi[axis] - lo[axis] <= 0.0 {
        // All points equal: one (large) leaf.
        nodes.push(Node {
            axis: LEAF_NODE,
            split: 0.0,
            lo: offset as u32,
            hi: (offset + items.len()) as u32,
        });
        return index;
    }
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    let split = items[mid].0[axis];
    // Placeholder, children filled in below. Points left of `mid` are <= split, points
    // from `mid` on are >= split: both sides are searched across the plane as needed.
    nodes.push(Node {
        axis: axis as u8,
        split,
        lo: 0,
        hi: 0,
    });
    let (left, right) = items.split_at_mut(mid);
    let l = build(left, offset, nodes);
    let r = build(right, offset + mid, nodes);
    nodes[index as usize].lo = l;
    nodes[index as usize].hi = r;
    index
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize) -> Vec<Point3<f32>> {
        // A deterministic scatter (a low-discrepancy sequence in a 10 cm cube).
        (0..n)
            .map(|i| {
                let f = |k: f32| ((i as f32 * k).fract()) * 0.1;
                Point3::new(f(0.618_034), f(0.754_877_7), f(0.569_840_3))
            })
            .collect()
    }

    #[test]
    fn queries_match_brute_force() {
        let pts = cloud(3000);
        let tree = KdTree::new(&pts).unwrap();
        assert_eq!(tree.len(), 3000);
        let mut out = Vec::new();
        for q in cloud(200)
            .iter()
            .map(|p| [p.x * 1.1 - 0.005, p.y, p.z * 0.9 + 0.01])
        {
            let mut brute: Vec<(f32, usize)> = pts
                .iter()
                .enumerate()
                .map(|(i, p)| (d2(&[p.x, p.y, p.z], &q), i))
                .collect();
            brute.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (i, d) = tree.nearest_within(&q, f32::INFINITY).unwrap();
            assert_eq!(d, brute[0].0);
            assert_eq!(d2(&[pts[i].x, pts[i].y, pts[i].z], &q), brute[0].0);
            assert!(tree.nearest_within(&q, brute[0].0 * 0.99).is_none() || brute[0].0 == 0.0);
            tree.nearest_k(&q, 12, &mut out);
            let got: Vec<f32> = out.iter().map(|e| e.1).collect();
            let want: Vec<f32> = brute[..12].iter().map(|e| e.0).collect();
            assert_eq!(got, want);
            let r = 0.01f32;
            let count = brute.iter().filter(|e| e.0 <= r * r).count();
            assert_eq!(tree.count_within(&q, r), count);
        }
    }

    #[test]
    fn duplicates_and_refusals() {
        let pts = vec![Point3::new(0.5f32, 0.5, 0.5); 100];
        let tree = KdTree::new(&pts).unwrap();
        assert_eq!(tree.count_within(&[0.5, 0.5, 0.5], 0.001), 100);
        let mut out = Vec::new();
        tree.nearest_k(&[0.5, 0.5, 0.6], 5, &mut out);
        assert_eq!(out.len(), 5);
        assert!(KdTree::new(&[]).is_none());
        assert!(KdTree::new(&[Point3::new(f32::NAN, 0.0, 0.0)]).is_none());
    }
}
