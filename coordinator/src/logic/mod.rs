//! The coordinator's decision logic as a pure state machine.
//!
//! Inputs: [`Coordinator::on_bid`], [`Coordinator::on_robot_up`], [`Coordinator::on_robot_down`]
//! (presence; the daemon feeds zenoh liveliness here, the simulator its own bookkeeping).
//! Output: [`Coordinator::tick`] returns an [`Assignment`] when a round is due. Time is the
//! caller's (`now`, seconds); nothing here reads a clock or touches the network, so the same
//! code runs in the daemon and in the lockstep simulator (STYLE.md, raft-rs). The one
//! concurrency is a large round's cost table, filled on scoped threads that end before `tick`
//! returns, as many as the caller allows ([`CoordinatorConfig::threads`]); the result is the same
//! for any count, and nothing here asks the machine how many cores it has.
//!
//! # A round
//! 1. Bids older than [`CoordinatorConfig::bid_staleness`] are dropped; robots reported down are
//!    left out, so a lost robot's target is free again in the next round.
//! 2. The fresh bids' frontier reports are merged into one target set ([`targets`]).
//! 3. A robot × target table of path costs is built; targets a robot did not report are
//!    estimated or forbidden ([`UnreportedCost`]). For the Hungarian strategy the matrix it
//!    solves is built directly, and only where an entry can be among a robot's `robots`
//!    cheapest options (module `prune`: the optimum is that of the full table).
//! 4. The strategy decides:
//!    - [`Strategy::Hungarian`]: exact minimum-cost assignment (`cairn_core::assign`) of the matrix
//!      `cost_ij = path_ij − β·IG_j / max_k IG_k` (metres; [`CostModel::NormalizedGain`], the
//!      utility of Burgard et al., *Coordinated multi-robot exploration*, IEEE T-RO 21(3), 2005,
//!      with the gain normalised so it cannot swamp the path cost), or
//!      `path_ij − IG_j / α` ([`CostModel::Utility`], raw bits per metre), or `path_ij − ε·IG_j`
//!      ([`CostModel::PathCost`], IG only breaking near-ties). When robots outnumber targets, every target gets capacity
//!      `⌈robots / targets⌉` (the target duplication of Sturm's
//!      *Visual Navigation for Flying Robots*, TU München lecture 2013, done with capacities instead of
//!      copied columns).
//!    - [`Strategy::Burgard`]: greedy sequential assignment with utility discounting ([`burgard`]),
//!      on the same normalised gains (utility `β·IG_j/max IG − path_ij`, metres).
//!    - [`Strategy::Nearest`] / [`Strategy::Utility`]: uncoordinated; the agents decide alone and
//!      `tick` never returns a round.
//!
//!    The Hungarian strategy sends at most one robot to each exclusion group of targets that
//!    would show much the same cells ([`exclusion_groups`],
//!    [`CoordinatorConfig::exclusion_radius`]), as Burgard's discount spreads robots greedily.
//!    When robots outnumber the groups, the spare robots are assigned after one robot per group,
//!    to the targets nobody has ([`hungarian::Solver::assign_outnumbered`]).
//!
//!    The Hungarian round then solves a second time, each robot's gains discounted by
//!    Burgard's overlap model around the targets the first solve gave the *other* robots
//!    ([`CoordinatorConfig::spread_radius`]; distances are lower bounds on the path between
//!    targets, so a target behind a wall keeps its gain): the exclusion groups stop two
//!    robots from taking the same frontier, the second solve stops them from taking two that
//!    show the same room.
//!
//!    Both coordinated strategies give a robot a bonus of [`CoordinatorConfig::keep_bonus`]
//!    metres for the target it was assigned last round (a switching cost), so two nearly equal
//!    options do not make it oscillate between rounds; a robot whose path cost to its target
//!    has not fallen for [`CoordinatorConfig::keep_patience`] seconds loses the bonus.
//!
//!    A target that a robot reports as declined while standing at its viewpoint (it went
//!    there and saw nothing new) is withheld from every robot for
//!    [`CoordinatorConfig::withhold_ttl`] seconds.
//!
//! # When rounds happen
//! Every [`CoordinatorConfig::round_period`] seconds, and early (but not more often than
//! [`CoordinatorConfig::min_round_interval`]) after an event: a robot came up or went down, a new
//! robot bid for the first time, a robot reached its target (its bid position is within
//! [`CoordinatorConfig::reach_radius`] of the assigned viewpoint), or a robot's bid no longer
//! contains its assigned target as reachable (the frontier was explored, or the robot reports it
//! with an infinite path cost: it gave up on it). A round needs at least one fresh bid.
//!
//! # Determinism
//! Robots are kept in a `BTreeMap`; targets are merged in `(robot, local_id)` order; ties in
//! every strategy go to the lower index. The same inputs at the same times give the same rounds.

