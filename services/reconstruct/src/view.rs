//! The input: one partial view per turn of the object, and the checks it must pass.

use nalgebra::{Isometry3, Point3};

use crate::RegistrationError;

/// One stored view (thesis 1.2.4's PC-controller snapshot).
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// What errors and reports call the view (the CLI: the file path as given).
    pub name: String,
    /// The full-resolution cloud of the object (perception's "preprocessing 2", thesis
    /// 1.2.6), in the views' frame (m). Non-finite points are skipped.
    pub points: Vec<Point3<f32>>,
    /// The low-resolution cloud the thesis computes its quality score on (1.2.6: "the low
    /// resolution PCs are used for quality score calculation"); `None`: made from `points`
    /// by a voxel grid of [`ThesisConfig::low_res_leaf_m`](crate::ThesisConfig).
    pub low_res: Option<Vec<Point3<f32>>>,
    /// Nominal rotation of the object relative to the first view (rad, right-handed about
    /// the configured axis), as the arm reports it; the first view normally 0.
    pub angle_rad: f64,
    /// The arm's turn since the previous view, as the map of this view's points into the
    /// previous view's frame (the inverse of the turn about the vertical through that turn's
    /// grasp). When every view but the first has one, the registration starts each view
    /// from the previous view's registered pose and this step, instead of the thesis' single
    /// axis: every re-grasp turns the object about another vertical.
    pub step_from_previous: Option<Isometry3<f64>>,
}

impl View {
    pub fn new(name: impl Into<String>, points: Vec<Point3<f32>>, angle_rad: f64) -> Self {
        Self {
            name: name.into(),
            points,
            low_res: None,
            angle_rad,
            step_from_previous: None,
        }
    }

    /// Adds the arm's step from the previous view (this view → previous view).
    pub fn with_step_from_previous(mut self, step: Isometry3<f64>) -> Self {
        self.step_from_previous = Some(step);
        self
    }

    /// Adds the low-resolution cloud.
    pub fn with_low_res(mut self, low_res: Vec<Point3<f32>>) -> Self {
        self.low_res = Some(low_res);
        self
    }
}

/// The nominal angles of `views` views: `given` (checked: one per view, finite) or, when
/// `None`, the thesis' `k · 2π / n` for view `k = 0 … n − 1`.
pub fn nominal_angles(views: usize, given: Option<&[f64]>) -> Result<Vec<f64>, RegistrationError> {
    match given {
        None => Ok((0..views)
            .map(|k| k as f64 * std::f64::consts::TAU / views as f64)
            .collect()),
        Some(a) if a.len() != views => Err(RegistrationError::AngleCount {
            views,
            angles: a.len(),
        }),
        Some(a) => {
            if let Some((index, &angle_rad)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(RegistrationError::BadAngle {
                    index,
                    name: format!("angle {}", index + 1),
                    angle_rad,
                });
            }
            Ok(a.to_vec())
        }
    }
}

/// A view's finite points, checked.
#[derive(Debug, Clone)]
pub(crate) struct Checked {
    pub points: Vec<Point3<f32>>,
    /// `None` when the view came without one.
    pub low_res: Option<Vec<Point3<f32>>>,
    pub skipped: usize,
}

fn finite_points(
    index: usize,
    view: &View,
    points: &[Point3<f32>],
    what: &'static str,
    min: usize,
) -> Result<Vec<Point3<f32>>, RegistrationError> {
    if points.is_empty() {
        return Err(RegistrationError::EmptyView {
            index,
            name: view.name.clone(),
            what,
        });
    }
    let finite: Vec<Point3<f32>> = points
        .iter()
        .filter(|p| p.coords.iter().all(|c| c.is_finite()))
        .copied()
        .collect();
    if finite.len() < min {
        return Err(RegistrationError::TooFewPoints {
            index,
            name: view.name.clone(),
            what,
            finite: finite.len(),
            total: points.len(),
            min,
        });
    }
    Ok(finite)
}

/// Checks every view (count, points, angles) before any work starts.
pub(crate) fn check_views(
    views: &[View],
    min_points: usize,
) -> Result<Vec<Checked>, RegistrationError> {
    if views.len() < 2 {
        return Err(RegistrationError::TooFewViews { got: views.len() });
    }
    views
        .iter()
        .enumerate()
        .map(|(index, view)| {
            if !view.angle_rad.is_finite() {
                return Err(RegistrationError::BadAngle {
                    index,
                    name: view.name.clone(),
                    angle_rad: view.angle_rad,
                });
            }
            let points = finite_points(index, view, &view.points, "cloud", min_points)?;
            let low_res = view
                .low_res
                .as_ref()
                .map(|l| finite_points(index, view, l, "low-resolution cloud", min_points))
                .transpose()?;
            Ok(Checked {
                skipped: view.points.len() - points.len(),
                points,
                low_res,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_angles_are_the_thesis_k_alpha() {
        let a = nominal_angles(4, None).unwrap();
        assert_eq!(a.len(), 4);
        assert!((a[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((a[3] - 1.5 * std::f64::consts::PI).abs() < 1e-12);
        let e = nominal_angles(3, Some(&[0.0, 1.0])).unwrap_err();
        assert_eq!(
            e,
            RegistrationError::AngleCount {
                views: 3,
                angles: 2
            }
        );
        assert!(nominal_angles(2, Some(&[0.0, f64::NAN])).is_err());
    }
}
