//! PLY bodies: every element is walked in file order (so elements before or after the
//! vertices are skipped correctly, list properties included); the vertex and face
//! elements are decoded on the way.

use crate::error::CloudIoError;
use crate::ply::header::{Element, Format, Header, PropKind, Scalar};
use crate::text::{TokenStream, parse_f32, parse_f64, parse_int, show};

/// A value as read, keeping float32 exact (ascii `float`s are parsed straight to f32, not
/// through f64, so they round-trip bit for bit).
#[derive(Debug, Clone, Copy)]
enum Num {
    I(i64),
    F32(f32),
    F64(f64),
}

impl Num {
    fn as_f32(self) -> f32 {
        match self {
            Num::I(v) => v as f32,
            Num::F32(v) => v,
            Num::F64(v) => v as f32,
        }
    }

    /// Integer value; only called for properties checked to have an integer type.
    fn as_i64(self) -> i64 {
        match self {
            Num::I(v) => v,
            Num::F32(v) => v as i64,
            Num::F64(v) => v as i64,
        }
    }
}

enum Fail {
    /// The data ended.
    End,
    /// A text token that is not a value of the type; shown in the message.
    Bad(String),
}

/// Where values come from: ascii tokens or binary bytes.
trait Source {
    fn value(&mut self, ty: Scalar) -> Result<Num, Fail>;
    /// Skips `n` values of `ty` (fast for binary).
    fn skip(&mut self, ty: Scalar, n: u64) -> Result<(), Fail>;
    /// An error located at the start of the last value read.
    fn error(&self, reason: String) -> CloudIoError;
    fn remaining(&self) -> usize;
    fn is_ascii(&self) -> bool;
}

struct Ascii<'a> {
    tokens: TokenStream<'a>,
    mark: usize,
    name: &'a str,
}

impl Source for Ascii<'_> {
    fn value(&mut self, ty: Scalar) -> Result<Num, Fail> {
        self.mark = self.tokens.line();
        let tok = self.tokens.next_token().ok_or(Fail::End)?;
        let v = match ty {
            Scalar::F32 => parse_f32(tok).map(Num::F32),
            Scalar::F64 => parse_f64(tok).map(Num::F64),
            _ => {
                let (lo, hi) = ty.int_range();
                parse_int::<i64>(tok)
                    .filter(|v| (lo..=hi).contains(v))
                    .map(Num::I)
            }
        };
        v.ok_or_else(|| Fail::Bad(format!("{} is not a valid {}", show(tok), ty.name())))
    }

    fn skip(&mut self, ty: Scalar, n: u64) -> Result<(), Fail> {
        for _ in 0..n {
            self.value(ty)?;
        }
        Ok(())
    }

    fn error(&self, reason: String) -> CloudIoError {
        CloudIoError::text(self.name, self.mark, reason)
    }

    fn remaining(&self) -> usize {
        self.tokens.remaining()
    }

    fn is_ascii(&self) -> bool {
        true
    }
}

struct Binary<'a> {
    data: &'a [u8],
    pos: usize,
    mark: usize,
    big_endian: bool,
    section: &'static str,
    name: &'a str,
}

impl Binary<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], Fail> {
        let end = self.pos.checked_add(N).ok_or(Fail::End)?;
        let bytes = self.data.get(self.pos..end).ok_or(Fail::End)?;
        let mut a = [0u8; N];
        a.copy_from_slice(bytes);
        if self.big_endian {
            a.reverse();
        }
        self.pos = end;
        Ok(a)
    }
}

