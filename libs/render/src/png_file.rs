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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Layout, Scene, View, render};
    use nalgebra::Point3;

    fn picture() -> Image {
        let mut scene = Scene::new();
        scene.add_points(
            (0..50).map(|i| {
                let t = i as f32 / 49.0;
                (Point3::new(t, t * t, 0.0), crate::colour::ramp(t))
            }),
            3,
        );
        render(&scene, &View::Top, &Layout::new(200, 120, "round trip")).0
    }

    #[test]
    fn a_png_decodes_back_to_the_same_pixels_and_text() {
        let image = picture();
        let path = std::env::temp_dir().join(format!("render_png_{}.png", std::process::id()));
        let bytes = write(
            &path,
            &image,
            &[("Title", "round trip"), ("Description", "x ° y")],
        )
        .unwrap();
        assert_eq!(bytes, std::fs::metadata(&path).unwrap().len());
        let back = read(&path).unwrap();
        assert_eq!((back.image.width, back.image.height), (200, 120));
        assert_eq!(back.image, image);
        assert_eq!(back.text[0], ("Title".into(), "round trip".into()));
        assert_eq!(back.text[1].1, "x ° y", "Latin-1 survives");
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn the_same_picture_gives_the_same_bytes() {
        let a = encode(&picture(), &[("Title", "t")]).unwrap();
        let b = encode(&picture(), &[("Title", "t")]).unwrap();
        assert_eq!(a, b);
        let c = encode(&picture(), &[("Title", "u")]).unwrap();
        assert_ne!(a, c);
    }

    #[test]
    fn unreadable_files_are_named() {
        let path = std::env::temp_dir().join(format!("render_bad_{}.png", std::process::id()));
        std::fs::write(&path, b"not a png").unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(
            e.contains(&path.display().to_string()) && e.contains("not a readable PNG"),
            "{e}"
        );
        std::fs::remove_file(&path).unwrap();
        assert!(read(&path).unwrap_err().to_string().contains("render_bad_"));
    }
}
