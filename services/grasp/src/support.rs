//! Thesis 2.2.2, support point evaluation: are there points on the object's sides near the
//! first estimate's finger tips? If so the surface path (2.2.4) refines the grasp; if not the
//! special viewpoint path (2.2.3) keeps the first estimate.

use nalgebra::Point3;

/// Eq. 2.15: pc₂ᶜᵘᵗ, the points of pc₁ᶜᵘᵗ clear of the top and of the bottom by Δ_cut:
/// `z_min + Δ_cut < p.z < z_max − Δ_cut`.
///
/// `z_min` is the lowest point of the whole object (pc_init), not of pc₁ᶜᵘᵗ: fig. 2.9 says
/// the bottom is cut only when the object is shallower than the grasp depth, which holds for
/// pc_init's z_min only (pc₁ᶜᵘᵗ's is always within the grasp depth of the top).
pub fn cut_top_and_bottom(
    cut1: &[Point3<f32>],
    z_min_init: f32,
    z_max: f32,
    delta_cut_m: f32,
) -> Vec<Point3<f32>> {
    cut1.iter()
        .filter(|p| z_min_init + delta_cut_m < p.z && p.z < z_max - delta_cut_m)
        .copied()
        .collect()
}

/// Eq. 2.16–2.19: the indices into pc₂ᶜᵘᵗ of the support points of one finger tip, those
/// nearer the tip in x, y than Φ_sup times the farthest point of pc₂ᶜᵘᵗ (eq. 2.16 measures
/// the farthest distance in 3D, eq. 2.18 the candidates in x, y: both as written).
pub fn support_points(cut2: &[Point3<f32>], tip: &Point3<f32>, phi_sup: f32) -> Vec<usize> {
    let d_sup = cut2
        .iter()
        .map(|p| (p - tip).norm())
        .fold(0.0_f32, f32::max);
    let limit = phi_sup * d_sup;
    cut2.iter()
        .enumerate()
        .filter(|(_, p)| ((p.x - tip.x).powi(2) + (p.y - tip.y).powi(2)).sqrt() < limit)
        .map(|(i, _)| i)
        .collect()
}

/// The outcome of 2.2.2 for both tips.
#[derive(Debug, Clone, PartialEq)]
pub struct Support {
    /// pc_tip1^support, indices into pc₂ᶜᵘᵗ.
    pub tip1: Vec<usize>,
    /// pc_tip2^support.
    pub tip2: Vec<usize>,
}

impl Support {
    /// The surface path needs support on both sides. "If there is no support point which
    /// fulfils the condition in both equations" is read as: either side empty → 2.2.3; an
    /// antipodal grasp refined on one side only would have nothing to align the other to.
    pub fn usable(&self) -> bool {
        !self.tip1.is_empty() && !self.tip2.is_empty()
    }
}

/// Eq. 2.16–2.19 for both tips.
pub fn evaluate_support(
    cut2: &[Point3<f32>],
    tip1: &Point3<f32>,
    tip2: &Point3<f32>,
    phi_sup: f32,
) -> Support {
    Support {
        tip1: support_points(cut2, tip1, phi_sup),
        tip2: support_points(cut2, tip2, phi_sup),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_band_excludes_top_and_bottom() {
        let pts: Vec<_> = (0..=30)
            .map(|i| Point3::new(0.0, 0.0, 0.5 + i as f32 * 0.001))
            .collect();
        let band = cut_top_and_bottom(&pts, 0.5, 0.53, 0.01);
        assert!(band.iter().all(|p| p.z > 0.51 && p.z < 0.52));
        assert_eq!(band.len(), 9);
    }

    #[test]
    fn far_side_has_no_support_near_side_has() {
        // A line of side points at y = 0.02 (the visible face), tips at y = ±0.035.
        let band: Vec<_> = (-15..=15)
            .map(|i| Point3::new(0.7 + i as f32 * 0.002, 0.02, 0.55))
            .collect();
        let s = evaluate_support(
            &band,
            &Point3::new(0.7, 0.035, 0.55),
            &Point3::new(0.7, -0.035, 0.55),
            0.75,
        );
        assert!(!s.tip1.is_empty());
        assert!(
            s.tip2.is_empty(),
            "55 mm to the line, farthest 63 mm: 0.75·63 < 55"
        );
        assert!(!s.usable());
    }
}
