//! Property tests standing in for `cargo fuzz` (stable toolchain only): small valid files
//! of every encoding, randomly mutated, must read as `Ok` or `Err` but never panic, and
//! whatever reads `Ok` must be internally consistent. Plus lossless round trips of
//! arbitrary point bits.

mod common;

use cloud_io::pcd::{self, Encoding};
use cloud_io::ply::{self, PlyEncoding};
use cloud_io::{PointCloud, TriangleMesh};
use proptest::prelude::*;
use proptest::sample::{Index, select};
use shared_types::PointXYZRGB;

#[derive(Debug, Clone)]
enum Mutation {
    SetByte(Index, u8),
    FlipBits(Index, u8),
    /// Same, but inside the data (after the header), where most bytes are.
    FlipDataBits(Index, u8),
    /// Overwrite the 4 bytes at `offset` into the data with an interesting u32: the
    /// binary_compressed sizes live at 0 and 4.
    SetDataU32(usize, u32),
    Truncate(Index),
    Insert(Index, Vec<u8>),
    Delete(Index, usize),
    /// Keep a header line's keyword, replace its values with plausible but wrong ones.
    EditHeaderLine(Index, Vec<&'static str>),
    DropHeaderLine(Index),
    DuplicateHeaderLine(Index),
}

const TOKENS: &[&str] = &[
    "x",
    "y",
    "z",
    "rgb",
    "rgba",
    "label",
    "_",
    "normal_x",
    "vertex",
    "face",
    "vertex_indices",
    "red",
    "0",
    "1",
    "2",
    "3",
    "4",
    "5",
    "8",
    "12",
    "-1",
    "308",
    "F",
    "U",
    "I",
    "uchar",
    "int",
    "float",
    "double",
    "list",
    "4000000000",
    "18446744073709551615",
    "ascii",
    "binary",
    "binary_compressed",
    "binary_little_endian",
    "binary_big_endian",
    "nan",
    "1e40",
    "0.5",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::SetByte(i, b)),
        1 => (any::<Index>(), 1u8..=255).prop_map(|(i, b)| Mutation::FlipBits(i, b)),
        2 => (any::<Index>(), 1u8..=255).prop_map(|(i, b)| Mutation::FlipDataBits(i, b)),
        1 => (
            select(vec![0usize, 4, 8, 12]),
            select(vec![0u32, 1, 7, 8, 0xFF, 0x7FFF_FFFF, u32::MAX, 240, 400, 4_000_000_000])
        )
            .prop_map(|(o, v)| Mutation::SetDataU32(o, v)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
        1 => (any::<Index>(), prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(i, b)| Mutation::Insert(i, b)),
        1 => (any::<Index>(), 1usize..32).prop_map(|(i, n)| Mutation::Delete(i, n)),
        3 => (any::<Index>(), prop::collection::vec(select(TOKENS), 0..7))
            .prop_map(|(i, t)| Mutation::EditHeaderLine(i, t)),
        1 => any::<Index>().prop_map(Mutation::DropHeaderLine),
        1 => any::<Index>().prop_map(Mutation::DuplicateHeaderLine),
    ]
}

