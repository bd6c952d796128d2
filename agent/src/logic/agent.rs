//! [`Agent`]: the state machine tying mapping, target choice, coordination and motion together.
//!
//! This file holds the agent's state, its inputs (non-finite or malformed ones are counted
//! and dropped) and [`Agent::tick`]; what a tick decides lives beside it, one concern per
//! file, so each can be read without the rest: [`goal`](super::goal) (decision mode, planning
//! cycle, goal choice), [`decline`](super::decline) (goals given up on),
//! [`bid`](super::bid) (bids and intents), [`motion`](super::motion) (the command and the
//! safety envelope), [`yield_rule`](super::yield_rule), [`watchdog`](super::watchdog) (blocked
//! paths and stalls). The outputs' types are in [`report`](super::report).

use std::collections::BTreeMap;

use cairn_core::fleet::{Assignment, Intent, RobotId};
use cairn_core::occupancy::{OccupancyError, TileDelta};

use super::avoid;
use super::config::{AgentConfig, ConfigError, DecisionMode, Localization};
use super::coord::{Assigned, AssignmentOutcome, CoordState};
use super::decline::{GivenUp, Vanished};
use super::follow::{PathFollower, wrap_angle};
use super::goal::Goal;
use super::mapping::MapState;
use super::pose::PoseTracker;
use super::slam::{ScanStep, SlamState};
use super::targets::{PlanCycle, Planner};
use super::watchdog::{Mark, Progress};
use super::{LaserScan, Pose2, VelocityCommand};

// Re-exported from here, where `mod.rs` takes them.
pub use super::report::{ActiveMode, Outputs, PeerDelta, Phase, Status};

/// How far beyond `peer_radius` of a known peer a beam may end and still be taken as hitting
/// that peer, in map cells.
const PEER_BEAM_CELLS: f64 = 2.0;

/// A new goal between planning cycles is decided no sooner than this fraction of
/// `plan_period` after the last full cycle, and after the last such decision.
const QUICK_PLAN_SPACING: f64 = 0.25;

