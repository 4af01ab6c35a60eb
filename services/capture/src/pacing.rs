//! When the next frame goes out: at a fixed rate, or as soon as subscribers take it.
//!
//! A fixed rate follows an absolute schedule (`start + k / rate`), so a late frame does not
//! push every later frame back; when more than one period behind, the schedule restarts
//! from now instead of bursting to catch up, and the skipped slots are counted.

/// How frames are paced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// Frames per second.
    Rate { hz: f64 },
    /// No waiting: the transport's back-pressure paces the producer.
    AsFastAsPossible,
    /// As far apart as the frames were recorded (their origin stamps).
    Recorded,
}

/// The schedule of one run.
#[derive(Debug, Clone)]
pub struct Schedule {
    period_ns: Option<u64>,
    next_ns: Option<u64>,
    recorded: bool,
    /// Recorded timing: (local time, origin stamp) of the frame the schedule is anchored to.
    anchor: Option<(u64, u64)>,
    last_origin_ns: u64,
    /// Slots given up because a frame was more than a period late.
    pub overruns: u64,
}

impl Schedule {
    pub fn new(pacing: Pacing) -> Self {
        let period_ns = match pacing {
            Pacing::Rate { hz } => Some((1e9 / hz).round().max(1.0) as u64),
            Pacing::AsFastAsPossible | Pacing::Recorded => None,
        };
        Self {
            period_ns,
            next_ns: None,
            recorded: pacing == Pacing::Recorded,
            anchor: None,
            last_origin_ns: 0,
            overruns: 0,
        }
    }

    /// The time (monotonic ns) a frame recorded at `origin_ns` (Unix ns) is due: as long
    /// after the first frame as it was recorded after it. A frame late by more than 100 ms
    /// goes at once and is counted, but none is skipped (a replay must hand downstream every
    /// frame it recorded). A recording that starts again (a loop) re-anchors. Without
    /// recorded timing this is [`Self::next_due`].
    pub fn due_for_recorded(&mut self, now_ns: u64, origin_ns: u64) -> Option<u64> {
        if !self.recorded {
            return self.next_due(now_ns);
        }
        let anchor = match self.anchor {
            Some(a) if origin_ns >= self.last_origin_ns => a,
            _ => *self.anchor.insert((now_ns, origin_ns)),
        };
        self.last_origin_ns = origin_ns;
        let due = anchor.0 + (origin_ns - anchor.1);
        if now_ns > due + 100_000_000 {
            self.overruns += 1;
        }
        Some(due.max(now_ns))
    }

    /// Whether frames need their origin stamps ([`Pacing::Recorded`]).
    pub fn needs_origin(&self) -> bool {
        self.recorded
    }

    /// The time (monotonic ns) the next frame is due, given `now_ns`; `None` = now.
    pub fn next_due(&mut self, now_ns: u64) -> Option<u64> {
        let period = self.period_ns?;
        let due = *self.next_ns.get_or_insert(now_ns);
        if now_ns > due + period {
            self.overruns += (now_ns - due) / period;
            self.next_ns = Some(now_ns + period);
            return Some(now_ns);
        }
        self.next_ns = Some(due + period);
        Some(due)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_rate_follows_an_absolute_schedule() {
        let mut s = Schedule::new(Pacing::Rate { hz: 10.0 });
        assert_eq!(s.next_due(1_000), Some(1_000));
        // A frame that took 30 ms does not shift the next slot.
        assert_eq!(s.next_due(31_000_000), Some(100_001_000));
        assert_eq!(s.next_due(100_001_000), Some(200_001_000));
        assert_eq!(s.overruns, 0);
    }

    #[test]
    fn falling_far_behind_restarts_instead_of_bursting() {
        let mut s = Schedule::new(Pacing::Rate { hz: 100.0 });
        s.next_due(0);
        // 55 ms late for the 10 ms slot.
        assert_eq!(s.next_due(65_000_000), Some(65_000_000));
        assert_eq!(s.overruns, 5);
        assert_eq!(s.next_due(65_000_000), Some(75_000_000));
    }

    #[test]
    fn recorded_timing_keeps_the_recorded_gaps_and_skips_nothing() {
        let mut s = Schedule::new(Pacing::Recorded);
        let t0 = 1_700_000_000_000_000_000;
        assert_eq!(s.due_for_recorded(1_000, t0), Some(1_000));
        // Recorded 100 ms and 250 ms after the first frame.
        assert_eq!(
            s.due_for_recorded(5_000, t0 + 100_000_000),
            Some(100_001_000)
        );
        assert_eq!(
            s.due_for_recorded(100_002_000, t0 + 250_000_000),
            Some(250_001_000)
        );
        // Half a second late: at once, counted, not skipped.
        assert_eq!(
            s.due_for_recorded(800_000_000, t0 + 300_000_000),
            Some(800_000_000)
        );
        assert_eq!(s.overruns, 1);
        // The recording starts again: anchored anew.
        assert_eq!(s.due_for_recorded(900_000_000, t0), Some(900_000_000));
        assert_eq!(
            s.due_for_recorded(900_000_000, t0 + 40_000_000),
            Some(940_000_000)
        );
    }

    #[test]
    fn as_fast_as_possible_never_waits() {
        let mut s = Schedule::new(Pacing::AsFastAsPossible);
        assert_eq!(s.next_due(5), None);
        assert_eq!(s.next_due(6), None);
    }
}
