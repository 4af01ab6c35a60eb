//! The motion of one emulated module's axis: a joint (rad) or the gripper's jaw distance (m).
//!
//! Moves to a target with a trapezoidal velocity profile within the velocity and acceleration
//! limits (hardware reference 4.6), at a constant velocity, or following the set-points of
//! interpolated position mode (CiA 402 mode 7: the drive moves to each set-point within one
//! SYNC period). Soft limits stop it; exceeding the following-error window while following
//! set-points is a fault (the reference's tow error). Integration is explicit, at the tick the
//! emulator runs (1–10 ms).

/// What the axis is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    Idle,
    /// To a position with the profile limits.
    ToPosition(f32),
    /// At a velocity until stopped or a limit.
    Velocity(f32),
    /// Decelerating to rest at the profile deceleration.
    Stopping,
    /// Following interpolated-position set-points: reach `target` at the end of the period.
    Following {
        target: f32,
        velocity: f32,
    },
}

/// Why a motion ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionEvent {
    /// The position target was reached.
    Reached(f32),
    /// A soft limit stopped a velocity motion: the lower (`false`) or upper one.
    SoftLimit { upper: bool, position: f32 },
    /// A stop finished.
    Stopped(f32),
    /// A set-point asked for more than the velocity limit: following error.
    FollowingError { demanded: f32, limit: f32 },
    /// Something in the way (the gripper closing on an object): blocked at `position`.
    Blocked(f32),
}

/// Limits of one axis, SI units (rad or m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisLimits {
    pub max_velocity: f32,
    pub max_acceleration: f32,
    pub soft_low: f32,
    pub soft_high: f32,
}

/// One axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub limits: AxisLimits,
    pub position: f32,
    pub velocity: f32,
    /// Profile velocity and acceleration for position moves (at most the limits).
    pub profile_velocity: f32,
    pub profile_acceleration: f32,
    pub motion: Motion,
    /// An obstacle the axis cannot pass while moving in its direction: the gripper's jaws
    /// on an object (jaw distance ≥ this). `None`: free.
    pub obstacle: Option<f32>,
}

impl Axis {
    pub fn new(limits: AxisLimits, position: f32) -> Self {
        Self {
            limits,
            position,
            velocity: 0.0,
            profile_velocity: 0.1 * limits.max_velocity,
            profile_acceleration: 0.1 * limits.max_acceleration,
            motion: Motion::Idle,
            obstacle: None,
        }
    }

    pub fn is_moving(&self) -> bool {
        !matches!(self.motion, Motion::Idle)
    }

    /// Starts a position move; refuses a target outside the soft limits (the caller answers
    /// with the protocol's "value limit" error). Returns the profile's estimated duration (s).
    pub fn move_to(&mut self, target: f32) -> Result<f32, f32> {
        if !target.is_finite() || target < self.limits.soft_low || target > self.limits.soft_high {
            return Err(target);
        }
        self.motion = Motion::ToPosition(target);
        Ok(self.estimate(target))
    }

    /// Duration of a rest-to-rest trapezoid to `target` with the profile limits (s).
    pub fn estimate(&self, target: f32) -> f32 {
        let d = (target - self.position).abs();
        let v = self
            .profile_velocity
            .min(self.limits.max_velocity)
            .max(1e-9);
        let a = self
            .profile_acceleration
            .min(self.limits.max_acceleration)
            .max(1e-9);
        if d * a < v * v {
            2.0 * (d / a).sqrt()
        } else {
            d / v + v / a
        }
    }

    /// Runs at `velocity` (clamped to the limit) until stopped or a soft limit.
    pub fn move_velocity(&mut self, velocity: f32) {
        let v = velocity.clamp(-self.limits.max_velocity, self.limits.max_velocity);
        self.motion = Motion::Velocity(v);
    }

    /// Decelerates to rest.
    pub fn stop(&mut self) {
        if self.is_moving() {
            self.motion = Motion::Stopping;
        }
    }

    /// Stops at once (emergency stop, quick stop): velocity zero this tick.
    pub fn halt(&mut self) {
        self.velocity = 0.0;
        self.motion = Motion::Idle;
    }

    /// An interpolated-position set-point to reach within `period` s. A set-point the
    /// velocity limit cannot reach in time is a following error: the axis halts.
    pub fn follow(&mut self, target: f32, period: f32) -> Option<MotionEvent> {
        let period = period.max(1e-4);
        let velocity = (target - self.position) / period;
        if !target.is_finite() || velocity.abs() > self.limits.max_velocity * 1.05 {
            self.halt();
            return Some(MotionEvent::FollowingError {
                demanded: velocity,
                limit: self.limits.max_velocity,
            });
        }
        self.motion = Motion::Following { target, velocity };
        None
    }

