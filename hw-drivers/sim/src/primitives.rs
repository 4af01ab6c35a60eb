//! Built-in object meshes (a box, a can, a bottle, a cup with a handle, a paper cup), the mass
//! properties of a closed mesh, and the normalisation of a mesh file into the object frame.
//!
//! # The object frame
//!
//! Every object mesh of the simulator, built here or loaded from a file and passed through
//! [`normalize_to_object_frame`], follows one convention so that a scene can put it down by
//! giving only `x, y, yaw`:
//!
//! * units are metres;
//! * the origin is the centre of the bottom: `x, y` at the centre of the footprint (the
//!   bounding box in `x, y`), `z = 0` at the lowest point, `+z` up — an object whose pose
//!   puts the origin on the table top rests on the table;
//! * triangles are counter-clockwise seen from outside, so `(b − a) × (c − a)` is the
//!   outward normal;
//! * surfaces are closed (watertight: every edge is shared by exactly two triangles, which
//!   run along it in opposite directions), so volume, centre of mass and inside/outside tests
//!   are defined. Hollow objects (cups) are solids with a wall: an outer and an inner surface
//!   joined by a rim.
//!
//! # Solids of revolution
//!
//! Cans, bottles and cups are [`revolved`] profiles: a polyline of `(radius, z)` points in the
//! half-plane `radius ≥ 0`, starting and ending on the axis and running counter-clockwise
//! around the cross-section (solid on the left, with radius to the right and z up): a
//! cylinder is `(0, 0) → (r, 0) → (r, h) → (0, h)`; a cup continues from the rim down the
//! inside: `… (r, h) → (r − wall, h) → (r − wall, wall) → (0, wall)`. Each profile point
//! becomes a ring of `segments` vertices (a single pole vertex on the axis), so a round shape
//! is a regular polygon inscribed in the circle: its cross-section area is
//! `segments/2 · sin(2π/segments) · r²`, slightly below `π r²` (−0.6 % at 32 segments).
//!
//! ```
//! use sim::primitives::{cup, mesh_properties};
//! let mug = cup(0.04, 0.09, 0.004, true, 48)?;
//! let p = mesh_properties(&mug);
//! assert!(p.volume_m3 > 0.0 && p.bbox_min[2] == 0.0);
//! # Ok::<(), sim::primitives::PrimitiveError>(())
//! ```

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};
use std::fmt;

use cloud_io::TriangleMesh;
use nalgebra::{UnitQuaternion, Vector3};

/// Largest mesh the simulator accepts (built or loaded): the z-buffer renderer visits every
/// triangle every frame, and 2 M triangles already cost tens of milliseconds.
pub const MAX_TRIANGLES: usize = 2_000_000;

/// Most segments around a solid of revolution (a 0.1 mm chord on a 6 cm radius).
pub const MAX_SEGMENTS: u32 = 4096;

/// A parameter of a primitive (or of [`normalize_to_object_frame`]) that is out of range.
///
/// `parameter` is the argument's name, which is also the key of a scene file's
/// `primitive = { … }` table, so the scene loader can report `objects[1].primitive.radius_m`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{parameter} = {value}: {reason}")]
pub struct PrimitiveError {
    /// Argument name, e.g. `radius_m`, `profile[2]`.
    pub parameter: String,
    /// The value given, formatted as Rust's `{:?}` does (`-0.1`, `NaN`, `[0.1, 0.0, 0.2]`).
    pub value: String,
    /// What is wrong or expected.
    pub reason: String,
}

impl PrimitiveError {
    fn new(parameter: &str, value: impl fmt::Debug, reason: impl Into<String>) -> Self {
        Self {
            parameter: parameter.to_owned(),
            value: format!("{value:?}"),
            reason: reason.into(),
        }
    }
}

/// Volume, centre of mass and bounds of a mesh (uniform density), from
/// [`mesh_properties`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshProperties {
    /// Enclosed volume (m³); negative when the triangles face inwards.
    pub volume_m3: f32,
    /// Centre of mass of the enclosed solid, uniform density, in the mesh's frame (m).
    pub center_of_mass_m: [f32; 3],
    /// Axis-aligned bounds of the vertices (m); zeros for a mesh without vertices.
    pub bbox_min: [f32; 3],
    pub bbox_max: [f32; 3],
}

fn positive(parameter: &str, value: f32) -> Result<(), PrimitiveError> {
    // `!(v > 0)` rather than `v <= 0` so that NaN is refused too.
    if !(value.is_finite() && value > 0.0) {
        return Err(PrimitiveError::new(
            parameter,
            value,
            "must be positive and finite",
        ));
    }
    Ok(())
}

