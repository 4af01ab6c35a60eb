//! Scene files (`config/scenes/*.toml`): a table, objects on it (mesh files or built-in
//! primitives), and the simulated camera.
//!
//! # Frames and conventions
//!
//! * The **base frame** is the robot's: metres, `+z` up. The default camera sits at
//!   `(0, 0, 1.1)` looking along `+x` and 45° down: on a table top at `z = 0.5` the bottom
//!   of the image is at `x ≈ 0.25` and the top at `x ≈ 1.45`, and an object at `x ≈ 0.7` is
//!   0.9 m from the camera, near the image centre.
//! * Every object mesh is kept in its **object frame** ([`crate::primitives`]): origin at the
//!   centre of the bottom, `+z` up. Its [`SceneObject::pose`] maps it into the base frame:
//!   a translation to the position and a yaw about `+z`. So `position_m = [x, y]` — the
//!   origin on the table top — makes the object rest on the table.
//! * Mesh files are read with [`cloud_io::read_mesh`] (`.obj`, `.ply`), in metres; paths are
//!   relative to the scene file's folder. A file whose up axis is not `+z` is turned with
//!   `mesh_rpy_rad` (the Stanford bunny, `+y` up: `[1.5708, 0, 0]`); then it is shifted onto
//!   its bottom centre by [`crate::primitives::normalize_to_object_frame`].
//! * Labels are 1-based, in file order (0 is left for "no object", e.g. the table in a
//!   label image).
//!
//! # Format
//!
//! Every table and key is documented on the struct that reads it: [`SceneFile`] (top level),
//! [`TableSpec`] (`[table]`), [`KinectConfig`] (`[camera]`), [`ObjectSpec`]
//! (`[[objects]]`), [`PrimitiveSpec`] (`primitive = { … }`) and [`RandomPlacement`]
//! (`[objects.random_placement]`). Unknown keys are errors.
//!
//! ```toml
//! seed = 7                           # random placement (and the renderer's noise)
//!
//! [table]                            # optional; these are the defaults except color
//! kind = "box"                       # "box" (slab) or "plane" (one upward rectangle)
//! top_z_m = 0.5                      # height of the table top, base frame
//! center_m = [0.9, 0.0]              # x, y of the table centre
//! size_m = [1.0, 1.2]                # x, y extent
//! thickness_m = 0.04                 # box only
//! color = [180, 160, 130]
//!
//! [camera]                           # optional: sim::kinect::KinectConfig, keys optional
//! noise = false
//!
//! [[objects]]
//! name = "soup_can"
//! mesh = "../../../shared/data/meshes/ycb_005_tomato_soup_can.obj"
//! position_m = [0.7, 0.0]            # [x, y] on the table top, or [x, y, z] (z >= top)
//! yaw_rad = 0.3
//! color = [200, 30, 30]
//! mass_kg = 0.35                     # default: volume × density_kg_m3 (default 400)
//!
//! [[objects]]
//! name = "mug"
//! primitive = { kind = "cup", outer_radius_m = 0.04, height_m = 0.09, wall_m = 0.004, handle = true }
//! [objects.random_placement]         # instead of position_m: seeded, avoids other objects
//! x_range_m = [0.6, 0.9]
//! y_range_m = [-0.3, 0.3]
//! yaw = true
//! ```
//!
//! # What is refused
//!
//! Loading stops with a [`SceneError`] naming the file, the dotted key (`objects[1].mesh`,
//! `objects[2].primitive.radius_m`), the value and the reason, for: TOML syntax, unknown
//! keys, wrong types, unknown primitive kinds (the known ones are listed); NaN or
//! out-of-range numbers anywhere; both or neither of `mesh` / `primitive` (and of
//! `position_m` / `random_placement`); a missing or unreadable mesh file (with the object's
//! name and the path); a mesh of more than [`primitives::MAX_TRIANGLES`] triangles, without
//! triangles, with non-finite vertices, or enclosing no positive volume (inward normals);
//! more than [`MAX_OBJECTS`] objects; an explicit `z` more than 1 mm below the table top; a
//! footprint centre not over the table; a random-placement region reaching outside the table;
//! two objects whose footprints (the object-frame bounding rectangles, turned by the yaw)
//! overlap — which two is said; and a random placement that finds no free spot.

mod placement;
mod spec;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use cloud_io::{CloudIoError, TriangleMesh};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;
use shared_types::config::{self, ConfigError, Validate, Validator};

pub use spec::{
    DEFAULT_DENSITY_KG_M3, DEFAULT_SEGMENTS, DEFAULT_TABLE_THICKNESS_M, MAX_EXTENT_M, MAX_OBJECTS,
    ObjectSpec, PrimitiveKind, PrimitiveSpec, REST_TOLERANCE_M, RandomPlacement, SceneFile,
    TableSpec,
};

