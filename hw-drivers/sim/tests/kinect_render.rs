//! The simulated Kinect against geometry whose answer is known.

use std::f64::consts::FRAC_PI_2;

use cloud_io::TriangleMesh;
use nalgebra::{Isometry3, Vector3};
use sim::kinect::{KinectConfig, axial_sigma_m, depth_to_raw, raw_to_depth};
use sim::render::{KinectSim, RenderItem};

/// A camera at the base origin looking along +x, level (optical z = base x, y = −base z).
fn level_camera() -> KinectConfig {
    KinectConfig {
        translation_m: [0.0, 0.0, 0.0],
        rpy_rad: [-FRAC_PI_2, 0.0, -FRAC_PI_2],
        ..Default::default()
    }
}

fn exact(mut c: KinectConfig) -> KinectConfig {
    c.noise = false;
    c.quantize = false;
    c
}

/// Axis-aligned box centred at the origin, outward CCW triangles.
fn cube(size: [f32; 3]) -> TriangleMesh {
    let [hx, hy, hz] = size.map(|s| s / 2.0);
    let v = vec![
        [-hx, -hy, -hz],
        [hx, -hy, -hz],
        [hx, hy, -hz],
        [-hx, hy, -hz],
        [-hx, -hy, hz],
        [hx, -hy, hz],
        [hx, hy, hz],
        [-hx, hy, hz],
    ];
    let t = vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ];
    TriangleMesh::new(v, t).unwrap()
}

/// A square wall of side `s` in the y-z plane (normal along x).
fn wall(s: f32) -> TriangleMesh {
    let h = s / 2.0;
    TriangleMesh::new(
        vec![[0.0, -h, -h], [0.0, h, -h], [0.0, h, h], [0.0, -h, h]],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap()
}

fn item(mesh: &TriangleMesh, pose: Isometry3<f32>, label: u16) -> RenderItem<'_> {
    RenderItem {
        mesh,
        pose,
        label,
        color: 0x00aa_5500 + u32::from(label),
    }
}

#[test]
fn a_box_at_a_known_distance_gives_points_on_its_front_face() {
    let cube = cube([0.2, 0.2, 0.2]);
    let items = [item(&cube, Isometry3::translation(1.0, 0.0, 0.0), 1)];
    // Exact geometry: every point lies on the front face x = 0.9 within the box's extent.
    let frame = KinectSim::new(exact(level_camera()), 1).render(&items);
    let valid: Vec<_> = frame
        .cloud
        .points
        .iter()
        .filter(|p| p.is_finite())
        .collect();
    // 0.2 m at 0.9 m with f = 575.8: 128 px square.
    assert!((15_500..=17_500).contains(&valid.len()), "{}", valid.len());
    for p in &valid {
        assert!(
            (p.x - 0.9).abs() < 1e-4 && p.y.abs() <= 0.1 + 1e-4 && p.z.abs() <= 0.1 + 1e-4,
            "{p:?}"
        );
    }
    assert!(frame.labels.iter().filter(|l| **l == 1).count() == valid.len());

    // With the noise model: within 4σ (axial) plus one disparity step of the face.
    let frame = KinectSim::new(level_camera(), 1).render(&items);
    let sigma = axial_sigma_m(0.9, 0.0);
    let raw = depth_to_raw(0.9);
    let step = raw_to_depth(raw + 1).unwrap() - raw_to_depth(raw).unwrap();
    let mut n = 0;
    for p in frame.cloud.points.iter().filter(|p| p.is_finite()) {
        assert!((f64::from(p.x) - 0.9).abs() < 4.0 * sigma + step, "{p:?}");
        n += 1;
    }
    assert!(n > 15_000);
}

/// Measured depth statistics over the central pixels of a wall at distance `z`.
fn wall_depth_stats(z: f32, seed: u64) -> (f64, f64, usize) {
    let wall = wall(6.0);
    let items = [item(&wall, Isometry3::translation(z, 0.0, 0.0), 0)];
    let frame = KinectSim::new(level_camera(), seed).render(&items);
    let depths: Vec<f64> = frame
        .cloud
        .points
        .iter()
        .enumerate()
        .filter(|(i, p)| {
            let (u, v) = (i % 640, i / 640);
            p.is_finite() && (220..420).contains(&u) && (140..340).contains(&v)
        })
        .map(|(_, p)| f64::from(p.x))
        .collect();
    let n = depths.len() as f64;
    let mean = depths.iter().sum::<f64>() / n;
    let var = depths.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt(), depths.len())
}

