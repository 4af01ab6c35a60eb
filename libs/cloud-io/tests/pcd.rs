//! PCD: the project's real data files, round trips in every encoding, malformed files.

mod common;

use cloud_io::pcd::{self, Encoding};
use cloud_io::{CloudIoError, PointCloud};
use common::{TempDir, assert_same, data_file, sample_cloud};
use shared_types::PointXYZRGB;

fn read_bytes(bytes: &[u8]) -> Result<PointCloud, CloudIoError> {
    pcd::from_bytes(bytes, "x.pcd")
}

fn encode(cloud: &PointCloud, enc: Encoding) -> Vec<u8> {
    let mut out = Vec::new();
    pcd::write_to(&mut out, cloud, enc).unwrap();
    out
}

/// The error message of reading `bytes`, which must fail.
fn error_of(bytes: &[u8]) -> String {
    match read_bytes(bytes) {
        Ok(c) => panic!("expected an error, read {} points", c.len()),
        Err(e) => e.to_string(),
    }
}

fn assert_error(bytes: &[u8], expected: &str) {
    let msg = error_of(bytes);
    assert!(msg.contains(expected), "message {msg:?} lacks {expected:?}");
}

// ------------------------------------------------------------------------ real data

/// Organized 640×480 Kinect-style captures: point and finite counts from the data README.
#[test]
fn real_organized_captures_have_the_documented_counts() {
    let cases = [
        ("table_scene_mug_stereo_textured.pcd", 209_280),
        ("office1.pcd", 254_456),
        ("frame_20121214T142255.814212.pcd", 271_575),
        ("frame_20121214T142256.068683.pcd", 271_395),
        ("frame_20121214T142256.332395.pcd", 271_328),
    ];
    for (file, finite) in cases {
        let Some(path) = data_file(file) else {
            continue;
        };
        let cloud = pcd::read(&path).unwrap();
        assert_eq!((cloud.width, cloud.height), (640, 480), "{file}");
        assert!(cloud.is_organized());
        assert_eq!(cloud.len(), 307_200, "{file}");
        assert_eq!(cloud.finite_count(), finite, "{file}");
        assert!(cloud.has_color && cloud.labels.is_none(), "{file}");
        // Camera frame, z forward: every valid depth is in front of the sensor, < 6 m.
        assert!(
            cloud
                .points
                .iter()
                .filter(|p| p.is_finite())
                .all(|p| p.z > 0.3 && p.z < 6.0),
            "{file}"
        );
        // `VIEWPOINT 0 0 0 0 1 0 0` in these files.
        assert_eq!(cloud.viewpoint.quaternion, [0.0, 1.0, 0.0, 0.0], "{file}");
    }
}

#[test]
fn real_table_scene_depth_range_and_colour() {
    let Some(path) = data_file("table_scene_mug_stereo_textured.pcd") else {
        return;
    };
    let cloud = pcd::read(&path).unwrap();
    let zs: Vec<f32> = cloud
        .points
        .iter()
        .filter(|p| p.is_finite())
        .map(|p| p.z)
        .collect();
    let (lo, hi) = zs
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), &z| (l.min(z), h.max(z)));
    // README: table ~0.7-1.1 m, wall to 2.6 m.
    assert!((0.65..0.75).contains(&lo), "nearest {lo}");
    assert!((2.5..2.7).contains(&hi), "farthest {hi}");
    // rgba U 4 with alpha 255 everywhere.
    assert!(cloud.points.iter().all(|p| p.rgb >> 24 == 0xFF));
    // The centre pixel is the table/mug region: valid.
    assert!(cloud.at(320, 240).unwrap().is_finite());
}

/// office1.pcd stores colour as `rgb F 4`: the same bits, typed float.
#[test]
fn real_office_rgb_typed_float_keeps_the_bits() {
    let Some(path) = data_file("office1.pcd") else {
        return;
    };
    let cloud = pcd::read(&path).unwrap();
    let colours: std::collections::HashSet<u32> =
        cloud.points.iter().map(|p| p.rgb).take(50_000).collect();
    // Real colours: many distinct values, alpha byte 0, not float-looking bit patterns.
    assert!(colours.len() > 1000, "{} distinct colours", colours.len());
    assert!(cloud.points.iter().all(|p| p.rgb >> 24 == 0));
}