impl Source for Binary<'_> {
    fn value(&mut self, ty: Scalar) -> Result<Num, Fail> {
        self.mark = self.pos;
        // Bytes are put in little-endian order by `take`.
        Ok(match ty {
            Scalar::I8 => Num::I(i8::from_le_bytes(self.take()?).into()),
            Scalar::U8 => Num::I(u8::from_le_bytes(self.take()?).into()),
            Scalar::I16 => Num::I(i16::from_le_bytes(self.take()?).into()),
            Scalar::U16 => Num::I(u16::from_le_bytes(self.take()?).into()),
            Scalar::I32 => Num::I(i32::from_le_bytes(self.take()?).into()),
            Scalar::U32 => Num::I(u32::from_le_bytes(self.take()?).into()),
            Scalar::F32 => Num::F32(f32::from_le_bytes(self.take()?)),
            Scalar::F64 => Num::F64(f64::from_le_bytes(self.take()?)),
        })
    }

    fn skip(&mut self, ty: Scalar, n: u64) -> Result<(), Fail> {
        self.mark = self.pos;
        let bytes = usize::try_from(n)
            .ok()
            .and_then(|n| n.checked_mul(ty.size()))
            .ok_or(Fail::End)?;
        if bytes > self.data.len() - self.pos {
            return Err(Fail::End);
        }
        self.pos += bytes;
        Ok(())
    }

    fn error(&self, reason: String) -> CloudIoError {
        CloudIoError::binary(self.name, self.section, self.mark, reason)
    }

    fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    fn is_ascii(&self) -> bool {
        false
    }
}

/// What a file's vertex and face elements hold.
#[derive(Debug, Default)]
pub(crate) struct Body {
    pub vertices: Vec<[f32; 3]>,
    /// `0xAARRGGBB` (alpha 0 when the file has none), when red, green and blue are present.
    pub colors: Option<Vec<u32>>,
    pub labels: Option<Vec<u32>>,
    pub triangles: Vec<[u32; 3]>,
}

