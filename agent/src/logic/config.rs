//! The agent's configuration: every tunable of the decision logic in one serde struct.
//!
//! Defaults live in one place ([`AgentConfig::default`] and the `Default` impls of the
//! sub-structs); [`AgentConfig::validate`] checks ranges and returns a typed error naming the key.
//! Units are SI and given on every field.

use cairn_core::Footprint;
pub use cairn_core::fleet::Objective;
use serde::Deserialize;

/// How the agent picks its next target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DecisionMode {
    /// Bid every `bid_period` and go where the coordinator's assignment says. Without an
    /// assignment for `coordinator_timeout` the agent falls back to [`DecisionMode::Utility`]
    /// (announcing intents) and returns to assignments when they arrive again.
    #[default]
    Coordinated,
    /// Frontier exploration (Yamauchi, *A frontier-based approach for autonomous exploration*, CIRA
    /// 1997): the reachable frontier with the smallest path cost.
    Nearest,
    /// The target with the best `IG − α·cost`, with targets near peers' announced intents
    /// discounted (implicit coordination through intents).
    Utility,
}

/// Where the agent's pose in the fleet frame comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Localization {
    /// Pose estimates from outside (AMCL, a SLAM node, the simulator), dead-reckoned with
    /// odometry in between.
    #[default]
    External,
    /// The agent's own SLAM (`cairn-slam`) on odometry and laser. The first pose estimate
    /// received is the start in the fleet frame (a known start); later ones are ignored. The
    /// own map layer is the SLAM's scans at their optimised poses, rebuilt after a correction.
    Slam,
}

/// Everything the agent's logic can be tuned with.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentConfig {
    /// How targets are chosen; can be changed at runtime with `Agent::set_mode`.
    pub mode: DecisionMode,
    /// Map cell size, metres.
    pub resolution: f64,
    /// Half-width, metres, of the square around the fleet frame's origin the map may cover:
    /// scans and peers' tiles reaching beyond are refused before anything grows (counted as
    /// `rejected.TileDelta.out_of_range`), so a forged far-away tile cannot make the agent's
    /// dense map windows cover kilometres. Rounded out to whole tiles.
    pub map_extent: f64,
    /// Robot footprint radius (a disc), metres.
    pub robot_radius: f64,
    /// Clearance the planner prefers beyond the robot radius from obstacle surfaces, metres:
    /// cells nearer than this (but not nearer than the footprint's clearance,
    /// `avoid.safety_margin`) are tight, entered at `tight_factor` (see
    /// [`AgentConfig::planning_radius`]). At least `avoid.safety_margin`.
    pub inflation_margin: f64,
    /// Cost factor of a tight cell (between the footprint's keep-out and the preferred
    /// clearance): paths keep away from walls where there is room and still pass through
    /// openings only the footprint fits. At least 1.
    pub tight_factor: f64,
    /// Sensor model and beam settings used for mapping and information gain.
    pub sensor: SensorConfig,
    /// Minimum time between two deltas of the same tile, seconds. A tile changed more often is
    /// sent at most this often (its latest version; nothing is lost, intermediate versions are
    /// simply superseded).
    pub delta_period: f64,
    /// Time between two planning cycles (frontier clustering, cost field, scoring), seconds. A
    /// new goal between two cycles is chosen and planned on the last one's.
    pub plan_period: f64,
    /// Time between two bids in `Coordinated` mode, seconds.
    pub bid_period: f64,
    /// Without an assignment for this long the agent falls back to `Utility`, seconds.
    pub coordinator_timeout: f64,
    /// Number of best targets a bid carries.
    pub bid_targets: usize,
    /// How information is weighed against travel (α, β), the range gains are computed over and
    /// how long a reached target stays declined: shared with the coordinator, whose config
    /// embeds the same [`Objective`]; every bid carries its fingerprint.
    pub objective: Objective,
    /// Targets whose expected information gain is below this are treated as explored, bits.
    /// Default 36 (about 0.09 m² of unknown space in view at 0.05 m cells: crumbs a laser
    /// leaves along thick walls and in corners are not worth a trip), chosen by measurement:
    /// `docs/tuning.md#ig-floor`. Bits count cells, so at another `resolution` the same area
    /// is `36 · (0.05 / resolution)²` bits.
    pub ig_floor: f64,
    /// Frontier clusters smaller than this are ignored, cells (capped at the cells across the
    /// robot's diameter, so a frontier in a door the robot fits through always counts).
    /// Default 9 (0.45 m of frontier at 0.05 m cells, so 8 by the cap for a 0.2 m robot):
    /// `docs/tuning.md#ig-floor`.
    pub min_frontier_cells: usize,
    /// Frontier clusters are split into pieces of at most this many cells.
    pub max_frontier_cells: usize,
    /// Intents older than this are forgotten, seconds.
    pub intent_timeout: f64,
    /// Targets within this distance of a peer's intended viewpoint or centroid are discounted in
    /// `Utility` mode, metres.
    pub intent_radius: f64,
    /// Factor (0..=1) applied to the information gain of a target near a peer's intent.
    pub intent_discount: f64,
    /// Path following and speed limits.
    pub motion: MotionConfig,
    /// Safety envelope and peer handling.
    pub avoid: AvoidConfig,
    /// Where the pose comes from.
    pub localization: Localization,
    /// With `localization = slam`: the own layer is rebuilt from the SLAM's scans once some
    /// scan's pose moved more than this since it was inserted, metres (half a cell at the
    /// default resolution) ...
    pub rebuild_shift: f64,
    /// ... but not more often than this, seconds.
    pub rebuild_period: f64,
}