#[test]
fn real_mosd_scenes_have_labels_matching_validity() {
    for file in [
        "learn0", "learn5", "learn17", "learn25", "learn33", "learn40",
    ] {
        let Some(path) = data_file(&format!("mosd/{file}.pcd")) else {
            continue;
        };
        let cloud = pcd::read(&path).unwrap();
        assert_eq!((cloud.width, cloud.height), (640, 480), "{file}");
        let labels = cloud.labels.as_ref().expect("mOSD has a label field");
        assert_eq!(labels.len(), 307_200);
        // README: 0 = invalid (NaN), 1-9 table, 20.. objects. Check point by point.
        for (p, &l) in cloud.points.iter().zip(labels) {
            assert_eq!(l == 0, !p.is_finite(), "{file}: label {l} on {p:?}");
        }
        assert!(
            labels.iter().any(|&l| (1..10).contains(&l)),
            "{file}: no table"
        );
        assert!(
            labels.iter().any(|&l| (20..30).contains(&l)),
            "{file}: no object"
        );
    }
    if let Some(path) = data_file("mosd/learn0.pcd") {
        let cloud = pcd::read(&path).unwrap();
        assert_eq!(cloud.finite_count(), 182_292);
        let table = cloud.labels.unwrap().iter().filter(|&&l| l == 1).count();
        assert_eq!(table, 153_323);
    }
}

#[test]
fn real_unorganized_files() {
    // (file, points, has colour)
    let cases = [
        ("bunny.pcd", 397, false),   // ascii, v.5 header
        ("rs1.pcd", 289_541, false), // binary_compressed
        ("chef.pcd", 5_092, false),  // normals skipped
        ("krylon.pcd", 4_467, true), // ascii, rgb typed I
        (
            "haf_table1_mult_obj_rcs_1428580506606673.pcd",
            102_876,
            false,
        ),
        (
            "haf_table3_mult_obj_rcs_1428581033679923.pcd",
            73_961,
            false,
        ),
    ];
    for (file, n, color) in cases {
        let Some(path) = data_file(file) else {
            continue;
        };
        let cloud = pcd::read(&path).unwrap();
        assert_eq!((cloud.width, cloud.height), (n, 1), "{file}");
        assert!(!cloud.is_organized());
        assert_eq!(cloud.finite_count(), n as usize, "{file}: all finite");
        assert_eq!(cloud.has_color, color, "{file}");
    }
    // krylon: a ~5.6 × 5.5 × 10.5 cm can centred at the origin.
    if let Some(path) = data_file("krylon.pcd") {
        let c = pcd::read(&path).unwrap();
        let extent = |f: fn(&PointXYZRGB) -> f32| {
            let (lo, hi) = c
                .points
                .iter()
                .map(f)
                .fold((f32::MAX, f32::MIN), |(l, h), v| (l.min(v), h.max(v)));
            hi - lo
        };
        assert!((0.05..0.06).contains(&extent(|p| p.x)));
        assert!((0.05..0.06).contains(&extent(|p| p.y)));
        assert!((0.10..0.11).contains(&extent(|p| p.z)));
    }
    // haf scenes are in a z-up table frame: table at z = 0, objects up to ~0.18 m.
    if let Some(path) = data_file("haf_table1_mult_obj_rcs_1428580506606673.pcd") {
        let c = pcd::read(&path).unwrap();
        assert!(c.points.iter().all(|p| (-0.01..0.2).contains(&p.z)));
    }
}

/// A real file survives our writer in every encoding, bit for bit; the compressed copy is
/// about as small as PCL's original.
#[test]
fn real_files_round_trip_in_every_encoding() {
    for file in ["table_scene_mug_stereo_textured.pcd", "mosd/learn0.pcd"] {
        let Some(path) = data_file(file) else {
            continue;
        };
        let original = pcd::read(&path).unwrap();
        for enc in Encoding::ALL {
            let bytes = encode(&original, enc);
            let back = read_bytes(&bytes).unwrap();
            assert_same(&original, &back, &format!("{file} as {enc:?}"));
            if enc == Encoding::BinaryCompressed {
                let pcl_size = std::fs::metadata(&path).unwrap().len() as usize;
                assert!(
                    bytes.len() < pcl_size * 11 / 10,
                    "{file}: {} bytes vs PCL's {pcl_size}",
                    bytes.len()
                );
            }
        }
    }
}

// ------------------------------------------------------------------------ round trips