fn less_than(
    parameter: &str,
    value: f32,
    bound_name: &str,
    bound: f32,
) -> Result<(), PrimitiveError> {
    // NaN compares false both ways, so test for it explicitly.
    if value.is_nan() || value >= bound {
        return Err(PrimitiveError::new(
            parameter,
            value,
            format!("must be less than {bound_name} ({bound:?})"),
        ));
    }
    Ok(())
}

fn check_segments(segments: u32) -> Result<(), PrimitiveError> {
    if !(3..=MAX_SEGMENTS).contains(&segments) {
        return Err(PrimitiveError::new(
            "segments",
            segments,
            format!("must be in [3, {MAX_SEGMENTS}]"),
        ));
    }
    Ok(())
}

/// A closed box of `size_m = [x, y, z]` metres: 8 vertices, 12 triangles, bottom face at
/// `z = 0` centred on the origin.
pub fn box_mesh(size_m: [f32; 3]) -> Result<TriangleMesh, PrimitiveError> {
    if !size_m.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(PrimitiveError::new(
            "size_m",
            size_m,
            "every side must be positive and finite",
        ));
    }
    let [hx, hy, z] = [size_m[0] / 2.0, size_m[1] / 2.0, size_m[2]];
    // Vertex i has x = ±hx by bit 0, y = ±hy by bit 1, z = 0 / z by bit 2.
    let vertices = (0..8)
        .map(|i| {
            [
                if i & 1 == 0 { -hx } else { hx },
                if i & 2 == 0 { -hy } else { hy },
                if i & 4 == 0 { 0.0 } else { z },
            ]
        })
        .collect();
    let triangles = vec![
        [0, 2, 3],
        [0, 3, 1], // bottom (−z)
        [4, 5, 7],
        [4, 7, 6], // top (+z)
        [0, 1, 5],
        [0, 5, 4], // −y
        [2, 6, 7],
        [2, 7, 3], // +y
        [0, 4, 6],
        [0, 6, 2], // −x
        [1, 3, 7],
        [1, 7, 5], // +x
    ];
    Ok(TriangleMesh {
        vertices,
        triangles,
        colors: None,
    })
}

/// A closed solid of revolution about `+z` (see the module docs for the profile rules).
///
/// `profile` is `(radius_m, z_m)` from the bottom on the axis, counter-clockwise around the
/// cross-section, to the top on the axis; at least 3 points, the first and last with radius
/// 0, all others with radius > 0, no two consecutive points equal. Self-intersecting profiles
/// are not detected. The mesh is not shifted: `z` values are kept as given.
pub fn revolved(profile: &[(f32, f32)], segments: u32) -> Result<TriangleMesh, PrimitiveError> {
    check_segments(segments)?;
    let n = profile.len();
    if n < 3 {
        return Err(PrimitiveError::new(
            "profile",
            profile,
            "needs at least 3 points (bottom on the axis, outline, top on the axis)",
        ));
    }
    for (i, &(r, z)) in profile.iter().enumerate() {
        let name = format!("profile[{i}]");
        if !(r.is_finite() && z.is_finite()) {
            return Err(PrimitiveError::new(&name, (r, z), "must be finite"));
        }
        let on_axis = i == 0 || i == n - 1;
        if on_axis && r != 0.0 {
            return Err(PrimitiveError::new(
                &name,
                (r, z),
                "the first and last points must be on the axis (radius 0) to close the solid",
            ));
        }
        if !on_axis && r <= 0.0 {
            return Err(PrimitiveError::new(
                &name,
                (r, z),
                "inner points need a positive radius (touching the axis would pinch the surface)",
            ));
        }
        if i > 0 && profile[i - 1] == (r, z) {
            return Err(PrimitiveError::new(
                &name,
                (r, z),
                "repeats the previous point",
            ));
        }
    }
    // Shoelace area of the closed cross-section (the last point joins the first along the
    // axis): positive when counter-clockwise, i.e. when the triangles will face outwards.
    let area: f64 = (0..n)
        .map(|i| {
            let (r0, z0) = profile[i];
            let (r1, z1) = profile[(i + 1) % n];
            f64::from(r0) * f64::from(z1) - f64::from(r1) * f64::from(z0)
        })
        .sum::<f64>()
        / 2.0;
    if area.is_nan() || area <= 0.0 {
        return Err(PrimitiveError::new(
            "profile",
            profile,
            format!(
                "cross-section area is {area:e} m²: the points must run counter-clockwise \
                 (outwards along the bottom, up the outside, back to the axis at the top)"
            ),
        ));
    }
    let seg = segments as usize;
    let rings = n - 2;
    let triangle_count = 2 * seg * (rings - 1) + 2 * seg;
    if triangle_count > MAX_TRIANGLES {
        return Err(PrimitiveError::new(
            "segments",
            segments,
            format!("gives {triangle_count} triangles, more than the limit of {MAX_TRIANGLES}"),
        ));
    }

    let mut vertices = Vec::with_capacity(rings * seg + 2);
    let (cos, sin): (Vec<f64>, Vec<f64>) = (0..seg)
        .map(|j| {
            let a = TAU * j as f64 / seg as f64;
            (a.cos(), a.sin())
        })
        .unzip();
    let bottom = 0u32;
    vertices.push([0.0, 0.0, profile[0].1]);
    for &(r, z) in &profile[1..n - 1] {
        for j in 0..seg {
            let r = f64::from(r);
            vertices.push([(r * cos[j]) as f32, (r * sin[j]) as f32, z]);
        }
    }
    let top = vertices.len() as u32;
    vertices.push([0.0, 0.0, profile[n - 1].1]);

    // Ring k (0-based, profile point k + 1), vertex j around.
    let v = |k: usize, j: usize| (1 + k * seg + j % seg) as u32;
    let mut triangles = Vec::with_capacity(triangle_count);
    for j in 0..seg {
        // Walking along the profile from a lower ring to the next with the angle increasing
        // counter-clockwise seen from +z, (a_j, a_j+1, b_j+1) turns outwards; at the poles one
        // triangle of the quad collapses and is left out.
        triangles.push([bottom, v(0, j + 1), v(0, j)]);
        for k in 0..rings - 1 {
            triangles.push([v(k, j), v(k, j + 1), v(k + 1, j + 1)]);
            triangles.push([v(k, j), v(k + 1, j + 1), v(k + 1, j)]);
        }
        triangles.push([v(rings - 1, j), v(rings - 1, j + 1), top]);
    }
    Ok(TriangleMesh {
        vertices,
        triangles,
        colors: None,
    })
}

