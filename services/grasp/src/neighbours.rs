//! Neighbourhood queries over a cloud (kiddo's immutable k-d tree), by index into the slice
//! the tree was built from.

use std::num::NonZeroUsize;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Point3;

/// A k-d tree over a point slice; results are indices into that slice.
pub struct Neighbours {
    tree: ImmutableKdTree<f32, 3>,
    len: usize,
}

impl Neighbours {
    /// Builds the tree; `None` for an empty slice or one kiddo cannot index.
    pub fn new(points: &[Point3<f32>]) -> Option<Self> {
        if points.is_empty() {
            return None;
        }
        let coords: Vec<[f32; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree = ImmutableKdTree::new_from_slice(&coords).ok()?;
        Some(Self {
            tree,
            len: points.len(),
        })
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The `k` nearest points to `q`, nearest first (fewer if the cloud is smaller).
    pub fn nearest(&self, q: &Point3<f32>, k: usize, out: &mut Vec<usize>) {
        out.clear();
        let Some(k) = NonZeroUsize::new(k.min(self.len)) else {
            return;
        };
        let found = self
            .tree
            .query(&[q.x, q.y, q.z])
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute();
        out.extend(found.iter().map(|n| n.item as usize));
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
        assert!(Neighbours::new(&[]).is_none());
    }
}