/// Length of the header: up to and including the DATA / end_header line.
fn header_len(bytes: &[u8]) -> usize {
    for marker in [&b"\nDATA "[..], b"end_header\n"] {
        if let Some(p) = bytes.windows(marker.len()).position(|w| w == marker) {
            let from = p + 1;
            return bytes[from..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(bytes.len(), |e| from + e + 1);
        }
    }
    bytes.len()
}

/// Applies `edit` to the header lines (the DATA / end_header line excluded, so the data
/// stays data) and reassembles the file.
fn edit_header(bytes: Vec<u8>, edit: impl FnOnce(&mut Vec<String>)) -> Vec<u8> {
    let head = header_len(&bytes);
    let text = String::from_utf8_lossy(&bytes[..head]).into_owned();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let Some(last) = lines.pop() else {
        return bytes;
    };
    edit(&mut lines);
    lines.push(last);
    let mut new = lines.join("\n").into_bytes();
    new.push(b'\n');
    new.extend_from_slice(&bytes[head..]);
    new
}

fn apply(mut bytes: Vec<u8>, mutations: &[Mutation]) -> Vec<u8> {
    for m in mutations {
        let len = bytes.len().max(1);
        match m {
            Mutation::SetByte(i, b) if !bytes.is_empty() => bytes[i.index(len)] = *b,
            Mutation::FlipBits(i, b) if !bytes.is_empty() => bytes[i.index(len)] ^= *b,
            Mutation::FlipDataBits(i, b) => {
                let head = header_len(&bytes);
                if head < bytes.len() {
                    let at = head + i.index(bytes.len() - head);
                    bytes[at] ^= *b;
                }
            }
            Mutation::SetDataU32(offset, v) => {
                let at = header_len(&bytes) + offset;
                if at + 4 <= bytes.len() {
                    bytes[at..at + 4].copy_from_slice(&v.to_le_bytes());
                }
            }
            Mutation::Truncate(i) => bytes.truncate(i.index(len)),
            Mutation::Insert(i, b) => {
                let at = i.index(bytes.len() + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            Mutation::Delete(i, n) if !bytes.is_empty() => {
                let at = i.index(bytes.len());
                let end = (at + n).min(bytes.len());
                bytes.drain(at..end);
            }
            Mutation::EditHeaderLine(i, tokens) => {
                bytes = edit_header(bytes, |lines| {
                    if !lines.is_empty() {
                        let k = i.index(lines.len());
                        let keyword = lines[k].split(' ').next().unwrap_or("").to_owned();
                        lines[k] = format!("{keyword} {}", tokens.join(" "));
                    }
                });
            }
            Mutation::DropHeaderLine(i) => {
                bytes = edit_header(bytes, |lines| {
                    if !lines.is_empty() {
                        lines.remove(i.index(lines.len()));
                    }
                });
            }
            Mutation::DuplicateHeaderLine(i) => {
                bytes = edit_header(bytes, |lines| {
                    if !lines.is_empty() {
                        let k = i.index(lines.len());
                        lines.insert(k, lines[k].clone());
                    }
                });
            }
            _ => {}
        }
    }
    bytes
}

fn pcd_seeds() -> Vec<Vec<u8>> {
    let mut seeds = Vec::new();
    for enc in Encoding::ALL {
        for (w, h, labels) in [(4, 3, true), (5, 1, false)] {
            let mut out = Vec::new();
            pcd::write_to(&mut out, &common::sample_cloud(w, h, true, labels, 9), enc).unwrap();
            seeds.push(out);
        }
    }
    // Extra fields of every kind, padding, doubles, an old-style header.
    seeds.push(
        b"FIELDS normal_x x y z _ rgb desc\nSIZE 4 8 8 8 1 4 2\nTYPE F F F F U F I\n\
          COUNT 1 1 1 1 2 1 3\nWIDTH 2\nPOINTS 2\nDATA ascii\n\
          0.5 1 2 3 0 0 4.2e6 -1 2 3\nnan nan 2 3 0 0 1 0 0 0\n"
            .to_vec(),
    );
    seeds.push(b"COLUMNS x y z\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n".to_vec());
    for s in &seeds {
        assert!(s.len() < 2048, "seed too large for a fast fuzz case");
        pcd::from_bytes(s, "seed").expect("seeds are valid");
    }
    seeds
}

fn ply_seeds() -> Vec<Vec<u8>> {
    let mesh = TriangleMesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.5],
        ],
        triangles: vec![[0, 1, 2], [1, 3, 2]],
        colors: Some(vec![0xFF0000, 0x00FF00, 0x0000FF, 0x123456]),
    };
    let mut seeds: Vec<Vec<u8>> = PlyEncoding::ALL
        .iter()
        .map(|&enc| {
            let mut out = Vec::new();
            ply::write_mesh_to(&mut out, &mesh, enc).unwrap();
            out
        })
        .collect();
    seeds.push(
        b"ply\nformat ascii 1.0\ncomment extra elements and a quad\nelement camera 1\n\
          property float view_px\nproperty list uchar float k\nelement vertex 4\n\
          property double z\nproperty float x\nproperty uchar red\nproperty uchar green\n\
          property uchar blue\nproperty short y\nelement face 1\n\
          property list int uint vertex_index\nend_header\n\
          1 2 0.5 0.25\n0 0 1 2 3 0\n0 1 1 2 3 0\n1 1 1 2 3 1\n0.5 0 1 2 3 1\n4 0 1 2 3\n"
            .to_vec(),
    );
    for s in &seeds {
        ply::read_mesh_from(&s[..], "seed").expect("seeds are valid");
    }
    seeds
}