#[test]
fn round_trip_every_encoding_layout_colour_and_labels() {
    let dir = TempDir::new("round_trip");
    for (w, h) in [(40, 30), (97, 1), (1, 1), (0, 1)] {
        for color in [false, true] {
            for labels in [false, true] {
                let cloud = sample_cloud(w, h, color, labels, u64::from(w * 31 + h));
                assert!(w * h < 7 || cloud.finite_count() < cloud.len(), "has NaN");
                for enc in Encoding::ALL {
                    let what = format!("{w}x{h} color={color} labels={labels} {enc:?}");
                    let path = dir.join("c.pcd");
                    pcd::write(&path, &cloud, enc).unwrap();
                    assert_same(&cloud, &pcd::read(&path).unwrap(), &what);
                    // Stream API gives the same bytes.
                    assert_eq!(std::fs::read(&path).unwrap(), encode(&cloud, enc), "{what}");
                }
            }
        }
    }
}

#[test]
fn written_header_is_pcl_style() {
    let cloud = sample_cloud(4, 3, true, true, 1);
    let bytes = encode(&cloud, Encoding::Binary);
    let text = String::from_utf8_lossy(&bytes[..250]);
    let expected = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n\
                    FIELDS x y z rgba label\nSIZE 4 4 4 4 4\nTYPE F F F U U\nCOUNT 1 1 1 1 1\n\
                    WIDTH 4\nHEIGHT 3\nVIEWPOINT 0.5 -1.25 2 0.5 0.5 -0.5 0.5\nPOINTS 12\n\
                    DATA binary\n";
    assert!(text.starts_with(expected), "{text}");
    assert_eq!(bytes.len(), expected.len() + 12 * 20);
    let ascii = encode(&cloud, Encoding::Ascii);
    assert!(String::from_utf8(ascii).unwrap().contains("\nnan nan nan "));
}

#[test]
fn incompressible_cloud_still_writes_binary_compressed() {
    // Random bits in every column: LZF finds nothing, the literal fallback is used.
    let mut rng = common::Rng::new(5);
    let points = (0..300)
        .map(|_| PointXYZRGB::new(rng.coord(), rng.coord(), rng.coord(), rng.next_u32()))
        .collect();
    let cloud = PointCloud::unorganized(points);
    let bytes = encode(&cloud, Encoding::BinaryCompressed);
    assert_same(&cloud, &read_bytes(&bytes).unwrap(), "noise");
}

#[test]
fn writer_rejects_inconsistent_clouds() {
    let mut cloud = sample_cloud(3, 2, true, false, 2);
    cloud.labels = Some(vec![1, 2]);
    let err = pcd::write_to(Vec::new(), &cloud, Encoding::Binary).unwrap_err();
    assert!(
        err.to_string()
            .contains("2 labels but the cloud has 6 points"),
        "{err}"
    );
    cloud.labels = None;
    cloud.width = 4;
    let dir = TempDir::new("writer_rejects");
    let err = pcd::write(&dir.join("bad.pcd"), &cloud, Encoding::Ascii).unwrap_err();
    assert!(
        err.to_string()
            .contains("bad.pcd: 6 points but width × height = 4 × 2 = 8"),
        "{err}"
    );
}

#[test]
fn padding_fields_are_skipped_in_every_encoding() {
    // PCL writes `_` for padding: a row byte in binary, no column in binary_compressed.
    let header = |data: &str| {
        format!(
            "FIELDS x _ y z\nSIZE 4 1 4 4\nTYPE F U F F\nCOUNT 1 4 1 1\nWIDTH 2\nHEIGHT 1\n\
             POINTS 2\nDATA {data}\n"
        )
    };
    let mut binary = header("binary").into_bytes();
    for p in [[1f32, 2.0, 3.0], [4.0, 5.0, 6.0]] {
        binary.extend_from_slice(&p[0].to_le_bytes());
        binary.extend_from_slice(&[9; 4]);
        binary.extend_from_slice(&p[1].to_le_bytes());
        binary.extend_from_slice(&p[2].to_le_bytes());
    }
    let ascii = format!("{}1 0 0 0 0 2 3\n4 0 0 0 0 5 6\n", header("ascii"));
    for bytes in [binary, ascii.into_bytes()] {
        let c = read_bytes(&bytes).unwrap();
        assert_eq!(c.points[1].position(), [4.0, 5.0, 6.0]);
    }
}

