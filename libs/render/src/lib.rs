//! Pictures of each stage for people who would rather look than read: a small software
//! renderer (one thread, no GPU, deterministic: the same scene gives the same bytes).
//!
//! | module | job |
//! |---|---|
//! | [`scene`] | what is drawn, in world coordinates: point splats, triangles, boxes, meshes, lines, axes |
//! | [`camera`] | the view (sensor pose in perspective, three-quarter or top orthographic), framed on what is drawn |
//! | [`raster`] | the z-buffered canvas: splats, Lambert + ambient triangles, lines |
//! | [`colour`] | label palette, height/depth ramp, cloud colours |
//! | [`font`] | a 5 × 7 bitmap font for titles and legends |
//! | [`picture`] | layout (title, captions, legend), rendering into an [`Image`] |
//! | [`png_file`] | PNG out with tEXt captions, and back in |
//!
//! ```
//! use nalgebra::{Isometry3, Point3, Vector3};
//! use render::{Layout, Scene, View};
//! let mut scene = Scene::new();
//! scene.add_points((0..100).map(|i| (Point3::new(i as f32 * 0.01, 0.0, 0.0), render::colour::ramp(i as f32 / 99.0))), 2);
//! scene.add_box(&Isometry3::identity(), &Vector3::new(0.1, 0.1, 0.1), [200, 60, 200], Some([40, 40, 40]));
//! let (image, drawn) = render::render(&scene, &View::Iso, &Layout::new(320, 240, "example"));
//! assert_eq!((image.width, drawn.points, drawn.triangles), (320, 100, 12));
//! let bytes = render::png_file::encode(&image, &[("Title", "example")]).unwrap();
//! assert_eq!(&bytes[1..4], b"PNG");
//! ```

pub mod camera;
pub mod colour;
pub mod font;
pub mod picture;
pub mod png_file;
pub mod raster;
pub mod scene;

use std::path::PathBuf;

pub use camera::{Camera, Rect, View};
pub use colour::Rgb;
pub use picture::{Image, Layout, render};
pub use raster::{Canvas, Drawn};
pub use scene::Scene;

/// Why a picture could not be written or read; names the file.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("{}: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: cannot encode PNG: {reason}", .path.display())]
    Encode { path: PathBuf, reason: String },
    #[error("{}: not a readable PNG: {reason}", .path.display())]
    Decode { path: PathBuf, reason: String },
}
