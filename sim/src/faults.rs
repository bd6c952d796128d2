//! `cairn-sim faults`: the live system (real processes over zenoh on loopback) under a fault
//! plan ([`cairn_faults::FaultPlan`]), ending in a verdict.
//!
//! This process hosts the zenoh router (so killing the coordinator does not take the network
//! down with it: in the field the router runs on a base station or in every robot's peer mesh),
//! and starts `cairn-coordinator run`, one `cairn-agent` per robot and `cairn-sim world` as
//! clients. The daemons get `--fault-plan` (their fault layer applies the plan's `[network]` to
//! received radio traffic on the world's clock) and `--metrics-out`. On the world's clock it
//! then kills (SIGKILL) and restarts processes as the plan says and plays the hostile publishers,
//! while an observer session (not subject to faults: it is the referee) records assignments,
//! digests, liveliness and the ground truth. When the world ends it pulls every live agent's
//! whole map through `map/pull`, stops everyone with SIGINT, reads their metrics and writes
//! `DIR/verdict.json` (see [`Verdict`]), next to the world's report and every process's log.
//! Exit code 0 only if every expectation of the plan passed.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use cairn_core::occupancy::{CellThresholds, OccupancyMap};
use cairn_faults::net::Endpoint;
use cairn_faults::{Attack, FaultPlan};
use cairn_proto::keys::{self, Fleet, Key, RobotTopic};
use cairn_proto::v1::{self, SenderKind};
use cairn_proto::{MessageKind, WireMessage};
use cairn_transport::{Counters, Link, Presence, Received, ZenohSettings, inbox, wire};
use rand::{Rng, SeedableRng};
use serde::Serialize;
use zenoh::query::ConsolidationMode;

use crate::demo::{Proc, coverage_bar, find_bin, finish, free_port, interrupt, spawn};

/// Settings of a fault-injection run beyond the plan.
#[derive(Debug, Clone)]
pub struct FaultsConfig {
    /// The plan file.
    pub plan: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Folder holding `cairn-agent` and `cairn-coordinator` (default: next to this executable).
    pub bin_dir: Option<PathBuf>,
    /// Wall-clock limit, seconds.
    pub wall_limit: f64,
    /// Progress bar on stderr.
    pub progress: bool,
}

/// One expectation of the plan and how it came out.
#[derive(Debug, Clone, Serialize)]
pub struct Expectation {
    /// The plan's key, e.g. `min_coverage`.
    pub name: String,
    /// What the plan asked for.
    pub expected: serde_json::Value,
    /// What the run measured (`null`: not measurable, which fails).
    pub actual: serde_json::Value,
    /// Whether it held.
    pub pass: bool,
}

/// Hostile traffic sent and counted.
#[derive(Debug, Clone, Default, Serialize)]
pub struct HostileReport {
    /// Messages sent, by attack.
    pub sent: BTreeMap<String, u64>,
    /// Attacks skipped because nothing suitable had been seen on the key yet (or, for
    /// `spoofed`, because the key names no robot).
    pub skipped: BTreeMap<String, u64>,
    /// For each process that subscribes to an attacked key: hostile messages it should have
    /// rejected, and the rejections of those message kinds it counted.
    pub per_process: BTreeMap<String, HostileCount>,
}

/// See [`HostileReport::per_process`].
#[derive(Debug, Clone, Default, Serialize)]
pub struct HostileCount {
    /// Hostile messages on keys the process subscribes to.
    pub expected: u64,
    /// Its `rejected.<kind>.*` counters for those kinds.
    pub counted: u64,
}

/// `DIR/verdict.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// The plan's name.
    pub plan: String,
    /// Final coverage of the reachable free cells.
    pub coverage: f64,
    /// Sim seconds to 99 % coverage (`null`: never).
    pub t99: Option<f64>,
    /// Sim seconds the run lasted.
    pub sim_seconds: f64,
    /// Rounds in which two robots received the same target although the round had at least as
    /// many distinct targets as assigned robots (while a coordinator was up).
    pub double_assignments: u64,
    /// Assignment rounds the observer saw.
    pub rounds_seen: u64,
    /// Fraction of the cells known to any live agent on which every live agent's merged map
    /// agrees (free / occupied / unknown), pulled through `map/pull` when the world ended.
    pub map_agreement: Option<f64>,
    /// Cells compared for `map_agreement`.
    pub map_cells: u64,
    /// Per process (`coordinator`, `agent-2`, `agent-2.r1` for its first restart, …): the
    /// `rejected.<reason>` counters at its clean shutdown.
    pub rejected_inputs: BTreeMap<String, BTreeMap<String, u64>>,
    /// Processes that exited abnormally or logged a panic, not counting the plan's kills.
    pub crashes: Vec<String>,
    /// For each killed robot: sim seconds from its death to the first round that no longer
    /// assigns it (its target released for the others); `null` if no such round came.
    pub reassign_latency_s: BTreeMap<String, Option<f64>>,
    /// For each partition that healed: sim seconds from the heal until every live agent held
    /// every tile version its live peers had published at the heal (`null`: never).
    pub heal_sync_s: Vec<Option<f64>>,
    /// Hostile traffic.
    pub hostile: HostileReport,
    /// The plan's expectations.
    pub expectations: Vec<Expectation>,
    /// Whether every expectation passed.
    pub pass: bool,
    /// Wall seconds.
    pub wall_seconds: f64,
}