    /// Advances `dt` seconds.
    pub fn step(&mut self, dt: f32) -> Option<MotionEvent> {
        let a_max = self.profile_acceleration.min(self.limits.max_acceleration);
        let event = match self.motion {
            Motion::Idle => {
                self.velocity = 0.0;
                None
            }
            Motion::Following { target, velocity } => {
                let next = self.position + velocity * dt;
                let passed =
                    (velocity >= 0.0 && next >= target) || (velocity < 0.0 && next <= target);
                if passed {
                    self.position = target;
                    self.velocity = 0.0;
                    self.motion = Motion::Idle;
                } else {
                    self.position = next;
                    self.velocity = velocity;
                }
                None
            }
            Motion::ToPosition(target) => {
                let v_max = self.profile_velocity.min(self.limits.max_velocity);
                let d = target - self.position;
                let dir = d.signum();
                let stopping = self.velocity * self.velocity / (2.0 * a_max.max(1e-9));
                let v_wanted = if d.abs() <= stopping + v_max * dt {
                    // Brake so as to arrive at rest.
                    dir * (2.0 * a_max * d.abs()).sqrt().min(v_max)
                } else {
                    dir * v_max
                };
                self.velocity = approach(self.velocity, v_wanted, a_max * dt);
                let next = self.position + self.velocity * dt;
                if (target - next) * dir <= 0.0 || d.abs() < 1e-6 {
                    self.position = target;
                    self.velocity = 0.0;
                    self.motion = Motion::Idle;
                    Some(MotionEvent::Reached(target))
                } else {
                    self.position = next;
                    None
                }
            }
            Motion::Velocity(v) => {
                self.velocity = approach(self.velocity, v, a_max * dt);
                self.position += self.velocity * dt;
                None
            }
            Motion::Stopping => {
                self.velocity = approach(self.velocity, 0.0, a_max * dt);
                self.position += self.velocity * dt;
                if self.velocity == 0.0 {
                    self.motion = Motion::Idle;
                    Some(MotionEvent::Stopped(self.position))
                } else {
                    None
                }
            }
        };
        if event.is_some() {
            return event;
        }
        self.check_bounds()
    }

    /// Soft limits and the obstacle.
    fn check_bounds(&mut self) -> Option<MotionEvent> {
        if let Some(o) = self.obstacle
            && self.velocity < 0.0
            && self.position <= o
        {
            self.position = o;
            self.halt();
            return Some(MotionEvent::Blocked(o));
        }
        let (lo, hi) = (self.limits.soft_low, self.limits.soft_high);
        if self.position < lo || self.position > hi {
            let upper = self.position > hi;
            self.position = self.position.clamp(lo, hi);
            self.halt();
            return Some(MotionEvent::SoftLimit {
                upper,
                position: self.position,
            });
        }
        None
    }
}

fn approach(v: f32, target: f32, dv: f32) -> f32 {
    if v < target {
        (v + dv).min(target)
    } else {
        (v - dv).max(target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint() -> Axis {
        let mut a = Axis::new(
            AxisLimits {
                max_velocity: 1.0,
                max_acceleration: 2.0,
                soft_low: -3.0,
                soft_high: 3.0,
            },
            0.0,
        );
        a.profile_velocity = 1.0;
        a.profile_acceleration = 2.0;
        a
    }

    fn run(a: &mut Axis, seconds: f32, dt: f32) -> (Vec<MotionEvent>, f32, f32) {
        let mut events = Vec::new();
        let (mut vmax, mut amax, mut last_v) = (0.0f32, 0.0f32, a.velocity);
        for _ in 0..(seconds / dt) as usize {
            if let Some(e) = a.step(dt) {
                // The arrival step snaps to rest from the last (small) velocity.
                events.push(e);
            } else {
                amax = amax.max(((a.velocity - last_v) / dt).abs());
            }
            vmax = vmax.max(a.velocity.abs());
            last_v = a.velocity;
        }
        (events, vmax, amax)
    }

    #[test]
    fn a_move_reaches_its_target_within_the_limits_in_the_estimated_time() {
        let mut a = joint();
        let t = a.move_to(2.0).unwrap();
        assert!((t - 2.5).abs() < 1e-4, "2 rad at 1 rad/s, 2 rad/s²: {t}");
        let (events, vmax, amax) = run(&mut a, 3.0, 0.001);
        assert_eq!(events, vec![MotionEvent::Reached(2.0)]);
        assert!(vmax <= 1.0 + 1e-4 && amax <= 2.0 + 0.01, "{vmax} {amax}");
        assert_eq!((a.position, a.velocity), (2.0, 0.0));
        // It took about the estimate.
        let mut b = joint();
        b.move_to(2.0).unwrap();
        let mut steps = 0;
        while b.step(0.001).is_none() {
            steps += 1;
        }
        assert!((steps as f32 * 0.001 - 2.5).abs() < 0.04, "{steps}");
    }

    #[test]
    fn soft_limits_refuse_targets_and_stop_velocity_moves() {
        let mut a = joint();
        assert_eq!(a.move_to(3.5), Err(3.5));
        assert!(a.move_to(f32::NAN).is_err());
        a.move_velocity(5.0);
        let (events, vmax, _) = run(&mut a, 5.0, 0.01);
        assert_eq!(
            events,
            vec![MotionEvent::SoftLimit {
                upper: true,
                position: 3.0
            }]
        );
        assert!(vmax <= 1.0 + 1e-5);
    }

    #[test]
    fn set_points_are_followed_and_a_jump_is_a_following_error() {
        let mut a = joint();
        for k in 1..=10 {
            assert_eq!(a.follow(k as f32 * 0.005, 0.01), None);
            for _ in 0..10 {
                a.step(0.001);
            }
            assert!((a.position - k as f32 * 0.005).abs() < 1e-5);
        }
        let e = a.follow(1.0, 0.01).unwrap();
        assert!(matches!(e, MotionEvent::FollowingError { .. }));
        assert!(!a.is_moving());
    }

    #[test]
    fn stop_decelerates_and_an_obstacle_blocks_the_jaws() {
        let mut a = joint();
        a.move_velocity(1.0);
        run(&mut a, 1.0, 0.001);
        a.stop();
        let (events, _, amax) = run(&mut a, 1.0, 0.001);
        assert!(matches!(events[..], [MotionEvent::Stopped(_)]));
        assert!(amax <= 2.0 + 0.01);

        let mut jaws = joint();
        jaws.position = 0.06;
        jaws.obstacle = Some(0.04);
        jaws.move_to(0.0).unwrap();
        let (events, _, _) = run(&mut jaws, 2.0, 0.001);
        assert_eq!(events, vec![MotionEvent::Blocked(0.04)]);
    }
}
