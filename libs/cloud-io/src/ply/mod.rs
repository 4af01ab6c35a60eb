//! PLY (Stanford polygon format): a text header declaring elements and their properties,
//! then the element rows as text (`ascii`) or packed binary (`binary_little_endian`,
//! `binary_big_endian`).
//!
//! ```text
//! ply
//! format binary_little_endian 1.0
//! comment ... / obj_info ...               ignored
//! element vertex 35947
//! property float x                         x y z: any numeric type, any order
//! property float confidence                other properties skipped, any scalar type
//! property uchar red                       red green blue [alpha]: integer 0..=255
//! element face 69451
//! property list uchar int vertex_indices   (or vertex_index), any integer types
//! end_header
//! ```
//!
//! Quirks handled: elements are walked in file order, so unknown elements (edges,
//! materials, range grids) before or after the vertices are skipped correctly, list
//! properties included; polygons with more than 3 vertices are fan-triangulated; an index
//! outside the vertices is an error naming the face; ascii `float`s parse straight to f32
//! so they round-trip exactly; `nan` is accepted. Bytes after the last element are ignored.
//! Counts in the header never size an allocation beyond what the data can hold.
//!
//! What PLY cannot carry: organization (a cloud reads back unorganized, `height == 1`,
//! with the same points in the same order, NaN included) and the viewpoint. Point colours
//! keep an alpha byte (`0xAARRGGBB`) if the file has `alpha`; mesh colours are `0x00RRGGBB`.
//! A vertex `label` property (integer) is read into [`PointCloud::labels`] and written back.

mod header;
mod read;
mod write;

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::Path;

use shared_types::PointXYZRGB;

use crate::cloud::{PointCloud, TriangleMesh, Viewpoint};
use crate::error::CloudIoError;

/// Body encoding to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlyEncoding {
    Ascii,
    BinaryLittleEndian,
    /// Rarely wanted; here so the big-endian reader is tested against a writer.
    BinaryBigEndian,
}

impl PlyEncoding {
    pub const ALL: [PlyEncoding; 3] = [
        PlyEncoding::Ascii,
        PlyEncoding::BinaryLittleEndian,
        PlyEncoding::BinaryBigEndian,
    ];

    /// The word on the `format` line.
    pub fn keyword(self) -> &'static str {
        match self {
            PlyEncoding::Ascii => "ascii",
            PlyEncoding::BinaryLittleEndian => "binary_little_endian",
            PlyEncoding::BinaryBigEndian => "binary_big_endian",
        }
    }
}

fn load(path: &Path) -> Result<(Vec<u8>, String), CloudIoError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| CloudIoError::io(&name, "read", e))?;
    Ok((bytes, name))
}

fn slurp(mut reader: impl Read, name: &str) -> Result<Vec<u8>, CloudIoError> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| CloudIoError::io(name, "read", e))?;
    Ok(bytes)
}

fn parse(bytes: &[u8], name: &str) -> Result<read::Body, CloudIoError> {
    let header = header::parse(bytes, name)?;
    read::parse(bytes, &header, name)
}

fn points_from_bytes(bytes: &[u8], name: &str) -> Result<PointCloud, CloudIoError> {
    let body = parse(bytes, name)?;
    let colors = body.colors.as_deref();
    let points: Vec<PointXYZRGB> = body
        .vertices
        .iter()
        .enumerate()
        .map(|(i, v)| PointXYZRGB::new(v[0], v[1], v[2], colors.map_or(0, |c| c[i])))
        .collect();
    let width = u32::try_from(points.len()).map_err(|_| {
        CloudIoError::invalid(name, format!("{} vertices exceed u32::MAX", points.len()))
    })?;
    Ok(PointCloud {
        width,
        height: 1,
        points,
        labels: body.labels,
        has_color: body.colors.is_some(),
        viewpoint: Viewpoint::IDENTITY,
    })
}

fn mesh_from_bytes(bytes: &[u8], name: &str) -> Result<TriangleMesh, CloudIoError> {
    let body = parse(bytes, name)?;
    let mesh = TriangleMesh {
        vertices: body.vertices,
        triangles: body.triangles,
        colors: body
            .colors
            .map(|c| c.into_iter().map(|c| c & 0x00ff_ffff).collect()),
    };
    mesh.validate().map_err(|e| e.with_source_name(name))?;
    Ok(mesh)
}

/// Reads the vertices of a PLY file as an unorganized cloud (faces are checked, not kept).
pub fn read_points(path: &Path) -> Result<PointCloud, CloudIoError> {
    let (bytes, name) = load(path)?;
    points_from_bytes(&bytes, &name)
}

/// [`read_points`] from a stream; `source_name` is what errors call it.
pub fn read_points_from(reader: impl Read, source_name: &str) -> Result<PointCloud, CloudIoError> {
    points_from_bytes(&slurp(reader, source_name)?, source_name)
}

/// Reads a PLY mesh (a file without a face element gives a mesh without triangles).
pub fn read_mesh(path: &Path) -> Result<TriangleMesh, CloudIoError> {
    let (bytes, name) = load(path)?;
    mesh_from_bytes(&bytes, &name)
}

/// [`read_mesh`] from a stream; `source_name` is what errors call it.
pub fn read_mesh_from(reader: impl Read, source_name: &str) -> Result<TriangleMesh, CloudIoError> {
    mesh_from_bytes(&slurp(reader, source_name)?, source_name)
}

/// Writes the points (all of them, NaN included, row-major) as a PLY vertex element.
pub fn write_points(
    path: &Path,
    cloud: &PointCloud,
    encoding: PlyEncoding,
) -> Result<(), CloudIoError> {
    let name = path.display().to_string();
    let file = File::create(path).map_err(|e| CloudIoError::io(&name, "create", e))?;
    write::write_points(BufWriter::new(file), cloud, encoding, &name)
}

/// [`write_points`] to any writer.
pub fn write_points_to(
    writer: impl Write,
    cloud: &PointCloud,
    encoding: PlyEncoding,
) -> Result<(), CloudIoError> {
    write::write_points(writer, cloud, encoding, "PLY output")
}

/// Writes a mesh: vertices (with colours if any) and triangles.
pub fn write_mesh(
    path: &Path,
    mesh: &TriangleMesh,
    encoding: PlyEncoding,
) -> Result<(), CloudIoError> {
    let name = path.display().to_string();
    let file = File::create(path).map_err(|e| CloudIoError::io(&name, "create", e))?;
    write::write_mesh(BufWriter::new(file), mesh, encoding, &name)
}

/// [`write_mesh`] to any writer.
pub fn write_mesh_to(
    writer: impl Write,
    mesh: &TriangleMesh,
    encoding: PlyEncoding,
) -> Result<(), CloudIoError> {
    write::write_mesh(writer, mesh, encoding, "PLY output")
}
