//! The simulated robots' hardware as a TOML file (`--world-config`, annotated example:
//! `deploy/world.toml`): the vehicles, the laser and its rate, odometry and localisation noise,
//! and start placement. The number of robots and the seed stay command-line choices.

use std::path::Path;

use cairn_transport::config::{ConfigError, load_toml, parse_toml};
use serde::Deserialize;

use super::{
    LaserConfig, OdometryConfig, PoseNoiseConfig, StartConfig, VehicleConfig, WorldConfig,
};

/// Everything `--world-config` reads; every key is optional and defaults to the simulator's
/// defaults.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldFile {
    /// Laser scans per second per robot, Hz. Default 10. The simulation steps 20 times a
    /// second, so the rate is rounded to 20 / k Hz (20, 10, 6.67, 5, …); at most 20.
    pub scan_rate: f64,
    /// Footprint and limits (all robots alike).
    pub vehicle: VehicleConfig,
    /// Laser scanner (all robots alike).
    pub laser: LaserConfig,
    /// Wheel odometry error constants.
    pub odometry: OdometryConfig,
    /// Localisation output noise.
    pub pose_noise: PoseNoiseConfig,
    /// Start placement.
    pub start: StartConfig,
}

impl Default for WorldFile {
    fn default() -> Self {
        let w = WorldConfig::default();
        Self {
            scan_rate: 10.0,
            vehicle: w.vehicle,
            laser: w.laser,
            odometry: w.odometry,
            pose_noise: w.pose_noise,
            start: w.start,
        }
    }
}

impl WorldFile {
    /// Highest scan rate, Hz: one scan per simulation step of 0.05 s.
    pub const MAX_SCAN_RATE: f64 = 20.0;

    /// Reads and validates `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let f: WorldFile = load_toml(path)?;
        f.validate()
            .map_err(|e| ConfigError::Invalid(format!("{}: {e}", path.display())))?;
        Ok(f)
    }

    /// Parses and validates TOML text (`origin` names it in errors).
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let f: WorldFile = parse_toml(text, origin)?;
        f.validate()
            .map_err(|e| ConfigError::Invalid(format!("{origin}: {e}")))?;
        Ok(f)
    }

    /// Checks every value; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        let r = self.scan_rate;
        if !(r.is_finite() && r > 0.0 && r <= Self::MAX_SCAN_RATE) {
            return Err(format!(
                "scan_rate = {r} must be in (0, {}] Hz",
                Self::MAX_SCAN_RATE
            ));
        }
        self.world(1, 0).validate().map_err(|e| match e {
            super::WorldError::InvalidConfig(m) => m,
            other => other.to_string(),
        })
    }

    /// Reads and validates the file a `--world-config` flag names, if it names one; the error
    /// names the file and the key.
    pub fn from_flag(path: Option<&Path>) -> Result<Option<Self>, ConfigError> {
        path.map(Self::load).transpose()
    }

    /// Tells agents configured as `agent` what these robots are: their footprint radius and
    /// their laser's range, with the gain model capped at that range (it sees no farther than
    /// the laser). The one place the bench and the demo take the agents' view of the hardware
    /// from.
    pub fn inform(&self, agent: &mut cairn_agent::logic::AgentConfig) {
        agent.robot_radius = self.vehicle.radius;
        agent.sensor.max_range = self.laser.range_max;
        agent.objective.gain_range = agent.objective.gain_range.min(self.laser.range_max);
    }

    /// The world configuration for `robots` robots from root seed `seed`.
    pub fn world(&self, robots: usize, seed: u64) -> WorldConfig {
        WorldConfig {
            robots,
            seed,
            vehicle: self.vehicle,
            laser: self.laser,
            odometry: self.odometry,
            pose_noise: self.pose_noise,
            start: self.start.clone(),
            ..WorldConfig::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_example_parses_to_the_defaults() {
        let text = include_str!("../../../deploy/world.toml");
        let f = WorldFile::parse(text, "deploy/world.toml").unwrap();
        // The example says its values are the defaults: keep it true.
        assert_eq!(f, WorldFile::default());
    }

    #[test]
    fn mistakes_are_named() {
        for (text, key) in [
            ("scan_rate = 0.0", "scan_rate"),
            ("scan_rate = 40.0", "scan_rate"),
            ("[laser]\nbeams = 0", "beams"),
            ("[laser]\nrange_max = -1.0", "range_max"),
            ("[vehicle]\nradius = nan", "radius"),
            ("[odometry]\nk_r = -1.0", "k_r"),
            ("[pose_noise]\nsigma_xy = -1.0", "pose_noise"),
            ("[lazer]\nbeams = 10", "lazer"),
            (
                "[start]\nmode = \"fixed\"\nposes = [[1.0, 2.0]]",
                "length 3",
            ),
        ] {
            let e = WorldFile::parse(text, "w.toml").unwrap_err().to_string();
            assert!(e.contains(key), "{text}: {e}");
            assert!(e.contains("w.toml"), "{text}: {e}");
        }
    }

    #[test]
    fn a_file_changes_only_what_it_names() {
        let f = WorldFile::parse("scan_rate = 5.0\n[laser]\nbeams = 180\n", "w.toml").unwrap();
        let d = WorldFile::default();
        assert_eq!(f.scan_rate, 5.0);
        assert_eq!(f.laser.beams, 180);
        assert_eq!(f.laser.range_max, d.laser.range_max);
        assert_eq!(f.vehicle, d.vehicle);
        let w = f.world(3, 7);
        assert_eq!((w.robots, w.seed, w.laser.beams), (3, 7, 180));
    }
}
