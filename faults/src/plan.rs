//! Fault plans: one TOML file says what goes wrong during a run and what must still hold at the
//! end. `cairn-sim faults` runs the live system under a plan; `cairn-sim bench --plan` applies the
//! same plan's `[network]` to the lockstep simulator's network. Annotated examples are in
//! `deploy/faults/`.
//!
//! Times are **simulated seconds** from the start of the run (the world's clock), so a plan means
//! the same at any real-time factor. Probabilities are fractions in `[0, 1]`.
//!
//! ```toml
//! name = "loss30"
//!
//! [run]                      # what to run (flags of `cairn-sim faults` override)
//! map = "maps/navigation2/nav2_bringup/maps/tb3_sandbox.yaml"
//! robots = 3
//!
//! [network.default]          # every radio link, both ways (see `net::LinkConfig`)
//! loss = 0.3
//! delay = 0.05
//! jitter = { kind = "uniform", max = 0.1 }
//!
//! [[network.partitions]]     # robots 0 and 1 cut off from the rest for 30 s
//! start = 40.0
//! end = 70.0
//! groups = [["robot0", "robot1"]]
//!
//! [[kill]]                   # SIGKILL robot 2's agent at 40 s, start it again 10 s later
//! target = "robot2"
//! at = 40.0
//! restart_after = 10.0
//!
//! [[hostile]]                # garbage on a robot's bid key from 20 s to 50 s, 5 per second
//! key = "robot/1/bid"
//! attacks = ["garbage", "oversized", "non_finite", "replay", "spoofed"]
//! start = 20.0
//! end = 50.0
//! rate = 5.0
//!
//! [expect]                   # checked at the end; the verdict lists each with pass/fail
//! min_coverage = 0.99
//! max_double_assignments = 0
//! max_crashes = 0
//! ```

use std::collections::BTreeSet;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::net::{Endpoint, NetConfig, NetError};

/// Why a plan was refused.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The file could not be read.
    #[error("cannot read fault plan {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid TOML for a plan (the message names the key and line).
    #[error("fault plan {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, from the TOML parser.
        message: String,
    },
    /// A value is out of range.
    #[error("fault plan: {0}")]
    Invalid(String),
    /// The `[network]` section is invalid.
    #[error("fault plan: {0}")]
    Network(#[from] NetError),
}

/// What to run. Every field has a default; `cairn-sim faults` flags override them.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSection {
    /// The world's map file (relative paths are relative to the working directory).
    pub map: Option<PathBuf>,
    /// Cell size for map files without one, metres.
    pub resolution: Option<f64>,
    /// Robots.
    pub robots: u32,
    /// Root seed of the world and of the fault layer's random streams.
    pub seed: u64,
    /// Real-time factor of the world.
    pub rate: f64,
    /// Sim-time limit, seconds.
    pub max_time: f64,
    /// The world ends the run at this coverage.
    pub end_coverage: f64,
    /// Coordinator strategy (`hungarian` or `burgard`).
    pub strategy: String,
}

impl Default for RunSection {
    fn default() -> Self {
        Self {
            map: None,
            resolution: None,
            robots: 4,
            seed: 1,
            rate: 1.0,
            max_time: 300.0,
            end_coverage: 0.99,
            strategy: "hungarian".into(),
        }
    }
}

/// A process the plan kills: a robot's agent or the coordinator (written like network
/// endpoints: `"robot2"`, `"coordinator"`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kill {
    /// Whose process.
    pub target: Endpoint,
    /// When, sim seconds.
    pub at: f64,
    /// Start it again this many sim seconds later; never if absent.
    #[serde(default)]
    pub restart_after: Option<f64>,
}