/// The range sensor as the agent models it.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Probability that a cell at a beam's end is occupied (inverse sensor model), 0..1.
    pub p_hit: f64,
    /// Probability that a cell a beam passes through is occupied, 0..1.
    pub p_miss: f64,
    /// Lower clamp of a cell's occupancy probability, 0..1.
    pub p_min: f64,
    /// Upper clamp of a cell's occupancy probability, 0..1.
    pub p_max: f64,
    /// Readings are used up to this range; longer or non-finite readings clear up to it, metres.
    pub max_range: f64,
    /// Heading uncertainty of the pose scans are inserted at (localisation and laser mounting
    /// together), radians. Default 0.01 (about 0.6°, a good AMCL or SLAM pose). Grazing beams
    /// stop clearing where a heading error of two sigma could put them inside the surface they
    /// hit, so walls seen from the side are not eaten away (`cairn_core`'s `SensorModel`);
    /// 0 trusts the heading exactly.
    pub heading_sigma: f64,
    /// Beams simulated per viewpoint for the expected information gain, at most 10 000.
    pub ig_beams: u32,
    /// Field of view of the simulated beams, radians (2π for a full circle).
    pub ig_fov: f64,
    /// A scan goes into the map only once the robot moved this far since the last scan that
    /// did, metres (or turned `insert_turn`, or `insert_interval` passed); every scan still
    /// feeds the safety envelope. For lasers much faster than the robot moves (gmapping and
    /// slam_toolbox decimate the same way, by travel). Default 0: every scan goes in
    /// (the trade of CPU against exploration speed: `docs/tuning.md#sensorinsert_travel--0`).
    pub insert_travel: f64,
    /// See `insert_travel`, radians. Default 0.1 (beams 10 m out move 1 m); only matters when
    /// `insert_travel` is above 0.
    pub insert_turn: f64,
    /// See `insert_travel`: a scan goes in at least this often, seconds, so a robot standing
    /// still keeps its map current (space a peer left behind it). Default 1.0; only matters
    /// when `insert_travel` is above 0.
    pub insert_interval: f64,
}

/// Path following (pure pursuit) and speed limits.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    /// Maximum forward speed, m/s.
    pub max_v: f64,
    /// Maximum angular speed, rad/s.
    pub max_w: f64,
    /// Pure-pursuit lookahead distance, metres.
    pub lookahead: f64,
    /// Heading error above which the robot turns in place, radians.
    pub rotate_in_place: f64,
    /// Gain from heading error to angular speed, 1/s.
    pub heading_gain: f64,
    /// A viewpoint closer than this counts as reached, metres.
    pub goal_tolerance: f64,
    /// If the distance to the goal has not shrunk by `stall_distance` within this time the agent
    /// replans with the cells that blocked it marked temporarily, seconds.
    pub stall_time: f64,
    /// Progress needed within `stall_time` to not count as stalled, metres.
    pub stall_distance: f64,
    /// How long cells marked blocked by a stall stay blocked, and how long a target given up on
    /// (unreachable, or stalled on) stays declined, seconds.
    pub blocked_ttl: f64,
    /// An assigned viewpoint that is not reachable on the agent's own map is replaced by the
    /// cheapest reachable cell within this distance of it, metres.
    pub viewpoint_search_radius: f64,
}

