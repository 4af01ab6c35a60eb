//! Tracking (thesis 1.2.3): lock one cluster, follow its centroid, lose it, lock another.
//!
//! * **Searching**: no lock. The largest cluster (with at least `min_lock_points`) is locked.
//! * **Tracking**: each frame, the cluster whose centroid is nearest to the stored centroid,
//!   within `max_jump_m`, is the object; its centroid is stored.
//! * **Lost**: no cluster within range this frame; the tracker keeps the lock and waits,
//!   counting misses ("trying to re-track the object").
//! * **Retracking**: found again after misses (one frame, then Tracking).
//! * After `max_misses` misses in a row the object is released and the next frame locks a new
//!   one (a new track id).
//!
//! While locked, preprocessing only looks at a neighbourhood of the stored centroid (fig. 1.9,
//! [`Tracker::focus`]).

use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use shared_types::msg::tracked::TrackStatus;

/// Parameters of the [`Tracker`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerParams {
    /// Largest centroid move (m) between frames that still counts as the same object. Default 0.05.
    pub max_jump_m: f32,
    /// Misses in a row after which the object is lost and a new one is locked. Default 10.
    pub max_misses: u32,
    /// Smallest cluster (downsampled points) worth locking. Default 30.
    pub min_lock_points: usize,
    /// Half-size (m) of the box around the tracked centroid that preprocessing keeps while
    /// locked (fig. 1.9). Default 0.25.
    pub focus_half_size_m: f32,
    /// Once the tracked object was seen whole, the box shrinks to the object's own box
    /// grown by `max_jump_m` and this margin (m) (and the table below it), within the
    /// neighbourhood above; a miss, or an object reaching the box's side, widens it again.
    /// Default 0.03.
    pub focus_margin_m: f32,
    /// While locked, read only the pixels of an organized frame that can see the focus box
    /// (`focus_window`): what is found is the same, the rest of the frame is not read.
    /// Default true.
    pub focus_window: bool,
}

impl Default for TrackerParams {
    fn default() -> Self {
        Self {
            max_jump_m: 0.05,
            max_misses: 10,
            min_lock_points: 30,
            focus_half_size_m: 0.25,
            focus_margin_m: 0.03,
            focus_window: true,
        }
    }
}

/// A cluster as the tracker sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub centroid: Point3<f32>,
    pub points: usize,
}

/// The tracker's verdict for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackUpdate {
    pub status: TrackStatus,
    /// Track id (1, 2, …; 0 while searching).
    pub track_id: u32,
    /// Index of the tracked object among this frame's candidates.
    pub candidate: Option<usize>,
    /// Frames since the lock.
    pub frames_tracked: u32,
    /// Misses in a row so far.
    pub misses: u32,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Lock {
    id: u32,
    centroid: Point3<f32>,
    misses: u32,
    frames: u32,
}

/// The tracking state machine.
#[derive(Debug, Clone, Default)]
pub struct Tracker {
    params: TrackerParams,
    lock: Option<Lock>,
    last_id: u32,
}

impl Tracker {
    pub fn new(params: TrackerParams) -> Self {
        Self {
            params,
            lock: None,
            last_id: 0,
        }
    }

    pub fn params(&self) -> &TrackerParams {
        &self.params
    }

    /// The stored centroid while an object is locked.
    pub fn locked_centroid(&self) -> Option<Point3<f32>> {
        self.lock.map(|l| l.centroid)
    }

    /// The box preprocessing should keep (fig. 1.9): `(centre, half size)` while locked.
    pub fn focus(&self) -> Option<(Point3<f32>, f32)> {
        self.lock
            .map(|l| (l.centroid, self.params.focus_half_size_m))
    }

    /// Forgets the lock (e.g. the supervisor starts a new timeline).
    pub fn reset(&mut self) {
        self.lock = None;
    }

