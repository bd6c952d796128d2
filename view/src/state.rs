//! The view's state: plain data in, plain data out, time passed in.
//!
//! [`ViewState::apply`] takes one [`Input`] (a sample's key and payload bytes, a robot's
//! liveliness, or a clock tick, each with its receive time) and returns the [`Update`]s the
//! page needs to stay equal to the state; [`ViewState::snapshot`] is the list of updates that
//! builds the page from nothing. A client therefore gets the snapshot once and the updates after
//! it, never a full-map poll. Nothing here touches zenoh, tokio or the clock.
//!
//! The merged map is the agents' own [`OccupancyMap`], fed with the same `map/tiles` stream under
//! the same limits (resolution and extent of the agents' config), so the view shows exactly
//! what an agent holding every layer would. Every input that cannot be used (a payload that
//! fails validation, a tile of another grid or beyond the extent, more robots than the map
//! holds) is counted under `rejected.<reason>` and dropped; nothing panics.

use std::collections::{BTreeMap, VecDeque};

use base64::Engine;
use cairn_core::Cell;
use cairn_core::occupancy::{
    ApplyOutcome, CellThresholds, FixedThresholds, MapLimits, OccupancyMap, SensorModel, TileKey,
};
use cairn_proto::keys::{self, Key, RobotTopic};
use cairn_proto::{AnyMessage, MessageKind, RejectReason, v1};
use serde::Serialize;

/// Robots the view follows at most: as many layers as the agents' map holds
/// ([`MapLimits::max_robots`]); more are refused as `rejected.too_many_robots`.
pub const MAX_ROBOTS: usize = 1024;

/// Points kept of each robot's trajectory (the oldest go first).
pub const TRAIL_POINTS: usize = 2000;

/// A robot must move this far (metres) before its trajectory gets a new point.
pub const TRAIL_SPACING: f64 = 0.1;

/// Points kept of the coverage curve (one per [`Input::Tick`]; the oldest go first).
pub const COVERAGE_POINTS: usize = 7200;

/// Bid targets kept per robot (the highest utilities).
pub const TARGETS_PER_ROBOT: usize = 64;

/// How the view was set up: the agents' map grid and extent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewConfig {
    /// The agents' cell size, metres (their config's `resolution`).
    pub resolution: f64,
    /// The agents' map half-width around the origin, metres (their config's `map_extent`).
    pub map_extent: f64,
}

/// One thing that happened, with its receive time (UNIX seconds).
#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    /// A sample on `key` with its payload bytes, as received (not yet validated).
    Sample {
        /// Key expression.
        key: String,
        /// Payload.
        payload: Vec<u8>,
        /// Receive time, UNIX seconds.
        time: f64,
    },
    /// A robot's liveliness token appeared (`alive`) or left.
    Alive {
        /// The token's key, `cairn/<fleet>/alive/robot/<id>`.
        key: String,
        /// Appeared or left.
        alive: bool,
        /// Receive time, UNIX seconds.
        time: f64,
    },
    /// The clock: samples the coverage curve.
    Tick {
        /// Now, UNIX seconds.
        time: f64,
    },
}

/// What the page must change; serialised as JSON objects tagged by `type`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Update {
    /// The map grid: sent first, so the page can place tiles.
    Grid {
        /// Cell size, metres.
        resolution: f64,
        /// Cells per tile edge.
        tile_size: i64,
    },
    /// One tile of the merged map: `cells` is base64 of tile_size² bytes, row-major from the
    /// bottom row, 0 unknown, 1 free, 2 occupied.
    Tile {
        /// Tile column.
        tx: i32,
        /// Tile row.
        ty: i32,
        /// Encoded classes.
        cells: String,
        /// The header stamp of the tile message that changed it (seconds; UNIX time outside
        /// the simulator), so the page can measure publication → pixels. 0 in snapshots.
        stamp: f64,
    },
    /// A robot's current state (the whole record: small, and the page replaces its copy).
    Robot(RobotView),
    /// A point appended to a robot's trajectory.
    Trail {
        /// Robot id.
        robot: u32,
        /// Position, map frame, metres.
        x: f64,
        /// Position, map frame, metres.
        y: f64,
    },
    /// A robot's whole trajectory (snapshots only).
    Trails {
        /// Robot id.
        robot: u32,
        /// Positions, oldest first, as `[x, y]`.
        points: Vec<[f64; 2]>,
    },
    /// The coordinator's latest assignment.
    Assignment(AssignmentView),
    /// A robot's latest bid targets.
    Bids {
        /// Robot id.
        robot: u32,
        /// Its best targets.
        targets: Vec<TargetView>,
    },
    /// A point of the coverage curve.
    Coverage(CoveragePoint),
    /// The view's counters (received, rejected by reason).
    Counters {
        /// Name → count.
        counters: BTreeMap<String, u64>,
    },
}

