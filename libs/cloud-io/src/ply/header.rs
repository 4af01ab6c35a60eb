//! PLY header: `ply`, `format`, `element` / `property` declarations, `end_header`.

use crate::error::CloudIoError;
use crate::text::{Lines, is_space, show};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &str) -> Option<Self> {
        // Both the original names and the sized aliases are in use.
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    pub(crate) fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    pub(crate) fn is_int(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// Inclusive range of an integer type.
    pub(crate) fn int_range(self) -> (i64, i64) {
        match self {
            Scalar::I8 => (i8::MIN.into(), i8::MAX.into()),
            Scalar::U8 => (0, u8::MAX.into()),
            Scalar::I16 => (i16::MIN.into(), i16::MAX.into()),
            Scalar::U16 => (0, u16::MAX.into()),
            Scalar::I32 => (i32::MIN.into(), i32::MAX.into()),
            Scalar::U32 => (0, u32::MAX.into()),
            Scalar::F32 | Scalar::F64 => (i64::MIN, i64::MAX),
        }
    }

    pub(crate) fn name(self) -> &'static str {
        match self {
            Scalar::I8 => "char",
            Scalar::U8 => "uchar",
            Scalar::I16 => "short",
            Scalar::U16 => "ushort",
            Scalar::I32 => "int",
            Scalar::U32 => "uint",
            Scalar::F32 => "float",
            Scalar::F64 => "double",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PropKind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
pub(crate) struct Property {
    pub name: String,
    pub kind: PropKind,
}

#[derive(Debug, Clone)]
pub(crate) struct Element {
    pub name: String,
    pub count: u64,
    pub props: Vec<Property>,
    /// Header line of the `element` declaration.
    pub line: usize,
}

impl Element {
    pub(crate) fn find(&self, name: &str) -> Option<usize> {
        self.props.iter().position(|p| p.name == name)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Format {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

impl Format {
    pub(crate) fn keyword(self) -> &'static str {
        match self {
            Format::Ascii => "ascii",
            Format::BinaryLittleEndian => "binary_little_endian",
            Format::BinaryBigEndian => "binary_big_endian",
        }
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Header {
    pub format: Format,
    pub elements: Vec<Element>,
    /// First byte after the `end_header` line.
    pub data_offset: usize,
    /// Line number of `end_header`.
    pub end_line: usize,
}

pub(crate) fn parse(bytes: &[u8], name: &str) -> Result<Header, CloudIoError> {
    if bytes.is_empty() {
        return Err(CloudIoError::header(name, 1, "empty file"));
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut last_line = 0;
    for (line, text, next) in Lines::new(bytes, 0, 1) {
        last_line = line;
        let err = |reason: String| CloudIoError::header(name, line, reason);
        let Ok(text) = std::str::from_utf8(text) else {
            return Err(err(format!("not text: {}", show(text))));
        };
        let mut words = text
            .split(|c: char| c.is_ascii() && is_space(c as u8))
            .filter(|w| !w.is_empty());
        let keyword = words.next().unwrap_or_default();
        if line == 1 {
            if keyword != "ply" || words.next().is_some() {
                return Err(err(format!(
                    "not a PLY file: first line is {} instead of \"ply\"",
                    show(text.as_bytes())
                )));
            }
            continue;
        }
        let args: Vec<&str> = words.collect();
        match keyword {
            "" | "comment" | "obj_info" => {}
            "format" => {
                if format.is_some() {
                    return Err(err("format given twice".into()));
                }
                format = Some(match args.as_slice() {
                    ["ascii", _] => Format::Ascii,
                    ["binary_little_endian", _] => Format::BinaryLittleEndian,
                    ["binary_big_endian", _] => Format::BinaryBigEndian,
                    _ => {
                        return Err(err(format!(
                            "format {} is not ascii, binary_little_endian or \
                             binary_big_endian with a version",
                            show(args.join(" ").as_bytes())
                        )));
                    }
                });
            }
            "element" => {
                let [element, count] = args.as_slice() else {
                    return Err(err("element needs a name and a count".into()));
                };
                let count = count.parse::<u64>().map_err(|_| {
                    err(format!(
                        "element {element}: count {} is not a non-negative integer",
                        show(count.as_bytes())
                    ))
                })?;
                elements.push(Element {
                    name: (*element).to_owned(),
                    count,
                    props: Vec::new(),
                    line,
                });
            }
            "property" => {
                let Some(element) = elements.last_mut() else {
                    return Err(err("property before any element".into()));
                };
                let scalar = |t: &str| {
                    Scalar::from_name(t)
                        .ok_or_else(|| err(format!("unknown property type {}", show(t.as_bytes()))))
                };
                let (kind, prop) = match args.as_slice() {
                    ["list", count, item, prop] => {
                        let count = scalar(count)?;
                        if !count.is_int() {
                            return Err(err(format!(
                                "list {prop}: the length type {} is not an integer type",
                                count.name()
                            )));
                        }
                        (
                            PropKind::List {
                                count,
                                item: scalar(item)?,
                            },
                            prop,
                        )
                    }
                    [ty, prop] if *ty != "list" => (PropKind::Scalar(scalar(ty)?), prop),
                    _ => {
                        return Err(err(
                            "property needs a type and a name, or list <length type> \
                             <item type> <name>"
                                .into(),
                        ));
                    }
                };
                element.props.push(Property {
                    name: (*prop).to_owned(),
                    kind,
                });
            }
            "end_header" => {
                let Some(format) = format else {
                    return Err(err("end_header before any format line".into()));
                };
                return Ok(Header {
                    format,
                    elements,
                    data_offset: next,
                    end_line: line,
                });
            }
            other => {
                return Err(err(format!(
                    "unknown keyword {} (expected format, comment, obj_info, element, \
                     property or end_header)",
                    show(other.as_bytes())
                )));
            }
        }
    }
    Err(CloudIoError::header(
        name,
        last_line + 1,
        "file ends before end_header",
    ))
}
