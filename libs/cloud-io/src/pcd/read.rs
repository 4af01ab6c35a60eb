//! PCD bodies: ascii rows, binary rows, binary_compressed columns.

use shared_types::PointXYZRGB;

use crate::cloud::PointCloud;
use crate::error::CloudIoError;
use crate::pcd::Encoding;
use crate::pcd::header::{self, Field, Header, Kind};
use crate::text::{Lines, parse_f32, parse_f64, parse_int, show, tokens};

/// LZF's best case: a 3-byte back reference copies 264 bytes. No valid stream expands
/// more, so a header claiming more is lying and must not drive an allocation.
const LZF_MAX_EXPANSION: u64 = 88;

/// What a field is used for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    X,
    Y,
    Z,
    Color,
    Label,
    Skip,
}

/// Which field feeds which part of the point, checked against what we can convert.
struct Layout {
    roles: Vec<Role>,
    has_color: bool,
    has_label: bool,
}

impl Layout {
    fn new(header: &Header, name: &str) -> Result<Self, CloudIoError> {
        let mut roles = vec![Role::Skip; header.fields.len()];
        let mut seen: [Option<&str>; 5] = [None; 5];
        for (i, f) in header.fields.iter().enumerate() {
            let (role, slot) = match f.name.as_str() {
                "x" => (Role::X, 0),
                "y" => (Role::Y, 1),
                "z" => (Role::Z, 2),
                "rgb" | "rgba" => (Role::Color, 3),
                "label" => (Role::Label, 4),
                _ => continue,
            };
            if let Some(first) = seen[slot] {
                return Err(CloudIoError::header(
                    name,
                    header.fields_line,
                    format!("fields {first} and {} both given", f.name),
                ));
            }
            seen[slot] = Some(&f.name);
            let ok = match role {
                Role::X | Role::Y | Role::Z => f.kind == Kind::F && f.count == 1,
                // Packed colour: the 4 bytes are taken as they are, whatever the type letter
                // (U for PCL's rgba, F for old rgb files such as office1.pcd, I in some tools).
                Role::Color => f.size == 4 && f.count == 1,
                Role::Label => f.kind != Kind::F && f.size <= 4 && f.count == 1,
                Role::Skip => true,
            };
            if !ok {
                let expected = match role {
                    Role::Color => "U 4, I 4 or F 4 with COUNT 1",
                    Role::Label => "U or I of size 1, 2 or 4 with COUNT 1",
                    _ => "F 4 or F 8 with COUNT 1",
                };
                return Err(CloudIoError::header(
                    name,
                    header.type_line,
                    format!("field {} is {}; expected {expected}", f.name, f.describe()),
                ));
            }
            roles[i] = role;
        }
        for (slot, axis) in ["x", "y", "z"].iter().enumerate() {
            if seen[slot].is_none() {
                let list: Vec<&str> = header.fields.iter().map(|f| f.name.as_str()).collect();
                return Err(CloudIoError::header(
                    name,
                    header.fields_line,
                    format!("no {axis} field (FIELDS {})", list.join(" ")),
                ));
            }
        }
        Ok(Self {
            roles,
            has_color: seen[3].is_some(),
            has_label: seen[4].is_some(),
        })
    }
}

pub(crate) fn parse(bytes: &[u8], name: &str) -> Result<PointCloud, CloudIoError> {
    let header = header::parse(bytes, name)?;
    let layout = Layout::new(&header, name)?;
    let mut points = Vec::new();
    let mut labels = Vec::new();
    match header.encoding {
        Encoding::Ascii => read_ascii(bytes, &header, &layout, &mut points, &mut labels, name)?,
        Encoding::Binary => read_binary(bytes, &header, &layout, &mut points, &mut labels, name)?,
        Encoding::BinaryCompressed => {
            read_compressed(bytes, &header, &layout, &mut points, &mut labels, name)?
        }
    }
    let cloud = PointCloud {
        width: header.width,
        height: header.height,
        points,
        labels: layout.has_label.then_some(labels),
        has_color: layout.has_color,
        viewpoint: header.viewpoint,
    };
    // The readers fill exactly `points` entries; this is a cheap guard for the invariant.
    cloud.validate().map_err(|e| e.with_source_name(name))?;
    Ok(cloud)
}

/// Number of points as a usize, refusing counts the data cannot possibly hold. `min_bytes`
/// is the least a point occupies; returns the count, ready to size allocations.
fn bounded_points(header: &Header, available: usize, min_bytes: usize) -> Option<usize> {
    let n = usize::try_from(header.points).ok()?;
    (n.checked_mul(min_bytes.max(1))? <= available).then_some(n)
}

