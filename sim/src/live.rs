//! `cairn-sim world`: N simulated robots served over zenoh exactly as real drivers would serve
//! them. The only module of `cairn-sim` besides the demo launcher that talks to zenoh.
//!
//! Per robot, under `cairn/<fleet>/robot/<id>/`: publishes `odom` (every step, 20 Hz of sim
//! time), `scan` (10 Hz, or the world file's `scan_rate`) and `localization` (truth plus noise,
//! as from a localisation system; 10 Hz),
//! and consumes `cmd_vel` with a deadman: a command older than its `timeout` (sim seconds) stops
//! the robot. Publishes `cairn/<fleet>/sim/truth` (true poses, sim time, coverage) at 10 Hz. Sim
//! time advances `rate` times faster than wall time (as far as the machine keeps up; the achieved
//! factor is logged). Stamps are sim seconds.
//!
//! The run ends when the coverage of the reachable free space reaches `end_coverage`, at
//! `max_time` sim seconds, or on SIGINT/SIGTERM; then the report (`report.json`, `report.md`, PNGs,
//! the same as `cairn-sim bench` writes) goes to `out`.

use std::future::Future;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context;
use cairn_proto::keys::{self, Fleet, RobotTopic};
use cairn_proto::v1::{self, SenderKind};
use cairn_transport::{Counters, Link, Received, ZenohSettings, inbox};

use crate::drivers::{CommandHold, SensorFeed, pose_to_wire};
use crate::runner::{self, RunMeta};
use crate::world::{self, World, WorldConfig};

/// Settings of a live world.
#[derive(Debug, Clone)]
pub struct LiveConfig {
    /// Map file.
    pub map: PathBuf,
    /// Cell size for files without one.
    pub resolution: Option<f64>,
    /// Robots (ids 0..robots).
    pub robots: usize,
    /// Root seed (start placement, odometry, laser and pose noise).
    pub seed: u64,
    /// Fleet name.
    pub fleet: String,
    /// zenoh session (a client of the coordinator's router by default).
    pub zenoh: ZenohSettings,
    /// Real-time factor: sim seconds per wall second.
    pub rate: f64,
    /// Time limit, sim seconds.
    pub max_time: f64,
    /// Coverage at which the run counts as explored and ends.
    pub end_coverage: f64,
    /// Coverage does not end the run before this sim time, seconds (0: no floor). A fault plan
    /// sets it past its last fault and the time its expectations need after it, so that a fleet
    /// that explores quickly cannot end the run inside a partition.
    pub min_time: f64,
    /// After the run ends, hold the robots still for this many sim seconds (not counted in the
    /// run's time): the first half with every sensor, the second with the lasers off, so the
    /// agents' clocks go on and they publish and sync what they have without observing anything
    /// new. 0 ends at once.
    pub settle: f64,
    /// Where to write the report (none: no report).
    pub out: Option<PathBuf>,
    /// Strategy label for the report.
    pub label: String,
    /// World settings (robots and seed are overridden).
    pub world: WorldConfig,
    /// Laser scans per second per robot, Hz, in (0, 20]: one scan every `round(20 / rate)`
    /// steps of 0.05 s. Localisation stays at 10 Hz.
    pub scan_rate: f64,
    /// The robots' speed limit, m/s, for the report's coverage bound
    /// ([`World::coverage_bound`]); the vehicles' limit if that is lower.
    pub bound_speed: f64,
    /// Publish no localisation but each robot's exact start pose until it moves (agents with
    /// their own SLAM: `cairn-sim world --localization slam`).
    pub start_pose_only: bool,
    /// Serve each robot as a ROS 2 driver on rmw_zenoh would (`--ros2`): `<ns>/scan`,
    /// `<ns>/odom`, `<ns>/tf` (`map → odom` from the localisation, `odom → base_link`),
    /// `<ns>/tf_static` (the laser on the body origin), and obey `<ns>/cmd_vel` (`Twist`),
    /// instead of Cairn's robot keys. Ground truth stays on Cairn's keys.
    pub ros2: Option<cairn_transport::ros::Ros2Settings>,
}

