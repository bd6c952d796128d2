//! The simulated world: a ground-truth grid map, differential-drive robots with disc footprints,
//! wheel odometry that drifts, a localisation output, lasers, and the bookkeeping the benchmark
//! metrics need.
//!
//! Everything is pure and deterministic: time advances only through [`World::step`], and all
//! randomness comes from seeded streams (see [`crate::rng`]) — the world owns each robot's
//! odometry stream; laser and pose-estimate noise use a generator the caller passes in.
//!
//! Map semantics: free cells are passable and transparent; occupied and unknown cells, and
//! everything outside the grid, stop both bodies and beams.
//!
//! Motion: each step holds one velocity (the command after speed and acceleration limits) for
//! the whole `dt`, so a robot drives one exact arc. The arc is walked in sub-steps no longer than
//! a quarter of a cell and half a footprint radius (so no disc can jump over a one-cell wall or
//! another robot); a sub-step that would overlap a blocking cell or another robot's disc is
//! bisected to the contact point, the robot stops there with zero velocity, and the robot's
//! collision counter goes up by one. Robots move in index order within each sub-step.

mod bound;
mod file;
mod laser;
mod observe;
mod odometry;
mod passage;
mod start;
mod vehicle;

use cairn_core::{Cell, Footprint, Grid, GridGeometry};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::Deserialize;

pub use bound::CoverageBound;
pub use cairn_core::geom::{LaserScan, Pose2, VelocityCommand, wrap_angle};
pub use file::WorldFile;
pub use laser::LaserConfig;
pub use observe::{Coverage, Observations};
pub use odometry::{OdometryConfig, OdometryReading};
pub use passage::{Passability, passability};
pub use start::StartConfig;
pub use vehicle::VehicleConfig;

use laser::{Disc, Hit};
use odometry::Odometer;
use vehicle::Blocked;

/// Why the world refused a request.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// A configuration value is out of range; the message names the key.
    #[error("invalid world configuration: {0}")]
    InvalidConfig(String),
    /// The map has no cells.
    #[error("the world map is empty")]
    EmptyMap,
    /// A robot index beyond the fleet.
    #[error("robot {robot} does not exist (the world has {count} robots)")]
    NoSuchRobot {
        /// The index asked for.
        robot: usize,
        /// Robots in the world.
        count: usize,
    },
    /// `step` needs exactly one command per robot.
    #[error("expected {expected} velocity commands, got {got}")]
    CommandCount {
        /// Robots in the world.
        expected: usize,
        /// Commands given.
        got: usize,
    },
    /// `step` needs a finite, positive time step.
    #[error("time step must be finite and > 0 s (got {0})")]
    BadTimeStep(f64),
    /// A configured start pose is not finite, overlaps a blocking cell or another robot.
    #[error("start pose of robot {robot} is not free (blocked, non-finite or overlapping)")]
    StartBlocked {
        /// The robot.
        robot: usize,
    },
    /// Automatic placement failed.
    #[error("cannot place {robots} robots: {reason}")]
    Placement {
        /// Robots to place.
        robots: usize,
        /// What went wrong.
        reason: String,
    },
    /// A point is not a legal footprint position.
    #[error("({x}, {y}) is not a free footprint position")]
    PointBlocked {
        /// World x, metres.
        x: f64,
        /// World y, metres.
        y: f64,
    },
    /// A grid passed in does not have the world's geometry.
    #[error("the grid's geometry does not match the world map")]
    GeometryMismatch,
}

/// Noise of the localisation output ([`World::pose_estimate`]): truth plus zero-mean Gaussian
/// noise, independent per axis.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseNoiseConfig {
    /// Standard deviation of x and of y, metres. Default 0.02.
    pub sigma_xy: f64,
    /// Standard deviation of yaw, radians. Default 0.01.
    pub sigma_yaw: f64,
}

impl Default for PoseNoiseConfig {
    fn default() -> Self {
        Self {
            sigma_xy: 0.02,
            sigma_yaw: 0.01,
        }
    }
}

