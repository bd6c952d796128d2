//! The simulated robots' drivers: what they publish ([`SensorFeed`]: odometry every step, a
//! localisation fix at [`LOCALIZATION_RATE`], a laser scan at the scan rate, as the wire
//! messages a real robot's drivers send) and how they obey velocity commands ([`CommandHold`]:
//! the latest command until its timeout). The live world (`cairn-sim world`) publishes and
//! receives these over zenoh; the lockstep runner hands the very same messages to and from the
//! agents' drivers, so the agent sees one input stream in both.
//!
//! Headers are left empty: the live publisher fills them in (sequence numbers per key), the
//! lockstep runner stamps them with the step's time.

use cairn_proto::v1;
pub use cairn_transport::wire::pose_to_wire;
use rand_chacha::ChaCha8Rng;

use crate::rng;
use crate::runner::steps_per;
use crate::world::{VelocityCommand, World, WorldError};

/// Localisation fixes per second, Hz: what a localisation system (AMCL, a SLAM front end)
/// typically publishes.
pub const LOCALIZATION_RATE: f64 = 10.0;

/// How long a command without a timeout of its own is obeyed, seconds.
pub const DEFAULT_CMD_TIMEOUT: f64 = 0.5;

/// One step's readings, one entry per robot in robot order.
#[derive(Debug, Clone, Default)]
pub struct Readings {
    /// Wheel odometry (every step).
    pub odometry: Vec<v1::Odometry>,
    /// Localisation fixes (empty on steps without one; with [`SensorFeed::start_only`] only
    /// for the robots that have not moved yet: find a robot's by its `robot` field).
    pub localization: Vec<v1::PoseEstimate>,
    /// Laser scans (empty on steps without one).
    pub scans: Vec<v1::LaserScan>,
}

/// The sensor streams of every robot of one world; see the module docs.
#[derive(Debug)]
pub struct SensorFeed {
    scan_every: u64,
    localization_every: u64,
    /// Localisation only at the start (agents running their own SLAM): see
    /// [`SensorFeed::start_only`].
    start_only: bool,
    laser_rng: Vec<ChaCha8Rng>,
    pose_rng: Vec<ChaCha8Rng>,
}

impl SensorFeed {
    /// The feed of `robots` robots stepped every `dt` seconds, scanning at `scan_rate` Hz, with
    /// each robot's laser and pose noise from its own stream of the root `seed`.
    pub fn new(seed: u64, robots: usize, scan_rate: f64, dt: f64) -> Self {
        Self {
            scan_every: steps_per(scan_rate, dt),
            localization_every: steps_per(LOCALIZATION_RATE, dt),
            start_only: false,
            laser_rng: (0..robots)
                .map(|i| rng::stream(seed, rng::PURPOSE_LASER, i as u64))
                .collect(),
            pose_rng: (0..robots)
                .map(|i| rng::stream(seed, rng::PURPOSE_POSE, i as u64))
                .collect(),
        }
    }

    /// No localisation but the exact start pose, at the localisation rate until the robot has
    /// moved: what agents with their own SLAM get (a known start in the fleet frame, as an
    /// operator or a placement jig gives; they take the first fix and ignore the rest).
    pub fn start_only(mut self) -> Self {
        self.start_only = true;
        self
    }

