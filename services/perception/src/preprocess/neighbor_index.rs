//! The fixed-radius neighbour search of the preprocessing steps: points binned into cubes as
//! large as the search radius `r`, so the neighbours of any position are in the 3 × 3 × 3
//! bins around it.
//!
//! The voxel grid answers the same question ([`VoxelGrid::for_each_neighbor`]) by looking at
//! every cell within `⌈r/leaf⌉` cells: `(2⌈r/leaf⌉ + 1)³` of them, 343 per point for 2.5 cm at
//! 1 cm voxels, nearly all empty on a surface, at about 2 ns each. Here a query reads 9 runs
//! of bins (a run is 3 bins of one row, stored one after the other) and then only points:
//! on the simulator's table scene (22 k voxels) smoothing took half as long as on the grid
//! cells. Smaller bins (r/2, r/3) cut the points looked at but not the time: the extra runs
//! cost more than the points saved.
//!
//! Building costs two passes over the points and one over the bins (a few hundred
//! microseconds per frame), and nothing is allocated once the buffers have grown. Each step
//! builds it for its own radius from the points alive at that moment; the steps that remove
//! points do so after all their queries, so the index stays valid while it is used.

use nalgebra::Point3;

use crate::voxel_grid::VoxelGrid;

/// Most bins (16 MB of offsets); a box too large for the radius gets larger bins, which stays
/// correct and only makes queries look at more points.
const MAX_BINS: usize = 4 * 1024 * 1024;

/// Points binned by position (see the module doc).
#[derive(Debug, Default)]
pub struct NeighborIndex {
    bin_m: f32,
    origin: [f32; 3],
    dims: [usize; 3],
    /// Per bin, where its points start in `ids` / `positions`; one more entry at the end.
    starts: Vec<u32>,
    /// Point ids, grouped by bin.
    ids: Vec<u32>,
    /// Their positions, in the same order.
    positions: Vec<Point3<f32>>,
    /// Per input point, its bin (build only).
    bin_of: Vec<u32>,
}

impl NeighborIndex {
    /// Bins the alive points of `grid` (ids are grid indices) for queries of `radius_m`.
    pub fn build_alive(&mut self, grid: &VoxelGrid, radius_m: f32) {
        self.build(
            (0..grid.len())
                .filter(|&i| grid.is_alive(i))
                .map(|i| (i as u32, grid.position(i))),
            radius_m,
        );
    }

    /// Bins `points` (id, position; non-finite ones are left out) for queries of `radius_m`
    /// (other radii are answered exactly too, a larger one by looking at more bins). The
    /// iterator is walked three times.
    pub fn build(
        &mut self,
        points: impl Iterator<Item = (u32, Point3<f32>)> + Clone,
        radius_m: f32,
    ) {
        self.ids.clear();
        self.positions.clear();
        self.bin_of.clear();
        self.starts.clear();
        let finite = |p: &Point3<f32>| p.x.is_finite() && p.y.is_finite() && p.z.is_finite();
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for (_, p) in points.clone().filter(|(_, p)| finite(p)) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if lo[0] > hi[0] || radius_m.is_nan() || radius_m <= 0.0 {
            self.dims = [0; 3];
            return;
        }
        let extent = [0, 1, 2].map(|k| hi[k] - lo[k]);
        let mut bin_m = radius_m;
        let bins_for = |b: f32| extent.map(|e| (e / b) as usize + 1);
        let count = |d: &[usize; 3]| d.iter().fold(1usize, |a, &b| a.saturating_mul(b));
        let mut dims = bins_for(bin_m);
        while count(&dims) > MAX_BINS {
            bin_m *= 1.5;
            dims = bins_for(bin_m);
        }
        self.bin_m = bin_m;
        self.origin = lo;
        self.dims = dims;
        let n_bins = count(&dims);
        self.starts.resize(n_bins + 1, 0);
        // Counting sort: count per bin, running sums as bin ends, then fill each bin from its
        // end; afterwards `starts[b]` is where bin b begins.
        for (_, p) in points.clone().filter(|(_, p)| finite(p)) {
            let b = self.bin(&p);
            self.bin_of.push(b as u32);
            self.starts[b] += 1;
        }
        let mut sum = 0u32;
        for s in self.starts.iter_mut() {
            sum += *s;
            *s = sum;
        }
        let n = sum as usize;
        self.ids.resize(n, 0);
        self.positions.resize(n, Point3::origin());
        for (k, (id, p)) in points.filter(|(_, p)| finite(p)).enumerate() {
            let b = self.bin_of[k] as usize;
            self.starts[b] -= 1;
            let at = self.starts[b] as usize;
            self.ids[at] = id;
            self.positions[at] = p;
        }
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    #[inline]
    fn bin_coords(&self, p: &Point3<f32>) -> [usize; 3] {
        // Saturating float → int casts: positions left of the box give 0, right of it the
        // last bin (queries may come from points not in the index).
        [0, 1, 2].map(|k| (((p[k] - self.origin[k]) / self.bin_m) as usize).min(self.dims[k] - 1))
    }

    /// The bins that hold every point within `radius_m` of `p`, per axis (inclusive).
    #[inline]
    fn range(&self, p: &Point3<f32>, radius_m: f32) -> ([usize; 3], [usize; 3]) {
        let lo = [0, 1, 2].map(|k| {
            (((p[k] - radius_m - self.origin[k]) / self.bin_m) as usize).min(self.dims[k] - 1)
        });
        let hi = [0, 1, 2].map(|k| {
            (((p[k] + radius_m - self.origin[k]) / self.bin_m) as usize).min(self.dims[k] - 1)
        });
        (lo, hi)
    }

    #[inline]
    fn bin(&self, p: &Point3<f32>) -> usize {
        let c = self.bin_coords(p);
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Calls `f(id, position, squared distance)` for every indexed point within `radius_m` of
    /// `p` (itself included, if it is indexed).
    #[inline]
    pub fn for_each_within(
        &self,
        p: &Point3<f32>,
        radius_m: f32,
        mut f: impl FnMut(u32, &Point3<f32>, f32),
    ) {
        if self.dims[0] == 0 || !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return;
        }
        let r2 = radius_m * radius_m;
        let (lo, hi) = self.range(p, radius_m);
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                // Bins lo.x..=hi.x of a row are consecutive: one run of points.
                let row = (z * self.dims[1] + y) * self.dims[0];
                let from = self.starts[row + lo[0]] as usize;
                let to = self.starts[row + hi[0] + 1] as usize;
                for (id, q) in self.ids[from..to].iter().zip(&self.positions[from..to]) {
                    let d2 = (q - p).norm_squared();
                    if d2 <= r2 {
                        f(*id, q, d2);
                    }
                }
            }
        }
    }
}

