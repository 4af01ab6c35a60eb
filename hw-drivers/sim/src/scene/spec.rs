//! The scene file as written: one struct per TOML table, every key documented, and the checks
//! that need nothing but the file's own values (ranges, NaN, required and exclusive keys,
//! positions over the table). Checks that need the meshes (overlaps, resting height of
//! random placements, volumes) run when the scene is built, in [`super::build_scene`].

use std::collections::HashMap;
use std::fmt;
use std::path::PathBuf;

use serde::Deserialize;
use shared_types::config::{Validate, Validator};

use super::{Table, TableKind};
use crate::kinect::KinectConfig;
use crate::primitives;

/// Most objects in a scene: labels are `u16`, and every object is rendered every frame.
pub const MAX_OBJECTS: usize = 1000;
/// Largest distance from the base origin (m) a position, table or size may have: the robot's
/// workspace is about a metre, so anything past this is a typo (mm for m).
pub const MAX_EXTENT_M: f64 = 10.0;
/// How far (m) an explicit `z` may be below the table top and still count as on it.
pub const REST_TOLERANCE_M: f64 = 0.001;
/// Density (kg/m³) used for the mass when neither `mass_kg` nor `density_kg_m3` is given:
/// between a cardboard box of food (~300) and a full can (~1000).
pub const DEFAULT_DENSITY_KG_M3: f64 = 400.0;
/// Segments around round primitives when `segments` is not given (0.2 mm chord error on a
/// 3.3 cm can: far below the Kinect's depth noise).
pub const DEFAULT_SEGMENTS: u32 = 48;

/// A whole scene file (see the [module docs](super) for an example).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// `seed`: seeds random placement (object `i` draws from ChaCha8 stream `i`) and, unless
    /// the capture config overrides it, the renderer's noise. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// `[table]`: the table the objects stand on. Optional; every key has a default.
    #[serde(default)]
    pub table: TableSpec,
    /// `[camera]`: the simulated Kinect ([`KinectConfig`]): intrinsics, mount pose
    /// (`translation_m`, `rpy_rad` of the optical frame in the base frame), range, noise
    /// switches. Optional, all keys optional; the default is a Kinect v1 at `(0, 0, 1.1)` m
    /// looking along `+x`, 45° down.
    #[serde(default)]
    pub camera: KinectConfig,
    /// `[[objects]]`: the objects, in label order (the first is label 1). At most
    /// [`MAX_OBJECTS`].
    #[serde(default)]
    pub objects: Vec<ObjectSpec>,
}

/// `[table]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TableSpec {
    /// `kind`: `"box"` (a slab `thickness_m` thick, closed) or `"plane"` (a single upward
    /// rectangle: nothing seen from below). Default `"box"`.
    pub kind: TableKind,
    /// `top_z_m`: height of the table top in the base frame (m). Default 0.5.
    pub top_z_m: f64,
    /// `center_m`: `[x, y]` of the table's centre in the base frame (m). Default `[0.9, 0]`.
    pub center_m: [f64; 2],
    /// `size_m`: `[x, y]` extent (m), positive. Default `[1.0, 1.2]`: with the default
    /// camera it fills the lower part of the image.
    pub size_m: [f64; 2],
    /// `thickness_m`: slab thickness (m), `"box"` only. Default 0.04.
    pub thickness_m: Option<f64>,
    /// `color`: `[r, g, b]`, 0–255. Default light wood `[180, 160, 130]`.
    pub color: [u8; 3],
}

/// Table thickness when `thickness_m` is not given.
pub const DEFAULT_TABLE_THICKNESS_M: f64 = 0.04;

impl Default for TableSpec {
    fn default() -> Self {
        Self {
            kind: TableKind::Box,
            top_z_m: 0.5,
            center_m: [0.9, 0.0],
            size_m: [1.0, 1.2],
            thickness_m: None,
            color: [180, 160, 130],
        }
    }
}

impl TableSpec {
    /// The table as the scene holds it (f32, packed colour, thickness defaulted).
    pub fn to_table(&self) -> Table {
        Table {
            kind: self.kind,
            top_z_m: self.top_z_m as f32,
            center_m: self.center_m.map(|c| c as f32),
            size_m: self.size_m.map(|s| s as f32),
            thickness_m: match self.kind {
                TableKind::Box => self.thickness_m.unwrap_or(DEFAULT_TABLE_THICKNESS_M) as f32,
                TableKind::Plane => 0.0,
            },
            color: pack_rgb(self.color),
        }
    }

