//! The whole registration: checks, thesis 1.2.5, refinement, merge, quality.

use std::time::Instant;

use nalgebra::{Isometry3, Point3};

use crate::geometry::{twist_angle, wrap_angle};
use crate::merge::{merge_points, voxel_downsample};
use crate::refine::{
    AxisFit, Surface, ViewRefinement, estimate_normals, leave_one_out, refine, refine_views,
};
use crate::thesis::{AxisSearch, search_rotation_point, thesis_poses};
use crate::view::check_views;
use crate::{Axis, RegistrationConfig, RegistrationError, View};

/// The result for one view.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewResult {
    pub name: String,
    /// As given (rad).
    pub nominal_angle_rad: f64,
    /// The thesis' pose: the turn back by the nominal angle about the axis through `p_rot`
    /// (view → first view).
    pub thesis_pose: Isometry3<f64>,
    /// The registered pose (view → first view): the refined one, or the thesis' when the
    /// refinement is off. Identity for the first view.
    pub pose: Isometry3<f64>,
    /// The object's turn relative to the first view that `pose` implies (rad, about the
    /// axis, the nominal's turn nearest to it): compare with `nominal_angle_rad`.
    pub angle_rad: f64,
    /// Leave-one-out quality of `pose`: RMS point-to-plane distance (m) of this view's ICP
    /// points to all the other registered views, over the pairs within
    /// `refine.min_correspondence_m` …
    pub rms_m: f64,
    /// … and the fraction of its points that have such a pair (parts no other view sees
    /// count as unmatched, so 1.0 is not reached).
    pub inlier_fraction: f64,
    /// The same two figures for `thesis_pose`.
    pub thesis_rms_m: f64,
    pub thesis_inlier_fraction: f64,
    /// Finite points used, and non-finite points skipped.
    pub points: usize,
    pub skipped_non_finite: usize,
    /// Points ICP worked on (voxel grid, with a normal).
    pub icp_points: usize,
    /// What the refinement's stage 2 did; `None` for the first view and without
    /// refinement.
    pub refinement: Option<ViewRefinement>,
}

/// Time per step (s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timings {
    /// Thesis 1.2.5: low-resolution views, centroid, the ΔR search, the poses.
    pub thesis_s: f64,
    /// ICP views and normals, and the ICP itself.
    pub refine_s: f64,
    /// Moving the full-resolution views, voxel grid, outlier removal.
    pub merge_s: f64,
    /// The leave-one-out quality figures.
    pub quality_s: f64,
    pub total_s: f64,
}

/// Everything a registration produces.
#[derive(Debug, Clone, PartialEq)]
pub struct Registration {
    pub axis: Axis,
    /// Thesis 1.2.5's search (centroid, `v_init`, r, Q, `r_opt`, `p_rot`).
    pub search: AxisSearch,
    /// The refinement's stage 1: the fitted axis and turns (`None` without refinement).
    pub axis_fit: Option<AxisFit>,
    /// One per view, in input order.
    pub views: Vec<ViewResult>,
    /// The merged cloud in the first view's frame (voxel grid, outliers removed).
    pub merged: Vec<Point3<f32>>,
    /// Points before the merge's voxel grid.
    pub merged_input_points: usize,
    pub timings: Timings,
}

/// Each view's pose (view → first view) from the steps (view → previous view).
fn compose(steps: &[Isometry3<f64>]) -> Vec<Isometry3<f64>> {
    let mut pose = Isometry3::identity();
    steps
        .iter()
        .map(|s| {
            pose *= s;
            pose
        })
        .collect()
}