/// One kind of hostile message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Attack {
    /// Random bytes.
    Garbage,
    /// A payload one byte over the key's size limit.
    Oversized,
    /// A real message seen on the key with a float field set to NaN or ∞.
    NonFinite,
    /// A real message seen on the key, sent again byte for byte.
    Replay,
    /// A real message of another robot re-sent on this robot's key (ids disagree).
    Spoofed,
    /// A real message with its protocol version set to an unsupported one.
    BadVersion,
    /// A real message with an out-of-range value (a tile outside the map, an unknown robot id,
    /// an epoch older than the one in force, …).
    OutOfRange,
    /// A real message whose header claims the largest incarnation there is (`u64::MAX`): were
    /// it believed, its sender's real messages would all look like an older run's.
    MaxIncarnation,
    /// A real assignment (`coord/assignment` only) with epoch `u64::MAX`, from a fresh
    /// incarnation: were it believed, no real coordinator's assignment would count again.
    MaxEpoch,
    /// A real sensor message (`robot/N/odom`, `scan`, `localization` only) stamped 10⁶ s ahead,
    /// from a fresh incarnation: were it believed, the agent's sensor clock would leave the
    /// robot's behind and its control ticks stop.
    FutureStamp,
    /// A real bid (`robot/N/bid` only) re-sent as robot `robots + 7`, which does not exist, on
    /// that robot's key: were it believed, a target would go to nobody.
    PhantomRobot,
    /// A real tile (`robot/N/map/tiles` only) moved to tile column 400 000 (1.3 million metres at
    /// 0.05 m), from a fresh incarnation: were it believed, every agent's dense map windows would
    /// grow to cover it.
    FarTile,
    /// A real `robot/N/pose` message re-sent as robot `robots + 7` on that robot's key, with
    /// new sequence numbers: valid, and accepted, at the hostile entry's rate. The load must not
    /// slow the agents' control loops. Not counted as rejected.
    Flood,
    /// One payload of 64 MiB: zenoh's reassembly limit (the contract's largest message) drops
    /// it before any process copies it. Nobody counts it; the processes' peak memory shows it.
    Oversize,
    /// `cairn-sim faults --secure` only: a session without credentials tries to join the router
    /// and, if let in, publishes a real message on the key. It must be refused at connection.
    RogueSession,
    /// `cairn-sim faults --secure` only: another robot's valid identity (robot 0's for keys of
    /// no robot) publishes a real message of the key, from a fresh incarnation. The router must
    /// drop it: no subscriber may see it (the referee watches for it).
    WrongIdentity,
}

impl Attack {
    /// Every attack.
    pub const ALL: [Attack; 16] = [
        Attack::Garbage,
        Attack::Oversized,
        Attack::NonFinite,
        Attack::Replay,
        Attack::Spoofed,
        Attack::BadVersion,
        Attack::OutOfRange,
        Attack::MaxIncarnation,
        Attack::MaxEpoch,
        Attack::FutureStamp,
        Attack::PhantomRobot,
        Attack::FarTile,
        Attack::Flood,
        Attack::Oversize,
        Attack::RogueSession,
        Attack::WrongIdentity,
    ];

    /// The snake_case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Attack::Garbage => "garbage",
            Attack::Oversized => "oversized",
            Attack::NonFinite => "non_finite",
            Attack::Replay => "replay",
            Attack::Spoofed => "spoofed",
            Attack::BadVersion => "bad_version",
            Attack::OutOfRange => "out_of_range",
            Attack::MaxIncarnation => "max_incarnation",
            Attack::MaxEpoch => "max_epoch",
            Attack::FutureStamp => "future_stamp",
            Attack::PhantomRobot => "phantom_robot",
            Attack::FarTile => "far_tile",
            Attack::Flood => "flood",
            Attack::Oversize => "oversize",
            Attack::RogueSession => "rogue_session",
            Attack::WrongIdentity => "wrong_identity",
        }
    }

    /// Whether the receivers should refuse and count it (the others are load: `flood`, or
    /// dropped by zenoh before any process sees them: `oversize`).
    pub fn counted(self) -> bool {
        !matches!(
            self,
            Attack::Flood | Attack::Oversize | Attack::RogueSession | Attack::WrongIdentity
        )
    }

    /// Whether the attack needs a secured fleet (`cairn-sim faults --secure`).
    pub fn needs_identities(self) -> bool {
        matches!(self, Attack::RogueSession | Attack::WrongIdentity)
    }
}