pub(crate) fn parse(bytes: &[u8], header: &Header, name: &str) -> Result<Body, CloudIoError> {
    match header.format {
        Format::Ascii => {
            let mut src = Ascii {
                tokens: TokenStream::new(bytes, header.data_offset, header.end_line + 1),
                mark: header.end_line + 1,
                name,
            };
            read_elements(&mut src, header, name)
        }
        Format::BinaryLittleEndian | Format::BinaryBigEndian => {
            let mut src = Binary {
                data: bytes,
                pos: header.data_offset,
                mark: header.data_offset,
                big_endian: header.format == Format::BinaryBigEndian,
                section: header.format.keyword(),
                name,
            };
            read_elements(&mut src, header, name)
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum VertexRole {
    X,
    Y,
    Z,
    Red,
    Green,
    Blue,
    Alpha,
    Label,
    Skip,
}

fn read_elements<S: Source>(
    src: &mut S,
    header: &Header,
    name: &str,
) -> Result<Body, CloudIoError> {
    let Some(vertex) = header.elements.iter().find(|e| e.name == "vertex") else {
        return Err(CloudIoError::header(
            name,
            header.end_line,
            "no vertex element",
        ));
    };
    let vertex_count = vertex.count;
    // Check what the header promises before reading any data, so a header problem is
    // reported as one even when the data is also bad.
    let vertex_roles = vertex_roles(vertex, name)?;
    let face_plan = match header.elements.iter().find(|e| e.name == "face") {
        Some(face) => face_indices(face, name)?,
        None => None,
    };
    let mut body = Body::default();
    let (mut vertices_done, mut faces_done) = (false, false);
    for element in &header.elements {
        // Only the first vertex / face element is decoded; repeats are skipped.
        match element.name.as_str() {
            "vertex" if !vertices_done => {
                vertices_done = true;
                read_vertices(src, element, &vertex_roles, &mut body)?
            }
            "face" if !faces_done => {
                faces_done = true;
                match face_plan {
                    Some(plan) => read_faces(src, element, plan, vertex_count, &mut body)?,
                    // A face element without indices carries nothing we use.
                    None => skip_element(src, element)?,
                }
            }
            _ => skip_element(src, element)?,
        }
    }
    // Anything after the last element is ignored.
    Ok(body)
}

/// The least number of bytes one row of `element` can take, to bound allocations.
fn min_row_bytes<S: Source>(src: &S, element: &Element) -> usize {
    element
        .props
        .iter()
        .map(|p| match (src.is_ascii(), p.kind) {
            (true, _) => 2,
            (false, PropKind::Scalar(s)) => s.size(),
            (false, PropKind::List { count, .. }) => count.size(),
        })
        .sum::<usize>()
        .max(1)
}

/// Capacity for `element.count` rows that cannot exceed what the data can hold.
fn capacity<S: Source>(src: &S, element: &Element) -> usize {
    let bound = src.remaining() / min_row_bytes(src, element) + 1;
    usize::try_from(element.count)
        .unwrap_or(usize::MAX)
        .min(bound)
}

fn truncated<S: Source>(src: &S, element: &Element, row: u64, fail: Fail) -> CloudIoError {
    match fail {
        Fail::End => src.error(format!(
            "data ends inside element {} row {row} (of {})",
            element.name, element.count
        )),
        Fail::Bad(what) => src.error(format!("element {} row {row}: {what}", element.name)),
    }
}

fn skip_element<S: Source>(src: &mut S, element: &Element) -> Result<(), CloudIoError> {
    for row in 0..element.count {
        for p in &element.props {
            let r = match p.kind {
                PropKind::Scalar(s) => src.skip(s, 1),
                PropKind::List { count, item } => src.value(count).and_then(|n| match n {
                    Num::I(n) if n >= 0 => src.skip(item, n as u64),
                    _ => Err(Fail::Bad(format!("list {} has a negative length", p.name))),
                }),
            };
            r.map_err(|f| truncated(src, element, row, f))?;
        }
    }
    Ok(())
}

/// The role of each vertex property, checked against what we can convert.
fn vertex_roles(element: &Element, name: &str) -> Result<Vec<VertexRole>, CloudIoError> {
    let header_err = |reason: String| CloudIoError::header(name, element.line, reason);
    let mut roles = Vec::with_capacity(element.props.len());
    for p in &element.props {
        let role = match p.name.as_str() {
            "x" => VertexRole::X,
            "y" => VertexRole::Y,
            "z" => VertexRole::Z,
            "red" => VertexRole::Red,
            "green" => VertexRole::Green,
            "blue" => VertexRole::Blue,
            "alpha" => VertexRole::Alpha,
            "label" => VertexRole::Label,
            _ => VertexRole::Skip,
        };
        if role != VertexRole::Skip {
            match p.kind {
                PropKind::List { .. } => {
                    return Err(header_err(format!(
                        "vertex property {} is a list; expected a number",
                        p.name
                    )));
                }
                PropKind::Scalar(s)
                    if !s.is_int()
                        && !matches!(role, VertexRole::X | VertexRole::Y | VertexRole::Z) =>
                {
                    return Err(header_err(format!(
                        "vertex property {} is {}; expected an integer type such as uchar",
                        p.name,
                        s.name()
                    )));
                }
                _ => {}
            }
            if roles.contains(&role) {
                return Err(header_err(format!(
                    "vertex property {} given twice",
                    p.name
                )));
            }
        }
        roles.push(role);
    }
    for (axis, label) in [
        (VertexRole::X, "x"),
        (VertexRole::Y, "y"),
        (VertexRole::Z, "z"),
    ] {
        if !roles.contains(&axis) {
            return Err(header_err(format!(
                "element vertex has no {label} property"
            )));
        }
    }
    Ok(roles)
}

fn read_vertices<S: Source>(
    src: &mut S,
    element: &Element,
    roles: &[VertexRole],
    body: &mut Body,
) -> Result<(), CloudIoError> {
    let has_color = [VertexRole::Red, VertexRole::Green, VertexRole::Blue]
        .iter()
        .all(|r| roles.contains(r));
    let has_label = roles.contains(&VertexRole::Label);

    let cap = capacity(src, element);
    body.vertices = Vec::with_capacity(cap);
    let mut colors = Vec::with_capacity(if has_color { cap } else { 0 });
    let mut labels = Vec::with_capacity(if has_label { cap } else { 0 });
    for row in 0..element.count {
        let mut v = [0f32; 3];
        let mut rgba = [0u32; 4];
        let mut label = 0u32;
        for (p, role) in element.props.iter().zip(roles) {
            let r = match (p.kind, role) {
                (PropKind::Scalar(s), VertexRole::Skip) => src.skip(s, 1),
                (PropKind::List { count, item }, _) => src.value(count).and_then(|n| match n {
                    Num::I(n) if n >= 0 => src.skip(item, n as u64),
                    _ => Err(Fail::Bad(format!("list {} has a negative length", p.name))),
                }),
                (PropKind::Scalar(s), role) => src.value(s).and_then(|n| {
                    match role {
                        VertexRole::X => v[0] = n.as_f32(),
                        VertexRole::Y => v[1] = n.as_f32(),
                        VertexRole::Z => v[2] = n.as_f32(),
                        VertexRole::Label => label = n.as_i64() as u32,
                        _ => {
                            let c = n.as_i64();
                            if !(0..=255).contains(&c) {
                                return Err(Fail::Bad(format!(
                                    "{} {c} is outside 0..=255",
                                    p.name
                                )));
                            }
                            let k = match role {
                                VertexRole::Red => 0,
                                VertexRole::Green => 1,
                                VertexRole::Blue => 2,
                                _ => 3,
                            };
                            rgba[k] = c as u32;
                        }
                    }
                    Ok(())
                }),
            };
            r.map_err(|f| truncated(src, element, row, f))?;
        }
        body.vertices.push(v);
        if has_color {
            colors.push((rgba[3] << 24) | (rgba[0] << 16) | (rgba[1] << 8) | rgba[2]);
        }
        if has_label {
            labels.push(label);
        }
    }
    body.colors = has_color.then_some(colors);
    body.labels = has_label.then_some(labels);
    Ok(())
}

/// The face property to read indices from (`vertex_indices` or `vertex_index`) with its
/// list types; `None` when the face element has neither.
fn face_indices(
    element: &Element,
    name: &str,
) -> Result<Option<(usize, Scalar, Scalar)>, CloudIoError> {
    let Some(indices) = element
        .find("vertex_indices")
        .or_else(|| element.find("vertex_index"))
    else {
        return Ok(None);
    };
    let prop = &element.props[indices];
    let PropKind::List { count, item } = prop.kind else {
        return Err(CloudIoError::header(
            name,
            element.line,
            format!("face property {} is not a list", prop.name),
        ));
    };
    if !item.is_int() {
        return Err(CloudIoError::header(
            name,
            element.line,
            format!(
                "face property {} holds {}; expected integer indices",
                prop.name,
                item.name()
            ),
        ));
    }
    Ok(Some((indices, count, item)))
}

fn read_faces<S: Source>(
    src: &mut S,
    element: &Element,
    (indices, count_ty, item): (usize, Scalar, Scalar),
    vertex_count: u64,
    body: &mut Body,
) -> Result<(), CloudIoError> {
    body.triangles.reserve(capacity(src, element));
    let mut polygon: Vec<u32> = Vec::new();
    for row in 0..element.count {
        for (k, p) in element.props.iter().enumerate() {
            let r = if k != indices {
                match p.kind {
                    PropKind::Scalar(s) => src.skip(s, 1),
                    PropKind::List { count, item } => src.value(count).and_then(|n| match n {
                        Num::I(n) if n >= 0 => src.skip(item, n as u64),
                        _ => Err(Fail::Bad(format!("list {} has a negative length", p.name))),
                    }),
                }
            } else {
                read_polygon(src, count_ty, item, vertex_count, &mut polygon)
            };
            r.map_err(|f| match f {
                Fail::Bad(what) => src.error(format!("face {row}: {what}")),
                end => truncated(src, element, row, end),
            })?;
        }
        // Fan triangulation: (0, i, i + 1). Exact for the convex polygons scanners write.
        for pair in polygon.windows(2).skip(1) {
            body.triangles.push([polygon[0], pair[0], pair[1]]);
        }
    }
    Ok(())
}

fn read_polygon<S: Source>(
    src: &mut S,
    count_ty: Scalar,
    item: Scalar,
    vertex_count: u64,
    polygon: &mut Vec<u32>,
) -> Result<(), Fail> {
    polygon.clear();
    let n = src.value(count_ty)?.as_i64();
    if n < 3 {
        return Err(Fail::Bad(format!(
            "{n} vertex indices (a face needs at least 3)"
        )));
    }
    for _ in 0..n {
        let index = src.value(item)?.as_i64();
        if index < 0 || index as u64 >= vertex_count {
            return Err(Fail::Bad(format!(
                "vertex index {index} out of range ({vertex_count} vertices)"
            )));
        }
        polygon.push(index as u32);
    }
    Ok(())
}