/// Registers `views` (all in one fixed frame, the object turned between them) seen by a
/// camera at `camera` in that frame: thesis 1.2.5, then the refinement when
/// `config.refine.enabled`, then the merge.
///
/// Fails, before any work, on a bad configuration, a non-finite camera, fewer than 2
/// views, a view that is empty or has fewer than `config.min_points_per_view` finite
/// points (its full- or low-resolution cloud), or a non-finite nominal angle; every view
/// error names the view.
pub fn register(
    views: &[View],
    camera: &Point3<f64>,
    config: &RegistrationConfig,
) -> Result<Registration, RegistrationError> {
    let start = Instant::now();
    config.check()?;
    if !camera.coords.iter().all(|c| c.is_finite()) {
        return Err(RegistrationError::BadCamera([camera.x, camera.y, camera.z]));
    }
    let checked = check_views(views, config.min_points_per_view)?;
    let axis = config.axis.vector();

    // Thesis 1.2.5 on the low-resolution views.
    let low: Vec<Point3<f32>> = checked
        .iter()
        .flat_map(|c| match &c.low_res {
            Some(l) => l.clone(),
            None => voxel_downsample(&c.points, config.thesis.low_res_leaf_m),
        })
        .collect();
    let search = search_rotation_point(&low, camera, &axis, &config.thesis)?;
    let angles: Vec<f64> = views.iter().map(|v| v.angle_rad).collect();
    let mut starts = thesis_poses(&search.p_rot, &axis, &angles);
    // The first view defines the frame; with a nonzero first angle the others are
    // turned relative to it.
    let first = starts[0].inverse();
    for s in &mut starts {
        *s = first * *s;
    }
    let thesis_done = Instant::now();

    // Refinement.
    let surfaces: Vec<Surface> = checked
        .iter()
        .map(|c| {
            estimate_normals(
                &voxel_downsample(&c.points, config.refine.leaf_m),
                config.refine.normal_neighbours,
                camera,
                config.refine.max_incidence_deg,
                config.refine.incidence_power,
                config.refine.smooth,
            )
        })
        .collect();
    // The arm's steps, when every view after the first has one.
    let arm_steps: Option<Vec<Isometry3<f64>>> = views
        .iter()
        .enumerate()
        .map(|(k, v)| match k {
            0 => Some(Isometry3::identity()),
            _ => v.step_from_previous,
        })
        .collect();
    let (poses, axis_fit, reports) = if let Some(steps) = &arm_steps {
        if config.refine.enabled {
            let (poses, reports) = refine_views(
                &surfaces,
                compose(steps),
                Some(steps),
                &axis,
                &config.refine,
            );
            (poses, None, reports)
        } else {
            (compose(steps), None, vec![None; views.len()])
        }
    } else if config.refine.enabled {
        let relative: Vec<f64> = angles.iter().map(|a| a - angles[0]).collect();
        let (poses, fit, reports) =
            refine(&surfaces, &search.p_rot, &relative, &axis, &config.refine);
        (poses, Some(fit), reports)
    } else {
        (starts.clone(), None, vec![None; views.len()])
    };
    let refine_done = Instant::now();

    // Merge the full-resolution views.
    let mut all = Vec::with_capacity(checked.iter().map(|c| c.points.len()).sum());
    for (c, pose) in checked.iter().zip(&poses) {
        let pose = pose.cast::<f32>();
        all.extend(c.points.iter().map(|p| pose * p));
    }
    let merged = merge_points(&all, &config.merge);
    let merge_done = Instant::now();

    let dist = config.refine.min_correspondence_m;
    let quality = leave_one_out(&surfaces, &poses, dist, &config.refine);
    let thesis_quality = if config.refine.enabled {
        leave_one_out(&surfaces, &starts, dist, &config.refine)
    } else {
        quality.clone()
    };
    let end = Instant::now();

    let results = views
        .iter()
        .enumerate()
        .map(|(k, view)| {
            let nominal = view.angle_rad - views[0].angle_rad;
            let turn = -twist_angle(&poses[k].rotation, &axis);
            ViewResult {
                name: view.name.clone(),
                nominal_angle_rad: view.angle_rad,
                thesis_pose: starts[k],
                pose: poses[k],
                angle_rad: view.angle_rad + wrap_angle(turn - nominal),
                rms_m: quality[k].0,
                inlier_fraction: quality[k].1,
                thesis_rms_m: thesis_quality[k].0,
                thesis_inlier_fraction: thesis_quality[k].1,
                points: checked[k].points.len(),
                skipped_non_finite: checked[k].skipped,
                icp_points: surfaces[k].len(),
                refinement: reports[k],
            }
        })
        .collect();
    Ok(Registration {
        axis: config.axis,
        search,
        axis_fit,
        views: results,
        merged_input_points: all.len(),
        merged,
        timings: Timings {
            thesis_s: (thesis_done - start).as_secs_f64(),
            refine_s: (refine_done - thesis_done).as_secs_f64(),
            merge_s: (merge_done - refine_done).as_secs_f64(),
            quality_s: (end - merge_done).as_secs_f64(),
            total_s: (end - start).as_secs_f64(),
        },
    })
}
