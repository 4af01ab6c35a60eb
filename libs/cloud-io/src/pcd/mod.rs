//! PCD, the Point Cloud Library's format: a text header, then the points as text
//! (`ascii`), little-endian rows (`binary`) or LZF-compressed columns
//! (`binary_compressed`).
//!
//! ```text
//! # .PCD v0.7 - Point Cloud Data file format      (comments: '#' lines)
//! VERSION 0.7                                     optional
//! FIELDS x y z rgba                               or COLUMNS (pre-0.7 name)
//! SIZE 4 4 4 4                                    bytes per element; default 4
//! TYPE F F F U                                    I / U / F; default F
//! COUNT 1 1 1 1                                   elements per field; default 1
//! WIDTH 640                                       organized: image width
//! HEIGHT 480                                      1 = unorganized; default 1
//! VIEWPOINT 0 0 0 1 0 0 0                         tx ty tz qw qx qy qz; optional
//! POINTS 307200                                   must equal WIDTH × HEIGHT
//! DATA binary_compressed                          data starts after this line's '\n'
//! ```
//!
//! `binary_compressed` body, all integers little-endian:
//!
//! | offset | size | content                                                            |
//! |--------|------|--------------------------------------------------------------------|
//! | 0      | 4    | `C`: compressed size in bytes (u32)                                |
//! | 4      | 4    | `U`: uncompressed size (u32) = POINTS × Σ SIZE·COUNT               |
//! | 8      | `C`  | LZF stream decompressing to `U` bytes                              |
//!
//! The `U` bytes are column-major: all POINTS values of the first field, then all of the
//! second, and so on (PCL does this so that similar values sit together and compress).
//!
//! Quirks handled when reading:
//! * Old files: no VERSION line, `COLUMNS` for FIELDS, no SIZE/TYPE/COUNT (every field one
//!   float), no WIDTH/HEIGHT (POINTS × 1), no HEIGHT (1). Keys may come in any order.
//! * `x y z` must be `F 4` or `F 8` (doubles are narrowed to f32). Colour is `rgb` or
//!   `rgba` of any 4-byte type: the 4 bytes are the packed colour whatever the letter
//!   (`F` in older PCL files such as office1.pcd, `U` in newer ones, `I` in some tools).
//!   `label` is `U`/`I` of 1, 2 or 4 bytes. Every other field (normals, curvature,
//!   `COUNT 308` descriptors, `_` padding) is skipped at its real size; in ascii its values
//!   are still checked to be numbers of its type.
//! * Ascii: one point per line, blank lines skipped, `nan`/`NaN`/`-nan` read as the
//!   canonical NaN. Binary: bytes after the last point are ignored (PCL pads its binary
//!   files to a page). `_` padding fields have no column in binary_compressed (as in PCL).
//! * Nothing is allocated from a header number alone: POINTS is checked against the bytes
//!   actually present (binary, ascii) or the uncompressed size, which itself must be one LZF
//!   can produce from the compressed bytes present (at most 88×).
//!
//! Writing: `VERSION 0.7`, `FIELDS x y z [rgba] [label]`, colour as `rgba U 4` (see
//! [`write()`]), WIDTH/HEIGHT kept, NaN kept in every encoding (`nan` in ascii), floats in
//! ascii printed so that they read back bit-identical.

mod header;
mod read;
mod write;

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::Path;

use crate::cloud::PointCloud;
use crate::error::CloudIoError;

/// How the points are stored after the header (`DATA` line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Encoding {
    /// One text line per point. Largest and slowest, but diffable.
    Ascii,
    /// Little-endian rows, `Σ SIZE·COUNT` bytes per point.
    Binary,
    /// LZF-compressed columns; PCL's default for recorded data.
    BinaryCompressed,
}

impl Encoding {
    pub const ALL: [Encoding; 3] = [
        Encoding::Ascii,
        Encoding::Binary,
        Encoding::BinaryCompressed,
    ];

    /// The word on the `DATA` line.
    pub fn keyword(self) -> &'static str {
        match self {
            Encoding::Ascii => "ascii",
            Encoding::Binary => "binary",
            Encoding::BinaryCompressed => "binary_compressed",
        }
    }
}