/// Everything about a world except its map.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Number of robots. Default 1.
    pub robots: usize,
    /// Root seed; each robot's odometry stream and the start placement derive from it.
    pub seed: u64,
    /// Footprint and limits (all robots alike).
    pub vehicle: VehicleConfig,
    /// The least gap the robots keep between their body and obstacle surfaces, metres: their
    /// agents' safety margin (`avoid.safety_margin`, the [`cairn_core::Footprint`]'s
    /// clearance). It decides where a robot can go, as for the agents' planner: start
    /// placement, the reachable cells (the coverage denominator) and the coverage bound treat a
    /// robot as a disc of `vehicle.radius + clearance`. Collisions use the body alone.
    /// Default: the agents' default, 0.035.
    pub clearance: f64,
    /// Laser scanner (all robots alike).
    pub laser: LaserConfig,
    /// Wheel odometry error constants.
    pub odometry: OdometryConfig,
    /// Localisation output noise.
    pub pose_noise: PoseNoiseConfig,
    /// Start placement.
    pub start: StartConfig,
    /// Interval between recorded true poses, seconds (0 records none after the start). Default 0.5.
    pub trajectory_interval: f64,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            robots: 1,
            seed: 0,
            vehicle: VehicleConfig::default(),
            clearance: cairn_agent::logic::AvoidConfig::default().safety_margin,
            laser: LaserConfig::default(),
            odometry: OdometryConfig::default(),
            pose_noise: PoseNoiseConfig::default(),
            start: StartConfig::default(),
            trajectory_interval: 0.5,
        }
    }
}

impl WorldConfig {
    /// The robots' footprint: the vehicle's radius and the clearance.
    pub fn footprint(&self) -> Footprint {
        Footprint {
            radius: self.vehicle.radius,
            clearance: self.clearance,
        }
    }

    /// Checks every value; the error names the offending key.
    pub fn validate(&self) -> Result<(), WorldError> {
        let fail = WorldError::InvalidConfig;
        if self.robots == 0 {
            return Err(fail("robots must be >= 1".into()));
        }
        if self.robots > usize::from(u16::MAX) {
            return Err(fail(format!(
                "robots must be <= {} (got {})",
                u16::MAX,
                self.robots
            )));
        }
        self.vehicle.validate().map_err(fail)?;
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return Err(fail(format!(
                "clearance must be finite and >= 0 (got {})",
                self.clearance
            )));
        }
        self.laser.validate().map_err(fail)?;
        self.odometry.validate().map_err(fail)?;
        let p = self.pose_noise;
        if !(p.sigma_xy.is_finite()
            && p.sigma_xy >= 0.0
            && p.sigma_yaw.is_finite()
            && p.sigma_yaw >= 0.0)
        {
            return Err(fail("pose_noise sigmas must be finite and >= 0".into()));
        }
        if !(self.trajectory_interval.is_finite() && self.trajectory_interval >= 0.0) {
            return Err(fail("trajectory_interval must be finite and >= 0".into()));
        }
        Ok(())
    }
}

/// A robot's state as the simulator knows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// Ground truth, for evaluation only.
    pub true_pose: Pose2,
    /// What the wheel odometry believes.
    pub odom_pose: Pose2,
    /// Velocity driven during the last step (after limits and collisions).
    pub velocity: VelocityCommand,
}

/// One recorded true pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectorySample {
    /// Simulated time, seconds.
    pub time: f64,
    /// True pose at that time.
    pub pose: Pose2,
}

#[derive(Debug, Clone)]
struct Robot {
    pose: Pose2,
    velocity: VelocityCommand,
    odometer: Odometer,
    odom_rng: ChaCha8Rng,
    collisions: u64,
    distance: f64,
    trajectory: Vec<TrajectorySample>,
}

/// The simulated world. See the module docs for the rules it follows.
#[derive(Debug, Clone)]
pub struct World {
    config: WorldConfig,
    blocked: Blocked,
    robots: Vec<Robot>,
    observations: Observations,
    time: f64,
    steps: u64,
    next_sample: f64,
    /// Per robot, the cells its last scan saw (buffers reused scan after scan: a 10 m scan
    /// passes tens of thousands of cells).
    seen: Vec<Vec<u32>>,
}

