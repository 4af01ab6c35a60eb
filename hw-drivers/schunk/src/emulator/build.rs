//! Modules from the configuration: the axis and the protocol personality of each.

use super::canopen_node::CanOpenNode;
use super::config::{ModuleConfig, SimConfig};
use super::smp_node::{SmpNode, SmpNodeConfig};
use super::{Module, ModuleKind, Protocol};
use crate::emulator::axis::AxisLimits;

/// One module as configured.
pub fn build_module(m: &ModuleConfig) -> Module {
    match m.protocol() {
        Protocol::CanOpen => CanOpenNode::module(m),
        Protocol::Smp => {
            // The PG70 / PRL presets for what the config does not say (currents, jerk,
            // identity), the config's limits and start for the rest.
            let mut c = match m.kind() {
                ModuleKind::Gripper => SmpNodeConfig::gripper(m.node),
                ModuleKind::Joint => SmpNodeConfig::joint(m.node),
            };
            c.limits = AxisLimits {
                max_velocity: m.max_velocity,
                max_acceleration: m.max_acceleration,
                soft_low: m.min,
                soft_high: m.max,
            };
            c.initial_position = m.initial;
            c.reference_position = c.reference_position.clamp(m.min, m.max);
            c.reference_velocity = c.reference_velocity.min(m.max_velocity);
            SmpNode::module(c, &m.name)
        }
    }
}

/// Every module of the configuration, in its order.
pub fn build_modules(config: &SimConfig) -> Vec<Module> {
    config.modules.iter().map(build_module).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_config_builds_eight_canopen_modules_and_smp_works_too() {
        let mut c = SimConfig::default();
        let m = build_modules(&c);
        assert_eq!(m.len(), 8);
        assert!(
            m.iter()
                .all(|m| m.behaviour.protocol() == Protocol::CanOpen)
        );
        assert_eq!(m[7].kind, ModuleKind::Gripper);
        c.modules[7].protocol = super::super::config::ProtocolName::Smp;
        let m = build_modules(&c);
        assert_eq!(m[7].behaviour.protocol(), Protocol::Smp);
        assert_eq!(m[7].behaviour.node(), 10);
        assert_eq!(m[7].axis.limits.soft_high, 0.069);
    }
}