/// Why an agent could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AgentError {
    /// The configuration failed validation.
    #[error("invalid agent configuration: {0}")]
    Config(#[from] ConfigError),
    /// The occupancy map refused the configured resolution or sensor model.
    #[error("cannot build the map: {0}")]
    Map(#[from] OccupancyError),
}

/// A peer as last heard of: position (metres), when (seconds), and velocity estimated from
/// the two latest positions (m/s).
#[derive(Debug, Clone, Copy)]
pub(super) struct Peer {
    pub(super) pos: [f64; 2],
    pub(super) stamp: f64,
    pub(super) vel: [f64; 2],
}

/// One robot's decision logic. See the [module docs](super).
///
/// The fields are visible to the sibling modules that hold the rest of its methods.
#[derive(Debug)]
pub struct Agent {
    pub(super) id: RobotId,
    pub(super) cfg: AgentConfig,
    pub(super) pose: PoseTracker,
    /// The own SLAM (`localization = slam`).
    pub(super) slam: Option<SlamState>,
    pub(super) map: MapState,
    pub(super) coord: CoordState,
    pub(super) peers: BTreeMap<RobotId, Peer>,
    pub(super) scan_points: Vec<[f64; 2]>,
    /// When, and at which pose, a scan last went into the map (`SensorConfig::insert_travel`).
    pub(super) last_insert: Option<(f64, Pose2)>,
    /// The latest scan's points that are not on a peer: what planning keeps out of its way.
    pub(super) scan_walls: Vec<[f64; 2]>,
    pub(super) clock: f64,
    pub(super) planner: Planner,
    pub(super) plan: Option<PlanCycle>,
    /// When the last decision on an earlier cycle's products ran.
    pub(super) last_quick: Option<f64>,
    pub(super) last_plan: Option<f64>,
    pub(super) replan: bool,
    pub(super) goal: Option<Goal>,
    pub(super) follower: Option<PathFollower>,
    pub(super) progress: Option<Progress>,
    pub(super) blocked: Vec<Mark>,
    pub(super) given_up: Vec<GivenUp>,
    /// Where goals vanished in close view lately (viewpoints, with when the memory ends).
    pub(super) vanished: Vec<Vanished>,
    pub(super) last_bid: Option<f64>,
    pub(super) bid_now: bool,
    pub(super) last_intent: Option<f64>,
    pub(super) intent_now: bool,
    pub(super) active: Option<ActiveMode>,
    pub(super) status: Status,
}

/// Euclidean distance, metres.
pub(super) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl Agent {
    /// A new agent; the configuration is validated.
    pub fn new(id: RobotId, cfg: AgentConfig) -> Result<Self, AgentError> {
        cfg.validate()?;
        let map = MapState::new(id, &cfg)?;
        let status = Status {
            robot: id,
            mode: cfg.mode,
            active: initial_active(cfg.mode),
            phase: Phase::NoPose,
            goal: None,
            goal_target: None,
            targets: 0,
            assignment: None,
            rejected_deltas: 0,
            stale_assignments: 0,
            rejected_inputs: 0,
            plans: 0,
            cycles: 0,
            stalls: 0,
            vanished_goals: 0,
            envelope_interventions: 0,
            localization_lost: false,
            map_rebuilds: 0,
        };
        let slam = (cfg.localization == Localization::Slam).then(|| {
            SlamState::new(
                cairn_slam::SlamConfig::default(),
                cfg.rebuild_shift,
                cfg.rebuild_period,
            )
        });
        Ok(Self {
            id,
            cfg,
            pose: PoseTracker::default(),
            slam,
            map,
            coord: CoordState::default(),
            peers: BTreeMap::new(),
            scan_points: Vec::new(),
            last_insert: None,
            scan_walls: Vec::new(),
            clock: f64::NEG_INFINITY,
            planner: Planner::default(),
            plan: None,
            last_quick: None,
            last_plan: None,
            replan: true,
            goal: None,
            follower: None,
            progress: None,
            blocked: Vec::new(),
            given_up: Vec::new(),
            vanished: Vec::new(),
            last_bid: None,
            bid_now: true,
            last_intent: None,
            intent_now: false,
            active: None,
            status,
        })
    }

    /// The robot this agent drives.
    pub fn id(&self) -> RobotId {
        self.id
    }

    /// The configuration in use.
    pub fn config(&self) -> &AgentConfig {
        &self.cfg
    }

    /// The agent's map (own layer merged with peers' layers, plus dense mirrors).
    pub fn map(&self) -> &MapState {
        &self.map
    }

    /// The latest status (as returned by the last tick).
    pub fn status(&self) -> &Status {
        &self.status
    }

    /// The current pose estimate, if any.
    pub fn pose(&self) -> Option<Pose2> {
        self.current_pose()
    }

    /// The pose in the fleet frame: none before the first estimate with the own SLAM (the
    /// odometry frame is not the fleet's), else the tracker's.
    pub(super) fn current_pose(&self) -> Option<Pose2> {
        if self.slam.as_ref().is_some_and(|s| !s.started()) {
            return None;
        }
        self.pose.current()
    }

    /// Whether a laser at `mount` is mapped from the body origin instead (with the own SLAM:
    /// a mounting that appeared after its first node, or changed).
    pub fn mount_ignored(&self, mount: Pose2) -> bool {
        self.slam.as_ref().is_some_and(|s| s.mount_ignored(mount))
    }

    /// The own SLAM (`localization = slam`), once started.
    pub fn slam(&self) -> Option<&cairn_slam::Slam> {
        self.slam.as_ref().and_then(SlamState::slam)
    }

    /// The path being followed (world metres), if any.
    pub fn path(&self) -> Option<&[[f64; 2]]> {
        self.follower.as_ref().map(PathFollower::path)
    }

    /// Switches the decision mode at runtime; the current goal is dropped and re-decided.
    pub fn set_mode(&mut self, mode: DecisionMode) {
        if mode != self.cfg.mode {
            self.cfg.mode = mode;
            self.drop_goal();
            self.bid_now = true;
        }
    }

    fn advance_clock(&mut self, now: f64) {
        if now.is_finite() && now > self.clock {
            self.clock = now;
        }
    }

    /// A pose estimate in the map frame at time `now` (seconds).
    pub fn on_pose(&mut self, now: f64, pose: Pose2) {
        if !pose.is_finite() || !now.is_finite() {
            self.status.rejected_inputs += 1;
            return;
        }
        self.advance_clock(now);
        match self.slam.as_mut() {
            // The first estimate is the start in the fleet frame; the SLAM tracks from there.
            Some(slam) => {
                if !slam.started() {
                    if slam.start(pose).is_err() {
                        self.status.rejected_inputs += 1;
                        return;
                    }
                    self.pose.on_pose(pose);
                }
            }
            None => self.pose.on_pose(pose),
        }
    }

    /// An odometry reading (odometry frame) with body velocities `v` (m/s) and `w` (rad/s);
    /// used to dead-reckon between pose estimates.
    pub fn on_odometry(&mut self, now: f64, odom: Pose2, v: f64, w: f64) {
        if !odom.is_finite() || !now.is_finite() || !v.is_finite() || !w.is_finite() {
            self.status.rejected_inputs += 1;
            return;
        }
        self.advance_clock(now);
        self.pose.on_odometry(odom, v, w);
    }

    /// A laser scan taken at the current pose: inserted into the own layer; changed tiles are
    /// queued for sending (see [`AgentConfig::delta_period`]) and the scan points are kept for
    /// the safety envelope. Ignored before the first pose.
    pub fn on_scan(&mut self, now: f64, scan: &LaserScan) {
        self.on_scan_mounted(now, scan, Pose2::new(0.0, 0.0, 0.0));
    }

    /// [`Agent::on_scan`] for a laser mounted at `mount` in the body frame (a TurtleBot's
    /// `base_scan` sits a few centimetres behind the body origin): its beams start at the
    /// sensor. The own SLAM takes the mounting of its first scan and tracks the laser
    /// ([`Agent::mount_ignored`] says when a mounting is not applied).
    pub fn on_scan_mounted(&mut self, now: f64, scan: &LaserScan, mount: Pose2) {
        let Some(body) = self.current_pose() else {
            return;
        };
        let pose = if mount.is_identity() {
            body
        } else {
            body.compose(mount)
        };
        if !now.is_finite()
            || !scan.angle_min.is_finite()
            || !scan.angle_increment.is_finite()
            || scan.range_max.is_nan()
            || scan.range_max <= 0.0
        {
            self.status.rejected_inputs += 1;
            return;
        }
        self.advance_clock(now);
        // Beams ending on a known peer see a robot, not the map: they are kept for the safety
        // envelope but left out of mapping (as unusable readings, so they neither mark the peer
        // as a wall nor clear the space behind it).
        let peers = self.fresh_peers(now);
        let near = self.cfg.avoid.peer_radius + PEER_BEAM_CELLS * self.cfg.resolution;
        let near_peer = |p: [f64; 2]| {
            peers
                .iter()
                .any(|q| avoid::nearer(q[0] - p[0], q[1] - p[1], near).is_some())
        };
        self.scan_points.clear();
        self.scan_walls.clear();
        let mut mapped = scan.clone();
        for (i, r) in mapped.ranges.iter_mut().enumerate() {
            let rf = f64::from(*r);
            if rf.is_finite() && rf > 0.0 && rf < scan.range_max {
                let a = pose.yaw + scan.angle_min + i as f64 * scan.angle_increment;
                let p = [pose.x + rf * a.cos(), pose.y + rf * a.sin()];
                self.scan_points.push(p);
                if near_peer(p) {
                    *r = f32::NEG_INFINITY;
                } else {
                    self.scan_walls.push(p);
                }
            }
        }
        if let Some(slam) = self.slam.as_mut() {
            let odom = self.pose.odometry().unwrap_or(pose);
            match slam.on_scan(now, odom, &mapped, mount) {
                ScanStep::NotStarted => {}
                ScanStep::Refused => self.status.rejected_inputs += 1,
                ScanStep::Pose {
                    pose,
                    node,
                    rebuild,
                } => {
                    self.pose.on_pose(pose);
                    if rebuild {
                        slam.rebuild(now, &mut self.map);
                    } else if let Some(at) = node {
                        self.map.insert_scan(at, &mapped);
                    }
                }
            }
            self.status.localization_lost = slam.lost();
            self.status.map_rebuilds = slam.rebuilds;
        } else if self.insert_due(now, pose) {
            self.map.insert_scan(pose, &mapped);
            self.last_insert = Some((now, pose));
        }
        if self.path_blocked() {
            self.replan = true;
        }
    }

    /// Whether a scan taken now at `pose` goes into the map (see
    /// [`SensorConfig::insert_travel`](super::config::SensorConfig::insert_travel)).
    fn insert_due(&self, now: f64, pose: Pose2) -> bool {
        let s = &self.cfg.sensor;
        self.last_insert.is_none_or(|(t, p)| {
            now - t >= s.insert_interval
                || now < t
                || dist([pose.x, pose.y], [p.x, p.y]) >= s.insert_travel
                || wrap_angle(pose.yaw - p.yaw).abs() >= s.insert_turn
        })
    }

    /// A peer's tile delta: merged into the map (idempotent; older versions are ignored).
    /// Malformed deltas are counted and dropped. Says what happened, for the caller's counters.
    ///
    /// A tile of the agent's own layer is either its own, relayed back (ignored), or a copy of
    /// what an earlier start of this robot shared before a restart: that is merged back
    /// ([`MapState::apply_own`]).
    pub fn on_peer_delta(&mut self, delta: &TileDelta) -> PeerDelta {
        if delta.robot == self.id {
            return match self.map.apply_own(delta) {
                Ok(Some(resend)) => PeerDelta::Recovered { resend },
                Ok(None) => PeerDelta::Own,
                Err(_) => {
                    self.status.rejected_deltas += 1;
                    PeerDelta::Rejected
                }
            };
        }
        match self.map.apply_peer(delta) {
            Ok(true) => PeerDelta::Merged,
            Ok(false) => PeerDelta::Stale,
            Err(_) => {
                self.status.rejected_deltas += 1;
                PeerDelta::Rejected
            }
        }
    }

    /// An assignment from the coordinator; stale ones (older epoch, or older/equal round within
    /// the epoch) are ignored.
    pub fn on_assignment(&mut self, assignment: &Assignment) {
        let now = self.clock;
        match self
            .coord
            .on_assignment(now, assignment, self.id, self.cfg.coordinator_timeout)
        {
            AssignmentOutcome::Stale => self.status.stale_assignments += 1,
            AssignmentOutcome::Accepted(mine) => {
                self.status.assignment = self.coord.last_seen();
                if self.cfg.mode != DecisionMode::Coordinated {
                    return;
                }
                let key = self.coord.last_seen().unwrap_or((0, 0));
                match mine {
                    Assigned::Target(e) => {
                        // A repeat of the same target in a later round keeps the path.
                        // (The viewpoint of a frontier being explored creeps as it shrinks.)
                        let same = self.goal.as_ref().is_some_and(|g| {
                            g.assigned.is_some()
                                && dist(g.viewpoint, e.viewpoint) < self.cfg.motion.goal_tolerance
                        });
                        if !same {
                            self.set_goal(Goal {
                                viewpoint: e.viewpoint,
                                centroid: e.centroid,
                                assigned: Some((e.target_id, key)),
                                stalls: 0,
                            });
                        } else if let Some(g) = self.goal.as_mut() {
                            g.assigned = Some((e.target_id, key));
                        }
                    }
                    Assigned::Unassigned | Assigned::Nothing => {
                        if self.goal.as_ref().is_some_and(|g| g.assigned.is_some())
                            || self.active == Some(ActiveMode::Fallback)
                        {
                            self.drop_goal();
                        }
                    }
                }
            }
        }
    }

    /// A peer's intent (its self-chosen target); remembered for `intent_timeout`.
    pub fn on_intent(&mut self, intent: &Intent) {
        if !(intent.viewpoint[0].is_finite()
            && intent.viewpoint[1].is_finite()
            && intent.centroid[0].is_finite()
            && intent.centroid[1].is_finite())
        {
            self.status.rejected_inputs += 1;
            return;
        }
        self.coord.on_intent(intent, self.id);
    }

    /// A peer's position at time `now` (from its status, bid, or the simulator); peers are
    /// dynamic obstacles for planning and the yield rule.
    pub fn on_peer_pose(&mut self, now: f64, robot: RobotId, position: [f64; 2]) {
        if robot == self.id {
            return;
        }
        if !(now.is_finite() && position[0].is_finite() && position[1].is_finite()) {
            self.status.rejected_inputs += 1;
            return;
        }
        let vel = match self.peers.get(&robot) {
            Some(p) if now > p.stamp => [
                (position[0] - p.pos[0]) / (now - p.stamp),
                (position[1] - p.pos[1]) / (now - p.stamp),
            ],
            Some(p) if now == p.stamp => p.vel,
            Some(_) => return, // older than what we have
            None => [0.0, 0.0],
        };
        self.peers.insert(
            robot,
            Peer {
                pos: position,
                stamp: now,
                vel,
            },
        );
    }

    /// Positions of the peers heard from within `peer_timeout` of `now`.
    pub(super) fn fresh_peers(&self, now: f64) -> Vec<[f64; 2]> {
        self.peers
            .values()
            .filter(|p| now - p.stamp <= self.cfg.avoid.peer_timeout)
            .map(|p| p.pos)
            .collect()
    }

    /// Runs one control step at time `now`: planning when due, bids, intents, the command.
    pub fn tick(&mut self, now: f64) -> Outputs {
        self.advance_clock(now);
        let now = self.clock;
        let deltas = self.map.take_deltas(now, self.cfg.delta_period);
        self.blocked.retain(|m| m.until > now);
        self.given_up.retain(|m| m.until > now);
        self.vanished.retain(|v| v.until > now);
        let Some(pose) = self.current_pose() else {
            self.status.phase = Phase::NoPose;
            return Outputs {
                cmd: VelocityCommand::default(),
                deltas,
                bid: None,
                intent: None,
                status: self.status.clone(),
            };
        };
        let active = self.active_mode(now);
        self.status.active = active;
        self.status.mode = self.cfg.mode;

        let due = self
            .last_plan
            .is_none_or(|t| now - t >= self.cfg.plan_period);
        let soon = self
            .last_plan
            .is_none_or(|t| now - t >= QUICK_PLAN_SPACING * self.cfg.plan_period);
        // A new goal between cycles (an assignment, the last goal reached or spent) is decided
        // and planned on the last cycle's products, at most a period old: a full cycle for it
        // was a third of all cycles, and the map changes little in that time. A cycle that
        // cannot reach the goal leaves it to a fresh one.
        if due || (self.replan && soon && self.plan.is_none()) {
            self.planning_cycle(now, pose, active);
        } else if self.replan
            && soon
            && self
                .last_quick
                .is_none_or(|t| now - t >= QUICK_PLAN_SPACING * self.cfg.plan_period)
        {
            self.replan = false;
            self.last_quick = Some(now);
            self.status.plans += 1;
            self.act_on_plan(now, active, false);
        }

        let bid = self.maybe_bid(now, pose);
        let intent = self.maybe_intent(now, active);
        let (cmd, phase) = self.motion(now, pose, active);
        self.status.phase = phase;
        self.status.goal = self.goal.as_ref().map(|g| g.viewpoint);
        self.status.goal_target = self.goal.as_ref().and_then(|g| g.assigned).map(|a| a.0);
        Outputs {
            cmd,
            deltas,
            bid,
            intent,
            status: self.status.clone(),
        }
    }

    /// Runs a planning cycle at `now` right away (what `tick` does every `plan_period`), for
    /// benchmarks and callers that want a fresh plan. Does nothing before the first pose.
    pub fn plan_now(&mut self, now: f64) {
        self.advance_clock(now);
        let Some(pose) = self.current_pose() else {
            return;
        };
        let now = self.clock;
        let active = self.active_mode(now);
        self.planning_cycle(now, pose, active);
    }
}

fn initial_active(mode: DecisionMode) -> ActiveMode {
    match mode {
        DecisionMode::Coordinated => ActiveMode::Coordinated,
        DecisionMode::Nearest => ActiveMode::Nearest,
        DecisionMode::Utility => ActiveMode::Utility,
    }
}
