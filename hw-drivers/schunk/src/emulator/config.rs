//! `config/schunk-sim.toml`: the bus, the modules (node id, kind, protocol, limits), and the
//! faults to inject. The defaults are the Care-O-bot 3.9's arm: LWA 4D joints on nodes 3–9
//! and the PG70 on node 10, all CiA 402, limits from the hardware reference (section 2.2:
//! URDF limits and velocities; accelerations 0.8 rad/s² as the LWA's driver used).

use serde::{Deserialize, Serialize};
use shared_types::config::{Validate, Validator};

use super::faults::{DeviceFault, FaultPlan, Silence};
use super::{ModuleKind, Protocol};

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// `shm:NAME` or a SocketCAN interface; `--bus` overrides it. Default `shm:arm`.
    pub bus: String,
    /// Integration step of the axes (ms). Default 1.
    pub tick_ms: f64,
    /// Where the emulator publishes its modules' positions for the simulated world. Default
    /// `sim/arm_modules`.
    pub state_service: String,
    pub modules: Vec<ModuleConfig>,
    pub faults: FaultConfig,
}

/// One module.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModuleConfig {
    /// CANopen node id / SMP module id (1–127).
    pub node: u8,
    pub name: String,
    /// `"joint"` (rad) or `"gripper"` (jaw distance, m).
    pub kind: KindName,
    /// `"canopen"` or `"smp"`.
    pub protocol: ProtocolName,
    /// Soft limits (rad or m).
    pub min: f32,
    pub max: f32,
    /// Largest velocity (rad/s or m/s) and acceleration (rad/s² or m/s²).
    pub max_velocity: f32,
    pub max_acceleration: f32,
    /// Position at power-up.
    #[serde(default)]
    pub initial: f32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KindName {
    Joint,
    Gripper,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProtocolName {
    Canopen,
    Smp,
}

impl ModuleConfig {
    pub fn kind(&self) -> ModuleKind {
        match self.kind {
            KindName::Joint => ModuleKind::Joint,
            KindName::Gripper => ModuleKind::Gripper,
        }
    }

    pub fn protocol(&self) -> Protocol {
        match self.protocol {
            ProtocolName::Canopen => Protocol::CanOpen,
            ProtocolName::Smp => Protocol::Smp,
        }
    }
}

/// Faults from the start (more can be raised through the control service).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultConfig {
    /// Probability that a frame a module sends is lost. Default 0.
    pub drop_probability: f64,
    /// Delay of every frame a module sends (ms). Default 0.
    pub delay_ms: f64,
    pub seed: u64,
    /// Modules that stop answering for a while: `{ node, from_s, until_s }`.
    pub silences: Vec<SilenceConfig>,
    /// Device faults at set times: `{ node, code, at_s }` (EMCY code or SMP error byte).
    pub device_faults: Vec<DeviceFaultConfig>,
}

