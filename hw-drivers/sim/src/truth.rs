//! Ground truth out of the simulator: what a frame shows (rendered with the scene at given
//! object poses, labels per pixel) and the true object meshes in the base frame, so
//! segmentation, tracking and reconstruction can be scored.

use cloud_io::TriangleMesh;
use nalgebra::{Isometry3, Point3};

use crate::render::{KinectSim, RenderItem, SimFrame};
use crate::scene::Scene;

/// Renders `scene` with object `i` at `poses[i]` (base frame); objects without a pose keep
/// their scene pose. The table is label 0, object `i` label `i + 1`.
pub fn render_scene(sensor: &mut KinectSim, scene: &Scene, poses: &[Isometry3<f32>]) -> SimFrame {
    let table = scene.table.mesh();
    let mut items = Vec::with_capacity(scene.objects.len() + 1);
    items.push(RenderItem {
        mesh: &table,
        pose: Isometry3::identity(),
        label: 0,
        color: scene.table.color,
    });
    for (i, object) in scene.objects.iter().enumerate() {
        items.push(RenderItem {
            mesh: &object.mesh,
            pose: poses.get(i).copied().unwrap_or(object.pose),
            label: object.label,
            color: object.color,
        });
    }
    sensor.render(&items)
}

/// Every object's mesh at its pose, in the base frame, merged into one mesh; each vertex
/// coloured with its object's colour.
pub fn objects_in_base(scene: &Scene, poses: &[Isometry3<f32>]) -> TriangleMesh {
    let mut out = TriangleMesh::default();
    let mut colors = Vec::new();
    for (i, object) in scene.objects.iter().enumerate() {
        let pose = poses.get(i).copied().unwrap_or(object.pose);
        let base = out.vertices.len() as u32;
        out.vertices.extend(object.mesh.vertices.iter().map(|v| {
            let p = pose * Point3::from(*v);
            [p.x, p.y, p.z]
        }));
        colors.extend(std::iter::repeat_n(
            object.color,
            object.mesh.vertices.len(),
        ));
        out.triangles.extend(
            object
                .mesh
                .triangles
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }
    out.colors = Some(colors);
    out
}

/// The scene's object poses (base frame), in label order.
pub fn scene_poses(scene: &Scene) -> Vec<Isometry3<f32>> {
    scene.objects.iter().map(|o| o.pose).collect()
}