    /// Whether the table's own numbers are usable for checking positions against it (when
    /// not, the table's problem is reported and positions are not judged against it).
    pub(super) fn is_usable(&self) -> bool {
        self.center_m.iter().all(|c| c.is_finite())
            && self.top_z_m.is_finite()
            && self.size_m.iter().all(|s| *s > 0.0 && s.is_finite())
    }

    /// `[min, max]` of the table top along x (`axis` 0) or y (`axis` 1).
    pub(super) fn range(&self, axis: usize) -> [f64; 2] {
        let half = self.size_m[axis] / 2.0;
        [self.center_m[axis] - half, self.center_m[axis] + half]
    }
}

/// `[[objects]]`: one object. It needs exactly one of `mesh` and `primitive`, and exactly
/// one of `position_m` and `[objects.random_placement]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// `name`: required, unique in the scene, used in messages and by the world.
    pub name: String,
    /// `mesh`: a `.obj` or `.ply` file in metres, relative to the scene file's folder.
    pub mesh: Option<PathBuf>,
    /// `primitive`: a built-in shape, an inline table `{ kind = "…", … }`.
    pub primitive: Option<PrimitiveSpec>,
    /// `mesh_rpy_rad`: `[roll, pitch, yaw]` (rad, `R = Rz·Ry·Rx`) turning the mesh's axes
    /// into the object frame before it is put on its bottom: `[1.5708, 0, 0]` for a `+y`-up
    /// file such as the Stanford bunny; for a primitive, it lays the shape down (a can on its
    /// side). Default `[0, 0, 0]`.
    #[serde(default)]
    pub mesh_rpy_rad: [f64; 3],
    /// `scale`: uniform scale factor applied to the mesh (after the rotation). Default 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// `position_m`: `[x, y]` puts the object's bottom centre on the table top at `x, y`;
    /// `[x, y, z]` puts it at height `z` (not below the table top; above it, the object is
    /// released there and falls). Base frame, metres.
    pub position_m: Option<Vec<f64>>,
    /// `yaw_rad`: rotation about the vertical through the object's origin (rad). Default 0.
    #[serde(default)]
    pub yaw_rad: f64,
    /// `color`: `[r, g, b]`, 0–255. Default: a colour of a fixed palette, by label.
    pub color: Option<[u8; 3]>,
    /// `mass_kg`: mass (kg). Default: volume × `density_kg_m3`.
    pub mass_kg: Option<f64>,
    /// `density_kg_m3`: uniform density (kg/m³) for the default mass. Default
    /// [`DEFAULT_DENSITY_KG_M3`]. Not together with `mass_kg`.
    pub density_kg_m3: Option<f64>,
    /// `[objects.random_placement]`: draw `x, y` (and optionally the yaw) instead of giving
    /// `position_m`.
    pub random_placement: Option<RandomPlacement>,
}

fn one() -> f64 {
    1.0
}

/// `[objects.random_placement]`: the object's bottom centre is drawn uniformly in a rectangle
/// of the table top, again (up to 1000 times) until its footprint overlaps no object placed
/// before it. Objects with `position_m` are placed first, random ones in file order.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomPlacement {
    /// `x_range_m`: `[min, max]` of x (m), inside the table.
    pub x_range_m: [f64; 2],
    /// `y_range_m`: `[min, max]` of y (m), inside the table.
    pub y_range_m: [f64; 2],
    /// `yaw`: draw the yaw uniformly in `[−π, π)` instead of using `yaw_rad`. Default false.
    #[serde(default)]
    pub yaw: bool,
}

/// `kind` of a primitive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PrimitiveKind {
    /// [`primitives::box_mesh`]: `size_m`.
    Box,
    /// [`primitives::cylinder`]: `radius_m`, `height_m`, `segments`.
    Cylinder,
    /// [`primitives::bottle`]: `radius_m`, `height_m`, `neck_radius_m`, `neck_height_m`,
    /// `segments`.
    Bottle,
    /// [`primitives::cup`]: `outer_radius_m`, `height_m`, `wall_m`, `handle`, `segments`.
    Cup,
    /// [`primitives::paper_cup`]: `bottom_radius_m`, `top_radius_m`, `height_m`, `wall_m`,
    /// `segments`.
    PaperCup,
}

