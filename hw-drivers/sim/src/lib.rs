//! Simulated hardware: a Kinect v1 that renders a real scene, and a world that moves objects.
//!
//! | module | job |
//! |---|---|
//! | [`scene`] | scene files (`config/scenes/*.toml`): table, objects (mesh files or primitives), camera |
//! | [`primitives`] | built-in object meshes: box, cylinder, bottle, cup with handle, paper cup |
//! | [`kinect`] | camera parameters and the Kinect v1 depth error model |
//! | [`rasterize`] | z-buffer rendering of triangles into a depth / label / normal image |
//! | [`render`] | one simulated Kinect frame: visibility, projector shadow, noise → organized cloud |
//! | [`truth`] | a scene rendered at given poses, true labels, true meshes in the base frame |
//! | [`world`] | object poses over time, the gripper, whether a grasp holds, release and fall |

pub mod kinect;
pub mod primitives;
pub mod rasterize;
pub mod render;
pub mod scene;
pub mod truth;
pub mod world;
