//! PLY (points and meshes) and OBJ: real meshes, round trips, malformed files.

mod common;

use cloud_io::ply::{self, PlyEncoding};
use cloud_io::{CloudIoError, PointCloud, TriangleMesh, obj};
use common::{TempDir, data_file, sample_cloud};

fn ply_mesh(text: &str) -> Result<TriangleMesh, CloudIoError> {
    ply::read_mesh_from(text.as_bytes(), "m.ply")
}

fn ply_error(bytes: &[u8]) -> String {
    match ply::read_mesh_from(bytes, "m.ply") {
        Ok(m) => panic!("expected an error, read {} vertices", m.vertices.len()),
        Err(e) => e.to_string(),
    }
}

fn assert_ply_error(bytes: &[u8], expected: &str) {
    let msg = ply_error(bytes);
    assert!(msg.contains(expected), "message {msg:?} lacks {expected:?}");
}

fn assert_indices_valid(mesh: &TriangleMesh) {
    let n = mesh.vertices.len() as u32;
    assert!(mesh.triangles.iter().flatten().all(|&i| i < n));
    mesh.validate().unwrap();
}

// ------------------------------------------------------------------------ real meshes

#[test]
fn stanford_bunny_meshes() {
    // (file, vertices, faces), as in the file headers.
    for (file, v, f) in [
        ("bun_zipper.ply", 35_947, 69_451),
        ("bun_zipper_res2.ply", 8_171, 16_301),
    ] {
        let Some(path) = data_file(&format!("meshes/{file}")) else {
            continue;
        };
        let mesh = cloud_io::read_mesh(&path).unwrap();
        assert_eq!(mesh.vertices.len(), v, "{file}");
        assert_eq!(
            mesh.triangles.len(),
            f,
            "{file}: all triangles, no fan needed"
        );
        assert!(mesh.colors.is_none());
        assert_indices_valid(&mesh);
        // ~15 cm bunny, +Y up as published: 15.6 × 15.4 × 12.1 cm.
        let (lo, hi) = mesh.bounding_box().unwrap();
        let size: Vec<f32> = (0..3).map(|k| hi[k] - lo[k]).collect();
        assert!((0.15..0.16).contains(&size[0]), "{file}: {size:?}");
        assert!((0.15..0.16).contains(&size[1]), "{file}: {size:?}");
        assert!((0.11..0.13).contains(&size[2]), "{file}: {size:?}");
        // The same file as points (confidence and intensity skipped).
        let cloud = cloud_io::read_cloud(&path).unwrap();
        assert_eq!((cloud.width, cloud.height), (v as u32, 1));
        assert!(!cloud.has_color);
        assert_eq!(cloud.finite_count(), v);
        if file == "bun_zipper.ply" {
            assert_eq!(
                cloud.points[0].position(),
                [-0.0378297, 0.12794, 0.00447467]
            );
        }
    }
}

#[test]
fn bunny_round_trips_through_our_ply_writer() {
    let Some(path) = data_file("meshes/bun_zipper_res2.ply") else {
        return;
    };
    let mesh = ply::read_mesh(&path).unwrap();
    let dir = TempDir::new("bunny_round_trip");
    for enc in PlyEncoding::ALL {
        let out = dir.join("bunny.ply");
        ply::write_mesh(&out, &mesh, enc).unwrap();
        assert_eq!(ply::read_mesh(&out).unwrap(), mesh, "{enc:?}");
    }
}

#[test]
fn ycb_obj_meshes_are_plausible_objects_in_metres() {
    // (file, (min, max) size of the footprint in x/y, height range), metres, +Z up.
    let cases = [
        ("ycb_003_cracker_box.obj", (0.07, 0.17), (0.20, 0.22)),
        ("ycb_004_sugar_box.obj", (0.045, 0.10), (0.17, 0.18)),
        ("ycb_005_tomato_soup_can.obj", (0.066, 0.069), (0.10, 0.105)),
        ("ycb_006_mustard_bottle.obj", (0.06, 0.10), (0.18, 0.20)),
    ];
    for (file, (fmin, fmax), (hmin, hmax)) in cases {
        let Some(path) = data_file(&format!("meshes/{file}")) else {
            continue;
        };
        let mesh = cloud_io::read_mesh(&path).unwrap();
        assert!(
            mesh.vertices.len() > 8000,
            "{file}: {} vertices",
            mesh.vertices.len()
        );
        assert_eq!(mesh.triangles.len(), 16_384, "{file}");
        assert_indices_valid(&mesh);
        let (lo, hi) = mesh.bounding_box().unwrap();
        for k in 0..2 {
            let d = hi[k] - lo[k];
            assert!((fmin..fmax).contains(&d), "{file}: axis {k} spans {d}");
        }
        let h = hi[2] - lo[2];
        assert!((hmin..hmax).contains(&h), "{file}: height {h}");
        // Base near z = 0.
        assert!(lo[2].abs() < 0.005, "{file}: base at {}", lo[2]);
    }
    // The soup can is round: ~6.8 cm in both horizontal directions, ~10.2 cm tall.
    if let Some(path) = data_file("meshes/ycb_005_tomato_soup_can.obj") {
        let (lo, hi) = obj::read_mesh(&path).unwrap().bounding_box().unwrap();
        assert!(((hi[0] - lo[0]) - (hi[1] - lo[1])).abs() < 0.002);
    }
}