pub mod burgard;
mod config;
pub mod costs;
pub mod index;
mod prune;
pub mod targets;

mod hungarian;

use std::collections::BTreeMap;

use cairn_core::fleet::{Assignment, AssignmentEntry, Bid, RobotId};

pub use config::{CoordinatorConfig, CostModel, Strategy};
pub use costs::{
    RoundTable, UnreportedCost, build_table, build_table_indexed, build_table_reusing,
};
pub use index::TargetIndex;
pub use targets::{MergedTarget, exclusion_groups, merge_targets, nearest_targets_within};

use targets::dist;

/// Errors of the coordinator logic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LogicError {
    /// A configuration value is out of range.
    #[error("invalid coordinator config: {field} = {value} ({why})")]
    InvalidConfig {
        /// The offending key.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// A strategy name that is not one of `hungarian`, `burgard`, `nearest`, `utility`.
    #[error("unknown strategy {0:?} (expected hungarian, burgard, nearest or utility)")]
    UnknownStrategy(String),
    /// The exact solver rejected the matrix (cannot happen for matrices this module builds; kept
    /// matchable so a caller can log it rather than crash).
    #[error("assignment solver failed: {0}")]
    Solver(String),
}

/// Why the next round comes early.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum RoundTrigger {
    /// A robot came up, or bid for the first time.
    RobotUp,
    /// A robot went down.
    RobotDown,
    /// A robot reached its assigned viewpoint.
    Reached,
    /// A robot's bid no longer contains its assigned target.
    TargetGone,
}

/// Counters for logs and reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CoordinatorStats {
    /// Rounds published.
    pub rounds: u64,
    /// Bids accepted.
    pub bids: u64,
    /// Bids ignored: older than the robot's latest, from before it went down, or malformed.
    pub bids_ignored: u64,
    /// Bids dropped for staleness.
    pub bids_stale: u64,
    /// Solves in which the exact solver failed: Burgard's greedy stood in for the round, or,
    /// in a second solve, the first solve's assignment.
    pub solver_fallbacks: u64,
    /// Hungarian rounds whose optimum over each robot's few cheapest targets could not be
    /// certified, so every robot's row was filled to as many targets as there are robots.
    pub full_fills: u64,
    /// Targets withheld from every robot because one went there and declined it (new marks;
    /// a decline near a standing mark only extends it).
    pub withheld: u64,
    /// Hungarian rounds solved a second time with Burgard's discount
    /// ([`CoordinatorConfig::spread_radius`]).
    pub second_solves: u64,
    /// Distinct targets of the latest round (after merging the robots' reports).
    pub last_targets: usize,
}

#[derive(Debug, Clone, Default)]
struct RobotState {
    up: bool,
    /// When the robot was last reported down; bids stamped before it are from the old life.
    down_at: Option<f64>,
    bid: Option<Bid>,
    assigned: Option<AssignmentEntry>,
    /// How the robot is getting on towards its assigned target.
    progress: Option<Progress>,
}

/// A robot's progress towards its assigned target, from the path costs it bids for it.
#[derive(Debug, Clone, Copy)]
struct Progress {
    /// Centroid of the target it is for.
    centroid: [f64; 2],
    /// The lowest path cost bid for it so far, metres.
    best: f64,
    /// When that cost last fell by [`KEEP_PROGRESS`].
    since: f64,
}

