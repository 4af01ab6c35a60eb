//! The example scenes of `config/scenes/` load, put their objects on the table and in view of
//! the camera; random placement is reproducible; and every kind of bad scene is refused with
//! a message that says which file, which key or object, and why.
//!
//! Scenes with meshes from the shared data folder (`../shared/data` next to the repository,
//! or `$AUTODIDACT_DATA_DIR`) are skipped with a message when it is absent.

use std::path::{Path, PathBuf};

use nalgebra::Point3;
use sim::primitives;
use sim::scene::{Scene, SceneError, load_scene, parse_scene};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scene_path(name: &str) -> PathBuf {
    repo().join("config/scenes").join(name)
}

/// The shared data folder, `None` (after saying so) when it or `needed` inside it is absent.
fn data_dir(needed: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("AUTODIDACT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("../shared/data"));
    if dir.join(needed).is_file() {
        Some(dir)
    } else {
        eprintln!("skipping: {} not found", dir.join(needed).display());
        None
    }
}

/// Loads an example scene that uses shared-data meshes. The files point at
/// `../../../shared/data`; with `AUTODIDACT_DATA_DIR` set, that prefix is replaced by it.
fn load_with_data(name: &str, needed: &str) -> Option<Scene> {
    let dir = data_dir(needed)?;
    let path = scene_path(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.replace("../../../shared/data", &dir.display().to_string());
    Some(parse_scene(&text, &path).unwrap_or_else(|e| panic!("{e}")))
}

fn all_examples() -> Vec<Scene> {
    let mut scenes = vec![load_scene(&scene_path("table_primitives.toml")).unwrap()];
    scenes.extend(load_with_data(
        "table_can.toml",
        "meshes/ycb_005_tomato_soup_can.obj",
    ));
    scenes.extend(load_with_data(
        "table_bunny.toml",
        "meshes/bun_zipper_res2.ply",
    ));
    scenes
}

/// Pixel `(u, v)` and depth of a base-frame point seen by the scene's camera.
fn project(scene: &Scene, p: [f32; 3]) -> (f64, f64, f64) {
    let c = &scene.camera;
    let q = c.camera_pose().inverse() * Point3::from(p);
    let (x, y, z) = (f64::from(q.x), f64::from(q.y), f64::from(q.z));
    (c.fx * x / z + c.cx, c.fy * y / z + c.cy, z)
}

#[test]
fn every_example_scene_loads() {
    let dir = repo().join("config/scenes");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 3, "{names:?}");
    let data = data_dir("meshes");
    for name in names {
        let path = dir.join(&name);
        let text = std::fs::read_to_string(&path).unwrap();
        if text.contains("shared/data") && data.is_none() {
            eprintln!("skipping: {name} needs the shared data folder");
            continue;
        }
        let text = match &data {
            Some(d) => text.replace("../../../shared/data", &d.display().to_string()),
            None => text,
        };
        let scene = parse_scene(&text, &path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!scene.objects.is_empty(), "{name}");
        for (i, o) in scene.objects.iter().enumerate() {
            assert_eq!(usize::from(o.label), i + 1);
            assert!(o.mass_kg > 0.0 && o.volume_m3 > 0.0, "{name}: {}", o.name);
        }
    }
}

#[test]
fn the_example_scenes_hold_what_they_say() {
    let prims = load_scene(&scene_path("table_primitives.toml")).unwrap();
    let names: Vec<_> = prims.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["box", "can", "bottle", "mug", "paper_cup", "block"]);
    // Primitives are closed solids; the mug carries its handle.
    for o in &prims.objects {
        assert!(primitives::is_closed(&o.mesh), "{} is not closed", o.name);
    }
    let mug = prims.object("mug").unwrap();
    assert!(mug.mesh.bounding_box().unwrap().1[0] > 0.05);
    assert_eq!(prims.object("can").unwrap().mass_kg, 0.35);
    // The bottle: 1000 kg/m³ × its volume.
    let bottle = prims.object("bottle").unwrap();
    assert!((bottle.mass_kg - bottle.volume_m3 * 1000.0).abs() < 1e-6);
    assert_eq!(prims.table.color, 0x00B4_A082);

    if let Some(can) = load_with_data("table_can.toml", "meshes/ycb_005_tomato_soup_can.obj") {
        let o = &can.objects[0];
        assert_eq!(o.name, "tomato_soup_can");
        assert_eq!(o.color, 0x00C8_1E1E);
        let (lo, hi) = o.mesh.bounding_box().unwrap();
        // A 6.8 cm wide, 10.2 cm tall can, centred on its footprint.
        assert!((hi[2] - 0.102).abs() < 0.002, "{hi:?}");
        assert!((hi[0] - lo[0] - 0.068).abs() < 0.002, "{lo:?} {hi:?}");
        assert!((lo[0] + hi[0]).abs() < 1e-6 && (lo[1] + hi[1]).abs() < 1e-6);
        // Open seams, but the volume is close to π r² h of the can (≈ 3.7e-4 m³).
        assert!(
            o.volume_m3 > 3.0e-4 && o.volume_m3 < 4.0e-4,
            "{}",
            o.volume_m3
        );
    }
    if let Some(bunny) = load_with_data("table_bunny.toml", "meshes/bun_zipper_res2.ply") {
        let (lo, hi) = bunny.objects[0].mesh.bounding_box().unwrap();
        // Upright: the bunny is ~15 cm tall (the file's y extent), not 12 cm (its z extent).
        assert!((hi[2] - lo[2] - 0.153).abs() < 0.003, "{lo:?} {hi:?}");
        assert_eq!(lo[2], 0.0);
    }
}

