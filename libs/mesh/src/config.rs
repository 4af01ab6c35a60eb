//! The `[mesh]` table (mesh assembly) and the evaluation parameters, with units and defaults.
//!
//! Every key is optional; unknown keys are errors. Lengths are in metres (`_m`), as in the
//! rest of the project's configuration; the CLI's `--voxel-mm` style options convert.

use serde::{Deserialize, Serialize};
use shared_types::config::{Validate, Validator};

use crate::MeshError;

/// Mesh assembly parameters (the `[mesh]` table of `config/reconstruct.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshConfig {
    /// Grid spacing of the implicit function (m): the finest detail the mesh can hold. The
    /// grid grows coarser for large clouds (see `max_grid_nodes`) and for sparse ones (with
    /// the kernel, see `support_spacing_factor`). Default 0.002 (2 mm).
    pub voxel_m: f32,
    /// Most grid nodes (nx·ny·nz) to allocate: above it the voxel grows until the grid fits
    /// (about 25 bytes a node). The default 4 000 000 keeps 2 mm up to a ≈ 30 cm object.
    pub max_grid_nodes: usize,
    /// Side of the cells (in voxels) over which the points are first averaged: fewer points
    /// and less noise for the normals. 0 keeps every point. Default 1.0.
    pub downsample_voxels: f32,
    /// A point whose `normal_neighbours`-th neighbour is further than this many times the
    /// median such distance is stray and dropped (it would stretch the grid over empty
    /// space). 0 keeps every point. Default 5.0.
    pub outlier_spacing_factor: f32,
    /// Neighbours for the normal estimate (k-NN PCA, k points including the point itself).
    /// Default 16.
    pub normal_neighbours: usize,
    /// Radius of the implicit function's kernel in voxels: each grid node averages the
    /// tangent-plane distances of the points within it (IMLS). Larger smooths more noise and
    /// rounds edges more. Default 2.5.
    pub support_radius_voxels: f32,
    /// The kernel radius is at least this many times the median distance from a point to its
    /// `normal_neighbours`-th neighbour, so sparse clouds still have points under every
    /// kernel; the voxel then grows to keep `support_radius_voxels`. Default 1.0.
    pub support_spacing_factor: f32,
    /// Hole closing distance (m, at least 1.5 voxels): space further than this from every
    /// point is free; the outside is what is reachable through free space from the grid's
    /// border, grown back by the same distance. Holes in the cloud up to about twice this
    /// wide are closed, and the interior behind them stays inside; so is a gap up to about
    /// twice this high between the bottom cut and the walls' lowest seen points. Default
    /// 0.006.
    pub hole_closing_m: f32,
    /// Close the unseen bottom flat: the surface is cut at the height below which only
    /// `bottom_quantile` of the points lie (z up: the object stood on a table), and a floor
    /// under the object's footprint keeps the outside from reaching the interior from below.
    /// Off for a cloud seen from every side (else its lowest cap is cut flat, harmlessly
    /// thin). Default true.
    pub close_bottom: bool,
    /// Fraction of the points allowed below the bottom cut (noise below the lowest seen
    /// surface). Default 0.001.
    pub bottom_quantile: f32,
    /// Largest surface deviation (m) the simplification may introduce (quadric error metric,
    /// a bound on the summed squared distances to the original planes). 0 keeps every
    /// triangle the grid gives, except degenerate ones. Default 0.0002 (0.2 mm).
    pub max_simplify_error_m: f32,
    /// Most triangles in the result: simplification goes past `max_simplify_error_m` until
    /// the mesh fits. Default 200 000.
    pub max_triangles: usize,
    /// Connected pieces with less area than this fraction of the largest piece are dropped
    /// (blobs around stray points). 0 keeps everything. Default 0.05.
    pub min_component_fraction: f32,
    /// Fewer finite points than this: refused. Default 50.
    pub min_points: usize,
    /// More points than this: refused. Default 5 000 000.
    pub max_points: usize,
}

impl Default for MeshConfig {
    fn default() -> Self {
        Self {
            voxel_m: 0.002,
            max_grid_nodes: 4_000_000,
            downsample_voxels: 1.0,
            outlier_spacing_factor: 5.0,
            normal_neighbours: 16,
            support_radius_voxels: 2.5,
            support_spacing_factor: 1.0,
            hole_closing_m: 0.006,
            close_bottom: true,
            bottom_quantile: 0.001,
            max_simplify_error_m: 0.0002,
            max_triangles: 200_000,
            min_component_fraction: 0.05,
            min_points: 50,
            max_points: 5_000_000,
        }
    }
}

