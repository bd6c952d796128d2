//! `cairn-sim faults`: the live system (real processes over zenoh on loopback) under a fault
//! plan ([`cairn_faults::FaultPlan`]), ending in a verdict.
//!
//! This process hosts the zenoh router (so killing the coordinator does not take the network
//! down with it: in the field the router runs on a base station or in every robot's peer mesh),
//! and starts `cairn-coordinator run`, one `cairn-agent` per robot and `cairn-sim world` as
//! clients, with the config files it writes for them. The daemons get `--fault-plan` (their
//! fault layer applies the plan's `[network]` to received radio traffic on the world's clock)
//! and `--metrics-out`. On the world's clock it
//! then kills (SIGKILL) and restarts processes as the plan says and plays the hostile publishers,
//! while an observer session (not subject to faults: it is the referee) records assignments,
//! digests, liveliness and the ground truth. When the world ends it pulls every live agent's
//! whole map through `map/pull`, stops everyone with SIGINT, reads their metrics and writes
//! `DIR/verdict.json` (see [`Verdict`]), next to the world's report and every process's log.
//! Exit code 0 only if every expectation of the plan passed.
//!
//! [`run`] goes through phases: prepare (plan, map, binaries, folders, the fleet's settings),
//! open the referee (router and observer), launch, play the plan until the world ends, pull the
//! maps, stop, and judge (metrics, logs and observations into the verdict).

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use cairn_coordinator::logic::Strategy;
use cairn_faults::FaultPlan;
use cairn_faults::net::Endpoint;
use cairn_proto::keys::Fleet;
use cairn_proto::{MessageKind, RejectReason};

use crate::demo::{STOP_GRACE, coverage_bar};
use crate::supervise::{Binaries, FleetLaunch, Router, Supervisor, WorldRun, free_port};

mod hostile;
mod referee;
mod verdict;

use hostile::Hostiles;
use referee::Referee;
pub use verdict::{Expectation, HostileCount, HostileReport, Verdict};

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
    /// Run the fleet secured (`cairn-coordinator fleet-init` into `OUT/fleet`): the router with
    /// users and access control, every process as itself; `rogue_session` and `wrong_identity`
    /// attacks need it.
    pub secure: bool,
}