use crate::kinect::KinectConfig;
use crate::primitives::{self, MeshProperties, PrimitiveError};
use placement::Footprint;
use spec::Raw;

/// A loaded scene: everything in metres, meshes in their object frames.
#[derive(Debug, Clone)]
pub struct Scene {
    pub table: Table,
    /// In file order; `objects[i].label == i + 1`.
    pub objects: Vec<SceneObject>,
    pub camera: KinectConfig,
    /// The file's `seed`.
    pub seed: u64,
    /// The scene file (as given to [`load_scene`] / [`parse_scene`]).
    pub source: PathBuf,
}

impl Scene {
    /// The object called `name`.
    pub fn object(&self, name: &str) -> Option<&SceneObject> {
        self.objects.iter().find(|o| o.name == name)
    }
}

/// What the table is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TableKind {
    /// A closed slab from `top_z_m − thickness_m` to `top_z_m`.
    Box,
    /// A single rectangle at `top_z_m` facing up (no thickness, not closed).
    Plane,
}

/// The table top, an axis-aligned rectangle in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub kind: TableKind,
    /// Height of the top surface (m).
    pub top_z_m: f32,
    /// `x, y` of the centre (m).
    pub center_m: [f32; 2],
    /// `x, y` extent (m).
    pub size_m: [f32; 2],
    /// Slab thickness (m); 0 for a plane.
    pub thickness_m: f32,
    /// Packed `0x00RRGGBB`.
    pub color: u32,
}

impl Table {
    /// The table's surface in the base frame: a closed box for [`TableKind::Box`], two
    /// upward triangles for [`TableKind::Plane`]. Empty if the sizes are not positive (they
    /// are for a loaded scene).
    pub fn mesh(&self) -> TriangleMesh {
        let [cx, cy] = self.center_m;
        let [hx, hy] = self.size_m.map(|s| s / 2.0);
        let z = self.top_z_m;
        match self.kind {
            TableKind::Box => {
                let Ok(mut mesh) =
                    primitives::box_mesh([self.size_m[0], self.size_m[1], self.thickness_m])
                else {
                    return TriangleMesh::default();
                };
                for v in &mut mesh.vertices {
                    *v = [v[0] + cx, v[1] + cy, v[2] + z - self.thickness_m];
                }
                mesh
            }
            TableKind::Plane => {
                if !(hx > 0.0 && hy > 0.0) {
                    return TriangleMesh::default();
                }
                TriangleMesh {
                    vertices: vec![
                        [cx - hx, cy - hy, z],
                        [cx + hx, cy - hy, z],
                        [cx + hx, cy + hy, z],
                        [cx - hx, cy + hy, z],
                    ],
                    triangles: vec![[0, 1, 2], [0, 2, 3]],
                    colors: None,
                }
            }
        }
    }

    /// Whether `(x, y)` is over the table top (edges included).
    pub fn contains_xy(&self, x: f32, y: f32) -> bool {
        let [cx, cy] = self.center_m;
        let [hx, hy] = self.size_m.map(|s| s / 2.0);
        (x - cx).abs() <= hx && (y - cy).abs() <= hy
    }
}

/// One object of the scene.
#[derive(Debug, Clone)]
pub struct SceneObject {
    pub name: String,
    /// 1-based, the object's position in the file.
    pub label: u16,
    /// Closed (for primitives) surface in the object frame: origin at the bottom centre.
    pub mesh: TriangleMesh,
    /// Object frame → base frame: the position, then a yaw about `+z`.
    pub pose: Isometry3<f32>,
    /// Packed `0x00RRGGBB`.
    pub color: u32,
    /// `mass_kg` from the file, or volume × density.
    pub mass_kg: f32,
    /// Centre of mass (uniform density) in the object frame (m).
    pub center_of_mass_m: [f32; 3],
    /// Enclosed volume (m³); see [`primitives::mesh_properties`] for open meshes.
    pub volume_m3: f32,
}

impl SceneObject {
    /// The mesh moved into the base frame by [`pose`](Self::pose).
    pub fn mesh_in_base(&self) -> TriangleMesh {
        let mut mesh = self.mesh.clone();
        for v in &mut mesh.vertices {
            let p = self.pose * Point3::from(*v);
            *v = [p.x, p.y, p.z];
        }
        mesh
    }
}

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read or parsed, or values are wrong: ranges, NaN, primitive
    /// sizes, oversize meshes, placement and overlaps. Every problem found is listed, each as
    /// `key = value: reason`.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An object's mesh file could not be read.
    #[error("{file}: objects[{index}].mesh (object \"{name}\"): cannot load mesh {path}: {source}")]
    Mesh {
        /// The scene file.
        file: PathBuf,
        /// The object's index in `objects` (0-based, as in the key `objects[i].mesh`).
        index: usize,
        /// The object's name.
        name: String,
        /// The mesh path, resolved against the scene file's folder.
        path: PathBuf,
        /// Boxed: the error travels in every `Result` of the loader and is rare.
        #[source]
        source: Box<CloudIoError>,
    },
}

