//! A regular grid of nodes over the cloud, with the two passes the implicit function needs:
//! an exact Euclidean distance transform and a flood fill.

use std::collections::VecDeque;

/// Nodes `origin + h·(i, j, k)` for `i < dims[0]`, `j < dims[1]`, `k < dims[2]`, stored
/// x fastest.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    pub origin: [f32; 3],
    pub h: f32,
    pub dims: [usize; 3],
}

impl Grid {
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.dims[1] + j) * self.dims[0] + i
    }

    #[inline]
    pub fn coords(&self, index: usize) -> [usize; 3] {
        let i = index % self.dims[0];
        let jk = index / self.dims[0];
        [i, jk % self.dims[1], jk / self.dims[1]]
    }

    #[inline]
    pub fn position(&self, i: usize, j: usize, k: usize) -> [f32; 3] {
        [
            self.origin[0] + self.h * i as f32,
            self.origin[1] + self.h * j as f32,
            self.origin[2] + self.h * k as f32,
        ]
    }

    /// Continuous grid coordinates of a point (node units).
    #[inline]
    pub fn to_grid(&self, p: &[f32; 3]) -> [f32; 3] {
        [
            (p[0] - self.origin[0]) / self.h,
            (p[1] - self.origin[1]) / self.h,
            (p[2] - self.origin[2]) / self.h,
        ]
    }

    /// The node nearest to `p`, clamped into the grid.
    pub fn nearest_node(&self, p: &[f32; 3]) -> usize {
        let g = self.to_grid(p);
        let c = |x: f32, n: usize| (x.round().max(0.0) as usize).min(n - 1);
        self.index(
            c(g[0], self.dims[0]),
            c(g[1], self.dims[1]),
            c(g[2], self.dims[2]),
        )
    }

    /// Trilinear interpolation of a node field at `p` (clamped into the grid).
    pub fn interpolate(&self, field: &[f32], p: &[f32; 3]) -> f32 {
        let g = self.to_grid(p);
        let mut base = [0usize; 3];
        let mut frac = [0f32; 3];
        for a in 0..3 {
            let max = (self.dims[a] - 1) as f32;
            let x = g[a].clamp(0.0, max);
            let b = (x.floor() as usize).min(self.dims[a].saturating_sub(2));
            base[a] = b;
            frac[a] = x - b as f32;
        }
        let mut value = 0.0;
        for corner in 0..8 {
            let mut w = 1.0;
            let mut ijk = base;
            for a in 0..3 {
                if corner >> a & 1 == 1 {
                    w *= frac[a];
                    ijk[a] = (ijk[a] + 1).min(self.dims[a] - 1);
                } else {
                    w *= 1.0 - frac[a];
                }
            }
            if w > 0.0 {
                value += w * field[self.index(ijk[0], ijk[1], ijk[2])];
            }
        }
        value
    }

    /// Whether a node lies on the grid's border.
    #[inline]
    pub fn on_border(&self, i: usize, j: usize, k: usize) -> bool {
        i == 0
            || j == 0
            || k == 0
            || i + 1 == self.dims[0]
            || j + 1 == self.dims[1]
            || k + 1 == self.dims[2]
    }
}

/// Squared Euclidean distance (in node units²) from every node to the nearest seed
/// (`seeds[n]`), exact on the grid (Felzenszwalb & Huttenlocher's lower envelope of parabolas,
/// one pass per axis). Without seeds every value is infinite.
pub(crate) fn distance_transform(grid: &Grid, seeds: &[bool]) -> Vec<f32> {
    let mut d: Vec<f64> = seeds
        .iter()
        .map(|&s| if s { 0.0 } else { f64::INFINITY })
        .collect();
    let longest = grid.dims.iter().copied().max().unwrap_or(0);
    let mut line = vec![0f64; longest];
    let mut out = vec![0f64; longest];
    let mut v = vec![0usize; longest];
    let mut z = vec![0f64; longest + 1];
    let [nx, ny, nz] = grid.dims;
    let strides = [1, nx, nx * ny];
    for (axis, &stride) in strides.iter().enumerate() {
        let n = grid.dims[axis];
        // Every line along `axis`: its first node runs over the other two axes.
        let (a, b) = match axis {
            0 => ((ny, nx), (nz, nx * ny)),
            1 => ((nx, 1), (nz, nx * ny)),
            _ => ((nx, 1), (ny, nx)),
        };
        for q in 0..b.0 {
            for p in 0..a.0 {
                let start = p * a.1 + q * b.1;
                for t in 0..n {
                    line[t] = d[start + t * stride];
                }
                envelope(&line[..n], &mut out[..n], &mut v, &mut z);
                for t in 0..n {
                    d[start + t * stride] = out[t];
                }
            }
        }
    }
    d.into_iter().map(|x| x as f32).collect()
}

