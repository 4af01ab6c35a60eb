//! PCD writer: `x y z [rgba] [label]`, VERSION 0.7, any of the three encodings.

use std::io::Write;

use crate::cloud::PointCloud;
use crate::error::CloudIoError;
use crate::pcd::Encoding;
use crate::text::write_f32;

/// Flush ascii text to the writer in pieces of about this size.
const ASCII_CHUNK: usize = 1 << 16;

pub(crate) fn write<W: Write>(
    mut out: W,
    cloud: &PointCloud,
    encoding: Encoding,
    name: &str,
) -> Result<(), CloudIoError> {
    cloud.validate().map_err(|e| e.with_source_name(name))?;
    let io = |e| CloudIoError::io(name, "write", e);
    let color = cloud.has_color;
    let labels = cloud.labels.as_deref();

    let mut head = Vec::with_capacity(256);
    head.extend_from_slice(b"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n");
    // rgba U 4: the colour as the integer it is. Every PCL version maps `rgba U 4` onto both
    // PointXYZRGB and PointXYZRGBA, whereas `rgb U 4` needs PCL >= 1.8 and `rgb F 4` turns
    // opaque colours into NaN floats that text tools may rewrite.
    let (names, sizes, types, counts) = match (color, labels.is_some()) {
        (false, false) => ("x y z", "4 4 4", "F F F", "1 1 1"),
        (true, false) => ("x y z rgba", "4 4 4 4", "F F F U", "1 1 1 1"),
        (false, true) => ("x y z label", "4 4 4 4", "F F F U", "1 1 1 1"),
        (true, true) => ("x y z rgba label", "4 4 4 4 4", "F F F U U", "1 1 1 1 1"),
    };
    let _ = write!(
        head,
        "FIELDS {names}\nSIZE {sizes}\nTYPE {types}\nCOUNT {counts}\nWIDTH {}\nHEIGHT {}\nVIEWPOINT",
        cloud.width, cloud.height
    );
    let vp = &cloud.viewpoint;
    for v in vp.translation.iter().chain(&vp.quaternion) {
        head.push(b' ');
        write_f32(&mut head, *v);
    }
    let _ = writeln!(
        head,
        "\nPOINTS {}\nDATA {}",
        cloud.points.len(),
        encoding.keyword()
    );
    out.write_all(&head).map_err(io)?;

    match encoding {
        Encoding::Ascii => {
            let mut buf = Vec::with_capacity(ASCII_CHUNK + 128);
            for (i, p) in cloud.points.iter().enumerate() {
                write_f32(&mut buf, p.x);
                buf.push(b' ');
                write_f32(&mut buf, p.y);
                buf.push(b' ');
                write_f32(&mut buf, p.z);
                if color {
                    let _ = write!(buf, " {}", p.rgb);
                }
                if let Some(l) = labels {
                    let _ = write!(buf, " {}", l[i]);
                }
                buf.push(b'\n');
                if buf.len() >= ASCII_CHUNK {
                    out.write_all(&buf).map_err(io)?;
                    buf.clear();
                }
            }
            out.write_all(&buf).map_err(io)?;
        }
        Encoding::Binary => {
            let stride = 12 + 4 * usize::from(color) + 4 * usize::from(labels.is_some());
            let mut buf = Vec::with_capacity(cloud.points.len() * stride);
            for (i, p) in cloud.points.iter().enumerate() {
                buf.extend_from_slice(&p.x.to_le_bytes());
                buf.extend_from_slice(&p.y.to_le_bytes());
                buf.extend_from_slice(&p.z.to_le_bytes());
                if color {
                    buf.extend_from_slice(&p.rgb.to_le_bytes());
                }
                if let Some(l) = labels {
                    buf.extend_from_slice(&l[i].to_le_bytes());
                }
            }
            out.write_all(&buf).map_err(io)?;
        }
        Encoding::BinaryCompressed => {
            let n = cloud.points.len();
            let columns = 3 + usize::from(color) + usize::from(labels.is_some());
            let mut raw = Vec::with_capacity(n * 4 * columns);
            for p in &cloud.points {
                raw.extend_from_slice(&p.x.to_le_bytes());
            }
            for p in &cloud.points {
                raw.extend_from_slice(&p.y.to_le_bytes());
            }
            for p in &cloud.points {
                raw.extend_from_slice(&p.z.to_le_bytes());
            }
            if color {
                for p in &cloud.points {
                    raw.extend_from_slice(&p.rgb.to_le_bytes());
                }
            }
            if let Some(l) = labels {
                for v in l {
                    raw.extend_from_slice(&v.to_le_bytes());
                }
            }
            let packed = compress(&raw);
            let (Ok(raw_len), Ok(packed_len)) =
                (u32::try_from(raw.len()), u32::try_from(packed.len()))
            else {
                return Err(CloudIoError::invalid(
                    name,
                    format!(
                        "{} bytes of point data do not fit binary_compressed's 32-bit sizes; \
                         use binary",
                        raw.len()
                    ),
                ));
            };
            out.write_all(&packed_len.to_le_bytes()).map_err(io)?;
            out.write_all(&raw_len.to_le_bytes()).map_err(io)?;
            out.write_all(&packed).map_err(io)?;
        }
    }
    out.flush().map_err(io)
}

/// LZF-compresses `data`. The `lzf` crate gives up when its output would not be smaller
/// than the input (noise, tiny clouds); PCL instead gives the compressor 1.5× room, so such
/// data still ends up in the file. We fall back to the same result a literal-only LZF
/// stream gives: runs of at most 32 bytes, each behind a length byte (`len - 1`, < 32),
/// which every LZF decoder (PCL's included) reads. Cost: 1 byte per 32 over the raw size.
pub(crate) fn compress(data: &[u8]) -> Vec<u8> {
    if data.is_empty() {
        return Vec::new();
    }
    match lzf::compress(data) {
        Ok(packed) => packed,
        Err(_) => literal_lzf(data),
    }
}

fn literal_lzf(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(data.len() + data.len() / 32 + 1);
    for run in data.chunks(32) {
        out.push((run.len() - 1) as u8);
        out.extend_from_slice(run);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

        /// Our fallback and the lzf crate's compressor both give streams the decoder
        /// reads back exactly; a small alphabet makes back references likely.
        #[test]
        fn compress_round_trips(
            data in prop::collection::vec(prop::sample::select(vec![0u8, 1, 7, 255]), 0..3000),
            noise in prop::collection::vec(any::<u8>(), 0..300),
        ) {
            for input in [&data[..], &noise[..], &[data.clone(), noise.clone(), data.clone()].concat()[..]] {
                let packed = compress(input);
                if input.is_empty() {
                    prop_assert!(packed.is_empty());
                } else {
                    prop_assert!(packed.len() <= input.len() + input.len() / 32 + 1);
                    prop_assert_eq!(lzf::decompress(&packed, input.len()).unwrap(), input);
                }
            }
        }
    }

    #[test]
    fn incompressible_and_tiny_data_still_round_trip() {
        // xorshift noise: nothing for LZF to find.
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let noise: Vec<u8> = (0..1000)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                s as u8
            })
            .collect();
        for data in [&noise[..], &[7u8][..], &[1, 2][..], &[0u8; 4096][..]] {
            let packed = compress(data);
            assert_eq!(lzf::decompress(&packed, data.len()).unwrap(), data);
        }
        assert!(compress(&[0u8; 4096]).len() < 200);
        assert!(compress(&[]).is_empty());
    }
}