/// A closed can: radius and height in metres, `segments` around.
pub fn cylinder(
    radius_m: f32,
    height_m: f32,
    segments: u32,
) -> Result<TriangleMesh, PrimitiveError> {
    positive("radius_m", radius_m)?;
    positive("height_m", height_m)?;
    revolved(
        &[
            (0.0, 0.0),
            (radius_m, 0.0),
            (radius_m, height_m),
            (0.0, height_m),
        ],
        segments,
    )
}

/// Points of the bottle's shoulder, between the body and the neck (both ends included).
const SHOULDER_STEPS: usize = 6;

/// A closed (capped) bottle: a body of `radius_m`, a rounded shoulder, and a neck of
/// `neck_radius_m` over the top `neck_height_m`; `height_m` is the total height.
///
/// The shoulder is a quarter ellipse rising `min(radius − neck_radius, body height / 2)`
/// from the top of the straight body to the foot of the neck.
pub fn bottle(
    radius_m: f32,
    height_m: f32,
    neck_radius_m: f32,
    neck_height_m: f32,
    segments: u32,
) -> Result<TriangleMesh, PrimitiveError> {
    positive("radius_m", radius_m)?;
    positive("height_m", height_m)?;
    positive("neck_radius_m", neck_radius_m)?;
    positive("neck_height_m", neck_height_m)?;
    less_than("neck_radius_m", neck_radius_m, "radius_m", radius_m)?;
    less_than("neck_height_m", neck_height_m, "height_m", height_m)?;
    let neck_foot = height_m - neck_height_m;
    let shoulder = (radius_m - neck_radius_m).min(neck_foot / 2.0);
    let body_top = neck_foot - shoulder;
    let mut profile = vec![(0.0, 0.0), (radius_m, 0.0)];
    for s in 0..SHOULDER_STEPS {
        let t = f64::from(s as u32) / (SHOULDER_STEPS - 1) as f64 * PI / 2.0;
        let r = neck_radius_m + (radius_m - neck_radius_m) * t.cos() as f32;
        let z = body_top + shoulder * t.sin() as f32;
        profile.push((r, z));
    }
    profile.extend([(neck_radius_m, height_m), (0.0, height_m)]);
    revolved(&profile, segments)
}

