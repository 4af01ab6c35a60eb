//! Neighbourhood queries over a cloud (kiddo's immutable k-d tree), by index into the slice
//! the tree was built from.

use std::num::NonZeroUsize;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Point3;

/// Below one `k`-th of the cloud in `k`, [`Neighbours::nearest_any_order`] asks the tree.
const SCAN_SHARE: usize = 16;

/// A k-d tree over a point slice; results are indices into that slice.
pub struct Neighbours {
    tree: ImmutableKdTree<f32, 3>,
    /// The points again, for [`Neighbours::nearest_any_order`]'s scan.
    coords: Vec<[f32; 3]>,
}

impl Neighbours {
    /// Builds the tree; `None` for an empty slice or one kiddo cannot index.
    pub fn new(points: &[Point3<f32>]) -> Option<Self> {
        if points.is_empty() {
            return None;
        }
        let coords: Vec<[f32; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree = ImmutableKdTree::new_from_slice(&coords).ok()?;
        Some(Self { tree, coords })
    }

    pub fn len(&self) -> usize {
        self.coords.len()
    }

    pub fn is_empty(&self) -> bool {
        self.coords.is_empty()
    }

    /// The `k` nearest points to `q`, nearest first (fewer if the cloud is smaller).
    pub fn nearest(&self, q: &Point3<f32>, k: usize, out: &mut Vec<usize>) {
        out.clear();
        let Some(k) = NonZeroUsize::new(k.min(self.len())) else {
            return;
        };
        let found = self
            .tree
            .query(&[q.x, q.y, q.z])
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute();
        out.extend(found.iter().map(|n| n.item as usize));
    }

    /// The `k` nearest points to `q` in no particular order (all of them if the cloud is no
    /// larger). Where `k` is a large share of the cloud (the thesis' angle cloud asks for
    /// 15 % of it, eq. 2.24), a scan of every distance and a selection beats the tree, whose
    /// result heap of `k` entries is paid per point visited; `scratch` holds the distances.
    pub fn nearest_any_order(
        &self,
        q: &Point3<f32>,
        k: usize,
        scratch: &mut Vec<(f32, u32)>,
        out: &mut Vec<usize>,
    ) {
        out.clear();
        let n = self.len();
        if k >= n {
            out.extend(0..n);
            return;
        }
        if k * SCAN_SHARE < n {
            self.nearest(q, k, out);
            return;
        }
        scratch.clear();
        scratch.extend(self.coords.iter().enumerate().map(|(i, c)| {
            let d = [c[0] - q.x, c[1] - q.y, c[2] - q.z];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2], i as u32)
        }));
        if k > 0 {
            scratch.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
        out.extend(scratch[..k].iter().map(|&(_, i)| i as usize));
    }

    /// Every point within `radius` of `q`, in no particular order.
    pub fn within(&self, q: &Point3<f32>, radius: f32, out: &mut Vec<usize>) {
        out.clear();
        let found = self
            .tree
            .query(&[q.x, q.y, q.z])
            .within::<SquaredEuclidean<f32>>(radius * radius)
            .execute();
        out.extend(found.iter().map(|n| n.item as usize));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_and_within_return_indices() {
        let pts: Vec<_> = (0..100)
            .map(|i| Point3::new(i as f32 * 0.01, 0.0, 0.0))
            .collect();
        let n = Neighbours::new(&pts).unwrap();
        let mut out = Vec::new();
        n.nearest(&Point3::new(0.501, 0.0, 0.0), 3, &mut out);
        assert_eq!(out, vec![50, 51, 49]);
        n.within(&Point3::new(0.5, 0.0, 0.0), 0.0205, &mut out);
        out.sort();
        assert_eq!(out, vec![48, 49, 50, 51, 52]);
        n.nearest(&Point3::origin(), 1000, &mut out);
        assert_eq!(out.len(), 100);
        // The scan (k a large share) and the tree (k small) find the same set.
        let mut scratch = Vec::new();
        let q = Point3::new(0.313, 0.001, 0.0);
        let mut expected = Vec::new();
        for k in [0, 2, 30, 99, 100, 150] {
            n.nearest_any_order(&q, k, &mut scratch, &mut out);
            out.sort();
            n.nearest(&q, k, &mut expected);
            expected.sort();
            assert_eq!(out, expected, "k = {k}");
        }
        assert!(Neighbours::new(&[]).is_none());
    }
}
