//! PNG out (8-bit RGB, the caption in tEXt chunks) and back in (for tests and tools).

use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::Path;

use crate::RenderError;
use crate::picture::Image;

/// tEXt is Latin-1; anything else becomes `?` (the captions are ASCII anyway).
fn latin1(s: &str) -> String {
    s.chars()
        .map(|c| {
            if (c as u32) < 256 && c != '\0' {
                c
            } else {
                '?'
            }
        })
        .collect()
}

/// The PNG bytes of `image` with `text` as tEXt chunks (keyword, text), e.g. `Title`,
/// `Description`. Same image and text, same bytes.
pub fn encode(image: &Image, text: &[(&str, &str)]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, image.width, image.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Fast: an 800×600 picture in a few ms; the flat backgrounds compress well anyway.
        enc.set_compression(png::Compression::Fast);
        for (k, v) in text {
            enc.add_text_chunk(latin1(k), latin1(v))
                .map_err(|e| e.to_string())?;
        }
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(&image.rgb).map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Writes `image` to `path` as PNG; returns the file's size in bytes.
pub fn write(path: &Path, image: &Image, text: &[(&str, &str)]) -> Result<u64, RenderError> {
    let bytes = encode(image, text).map_err(|reason| RenderError::Encode {
        path: path.to_path_buf(),
        reason,
    })?;
    let io = |source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = BufWriter::new(File::create(path).map_err(io)?);
    f.write_all(&bytes).map_err(io)?;
    f.flush().map_err(io)?;
    Ok(bytes.len() as u64)
}

/// A decoded PNG: 8-bit RGB (RGBA and grey are converted) and its tEXt chunks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Decoded {
    pub image: Image,
    pub text: Vec<(String, String)>,
}

/// Reads a PNG file.
pub fn read(path: &Path) -> Result<Decoded, RenderError> {
    let bad = |reason: String| RenderError::Decode {
        path: path.to_path_buf(),
        reason,
    };
    let f = File::open(path).map_err(|source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut dec = png::Decoder::new(BufReader::new(f));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(|e| bad(e.to_string()))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| bad("image too large".into()))?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| bad(e.to_string()))?;
    buf.truncate(info.buffer_size());
    let channels = info.color_type.samples();
    let rgb = match channels {
        3 => buf,
        4 => buf
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        1 => buf.iter().flat_map(|&g| [g, g, g]).collect(),
        2 => buf
            .chunks_exact(2)
            .flat_map(|p| [p[0], p[0], p[0]])
            .collect(),
        n => return Err(bad(format!("{n} channels"))),
    };
    let text = reader
        .info()
        .uncompressed_latin1_text
        .iter()
        .map(|t| (t.keyword.clone(), t.text.clone()))
        .collect();
    Ok(Decoded {
        image: Image {
            width: info.width,
            height: info.height,
            rgb,
        },
        text,
    })
}
