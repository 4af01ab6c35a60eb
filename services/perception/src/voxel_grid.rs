//! The voxel grid every preprocessing step stands on (thesis 1.2.1, "downsizing").
//!
//! Points inside the workspace box are binned into cubes of `leaf_m`; each occupied cube
//! becomes one point, the mean of its members (PCL's `VoxelGrid`). The grid is dense over the
//! workspace box and kept between frames: a generation counter marks which cells belong to
//! the current frame, so nothing is cleared or allocated per frame in steady state.
//!
//! Because every occupied cell holds exactly one downsampled point, the grid is also the
//! neighbour search of the later steps: the neighbours of a point within `k` cells are found
//! by looking at the `(2k+1)³` cells around it, without a k-d tree.

use nalgebra::Point3;
use shared_types::PointXYZRGB;

use crate::focus_window::PixelWindow;

/// No downsampled point (raw point outside the box, or invalid).
pub const NONE: u32 = u32::MAX;

/// An axis-aligned box (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

impl Aabb {
    pub fn contains(&self, p: &[f32; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }

    pub fn extent(&self) -> [f32; 3] {
        [0, 1, 2].map(|k| self.max[k] - self.min[k])
    }
}

/// Most cells the dense grid may have (128 MB of cell slots): a box of 2 m × 2 m × 1 m at
/// 5 mm. Bigger boxes or finer leaves are refused at configuration time.
pub const MAX_CELLS: usize = 16 * 1024 * 1024;

/// A downsampled cloud with its neighbour structure.
#[derive(Debug, Default)]
pub struct VoxelGrid {
    leaf_m: f32,
    bounds: Option<Aabb>,
    dims: [usize; 3],
    /// Per cell: (generation, downsampled point index).
    cells: Vec<(u32, u32)>,
    generation: u32,
    sums: Vec<[f64; 3]>,
    rgb_sums: Vec<[u32; 3]>,
    counts: Vec<u32>,
    points: Vec<PointXYZRGB>,
    cell_of: Vec<u32>,
    alive: Vec<bool>,
    /// Per raw point of the window read: its downsampled point, or [`NONE`].
    raw_to_voxel: Vec<u32>,
    /// The pixels the last build read, and the width of their frame.
    window: PixelWindow,
    frame_width: usize,
}

/// Consecutive pixels of one cell, summed before they are added to the cell's point.
struct Run {
    cell: u32,
    voxel: u32,
    /// The run's first point; the others are summed as offsets from it.
    origin: [f32; 3],
    offsets: [f32; 3],
    rgb: [u32; 3],
    count: u32,
}

impl Run {
    const EMPTY: Run = Run {
        cell: u32::MAX,
        voxel: NONE,
        origin: [0.0; 3],
        offsets: [0.0; 3],
        rgb: [0; 3],
        count: 0,
    };
}

/// Why a grid cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    #[error("voxel leaf {leaf_m} m must be positive and finite")]
    BadLeaf { leaf_m: f32 },
    #[error("workspace box {min:?}..{max:?} is empty or not finite")]
    BadBox { min: [f32; 3], max: [f32; 3] },
    #[error(
        "workspace box at leaf {leaf_m} m needs {cells} cells, more than {MAX_CELLS}: use a coarser leaf or a smaller box"
    )]
    TooManyCells { leaf_m: f32, cells: usize },
}

/// How many cells a box needs at a leaf size.
pub fn cells_needed(bounds: &Aabb, leaf_m: f32) -> Result<[usize; 3], GridError> {
    if !(leaf_m.is_finite() && leaf_m > 0.0) {
        return Err(GridError::BadLeaf { leaf_m });
    }
    let e = bounds.extent();
    if !e.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(GridError::BadBox {
            min: bounds.min,
            max: bounds.max,
        });
    }
    let dims = e.map(|v| ((v / leaf_m).ceil() as usize).max(1));
    let cells = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
    if cells > MAX_CELLS {
        return Err(GridError::TooManyCells { leaf_m, cells });
    }
    Ok(dims)
}