/// Safety envelope against scan points, map obstacles and peers.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct AvoidConfig {
    /// Horizon over which the commanded arc is checked, seconds.
    pub horizon: f64,
    /// Time step of the arc check, seconds.
    pub check_step: f64,
    /// Clearance kept between the footprint and any scan point or occupied cell, metres: the
    /// footprint's clearance ([`AgentConfig::footprint`]), which the planner never plans below
    /// either. Default 0.035. It must cover the localisation error (the simulator's default pose
    /// noise is σ = 0.02 m; at 0.02 robots touched table legs), and stay at most
    /// `inflation_margin`, the clearance the planner prefers.
    pub safety_margin: f64,
    /// Peers closer than this and approaching trigger the yield rule, metres.
    pub yield_distance: f64,
    /// Peer positions older than this are forgotten, seconds.
    pub peer_timeout: f64,
    /// Radius assumed for peers' footprints when marking them in the planning grid, metres.
    pub peer_radius: f64,
    /// Only peers closer than this are obstacles for planning and the envelope, metres.
    pub peer_plan_radius: f64,
    /// Backing-off speed of a yielding robot, m/s (positive number; applied backwards).
    pub back_off_speed: f64,
}

impl Default for AgentConfig {
    fn default() -> Self {
        Self {
            mode: DecisionMode::default(),
            resolution: 0.05,
            map_extent: 1000.0,
            robot_radius: 0.2,
            inflation_margin: 0.05,
            tight_factor: 3.0,
            sensor: SensorConfig::default(),
            delta_period: 0.5,
            plan_period: 1.0,
            bid_period: 2.0,
            coordinator_timeout: 6.0,
            bid_targets: 50,
            objective: Objective::default(),
            ig_floor: 36.0,
            min_frontier_cells: 9,
            max_frontier_cells: 60,
            intent_timeout: 20.0,
            intent_radius: 2.0,
            intent_discount: 0.1,
            motion: MotionConfig::default(),
            avoid: AvoidConfig::default(),
            localization: Localization::default(),
            rebuild_shift: 0.025,
            rebuild_period: 2.0,
        }
    }
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            p_hit: 0.7,
            p_miss: 0.4,
            p_min: 0.12,
            p_max: 0.97,
            max_range: 10.0,
            heading_sigma: 0.01,
            ig_beams: 90,
            ig_fov: std::f64::consts::TAU,
            insert_travel: 0.0,
            insert_turn: 0.1,
            insert_interval: 1.0,
        }
    }
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            max_v: 0.5,
            max_w: 1.5,
            lookahead: 0.5,
            rotate_in_place: 0.8,
            heading_gain: 2.0,
            goal_tolerance: 0.25,
            stall_time: 6.0,
            stall_distance: 0.2,
            blocked_ttl: 10.0,
            viewpoint_search_radius: 1.0,
        }
    }
}

impl Default for AvoidConfig {
    fn default() -> Self {
        Self {
            horizon: 1.0,
            check_step: 0.1,
            safety_margin: 0.035,
            yield_distance: 1.5,
            peer_timeout: 2.0,
            peer_radius: 0.2,
            peer_plan_radius: 3.0,
            back_off_speed: 0.1,
        }
    }
}

/// A configuration value out of its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A value that must be finite and strictly positive is not.
    #[error("`{key}` must be a finite number > 0, got {value}")]
    NotPositive {
        /// Dotted key of the offending field.
        key: &'static str,
        /// The value given.
        value: f64,
    },
    /// A value that must be finite and non-negative is not.
    #[error("`{key}` must be a finite number >= 0, got {value}")]
    Negative {
        /// Dotted key of the offending field.
        key: &'static str,
        /// The value given.
        value: f64,
    },
    /// A probability or factor outside its interval.
    #[error("`{key}` must lie in {lo}..={hi}, got {value}")]
    OutOfRange {
        /// Dotted key of the offending field.
        key: &'static str,
        /// The value given.
        value: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A count that must be at least one is zero.
    #[error("`{key}` must be at least 1")]
    Zero {
        /// Dotted key of the offending field.
        key: &'static str,
    },
    /// The shared objective is invalid.
    #[error(transparent)]
    Objective(#[from] cairn_core::fleet::ObjectiveError),
    /// Two values that must be ordered are not.
    #[error("`{lower}` must be below `{upper}`")]
    Order {
        /// Key that must be the smaller.
        lower: &'static str,
        /// Key that must be the larger.
        upper: &'static str,
    },
}

/// Most beams of the simulated sensor for information gain.
const MAX_IG_BEAMS: u32 = 10_000;
/// Longest range of the simulated sensor for information gain, cells.
const MAX_IG_RANGE_CELLS: f64 = 10_000.0;

fn positive(key: &'static str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::NotPositive { key, value })
    }
}