/// A neighbour found by [`NeighborIndex::gather_within`]: point `id` at `offset` from the
/// query point (m), at squared distance `d2` (m²).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Neighbor {
    pub offset: [f32; 3],
    pub d2: f32,
    pub id: u32,
}

impl Neighbor {
    /// Neighbour `id` at `offset` from the query point.
    pub fn new(id: u32, offset: [f32; 3]) -> Self {
        let [x, y, z] = offset;
        Self {
            offset,
            d2: x * x + y * y + z * z,
            id,
        }
    }
}

/// The neighbours of one query ([`NeighborIndex::gather_within`]): a slice of [`Neighbor`]s.
///
/// The buffer behind it only grows: a query writes every candidate it looks at and keeps the
/// ones within the radius, so it needs room for all candidates; shrinking the buffer to the
/// result and growing it again at the next query would write every slot twice.
#[derive(Debug, Clone, Default)]
pub struct Neighbors {
    buf: Vec<Neighbor>,
    len: usize,
}

impl Neighbors {
    pub fn clear(&mut self) {
        self.len = 0;
    }

    pub fn push(&mut self, n: Neighbor) {
        self.reserve_for(1);
        self.buf[self.len] = n;
        self.len += 1;
    }

    /// Makes room for `more` entries after the current ones.
    #[inline]
    fn reserve_for(&mut self, more: usize) {
        if self.buf.len() < self.len + more {
            self.buf.resize(self.len + more, Neighbor::default());
        }
    }
}

impl std::ops::Deref for Neighbors {
    type Target = [Neighbor];

    fn deref(&self) -> &[Neighbor] {
        &self.buf[..self.len]
    }
}

