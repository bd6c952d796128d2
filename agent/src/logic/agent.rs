//! [`Agent`]: the state machine tying mapping, target choice, coordination and motion together.

use std::collections::BTreeMap;

use cairn_core::fleet::{Assignment, Bid, BidTarget, Intent, RobotId};
use cairn_core::occupancy::{OccupancyError, TileDelta};

use super::avoid::{self, Envelope, Obstacles, Verdict};
use super::config::{AgentConfig, ConfigError, DecisionMode, MotionConfig};
use super::coord::{Assigned, AssignmentOutcome, CoordState};
use super::follow::{Follow, PathFollower, wrap_angle};
use super::mapping::MapState;
use super::pose::PoseTracker;
use super::targets::{self, PlanCycle, Planner, Scored};
use super::{LaserScan, Pose2, VelocityCommand};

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

/// What [`Agent::on_peer_delta`] did with a delta.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeerDelta {
    /// New or newer: merged into the map.
    Merged,
    /// The map already held this version or a newer one.
    Stale,
    /// Malformed (cells outside the clamping range, bad tile): dropped and counted.
    Rejected,
    /// The agent's own layer at a version this process made (relayed back), or a copy already
    /// merged: ignored.
    Own,
    /// A copy of the own layer made by an earlier start of this robot (a restart): merged
    /// with what this process observed since, so nothing shared before is lost. A tile this
    /// process had observed gets a new version above every one seen and is sent again.
    Recovered {
        /// Whether the tile got a new version and is queued for sending (`false`: taken as it
        /// is, at the version peers hold).
        resend: bool,
    },
}

/// How the agent is deciding right now (the configured mode, or the fallback).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActiveMode {
    /// Following the coordinator's assignments.
    Coordinated,
    /// Configured `Coordinated`, but the coordinator timed out: deciding by utility on its own
    /// and announcing intents.
    Fallback,
    /// Nearest frontier (Yamauchi).
    Nearest,
    /// Utility with intent discounting.
    Utility,
}

/// What the agent is doing this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// No pose received yet; standing still.
    NoPose,
    /// Driving towards its goal.
    Driving,
    /// Standing by for an assignment (Coordinated mode).
    Waiting,
    /// Yielding to a lower-id robot coming the other way.
    Yielding,
    /// No reachable target worth visiting is left on the agent's map.
    Done,
}

/// A snapshot of the agent's state, for status messages and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// The robot.
    pub robot: RobotId,
    /// The configured decision mode.
    pub mode: DecisionMode,
    /// How it is deciding this tick.
    pub active: ActiveMode,
    /// What it is doing.
    pub phase: Phase,
    /// Current goal (a viewpoint), world metres.
    pub goal: Option<[f64; 2]>,
    /// The coordinator's target id when the current goal is an assignment; `None` for a goal
    /// of the robot's own choosing (or none).
    pub goal_target: Option<u32>,
    /// Reachable targets worth visiting in the last planning cycle.
    pub targets: usize,
    /// The `(epoch, round)` of the last accepted assignment.
    pub assignment: Option<(u64, u64)>,
    /// Peer deltas rejected as malformed.
    pub rejected_deltas: u64,
    /// Assignments ignored as stale (older epoch/round or duplicate).
    pub stale_assignments: u64,
    /// Inputs ignored because they were not finite (poses, odometry, scans, peer poses).
    pub rejected_inputs: u64,
    /// Planning decisions made: full cycles, and decisions on the last cycle's products (a new
    /// goal between cycles).
    pub plans: u64,
    /// Full planning cycles run (frontiers, cost field, gains).
    pub cycles: u64,
    /// Times progress stalled and the agent replanned around blocked cells.
    pub stalls: u64,
    /// Ticks on which the safety envelope reduced or stopped the commanded motion.
    pub envelope_interventions: u64,
}

/// Everything a tick produces. The caller sends `deltas` to peers, `bid` to the coordinator,
/// `intent` to peers, and `cmd` to the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Outputs {
    /// The velocity command for the next control period.
    pub cmd: VelocityCommand,
    /// Tiles of the own layer that changed, at most one per tile per `delta_period`.
    pub deltas: Vec<TileDelta>,
    /// A bid for the coordinator (Coordinated mode, every `bid_period` and when a target is done).
    pub bid: Option<Bid>,
    /// The agent's own choice, announced in `Utility` mode and in fallback.
    pub intent: Option<Intent>,
    /// State snapshot.
    pub status: Status,
}