/// A mug: a hollow cylinder of `outer_radius_m` and `height_m` with a floor and a side wall
/// both `wall_m` thick, open at the top, and optionally a handle on the `+x` side.
///
/// The handle is a round bar bent in a half ring in the `x, z` plane (ring radius 0.3 ×
/// height, bar radius ≤ 0.05 × height). It is a second closed surface whose two ends are
/// buried inside the wall, so the mesh stays closed and nothing sticks into the cup; the
/// short pieces of bar inside the wall are counted twice by [`mesh_properties`] (a fraction
/// of a cm³).
pub fn cup(
    outer_radius_m: f32,
    height_m: f32,
    wall_m: f32,
    handle: bool,
    segments: u32,
) -> Result<TriangleMesh, PrimitiveError> {
    positive("outer_radius_m", outer_radius_m)?;
    positive("height_m", height_m)?;
    positive("wall_m", wall_m)?;
    less_than("wall_m", wall_m, "outer_radius_m", outer_radius_m)?;
    less_than("wall_m", wall_m, "height_m", height_m)?;
    let inner = outer_radius_m - wall_m;
    let mut mesh = revolved(
        &[
            (0.0, 0.0),
            (outer_radius_m, 0.0),
            (outer_radius_m, height_m),
            (inner, height_m),
            (inner, wall_m),
            (0.0, wall_m),
        ],
        segments,
    )?;
    if handle {
        let bar = handle_mesh(outer_radius_m, height_m, wall_m, segments)?;
        append(&mut mesh, &bar);
    }
    Ok(mesh)
}

/// The handle of [`cup`]: a half torus at `+x` with flat end caps buried in the wall.
fn handle_mesh(
    outer_radius_m: f32,
    height_m: f32,
    wall_m: f32,
    segments: u32,
) -> Result<TriangleMesh, PrimitiveError> {
    let (r_out, h, w) = (
        f64::from(outer_radius_m),
        f64::from(height_m),
        f64::from(wall_m),
    );
    // The polygonal outer wall contains the circle of radius r_out·cos(π/n); the cavity lies
    // inside the circle of radius r_out − w. An end cap (a disc of radius `bar` in the plane
    // x = x0) is hidden in the wall when x0 > r_out − w and x0² + bar² < (r_out·cos(π/n))².
    let solid = r_out * (PI / f64::from(segments)).cos();
    let room2 = solid * solid - (r_out - w).powi(2);
    if room2.is_nan() || room2 <= 0.0 {
        return Err(PrimitiveError::new(
            "wall_m",
            wall_m,
            format!("with {segments} segments the wall is too thin to anchor a handle in it"),
        ));
    }
    let bar = (0.05 * h).min(0.7 * room2.sqrt());
    let x0 = ((r_out - w) + (solid * solid - bar * bar).sqrt()) / 2.0;
    let ring = 0.3 * h;
    let z_centre = 0.5 * h;

    let around = (segments / 4).max(8) as usize; // points on the bar's circular section
    let along = (segments / 2).max(8) as usize; // steps along the half ring
    let mut vertices = Vec::with_capacity(around * (along + 1) + 2);
    for i in 0..=along {
        // φ from −90° (bottom end) to +90° (top end); the bar's centre line is
        // c(φ) = (x0 + ring·cos φ, 0, z_centre + ring·sin φ).
        let phi = -PI / 2.0 + PI * i as f64 / along as f64;
        let (s, c) = phi.sin_cos();
        let centre = Vector3::new(x0 + ring * c, 0.0, z_centre + ring * s);
        // (radial, y, tangent) is right-handed, so the section circle below, walked with ψ
        // increasing and rings in the direction of φ, gives outward triangles exactly as in
        // `revolved`.
        let radial = Vector3::new(c, 0.0, s);
        let across = Vector3::new(0.0, 1.0, 0.0);
        for j in 0..around {
            let psi = TAU * j as f64 / around as f64;
            let p = centre + bar * (psi.cos() * radial + psi.sin() * across);
            vertices.push([p.x as f32, p.y as f32, p.z as f32]);
        }
    }
    let first_cap = vertices.len() as u32;
    vertices.push([x0 as f32, 0.0, (z_centre - ring) as f32]);
    let last_cap = vertices.len() as u32;
    vertices.push([x0 as f32, 0.0, (z_centre + ring) as f32]);

    let v = |i: usize, j: usize| (i * around + j % around) as u32;
    let mut triangles = Vec::with_capacity(2 * around * (along + 1));
    for j in 0..around {
        triangles.push([first_cap, v(0, j + 1), v(0, j)]);
        for i in 0..along {
            triangles.push([v(i, j), v(i, j + 1), v(i + 1, j + 1)]);
            triangles.push([v(i, j), v(i + 1, j + 1), v(i + 1, j)]);
        }
        triangles.push([v(along, j), v(along, j + 1), last_cap]);
    }
    Ok(TriangleMesh {
        vertices,
        triangles,
        colors: None,
    })
}