impl fmt::Display for Attack {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A hostile publisher on one key.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hostile {
    /// The key below `cairn/<fleet>/`, e.g. `robot/1/bid` or `coord/assignment`.
    pub key: String,
    /// The attacks, used in turn.
    pub attacks: Vec<Attack>,
    /// First message, sim seconds.
    pub start: f64,
    /// No message from here on, sim seconds.
    pub end: f64,
    /// Messages per sim second.
    pub rate: f64,
}

/// What must hold at the end of the run. Absent = not checked.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Expectations {
    /// Final coverage at least this.
    pub min_coverage: Option<f64>,
    /// t99 at most this many sim seconds (and reached).
    pub max_t99: Option<f64>,
    /// Rounds with two robots on one target (while there were enough targets) at most this.
    pub max_double_assignments: Option<u64>,
    /// Fraction of cells on which all live agents' merged maps agree, at least this.
    pub min_map_agreement: Option<f64>,
    /// Every killed robot's target released within this many sim seconds of its death.
    pub max_reassign_latency: Option<f64>,
    /// After each partition heals, every agent holds what its peers had shared within this many
    /// sim seconds.
    pub max_heal_sync: Option<f64>,
    /// Processes that exited abnormally (not counting the ones the plan killed), at most this.
    pub max_crashes: Option<u64>,
    /// Every hostile message was rejected and counted by every process subscribed to its key.
    pub hostile_counted: Option<bool>,
    /// Every hostile message was rejected for its attack's reason by every process subscribed
    /// to its key, and no other message of the attacked kinds was rejected there (no genuine
    /// message refused): per process, kind and reason, counted = expected.
    pub hostile_exact: Option<bool>,
    /// Rounds that assigned a target to a robot outside the fleet, at most this.
    pub max_phantom_assignments: Option<u64>,
    /// Every agent sent at least this many velocity commands per second of sim time it ran
    /// (its control rate, e.g. under a flood).
    pub min_control_rate: Option<f64>,
    /// No process's peak resident memory above this many MB.
    pub max_peak_rss_mb: Option<f64>,
    /// Under `--secure`: every `rogue_session` was refused at connection and no
    /// `wrong_identity` message reached a subscriber.
    pub identities_hold: Option<bool>,
}

/// A whole plan; see the module docs.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultPlan {
    /// A short name for reports.
    pub name: String,
    /// What it is about.
    pub description: String,
    /// What to run.
    pub run: RunSection,
    /// Link faults, partitions and radio range, in the fault layer and in the lockstep network.
    pub network: NetConfig,
    /// Process kills and restarts.
    pub kill: Vec<Kill>,
    /// Hostile publishers.
    pub hostile: Vec<Hostile>,
    /// What must hold at the end.
    pub expect: Expectations,
}

impl FaultPlan {
    /// Reads and validates the plan at `path`.
    pub fn load(path: &Path) -> Result<Self, PlanError> {
        let text = std::fs::read_to_string(path).map_err(|source| PlanError::Read {
            path: path.to_owned(),
            source,
        })?;
        let mut plan = Self::parse(&text).map_err(|e| match e {
            PlanError::Parse { message, .. } => PlanError::Parse {
                path: path.to_owned(),
                message,
            },
            other => other,
        })?;
        if plan.name.is_empty() {
            plan.name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
        }
        Ok(plan)
    }

    /// Parses and validates a plan from TOML text.
    pub fn parse(text: &str) -> Result<Self, PlanError> {
        let plan: FaultPlan = toml::from_str(text).map_err(|e| PlanError::Parse {
            path: PathBuf::from("<text>"),
            message: e.to_string(),
        })?;
        plan.validate()?;
        Ok(plan)
    }

