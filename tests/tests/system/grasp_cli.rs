//! `autodidact grasp` on object files and `autodidact grasp-eval` in simulation: the JSON
//! keys the issue names, real objects, and refusals.

use std::path::Path;

use autodidact_tests::*;
use shared_types::PointXYZRGB;

/// The top and the camera-facing side of a 5 cm × 12 cm × 10 cm box on a table at z = 0.5.
fn write_box(path: &Path, width_m: f32) {
    let mut points = Vec::new();
    let n = (width_m / 0.002) as i32;
    for j in 0..=60 {
        let y = -0.06 + j as f32 * 0.002;
        for i in 0..=n {
            points.push(PointXYZRGB::new(
                0.7 - width_m / 2.0 + i as f32 * 0.002,
                y,
                0.6,
                0,
            ));
        }
        for k in 0..50 {
            points.push(PointXYZRGB::new(
                0.7 - width_m / 2.0,
                y,
                0.5 + k as f32 * 0.002,
                0,
            ));
        }
    }
    cloud_io::pcd::write(
        path,
        &cloud_io::PointCloud::unorganized(points),
        cloud_io::pcd::Encoding::Binary,
    )
    .unwrap();
}

#[test]
fn grasp_json_has_the_documented_keys_for_both_methods() {
    let dir = TempDir::new("grasp_cli_box");
    let file = dir.path().join("box.pcd");
    write_box(&file, 0.05);
    for method in ["improved", "thesis"] {
        let v = autodidact_json(&[
            "grasp",
            file.to_str().unwrap(),
            "--method",
            method,
            "--json",
        ]);
        assert_eq!(v["verdict"], "graspable", "{method}: {v}");
        assert_eq!(v["path"], "surface", "{method}: {v}");
        assert_eq!(v["method"], method);
        let tcp: Vec<f64> = serde_json::from_value(v["tcp"].clone()).unwrap();
        assert!((tcp[0] - 0.7).abs() < 0.015 && tcp[1].abs() < 0.015, "{v}");
        assert!(tcp[2] > 0.55 && tcp[2] < 0.6, "{v}");
        let q: Vec<f64> = serde_json::from_value(v["orientation"].clone()).unwrap();
        assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-4);
        for key in ["tip1", "tip2"] {
            assert_eq!(v[key].as_array().unwrap().len(), 3, "{key}");
        }
        let quality = v["quality"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&quality));
        assert!(v["compute_ms"].as_f64().unwrap() > 0.0);
    }
    // Text output names the verdict.
    let o = run_autodidact(&["grasp", file.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("graspable"));
}