fn check_cloud(cloud: &PointCloud) {
    cloud.validate().expect("a cloud read Ok is consistent");
    assert_eq!(
        cloud.points.len() as u64,
        u64::from(cloud.width) * u64::from(cloud.height)
    );
    if let Some(l) = &cloud.labels {
        assert_eq!(l.len(), cloud.points.len());
    }
}

fn fast_config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        // Mutants that fail a case are kept small by shrinking; no need to persist them.
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(fast_config(400))]

    #[test]
    fn mutated_pcd_never_panics(
        seed in any::<Index>(),
        mutations in prop::collection::vec(mutation(), 1..3),
    ) {
        let seeds = pcd_seeds();
        let bytes = apply(seeds[seed.index(seeds.len())].clone(), &mutations);
        match pcd::from_bytes(&bytes, "fuzz.pcd") {
            Ok(cloud) => check_cloud(&cloud),
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz.pcd: "), "{}", e),
        }
    }

    #[test]
    fn mutated_ply_never_panics(
        seed in any::<Index>(),
        mutations in prop::collection::vec(mutation(), 1..3),
    ) {
        let seeds = ply_seeds();
        let bytes = apply(seeds[seed.index(seeds.len())].clone(), &mutations);
        match ply::read_mesh_from(&bytes[..], "fuzz.ply") {
            Ok(mesh) => mesh.validate().expect("a mesh read Ok is consistent"),
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz.ply: "), "{}", e),
        }
        if let Ok(cloud) = ply::read_points_from(&bytes[..], "fuzz.ply") {
            check_cloud(&cloud);
        }
    }
}

fn point() -> impl Strategy<Value = PointXYZRGB> {
    // Any bits at all: NaN payloads, infinities, subnormals, alpha bytes.
    (any::<u32>(), any::<u32>(), any::<u32>(), any::<u32>()).prop_map(|(x, y, z, rgb)| {
        PointXYZRGB::new(f32::from_bits(x), f32::from_bits(y), f32::from_bits(z), rgb)
    })
}

proptest! {
    #![proptest_config(fast_config(150))]

    /// Binary encodings keep every bit; ascii keeps every bit except NaN payloads, which
    /// text cannot spell (all NaN read back as the canonical NaN).
    #[test]
    fn arbitrary_points_round_trip(
        points in prop::collection::vec(point(), 0..200),
        repeat in 1usize..4,
        labels in any::<bool>(),
    ) {
        // Repeating the points gives LZF something to compress; once, it mostly cannot.
        let points: Vec<_> = points.iter().cycle().take(points.len() * repeat).copied().collect();
        let n = points.len();
        let mut cloud = PointCloud::unorganized(points);
        if labels {
            cloud.labels = Some((0..n as u32).map(|i| i.wrapping_mul(2_654_435_761)).collect());
        }
        for enc in Encoding::ALL {
            let mut out = Vec::new();
            pcd::write_to(&mut out, &cloud, enc).unwrap();
            let back = pcd::from_bytes(&out, "rt.pcd").unwrap();
            let mut expected = cloud.clone();
            if enc == Encoding::Ascii {
                for p in &mut expected.points {
                    for c in [&mut p.x, &mut p.y, &mut p.z] {
                        if c.is_nan() {
                            *c = f32::NAN;
                        }
                    }
                }
            }
            prop_assert!(expected.bits_eq(&back), "{:?}", enc);
        }
        for enc in PlyEncoding::ALL {
            let mut out = Vec::new();
            ply::write_points_to(&mut out, &cloud, enc).unwrap();
            let back = ply::read_points_from(&out[..], "rt.ply").unwrap();
            for (a, b) in cloud.points.iter().zip(&back.points) {
                for (u, v) in a.position().iter().zip(b.position()) {
                    prop_assert!(u.to_bits() == v.to_bits() || (u.is_nan() && v.is_nan()));
                }
                prop_assert_eq!(a.rgb, b.rgb);
            }
            prop_assert_eq!(&back.labels, &cloud.labels);
        }
    }
}