    /// Feeds one frame's clusters (largest first).
    pub fn update(&mut self, candidates: &[Candidate]) -> TrackUpdate {
        let Some(lock) = self.lock.as_mut() else {
            let first = candidates
                .iter()
                .position(|c| c.points >= self.params.min_lock_points);
            return match first {
                Some(i) => {
                    self.last_id += 1;
                    self.lock = Some(Lock {
                        id: self.last_id,
                        centroid: candidates[i].centroid,
                        misses: 0,
                        frames: 1,
                    });
                    TrackUpdate {
                        status: TrackStatus::Tracking,
                        track_id: self.last_id,
                        candidate: Some(i),
                        frames_tracked: 1,
                        misses: 0,
                    }
                }
                None => TrackUpdate {
                    status: TrackStatus::Searching,
                    track_id: 0,
                    candidate: None,
                    frames_tracked: 0,
                    misses: 0,
                },
            };
        };
        let nearest = candidates
            .iter()
            .enumerate()
            .map(|(i, c)| (i, (c.centroid - lock.centroid).norm()))
            .filter(|(_, d)| *d <= self.params.max_jump_m)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match nearest {
            Some((i, _)) => {
                let status = if lock.misses > 0 {
                    TrackStatus::Retracking
                } else {
                    TrackStatus::Tracking
                };
                lock.centroid = candidates[i].centroid;
                lock.misses = 0;
                lock.frames += 1;
                TrackUpdate {
                    status,
                    track_id: lock.id,
                    candidate: Some(i),
                    frames_tracked: lock.frames,
                    misses: 0,
                }
            }
            None => {
                lock.misses += 1;
                let update = TrackUpdate {
                    status: TrackStatus::Lost,
                    track_id: lock.id,
                    candidate: None,
                    frames_tracked: lock.frames,
                    misses: lock.misses,
                };
                if lock.misses >= self.params.max_misses {
                    self.lock = None;
                }
                update
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f32, points: usize) -> Candidate {
        Candidate {
            centroid: Point3::new(x, 0.0, 0.5),
            points,
        }
    }

    #[test]
    fn locks_the_largest_follows_it_loses_it_and_locks_another() {
        let mut t = Tracker::new(TrackerParams {
            max_misses: 3,
            ..Default::default()
        });
        assert_eq!(t.update(&[]).status, TrackStatus::Searching);
        // Largest first: locks the first big enough.
        let u = t.update(&[at(0.5, 200), at(0.9, 100)]);
        assert_eq!(
            (u.status, u.track_id, u.candidate),
            (TrackStatus::Tracking, 1, Some(0))
        );
        // Follows it while it moves 3 cm per frame, even when another cluster is larger.
        for k in 1..=5 {
            let x = 0.5 + 0.03 * k as f32;
            let u = t.update(&[at(0.2, 500), at(x, 150)]);
            assert_eq!(
                (u.status, u.candidate),
                (TrackStatus::Tracking, Some(1)),
                "frame {k}"
            );
        }
        assert!((t.locked_centroid().unwrap().x - 0.65).abs() < 1e-6);
        // Gone for two frames, then back: re-tracked, same id.
        assert_eq!(t.update(&[at(0.2, 500)]).status, TrackStatus::Lost);
        assert_eq!(t.update(&[at(0.2, 500)]).misses, 2);
        let u = t.update(&[at(0.2, 500), at(0.66, 150)]);
        assert_eq!((u.status, u.track_id), (TrackStatus::Retracking, 1));
        assert_eq!(t.update(&[at(0.66, 150)]).status, TrackStatus::Tracking);
        // Gone for max_misses frames: released; the next frame locks the largest anew.
        for _ in 0..3 {
            assert_eq!(t.update(&[at(0.2, 500)]).status, TrackStatus::Lost);
        }
        assert!(t.focus().is_none());
        let u = t.update(&[at(0.2, 500)]);
        assert_eq!(
            (u.status, u.track_id, u.candidate),
            (TrackStatus::Tracking, 2, Some(0))
        );
    }

    #[test]
    fn a_jump_beyond_the_range_is_a_miss_not_a_follow() {
        let mut t = Tracker::new(TrackerParams::default());
        t.update(&[at(0.5, 100)]);
        let u = t.update(&[at(0.56, 100)]);
        assert_eq!(u.status, TrackStatus::Lost);
        assert_eq!(t.focus().unwrap().1, 0.25);
    }

    #[test]
    fn small_clusters_are_not_locked() {
        let mut t = Tracker::new(TrackerParams::default());
        assert_eq!(t.update(&[at(0.5, 10)]).status, TrackStatus::Searching);
    }
}
