//! Refused input: every error names the view and what is wrong; nothing panics.

use nalgebra::Point3;
use reconstruct::{RegistrationConfig, RegistrationError, View, nominal_angles, register};

fn patch(cx: f32) -> Vec<Point3<f32>> {
    (0..400)
        .map(|i| Point3::new(cx + (i % 20) as f32 * 0.002, (i / 20) as f32 * 0.002, 0.6))
        .collect()
}

fn cam() -> Point3<f64> {
    Point3::new(0.0, 0.0, 1.1)
}

fn err(views: &[View]) -> String {
    register(views, &cam(), &RegistrationConfig::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn an_empty_view_is_named() {
    let views = vec![
        View::new("a.pcd", patch(0.7), 0.0),
        View::new("b.pcd", Vec::new(), 0.5),
    ];
    assert_eq!(err(&views), "view 1 (b.pcd): the cloud is empty");
}

#[test]
fn a_view_of_nans_is_named() {
    let mut nan = patch(0.7);
    for p in &mut nan {
        p.x = f32::NAN;
    }
    nan[3] = Point3::new(0.7, 0.0, 0.6);
    let views = vec![
        View::new("a.pcd", patch(0.7), 0.0),
        View::new("b.pcd", patch(0.7), 0.5),
        View::new("nan.pcd", nan, 1.0),
    ];
    assert_eq!(
        err(&views),
        "view 2 (nan.pcd): the cloud has 1 finite points of 400, at least 50 are needed"
    );
    // A few NaN points are skipped, not refused.
    let mut some = patch(0.7);
    some[0].y = f32::NAN;
    some[5].z = f32::INFINITY;
    let views = vec![View::new("a", patch(0.7), 0.0), View::new("b", some, 0.0)];
    let r = register(&views, &cam(), &RegistrationConfig::default()).unwrap();
    assert_eq!(r.views[1].skipped_non_finite, 2);
    assert_eq!(r.views[1].points, 398);
}

#[test]
fn a_bad_low_resolution_cloud_is_named() {
    let views = vec![
        View::new("a", patch(0.7), 0.0),
        View::new("b", patch(0.7), 0.5).with_low_res(vec![Point3::new(f32::NAN, 0.0, 0.0); 60]),
    ];
    assert_eq!(
        err(&views),
        "view 1 (b): the low-resolution cloud has 0 finite points of 60, at least 50 are needed"
    );
}

#[test]
fn one_view_is_not_enough() {
    assert_eq!(
        err(&[View::new("a", patch(0.7), 0.0)]),
        "registration needs at least 2 views, got 1"
    );
    assert_eq!(err(&[]), "registration needs at least 2 views, got 0");
}

#[test]
fn angle_count_must_match() {
    let e = nominal_angles(3, Some(&[0.0, 0.5])).unwrap_err();
    assert_eq!(
        e,
        RegistrationError::AngleCount {
            views: 3,
            angles: 2
        }
    );
    assert_eq!(
        e.to_string(),
        "2 nominal angles for 3 views: give one angle per view, in view order (the first normally 0)"
    );
    let views = vec![
        View::new("a", patch(0.7), 0.0),
        View::new("b", patch(0.7), f64::NAN),
    ];
    assert_eq!(
        err(&views),
        "view 1 (b): nominal angle NaN rad is not a finite number"
    );
}

#[test]
fn camera_and_config_are_checked() {
    let views = vec![
        View::new("a", patch(0.7), 0.0),
        View::new("b", patch(0.7), 0.1),
    ];
    let e = register(
        &views,
        &Point3::new(f64::NAN, 0.0, 0.0),
        &RegistrationConfig::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("camera position"), "{e}");
    let mut c = RegistrationConfig::default();
    c.merge.leaf_m = -1.0;
    let e = register(&views, &cam(), &c).unwrap_err().to_string();
    assert!(e.contains("registration.merge.leaf_m = -1.0"), "{e}");
    // Parsed from a [registration] table, unknown keys are refused.
    let bad: Result<RegistrationConfig, _> = toml::from_str("[refine]\nshrinkk = 0.5\n");
    assert!(
        bad.unwrap_err()
            .to_string()
            .contains("unknown field `shrinkk`")
    );
    let ok: RegistrationConfig =
        toml::from_str("axis = \"y\"\n[thesis]\niterations = 50\n").unwrap();
    assert_eq!(ok.axis, reconstruct::Axis::Y);
    assert_eq!(ok.thesis.iterations, 50);
}