impl PrimitiveKind {
    /// The name written in the file.
    pub fn name(self) -> &'static str {
        match self {
            Self::Box => "box",
            Self::Cylinder => "cylinder",
            Self::Bottle => "bottle",
            Self::Cup => "cup",
            Self::PaperCup => "paper_cup",
        }
    }

    /// Keys this kind requires.
    pub fn required(self) -> &'static [&'static str] {
        match self {
            Self::Box => &["size_m"],
            Self::Cylinder => &["radius_m", "height_m"],
            Self::Bottle => &["radius_m", "height_m", "neck_radius_m", "neck_height_m"],
            Self::Cup => &["outer_radius_m", "height_m", "wall_m"],
            Self::PaperCup => &["bottom_radius_m", "top_radius_m", "height_m", "wall_m"],
        }
    }

    /// Keys this kind accepts but does not require.
    pub fn optional(self) -> &'static [&'static str] {
        match self {
            Self::Box => &[],
            Self::Cup => &["handle", "segments"],
            _ => &["segments"],
        }
    }
}

/// `primitive = { kind = "…", … }`: a built-in shape, sizes in metres. Each kind takes the
/// keys of its [`crate::primitives`] function; a key of another kind is an error.
///
/// | kind | required | optional |
/// |---|---|---|
/// | `box` | `size_m = [x, y, z]` | |
/// | `cylinder` | `radius_m`, `height_m` | `segments` |
/// | `bottle` | `radius_m`, `height_m` (total), `neck_radius_m`, `neck_height_m` | `segments` |
/// | `cup` | `outer_radius_m`, `height_m`, `wall_m` | `handle` (false), `segments` |
/// | `paper_cup` | `bottom_radius_m`, `top_radius_m`, `height_m`, `wall_m` | `segments` |
///
/// `segments` (around the axis) defaults to [`DEFAULT_SEGMENTS`].
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrimitiveSpec {
    pub kind: PrimitiveKind,
    pub size_m: Option<[f64; 3]>,
    pub radius_m: Option<f64>,
    pub height_m: Option<f64>,
    pub neck_radius_m: Option<f64>,
    pub neck_height_m: Option<f64>,
    pub outer_radius_m: Option<f64>,
    pub wall_m: Option<f64>,
    pub handle: Option<bool>,
    pub bottom_radius_m: Option<f64>,
    pub top_radius_m: Option<f64>,
    pub segments: Option<u32>,
}

