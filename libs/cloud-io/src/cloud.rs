//! In-memory point clouds and triangle meshes, as the readers return them and the writers
//! take them.

use shared_types::PointXYZRGB;

use crate::CloudIoError;

/// Source name used in errors about a cloud or mesh that is not tied to a file.
const CLOUD: &str = "point cloud";
const MESH: &str = "mesh";

/// Sensor pose at acquisition (PCD `VIEWPOINT`): translation, then a unit quaternion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewpoint {
    /// `tx ty tz` in metres.
    pub translation: [f32; 3],
    /// `qw qx qy qz`, in the order the PCD header writes them.
    pub quaternion: [f32; 4],
}

impl Viewpoint {
    /// No translation, no rotation (PCL's default `VIEWPOINT 0 0 0 1 0 0 0`).
    pub const IDENTITY: Self = Self {
        translation: [0.0; 3],
        quaternion: [1.0, 0.0, 0.0, 0.0],
    };

    fn bits_eq(&self, other: &Self) -> bool {
        let a = self.translation.iter().chain(&self.quaternion);
        let b = other.translation.iter().chain(&other.quaternion);
        a.zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }
}

impl Default for Viewpoint {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// A point cloud, organized (an image-like `width × height` grid, NaN where a pixel has no
/// depth) or unorganized (`height == 1`).
///
/// The fields are public; [`validate`](Self::validate) checks that they agree. Every reader
/// returns a cloud that passes it, and every writer checks it first.
#[derive(Debug, Clone)]
pub struct PointCloud {
    /// Organized: image width. Unorganized: number of points.
    pub width: u32,
    /// Image height; 1 means unorganized.
    pub height: u32,
    /// Row-major; invalid pixels keep their slot (NaN position).
    pub points: Vec<PointXYZRGB>,
    /// Per-point label (PCD `label` field, as in the mOSD data), if the file had one.
    pub labels: Option<Vec<u32>>,
    /// Whether `rgb` carries colour (the file had an `rgb`/`rgba` field, or red/green/blue
    /// properties). Writers only write colour when this is set.
    pub has_color: bool,
    /// Sensor pose at acquisition.
    pub viewpoint: Viewpoint,
}

impl PointCloud {
    /// An unorganized cloud (`height == 1`) with colour and no labels.
    ///
    /// # Panics
    /// If there are more than `u32::MAX` points (64 GiB of points), which no file format
    /// here can describe.
    pub fn unorganized(points: Vec<PointXYZRGB>) -> Self {
        let width = u32::try_from(points.len()).expect("more than u32::MAX points in a cloud");
        Self {
            width,
            height: 1,
            points,
            labels: None,
            has_color: true,
            viewpoint: Viewpoint::IDENTITY,
        }
    }

    /// An organized `width × height` cloud with colour and no labels; `points` is row-major
    /// and must hold exactly `width * height` points.
    pub fn organized(
        width: u32,
        height: u32,
        points: Vec<PointXYZRGB>,
    ) -> Result<Self, CloudIoError> {
        let cloud = Self {
            width,
            height,
            points,
            labels: None,
            has_color: true,
            viewpoint: Viewpoint::IDENTITY,
        };
        cloud.validate()?;
        Ok(cloud)
    }

    /// Attaches one label per point.
    pub fn with_labels(mut self, labels: Vec<u32>) -> Result<Self, CloudIoError> {
        self.labels = Some(labels);
        self.validate()?;
        Ok(self)
    }

    /// True for an image-like grid (`height > 1`), as PCL's `isOrganized()`.
    pub fn is_organized(&self) -> bool {
        self.height > 1
    }

    /// Number of points, invalid (NaN) ones included.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Number of points whose x, y and z are all finite.
    pub fn finite_count(&self) -> usize {
        self.points.iter().filter(|p| p.is_finite()).count()
    }

    /// The point at `column`, `row` of an organized cloud (or at index `column` of an
    /// unorganized one, `row == 0`).
    pub fn at(&self, column: u32, row: u32) -> Option<&PointXYZRGB> {
        if column >= self.width || row >= self.height {
            return None;
        }
        let index = row as usize * self.width as usize + column as usize;
        self.points.get(index)
    }

    /// Checks that `points.len() == width * height` and that labels, if any, has one entry
    /// per point.
    pub fn validate(&self) -> Result<(), CloudIoError> {
        let expected = u64::from(self.width) * u64::from(self.height);
        if self.points.len() as u64 != expected {
            return Err(CloudIoError::invalid(
                CLOUD,
                format!(
                    "{} points but width × height = {} × {} = {expected}",
                    self.points.len(),
                    self.width,
                    self.height
                ),
            ));
        }
        if let Some(labels) = &self.labels
            && labels.len() != self.points.len()
        {
            return Err(CloudIoError::invalid(
                CLOUD,
                format!(
                    "{} labels but the cloud has {} points",
                    labels.len(),
                    self.points.len()
                ),
            ));
        }
        Ok(())
    }

