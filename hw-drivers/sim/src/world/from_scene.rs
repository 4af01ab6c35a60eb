//! A world made from a loaded scene: the same objects at the same poses on the same table.

use super::{ContactParams, GripperModel, TableSurface, World, WorldError, WorldObject};
use crate::scene::Scene;

/// The floor below a scene's table (m, base z): scenes do not model it; objects that fall
/// beside the table land here.
pub const SCENE_FLOOR_Z_M: f32 = 0.0;

impl World {
    /// The world of `scene`, with the PG70 gripper model and the default contact parameters.
    pub fn from_scene(scene: &Scene) -> Result<Self, WorldError> {
        Self::from_scene_with(scene, GripperModel::default(), ContactParams::default())
    }

    /// The world of `scene` with the given gripper and contact parameters.
    pub fn from_scene_with(
        scene: &Scene,
        gripper: GripperModel,
        params: ContactParams,
    ) -> Result<Self, WorldError> {
        let table = TableSurface {
            top_z_m: scene.table.top_z_m,
            center_m: scene.table.center_m,
            size_m: scene.table.size_m,
            floor_z_m: SCENE_FLOOR_Z_M.min(scene.table.top_z_m - scene.table.thickness_m),
        };
        let objects = scene
            .objects
            .iter()
            .map(|o| WorldObject {
                name: o.name.clone(),
                mesh: o.mesh.clone(),
                pose: o.pose,
                mass_kg: o.mass_kg,
                center_of_mass_m: o.center_of_mass_m,
            })
            .collect();
        World::new(table, objects, gripper, params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_scene_becomes_a_world_with_the_same_poses() {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenes/table_primitives.toml");
        let scene = crate::scene::load_scene(&file).unwrap();
        let world = World::from_scene(&scene).unwrap();
        assert_eq!(world.objects().len(), scene.objects.len());
        for (i, o) in scene.objects.iter().enumerate() {
            assert_eq!(world.object_pose(i).unwrap(), o.pose);
        }
        assert!(world.held().is_none());
    }
}