/// A paper cup: a hollow frustum from `bottom_radius_m` at `z = 0` to `top_radius_m` at
/// `height_m`, with a floor `wall_m` thick and open at the top.
///
/// The side wall is `wall_m` thick measured horizontally (the inner radius is the outer one
/// minus `wall_m` at every height), i.e. `wall_m · cos(slant)` across the wall.
pub fn paper_cup(
    bottom_radius_m: f32,
    top_radius_m: f32,
    height_m: f32,
    wall_m: f32,
    segments: u32,
) -> Result<TriangleMesh, PrimitiveError> {
    positive("bottom_radius_m", bottom_radius_m)?;
    positive("top_radius_m", top_radius_m)?;
    positive("height_m", height_m)?;
    positive("wall_m", wall_m)?;
    less_than("wall_m", wall_m, "bottom_radius_m", bottom_radius_m)?;
    less_than("wall_m", wall_m, "top_radius_m", top_radius_m)?;
    less_than("wall_m", wall_m, "height_m", height_m)?;
    let outer_at_floor = bottom_radius_m + (top_radius_m - bottom_radius_m) * wall_m / height_m;
    revolved(
        &[
            (0.0, 0.0),
            (bottom_radius_m, 0.0),
            (top_radius_m, height_m),
            (top_radius_m - wall_m, height_m),
            (outer_at_floor - wall_m, wall_m),
            (0.0, wall_m),
        ],
        segments,
    )
}

/// Appends `other`'s vertices and triangles to `mesh` (colours are dropped unless both have
/// them).
fn append(mesh: &mut TriangleMesh, other: &TriangleMesh) {
    let offset = mesh.vertices.len() as u32;
    mesh.vertices.extend_from_slice(&other.vertices);
    mesh.triangles
        .extend(other.triangles.iter().map(|t| t.map(|i| i + offset)));
    mesh.colors = match (mesh.colors.take(), &other.colors) {
        (Some(mut a), Some(b)) => {
            a.extend_from_slice(b);
            Some(a)
        }
        _ => None,
    };
}

/// Volume, centre of mass (uniform density) and bounds of a mesh, by the divergence theorem.
///
/// Each triangle `(a, b, c)` with the origin `o` spans a tetrahedron of signed volume
/// `a · (b × c) / 6` and centroid `(a + b + c) / 4`; over a closed, outward-facing surface
/// the signed volumes add up to the enclosed volume and the volume-weighted centroids to its
/// centre of mass, wherever the origin is. Sums are in `f64`.
///
/// * Inward-facing (clockwise) triangles give a negative volume; the centre of mass is still
///   right.
/// * An **open** mesh gets the volume of the surface closed by a cone from the origin to each
///   hole's rim. In the object frame the origin is the centre of the bottom, so a hole lying
///   in the bottom plane — the missing underside of a scanned object — counts as if capped
///   flat; holes elsewhere make the result depend on where the origin is.
/// * When the volume is zero (no triangles, a flat sheet) the centre of mass is the centre of
///   the bounding box.
///
/// Triangles that index past `vertices` are skipped.
pub fn mesh_properties(mesh: &TriangleMesh) -> MeshProperties {
    let (bbox_min, bbox_max) = mesh.bounding_box().unwrap_or(([0.0; 3], [0.0; 3]));
    let point = |i: u32| mesh.vertices.get(i as usize).map(|p| p.map(f64::from));
    let mut volume = 0.0f64;
    let mut moment = [0.0f64; 3];
    for t in &mesh.triangles {
        let (Some(a), Some(b), Some(c)) = (point(t[0]), point(t[1]), point(t[2])) else {
            continue;
        };
        let six_v = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]);
        volume += six_v / 6.0;
        for k in 0..3 {
            moment[k] += six_v / 6.0 * (a[k] + b[k] + c[k]) / 4.0;
        }
    }
    let center_of_mass_m = if volume != 0.0 && volume.is_finite() {
        moment.map(|m| (m / volume) as f32)
    } else {
        [0, 1, 2].map(|k| (bbox_min[k] + bbox_max[k]) / 2.0)
    };
    MeshProperties {
        volume_m3: volume as f32,
        center_of_mass_m,
        bbox_min,
        bbox_max,
    }
}

