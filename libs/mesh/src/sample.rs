//! Points on a mesh's surface: uniform by area (seeded), and the part of it a camera sees.

use cloud_io::TriangleMesh;
use parry3d::math::Vector;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::TriMesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::MeshError;

/// `n` points uniformly distributed over the surface by area (ChaCha8 seeded with `seed`:
/// the same points on every platform). Fails for a mesh without area.
pub fn sample_uniform(
    mesh: &TriangleMesh,
    n: usize,
    seed: u64,
    what: &str,
) -> Result<Vec<[f32; 3]>, MeshError> {
    Ok(sample_with_triangles(mesh, n, seed, what)?
        .into_iter()
        .map(|(p, _)| p)
        .collect())
}

/// [`sample_uniform`] with the index of the triangle each point lies on.
pub fn sample_with_triangles(
    mesh: &TriangleMesh,
    n: usize,
    seed: u64,
    what: &str,
) -> Result<Vec<([f32; 3], u32)>, MeshError> {
    validate(mesh, what)?;
    let mut cumulative = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0f64;
    for t in &mesh.triangles {
        total += crate::topology::twice_area(mesh, t);
        cumulative.push(total);
    }
    if total.is_nan() || total <= 0.0 {
        return Err(MeshError::DegenerateMesh {
            what: what.to_owned(),
            reason: format!("its {} triangles have no area", mesh.triangles.len()),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let u = rng.random::<f64>() * total;
        let f = cumulative
            .partition_point(|&c| c <= u)
            .min(mesh.triangles.len() - 1);
        let [a, b, c] = mesh.triangles[f].map(|i| mesh.vertices[i as usize].map(f64::from));
        let (r1, r2) = (rng.random::<f64>().sqrt(), rng.random::<f64>());
        let (wa, wb, wc) = (1.0 - r1, r1 * (1.0 - r2), r1 * r2);
        out.push((
            std::array::from_fn(|k| (wa * a[k] + wb * b[k] + wc * c[k]) as f32),
            f as u32,
        ));
    }
    Ok(out)
}

/// Checks a mesh is usable for sampling and distances: triangles, finite vertices.
pub(crate) fn validate(mesh: &TriangleMesh, what: &str) -> Result<(), MeshError> {
    let bad = |reason: String| MeshError::DegenerateMesh {
        what: what.to_owned(),
        reason,
    };
    if mesh.triangles.is_empty() {
        return Err(bad(format!(
            "no triangles ({} vertices)",
            mesh.vertices.len()
        )));
    }
    if let Some(i) = mesh
        .vertices
        .iter()
        .position(|v| !v.iter().all(|x| x.is_finite()))
    {
        return Err(bad(format!(
            "vertex {i} is not finite: {:?}",
            mesh.vertices[i]
        )));
    }
    mesh.validate().map_err(|e| bad(e.to_string()))
}

/// A parry3d triangle mesh of `mesh` (for distances and ray casts).
pub(crate) fn trimesh(mesh: &TriangleMesh, what: &str) -> Result<TriMesh, MeshError> {
    validate(mesh, what)?;
    let vertices = mesh
        .vertices
        .iter()
        .map(|v| Vector::new(v[0], v[1], v[2]))
        .collect();
    TriMesh::new(vertices, mesh.triangles.clone()).map_err(|e| MeshError::DegenerateMesh {
        what: what.to_owned(),
        reason: e.to_string(),
    })
}

/// What a scanner sees of a mesh: `n` area-uniform samples, kept when at least one of the
/// `viewpoints` (m) sees them (the ray from the viewpoint reaches the sample before any other
/// triangle, within 0.5 mm) and the surface faces it. The samples keep the triangle they lie
/// on, so the caller can drop e.g. the bottom.
pub fn sample_visible(
    mesh: &TriangleMesh,
    viewpoints: &[[f32; 3]],
    n: usize,
    seed: u64,
    what: &str,
) -> Result<Vec<[f32; 3]>, MeshError> {
    let tm = trimesh(mesh, what)?;
    let samples = sample_with_triangles(mesh, n, seed, what)?;
    let mut out = Vec::new();
    for (p, f) in samples {
        let [a, b, c] = mesh.triangles[f as usize].map(|i| mesh.vertices[i as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let normal = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let seen = viewpoints.iter().any(|eye| {
            let d = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if len <= 0.0 || normal[0] * d[0] + normal[1] * d[1] + normal[2] * d[2] >= 0.0 {
                return false;
            }
            let dir = Vector::new(d[0] / len, d[1] / len, d[2] / len);
            let ray = Ray::new(Vector::new(eye[0], eye[1], eye[2]), dir);
            match tm.cast_local_ray(&ray, len + 0.01, false) {
                Some(toi) => toi >= len - 0.0005,
                None => true,
            }
        });
        if seen {
            out.push(p);
        }
    }
    Ok(out)
}

/// `count` viewpoints on a ring around `center`, `distance` (m) away, `elevation_deg` above
/// the horizontal, evenly spaced in azimuth starting at `azimuth_deg`: the views of an
/// object turned on a turntable in front of a fixed camera.
pub fn ring_viewpoints(
    center: [f32; 3],
    distance: f32,
    elevation_deg: f32,
    count: usize,
    azimuth_deg: f32,
) -> Vec<[f32; 3]> {
    let el = elevation_deg.to_radians();
    (0..count)
        .map(|k| {
            let az = azimuth_deg.to_radians() + k as f32 * std::f32::consts::TAU / count as f32;
            [
                center[0] + distance * el.cos() * az.cos(),
                center[1] + distance * el.cos() * az.sin(),
                center[2] + distance * el.sin(),
            ]
        })
        .collect()
}

/// The points with isotropic Gaussian noise of standard deviation `sigma` (m) on every
/// coordinate (Box–Muller on ChaCha8 seeded with `seed`).
pub fn jitter(points: &[[f32; 3]], sigma: f32, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut gauss = move || {
        let u1 = 1.0 - rng.random::<f64>();
        let u2 = rng.random::<f64>();
        ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
    };
    points
        .iter()
        .map(|p| p.map(|x| x + sigma * gauss()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    #[test]
    fn samples_lie_on_the_surface_and_repeat_with_the_seed() {
        let cube = shapes::cuboid([0.0, 0.0, 0.05], [0.1, 0.1, 0.1]);
        let a = sample_uniform(&cube, 1000, 7, "cube").unwrap();
        let b = sample_uniform(&cube, 1000, 7, "cube").unwrap();
        assert_eq!(a, b);
        for p in &a {
            let out = (0..3)
                .map(|k| (p[k] - [0.0, 0.0, 0.05][k]).abs())
                .fold(0f32, f32::max);
            assert!((out - 0.05).abs() < 1e-6, "{p:?}");
        }
        // Area-uniform: each of the six faces gets about a sixth.
        let top = a.iter().filter(|p| p[2] > 0.0999).count();
        assert!((120..220).contains(&top), "{top}");
    }

    #[test]
    fn jitter_has_the_requested_spread() {
        let p = jitter(&vec![[0.0; 3]; 20_000], 0.001, 3);
        let all: Vec<f32> = p.iter().flatten().copied().collect();
        let mean = all.iter().sum::<f32>() / all.len() as f32;
        let sd = (all.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / all.len() as f32).sqrt();
        assert!(
            mean.abs() < 3e-5 && (sd - 0.001).abs() < 3e-5,
            "{mean} {sd}"
        );
        assert_eq!(p, jitter(&vec![[0.0; 3]; 20_000], 0.001, 3));
        let ring = ring_viewpoints([0.0, 0.0, 1.0], 2.0, 30.0, 4, 0.0);
        assert!((ring[1][1] - 3f32.sqrt()).abs() < 1e-5 && (ring[1][2] - 2.0).abs() < 1e-5);
    }

    #[test]
    fn a_camera_above_sees_only_the_top() {
        let cube = shapes::cuboid([0.0, 0.0, 0.05], [0.1, 0.1, 0.1]);
        let seen = sample_visible(&cube, &[[0.0, 0.0, 1.0]], 3000, 1, "cube").unwrap();
        assert!(!seen.is_empty());
        assert!(
            seen.iter().all(|p| p[2] > 0.0999),
            "{:?}",
            seen.iter().find(|p| p[2] <= 0.0999)
        );
        let empty = TriangleMesh::default();
        let err = sample_uniform(&empty, 10, 1, "truth mesh").unwrap_err();
        assert_eq!(
            err.to_string(),
            "truth mesh: degenerate mesh: no triangles (0 vertices)"
        );
    }
}
