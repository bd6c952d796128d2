//! The lockstep runner: the shipped agent and coordinator drivers on a virtual clock.
//!
//! One run = one [`Scenario`]. Time advances in fixed steps of [`Scenario::dt`] seconds; tick `k`
//! is at `t = k·dt` (computed from `k`, never accumulated, so long runs do not drift). The agents
//! run inside [`Node`], the coordinator inside [`Driver`]: the same sans-IO drivers the live
//! processes run, exchanging the same wire messages, here over the simulated [`Network`] instead
//! of zenoh. So what a lockstep run measures under a fault plan (loss, partitions) includes the
//! digest and pull repair of lost tiles, exactly as shipped. Every tick does, in this order:
//!
//! 1. **Network.** Messages due at `t` are delivered (the [`Network`] orders them
//!    deterministically) and handed to their receivers' drivers: tiles, intents, poses, digests
//!    and assignments to agents, pull requests to the holder (who answers over the network),
//!    bids to the coordinator.
//! 2. **Sensing.** Each robot's drivers' messages of this step ([`SensorFeed`]: odometry every
//!    step, localisation at 10 Hz, scans at `scan_rate`), exactly what the live world publishes.
//! 3. **Control.** Each agent's driver ticks when a control period of its sensor clock has
//!    passed; its velocity command is held for the command's timeout, as the live world holds
//!    it; its tiles, intent, pose and digest go to every other robot, its bid to the
//!    coordinator. Then the coordinator's driver ticks (coordinated strategies only) and its
//!    assignment goes to every robot.
//! 4. **Motion.** The world advances by `dt` with the held commands.
//!
//! Robots are handled side by side within a step, on [`Scenario::threads`] threads, with the
//! result of handling them one after the other in index order: a robot's scan, mapping and
//! control touch only its own state and streams, what they record in the world is recorded
//! afterwards in robot order, and what they send goes out in robot order.
//!
//! Randomness: one root seed per run ([`Scenario::seed`]). The world derives its own streams
//! (start placement, odometry); the runner takes each robot's laser-noise and pose-noise streams
//! and the network's seed from [`crate::rng`] with fixed purpose tags, so adding a robot or a link
//! does not shift any other stream.
//!
//! # When a run ends
//! At the first of:
//! - **explored**: the ground truth says at least [`Scenario::end_coverage`] (default 99.9 %) of
//!   the free cells reachable from the start have been observed (checked once per simulated
//!   second), or every agent has reported no target at all for [`Scenario::idle_time`] seconds
//!   in a row (no reachable frontier is left in any robot's map);
//! - **max_time**: `t ≥ max_time`.
//!
//! Coverage, t50/t90/t99 and the coverage curve are computed from the world's per-cell
//! first-seen times over the reachable cells, so they do not depend on the check interval.

use cairn_agent::logic as agent;
use cairn_agent::node::{Input, Node, NodeConfig};
use cairn_coordinator::driver::Driver;
use cairn_coordinator::logic::{Coordinator, CoordinatorConfig, LogicError, Strategy};
use cairn_core::fleet::RobotId;
use cairn_core::{Cell, Grid};
use cairn_proto::v1::{self, SenderKind};
use cairn_transport::Counters;
use rayon::prelude::*;

mod mail;

pub use mail::Message;
use mail::{post, seal, sense_and_tick, take_in};

use crate::drivers::{CommandHold, Readings, SensorFeed};
use crate::judge::{self, StallMeter};
use crate::localization::PoseLog;
use crate::net::{Endpoint, NetConfig, NetError, Network};
use crate::report::{RunRecord, RunSummary};
use crate::rng;
use crate::world::{CoverageBound, World, WorldConfig, WorldError};

/// Purpose tag of the network's seed (id 0); the live fault layer derives its seed the same way.
pub use crate::rng::PURPOSE_NETWORK;

