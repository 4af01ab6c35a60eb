//! The shared YCB meshes as a turntable would see them: the part visible from eight views
//! around and above (no bottom), 1 mm noise, meshed and scored against the truth with the
//! issue's targets (Chamfer ≤ 2 mm, F-score@5 mm ≥ 0.95). Skips with a message when the
//! shared data is absent.

mod common;

use mesh::{EvalConfig, MeshConfig, assemble, evaluate, sample};

const OBJECTS: [&str; 4] = [
    "ycb_003_cracker_box.obj",
    "ycb_004_sugar_box.obj",
    "ycb_005_tomato_soup_can.obj",
    "ycb_006_mustard_bottle.obj",
];

#[test]
fn ycb_objects_seen_from_around_and_above_mesh_within_the_targets() {
    let dir = common::data_dir().join("meshes");
    let mut scored = 0;
    for name in OBJECTS {
        let path = dir.join(name);
        if !path.is_file() {
            eprintln!(
                "skipping {name}: {} not found (set AUTODIDACT_DATA_DIR to the shared data folder)",
                path.display()
            );
            continue;
        }
        let truth = cloud_io::read_mesh(&path).unwrap();
        let views = common::ring_of_views(&truth, 0.8);
        let seen = sample::sample_visible(&truth, &views, 60_000, 1, name).unwrap();
        let (lo, _) = truth.bounding_box().unwrap();
        assert!(
            !seen.iter().any(|p| p[2] < lo[2] + 1e-4),
            "{name}: the views see the bottom"
        );
        let points = common::noisy(&seen, 0.001, 2);
        let out = assemble(&points, &MeshConfig::default()).unwrap();
        let r = &out.report;
        assert!(r.watertight, "{name}: {:?}", r.topology);
        let e = evaluate(
            &out.mesh,
            &truth,
            &EvalConfig {
                samples: 30_000,
                ..EvalConfig::default()
            },
        )
        .unwrap();
        let (f5, f10) = (e.at(5.0).unwrap(), e.at(10.0).unwrap());
        println!(
            "{name}: {} points -> {} triangles, genus-0 {}, Chamfer {:.3} mm (acc {:.3}, comp {:.3}, max {:.1}), F@5 {:.4} (P {:.4} R {:.4}), F@10 {:.4}, {:.0} ms",
            r.points,
            r.topology.triangles,
            r.topology.euler_characteristic == 2,
            e.chamfer_mm,
            e.accuracy_mm,
            e.completeness_mm,
            e.hausdorff_mm,
            f5.fscore,
            f5.precision,
            f5.recall,
            f10.fscore,
            r.total_ms
        );
        assert!(
            e.chamfer_mm <= 2.0,
            "{name}: Chamfer {:.3} mm",
            e.chamfer_mm
        );
        assert!(f5.fscore >= 0.95, "{name}: F@5mm {:.4}", f5.fscore);
        scored += 1;
    }
    println!("{scored} of {} shared objects scored", OBJECTS.len());
}