    /// Checks every value; robot endpoints must be below `run.robots`.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |m: String| Err(PlanError::Invalid(m));
        let r = &self.run;
        if !(1..=64).contains(&r.robots) {
            return bad("run.robots must be in 1..=64".into());
        }
        if !(r.rate.is_finite() && r.rate > 0.0) {
            return bad("run.rate must be > 0".into());
        }
        if !(r.max_time.is_finite() && r.max_time > 0.0) {
            return bad("run.max_time must be > 0 seconds".into());
        }
        if !(0.0..=1.0).contains(&r.end_coverage) {
            return bad("run.end_coverage is a fraction in [0, 1]".into());
        }
        if r.resolution.is_some_and(|x| !(x.is_finite() && x > 0.0)) {
            return bad("run.resolution must be > 0 metres".into());
        }
        self.network.validate(r.robots)?;
        let known = |e: Endpoint| match e {
            Endpoint::Robot(i) => i < r.robots,
            Endpoint::Coordinator => true,
        };
        let mut killed = BTreeSet::new();
        for (i, k) in self.kill.iter().enumerate() {
            if !known(k.target) {
                return Err(NetError::UnknownEndpoint(k.target).into());
            }
            if !(k.at.is_finite() && k.at >= 0.0) {
                return bad(format!("kill[{i}].at must be finite seconds >= 0"));
            }
            if k.restart_after.is_some_and(|d| !(d.is_finite() && d > 0.0)) {
                return bad(format!("kill[{i}].restart_after must be > 0 seconds"));
            }
            killed.insert((k.target, k.at.to_bits()));
        }
        // A process cannot be killed while it is down: kills of one target must be ordered and
        // each must come after the previous restart.
        for t in killed.iter().map(|(t, _)| *t).collect::<BTreeSet<_>>() {
            let mut ks: Vec<&Kill> = self.kill.iter().filter(|k| k.target == t).collect();
            ks.sort_by(|a, b| a.at.total_cmp(&b.at));
            for w in ks.windows(2) {
                match w[0].restart_after {
                    Some(d) if w[0].at + d < w[1].at => {}
                    _ => {
                        return bad(format!(
                            "{t} is killed at {} s while it is down (killed at {} s)",
                            w[1].at, w[0].at
                        ));
                    }
                }
            }
        }
        for (i, h) in self.hostile.iter().enumerate() {
            if h.key.is_empty() || h.key.starts_with('/') || h.key.contains(['*', '$', '#', '?']) {
                return bad(format!(
                    "hostile[{i}].key must be a plain key below cairn/<fleet>/, like robot/1/bid"
                ));
            }
            if h.attacks.is_empty() {
                return bad(format!("hostile[{i}].attacks is empty"));
            }
            if !(h.start.is_finite() && h.end.is_finite() && 0.0 <= h.start && h.start < h.end) {
                return bad(format!(
                    "hostile[{i}]: need 0 <= start < end, finite seconds"
                ));
            }
            if !(h.rate.is_finite() && h.rate > 0.0 && h.rate <= 1000.0) {
                return bad(format!("hostile[{i}].rate must be in (0, 1000] per second"));
            }
        }
        let e = &self.expect;
        for (name, v) in [
            ("min_coverage", e.min_coverage),
            ("min_map_agreement", e.min_map_agreement),
        ] {
            if v.is_some_and(|x| !(0.0..=1.0).contains(&x)) {
                return bad(format!("expect.{name} is a fraction in [0, 1]"));
            }
        }
        for (name, v) in [
            ("max_t99", e.max_t99),
            ("max_reassign_latency", e.max_reassign_latency),
            ("max_heal_sync", e.max_heal_sync),
        ] {
            if v.is_some_and(|x| !(x.is_finite() && x >= 0.0)) {
                return bad(format!("expect.{name} must be finite seconds >= 0"));
            }
        }
        for (name, v) in [
            ("min_control_rate", e.min_control_rate),
            ("max_peak_rss_mb", e.max_peak_rss_mb),
        ] {
            if v.is_some_and(|x| !(x.is_finite() && x > 0.0)) {
                return bad(format!("expect.{name} must be a positive number"));
            }
        }
        Ok(())
    }

    /// Whether any radio fault is configured (loss, delay, partitions, radio range, …), i.e.
    /// whether the processes need a fault layer at all.
    pub fn has_link_faults(&self) -> bool {
        self.network != NetConfig::default()
    }

    /// The sim time up to which the run must go on for the expectations to be measurable: the
    /// end of every partition plus `max_heal_sync`, every kill (and restart) plus
    /// `max_reassign_latency`, and the end of every hostile publisher; 0 without such events. Coverage must not end the run earlier
    /// (a fleet that explores quickly ended the partition plan inside the partition, so the
    /// heal it tests never happened).
    pub fn observed_until(&self) -> f64 {
        let heal = self.expect.max_heal_sync.unwrap_or(0.0);
        let reassign = self.expect.max_reassign_latency.unwrap_or(0.0);
        let partitions = self.network.partitions.iter().map(|p| p.end + heal);
        let kills = self
            .kill
            .iter()
            .map(|k| k.at + k.restart_after.unwrap_or(0.0) + reassign);
        // Hostile traffic is played to its end, also after the map is done.
        let hostile = self.hostile.iter().map(|h| h.end);
        partitions.chain(kills).chain(hostile).fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_module_example_parses() {
        let doc = include_str!("plan.rs");
        let start = doc.find("//! ```toml").map(|i| i + "//! ```toml".len());
        let text: String = doc[start.unwrap_or(0)..]
            .lines()
            .skip(1)
            .take_while(|l| !l.starts_with("//! ```"))
            .map(|l| l.strip_prefix("//! ").unwrap_or("").to_owned() + "\n")
            .collect();
        let plan = match FaultPlan::parse(&text) {
            Ok(p) => p,
            Err(e) => panic!("{e}\n{text}"),
        };
        assert_eq!(plan.run.robots, 3);
        assert_eq!(plan.network.default.loss, 0.3);
        assert_eq!(plan.network.partitions.len(), 1);
        assert_eq!(plan.kill[0].target, Endpoint::Robot(2));
        assert_eq!(plan.kill[0].restart_after, Some(10.0));
        assert_eq!(plan.hostile[0].attacks.len(), 5);
        assert_eq!(plan.expect.max_crashes, Some(0));
        assert!(plan.has_link_faults());
        let mut p = plan.clone();
        p.network.partitions.clear();
        p.kill.clear();
        // Hostile traffic is played to its end.
        assert_eq!(p.observed_until(), plan.hostile[0].end);
        p.hostile.clear();
        assert_eq!(p.observed_until(), 0.0);
        p.network.partitions = plan.network.partitions.clone();
        p.expect.max_heal_sync = Some(10.0);
        let end = plan.network.partitions[0].end;
        assert_eq!(p.observed_until(), end + 10.0);
        p.kill = plan.kill.clone();
        p.expect.max_reassign_latency = Some(3.0);
        let kill = plan.kill[0].at + 10.0 + 3.0;
        assert_eq!(p.observed_until(), (end + 10.0).max(kill));
    }

    #[test]
    fn an_empty_plan_is_a_clean_run() {
        let plan = match FaultPlan::parse("") {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        };
        assert!(!plan.has_link_faults());
        assert!(plan.kill.is_empty() && plan.hostile.is_empty());
    }

    #[test]
    fn bad_plans_are_refused_with_the_key_named() {
        for (text, needle) in [
            ("[run]\nrobots = 0", "run.robots"),
            ("[network.default]\nloss = 1.5", "loss"),
            ("[[kill]]\ntarget = \"robot9\"\nat = 1.0", "robot9"),
            ("[[kill]]\ntarget = \"robot1\"\nat = -1.0", "kill[0].at"),
            (
                "[[kill]]\ntarget = \"robot1\"\nat = 10.0\n[[kill]]\ntarget = \"robot1\"\nat = 12.0",
                "while it is down",
            ),
            (
                "[[hostile]]\nkey = \"robot/*/bid\"\nattacks = [\"garbage\"]\nstart = 0.0\nend = 1.0\nrate = 1.0",
                "hostile[0].key",
            ),
            (
                "[[hostile]]\nkey = \"robot/1/bid\"\nattacks = [\"lasers\"]\nstart = 0.0\nend = 1.0\nrate = 1.0",
                "lasers",
            ),
            ("[expect]\nmin_coverage = 2.0", "expect.min_coverage"),
            ("[network.radio]\nrange = -1.0", "radio.range"),
            ("surprise = 1", "surprise"),
        ] {
            match FaultPlan::parse(text) {
                Ok(_) => panic!("accepted: {text}"),
                Err(e) => assert!(e.to_string().contains(needle), "{needle}: {e}"),
            }
        }
    }

    #[test]
    fn a_kill_after_the_restart_is_fine() {
        let text = "[[kill]]\ntarget = \"coordinator\"\nat = 10.0\nrestart_after = 5.0\n\
                    [[kill]]\ntarget = \"coordinator\"\nat = 20.0";
        assert!(FaultPlan::parse(text).is_ok());
    }
}

#[cfg(test)]
mod shipped {
    use super::*;

    /// Every plan in `deploy/faults/` parses and validates (so a user copying one starts from a
    /// working file), and names a map shipped in the repository.
    #[test]
    fn the_shipped_plans_are_valid() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let dir = root.join("deploy/faults");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = entry.map(|e| e.path()).unwrap_or_default();
            if path.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let plan = FaultPlan::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let map = plan.run.map.as_ref().map(|m| root.join(m));
            assert!(
                map.as_ref().is_some_and(|m| m.is_file()),
                "{}: run.map {:?} is not a shipped file",
                path.display(),
                plan.run.map
            );
            n += 1;
        }
        assert!(n >= 6, "only {n} plans in {}", dir.display());
    }
}
