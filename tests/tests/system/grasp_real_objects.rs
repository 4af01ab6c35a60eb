//! The grasp solver on real Kinect objects: every object perception cuts out of the labelled
//! mOSD scenes and the HAF table scenes gets a definite verdict, and every grasp it returns
//! lies on its object: between the table and the object's top, within its outline, inside
//! the gripper's stroke. Skips when ../shared/data is absent.

use grasp::config::{GraspConfig, Method};
use grasp::solver::{GraspRequest, GraspSolver};
use nalgebra::Point3;
use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, InputFrame, Perception};
use shared_types::msg::grasp::GraspVerdict;

/// Objects of one scene in the working frame (z up) and the table height.
fn objects_of(file: &str, frame: InputFrame) -> Option<(Vec<Vec<Point3<f32>>>, f32)> {
    let path = autodidact_tests::data_file(file)?;
    let cloud = cloud_io::read_cloud(&path).unwrap();
    let mut p = Perception::new(PerceptionConfig::default());
    let result = p
        .segment(&FrameInput {
            points: &cloud.points,
            width: cloud.width,
            height: cloud.height,
            frame,
            viewpoint: (cloud.viewpoint != cloud_io::Viewpoint::IDENTITY)
                .then_some(cloud.viewpoint.translation),
        })
        .unwrap();
    let table = result.table.expect("a table");
    let to_working = result.working_to_input.inverse();
    let mut labels = Vec::new();
    p.raw_labels(cloud.points.len(), &mut labels);
    let k = labels.iter().copied().max().unwrap_or(0) as usize;
    let mut objects = vec![Vec::new(); k];
    for (pt, &l) in cloud.points.iter().zip(&labels) {
        if l > 0 {
            objects[l as usize - 1].push(to_working * Point3::new(pt.x, pt.y, pt.z));
        }
    }
    let c = result.objects[0].centroid_m;
    let table_z = -(table.d + table.normal.x * c[0] + table.normal.y * c[1]) / table.normal.z;
    Some((objects, table_z))
}

fn check_scene(file: &str, frame: InputFrame, method: Method) -> Option<(usize, usize)> {
    let (objects, table_z) = objects_of(file, frame)?;
    let solver = GraspSolver::new(GraspConfig {
        method,
        ..Default::default()
    });
    let mut graspable = 0;
    for (i, points) in objects.iter().enumerate() {
        let o = solver.solve(&GraspRequest {
            points,
            table_z_m: Some(table_z),
        });
        let (lo, hi) = points.iter().fold(
            (Point3::from([f32::MAX; 3]), Point3::from([f32::MIN; 3])),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        eprintln!(
            "{file} object {} ({} points, {:.0}×{:.0}×{:.0} mm), {method:?}: {:?} {}{}",
            i + 1,
            points.len(),
            (hi.x - lo.x) * 1000.0,
            (hi.y - lo.y) * 1000.0,
            (hi.z - table_z) * 1000.0,
            o.verdict,
            o.reason,
            o.grasp
                .map(|g| format!(
                    "TCP ({:.3}, {:.3}, {:.3}), opening {:.1} mm, box {lo} … {hi}",
                    g.points.tcp.x,
                    g.points.tcp.y,
                    g.points.tcp.z,
                    g.opening_m * 1000.0
                ))
                .unwrap_or_default()
        );
        if std::env::var_os("GRASP_REAL_DUMP").is_some() {
            let cloud = cloud_io::PointCloud::unorganized(
                points
                    .iter()
                    .map(|p| shared_types::PointXYZRGB::new(p.x, p.y, p.z, 0))
                    .collect(),
            );
            let name = format!("/tmp/real_{}_{}.pcd", file.replace('/', "_"), i + 1);
            cloud_io::pcd::write(
                std::path::Path::new(&name),
                &cloud,
                cloud_io::pcd::Encoding::Binary,
            )
            .unwrap();
        }
        match o.grasp {
            Some(g) => {
                assert_eq!(o.verdict, GraspVerdict::Valid);
                graspable += 1;
                let t = g.points.tcp;
                assert!(t.z > table_z && t.z < hi.z, "{file} #{i}: TCP z {t}");
                assert!(
                    t.x > lo.x - 0.01
                        && t.x < hi.x + 0.01
                        && t.y > lo.y - 0.01
                        && t.y < hi.y + 0.01,
                    "{file} #{i}: TCP {t} outside the object's box {lo} … {hi}"
                );
                assert!(g.opening_m <= 0.069 + 1e-6 && g.opening_m > 0.0);
                assert!(g.points.is_finite() && (0.0..=1.0).contains(&g.quality));
            }
            None => {
                assert_ne!(o.verdict, GraspVerdict::Valid);
                assert!(!o.reason.is_empty(), "{file} #{i}: a refusal says why");
            }
        }
    }
    Some((graspable, objects.len()))
}

#[test]
fn mosd_and_haf_objects_get_definite_verdicts_and_grasps_on_the_object() {
    let scenes = [
        ("mosd/learn0.pcd", InputFrame::Camera),
        ("mosd/learn5.pcd", InputFrame::Camera),
        ("mosd/learn17.pcd", InputFrame::Camera),
        ("mosd/learn25.pcd", InputFrame::Camera),
        ("mosd/learn33.pcd", InputFrame::Camera),
        ("mosd/learn40.pcd", InputFrame::Camera),
        (
            "haf_table1_mult_obj_rcs_1428580506606673.pcd",
            InputFrame::Base,
        ),
        (
            "haf_table3_mult_obj_rcs_1428581033679923.pcd",
            InputFrame::Base,
        ),
    ];
    for method in [Method::Improved, Method::Thesis] {
        let (mut graspable, mut total) = (0, 0);
        for (file, frame) in scenes {
            if let Some((g, n)) = check_scene(file, frame, method) {
                graspable += g;
                total += n;
            }
        }
        eprintln!("{method:?}: {graspable} of {total} real objects graspable");
        if total > 0 && method == Method::Improved {
            // Half of these scenes' objects fit a 69 mm gripper somewhere.
            assert!(
                graspable * 2 >= total,
                "{method:?}: only {graspable} of {total}"
            );
        }
    }
}