impl VoxelGrid {
    /// Bins `raw` (all of a frame, NaN allowed) into the grid; points outside `bounds` or not
    /// finite are left out. Reuses every buffer of the previous frame.
    pub fn build(
        &mut self,
        raw: &[PointXYZRGB],
        bounds: Aabb,
        leaf_m: f32,
    ) -> Result<(), GridError> {
        self.build_window(
            raw,
            raw.len(),
            PixelWindow::full(raw.len(), 1),
            bounds,
            leaf_m,
            |_, p| *p,
        )
    }

    /// [`Self::build`] reading only the pixels of `window` of a frame `frame_width` wide
    /// (row-major), each as `map(frame index, pixel)` gives it: a change of frame is done in
    /// the same pass, so the frame is read once. [`Self::voxel_of_raw`] takes the frame's
    /// indices.
    pub fn build_window(
        &mut self,
        raw: &[PointXYZRGB],
        frame_width: usize,
        window: PixelWindow,
        bounds: Aabb,
        leaf_m: f32,
        mut map: impl FnMut(usize, &PointXYZRGB) -> PointXYZRGB,
    ) -> Result<(), GridError> {
        assert!(
            window.u1 <= frame_width && window.v1 * frame_width <= raw.len(),
            "window {window:?} outside a frame of {} points, {frame_width} wide",
            raw.len()
        );
        let dims = cells_needed(&bounds, leaf_m)?;
        let n_cells = dims[0] * dims[1] * dims[2];
        if self.cells.len() != n_cells || self.dims != dims {
            self.cells.clear();
            self.cells.resize(n_cells, (0, NONE));
            self.generation = 0;
        }
        self.dims = dims;
        self.leaf_m = leaf_m;
        self.bounds = Some(bounds);
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            // Wrapped after 4 billion frames: stale generations could alias; clear once.
            self.cells.iter_mut().for_each(|c| *c = (0, NONE));
            self.generation = 1;
        }
        self.sums.clear();
        self.rgb_sums.clear();
        self.counts.clear();
        self.cell_of.clear();
        self.raw_to_voxel.clear();
        self.raw_to_voxel.resize(window.area(), NONE);
        self.window = window;
        self.frame_width = frame_width;
        let gen_now = self.generation;
        // Most of the work on 307k points, so the cell arithmetic is inlined: by the
        // reciprocal of the leaf, in `u32` (at most MAX_CELLS cells) from floats clamped into
        // the grid, which the compiler converts without the saturation checks of an
        // unclamped cast. Neighbouring pixels mostly fall into the cell of the last one (a 1 cm
        // leaf holds about 6 pixels of a row at 1 m): such a run is summed in registers, as
        // `f32` offsets from its first point (under a leaf, so nothing is lost), and added to
        // its cell's `f64` sums once, when the cell changes; the dense grid, megabytes large,
        // is looked up once a run. Together 1.45× faster than a lookup and an `f64` sum in
        // memory per pixel (the mug scene's 307k pixels).
        let inv_leaf = 1.0 / leaf_m;
        let (lo, hi) = (bounds.min, bounds.max);
        let top = dims.map(|d| d as f32 - 0.5);
        let (dx, dy) = (dims[0] as u32, dims[1] as u32);
        let mut run = Run::EMPTY;
        let mut slot_of_raw = 0usize;
        for row in window.rows(frame_width) {
            let first = row.start;
            for (j, p) in raw[row].iter().enumerate() {
                let here = slot_of_raw;
                slot_of_raw += 1;
                let p = &map(first + j, p);
                // Inside the box (NaN compares false, so it is left out too); one branch.
                let inside = (p.x >= lo[0])
                    & (p.x <= hi[0])
                    & (p.y >= lo[1])
                    & (p.y <= hi[1])
                    & (p.z >= lo[2])
                    & (p.z <= hi[2]);
                if !inside {
                    continue;
                }
                let index = |v: f32, k: usize| ((v - lo[k]) * inv_leaf).max(0.0).min(top[k]) as u32;
                let cell = (index(p.z, 2) * dy + index(p.y, 1)) * dx + index(p.x, 0);
                if cell != run.cell {
                    self.flush(&run);
                    let slot = &mut self.cells[cell as usize];
                    let v = if slot.0 == gen_now {
                        slot.1
                    } else {
                        let v = self.counts.len() as u32;
                        *slot = (gen_now, v);
                        self.sums.push([0.0; 3]);
                        self.rgb_sums.push([0; 3]);
                        self.counts.push(0);
                        self.cell_of.push(cell);
                        v
                    };
                    run = Run {
                        cell,
                        voxel: v,
                        origin: [p.x, p.y, p.z],
                        ..Run::EMPTY
                    };
                }
                run.offsets[0] += p.x - run.origin[0];
                run.offsets[1] += p.y - run.origin[1];
                run.offsets[2] += p.z - run.origin[2];
                let (r, g, b) = p.rgb_bytes();
                run.rgb[0] += u32::from(r);
                run.rgb[1] += u32::from(g);
                run.rgb[2] += u32::from(b);
                run.count += 1;
                self.raw_to_voxel[here] = run.voxel;
            }
        }
        self.flush(&run);
        self.points.clear();
        self.points
            .extend(
                self.sums
                    .iter()
                    .zip(&self.rgb_sums)
                    .zip(&self.counts)
                    .map(|((s, c), &n)| {
                        let nf = f64::from(n);
                        let px = |v: u32| (v / n) as u8;
                        PointXYZRGB::new(
                            (s[0] / nf) as f32,
                            (s[1] / nf) as f32,
                            (s[2] / nf) as f32,
                            PointXYZRGB::pack_rgb(px(c[0]), px(c[1]), px(c[2])),
                        )
                    }),
            );
        self.alive.clear();
        self.alive.resize(self.points.len(), true);
        Ok(())
    }

    /// Adds a run of pixels of one cell to its downsampled point's sums.
    fn flush(&mut self, run: &Run) {
        if run.count == 0 {
            return;
        }
        let k = run.voxel as usize;
        let n = f64::from(run.count);
        for a in 0..3 {
            self.sums[k][a] += n * f64::from(run.origin[a]) + f64::from(run.offsets[a]);
            self.rgb_sums[k][a] += run.rgb[a];
        }
        self.counts[k] += run.count;
    }

    pub fn leaf_m(&self) -> f32 {
        self.leaf_m
    }

    /// Downsampled points (alive or not).
    pub fn points(&self) -> &[PointXYZRGB] {
        &self.points
    }

    pub fn position(&self, i: usize) -> Point3<f32> {
        let p = &self.points[i];
        Point3::new(p.x, p.y, p.z)
    }

    /// Raw points that went into downsampled point `i`.
    pub fn count(&self, i: usize) -> u32 {
        self.counts[i]
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    pub fn is_alive(&self, i: usize) -> bool {
        self.alive[i]
    }

    pub fn alive_count(&self) -> usize {
        self.alive.iter().filter(|a| **a).count()
    }

    /// Removes point `i` from later steps (it stays in `points()`).
    pub fn remove(&mut self, i: usize) {
        self.alive[i] = false;
    }

    pub fn alive_mask(&self) -> &[bool] {
        &self.alive
    }

    /// Moves downsampled point `i` (smoothing); it stays in its cell.
    pub fn set_position(&mut self, i: usize, p: [f32; 3]) {
        self.points[i].x = p[0];
        self.points[i].y = p[1];
        self.points[i].z = p[2];
    }

    /// The downsampled point raw point `raw` went into, if any.
    pub fn voxel_of_raw(&self, raw: usize) -> Option<usize> {
        let w = &self.window;
        let (u, v) = (raw % self.frame_width.max(1), raw / self.frame_width.max(1));
        if !w.contains(u, v) {
            return None;
        }
        self.raw_to_voxel
            .get((v - w.v0) * w.width() + (u - w.u0))
            .copied()
            .filter(|v| *v != NONE)
            .map(|v| v as usize)
    }

    /// Calls `f(j)` for every alive point `j != i` whose cell is within `reach` cells of
    /// point `i`'s cell (a cube of `(2·reach + 1)³` cells).
    pub fn for_each_neighbor(&self, i: usize, reach: usize, mut f: impl FnMut(usize)) {
        let cell = self.cell_of[i] as usize;
        let [dx, dy] = [self.dims[0], self.dims[1]];
        let c = [cell % dx, (cell / dx) % dy, cell / (dx * dy)];
        let lo = c.map(|v| v.saturating_sub(reach));
        let hi = [0, 1, 2].map(|k| (c[k] + reach).min(self.dims[k] - 1));
        let gen_now = self.generation;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = (z * dy + y) * dx;
                for x in lo[0]..=hi[0] {
                    let (g, j) = self.cells[row + x];
                    if g == gen_now && j as usize != i && self.alive[j as usize] {
                        f(j as usize);
                    }
                }
            }
        }
    }

    /// Cells needed to cover `radius_m`.
    pub fn reach_for(&self, radius_m: f32) -> usize {
        ((radius_m / self.leaf_m).ceil() as usize).max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds() -> Aabb {
        Aabb {
            min: [0.0; 3],
            max: [1.0; 3],
        }
    }

    #[test]
    fn points_in_one_cell_become_their_mean() {
        let raw = vec![
            PointXYZRGB::new(0.101, 0.101, 0.101, PointXYZRGB::pack_rgb(10, 0, 0)),
            PointXYZRGB::new(0.109, 0.109, 0.109, PointXYZRGB::pack_rgb(20, 0, 0)),
            PointXYZRGB::new(0.5, 0.5, 0.5, 0),
            PointXYZRGB::INVALID,
            PointXYZRGB::new(2.0, 0.5, 0.5, 0), // outside the box
        ];
        let mut g = VoxelGrid::default();
        g.build(&raw, bounds(), 0.01).unwrap();
        assert_eq!(g.len(), 2);
        assert!((g.points()[0].x - 0.105).abs() < 1e-6);
        assert_eq!(g.points()[0].rgb_bytes().0, 15);
        assert_eq!(g.count(0), 2);
        assert_eq!(g.voxel_of_raw(1), Some(0));
        assert_eq!(g.voxel_of_raw(3), None);
        assert_eq!(g.voxel_of_raw(4), None);
    }

    #[test]
    fn runs_and_revisited_cells_give_each_cell_the_mean_of_all_its_points() {
        // Rows of a 64-pixel-wide "frame": runs of 1..7 pixels in one cell, cells left and
        // entered again (next row), NaN holes, points on the box's upper faces.
        let mut raw = Vec::new();
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32
        };
        for i in 0..64 * 40 {
            let run = (i / 5) % 9;
            let p = match i % 23 {
                0 => PointXYZRGB::INVALID,
                1 => PointXYZRGB::new(1.0, 1.0, 1.0, 0x00ff_ffff),
                _ => PointXYZRGB::new(
                    0.3 + 0.01 * run as f32 + 0.01 * next(),
                    0.5 + 0.002 * (i / 64) as f32,
                    0.7 + 0.001 * next(),
                    PointXYZRGB::pack_rgb((i % 256) as u8, 7, 200),
                ),
            };
            raw.push(p);
        }
        let mut g = VoxelGrid::default();
        g.build_window(
            &raw,
            64,
            PixelWindow::full(64, 40),
            bounds(),
            0.01,
            |_, p| *p,
        )
        .unwrap();
        // One point at a time, in f64, keyed by cell.
        let mut reference: std::collections::HashMap<[usize; 3], ([f64; 3], [u32; 3], u32)> =
            Default::default();
        for p in raw.iter().filter(|p| bounds().contains(&[p.x, p.y, p.z])) {
            // The grid's own arithmetic (by the leaf's reciprocal), so a point on a cell
            // boundary falls on the same side.
            let c = [p.x, p.y, p.z].map(|v| ((v * (1.0 / 0.01f32)) as usize).min(99));
            let e = reference.entry(c).or_default();
            e.0[0] += f64::from(p.x);
            e.0[1] += f64::from(p.y);
            e.0[2] += f64::from(p.z);
            let (r, gg, b) = p.rgb_bytes();
            e.1[0] += u32::from(r);
            e.1[1] += u32::from(gg);
            e.1[2] += u32::from(b);
            e.2 += 1;
        }
        assert_eq!(g.len(), reference.len());
        for i in 0..g.len() {
            let cell = g.cell_of[i] as usize;
            let c = [cell % 100, (cell / 100) % 100, cell / 10_000];
            let (sum, rgb, n) = reference[&c];
            assert_eq!(g.count(i), n, "cell {c:?}");
            let p = g.points()[i];
            for (k, v) in [p.x, p.y, p.z].into_iter().enumerate() {
                assert!(
                    (f64::from(v) - sum[k] / f64::from(n)).abs() < 1e-6,
                    "cell {c:?}"
                );
            }
            let (r, gg, b) = p.rgb_bytes();
            assert_eq!([r, gg, b], rgb.map(|v| (v / n) as u8), "cell {c:?}");
        }
        // The upper corner of the box is in the last cell, not outside the grid.
        assert_eq!(g.voxel_of_raw(1).map(|v| g.cell_of[v]), Some(999_999));
    }

    #[test]
    fn neighbours_come_from_the_surrounding_cells_only_and_skip_removed_points() {
        let raw: Vec<_> = (0..10)
            .map(|i| PointXYZRGB::new(0.005 + i as f32 * 0.01, 0.5, 0.5, 0))
            .collect();
        let mut g = VoxelGrid::default();
        g.build(&raw, bounds(), 0.01).unwrap();
        let mut n = vec![];
        g.for_each_neighbor(4, 1, |j| n.push(j));
        n.sort();
        assert_eq!(n, [3, 5]);
        g.remove(5);
        let mut n = vec![];
        g.for_each_neighbor(4, 2, |j| n.push(j));
        n.sort();
        assert_eq!(n, [2, 3, 6]);
    }

    #[test]
    fn the_grid_is_reused_between_frames() {
        let mut g = VoxelGrid::default();
        let a = vec![PointXYZRGB::new(0.5, 0.5, 0.5, 0)];
        let b = vec![
            PointXYZRGB::new(0.2, 0.2, 0.2, 0),
            PointXYZRGB::new(0.9, 0.9, 0.9, 0),
        ];
        g.build(&a, bounds(), 0.01).unwrap();
        g.build(&b, bounds(), 0.01).unwrap();
        assert_eq!(g.len(), 2);
        let mut n = 0;
        g.for_each_neighbor(0, 100, |_| n += 1);
        assert_eq!(n, 1, "the first frame's point is gone");
    }

    #[test]
    fn oversize_grids_and_bad_leaves_are_refused() {
        let big = Aabb {
            min: [-50.0; 3],
            max: [50.0; 3],
        };
        assert!(matches!(
            cells_needed(&big, 0.01),
            Err(GridError::TooManyCells { .. })
        ));
        assert!(matches!(
            cells_needed(&bounds(), f32::NAN),
            Err(GridError::BadLeaf { .. })
        ));
        let empty = Aabb {
            min: [0.0; 3],
            max: [0.0, 1.0, 1.0],
        };
        assert!(matches!(
            cells_needed(&empty, 0.01),
            Err(GridError::BadBox { .. })
        ));
    }
}