// ---------------------------------------------------------------- binary values

/// The 4 bytes at `at`; callers check the length first.
fn le4(b: &[u8], at: usize) -> [u8; 4] {
    [b[at], b[at + 1], b[at + 2], b[at + 3]]
}

/// Where the values of one field are: a contiguous column (binary_compressed) or one
/// slot in every row (binary).
#[derive(Clone, Copy)]
enum Values<'a> {
    Column(&'a [u8]),
    Rows {
        data: &'a [u8],
        stride: usize,
        offset: usize,
    },
}

/// Calls `set(dst[i], bytes of value i)` for every point, `N` bytes per value. Written
/// as zipped slice iterators so the loops compile without per-value bounds checks.
fn fill<const N: usize, T>(dst: &mut [T], values: Values, set: impl Fn(&mut T, [u8; N])) {
    let as_array = |b: &[u8]| -> [u8; N] {
        let mut a = [0u8; N];
        a.copy_from_slice(&b[..N]);
        a
    };
    match values {
        Values::Column(col) => {
            for (d, b) in dst.iter_mut().zip(col.chunks_exact(N)) {
                set(d, as_array(b));
            }
        }
        Values::Rows {
            data,
            stride,
            offset,
        } => {
            for (d, row) in dst.iter_mut().zip(data.chunks_exact(stride)) {
                set(d, as_array(&row[offset..]));
            }
        }
    }
}

fn fill_coord(points: &mut [PointXYZRGB], values: Values, size: usize, axis: Role) {
    let store = |p: &mut PointXYZRGB, v: f32| match axis {
        Role::X => p.x = v,
        Role::Y => p.y = v,
        _ => p.z = v,
    };
    if size == 8 {
        fill::<8, _>(points, values, |p, b| {
            store(p, f64::from_le_bytes(b) as f32)
        });
    } else {
        fill::<4, _>(points, values, |p, b| store(p, f32::from_le_bytes(b)));
    }
}

/// Decodes `n` points whose field `f` has its values at `values(f)`.
fn decode<'a>(
    n: usize,
    header: &Header,
    layout: &Layout,
    values: impl Fn(usize) -> Values<'a>,
    points: &mut Vec<PointXYZRGB>,
    labels: &mut Vec<u32>,
) {
    points.resize(n, PointXYZRGB::new(0.0, 0.0, 0.0, 0));
    for (f, (&role, field)) in layout.roles.iter().zip(&header.fields).enumerate() {
        match role {
            Role::X | Role::Y | Role::Z => fill_coord(points, values(f), field.size, role),
            // The 4 bytes are the packed colour whatever the type letter.
            Role::Color => fill::<4, _>(points, values(f), |p, b| p.rgb = u32::from_le_bytes(b)),
            Role::Label => {
                labels.resize(n, 0);
                let v = values(f);
                match (field.kind, field.size) {
                    (Kind::U, 1) => fill::<1, _>(labels, v, |l, b| *l = u32::from(b[0])),
                    (Kind::I, 1) => {
                        fill::<1, _>(labels, v, |l, b| *l = i32::from(b[0] as i8) as u32)
                    }
                    (Kind::U, 2) => {
                        fill::<2, _>(labels, v, |l, b| *l = u32::from(u16::from_le_bytes(b)))
                    }
                    (Kind::I, 2) => fill::<2, _>(labels, v, |l, b| {
                        *l = i32::from(i16::from_le_bytes(b)) as u32
                    }),
                    // U 4 as is; I 4 keeps its bits (a negative label becomes a large one).
                    _ => fill::<4, _>(labels, v, |l, b| *l = u32::from_le_bytes(b)),
                }
            }
            Role::Skip => {}
        }
    }
}

fn read_binary(
    bytes: &[u8],
    header: &Header,
    layout: &Layout,
    points: &mut Vec<PointXYZRGB>,
    labels: &mut Vec<u32>,
    name: &str,
) -> Result<(), CloudIoError> {
    let start = header.data_offset;
    let available = bytes.len() - start;
    let Some(n) = bounded_points(header, available, header.point_size) else {
        return Err(CloudIoError::binary(
            name,
            "binary",
            start,
            format!(
                "{} points × {} bytes need {} bytes but only {available} bytes follow the header",
                header.points,
                header.point_size,
                u128::from(header.points) * header.point_size as u128
            ),
        ));
    };
    // Bytes past the last point are ignored: PCL's own writer pads binary files to a page.
    let data = &bytes[start..start + n * header.point_size];
    let mut offsets = Vec::with_capacity(header.fields.len());
    let mut at = 0;
    for f in &header.fields {
        offsets.push(at);
        at += f.bytes();
    }
    let values = |f: usize| Values::Rows {
        data,
        stride: header.point_size,
        offset: offsets[f],
    };
    decode(n, header, layout, values, points, labels);
    Ok(())
}