#[test]
fn grasp_refuses_a_wide_object_and_a_bad_file_clearly() {
    let dir = TempDir::new("grasp_cli_refuse");
    let wide = dir.path().join("wide.pcd");
    write_box(&wide, 0.09);
    let v = autodidact_json(&["grasp", wide.to_str().unwrap(), "--json"]);
    assert_eq!(v["verdict"], "not_graspable");
    assert_eq!(v["detail"], "too_wide");
    assert!(v["tcp"].is_null());
    assert!(v["reason"].as_str().unwrap().contains("mm wide"), "{v}");

    let bad = dir.path().join("bad.pcd");
    std::fs::write(&bad, "not a point cloud\n").unwrap();
    let o = run_autodidact(&["grasp", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.pcd"));
    let o = run_autodidact(&["grasp", wide.to_str().unwrap(), "--method", "magic"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--method magic"));
}

#[test]
fn grasp_finds_a_grasp_on_the_krylon_can() {
    // GPD's tutorial object: a 5.6 cm spray can, axis along z, centred at the origin.
    let Some(file) = data_file("krylon.pcd") else {
        return;
    };
    let v = autodidact_json(&["grasp", file.to_str().unwrap(), "--json"]);
    assert_eq!(v["verdict"], "graspable", "{v}");
    let tcp: Vec<f64> = serde_json::from_value(v["tcp"].clone()).unwrap();
    assert!(tcp[0].hypot(tcp[1]) < 0.01, "through the can's axis: {v}");
    assert!(tcp[2] > 0.0 && tcp[2] < 0.049, "below the top: {v}");
}

#[test]
fn grasp_eval_reports_rates_and_reasons_in_json() {
    let dir = TempDir::new("grasp_cli_eval");
    let scene = dir.path().join("objects.toml");
    std::fs::write(
        &scene,
        "[[objects]]\nname = \"block\"\nprimitive = { kind = \"box\", size_m = [0.05, 0.05, 0.06] }\nposition_m = [0.7, 0.0]\n\
         [[objects]]\nname = \"slab\"\nprimitive = { kind = \"box\", size_m = [0.12, 0.12, 0.04] }\nposition_m = [0.7, 0.3]\n",
    )
    .unwrap();
    let v = autodidact_json(&[
        "grasp-eval",
        "--objects",
        scene.to_str().unwrap(),
        "--trials",
        "3",
        "--seed",
        "5",
        "--json",
    ]);
    let objects = v["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 2, "{v}");
    for key in [
        "overall_success_rate",
        "compute_ms_median",
        "compute_ms_max",
    ] {
        assert!(v[key].as_f64().is_some(), "{key}: {v}");
    }
    let block = &objects[0];
    assert!(block["mesh"].as_str().unwrap().ends_with("#block"));
    assert_eq!(block["trials"], 3);
    assert_eq!(block["successes"], 3, "a 5 cm block is always held: {v}");
    assert_eq!(block["success_rate"], 1.0);
    // A 12 cm slab never fits the 69 mm gripper; the reason is counted.
    let slab = &objects[1];
    assert_eq!(slab["successes"], 0, "{v}");
    let failures = slab["failures"].as_object().unwrap();
    assert_eq!(
        failures.values().map(|n| n.as_u64().unwrap()).sum::<u64>(),
        3
    );
    assert!(
        failures.keys().all(|k| k.starts_with("not_graspable")),
        "{v}"
    );
    let rate = v["overall_success_rate"].as_f64().unwrap();
    assert!((rate - 0.5).abs() < 1e-9, "{rate}");

    let o = run_autodidact(&[
        "grasp-eval",
        "--objects",
        "/nonexistent.obj",
        "--trials",
        "1",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent.obj"));
}

/// `grasp-eval --json` of 6 cracker-box trials at seed 1, and `extra`: the box's walls bulge
/// to 67.5 mm under its top, within a millimetre of the 69 mm jaws, so most of them fail.
fn cracker_box_eval(box_mesh: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "grasp-eval",
        "--objects",
        box_mesh.to_str().unwrap(),
        "--trials",
        "6",
        "--seed",
        "1",
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = run_autodidact(&args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn grasp_eval_alternatives_count_what_the_next_candidates_would_have_saved() {
    let Some(cracker) = data_file("meshes/ycb_003_cracker_box.obj") else {
        return;
    };
    let run = |extra: &[&str]| -> serde_json::Value {
        serde_json::from_slice(&cracker_box_eval(&cracker, extra).stdout).unwrap()
    };
    let plain = run(&[]);
    let with = run(&["--alternatives", "50"]);
    let (p, w) = (&plain["objects"][0], &with["objects"][0]);
    assert!(
        p.get("saved_by_alternative").is_none(),
        "only with the flag: {plain}"
    );
    // The rate counts the first grasp only: the flag changes nothing of it.
    assert_eq!(p["successes"], w["successes"], "{plain} {with}");
    assert_eq!(p["failures"], w["failures"], "{plain} {with}");
    // The cracker box barely fits the jaws: some of 6 trials fail at seed 1.
    let failed_after_a_grasp: u64 = w["failures"]
        .as_object()
        .unwrap()
        .iter()
        // Not the trials without a grasp: no solution, or perception saw no object.
        .filter(|(k, _)| !k.starts_with("not_graspable") && !k.starts_with("perception"))
        .map(|(_, n)| n.as_u64().unwrap())
        .sum();
    assert!(failed_after_a_grasp > 0, "{with}");
    let saved = w["saved_by_alternative"].as_object().unwrap();
    assert_eq!(
        saved.values().map(|n| n.as_u64().unwrap()).sum::<u64>(),
        failed_after_a_grasp,
        "every failed grasp is saved by some k-th alternative or by none: {with}"
    );
    assert!(
        saved
            .keys()
            .all(|k| k == "none" || k.parse::<usize>().is_ok_and(|k| (1..=50).contains(&k))),
        "{with}"
    );
}

#[test]
fn grasp_eval_verbose_says_how_deep_and_on_which_side_a_finger_met_the_object() {
    let Some(cracker) = data_file("meshes/ycb_003_cracker_box.obj") else {
        return;
    };
    let o = cracker_box_eval(&cracker, &["--verbose"]);
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let hits: u64 = report["objects"][0]["failures"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| k.starts_with("approach_hits_object_finger"))
        .map(|(_, n)| n.as_u64().unwrap())
        .sum();
    // At seed 1 a finger comes down on the box's hidden, bulging far wall.
    assert!(hits > 0, "{report}");
    let stderr = String::from_utf8_lossy(&o.stderr);
    let accounts: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains(" enters the object by "))
        .collect();
    assert_eq!(accounts.len() as u64, hits, "one account per hit: {stderr}");
    for line in accounts {
        let depth: f32 = line
            .split(" enters the object by ")
            .nth(1)
            .and_then(|r| r.split(" mm").next())
            .and_then(|d| d.parse().ok())
            .unwrap_or_else(|| panic!("a depth in mm: {line}"));
        assert!(depth > 0.0 && depth < 50.0, "{line}");
        assert!(
            line.contains("side away from the camera") || line.contains("side facing the camera"),
            "{line}"
        );
    }
}
