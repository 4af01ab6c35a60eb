//! Mesh assembly and mesh evaluation for the object library.
//!
//! **Assembly** ([`assemble`]): from a merged, registered object cloud (metres, z up, the
//! object standing on a table so its bottom was never seen) to a **watertight** triangle
//! mesh, triangles counter-clockwise seen from outside:
//!
//! 1. the points averaged per grid cell, stray points dropped, normals by k-NN PCA (kiddo),
//!    oriented outwards by the inside/outside of step 2;
//! 2. an implicit function on a regular grid ([`MeshConfig::voxel_m`], 2 mm by default,
//!    coarser for large or sparse clouds): the outside is flooded from the grid's border
//!    through space far from the points (a morphological closing, so small holes stay
//!    closed, and a floor under the object's footprint, so the open bottom is no way in);
//!    near the points each node is its distance to the kernel's average plane (weighted
//!    centroid, mean normal: a moving-least-squares fit that averages the sensor noise); the
//!    bottom is cut flat at the lowest seen height;
//! 3. marching cubes with a generated, consistent table: closed and manifold by
//!    construction;
//! 4. small pieces dropped, then quadric edge-collapse simplification that removes the
//!    slivers and keeps the surface within [`MeshConfig::max_simplify_error_m`] and
//!    [`MeshConfig::max_triangles`], refusing any collapse that would open or fold the mesh.
//!
//! [`check`] verifies watertightness (every edge in exactly two triangles, opposite
//! directions, no degenerate triangle); every [`MeshReport`] carries its result.
//!
//! **Evaluation** ([`evaluate`]): Chamfer distance and F-score between two meshes, both
//! sampled uniformly by area and measured point-to-surface (see [`eval`]).
//!
//! ```no_run
//! use std::path::Path;
//! let cloud = cloud_io::read_cloud(Path::new("merged.pcd"))?;
//! let out = mesh::assemble_cloud(&cloud, &mesh::MeshConfig::default())?;
//! assert!(out.report.watertight);
//! cloud_io::ply::write_mesh(Path::new("mesh.ply"), &out.mesh, cloud_io::ply::PlyEncoding::BinaryLittleEndian)?;
//! let truth = cloud_io::read_mesh(Path::new("truth.obj"))?;
//! let e = mesh::evaluate(&out.mesh, &truth, &mesh::EvalConfig::default())?;
//! println!("Chamfer {:.2} mm, F@5mm {:.3}", e.chamfer_mm, e.at(5.0).unwrap().fscore);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod assemble;
pub mod config;
mod cubes;
mod error;
pub mod eval;
mod grid;
mod implicit;
mod normals;
pub mod sample;
pub mod shapes;
mod simplify;
pub mod topology;

pub use assemble::{MeshOutput, MeshReport, assemble, assemble_cloud, assemble_with_normals};
pub use config::{EvalConfig, MeshConfig};
pub use error::MeshError;
pub use eval::{FScore, MeshEval, evaluate};
pub use topology::{Topology, check};