#[test]
fn objects_rest_on_the_table() {
    for scene in all_examples() {
        let top = scene.table.top_z_m;
        for o in &scene.objects {
            let (lo, _) = o.mesh_in_base().bounding_box().unwrap();
            assert!(
                (lo[2] - top).abs() <= 0.001,
                "{}: {} lowest point at z = {}, table top {top}",
                scene.source.display(),
                o.name,
                lo[2]
            );
            let t = o.pose.translation.vector;
            assert!(scene.table.contains_xy(t.x, t.y), "{}", o.name);
        }
        // The table mesh's top is the table top.
        let (_, hi) = scene.table.mesh().bounding_box().unwrap();
        assert_eq!(hi[2], top);
    }
}

#[test]
fn objects_project_inside_the_default_camera_image() {
    for scene in all_examples() {
        let c = &scene.camera;
        assert_eq!((c.width, c.height), (640, 480));
        for o in &scene.objects {
            // Every vertex, not only the centre: the whole object is in the picture.
            for v in &o.mesh_in_base().vertices {
                let (u, row, depth) = project(&scene, *v);
                assert!(
                    (0.0..f64::from(c.width)).contains(&u)
                        && (0.0..f64::from(c.height)).contains(&row),
                    "{}: {} vertex {v:?} at pixel ({u:.0}, {row:.0})",
                    scene.source.display(),
                    o.name
                );
                assert!(
                    depth > c.min_range_m && depth < 1.5,
                    "{}: depth {depth}",
                    o.name
                );
            }
        }
    }
    // The can is about a metre away, near the middle of the image.
    if let Some(scene) = load_with_data("table_can.toml", "meshes/ycb_005_tomato_soup_can.obj") {
        let o = &scene.objects[0];
        let com = o.pose * Point3::from(o.center_of_mass_m);
        let (u, v, depth) = project(&scene, [com.x, com.y, com.z]);
        assert!(
            (u - 320.0).abs() < 60.0 && (v - 240.0).abs() < 80.0,
            "({u}, {v})"
        );
        assert!((0.8..1.1).contains(&depth), "{depth}");
    }
}

/// Three cans placed at random in a strip of the table.
fn random_scene(seed: u64) -> String {
    let mut text = format!("seed = {seed}\n");
    for i in 0..3 {
        text.push_str(&format!(
            "[[objects]]\nname = \"can{i}\"\n\
             primitive = {{ kind = \"cylinder\", radius_m = 0.03, height_m = 0.1 }}\n\
             [objects.random_placement]\nx_range_m = [0.6, 1.0]\ny_range_m = [-0.2, 0.2]\nyaw = true\n"
        ));
    }
    text
}

#[test]
fn random_placement_is_deterministic_for_a_seed() {
    let poses = |seed| {
        let scene = parse_scene(&random_scene(seed), Path::new("random.toml")).unwrap();
        scene.objects.iter().map(|o| o.pose).collect::<Vec<_>>()
    };
    let a = poses(7);
    assert_eq!(a, poses(7));
    assert_ne!(a, poses(8));
    for p in &a {
        let t = p.translation.vector;
        assert!(
            (0.6..=1.0).contains(&t.x) && (-0.2..=0.2).contains(&t.y),
            "{t}"
        );
        assert_eq!(t.z, 0.5);
    }
    // Any two cans are at least two radii apart.
    for i in 0..a.len() {
        for j in i + 1..a.len() {
            let d = (a[i].translation.vector - a[j].translation.vector).norm();
            assert!(d >= 0.06 - 1e-4, "cans {i} and {j} {d} m apart");
        }
    }
}

/// The error message of a bad scene (given as text; `file` names it).
fn error_of(text: &str, file: &Path) -> String {
    match parse_scene(text, file) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "{p:?} not in: {err}");
    }
}

const CAN: &str = "primitive = { kind = \"cylinder\", radius_m = 0.03, height_m = 0.1 }";