/// Runs a plan; see the module docs. Returns the verdict (also written to `DIR/verdict.json`).
pub async fn run(cfg: FaultsConfig) -> anyhow::Result<Verdict> {
    let prep = prepare(&cfg)?;
    let mut hostiles = Hostiles::new(&prep.plan, &prep.fleet)?;
    // The router lives here, with the referee's session; secured, with fleet-init's users and
    // access control (the referee and the hostile publishers are the router's own session,
    // which zenoh's access control does not cover: those attacks are injected at the router).
    let router = match &prep.launch.secure {
        Some(dir) => {
            hostiles.secure = Some((prep.launch.endpoint.clone(), dir.clone()));
            cairn_coordinator::config::CoordinatorFile::load(&dir.join("coordinator.toml"))?.zenoh
        }
        None => cairn_transport::ZenohSettings::router(&prep.launch.endpoint),
    };
    let mut referee = Referee::open(&router, &prep.fleet, &hostiles).await?;
    let mut sup = Supervisor::new(cfg.out.join("logs"))?;
    let started = Instant::now();
    prep.launch.start(&mut sup)?;
    let mut played = play(&cfg, &prep, &mut sup, &mut referee, &mut hostiles, started).await?;
    // Every live agent's whole map, while they are still up.
    let live_agents: Vec<u32> = (0..prep.plan.run.robots)
        .filter(|r| sup.is_running(&agent_name(*r)))
        .collect();
    let agreement = referee::agreement(
        &referee.link,
        &prep.fleet,
        &live_agents,
        &referee.obs.digests,
        prep.resolution,
    )
    .await;
    played.peak_rss_mb = peak_rss_mb(&sup, &prep.launch.daemon_names());
    for exit in sup.stop_all(STOP_GRACE).await {
        if !exit.stopped_cleanly() {
            played.crashes.push(exit.to_string());
        }
    }
    hostiles.close().await;
    hostiles.report.sessions.wrong_identity_leaked =
        hostiles.leaked.load(std::sync::atomic::Ordering::Relaxed);
    let _ = referee.link.session().close().await;
    let wall_seconds = started.elapsed().as_secs_f64();
    let mut verdict = judge(
        &cfg,
        &prep,
        &sup,
        &referee,
        &mut hostiles,
        played,
        agreement,
    )?;
    verdict.wall_seconds = wall_seconds;
    let path = cfg.out.join("verdict.json");
    let text = serde_json::to_string_pretty(&verdict)? + "\n";
    cairn_core::fsio::write_atomic(&path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(verdict)
}

/// What is settled before anything starts.
struct Prepared {
    plan: FaultPlan,
    /// The map's cell size, metres (the agents' and the pulled maps').
    resolution: f64,
    fleet: Fleet,
    launch: FleetLaunch,
}

/// Loads the plan and the map, finds the binaries, clears the output folder's previous results
/// and settles the fleet's settings, so a broken input fails before anything starts.
fn prepare(cfg: &FaultsConfig) -> anyhow::Result<Prepared> {
    let plan = FaultPlan::load(&cfg.plan)?;
    let map = plan.run.map.clone().ok_or_else(|| {
        anyhow::anyhow!("{}: the plan needs run.map (the world)", cfg.plan.display())
    })?;
    // Loaded here only so a broken map file fails before anything starts.
    cairn_core::mapio::load_map(&map, plan.run.resolution)
        .with_context(|| format!("loading {}", map.display()))?;
    // What the coordinator's `--strategy` accepts.
    let strategy = plan
        .run
        .strategy
        .parse::<Strategy>()
        .ok()
        .filter(|s| s.is_coordinated())
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{}: run.strategy {:?} is not a coordinator strategy (hungarian or burgard)",
                cfg.plan.display(),
                plan.run.strategy
            )
        })?;
    let bins = Binaries::beside_this(cfg.bin_dir.as_deref())?;
    let metrics = cfg.out.join("metrics");
    std::fs::create_dir_all(&metrics).with_context(|| format!("creating {}", metrics.display()))?;
    for f in ["report.json", "verdict.json"] {
        let _ = std::fs::remove_file(cfg.out.join(f));
    }

    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let fleet_name = format!("faults{}", std::process::id() % 100_000);
    let fleet = Fleet::new(&fleet_name)?;
    let world = WorldRun {
        map,
        resolution: plan.run.resolution,
        rate: plan.run.rate,
        max_time: plan.run.max_time,
        end_coverage: plan.run.end_coverage,
        min_time: Some(plan.observed_until()),
        // Robots held still for 6 sim s at the end, the last 3 with the lasers off, so map
        // agreement is measured on what the agents have published and synced (a digest period
        // and a pull included), not on the last scans still in flight.
        settle: Some(6.0),
        seed: Some(plan.run.seed),
        label: Some(plan.name.clone()),
        out: cfg.out.clone(),
        world_config: None,
        start_pose_only: false,
        ros2: false,
    };
    let mut launch = FleetLaunch::new(
        bins,
        &fleet_name,
        endpoint,
        plan.run.robots,
        &cfg.out,
        world,
    );
    launch.router = Router::External;
    launch.written_by = "cairn-sim faults".into();
    // The referee pulls the agents' maps at the agents' own cell size, not the world's.
    let resolution = launch.agent.resolution;
    launch.logic.strategy = strategy;
    launch.fault_plan = Some(cfg.plan.clone());
    launch.metrics_dir = Some(metrics);
    if plan
        .hostile
        .iter()
        .any(|h| h.attacks.iter().any(|a| a.needs_identities()))
        && !cfg.secure
    {
        bail!(
            "{}: rogue_session and wrong_identity attacks need --secure",
            cfg.plan.display()
        );
    }
    if cfg.secure {
        let dir = cfg.out.join("fleet");
        cairn_coordinator::fleet_init::run(&cairn_coordinator::fleet_init::FleetInit {
            fleet: fleet_name.clone(),
            robots: plan.run.robots,
            out: dir.clone(),
            endpoint: launch.endpoint.clone(),
            ros2_domain: None,
        })
        .context("--secure: fleet-init")?;
        launch.secure = Some(dir);
    }
    Ok(Prepared {
        plan,
        resolution,
        fleet,
        launch,
    })
}

/// The supervisor's name for robot `r`'s agent.
fn agent_name(r: u32) -> String {
    format!("agent-{r}")
}

/// The peak resident memory (`VmHWM`), MB, of each of `names` still running (Linux; empty
/// elsewhere).
fn peak_rss_mb(sup: &Supervisor, names: &[String]) -> BTreeMap<String, f64> {
    names
        .iter()
        .filter_map(|n| {
            let status = std::fs::read_to_string(format!("/proc/{}/status", sup.pid(n)?)).ok()?;
            let kb: f64 = status
                .lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))?
                .trim()
                .trim_end_matches("kB")
                .trim()
                .parse()
                .ok()?;
            Some((n.clone(), kb / 1024.0))
        })
        .collect()
}