impl Validate for MeshConfig {
    fn validate(&self, v: &mut Validator) {
        v.in_range("voxel_m", self.voxel_m, 0.0002, 0.1);
        v.in_range("max_grid_nodes", self.max_grid_nodes, 1_000, 200_000_000);
        v.in_range("downsample_voxels", self.downsample_voxels, 0.0, 4.0);
        v.in_range(
            "outlier_spacing_factor",
            self.outlier_spacing_factor,
            0.0,
            1000.0,
        );
        v.in_range("normal_neighbours", self.normal_neighbours, 4, 200);
        v.in_range(
            "support_radius_voxels",
            self.support_radius_voxels,
            1.0,
            10.0,
        );
        v.in_range(
            "support_spacing_factor",
            self.support_spacing_factor,
            0.0,
            10.0,
        );
        v.in_range("hole_closing_m", self.hole_closing_m, 0.0, 0.5);
        v.in_range("bottom_quantile", self.bottom_quantile, 0.0, 0.5);
        v.in_range("max_simplify_error_m", self.max_simplify_error_m, 0.0, 0.1);
        v.in_range("max_triangles", self.max_triangles, 100, 100_000_000);
        v.in_range(
            "min_component_fraction",
            self.min_component_fraction,
            0.0,
            1.0,
        );
        v.in_range("min_points", self.min_points, 10, 1_000_000);
        v.in_range("max_points", self.max_points, 100, 500_000_000);
        if self.min_points > self.max_points {
            v.problem(
                "min_points",
                self.min_points,
                format!("must not exceed max_points ({})", self.max_points),
            );
        }
    }
}

/// Mesh evaluation parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Points sampled uniformly by area on each surface. Default 100 000.
    pub samples: usize,
    /// Seed of the sampling (ChaCha8: the same samples on every platform). Default 1.
    pub seed: u64,
    /// F-score thresholds τ (m). Default 0.005 and 0.010.
    pub thresholds_m: Vec<f32>,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            samples: 100_000,
            seed: 1,
            thresholds_m: vec![0.005, 0.010],
        }
    }
}

impl Validate for EvalConfig {
    fn validate(&self, v: &mut Validator) {
        v.in_range("samples", self.samples, 1, 100_000_000);
        for (i, t) in self.thresholds_m.iter().enumerate() {
            v.in_range(&format!("thresholds_m[{i}]"), *t, 1e-6, 10.0);
        }
    }
}

/// A config file whose `[mesh]` table is read (other tables are left to their readers):
/// `config/reconstruct.toml`, or a file with only that table.
#[derive(Debug, Default, Deserialize)]
struct MeshSection {
    #[serde(default)]
    mesh: MeshConfig,
}

impl Validate for MeshSection {
    fn validate(&self, v: &mut Validator) {
        v.section("mesh", |v| self.mesh.validate(v));
    }
}

/// Loads the `[mesh]` table of a TOML file (every key optional; unknown keys inside the
/// table, bad types and out-of-range values are errors naming file, key and value).
pub fn load(file: &std::path::Path) -> Result<MeshConfig, shared_types::config::ConfigError> {
    shared_types::config::load::<MeshSection>(file).map(|s| s.mesh)
}

/// Runs [`Validate`] and turns the problems into one [`MeshError::Config`].
pub(crate) fn check(config: &impl Validate) -> Result<(), MeshError> {
    let mut v = Validator::default();
    config.validate(&mut v);
    v.finish(std::path::Path::new("mesh config"))
        .map_err(|e| MeshError::Config(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_parse_from_an_empty_table() {
        check(&MeshConfig::default()).unwrap();
        check(&EvalConfig::default()).unwrap();
        let c: MeshConfig = toml::from_str("").unwrap();
        assert_eq!(c, MeshConfig::default());
    }

    #[test]
    fn the_mesh_table_is_read_from_a_file() {
        let dir = std::env::temp_dir().join(format!("mesh_config_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("reconstruct.toml");
        std::fs::write(&file, "[views]\nn = 8\n\n[mesh]\nvoxel_m = 0.003\n").unwrap();
        assert_eq!(load(&file).unwrap().voxel_m, 0.003);
        std::fs::write(&file, "[mesh]\nvoxel_m = 2.0\n").unwrap();
        let err = load(&file).unwrap_err().to_string();
        assert!(
            err.contains("mesh.voxel_m = 2.0: must be in [0.0002, 0.1]"),
            "{err}"
        );
        std::fs::write(&file, "[mesh]\nvoxel = 2.0\n").unwrap();
        let err = load(&file).unwrap_err().to_string();
        assert!(err.contains("unknown field `voxel`"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let err = toml::from_str::<MeshConfig>("voxel_mm = 2").unwrap_err();
        assert!(
            err.to_string().contains("unknown field `voxel_mm`"),
            "{err}"
        );
        let c = MeshConfig {
            voxel_m: f32::NAN,
            min_points: 1_000,
            max_points: 500,
            ..MeshConfig::default()
        };
        let err = check(&c).unwrap_err().to_string();
        assert!(err.contains("voxel_m = NaN"), "{err}");
        assert!(err.contains("must not exceed max_points"), "{err}");
    }
}