/// Brings a mesh into the object frame: rotates it by `rpy_rad` (roll, pitch, yaw about the
/// fixed x, y, z axes, `R = Rz·Ry·Rx`, as for poses), scales it by `scale`, then shifts it so
/// that the footprint is centred on the origin and the lowest point is at `z = 0`.
///
/// The rotation is for files whose up axis is not `+z`: the Stanford bunny (`+y` up) needs
/// `[π/2, 0, 0]`. Triangles and colours are kept. Refuses a mesh without triangles, with a
/// non-finite vertex, a non-finite rotation or a scale that is not positive (a negative
/// scale would mirror the mesh and turn its normals inwards).
pub fn normalize_to_object_frame(
    mut mesh: TriangleMesh,
    rpy_rad: [f32; 3],
    scale: f32,
) -> Result<TriangleMesh, PrimitiveError> {
    positive("scale", scale)?;
    if !rpy_rad.iter().all(|a| a.is_finite()) {
        return Err(PrimitiveError::new("rpy_rad", rpy_rad, "must be finite"));
    }
    if mesh.triangles.is_empty() {
        return Err(PrimitiveError::new(
            "mesh",
            format_args!("{} vertices, 0 triangles", mesh.vertices.len()),
            "has no triangles",
        ));
    }
    if let Some((i, v)) = mesh
        .vertices
        .iter()
        .enumerate()
        .find(|(_, v)| !v.iter().all(|c| c.is_finite()))
    {
        return Err(PrimitiveError::new(
            &format!("vertices[{i}]"),
            v,
            "must be finite",
        ));
    }
    let rotation = UnitQuaternion::from_euler_angles(rpy_rad[0], rpy_rad[1], rpy_rad[2]);
    for v in &mut mesh.vertices {
        let p = rotation * Vector3::from(*v) * scale;
        *v = [p.x, p.y, p.z];
    }
    if let Some((lo, hi)) = mesh.bounding_box() {
        let shift = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, lo[2]];
        for v in &mut mesh.vertices {
            for k in 0..3 {
                v[k] -= shift[k];
            }
        }
    }
    Ok(mesh)
}