#[test]
fn binary_trailing_bytes_are_ignored() {
    let cloud = sample_cloud(5, 2, true, false, 3);
    let mut bytes = encode(&cloud, Encoding::Binary);
    bytes.extend_from_slice(&[0; 4096]); // PCL pads binary files to a page
    assert_same(&cloud, &read_bytes(&bytes).unwrap(), "padded");
}

// ------------------------------------------------------------------------ malformed

const ASCII_HEAD: &str = "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 2\n\
     HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n";

#[test]
fn empty_file_and_header_only() {
    assert_eq!(error_of(b""), "x.pcd: header line 1: empty file");
    let head_only = ASCII_HEAD.replace("DATA ascii\n", "");
    assert_error(
        head_only.as_bytes(),
        "header line 10: file ends before the DATA line",
    );
    // A header that stops right after DATA has no points: an error, not an empty cloud.
    assert_error(
        ASCII_HEAD.as_bytes(),
        "line 11: ascii data ends after 0 of 2 points",
    );
    let binary = ASCII_HEAD.replace("ascii", "binary");
    assert_error(binary.as_bytes(), "binary data at byte ");
    assert_error(
        binary.as_bytes(),
        "need 32 bytes but only 0 bytes follow the header",
    );
}

#[test]
fn mismatched_per_field_lines() {
    let t = ASCII_HEAD.replace("TYPE F F F U", "TYPE F F F");
    assert_eq!(
        error_of(t.as_bytes()),
        "x.pcd: header line 4: TYPE has 3 entries but FIELDS has 4"
    );
    let s = ASCII_HEAD.replace("SIZE 4 4 4 4", "SIZE 4 4 4 4 4");
    assert_error(
        s.as_bytes(),
        "header line 3: SIZE has 5 entries but FIELDS has 4",
    );
    let c = ASCII_HEAD.replace("COUNT 1 1 1 1", "COUNT 1 1");
    assert_error(
        c.as_bytes(),
        "header line 5: COUNT has 2 entries but FIELDS has 4",
    );
}

#[test]
fn size_and_type_disagree_or_are_unknown() {
    let t = ASCII_HEAD.replace("SIZE 4 4 4 4", "SIZE 4 2 4 4");
    assert_error(
        t.as_bytes(),
        "field y: TYPE F with SIZE 2 (floats are 4 or 8 bytes)",
    );
    let t = ASCII_HEAD.replace("SIZE 4 4 4 4", "SIZE 4 4 4 3");
    assert_error(
        t.as_bytes(),
        "header line 3: SIZE \"3\" of field rgb is not 1, 2, 4 or 8",
    );
    let t = ASCII_HEAD.replace("TYPE F F F U", "TYPE F F F Q");
    assert_error(t.as_bytes(), "TYPE \"Q\" of field rgb is not I, U or F");
    let t = ASCII_HEAD.replace("TYPE F F F U", "TYPE F F U U");
    assert_error(
        t.as_bytes(),
        "header line 4: field z is U 4 with COUNT 1; expected F 4 or F 8",
    );
    let t = ASCII_HEAD.replace("SIZE 4 4 4 4", "SIZE 4 4 4 2");
    assert_error(
        t.as_bytes(),
        "field rgb is U 2 with COUNT 1; expected U 4, I 4 or F 4",
    );
}

#[test]
fn bad_counts_and_dimensions() {
    let p = ASCII_HEAD.replace("POINTS 2", "POINTS 3");
    assert_eq!(
        error_of(p.as_bytes()),
        "x.pcd: header line 9: POINTS 3 but WIDTH × HEIGHT = 2 × 1 = 2"
    );
    let w = ASCII_HEAD.replace("WIDTH 2", "WIDTH -2");
    assert_error(
        w.as_bytes(),
        "header line 6: WIDTH \"-2\" is not a non-negative integer",
    );
    let w = ASCII_HEAD.replace("WIDTH 2", "WIDTH 2 3");
    assert_error(w.as_bytes(), "WIDTH needs one value, found 2");
    let w = ASCII_HEAD
        .replace("WIDTH 2\n", "")
        .replace("POINTS 2\n", "");
    assert_error(w.as_bytes(), "no POINTS and no WIDTH before DATA");
    let v = ASCII_HEAD.replace("VIEWPOINT 0 0 0 1 0 0 0", "VIEWPOINT 0 0 0 1");
    assert_error(v.as_bytes(), "header line 8: VIEWPOINT needs 7 values");
    let d = ASCII_HEAD.replace("WIDTH 2", "WIDTH 2\nWIDTH 2");
    assert_error(
        d.as_bytes(),
        "header line 7: WIDTH given twice (first on line 6)",
    );
    let k = ASCII_HEAD.replace("COUNT 1 1 1 1", "COUNT 1 1 1 x");
    assert_error(
        k.as_bytes(),
        "COUNT \"x\" of field rgb is not a non-negative integer",
    );
    // Absurd COUNTs: overflow is an error, a huge but representable one fails on the data.
    let t = "FIELDS x y z d\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 18446744073709551615\n\
             WIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3 4\n";
    assert_error(t.as_bytes(), "header line 4: point size overflows");
    let t = t.replace("18446744073709551615", "9223372036854775807");
    assert_error(
        t.as_bytes(),
        "line 8: expected 9223372036854775810 values (x y z d) per point, found 4",
    );
    let b = t.replace("ascii", "binary");
    assert_error(
        b.as_bytes(),
        "need 9223372036854775819 bytes but only 8 bytes follow",
    );
    // HEIGHT without WIDTH: derived when it divides POINTS.
    let h = ASCII_HEAD.replace("WIDTH 2\n", "");
    assert_eq!(
        read_bytes(format!("{h}1 2 3 4\n5 6 7 8\n").as_bytes())
            .unwrap()
            .width,
        2
    );
}