impl NeighborIndex {
    /// Writes every indexed point within `radius_m` of `p` (itself included, if indexed) into
    /// `out` (cleared first), in no particular order.
    ///
    /// Same answer as [`Self::for_each_within`], faster for dense neighbourhoods: every
    /// candidate is written and the write position only advances for those within the
    /// radius, so the loop has no branch on the distance (which a surface makes
    /// unpredictable: about half the candidates of the 27 bins are within the radius).
    pub fn gather_within(&self, p: &Point3<f32>, radius_m: f32, out: &mut Neighbors) {
        out.clear();
        if self.dims[0] == 0 || !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return;
        }
        let r2 = radius_m * radius_m;
        let (lo, hi) = self.range(p, radius_m);
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let from = self.starts[row + lo[0]] as usize;
                let to = self.starts[row + hi[0] + 1] as usize;
                // Room for every candidate of the run; only those inside are kept.
                out.reserve_for(to - from);
                let mut len = out.len;
                for (id, q) in self.ids[from..to].iter().zip(&self.positions[from..to]) {
                    let n = Neighbor::new(*id, [q.x - p.x, q.y - p.y, q.z - p.z]);
                    let inside = n.d2 <= r2;
                    out.buf[len] = n;
                    len += usize::from(inside);
                }
                out.len = len;
            }
        }
    }

    /// How many indexed points other than `skip` lie within `radius_m` of `p`, counting up
    /// to `limit` only (the search stops there). The row of bins through `p` comes first:
    /// on a surface it holds most of the neighbours, so "at least 4" is usually answered
    /// after a few points.
    pub fn count_within(&self, p: &Point3<f32>, radius_m: f32, skip: u32, limit: usize) -> usize {
        if limit == 0
            || self.dims[0] == 0
            || !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite())
        {
            return 0;
        }
        let r2 = radius_m * radius_m;
        let (lo, hi) = self.range(p, radius_m);
        let c = self.bin_coords(p);
        let mut count = 0;
        let rows = std::iter::once((c[1], c[2])).chain(
            (lo[2]..=hi[2])
                .flat_map(|z| (lo[1]..=hi[1]).map(move |y| (y, z)))
                .filter(|&yz| yz != (c[1], c[2])),
        );
        for (y, z) in rows {
            let row = (z * self.dims[1] + y) * self.dims[0];
            let from = self.starts[row + lo[0]] as usize;
            let to = self.starts[row + hi[0] + 1] as usize;
            for (id, q) in self.ids[from..to].iter().zip(&self.positions[from..to]) {
                if *id != skip && (q - p).norm_squared() <= r2 {
                    count += 1;
                    if count == limit {
                        return count;
                    }
                }
            }
        }
        count
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn finds_exactly_the_points_within_the_radius() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut points: Vec<Point3<f32>> = (0..3000)
            .map(|_| {
                Point3::new(
                    rng.random_range(-0.3..0.5),
                    rng.random_range(0.0..0.2),
                    rng.random_range(1.0..1.1),
                )
            })
            .collect();
        points[17] = Point3::new(f32::NAN, 0.0, 0.0);
        let mut index = NeighborIndex::default();
        let r = 0.03;
        index.build(points.iter().enumerate().map(|(i, p)| (i as u32, *p)), r);
        for (i, p) in points.iter().enumerate().step_by(7) {
            let mut found = Vec::new();
            index.for_each_within(p, r, |id, q, d2| {
                assert_eq!(*q, points[id as usize]);
                assert!((d2 - (q - p).norm_squared()).abs() < 1e-9);
                found.push(id);
            });
            found.sort();
            let expected: Vec<u32> = (0..points.len() as u32)
                .filter(|&j| (points[j as usize] - p).norm_squared() <= r * r)
                .collect();
            assert_eq!(found, expected, "point {i}");
        }
        // Gathering agrees with the full search.
        let mut gathered = Neighbors::default();
        for p in points.iter().step_by(5) {
            let mut all = Vec::new();
            index.for_each_within(p, r, |id, q, d2| all.push((id, *q, d2)));
            index.gather_within(p, r, &mut gathered);
            assert_eq!(gathered.len(), all.len());
            for (g, (id, q, d2)) in gathered.iter().zip(&all) {
                assert_eq!((g.id, g.d2), (*id, *d2));
                assert_eq!(g.offset, [q.x - p.x, q.y - p.y, q.z - p.z]);
            }
        }
        // Counting with a limit agrees with the full search.
        for (i, p) in points.iter().enumerate().step_by(11) {
            let mut all = 0;
            index.for_each_within(p, r, |id, _, _| all += usize::from(id as usize != i));
            assert_eq!(index.count_within(p, r, i as u32, usize::MAX), all);
            assert_eq!(index.count_within(p, r, i as u32, 3), all.min(3));
        }
        // A smaller query radius and a query point outside the indexed box.
        let far = Point3::new(2.0, 0.1, 1.05);
        index.for_each_within(&far, 0.01, |_, _, _| panic!("nothing near {far}"));
    }

    #[test]
    fn an_empty_or_all_nan_input_gives_no_neighbours() {
        let mut index = NeighborIndex::default();
        index.build(std::iter::empty(), 0.02);
        index.for_each_within(&Point3::origin(), 0.02, |_, _, _| panic!());
        index.build([(0, Point3::new(f32::NAN, 0.0, 0.0))].into_iter(), 0.02);
        index.for_each_within(&Point3::origin(), 0.02, |_, _, _| panic!());
    }

    #[test]
    fn a_huge_box_for_the_radius_gets_coarser_bins_and_stays_exact() {
        let points = [
            Point3::new(-50.0f32, -50.0, -50.0),
            Point3::new(50.0, 50.0, 50.0),
            Point3::new(50.001, 50.0, 50.0),
        ];
        let mut index = NeighborIndex::default();
        index.build(
            points.iter().enumerate().map(|(i, p)| (i as u32, *p)),
            0.001,
        );
        assert!(index.starts.len() <= MAX_BINS + 1);
        let mut found = Vec::new();
        index.for_each_within(&points[1], 0.001, |id, _, _| found.push(id));
        found.sort();
        assert_eq!(found, [1, 2]);
    }
}
