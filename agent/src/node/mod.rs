//! [`Node`]: the agent process's driver between wire messages and the [`Agent`] state machine.
//!
//! Pure and synchronous like the logic it drives: validated messages in (from the transport),
//! messages to publish out, no zenoh, no clock. Time is the **sensor clock**: the stamps of the
//! robot's odometry, scans and pose estimates (UNIX time from a real driver, simulated time under
//! cairn-sim). The agent ticks every `1 / control_rate` seconds of that clock, so it runs at the
//! robot's pace whatever the wall clock does, and stops commanding when the sensors stop. The
//! clock moves only by bounded steps unless a jump is confirmed ([`clock`]), so one forged stamp
//! cannot stop the ticks.

use cairn_core::fleet::RobotId;
use cairn_core::occupancy::{DigestEntry, TileKey};
use cairn_proto::v1;
use cairn_proto::{MessageKind, RejectReason};
use cairn_transport::{Counters, wire};

use crate::logic::{ActiveMode, Agent, LaserScan, Outputs, PeerDelta, Phase, Pose2};

pub mod clock;
pub use clock::{Observed, SensorClock};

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

/// How many times faster digests go out for a while after a peer is heard again after a
/// silence: each digest is a chance for peers to pull what they miss, and on a lossy link the
/// exchange after a heal would otherwise wait on digests of which many are lost.
pub const FAST_DIGESTS: f64 = 4.0;

/// A silence of this many digest periods from a peer, ended, speeds the digests up for as many
/// periods again.
pub const SILENCE_PERIODS: f64 = 3.0;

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
    /// Largest step of the sensor clock a single stamp may make, seconds ([`clock`]).
    pub max_clock_jump: f64,
}

impl Default for NodeConfig {
    /// 10 Hz control, status every second, commands valid for half a second, a digest every
    /// 2 s, sensor stamps at most 1 s from the clock unless confirmed (`deploy/agent.toml`
    /// documents each).
    fn default() -> Self {
        Self {
            control_rate: 10.0,
            status_period: 1.0,
            cmd_timeout: 0.5,
            digest_period: 2.0,
            max_clock_jump: 1.0,
        }
    }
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
    clock: SensorClock,
    last_tick: Option<f64>,
    last_status: Option<f64>,
    last_digest: Option<f64>,
    /// When each peer's digest was last heard (sensor clock).
    peer_digests: std::collections::BTreeMap<u32, f64>,
    /// Until when digests go out at [`FAST_DIGESTS`] times the rate: a peer was heard again
    /// after a silence (a healed partition, a robot back in range).
    fast_until: Option<f64>,
    last_cmd: Option<f64>,
    last_position: Option<[f64; 2]>,
    distance: f64,
    stats: NodeStats,
    counters: Counters,
    offset_warned: bool,
    /// Versions of the own layer's tiles as last published: the digest advertises these, not
    /// the map's newer unpublished versions, so peers do not pull what is about to be sent.
    published: std::collections::BTreeMap<TileKey, u64>,
    /// The fingerprint of the agent's objective, carried by every bid.
    objective: u64,
}

impl Node {
    /// A driver for `agent`. Rejections are counted in `counters` (shared with the transport,
    /// which counts what fails validation), as `rejected.<reason>`.
    pub fn new(agent: Agent, cfg: NodeConfig, counters: Counters) -> Self {
        let objective = agent.config().objective.fingerprint();
        Self {
            objective,
            agent,
            clock: SensorClock::new(cfg.max_clock_jump),
            cfg,
            last_tick: None,
            last_status: None,
            last_digest: None,
            peer_digests: std::collections::BTreeMap::new(),
            fast_until: None,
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
        self.clock.now()
    }

    fn stamp(h: &Option<v1::Header>) -> f64 {
        h.as_ref().map_or(0.0, |h| h.stamp)
    }

    /// Whether a sensor message stamped `stamp` is taken; a refused one is counted as
    /// `rejected.<kind>.future`.
    fn sensor_time(&mut self, kind: MessageKind, stamp: f64) -> bool {
        match self.clock.observe(stamp) {
            Observed::Taken => true,
            Observed::Jumped { from } => {
                tracing::warn!(
                    from,
                    to = stamp,
                    "the sensor clock jumped (confirmed by {} stamps)",
                    clock::CONFIRM
                );
                // The periods start again from the new time, whichever way it moved.
                self.last_tick = None;
                self.last_status = None;
                self.last_digest = None;
                true
            }
            Observed::Refused => {
                self.reject(kind, RejectReason::Future);
                false
            }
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
                if !self.sensor_time(MessageKind::Odometry, t) {
                    return None;
                }
                let pose = wire::pose_from_wire(o.pose.as_ref());
                self.agent.on_odometry(t, pose, o.v, o.w);
            }
            Input::Localization(p) => {
                let t = Self::stamp(&p.header);
                if !self.sensor_time(MessageKind::PoseEstimate, t) {
                    return None;
                }
                self.agent.on_pose(t, wire::pose_from_wire(p.pose.as_ref()));
            }
            Input::Scan(s) => {
                let t = Self::stamp(&s.header);
                if !self.sensor_time(MessageKind::LaserScan, t) {
                    return None;
                }
                let mount = wire::pose_from_wire(s.sensor_offset.as_ref());
                if self.agent.mount_ignored(mount) && !self.offset_warned {
                    // The own SLAM took another mounting (or none) with its first scans; an
                    // offset of a few centimetres blurs walls by that much. Said once.
                    self.offset_warned = true;
                    tracing::warn!(
                        "laser sensor_offset changed after the SLAM started: scans are mapped with the first one"
                    );
                }
                let scan = LaserScan {
                    angle_min: s.angle_min,
                    angle_increment: s.angle_increment,
                    range_max: s.range_max,
                    ranges: s.ranges,
                };
                self.agent.on_scan_mounted(t, &scan, mount);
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
            Input::Digest(d) => {
                if let Some(now) = self.clock.now()
                    && d.holder != me
                {
                    let silence = SILENCE_PERIODS * self.cfg.digest_period;
                    if self
                        .peer_digests
                        .insert(d.holder, now)
                        .is_some_and(|t| now - t > silence)
                    {
                        // Heard again after a silence: trade digests at once and faster.
                        self.fast_until = Some(now + silence);
                        self.last_digest = None;
                    }
                }
                return self.pull_for(&d);
            }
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
        let now = self.clock.now()?;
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
            let mut bid = wire::bid_to_wire(b, v1::Header::default(), epoch, now);
            bid.objective = self.objective;
            msgs.push(Output::Bid(bid));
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
                pose: Some(wire::pose_to_wire(p)),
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
        let period = if self.fast_until.is_some_and(|t| now < t) {
            self.cfg.digest_period / FAST_DIGESTS
        } else {
            self.cfg.digest_period
        };
        if self.last_digest.is_none_or(|t| now - t >= period) {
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
            pose: pose.map(wire::pose_to_wire),
            target,
            scans_inserted: self.stats.scans,
            tiles_sent: self.stats.tiles_sent,
            tiles_merged: self.stats.tiles_merged,
            distance: self.distance,
            rejected: rejected.to_wire(),
            localization_lost: s.localization_lost,
            map_rebuilds: s.map_rebuilds,
        }
    }
}

#[cfg(test)]
mod tests;