/// Errors of a lockstep run.
#[derive(Debug, thiserror::Error)]
pub enum LockstepError {
    /// The world could not be built or stepped.
    #[error("world: {0}")]
    World(#[from] WorldError),
    /// The network configuration was rejected.
    #[error("network: {0}")]
    Net(#[from] NetError),
    /// An agent could not be built (e.g. its configuration was rejected).
    #[error("agent config: {0}")]
    Agent(#[from] agent::AgentError),
    /// The coordinator configuration was rejected.
    #[error("coordinator: {0}")]
    Coordinator(#[from] LogicError),
    /// A scenario value is out of range.
    #[error("invalid scenario: {0}")]
    Scenario(String),
    /// The run did not finish (a worker thread of the bench died).
    #[error("run aborted")]
    Aborted,
}

/// One run's inputs. [`Scenario::new`] gives the defaults; the runner overrides the world's
/// robot count and seed and the agents' decision mode and map resolution from the scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Ground-truth world map.
    pub map: Grid<Cell>,
    /// Number of robots. Default 4.
    pub robots: usize,
    /// Strategy. Default Hungarian.
    pub strategy: Strategy,
    /// Root seed. Default 1.
    pub seed: u64,
    /// Time limit, sim seconds. Default 900.
    pub max_time: f64,
    /// Time step, seconds. Default 0.05.
    pub dt: f64,
    /// Laser scans per second per robot, Hz. Default 10.
    pub scan_rate: f64,
    /// Interval of the recorded coverage curve, seconds. Default 1.0.
    pub sample_interval: f64,
    /// Coverage (fraction of reachable free cells) at which a run counts as explored.
    /// Default 0.999.
    pub end_coverage: f64,
    /// Seconds during which every agent must report no target for the run to end as explored.
    /// Default 5.0.
    pub idle_time: f64,
    /// World settings (its `robots` and `seed` are set from the scenario).
    pub world: WorldConfig,
    /// Agent settings (its `mode` follows the strategy; its `resolution` is the agents' own map
    /// cell size, independent of the world map's).
    pub agent: agent::AgentConfig,
    /// The agents' drivers: control rate (ticks per second of the sensor clock), status,
    /// command timeout and digest periods. Default [`NodeConfig::default`] (10 Hz control, a
    /// digest every 2 s), as `cairn-agent` ships.
    pub node: NodeConfig,
    /// Coordinator settings (its `strategy` is the scenario's).
    pub coordinator: CoordinatorConfig,
    /// Network settings. Default: lossless, no delay.
    pub net: NetConfig,
    /// Coordinator epoch. Default 1.
    pub epoch: u64,
    /// Threads the agents' steps run on each tick (agents side by side, and an agent's
    /// viewpoints scored side by side). The result is the same for any count: an agent's step
    /// touches only that agent, and everything they send goes out afterwards in robot order.
    /// Default 1.
    pub threads: usize,
}

/// The coordinator's default settings for agents configured as `agent`: gains weighed as the
/// agents weigh them (the same `alpha` and gain range).
pub fn coordinator_for(agent: &agent::AgentConfig) -> CoordinatorConfig {
    CoordinatorConfig {
        objective: agent.objective,
        ..CoordinatorConfig::default()
    }
}

/// Steps of `dt` seconds between two events at `rate_hz`: the nearest whole number, at least 1.
/// The lockstep runner's scans and ticks and the live world's scans follow this one rule.
pub(crate) fn steps_per(rate_hz: f64, dt: f64) -> u64 {
    ((1.0 / (rate_hz * dt)).round() as u64).max(1)
}

impl Scenario {
    /// The defaults on `map`.
    pub fn new(map: Grid<Cell>) -> Self {
        let agent = agent::AgentConfig::default();
        let coordinator = coordinator_for(&agent);
        Self {
            map,
            robots: 4,
            strategy: Strategy::Hungarian,
            seed: 1,
            max_time: 900.0,
            dt: 0.05,
            scan_rate: 10.0,
            sample_interval: 1.0,
            end_coverage: 0.999,
            idle_time: 5.0,
            world: WorldConfig::default(),
            agent,
            node: NodeConfig::default(),
            coordinator,
            net: NetConfig::default(),
            epoch: 1,
            threads: 1,
        }
    }

    fn ticks_per(&self, rate_hz: f64, name: &str) -> Result<u64, LockstepError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(LockstepError::Scenario(format!("{name} must be > 0 Hz")));
        }
        Ok(steps_per(rate_hz, self.dt))
    }

    fn validate(&self) -> Result<(), LockstepError> {
        let bad = |s: &str| Err(LockstepError::Scenario(s.to_owned()));
        if self.robots == 0 {
            return bad("robots must be >= 1");
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 1.0) {
            return bad("dt must be in (0, 1] seconds");
        }
        if !(self.max_time.is_finite() && self.max_time > 0.0) {
            return bad("max_time must be > 0 seconds");
        }
        if !(self.sample_interval.is_finite() && self.sample_interval > 0.0) {
            return bad("sample_interval must be > 0 seconds");
        }
        if !(self.end_coverage > 0.0 && self.end_coverage <= 1.0) {
            return bad("end_coverage must be in (0, 1]");
        }
        if !(self.idle_time.is_finite() && self.idle_time >= 0.0) {
            return bad("idle_time must be >= 0 seconds");
        }
        Ok(())
    }
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Summary (with `wall_seconds` 0: the caller measures it), curve and trajectories.
    pub record: RunRecord,
    /// The final merged map: ground truth of every cell some robot observed, unknown elsewhere.
    pub merged_map: Grid<Cell>,
    /// Free cells reachable from the start (the coverage denominator).
    pub reachable_cells: usize,
}

fn mode_for(strategy: Strategy) -> agent::DecisionMode {
    match strategy {
        Strategy::Hungarian | Strategy::Burgard => agent::DecisionMode::Coordinated,
        Strategy::Nearest => agent::DecisionMode::Nearest,
        Strategy::Utility => agent::DecisionMode::Utility,
    }
}

/// The world of `sc` for `robots` robots: its seed, and the agents' safety margin as the
/// clearance that decides where the robots can go (one footprint for the agents' planner and
/// envelope and for the world's reachability and bound).
fn world_config(sc: &Scenario, robots: usize) -> WorldConfig {
    WorldConfig {
        robots,
        seed: sc.seed,
        clearance: sc.agent.avoid.safety_margin,
        ..sc.world.clone()
    }
}

/// Runs one scenario to its end; see the module docs.
pub fn run(sc: &Scenario) -> Result<RunOutput, LockstepError> {
    run_observed(sc, |_| {})
}

/// The lower bound on t50/t90/t99 of a run of `sc` ([`World::coverage_bound`]): from the start
/// poses the run places, at the agents' speed limit (or the vehicles', if lower). The same for
/// every strategy of one seed.
pub fn coverage_bound(sc: &Scenario) -> Result<CoverageBound, LockstepError> {
    sc.validate()?;
    let world_cfg = world_config(sc, sc.robots);
    let world = World::new(sc.map.clone(), world_cfg)?;
    let reachable = world.reachable_free_cells(world.true_pose(0)?.position())?;
    let speed = sc.agent.motion.max_v.min(sc.world.vehicle.max_v);
    Ok(world.coverage_bound(&reachable, speed)?)
}

/// What an observer of a run sees, once per simulated second (before the coverage check).
#[derive(Debug)]
pub struct Snapshot<'a> {
    /// Sim seconds.
    pub t: f64,
    /// The agents' drivers, in robot order (an agent's `status()` is its last tick's).
    pub nodes: &'a [Node],
    /// The world (true poses, observations).
    pub world: &'a World,
    /// Fraction of the free cells reachable from the start observed so far.
    pub coverage: f64,
}

