//! Registration of 8 simulated Kinect views of an object turned about a vertical axis (6 mm
//! or less beside the object's centre) with the true angles off the nominal ones by up to
//! ±5°: every refined view within 1° and 3 mm of the truth, the thesis alone (nominal
//! angles about `p_rot`) no better.
//!
//! Errors per view: the angle of `truth⁻¹ · estimate`, and how far the estimate puts the
//! view's centroid from where the truth puts it (the pose's translation itself mixes in
//! the rotation error times the distance to the frame's origin, 0.75 m away).

mod common;

use std::time::Instant;

use common::*;
use reconstruct::{RegistrationConfig, View, register};

#[derive(Debug, Clone, Copy)]
struct Figures {
    max_rot_deg: f64,
    max_shift_mm: f64,
    thesis_max_rot_deg: f64,
    thesis_max_shift_mm: f64,
    registration_s: f64,
}

fn run(object: &Object, turntable: &Turntable, seed: u64, verbose: bool) -> Figures {
    let (nominal, truth) = noisy_angles(8, 5.0, seed);
    let start = Instant::now();
    let clouds = render_all(turntable, object, &truth);
    let render_s = start.elapsed().as_secs_f64();
    let views: Vec<View> = clouds
        .iter()
        .zip(&nominal)
        .enumerate()
        .map(|(k, (c, &a))| View::new(format!("view {k}"), c.clone(), a))
        .collect();
    let r = register(
        &views,
        &turntable.camera_position(),
        &RegistrationConfig::default(),
    )
    .unwrap();
    let mut f = Figures {
        max_rot_deg: 0.0,
        max_shift_mm: 0.0,
        thesis_max_rot_deg: 0.0,
        thesis_max_shift_mm: 0.0,
        registration_s: r.timings.total_s,
    };
    let fit = r.axis_fit.as_ref().unwrap();
    if verbose {
        println!(
            "{} (seed {seed}): render {:.2} s; p_rot {:.1} mm from the axis, fitted axis {:.2} mm; thesis {:.3} s, refine {:.3} s, merge {:.3} s, quality {:.3} s; {} merged points",
            object.name,
            render_s,
            (r.search.p_rot - turntable.pivot).xy().norm() * 1e3,
            (fit.point - turntable.pivot).xy().norm() * 1e3,
            r.timings.thesis_s,
            r.timings.refine_s,
            r.timings.merge_s,
            r.timings.quality_s,
            r.merged.len()
        );
    }
    for (k, v) in r.views.iter().enumerate() {
        let t = turntable.true_pose(truth[k]);
        let (rot, shift) = pose_error(&v.pose, &t, &clouds[k]);
        let (trot, tshift) = pose_error(&v.thesis_pose, &t, &clouds[k]);
        if verbose {
            println!(
                "  view {k}: {} points; true {:7.2}°, nominal {:7.2}°, found {:7.2}°; refined: error {:.3}° {:.2} mm, RMS {:.2} mm, inliers {:.2}; thesis: error {:.3}° {:.2} mm, RMS {:.2} mm, inliers {:.2}",
                v.points,
                truth[k].to_degrees(),
                v.nominal_angle_rad.to_degrees(),
                v.angle_rad.to_degrees(),
                rot,
                shift,
                v.rms_m * 1e3,
                v.inlier_fraction,
                trot,
                tshift,
                v.thesis_rms_m * 1e3,
                v.thesis_inlier_fraction
            );
        }
        f.max_rot_deg = f.max_rot_deg.max(rot);
        f.max_shift_mm = f.max_shift_mm.max(shift);
        f.thesis_max_rot_deg = f.thesis_max_rot_deg.max(trot);
        f.thesis_max_shift_mm = f.thesis_max_shift_mm.max(tshift);
    }
    println!(
        "{} (seed {seed}): worst view refined {:.3}° {:.2} mm, thesis only {:.3}° {:.2} mm; registration {:.3} s",
        object.name,
        f.max_rot_deg,
        f.max_shift_mm,
        f.thesis_max_rot_deg,
        f.thesis_max_shift_mm,
        f.registration_s
    );
    f
}

fn check(object: &Object, turntable: &Turntable, seed: u64) {
    let f = run(object, turntable, seed, true);
    assert!(
        f.max_rot_deg <= 1.0,
        "{}: rotation error {:.3}° > 1°",
        object.name,
        f.max_rot_deg
    );
    assert!(
        f.max_shift_mm <= 3.0,
        "{}: translation error {:.2} mm > 3 mm",
        object.name,
        f.max_shift_mm
    );
    assert!(
        f.thesis_max_rot_deg >= f.max_rot_deg && f.thesis_max_shift_mm >= f.max_shift_mm,
        "{}: the thesis alone ({:.3}°, {:.2} mm) beat the refinement ({:.3}°, {:.2} mm)",
        object.name,
        f.thesis_max_rot_deg,
        f.thesis_max_shift_mm,
        f.max_rot_deg,
        f.max_shift_mm
    );
}

fn box_turntable() -> Turntable {
    // Gripped 6 mm and 4 mm off its centre.
    Turntable::new([0.75, 0.02], 0.3, [0.006, -0.004])
}

fn cylinder_turntable() -> Turntable {
    Turntable::new([0.72, -0.03], 0.0, [-0.005, 0.003])
}

fn ycb_turntable() -> Turntable {
    Turntable::new([0.74, 0.0], 0.4, [0.004, 0.004])
}

const YCB: [&str; 2] = ["ycb_004_sugar_box.obj", "ycb_006_mustard_bottle.obj"];

#[test]
fn box_with_rotation_noise() {
    check(&box_object(), &box_turntable(), 1);
}

#[test]
fn cylinder_with_features_with_rotation_noise() {
    check(&cylinder_with_features(), &cylinder_turntable(), 2);
}

#[test]
fn ycb_sugar_box_with_rotation_noise() {
    if let Some(object) = ycb(YCB[0]) {
        check(&object, &ycb_turntable(), 3);
    }
}

#[test]
fn ycb_mustard_bottle_with_rotation_noise() {
    if let Some(object) = ycb(YCB[1]) {
        check(&object, &ycb_turntable(), 3);
    }
}

/// The figures over 10 noise seeds per object (slow in debug):
/// `cargo test --release -p autodidact-reconstruct --test registration_sim -- --ignored --nocapture`.
#[test]
#[ignore]
fn seed_sweep() {
    let mut objects = vec![
        (box_object(), box_turntable(), 1),
        (cylinder_with_features(), cylinder_turntable(), 2),
    ];
    for file in YCB {
        if let Some(o) = ycb(file) {
            objects.push((o, ycb_turntable(), 3));
        }
    }
    let mut worst = 0.0f64;
    let mut worst_mm = 0.0f64;
    let mut thesis_best = f64::INFINITY;
    let mut slowest = 0.0f64;
    for (object, turntable, base) in &objects {
        for seed in 0..10 {
            let f = run(object, turntable, base + 10 * seed, false);
            worst = worst.max(f.max_rot_deg);
            worst_mm = worst_mm.max(f.max_shift_mm);
            thesis_best = thesis_best.min(f.thesis_max_rot_deg);
            slowest = slowest.max(f.registration_s);
        }
    }
    println!(
        "over {} runs: worst view refined {worst:.3}° {worst_mm:.2} mm; thesis alone at least {thesis_best:.3}° in every run; slowest registration {slowest:.3} s",
        objects.len() * 10
    );
}
