//! [`Node`]: the agent process's driver between wire messages and the [`Agent`] state machine.
//!
//! Pure and synchronous like the logic it drives: validated messages in (from the transport),
//! messages to publish out, no zenoh, no clock. Time is the **sensor clock**: the stamps of the
//! robot's odometry, scans and pose estimates (UNIX time from a real driver, simulated time under
//! cairn-sim). The agent ticks every `1 / control_rate` seconds of that clock, so it runs at the
//! robot's pace whatever the wall clock does, and stops commanding when the sensors stop.

use cairn_core::fleet::RobotId;
use cairn_core::occupancy::{DigestEntry, TileKey};
use cairn_proto::v1;
use cairn_proto::{MessageKind, RejectReason};
use cairn_transport::{Counters, wire};

use crate::logic::follow::wrap_angle;
use crate::logic::{ActiveMode, Agent, LaserScan, Outputs, PeerDelta, Phase, Pose2};

/// A validated message for the agent.
#[derive(Debug)]
pub enum Input {
    /// The robot's odometry.
    Odometry(v1::Odometry),
    /// The robot's laser scan.
    Scan(v1::LaserScan),
    /// The robot's pose from its localisation system.
    Localization(v1::PoseEstimate),
    /// A tile of a peer's layer (published or pulled).
    Tile(v1::TileDelta),
    /// The coordinator's assignment.
    Assignment(v1::Assignment),
    /// A peer's self-chosen target.
    Intent(v1::Intent),
    /// A peer's pose.
    PeerPose(v1::PoseEstimate),
    /// A peer's digest of what it holds.
    Digest(v1::MapDigest),
}

/// A message to publish; the transport adds the header (with `stamp`) and picks the key.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// To the robot's driver.
    Cmd(v1::VelocityCommand),
    /// A tile of the own layer, to peers.
    Tile(v1::TileDelta),
    /// To the coordinator.
    Bid(v1::BidReport),
    /// To peers (no coordinator heard, or utility mode).
    Intent(v1::Intent),
    /// The agent's pose, to peers and viewers.
    Pose(v1::PoseEstimate),
    /// State and counters.
    Status(v1::RobotStatus),
    /// What this agent holds, to peers.
    Digest(v1::MapDigest),
    /// Ask `holder` for tiles this agent lacks.
    Pull {
        /// Whose queryable to ask.
        holder: u32,
        /// The request.
        request: v1::TileRequest,
    },
}

/// Settings of the driver (from the config file).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConfig {
    /// Agent ticks per second of sensor clock.
    pub control_rate: f64,
    /// Seconds between status messages.
    pub status_period: f64,
    /// `VelocityCommand.timeout`, seconds.
    pub cmd_timeout: f64,
    /// Seconds between digests.
    pub digest_period: f64,
}

/// Counters the node keeps beyond the agent's own.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeStats {
    /// Scans inserted.
    pub scans: u64,
    /// Own tiles published.
    pub tiles_sent: u64,
    /// Peer tiles merged (new or newer).
    pub tiles_merged: u64,
    /// Copies of own-layer tiles shared by an earlier start of this robot, merged back.
    pub tiles_recovered: u64,
}

/// The driver; see the module docs.
#[derive(Debug)]
pub struct Node {
    agent: Agent,
    cfg: NodeConfig,
    clock: Option<f64>,
    last_tick: Option<f64>,
    last_status: Option<f64>,
    last_digest: Option<f64>,
    last_cmd: Option<f64>,
    last_position: Option<[f64; 2]>,
    distance: f64,
    stats: NodeStats,
    counters: Counters,
    offset_warned: bool,
    /// Versions of the own layer's tiles as last published: the digest advertises these, not
    /// the map's newer unpublished versions, so peers do not pull what is about to be sent.
    published: std::collections::BTreeMap<TileKey, u64>,
}

impl Node {
    /// A driver for `agent`. Rejections are counted in `counters` (shared with the transport,
    /// which counts what fails validation), as `rejected.<reason>`.
    pub fn new(agent: Agent, cfg: NodeConfig, counters: Counters) -> Self {
        Self {
            agent,
            cfg,
            clock: None,
            last_tick: None,
            last_status: None,
            last_digest: None,
            last_cmd: None,
            last_position: None,
            distance: 0.0,
            stats: NodeStats::default(),
            counters,
            offset_warned: false,
            published: std::collections::BTreeMap::new(),
        }
    }