    /// The readings of step `k`. With `scans` false no robot scans this step (the live world's
    /// quiet end of a run).
    pub fn read(&mut self, world: &mut World, k: u64, scans: bool) -> Result<Readings, WorldError> {
        let n = self.pose_rng.len();
        let mut out = Readings::default();
        for i in 0..n {
            let s = world.state(i)?;
            let o = world.odometry(i)?;
            let covariance = cov(o.covariance);
            out.odometry.push(v1::Odometry {
                header: None,
                robot: i as u32,
                pose: Some(pose_to_wire(o.pose)),
                v: s.velocity.v,
                w: s.velocity.w,
                covariance: covariance
                    .m
                    .iter()
                    .all(|v| v.is_finite())
                    .then_some(covariance),
            });
        }
        if self.start_only {
            // The exact start, at the localisation rate, until the robot has moved (on a live
            // link the first fixes may reach an agent that is not subscribed yet).
            if k.is_multiple_of(self.localization_every) {
                for i in 0..n {
                    if world.distance_driven(i)? > 0.0 {
                        continue;
                    }
                    out.localization.push(v1::PoseEstimate {
                        header: None,
                        robot: i as u32,
                        pose: Some(pose_to_wire(world.true_pose(i)?)),
                        covariance: Some(cov([
                            [1e-9, 0.0, 0.0],
                            [0.0, 1e-9, 0.0],
                            [0.0, 0.0, 1e-9],
                        ])),
                    });
                }
            }
        } else if k.is_multiple_of(self.localization_every) {
            let sig = world.config().pose_noise;
            let var_xy = sig.sigma_xy.powi(2).max(1e-9);
            let var_yaw = sig.sigma_yaw.powi(2).max(1e-9);
            for (i, rng) in self.pose_rng.iter_mut().enumerate() {
                let p = world.pose_estimate(i, rng)?;
                out.localization.push(v1::PoseEstimate {
                    header: None,
                    robot: i as u32,
                    pose: Some(pose_to_wire(p)),
                    covariance: Some(cov([
                        [var_xy, 0.0, 0.0],
                        [0.0, var_xy, 0.0],
                        [0.0, 0.0, var_yaw],
                    ])),
                });
            }
        }
        if scans && k.is_multiple_of(self.scan_every) {
            for (i, scan) in world.scan_all(&mut self.laser_rng)?.into_iter().enumerate() {
                out.scans.push(scan_to_wire(i as u32, scan));
            }
        }
        Ok(out)
    }
}

fn cov(m: [[f64; 3]; 3]) -> v1::Covariance3 {
    v1::Covariance3 {
        m: m.iter().flatten().copied().collect(),
    }
}

/// A world scan on the wire: readings beyond the range limit are "no return" (infinity), as a
/// driver reports them.
fn scan_to_wire(robot: u32, s: cairn_core::LaserScan) -> v1::LaserScan {
    let range_max = s.range_max as f32;
    v1::LaserScan {
        header: None,
        robot,
        angle_min: s.angle_min,
        angle_increment: s.angle_increment,
        range_min: 0.0,
        range_max: s.range_max,
        ranges: s
            .ranges
            .into_iter()
            .map(|r| {
                if r.is_finite() && r > range_max {
                    f32::INFINITY
                } else {
                    r.max(0.0)
                }
            })
            .collect(),
        sensor_offset: None,
    }
}

/// Each robot's latest velocity command, obeyed until its timeout passes (then the robot stops),
/// as a robot base driver does.
#[derive(Debug, Clone)]
pub struct CommandHold {
    /// Per robot: the command and the time until which it holds, seconds.
    held: Vec<Option<(VelocityCommand, f64)>>,
}

/// A command for a robot the world does not have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("velocity command for robot {0}, which does not exist")]
pub struct UnknownRobot(pub u32);

impl CommandHold {
    /// No commands yet for `robots` robots: all stand still.
    pub fn new(robots: usize) -> Self {
        Self {
            held: vec![None; robots],
        }
    }

    /// `cmd` received at `t` (sim seconds).
    pub fn command(&mut self, t: f64, cmd: &v1::VelocityCommand) -> Result<(), UnknownRobot> {
        let slot = self
            .held
            .get_mut(cmd.robot as usize)
            .ok_or(UnknownRobot(cmd.robot))?;
        let timeout = if cmd.timeout > 0.0 {
            cmd.timeout
        } else {
            DEFAULT_CMD_TIMEOUT
        };
        *slot = Some((VelocityCommand::new(cmd.v, cmd.w), t + timeout));
        Ok(())
    }

    /// The command each robot obeys at `t`.
    pub fn current(&self, t: f64) -> Vec<VelocityCommand> {
        self.held
            .iter()
            .map(|h| match h {
                Some((cmd, until)) if *until >= t => *cmd,
                _ => VelocityCommand::STOP,
            })
            .collect()
    }
}