#[test]
fn unknown_data_encoding_and_keywords() {
    let d = ASCII_HEAD.replace("DATA ascii", "DATA binary_lzma");
    assert_eq!(
        error_of(d.as_bytes()),
        "x.pcd: header line 10: unknown DATA encoding \"binary_lzma\" (expected ascii, binary \
         or binary_compressed)"
    );
    let d = ASCII_HEAD.replace("DATA ascii", "DATA");
    assert_error(d.as_bytes(), "DATA needs one value");
    let k = ASCII_HEAD.replace("VERSION 0.7", "COLOUR red");
    assert_error(k.as_bytes(), "header line 1: unknown keyword \"COLOUR\"");
    assert_error(b"\x89PNG\r\n\x1a\n\0\0\xff", "header line 1: not text");
}

#[test]
fn missing_required_fields() {
    let t = "FIELDS y z rgb\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
    assert_eq!(
        error_of(t.as_bytes()),
        "x.pcd: header line 1: no x field (FIELDS y z rgb)"
    );
    let t = "FIELDS x y z rgb rgba\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3 4 5\n";
    assert_error(t.as_bytes(), "fields rgb and rgba both given");
    let t = "WIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
    assert_error(t.as_bytes(), "header line 3: no FIELDS line before DATA");
}

#[test]
fn garbage_numbers_in_ascii() {
    let bad = format!("{ASCII_HEAD}1 2 3 4\n5 six 7 8\n");
    assert_eq!(
        error_of(bad.as_bytes()),
        "x.pcd: line 12: value \"six\" of field y is not a valid F 4"
    );
    let bad = format!("{ASCII_HEAD}1 2 3 -4\n5 6 7 8\n");
    assert_error(
        bad.as_bytes(),
        "line 11: value \"-4\" of field rgb is not a valid U 4",
    );
    let bad = format!("{ASCII_HEAD}1 2 3\n5 6 7 8\n");
    assert_error(
        bad.as_bytes(),
        "line 11: expected 4 values (x y z rgb) per point, found 3",
    );
    let bad = format!("{ASCII_HEAD}1 2 3 4 5\n5 6 7 8\n");
    assert_error(
        bad.as_bytes(),
        "line 11: expected 4 values (x y z rgb) per point, found 5",
    );
    let bad = format!("{ASCII_HEAD}1 2 3 4\n");
    assert_error(
        bad.as_bytes(),
        "line 12: ascii data ends after 1 of 2 points",
    );
    // A skipped field is still checked against its type.
    let t = "FIELDS x y z intensity\nSIZE 4 4 4 1\nTYPE F F F U\nWIDTH 1\nPOINTS 1\nDATA ascii\n\
             1 2 3 300\n";
    assert_error(
        t.as_bytes(),
        "line 7: value \"300\" of field intensity is not a valid U 1",
    );
}

#[test]
fn truncated_binary_data() {
    let cloud = sample_cloud(10, 1, true, true, 4);
    let bytes = encode(&cloud, Encoding::Binary);
    let cut = &bytes[..bytes.len() - 1];
    let msg = error_of(cut);
    assert!(msg.starts_with("x.pcd: binary data at byte "), "{msg}");
    assert!(
        msg.contains("10 points × 20 bytes need 200 bytes but only 199 bytes follow"),
        "{msg}"
    );
}