/// What the page shows of one robot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotView {
    /// Robot id.
    pub id: u32,
    /// Liveliness token present.
    pub alive: bool,
    /// The agent's own pose estimate `[x, y, yaw]` (metres, radians), if one was heard.
    pub pose: Option<[f64; 3]>,
    /// The simulator's true pose, if the simulator publishes one.
    pub truth: Option<[f64; 3]>,
    /// Phase from its status: idle, exploring, waiting, stuck, done, fault (`unknown` before
    /// any status).
    pub phase: String,
    /// How it decides: coordinated, nearest, utility, fallback.
    pub mode: String,
    /// Its current goal's viewpoint, if any, from its status.
    pub goal: Option<[f64; 2]>,
    /// Its localisation is lost.
    pub localization_lost: bool,
    /// Counters from its status: scans inserted, tiles sent and merged, distance (m),
    /// map rebuilds; and its rejections by reason.
    pub counters: BTreeMap<String, f64>,
    /// Receive time of the last message about it, seconds since the view started.
    pub last_heard: f64,
}

/// The latest assignment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AssignmentView {
    /// Coordinator id.
    pub coordinator: u32,
    /// Epoch.
    pub epoch: u64,
    /// Round.
    pub round: u64,
    /// Robot → viewpoint and centroid.
    pub entries: Vec<AssignedTarget>,
    /// Robots without a target this round.
    pub unassigned: Vec<u32>,
    /// Robots released as presumed gone.
    pub released: Vec<u32>,
}

/// One line robot → target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AssignedTarget {
    /// Robot id.
    pub robot: u32,
    /// Target id in the round.
    pub target: u32,
    /// Where to go, metres.
    pub viewpoint: [f64; 2],
    /// The frontier it serves, metres.
    pub centroid: [f64; 2],
}

/// A bid target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetView {
    /// Frontier centroid, metres.
    pub centroid: [f64; 2],
    /// Viewpoint, metres.
    pub viewpoint: [f64; 2],
    /// Information gain − α·cost (`null` when unreachable).
    pub utility: Option<f64>,
}

/// One point of the coverage curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CoveragePoint {
    /// Seconds since the view started.
    pub t: f64,
    /// Known area of the merged map (free or occupied), m².
    pub known_m2: f64,
    /// The simulator's coverage of the reachable free space (fraction), when it publishes one.
    pub fraction: Option<f64>,
}

/// See the module docs.
#[derive(Debug)]
pub struct ViewState {
    map: OccupancyMap,
    classes: FixedThresholds,
    /// Known cells per tile of the merged map (for the known area without a full scan).
    known: BTreeMap<TileKey, u32>,
    known_total: u64,
    robots: BTreeMap<u32, RobotView>,
    trails: BTreeMap<u32, VecDeque<[f64; 2]>>,
    bids: BTreeMap<u32, Vec<TargetView>>,
    assignment: Option<AssignmentView>,
    /// (epoch, round) of the shown assignment: older ones are ignored.
    assignment_order: (u64, u64),
    coverage: VecDeque<CoveragePoint>,
    truth_coverage: Option<f64>,
    counters: BTreeMap<String, u64>,
    start: Option<f64>,
}