    /// The agent.
    pub fn agent(&self) -> &Agent {
        &self.agent
    }

    /// The robot.
    pub fn id(&self) -> RobotId {
        self.agent.id()
    }

    /// Counters.
    pub fn stats(&self) -> &NodeStats {
        &self.stats
    }

    /// The sensor clock: the latest sensor stamp seen.
    pub fn clock(&self) -> Option<f64> {
        self.clock
    }

    fn stamp(h: &Option<v1::Header>) -> f64 {
        h.as_ref().map_or(0.0, |h| h.stamp)
    }

    fn sensor_time(&mut self, stamp: f64) {
        if self.clock.is_none_or(|c| stamp > c) {
            self.clock = Some(stamp);
        }
    }

    fn reject(&mut self, kind: MessageKind, reason: RejectReason) {
        self.counters
            .incr(&format!("rejected.{}.{}", kind.name(), reason.as_str()));
        self.counters.incr(&format!("rejected.{}", reason.as_str()));
    }

    /// Feeds one validated input to the agent; a peer's digest may call for a pull.
    pub fn handle(&mut self, input: Input) -> Option<Output> {
        let me = self.agent.id().0;
        match input {
            Input::Odometry(o) => {
                let t = Self::stamp(&o.header);
                self.sensor_time(t);
                let p = o.pose.unwrap_or_default();
                self.agent
                    .on_odometry(t, Pose2::new(p.x, p.y, p.yaw), o.v, o.w);
            }
            Input::Localization(p) => {
                let t = Self::stamp(&p.header);
                self.sensor_time(t);
                let q = p.pose.unwrap_or_default();
                self.agent.on_pose(t, Pose2::new(q.x, q.y, q.yaw));
            }
            Input::Scan(s) => {
                let t = Self::stamp(&s.header);
                self.sensor_time(t);
                if s.sensor_offset
                    .as_ref()
                    .is_some_and(|o| o.x != 0.0 || o.y != 0.0 || o.yaw != 0.0)
                    && !self.offset_warned
                {
                    // The mapping assumes the sensor at the robot centre; an offset of a few
                    // centimetres blurs walls by that much. Said once, not silently.
                    self.offset_warned = true;
                    tracing::warn!(
                        "laser sensor_offset is not applied yet: scans are mapped from the robot centre"
                    );
                }
                let scan = LaserScan {
                    angle_min: s.angle_min,
                    angle_increment: s.angle_increment,
                    range_max: s.range_max,
                    ranges: s.ranges,
                };
                self.agent.on_scan(t, &scan);
                self.stats.scans += 1;
            }
            Input::Tile(t) => {
                // Own-layer tiles too: a relay of ours is ignored by the agent, a copy of what an
                // earlier start of this robot shared is merged back (a restart).
                match wire::tile_from_wire(&t, self.agent.config().resolution) {
                    Ok(d) => match self.agent.on_peer_delta(&d) {
                        PeerDelta::Merged => self.stats.tiles_merged += 1,
                        PeerDelta::Recovered { resend } => {
                            self.stats.tiles_recovered += 1;
                            if !resend {
                                // Taken as it is: peers hold this very version; advertise it.
                                self.published.insert(d.tile, d.version);
                            }
                        }
                        PeerDelta::Rejected => {
                            self.reject(MessageKind::TileDelta, RejectReason::OutOfRange)
                        }
                        PeerDelta::Stale | PeerDelta::Own => {}
                    },
                    Err(e) => self.reject(MessageKind::TileDelta, e.reason()),
                }
            }
            Input::Assignment(a) => {
                let a = wire::assignment_from_wire(&a);
                self.agent.on_assignment(&a);
            }
            Input::Intent(i) => {
                if i.robot != me {
                    self.agent.on_intent(&wire::intent_from_wire(&i));
                }
            }
            Input::PeerPose(p) => {
                if p.robot != me {
                    let t = Self::stamp(&p.header);
                    let q = p.pose.unwrap_or_default();
                    self.agent.on_peer_pose(t, RobotId(p.robot), [q.x, q.y]);
                }
            }
            Input::Digest(d) => return self.pull_for(&d),
        }
        None
    }

