//! Thesis 2.2.3, grasp points for special viewpoint alignments.
//!
//! When no side of the object near the finger tips is visible (a box seen straight from the
//! front, fig. 2.10), the sides are assumed to be at least plane surfaces within the outline
//! of the top, and the first estimate of 2.2.1 is the grasp: it goes to the evaluation of
//! 2.2.5 unchanged. There is no quality score on this path (thesis table 4.2, note *1).

use crate::grasp_points::GraspPoints;

/// The candidate list of the special path: the first estimate alone.
pub fn special_viewpoint_candidates(first: &GraspPoints) -> Vec<GraspPoints> {
    vec![*first]
}