/// Colours of objects without `color`, by label (1 → first entry): distinct hues that read
/// well in a depth-coloured or label view.
const PALETTE: [[u8; 3]; 8] = [
    [200, 40, 40],
    [40, 110, 200],
    [60, 170, 70],
    [230, 170, 30],
    [150, 70, 180],
    [30, 170, 170],
    [220, 110, 40],
    [120, 120, 120],
];

/// Reads, validates and builds a scene file.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    parse_scene(&text, path)
}

/// Parses, validates and builds scene text; `source_path` names the file in messages and is
/// the folder mesh paths are relative to.
pub fn parse_scene(text: &str, source_path: &Path) -> Result<Scene, SceneError> {
    let file: SceneFile = config::parse(text, source_path)?;
    build_validated(file, source_path)
}

/// Validates and builds a scene given as a [`SceneFile`] (e.g. made in code); `source_path`
/// as for [`parse_scene`].
pub fn build_scene(file: SceneFile, source_path: &Path) -> Result<Scene, SceneError> {
    let mut v = Validator::default();
    file.validate(&mut v);
    v.finish(source_path)?;
    build_validated(file, source_path)
}

/// An object whose mesh is built, waiting for its place.
struct Built {
    mesh: TriangleMesh,
    properties: MeshProperties,
    half_extent: [f64; 2],
}

fn build_validated(file: SceneFile, source: &Path) -> Result<Scene, SceneError> {
    let table = file.table.to_table();
    let mut v = Validator::default();
    let mut loaded: HashMap<PathBuf, TriangleMesh> = HashMap::new();
    let mut built: Vec<Option<Built>> = Vec::with_capacity(file.objects.len());
    for (i, object) in file.objects.iter().enumerate() {
        let key = format!("objects[{i}]");
        let mut b = None;
        // Mesh errors end the load (the file is missing: nothing more to say about it);
        // value errors are collected so that one run lists them all.
        let mesh = object_mesh(object, i, source, &mut loaded)?;
        v.section(&key, |v| {
            b = match mesh {
                Ok(mesh) => finish_mesh(v, object, mesh),
                Err(e) => {
                    // The primitive's parameter names are the keys of `primitive = { … }`.
                    let key = format!("primitive.{}", e.parameter);
                    v.problem(&key, Raw(&e.value), e.reason);
                    None
                }
            };
        });
        built.push(b);
    }

    // Fixed positions first, in file order, then random placements in file order: a random
    // object must avoid everything with a fixed place, whatever the order in the file.
    let mut placed: Vec<(usize, Footprint)> = Vec::new();
    let mut footprints: Vec<Option<Footprint>> = vec![None; file.objects.len()];
    let mut heights: Vec<f64> = vec![f64::from(table.top_z_m); file.objects.len()];
    for (i, object) in file.objects.iter().enumerate() {
        let (Some(b), Some(p)) = (&built[i], &object.position_m) else {
            continue;
        };
        let footprint = Footprint {
            centre: [p[0], p[1]],
            half_extent: b.half_extent,
            yaw: object.yaw_rad,
        };
        if let Some(&z) = p.get(2) {
            heights[i] = z;
        }
        if let Some((j, _)) = placed.iter().find(|(_, f)| f.overlaps(&footprint)) {
            v.section(&format!("objects[{i}]"), |v| {
                v.problem(
                    "position_m",
                    p,
                    format!(
                        "the footprint of \"{}\" overlaps that of objects[{j}] \"{}\"",
                        object.name, file.objects[*j].name
                    ),
                )
            });
        }
        placed.push((i, footprint));
        footprints[i] = Some(footprint);
    }
    for (i, object) in file.objects.iter().enumerate() {
        let (Some(b), Some(region)) = (&built[i], &object.random_placement) else {
            continue;
        };
        let others: Vec<Footprint> = placed.iter().map(|(_, f)| *f).collect();
        match placement::place_randomly(
            file.seed,
            i,
            region,
            b.half_extent,
            object.yaw_rad,
            &others,
        ) {
            Some(f) => {
                placed.push((i, f));
                footprints[i] = Some(f);
            }
            None => v.section(&format!("objects[{i}]"), |v| {
                v.problem(
                    "random_placement",
                    Raw(format!(
                        "{{ x_range_m = {:?}, y_range_m = {:?} }}",
                        region.x_range_m, region.y_range_m
                    )),
                    format!(
                        "no spot for \"{}\" free of other objects in {} draws (seed {}): \
                         widen the region or move the others",
                        object.name,
                        placement::PLACEMENT_ATTEMPTS,
                        file.seed
                    ),
                )
            }),
        }
    }
    v.finish(source)?;

    let objects = file
        .objects
        .into_iter()
        .zip(built)
        .zip(footprints)
        .enumerate()
        .filter_map(|(i, ((object, b), footprint))| {
            // Both are present for every object once the validator found no problem.
            let (b, f) = (b?, footprint?);
            let density = object.density_kg_m3.unwrap_or(DEFAULT_DENSITY_KG_M3);
            let mass = object
                .mass_kg
                .unwrap_or(f64::from(b.properties.volume_m3) * density);
            let label = u16::try_from(i + 1).ok()?;
            Some(SceneObject {
                name: object.name,
                label,
                mesh: b.mesh,
                pose: Isometry3::from_parts(
                    Translation3::new(f.centre[0] as f32, f.centre[1] as f32, heights[i] as f32),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), f.yaw as f32),
                ),
                color: spec::pack_rgb(object.color.unwrap_or(PALETTE[i % PALETTE.len()])),
                mass_kg: mass as f32,
                center_of_mass_m: b.properties.center_of_mass_m,
                volume_m3: b.properties.volume_m3,
            })
        })
        .collect();
    Ok(Scene {
        table,
        objects,
        camera: file.camera,
        seed: file.seed,
        source: source.to_path_buf(),
    })
}