/// Who subscribes to a key's messages (for counting hostile input): the agent of robot `k` for
/// its own sensor keys, every agent for the fleet's shared keys, the coordinator for bids.
fn subscribers(key: &Key, robots: u32) -> Result<Vec<String>, String> {
    let agents = || {
        (0..robots)
            .map(|i| format!("agent-{i}"))
            .collect::<Vec<_>>()
    };
    match key {
        Key::Robot { robot, topic, .. } => match topic {
            RobotTopic::Odom | RobotTopic::Scan | RobotTopic::Localization => {
                Ok(vec![format!("agent-{robot}")])
            }
            RobotTopic::Pose
            | RobotTopic::Intent
            | RobotTopic::MapTiles
            | RobotTopic::MapDigest => Ok(agents()),
            RobotTopic::Bid => Ok(vec!["coordinator".into()]),
            RobotTopic::CmdVel | RobotTopic::Status | RobotTopic::MapPull => Err(format!(
                "no process that keeps metrics subscribes to {} (choose a key the agents or \
                 the coordinator read)",
                topic.suffix()
            )),
        },
        Key::Assignment { .. } => Ok(agents()),
        _ => Err("not a key that carries messages".into()),
    }
}

/// A real message of `kind` from `bytes`, changed by `f`, encoded again without validation.
fn mutate(kind: MessageKind, bytes: &[u8], f: &dyn Fn(&mut v1::Header)) -> Option<Vec<u8>> {
    fn go<M: WireMessage>(
        bytes: &[u8],
        f: &dyn Fn(&mut v1::Header),
        h: fn(&mut M) -> &mut Option<v1::Header>,
    ) -> Option<Vec<u8>> {
        let mut m = M::decode(bytes).ok()?;
        f(h(&mut m).get_or_insert_with(Default::default));
        Some(m.encode_to_vec())
    }
    match kind {
        MessageKind::Odometry => go::<v1::Odometry>(bytes, f, |m| &mut m.header),
        MessageKind::LaserScan => go::<v1::LaserScan>(bytes, f, |m| &mut m.header),
        MessageKind::PoseEstimate => go::<v1::PoseEstimate>(bytes, f, |m| &mut m.header),
        MessageKind::BidReport => go::<v1::BidReport>(bytes, f, |m| &mut m.header),
        MessageKind::Intent => go::<v1::Intent>(bytes, f, |m| &mut m.header),
        MessageKind::TileDelta => go::<v1::TileDelta>(bytes, f, |m| &mut m.header),
        MessageKind::MapDigest => go::<v1::MapDigest>(bytes, f, |m| &mut m.header),
        MessageKind::Assignment => go::<v1::Assignment>(bytes, f, |m| &mut m.header),
        _ => None,
    }
}

/// The hostile publishers of a plan.
struct Hostiles {
    entries: Vec<HostileEntry>,
    /// Raw bytes last seen per key (for replays and mutations), filled by the observer.
    seen: Arc<Mutex<BTreeMap<String, Vec<u8>>>>,
    rng: rand_chacha::ChaCha8Rng,
    report: HostileReport,
    /// Hostile messages per (process, kind) it should reject.
    expected: BTreeMap<(String, MessageKind), u64>,
}

struct HostileEntry {
    spec: cairn_faults::Hostile,
    key: String,
    parsed: Key,
    kind: MessageKind,
    subscribers: Vec<String>,
    sent: u64,
}

impl Hostiles {
    fn new(plan: &FaultPlan, fleet: &Fleet) -> anyhow::Result<Self> {
        let mut entries = Vec::new();
        for (i, h) in plan.hostile.iter().enumerate() {
            let key = format!("{}/{fleet}/{}", keys::ROOT, h.key);
            let parsed = keys::parse(&key)
                .map_err(|e| anyhow::anyhow!("hostile[{i}].key {:?}: {e}", h.key))?;
            if parsed.robot().is_some_and(|r| r >= plan.run.robots) {
                bail!("hostile[{i}].key names a robot outside the fleet");
            }
            let kind = parsed.payloads()[0];
            let subscribers = subscribers(&parsed, plan.run.robots)
                .map_err(|e| anyhow::anyhow!("hostile[{i}].key {:?}: {e}", h.key))?;
            entries.push(HostileEntry {
                spec: h.clone(),
                key,
                parsed,
                kind,
                subscribers,
                sent: 0,
            });
        }
        Ok(Self {
            entries,
            seen: Arc::default(),
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(plan.run.seed ^ 0x4057_11e5),
            report: HostileReport::default(),
            expected: BTreeMap::new(),
        })
    }