#[test]
fn noise_statistics_at_one_and_two_metres_match_the_model() {
    for z in [1.0f32, 2.0] {
        let (mean, std, n) = wall_depth_stats(z, 42);
        assert_eq!(n, 200 * 200, "every central pixel sees the wall");
        // Axial noise, then rounding to the disparity grid (uniform error, variance q²/12).
        let raw = depth_to_raw(f64::from(z));
        let q = raw_to_depth(raw + 1).unwrap() - raw_to_depth(raw).unwrap();
        let expected = (axial_sigma_m(f64::from(z), 0.0).powi(2) + q * q / 12.0).sqrt();
        assert!(
            (std / expected - 1.0).abs() < 0.1,
            "z = {z}: std {std}, model {expected}"
        );
        assert!(
            (mean - f64::from(z)).abs() < 0.25 * expected,
            "z = {z}: mean {mean}"
        );
    }
    // The noise grows with distance as the model says (≈ 3.4× from 1 m to 2 m).
    let ratio = wall_depth_stats(2.0, 1).1 / wall_depth_stats(1.0, 1).1;
    assert!((2.8..4.0).contains(&ratio), "{ratio}");
}

#[test]
fn the_projector_shadow_falls_beside_an_object_on_the_far_side() {
    let wall = wall(4.0);
    let cube = cube([0.1, 0.1, 0.3]);
    let items = [
        item(&wall, Isometry3::translation(1.6, 0.0, 0.0), 0),
        item(&cube, Isometry3::translation(1.0, 0.0, 0.0), 1),
    ];
    let lit = KinectSim::new(exact(level_camera()), 3).render(&items);
    let no_shadows = KinectSim::new(
        KinectConfig {
            shadows: false,
            ..exact(level_camera())
        },
        3,
    )
    .render(&items);
    assert_eq!(no_shadows.stats.shadow, 0);
    assert!(lit.stats.shadow > 500, "{:?}", lit.stats);
    // Pixels that only the shadow test removed.
    let shadowed: Vec<usize> = (0..640 * 480)
        .filter(|&i| !lit.cloud.points[i].is_finite() && no_shadows.cloud.points[i].is_finite())
        .collect();
    assert_eq!(shadowed.len(), lit.stats.shadow);
    // All on the wall, none on the box.
    assert!(shadowed.iter().all(|&i| no_shadows.labels[i] == 0));
    // The projector sits at optical −x (image left), so the shadow lies right of the box.
    let box_u: Vec<usize> = (0..640 * 480)
        .filter(|&i| no_shadows.labels[i] == 1)
        .map(|i| i % 640)
        .collect();
    let box_right = *box_u.iter().max().unwrap();
    assert!(
        shadowed.iter().all(|&i| i % 640 > box_right),
        "shadow not right of the box"
    );
}

#[test]
fn surfaces_seen_at_grazing_angles_give_no_data() {
    let wall = wall(4.0);
    let at = |deg: f32| {
        // Wall 2 m ahead, turned about the vertical by `deg` from facing the camera.
        let pose = Isometry3::new(
            Vector3::new(2.0, 0.0, 0.0),
            Vector3::new(0.0, 0.0, deg.to_radians()),
        );
        let frame = KinectSim::new(exact(level_camera()), 5).render(&[item(&wall, pose, 0)]);
        (frame, pose.rotation * Vector3::x())
    };
    let (facing, _) = at(30.0);
    assert!(
        facing.stats.valid > 100_000 && facing.stats.grazing == 0,
        "{:?}",
        facing.stats
    );
    let (grazing, normal) = at(86.0);
    assert!(grazing.stats.grazing > 10_000, "{:?}", grazing.stats);
    // Every point that survived is seen at no more than 78° from the wall's normal (the camera
    // is at the origin, so the point is its own line of sight).
    for p in grazing.cloud.points.iter().filter(|p| p.is_finite()) {
        let ray = Vector3::new(p.x, p.y, p.z).normalize();
        let incidence = ray.dot(&normal).abs().acos().to_degrees();
        assert!(incidence <= 78.5, "{incidence}° at {p:?}");
    }
}

#[test]
fn out_of_range_surfaces_give_no_data() {
    let wall = wall(20.0);
    let far = KinectSim::new(exact(level_camera()), 5).render(&[item(
        &wall,
        Isometry3::translation(6.0, 0.0, 0.0),
        0,
    )]);
    assert_eq!(far.stats.valid, 0);
    assert!(far.stats.out_of_range > 300_000 - 1000);
    let near = KinectSim::new(exact(level_camera()), 5).render(&[item(
        &wall,
        Isometry3::translation(0.3, 0.0, 0.0),
        0,
    )]);
    assert_eq!(near.stats.valid, 0);
}

#[test]
fn a_seed_gives_the_same_frame_and_another_seed_another() {
    let cube = cube([0.2, 0.3, 0.2]);
    let items = [item(&cube, Isometry3::translation(1.2, 0.1, -0.05), 1)];
    let a = KinectSim::new(level_camera(), 11).render(&items);
    let b = KinectSim::new(level_camera(), 11).render(&items);
    let c = KinectSim::new(level_camera(), 12).render(&items);
    assert!(a.cloud.bits_eq(&b.cloud));
    assert_eq!(a.labels, b.labels);
    assert!(!a.cloud.bits_eq(&c.cloud));
    assert_eq!(a.stats.valid, c.stats.valid);
}