#[test]
fn compressed_sizes_that_lie() {
    let cloud = sample_cloud(40, 30, true, false, 5);
    let bytes = encode(&cloud, Encoding::BinaryCompressed);
    let at = bytes
        .windows(23)
        .position(|w| w == b"DATA binary_compressed\n")
        .unwrap()
        + 23;
    let compressed = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let left = bytes.len() - at - 8;

    // Compressed size larger than the file.
    let mut b = bytes.clone();
    b[at..at + 4].copy_from_slice(&(compressed + 400).to_le_bytes());
    assert_error(
        &b,
        &format!(
            "binary_compressed data at byte {at}: compressed size {} exceeds the {left} bytes \
             left in the file",
            compressed + 400
        ),
    );
    // Uncompressed size disagreeing with POINTS × point size.
    let mut b = bytes.clone();
    b[at + 4..at + 8].copy_from_slice(&123u32.to_le_bytes());
    assert_error(
        &b,
        "uncompressed size 123 does not match POINTS × point size = 1200 × 16 = 19200",
    );
    // Truncated compressed stream.
    assert_error(&bytes[..bytes.len() - 10], "exceeds the");
    // Too short for the two sizes.
    assert_error(
        &bytes[..at + 5],
        "needs 8 bytes of compressed/uncompressed sizes, only 5 left",
    );
    // Corrupt LZF: a back reference before the start of the output.
    let mut b = bytes.clone();
    b[at + 8] = 0xE0;
    b[at + 9] = 0xFF;
    b[at + 10] = 0xFF;
    assert_error(&b, "LZF data is corrupt");
    // Compressed size smaller than the stream: it decodes short.
    let mut b = bytes.clone();
    b[at..at + 4].copy_from_slice(&(compressed / 2).to_le_bytes());
    let msg = error_of(&b);
    assert!(msg.contains("LZF data"), "{msg}");
}

#[test]
fn huge_points_fail_fast_without_allocating() {
    let started = std::time::Instant::now();
    for enc in ["ascii", "binary", "binary_compressed"] {
        let header = format!(
            "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000\nHEIGHT 1\nPOINTS 4000000000\n\
             DATA {enc}\n"
        );
        let mut bytes = header.into_bytes();
        bytes.extend_from_slice(&b"1 2 3\n".repeat(5));
        let msg = error_of(&bytes);
        match enc {
            "ascii" => assert!(
                msg.contains("line 13: ascii data ends after 5 of 4000000000 points"),
                "{msg}"
            ),
            "binary" => assert!(msg.contains("need 48000000000 bytes but only"), "{msg}"),
            _ => assert!(msg.contains("uncompressed size"), "{msg}"),
        }
    }
    // A compressed size claiming 3 GB from 20 bytes of LZF.
    let mut b =
        b"FIELDS x y z\nWIDTH 250000000\nPOINTS 250000000\nDATA binary_compressed\n".to_vec();
    b.extend_from_slice(&20u32.to_le_bytes());
    b.extend_from_slice(&3_000_000_000u32.to_le_bytes());
    b.extend_from_slice(&[0; 20]);
    assert_error(
        &b,
        "uncompressed size 3000000000 cannot come from 20 compressed bytes",
    );
    // 2^32 × 2^32 overflows u64 in WIDTH × HEIGHT.
    let t = "FIELDS x y z\nWIDTH 4294967295\nHEIGHT 4294967295\nDATA binary\n";
    assert_error(t.as_bytes(), "binary data at byte");
    assert!(
        started.elapsed().as_millis() < 500,
        "took {:?}",
        started.elapsed()
    );
}

#[test]
fn errors_from_paths_name_the_file() {
    let dir = TempDir::new("errors_name_path");
    let path = dir.join("learn0.pcd");
    std::fs::write(&path, ASCII_HEAD.replace("TYPE F F F U", "TYPE F F F")).unwrap();
    let err = pcd::read(&path).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: header line 4: TYPE has 3 entries but FIELDS has 4",
            path.display()
        )
    );
    let missing = dir.join("missing.pcd");
    let err = pcd::read(&missing).unwrap_err();
    assert!(
        err.to_string()
            .starts_with(&format!("{}: cannot read: ", missing.display()))
    );
    assert!(matches!(err, CloudIoError::Io { .. }));
}