/// Reads a PCD file. Errors name `path`.
pub fn read(path: &Path) -> Result<PointCloud, CloudIoError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| CloudIoError::io(&name, "read", e))?;
    from_bytes(&bytes, &name)
}

/// Reads a PCD stream to its end; `source_name` is what errors call it.
pub fn read_from(mut reader: impl Read, source_name: &str) -> Result<PointCloud, CloudIoError> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| CloudIoError::io(source_name, "read", e))?;
    from_bytes(&bytes, source_name)
}

/// Parses a whole PCD file held in memory.
pub fn from_bytes(bytes: &[u8], source_name: &str) -> Result<PointCloud, CloudIoError> {
    read::parse(bytes, source_name)
}

/// Writes `cloud` to `path` (created or truncated).
///
/// Fields are `x y z`, then `rgba` (`U 4`) if `cloud.has_color`, then `label` (`U 4`) if
/// `cloud.labels` is set. `rgba U 4` is what PCL writes for `PointXYZRGBA` and what the
/// project's recorded data use; every PCL version loads it into `PointXYZRGB` too, and as
/// an integer it survives ascii exactly (a `F`-typed colour with alpha 255 is a NaN float).
pub fn write(path: &Path, cloud: &PointCloud, encoding: Encoding) -> Result<(), CloudIoError> {
    let name = path.display().to_string();
    let file = File::create(path).map_err(|e| CloudIoError::io(&name, "create", e))?;
    write::write(BufWriter::new(file), cloud, encoding, &name)
}

/// Writes `cloud` as PCD to any writer (see [`write()`]).
pub fn write_to(
    writer: impl Write,
    cloud: &PointCloud,
    encoding: Encoding,
) -> Result<(), CloudIoError> {
    write::write(writer, cloud, encoding, "PCD output")
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::PointXYZRGB;

    fn read_str(text: &str) -> Result<PointCloud, CloudIoError> {
        from_bytes(text.as_bytes(), "t.pcd")
    }

    #[test]
    fn old_file_without_version_size_type_or_height() {
        let cloud = read_str("COLUMNS x y z\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n").unwrap();
        assert_eq!((cloud.width, cloud.height), (2, 1));
        assert!(!cloud.has_color && cloud.labels.is_none());
        assert!(cloud.points[1].bits_eq(&PointXYZRGB::new(4.0, 5.0, 6.0, 0)));
    }

    #[test]
    fn lowercase_keys_comments_crlf_and_blank_lines() {
        let text = "# hi\r\nversion .7\r\nfields x y z rgb\r\nsize 4 4 4 4\r\ntype F F F U\r\n\
                    width 1\r\nheight 1\r\npoints 1\r\ndata ascii\r\n\r\n1 2 3 255\r\n";
        let cloud = read_str(text).unwrap();
        assert_eq!(cloud.points[0].rgb, 255);
        assert!(cloud.has_color);
    }

    #[test]
    fn doubles_and_skipped_fields() {
        let text = "FIELDS normal_x x y z desc\nSIZE 4 8 8 8 2\nTYPE F F F F I\n\
                    COUNT 1 1 1 1 3\nWIDTH 1\nPOINTS 1\nDATA ascii\n0.5 1.25 -2 nan -1 2 3\n";
        let cloud = read_str(text).unwrap();
        let p = cloud.points[0];
        assert_eq!((p.x, p.y), (1.25, -2.0));
        assert!(p.z.is_nan());
    }

    #[test]
    fn viewpoint_is_read_and_written() {
        let text = "FIELDS x y z\nWIDTH 1\nVIEWPOINT 1 2 3 0 1 0 0\nPOINTS 1\nDATA ascii\n0 0 0\n";
        let cloud = read_str(text).unwrap();
        assert_eq!(cloud.viewpoint.translation, [1.0, 2.0, 3.0]);
        assert_eq!(cloud.viewpoint.quaternion, [0.0, 1.0, 0.0, 0.0]);
        let mut out = Vec::new();
        write_to(&mut out, &cloud, Encoding::Binary).unwrap();
        assert!(String::from_utf8_lossy(&out).contains("VIEWPOINT 1 2 3 0 1 0 0\n"));
    }
}
