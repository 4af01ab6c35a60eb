//! The implicit function whose zero set is the surface: negative inside, positive outside,
//! defined on every node of a grid over the cloud.
//!
//! 1. **Free space and the outside.** A node further than `hole_closing_m` (G) from every
//!    point is free. The outside is grown from the grid's border through free nodes (flood
//!    fill), then dilated back by G (a distance transform): a morphological closing of the
//!    points, so holes up to about 2G wide do not let the outside into the object. With
//!    `close_bottom`, nodes below the bottom cut are not free either, and a floor at the cut
//!    under the object's footprint counts as points: the unseen, open bottom is no way in,
//!    even where the walls' lowest seen points stay up to ≈ 2G above the cut.
//! 2. **Orientation.** Each PCA normal is turned towards the side nearer to the outside
//!    (the distance to the flooded region sampled a little in front of and behind the point);
//!    where both sides are equally near (thin walls) it points away from the centroid.
//! 3. **Signed distance.** Each node takes the points within the kernel radius R, weighted
//!    `(1 − d²/R²)⁴`, and their weighted centroid `c` and mean normal `n̄`: the distance to
//!    that average plane, `(x − c)·n̄` (a moving-least-squares plane fit; averaging the
//!    normals first outvotes the PCA normals that 1 mm noise turns badly, which per-point
//!    tangent distances, Kolluri's IMLS, do not: those gave handles at box edges). It is
//!    blended with a small-weight prior: the distance to the nearest point, signed by the
//!    inside/outside of step 1. Near the points the plane rules (noise is averaged over the
//!    kernel); away from them, and across holes, the prior does. Walls thinner than about R
//!    (a can's rim) mix both sides' normals and come out rounded or with small handles.
//! 4. **Bottom.** With `close_bottom`, `f = max(f, z_cut − z)`: the surface is cut flat at the
//!    bottom height, which closes the unseen face exactly there.

use crate::MeshError;
use crate::config::MeshConfig;
use crate::grid::{Grid, distance_transform, flood_from_border};

/// Weight of the inside/outside prior against the kernel sum (a kernel over a surface with
/// a point every 2 mm cell and R = 5 mm sums to ≈ 4).
const PRIOR_WEIGHT: f32 = 0.05;

/// The sampled implicit function and what was decided on the way.
pub(crate) struct Field {
    pub grid: Grid,
    pub values: Vec<f32>,
    /// The bottom cut (m), with `close_bottom`.
    pub bottom_z: Option<f32>,
    /// Kernel radius R (m).
    pub support_radius: f32,
    /// Hole closing distance G actually used (m): at least 1.5 voxels.
    pub hole_closing: f32,
    /// Normals that step 2 turned around.
    pub flipped_normals: usize,
    /// Normals oriented by the centroid because both sides were equally near the outside.
    pub ambiguous_normals: usize,
}

