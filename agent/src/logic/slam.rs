//! The agent's own SLAM (`localization = slam`): [`cairn_slam::Slam`] on odometry and laser,
//! and the bookkeeping that keeps the own map layer equal to the SLAM's scans at their
//! optimised poses.
//!
//! - **Start.** The first pose estimate the agent receives is the robot's start in the fleet
//!   frame (a known start: an operator's initial pose, a placement jig); the SLAM's map frame is
//!   the fleet frame from then on. Later estimates are ignored.
//! - **Scans.** Every scan goes to the SLAM; the pose it returns replaces the agent's estimate
//!   (dead-reckoned with odometry until the next scan). A scan that became a SLAM node is
//!   inserted into the own layer at the node's pose, so the layer is built from exactly the
//!   node scans. Beams ending on a peer are masked before the SLAM sees them (they are moving
//!   obstacles, not the map).
//! - **Corrections.** An optimisation (after a loop closure) moves nodes. Once some node moved
//!   more than `rebuild_shift` from where its scan went into the layer, the layer is rebuilt
//!   from all node scans at their current poses ([`cairn_core::occupancy::OccupancyMap::rebuild_layer`]),
//!   at most every `rebuild_period`; the changed tiles go to the peers at a new version.
//! - **Lost.** While the SLAM is lost (failed matches in a row: a wheel slip, a robot carried
//!   elsewhere) it makes no nodes, so nothing reaches the layer or the fleet until it has found
//!   itself again.

use cairn_slam::{Slam, SlamConfig};

use super::mapping::MapState;
use super::{LaserScan, Pose2};

/// What one scan did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScanStep {
    /// Before the start pose is known: nothing.
    NotStarted,
    /// The scan was refused (a non-finite stamp or odometry, time going backwards).
    Refused,
    /// The SLAM's pose after the scan; `node` when the scan became a node (insert it at that
    /// pose), `rebuild` when the layer should be rebuilt now.
    Pose {
        /// The SLAM's current pose.
        pose: Pose2,
        /// The pose of the node this scan became, if it did.
        node: Option<Pose2>,
        /// Whether the layer is due for a rebuild.
        rebuild: bool,
    },
}

/// The SLAM and what went into the layer; see the [module docs](self).
#[derive(Debug, Clone)]
pub struct SlamState {
    cfg: SlamConfig,
    slam: Option<Slam>,
    /// Per node: the pose its scan went into the own layer at.
    inserted: Vec<Pose2>,
    optimisations: u64,
    /// An optimisation since the last check found nothing to rebuild yet (checked again).
    moved: bool,
    last_rebuild: f64,
    shift: f64,
    period: f64,
    /// The laser's mounting on the body, when off the origin: the SLAM then tracks the laser
    /// (its poses, nodes and map are the laser's), and the body's pose is the laser's with the
    /// mounting undone. Taken from the first scan, before any node.
    mount: Option<Pose2>,
    /// Layer rebuilds so far.
    pub rebuilds: u64,
}

impl SlamState {
    /// A SLAM that starts at the first pose given; `shift` and `period` as
    /// `AgentConfig::rebuild_shift` and `rebuild_period`.
    pub fn new(cfg: SlamConfig, shift: f64, period: f64) -> Self {
        Self {
            cfg,
            slam: None,
            inserted: Vec::new(),
            optimisations: 0,
            moved: false,
            last_rebuild: f64::NEG_INFINITY,
            shift,
            period,
            mount: None,
            rebuilds: 0,
        }
    }

    /// Sets the start (the first call only); false if the settings were refused.
    pub fn start(&mut self, pose: Pose2) -> Result<(), cairn_slam::config::ConfigError> {
        if self.slam.is_none() {
            self.slam = Some(Slam::new(self.cfg.clone(), pose)?);
        }
        Ok(())
    }

    /// Whether a laser at `mount` is mapped from the body origin instead: a mounting that
    /// first showed up after the SLAM had nodes, or differs from the one it took.
    pub fn mount_ignored(&self, mount: Pose2) -> bool {
        !mount.is_identity()
            && match self.mount {
                Some(taken) => taken != mount,
                // Not taken yet: it will be with the next scan unless a node came first.
                None => self.slam.as_ref().is_some_and(|s| s.node_count() > 0),
            }
    }

    /// Whether the start is known.
    pub fn started(&self) -> bool {
        self.slam.is_some()
    }

    /// The mapper, once started.
    pub fn slam(&self) -> Option<&Slam> {
        self.slam.as_ref()
    }

    /// Whether the SLAM is lost (see the module docs).
    pub fn lost(&self) -> bool {
        self.slam.as_ref().is_some_and(Slam::lost)
    }

    /// One scan at `now` with the odometry pose at its time, from a laser at `mount` on the
    /// body (the origin for most simulated robots).
    pub fn on_scan(&mut self, now: f64, odom: Pose2, scan: &LaserScan, mount: Pose2) -> ScanStep {
        let Some(slam) = self.slam.as_mut() else {
            return ScanStep::NotStarted;
        };
        if !mount.is_identity() && self.mount.is_none() && slam.node_count() == 0 {
            // The first scan of a laser off the body origin: track the laser from where the
            // body is (the start, until a node moves it).
            match Slam::new(self.cfg.clone(), slam.pose().compose(mount)) {
                Ok(s) => *slam = s,
                Err(_) => return ScanStep::Refused,
            }
            self.mount = Some(mount);
        }
        let odom = self.mount.map_or(odom, |m| odom.compose(m));
        let nodes = slam.node_count();
        if slam.add_scan(now, odom, scan).is_err() {
            return ScanStep::Refused;
        }
        let node = (slam.node_count() > nodes)
            .then(|| slam.node_pose(nodes))
            .flatten();
        if let Some(p) = node {
            self.inserted.push(p);
        }
        let optimisations = slam.counters().optimisations;
        if optimisations != self.optimisations {
            self.optimisations = optimisations;
            self.moved = true;
        }
        let pose = self
            .mount
            .map_or(slam.pose(), |m| slam.pose().compose(m.inverse()));
        let rebuild = self.moved && now - self.last_rebuild >= self.period && {
            self.moved = false;
            self.max_shift() > self.shift
        };
        ScanStep::Pose {
            pose,
            node,
            rebuild,
        }
    }

    /// How far the node that moved most is from where its scan went into the layer, metres.
    /// The laser's reach turns a heading change into a displacement of the far cells, so a
    /// turn counts as the arc it moves a point `max_range` away.
    fn max_shift(&self) -> f64 {
        let Some(slam) = self.slam.as_ref() else {
            return 0.0;
        };
        let reach = self.cfg.sensor.max_range.min(self.cfg.match_range);
        self.inserted
            .iter()
            .enumerate()
            .filter_map(|(i, p)| {
                let q = slam.node_pose(i)?;
                let d = p.between(q);
                Some(d.x.hypot(d.y) + d.yaw.abs() * reach)
            })
            .fold(0.0, f64::max)
    }

    /// Rebuilds `map`'s own layer from the node scans at their current poses.
    pub fn rebuild(&mut self, now: f64, map: &mut MapState) {
        let Some(slam) = self.slam.as_ref() else {
            return;
        };
        map.rebuild(slam.node_scans());
        self.inserted = slam.trajectory().into_iter().map(|(_, p)| p).collect();
        self.last_rebuild = now;
        self.rebuilds += 1;
    }
}

#[cfg(test)]
mod tests;