impl Default for FaultConfig {
    fn default() -> Self {
        Self {
            drop_probability: 0.0,
            delay_ms: 0.0,
            seed: 1,
            silences: Vec::new(),
            device_faults: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SilenceConfig {
    pub node: u8,
    pub from_s: f64,
    pub until_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceFaultConfig {
    pub node: u8,
    pub code: u16,
    pub at_s: f64,
}

impl FaultConfig {
    pub fn plan(&self) -> FaultPlan {
        FaultPlan {
            drop_probability: self.drop_probability,
            delay_s: self.delay_ms / 1000.0,
            seed: self.seed,
            silences: self
                .silences
                .iter()
                .map(|s| Silence {
                    node: s.node,
                    from_s: s.from_s,
                    until_s: s.until_s,
                })
                .collect(),
            device_faults: self
                .device_faults
                .iter()
                .map(|f| DeviceFault {
                    node: f.node,
                    code: f.code,
                    at_s: f.at_s,
                })
                .collect(),
            ..Default::default()
        }
    }
}

/// The Care-O-bot 3.9 arm (reference 2.2) and its PG70 (2.4).
impl Default for SimConfig {
    fn default() -> Self {
        // (upper limit rad, velocity rad/s) of arm_1 … arm_7.
        let joints = [
            (3.12159, 0.43633),
            (2.12, 0.43633),
            (3.12159, 0.4189),
            (2.16, 0.4189),
            (3.12159, 0.43633),
            (2.07, 1.2566),
            (2.94, 1.2566),
        ];
        let mut modules: Vec<ModuleConfig> = joints
            .iter()
            .enumerate()
            .map(|(i, &(limit, vel))| ModuleConfig {
                node: 3 + i as u8,
                name: format!("arm_{}_joint", i + 1),
                kind: KindName::Joint,
                protocol: ProtocolName::Canopen,
                min: -limit,
                max: limit,
                max_velocity: vel,
                max_acceleration: 0.8,
                initial: 0.0,
            })
            .collect();
        modules.push(ModuleConfig {
            node: 10,
            name: "pg70".into(),
            kind: KindName::Gripper,
            protocol: ProtocolName::Canopen,
            min: 0.0,
            max: 0.069,
            max_velocity: 0.083,
            max_acceleration: 0.32,
            initial: 0.0,
        });
        Self {
            bus: "shm:arm".into(),
            tick_ms: 1.0,
            state_service: "sim/arm_modules".into(),
            modules,
            faults: FaultConfig::default(),
        }
    }
}

impl Validate for SimConfig {
    fn validate(&self, v: &mut Validator) {
        if self.bus.is_empty() || self.bus == "shm:" {
            v.problem("bus", &self.bus, "name a SocketCAN interface or shm:NAME");
        }
        v.in_range("tick_ms", self.tick_ms, 0.1, 20.0);
        if self.modules.is_empty() {
            v.problem("modules", "[]", "at least one module");
        }
        for (i, m) in self.modules.iter().enumerate() {
            let key = |k: &str| format!("modules[{i}].{k}");
            v.in_range(&key("node"), m.node, 1, 127);
            if self.modules[..i].iter().any(|o| o.node == m.node) {
                v.problem(&key("node"), m.node, "two modules have this node id");
            }
            if !(m.min.is_finite() && m.max.is_finite() && m.min < m.max) {
                v.problem(
                    &key("max"),
                    m.max,
                    format!("must be finite and above min ({})", m.min),
                );
            } else if !(m.min..=m.max).contains(&m.initial) {
                v.problem(&key("initial"), m.initial, "must lie within min ..= max");
            }
            v.in_range(&key("max_velocity"), m.max_velocity, 1e-6, 100.0);
            v.in_range(&key("max_acceleration"), m.max_acceleration, 1e-6, 1000.0);
        }
        v.section("faults", |v| {
            let f = &self.faults;
            v.in_range("drop_probability", f.drop_probability, 0.0, 1.0);
            v.in_range("delay_ms", f.delay_ms, 0.0, 10_000.0);
            for (i, s) in f.silences.iter().enumerate() {
                if s.from_s.partial_cmp(&s.until_s) != Some(std::cmp::Ordering::Less) {
                    v.problem(
                        &format!("silences[{i}].until_s"),
                        s.until_s,
                        "must be after from_s",
                    );
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn the_default_is_the_cob_3_9_arm_and_valid() {
        let c: SimConfig = shared_types::config::parse("", Path::new("schunk-sim.toml")).unwrap();
        assert_eq!(c, SimConfig::default());
        let nodes: Vec<u8> = c.modules.iter().map(|m| m.node).collect();
        assert_eq!(nodes, vec![3, 4, 5, 6, 7, 8, 9, 10]);
        assert!(c.modules.iter().all(|m| m.protocol() == Protocol::CanOpen));
        assert_eq!(c.modules[7].kind(), ModuleKind::Gripper);
    }

    #[test]
    fn duplicate_nodes_and_bad_limits_name_their_keys() {
        let e = shared_types::config::parse::<SimConfig>(
            "[[modules]]\nnode = 3\nname = \"a\"\nkind = \"joint\"\nprotocol = \"smp\"\nmin = 1.0\nmax = -1.0\nmax_velocity = 1.0\nmax_acceleration = 1.0\n\
             [[modules]]\nnode = 3\nname = \"b\"\nkind = \"gripper\"\nprotocol = \"canopen\"\nmin = 0.0\nmax = 0.07\nmax_velocity = 0.1\nmax_acceleration = 0.3\n",
            Path::new("schunk-sim.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("modules[1].node"), "{e}");
        assert!(e.contains("modules[0].max"), "{e}");
    }
}
