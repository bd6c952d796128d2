//! Network settings: serde structs a fault plan (TOML) deserialises into.
//!
//! Units: probabilities are fractions in `[0, 1]` (not percent); times are seconds; bandwidth is
//! bytes per second; queue sizes are bytes. The defaults are a perfect network: lossless,
//! zero delay, no duplication, no reordering, unlimited bandwidth, no partitions.

use std::fmt;

use serde::Deserialize;

use super::NetError;

/// A network endpoint: a robot by index, or the coordinator. Written `"robot3"` and
/// `"coordinator"` in configuration files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize)]
#[serde(try_from = "String")]
pub enum Endpoint {
    /// Robot `i` (`0..robots`).
    Robot(u32),
    /// The coordinator.
    Coordinator,
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Endpoint::Robot(i) => write!(f, "robot{i}"),
            Endpoint::Coordinator => write!(f, "coordinator"),
        }
    }
}

impl TryFrom<String> for Endpoint {
    type Error = String;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl std::str::FromStr for Endpoint {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "coordinator" {
            return Ok(Endpoint::Coordinator);
        }
        s.strip_prefix("robot")
            .and_then(|n| n.parse::<u32>().ok())
            .map(Endpoint::Robot)
            .ok_or_else(|| format!("`{s}` is not an endpoint (expected `robotN` or `coordinator`)"))
    }
}

/// Random variation added to a link's fixed delay.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum Jitter {
    /// No variation.
    #[default]
    None,
    /// Uniform in `[0, max)` seconds.
    Uniform {
        /// Largest extra delay, seconds.
        max: f64,
    },
    /// Zero-mean Gaussian with standard deviation `sigma` seconds; the total delay is clamped at
    /// zero (a message never arrives before it left).
    Gaussian {
        /// Standard deviation, seconds.
        sigma: f64,
    },
}

/// How one directed link behaves.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkConfig {
    /// Probability that a message is lost, `[0, 1]`. Default 0.
    pub loss: f64,
    /// Fixed propagation delay, seconds. Default 0.
    pub delay: f64,
    /// Variation added to `delay`. Default none.
    pub jitter: Jitter,
    /// Probability that a message is delivered twice, `[0, 1]` (the copy gets its own jitter).
    /// Default 0.
    pub duplicate: f64,
    /// Probability that a message is held back by `reorder_delay` so later ones overtake it,
    /// `[0, 1]`. Default 0.
    pub reorder: f64,
    /// Extra delay of a held-back message, seconds. Default 0.05.
    pub reorder_delay: f64,
    /// Transmission rate, bytes per second; `None` (the default) is unlimited. Messages are
    /// serialised one after another at this rate before the propagation delay.
    pub bandwidth: Option<f64>,
    /// With a bandwidth cap: bytes that may wait for transmission; a message that does not fit
    /// is dropped (tail drop). Default 65536.
    pub queue_bytes: u64,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            loss: 0.0,
            delay: 0.0,
            jitter: Jitter::None,
            duplicate: 0.0,
            reorder: 0.0,
            reorder_delay: 0.05,
            bandwidth: None,
            queue_bytes: 65_536,
        }
    }
}

impl LinkConfig {
    pub(crate) fn validate(&self, what: &str) -> Result<(), NetError> {
        let bad = |key: &str, why: &str| NetError::InvalidConfig(format!("{what}.{key} {why}"));
        for (key, p) in [
            ("loss", self.loss),
            ("duplicate", self.duplicate),
            ("reorder", self.reorder),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(bad(key, "is a probability in [0, 1]"));
            }
        }
        for (key, t) in [("delay", self.delay), ("reorder_delay", self.reorder_delay)] {
            if !(t.is_finite() && t >= 0.0) {
                return Err(bad(key, "must be finite seconds >= 0"));
            }
        }
        match self.jitter {
            Jitter::None => {}
            Jitter::Uniform { max: s } | Jitter::Gaussian { sigma: s } => {
                if !(s.is_finite() && s >= 0.0) {
                    return Err(bad("jitter", "must be finite seconds >= 0"));
                }
            }
        }
        if let Some(b) = self.bandwidth
            && !(b.is_finite() && b > 0.0)
        {
            return Err(bad("bandwidth", "must be finite bytes/s > 0"));
        }
        Ok(())
    }
}

/// Changes to the default settings for the links matching `from` → `to`. A missing endpoint
/// matches every endpoint; missing settings keep the value from the default (or from an earlier
/// matching override — overrides apply in order, later ones win).
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkOverride {
    /// Sender, or every sender.
    pub from: Option<Endpoint>,
    /// Receiver, or every receiver.
    pub to: Option<Endpoint>,
    /// See [`LinkConfig::loss`].
    pub loss: Option<f64>,
    /// See [`LinkConfig::delay`].
    pub delay: Option<f64>,
    /// See [`LinkConfig::jitter`].
    pub jitter: Option<Jitter>,
    /// See [`LinkConfig::duplicate`].
    pub duplicate: Option<f64>,
    /// See [`LinkConfig::reorder`].
    pub reorder: Option<f64>,
    /// See [`LinkConfig::reorder_delay`].
    pub reorder_delay: Option<f64>,
    /// See [`LinkConfig::bandwidth`].
    pub bandwidth: Option<f64>,
    /// See [`LinkConfig::queue_bytes`].
    pub queue_bytes: Option<u64>,
}

