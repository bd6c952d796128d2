//! The SLAM state machine: odometry and scans in, the robot's pose in its map frame out.
//!
//! Each scan is matched against the older of the two active submaps (branch and bound in a
//! window the odometry's uncertainty sets, then Gauss-Newton), inserted into both, and becomes a
//! node of the pose graph tied to them and, by its odometry, to the node before. A submap is
//! finished after `scans_per_submap` scans; nodes are matched against finished submaps nearby
//! to close loops, and the graph is optimised at most every `optimise_every` nodes, when a
//! closure came in since the last time.

use cairn_core::{LaserScan, Pose2, wrap_angle};
use nalgebra::Matrix3;

use crate::config::{ConfigError, SlamConfig};
use crate::graph::{self, Edge, Solve};
use crate::grid::{ProbabilityGrid, Update};
use crate::matcher::{self, Blur, Field, MaxStack, Window};
use crate::se2::{between, compose, transform};

/// Turns a scan into robot-frame points (the laser's mounting applied).
pub fn points(cfg: &SlamConfig, scan: &LaserScan) -> Points {
    let [ox, oy, oyaw] = cfg.sensor.sensor_offset;
    let mount = Pose2::new(ox, oy, oyaw);
    let max = cfg.sensor.max_range.min(scan.range_max);
    let mut out = Points::default();
    let mut seen = std::collections::HashSet::new();
    for (i, &r) in scan.ranges.iter().enumerate() {
        let r = r as f64;
        let a = scan.angle(i);
        if r.is_nan() || r < cfg.min_range {
            continue;
        }
        let hit = r < scan.range_max && r <= cfg.sensor.max_range;
        // A return beyond the range used clears up to it; no return at all says less.
        let along = match (hit, r < scan.range_max) {
            (true, _) => r,
            (false, true) => max,
            (false, false) => max.min(cfg.no_return_range),
        };
        let p = transform(mount, [along * a.cos(), along * a.sin()]);
        if hit {
            out.hits.push(p);
            let key = (
                (p[0] / cfg.voxel).floor() as i64,
                (p[1] / cfg.voxel).floor() as i64,
            );
            if r <= cfg.match_range && seen.insert(key) {
                out.sparse.push(p);
            }
        } else if cfg.sensor.clear_on_dropout {
            out.rays.push(p);
        }
    }
    out
}

/// A scan turned into points of the robot frame.
#[derive(Debug, Clone, Default)]
pub struct Points {
    /// End points of beams that hit something within range.
    pub hits: Vec<[f64; 2]>,
    /// Where beams without a return within range stop clearing.
    pub rays: Vec<[f64; 2]>,
    /// The hits within the match range thinned to one per voxel, for matching.
    pub sparse: Vec<[f64; 2]>,
}

/// How the scan's pose was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The first scan, or one before the submap had anything to match against.
    First,
    /// Too little motion since the last node: the pose is the odometry's; no node was made.
    Odometry,
    /// Matched against the map.
    Matched,
    /// Too little of the scan fell on mapped cells to match: the pose is the odometry's and the
    /// scan was inserted there.
    Unmatched,
    /// The match failed: the pose is the odometry's prediction, the scan was not inserted.
    MatchFailed,
    /// Lost (several failed matches in a row), then found again by a search over headings and
    /// a wide window in the submaps near the dead-reckoned pose: the pose jumped there.
    Relocalised,
}

/// What one scan did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The robot's pose in the map frame after the scan.
    pub pose: Pose2,
    /// How it was found.
    pub source: Source,
    /// The match's score, if one was made.
    pub score: Option<f32>,
    /// Whether a loop closure was added.
    pub closed_loop: bool,
}

#[derive(Debug, Clone)]
struct Submap {
    vertex: usize,
    grid: ProbabilityGrid,
    scans: usize,
    finished: bool,
    /// The last node a loop closure tied to this submap.
    last_closure: Option<usize>,
}

#[derive(Debug, Clone)]
struct Node {
    vertex: usize,
    t: f64,
    /// Submaps this node's scan went into.
    submaps: Vec<usize>,
    /// The scan as it came (its points are made again when needed: 4 bytes a beam).
    scan: LaserScan,
}