fn read_compressed(
    bytes: &[u8],
    header: &Header,
    layout: &Layout,
    points: &mut Vec<PointXYZRGB>,
    labels: &mut Vec<u32>,
    name: &str,
) -> Result<(), CloudIoError> {
    const SECTION: &str = "binary_compressed";
    let start = header.data_offset;
    let rest = &bytes[start..];
    if rest.len() < 8 {
        return Err(CloudIoError::binary(
            name,
            SECTION,
            start,
            format!(
                "needs 8 bytes of compressed/uncompressed sizes, only {} left in the file",
                rest.len()
            ),
        ));
    }
    let compressed = u32::from_le_bytes(le4(rest, 0)) as usize;
    let uncompressed = u32::from_le_bytes(le4(rest, 4)) as u64;
    // Padding fields are not stored in the columns.
    let column_point_size: usize = header
        .fields
        .iter()
        .filter(|f| !f.is_padding())
        .map(Field::bytes)
        .sum();
    let expected = u128::from(header.points) * column_point_size as u128;
    if u128::from(uncompressed) != expected {
        return Err(CloudIoError::binary(
            name,
            SECTION,
            start + 4,
            format!(
                "uncompressed size {uncompressed} does not match POINTS × point size = {} × {} = {expected}",
                header.points, column_point_size
            ),
        ));
    }
    let left = rest.len() - 8;
    if compressed > left {
        return Err(CloudIoError::binary(
            name,
            SECTION,
            start,
            format!("compressed size {compressed} exceeds the {left} bytes left in the file"),
        ));
    }
    if uncompressed > compressed as u64 * LZF_MAX_EXPANSION {
        return Err(CloudIoError::binary(
            name,
            SECTION,
            start + 4,
            format!(
                "uncompressed size {uncompressed} cannot come from {compressed} compressed bytes \
                 (LZF expands at most {LZF_MAX_EXPANSION}×)"
            ),
        ));
    }
    if uncompressed > i32::MAX as u64 {
        // The lzf crate indexes its output with i32 arithmetic.
        return Err(CloudIoError::binary(
            name,
            SECTION,
            start + 4,
            format!("uncompressed size {uncompressed} exceeds the 2 GiB the LZF decoder supports"),
        ));
    }
    // Now bounded by 88 × the file size, so safe to allocate.
    let uncompressed = uncompressed as usize;
    let n = header.points as usize;
    if uncompressed == 0 {
        return Ok(());
    }
    let payload = &rest[8..8 + compressed];
    let buf = lzf::decompress(payload, uncompressed).map_err(|e| {
        CloudIoError::binary(
            name,
            SECTION,
            start + 8,
            format!(
                "LZF data is corrupt ({}); {compressed} compressed bytes should give {uncompressed}",
                match e {
                    lzf::LzfError::BufferTooSmall => "it decompresses to more than announced",
                    lzf::LzfError::DataCorrupted => "invalid back reference or truncated run",
                    _ => "decoder error",
                }
            ),
        )
    })?;
    if buf.len() != uncompressed {
        return Err(CloudIoError::binary(
            name,
            SECTION,
            start + 8,
            format!(
                "LZF data decompresses to {} bytes, the header announced {uncompressed}",
                buf.len()
            ),
        ));
    }
    // Column-major: all values of field 1, then of field 2, ... (padding has no column).
    let mut columns = Vec::with_capacity(header.fields.len());
    let mut at = 0usize;
    for f in &header.fields {
        let len = if f.is_padding() { 0 } else { n * f.bytes() };
        columns.push(&buf[at..at + len]);
        at += len;
    }
    decode(
        n,
        header,
        layout,
        |f| Values::Column(columns[f]),
        points,
        labels,
    );
    Ok(())
}

// ---------------------------------------------------------------- ascii

