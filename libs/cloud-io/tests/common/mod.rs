//! Helpers shared by the integration tests.
#![allow(dead_code)] // each test binary uses a different subset

use std::path::{Path, PathBuf};

use cloud_io::{PointCloud, Viewpoint};
use shared_types::PointXYZRGB;

/// `/work/shared/data` seen from this crate (`libs/cloud-io` → `../../../shared/data`),
/// or `AUTODIDACT_DATA_DIR`.
pub fn data_dir() -> PathBuf {
    match std::env::var_os("AUTODIDACT_DATA_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    }
}

/// The data file `rel`, or `None` (after saying so) when it is not there.
pub fn data_file(rel: &str) -> Option<PathBuf> {
    let path = data_dir().join(rel);
    if path.is_file() {
        Some(path)
    } else {
        eprintln!(
            "skipping: {} not found, set AUTODIDACT_DATA_DIR",
            path.display()
        );
        None
    }
}

/// A fresh, empty directory for one test; removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(test: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("autodidact-cloud-io-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        Self(dir)
    }

    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Deterministic pseudo-random numbers (xorshift64*), so tests need no RNG crate.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub fn next_u32(&mut self) -> u32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 32) as u32
    }

    /// A float with all mantissa bits in use, in roughly ±4 m.
    pub fn coord(&mut self) -> f32 {
        (self.next_u32() as f32 / u32::MAX as f32 - 0.5) * 8.0
    }
}

/// A `width × height` cloud with full-precision coordinates, every 7th point NaN, colours
/// that include alpha bytes and NaN float bit patterns (0xFFxxxxxx), and optional labels.
pub fn sample_cloud(width: u32, height: u32, color: bool, labels: bool, seed: u64) -> PointCloud {
    let mut rng = Rng::new(seed);
    let n = (width * height) as usize;
    let points = (0..n)
        .map(|i| {
            let rgb = match i % 3 {
                0 => 0xFF00_0000 | rng.next_u32() >> 8, // alpha 255: a NaN if seen as f32
                1 => rng.next_u32() >> 8,
                _ => rng.next_u32(),
            };
            if i % 7 == 3 {
                PointXYZRGB {
                    rgb,
                    ..PointXYZRGB::INVALID
                }
            } else {
                PointXYZRGB::new(rng.coord(), rng.coord(), rng.coord().abs(), rgb)
            }
        })
        .collect();
    let mut cloud = if height == 1 {
        PointCloud::unorganized(points)
    } else {
        PointCloud::organized(width, height, points).unwrap()
    };
    cloud.has_color = color;
    if !color {
        cloud.points.iter_mut().for_each(|p| p.rgb = 0);
    }
    if labels {
        cloud.labels = Some((0..n).map(|_| rng.next_u32() % 70).collect());
    }
    cloud.viewpoint = Viewpoint {
        translation: [0.5, -1.25, 2.0],
        quaternion: [0.5, 0.5, -0.5, 0.5],
    };
    cloud
}

/// Asserts two clouds are bit-identical, with a useful message if not.
pub fn assert_same(a: &PointCloud, b: &PointCloud, what: &str) {
    assert_eq!((a.width, a.height), (b.width, b.height), "{what}: size");
    assert_eq!(a.has_color, b.has_color, "{what}: has_color");
    assert_eq!(a.labels, b.labels, "{what}: labels");
    assert_eq!(a.points.len(), b.points.len(), "{what}: point count");
    if let Some(i) = (0..a.points.len()).find(|&i| !a.points[i].bits_eq(&b.points[i])) {
        panic!(
            "{what}: point {i} differs: {:?} vs {:?}",
            a.points[i], b.points[i]
        );
    }
    assert!(
        a.bits_eq(b),
        "{what}: viewpoint {:?} vs {:?}",
        a.viewpoint,
        b.viewpoint
    );
}