impl World {
    /// Builds a world on `map` and places the robots (see [`StartConfig`]).
    pub fn new(map: Grid<Cell>, config: WorldConfig) -> Result<Self, WorldError> {
        config.validate()?;
        let g = *map.geometry();
        if g.is_empty() {
            return Err(WorldError::EmptyMap);
        }
        if !(g.resolution.is_finite()
            && g.resolution > 0.0
            && g.origin.iter().all(|o| o.is_finite()))
        {
            return Err(WorldError::InvalidConfig(
                "map resolution and origin must be finite, resolution > 0".into(),
            ));
        }
        if g.len() > u32::MAX as usize {
            // Scans pass the cells they saw as `u32` indices.
            return Err(WorldError::InvalidConfig(format!(
                "a world has at most {} cells ({}×{} given)",
                u32::MAX,
                g.width,
                g.height
            )));
        }
        let blocked = Blocked::new(&map);
        let mut start_rng = crate::rng::stream(config.seed, crate::rng::PURPOSE_START, 0);
        let poses = start::place(
            &blocked,
            config.footprint().keep_out(),
            config.robots,
            &config.start,
            &mut start_rng,
        )?;
        let robots = poses
            .iter()
            .enumerate()
            .map(|(i, p)| Robot {
                pose: *p,
                velocity: VelocityCommand::STOP,
                odometer: Odometer::new(*p),
                odom_rng: crate::rng::stream(config.seed, crate::rng::PURPOSE_ODOMETRY, i as u64),
                collisions: 0,
                distance: 0.0,
                trajectory: vec![TrajectorySample {
                    time: 0.0,
                    pose: *p,
                }],
            })
            .collect();
        Ok(Self {
            observations: Observations::new(config.robots, g.len()),
            next_sample: config.trajectory_interval,
            config,
            blocked,
            robots,
            time: 0.0,
            steps: 0,
            seen: Vec::new(),
        })
    }

    /// The configuration the world was built with.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// Where the map lies.
    pub fn geometry(&self) -> &GridGeometry {
        self.blocked.geometry()
    }

    /// Number of robots.
    pub fn robot_count(&self) -> usize {
        self.robots.len()
    }