fn read_ascii(
    bytes: &[u8],
    header: &Header,
    layout: &Layout,
    points: &mut Vec<PointXYZRGB>,
    labels: &mut Vec<u32>,
    name: &str,
) -> Result<(), CloudIoError> {
    let per_point: usize = header.fields.iter().map(|f| f.count).sum();
    let n = usize::try_from(header.points).unwrap_or(usize::MAX);
    // Reserve only what the text can hold (a value takes at least one character and one
    // separator); a POINTS that lies then fails where the data ends, without allocating.
    let available = bytes.len() - header.data_offset;
    let capacity = n.min(available / per_point.saturating_mul(2).max(1) + 1);
    points.reserve_exact(capacity);
    if layout.has_label {
        labels.reserve_exact(capacity);
    }
    let describe = || -> String {
        if header.fields.len() <= 8 {
            let names: Vec<&str> = header.fields.iter().map(|f| f.name.as_str()).collect();
            format!(" ({})", names.join(" "))
        } else {
            String::new()
        }
    };
    let mut last_line = header.data_line;
    let mut lines = Lines::new(bytes, header.data_offset, header.data_line + 1);
    while points.len() < n {
        let Some((line, text, _)) = lines.next() else {
            return Err(CloudIoError::text(
                name,
                last_line + 1,
                format!("ascii data ends after {} of {n} points", points.len()),
            ));
        };
        last_line = line;
        let mut toks = tokens(text).peekable();
        if toks.peek().is_none() {
            continue; // blank line
        }
        let mut p = PointXYZRGB::new(0.0, 0.0, 0.0, 0);
        let mut found = 0usize;
        for (f, role) in header.fields.iter().zip(&layout.roles) {
            for _ in 0..f.count {
                let Some(tok) = toks.next() else {
                    return Err(CloudIoError::text(
                        name,
                        line,
                        format!(
                            "expected {per_point} values{} per point, found {found}",
                            describe()
                        ),
                    ));
                };
                found += 1;
                let bad = || {
                    CloudIoError::text(
                        name,
                        line,
                        format!(
                            "value {} of field {} is not a valid {} {}",
                            show(tok),
                            f.name,
                            f.kind.letter(),
                            f.size
                        ),
                    )
                };
                match role {
                    Role::X | Role::Y | Role::Z => {
                        let v = if f.size == 8 {
                            parse_f64(tok).map(|v| v as f32)
                        } else {
                            parse_f32(tok)
                        }
                        .ok_or_else(bad)?;
                        match role {
                            Role::X => p.x = v,
                            Role::Y => p.y = v,
                            _ => p.z = v,
                        }
                    }
                    Role::Color => {
                        p.rgb = match f.kind {
                            Kind::U => parse_int::<u32>(tok),
                            Kind::I => parse_int::<i32>(tok).map(|v| v as u32),
                            // Old writers printed the float whose bits are the colour.
                            Kind::F => parse_f32(tok).map(f32::to_bits),
                        }
                        .ok_or_else(bad)?;
                    }
                    Role::Label => {
                        let v = match f.kind {
                            Kind::U => parse_int::<u32>(tok).filter(|&v| fits_unsigned(v, f.size)),
                            _ => parse_int::<i32>(tok)
                                .filter(|&v| fits_signed(v, f.size))
                                .map(|v| v as u32),
                        }
                        .ok_or_else(bad)?;
                        labels.push(v);
                    }
                    Role::Skip => {
                        if !valid_value(tok, f) {
                            return Err(bad());
                        }
                    }
                }
            }
        }
        let extra = toks.count();
        if extra > 0 {
            return Err(CloudIoError::text(
                name,
                line,
                format!(
                    "expected {per_point} values{} per point, found {}",
                    describe(),
                    per_point.saturating_add(extra)
                ),
            ));
        }
        points.push(p);
    }
    // Anything after the last announced point is ignored, as PCL does.
    Ok(())
}

fn fits_unsigned(v: u32, size: usize) -> bool {
    size >= 4 || v < (1 << (8 * size))
}

fn fits_signed(v: i32, size: usize) -> bool {
    size >= 4 || (-(1 << (8 * size - 1))..(1 << (8 * size - 1))).contains(&v)
}

/// Whether an ascii token of a skipped field is a well-formed value of its type.
fn valid_value(tok: &[u8], f: &Field) -> bool {
    match (f.kind, f.size) {
        (Kind::F, 4) => parse_f32(tok).is_some(),
        (Kind::F, _) => parse_f64(tok).is_some(),
        (Kind::U, 1) => parse_int::<u8>(tok).is_some(),
        (Kind::U, 2) => parse_int::<u16>(tok).is_some(),
        (Kind::U, 4) => parse_int::<u32>(tok).is_some(),
        (Kind::U, _) => parse_int::<u64>(tok).is_some(),
        (Kind::I, 1) => parse_int::<i8>(tok).is_some(),
        (Kind::I, 2) => parse_int::<i16>(tok).is_some(),
        (Kind::I, 4) => parse_int::<i32>(tok).is_some(),
        (Kind::I, _) => parse_int::<i64>(tok).is_some(),
    }
}