    /// Publishes what is due at sim time `t`.
    async fn play(&mut self, session: &zenoh::Session, t: f64, robots: u32) {
        for ei in 0..self.entries.len() {
            loop {
                let e = &self.entries[ei];
                let due = e.spec.start + e.sent as f64 / e.spec.rate;
                if t < due || due >= e.spec.end {
                    break;
                }
                let attack = e.spec.attacks[(e.sent as usize) % e.spec.attacks.len()];
                self.entries[ei].sent += 1;
                let (key, bytes) = match self.build(ei, attack, robots) {
                    Some(kb) => kb,
                    None => {
                        *self.report.skipped.entry(attack.to_string()).or_insert(0) += 1;
                        continue;
                    }
                };
                // Blocking congestion control: a hostile message the router dropped under load
                // (the oversized ones are megabytes) would not be an attack that was made.
                let put = session
                    .put(&key, bytes)
                    .congestion_control(zenoh::qos::CongestionControl::Block);
                if let Err(e) = put.await {
                    tracing::warn!("hostile publish on {key} failed: {e}");
                    continue;
                }
                *self.report.sent.entry(attack.to_string()).or_insert(0) += 1;
                let e = &self.entries[ei];
                // A replay of robot k's own message on its own key reaches agent k too; it
                // refuses it as a message claiming to come from itself, so it counts there as well.
                for s in &e.subscribers {
                    *self.expected.entry((s.clone(), e.kind)).or_insert(0) += 1;
                }
            }
        }
    }

    /// The (key, payload) of one hostile message, or `None` if nothing suitable exists yet.
    fn build(&mut self, ei: usize, attack: Attack, robots: u32) -> Option<(String, Vec<u8>)> {
        let e = &self.entries[ei];
        let key = e.key.clone();
        let seen = self.seen.lock().unwrap_or_else(|p| p.into_inner());
        let captured = seen.get(&key).cloned();
        let bytes = match attack {
            Attack::Garbage => {
                let n = self.rng.random_range(1..512);
                // A leading 0xff byte is never a valid protobuf tag, so this cannot parse.
                let mut b: Vec<u8> = (0..n).map(|_| self.rng.random()).collect();
                b[0] = 0xff;
                b
            }
            Attack::Oversized => vec![0u8; e.kind.max_payload() + 1],
            Attack::Replay => captured?,
            Attack::NonFinite => mutate(e.kind, &captured?, &|h| h.stamp = f64::NAN)?,
            Attack::BadVersion => mutate(e.kind, &captured?, &|h| h.protocol_version = 9999)?,
            Attack::OutOfRange => mutate(e.kind, &captured?, &|h| h.stamp = -1.0)?,
            Attack::Spoofed => {
                // Another robot's real message on this robot's key.
                let Key::Robot {
                    robot,
                    topic,
                    fleet,
                } = &e.parsed
                else {
                    return None;
                };
                (0..robots)
                    .filter(|r| r != robot)
                    .find_map(|r| seen.get(&keys::robot(fleet, r, *topic)).cloned())?
            }
        };
        Some((key, bytes))
    }

    fn observed_keys(&self, fleet: &Fleet) -> BTreeSet<String> {
        let mut ks = BTreeSet::new();
        for e in &self.entries {
            match &e.parsed {
                Key::Robot { topic, .. } => {
                    ks.insert(keys::all_robots(fleet, *topic));
                }
                _ => {
                    ks.insert(e.key.clone());
                }
            }
        }
        ks
    }
}

/// A process the runner manages.
struct Managed {
    /// `coordinator` or `agent-<i>`.
    base: String,
    endpoint: Endpoint,
    program: PathBuf,
    args: Vec<String>,
    /// Current incarnation (0 = first start).
    incarnation: u32,
    proc: Option<Proc>,
    /// Names of every incarnation started (for logs and metrics).
    names: Vec<String>,
}

impl Managed {
    fn name(&self) -> String {
        if self.incarnation == 0 {
            self.base.clone()
        } else {
            format!("{}.r{}", self.base, self.incarnation)
        }
    }

    fn start(&mut self, out: &Path, logs: &Path) -> anyhow::Result<()> {
        let name = self.name();
        let mut args = self.args.clone();
        args.push("--metrics-out".into());
        args.push(
            out.join("metrics")
                .join(format!("{name}.json"))
                .display()
                .to_string(),
        );
        self.proc = Some(spawn(&name, &self.program, &args, logs)?);
        self.names.push(name);
        Ok(())
    }
}