fn non_negative(key: &'static str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::Negative { key, value })
    }
}

fn within(key: &'static str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    // Written so that NaN fails.
    if value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange { key, value, lo, hi })
    }
}

fn nonzero(key: &'static str, value: usize) -> Result<(), ConfigError> {
    if value > 0 {
        Ok(())
    } else {
        Err(ConfigError::Zero { key })
    }
}

impl AgentConfig {
    /// The robot's footprint: `robot_radius` and the envelope's `avoid.safety_margin`.
    pub fn footprint(&self) -> Footprint {
        Footprint {
            radius: self.robot_radius,
            clearance: self.avoid.safety_margin,
        }
    }

    /// The radius within which obstacles block planning, between cell centres: the footprint's
    /// [`Footprint::inflation_radius`], so the planner never plans where the envelope would
    /// stop the robot, and plans everywhere the footprint fits.
    pub fn blocking_radius(&self) -> f64 {
        self.footprint().inflation_radius(self.resolution)
    }

    /// The radius out to which cells near obstacles are tight for planning, between cell
    /// centres: `robot_radius + inflation_margin + resolution / 2`.
    ///
    /// Inflation compares cell centres, but an obstacle cell's surface is half a cell nearer
    /// than its centre, and the safety envelope measures to that surface. Without the half cell
    /// the planner's paths ran `resolution / 2` closer to walls than the envelope accepts: on a
    /// 0.15 m map a robot stood for minutes at a corridor corner, the path cutting the corner
    /// by 0.06 m more than the envelope allowed.
    pub fn planning_radius(&self) -> f64 {
        self.robot_radius + self.inflation_margin + 0.5 * self.resolution
    }

    /// Checks every value; the first problem found is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("resolution", self.resolution)?;
        positive("map_extent", self.map_extent)?;
        positive("rebuild_shift", self.rebuild_shift)?;
        non_negative("rebuild_period", self.rebuild_period)?;
        positive("robot_radius", self.robot_radius)?;
        non_negative("inflation_margin", self.inflation_margin)?;
        if !(self.tight_factor.is_finite() && self.tight_factor >= 1.0) {
            return Err(ConfigError::OutOfRange {
                key: "tight_factor",
                value: self.tight_factor,
                lo: 1.0,
                hi: f64::INFINITY,
            });
        }
        non_negative("delta_period", self.delta_period)?;
        positive("plan_period", self.plan_period)?;
        positive("bid_period", self.bid_period)?;
        positive("coordinator_timeout", self.coordinator_timeout)?;
        nonzero("bid_targets", self.bid_targets)?;
        self.objective.validate()?;
        non_negative("ig_floor", self.ig_floor)?;
        nonzero("min_frontier_cells", self.min_frontier_cells)?;
        nonzero("max_frontier_cells", self.max_frontier_cells)?;
        if self.max_frontier_cells < self.min_frontier_cells {
            return Err(ConfigError::Order {
                lower: "min_frontier_cells",
                upper: "max_frontier_cells",
            });
        }
        positive("intent_timeout", self.intent_timeout)?;
        non_negative("intent_radius", self.intent_radius)?;
        within("intent_discount", self.intent_discount, 0.0, 1.0)?;