/// Builds the field for finite `points` (each standing for `weights` input points) with
/// unoriented unit `normals` (oriented in place); `spacing` is the median distance to the
/// k-th neighbour (m).
pub(crate) fn build(
    points: &[[f32; 3]],
    weights: &[f32],
    normals: &mut [[f32; 3]],
    spacing: f32,
    config: &MeshConfig,
) -> Result<Field, MeshError> {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    if extent.iter().filter(|&&e| e > 0.0).count() < 2 {
        return Err(MeshError::DegenerateCloud { extent_m: extent });
    }
    let bottom_z = config
        .close_bottom
        .then(|| quantile_z(points, config.bottom_quantile));

    // Grid spacing, kernel radius and padding; coarser until the grid fits. A sparse cloud
    // widens the kernel (see `support_spacing_factor`), and the grid with it: nodes finer
    // than the kernel resolves cost triangles and add nothing.
    let mut h = config
        .voxel_m
        .max(config.support_spacing_factor * spacing / config.support_radius_voxels);
    let (grid, radius, closing) = loop {
        let radius =
            (config.support_radius_voxels * h).max(config.support_spacing_factor * spacing);
        let closing = config.hole_closing_m.max(1.5 * h);
        let pad = radius.max(closing) + 2.0 * h;
        let mut origin = [lo[0] - pad, lo[1] - pad, lo[2] - pad];
        if let Some(z) = bottom_z {
            origin[2] = z - 2.0 * h;
        }
        let dims = [0, 1, 2].map(|a| ((hi[a] + pad - origin[a]) / h).ceil() as usize + 1);
        let nodes = dims.iter().product::<usize>();
        if nodes <= config.max_grid_nodes {
            break (Grid { origin, h, dims }, radius, closing);
        }
        h *= (nodes as f32 / config.max_grid_nodes as f32).cbrt() * 1.01;
    };
    let n = grid.len();

    // 1. Free space, the flooded outside, the closing.
    let mut seeds = vec![false; n];
    for p in points {
        seeds[grid.nearest_node(p)] = true;
    }
    let to_points = distance_transform(&grid, &seeds);
    drop(seeds);
    let closing_nodes2 = (closing / h).powi(2);
    let below = |k: usize| bottom_z.is_some_and(|z| grid.origin[2] + h * (k as f32) < z);
    let mut free: Vec<bool> = (0..n)
        .map(|m| to_points[m] >= closing_nodes2 && !below(grid.coords(m)[2]))
        .collect();
    let mut flooded = flood_from_border(&grid, &free);
    if let Some(b) = bottom_z {
        seal_bottom(&grid, points, closing, b, &mut free, &mut flooded);
    }
    drop(free);
    let to_outside2 = distance_transform(&grid, &flooded);
    drop(flooded);
    let to_outside: Vec<f32> = to_outside2.iter().map(|d| d.sqrt() * h).collect();
    drop(to_outside2);

    // 2. Orientation.
    let centroid = {
        let mut c = [0f64; 3];
        for p in points {
            for a in 0..3 {
                c[a] += p[a] as f64;
            }
        }
        c.map(|x| (x / points.len() as f64) as f32)
    };
    let step = (1.5 * h).max(0.5 * radius);
    let (mut flipped, mut ambiguous) = (0, 0);
    // Which side is nearer to the outside: the flooded region, and with `close_bottom` the
    // space below the cut (as its own term: mixing both into one distance would blur the
    // side walls' lowest points, which are near the cut on both sides).
    let below_cut = |x: &[f32; 3]| bottom_z.map_or(0.0, |b| (x[2] - b).clamp(0.0, closing));
    for (p, nrm) in points.iter().zip(normals.iter_mut()) {
        let (ahead, behind) = (add(p, nrm, step), add(p, nrm, -step));
        let towards = grid.interpolate(&to_outside, &behind)
            - grid.interpolate(&to_outside, &ahead)
            + below_cut(&behind)
            - below_cut(&ahead);
        let flip = if towards.abs() > 0.25 * h {
            towards < 0.0
        } else {
            ambiguous += 1;
            let away = [p[0] - centroid[0], p[1] - centroid[1], p[2] - centroid[2]];
            dot(nrm, &away) < 0.0
        };
        if flip {
            *nrm = nrm.map(|x| -x);
            flipped += 1;
        }
    }

    // 3. Kernel sums per node (only the nodes some kernel reaches get a slot): weight,
    // weighted offset to the points, weighted normal.
    let mut slot = vec![u32::MAX; n];
    let mut sums: Vec<[f32; 7]> = Vec::new();
    let r2 = radius * radius;
    let reach = radius / h;
    for ((p, nrm), &weight) in points.iter().zip(normals.iter()).zip(weights) {
        let g = grid.to_grid(p);
        let range = |a: usize| {
            let from = (g[a] - reach).ceil().max(0.0) as usize;
            let to = ((g[a] + reach).floor().max(0.0) as usize).min(grid.dims[a] - 1);
            from..=to
        };
        for k in range(2) {
            let z = grid.origin[2] + h * k as f32 - p[2];
            for j in range(1) {
                let y = grid.origin[1] + h * j as f32 - p[1];
                let yz2 = y * y + z * z;
                if yz2 >= r2 {
                    continue;
                }
                let row = grid.index(0, j, k);
                for i in range(0) {
                    let x = grid.origin[0] + h * i as f32 - p[0];
                    let d2 = x * x + yz2;
                    if d2 < r2 {
                        let t = 1.0 - d2 / r2;
                        let t2 = t * t;
                        let w = weight * t2 * t2;
                        let m = row + i;
                        if slot[m] == u32::MAX {
                            slot[m] = sums.len() as u32;
                            sums.push([0.0; 7]);
                        }
                        let s = &mut sums[slot[m] as usize];
                        s[0] += w;
                        s[1] += w * x;
                        s[2] += w * y;
                        s[3] += w * z;
                        s[4] += w * nrm[0];
                        s[5] += w * nrm[1];
                        s[6] += w * nrm[2];
                    }
                }
            }
        }
    }

    // The distance to the kernel's average plane (through the weighted centroid, along the
    // weighted mean normal), blended with the prior: the distance to the points, signed by
    // inside/outside; then the bottom cut.
    let mut values = vec![0f32; n];
    let mut any_inside = false;
    for m in 0..n {
        let [i, j, k] = grid.coords(m);
        let z = grid.origin[2] + h * k as f32;
        let outside = to_outside[m] < closing || bottom_z.is_some_and(|b| z < b);
        let prior = to_points[m].sqrt() * h * if outside { 1.0 } else { -1.0 };
        let mut f = prior;
        if slot[m] != u32::MAX {
            let s = &sums[slot[m] as usize];
            let len = (s[4] * s[4] + s[5] * s[5] + s[6] * s[6]).sqrt();
            if s[0] > 0.0 {
                // (x − centroid)·n̄ = Σw(x − p)/Σw · Σw n/|Σw n|
                let distance = if len > 0.0 {
                    (s[1] * s[4] + s[2] * s[5] + s[3] * s[6]) / (s[0] * len)
                } else {
                    prior
                };
                f = (s[0] * distance + PRIOR_WEIGHT * prior) / (s[0] + PRIOR_WEIGHT);
            }
        }
        if let Some(b) = bottom_z {
            f = f.max(b - z);
        }
        if grid.on_border(i, j, k) {
            f = f.max(0.01 * h);
        }
        any_inside |= f < 0.0;
        values[m] = f;
    }
    if !any_inside {
        return Err(MeshError::NoSurface {
            detail: format!(
                "{} points over a {}×{}×{} grid of {:.1} mm found no inside",
                points.len(),
                grid.dims[0],
                grid.dims[1],
                grid.dims[2],
                h * 1e3
            ),
        });
    }
    Ok(Field {
        grid,
        values,
        bottom_z,
        support_radius: radius,
        hole_closing: closing,
        flipped_normals: flipped,
        ambiguous_normals: ambiguous,
    })
}