/// One-dimensional squared distance transform of the sampled function `f` (infinite: no
/// site).
fn envelope(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k: isize = -1;
    for q in 0..n {
        if !f[q].is_finite() {
            continue;
        }
        let fq = f[q] + (q * q) as f64;
        let mut s = f64::NEG_INFINITY;
        while k >= 0 {
            let p = v[k as usize];
            s = (fq - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64);
            if s <= z[k as usize] {
                k -= 1;
                s = f64::NEG_INFINITY;
            } else {
                break;
            }
        }
        k += 1;
        v[k as usize] = q;
        z[k as usize] = s;
    }
    if k < 0 {
        d.fill(f64::INFINITY);
        return;
    }
    let last = k as usize;
    let mut j = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while j < last && z[j + 1] < q as f64 {
            j += 1;
        }
        let p = v[j];
        let dx = q as f64 - p as f64;
        *dq = dx * dx + f[p];
    }
}

/// Nodes reachable from the grid's border through `free` nodes (6-connected).
pub(crate) fn flood_from_border(grid: &Grid, free: &[bool]) -> Vec<bool> {
    let mut reached = vec![false; grid.len()];
    let mut queue = VecDeque::new();
    let [nx, ny, nz] = grid.dims;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if grid.on_border(i, j, k) {
                    let n = grid.index(i, j, k);
                    if free[n] && !reached[n] {
                        reached[n] = true;
                        queue.push_back(n);
                    }
                }
            }
        }
    }
    while let Some(n) = queue.pop_front() {
        let [i, j, k] = grid.coords(n);
        let mut visit = |m: usize| {
            if free[m] && !reached[m] {
                reached[m] = true;
                queue.push_back(m);
            }
        };
        if i > 0 {
            visit(n - 1);
        }
        if i + 1 < nx {
            visit(n + 1);
        }
        if j > 0 {
            visit(n - nx);
        }
        if j + 1 < ny {
            visit(n + nx);
        }
        if k > 0 {
            visit(n - nx * ny);
        }
        if k + 1 < nz {
            visit(n + nx * ny);
        }
    }
    reached
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Grid {
        Grid {
            origin: [0.0; 3],
            h: 1.0,
            dims: [n, n + 1, n + 2],
        }
    }

    #[test]
    fn distance_transform_matches_brute_force() {
        let g = grid(7);
        let mut seeds = vec![false; g.len()];
        let sites = [[1, 2, 3], [5, 0, 8], [6, 7, 0]];
        for s in sites {
            seeds[g.index(s[0], s[1], s[2])] = true;
        }
        let d = distance_transform(&g, &seeds);
        for (n, &dn) in d.iter().enumerate() {
            let c = g.coords(n);
            let brute = sites
                .iter()
                .map(|s| {
                    (0..3)
                        .map(|a| (c[a] as f32 - s[a] as f32).powi(2))
                        .sum::<f32>()
                })
                .fold(f32::INFINITY, f32::min);
            assert_eq!(dn, brute, "node {c:?}");
        }
        assert!(
            distance_transform(&g, &vec![false; g.len()])
                .iter()
                .all(|x| x.is_infinite())
        );
    }

    #[test]
    fn flood_stops_at_walls() {
        let g = grid(6);
        // A closed box of walls from 1 to 4 on every axis: its inside is not reached.
        let free: Vec<bool> = (0..g.len())
            .map(|n| {
                let c = g.coords(n);
                let inside_box = c.iter().all(|&x| (1..=4).contains(&x));
                let wall = inside_box && c.iter().any(|&x| x == 1 || x == 4);
                !wall
            })
            .collect();
        let reached = flood_from_border(&g, &free);
        assert!(!reached[g.index(2, 2, 2)]);
        assert!(reached[g.index(0, 0, 0)]);
        assert!(reached[g.index(5, 6, 7)]);
        assert!(!reached[g.index(1, 2, 2)]);
    }

    #[test]
    fn interpolation_is_exact_for_linear_fields() {
        let g = grid(4);
        let field: Vec<f32> = (0..g.len())
            .map(|n| {
                let c = g.coords(n);
                c[0] as f32 + 2.0 * c[1] as f32 - c[2] as f32
            })
            .collect();
        let v = g.interpolate(&field, &[1.25, 2.5, 0.75]);
        assert!((v - (1.25 + 5.0 - 0.75)).abs() < 1e-5);
    }
}
