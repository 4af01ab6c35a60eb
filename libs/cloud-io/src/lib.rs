//! Reading and writing point clouds and meshes: PCD (PCL's format, all three encodings),
//! PLY (ascii and binary, points and meshes) and OBJ meshes.
//!
//! Everything is read into [`PointCloud`] (points of [`shared_types::PointXYZRGB`], the
//! project's point type) or [`TriangleMesh`]. Readers never panic and never trust header
//! numbers for allocations; every [`CloudIoError`] names the file, the line or byte
//! offset, and what is wrong.
//!
//! ```no_run
//! use std::path::Path;
//! let cloud = cloud_io::read_cloud(Path::new("scene.pcd"))?;
//! println!("{} × {}, {} finite", cloud.width, cloud.height, cloud.finite_count());
//! cloud_io::pcd::write(Path::new("copy.pcd"), &cloud, cloud_io::pcd::Encoding::BinaryCompressed)?;
//! # Ok::<(), cloud_io::CloudIoError>(())
//! ```

pub mod cloud;
pub mod error;
pub mod obj;
pub mod pcd;
pub mod ply;
mod text;

use std::path::Path;

pub use cloud::{PointCloud, TriangleMesh, Viewpoint};
pub use error::CloudIoError;

/// Lower-case extension of `path`, `""` when it has none.
fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Reads a point cloud, choosing the format by extension: `.pcd` or `.ply`.
pub fn read_cloud(path: &Path) -> Result<PointCloud, CloudIoError> {
    match extension(path).as_str() {
        "pcd" => pcd::read(path),
        "ply" => ply::read_points(path),
        other => Err(CloudIoError::UnsupportedFormat {
            source_name: path.display().to_string(),
            extension: other.to_owned(),
            supported: ".pcd, .ply",
        }),
    }
}

/// Reads a triangle mesh, choosing the format by extension: `.ply` or `.obj`.
pub fn read_mesh(path: &Path) -> Result<TriangleMesh, CloudIoError> {
    match extension(path).as_str() {
        "ply" => ply::read_mesh(path),
        "obj" => obj::read_mesh(path),
        other => Err(CloudIoError::UnsupportedFormat {
            source_name: path.display().to_string(),
            extension: other.to_owned(),
            supported: ".ply, .obj",
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_extensions_are_named() {
        let err = read_cloud(Path::new("scan.xyz")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "scan.xyz: unsupported file extension \"xyz\" (supported: .pcd, .ply)"
        );
        let err = read_mesh(Path::new("mesh.stl")).unwrap_err();
        assert!(err.to_string().contains("\"stl\" (supported: .ply, .obj)"));
        let err = read_mesh(Path::new("noext")).unwrap_err();
        assert!(err.to_string().contains("extension \"\""));
    }
}