impl PrimitiveSpec {
    /// The scalar lengths, by key.
    fn lengths(&self) -> [(&'static str, Option<f64>); 8] {
        [
            ("radius_m", self.radius_m),
            ("height_m", self.height_m),
            ("neck_radius_m", self.neck_radius_m),
            ("neck_height_m", self.neck_height_m),
            ("outer_radius_m", self.outer_radius_m),
            ("wall_m", self.wall_m),
            ("bottom_radius_m", self.bottom_radius_m),
            ("top_radius_m", self.top_radius_m),
        ]
    }

    /// Every key present, with its value as the file has it.
    fn given(&self) -> Vec<(&'static str, String)> {
        let mut keys: Vec<_> = self
            .lengths()
            .into_iter()
            .filter_map(|(k, v)| v.map(|v| (k, format!("{v:?}"))))
            .collect();
        if let Some(s) = self.size_m {
            keys.push(("size_m", format!("{s:?}")));
        }
        if let Some(h) = self.handle {
            keys.push(("handle", h.to_string()));
        }
        if let Some(s) = self.segments {
            keys.push(("segments", s.to_string()));
        }
        keys
    }

    /// Builds the mesh (object frame). Call after validation; a missing key then cannot
    /// happen, and if it does it arrives as NaN and is refused by the primitive by name.
    pub fn build(&self) -> Result<cloud_io::TriangleMesh, primitives::PrimitiveError> {
        let f = |v: Option<f64>| v.unwrap_or(f64::NAN) as f32;
        let segments = self.segments.unwrap_or(DEFAULT_SEGMENTS);
        match self.kind {
            PrimitiveKind::Box => {
                primitives::box_mesh(self.size_m.unwrap_or([f64::NAN; 3]).map(|s| s as f32))
            }
            PrimitiveKind::Cylinder => {
                primitives::cylinder(f(self.radius_m), f(self.height_m), segments)
            }
            PrimitiveKind::Bottle => primitives::bottle(
                f(self.radius_m),
                f(self.height_m),
                f(self.neck_radius_m),
                f(self.neck_height_m),
                segments,
            ),
            PrimitiveKind::Cup => primitives::cup(
                f(self.outer_radius_m),
                f(self.height_m),
                f(self.wall_m),
                self.handle.unwrap_or(false),
                segments,
            ),
            PrimitiveKind::PaperCup => primitives::paper_cup(
                f(self.bottom_radius_m),
                f(self.top_radius_m),
                f(self.height_m),
                f(self.wall_m),
                segments,
            ),
        }
    }

    fn validate(&self, v: &mut Validator) {
        let kind = self.kind;
        let given = self.given();
        let accepted: Vec<&str> = kind
            .required()
            .iter()
            .chain(kind.optional())
            .copied()
            .collect();
        for (key, value) in &given {
            if !accepted.contains(key) {
                v.problem(
                    key,
                    Raw(value),
                    format!(
                        "not a parameter of kind \"{}\" (it takes: {})",
                        kind.name(),
                        accepted.join(", ")
                    ),
                );
            }
        }
        for key in kind.required() {
            if !given.iter().any(|(k, _)| k == key) {
                v.problem(
                    key,
                    Raw("(absent)"),
                    format!("required by kind \"{}\"", kind.name()),
                );
            }
        }
        for (key, value) in self.lengths() {
            if let Some(value) = value {
                positive_at_most(v, key, value, MAX_EXTENT_M, "m");
            }
        }
        if let Some(size) = self.size_m
            && !size.iter().all(|s| *s > 0.0 && *s <= MAX_EXTENT_M)
        {
            v.problem(
                "size_m",
                size,
                format!("every side must be positive and at most {MAX_EXTENT_M} m"),
            );
        }
        // Relations between the sizes (wall < radius, neck < body, segment limits) are the
        // primitive's own checks; they are reported under the same keys when it is built.
    }
}

/// A value written into a message as is (the validator formats values with `{:?}`, which
/// would quote a string).
pub(super) struct Raw<S>(pub S);

impl<S: AsRef<str>> fmt::Debug for Raw<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0.as_ref())
    }
}

/// `0 < value <= max` (`unit` for the message), NaN refused.
fn positive_at_most(v: &mut Validator, key: &str, value: f64, max: f64, unit: &str) {
    if !(value > 0.0 && value <= max) {
        v.problem(
            key,
            value,
            format!("must be positive and at most {max} {unit}"),
        );
    }
}

/// Packs `[r, g, b]` as `0x00RRGGBB`.
pub(super) fn pack_rgb([r, g, b]: [u8; 3]) -> u32 {
    u32::from(r) << 16 | u32::from(g) << 8 | u32::from(b)
}

impl Validate for SceneFile {
    fn validate(&self, v: &mut Validator) {
        v.section("table", |v| self.table.validate(v));
        v.section("camera", |v| self.camera.validate(v));
        if self.objects.len() > MAX_OBJECTS {
            // Checking each of them would bury this one line under thousands.
            v.problem(
                "objects",
                Raw(format!("({} objects)", self.objects.len())),
                format!("at most {MAX_OBJECTS} objects per scene"),
            );
            return;
        }
        let mut names: HashMap<&str, usize> = HashMap::new();
        for (i, object) in self.objects.iter().enumerate() {
            v.section(&format!("objects[{i}]"), |v| {
                if let Some(first) = names.get(object.name.as_str()) {
                    v.problem(
                        "name",
                        &object.name,
                        format!("already the name of objects[{first}]; names must be unique"),
                    );
                } else {
                    names.insert(&object.name, i);
                }
                object.validate(v, &self.table);
            });
        }
    }
}

impl TableSpec {
    fn validate(&self, v: &mut Validator) {
        v.in_range("top_z_m", self.top_z_m, -MAX_EXTENT_M, MAX_EXTENT_M);
        v.finite_within("center_m", &self.center_m, MAX_EXTENT_M);
        if !self
            .size_m
            .iter()
            .all(|s| *s > 0.0 && *s <= 2.0 * MAX_EXTENT_M)
        {
            v.problem(
                "size_m",
                self.size_m,
                format!(
                    "both sides must be positive and at most {} m",
                    2.0 * MAX_EXTENT_M
                ),
            );
        }
        match (self.kind, self.thickness_m) {
            (TableKind::Box, Some(t)) => positive_at_most(v, "thickness_m", t, 1.0, "m"),
            (TableKind::Plane, Some(t)) => v.problem(
                "thickness_m",
                t,
                "only for kind = \"box\" (a plane has no thickness)",
            ),
            (_, None) => {}
        }
    }
}