/// [`run`], calling `observe` once per simulated second; the observer cannot change the run.
pub fn run_observed(
    sc: &Scenario,
    observe: impl FnMut(&Snapshot<'_>) + Send,
) -> Result<RunOutput, LockstepError> {
    sc.validate()?;
    // The run's own threads (not the process's shared pool: a bench runs several runs at once,
    // each on its share of the threads). The whole run is on them, so that with one thread
    // nothing changes threads (waking a pool's thread for every step cost 10 % of the run's
    // time on a 2-core VM).
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(sc.threads.max(1))
        .thread_name(|i| format!("lockstep-{i}"))
        .build()
        .map_err(|e| {
            LockstepError::Scenario(format!("cannot start {} threads: {e}", sc.threads))
        })?;
    pool.install(|| run_on_pool(sc, observe))
}

/// The indices of a mask's set cells, in storage order.
fn set_indices(mask: &Grid<bool>) -> Vec<usize> {
    mask.data()
        .iter()
        .enumerate()
        .filter(|(_, r)| **r)
        .map(|(i, _)| i)
        .collect()
}

/// The sender id of the lockstep run's coordinator.
const COORDINATOR_ID: u32 = 0;

/// `f(i, &mut items[i], inputs[i])` for every item, side by side on the run's threads; the
/// results in item order.
fn each_with<T: Send, I: Send, R: Send>(
    items: &mut [T],
    inputs: Vec<I>,
    f: impl Fn(usize, &mut T, I) -> R + Sync,
) -> Vec<R> {
    items
        .par_iter_mut()
        .zip(inputs)
        .enumerate()
        .map(|(i, (x, input))| f(i, x, input))
        .collect()
}

/// This step's sensor messages of robot `i`, stamped `t`, as its driver receives them.
fn sensor_inputs(readings: &mut Readings, i: usize, t: f64) -> Vec<Input> {
    let header = || Some(v1::Header::new(SenderKind::Simulator, 0, 0, t));
    let mut inputs = Vec::with_capacity(3);
    if let Some(o) = readings.odometry.get_mut(i) {
        let mut o = std::mem::take(o);
        o.header = header();
        inputs.push(Input::Odometry(o));
    }
    if let Some(l) = readings
        .localization
        .iter_mut()
        .find(|l| l.robot as usize == i)
    {
        let mut l = std::mem::take(l);
        l.header = header();
        inputs.push(Input::Localization(l));
    }
    if let Some(s) = readings.scans.get_mut(i) {
        let mut s = std::mem::take(s);
        s.header = header();
        inputs.push(Input::Scan(s));
    }
    inputs
}

fn run_on_pool(
    sc: &Scenario,
    mut observe: impl FnMut(&Snapshot<'_>),
) -> Result<RunOutput, LockstepError> {
    let n = sc.robots;
    let world_cfg = world_config(sc, n);
    let mut world = World::new(sc.map.clone(), world_cfg)?;
    let start = world.true_pose(0)?.position();
    let centres = world.drivable_centres(start)?;
    let reachable = world.covered_from(&centres)?;
    let reachable_idx = set_indices(&reachable);
    let mut stalls = StallMeter::new(centres, n);

    // The agents map at their own resolution, whatever the world file's: a world drawn at
    // 0.8 m per cell is still mapped at the agent's cell size (0.05 m by default).
    let agent_cfg = agent::AgentConfig {
        mode: mode_for(sc.strategy),
        ..sc.agent.clone()
    };
    // One set of counters per robot, as each live agent process has its own.
    let counters: Vec<Counters> = (0..n).map(|_| Counters::default()).collect();
    let mut nodes = (0..n)
        .map(|i| {
            let a = agent::Agent::new(RobotId(i as u32), agent_cfg.clone())?;
            Ok(Node::new(a, sc.node.clone(), counters[i].clone()))
        })
        .collect::<Result<Vec<_>, LockstepError>>()?;
    let mut coordinator = if sc.strategy.is_coordinated() {
        let cfg = CoordinatorConfig {
            strategy: sc.strategy,
            ..sc.coordinator.clone()
        };
        Some(Driver::new(
            Coordinator::new(sc.epoch, cfg)?,
            COORDINATOR_ID,
        ))
    } else {
        None
    };
    let coordinator_counters = Counters::default();
    let mut net: Network<Message> = Network::new(
        n as u32,
        sc.net.clone(),
        rng::derive_seed(sc.seed, PURPOSE_NETWORK, 0),
        Message::size_bytes,
    )?;
    if sc.net.radio.is_some_and(|r| r.walls) {
        let map = sc.map.clone();
        net.set_line_of_sight(Box::new(move |a, b| {
            cairn_core::raycast::clear_line(&map, a, b)
        }));
    }
    sc.ticks_per(sc.scan_rate, "scan_rate")?;
    let control_every = sc.ticks_per(sc.node.control_rate, "control_rate")?;
    let slam = sc.agent.localization == agent::Localization::Slam;
    let mut feed = SensorFeed::new(sc.seed, n, sc.scan_rate, sc.dt);
    if slam {
        feed = feed.start_only();
    }
    let mut poses = PoseLog::new(n);
    let mut hold = CommandHold::new(n);

    let check_every = ((1.0 / sc.dt).round() as u64).max(1);
    let last_tick = (sc.max_time / sc.dt).ceil() as u64;
    let mut idle_since: Option<f64> = None;
    let mut ended = "max_time";
    let mut end_time = sc.max_time;

    if let Some(c) = coordinator.as_mut() {
        for i in 0..n {
            c.robot_up(0.0, RobotId(i as u32));
        }
    }

    for k in 0..=last_tick {
        let t = k as f64 * sc.dt;
        // 1. Network: each robot's messages in delivery order, taken in by the drivers side by
        // side; bids to the coordinator in order; what the drivers answer goes out in robot
        // order.
        let mut inbox: Vec<Vec<Message>> = (0..n).map(|_| Vec::new()).collect();
        for d in net.deliver(t)? {
            match (d.to, d.msg) {
                (Endpoint::Robot(i), msg) => {
                    if let Some(q) = inbox.get_mut(i as usize) {
                        q.push(msg);
                    }
                }
                (Endpoint::Coordinator, Message::Bid(bid)) => {
                    if let Some(c) = coordinator.as_mut()
                        && let Err(e) = c.bid(t, &bid)
                    {
                        coordinator_counters.incr(&format!("rejected.BidReport.{}", e.reason()));
                    }
                }
                (Endpoint::Coordinator, _) => {}
            }
        }
        if inbox.iter().any(|q| !q.is_empty()) {
            let outs = each_with(&mut nodes, inbox, |i, node, msgs| {
                take_in(node, msgs, t, &counters[i])
            });
            for (i, out) in outs.into_iter().enumerate() {
                post(&mut net, t, i, n, coordinator.is_some(), out)?;
            }
        }
        // 2. Sensing, and 3. control: the drivers' messages of this step, then each agent's
        // tick if its control period has passed.
        let mut readings = feed.read(&mut world, k, true)?;
        let inputs: Vec<Vec<Input>> = (0..n).map(|i| sensor_inputs(&mut readings, i, t)).collect();
        let ticks = each_with(&mut nodes, inputs, |i, node, inputs| {
            sense_and_tick(node, inputs, &counters[i])
        });
        let mut ticked = false;
        let mut all_idle = true;
        for (i, tick) in ticks.into_iter().enumerate() {
            let Some((cmd, out)) = tick else { continue };
            ticked = true;
            all_idle &= nodes[i].agent().status().targets == 0;
            if let Some(cmd) = cmd {
                // The driver obeys only its own robot's commands.
                if hold.command(t, &cmd).is_err() {
                    counters[i].incr("rejected.cmd_vel.unknown_robot");
                }
            }
            post(&mut net, t, i, n, coordinator.is_some(), out)?;
        }
        if k % control_every == 0
            && let Some(c) = coordinator.as_mut()
            && let Some(a) = c.tick(t)
            && let Some(a) = seal(
                a,
                SenderKind::Coordinator,
                COORDINATOR_ID,
                t,
                &coordinator_counters,
            )
        {
            for j in 0..n {
                let msg = Message::Assignment(a.clone());
                net.send(t, Endpoint::Coordinator, Endpoint::Robot(j as u32), msg)?;
            }
        }
        if ticked {
            if all_idle && t > 0.0 {
                let since = *idle_since.get_or_insert(t);
                if t - since >= sc.idle_time {
                    ended = "explored";
                    end_time = t;
                    break;
                }
            } else {
                idle_since = None;
            }
        }
        if k % check_every == 0 && k > 0 {
            let seen = world.observations().first_seen();
            let observed = reachable_idx
                .iter()
                .filter(|&&i| seen[i].is_finite())
                .count();
            let coverage = observed as f64 / reachable_idx.len().max(1) as f64;
            let unseen_left = observed < reachable_idx.len();
            for (i, node) in nodes.iter().enumerate() {
                poses.sample(t, i, node.agent().pose(), world.true_pose(i)?);
                let status = node.agent().status();
                stalls.sample(
                    t,
                    i,
                    judge::Sample {
                        position: world.true_pose(i)?.position(),
                        goal: status.goal,
                        trying: unseen_left
                            && matches!(
                                status.phase,
                                agent::Phase::Driving | agent::Phase::Yielding
                            ),
                        discovered: world.observations().discovered(i),
                    },
                );
            }
            observe(&Snapshot {
                t,
                nodes: &nodes,
                world: &world,
                coverage,
            });
            if !reachable_idx.is_empty()
                && observed as f64 >= sc.end_coverage * reachable_idx.len() as f64
            {
                ended = "explored";
                end_time = t;
                break;
            }
        }
        if k == last_tick {
            end_time = t;
            break;
        }
        // 4. Motion.
        world.step(sc.dt, &hold.current(t))?;
        if sc.net.radio.is_some() {
            let positions: Vec<Option<[f64; 2]>> = (0..n)
                .map(|i| world.true_pose(i).ok().map(|p| [p.x, p.y]))
                .collect();
            net.set_positions(&positions);
        }
    }

    let rounds = coordinator
        .as_ref()
        .map_or(0, |c| c.coordinator().stats().rounds);
    let mut out = record(
        &world,
        &sc.map,
        &reachable,
        &RunMeta {
            strategy: sc.strategy.name().to_owned(),
            seed: sc.seed,
            rounds,
            ended: ended.to_owned(),
            end_time,
            sample_interval: sc.sample_interval,
            // Left to the caller: it depends on the start only, and costs up to a second on a
            // large map, which would count in the run's wall time ([`coverage_bound`]).
            max_speed: None,
            max_stall: Some(stalls.max_stall()),
        },
    )?;
    let errors = poses.errors();
    let s = &mut out.record.summary;
    s.localization = if slam { "slam" } else { "truth" }.to_owned();
    s.ate_rmse_robots = errors.ate_robots;
    s.ate_rmse = errors.ate;
    s.rpe_rmse = errors.rpe;
    s.map_accuracy = nodes
        .first()
        .and_then(|node| node.agent().map().cells())
        .and_then(|cells| cells.agreement(&sc.map));
    Ok(out)
}

/// What [`record`] needs beyond the world: the run's labels and how it ended.
#[derive(Debug, Clone)]
pub struct RunMeta {
    /// Strategy name for the report.
    pub strategy: String,
    /// Root seed.
    pub seed: u64,
    /// Coordinator rounds published.
    pub rounds: u64,
    /// Why the run ended (`"explored"`, `"max_time"`, …).
    pub ended: String,
    /// Sim seconds at the end.
    pub end_time: f64,
    /// Interval of the coverage curve, seconds.
    pub sample_interval: f64,
    /// The fastest a robot drives, m/s: the speed of the coverage bound
    /// ([`World::coverage_bound`]); `None` leaves the bound out.
    pub max_speed: Option<f64>,
    /// The longest any robot tried without progress ([`StallMeter`]), seconds; `None` where
    /// the agents' goals are not known (the live world).
    pub max_stall: Option<f64>,
}

/// A finished run's figures from the world's ground truth: coverage and t50/t90/t99 over the
/// `reachable` cells, the coverage curve, distance, collisions, trajectories and the merged map.
/// The lockstep runner and the live world (`cairn-sim world`) report through this one function.
pub fn record(
    world: &World,
    map: &Grid<Cell>,
    reachable: &Grid<bool>,
    meta: &RunMeta,
) -> Result<RunOutput, LockstepError> {
    let n = world.robot_count();
    let end_time = meta.end_time;
    let reachable_idx = set_indices(reachable);
    let cov = world.coverage(reachable)?;
    let bound = match meta.max_speed {
        Some(v) => world.coverage_bound(reachable, v)?,
        None => CoverageBound::default(),
    };
    let mut times: Vec<f64> = {
        let seen = world.observations().first_seen();
        reachable_idx
            .iter()
            .map(|&i| seen[i])
            .filter(|s| s.is_finite())
            .collect()
    };
    times.sort_by(f64::total_cmp);
    let total = reachable_idx.len().max(1) as f64;
    let samples = (end_time / meta.sample_interval).floor() as usize;
    let mut curve = Vec::with_capacity(samples + 2);
    let mut at = 0usize;
    for s in 0..=samples {
        let ts = s as f64 * meta.sample_interval;
        while at < times.len() && times[at] <= ts {
            at += 1;
        }
        curve.push((ts, at as f64 / total));
    }
    if curve.last().is_none_or(|&(ts, _)| ts < end_time) {
        curve.push((end_time, times.len() as f64 / total));
    }

    let mut distance = 0.0;
    let mut collisions = 0;
    let mut trajectories = Vec::with_capacity(n);
    for i in 0..n {
        distance += world.distance_driven(i)?;
        collisions += world.collisions(i)?;
        trajectories.push(
            world
                .trajectory(i)?
                .iter()
                .map(|s| s.pose.position())
                .collect(),
        );
    }
    let observers = world.observations().observers();
    let merged_map = Grid::from_vec(
        *map.geometry(),
        map.data()
            .iter()
            .zip(observers)
            .map(|(c, &o)| if o > 0 { *c } else { Cell::Unknown })
            .collect(),
    )
    .ok_or_else(|| LockstepError::Scenario("observation grid does not match the map".into()))?;
    let summary = RunSummary {
        strategy: meta.strategy.clone(),
        seed: meta.seed,
        robots: n,
        t50: cov.t50,
        t90: cov.t90,
        t99: cov.t99,
        t50_bound: bound.t50,
        t90_bound: bound.t90,
        t99_bound: bound.t99,
        coverage: cov.fraction,
        distance,
        overlap: cov.overlap,
        collisions,
        rounds: meta.rounds,
        sim_seconds: end_time,
        max_stall_s: meta.max_stall,
        max_flat_s: judge::max_flat(&curve, judge::FLAT_UNTIL),
        ended: meta.ended.clone(),
        wall_seconds: 0.0,
        localization: String::new(),
        ate_rmse_robots: Vec::new(),
        ate_rmse: None,
        rpe_rmse: None,
        map_accuracy: None,
    };
    Ok(RunOutput {
        record: RunRecord {
            summary,
            coverage_curve: curve,
            trajectories,
        },
        merged_map,
        reachable_cells: reachable_idx.len(),
    })
}