fn one_object(body: &str) -> String {
    format!("[[objects]]\nname = \"thing\"\n{body}\n")
}

#[test]
fn bad_scenes_are_refused_with_file_key_and_reason() {
    let file = Path::new("scenes/bad.toml");
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            one_object("primitive = { kind = \"sphere\", radius_m = 0.03 }\nposition_m = [0.8, 0]"),
            vec![
                "objects[0].primitive.kind",
                "unknown variant `sphere`",
                "cylinder",
                "paper_cup",
                "line 3",
            ],
        ),
        (
            one_object(&format!("{CAN}\nmesh = \"can.obj\"\nposition_m = [0.8, 0]")),
            vec!["objects[0].primitive", "either mesh or primitive, not both"],
        ),
        (
            one_object("position_m = [0.8, 0]"),
            vec!["objects[0].mesh", "needs a mesh file"],
        ),
        (
            one_object(
                "primitive = { kind = \"cylinder\", radius_m = -0.03, height_m = 0.1 }\nposition_m = [0.8, 0]",
            ),
            vec!["objects[0].primitive.radius_m = -0.03", "must be positive"],
        ),
        (
            one_object(
                "primitive = { kind = \"cylinder\", radius_m = 0.03 }\nposition_m = [0.8, 0]",
            ),
            vec![
                "objects[0].primitive.height_m",
                "required by kind \"cylinder\"",
            ],
        ),
        (
            one_object(
                "primitive = { kind = \"cylinder\", radius_m = 0.03, height_m = 0.1, wall_m = 0.01 }\nposition_m = [0.8, 0]",
            ),
            vec![
                "objects[0].primitive.wall_m",
                "not a parameter of kind \"cylinder\"",
            ],
        ),
        (
            // Caught by the primitive itself: the wall is thicker than the cup.
            one_object(
                "primitive = { kind = \"cup\", outer_radius_m = 0.03, height_m = 0.1, wall_m = 0.04 }\nposition_m = [0.8, 0]",
            ),
            vec![
                "objects[0].primitive.wall_m = 0.04",
                "less than outer_radius_m",
            ],
        ),
        (
            format!(
                "[table]\nsize_m = [0.0, 1.0]\n{}",
                one_object(&format!("{CAN}\nposition_m = [0.8, 0]"))
            ),
            vec!["table.size_m = [0.0, 1.0]", "positive"],
        ),
        (
            one_object(&format!("{CAN}\nposition_m = [0.8, 0.0, 0.45]")),
            vec![
                "objects[0].position_m = [0.8, 0.0, 0.45]",
                "0.0500 m below the table top",
            ],
        ),
        (
            one_object(&format!("{CAN}\nposition_m = [2.0, 0.0]")),
            vec!["objects[0].position_m = [2.0, 0.0]", "not over the table"],
        ),
        (
            format!(
                "{}[[objects]]\nname = \"other\"\n{CAN}\nposition_m = [0.82, 0.0]\n",
                one_object(&format!("{CAN}\nposition_m = [0.8, 0.0]"))
            ),
            vec![
                "objects[1].position_m",
                "\"other\" overlaps that of objects[0] \"thing\"",
            ],
        ),
        (
            one_object(&format!(
                "{CAN}\n[objects.random_placement]\nx_range_m = [0.2, 1.0]\ny_range_m = [0, 0.1]"
            )),
            vec![
                "objects[0].random_placement.x_range_m = [0.2, 1.0]",
                "outside the table",
            ],
        ),
        (
            // Room for one 6 cm can in a 1 cm square, not for two.
            format!(
                "{}[[objects]]\nname = \"other\"\n{CAN}\n[objects.random_placement]\n\
                 x_range_m = [0.8, 0.81]\ny_range_m = [0, 0.01]\n",
                one_object(&format!("{CAN}\nposition_m = [0.8, 0.0]"))
            ),
            vec![
                "objects[1].random_placement",
                "no spot for \"other\"",
                "1000 draws",
            ],
        ),
        (
            one_object(&format!("{CAN}\nposition_m = [nan, 0.0]")),
            vec!["objects[0].position_m = [NaN, 0.0]", "finite"],
        ),
        (
            format!(
                "[camera]\nfx = nan\n{}",
                one_object(&format!("{CAN}\nposition_m = [0.8, 0]"))
            ),
            vec!["camera.fx = NaN"],
        ),
        (
            format!(
                "[table]\ntop_z_m = nan\n{}",
                one_object(&format!("{CAN}\nposition_m = [0.8, 0]"))
            ),
            vec!["table.top_z_m = NaN"],
        ),
        (
            one_object(&format!("{CAN}\nposition_m = [0.8, 0]\nmass_kg = inf")),
            vec!["objects[0].mass_kg = inf"],
        ),
        (
            one_object(&format!("{CAN}\nposition_m = [0.8, 0]\nyaw = 0.3")),
            vec!["line 5", "objects[0]", "unknown field `yaw`"],
        ),
        (
            format!(
                "{}{}",
                one_object(&format!("{CAN}\nposition_m = [0.7, 0]")),
                one_object(&format!("{CAN}\nposition_m = [1.0, 0]"))
            ),
            vec!["objects[1].name", "already the name of objects[0]"],
        ),
        (
            (0..1001)
                .map(|i| format!("[[objects]]\nname = \"o{i}\"\n{CAN}\nposition_m = [0.8, 0]\n"))
                .collect(),
            vec!["objects = (1001 objects)", "at most 1000"],
        ),
    ];
    for (text, parts) in &cases {
        let err = error_of(text, file);
        // Shown with --nocapture, to read the messages as a user would.
        eprintln!("{err}");
        assert!(err.starts_with("scenes/bad.toml: "), "{err}");
        assert_mentions(&err, parts);
    }
}