/// Whether every edge is shared by exactly two triangles that run along it in opposite
/// directions: the mesh is a closed, consistently oriented surface (it may still be inside
/// out; see the sign of [`MeshProperties::volume_m3`]). Vertices are compared by index, so
/// a mesh whose seams duplicate vertices (as many files do) is reported open.
pub fn is_closed(mesh: &TriangleMesh) -> bool {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *directed.entry((a, b)).or_default() += 1;
        }
    }
    !directed.is_empty()
        && directed
            .iter()
            .all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Area factor of a regular `n`-gon inscribed in the unit circle (π in the limit).
    fn polygon(n: u32) -> f64 {
        f64::from(n) / 2.0 * (TAU / f64::from(n)).sin()
    }

    fn assert_close(got: f32, want: f64, rel: f64, what: &str) {
        assert!(
            (f64::from(got) - want).abs() <= rel * want.abs(),
            "{what}: got {got}, want {want}"
        );
    }

    fn assert_solid(mesh: &TriangleMesh, what: &str) -> MeshProperties {
        mesh.validate().unwrap();
        assert!(is_closed(mesh), "{what} is not closed");
        let p = mesh_properties(mesh);
        assert!(
            p.volume_m3 > 0.0,
            "{what}: volume {} (inward normals?)",
            p.volume_m3
        );
        assert_eq!(p.bbox_min[2], 0.0, "{what} does not stand on z = 0");
        p
    }

    #[test]
    fn box_volume_bounds_and_centre() {
        let b = box_mesh([0.1, 0.2, 0.3]).unwrap();
        let p = assert_solid(&b, "box");
        assert_close(p.volume_m3, 0.006, 1e-6, "box volume");
        assert_eq!(p.bbox_min, [-0.05, -0.1, 0.0]);
        assert_eq!(p.bbox_max, [0.05, 0.1, 0.3]);
        let c = p.center_of_mass_m;
        assert!(
            c[0].abs() < 1e-7 && c[1].abs() < 1e-7 && (c[2] - 0.15).abs() < 1e-6,
            "{c:?}"
        );
        // Every triangle faces away from the centre.
        for t in &b.triangles {
            let [a, bb, cc] = t.map(|i| Vector3::from(b.vertices[i as usize]));
            let n = (bb - a).cross(&(cc - a));
            assert!(n.dot(&(a - Vector3::new(0.0, 0.0, 0.15))) > 0.0, "{t:?}");
        }
    }

    #[test]
    fn cylinder_volume_is_the_inscribed_prism() {
        let (r, h, n) = (0.033f32, 0.1f32, 48);
        let c = cylinder(r, h, n).unwrap();
        let p = assert_solid(&c, "cylinder");
        let want = polygon(n) * f64::from(r).powi(2) * f64::from(h);
        assert_close(p.volume_m3, want, 1e-5, "cylinder volume");
        // Within 0.3 % of the true cylinder at 48 segments.
        assert_close(
            p.volume_m3,
            PI * f64::from(r).powi(2) * f64::from(h),
            3e-3,
            "π r² h",
        );
        assert_close(p.center_of_mass_m[2], 0.05, 1e-5, "centre height");
        assert_close(p.bbox_max[0], f64::from(r), 1e-6, "radius");
        assert_eq!(c.triangles.len(), 4 * n as usize);
    }

    #[test]
    fn hollow_cup_volume_is_outer_minus_cavity() {
        let (r, h, w, n) = (0.04f32, 0.09f32, 0.004f32, 64);
        let cup_mesh = cup(r, h, w, false, n).unwrap();
        let p = assert_solid(&cup_mesh, "cup");
        let (r, h, w) = (f64::from(r), f64::from(h), f64::from(w));
        let want = polygon(n) * (r * r * h - (r - w).powi(2) * (h - w));
        assert_close(p.volume_m3, want, 1e-4, "cup volume");
        // Mostly wall: far less than the full cylinder; the floor pulls the centre of mass
        // below half the height (3.8 cm of 9 cm here).
        assert!(f64::from(p.volume_m3) < 0.25 * PI * r * r * h);
        assert!(p.center_of_mass_m[2] < 0.045 && p.center_of_mass_m[2] > 0.03);
    }

    #[test]
    fn handle_adds_a_closed_bar_on_the_plus_x_side() {
        let plain = mesh_properties(&cup(0.04, 0.09, 0.004, false, 48).unwrap());
        let mug = cup(0.04, 0.09, 0.004, true, 48).unwrap();
        let p = assert_solid(&mug, "cup with handle");
        // A half torus of ring 0.3 h and bar 0.05 h: π·bar² · π·ring ≈ 5.4 cm³.
        let (bar, ring) = (0.05 * 0.09f64, 0.3 * 0.09f64);
        let bar_volume = PI * bar * bar * PI * ring;
        let added = f64::from(p.volume_m3 - plain.volume_m3);
        assert!(
            added > 0.8 * bar_volume && added < 1.1 * bar_volume,
            "added {added}, half torus {bar_volume}"
        );
        assert!(
            p.bbox_max[0] > 0.04 + 0.02,
            "handle sticks out: {:?}",
            p.bbox_max
        );
        assert!(
            (p.bbox_min[0] + plain.bbox_max[0]).abs() < 1e-6,
            "nothing on the −x side"
        );
        assert!(p.bbox_max[2] <= 0.09, "handle below the rim");
        assert!(p.center_of_mass_m[0] > 0.0);
    }

    #[test]
    fn paper_cup_volume_is_a_difference_of_frustums() {
        let (rb, rt, h, w, n) = (0.025f32, 0.04f32, 0.09f32, 0.0005f32, 64);
        let m = paper_cup(rb, rt, h, w, n).unwrap();
        let p = assert_solid(&m, "paper cup");
        let frustum = |a: f64, b: f64, h: f64| polygon(n) * h / 3.0 * (a * a + a * b + b * b);
        let (rb, rt, h, w) = (f64::from(rb), f64::from(rt), f64::from(h), f64::from(w));
        let floor_outer = rb + (rt - rb) * w / h;
        let want = frustum(rb, rt, h) - frustum(floor_outer - w, rt - w, h - w);
        assert_close(p.volume_m3, want, 2e-3, "paper cup volume");
        assert_close(p.bbox_max[0], rt, 1e-6, "top radius");
    }

    #[test]
    fn bottle_is_closed_and_narrows_to_the_neck() {
        let b = bottle(0.035, 0.2, 0.012, 0.04, 32).unwrap();
        let p = assert_solid(&b, "bottle");
        assert_close(p.bbox_max[2], 0.2, 1e-6, "height");
        // Between a cylinder of the neck radius and one of the body radius.
        let inscribed = |r: f64| polygon(32) * r * r * 0.2;
        let v = f64::from(p.volume_m3);
        assert!(v > inscribed(0.012) && v < inscribed(0.035), "{v}");
        // Vertices at the top are within the neck radius.
        for v in b.vertices.iter().filter(|v| v[2] > 0.161) {
            assert!(v[0].hypot(v[1]) <= 0.012 + 1e-6, "{v:?}");
        }
    }

    #[test]
    fn clockwise_profile_and_bad_arguments_are_refused_by_name() {
        let err = revolved(&[(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)], 8).unwrap_err();
        assert_eq!(err.parameter, "profile");
        assert!(err.reason.contains("counter-clockwise"), "{err}");
        let err = revolved(&[(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.0, 2.0)], 8).unwrap_err();
        assert_eq!(err.parameter, "profile[1]");
        assert_eq!(
            cylinder(-0.1, 0.1, 16).unwrap_err().to_string(),
            "radius_m = -0.1: must be positive and finite"
        );
        assert_eq!(
            cylinder(0.1, f32::NAN, 16).unwrap_err().parameter,
            "height_m"
        );
        assert_eq!(
            cylinder(0.1, 0.1, 2).unwrap_err().to_string(),
            "segments = 2: must be in [3, 4096]"
        );
        assert_eq!(
            cup(0.04, 0.1, 0.05, false, 16).unwrap_err().to_string(),
            "wall_m = 0.05: must be less than outer_radius_m (0.04)"
        );
        assert_eq!(
            bottle(0.03, 0.2, 0.04, 0.05, 16).unwrap_err().parameter,
            "neck_radius_m"
        );
        assert_eq!(
            paper_cup(0.03, 0.04, 0.1, 0.0, 16).unwrap_err().parameter,
            "wall_m"
        );
        let err = box_mesh([0.1, 0.0, 0.1]).unwrap_err().to_string();
        assert_eq!(
            err,
            "size_m = [0.1, 0.0, 0.1]: every side must be positive and finite"
        );
        assert!(
            cup(0.04, 0.1, 0.0001, true, 3).is_err(),
            "handle cannot be anchored"
        );
    }

    #[test]
    fn properties_of_an_open_mesh_cap_bottom_holes_at_the_origin() {
        // A cylinder without its bottom cap, standing on z = 0: the cone from the origin to
        // the missing cap is flat, so the volume is still the full one.
        let mut c = cylinder(0.05, 0.1, 32).unwrap();
        let full = mesh_properties(&c).volume_m3;
        c.triangles.retain(|t| !t.contains(&0));
        assert!(!is_closed(&c));
        let open = mesh_properties(&c).volume_m3;
        assert!((open - full).abs() < 1e-9, "{open} vs {full}");
        // An empty mesh: zero volume, centre of the (empty) box.
        let p = mesh_properties(&TriangleMesh::default());
        assert_eq!(p.volume_m3, 0.0);
        assert_eq!(p.center_of_mass_m, [0.0; 3]);
    }

    #[test]
    fn inverted_mesh_has_negative_volume() {
        let mut b = box_mesh([1.0, 1.0, 1.0]).unwrap();
        for t in &mut b.triangles {
            t.swap(1, 2);
        }
        assert!(is_closed(&b));
        let p = mesh_properties(&b);
        assert!((p.volume_m3 + 1.0).abs() < 1e-6);
        assert!((p.center_of_mass_m[2] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn normalisation_turns_y_up_into_z_up_and_sits_on_the_origin() {
        // A "+y up" box: 0.1 wide (x), 0.3 tall (y), 0.2 deep (z), floating off-centre.
        let mut b = box_mesh([0.1, 0.3, 0.2]).unwrap();
        for v in &mut b.vertices {
            v[0] += 1.0;
            v[1] += 0.15 + 2.0;
            v[2] -= 0.1 + 3.0;
        }
        let before = mesh_properties(&b).volume_m3;
        let n = normalize_to_object_frame(b, [std::f32::consts::FRAC_PI_2, 0.0, 0.0], 2.0).unwrap();
        let p = mesh_properties(&n);
        for k in 0..2 {
            assert!((p.bbox_min[k] + p.bbox_max[k]).abs() < 1e-5, "{p:?}");
        }
        assert_eq!(p.bbox_min[2], 0.0);
        assert!(
            (p.bbox_max[2] - 0.6).abs() < 1e-5,
            "y became z, scaled ×2: {p:?}"
        );
        assert!((p.bbox_max[1] - p.bbox_min[1] - 0.4).abs() < 1e-5, "{p:?}");
        assert!(
            (p.volume_m3 - 8.0 * before).abs() < 1e-5,
            "rotation keeps orientation"
        );
        assert!(is_closed(&n));

        let err = normalize_to_object_frame(box_mesh([1.0; 3]).unwrap(), [0.0; 3], -1.0);
        assert_eq!(err.unwrap_err().parameter, "scale");
        let mut nan = box_mesh([1.0; 3]).unwrap();
        nan.vertices[3][1] = f32::NAN;
        let err = normalize_to_object_frame(nan, [0.0; 3], 1.0).unwrap_err();
        assert_eq!(err.parameter, "vertices[3]");
        let err = normalize_to_object_frame(TriangleMesh::default(), [0.0; 3], 1.0).unwrap_err();
        assert!(err.reason.contains("no triangles"), "{err}");
    }

    #[test]
    fn oversize_revolutions_are_refused() {
        let profile: Vec<(f32, f32)> = std::iter::once((0.0, 0.0))
            .chain((1..400).map(|i| (0.1, i as f32 * 0.001)))
            .chain(std::iter::once((0.0, 0.5)))
            .collect();
        let err = revolved(&profile, 4096).unwrap_err();
        assert!(err.reason.contains("more than the limit"), "{err}");
    }
}