    /// Simulated time, seconds (the sum of the `dt`s stepped so far).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    fn robot(&self, robot: usize) -> Result<&Robot, WorldError> {
        self.robots.get(robot).ok_or(WorldError::NoSuchRobot {
            robot,
            count: self.robots.len(),
        })
    }

    /// True pose, odometry pose and velocity of `robot`.
    pub fn state(&self, robot: usize) -> Result<RobotState, WorldError> {
        let r = self.robot(robot)?;
        Ok(RobotState {
            true_pose: r.pose,
            odom_pose: r.odometer.reading().pose,
            velocity: r.velocity,
        })
    }

    /// The true pose of `robot` (for evaluation; agents must not see it).
    pub fn true_pose(&self, robot: usize) -> Result<Pose2, WorldError> {
        Ok(self.robot(robot)?.pose)
    }

    /// The wheel odometry of `robot`: drifting pose, its covariance and the wheel travels.
    pub fn odometry(&self, robot: usize) -> Result<OdometryReading, WorldError> {
        Ok(*self.robot(robot)?.odometer.reading())
    }

    /// A localisation-system output: the true pose plus Gaussian noise
    /// ([`WorldConfig::pose_noise`]). Draws three normal samples from `rng`.
    pub fn pose_estimate<R: Rng + ?Sized>(
        &self,
        robot: usize,
        rng: &mut R,
    ) -> Result<Pose2, WorldError> {
        let p = self.robot(robot)?.pose;
        let n = self.config.pose_noise;
        let nx: f64 = StandardNormal.sample(rng);
        let ny: f64 = StandardNormal.sample(rng);
        let nt: f64 = StandardNormal.sample(rng);
        Ok(Pose2::wrapped(
            p.x + n.sigma_xy * nx,
            p.y + n.sigma_xy * ny,
            p.yaw + n.sigma_yaw * nt,
        ))
    }

    /// Collisions (blocked steps) of `robot` so far.
    pub fn collisions(&self, robot: usize) -> Result<u64, WorldError> {
        Ok(self.robot(robot)?.collisions)
    }

    /// Path length `robot` has actually driven, metres.
    pub fn distance_driven(&self, robot: usize) -> Result<f64, WorldError> {
        Ok(self.robot(robot)?.distance)
    }

    /// True poses of `robot` sampled every [`WorldConfig::trajectory_interval`] seconds (the
    /// first at time 0; a sample is taken at the first step ending at or after each multiple).
    pub fn trajectory(&self, robot: usize) -> Result<&[TrajectorySample], WorldError> {
        Ok(&self.robot(robot)?.trajectory)
    }

    /// What the lasers have seen so far.
    pub fn observations(&self) -> &Observations {
        &self.observations
    }

    /// Advances time by `dt` seconds with one command per robot (index order). See the module
    /// docs for the motion and collision rules.
    pub fn step(&mut self, dt: f64, commands: &[VelocityCommand]) -> Result<(), WorldError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(WorldError::BadTimeStep(dt));
        }
        if commands.len() != self.robots.len() {
            return Err(WorldError::CommandCount {
                expected: self.robots.len(),
                got: commands.len(),
            });
        }
        let vehicle = self.config.vehicle;
        let r = vehicle.radius;
        let res = self.blocked.geometry().resolution;
        let max_sub = (0.25 * res).min(0.5 * r);

        let n = self.robots.len();
        let mut starts = Vec::with_capacity(n);
        let mut arcs = Vec::with_capacity(n);
        let mut substeps = 1usize;
        for (robot, cmd) in self.robots.iter_mut().zip(commands) {
            robot.velocity = vehicle.limit(robot.velocity, *cmd, dt);
            let ds = robot.velocity.v * dt;
            let dth = robot.velocity.w * dt;
            starts.push(robot.pose);
            arcs.push((ds, dth));
            substeps = substeps.max((ds.abs() / max_sub).ceil() as usize);
        }
        let mut done = vec![0.0f64; n];
        let mut stopped = vec![false; n];
        for k in 1..=substeps {
            let f = k as f64 / substeps as f64;
            for i in 0..n {
                if stopped[i] {
                    continue;
                }
                let (ds, dth) = arcs[i];
                if ds == 0.0 {
                    // A disc turning on the spot sweeps no new area.
                    self.robots[i].pose = starts[i].advance(0.0, dth * f);
                    done[i] = f;
                    continue;
                }
                let candidate = starts[i].advance(ds * f, dth * f);
                if self.pose_is_free(i, &candidate) {
                    self.robots[i].pose = candidate;
                    done[i] = f;
                    continue;
                }
                // Bisect between the last free fraction and the blocked one.
                let (mut lo, mut hi) = (done[i], f);
                for _ in 0..24 {
                    let mid = 0.5 * (lo + hi);
                    if self.pose_is_free(i, &starts[i].advance(ds * mid, dth * mid)) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                self.robots[i].pose = starts[i].advance(ds * lo, dth * lo);
                done[i] = lo;
                stopped[i] = true;
            }
        }
        let wheel_base = vehicle.wheel_base;
        let odometry = self.config.odometry;
        for (i, robot) in self.robots.iter_mut().enumerate() {
            let (ds, dth) = arcs[i];
            let (ds, dth) = (ds * done[i], dth * done[i]);
            if stopped[i] {
                robot.collisions += 1;
                robot.velocity = VelocityCommand::STOP;
            }
            robot.distance += ds.abs();
            robot
                .odometer
                .integrate(&odometry, wheel_base, ds, dth, &mut robot.odom_rng);
        }
        self.steps += 1;
        self.time += dt;
        let interval = self.config.trajectory_interval;
        if interval > 0.0 && self.time >= self.next_sample - 1e-9 {
            for robot in &mut self.robots {
                robot.trajectory.push(TrajectorySample {
                    time: self.time,
                    pose: robot.pose,
                });
            }
            while self.next_sample <= self.time + 1e-9 {
                self.next_sample += interval;
            }
        }
        Ok(())
    }

    /// Whether robot `i` at `pose` overlaps neither a blocking cell nor another robot.
    fn pose_is_free(&self, i: usize, pose: &Pose2) -> bool {
        let r = self.config.vehicle.radius;
        if self.blocked.disc_hits(pose.x, pose.y, r) {
            return false;
        }
        let min2 = 4.0 * r * r;
        self.robots.iter().enumerate().all(|(j, other)| {
            j == i || {
                let dx = other.pose.x - pose.x;
                let dy = other.pose.y - pose.y;
                dx * dx + dy * dy >= min2
            }
        })
    }

    /// Takes a laser scan from `robot` at the current time and records the cells it saw.
    ///
    /// Draws, per beam in order, one uniform (dropout) and one normal (range noise) sample from
    /// `rng`, whatever the outcome, so a stream's use does not depend on the geometry. Dropped
    /// beams record no cells; other beams record every cell they pass through up to and
    /// including the one that stopped them (up to `range_max` without a hit).
    pub fn scan<R: Rng + ?Sized>(
        &mut self,
        robot: usize,
        rng: &mut R,
    ) -> Result<LaserScan, WorldError> {
        let mut seen = std::mem::take(&mut self.seen);
        seen.resize_with(seen.len().max(robot + 1), Vec::new);
        let scan = self.cast_scan(robot, rng, &mut seen[robot]);
        if scan.is_ok() {
            self.record(robot, &seen[robot]);
        }
        self.seen = seen;
        scan
    }

    /// [`World::scan`] for robots `0..rngs.len()`, robot `i` drawing from `rngs[i]`: the beams
    /// are cast side by side (on the current rayon pool), the cells recorded afterwards in
    /// robot order. The same scans and records as calling [`World::scan`] for each robot in
    /// turn.
    pub fn scan_all<R: Rng + Send>(
        &mut self,
        rngs: &mut [R],
    ) -> Result<Vec<LaserScan>, WorldError> {
        let mut seen = std::mem::take(&mut self.seen);
        seen.resize_with(seen.len().max(rngs.len()), Vec::new);
        let this = &*self;
        let cast: Vec<Result<LaserScan, WorldError>> = rngs
            .par_iter_mut()
            .zip(&mut seen[..])
            .enumerate()
            .map(|(i, (rng, cells))| this.cast_scan(i, rng, cells))
            .collect();
        let mut scans = Vec::with_capacity(cast.len());
        let mut result = Ok(());
        for (i, scan) in cast.into_iter().enumerate() {
            match scan {
                Ok(scan) => {
                    self.record(i, &seen[i]);
                    scans.push(scan);
                }
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        self.seen = seen;
        result.map(|()| scans)
    }

    /// Records that `robot` saw the cells `seen` (row-major indices) now.
    fn record(&mut self, robot: usize, seen: &[u32]) {
        let time = self.time;
        for &cell in seen {
            self.observations.mark(robot, cell as usize, time);
        }
    }

    /// The scan of [`World::scan`]; the cells the beams saw that `robot` had not seen before
    /// replace the contents of `seen` instead of being recorded.
    fn cast_scan<R: Rng + ?Sized>(
        &self,
        robot: usize,
        rng: &mut R,
        seen: &mut Vec<u32>,
    ) -> Result<LaserScan, WorldError> {
        seen.clear();
        let pose = self.robot(robot)?.pose;
        let laser = self.config.laser;
        let r = self.config.vehicle.radius;
        let discs: Vec<Disc> = self
            .robots
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != robot)
            .map(|(_, o)| Disc {
                x: o.pose.x,
                y: o.pose.y,
                r,
            })
            .collect();
        let (s, c) = pose.yaw.sin_cos();
        let sx = pose.x + c * laser.offset[0] - s * laser.offset[1];
        let sy = pose.y + s * laser.offset[0] + c * laser.offset[1];
        let base = pose.yaw + laser.offset[2];
        let angle_min = laser.angle_min();
        let inc = laser.angle_increment();
        let mut ranges = Vec::with_capacity(laser.beams as usize);
        let mine = self.observations.seen_bits(robot);
        for b in 0..laser.beams {
            let dropped = rng.random::<f64>() < laser.dropout;
            let hit = if dropped {
                Hit::Nothing
            } else {
                laser::cast(
                    &self.blocked,
                    sx,
                    sy,
                    base + angle_min + f64::from(b) * inc,
                    laser.range_max,
                    &discs,
                    |cell| {
                        // Marking a cell this robot saw before changes nothing; most cells a
                        // scan crosses are such, so only the others are handed to `record`.
                        if !observe::is_set(mine, cell) {
                            seen.push(cell as u32);
                        }
                    },
                )
            };
            ranges.push(laser::measure(&laser, hit, dropped, rng));
        }
        Ok(LaserScan {
            angle_min,
            angle_increment: inc,
            range_max: laser.range_max,
            ranges,
        })
    }

    /// The free cells a robot's body, with its clearance, can cover when starting at world
    /// `start` (metres); the denominator of coverage: cells within `radius + clearance` of a
    /// drivable centre ([`World::drivable_centres`]). Errors if `start` is not a free footprint
    /// position.
    ///
    /// The connection test checks the disc at cell centres only, so a gap a hair narrower than
    /// the footprint may count as passable; this is a metric denominator, not a motion planner.
    pub fn reachable_free_cells(&self, start: [f64; 2]) -> Result<Grid<bool>, WorldError> {
        self.covered_from(&self.drivable_centres(start)?)
    }

    /// The free cells a robot's body covers with its centre anywhere in `centres` (from
    /// [`World::drivable_centres`]): [`World::reachable_free_cells`] for a caller that needs
    /// the centres too.
    pub fn covered_from(&self, centres: &Grid<bool>) -> Result<Grid<bool>, WorldError> {
        if centres.geometry() != self.blocked.geometry() {
            return Err(WorldError::GeometryMismatch);
        }
        let r = self.config.footprint().keep_out();
        let out = start::reachable_from_region(&self.blocked, r, centres.data());
        Grid::from_vec(*centres.geometry(), out).ok_or(WorldError::GeometryMismatch)
    }

    /// The cells whose centre a robot starting at world `start` can drive its centre to, keeping
    /// its clearance: the positions [`World::reachable_free_cells`] grows the robot's body from.
    /// Errors if `start` is not a free footprint position.
    pub fn drivable_centres(&self, start: [f64; 2]) -> Result<Grid<bool>, WorldError> {
        start::centres(&self.blocked, self.config.footprint().keep_out(), start)
    }

    /// Lower bounds on t50/t90/t99 over the cells set in `reachable` for robots leaving from
    /// this world's start poses and driving at most `max_speed` m/s: the fastest any fleet and
    /// strategy could observe them (see [`CoverageBound`] and the `bound` module's docs). Errors
    /// if `max_speed` is not positive and finite or `reachable` is not on this world's grid.
    pub fn coverage_bound(
        &self,
        reachable: &Grid<bool>,
        max_speed: f64,
    ) -> Result<CoverageBound, WorldError> {
        if reachable.geometry() != self.blocked.geometry() {
            return Err(WorldError::GeometryMismatch);
        }
        if !(max_speed.is_finite() && max_speed > 0.0) {
            return Err(WorldError::InvalidConfig(format!(
                "the bound's speed must be > 0 m/s (got {max_speed})"
            )));
        }
        let laser = &self.config.laser;
        let per_turn = (f64::from(laser.beams) * std::f64::consts::TAU / laser.fov).ceil();
        let sight = bound::Sight {
            radius: self.config.footprint().keep_out(),
            range: laser.range_max + laser.offset[0].hypot(laser.offset[1]),
            rays: per_turn.clamp(360.0, 4096.0) as usize,
        };
        let starts: Vec<[f64; 2]> = self
            .robots
            .iter()
            .map(|r| r.trajectory.first().map_or(r.pose, |s| s.pose).position())
            .collect();
        let d = bound::sight_distances(&self.blocked, sight, &starts, reachable);
        let t = |i: usize| d[i].map(|m| m / max_speed);
        Ok(CoverageBound {
            t50: t(0),
            t90: t(1),
            t99: t(2),
        })
    }

    /// Coverage, overlap and t50/t90/t99 over the cells set in `reachable` (usually from
    /// [`World::reachable_free_cells`]).
    pub fn coverage(&self, reachable: &Grid<bool>) -> Result<Coverage, WorldError> {
        if reachable.geometry() != self.blocked.geometry() {
            return Err(WorldError::GeometryMismatch);
        }
        Ok(observe::coverage(
            &self.observations,
            self.robots.len(),
            reachable,
        ))
    }
}

#[cfg(test)]
mod tests;
