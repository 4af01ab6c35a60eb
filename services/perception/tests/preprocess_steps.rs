//! The preprocessing steps (thesis 1.2.1 and preprocessing 2 of 1.2.6) on a simulated Kinect
//! frame of `config/scenes/table_primitives.toml`: a table top at z = 0.5 m seen from 1.1 m
//! at 45°, with the sensor's noise and disparity steps, and five objects on it.

use std::path::Path;

use nalgebra::{Point3, Vector3};
use perception::preprocess::outlier_removal::{
    OrganizedRadiusOutlierParams, OutlierScratch, RadiusOutlierParams, StatisticalOutlierParams,
    organized_radius_outlier_removal, radius_outlier_removal, statistical_outlier_removal,
};
use perception::preprocess::plane_fit::{
    NormalConstraint, RansacParams, RansacScratch, ransac_plane_alive,
};
use perception::preprocess::smoothing::{
    MlsParams, MlsScratch, OrganizedMlsParams, mls_smoothing, organized_mls_smoothing,
};
use perception::voxel_grid::{Aabb, VoxelGrid};
use rand::SeedableRng;
use shared_types::PointXYZRGB;
use sim::render::SimFrame;

const TABLE_Z: f32 = 0.5;
/// The can of the scene: a closed cylinder on the table.
const CAN_XY: [f32; 2] = [0.75, -0.13];
const CAN_RADIUS: f32 = 0.033;

fn frame() -> SimFrame {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenes/table_primitives.toml");
    let scene = sim::scene::load_scene(&path).unwrap();
    assert_eq!(scene.table.top_z_m, TABLE_Z);
    let can = scene.object("can").unwrap();
    assert_eq!([can.pose.translation.x, can.pose.translation.y], CAN_XY);
    let mut sensor = sim::render::KinectSim::new(scene.camera.clone(), 7);
    sim::truth::render_scene(&mut sensor, &scene, &sim::truth::scene_poses(&scene))
}

/// A workspace box in front of the robot (as the pipeline crops), with z from 0.005 so the
/// table top lies in the middle of a 1 cm layer of voxels. (On a border between two layers
/// the table's voxels double; a few millimetres off the middle, the voxels of the noise's
/// tail on one side, each the mean of a few points, lift the fitted plane by a millimetre.)
fn bounds() -> Aabb {
    Aabb {
        min: [0.2, -0.8, 0.005],
        max: [1.6, 0.8, 1.5],
    }
}

#[test]
fn the_chain_keeps_the_objects_and_finds_the_table_within_a_millimetre() {
    let frame = frame();
    let mut grid = VoxelGrid::default();
    grid.build(&frame.cloud.points, bounds(), 0.01).unwrap();
    let above = |g: &VoxelGrid| {
        (0..g.len())
            .filter(|&i| g.is_alive(i) && g.position(i).z > TABLE_Z + 0.015)
            .count()
    };
    let objects_before = above(&grid);
    let voxels = grid.len();

    let mut outliers = OutlierScratch::default();
    let lone = radius_outlier_removal(&mut grid, &RadiusOutlierParams::default(), &mut outliers);
    let sparse = statistical_outlier_removal(
        &mut grid,
        &StatisticalOutlierParams::default(),
        &mut outliers,
    );
    let smoothed = mls_smoothing(&mut grid, &MlsParams::default(), &mut MlsScratch::default());
    let params = RansacParams {
        normal_constraint: Some(NormalConstraint::horizontal(15.0)),
        ..Default::default()
    };
    let mut ransac = RansacScratch::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let table = ransac_plane_alive(&grid, &params, &mut rng, &mut ransac).unwrap();
    let objects_after = above(&grid);
    eprintln!(
        "{voxels} voxels: {lone} lone and {sparse} sparse removed, {smoothed:?}, table {table:?}, \
         object voxels {objects_before} → {objects_after}"
    );

    assert!(
        table.plane.angle_to(&Vector3::z()).to_degrees() < 0.5,
        "{table:?}"
    );
    assert!(table.plane.normal.z > 0.0);
    assert!((table.plane.signed_distance(&Point3::new(0.9, 0.0, TABLE_Z))).abs() < 0.001);
    assert!(table.rms_m < 0.002, "smoothed table: {} m RMS", table.rms_m);
    // Every inlier is a table voxel, and there are thousands.
    assert!(table.inlier_count > 5000);
    for &i in ransac.inliers() {
        assert!((grid.position(i as usize).z - TABLE_Z).abs() < 0.011);
    }
    // Outlier removal trims borders (with std_mul 1), it does not eat the objects.
    assert!(
        objects_after * 10 >= objects_before * 9,
        "object voxels {objects_before} → {objects_after}"
    );
    assert!(smoothed.projected > smoothed.curved);
}

#[test]
fn preprocessing_2_brings_the_full_resolution_can_closer_to_its_true_surface() {
    let frame = frame();
    let (w, h) = (frame.cloud.width, frame.cloud.height);
    let points = &frame.cloud.points;
    // The crop: a box around the can, above the table.
    let crop = Aabb {
        min: [CAN_XY[0] - 0.05, CAN_XY[1] - 0.05, TABLE_Z + 0.005],
        max: [CAN_XY[0] + 0.05, CAN_XY[1] + 0.05, TABLE_Z + 0.12],
    };
    let mut mask: Vec<bool> = points
        .iter()
        .map(|p| p.is_finite() && crop.contains(&[p.x, p.y, p.z]))
        .collect();
    let in_crop = mask.iter().filter(|m| **m).count();
    let removed = organized_radius_outlier_removal(
        points,
        w,
        h,
        &mut mask,
        &OrganizedRadiusOutlierParams::default(),
        &mut OutlierScratch::default(),
    );
    let mut out = vec![PointXYZRGB::INVALID; points.len()];
    let stats = organized_mls_smoothing(
        points,
        w,
        h,
        &mask,
        &OrganizedMlsParams::default(),
        &mut out,
    );
    // RMS distance to the can's side wall of the points on it (away from its top rim).
    let wall_rms = |cloud: &[PointXYZRGB]| {
        let d: Vec<f32> = (0..cloud.len())
            .filter(|&i| mask[i])
            .map(|i| cloud[i])
            .filter(|p| p.z > TABLE_Z + 0.02 && p.z < TABLE_Z + 0.08)
            .map(|p| (p.x - CAN_XY[0]).hypot(p.y - CAN_XY[1]) - CAN_RADIUS)
            .filter(|d| d.abs() < 0.01)
            .collect();
        assert!(d.len() > 500, "{} wall points", d.len());
        (d.iter().map(|d| d * d).sum::<f32>() / d.len() as f32).sqrt()
    };
    let (before, after) = (wall_rms(points), wall_rms(&out));
    eprintln!("crop {in_crop} px, {removed} removed, {stats:?}, wall RMS {before} → {after}");
    assert!(after < 0.8 * before, "wall RMS {before} → {after} m");
    assert!(
        removed * 50 < in_crop,
        "{removed} of {in_crop} crop pixels removed"
    );
    for (i, p) in out.iter().enumerate() {
        assert_eq!(
            p.is_finite(),
            mask[i],
            "pixel {i}: the output is the crop, organized"
        );
    }
}