impl ViewState {
    /// An empty view of a fleet whose agents map at `config`'s grid.
    pub fn new(config: ViewConfig) -> Result<ViewState, cairn_core::occupancy::OccupancyError> {
        let limits = MapLimits::default().with_extent(config.map_extent, config.resolution);
        let map = OccupancyMap::with_model(
            config.resolution,
            [0.0, 0.0],
            SensorModel::default(),
            limits,
        )?;
        Ok(ViewState {
            map,
            classes: CellThresholds::default().fixed()?,
            known: BTreeMap::new(),
            known_total: 0,
            robots: BTreeMap::new(),
            trails: BTreeMap::new(),
            bids: BTreeMap::new(),
            assignment: None,
            assignment_order: (0, 0),
            coverage: VecDeque::new(),
            truth_coverage: None,
            counters: BTreeMap::new(),
            start: None,
        })
    }

    /// The counters: `received.<kind>`, `rejected.<reason>`, `rejected.<kind>.<reason>`.
    pub fn counters(&self) -> &BTreeMap<String, u64> {
        &self.counters
    }

    /// The robots followed, by id.
    pub fn robots(&self) -> &BTreeMap<u32, RobotView> {
        &self.robots
    }

    /// The latest assignment.
    pub fn assignment(&self) -> Option<&AssignmentView> {
        self.assignment.as_ref()
    }

    /// Known area of the merged map, m².
    pub fn known_m2(&self) -> f64 {
        self.known_total as f64 * self.map.resolution().powi(2)
    }

    /// The merged map (the agents' type).
    pub fn map(&self) -> &OccupancyMap {
        &self.map
    }

    fn count(&mut self, name: String) {
        *self.counters.entry(name).or_insert(0) += 1;
    }

    fn reject(&mut self, kind: Option<MessageKind>, reason: &str, key: &str, detail: &str) {
        let first = !self.counters.contains_key(&format!("rejected.{reason}"));
        self.count(format!("rejected.{reason}"));
        if let Some(k) = kind {
            self.count(format!("rejected.{}.{reason}", k.name()));
        }
        if first {
            tracing::warn!(key, reason, detail, "view: rejected input");
        } else {
            tracing::debug!(key, reason, detail, "view: rejected input");
        }
    }

    fn since_start(&mut self, time: f64) -> f64 {
        let t0 = *self.start.get_or_insert(time);
        (time - t0).max(0.0)
    }

    /// Applies one input; returns what the page must change.
    pub fn apply(&mut self, input: Input) -> Vec<Update> {
        match input {
            Input::Sample { key, payload, time } => {
                let t = self.since_start(time);
                self.sample(&key, &payload, t)
            }
            Input::Alive { key, alive, time } => {
                let t = self.since_start(time);
                match keys::parse(&key) {
                    Ok(Key::RobotAlive { robot, .. }) => self
                        .robot_mut(robot, t)
                        .map(|r| {
                            r.alive = alive;
                            vec![Update::Robot(r.clone())]
                        })
                        .unwrap_or_default(),
                    _ => {
                        self.reject(None, "bad_key", &key, "not a robot liveliness key");
                        Vec::new()
                    }
                }
            }
            Input::Tick { time } => {
                let t = self.since_start(time);
                let p = CoveragePoint {
                    t,
                    known_m2: self.known_m2(),
                    fraction: self.truth_coverage,
                };
                if self.coverage.len() == COVERAGE_POINTS {
                    self.coverage.pop_front();
                }
                self.coverage.push_back(p);
                vec![
                    Update::Coverage(p),
                    Update::Counters {
                        counters: self.counters.clone(),
                    },
                ]
            }
        }
    }

    /// The robot `id`'s record, created if there is room.
    fn robot_mut(&mut self, id: u32, t: f64) -> Option<&mut RobotView> {
        if !self.robots.contains_key(&id) && self.robots.len() >= MAX_ROBOTS {
            self.reject(
                None,
                "too_many_robots",
                &id.to_string(),
                "robot limit reached",
            );
            return None;
        }
        let r = self.robots.entry(id).or_insert_with(|| RobotView {
            id,
            alive: false,
            pose: None,
            truth: None,
            phase: "unknown".into(),
            mode: "unknown".into(),
            goal: None,
            localization_lost: false,
            counters: BTreeMap::new(),
            last_heard: t,
        });
        r.last_heard = t;
        Some(r)
    }