/// Counters of what the mapper did, for status and benchmarks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Scans given.
    pub scans: u64,
    /// Scans rejected (non-finite odometry, no usable beams).
    pub rejected: u64,
    /// Nodes made.
    pub nodes: u64,
    /// Matches that fell below the minimum score.
    pub match_failures: u64,
    /// Loop closures tried and accepted.
    pub loops_tried: u64,
    /// Loop closures accepted.
    pub loops_accepted: u64,
    /// Graph optimisations run.
    pub optimisations: u64,
    /// Times the mapper found itself again after being lost.
    pub relocalisations: u64,
}

/// Why a scan was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// The odometry pose or the time is not finite.
    NonFinite,
    /// Time went backwards.
    Backwards,
}

/// The mapper.
#[derive(Debug, Clone)]
pub struct Slam {
    cfg: SlamConfig,
    update: Update,
    /// The matching field's Gaussians: the search's (`field_sigma`) and the refinement's
    /// (`refine_sigma`), made once.
    blur: Blur,
    fine_blur: Blur,
    poses: Vec<Pose2>,
    edges: Vec<Edge>,
    submaps: Vec<Submap>,
    /// Indices of the active submaps, oldest first (one or two).
    active: Vec<usize>,
    nodes: Vec<Node>,
    /// The robot's pose in the map frame.
    pose: Pose2,
    /// The odometry at the last scan, and at the last node.
    last_odom: Option<Pose2>,
    node_odom: Pose2,
    /// Times of the last scan and of the last node.
    last_t: f64,
    node_t: f64,
    since_optimise: usize,
    /// A loop closure was added since the last optimisation.
    pending_closure: bool,
    /// Metres driven (between nodes) since the last loop closure.
    since_closure: f64,
    consecutive_failures: usize,
    /// While lost: the last relocalisation candidate, the odometry at it, and how many searches
    /// in a row agreed on it.
    pending: Option<(Pose2, Pose2, usize)>,
    counters: Counters,
}