// ------------------------------------------------------------------------ PLY round trips

#[test]
fn ply_points_round_trip_in_every_encoding() {
    let dir = TempDir::new("ply_points");
    for (color, labels) in [(false, false), (true, false), (true, true), (false, true)] {
        let cloud = sample_cloud(13, 1, color, labels, 7);
        for enc in PlyEncoding::ALL {
            let path = dir.join("p.ply");
            ply::write_points(&path, &cloud, enc).unwrap();
            let back = ply::read_points(&path).unwrap();
            let what = format!("color={color} labels={labels} {enc:?}");
            assert_eq!(back.has_color, color, "{what}");
            assert_eq!(back.labels, cloud.labels, "{what}");
            for (a, b) in cloud.points.iter().zip(&back.points) {
                assert!(a.bits_eq(b), "{what}: {a:?} vs {b:?}");
            }
        }
    }
}

#[test]
fn ply_flattens_organized_clouds_keeping_nan() {
    let cloud = sample_cloud(6, 4, true, false, 8);
    let mut out = Vec::new();
    ply::write_points_to(&mut out, &cloud, PlyEncoding::BinaryLittleEndian).unwrap();
    let back = ply::read_points_from(&out[..], "p.ply").unwrap();
    assert_eq!((back.width, back.height), (24, 1));
    assert_eq!(back.finite_count(), cloud.finite_count());
    assert!(
        cloud
            .points
            .iter()
            .zip(&back.points)
            .all(|(a, b)| a.bits_eq(b))
    );
}

#[test]
fn ply_mesh_with_colours_round_trips() {
    let mesh = TriangleMesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.1],
            [0.3, 0.7, -2.5],
        ],
        triangles: vec![[0, 1, 2], [2, 1, 3]],
        colors: Some(vec![0xFF0000, 0x00FF00, 0x0000FF, 0xABCDEF]),
    };
    for enc in PlyEncoding::ALL {
        let mut out = Vec::new();
        ply::write_mesh_to(&mut out, &mesh, enc).unwrap();
        assert_eq!(
            ply::read_mesh_from(&out[..], "m.ply").unwrap(),
            mesh,
            "{enc:?}"
        );
    }
    let mut bad = mesh.clone();
    bad.triangles.push([0, 1, 4]);
    let err = ply::write_mesh_to(Vec::new(), &bad, PlyEncoding::Ascii).unwrap_err();
    assert!(
        err.to_string()
            .contains("triangle 2: vertex index 4 out of range"),
        "{err}"
    );
}

// ------------------------------------------------------------------------ PLY quirks

