//! The coordinator's settings: the strategy, the cost model and every tunable, with their
//! defaults and range checks.

use serde::{Deserialize, Serialize};

pub use cairn_core::fleet::Objective;

use super::LogicError;
use super::costs::UnreportedCost;

/// How targets are assigned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Exact minimum-cost assignment every round (explicit coordination).
    Hungarian,
    /// Greedy sequential assignment with utility discounting (Burgard et al. 2005).
    Burgard,
    /// Uncoordinated: each agent goes to its nearest frontier (Yamauchi, CIRA 1997); no coordinator rounds.
    Nearest,
    /// Uncoordinated: each agent maximises its own utility; no coordinator rounds.
    Utility,
}

impl Strategy {
    /// All strategies, in a fixed order.
    pub const ALL: [Strategy; 4] = [
        Strategy::Hungarian,
        Strategy::Burgard,
        Strategy::Nearest,
        Strategy::Utility,
    ];

    /// Whether this strategy needs the coordinator.
    pub fn is_coordinated(self) -> bool {
        matches!(self, Strategy::Hungarian | Strategy::Burgard)
    }

    /// The lower-case name used on command lines and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Hungarian => "hungarian",
            Strategy::Burgard => "burgard",
            Strategy::Nearest => "nearest",
            Strategy::Utility => "utility",
        }
    }
}

impl std::str::FromStr for Strategy {
    type Err = LogicError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Strategy::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| LogicError::UnknownStrategy(s.to_owned()))
    }
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What the Hungarian strategy minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostModel {
    /// `path − β·IG/IG_max` metres, β = `Objective::gain_weight`: the utility of
    /// Burgard et al. (IEEE T-RO 2005) with the gain normalised by the round's largest gain, so the most informative
    /// target is worth a detour of β metres and no more. Raw gains are counts of unknown cells
    /// (thousands of bits at 5 cm cells, and they scale with 1/resolution²), so with `Utility`
    /// the gain term swamps every path cost and the assignment chases the largest frontier
    /// wherever it is, flipping whenever gains shift.
    #[default]
    NormalizedGain,
    /// `path − IG/α` metres: minus Burgard et al.'s utility, scaled to metres.
    Utility,
    /// `path − 1e-6·IG` metres: shortest total travel; IG only breaks near-ties.
    PathCost,
}