impl LinkOverride {
    pub(crate) fn matches(&self, from: Endpoint, to: Endpoint) -> bool {
        self.from.is_none_or(|f| f == from) && self.to.is_none_or(|t| t == to)
    }

    pub(crate) fn apply(&self, base: &mut LinkConfig) {
        if let Some(v) = self.loss {
            base.loss = v;
        }
        if let Some(v) = self.delay {
            base.delay = v;
        }
        if let Some(v) = self.jitter {
            base.jitter = v;
        }
        if let Some(v) = self.duplicate {
            base.duplicate = v;
        }
        if let Some(v) = self.reorder {
            base.reorder = v;
        }
        if let Some(v) = self.reorder_delay {
            base.reorder_delay = v;
        }
        if let Some(v) = self.bandwidth {
            base.bandwidth = Some(v);
        }
        if let Some(v) = self.queue_bytes {
            base.queue_bytes = v;
        }
    }
}

/// A time window `[start, end)` during which endpoints in different groups cannot reach each
/// other. Endpoints listed in no group form one further group together. A message is dropped
/// if a partition separates its endpoints at the time it is sent or at the time it would arrive.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Partition {
    /// Start of the window, seconds (inclusive).
    pub start: f64,
    /// End of the window, seconds (exclusive).
    pub end: f64,
    /// The groups that are cut off from each other.
    pub groups: Vec<Vec<Endpoint>>,
}

impl Partition {
    fn group_of(&self, e: Endpoint) -> usize {
        self.groups
            .iter()
            .position(|g| g.contains(&e))
            .unwrap_or(self.groups.len())
    }

    /// Whether this partition separates `a` and `b` at time `t`.
    pub fn separates(&self, t: f64, a: Endpoint, b: Endpoint) -> bool {
        t >= self.start && t < self.end && self.group_of(a) != self.group_of(b)
    }
}

/// Radio range: two endpoints hear each other only within `range` metres of each other and,
/// with `walls`, only with a clear line of sight on the world map (the network is told where
/// the endpoints are and how to test a line of sight; see [`super::Network::set_positions`]).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Radio {
    /// Range, metres.
    pub range: f64,
    /// Walls (occupied and unknown cells of the world) block the signal. Default true.
    #[serde(default = "default_true")]
    pub walls: bool,
    /// Where the coordinator's radio is (map frame, metres). Without it the coordinator is
    /// wired to every robot's radio (range does not apply to its links).
    #[serde(default)]
    pub base: Option<[f64; 2]>,
}

fn default_true() -> bool {
    true
}

/// The whole simulated network.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetConfig {
    /// Settings of every directed link unless overridden.
    pub default: LinkConfig,
    /// Per-link changes, applied in order.
    pub links: Vec<LinkOverride>,
    /// Partition schedule.
    pub partitions: Vec<Partition>,
    /// Radio range limits; none by default.
    pub radio: Option<Radio>,
}

impl NetConfig {
    /// The effective settings of the directed link `from → to`.
    pub fn link(&self, from: Endpoint, to: Endpoint) -> LinkConfig {
        let mut c = self.default;
        for o in self.links.iter().filter(|o| o.matches(from, to)) {
            o.apply(&mut c);
        }
        c
    }

    /// Checks the values and that every named endpoint exists among `robots` robots.
    pub fn validate(&self, robots: u32) -> Result<(), NetError> {
        let known = |e: &Endpoint| match e {
            Endpoint::Robot(i) => *i < robots,
            Endpoint::Coordinator => true,
        };
        self.default.validate("default")?;
        for (i, o) in self.links.iter().enumerate() {
            for e in o.from.iter().chain(o.to.iter()) {
                if !known(e) {
                    return Err(NetError::UnknownEndpoint(*e));
                }
            }
            let mut c = self.default;
            o.apply(&mut c);
            c.validate(&format!("links[{i}]"))?;
        }
        if let Some(r) = &self.radio {
            if !(r.range.is_finite() && r.range > 0.0) {
                return Err(NetError::InvalidConfig(
                    "radio.range must be finite metres > 0".into(),
                ));
            }
            if r.base
                .is_some_and(|b| !(b[0].is_finite() && b[1].is_finite()))
            {
                return Err(NetError::InvalidConfig(
                    "radio.base must be finite metres".into(),
                ));
            }
        }
        for (i, p) in self.partitions.iter().enumerate() {
            if !(p.start.is_finite() && p.end.is_finite() && p.start <= p.end) {
                return Err(NetError::InvalidConfig(format!(
                    "partitions[{i}]: start and end must be finite seconds with start <= end"
                )));
            }
            for e in p.groups.iter().flatten() {
                if !known(e) {
                    return Err(NetError::UnknownEndpoint(*e));
                }
            }
        }
        Ok(())
    }
}
