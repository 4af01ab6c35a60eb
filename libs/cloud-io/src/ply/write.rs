//! PLY writer: `vertex` with float x y z [uchar red green blue [alpha]] [uint label],
//! and for meshes `face` with `list uchar int vertex_indices`.

use std::io::Write;

use crate::cloud::{PointCloud, TriangleMesh};
use crate::error::CloudIoError;
use crate::ply::PlyEncoding;
use crate::text::write_f32;

const CHUNK: usize = 1 << 16;

/// Buffers values in the chosen encoding and flushes in chunks.
struct Out<W: Write> {
    w: W,
    buf: Vec<u8>,
    enc: PlyEncoding,
    /// Ascii: the next value starts a row (no separating space).
    row_start: bool,
    name: String,
}

impl<W: Write> Out<W> {
    fn io(&self, e: std::io::Error) -> CloudIoError {
        CloudIoError::io(&self.name, "write", e)
    }

    fn f32(&mut self, v: f32) {
        match self.enc {
            PlyEncoding::Ascii => {
                self.sep();
                write_f32(&mut self.buf, v);
            }
            PlyEncoding::BinaryLittleEndian => self.buf.extend_from_slice(&v.to_le_bytes()),
            PlyEncoding::BinaryBigEndian => self.buf.extend_from_slice(&v.to_be_bytes()),
        }
    }

    fn u8(&mut self, v: u8) {
        match self.enc {
            PlyEncoding::Ascii => {
                self.sep();
                let _ = write!(self.buf, "{v}");
            }
            _ => self.buf.push(v),
        }
    }

    fn u32(&mut self, v: u32) {
        match self.enc {
            PlyEncoding::Ascii => {
                self.sep();
                let _ = write!(self.buf, "{v}");
            }
            PlyEncoding::BinaryLittleEndian => self.buf.extend_from_slice(&v.to_le_bytes()),
            PlyEncoding::BinaryBigEndian => self.buf.extend_from_slice(&v.to_be_bytes()),
        }
    }

    fn sep(&mut self) {
        if !self.row_start {
            self.buf.push(b' ');
        }
        self.row_start = false;
    }

    fn end_row(&mut self) -> Result<(), CloudIoError> {
        if self.enc == PlyEncoding::Ascii {
            self.buf.push(b'\n');
            self.row_start = true;
        }
        if self.buf.len() >= CHUNK {
            self.flush_buf()?;
        }
        Ok(())
    }

    fn flush_buf(&mut self) -> Result<(), CloudIoError> {
        let r = self.w.write_all(&self.buf);
        self.buf.clear();
        r.map_err(|e| self.io(e))
    }

    fn finish(mut self) -> Result<(), CloudIoError> {
        self.flush_buf()?;
        self.w.flush().map_err(|e| self.io(e))
    }
}

fn header(
    enc: PlyEncoding,
    vertices: usize,
    color: bool,
    alpha: bool,
    label: bool,
    faces: Option<usize>,
) -> Vec<u8> {
    let mut h = Vec::with_capacity(320);
    let _ = writeln!(
        h,
        "ply\nformat {} 1.0\ncomment written by autodidact-cloud-io\nelement vertex {vertices}\n\
         property float x\nproperty float y\nproperty float z",
        enc.keyword()
    );
    if color {
        h.extend_from_slice(b"property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    if alpha {
        h.extend_from_slice(b"property uchar alpha\n");
    }
    if label {
        h.extend_from_slice(b"property uint label\n");
    }
    if let Some(f) = faces {
        let _ = writeln!(
            h,
            "element face {f}\nproperty list uchar int vertex_indices"
        );
    }
    h.extend_from_slice(b"end_header\n");
    h
}

pub(crate) fn write_points<W: Write>(
    w: W,
    cloud: &PointCloud,
    enc: PlyEncoding,
    name: &str,
) -> Result<(), CloudIoError> {
    cloud.validate().map_err(|e| e.with_source_name(name))?;
    let color = cloud.has_color;
    // Alpha only when some point has one, so plain RGB clouds stay plain.
    let alpha = color && cloud.points.iter().any(|p| p.rgb >> 24 != 0);
    let labels = cloud.labels.as_deref();
    let mut out = Out {
        w,
        buf: header(
            enc,
            cloud.points.len(),
            color,
            alpha,
            labels.is_some(),
            None,
        ),
        enc,
        row_start: true,
        name: name.to_owned(),
    };
    for (i, p) in cloud.points.iter().enumerate() {
        out.f32(p.x);
        out.f32(p.y);
        out.f32(p.z);
        if color {
            out.u8((p.rgb >> 16) as u8);
            out.u8((p.rgb >> 8) as u8);
            out.u8(p.rgb as u8);
        }
        if alpha {
            out.u8((p.rgb >> 24) as u8);
        }
        if let Some(l) = labels {
            out.u32(l[i]);
        }
        out.end_row()?;
    }
    out.finish()
}

pub(crate) fn write_mesh<W: Write>(
    w: W,
    mesh: &TriangleMesh,
    enc: PlyEncoding,
    name: &str,
) -> Result<(), CloudIoError> {
    mesh.validate().map_err(|e| e.with_source_name(name))?;
    if i32::try_from(mesh.vertices.len()).is_err() {
        return Err(CloudIoError::invalid(
            name,
            format!(
                "{} vertices do not fit PLY int indices",
                mesh.vertices.len()
            ),
        ));
    }
    let colors = mesh.colors.as_deref();
    let mut out = Out {
        w,
        buf: header(
            enc,
            mesh.vertices.len(),
            colors.is_some(),
            false,
            false,
            Some(mesh.triangles.len()),
        ),
        enc,
        row_start: true,
        name: name.to_owned(),
    };
    for (i, v) in mesh.vertices.iter().enumerate() {
        v.iter().for_each(|&c| out.f32(c));
        if let Some(c) = colors {
            out.u8((c[i] >> 16) as u8);
            out.u8((c[i] >> 8) as u8);
            out.u8(c[i] as u8);
        }
        out.end_row()?;
    }
    for t in &mesh.triangles {
        out.u8(3);
        // Indices were validated < vertices.len() <= i32::MAX, so int and uint agree.
        t.iter().for_each(|&i| out.u32(i));
        out.end_row()?;
    }
    out.finish()
}