/// Seals the open bottom: a floor at the cut under the object's footprint counts as points
/// (nothing within `closing` of it is free), so the outside cannot come into the interior
/// from below through the gap between the cut and the walls' lowest seen points (an edge
/// rounded under the object is never seen from above). The footprint is the points'
/// projection closed in 2D by `closing` (dilated, holes filled, eroded back).
///
/// `flooded` is the outside flooded without the floor, and is replaced by the outside
/// flooded with it, plus the pockets the floor cut off that stay within the floor's slab
/// (under a sphere, beside a bottle's foot: outside, only sealed off by the floor itself).
/// A region cut off that rises higher is an interior the floor closed.
fn seal_bottom(
    grid: &Grid,
    points: &[[f32; 3]],
    closing: f32,
    bottom_z: f32,
    free: &mut [bool],
    flooded: &mut Vec<bool>,
) {
    let [nx, ny, nz] = grid.dims;
    let plane = Grid {
        origin: [grid.origin[0], grid.origin[1], 0.0],
        h: grid.h,
        dims: [nx, ny, 1],
    };
    let mut occupied = vec![false; nx * ny];
    for p in points {
        occupied[plane.nearest_node(&[p[0], p[1], 0.0])] = true;
    }
    let reach2 = (closing / grid.h).powi(2);
    let to_occupied = distance_transform(&plane, &occupied);
    let open: Vec<bool> = to_occupied.iter().map(|&d| d >= reach2).collect();
    let around = flood_from_border(&plane, &open);
    let to_around = distance_transform(&plane, &around);
    let footprint: Vec<bool> = to_around.iter().map(|&d| d >= reach2).collect();
    // Squared distance to the floor: in the plane to the footprint, plus the height.
    let to_footprint = distance_transform(&plane, &footprint);
    let floor_k = (((bottom_z - grid.origin[2]) / grid.h).ceil().max(0.0) as usize).min(nz - 1);
    for (m, f) in free.iter_mut().enumerate() {
        if *f {
            let [i, j, k] = grid.coords(m);
            let dk = k as f32 - floor_k as f32;
            if to_footprint[plane.index(i, j, 0)] + dk * dk < reach2 {
                *f = false;
            }
        }
    }
    let sealed = flood_from_border(grid, free);
    // What the floor cut off: pockets within the slab go back outside.
    let slab_top = floor_k + 2 * (closing / grid.h).ceil() as usize + 2;
    let mut cut_off: Vec<bool> = flooded
        .iter()
        .zip(&sealed)
        .map(|(&a, &b)| a && !b)
        .collect();
    let mut outside = sealed;
    let mut component = Vec::new();
    for start in 0..cut_off.len() {
        if !cut_off[start] {
            continue;
        }
        // One 6-connected piece of the cut-off region.
        component.clear();
        component.push(start);
        cut_off[start] = false;
        let mut at = 0;
        let mut top = 0;
        while at < component.len() {
            let m = component[at];
            at += 1;
            let [i, j, k] = grid.coords(m);
            top = top.max(k);
            let mut visit = |q: usize| {
                if cut_off[q] {
                    cut_off[q] = false;
                    component.push(q);
                }
            };
            if i > 0 {
                visit(m - 1);
            }
            if i + 1 < nx {
                visit(m + 1);
            }
            if j > 0 {
                visit(m - nx);
            }
            if j + 1 < ny {
                visit(m + nx);
            }
            if k > 0 {
                visit(m - nx * ny);
            }
            if k + 1 < nz {
                visit(m + nx * ny);
            }
        }
        if top <= slab_top {
            for &m in &component {
                outside[m] = true;
            }
        }
    }
    *flooded = outside;
}

/// The z below which `q` of the points lie.
fn quantile_z(points: &[[f32; 3]], q: f32) -> f32 {
    let mut z: Vec<f32> = points.iter().map(|p| p[2]).collect();
    let at = ((q as f64 * z.len() as f64) as usize).min(z.len() - 1);
    *z.select_nth_unstable_by(at, f32::total_cmp).1
}

fn add(p: &[f32; 3], n: &[f32; 3], s: f32) -> [f32; 3] {
    [p[0] + s * n[0], p[1] + s * n[1], p[2] + s * n[2]]
}

fn dot(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