    fn sample(&mut self, key: &str, payload: &[u8], t: f64) -> Vec<Update> {
        let parsed = match keys::parse(key) {
            Ok(k) => k,
            Err(e) => {
                self.reject(None, "bad_key", key, &e.to_string());
                return Vec::new();
            }
        };
        // Only the keys that carry one kind in a put (map/pull's queries never arrive here).
        let [kind] = parsed.payloads() else {
            self.reject(None, "bad_key", key, "no single payload kind on this key");
            return Vec::new();
        };
        let kind = *kind;
        let msg = match decode(kind, key, payload) {
            Ok(m) => m,
            Err(e) => {
                self.reject(Some(kind), e.reason().as_str(), key, &e.to_string());
                return Vec::new();
            }
        };
        self.count(format!("received.{}", kind.name()));
        match (parsed, msg) {
            (
                Key::Robot {
                    topic: RobotTopic::MapTiles,
                    ..
                },
                AnyMessage::TileDelta(tile),
            ) => self.tile(key, &tile),
            (
                Key::Robot {
                    robot,
                    topic: RobotTopic::Pose,
                    ..
                },
                AnyMessage::PoseEstimate(p),
            ) => {
                let pose = pose3(p.pose.as_ref());
                self.pose(robot, pose, t)
            }
            (Key::Robot { robot, .. }, AnyMessage::RobotStatus(s)) => self.status(robot, &s, t),
            (Key::Robot { robot, .. }, AnyMessage::BidReport(b)) => self.bid(robot, &b, t),
            (_, AnyMessage::Assignment(a)) => self.assign(&a),
            (_, AnyMessage::GroundTruth(g)) => self.truth(&g, t),
            // Sensors, commands, digests, intents, localisation: recorded, not drawn.
            _ => Vec::new(),
        }
    }

    fn tile(&mut self, key: &str, tile: &v1::TileDelta) -> Vec<Update> {
        let delta = match cairn_transport::wire::tile_from_wire(tile, self.map.resolution()) {
            Ok(d) => d,
            Err(e) => {
                self.reject(
                    Some(MessageKind::TileDelta),
                    e.reason().as_str(),
                    key,
                    &e.to_string(),
                );
                return Vec::new();
            }
        };
        match self.map.apply_delta(&delta) {
            Ok(ApplyOutcome::Applied { .. }) => {
                let stamp = tile.header.as_ref().map_or(0.0, |h| h.stamp);
                self.tile_update(delta.tile, stamp).into_iter().collect()
            }
            Ok(ApplyOutcome::Stale { .. }) => Vec::new(),
            Err(e) => {
                self.reject(
                    Some(MessageKind::TileDelta),
                    RejectReason::OutOfRange.as_str(),
                    key,
                    &e.to_string(),
                );
                Vec::new()
            }
        }
    }

    /// The merged tile `key` as the page draws it; refreshes the known-cell count.
    fn tile_update(&mut self, key: TileKey, stamp: f64) -> Option<Update> {
        let (known, cells) = self.tile_cells(key)?;
        let old = self.known.insert(key, known).unwrap_or(0);
        self.known_total = self.known_total + u64::from(known) - u64::from(old);
        Some(Update::Tile {
            tx: key.x,
            ty: key.y,
            cells,
            stamp,
        })
    }

    /// Tile `key` of the merged map: its known cells and its classes in base64 (see
    /// [`Update::Tile`]).
    fn tile_cells(&self, key: TileKey) -> Option<(u32, String)> {
        let classes = self.classes;
        let grid = self
            .map
            .export_with(key.rect(), move |q| match classes.classify(q) {
                Cell::Unknown => 0u8,
                Cell::Free => 1,
                Cell::Occupied => 2,
            })
            .ok()?;
        let known = grid.data().iter().filter(|&&c| c != 0).count() as u32;
        let cells = base64::engine::general_purpose::STANDARD.encode(grid.data());
        Some((known, cells))
    }