/// A ROS driver's deadman: a `Twist` carries no timeout, so the robot stops this long (sim
/// seconds) after the last one, as TurtleBot drivers do by default.
const ROS_CMD_TIMEOUT: f64 = 0.5;

/// The world's robots as ROS 2 drivers: one node per robot, `/robot<i>/cairn_sim_driver`.
struct RosRobots {
    settings: cairn_transport::ros::Ros2Settings,
    robots: Vec<RosRobot>,
    _nodes: Vec<std::sync::Arc<cairn_transport::rosnode::RosNode>>,
}

struct RosRobot {
    scan: cairn_transport::rosnode::RosPublisher<cairn_ros2::msg::sensor_msgs::LaserScan>,
    odom: cairn_transport::rosnode::RosPublisher<cairn_ros2::msg::nav_msgs::Odometry>,
    tf: cairn_transport::rosnode::RosPublisher<cairn_ros2::msg::tf2_msgs::TFMessage>,
    /// Holds the laser's mounting in its cache for late subscribers.
    _tf_static: cairn_transport::rosnode::RosPublisher<cairn_ros2::msg::tf2_msgs::TFMessage>,
    /// The latest odometry pose, to turn a localisation fix into `map → odom`.
    last_odom: Option<cairn_core::geom::Pose2>,
}

/// The laser's frame on the simulated robots (at the body origin).
const SCAN_FRAME: &str = "base_scan";

impl RosRobots {
    async fn declare(
        session: &zenoh::Session,
        settings: &cairn_transport::ros::Ros2Settings,
        n: usize,
        counters: &Counters,
        cmds: cairn_transport::Inbox<v1::VelocityCommand>,
    ) -> anyhow::Result<Self> {
        use cairn_ros2::msg::geometry_msgs::Twist;
        use cairn_ros2::qos::Qos;
        use cairn_transport::ros;
        let domain = settings.domain()?;
        let (mut robots, mut nodes) = (Vec::new(), Vec::new());
        for i in 0..n as u32 {
            let ns = settings.namespace_for(i);
            let node = cairn_transport::rosnode::RosNode::new(
                session.clone(),
                domain,
                &ns,
                "cairn_sim_driver",
                counters.clone(),
            )
            .await?;
            let tf_static = node
                .publisher(&settings.tf_topic(i, "tf_static"), Qos::tf_static())
                .await?;
            tf_static
                .put(&ros::tf_message(
                    &settings.base_frame,
                    SCAN_FRAME,
                    cairn_core::geom::Pose2::new(0.0, 0.0, 0.0),
                    0.0,
                ))
                .await?;
            let tx = cmds.clone();
            let seqs = std::sync::Mutex::new(0u64);
            node.subscribe::<Twist, _>(
                &settings.topic(i, "cmd_vel"),
                Qos::ros_default(),
                move |t, _| {
                    let n = {
                        let mut s = seqs.lock().unwrap_or_else(|p| p.into_inner());
                        *s += 1;
                        *s
                    };
                    let header = v1::Header::new(SenderKind::Robot, i, n, 0.0);
                    if let Ok(c) = ros::command_from_twist(i, &t, ROS_CMD_TIMEOUT, header) {
                        tx.push(c);
                    }
                },
            )
            .await?;
            robots.push(RosRobot {
                scan: node
                    .publisher(&settings.topic(i, "scan"), Qos::sensor_data())
                    .await?,
                odom: node
                    .publisher(&settings.topic(i, "odom"), Qos::sensor_data())
                    .await?,
                tf: node
                    .publisher(&settings.tf_topic(i, "tf"), Qos::tf())
                    .await?,
                _tf_static: tf_static,
                last_odom: None,
            });
            nodes.push(node);
        }
        Ok(Self {
            settings: settings.clone(),
            robots,
            _nodes: nodes,
        })
    }

