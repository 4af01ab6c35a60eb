//! Types shared by every Autodidact process.
pub mod point;
pub use point::PointXYZRGB;
