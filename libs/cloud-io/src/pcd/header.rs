//! PCD header: parsed line by line up to and including `DATA`, then checked as a whole so
//! the keys may come in any order (old writers differ) and each error can still name the
//! line it is about.

use crate::cloud::Viewpoint;
use crate::error::CloudIoError;
use crate::pcd::Encoding;
use crate::text::{Lines, is_space, show};

/// Element type letter of a field (`TYPE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    I,
    U,
    F,
}

impl Kind {
    pub(crate) fn letter(self) -> char {
        match self {
            Kind::I => 'I',
            Kind::U => 'U',
            Kind::F => 'F',
        }
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Field {
    pub name: String,
    /// Bytes per element: 1, 2, 4 or 8.
    pub size: usize,
    pub kind: Kind,
    /// Elements per point (e.g. 308 for a descriptor). 0 is tolerated as PCL does: the
    /// field then takes no bytes and no ascii tokens.
    pub count: usize,
}

impl Field {
    /// `_` is PCL's name for padding: present in ascii and binary rows, absent from the
    /// binary_compressed columns (PCL's writer drops it there and its reader skips it).
    pub(crate) fn is_padding(&self) -> bool {
        self.name == "_"
    }

    pub(crate) fn bytes(&self) -> usize {
        // Cannot overflow: checked when the header was parsed.
        self.size * self.count
    }

    pub(crate) fn describe(&self) -> String {
        format!(
            "{} {} with COUNT {}",
            self.kind.letter(),
            self.size,
            self.count
        )
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Header {
    pub fields: Vec<Field>,
    pub width: u32,
    pub height: u32,
    /// `width * height`.
    pub points: u64,
    pub viewpoint: Viewpoint,
    pub encoding: Encoding,
    /// Bytes per point in binary rows (padding included).
    pub point_size: usize,
    /// Offset of the first byte after the `DATA` line.
    pub data_offset: usize,
    /// Line number of the `DATA` line (ascii data starts on the next line).
    pub data_line: usize,
    /// Line to blame for a field whose type is unusable: `TYPE` if present, else `FIELDS`.
    pub type_line: usize,
    pub fields_line: usize,
}

/// One header key with its arguments and line.
struct Entry<'a> {
    line: usize,
    args: Vec<&'a str>,
}

#[derive(Default)]
struct Raw<'a> {
    fields: Option<Entry<'a>>,
    size: Option<Entry<'a>>,
    kind: Option<Entry<'a>>,
    count: Option<Entry<'a>>,
    width: Option<Entry<'a>>,
    height: Option<Entry<'a>>,
    viewpoint: Option<Entry<'a>>,
    points: Option<Entry<'a>>,
    version: Option<Entry<'a>>,
}

pub(crate) fn parse(bytes: &[u8], name: &str) -> Result<Header, CloudIoError> {
    if bytes.is_empty() {
        return Err(CloudIoError::header(name, 1, "empty file"));
    }
    let mut raw = Raw::default();
    let mut last_line = 0;
    for (line, text, next) in Lines::new(bytes, 0, 1) {
        last_line = line;
        let Ok(text) = std::str::from_utf8(text) else {
            return Err(CloudIoError::header(
                name,
                line,
                format!("not text: {} (is this a PCD file?)", show(text)),
            ));
        };
        let text = text.trim_matches(|c: char| c.is_ascii() && is_space(c as u8));
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let mut words = text.split(|c: char| c.is_ascii() && is_space(c as u8));
        let keyword = words.next().unwrap_or_default();
        let entry = Entry {
            line,
            args: words.filter(|w| !w.is_empty()).collect(),
        };
        let slot = match keyword.to_ascii_uppercase().as_str() {
            "VERSION" => &mut raw.version,
            // COLUMNS is the pre-0.7 name of FIELDS.
            "FIELDS" | "COLUMNS" => &mut raw.fields,
            "SIZE" => &mut raw.size,
            "TYPE" => &mut raw.kind,
            "COUNT" => &mut raw.count,
            "WIDTH" => &mut raw.width,
            "HEIGHT" => &mut raw.height,
            "VIEWPOINT" => &mut raw.viewpoint,
            "POINTS" => &mut raw.points,
            "DATA" => return finish(raw, entry, next, name),
            _ => {
                return Err(CloudIoError::header(
                    name,
                    line,
                    format!(
                        "unknown keyword {} (expected VERSION, FIELDS, SIZE, TYPE, COUNT, \
                         WIDTH, HEIGHT, VIEWPOINT, POINTS or DATA)",
                        show(keyword.as_bytes())
                    ),
                ));
            }
        };
        if let Some(first) = slot {
            return Err(CloudIoError::header(
                name,
                line,
                format!(
                    "{} given twice (first on line {})",
                    keyword.to_ascii_uppercase(),
                    first.line
                ),
            ));
        }
        *slot = Some(entry);
    }
    Err(CloudIoError::header(
        name,
        last_line + 1,
        "file ends before the DATA line (header only, or not a PCD file)",
    ))
}

/// Checks that a per-field line (SIZE, TYPE, COUNT) has one entry per field.
fn per_field<'a>(
    entry: &'a Option<Entry<'a>>,
    key: &str,
    fields: usize,
    name: &str,
) -> Result<Option<&'a Entry<'a>>, CloudIoError> {
    match entry {
        Some(e) if e.args.len() != fields => Err(CloudIoError::header(
            name,
            e.line,
            format!("{key} has {} entries but FIELDS has {fields}", e.args.len()),
        )),
        other => Ok(other.as_ref()),
    }
}

fn single_u64(entry: &Entry, key: &str, name: &str) -> Result<u64, CloudIoError> {
    match entry.args.as_slice() {
        [value] => value.parse().map_err(|_| {
            CloudIoError::header(
                name,
                entry.line,
                format!(
                    "{key} {} is not a non-negative integer",
                    show(value.as_bytes())
                ),
            )
        }),
        args => Err(CloudIoError::header(
            name,
            entry.line,
            format!("{key} needs one value, found {}", args.len()),
        )),
    }
}

fn finish(raw: Raw, data: Entry, data_offset: usize, name: &str) -> Result<Header, CloudIoError> {
    let data_line = data.line;
    let encoding = match data.args.as_slice() {
        [enc] => match enc.to_ascii_lowercase().as_str() {
            "ascii" => Encoding::Ascii,
            "binary" => Encoding::Binary,
            "binary_compressed" => Encoding::BinaryCompressed,
            _ => {
                return Err(CloudIoError::header(
                    name,
                    data_line,
                    format!(
                        "unknown DATA encoding {} (expected ascii, binary or binary_compressed)",
                        show(enc.as_bytes())
                    ),
                ));
            }
        },
        args => {
            return Err(CloudIoError::header(
                name,
                data_line,
                format!(
                    "DATA needs one value (ascii, binary or binary_compressed), found {}",
                    args.len()
                ),
            ));
        }
    };

    let Some(fields_entry) = &raw.fields else {
        return Err(CloudIoError::header(
            name,
            data_line,
            "no FIELDS line before DATA",
        ));
    };
    let names = &fields_entry.args;
    let n = names.len();
    if n == 0 {
        return Err(CloudIoError::header(
            name,
            fields_entry.line,
            "FIELDS lists no fields",
        ));
    }
    let size_entry = per_field(&raw.size, "SIZE", n, name)?;
    let type_entry = per_field(&raw.kind, "TYPE", n, name)?;
    let count_entry = per_field(&raw.count, "COUNT", n, name)?;

    let mut fields = Vec::with_capacity(n);
    let mut point_size = 0usize;
    for (i, field_name) in names.iter().enumerate() {
        // Old files without SIZE/TYPE/COUNT: PCL defaults every field to one float32.
        let size = match size_entry {
            None => 4,
            Some(e) => match e.args[i] {
                "1" => 1,
                "2" => 2,
                "4" => 4,
                "8" => 8,
                other => {
                    return Err(CloudIoError::header(
                        name,
                        e.line,
                        format!(
                            "SIZE {} of field {field_name} is not 1, 2, 4 or 8",
                            show(other.as_bytes())
                        ),
                    ));
                }
            },
        };
        let kind = match type_entry {
            None => Kind::F,
            Some(e) => match e.args[i] {
                "F" | "f" => Kind::F,
                "I" | "i" => Kind::I,
                "U" | "u" => Kind::U,
                other => {
                    return Err(CloudIoError::header(
                        name,
                        e.line,
                        format!(
                            "TYPE {} of field {field_name} is not I, U or F",
                            show(other.as_bytes())
                        ),
                    ));
                }
            },
        };
        if kind == Kind::F && size != 4 && size != 8 {
            let line = type_entry
                .or(size_entry)
                .map_or(fields_entry.line, |e| e.line);
            return Err(CloudIoError::header(
                name,
                line,
                format!("field {field_name}: TYPE F with SIZE {size} (floats are 4 or 8 bytes)"),
            ));
        }
        let count = match count_entry {
            None => 1,
            Some(e) => e.args[i].parse::<usize>().map_err(|_| {
                CloudIoError::header(
                    name,
                    e.line,
                    format!(
                        "COUNT {} of field {field_name} is not a non-negative integer",
                        show(e.args[i].as_bytes())
                    ),
                )
            })?,
        };
        point_size = count
            .checked_mul(size)
            .and_then(|b| point_size.checked_add(b))
            .ok_or_else(|| {
                let line = count_entry.map_or(fields_entry.line, |e| e.line);
                CloudIoError::header(name, line, "point size overflows")
            })?;
        fields.push(Field {
            name: (*field_name).to_owned(),
            size,
            kind,
            count,
        });
    }

    let width = raw
        .width
        .as_ref()
        .map(|e| single_u64(e, "WIDTH", name))
        .transpose()?;
    let height = raw
        .height
        .as_ref()
        .map(|e| single_u64(e, "HEIGHT", name))
        .transpose()?;
    let points = raw
        .points
        .as_ref()
        .map(|e| single_u64(e, "POINTS", name))
        .transpose()?;
    let (width, height) = dimensions(&raw, width, height, points, data_line, name)?;
    let width_u32 = u32::try_from(width).map_err(|_| {
        let line = raw.width.as_ref().map_or(data_line, |e| e.line);
        CloudIoError::header(name, line, format!("WIDTH {width} exceeds {}", u32::MAX))
    })?;
    let height_u32 = u32::try_from(height).map_err(|_| {
        let line = raw.height.as_ref().map_or(data_line, |e| e.line);
        CloudIoError::header(name, line, format!("HEIGHT {height} exceeds {}", u32::MAX))
    })?;

    let viewpoint = match &raw.viewpoint {
        None => Viewpoint::IDENTITY,
        Some(e) => {
            if e.args.len() != 7 {
                return Err(CloudIoError::header(
                    name,
                    e.line,
                    format!(
                        "VIEWPOINT needs 7 values (tx ty tz qw qx qy qz), found {}",
                        e.args.len()
                    ),
                ));
            }
            let mut v = [0f32; 7];
            for (slot, arg) in v.iter_mut().zip(&e.args) {
                *slot = crate::text::parse_f32(arg.as_bytes()).ok_or_else(|| {
                    CloudIoError::header(
                        name,
                        e.line,
                        format!("VIEWPOINT value {} is not a number", show(arg.as_bytes())),
                    )
                })?;
            }
            Viewpoint {
                translation: [v[0], v[1], v[2]],
                quaternion: [v[3], v[4], v[5], v[6]],
            }
        }
    };

    Ok(Header {
        fields,
        width: width_u32,
        height: height_u32,
        points: u64::from(width_u32) * u64::from(height_u32),
        viewpoint,
        encoding,
        point_size,
        data_offset,
        data_line,
        type_line: type_entry.map_or(fields_entry.line, |e| e.line),
        fields_line: fields_entry.line,
    })
}

/// Width and height from WIDTH / HEIGHT / POINTS, tolerating what old writers left out
/// (as PCL does: no HEIGHT means 1, no WIDTH/HEIGHT means POINTS × 1), and refusing
/// disagreement.
fn dimensions(
    raw: &Raw,
    width: Option<u64>,
    height: Option<u64>,
    points: Option<u64>,
    data_line: usize,
    name: &str,
) -> Result<(u64, u64), CloudIoError> {
    let points_line = raw.points.as_ref().map_or(data_line, |e| e.line);
    match (width, height, points) {
        (Some(w), Some(h), Some(p)) => match w.checked_mul(h) {
            Some(wh) if wh == p => Ok((w, h)),
            _ => Err(CloudIoError::header(
                name,
                points_line,
                format!(
                    "POINTS {p} but WIDTH × HEIGHT = {w} × {h} = {}",
                    u128::from(w) * u128::from(h)
                ),
            )),
        },
        (Some(w), None, Some(p)) => {
            if w == p {
                Ok((w, 1))
            } else {
                Err(CloudIoError::header(
                    name,
                    points_line,
                    format!("POINTS {p} but WIDTH {w} (and no HEIGHT, so 1)"),
                ))
            }
        }
        (None, Some(h), Some(p)) => {
            if h != 0 && p % h == 0 {
                Ok((p / h, h))
            } else if h == 0 && p == 0 {
                Ok((0, 0))
            } else {
                Err(CloudIoError::header(
                    name,
                    points_line,
                    format!("POINTS {p} is not a multiple of HEIGHT {h} (and no WIDTH)"),
                ))
            }
        }
        (None, None, Some(p)) => Ok((p, 1)),
        (Some(w), Some(h), None) => match w.checked_mul(h) {
            Some(_) => Ok((w, h)),
            None => Err(CloudIoError::header(
                name,
                data_line,
                format!("WIDTH × HEIGHT = {w} × {h} overflows"),
            )),
        },
        (Some(w), None, None) => Ok((w, 1)),
        (None, _, None) => Err(CloudIoError::header(
            name,
            data_line,
            "no POINTS and no WIDTH before DATA: the number of points is unknown",
        )),
    }
}