    /// One step's readings, stamped `t` (sim seconds), as the robots' ROS topics. A
    /// localisation fix becomes `map → odom` at the latest odometry (what AMCL publishes).
    async fn publish(&mut self, readings: crate::drivers::Readings, t: f64) {
        use cairn_transport::ros;
        let s = &self.settings;
        let warn = |what: &str, e: cairn_transport::rosnode::RosError| {
            tracing::warn!("publishing {what}: {e}");
        };
        for (i, mut m) in readings.odometry.into_iter().enumerate() {
            let Some(r) = self.robots.get_mut(i) else {
                continue;
            };
            m.header = Some(v1::Header::new(SenderKind::Simulator, 0, 0, t));
            let pose = cairn_transport::wire::pose_from_wire(m.pose.as_ref());
            r.last_odom = Some(pose);
            if let Err(e) = r
                .odom
                .put(&ros::odometry_to_ros(&m, &s.odom_frame, &s.base_frame))
                .await
            {
                warn("odom", e);
            }
            let tf = ros::tf_message(&s.odom_frame, &s.base_frame, pose, t);
            if let Err(e) = r.tf.put(&tf).await {
                warn("tf", e);
            }
        }
        for m in readings.localization {
            let Some(r) = self.robots.get(m.robot as usize) else {
                continue;
            };
            let Some(odom) = r.last_odom else { continue };
            let fix = cairn_transport::wire::pose_from_wire(m.pose.as_ref());
            let tf = ros::tf_message(&s.map_frame, &s.odom_frame, ros::map_to_odom(fix, odom), t);
            if let Err(e) = r.tf.put(&tf).await {
                warn("tf", e);
            }
        }
        for (i, mut m) in readings.scans.into_iter().enumerate() {
            let Some(r) = self.robots.get(i) else {
                continue;
            };
            m.header = Some(v1::Header::new(SenderKind::Simulator, 0, 0, t));
            if let Err(e) = r.scan.put(&ros::scan_to_ros(&m, SCAN_FRAME)).await {
                warn("scan", e);
            }
        }
    }
}

/// Simulation step, seconds.
const DT: f64 = 0.05;
/// How a live run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveOutcome {
    /// `"explored"`, `"max_time"` or `"stopped"`.
    pub ended: String,
    /// Final coverage.
    pub coverage: f64,
    /// Sim seconds.
    pub sim_seconds: f64,
    /// Achieved real-time factor.
    pub rate: f64,
}

async fn put<M: cairn_proto::WireMessage>(link: &Link, key: &str, msg: &M) {
    if let Err(e) = link.put(key, msg).await {
        tracing::warn!("publishing on {key}: {e}");
    }
}