/// Where the agent is going and why.
#[derive(Debug, Clone, PartialEq)]
struct Goal {
    viewpoint: [f64; 2],
    centroid: [f64; 2],
    /// Coordinator target id and `(epoch, round)` for assigned goals.
    assigned: Option<(u32, (u64, u64))>,
    stalls: u32,
}

#[derive(Debug, Clone, Copy)]
struct Peer {
    pos: [f64; 2],
    stamp: f64,
    vel: [f64; 2],
}

/// A region temporarily kept out of planning (a stall).
#[derive(Debug, Clone, Copy)]
struct Mark {
    at: [f64; 2],
    until: f64,
}

/// A goal given up on (unreachable, stalled on three times, or visited without gaining
/// anything), declined until `until`.
#[derive(Debug, Clone, Copy)]
struct GivenUp {
    viewpoint: [f64; 2],
    /// The goal's target centroid (the coordinator's, for an assignment): bids report it as
    /// unreachable even if this robot's own frontiers no longer hold it.
    centroid: [f64; 2],
    until: f64,
}

#[derive(Debug, Clone, Copy)]
struct Progress {
    best: f64,
    since: f64,
}

/// One robot's decision logic. See the [module docs](super).
#[derive(Debug)]
pub struct Agent {
    id: RobotId,
    cfg: AgentConfig,
    pose: PoseTracker,
    map: MapState,
    coord: CoordState,
    peers: BTreeMap<RobotId, Peer>,
    scan_points: Vec<[f64; 2]>,
    /// When, and at which pose, a scan last went into the map (`SensorConfig::insert_travel`).
    last_insert: Option<(f64, Pose2)>,
    /// The latest scan's points that are not on a peer: what planning keeps out of its way.
    scan_walls: Vec<[f64; 2]>,
    clock: f64,
    planner: Planner,
    plan: Option<PlanCycle>,
    /// When the last decision on an earlier cycle's products ran.
    last_quick: Option<f64>,
    last_plan: Option<f64>,
    replan: bool,
    goal: Option<Goal>,
    follower: Option<PathFollower>,
    progress: Option<Progress>,
    blocked: Vec<Mark>,
    given_up: Vec<GivenUp>,
    last_bid: Option<f64>,
    bid_now: bool,
    last_intent: Option<f64>,
    intent_now: bool,
    active: Option<ActiveMode>,
    status: Status,
}