/// What playing the plan left for the verdict.
#[derive(Default)]
struct Played {
    /// Peak resident memory of the daemons still running at the end, MB.
    peak_rss_mb: BTreeMap<String, f64>,
    /// Abnormal exits, not counting the plan's kills.
    crashes: Vec<String>,
    /// Why the run did not complete, if it did not.
    failure: Option<String>,
    /// (robot, sim time) of every kill of an agent that was running.
    deaths: Vec<(u32, f64)>,
}

/// The plan's kills and restarts in time order: (sim time, process, restart?).
fn schedule(plan: &FaultPlan) -> Vec<(f64, String, bool)> {
    let mut events = Vec::new();
    for k in &plan.kill {
        let name = match k.target {
            Endpoint::Coordinator => "coordinator".to_owned(),
            Endpoint::Robot(r) => agent_name(r),
        };
        events.push((k.at, name.clone(), false));
        if let Some(d) = k.restart_after {
            events.push((k.at + d, name, true));
        }
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    events
}

/// Plays the plan on the world's clock until the world ends (or the wall-clock limit): kills,
/// restarts and hostile messages, while the referee takes in what it sees.
async fn play(
    cfg: &FaultsConfig,
    prep: &Prepared,
    sup: &mut Supervisor,
    referee: &mut Referee,
    hostiles: &mut Hostiles,
    started: Instant,
) -> anyhow::Result<Played> {
    let robots = prep.plan.run.robots;
    let schedule = schedule(&prep.plan);
    let mut next_event = 0;
    let mut played = Played::default();
    let bar = coverage_bar(cfg.progress);
    let wall_limit = Duration::from_secs_f64(cfg.wall_limit);
    let mut poll = tokio::time::interval(Duration::from_millis(50));
    // The world's end, or `None` at the wall-clock limit.
    let world_end = 'watch: loop {
        tokio::select! {
            exit = sup.wait("world") => break exit,
            _ = poll.tick() => {}
        }
        referee.drain();
        let sim_time = referee.sim_time;
        while let Some((at, name, restart)) = schedule.get(next_event).filter(|e| e.0 <= sim_time) {
            next_event += 1;
            if *restart {
                sup.restart(name, STOP_GRACE).await?;
                let process = sup.incarnations(name).last().cloned().unwrap_or_default();
                tracing::info!(%process, at, "restarted");
            } else if let Some(process) = sup.kill(name).await {
                tracing::info!(%process, at, "killed (SIGKILL)");
                if let Some(r) = name.strip_prefix("agent-").and_then(|r| r.parse().ok()) {
                    played.deaths.push((r, *at));
                }
            }
        }
        hostiles
            .play(referee.link.session(), sim_time, robots)
            .await;
        for exit in sup.poll() {
            if exit.name == "world" {
                break 'watch Some(exit);
            }
            played.crashes.push(exit.to_string());
        }
        bar.set_position((referee.coverage * 1000.0) as u64);
        bar.set_message(format!(
            "sim {sim_time:.0} s, robots alive {}/{robots}, rounds {}",
            referee.alive.len(),
            referee.obs.rounds
        ));
        if started.elapsed() > wall_limit {
            played.failure = Some(format!(
                "wall-clock limit of {:.0} s reached",
                cfg.wall_limit
            ));
            break None;
        }
    };
    bar.finish_and_clear();
    let world_end = match world_end {
        Some(exit) => Some(exit),
        None => sup.stop("world", STOP_GRACE).await,
    };
    if let Some(f) = world_end.and_then(|e| e.finish_problem()) {
        played.crashes.push(f);
    }
    Ok(played)
}