/// Runs the world until it ends (see the module docs) or `shutdown` resolves.
pub async fn run(
    cfg: LiveConfig,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<LiveOutcome> {
    anyhow::ensure!(cfg.robots >= 1, "--robots must be at least 1");
    anyhow::ensure!(
        cfg.rate.is_finite() && cfg.rate > 0.0 && cfg.rate <= 1000.0,
        "--rate must be in (0, 1000]"
    );
    anyhow::ensure!(
        cfg.max_time.is_finite() && cfg.max_time > 0.0,
        "--max-time must be > 0"
    );
    anyhow::ensure!(
        cfg.bound_speed.is_finite() && cfg.bound_speed > 0.0,
        "--bound-speed must be > 0 m/s"
    );
    anyhow::ensure!(
        cfg.scan_rate.is_finite() && cfg.scan_rate > 0.0 && cfg.scan_rate <= 1.0 / DT,
        "scan_rate must be in (0, {}] Hz (got {})",
        1.0 / DT,
        cfg.scan_rate
    );
    let fleet = Fleet::new(&cfg.fleet).context("fleet name")?;
    let loaded = cairn_core::mapio::load_map(&cfg.map, cfg.resolution)
        .with_context(|| format!("loading {}", cfg.map.display()))?;
    let map = loaded.grid;
    let world_cfg = WorldConfig {
        robots: cfg.robots,
        seed: cfg.seed,
        ..cfg.world.clone()
    };
    let mut world = World::new(map.clone(), world_cfg)?;
    let start = world.true_pose(0)?.position();
    let reachable = world.reachable_free_cells(start)?;
    let reachable_cells = reachable.data().iter().filter(|r| **r).count() as u64;
    let n = cfg.robots;
    let mut feed = SensorFeed::new(cfg.seed, n, cfg.scan_rate, DT);
    if cfg.start_pose_only {
        feed = feed.start_only();
    }
    let mut hold = CommandHold::new(n);

    let counters = Counters::default();
    tracing::info!(map = %cfg.map.display(), robots = n, rate = cfg.rate, connect = ?cfg.zenoh.connect, "world starting");
    let session = cairn_transport::open(&cfg.zenoh).await?;
    let link = Link::new(
        session,
        counters.clone(),
        SenderKind::Simulator,
        0,
        cairn_transport::incarnation(),
    );
    let (cmd_tx, mut cmds_rx) = inbox::<v1::VelocityCommand>(4096, "cmd_vel", counters.clone());
    let mut ros = match &cfg.ros2 {
        Some(settings) => {
            let r = RosRobots::declare(link.session(), settings, n, &counters, cmd_tx).await?;
            tracing::info!(robots = n, "serving the robots as ROS 2 drivers");
            Some(r)
        }
        None => {
            link.subscribe(
                &keys::all_robots(&fleet, RobotTopic::CmdVel),
                cmd_tx,
                |r: Received<v1::VelocityCommand>| r.msg,
            )
            .await?;
            None
        }
    };
    // The world is also the run's evaluator: it counts the coordinator's rounds for the report.
    let (round_tx, mut rounds_rx) = inbox::<(u64, u64)>(1024, "assignment", counters.clone());
    link.subscribe(
        &keys::assignment(&fleet),
        round_tx,
        |r: Received<v1::Assignment>| (r.msg.epoch, r.msg.round),
    )
    .await?;
    let mut rounds = std::collections::BTreeSet::new();
    let key = |i: usize, t| keys::robot(&fleet, i as u32, t);
    let odom_keys: Vec<String> = (0..n).map(|i| key(i, RobotTopic::Odom)).collect();
    let scan_keys: Vec<String> = (0..n).map(|i| key(i, RobotTopic::Scan)).collect();
    let loc_keys: Vec<String> = (0..n).map(|i| key(i, RobotTopic::Localization)).collect();
    let truth_key = keys::sim_truth(&fleet);

    let mut coverage = 0.0;
    let wall_start = Instant::now();
    let step_wall = Duration::from_secs_f64(DT / cfg.rate);
    let mut ticker = tokio::time::interval(step_wall);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut ended = "max_time";
    let last_step = (cfg.max_time / DT).ceil() as u64;
    let check_every = (1.0 / DT).round() as u64;
    tokio::pin!(shutdown);
    let mut k: u64 = 0;
    let mut end_k: u64 = 0;
    let mut settle_until: Option<f64> = None;
    loop {
        tokio::select! {
            biased;
            () = &mut shutdown => {
                if settle_until.is_none() {
                    ended = "stopped";
                    end_k = k;
                }
                break;
            }
            _ = ticker.tick() => {}
        }
        let t = k as f64 * DT;
        while let Ok(r) = rounds_rx.try_recv() {
            rounds.insert(r);
        }
        while let Ok(c) = cmds_rx.try_recv() {
            if hold.command(t, &c).is_err() {
                link.reject(
                    cairn_proto::MessageKind::VelocityCommand,
                    "cmd_vel",
                    cairn_proto::RejectReason::OutOfRange,
                    "unknown robot",
                );
            }
        }
        let cmds = if settle_until.is_none() {
            hold.current(t)
        } else {
            vec![world::VelocityCommand::STOP; n]
        };
        let quiet = settle_until.is_some_and(|u| t >= u - cfg.settle / 2.0);
        let readings = feed.read(&mut world, k, !quiet)?;
        match ros.as_mut() {
            Some(ros) => ros.publish(readings, t).await,
            None => {
                for (i, mut m) in readings.odometry.into_iter().enumerate() {
                    m.header = Some(link.header(&odom_keys[i], t));
                    put(&link, &odom_keys[i], &m).await;
                }
                for mut m in readings.localization {
                    let Some(key) = loc_keys.get(m.robot as usize) else {
                        continue;
                    };
                    m.header = Some(link.header(key, t));
                    put(&link, key, &m).await;
                }
                for (i, mut m) in readings.scans.into_iter().enumerate() {
                    m.header = Some(link.header(&scan_keys[i], t));
                    put(&link, &scan_keys[i], &m).await;
                }
            }
        }
        if k.is_multiple_of(check_every) {
            coverage = world.coverage(&reachable)?.fraction;
        }
        if k.is_multiple_of(2) {
            let robots = (0..n)
                .map(|i| {
                    let s = world.state(i)?;
                    Ok(v1::RobotTruth {
                        robot: i as u32,
                        pose: Some(pose_to_wire(s.true_pose)),
                        v: s.velocity.v,
                        w: s.velocity.w,
                        alive: true,
                    })
                })
                .collect::<Result<Vec<_>, world::WorldError>>()?;
            let truth = v1::GroundTruth {
                header: Some(link.header(&truth_key, t)),
                sim_time: t,
                robots,
                coverage: coverage.clamp(0.0, 1.0),
                reachable_cells,
            };
            put(&link, &truth_key, &truth).await;
        }
        match settle_until {
            Some(until) if t >= until => break,
            Some(_) => {}
            None => {
                let done = if coverage >= cfg.end_coverage && t >= cfg.min_time {
                    ended = "explored";
                    true
                } else {
                    k >= last_step
                };
                if done {
                    end_k = k;
                    if cfg.settle <= 0.0 {
                        break;
                    }
                    // Hold the robots still but keep the sensors and the clock going, so the
                    // agents publish what they have and finish syncing before the end.
                    settle_until = Some(t + cfg.settle);
                    tracing::info!(sim_time = t, settle = cfg.settle, "run over: settling");
                }
            }
        }
        world.step(DT, &cmds)?;
        k += 1;
        if k.is_multiple_of(check_every * 10) {
            let wall = wall_start.elapsed().as_secs_f64();
            tracing::info!(
                sim_time = t, coverage, rate = t / wall.max(1e-9),
                counters = ?counters.snapshot(), "world status"
            );
        }
    }
    let sim_seconds = end_k as f64 * DT;
    let wall = wall_start.elapsed().as_secs_f64();
    let coverage = world.coverage(&reachable)?.fraction;
    tracing::info!(
        ended,
        sim_seconds,
        coverage,
        rate = sim_seconds / wall.max(1e-9),
        "world done"
    );
    if let Some(out) = &cfg.out {
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let mut rec = runner::record(
            &world,
            &map,
            &reachable,
            &RunMeta {
                strategy: cfg.label.clone(),
                seed: cfg.seed,
                rounds: rounds.len() as u64,
                ended: ended.to_owned(),
                end_time: sim_seconds,
                sample_interval: 1.0,
                max_speed: Some(cfg.bound_speed.min(cfg.world.vehicle.max_v)),
                // The live world does not see the agents' goals.
                max_stall: None,
            },
        )?;
        rec.record.summary.wall_seconds = wall;
        // Which localisation the world served. The agents' estimates do not reach this
        // process, so their ATE and map accuracy are lockstep figures only.
        rec.record.summary.localization =
            if cfg.start_pose_only { "slam" } else { "truth" }.to_owned();
        let bench_cfg = crate::bench::BenchConfig {
            resolution: cfg.resolution,
            robots: n,
            strategies: vec![
                cfg.label
                    .parse()
                    .unwrap_or(cairn_coordinator::logic::Strategy::Hungarian),
            ],
            seeds: vec![cfg.seed],
            max_time: cfg.max_time,
            threads: 1,
            command: std::env::args().collect::<Vec<_>>().join(" "),
            ..crate::bench::BenchConfig::new(cfg.map.clone(), out.clone())
        };
        crate::bench::write_outputs(&bench_cfg, &map, std::slice::from_ref(&rec))?;
    }
    if let Err(e) = link.session().close().await {
        tracing::warn!("closing the zenoh session: {e}");
    }
    Ok(LiveOutcome {
        ended: ended.to_owned(),
        coverage,
        sim_seconds,
        rate: sim_seconds / wall.max(1e-9),
    })
}