/// A scratch folder for scenes with mesh files of their own.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("autodidact-scene-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn missing_mesh_file_names_the_object_and_the_path() {
    let dir = Scratch::new("missing");
    let file = dir.0.join("scene.toml");
    let text = format!(
        "{}[[objects]]\nname = \"ghost\"\nmesh = \"meshes/ghost.obj\"\nposition_m = [0.9, 0.1]\n",
        one_object(&format!("{CAN}\nposition_m = [0.7, 0]"))
    );
    let err = parse_scene(&text, &file).unwrap_err();
    assert!(matches!(err, SceneError::Mesh { index: 1, .. }), "{err:?}");
    let err = err.to_string();
    assert_mentions(
        &err,
        &[
            &file.display().to_string(),
            "objects[1].mesh",
            "\"ghost\"",
            "meshes/ghost.obj",
            "cannot open",
        ],
    );
    // And through load_scene: a missing scene file.
    let err = load_scene(&dir.0.join("nope.toml"))
        .unwrap_err()
        .to_string();
    assert_mentions(&err, &["nope.toml", "cannot read"]);
}

#[test]
fn inside_out_and_oversize_meshes_are_refused() {
    let dir = Scratch::new("meshes");
    // A tetrahedron wound clockwise (inward normals).
    std::fs::write(
        dir.0.join("inverted.obj"),
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 4 2\nf 2 4 3\nf 1 3 4\n",
    )
    .unwrap();
    let scene = |mesh: &str| {
        format!("[[objects]]\nname = \"m\"\nmesh = \"{mesh}\"\nposition_m = [0.8, 0]\n")
    };
    let err = error_of(&scene("inverted.obj"), &dir.0.join("s.toml"));
    assert_mentions(
        &err,
        &["objects[0].mesh = \"inverted.obj\"", "face inwards"],
    );

    // Just over the triangle limit: one triangle repeated (the check is on the count).
    let mut big = String::from("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\n");
    big.push_str(&"f 1 2 3\n".repeat(primitives::MAX_TRIANGLES + 1));
    std::fs::write(dir.0.join("big.obj"), big).unwrap();
    let err = error_of(&scene("big.obj"), &dir.0.join("s.toml"));
    assert_mentions(
        &err,
        &[
            "objects[0].mesh = \"big.obj\"",
            "2000001 triangles",
            "limit of 2000000",
        ],
    );
}

#[test]
fn plane_tables_and_defaults() {
    let text = format!(
        "[table]\nkind = \"plane\"\ntop_z_m = 0.7\n{}",
        one_object(&format!("{CAN}\nposition_m = [0.8, 0.0, 0.75]"))
    );
    let scene = parse_scene(&text, Path::new("plane.toml")).unwrap();
    assert_eq!(scene.table.mesh().triangles.len(), 2);
    assert_eq!(scene.table.thickness_m, 0.0);
    let o = &scene.objects[0];
    // Explicit z: the object is held 5 cm above the table.
    assert_eq!(o.pose.translation.vector.z, 0.75);
    // Default mass: 400 kg/m³ × volume; default colour from the palette.
    assert!((o.mass_kg - 400.0 * o.volume_m3).abs() < 1e-6);
    assert_ne!(o.color, 0);
    assert_eq!(scene.seed, 0);
    assert!(!scene.table.contains_xy(0.3, 0.0));

    let err = error_of(
        &format!(
            "[table]\nkind = \"plane\"\nthickness_m = 0.02\n{}",
            one_object(&format!("{CAN}\nposition_m = [0.8, 0]"))
        ),
        Path::new("plane.toml"),
    );
    assert_mentions(
        &err,
        &["table.thickness_m = 0.02", "only for kind = \"box\""],
    );
}