    fn pose(&mut self, robot: u32, pose: [f64; 3], t: f64) -> Vec<Update> {
        let Some(r) = self.robot_mut(robot, t) else {
            return Vec::new();
        };
        r.pose = Some(pose);
        let mut out = vec![Update::Robot(r.clone())];
        let trail = self.trails.entry(robot).or_default();
        let far = trail
            .back()
            .is_none_or(|&[x, y]| (pose[0] - x).hypot(pose[1] - y) >= TRAIL_SPACING);
        if far {
            if trail.len() == TRAIL_POINTS {
                trail.pop_front();
            }
            trail.push_back([pose[0], pose[1]]);
            out.push(Update::Trail {
                robot,
                x: pose[0],
                y: pose[1],
            });
        }
        out
    }

    fn status(&mut self, robot: u32, s: &v1::RobotStatus, t: f64) -> Vec<Update> {
        let Some(r) = self.robot_mut(robot, t) else {
            return Vec::new();
        };
        r.phase = phase_name(s.state()).into();
        r.mode = mode_name(s.mode()).into();
        r.goal = s
            .target
            .as_ref()
            .and_then(|g| g.viewpoint)
            .map(|p| [p.x, p.y]);
        r.localization_lost = s.localization_lost;
        let mut c = BTreeMap::new();
        c.insert("scans_inserted".to_owned(), s.scans_inserted as f64);
        c.insert("tiles_sent".to_owned(), s.tiles_sent as f64);
        c.insert("tiles_merged".to_owned(), s.tiles_merged as f64);
        c.insert("distance_m".to_owned(), s.distance);
        c.insert("map_rebuilds".to_owned(), s.map_rebuilds as f64);
        for rej in &s.rejected {
            c.insert(format!("rejected.{}", rej.reason), rej.count as f64);
        }
        r.counters = c;
        if r.pose.is_none() {
            r.pose = Some(pose3(s.pose.as_ref()));
        }
        vec![Update::Robot(r.clone())]
    }

    fn bid(&mut self, robot: u32, b: &v1::BidReport, t: f64) -> Vec<Update> {
        if self.robot_mut(robot, t).is_none() {
            return Vec::new();
        }
        let mut targets: Vec<TargetView> = b
            .targets
            .iter()
            .map(|t| TargetView {
                centroid: xy(t.centroid.as_ref()),
                viewpoint: xy(t.viewpoint.as_ref()),
                utility: t.utility.is_finite().then_some(t.utility),
            })
            .collect();
        // Best first, ties in report order (a stable sort), unreachable last.
        targets.sort_by(|a, b| {
            let u = |t: &TargetView| t.utility.unwrap_or(f64::NEG_INFINITY);
            u(b).total_cmp(&u(a))
        });
        targets.truncate(TARGETS_PER_ROBOT);
        self.bids.insert(robot, targets.clone());
        vec![Update::Bids { robot, targets }]
    }

    fn assign(&mut self, a: &v1::Assignment) -> Vec<Update> {
        // A restarted coordinator has a higher epoch; within one, rounds only grow.
        if (a.epoch, a.round) < self.assignment_order {
            return Vec::new();
        }
        self.assignment_order = (a.epoch, a.round);
        let view = AssignmentView {
            coordinator: a.coordinator,
            epoch: a.epoch,
            round: a.round,
            entries: a
                .entries
                .iter()
                .map(|e| AssignedTarget {
                    robot: e.robot,
                    target: e.target_id,
                    viewpoint: xy(e.viewpoint.as_ref()),
                    centroid: xy(e.centroid.as_ref()),
                })
                .collect(),
            unassigned: a.unassigned.clone(),
            released: a.released.clone(),
        };
        self.assignment = Some(view.clone());
        vec![Update::Assignment(view)]
    }