/// The verdict from what the run left: logs, metrics, the referee's observations and the
/// world's report, with the plan's expectations evaluated (`wall_seconds` left at 0).
fn judge(
    cfg: &FaultsConfig,
    prep: &Prepared,
    sup: &Supervisor,
    referee: &Referee,
    hostiles: &mut Hostiles,
    mut played: Played,
    (map_agreement, map_cells): (Option<f64>, u64),
) -> anyhow::Result<Verdict> {
    let plan = &prep.plan;
    // Panics in any log count as crashes, even in a task that did not bring its process down.
    for name in sup.all_incarnations() {
        let log = std::fs::read_to_string(sup.log_path(&name)).unwrap_or_default();
        if log.contains("panicked at") {
            played
                .crashes
                .push(format!("{name} panicked (see logs/{name}.log)"));
        }
    }

    let daemons = prep.launch.daemon_names();
    let mut rejected_inputs: BTreeMap<String, BTreeMap<String, u64>> = BTreeMap::new();
    let mut metrics: BTreeMap<String, BTreeMap<String, u64>> = BTreeMap::new();
    let mut clean_shutdowns = Vec::new();
    for name in daemons.iter().flat_map(|d| sup.incarnations(d)) {
        let path = cfg.out.join("metrics").join(format!("{name}.json"));
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue; // killed before its first snapshot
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
        if m.get(cairn_transport::CLEAN_SHUTDOWN)
            .is_some_and(|&v| v > 0)
        {
            clean_shutdowns.push(name.clone());
        }
        rejected_inputs.insert(name.clone(), by_reason);
        metrics.insert(name.clone(), m);
    }
    // Hostile messages each process should have rejected vs what it counted. Processes that
    // were killed and restarted are counted over their surviving incarnations only.
    for ((base, kind), expected) in &hostiles.expected {
        let prefix = format!("rejected.{}.", kind.name());
        let counted: u64 = sup
            .incarnations(base)
            .iter()
            .filter_map(|n| metrics.get(n))
            .map(|m| {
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
    // The same by reason, and every rejection of an attacked kind no attack explains.
    let counted_as = |base: &str, name: &str| -> u64 {
        sup.incarnations(base)
            .iter()
            .filter_map(|n| metrics.get(n))
            .filter_map(|m| m.get(name))
            .sum()
    };
    let attacked: BTreeSet<(String, MessageKind)> = hostiles.expected.keys().cloned().collect();
    for (base, kind) in &attacked {
        for reason in RejectReason::ALL {
            let name = format!("rejected.{}.{}", kind.name(), reason.as_str());
            let expected = hostiles
                .expected_reasons
                .get(&(base.clone(), *kind, reason))
                .copied()
                .unwrap_or(0);
            let counted = counted_as(base, &name);
            if expected > 0 || counted > 0 {
                hostiles
                    .report
                    .per_reason
                    .entry(base.clone())
                    .or_default()
                    .insert(
                        format!("{}.{}", kind.name(), reason.as_str()),
                        HostileCount { expected, counted },
                    );
            }
        }
    }
    // The agents' control rates: commands sent per sim second, of the agents never killed.
    let control_rate: BTreeMap<String, f64> = (0..plan.run.robots)
        .filter(|r| !played.deaths.iter().any(|(d, _)| d == r))
        .map(agent_name)
        .filter_map(|a| {
            let sent = counted_as(&a, "sent.VelocityCommand");
            (referee.sim_time > 0.0).then(|| (a, sent as f64 / referee.sim_time))
        })
        .collect();
    let fleet_size = plan.run.robots;
    let phantom_assignments = referee
        .obs
        .rounds_log
        .iter()
        .filter(|(_, assigned)| assigned.iter().any(|&r| r >= fleet_size))
        .count() as u64;

    let obs = &referee.obs;
    let reassign_latency_s: BTreeMap<String, Option<f64>> = played
        .deaths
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
        .filter(|p| p.end < referee.sim_time)
        .map(|p| referee::heal_sync(p.end, &obs.digest_log, &played.deaths, plan))
        .collect();

    let report_path = cfg.out.join("report.json");
    let summary: Option<crate::report::RunSummary> = std::fs::read_to_string(&report_path)
        .ok()
        .and_then(|t| serde_json::from_str::<Vec<crate::report::RunSummary>>(&t).ok())
        .and_then(|v| v.into_iter().next());
    if summary.is_none() {
        played.failure.get_or_insert(format!(
            "{} is missing or unreadable",
            report_path.display()
        ));
    }
    let (coverage, t99, sim_seconds) = summary
        .as_ref()
        .map_or((referee.coverage, None, referee.sim_time), |s| {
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
        clean_shutdowns,
        control_rate,
        peak_rss_mb: played.peak_rss_mb.clone(),
        phantom_assignments,
        crashes: played.crashes,
        reassign_latency_s,
        heal_sync_s,
        hostile: hostiles.report.clone(),
        expectations: Vec::new(),
        pass: false,
        wall_seconds: 0.0,
    };
    verdict.expectations = verdict::evaluate(plan, &verdict);
    if let Some(f) = &played.failure {
        verdict.expectations.push(Expectation {
            name: "run_completed".into(),
            expected: true.into(),
            actual: f.clone().into(),
            pass: false,
        });
    }
    verdict.pass = verdict.expectations.iter().all(|e| e.pass);
    Ok(verdict)
}