/// Coordinator settings. Units in each field's docs; defaults in [`Default`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoordinatorConfig {
    /// Assignment strategy.
    pub strategy: Strategy,
    /// What the Hungarian strategy minimises.
    pub cost_model: CostModel,
    /// Seconds between periodic rounds. Default 2.0.
    pub round_period: f64,
    /// Minimum seconds between two rounds, for event-triggered rounds. Default 0.3.
    pub min_round_interval: f64,
    /// Bids older than this many seconds are dropped. Default 5.0.
    pub bid_staleness: f64,
    /// How information is weighed against travel (α; β of [`CostModel::NormalizedGain`] and of
    /// Burgard's utility), the range of Burgard's overlap discount, and how long a target a robot
    /// declined at its viewpoint is withheld from every robot (`visited_ttl`; 0 = never). Shared
    /// with the agents, whose config embeds the same [`Objective`]: a bid whose fingerprint
    /// differs is refused by the driver.
    pub objective: Objective,
    /// Reports of different robots whose centroids are within this many metres are one target.
    /// Default 1.0.
    pub merge_radius: f64,
    /// A robot within this many metres of its assigned viewpoint has reached it. Default 0.5.
    pub reach_radius: f64,
    /// Cost bonus for keeping last round's target (a switching cost), metres. Default 3.0:
    /// rounds come every couple of seconds while path costs and gains drift by about a metre
    /// per round, so a smaller bonus lets near-ties flip robots back and forth between targets
    /// that lie in opposite directions (the robot then explores nothing).
    pub keep_bonus: f64,
    /// Seconds a robot's path cost to its target may go without falling by half a metre before
    /// it loses the keep bonus (so a better assignment can take it elsewhere). Default 10.0;
    /// 0 = never. Without it two robots face to face in a corridor, each assigned a target
    /// behind the other, can stand there while the bonus keeps the assignment
    /// (`docs/tuning.md#keep_patience--10-s`).
    pub keep_patience: f64,
    /// How near its viewpoint a robot declining its target must be for the target to be
    /// withheld, metres. Default 1.5: robots stop at the reachable cell nearest the viewpoint
    /// within 1 m (`motion.viewpoint_search_radius`), give or take their goal tolerance.
    pub visited_radius: f64,
    /// Targets whose centroids are within this many metres of a more informative one form an
    /// exclusion group, and the Hungarian strategy sends at most one robot to each group (when
    /// robots outnumber groups the spare ones go to the groups' other targets, one each, and
    /// share only when they outnumber those too); see [`exclusion_groups`]. 0 = every target
    /// its own group. Default 3.0: without it three robots started for three pieces of one frontier
    /// 0.4 m apart (measurements: `docs/tuning.md#exclusion_radius--3-m`).
    pub exclusion_radius: f64,
    /// Radius of the Hungarian round's second solve, metres: after the exact assignment, each
    /// robot's gains are discounted around the targets it gives the other robots (Burgard's
    /// linear overlap model over this radius, on a lower bound of the path between targets)
    /// and the matrix is solved again; see `hungarian::Discount`. 0 = one solve. Default 4.0, chosen by
    /// measurement: `docs/tuning.md#spread_radius--4-m-the-hungarian-rounds-second-solve`.
    pub spread_radius: f64,
    /// Cap on merged targets per round (largest gains kept). Default 256.
    pub max_targets: usize,
    /// Threads a round's cost table may be filled on when it is large (the result is the same
    /// for any count). 0 = let the process decide: `cairn-coordinator` uses the machine's
    /// cores, the lockstep simulator one thread; the logic itself takes 0 as 1 and never asks
    /// the machine. Default 0.
    pub threads: usize,
    /// Cost of targets a robot did not report.
    pub unreported: UnreportedCost,
}

impl Default for CoordinatorConfig {
    fn default() -> Self {
        Self {
            strategy: Strategy::Hungarian,
            cost_model: CostModel::NormalizedGain,
            round_period: 2.0,
            min_round_interval: 0.3,
            bid_staleness: 5.0,
            objective: Objective::default(),
            merge_radius: 1.0,
            reach_radius: 0.5,
            keep_bonus: 3.0,
            keep_patience: 10.0,
            visited_radius: 1.5,
            exclusion_radius: 3.0,
            spread_radius: 4.0,
            max_targets: 256,
            threads: 0,
            unreported: UnreportedCost::ViaNearestOwn,
        }
    }
}

impl CoordinatorConfig {
    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), LogicError> {
        self.objective
            .validate()
            .map_err(|e| LogicError::InvalidConfig {
                field: e.key,
                value: e.value,
                why: e.rule,
            })?;
        let positive = [
            ("round_period", self.round_period),
            ("bid_staleness", self.bid_staleness),
            // Costs are compared in metres: a utility is turned into one by dividing by α.
            ("alpha", self.objective.alpha),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(LogicError::InvalidConfig {
                    field,
                    value,
                    why: "must be finite and > 0",
                });
            }
        }
        let non_negative = [
            ("min_round_interval", self.min_round_interval),
            ("merge_radius", self.merge_radius),
            ("reach_radius", self.reach_radius),
            ("keep_bonus", self.keep_bonus),
            ("keep_patience", self.keep_patience),
            ("visited_radius", self.visited_radius),
            ("exclusion_radius", self.exclusion_radius),
            ("spread_radius", self.spread_radius),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(LogicError::InvalidConfig {
                    field,
                    value,
                    why: "must be finite and >= 0",
                });
            }
        }
        if self.max_targets == 0 {
            return Err(LogicError::InvalidConfig {
                field: "max_targets",
                value: 0.0,
                why: "must be >= 1",
            });
        }
        Ok(())
    }
}