    /// What this agent should pull after seeing `digest`: the (layer, tile) entries the holder
    /// has at a newer version than we do, as one request to the holder (`None`: nothing).
    ///
    /// Own-layer entries count too: after a restart the holder has what an earlier start of
    /// this robot shared, at versions this process did not make (the occupancy map's rejoin
    /// rule, `OccupancyMap::wants_own`); they are pulled and merged back.
    pub fn pull_for(&self, digest: &v1::MapDigest) -> Option<Output> {
        let me = self.agent.id().0;
        if digest.holder == me {
            return None;
        }
        let entries: Vec<DigestEntry> = digest
            .tiles
            .iter()
            .map(|t| DigestEntry {
                robot: RobotId(t.layer),
                tile: TileKey {
                    x: t.tile_x,
                    y: t.tile_y,
                },
                version: t.version,
            })
            .collect();
        let missing = self.agent.map().occupancy().missing_from(&entries);
        if missing.is_empty() {
            return None;
        }
        let mut wanted: Vec<v1::TileVersion> = missing
            .iter()
            .map(|e| v1::TileVersion {
                layer: e.robot.0,
                tile_x: e.tile.x,
                tile_y: e.tile.y,
                version: e.version,
            })
            .collect();
        wanted.sort_by_key(|t| (t.layer, t.tile_x, t.tile_y));
        Some(Output::Pull {
            holder: digest.holder,
            request: v1::TileRequest {
                header: None,
                requester: me,
                wanted,
            },
        })
    }

    /// The tiles this agent can give for a peer's request (any layer it holds at the wanted
    /// version or newer).
    pub fn answer(&self, request: &v1::TileRequest) -> Vec<v1::TileDelta> {
        let occ = self.agent.map().occupancy();
        let res = self.agent.config().resolution;
        request
            .wanted
            .iter()
            .filter_map(|w| {
                let tile = TileKey {
                    x: w.tile_x,
                    y: w.tile_y,
                };
                occ.tile_delta(RobotId(w.layer), tile)
                    .filter(|d| d.version >= w.version)
            })
            .map(|d| wire::tile_to_wire(&d, v1::Header::default(), res))
            .collect()
    }

    /// Runs the agent if a control period of sensor clock has passed; returns what to publish
    /// and the stamp to put on it.
    pub fn maybe_tick(&mut self) -> Option<(f64, Vec<Output>)> {
        let now = self.clock?;
        let period = 1.0 / self.cfg.control_rate;
        // A small tolerance so 10 Hz ticks on 20 Hz sensor stamps do not slip a sample.
        if self.last_tick.is_some_and(|t| now - t < period * 0.999) {
            return None;
        }
        self.last_tick = Some(now);
        let out = self.agent.tick(now);
        Some((now, self.outputs(now, out)))
    }