impl ObjectSpec {
    fn validate(&self, v: &mut Validator, table: &TableSpec) {
        if self.name.trim().is_empty() {
            v.problem("name", &self.name, "must not be empty");
        }
        match (&self.mesh, &self.primitive) {
            (Some(_), Some(_)) => v.problem(
                "primitive",
                Raw("{ … }"),
                "give either mesh or primitive, not both",
            ),
            (None, None) => v.problem(
                "mesh",
                Raw("(absent)"),
                "an object needs a mesh file (mesh = \"…\") or a primitive (primitive = { kind = … })",
            ),
            (Some(path), None) if path.as_os_str().is_empty() => {
                v.problem("mesh", path, "must not be empty")
            }
            (None, Some(p)) => v.section("primitive", |v| p.validate(v)),
            _ => {}
        }
        v.finite_within(
            "mesh_rpy_rad",
            &self.mesh_rpy_rad,
            2.0 * std::f64::consts::PI,
        );
        v.in_range("scale", self.scale, 1e-4, 1e4);
        v.finite_within("yaw_rad", &[self.yaw_rad], 2.0 * std::f64::consts::PI);
        if let Some(m) = self.mass_kg {
            positive_at_most(v, "mass_kg", m, 1000.0, "kg");
        }
        if let Some(d) = self.density_kg_m3 {
            // Aerogel to osmium.
            v.in_range("density_kg_m3", d, 1.0, 25_000.0);
            if self.mass_kg.is_some() {
                v.problem(
                    "density_kg_m3",
                    d,
                    "give either mass_kg or density_kg_m3, not both",
                );
            }
        }
        match (&self.position_m, &self.random_placement) {
            (Some(_), Some(_)) => v.problem(
                "random_placement",
                Raw("{ … }"),
                "give either position_m or random_placement, not both",
            ),
            (None, None) => v.problem(
                "position_m",
                Raw("(absent)"),
                "an object needs position_m = [x, y] (or [x, y, z]) or [objects.random_placement]",
            ),
            (Some(p), None) => validate_position(v, p, table),
            (None, Some(r)) => v.section("random_placement", |v| r.validate(v, table)),
        }
    }
}

fn validate_position(v: &mut Validator, p: &[f64], table: &TableSpec) {
    if !(p.len() == 2 || p.len() == 3) {
        v.problem(
            "position_m",
            p,
            "must be [x, y] (on the table top) or [x, y, z]",
        );
        return;
    }
    if !p.iter().all(|c| c.is_finite() && c.abs() <= MAX_EXTENT_M) {
        v.problem(
            "position_m",
            p,
            format!("every component must be finite and within ±{MAX_EXTENT_M}"),
        );
        return;
    }
    if !table.is_usable() {
        return;
    }
    let [xr, yr] = [table.range(0), table.range(1)];
    let over = |c: f64, r: [f64; 2]| c >= r[0] && c <= r[1];
    if !(over(p[0], xr) && over(p[1], yr)) {
        v.problem(
            "position_m",
            p,
            format!("the footprint centre is not over the table (x in {xr:?}, y in {yr:?})"),
        );
    }
    if let Some(&z) = p.get(2)
        && z < table.top_z_m - REST_TOLERANCE_M
    {
        v.problem(
            "position_m",
            p,
            format!(
                "z is {:.4} m below the table top (top_z_m = {})",
                table.top_z_m - z,
                table.top_z_m
            ),
        );
    }
}

impl RandomPlacement {
    fn validate(&self, v: &mut Validator, table: &TableSpec) {
        let judge = table.is_usable();
        for (key, range, axis) in [
            ("x_range_m", self.x_range_m, 0),
            ("y_range_m", self.y_range_m, 1),
        ] {
            let t = table.range(axis);
            if !range.iter().all(|c| c.is_finite()) || range[0] > range[1] {
                v.problem(key, range, "must be finite [min, max] with min <= max");
            } else if judge && (range[0] < t[0] || range[1] > t[1]) {
                v.problem(
                    key,
                    range,
                    format!("reaches outside the table, whose extent is {t:?}"),
                );
            }
        }
    }
}