/// A scored target as a bid reports it.
fn bid_target(s: &Scored) -> BidTarget {
    BidTarget {
        local_id: s.id,
        centroid: s.centroid,
        viewpoint: s.viewpoint,
        size: s.size,
        information_gain: s.ig,
        path_cost: s.cost,
        utility: s.utility,
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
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
            envelope_interventions: 0,
        };
        Ok(Self {
            id,
            cfg,
            pose: PoseTracker::default(),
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
        self.pose.current()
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
        self.pose.on_pose(pose);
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
        let Some(pose) = self.pose.current() else {
            return;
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
        let near = self.cfg.avoid.peer_radius + 2.0 * self.cfg.resolution;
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
        if self.insert_due(now, pose) {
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
        match self.coord.on_assignment(now, assignment, self.id) {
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

    fn active_mode(&mut self, now: f64) -> ActiveMode {
        let active = match self.cfg.mode {
            DecisionMode::Nearest => {
                self.coord.leave_coordinated();
                ActiveMode::Nearest
            }
            DecisionMode::Utility => {
                self.coord.leave_coordinated();
                ActiveMode::Utility
            }
            DecisionMode::Coordinated => {
                self.coord.note_coordinated_tick(now);
                if self.coord.timed_out(now, self.cfg.coordinator_timeout) {
                    ActiveMode::Fallback
                } else {
                    ActiveMode::Coordinated
                }
            }
        };
        if self.active != Some(active) {
            // Entering fallback keeps nothing from the coordinator; leaving it drops the own
            // choice so the next assignment (already accepted, or arriving) takes over.
            if self.active.is_some() {
                self.drop_goal();
                if active == ActiveMode::Coordinated
                    && let Assigned::Target(e) = self.coord.assigned().clone()
                {
                    let key = self.coord.last_seen().unwrap_or((0, 0));
                    self.set_goal(Goal {
                        viewpoint: e.viewpoint,
                        centroid: e.centroid,
                        assigned: Some((e.target_id, key)),
                        stalls: 0,
                    });
                }
            }
            self.active = Some(active);
            self.intent_now = matches!(active, ActiveMode::Fallback | ActiveMode::Utility);
        }
        active
    }

    fn set_goal(&mut self, goal: Goal) {
        self.goal = Some(goal);
        self.follower = None;
        self.progress = None;
        self.replan = true;
        self.intent_now = true;
    }

    fn drop_goal(&mut self) {
        self.goal = None;
        self.follower = None;
        self.progress = None;
        self.replan = true;
    }

    fn fresh_peers(&self, now: f64) -> Vec<[f64; 2]> {
        self.peers
            .values()
            .filter(|p| now - p.stamp <= self.cfg.avoid.peer_timeout)
            .map(|p| p.pos)
            .collect()
    }

    /// Whether the path ahead now runs through an obstacle (a newly seen wall or a peer).
    fn path_blocked(&self) -> bool {
        let Some(f) = &self.follower else {
            return false;
        };
        let Some(cells) = self.map.cells() else {
            return false;
        };
        let peers = self.fresh_peers(self.clock);
        let obs = Obstacles {
            points: &[],
            map: Some(cells),
            peers: &peers,
            peer_radius: self.cfg.avoid.peer_radius,
        };
        let r = self.cfg.robot_radius;
        let step = cells.resolution();
        let mut walked = 0.0;
        for w in f.remaining().windows(2) {
            let l = dist(w[0], w[1]);
            let n = (l / step).ceil().max(1.0) as usize;
            for k in 0..=n {
                let t = k as f64 / n as f64;
                let p = [
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                ];
                if avoid::clearance(p[0], p[1], &obs, r) < r * 0.9 {
                    return true;
                }
            }
            walked += l;
            // Only the stretch the robot will drive before the next planning cycle matters.
            if walked > 3.0 {
                break;
            }
        }
        false
    }

    /// Runs one control step at time `now`: planning when due, bids, intents, the command.
    pub fn tick(&mut self, now: f64) -> Outputs {
        self.advance_clock(now);
        let now = self.clock;
        let deltas = self.map.take_deltas(now, self.cfg.delta_period);
        self.blocked.retain(|m| m.until > now);
        self.given_up.retain(|m| m.until > now);
        let Some(pose) = self.pose.current() else {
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
            .is_none_or(|t| now - t >= 0.25 * self.cfg.plan_period);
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
                .is_none_or(|t| now - t >= 0.25 * self.cfg.plan_period)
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
        let Some(pose) = self.pose.current() else {
            return;
        };
        let now = self.clock;
        let active = self.active_mode(now);
        self.planning_cycle(now, pose, active);
    }

    fn planning_cycle(&mut self, now: f64, pose: Pose2, active: ActiveMode) {
        self.last_plan = Some(now);
        self.replan = false;
        self.status.plans += 1;
        self.status.cycles += 1;
        let near = self.cfg.avoid.peer_plan_radius;
        let mut avoid_pts: Vec<[f64; 2]> = self.fresh_peers(now);
        // Far peers will have moved by the time the robot gets there.
        avoid_pts.retain(|p| dist(*p, pose.xy()) < near);
        let peer_count = avoid_pts.len();
        avoid_pts.extend(self.blocked.iter().map(|m| m.at));
        // What the laser sees right now is an obstacle whatever the map says: merged maps can
        // lose a thin wall (peers' long beams, a cell off with their pose noise, sum to "free"
        // over one robot's close-up hits), and the safety envelope, which checks the scan, would
        // then stop the robot on a path planned through it, for good. Points on peers are left
        // out (`on_scan` sorts them; peers are planned around separately); far points are the
        // map's business.
        avoid_pts.extend(
            self.scan_walls
                .iter()
                .copied()
                .filter(|p| dist(*p, pose.xy()) < near),
        );
        let plan = self
            .planner
            .plan_cycle(&mut self.map, pose, &avoid_pts, peer_count, &self.cfg);
        self.plan = plan;
        self.act_on_plan(now, active, true);
    }

    /// The decisions a planning cycle feeds: whether the goal is still worth it, a goal of the
    /// robot's own when it has none and may choose, and the path to the goal, on the last
    /// cycle's products; `fresh` when that cycle ran just now.
    fn act_on_plan(&mut self, now: f64, active: ActiveMode, fresh: bool) {
        // Is the current goal still worth it?
        if let Some(g) = &self.goal {
            let ig = self
                .planner
                .information_gain_at(&self.map, g.viewpoint, &self.cfg);
            if ig < self.cfg.ig_floor {
                self.goal_done(now);
            }
        }
        let Some(plan) = self.plan.as_ref() else {
            return;
        };
        let owned: Vec<Scored> = plan
            .scored
            .iter()
            .filter(|s| {
                s.cost.is_finite() && s.ig >= self.cfg.ig_floor && !self.declined(s.viewpoint)
            })
            .cloned()
            .collect();
        let usable: Vec<&Scored> = owned.iter().collect();
        self.status.targets = usable.len();

        if self.goal.is_none() {
            let mut usable = usable;
            // On an earlier cycle's targets a pick may be spent already: what the robot saw
            // since (arriving at a frontier clears its neighbours too) is checked on the map as
            // it is now, and a spent target is struck off.
            let pick = loop {
                let pick = match active {
                    ActiveMode::Coordinated => {
                        // Between assignments (none yet, or the last one reached, explored or
                        // given up; the next is a round away) the robot heads for what the
                        // round will most likely give it rather than stand: standing was 8–11 %
                        // of a robot's time in the maze. The next assignment replaces it. A
                        // round that left this robot out on purpose is obeyed: it waits.
                        let between = matches!(self.coord.assigned(), Assigned::Nothing);
                        between
                            .then(|| targets::choose_interim(&usable, &self.cfg))
                            .flatten()
                    }
                    ActiveMode::Nearest => targets::choose_nearest(&usable),
                    ActiveMode::Utility | ActiveMode::Fallback => {
                        let intents: Vec<[[f64; 2]; 2]> = self
                            .coord
                            .live_intents(now, self.cfg.intent_timeout)
                            .map(|i| [i.viewpoint, i.centroid])
                            .collect();
                        targets::choose_utility(&usable, &intents, &self.cfg)
                    }
                }
                .map(|s| (s.viewpoint, s.centroid));
                match pick {
                    Some((viewpoint, _))
                        if !fresh
                            && self
                                .planner
                                .information_gain_at(&self.map, viewpoint, &self.cfg)
                                < self.cfg.ig_floor =>
                    {
                        usable.retain(|u| u.viewpoint != viewpoint);
                    }
                    pick => break pick,
                }
            };
            if let Some((viewpoint, centroid)) = pick {
                self.set_goal(Goal {
                    viewpoint,
                    centroid,
                    assigned: None,
                    stalls: 0,
                });
            }
        }

        // (Re)plan the path to the goal on this cycle's cost field.
        let Some(goal) = self.goal.clone() else {
            self.follower = None;
            return;
        };
        let Some(plan) = self.plan.as_ref() else {
            return;
        };
        let path = targets::path_to(plan, goal.viewpoint, &self.cfg).or_else(|| {
            // Peers block the way (a corridor too narrow to pass): plan through them; the
            // yield rule and the safety envelope sort out the meeting. (With no peer near, the
            // path above was already planned without them.)
            plan.peer_trav
                .is_some()
                .then(|| targets::path_through_peers(plan, goal.viewpoint, &self.cfg))
                .flatten()
        });
        match path {
            Some(path) => {
                self.follower = Some(PathFollower::new(path));
                self.replan = false;
            }
            None if !fresh => {
                // Unreachable on an earlier cycle's field, which may predate the way there:
                // decide on a fresh cycle, at the next tick.
                self.last_plan = None;
            }
            None => {
                // Unreachable on our map: give up on it for a while.
                self.give_up(goal.viewpoint, now + self.cfg.motion.blocked_ttl);
                self.goal_done(now);
                self.replan = true;
            }
        }
    }

    /// Declines the current goal, at `viewpoint`, until `until`.
    fn give_up(&mut self, viewpoint: [f64; 2], until: f64) {
        let centroid = self.goal.as_ref().map_or(viewpoint, |g| g.centroid);
        self.given_up.push(GivenUp {
            viewpoint,
            centroid,
            until,
        });
    }

    /// Whether viewpoints `a` and `b` are the same target's for declining it.
    fn same_viewpoint(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        dist(a, b) < self.cfg.motion.goal_tolerance * 2.0
    }

    /// Whether a target at `viewpoint` was given up on lately (unreachable, stalled on three
    /// times, or visited without gaining anything).
    fn declined(&self, viewpoint: [f64; 2]) -> bool {
        self.given_up
            .iter()
            .any(|m| self.same_viewpoint(m.viewpoint, viewpoint))
    }

    /// The goal was reached, explored, or given up on.
    fn goal_done(&mut self, now: f64) {
        let assigned = self.goal.as_ref().is_some_and(|g| g.assigned.is_some());
        self.drop_goal();
        if assigned {
            self.coord.clear_assigned();
        }
        if self.cfg.mode == DecisionMode::Coordinated {
            // Ask for the next target right away.
            self.bid_now = true;
        }
        let _ = now;
    }

    fn maybe_bid(&mut self, now: f64, pose: Pose2) -> Option<Bid> {
        if self.cfg.mode != DecisionMode::Coordinated {
            return None;
        }
        let due = self.last_bid.is_none_or(|t| now - t >= self.cfg.bid_period);
        if !(due || self.bid_now) {
            return None;
        }
        let plan = self.plan.as_ref()?;
        self.bid_now = false;
        self.last_bid = Some(now);
        // Targets given up on (unreachable on this map, stalled three times, or visited without
        // gaining anything) are reported as unreachable, first, so the coordinator cannot assign
        // them to this robot again through an estimate.
        let (mut refused, mut best): (Vec<&Scored>, Vec<&Scored>) = plan
            .scored
            .iter()
            .filter(|s| s.cost.is_finite() && s.ig >= self.cfg.ig_floor)
            .partition(|s| self.declined(s.viewpoint));
        refused.truncate(self.cfg.bid_targets / 2);
        // Goals given up on that this robot's own frontiers no longer hold (beyond its reach on
        // its map): without a report the coordinator estimates a path to them and hands them
        // straight back, round after round, while the robot stands.
        let gone: Vec<BidTarget> = self
            .given_up
            .iter()
            .filter(|m| {
                !refused
                    .iter()
                    .any(|s| self.same_viewpoint(s.viewpoint, m.viewpoint))
            })
            .take((self.cfg.bid_targets / 2).saturating_sub(refused.len()))
            .zip(0..)
            .map(|(m, k)| BidTarget {
                // Out of the range of a cycle's frontier ids.
                local_id: u32::MAX - k,
                centroid: m.centroid,
                viewpoint: m.viewpoint,
                size: 1,
                information_gain: 0.0,
                path_cost: f64::INFINITY,
                utility: f64::NEG_INFINITY,
            })
            .collect();
        // The cheapest targets: the coordinator weighs gains against path costs in metres, where
        // a far target cannot win against a near one by more than the gain weight, so the
        // near ones are the ones it needs exact costs for. (Ranking by `IG − α·cost` would
        // fill the bid with the largest frontiers anywhere on the map, gains in bits being
        // orders of magnitude above α·cost, and leave the near ones to estimates.)
        best.sort_by(|a, b| a.cost.total_cmp(&b.cost).then(a.id.cmp(&b.id)));
        best.truncate(self.cfg.bid_targets - refused.len() - gone.len());
        let unreachable = refused.into_iter().map(|s| BidTarget {
            path_cost: f64::INFINITY,
            utility: f64::NEG_INFINITY,
            ..bid_target(s)
        });
        Some(Bid {
            robot: self.id,
            seen_round: self.coord.seen_round(),
            stamp: now,
            position: pose.xy(),
            targets: best
                .into_iter()
                .map(bid_target)
                .chain(unreachable)
                .chain(gone)
                .collect(),
        })
    }

    fn maybe_intent(&mut self, now: f64, active: ActiveMode) -> Option<Intent> {
        if !matches!(active, ActiveMode::Utility | ActiveMode::Fallback) {
            return None;
        }
        let g = self.goal.as_ref()?;
        let due = self
            .last_intent
            .is_none_or(|t| now - t >= self.cfg.bid_period);
        if !(due || self.intent_now) {
            return None;
        }
        self.intent_now = false;
        self.last_intent = Some(now);
        Some(Intent {
            robot: self.id,
            stamp: now,
            viewpoint: g.viewpoint,
            centroid: g.centroid,
        })
    }

    /// The yield rule: a robot gives way to a lower-id robot that is within `yield_distance`
    /// and coming towards it. While driving it yields to such a robot ahead of it: it stops,
    /// and backs off when very close. Standing still (no path), it backs away from one that
    /// comes very close. The lower id keeps going, planning around the yielding robot (nearby
    /// peers are obstacles in its planning grid) or, in a corridor too narrow to pass, pushing it
    /// back out slowly — the yielding robot keeps backing off while it is approached. Without
    /// this rule two robots meeting head-on would both stop in front of each other for good.
    fn yield_command(&self, now: f64, pose: Pose2, driving: bool) -> Option<VelocityCommand> {
        let a = &self.cfg.avoid;
        for p in self.peers.range(..self.id).map(|(_, p)| p) {
            if now - p.stamp > a.peer_timeout {
                continue;
            }
            let rel = [p.pos[0] - pose.x, p.pos[1] - pose.y];
            let d = rel[0].hypot(rel[1]);
            if d >= a.yield_distance || d < 1e-9 {
                continue;
            }
            let along = (rel[0] * pose.yaw.cos() + rel[1] * pose.yaw.sin()) / d;
            // The peer's speed towards us.
            let closing = -(p.vel[0] * rel[0] + p.vel[1] * rel[1]) / d;
            if closing <= 0.02 {
                continue;
            }
            let close = d < 2.0 * self.cfg.robot_radius + a.safety_margin + 0.3;
            let away = if along > 0.0 { -1.0 } else { 1.0 };
            if driving && along > 0.3 {
                let v = if close { -a.back_off_speed } else { 0.0 };
                return Some(VelocityCommand { v, w: 0.0 });
            }
            if !driving && close {
                return Some(VelocityCommand {
                    v: away * a.back_off_speed,
                    w: 0.0,
                });
            }
        }
        None
    }

    fn envelope(
        &mut self,
        now: f64,
        pose: Pose2,
        desired: VelocityCommand,
    ) -> (VelocityCommand, Verdict) {
        let (cmd, verdict) = self.envelope_check(now, pose, desired);
        if verdict != Verdict::Clear {
            self.status.envelope_interventions += 1;
        }
        (cmd, verdict)
    }

    /// [`avoid::safe_command`] against the scan, the map and fresh peers, not counted.
    fn envelope_check(
        &self,
        now: f64,
        pose: Pose2,
        desired: VelocityCommand,
    ) -> (VelocityCommand, Verdict) {
        let mut peers = self.fresh_peers(now);
        peers.retain(|p| dist(*p, pose.xy()) < self.cfg.avoid.peer_plan_radius);
        let env = Envelope {
            radius: self.cfg.robot_radius,
            margin: self.cfg.avoid.safety_margin,
            horizon: self.cfg.avoid.horizon,
            step: self.cfg.avoid.check_step,
        };
        let obs = Obstacles {
            points: &self.scan_points,
            map: self.map.cells(),
            peers: &peers,
            peer_radius: self.cfg.avoid.peer_radius,
        };
        avoid::safe_command(pose, desired, &env, &obs)
    }

    fn motion(&mut self, now: f64, pose: Pose2, active: ActiveMode) -> (VelocityCommand, Phase) {
        let idle_phase = |s: &Self| {
            if active != ActiveMode::Coordinated && s.status.targets == 0 && s.plan.is_some() {
                Phase::Done
            } else {
                Phase::Waiting
            }
        };
        let followed = self.follower.as_mut().map(|f| {
            (
                f.command(pose, &self.cfg.motion),
                f.goal().unwrap_or(pose.xy()),
            )
        });
        let (desired, goal) = match followed {
            Some((Follow::Drive(c), goal)) => (c, goal),
            Some((Follow::Reached, _)) => {
                // Whatever can be seen from the viewpoint has been seen on arrival: a target still
                // worth visiting from here (an unobservable frontier: cells behind a gap the laser
                // cannot resolve) would only bring the robot straight back, so it is declined for
                // `visited_ttl`.
                if let Some(g) = &self.goal {
                    self.give_up(g.viewpoint, now + self.cfg.motion.visited_ttl);
                }
                self.goal_done(now);
                return (VelocityCommand::default(), idle_phase(self));
            }
            None => {
                // Idle: only get out of the way of a lower-id robot coming through.
                let phase = idle_phase(self);
                return match self.yield_command(now, pose, false) {
                    Some(c) => (self.envelope(now, pose, c).0, Phase::Yielding),
                    None => (VelocityCommand::default(), phase),
                };
            }
        };
        if let Some(c) = self.yield_command(now, pose, true) {
            // Yielding is not a stall: the watchdog restarts when the yield ends.
            self.progress = None;
            return (self.envelope(now, pose, c).0, Phase::Yielding);
        }
        let (mut cmd, verdict) = self.envelope(now, pose, desired);
        if verdict == Verdict::Stopped {
            // Pure pursuit cuts a corner by up to its lookahead. Where that arc would graze the
            // corner, steer for a point a quarter as far along the path instead: the robot
            // turns to follow the path itself (whose cells keep the planner's clearance)
            // rather than standing before the corner until the stall watchdog fires.
            let tight = MotionConfig {
                lookahead: 0.25 * self.cfg.motion.lookahead,
                ..self.cfg.motion.clone()
            };
            let closer = self.follower.as_mut().map(|f| f.command(pose, &tight));
            if let Some(Follow::Drive(c)) = closer {
                let (c, v) = self.envelope_check(now, pose, c);
                if v != Verdict::Stopped {
                    cmd = c;
                }
            }
        }
        self.check_stall(now, pose, goal);
        (cmd, Phase::Driving)
    }

    /// Progress watchdog: if the path left to the goal has not shrunk by `stall_distance` in
    /// `stall_time`, the path ahead is marked blocked for `blocked_ttl` and the agent replans;
    /// after three stalls on one goal it gives the goal up.
    ///
    /// Progress is measured along the path, not as the straight distance to the goal: in a
    /// maze the way to a goal behind a wall first leads away from it, and the straight
    /// distance made the watchdog fire on robots driving at full speed, whose blocked marks
    /// then cut the only corridor there was (traced: the goal unreachable, given up, assigned
    /// again, given up again, the robot standing for the marks' 10 s).
    fn check_stall(&mut self, now: f64, pose: Pose2, goal: [f64; 2]) {
        let Some(d) = self
            .follower
            .as_ref()
            .map(|f| f.remaining_length(pose.xy()))
        else {
            return; // nothing being followed, nothing to stall on
        };
        let m = &self.cfg.motion;
        let p = self.progress.get_or_insert(Progress {
            best: d,
            since: now,
        });
        if d < p.best - m.stall_distance {
            *p = Progress {
                best: d,
                since: now,
            };
            return;
        }
        if now - p.since <= m.stall_time {
            return;
        }
        self.status.stalls += 1;
        self.progress = None;
        let stalls = self.goal.as_ref().map_or(0, |g| g.stalls) + 1;
        if stalls >= 3 {
            self.give_up(goal, now + m.blocked_ttl);
            self.goal_done(now);
            return;
        }
        if let Some(g) = self.goal.as_mut() {
            g.stalls = stalls;
        }
        // Mark the stretch of path just ahead (not the robot's own spot, which must stay
        // plannable) as blocked.
        if let Some(f) = &self.follower {
            let r = self.cfg.robot_radius;
            for w in f.remaining().windows(2) {
                for t in [0.0, 0.5, 1.0] {
                    let q = [
                        w[0][0] + t * (w[1][0] - w[0][0]),
                        w[0][1] + t * (w[1][1] - w[0][1]),
                    ];
                    let dq = dist(q, pose.xy());
                    if dq > 2.0 * r && dq < 2.0 * r + 0.6 {
                        self.blocked.push(Mark {
                            at: q,
                            until: now + m.blocked_ttl,
                        });
                    }
                }
            }
        }
        self.follower = None;
        self.replan = true;
    }
}

fn initial_active(mode: DecisionMode) -> ActiveMode {
    match mode {
        DecisionMode::Coordinated => ActiveMode::Coordinated,
        DecisionMode::Nearest => ActiveMode::Nearest,
        DecisionMode::Utility => ActiveMode::Utility,
    }
}
