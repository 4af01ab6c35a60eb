//! Fault injection: frames the emulated modules send may be dropped or delayed, modules may
//! stop answering for a while, device faults are raised at set times.
//!
//! Bus-off is a property of the bus, injected there (`ShmBus::announce`,
//! `MemoryBus::inject_error`); the emulator's sends fail while it lasts and are lost.

use std::collections::VecDeque;

use crate::frame::CanFrame;

/// A module that does not answer during `[from_s, until_s)` (emulator time, s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Silence {
    pub node: u8,
    pub from_s: f64,
    pub until_s: f64,
}

/// A device fault raised on `node` at `at_s`, as the protocol's code (CANopen EMCY error code,
/// e.g. 0x4210 over-temperature; SMP error byte, e.g. 0x71).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeviceFault {
    pub node: u8,
    pub code: u16,
    pub at_s: f64,
}

/// What to break, and when.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FaultPlan {
    /// Probability that an outgoing frame is lost (0..1).
    pub drop_probability: f64,
    /// Every outgoing frame leaves this much later (s).
    pub delay_s: f64,
    pub silences: Vec<Silence>,
    pub device_faults: Vec<DeviceFault>,
    /// Seed of the drop decisions.
    pub seed: u64,
    /// Which of `device_faults` have fired (kept in step by `due_device_faults`).
    pub fired: Vec<bool>,
}

impl FaultPlan {
    /// Whether `node` is silent at `now_s`.
    pub fn is_silent(&self, node: u8, now_s: f64) -> bool {
        self.silences
            .iter()
            .any(|s| s.node == node && now_s >= s.from_s && now_s < s.until_s)
    }

    /// The device faults whose time has come and that have not fired yet (each fires once).
    pub fn due_device_faults(&mut self, now_s: f64) -> Vec<(u8, u16)> {
        self.fired.resize(self.device_faults.len(), false);
        let mut due = Vec::new();
        for (f, fired) in self.device_faults.iter().zip(self.fired.iter_mut()) {
            if !*fired && now_s >= f.at_s {
                *fired = true;
                due.push((f.node, f.code));
            }
        }
        due
    }

    /// Adds a fault to raise at once (the control service).
    pub fn raise_now(&mut self, node: u8, code: u16) {
        self.device_faults.push(DeviceFault {
            node,
            code,
            at_s: 0.0,
        });
    }
}

/// Outgoing frames, after drops, waiting for their send time.
pub struct Outbox {
    queue: VecDeque<(f64, CanFrame)>,
    rng: u64,
    /// Frames dropped by the plan so far.
    pub dropped: u64,
}

impl Outbox {
    pub fn new(seed: u64) -> Self {
        Self {
            queue: VecDeque::new(),
            rng: seed ^ 0x9E37_79B9_7F4A_7C15,
            dropped: 0,
        }
    }

    /// Queues `frames` (in order) through the plan's drop and delay.
    pub fn queue(&mut self, plan: &FaultPlan, frames: &[CanFrame], now_s: f64) {
        for f in frames {
            if plan.drop_probability > 0.0 && self.uniform() < plan.drop_probability {
                self.dropped += 1;
                continue;
            }
            self.queue.push_back((now_s + plan.delay_s, *f));
        }
    }

    /// The frames due at `now_s`, in queue order (equal delays keep the order).
    pub fn due(&mut self, now_s: f64) -> Vec<CanFrame> {
        let mut out = Vec::new();
        while let Some((t, _)) = self.queue.front() {
            if *t > now_s {
                break;
            }
            if let Some((_, f)) = self.queue.pop_front() {
                out.push(f);
            }
        }
        out
    }

    /// xorshift64*: enough for drop decisions, reproducible from the seed.
    fn uniform(&mut self) -> f64 {
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        let x = self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_delays_silences_and_one_shot_faults() {
        let f = CanFrame::new(0x185, &[1]).unwrap();
        let plan = FaultPlan {
            drop_probability: 0.5,
            delay_s: 0.01,
            seed: 3,
            ..Default::default()
        };
        let mut out = Outbox::new(plan.seed);
        out.queue(&plan, &vec![f; 1000], 1.0);
        assert!((400..600).contains(&out.dropped), "{}", out.dropped);
        assert!(out.due(1.005).is_empty(), "delayed");
        assert_eq!(out.due(1.01).len() as u64, 1000 - out.dropped);

        let mut plan = FaultPlan {
            silences: vec![Silence {
                node: 4,
                from_s: 1.0,
                until_s: 2.0,
            }],
            device_faults: vec![DeviceFault {
                node: 5,
                code: 0x4210,
                at_s: 1.5,
            }],
            ..Default::default()
        };
        assert!(!plan.is_silent(4, 0.5) && plan.is_silent(4, 1.5) && !plan.is_silent(4, 2.0));
        assert!(plan.due_device_faults(1.0).is_empty());
        assert_eq!(plan.due_device_faults(1.6), vec![(5, 0x4210)]);
        assert!(plan.due_device_faults(1.7).is_empty(), "fires once");
    }
}