    fn truth(&mut self, g: &v1::GroundTruth, t: f64) -> Vec<Update> {
        if g.reachable_cells > 0 {
            self.truth_coverage = Some(g.coverage);
        }
        let mut out = Vec::new();
        for rt in &g.robots {
            let pose = pose3(rt.pose.as_ref());
            if let Some(r) = self.robot_mut(rt.robot, t) {
                r.truth = Some(pose);
                out.push(Update::Robot(r.clone()));
            }
        }
        out
    }

    /// The updates that build the page from nothing: grid, every tile, robots and their
    /// trajectories, bids, the assignment, the coverage curve and the counters.
    pub fn snapshot(&self) -> Vec<Update> {
        let mut out = vec![Update::Grid {
            resolution: self.map.resolution(),
            tile_size: cairn_core::occupancy::TILE_SIZE,
        }];
        for &key in self.known.keys() {
            if let Some((_, cells)) = self.tile_cells(key) {
                out.push(Update::Tile {
                    tx: key.x,
                    ty: key.y,
                    cells,
                    stamp: 0.0,
                });
            }
        }
        out.extend(self.robots.values().cloned().map(Update::Robot));
        for (&robot, trail) in &self.trails {
            out.push(Update::Trails {
                robot,
                points: trail.iter().copied().collect(),
            });
        }
        for (&robot, targets) in &self.bids {
            out.push(Update::Bids {
                robot,
                targets: targets.clone(),
            });
        }
        out.extend(self.assignment.clone().map(Update::Assignment));
        out.extend(self.coverage.iter().copied().map(Update::Coverage));
        out.push(Update::Counters {
            counters: self.counters.clone(),
        });
        out
    }
}

/// Decodes and validates a payload of `kind` against its key (kind, subject and every field
/// rule: [`cairn_proto::decode_at`]).
fn decode(
    kind: MessageKind,
    key: &str,
    payload: &[u8],
) -> Result<AnyMessage, cairn_proto::ProtoError> {
    use cairn_proto::decode_at;
    Ok(match kind {
        MessageKind::TileDelta => {
            AnyMessage::TileDelta(decode_at::<v1::TileDelta>(key, payload)?.into_inner())
        }
        MessageKind::PoseEstimate => {
            AnyMessage::PoseEstimate(decode_at::<v1::PoseEstimate>(key, payload)?.into_inner())
        }
        MessageKind::RobotStatus => {
            AnyMessage::RobotStatus(decode_at::<v1::RobotStatus>(key, payload)?.into_inner())
        }
        MessageKind::BidReport => {
            AnyMessage::BidReport(decode_at::<v1::BidReport>(key, payload)?.into_inner())
        }
        MessageKind::Assignment => {
            AnyMessage::Assignment(decode_at::<v1::Assignment>(key, payload)?.into_inner())
        }
        MessageKind::GroundTruth => {
            AnyMessage::GroundTruth(decode_at::<v1::GroundTruth>(key, payload)?.into_inner())
        }
        // The rest is validated too (a recording replays what the fleet saw), then dropped.
        other => cairn_proto::decode_any(other, payload)?,
    })
}

fn pose3(p: Option<&v1::Pose2D>) -> [f64; 3] {
    p.map_or([0.0; 3], |p| [p.x, p.y, p.yaw])
}

fn xy(p: Option<&v1::Point2D>) -> [f64; 2] {
    p.map_or([0.0; 2], |p| [p.x, p.y])
}

fn phase_name(s: v1::RobotState) -> &'static str {
    match s {
        v1::RobotState::Unspecified => "unknown",
        v1::RobotState::Idle => "idle",
        v1::RobotState::Exploring => "exploring",
        v1::RobotState::Waiting => "waiting",
        v1::RobotState::Stuck => "stuck",
        v1::RobotState::Done => "done",
        v1::RobotState::Fault => "fault",
    }
}

fn mode_name(m: v1::DecisionMode) -> &'static str {
    match m {
        v1::DecisionMode::Unspecified => "unknown",
        v1::DecisionMode::Coordinated => "coordinated",
        v1::DecisionMode::Nearest => "nearest",
        v1::DecisionMode::Utility => "utility",
        v1::DecisionMode::Fallback => "fallback",
    }
}

#[cfg(test)]
mod tests;
