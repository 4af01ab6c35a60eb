//! Clouds sampled from meshes, with seeded Gaussian noise.

#![allow(dead_code)]

use cloud_io::TriangleMesh;
use mesh::sample;
use nalgebra::Point3;

/// Adds isotropic Gaussian noise of `sigma` (m) to every coordinate.
pub fn noisy(points: &[[f32; 3]], sigma: f32, seed: u64) -> Vec<Point3<f32>> {
    sample::jitter(points, sigma, seed)
        .into_iter()
        .map(Point3::from)
        .collect()
}
/// `n` area-uniform samples of the whole surface.
pub fn all_around(mesh: &TriangleMesh, n: usize, seed: u64) -> Vec<[f32; 3]> {
    sample::sample_uniform(mesh, n, seed, "test mesh").unwrap()
}

/// `n` area-uniform samples without the bottom face (points within 0.5 mm of the lowest
/// vertex and on a downward-facing triangle are dropped): the object stood on a table.
pub fn open_bottom(mesh: &TriangleMesh, n: usize, seed: u64) -> Vec<[f32; 3]> {
    let (lo, _) = mesh.bounding_box().unwrap();
    sample::sample_with_triangles(mesh, n, seed, "test mesh")
        .unwrap()
        .into_iter()
        .filter(|(p, f)| {
            let [a, b, c] = mesh.triangles[*f as usize].map(|i| mesh.vertices[i as usize]);
            let nz = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            !(p[2] < lo[2] + 0.0005 && nz < 0.0)
        })
        .map(|(p, _)| p)
        .collect()
}

/// Eight viewpoints on a ring around and above the mesh (45° apart, 35° elevation, at
/// `distance` from the centre of its bounds): what the turntable views see.
pub fn ring_of_views(mesh: &TriangleMesh, distance: f32) -> Vec<[f32; 3]> {
    let (lo, hi) = mesh.bounding_box().unwrap();
    let c = [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a]));
    sample::ring_viewpoints(c, distance, 35.0, 8, 11.5)
}

/// The shared data folder (`../shared/data` beside the workspace, or `AUTODIDACT_DATA_DIR`).
pub fn data_dir() -> std::path::PathBuf {
    match std::env::var_os("AUTODIDACT_DATA_DIR") {
        Some(dir) => dir.into(),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    }
}