#[test]
fn ply_any_property_order_types_extra_elements_and_polygons() {
    let text = "ply\nformat ascii 1.0\ncomment c\nobj_info o\nelement camera 1\n\
                property list uchar float k\nproperty int id\n\
                element vertex 5\nproperty short y\nproperty double z\nproperty uint8 red\n\
                property uint8 green\nproperty uint8 blue\nproperty float32 x\n\
                property list ushort int weights\n\
                element face 2\nproperty uchar flags\nproperty list int uint vertex_index\n\
                element edge 1\nproperty int a\nproperty int b\nend_header\n\
                3 0.5 1 2 7\n\
                0 0.5 255 0 0 1.5 2 9 9\n1 0.5 0 255 0 2.5 0\n2 0.5 0 0 255 3.5 1 4\n\
                3 0.5 1 2 3 4.5 0\n4 0.5 9 9 9 5.5 0\n\
                0 5 0 1 2 3 4\n1 3 4 3 2\n0 1\n";
    let mesh = ply_mesh(text).unwrap();
    assert_eq!(mesh.vertices[0], [1.5, 0.0, 0.5]);
    assert_eq!(mesh.vertices[4], [5.5, 4.0, 0.5]);
    // Pentagon fan + triangle.
    assert_eq!(
        mesh.triangles,
        vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [4, 3, 2]]
    );
    assert_eq!(
        mesh.colors.as_ref().unwrap()[..3],
        [0xFF0000, 0x00FF00, 0x0000FF]
    );
    // Binary: the same file in both endiannesses through our own writer is covered by the
    // round trips; here a hand-made big-endian file with a double x and skipped props.
    let mut be = b"ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\n\
                   property float y\nproperty float z\nproperty short extra\nelement face 1\n\
                   property list uchar uint vertex_indices\nend_header\n"
        .to_vec();
    for (x, y, z) in [(1.0f64, 2.0f32, 3.0f32), (-4.0, 5.0, 6.0)] {
        be.extend_from_slice(&x.to_be_bytes());
        be.extend_from_slice(&y.to_be_bytes());
        be.extend_from_slice(&z.to_be_bytes());
        be.extend_from_slice(&(-7i16).to_be_bytes());
    }
    be.push(3);
    for i in [0u32, 1, 1] {
        be.extend_from_slice(&i.to_be_bytes());
    }
    let mesh = ply::read_mesh_from(&be[..], "be.ply").unwrap();
    assert_eq!(mesh.vertices, vec![[1.0, 2.0, 3.0], [-4.0, 5.0, 6.0]]);
    assert_eq!(mesh.triangles, vec![[0, 1, 1]]);
}

#[test]
fn ply_alpha_and_label_properties() {
    let text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
                property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
                property uchar alpha\nproperty int label\nend_header\nnan 2 3 1 2 3 128 42\n";
    let cloud: PointCloud = ply::read_points_from(text.as_bytes(), "a.ply").unwrap();
    assert_eq!(cloud.points[0].rgb, 0x8001_0203);
    assert!(cloud.points[0].x.is_nan());
    assert_eq!(cloud.labels, Some(vec![42]));
    // Mesh colours drop the alpha byte.
    assert_eq!(ply_mesh(text).unwrap().colors, Some(vec![0x01_0203]));
}

const TRI_HEAD: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n\
                        property float y\nproperty float z\nelement face 2\n\
                        property list uchar int vertex_indices\nend_header\n";
const TRI_VERTS: &str = "0 0 0\n1 0 0\n0 1 0\n";

#[test]
fn ply_face_index_out_of_range_names_the_face() {
    let text = format!("{TRI_HEAD}{TRI_VERTS}3 0 1 2\n3 0 1 3\n");
    assert_eq!(
        ply_error(text.as_bytes()),
        "m.ply: line 14: face 1: vertex index 3 out of range (3 vertices)"
    );
    let text = format!("{TRI_HEAD}{TRI_VERTS}3 0 1 2\n3 0 -1 2\n");
    assert_ply_error(text.as_bytes(), "face 1: vertex index -1 out of range");
    let text = format!("{TRI_HEAD}{TRI_VERTS}2 0 1\n3 0 1 2\n");
    assert_ply_error(
        text.as_bytes(),
        "line 13: face 0: 2 vertex indices (a face needs at least 3)",
    );
    // Binary: byte offset of the bad index.
    let mesh = TriangleMesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 2]]).unwrap();
    let mut out = Vec::new();
    ply::write_mesh_to(&mut out, &mesh, PlyEncoding::BinaryLittleEndian).unwrap();
    let n = out.len();
    out[n - 4..].copy_from_slice(&7i32.to_le_bytes());
    assert_ply_error(
        &out,
        &format!(
            "binary_little_endian data at byte {}: face 0: vertex index 7",
            n - 4
        ),
    );
}

