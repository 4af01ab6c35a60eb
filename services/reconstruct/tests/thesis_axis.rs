//! Thesis 1.2.5 alone, on the case it was designed for: a round object turned about its own
//! axis with exact angles. The eq. 1.1 search must put p_rot within a few mm of that axis.

mod common;

use common::*;
use nalgebra::Vector3;
use reconstruct::thesis::search_rotation_point;
use reconstruct::{RegistrationConfig, View, register};

#[test]
fn eq_1_1_finds_the_axis_of_a_cylinder() {
    let turntable = Turntable::new([0.72, 0.04], 0.0, [0.0, 0.0]);
    let object = plain_cylinder();
    let n = 8;
    let angles: Vec<f64> = (0..n)
        .map(|k| (k as f64 * 360.0 / n as f64).to_radians())
        .collect();
    let clouds: Vec<_> = angles
        .iter()
        .enumerate()
        .map(|(k, &a)| turntable.render(&object, a, k))
        .collect();
    let views: Vec<View> = clouds
        .iter()
        .zip(&angles)
        .enumerate()
        .map(|(k, (c, &a))| View::new(format!("view {k}"), c.clone(), a))
        .collect();
    let mut config = RegistrationConfig::default();
    config.refine.enabled = false;
    let r = register(&views, &turntable.camera_position(), &config).unwrap();
    let s = &r.search;
    let off = (s.p_rot - turntable.pivot).xy().norm() * 1e3;
    let centroid_off = (s.centroid - turntable.pivot).xy().norm() * 1e3;
    println!(
        "centroid {:.1} mm from the axis, p_rot {:.2} mm (r_opt {:.5} of [{:.4}, {:.4}], object size {:.1} mm, {} points, Q_min {:.5} Q(r=1) {:.5})",
        centroid_off,
        off,
        s.r_opt,
        s.r[0],
        s.r[s.r.len() - 1],
        s.object_size_m * 1e3,
        s.points,
        s.q[s.best],
        s.q[s.r.len() / 2]
    );
    assert!(centroid_off > 10.0, "the centroid itself is off the axis");
    for (r, q) in s.r.iter().zip(&s.q).step_by(4) {
        let p = reconstruct::thesis::shifted_centroid(&turntable.camera_position(), &s.v_init, *r);
        println!(
            "r {r:.4} Q {q:.5} off {:.1} mm",
            (p - turntable.pivot).xy().norm() * 1e3
        );
    }
    assert!(off <= 5.0, "p_rot is {off:.2} mm from the axis");

    // The same search on the full-resolution points.
    let all: Vec<_> = clouds.concat();
    let full = search_rotation_point(
        &all,
        &turntable.camera_position(),
        &Vector3::z_axis(),
        &config.thesis,
    )
    .unwrap();
    let off_full = (full.p_rot - turntable.pivot).xy().norm() * 1e3;
    println!(
        "full resolution ({} points): p_rot {:.2} mm from the axis",
        full.points, off_full
    );
    assert!(
        off_full <= 5.0,
        "full resolution: p_rot is {off_full:.2} mm from the axis"
    );
}
