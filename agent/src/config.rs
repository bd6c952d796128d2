//! The `cairn-agent` process configuration: a TOML file (annotated example:
//! `deploy/agent.toml`), validated at start-up, with command-line flags overriding it.

use std::path::Path;

use cairn_transport::ZenohSettings;
use cairn_transport::ros::Ros2Settings;
use serde::Deserialize;

use crate::logic::AgentConfig;
use crate::node::NodeConfig;

pub use cairn_transport::config::ConfigError;

/// Everything `cairn-agent` reads from its config file.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentFile {
    /// Fleet name: every key lives under `cairn/<fleet>/`.
    pub fleet: String,
    /// This robot's id (0..=65535); `--robot-id` overrides it.
    pub robot_id: Option<u32>,
    /// Decision ticks per second of the sensor clock, Hz.
    pub control_rate: f64,
    /// Seconds (sensor clock) between status messages.
    pub status_period: f64,
    /// Seconds after receipt until the driver stops if no newer command arrives (the
    /// `VelocityCommand.timeout` the agent sends).
    pub cmd_timeout: f64,
    /// Seconds (sensor clock) between map digests sent to peers for anti-entropy.
    pub digest_period: f64,
    /// Largest step, seconds, one sensor stamp may move the sensor clock; a larger jump is
    /// taken only once 3 stamps in a row confirm it (a driver that paused or restarted), so a
    /// forged or broken stamp cannot stop the agent's ticks.
    pub max_clock_jump: f64,
    /// zenoh session: by default a client of the router on 127.0.0.1:7447, waiting for it.
    pub zenoh: ZenohSettings,
    /// The robot's streams over ROS 2 (rmw_zenoh) instead of Cairn's keys: `/scan`, `/odom`,
    /// `/tf`, `/tf_static` in, `/cmd_vel`, `/map`, goal and frontier markers out
    /// (`deploy/README.md`, "A ROS 2 robot").
    pub ros2: Ros2Settings,
    /// The decision logic's tunables (the same struct the lockstep simulator uses).
    pub agent: AgentConfig,
}

impl Default for AgentFile {
    fn default() -> Self {
        let node = NodeConfig::default();
        Self {
            fleet: "cairn".to_owned(),
            robot_id: None,
            control_rate: node.control_rate,
            status_period: node.status_period,
            cmd_timeout: node.cmd_timeout,
            digest_period: node.digest_period,
            max_clock_jump: node.max_clock_jump,
            zenoh: ZenohSettings::default(),
            ros2: Ros2Settings::default(),
            agent: AgentConfig::default(),
        }
    }
}

impl AgentFile {
    /// The driver's settings in this file.
    pub fn node_config(&self) -> NodeConfig {
        NodeConfig {
            control_rate: self.control_rate,
            status_period: self.status_period,
            cmd_timeout: self.cmd_timeout,
            digest_period: self.digest_period,
            max_clock_jump: self.max_clock_jump,
        }
    }

    /// Reads and validates `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let cfg: AgentFile = cairn_transport::config::load_toml(path)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Parses and validates TOML text (`origin` names it in errors).
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: AgentFile = cairn_transport::config::parse_toml(text, origin)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |s: String| Err(ConfigError::Invalid(s));
        cairn_proto::keys::Fleet::new(&self.fleet)
            .map_err(|e| ConfigError::Invalid(format!("fleet: {e}")))?;
        if let Some(id) = self.robot_id
            && id > cairn_proto::limits::MAX_ID
        {
            return bad(format!(
                "robot_id {id} is above {}",
                cairn_proto::limits::MAX_ID
            ));
        }
        for (name, v, max) in [
            ("control_rate", self.control_rate, 1000.0),
            ("status_period", self.status_period, 3600.0),
            (
                "cmd_timeout",
                self.cmd_timeout,
                cairn_proto::limits::MAX_CMD_TIMEOUT,
            ),
            ("digest_period", self.digest_period, 3600.0),
            ("max_clock_jump", self.max_clock_jump, 3600.0),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= max) {
                return bad(format!("{name} = {v} must be in (0, {max}]"));
            }
        }
        self.zenoh
            .validate()
            .map_err(|e| ConfigError::Invalid(format!("zenoh: {e}")))?;
        self.ros2
            .validate()
            .map_err(|e| ConfigError::Invalid(e.to_string()))?;
        self.agent
            .validate()
            .map_err(|e| ConfigError::Invalid(e.to_string()))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_example_parses() {
        let text = include_str!("../../deploy/agent.toml");
        let cfg = AgentFile::parse(text, "deploy/agent.toml").unwrap();
        // The example says its values are the defaults: keep it true.
        assert_eq!(cfg, AgentFile::default());
    }

    #[test]
    fn mistakes_are_named() {
        for (text, named) in [
            ("fleet = \"a b\"", "fleet"),
            ("control_rate = -1.0", "control_rate"),
            ("bogus = 1", "bogus"),
            ("[zenoh]\nconnect = [\"tcp/10.0.0.1:7447\"]", "loopback"),
        ] {
            let e = AgentFile::parse(text, "x").unwrap_err();
            assert!(e.to_string().contains(named), "{text}: {e}");
        }
    }
}