#[test]
fn ply_malformed_headers_and_data() {
    assert_eq!(ply_error(b""), "m.ply: header line 1: empty file");
    assert_ply_error(
        b"PLY\n",
        "header line 1: not a PLY file: first line is \"PLY\"",
    );
    assert_ply_error(
        b"ply\nformat ascii 1.0\n",
        "header line 3: file ends before end_header",
    );
    assert_ply_error(
        b"ply\nelement vertex 1\nend_header\n",
        "end_header before any format line",
    );
    assert_ply_error(
        b"ply\nformat ascii 2.0 x\n",
        "header line 2: format \"ascii 2.0 x\" is not",
    );
    let t = TRI_HEAD.replace("property float y", "property half y");
    assert_ply_error(
        t.as_bytes(),
        "header line 5: unknown property type \"half\"",
    );
    let t = TRI_HEAD.replace("element vertex 3", "element vertex -3");
    assert_ply_error(
        t.as_bytes(),
        "element vertex: count \"-3\" is not a non-negative integer",
    );
    let t = TRI_HEAD.replace("property float x\n", "");
    assert_ply_error(
        format!("{t}0 0\n").as_bytes(),
        "header line 3: element vertex has no x property",
    );
    let t = TRI_HEAD.replace("uchar int vertex", "float int vertex");
    assert_ply_error(
        t.as_bytes(),
        "list vertex_indices: the length type float is not an integer",
    );
    let t = TRI_HEAD.replace("uchar int vertex", "uchar float vertex");
    assert_ply_error(
        t.as_bytes(),
        "face property vertex_indices holds float; expected integer",
    );
    let t = format!("{}0 0 0\n1 zero 0\n", TRI_HEAD);
    assert_ply_error(
        t.as_bytes(),
        "line 11: element vertex row 1: \"zero\" is not a valid float",
    );
    let t = format!("{TRI_HEAD}{TRI_VERTS}3 0 1 2\n3 0 1\n");
    assert_ply_error(t.as_bytes(), "data ends inside element face row 1 (of 2)");
    // Counts far beyond the data fail where the data ends, without allocating for them.
    let t = TRI_HEAD.replace("element face 2", "element face 4000000000");
    assert_ply_error(
        format!("{t}{TRI_VERTS}3 0 1 2\n").as_bytes(),
        "data ends inside element face row 1 (of 4000000000)",
    );
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n\
                  property float x\nproperty float y\nproperty float z\nend_header\n"
        .to_vec();
    b.extend_from_slice(&[0; 13]);
    assert_ply_error(
        &b,
        "binary_little_endian data at byte 136: data ends inside element vertex row 1",
    );
    let t = TRI_HEAD
        .replace("property float y", "property uchar red\nproperty float y")
        .replace(
            "property float z",
            "property float z\nproperty float green\nproperty uchar blue",
        );
    assert_ply_error(
        t.as_bytes(),
        "vertex property green is float; expected an integer type",
    );
    let t = TRI_HEAD.replace(
        "property float y",
        "property float y\nproperty uchar red\nproperty uchar green\nproperty uchar blue",
    );
    assert_ply_error(
        format!("{t}0 0 1 2 300 0\n").as_bytes(),
        "element vertex row 0: \"300\" is not a valid uchar",
    );
}

// ------------------------------------------------------------------------ OBJ

#[test]
fn obj_quads_groups_colours_and_merging() {
    let dir = TempDir::new("obj_small");
    let path = dir.join("two.obj");
    std::fs::write(
        &path,
        "mtllib missing.mtl\no first\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 1\n\
         f 1 2 3 4\nl 1 3\no second\nv 0 0 1 0.5 0.5 0.5\nv 1 0 1 0 0 0\nv 0 1 1 0 0 0\nf 5 6 7\n",
    )
    .unwrap();
    let mesh = obj::read_mesh(&path).unwrap();
    assert_eq!(mesh.vertices.len(), 7);
    assert_eq!(
        mesh.triangles.len(),
        3,
        "quad → 2 triangles, line dropped, + 1"
    );
    assert_indices_valid(&mesh);
    let colors = mesh.colors.unwrap();
    assert_eq!(colors[..4], [0xFF0000, 0x00FF00, 0x0000FF, 0xFFFFFF]);
    assert_eq!(colors[4], 0x808080);
}

#[test]
fn obj_malformed_files_report_file_and_line() {
    let dir = TempDir::new("obj_bad");
    let path = dir.join("bad.obj");
    std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv x 1 0\nf 1 2 3\n").unwrap();
    let err = obj::read_mesh(&path).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("{}: line 3: OBJ: position parse error", path.display())
    );
    std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let err = obj::read_mesh(&path).unwrap_err().to_string();
    assert!(err.contains("face vertex index out of bounds"), "{err}");
    assert!(err.contains(": line 4: "), "{err}");
    std::fs::write(&path, "v 0 0 0\nf 1 a 2\n").unwrap();
    let err = obj::read_mesh(&path).unwrap_err().to_string();
    assert!(err.contains("line 2: OBJ: face parse error"), "{err}");
    let err = obj::read_mesh(&dir.join("none.obj"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("none.obj: cannot open: "), "{err}");
}
