//! Wavefront OBJ meshes, parsed by the `tobj` crate: faces triangulated (fans), one index
//! per vertex (a position used with different normals/texture coordinates becomes several
//! vertices), points and lines dropped, all objects and groups merged into one mesh.
//! Materials are not loaded (the project only needs geometry; `mtllib` files are never
//! opened). `v x y z r g b` vertex colours (0..1) become packed `0x00RRGGBB` colours.
//!
//! `tobj` reports errors without a position; we count the lines it has consumed so the
//! error can say where parsing stopped. An index error is found when an object ends, so
//! its line is the end of that object.

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use crate::cloud::TriangleMesh;
use crate::error::CloudIoError;

/// Reads an OBJ file into one triangle mesh. Errors name `path` and a line.
pub fn read_mesh(path: &Path) -> Result<TriangleMesh, CloudIoError> {
    let name = path.display().to_string();
    let file = File::open(path).map_err(|e| CloudIoError::io(&name, "open", e))?;
    read_mesh_from(file, &name)
}

/// [`read_mesh`] from a stream; `source_name` is what errors call it.
pub fn read_mesh_from(reader: impl Read, source_name: &str) -> Result<TriangleMesh, CloudIoError> {
    let mut counted = LineCounter {
        inner: BufReader::new(reader),
        lines: 0,
        ends_open: false,
        error: None,
    };
    // `..Default::default()` is needed when another crate enables tobj's `merging` or
    // `reordering` features, which add fields (Cargo unifies features across the workspace).
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let result = tobj::load_obj_buf(&mut counted, &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    });
    if let Some(e) = counted.error.take() {
        return Err(CloudIoError::io(source_name, "read", e));
    }
    let (models, _materials) = result.map_err(|e| {
        // Line being parsed when tobj stopped: the last one it consumed.
        let line = counted.lines + usize::from(counted.ends_open);
        CloudIoError::text(source_name, line.max(1), format!("OBJ: {e}"))
    })?;

    let mut mesh = TriangleMesh::default();
    let all_colored = !models.is_empty()
        && models
            .iter()
            .all(|m| m.mesh.vertex_color.len() == m.mesh.positions.len());
    let mut colors = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let base = u32::try_from(mesh.vertices.len())
            .map_err(|_| CloudIoError::invalid(source_name, "more than u32::MAX vertices"))?;
        mesh.vertices
            .extend(m.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        mesh.triangles.extend(
            m.indices
                .chunks_exact(3)
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
        if all_colored {
            colors.extend(m.vertex_color.chunks_exact(3).map(|c| {
                let byte = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u32;
                (byte(c[0]) << 16) | (byte(c[1]) << 8) | byte(c[2])
            }));
        }
    }
    if all_colored {
        mesh.colors = Some(colors);
    }
    mesh.validate()
        .map_err(|e| e.with_source_name(source_name))?;
    Ok(mesh)
}

/// Counts the newlines tobj has consumed; keeps the I/O error it would otherwise replace
/// with its generic `ReadError`.
struct LineCounter<R> {
    inner: BufReader<R>,
    lines: usize,
    /// The consumed text ends inside a line (no `\n` yet).
    ends_open: bool,
    error: Option<std::io::Error>,
}

impl<R: Read> Read for LineCounter<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = {
            let available = self.fill_buf()?;
            let n = available.len().min(buf.len());
            buf[..n].copy_from_slice(&available[..n]);
            n
        };
        self.consume(n);
        Ok(n)
    }
}

impl<R: Read> BufRead for LineCounter<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        match self.inner.fill_buf() {
            Ok(b) => Ok(b),
            Err(e) => {
                let kind = e.kind();
                self.error = Some(e);
                Err(kind.into())
            }
        }
    }

    fn consume(&mut self, amount: usize) {
        if let Ok(b) = self.inner.fill_buf() {
            let taken = &b[..amount.min(b.len())];
            self.lines += taken.iter().filter(|&&c| c == b'\n').count();
            if let Some(&last) = taken.last() {
                self.ends_open = last != b'\n';
            }
        }
        self.inner.consume(amount);
    }
}