    fn outputs(&mut self, now: f64, out: Outputs) -> Vec<Output> {
        let id = self.agent.id().0;
        let res = self.agent.config().resolution;
        let mut msgs = Vec::new();
        if out.status.phase != Phase::NoPose || self.last_cmd.is_some() {
            msgs.push(Output::Cmd(v1::VelocityCommand {
                header: None,
                robot: id,
                v: out.cmd.v,
                w: out.cmd.w,
                timeout: self.cfg.cmd_timeout,
            }));
            self.last_cmd = Some(now);
        }
        for d in &out.deltas {
            msgs.push(Output::Tile(wire::tile_to_wire(
                d,
                v1::Header::default(),
                res,
            )));
            self.published.insert(d.tile, d.version);
            self.stats.tiles_sent += 1;
        }
        let epoch = out.status.assignment.map_or(0, |(e, _)| e);
        if let Some(b) = &out.bid {
            msgs.push(Output::Bid(wire::bid_to_wire(
                b,
                v1::Header::default(),
                epoch,
                now,
            )));
        }
        if let Some(i) = &out.intent {
            msgs.push(Output::Intent(wire::intent_to_wire(
                i,
                v1::Header::default(),
                self.agent.config().intent_timeout,
            )));
        }
        let pose = self.agent.pose();
        if let Some(p) = pose {
            if let Some(q) = self.last_position {
                self.distance += (p.x - q[0]).hypot(p.y - q[1]);
            }
            self.last_position = Some([p.x, p.y]);
            msgs.push(Output::Pose(v1::PoseEstimate {
                header: None,
                robot: id,
                pose: Some(wire_pose(p)),
                // The agent's estimate is the localisation's, dead-reckoned between fixes; its
                // covariance is not tracked, so a conservative diagonal is announced.
                covariance: Some(v1::Covariance3 {
                    m: vec![0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
                }),
            }));
        }
        if self
            .last_status
            .is_none_or(|t| now - t >= self.cfg.status_period)
        {
            self.last_status = Some(now);
            msgs.push(Output::Status(self.status_message(&out, pose)));
        }
        if self
            .last_digest
            .is_none_or(|t| now - t >= self.cfg.digest_period)
        {
            self.last_digest = Some(now);
            msgs.push(Output::Digest(self.digest()));
        }
        msgs
    }

    /// The digest of every (layer, tile, version) held, sorted as the contract requires. The
    /// own layer appears at its published versions.
    pub fn digest(&self) -> v1::MapDigest {
        let me = self.agent.id();
        let mut tiles: Vec<v1::TileVersion> = self
            .agent
            .map()
            .occupancy()
            .digest()
            .into_iter()
            .filter_map(|mut e| {
                if e.robot == me {
                    e.version = *self.published.get(&e.tile)?;
                }
                Some(e)
            })
            .map(|e| v1::TileVersion {
                layer: e.robot.0,
                tile_x: e.tile.x,
                tile_y: e.tile.y,
                version: e.version,
            })
            .collect();
        tiles.sort_by_key(|t| (t.layer, t.tile_x, t.tile_y));
        v1::MapDigest {
            header: None,
            holder: self.agent.id().0,
            tiles,
        }
    }

    fn status_message(&self, out: &Outputs, pose: Option<Pose2>) -> v1::RobotStatus {
        let s = &out.status;
        let state = match s.phase {
            Phase::NoPose | Phase::Waiting => v1::RobotState::Waiting,
            Phase::Driving | Phase::Yielding => v1::RobotState::Exploring,
            Phase::Done => v1::RobotState::Done,
        };
        let mode = match s.active {
            ActiveMode::Coordinated => v1::DecisionMode::Coordinated,
            ActiveMode::Fallback => v1::DecisionMode::Fallback,
            ActiveMode::Nearest => v1::DecisionMode::Nearest,
            ActiveMode::Utility => v1::DecisionMode::Utility,
        };
        // Every rejection of this process: the transport's (failed validation), the node's
        // (foreign grids, out-of-range cells), and the logic's (non-finite inputs).
        let mut rejected = cairn_proto::RejectCounter::new();
        for reason in RejectReason::ALL {
            rejected.add(
                reason,
                self.counters.get(&format!("rejected.{}", reason.as_str())),
            );
        }
        rejected.add(RejectReason::NonFinite, s.rejected_inputs);
        let target = s.goal.map(|g| v1::TargetRef {
            target_id: 0,
            viewpoint: Some(v1::Point2D { x: g[0], y: g[1] }),
            epoch: s.assignment.map_or(0, |a| a.0),
            round: s.assignment.map_or(0, |a| a.1),
        });
        v1::RobotStatus {
            header: None,
            robot: self.agent.id().0,
            state: state as i32,
            mode: mode as i32,
            pose: pose.map(wire_pose),
            target,
            scans_inserted: self.stats.scans,
            tiles_sent: self.stats.tiles_sent,
            tiles_merged: self.stats.tiles_merged,
            distance: self.distance,
            rejected: rejected.to_wire(),
        }
    }
}

fn wire_pose(p: Pose2) -> v1::Pose2D {
    // The contract wants yaw in [-pi, pi].
    v1::Pose2D {
        x: p.x,
        y: p.y,
        yaw: wrap_angle(p.yaw),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::AgentConfig;
    use cairn_core::occupancy::{TILE_CELLS, TileDelta};
    use cairn_proto::v1::SenderKind;
    use std::collections::BTreeSet;

    fn node(id: u32) -> (Node, Counters) {
        let counters = Counters::default();
        let agent = Agent::new(RobotId(id), AgentConfig::default()).unwrap();
        let cfg = NodeConfig {
            control_rate: 10.0,
            status_period: 1.0,
            cmd_timeout: 0.5,
            digest_period: 2.0,
        };
        (Node::new(agent, cfg, counters.clone()), counters)
    }

    fn header(t: f64) -> Option<v1::Header> {
        Some(v1::Header::new(SenderKind::Simulator, 0, 1, t))
    }

    fn feed(n: &mut Node, t: f64) -> Option<(f64, Vec<Output>)> {
        feed_at(n, t, [1.0, 1.0, 0.0], 3.0)
    }

    /// One localisation fix at `pose` and one scan with every range `range`, then a tick.
    fn feed_at(n: &mut Node, t: f64, pose: [f64; 3], range: f32) -> Option<(f64, Vec<Output>)> {
        let id = n.id().0;
        let pose = Some(v1::Pose2D {
            x: pose[0],
            y: pose[1],
            yaw: pose[2],
        });
        n.handle(Input::Localization(v1::PoseEstimate {
            header: header(t),
            robot: id,
            pose,
            covariance: None,
        }));
        n.handle(Input::Scan(v1::LaserScan {
            header: header(t),
            robot: id,
            angle_min: -1.5,
            angle_increment: 0.01,
            range_min: 0.0,
            range_max: 8.0,
            ranges: vec![range; 300],
            sensor_offset: None,
        }));
        n.maybe_tick()
    }

    #[test]
    fn ticks_follow_the_sensor_clock() {
        let (mut n, _) = node(0);
        let mut ticks = Vec::new();
        for k in 0..40 {
            // 20 Hz sensor stamps: the agent ticks at 10 Hz of that clock.
            if let Some((t, out)) = feed(&mut n, k as f64 * 0.05) {
                assert!(out.iter().any(|o| matches!(o, Output::Cmd(_))));
                ticks.push(t);
            }
        }
        assert_eq!(ticks.len(), 20, "{ticks:?}");
        let (_, first) = feed(&mut node(0).0, 0.0).unwrap();
        assert!(first.iter().any(|o| matches!(o, Output::Status(_))));
        assert!(first.iter().any(|o| matches!(o, Output::Digest(_))));
    }

    #[test]
    fn peer_tiles_merge_and_are_offered_and_pulled() {
        let (mut a, counters) = node(0);
        let (mut b, _) = node(1);
        // b maps something and publishes its tiles.
        let mut tiles = Vec::new();
        for k in 0..12 {
            if let Some((_, out)) = feed(&mut b, k as f64 * 0.1) {
                tiles.extend(out.into_iter().filter_map(|o| match o {
                    Output::Tile(t) => Some(t),
                    _ => None,
                }));
            }
        }
        assert!(!tiles.is_empty());
        // a missed them: b's digest makes a ask for exactly what b published.
        let digest = b.digest();
        assert!(!digest.tiles.is_empty());
        let Some(Output::Pull { holder, request }) = a.handle(Input::Digest(digest.clone())) else {
            panic!("no pull for a digest with unseen tiles");
        };
        assert_eq!(holder, 1);
        let replies = b.answer(&request);
        assert_eq!(replies.len(), request.wanted.len());
        // A tile the holder lacks does not shift the others' version checks.
        let mut with_gap = request.clone();
        with_gap.wanted.insert(
            0,
            v1::TileVersion {
                layer: 1,
                tile_x: 999,
                tile_y: 999,
                version: u64::MAX,
            },
        );
        assert_eq!(b.answer(&with_gap).len(), request.wanted.len());
        for t in replies {
            a.handle(Input::Tile(t));
        }
        assert!(a.stats().tiles_merged > 0);
        assert!(
            a.handle(Input::Digest(digest)).is_none(),
            "nothing left to pull"
        );
        // A tile of a different grid is refused and counted.
        let foreign = wire::tile_to_wire(
            &TileDelta {
                robot: RobotId(2),
                tile: TileKey { x: 0, y: 0 },
                version: 1,
                cells: vec![0; TILE_CELLS].into_boxed_slice(),
            },
            v1::Header::default(),
            0.1,
        );
        a.handle(Input::Tile(foreign));
        assert_eq!(counters.get("rejected.inconsistent"), 1);
    }

    fn tiles_of(out: Option<(f64, Vec<Output>)>) -> Vec<v1::TileDelta> {
        out.map(|(_, o)| o)
            .unwrap_or_default()
            .into_iter()
            .filter_map(|o| match o {
                Output::Tile(t) => Some(t),
                _ => None,
            })
            .collect()
    }

    /// Every tile of `robot`'s layer that `n` holds, with its version and cells.
    fn layer(n: &Node, robot: u32) -> Vec<TileDelta> {
        let occ = n.agent().map().occupancy();
        occ.digest()
            .into_iter()
            .filter(|e| e.robot.0 == robot)
            .filter_map(|e| occ.tile_delta(e.robot, e.tile))
            .collect()
    }

    /// The cells only (versions differ between a restarted process and one that never died).
    fn cells(layer: &[TileDelta]) -> Vec<(TileKey, Box<[i16]>)> {
        layer.iter().map(|d| (d.tile, d.cells.clone())).collect()
    }

    /// The scans of the robot's first life, then of its second one, both starting at `t0`.
    const FIRST_LIFE: [([f64; 3], f32); 3] = [
        ([1.0, 1.0, 0.0], 3.0),
        ([1.0, 1.0, 0.0], 3.0),
        ([1.5, 1.2, 0.3], 2.5),
    ];
    const SECOND_LIFE: [([f64; 3], f32); 3] = [
        ([2.0, 1.0, 0.5], 2.0),
        ([2.0, 1.0, 0.5], 2.0),
        ([2.5, 1.5, 1.2], 4.0),
    ];

    #[test]
    fn a_restarted_agent_recovers_its_layer_from_a_peer_and_its_new_tiles_are_accepted() {
        let (mut a, _) = node(0);
        let (mut b, _) = node(1);
        // The reference: the same robot, never restarted, making the same observations.
        let (mut never_died, _) = node(0);
        let mut t = 0.0;
        // First life: a shares its layer with b.
        for (pose, range) in FIRST_LIFE {
            for tile in tiles_of(feed_at(&mut a, t, pose, range)) {
                b.handle(Input::Tile(tile));
            }
            feed_at(&mut never_died, t, pose, range);
            t += 1.0;
        }
        let before_death = layer(&a, 0);
        assert!(!before_death.is_empty());
        assert_eq!(layer(&b, 0), before_death, "b holds a's layer");

        // a dies; a new process with the same id starts with an empty layer and maps on, before
        // it has heard any peer. Its small versions are stale to b where b holds the earlier
        // tiles, so b keeps them.
        let (mut a, _) = node(0);
        let mut early = Vec::new();
        let (pose, range) = SECOND_LIFE[0];
        early.extend(tiles_of(feed_at(&mut a, t, pose, range)));
        feed_at(&mut never_died, t, pose, range);
        t += 1.0;
        assert!(!early.is_empty());
        let overlapping: Vec<TileKey> = early
            .iter()
            .map(|d| TileKey {
                x: d.tile_x,
                y: d.tile_y,
            })
            .filter(|k| before_death.iter().any(|d| d.tile == *k))
            .collect();
        assert!(
            !overlapping.is_empty(),
            "the second life sees the first's tiles"
        );
        for tile in early {
            b.handle(Input::Tile(tile));
        }
        for d in &before_death {
            if overlapping.contains(&d.tile) {
                let held = b.agent().map().occupancy().tile_delta(RobotId(0), d.tile);
                assert_eq!(held.as_ref(), Some(d), "b kept the earlier copy");
            }
        }

        // b's digest lists a's earlier tiles at versions a did not make: a pulls them...
        let Some(Output::Pull { holder, request }) = a.handle(Input::Digest(b.digest())) else {
            panic!("the restarted agent does not pull its earlier layer");
        };
        assert_eq!(holder, 1);
        assert!(request.wanted.iter().all(|w| w.layer == 0));
        let wanted: BTreeSet<TileKey> = request
            .wanted
            .iter()
            .map(|w| TileKey {
                x: w.tile_x,
                y: w.tile_y,
            })
            .collect();
        let earlier: BTreeSet<TileKey> = before_death.iter().map(|d| d.tile).collect();
        assert_eq!(
            wanted, earlier,
            "every tile of the first life, nothing else"
        );
        // ... and merges them, keeping what it observed since.
        for tile in b.answer(&request) {
            a.handle(Input::Tile(tile));
        }
        assert_eq!(a.stats().tiles_recovered, earlier.len() as u64);
        assert!(
            a.handle(Input::Digest(b.digest())).is_none(),
            "nothing left to pull"
        );
        // Nothing lost, nothing counted twice: exactly the layer of a robot that never died.
        assert_eq!(cells(&layer(&a, 0)), cells(&layer(&never_died, 0)));
        // Duplicates of the copies change nothing.
        for tile in b.answer(&request) {
            a.handle(Input::Tile(tile));
        }
        assert_eq!(a.stats().tiles_recovered, earlier.len() as u64);

        // a maps on and publishes: b accepts its tiles (above every version b has seen).
        let max_before = before_death.iter().map(|d| d.version).max().unwrap();
        let mut sent = 0;
        for (pose, range) in SECOND_LIFE[1..].iter().copied().chain([SECOND_LIFE[2]; 4]) {
            for tile in tiles_of(feed_at(&mut a, t, pose, range)) {
                sent += 1;
                let key = TileKey {
                    x: tile.tile_x,
                    y: tile.tile_y,
                };
                if earlier.contains(&key) {
                    assert!(tile.version > max_before, "{key:?} at {}", tile.version);
                }
                b.handle(Input::Tile(tile));
            }
            feed_at(&mut never_died, t, pose, range);
            t += 1.0;
        }
        assert!(sent > 0);
        let now = layer(&a, 0);
        assert_eq!(
            layer(&b, 0),
            now,
            "b holds a's whole layer, versions and cells"
        );
        assert_eq!(cells(&now), cells(&layer(&never_died, 0)));
        assert_eq!(
            b.agent().map().export_all(),
            a.agent().map().export_all(),
            "b's map equals a's"
        );
        // a's digest advertises what b holds: neither pulls from the other.
        let digest = a.digest();
        assert_eq!(
            digest.tiles.len(),
            now.len(),
            "every own tile is advertised"
        );
        assert!(b.handle(Input::Digest(digest)).is_none());
        assert!(a.handle(Input::Digest(b.digest())).is_none());
    }

    #[test]
    fn a_restarted_agent_that_saw_nothing_yet_adopts_its_earlier_tiles_as_they_are() {
        let (mut a, _) = node(0);
        let (mut b, _) = node(1);
        for k in 0..5 {
            for tile in tiles_of(feed(&mut a, k as f64 * 0.1)) {
                b.handle(Input::Tile(tile));
            }
        }
        // What b holds of a's layer (a's newest versions may not all have been sent).
        let earlier = layer(&b, 0);
        assert!(!earlier.is_empty());
        let (mut a, _) = node(0);
        let Some(Output::Pull { request, .. }) = a.handle(Input::Digest(b.digest())) else {
            panic!("no pull");
        };
        for tile in b.answer(&request) {
            a.handle(Input::Tile(tile));
        }
        // Same tiles, same versions: nothing to send, and the digest says so.
        assert!(layer(&a, 0) == earlier, "a holds exactly b's copy");
        assert_eq!(a.digest().tiles, b.digest().tiles);
        let own_tiles = |d: &v1::MapDigest| d.tiles.iter().filter(|t| t.layer == 0).count();
        assert_eq!(own_tiles(&a.digest()), earlier.len());
        // A relay of the own layer back to its owner is ignored.
        for tile in b.answer(&request) {
            a.handle(Input::Tile(tile));
        }
        assert_eq!(a.stats().tiles_recovered, earlier.len() as u64);
    }
}