/// A target withheld from every robot: one went to it and declined it.
#[derive(Debug, Clone, Copy)]
struct Withheld {
    centroid: [f64; 2],
    until: f64,
}

/// Metres a robot's path cost to its target must fall by to count as progress.
const KEEP_PROGRESS: f64 = 0.5;

/// The coordinator state machine; see the module docs.
#[derive(Debug, Clone)]
pub struct Coordinator {
    epoch: u64,
    config: CoordinatorConfig,
    round: u64,
    last_round_at: Option<f64>,
    pending: Option<RoundTrigger>,
    robots: BTreeMap<RobotId, RobotState>,
    stats: CoordinatorStats,
    solver: hungarian::Solver,
    /// The last round's cost table storage, reused by the next round.
    table_storage: Vec<f64>,
    /// The last Hungarian round's matrix storage, reused by the next round.
    matrix_storage: hungarian::GroupCosts,
    /// Targets withheld from every robot for a while ([`CoordinatorConfig::withhold_ttl`]).
    withheld: Vec<Withheld>,
}

/// Groups a Hungarian row is first filled with (when there are at least that many robots):
/// enough that the optimum is certified in most rounds, few enough that filling them is a small
/// part of a round.
const FIRST_FILL: usize = 8;

impl Coordinator {
    /// A coordinator for `epoch` (strictly greater than any earlier run's: agents ignore older
    /// epochs). Fails if the config does not validate.
    pub fn new(epoch: u64, config: CoordinatorConfig) -> Result<Self, LogicError> {
        config.validate()?;
        Ok(Self {
            epoch,
            config,
            round: 0,
            last_round_at: None,
            pending: None,
            robots: BTreeMap::new(),
            stats: CoordinatorStats::default(),
            solver: hungarian::Solver::default(),
            table_storage: Vec::new(),
            matrix_storage: hungarian::GroupCosts::default(),
            withheld: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CoordinatorConfig {
        &self.config
    }

    /// The epoch.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    /// The last published round (0 before the first).
    pub fn round(&self) -> u64 {
        self.round
    }

    /// Counters.
    pub fn stats(&self) -> CoordinatorStats {
        self.stats
    }

    /// Whether `robot` is considered up (its liveliness token seen, or a bid since).
    pub fn is_up(&self, robot: RobotId) -> bool {
        self.robots.get(&robot).is_some_and(|s| s.up)
    }

    /// Robots currently considered up, sorted.
    pub fn robots_up(&self) -> Vec<RobotId> {
        self.robots
            .iter()
            .filter(|(_, s)| s.up)
            .map(|(id, _)| *id)
            .collect()
    }

    fn trigger(&mut self, why: RoundTrigger) {
        // Keep the first reason; any reason makes the round early.
        self.pending.get_or_insert(why);
    }

    /// A robot's bid. A bid is also evidence the robot is up.
    pub fn on_bid(&mut self, now: f64, bid: Bid) {
        let _ = now;
        if !(bid.stamp.is_finite() && bid.position.iter().all(|v| v.is_finite())) {
            self.stats.bids_ignored += 1;
            return;
        }
        let reach = self.config.reach_radius;
        let merge = self.config.merge_radius;
        let state = self.robots.entry(bid.robot).or_default();
        if state.down_at.is_some_and(|t| bid.stamp <= t)
            || state.bid.as_ref().is_some_and(|b| bid.stamp < b.stamp)
        {
            self.stats.bids_ignored += 1;
            return;
        }
        let first = !state.up || state.bid.is_none();
        state.up = true;
        let mut why = first.then_some(RoundTrigger::RobotUp);
        if let Some(a) = &state.assigned {
            let cost = bid
                .targets
                .iter()
                .filter(|t| t.path_cost.is_finite() && dist(t.centroid, a.centroid) <= merge)
                .map(|t| t.path_cost)
                .reduce(f64::min);
            if dist(bid.position, a.viewpoint) <= reach {
                why.get_or_insert(RoundTrigger::Reached);
            } else if cost.is_none() {
                why.get_or_insert(RoundTrigger::TargetGone);
            }
            let declined = bid
                .targets
                .iter()
                .any(|t| !t.path_cost.is_finite() && dist(t.centroid, a.centroid) <= merge);
            if cost.is_none()
                && declined
                && dist(bid.position, a.viewpoint) <= self.config.visited_radius
                && self.config.objective.visited_ttl > 0.0
            {
                // It went there and declines it: whatever the target promises cannot be seen
                // from there (cells behind a gap the laser cannot resolve). Sending the next
                // robot would only find the same.
                // One mark per place (a robot repeating itself must not grow the list).
                let until = now + self.config.objective.visited_ttl;
                match self
                    .withheld
                    .iter_mut()
                    .find(|w| dist(w.centroid, a.centroid) <= merge)
                {
                    Some(w) => w.until = w.until.max(until),
                    None => {
                        self.withheld.push(Withheld {
                            centroid: a.centroid,
                            until,
                        });
                        self.stats.withheld += 1;
                    }
                }
            }
            let p = state.progress.get_or_insert(Progress {
                centroid: a.centroid,
                best: f64::INFINITY,
                since: now,
            });
            if let Some(c) = cost.filter(|&c| c < p.best - KEEP_PROGRESS) {
                p.best = c;
                p.since = now;
            }
        }
        state.bid = Some(bid);
        self.stats.bids += 1;
        if let Some(why) = why {
            self.trigger(why);
        }
    }

    /// Presence: the robot is up (e.g. its liveliness token appeared).
    pub fn on_robot_up(&mut self, now: f64, robot: RobotId) {
        let _ = now;
        let state = self.robots.entry(robot).or_default();
        if !state.up {
            state.up = true;
            self.trigger(RoundTrigger::RobotUp);
        }
    }

    /// Presence: the robot is gone. Its bid and target are released; the next round comes early.
    pub fn on_robot_down(&mut self, now: f64, robot: RobotId) {
        let state = self.robots.entry(robot).or_default();
        let was_up = state.up;
        state.up = false;
        state.down_at = Some(now);
        state.bid = None;
        state.assigned = None;
        if was_up {
            self.trigger(RoundTrigger::RobotDown);
        }
    }

    /// Advances to `now`; returns the round's assignment when one is due.
    pub fn tick(&mut self, now: f64) -> Option<Assignment> {
        let staleness = self.config.bid_staleness;
        for state in self.robots.values_mut() {
            if state
                .bid
                .as_ref()
                .is_some_and(|b| now - b.stamp > staleness)
            {
                state.bid = None;
                self.stats.bids_stale += 1;
            }
        }
        if !self.config.strategy.is_coordinated() {
            return None;
        }
        let due = match self.last_round_at {
            None => true,
            Some(t) => {
                now - t >= self.config.round_period
                    || (self.pending.is_some() && now - t >= self.config.min_round_interval)
            }
        };
        if !due {
            return None;
        }
        // Taken out for the round (deciding updates the solver's storage and counters) and put
        // back after it; a round of 100 bids used to copy 300 kB of reports here.
        let owned: Vec<Bid> = self
            .robots
            .values_mut()
            .filter(|s| s.up)
            .filter_map(|s| s.bid.take())
            .collect();
        if owned.is_empty() {
            return None;
        }
        let bids: Vec<&Bid> = owned.iter().collect();
        let decision = self.decide(now, &bids);
        let merge_radius = self.config.merge_radius;
        let robots: Vec<RobotId> = owned.iter().map(|b| b.robot).collect();
        for b in owned {
            if let Some(state) = self.robots.get_mut(&b.robot) {
                state.bid = Some(b);
            }
        }
        let targets = decision.targets;
        self.stats.last_targets = targets.len();
        self.round += 1;
        self.last_round_at = Some(now);
        self.pending = None;
        self.stats.rounds += 1;
        let mut entries = Vec::new();
        let mut unassigned = Vec::new();
        for (robot, choice) in robots.iter().zip(decision.choice) {
            let entry = choice.map(|j| {
                let t = &targets[j];
                AssignmentEntry {
                    robot: *robot,
                    target_id: t.id,
                    viewpoint: t.report_of(*robot).map_or(t.viewpoint, |r| r.viewpoint),
                    centroid: t.centroid,
                }
            });
            if let Some(state) = self.robots.get_mut(robot) {
                let same = |p: &Progress| {
                    entry
                        .as_ref()
                        .is_some_and(|e| dist(e.centroid, p.centroid) <= 2.0 * merge_radius)
                };
                if !state.progress.as_ref().is_some_and(same) {
                    state.progress = None;
                }
                state.assigned = entry.clone();
            }
            match entry {
                Some(e) => entries.push(e),
                None => unassigned.push(*robot),
            }
        }
        Some(Assignment {
            round: self.round,
            epoch: self.epoch,
            entries,
            unassigned,
        })
    }

    fn decide(&mut self, now: f64, bids: &[&Bid]) -> Decision {
        let cfg = self.config.clone();
        let mut targets = merge_targets(bids.iter().copied(), cfg.merge_radius, cfg.max_targets);
        self.withheld.retain(|w| w.until > now);
        if !self.withheld.is_empty() {
            let near = 2.0 * cfg.merge_radius;
            let withheld = &self.withheld;
            targets.retain(|t| withheld.iter().all(|w| dist(w.centroid, t.centroid) > near));
            for (j, t) in targets.iter_mut().enumerate() {
                t.id = j as u32;
            }
        }
        // The column of each robot's previous target, if it is still in the set: the nearest
        // centroid (ties to the first target). A frontier shrinks and shifts as it is explored,
        // so the match allows twice the merge radius.
        // A robot that has not got closer to its target for `keep_patience` keeps no bonus: two
        // robots face to face in a corridor, each bound the other's way, stay stuck for good if
        // a switching cost holds each to its target.
        let previous = bids.iter().map(|b| {
            let state = self.robots.get(&b.robot)?;
            let stuck = state
                .progress
                .is_some_and(|p| cfg.keep_patience > 0.0 && now - p.since > cfg.keep_patience);
            (!stuck).then_some(state.assigned.as_ref()?.centroid)
        });
        let keep = nearest_targets_within(&targets, previous, 2.0 * cfg.merge_radius);
        if targets.is_empty() {
            return Decision {
                targets,
                choice: vec![None; bids.len()],
            };
        }
        // The full table (and the k-d tree it needs) only where a strategy reads it.
        let table = |storage: Vec<f64>| {
            let index = TargetIndex::new(&targets);
            build_table_reusing(bids, &targets, &index, cfg.unreported, storage, cfg.threads)
        };
        let choice = match cfg.strategy {
            Strategy::Hungarian => {
                let ig_scale = match cfg.cost_model {
                    CostModel::NormalizedGain => {
                        cfg.objective.gain_weight
                            / max_gain(targets.iter().map(|t| t.information_gain))
                    }
                    CostModel::Utility => 1.0 / cfg.objective.alpha,
                    CostModel::PathCost => 1e-6,
                };
                let (group, groups) = exclusion_groups(&targets, cfg.exclusion_radius);
                let spread_radius = cfg.spread_radius;
                let mut objective = hungarian::Objective {
                    ig_scale,
                    keep: &keep,
                    keep_bonus: cfg.keep_bonus,
                    group: &group,
                    groups,
                    discount: None,
                };
                let outnumbered = groups < bids.len() && groups < targets.len();
                let solved = if outnumbered {
                    self.solve_outnumbered(&objective, &table)
                } else {
                    self.solve_exact(bids, &targets, &objective, &table)
                };
                match solved {
                    Ok(first) if spread_radius > 0.0 && groups >= bids.len() => {
                        // The second solve, with each robot's gains discounted around the
                        // others' first-solve targets (`hungarian::Discount`); should the
                        // solver fail on it, the first solve's optimum stands.
                        let discount =
                            hungarian::Discount::new(bids, &targets, &first, spread_radius);
                        if discount.is_empty() {
                            first
                        } else {
                            objective.discount = Some(&discount);
                            self.stats.second_solves += 1;
                            self.solve_exact(bids, &targets, &objective, &table)
                                .unwrap_or(first)
                        }
                    }
                    Ok(first) => first,
                    Err(()) => self.burgard(&table(Vec::new()), &targets, &keep),
                }
            }
            _ => {
                let t = table(std::mem::take(&mut self.table_storage));
                let choice = self.burgard(&t, &targets, &keep);
                self.table_storage = t.path_cost;
                choice
            }
        };
        Decision { targets, choice }
    }

    /// [`hungarian::Solver::assign_outnumbered`] on the full table. `Err` when the solver
    /// fails (counted).
    fn solve_outnumbered(
        &mut self,
        objective: &hungarian::Objective<'_>,
        table: &dyn Fn(Vec<f64>) -> RoundTable,
    ) -> Result<Vec<Option<usize>>, ()> {
        let t = table(std::mem::take(&mut self.table_storage));
        let storage = std::mem::take(&mut self.matrix_storage);
        let solved = self.solver.assign_outnumbered(&t, objective, storage);
        self.table_storage = t.path_cost;
        match solved {
            Ok((choice, matrix)) => {
                self.matrix_storage = matrix;
                Ok(choice)
            }
            Err(_) => {
                self.stats.solver_fallbacks += 1;
                Err(())
            }
        }
    }

    /// The exact optimum of `objective`'s matrix: first each row's few cheapest groups, whose
    /// optimum the solver's duals certify against everything left out; failing that, rows of
    /// `n`, whose optimum is the full table's by the exchange argument (`prune`'s docs). `Err`
    /// when the solver fails (counted).
    fn solve_exact(
        &mut self,
        bids: &[&Bid],
        targets: &[MergedTarget],
        objective: &hungarian::Objective<'_>,
        table: &dyn Fn(Vec<f64>) -> RoundTable,
    ) -> Result<Vec<Option<usize>>, ()> {
        let unreported = self.config.unreported;
        let n = bids.len();
        let mut need = if objective.groups >= n {
            n.min(FIRST_FILL)
        } else {
            n
        };
        let mut storage = std::mem::take(&mut self.matrix_storage);
        loop {
            let mut matrix = match prune::pruned_costs(
                bids,
                targets,
                unreported,
                objective,
                storage,
                need,
                self.config.threads,
            ) {
                Ok(m) => m,
                Err(matrix) => {
                    need = n;
                    let t = table(std::mem::take(&mut self.table_storage));
                    let m = hungarian::GroupCosts::from_table(&t, objective, matrix);
                    self.table_storage = t.path_cost;
                    m
                }
            };
            let choice = match self.solver.assign(&mut matrix) {
                Ok(c) => c,
                Err(_) => {
                    self.stats.solver_fallbacks += 1;
                    self.matrix_storage = matrix;
                    return Err(());
                }
            };
            if need >= n || self.solver.certifies(&matrix) {
                self.matrix_storage = matrix;
                return Ok(choice);
            }
            self.stats.full_fills += 1;
            storage = matrix;
            need = n;
        }
    }

    fn burgard(
        &self,
        table: &RoundTable,
        targets: &[MergedTarget],
        keep: &[Option<usize>],
    ) -> Vec<Option<usize>> {
        let cfg = &self.config;
        let bonus: Vec<Option<(usize, f64)>> = keep
            .iter()
            .map(|k| k.map(|j| (j, cfg.keep_bonus)))
            .collect();
        // Utilities in metres, like the Hungarian costs: the best target is worth
        // `gain_weight` metres of path before discounting.
        let scale = cfg.objective.gain_weight / max_gain(table.gains.iter().copied());
        let mut scaled = table.clone();
        for g in &mut scaled.gains {
            *g *= scale;
        }
        burgard::assign(&scaled, targets, 1.0, cfg.objective.gain_range, &bonus)
    }
}

/// The round's largest information gain, bits (1 when there is none, so scaling by it is safe).
fn max_gain(gains: impl Iterator<Item = f64>) -> f64 {
    let m = gains.fold(0.0, f64::max);
    if m > 0.0 { m } else { 1.0 }
}

struct Decision {
    targets: Vec<MergedTarget>,
    choice: Vec<Option<usize>>,
}

#[cfg(test)]
mod tests;