    /// Bitwise equality of everything (points with [`PointXYZRGB::bits_eq`], so NaN pixels
    /// compare equal): the check for a lossless file round trip.
    pub fn bits_eq(&self, other: &Self) -> bool {
        self.width == other.width
            && self.height == other.height
            && self.has_color == other.has_color
            && self.labels == other.labels
            && self.viewpoint.bits_eq(&other.viewpoint)
            && self.points.len() == other.points.len()
            && self
                .points
                .iter()
                .zip(&other.points)
                .all(|(a, b)| a.bits_eq(b))
    }
}

/// A triangle mesh: shared vertices, triangles as vertex indices.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriangleMesh {
    /// Positions in the file's units (metres for the project's data).
    pub vertices: Vec<[f32; 3]>,
    /// Counter-clockwise as in the file; every index `< vertices.len()`.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex colour packed `0x00RRGGBB`, if the file had vertex colours.
    pub colors: Option<Vec<u32>>,
}

impl TriangleMesh {
    /// A mesh without colours; fails if a triangle indexes past `vertices`.
    pub fn new(vertices: Vec<[f32; 3]>, triangles: Vec<[u32; 3]>) -> Result<Self, CloudIoError> {
        let mesh = Self {
            vertices,
            triangles,
            colors: None,
        };
        mesh.validate()?;
        Ok(mesh)
    }

    /// Checks every triangle index `< vertices.len()` and one colour per vertex.
    pub fn validate(&self) -> Result<(), CloudIoError> {
        let n = self.vertices.len();
        for (face, triangle) in self.triangles.iter().enumerate() {
            if let Some(&index) = triangle.iter().find(|&&i| i as usize >= n) {
                return Err(CloudIoError::invalid(
                    MESH,
                    format!("triangle {face}: vertex index {index} out of range ({n} vertices)"),
                ));
            }
        }
        if let Some(colors) = &self.colors
            && colors.len() != n
        {
            return Err(CloudIoError::invalid(
                MESH,
                format!("{} colours but the mesh has {n} vertices", colors.len()),
            ));
        }
        Ok(())
    }

    /// Axis-aligned bounds `(min, max)` of the vertices, `None` without vertices.
    pub fn bounding_box(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.vertices.first()?;
        Some(
            self.vertices
                .iter()
                .fold((first, first), |(mut lo, mut hi), v| {
                    for k in 0..3 {
                        lo[k] = lo[k].min(v[k]);
                        hi[k] = hi[k].max(v[k]);
                    }
                    (lo, hi)
                }),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f32) -> PointXYZRGB {
        PointXYZRGB::new(x, 0.0, 0.0, 0)
    }

    #[test]
    fn organized_checks_the_point_count() {
        assert!(PointCloud::organized(2, 2, vec![p(0.0); 4]).is_ok());
        let err = PointCloud::organized(2, 3, vec![p(0.0); 4]).unwrap_err();
        assert!(
            err.to_string()
                .contains("4 points but width × height = 2 × 3 = 6"),
            "{err}"
        );
    }

    #[test]
    fn labels_must_match_points() {
        let cloud = PointCloud::unorganized(vec![p(1.0); 3]);
        assert!(!cloud.is_organized());
        assert_eq!(cloud.len(), 3);
        let err = cloud.clone().with_labels(vec![1, 2]).unwrap_err();
        assert!(
            err.to_string()
                .contains("2 labels but the cloud has 3 points"),
            "{err}"
        );
        assert!(cloud.with_labels(vec![1, 2, 3]).is_ok());
    }

    #[test]
    fn at_indexes_row_major() {
        let cloud = PointCloud::organized(3, 2, (0..6).map(|i| p(i as f32)).collect()).unwrap();
        assert!(cloud.is_organized());
        assert_eq!(cloud.at(1, 1).unwrap().x, 4.0);
        assert!(cloud.at(3, 0).is_none());
        assert!(cloud.at(0, 2).is_none());
    }

    #[test]
    fn bits_eq_sees_nan_as_equal() {
        let a = PointCloud::unorganized(vec![PointXYZRGB::INVALID, p(2.0)]);
        assert!(a.bits_eq(&a.clone()));
        let mut b = a.clone();
        b.points[1].x = 2.5;
        assert!(!a.bits_eq(&b));
        assert_eq!(a.finite_count(), 1);
    }

    #[test]
    fn mesh_validation_names_the_triangle() {
        let err = TriangleMesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 2], [0, 1, 3]]).unwrap_err();
        assert!(
            err.to_string()
                .contains("triangle 1: vertex index 3 out of range (3 vertices)")
        );
        let mesh = TriangleMesh::new(vec![[0.0, -1.0, 2.0], [1.0, 1.0, 0.0]], vec![]).unwrap();
        assert_eq!(
            mesh.bounding_box(),
            Some(([0.0, -1.0, 0.0], [1.0, 1.0, 2.0]))
        );
    }
}