        let s = &self.sensor;
        within("sensor.p_hit", s.p_hit, 0.5, 1.0 - 1e-9)?;
        within("sensor.p_miss", s.p_miss, 1e-9, 0.5)?;
        within("sensor.p_min", s.p_min, 1e-9, 0.5)?;
        within("sensor.p_max", s.p_max, 0.5, 1.0 - 1e-9)?;
        positive("sensor.max_range", s.max_range)?;
        within("sensor.heading_sigma", s.heading_sigma, 0.0, 0.5)?;
        non_negative("sensor.insert_travel", s.insert_travel)?;
        non_negative("sensor.insert_turn", s.insert_turn)?;
        non_negative("sensor.insert_interval", s.insert_interval)?;
        // The simulated sensor's beams are traced once into a tree of cells (`BeamFan`): its
        // size is beams × range, so both are bounded.
        within(
            "sensor.ig_beams",
            f64::from(s.ig_beams),
            1.0,
            f64::from(MAX_IG_BEAMS),
        )?;
        within("sensor.ig_fov", s.ig_fov, 1e-6, std::f64::consts::TAU)?;
        within(
            "objective.gain_range",
            self.objective.gain_range,
            0.0,
            MAX_IG_RANGE_CELLS * self.resolution,
        )?;

        let m = &self.motion;
        positive("motion.max_v", m.max_v)?;
        positive("motion.max_w", m.max_w)?;
        positive("motion.lookahead", m.lookahead)?;
        within(
            "motion.rotate_in_place",
            m.rotate_in_place,
            0.0,
            std::f64::consts::PI,
        )?;
        positive("motion.heading_gain", m.heading_gain)?;
        positive("motion.goal_tolerance", m.goal_tolerance)?;
        positive("motion.stall_time", m.stall_time)?;
        non_negative("motion.stall_distance", m.stall_distance)?;
        non_negative("motion.blocked_ttl", m.blocked_ttl)?;
        non_negative("motion.viewpoint_search_radius", m.viewpoint_search_radius)?;

        let a = &self.avoid;
        positive("avoid.horizon", a.horizon)?;
        positive("avoid.check_step", a.check_step)?;
        if a.check_step > a.horizon {
            return Err(ConfigError::Order {
                lower: "avoid.check_step",
                upper: "avoid.horizon",
            });
        }
        non_negative("avoid.safety_margin", a.safety_margin)?;
        if a.safety_margin > self.inflation_margin {
            return Err(ConfigError::Order {
                lower: "avoid.safety_margin",
                upper: "inflation_margin",
            });
        }
        non_negative("avoid.yield_distance", a.yield_distance)?;
        positive("avoid.peer_timeout", a.peer_timeout)?;
        non_negative("avoid.peer_radius", a.peer_radius)?;
        non_negative("avoid.peer_plan_radius", a.peer_plan_radius)?;
        non_negative("avoid.back_off_speed", a.back_off_speed)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(AgentConfig::default().validate(), Ok(()));
    }

    #[test]
    fn bad_values_name_their_key() {
        type Case = (fn(&mut AgentConfig), &'static str, &'static str);
        let cases: [Case; 5] = [
            (|c| c.motion.max_v = f64::NAN, "motion.max_v", "> 0"),
            (
                |c| c.intent_discount = 1.5,
                "intent_discount",
                "must lie in",
            ),
            (|c| c.bid_targets = 0, "bid_targets", "at least 1"),
            // The simulated sensor's size is bounded: its beams are traced once into memory.
            (
                |c| c.objective.gain_range = 10_001.0 * c.resolution,
                "objective.gain_range",
                "must lie in",
            ),
            (
                |c| c.sensor.ig_beams = 10_001,
                "sensor.ig_beams",
                "must lie in",
            ),
        ];
        for (bad, key, rule) in cases {
            let mut c = AgentConfig::default();
            bad(&mut c);
            let e = c.validate().expect_err(key).to_string();
            assert!(
                e.starts_with(&format!("`{key}` ")) && e.contains(rule),
                "{key}: {e}"
            );
        }
    }

    #[test]
    fn toml_round_trip_and_unknown_keys_rejected() {
        let c: AgentConfig =
            toml::from_str("mode = \"nearest\"\n[objective]\nalpha = 2.0\n[motion]\nmax_v = 0.3\n")
                .expect("valid toml");
        assert_eq!(c.mode, DecisionMode::Nearest);
        assert_eq!(c.objective.alpha, 2.0);
        assert_eq!(c.motion.max_v, 0.3);
        assert_eq!(c.motion.max_w, MotionConfig::default().max_w);
        assert!(toml::from_str::<AgentConfig>("alpah = 2.0\n").is_err());
        assert!(toml::from_str::<AgentConfig>("[motion]\nmaxv = 2.0\n").is_err());
    }
}