#[derive(Default)]
struct Observed {
    double_assignments: u64,
    rounds: u64,
    /// (stamp, robots assigned) of every round seen.
    rounds_log: Vec<(f64, BTreeSet<u32>)>,
    /// Latest digest per holder and the sim time it arrived.
    digests: BTreeMap<u32, (f64, v1::MapDigest)>,
    /// Every digest after a heal: (arrival sim time, digest).
    digest_log: Vec<(f64, v1::MapDigest)>,
}

enum Event {
    Assignment(v1::Assignment),
    Digest(v1::MapDigest),
}

/// Runs a plan; see the module docs. Returns the verdict (also written to `DIR/verdict.json`).
pub async fn run(cfg: FaultsConfig) -> anyhow::Result<Verdict> {
    let plan = FaultPlan::load(&cfg.plan)?;
    let map = plan.run.map.clone().ok_or_else(|| {
        anyhow::anyhow!("{}: the plan needs run.map (the world)", cfg.plan.display())
    })?;
    let loaded = cairn_core::mapio::load_map(&map, plan.run.resolution)
        .with_context(|| format!("loading {}", map.display()))?;
    let resolution = loaded.grid.resolution();
    let robots = plan.run.robots;
    let exe = std::env::current_exe().context("locating cairn-sim")?;
    let bin_dir = match &cfg.bin_dir {
        Some(d) => d.clone(),
        None => exe.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    let coordinator_bin = find_bin(&bin_dir, "cairn-coordinator")?;
    let agent_bin = find_bin(&bin_dir, "cairn-agent")?;
    let logs = cfg.out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    std::fs::create_dir_all(cfg.out.join("metrics"))?;
    for f in ["report.json", "verdict.json"] {
        let _ = std::fs::remove_file(cfg.out.join(f));
    }

    let port = free_port()?;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let fleet_name = format!("faults{}", std::process::id() % 100_000);
    let fleet = Fleet::new(&fleet_name)?;
    let mut hostiles = Hostiles::new(&plan, &fleet)?;

    // The router lives here, with the referee's session.
    let counters = Counters::default();
    let session = cairn_transport::open(&ZenohSettings::router(endpoint.clone())).await?;
    let link = Link::new(session, counters.clone(), SenderKind::Tool, 0, 1);
    let (truth_tx, mut truth_rx) = inbox::<v1::GroundTruth>(1024, "truth", counters.clone());
    link.subscribe(
        &keys::sim_truth(&fleet),
        truth_tx,
        |r: Received<v1::GroundTruth>| r.msg,
    )
    .await?;
    let (ev_tx, mut ev_rx) = inbox::<Event>(65_536, "events", counters.clone());
    link.subscribe(
        &keys::assignment(&fleet),
        ev_tx.clone(),
        |r: Received<v1::Assignment>| Event::Assignment(r.msg),
    )
    .await?;
    link.subscribe(
        &keys::all_robots(&fleet, RobotTopic::MapDigest),
        ev_tx,
        |r: Received<v1::MapDigest>| Event::Digest(r.msg),
    )
    .await?;
    let (alive_tx, mut alive_rx) = inbox::<Presence>(1024, "alive", counters.clone());
    link.watch_liveliness(&keys::all_robots_alive(&fleet), alive_tx)
        .await?;
    for k in hostiles.observed_keys(&fleet) {
        let seen = hostiles.seen.clone();
        link.session()
            .declare_subscriber(&k)
            .allowed_origin(zenoh::sample::Locality::Remote)
            .callback(move |s| {
                let bytes = s.payload().to_bytes().into_owned();
                seen.lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .insert(s.key_expr().as_str().to_owned(), bytes);
            })
            .background()
            .await
            .map_err(|e| anyhow::anyhow!("observing {k}: {e}"))?;
    }

    let plan_arg = cfg.plan.display().to_string();
    let mut managed: Vec<Managed> = Vec::new();
    managed.push(Managed {
        base: "coordinator".into(),
        endpoint: Endpoint::Coordinator,
        program: coordinator_bin,
        args: vec![
            "run".into(),
            "--connect".into(),
            endpoint.clone(),
            "--fleet".into(),
            fleet_name.clone(),
            "--clock".into(),
            "sim".into(),
            "--strategy".into(),
            plan.run.strategy.clone(),
            "--fault-plan".into(),
            plan_arg.clone(),
        ],
        incarnation: 0,
        proc: None,
        names: Vec::new(),
    });
    let agent_toml = cfg.out.join("agent.toml");
    std::fs::write(
        &agent_toml,
        format!(
            "# Written by cairn-sim faults: the agents' settings for this run.\nfleet = \"{fleet_name}\"\n\n[zenoh]\nconnect = [\"{endpoint}\"]\n\n[agent]\nresolution = {resolution}\n"
        ),
    )?;
    for i in 0..robots {
        managed.push(Managed {
            base: format!("agent-{i}"),
            endpoint: Endpoint::Robot(i),
            program: agent_bin.clone(),
            args: vec![
                "--robot-id".into(),
                i.to_string(),
                "--config".into(),
                agent_toml.display().to_string(),
                "--fault-plan".into(),
                plan_arg.clone(),
            ],
            incarnation: 0,
            proc: None,
            names: Vec::new(),
        });
    }
    let started = Instant::now();
    for m in managed.iter_mut() {
        m.start(&cfg.out, &logs)?;
    }
    let mut world_args: Vec<String> = vec![
        "world".into(),
        "--map".into(),
        map.display().to_string(),
        "--robots".into(),
        robots.to_string(),
        "--connect".into(),
        endpoint.clone(),
        "--fleet".into(),
        fleet_name.clone(),
        "--rate".into(),
        plan.run.rate.to_string(),
        "--max-time".into(),
        plan.run.max_time.to_string(),
        "--end-coverage".into(),
        plan.run.end_coverage.to_string(),
        "--min-time".into(),
        plan.observed_until().to_string(),
        // Robots held still for 6 sim s at the end, the last 3 with the lasers off, so map
        // agreement is measured on what the agents have published and synced (a digest period
        // and a pull included), not on the last scans still in flight.
        "--settle".into(),
        "6".into(),
        "--seed".into(),
        plan.run.seed.to_string(),
        "--label".into(),
        plan.name.clone(),
        "--out".into(),
        cfg.out.display().to_string(),
    ];
    if let Some(r) = plan.run.resolution {
        world_args.extend(["--resolution".into(), r.to_string()]);
    }
    let mut world = spawn("world", &exe, &world_args, &logs)?;

    // Kills and restarts, in time order: (time, index into managed, restart?).
    let mut schedule: Vec<(f64, usize, bool)> = Vec::new();
    for k in &plan.kill {
        let Some(mi) = managed.iter().position(|m| m.endpoint == k.target) else {
            continue;
        };
        schedule.push((k.at, mi, false));
        if let Some(d) = k.restart_after {
            schedule.push((k.at + d, mi, true));
        }
    }
    schedule.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut next_event = 0;
    let mut killed_at: BTreeMap<String, f64> = BTreeMap::new();
    let mut deaths: Vec<(u32, f64)> = Vec::new();

    let bar = coverage_bar(cfg.progress);
    let mut obs = Observed::default();
    let mut alive: BTreeSet<String> = BTreeSet::new();
    let (mut sim_time, mut coverage) = (0.0_f64, 0.0_f64);
    let mut crashes: Vec<String> = Vec::new();
    let mut failure: Option<String> = None;
    let wall_limit = Duration::from_secs_f64(cfg.wall_limit);
    let mut poll = tokio::time::interval(Duration::from_millis(50));
    let world_status = loop {
        tokio::select! {
            status = world.child.wait() => break Some(status),
            _ = poll.tick() => {}
        }
        while let Ok(t) = truth_rx.try_recv() {
            if t.sim_time >= sim_time {
                sim_time = t.sim_time;
                coverage = t.coverage;
            }
        }
        while let Ok(ev) = ev_rx.try_recv() {
            match ev {
                Event::Assignment(a) => {
                    obs.rounds += 1;
                    let mut ids = BTreeSet::new();
                    let dup = a.entries.iter().any(|e| !ids.insert(e.target_id));
                    if dup && a.targets as usize >= a.entries.len() {
                        obs.double_assignments += 1;
                        tracing::warn!(
                            epoch = a.epoch,
                            round = a.round,
                            "double assignment with enough targets"
                        );
                    }
                    let stamp = a.header.as_ref().map_or(sim_time, |h| h.stamp);
                    obs.rounds_log
                        .push((stamp, a.entries.iter().map(|e| e.robot).collect()));
                }
                Event::Digest(d) => {
                    obs.digests.insert(d.holder, (sim_time, d.clone()));
                    obs.digest_log.push((sim_time, d));
                }
            }
        }
        while let Ok(p) = alive_rx.try_recv() {
            if p.alive {
                alive.insert(p.key);
            } else {
                alive.remove(&p.key);
            }
        }
        // The plan's kills and restarts.
        while next_event < schedule.len() && schedule[next_event].0 <= sim_time {
            let (at, mi, restart) = schedule[next_event];
            next_event += 1;
            let m = &mut managed[mi];
            if restart {
                m.incarnation += 1;
                tracing::info!(process = %m.name(), at, "restarting");
                m.start(&cfg.out, &logs)?;
            } else if let Some(p) = m.proc.as_mut() {
                tracing::info!(process = %p.name, at, "killing (SIGKILL)");
                let _ = p.child.start_kill();
                let _ = p.child.wait().await;
                killed_at.insert(p.name.clone(), at);
                if let Endpoint::Robot(r) = m.endpoint {
                    deaths.push((r, at));
                }
                m.proc = None;
            }
        }
        hostiles.play(link.session(), sim_time, robots).await;
        for m in managed.iter_mut() {
            if let Some(p) = m.proc.as_mut()
                && let Ok(Some(status)) = p.child.try_wait()
            {
                crashes.push(format!("{} exited early with {status}", p.name));
                m.proc = None;
            }
        }
        bar.set_position((coverage * 1000.0) as u64);
        bar.set_message(format!(
            "sim {sim_time:.0} s, robots alive {}/{robots}, rounds {}",
            alive.len(),
            obs.rounds
        ));
        if started.elapsed() > wall_limit {
            failure = Some(format!(
                "wall-clock limit of {:.0} s reached",
                cfg.wall_limit
            ));
            break None;
        }
    };
    bar.finish_and_clear();
    match world_status {
        Some(Ok(s)) if s.success() => {}
        Some(Ok(s)) => crashes.push(format!("world exited with {s}")),
        Some(Err(e)) => crashes.push(format!("world: {e}")),
        None => {
            interrupt(&world);
            if let Some(f) = finish(&mut world, Duration::from_secs(10)).await {
                crashes.push(f);
            }
        }
    }

    // Every live agent's whole map, while they are still up.
    let live_agents: Vec<u32> = managed
        .iter()
        .filter(|m| m.proc.is_some())
        .filter_map(|m| match m.endpoint {
            Endpoint::Robot(r) => Some(r),
            Endpoint::Coordinator => None,
        })
        .collect();
    let (map_agreement, map_cells) =
        agreement(&link, &fleet, &live_agents, &obs.digests, resolution).await;

    for m in &managed {
        if let Some(p) = &m.proc {
            interrupt(p);
        }
    }
    for m in managed.iter_mut() {
        if let Some(p) = m.proc.as_mut()
            && let Some(f) = finish(p, Duration::from_secs(10)).await
        {
            crashes.push(f);
        }
    }
    let _ = link.session().close().await;
    let wall_seconds = started.elapsed().as_secs_f64();

    // Panics in any log count as crashes, even in a task that did not bring its process down.
    let mut all_names: Vec<String> = managed.iter().flat_map(|m| m.names.clone()).collect();
    all_names.push("world".into());
    for name in &all_names {
        let log = std::fs::read_to_string(logs.join(format!("{name}.log"))).unwrap_or_default();
        if log.contains("panicked at") {
            crashes.push(format!("{name} panicked (see logs/{name}.log)"));
        }
    }

    let mut rejected_inputs: BTreeMap<String, BTreeMap<String, u64>> = BTreeMap::new();
    let mut metrics: BTreeMap<String, BTreeMap<String, u64>> = BTreeMap::new();
    for name in managed.iter().flat_map(|m| m.names.clone()) {
        let path = cfg.out.join("metrics").join(format!("{name}.json"));
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue; // killed: no clean shutdown, no metrics
        };
        let m: BTreeMap<String, u64> =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        let by_reason: BTreeMap<String, u64> = m
            .iter()
            .filter_map(|(k, v)| {
                let r = k.strip_prefix("rejected.")?;
                (!r.contains('.')).then(|| (r.to_owned(), *v))
            })
            .collect();
        rejected_inputs.insert(name.clone(), by_reason);
        metrics.insert(name, m);
    }
    // Hostile messages each process should have rejected vs what it counted. Processes that
    // were killed and restarted are counted over their surviving incarnations only.
    for ((base, kind), expected) in &hostiles.expected {
        let counted: u64 = managed
            .iter()
            .filter(|m| &m.base == base)
            .flat_map(|m| m.names.iter())
            .filter_map(|n| metrics.get(n))
            .map(|m| {
                let prefix = format!("rejected.{}.", kind.name());
                m.range(prefix.clone()..)
                    .take_while(|(k, _)| k.starts_with(&prefix))
                    .map(|(_, v)| v)
                    .sum::<u64>()
            })
            .sum();
        let c = hostiles.report.per_process.entry(base.clone()).or_default();
        c.expected += expected;
        c.counted += counted;
    }

    let reassign_latency_s: BTreeMap<String, Option<f64>> = deaths
        .iter()
        .map(|&(r, at)| {
            let lat = obs
                .rounds_log
                .iter()
                .find(|(stamp, assigned)| *stamp >= at && !assigned.contains(&r))
                .map(|(stamp, _)| stamp - at);
            (format!("robot{r}"), lat)
        })
        .collect();
    let heal_sync_s: Vec<Option<f64>> = plan
        .network
        .partitions
        .iter()
        .filter(|p| p.end < sim_time)
        .map(|p| heal_sync(p.end, &obs.digest_log, &deaths, &plan))
        .collect();

    let report_path = cfg.out.join("report.json");
    let summary: Option<crate::report::RunSummary> = std::fs::read_to_string(&report_path)
        .ok()
        .and_then(|t| serde_json::from_str::<Vec<crate::report::RunSummary>>(&t).ok())
        .and_then(|v| v.into_iter().next());
    if summary.is_none() {
        failure.get_or_insert(format!(
            "{} is missing or unreadable",
            report_path.display()
        ));
    }
    let (coverage, t99, sim_seconds) = summary.as_ref().map_or((coverage, None, sim_time), |s| {
        (s.coverage, s.t99, s.sim_seconds)
    });

    let mut verdict = Verdict {
        plan: plan.name.clone(),
        coverage,
        t99,
        sim_seconds,
        double_assignments: obs.double_assignments,
        rounds_seen: obs.rounds,
        map_agreement,
        map_cells,
        rejected_inputs,
        crashes,
        reassign_latency_s,
        heal_sync_s,
        hostile: hostiles.report.clone(),
        expectations: Vec::new(),
        pass: false,
        wall_seconds,
    };
    verdict.expectations = evaluate(&plan, &verdict);
    if let Some(f) = &failure {
        verdict.expectations.push(Expectation {
            name: "run_completed".into(),
            expected: true.into(),
            actual: f.clone().into(),
            pass: false,
        });
    }
    verdict.pass = verdict.expectations.iter().all(|e| e.pass);
    let path = cfg.out.join("verdict.json");
    std::fs::write(&path, serde_json::to_string_pretty(&verdict)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(verdict)
}

/// Seconds after `heal` until every live agent's digest covers every version its live peers
/// had published in their first digest after the heal.
fn heal_sync(
    heal: f64,
    log: &[(f64, v1::MapDigest)],
    deaths: &[(u32, f64)],
    plan: &FaultPlan,
) -> Option<f64> {
    let live = |r: u32, t: f64| {
        !deaths.iter().any(|&(d, at)| {
            d == r
                && at <= t
                && plan
                    .kill
                    .iter()
                    .find(|k| k.target == Endpoint::Robot(r) && k.at == at)
                    .and_then(|k| k.restart_after)
                    .is_none_or(|ra| at + ra > t)
        })
    };
    let robots: Vec<u32> = (0..plan.run.robots).filter(|&r| live(r, heal)).collect();
    // Each owner's own layer at its first digest after the heal.
    let mut reference: BTreeMap<u32, Vec<(i32, i32, u64)>> = BTreeMap::new();
    let mut latest: BTreeMap<u32, BTreeMap<(u32, i32, i32), u64>> = BTreeMap::new();
    for (t, d) in log.iter().filter(|(t, _)| *t >= heal) {
        let held: BTreeMap<(u32, i32, i32), u64> = d
            .tiles
            .iter()
            .map(|e| ((e.layer, e.tile_x, e.tile_y), e.version))
            .collect();
        reference.entry(d.holder).or_insert_with(|| {
            d.tiles
                .iter()
                .filter(|e| e.layer == d.holder)
                .map(|e| (e.tile_x, e.tile_y, e.version))
                .collect()
        });
        latest.insert(d.holder, held);
        if !robots.iter().all(|r| reference.contains_key(r)) {
            continue;
        }
        let synced = robots.iter().all(|&a| {
            let Some(held) = latest.get(&a) else {
                return false;
            };
            robots.iter().filter(|&&o| o != a).all(|o| {
                reference[o]
                    .iter()
                    .all(|&(x, y, v)| held.get(&(*o, x, y)).is_some_and(|&have| have >= v))
            })
        });
        if synced {
            return Some(t - heal);
        }
    }
    None
}

/// Pulls every live agent's whole map and compares the classifications cell by cell over the
/// cells some agent knows.
async fn agreement(
    link: &Link,
    fleet: &Fleet,
    agents: &[u32],
    digests: &BTreeMap<u32, (f64, v1::MapDigest)>,
    resolution: f64,
) -> (Option<f64>, u64) {
    if agents.len() < 2 {
        return (agents.len().eq(&1).then_some(1.0), 0);
    }
    let mut maps: Vec<OccupancyMap> = Vec::new();
    for &a in agents {
        let Some((_, d)) = digests.get(&a) else {
            tracing::warn!(agent = a, "no digest seen: cannot compare its map");
            return (None, 0);
        };
        match pull_map(link, fleet, a, d, resolution).await {
            Ok(m) => maps.push(m),
            Err(e) => {
                tracing::warn!(agent = a, "pulling its map failed: {e:#}");
                return (None, 0);
            }
        }
    }
    let Some(rect) = maps
        .iter()
        .filter_map(|m| m.bounds())
        .reduce(|a, b| a.union(&b))
    else {
        return (Some(1.0), 0);
    };
    let th = CellThresholds::default();
    let mut grids = Vec::new();
    for m in &maps {
        match m.to_cells(rect, &th) {
            Ok(g) => grids.push(g),
            Err(e) => {
                tracing::warn!("exporting a pulled map failed: {e}");
                return (None, 0);
            }
        }
    }
    let (mut known, mut agree) = (0u64, 0u64);
    let n = grids[0].data().len();
    for i in 0..n {
        let first = grids[0].data()[i];
        let any_known = grids
            .iter()
            .any(|g| g.data()[i] != cairn_core::grid::Cell::Unknown);
        if !any_known {
            continue;
        }
        known += 1;
        if grids.iter().all(|g| g.data()[i] == first) {
            agree += 1;
        }
    }
    if known == 0 {
        return (Some(1.0), 0);
    }
    (Some(agree as f64 / known as f64), known)
}

async fn pull_map(
    link: &Link,
    fleet: &Fleet,
    agent: u32,
    digest: &v1::MapDigest,
    resolution: f64,
) -> anyhow::Result<OccupancyMap> {
    let key = keys::robot(fleet, agent, RobotTopic::MapPull);
    let mut map = OccupancyMap::new(resolution, [0.0, 0.0])?;
    // At most 65536 entries per request.
    for chunk in digest.tiles.chunks(65_536) {
        let request = v1::TileRequest {
            header: Some(link.header(&key, 0.0)),
            requester: agent,
            // The holder answers with its current copy of each (version or newer).
            wanted: chunk.to_vec(),
        };
        let bytes = cairn_proto::encode_checked(&request)?;
        let replies = link
            .session()
            .get(&key)
            .payload(bytes)
            .consolidation(ConsolidationMode::None)
            .timeout(Duration::from_secs(5))
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        while let Ok(reply) = replies.recv_async().await {
            let Ok(sample) = reply.result() else { continue };
            let t = cairn_proto::decode_at::<v1::TileDelta>(
                sample.key_expr().as_str(),
                &sample.payload().to_bytes(),
            )?;
            let delta = wire::tile_from_wire(&t, resolution)?;
            map.apply_delta(&delta)?;
        }
    }
    Ok(map)
}

fn evaluate(plan: &FaultPlan, v: &Verdict) -> Vec<Expectation> {
    let e = &plan.expect;
    let mut out = Vec::new();
    let mut push = |name: &str, expected: serde_json::Value, actual: serde_json::Value, pass| {
        out.push(Expectation {
            name: name.into(),
            expected,
            actual,
            pass,
        });
    };
    if let Some(m) = e.min_coverage {
        push("min_coverage", m.into(), v.coverage.into(), v.coverage >= m);
    }
    if let Some(m) = e.max_t99 {
        push(
            "max_t99",
            m.into(),
            v.t99.into(),
            v.t99.is_some_and(|t| t <= m),
        );
    }
    if let Some(m) = e.max_double_assignments {
        push(
            "max_double_assignments",
            m.into(),
            v.double_assignments.into(),
            v.double_assignments <= m,
        );
    }
    if let Some(m) = e.min_map_agreement {
        push(
            "min_map_agreement",
            m.into(),
            v.map_agreement.into(),
            v.map_agreement.is_some_and(|a| a >= m),
        );
    }
    if let Some(m) = e.max_reassign_latency {
        let worst = v
            .reassign_latency_s
            .values()
            .try_fold(0.0_f64, |w, l| l.map(|l| w.max(l)));
        push(
            "max_reassign_latency",
            m.into(),
            worst.into(),
            !v.reassign_latency_s.is_empty() && worst.is_some_and(|w| w <= m),
        );
    }
    if let Some(m) = e.max_heal_sync {
        let worst = v
            .heal_sync_s
            .iter()
            .try_fold(0.0_f64, |w, l| l.map(|l| w.max(l)));
        push(
            "max_heal_sync",
            m.into(),
            worst.into(),
            !v.heal_sync_s.is_empty() && worst.is_some_and(|w| w <= m),
        );
    }
    if let Some(m) = e.max_crashes {
        let n = v.crashes.len() as u64;
        push("max_crashes", m.into(), n.into(), n <= m);
    }
    if let Some(want) = e.hostile_counted {
        let sent: u64 = v.hostile.sent.values().sum();
        let all = !v.hostile.per_process.is_empty()
            && v.hostile
                .per_process
                .values()
                .all(|c| c.counted >= c.expected);
        push(
            "hostile_counted",
            want.into(),
            serde_json::json!({ "sent": sent, "all_counted": all }),
            (sent > 0 && all) == want,
        );
    }
    out
}