/// The object's raw mesh: read from its file (each file once per scene) or built from its
/// primitive. `Ok(Err(_))` is a primitive's value error, to be reported with the others.
fn object_mesh(
    object: &ObjectSpec,
    index: usize,
    source: &Path,
    loaded: &mut HashMap<PathBuf, TriangleMesh>,
) -> Result<Result<TriangleMesh, PrimitiveError>, SceneError> {
    if let Some(p) = &object.primitive {
        return Ok(p.build());
    }
    let Some(relative) = &object.mesh else {
        // Validation already refused this; an empty mesh is refused again below.
        return Ok(Ok(TriangleMesh::default()));
    };
    let path = config::resolve_relative(source, relative);
    if let Some(mesh) = loaded.get(&path) {
        return Ok(Ok(mesh.clone()));
    }
    let mesh = cloud_io::read_mesh(&path).map_err(|e| SceneError::Mesh {
        file: source.to_path_buf(),
        index,
        name: object.name.clone(),
        path: path.clone(),
        source: Box::new(e),
    })?;
    loaded.insert(path, mesh.clone());
    Ok(Ok(mesh))
}

/// Checks a raw mesh's size, brings it into the object frame and computes its properties;
/// problems go to `v` (already in the object's section) under the object's own keys.
fn finish_mesh(v: &mut Validator, object: &ObjectSpec, mesh: TriangleMesh) -> Option<Built> {
    // Where a problem with the mesh itself is reported: the file, or the primitive.
    let (mesh_key, mesh_value) = match &object.mesh {
        Some(path) => ("mesh", format!("{path:?}")),
        None => ("primitive", "{ … }".to_owned()),
    };
    if mesh.triangles.len() > primitives::MAX_TRIANGLES {
        v.problem(
            mesh_key,
            Raw(&mesh_value),
            format!(
                "{} triangles, more than the limit of {} (decimate the mesh)",
                mesh.triangles.len(),
                primitives::MAX_TRIANGLES
            ),
        );
        return None;
    }
    let rpy = object.mesh_rpy_rad.map(|a| a as f32);
    let mesh = match primitives::normalize_to_object_frame(mesh, rpy, object.scale as f32) {
        Ok(mesh) => mesh,
        Err(e) => {
            let key = match e.parameter.as_str() {
                "scale" => "scale",
                "rpy_rad" => "mesh_rpy_rad",
                _ => mesh_key,
            };
            v.problem(key, Raw(&mesh_value), e.to_string());
            return None;
        }
    };
    let properties = primitives::mesh_properties(&mesh);
    if !(properties.volume_m3 > 0.0 && properties.volume_m3.is_finite()) {
        v.problem(
            mesh_key,
            Raw(&mesh_value),
            format!(
                "encloses a volume of {:e} m³, not positive: the triangles face inwards \
                 (clockwise) or the surface is flat",
                properties.volume_m3
            ),
        );
        return None;
    }
    let half_extent =
        [0, 1].map(|k| f64::from(properties.bbox_max[k] - properties.bbox_min[k]) / 2.0);
    Some(Built {
        mesh,
        properties,
        half_extent,
    })
}
