//! The strip of the object the views never hold: perception removes every point within its
//! `plane.table_margin_m` of the table (15 mm by default) with the table, so the merged cloud
//! of an object standing on the table ends that far above it, and a mesh closed at the
//! lowest seen height is short by as much. Beyond the thesis: an object standing on a table
//! touches it, so the lowest ring of the merged cloud is continued straight down to the
//! table plane (the plane perception reported with view 1) before the mesh is assembled.
//! The mesh's flat bottom then lies on the table and the object has its true height; the
//! walls of the hidden strip are taken as vertical, which is exact for boxes and cans and
//! off by the strip's taper otherwise.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use shared_types::config::{Validate, Validator};

/// The `[support]` table of `config/reconstruct.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupportConfig {
    /// Extend the object down to the table. Default true.
    pub enabled: bool,
    /// Only a gap up to this (m) is filled: a larger one is not perception's margin (the
    /// object did not stand on the table, or the plane is another one). Default 0.03.
    pub max_gap_m: f64,
    /// Points within this (m) above the lowest seen height form the ring that is continued
    /// down. Default 0.004.
    pub band_m: f64,
    /// Spacing of the added points along the vertical (m). Default 0.002.
    pub step_m: f64,
    /// Fraction of the points that may lie below the lowest height used (noise). Default
    /// 0.002.
    pub low_quantile: f64,
}

impl Default for SupportConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            max_gap_m: 0.03,
            band_m: 0.004,
            step_m: 0.002,
            low_quantile: 0.002,
        }
    }
}

impl Validate for SupportConfig {
    fn validate(&self, v: &mut Validator) {
        v.in_range("max_gap_m", self.max_gap_m, 0.0, 0.2);
        v.in_range("band_m", self.band_m, 0.0005, 0.05);
        v.in_range("step_m", self.step_m, 0.0005, 0.05);
        v.in_range("low_quantile", self.low_quantile, 0.0, 0.1);
    }
}

/// What [`extend_to_support`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SupportReport {
    /// Height of the lowest seen points above the plane (m).
    pub gap_m: f64,
    /// Points added below them.
    pub added: usize,
}

/// `points` with the lowest ring continued down to `plane` (`[nx, ny, nz, d]`,
/// `n · p + d = 0`, `n` up), and what was done. Unchanged when the plane is not usable
/// (zero or non-finite normal), the gap is under one step or over `max_gap_m`.
pub fn extend_to_support(
    points: &[Point3<f32>],
    plane: [f32; 4],
    config: &SupportConfig,
) -> (Vec<Point3<f32>>, SupportReport) {
    let mut out = points.to_vec();
    let n = Vector3::new(plane[0], plane[1], plane[2]).cast::<f64>();
    let norm = n.norm();
    if !config.enabled || points.is_empty() || !norm.is_finite() || norm < 1e-6 {
        return (out, SupportReport::default());
    }
    let n = n / norm;
    let d = f64::from(plane[3]) / norm;
    let height = |p: &Point3<f32>| n.dot(&p.coords.cast::<f64>()) + d;
    let mut heights: Vec<f64> = points
        .iter()
        .map(height)
        .filter(|h| h.is_finite())
        .collect();
    if heights.is_empty() {
        return (out, SupportReport::default());
    }
    let k = ((heights.len() as f64 * config.low_quantile) as usize).min(heights.len() - 1);
    let (_, low, _) = heights.select_nth_unstable_by(k, f64::total_cmp);
    let gap = *low;
    let mut report = SupportReport {
        gap_m: gap,
        added: 0,
    };
    if gap < config.step_m || gap > config.max_gap_m {
        return (out, report);
    }
    for p in points {
        let h = height(p);
        if !(h >= gap && h <= gap + config.band_m) {
            continue;
        }
        let steps = (h / config.step_m).ceil() as usize;
        for j in 1..=steps {
            // The last step lands on the plane.
            let down = (j as f64 * config.step_m).min(h);
            out.push(Point3::from(p.coords - (n * down).cast::<f32>()));
            report.added += 1;
        }
    }
    (out, report)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four walls of a 4 × 6 cm box standing on z = 0.5, seen from 0.515 to 0.6.
    fn walls() -> Vec<Point3<f32>> {
        let mut v = Vec::new();
        for iz in 0..=42 {
            let z = 0.515 + iz as f32 * 0.002;
            for i in 0..=20 {
                let t = i as f32 / 20.0;
                v.push(Point3::new(-0.02 + 0.04 * t, -0.03, z));
                v.push(Point3::new(-0.02 + 0.04 * t, 0.03, z));
                v.push(Point3::new(-0.02, -0.03 + 0.06 * t, z));
                v.push(Point3::new(0.02, -0.03 + 0.06 * t, z));
            }
        }
        v
    }

    #[test]
    fn the_lowest_ring_reaches_the_table() {
        let pts = walls();
        let (out, r) = extend_to_support(&pts, [0.0, 0.0, 1.0, -0.5], &SupportConfig::default());
        assert!((r.gap_m - 0.015).abs() < 1e-4, "{r:?}");
        assert!(r.added > 0 && out.len() == pts.len() + r.added);
        let low = out.iter().map(|p| p.z).fold(f32::MAX, f32::min);
        assert!((low - 0.5).abs() < 1e-5, "lowest {low}");
        // Straight down: the added points keep the walls' footprint.
        for p in &out[pts.len()..] {
            assert!(p.x.abs() <= 0.0201 && p.y.abs() <= 0.0301, "{p}");
            assert!(p.z >= 0.5 - 1e-5 && p.z < 0.515 + 0.004, "{p}");
        }
    }

    #[test]
    fn no_plane_a_large_gap_or_none_leaves_the_points() {
        let pts = walls();
        let c = SupportConfig::default();
        for plane in [[0.0; 4], [f32::NAN, 0.0, 1.0, 0.0], [0.0, 0.0, 1.0, -0.4]] {
            let (out, r) = extend_to_support(&pts, plane, &c);
            assert_eq!((out.len(), r.added), (pts.len(), 0), "{plane:?}");
        }
        // Already on the table.
        let (out, _) = extend_to_support(&pts, [0.0, 0.0, 1.0, -0.515], &c);
        assert_eq!(out.len(), pts.len());
        let off = SupportConfig {
            enabled: false,
            ..c
        };
        assert_eq!(
            extend_to_support(&pts, [0.0, 0.0, 1.0, -0.5], &off).1.added,
            0
        );
        assert_eq!(extend_to_support(&[], [0.0, 0.0, 1.0, -0.5], &c).1.added, 0);
    }
}