impl Slam {
    /// A mapper whose map frame has the robot at `start`; the settings are checked first.
    pub fn new(cfg: SlamConfig, start: Pose2) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let update = Update::from(&cfg.sensor);
        Ok(Slam {
            blur: Blur::new(cfg.field_sigma, cfg.resolution),
            fine_blur: Blur::new(cfg.refine_sigma, cfg.resolution),
            cfg,
            update,
            poses: Vec::new(),
            edges: Vec::new(),
            submaps: Vec::new(),
            active: Vec::new(),
            nodes: Vec::new(),
            pose: start,
            last_odom: None,
            node_odom: Pose2::default(),
            last_t: f64::NEG_INFINITY,
            node_t: f64::NEG_INFINITY,
            since_optimise: 0,
            pending_closure: false,
            since_closure: f64::INFINITY,
            consecutive_failures: 0,
            pending: None,
            counters: Counters::default(),
        })
    }

    /// The robot's current pose in the map frame.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// What it did so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Whether the mapper is lost: `relocalise.after` matches in a row failed. Scans are then
    /// not inserted (the map is not torn) until a relocalisation finds the robot again; a
    /// caller publishing the map should hold its tiles meanwhile.
    pub fn lost(&self) -> bool {
        self.cfg.relocalise.after > 0 && self.consecutive_failures >= self.cfg.relocalise.after
    }

    /// The nodes' times and poses in the map frame, oldest first.
    pub fn trajectory(&self) -> Vec<(f64, Pose2)> {
        self.nodes
            .iter()
            .map(|n| (n.t, self.poses[n.vertex]))
            .collect()
    }

    /// The pose of node `i`.
    pub fn node_pose(&self, i: usize) -> Option<Pose2> {
        self.nodes.get(i).map(|n| self.poses[n.vertex])
    }

    /// Nodes made.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The scans of all nodes at their current poses.
    pub fn node_scans(&self) -> impl Iterator<Item = (Pose2, &LaserScan)> {
        self.nodes.iter().map(|n| (self.poses[n.vertex], &n.scan))
    }

    /// Bytes held by submaps, nodes and edges.
    pub fn memory(&self) -> usize {
        let maps: usize = self.submaps.iter().map(|s| s.grid.memory()).sum();
        let points: usize = self
            .nodes
            .iter()
            .map(|n| size_of::<Node>() + n.scan.ranges.len() * 4 + n.submaps.len() * 8)
            .sum();
        maps + points + self.edges.len() * size_of::<Edge>()
    }

    /// One scan with the odometry pose at its time `t` (seconds).
    pub fn add_scan(&mut self, t: f64, odom: Pose2, scan: &LaserScan) -> Result<Outcome, Refused> {
        self.counters.scans += 1;
        if !odom.is_finite() || !t.is_finite() {
            self.counters.rejected += 1;
            return Err(Refused::NonFinite);
        }
        if t < self.last_t {
            self.counters.rejected += 1;
            return Err(Refused::Backwards);
        }
        self.last_t = t;
        let points = points(&self.cfg, scan);
        let delta = self
            .last_odom
            .map_or(Pose2::default(), |o| between(o, odom));
        let predicted = compose(self.pose, delta);
        self.last_odom = Some(odom);
        let since_node = between(self.node_odom, odom);
        let first = self.nodes.is_empty();
        let moved = since_node.x.hypot(since_node.y) >= self.cfg.node_min_distance
            || since_node.yaw.abs() >= self.cfg.node_min_angle
            || t - self.node_t >= self.cfg.node_max_interval;
        if (!first && !moved) || points.sparse.is_empty() {
            // Too little motion for a node, or nothing to match: dead reckoning.
            self.pose = predicted;
            return Ok(Outcome {
                pose: predicted,
                source: Source::Odometry,
                score: None,
                closed_loop: false,
            });
        }
        let lost = self.lost();
        let (pose, source, score) = if first {
            (predicted, Source::First, None)
        } else if lost {
            self.relocalise(predicted, odom, &points)
        } else {
            self.localise(predicted, since_node, &points)
        };
        self.pose = pose;
        if source == Source::MatchFailed {
            self.consecutive_failures += 1;
            self.counters.match_failures += 1;
            // Keep the odometry chain: the next match starts from the prediction.
            return Ok(Outcome {
                pose,
                source,
                score,
                closed_loop: false,
            });
        }
        self.consecutive_failures = 0;
        self.node_odom = odom;
        self.node_t = t;
        if source == Source::Relocalised {
            self.counters.relocalisations += 1;
        }
        // Across a relocalisation the odometry says nothing about where the robot went.
        let motion = (source != Source::Relocalised).then_some(since_node);
        let closed_loop = self.add_node(t, pose, motion, points, scan);
        Ok(Outcome {
            pose: self.pose,
            source,
            score,
            closed_loop,
        })
    }

    /// Matches against the oldest active submap around the prediction.
    fn localise(
        &mut self,
        predicted: Pose2,
        motion: Pose2,
        points: &Points,
    ) -> (Pose2, Source, Option<f32>) {
        let Some(&target) = self.active.first() else {
            return (predicted, Source::First, None);
        };
        let cov = self.cfg.motion.covariance(motion);
        let sigma_lin = cov[(0, 0)].max(cov[(1, 1)]).max(0.0).sqrt();
        let sigma_ang = cov[(2, 2)].max(0.0).sqrt();
        let s = &self.cfg.search;
        let linear = (s.linear_floor + s.sigmas * sigma_lin).min(s.linear_max);
        let angular = (s.angular_floor + s.sigmas * sigma_ang).min(s.angular_max);
        let submap_pose = self.poses[self.submaps[target].vertex];
        let local = between(submap_pose, predicted);
        let res = self.cfg.resolution;
        let step = matcher::angular_step(res, self.cfg.match_range);
        let grid = &self.submaps[target].grid;
        let window = Window {
            center: local,
            linear,
            angular,
        };
        let sigma = self.cfg.field_sigma;
        let margin = (3.0 * sigma / res).ceil() as i64 + 2;
        let region = matcher::region(&points.sparse, &window, res, margin);
        let field = Field::new(grid, region, &self.blur);
        let start = if linear > res || angular > step {
            let stack = MaxStack::new(&field, MaxStack::depth_for(&window, res));
            match matcher::search(&stack, &points.sparse, window, step, s.prune_score) {
                Some(m) => m.pose,
                None => local,
            }
        } else {
            local
        };
        // From the search's best and from the prediction: the search ranks whole cells and
        // whole heading steps, and among near-ties the prediction's basin is the likelier.
        let starts: &[Pose2] = if start == local {
            &[local]
        } else {
            &[start, local]
        };
        // Gauss-Newton runs on a field blurred less than the search's: the search needs the wide
        // basin, the refinement starts within a cell of the answer, and a wide blur biases it
        // (occupied cells near corners and furniture pull points along a wall).
        let fine = Field::new(grid, region, &self.fine_blur);
        let refined = starts
            .iter()
            .map(|&from| matcher::refine(&fine, &points.sparse, from, local, &self.cfg.refine))
            .min_by(|a, b| a.cost.total_cmp(&b.cost))
            .expect("at least one start");
        let fit = matcher::fit(grid, &field, &points.sparse, refined.matched.pose);
        if fit.overlap < self.cfg.accept.min_overlap {
            // Too little map under the scan to judge: the robot looks into new space.
            return (predicted, Source::Unmatched, Some(fit.score));
        }
        let jump = refined.matched.pose.distance(&local);
        if fit.score < self.cfg.accept.min_score || jump > linear + 2.0 * res {
            return (predicted, Source::MatchFailed, Some(fit.score));
        }
        (
            compose(submap_pose, refined.matched.pose),
            Source::Matched,
            Some(fit.score),
        )
    }

    /// Up to `count` submaps that `keep` lets through whose origin is within `distance` of
    /// `pose`, nearest first.
    fn nearest_submaps(
        &self,
        pose: Pose2,
        distance: f64,
        count: usize,
        keep: impl Fn(usize) -> bool,
    ) -> Vec<usize> {
        let mut near: Vec<(f64, usize)> = (0..self.submaps.len())
            .filter(|&j| keep(j))
            .map(|j| (self.poses[self.submaps[j].vertex].distance(&pose), j))
            .filter(|(d, _)| *d <= distance)
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        near.into_iter().take(count).map(|(_, j)| j).collect()
    }

    /// While lost: every `relocalise.every`-th scan is searched for over all headings in a
    /// `relocalise.linear_window` window of the submaps whose origin is within
    /// `relocalise.search_distance` of the dead-reckoned pose, nearest first; the first match
    /// that passes the loop-closure test is taken.
    fn relocalise(
        &mut self,
        predicted: Pose2,
        odom: Pose2,
        points: &Points,
    ) -> (Pose2, Source, Option<f32>) {
        let rc = self.cfg.relocalise;
        if rc.every == 0 || !self.consecutive_failures.is_multiple_of(rc.every) {
            return (predicted, Source::MatchFailed, None);
        }
        let candidates = self.nearest_submaps(predicted, rc.search_distance, rc.submaps, |_| true);
        let res = self.cfg.resolution;
        let step = matcher::angular_step(res, self.cfg.match_range);
        let sigma = self.cfg.field_sigma;
        let margin = (3.0 * sigma / res).ceil() as i64 + 2;
        for j in candidates {
            let sp = self.poses[self.submaps[j].vertex];
            let grid = &self.submaps[j].grid;
            let window = Window {
                center: between(sp, predicted),
                linear: rc.linear_window,
                angular: std::f64::consts::PI,
            };
            let field = Field::new(
                grid,
                matcher::region(&points.sparse, &window, res, margin),
                &self.blur,
            );
            let stack = MaxStack::new(&field, MaxStack::depth_for(&window, res));
            let lc = self.cfg.loops;
            let Some(found) = matcher::search(&stack, &points.sparse, window, step, lc.min_score)
            else {
                continue;
            };
            let refined = matcher::refine(
                &field,
                &points.sparse,
                found.pose,
                found.pose,
                &self.cfg.refine,
            );
            let fit = matcher::fit(grid, &field, &points.sparse, refined.matched.pose);
            if fit.overlap >= lc.min_overlap && fit.score >= self.cfg.accept.min_score {
                let found = compose(sp, refined.matched.pose);
                // A candidate is taken only once `confirm` searches in a row agree on it as the
                // odometry carries it along: a place that merely looks alike from one spot
                // does not stay alike as the robot moves.
                let agrees = self.pending.is_some_and(|(p, at, _)| {
                    let expected = p.compose(at.between(odom));
                    expected.distance(&found) <= rc.agree_distance
                        && wrap_angle(expected.yaw - found.yaw).abs() <= rc.agree_angle
                });
                let count = if agrees {
                    self.pending.map_or(1, |p| p.2 + 1)
                } else {
                    1
                };
                if count >= rc.confirm {
                    self.pending = None;
                    return (found, Source::Relocalised, Some(fit.score));
                }
                self.pending = Some((found, odom, count));
                return (predicted, Source::MatchFailed, Some(fit.score));
            }
        }
        self.pending = None;
        (predicted, Source::MatchFailed, None)
    }

    /// Inserts the scan, makes the node and its edges, rolls the submaps, closes loops.
    fn add_node(
        &mut self,
        t: f64,
        pose: Pose2,
        motion: Option<Pose2>,
        points: Points,
        scan: &LaserScan,
    ) -> bool {
        if self.active.is_empty() {
            self.start_submap(pose);
        }
        let vertex = self.poses.len();
        self.poses.push(pose);
        let node = self.nodes.len();
        let mut inserted = Vec::new();
        for &j in &self.active {
            let sp = self.poses[self.submaps[j].vertex];
            let local = between(sp, pose);
            let map = &mut self.submaps[j];
            if insert_points(&mut map.grid, local, &points, &self.cfg, &self.update) {
                map.scans += 1;
                inserted.push(j);
                self.edges.push(Edge {
                    from: map.vertex,
                    to: vertex,
                    z: local,
                    information: self.cfg.constraints.local(),
                    huber: None,
                });
            }
        }
        if let Some(m) = motion {
            self.since_closure += m.x.hypot(m.y);
        }
        if let (Some(prev), Some(motion)) = (self.nodes.last(), motion) {
            let cov = self.cfg.motion.covariance(motion) + self.cfg.constraints.odometry_floor();
            let information = cov.try_inverse().unwrap_or_else(Matrix3::zeros);
            self.edges.push(Edge {
                from: prev.vertex,
                to: vertex,
                z: motion,
                information,
                huber: None,
            });
        }
        self.nodes.push(Node {
            vertex,
            t,
            submaps: inserted,
            scan: scan.clone(),
        });
        self.counters.nodes += 1;
        self.roll_submaps(pose);
        let closed = self.close_loops(node);
        self.since_optimise += 1;
        self.pending_closure |= closed;
        // The graph is optimised once `optimise_every` nodes have passed since the last time,
        // and only if a loop closure came in since: without one the front end's poses already
        // satisfy the new edges, and on a long run each optimisation costs more.
        let due = self.pending_closure && self.since_optimise >= self.cfg.optimise_every;
        if due {
            self.optimise();
        }
        closed
    }

    fn start_submap(&mut self, pose: Pose2) {
        let vertex = self.poses.len();
        self.poses.push(pose);
        self.submaps.push(Submap {
            vertex,
            grid: ProbabilityGrid::new(self.cfg.resolution),
            scans: 0,
            finished: false,
            last_closure: None,
        });
        self.active.push(self.submaps.len() - 1);
    }

    fn roll_submaps(&mut self, pose: Pose2) {
        let n = self.cfg.scans_per_submap;
        if let Some(&newest) = self.active.last()
            && self.active.len() < 2
            && self.submaps[newest].scans >= n / 2
        {
            self.start_submap(pose);
        }
        if let Some(&oldest) = self.active.first()
            && self.submaps[oldest].scans >= n
        {
            self.submaps[oldest].finished = true;
            self.submaps[oldest].grid.freeze();
            self.active.remove(0);
        }
    }

    /// Matches node `node` against finished submaps near it that it is not part of; adds an
    /// edge for each match that passes. Returns whether any did.
    fn close_loops(&mut self, node: usize) -> bool {
        let lc = self.cfg.loops;
        if lc.every == 0 || !node.is_multiple_of(lc.every) || self.since_closure < lc.travel {
            return false;
        }
        let pose = self.poses[self.nodes[node].vertex];
        let own = self.nodes[node].submaps.clone();
        let candidates = self.nearest_submaps(pose, lc.search_distance, lc.per_node, |j| {
            let s = &self.submaps[j];
            // A submap just tied to a node near this one needs no second tie yet.
            let recent = s.last_closure.is_some_and(|n| node < n + lc.spacing);
            s.finished && !own.contains(&j) && !recent
        });
        let res = self.cfg.resolution;
        let step = matcher::angular_step(res, self.cfg.match_range);
        let mut closed = false;
        let sparse = points(&self.cfg, &self.nodes[node].scan).sparse;
        for j in candidates {
            self.counters.loops_tried += 1;
            let sp = self.poses[self.submaps[j].vertex];
            let local = between(sp, pose);
            let map = &self.submaps[j];
            let window = Window {
                center: local,
                linear: lc.linear_window,
                angular: lc.angular_window,
            };
            let points = &sparse;
            let sigma = self.cfg.field_sigma;
            let margin = (3.0 * sigma / res).ceil() as i64 + 2;
            let field = Field::new(
                &map.grid,
                matcher::region(points, &window, res, margin),
                &self.blur,
            );
            let stack = MaxStack::new(&field, MaxStack::depth_for(&window, res));
            let Some(found) = matcher::search(&stack, points, window, step, lc.min_score) else {
                continue;
            };
            let refined = matcher::refine(&field, points, found.pose, found.pose, &self.cfg.refine);
            let fit = matcher::fit(&map.grid, &field, points, refined.matched.pose);
            if fit.overlap < lc.min_overlap
                || fit.score < self.cfg.accept.min_score
                || refined.matched.pose.distance(&found.pose) > 2.0 * res
            {
                continue;
            }
            self.edges.push(Edge {
                from: map.vertex,
                to: self.nodes[node].vertex,
                z: refined.matched.pose,
                information: self.cfg.constraints.closure(),
                huber: Some(self.cfg.constraints.huber),
            });
            self.counters.loops_accepted += 1;
            self.submaps[j].last_closure = Some(node);
            self.since_closure = 0.0;
            closed = true;
        }
        closed
    }

    /// Optimises the graph; the robot's pose moves with its last node.
    pub fn optimise(&mut self) {
        self.since_optimise = 0;
        self.pending_closure = false;
        let Some(last) = self.nodes.last() else {
            return;
        };
        let before = self.poses[last.vertex];
        let fixed = self.submaps.first().map_or(0, |s| s.vertex);
        if graph::optimise(&mut self.poses, &self.edges, fixed, &Solve::default()).is_some() {
            self.counters.optimisations += 1;
            let after = self.poses[last.vertex];
            let offset = between(before, self.pose);
            self.pose = compose(after, offset);
        }
    }
}

/// Inserts a scan's points into `grid`, the robot at `robot` in the grid's frame (the laser's
/// mounting applied to the beams' origin); false if the grid refused it.
fn insert_points(
    grid: &mut ProbabilityGrid,
    robot: Pose2,
    points: &Points,
    cfg: &SlamConfig,
    update: &Update,
) -> bool {
    let [ox, oy, oyaw] = cfg.sensor.sensor_offset;
    let sensor = compose(robot, Pose2::new(ox, oy, oyaw));
    let place =
        |v: &[[f64; 2]]| -> Vec<[f64; 2]> { v.iter().map(|q| transform(robot, *q)).collect() };
    grid.insert(
        [sensor.x, sensor.y],
        &place(&points.hits),
        &place(&points.rays),
        update,
    )
}

/// The map the nodes' scans make at their current poses, in the map frame.
pub fn render(slam: &Slam) -> ProbabilityGrid {
    let cfg = &slam.cfg;
    let mut grid = ProbabilityGrid::new(cfg.resolution);
    for (pose, scan) in slam.node_scans() {
        insert_points(&mut grid, pose, &points(cfg, scan), cfg, &slam.update);
    }
    grid
}

#[cfg(test)]
mod tests;
