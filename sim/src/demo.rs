//! `cairn-sim demo`: the whole live system as separate OS processes on loopback.
//!
//! Starts `cairn-coordinator run` (embedding the zenoh router on a free loopback port), one
//! `cairn-agent` per robot and `cairn-sim world`, each with its log in `DIR/logs/`, and the
//! config files it wrote for them in `DIR/`. A progress bar shows coverage, sim time and the
//! robots alive (from liveliness). When the world ends (explored or time limit) the others get
//! SIGINT and must exit cleanly. The world writes the report (`report.json`, `report.md`, PNGs).
//! Success: every process exited 0 and the coverage reached `min_coverage`.
//!
//! Unless told not to, it also runs `cairn-view`, recording every sample into
//! `DIR/recording.mcap` and, with `--view ADDR`, serving the live page there (the URL is
//! printed once the page is up).

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use cairn_agent::logic::DecisionMode;
use cairn_coordinator::logic::Strategy;
use cairn_proto::keys::{self, Fleet};
use cairn_proto::v1::{self, SenderKind};
use cairn_transport::{Counters, Link, Presence, Received, ZenohSettings, inbox};

use crate::supervise::{Binaries, FleetLaunch, Supervisor, WorldRun, free_port};

/// How long a process has to exit after SIGINT before it is killed.
pub(crate) const STOP_GRACE: Duration = Duration::from_secs(10);

/// Settings of a demo run.
#[derive(Debug, Clone)]
pub struct DemoConfig {
    /// Map file.
    pub map: PathBuf,
    /// Cell size for files without one.
    pub resolution: Option<f64>,
    /// Robots.
    pub robots: usize,
    /// Output folder.
    pub out: PathBuf,
    /// Strategy (hungarian, burgard: with rounds; nearest, utility: agents alone).
    pub strategy: Strategy,
    /// Root seed of the world.
    pub seed: u64,
    /// Real-time factor of the world.
    pub rate: f64,
    /// Sim-time limit, seconds.
    pub max_time: f64,
    /// The world ends the run at this coverage.
    pub end_coverage: f64,
    /// The demo succeeds at this coverage or more.
    pub min_coverage: f64,
    /// Wall-clock limit for the whole run, seconds.
    pub wall_limit: f64,
    /// Folder holding `cairn-agent` and `cairn-coordinator` (default: next to this executable).
    pub bin_dir: Option<PathBuf>,
    /// Progress bar on stderr.
    pub progress: bool,
    /// World config file for the world process (`--world-config`), validated before anything
    /// starts.
    pub world_config: Option<PathBuf>,
    /// Where the agents' poses come from (their config files' `localization`); with `Slam` the
    /// world publishes only the start poses.
    pub localization: cairn_agent::logic::Localization,
    /// Run the fleet secured: `cairn-coordinator fleet-init` into `OUT/fleet`, every process
    /// with its own identity, the router with users and access control; the demo watches as
    /// the viewer.
    pub secure: bool,
    /// Every robot on the ROS 2 interface: the world serves them as rmw_zenoh drivers and the
    /// agents run with `--ros2`; the coordinator stays on Cairn's keys.
    pub ros2: bool,
    /// Serve the live view (`cairn-view`) on this address, e.g. `127.0.0.1:8080`.
    pub view: Option<String>,
    /// Record every sample of the run into `OUT/recording.mcap` (with `cairn-view`).
    pub record: bool,
}

/// Where the demo's recording goes, in its out folder.
pub const RECORDING: &str = "recording.mcap";

/// What a demo run produced.
#[derive(Debug, Clone)]
pub struct DemoOutcome {
    /// The run's row of `report.json`.
    pub summary: crate::report::RunSummary,
    /// Wall seconds.
    pub wall_seconds: f64,
}

/// The coverage progress bar of `demo` and `faults` (hidden unless `show`); position in ‰.
pub(crate) fn coverage_bar(show: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(1000);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} coverage {percent:>3}% {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

/// Tells the user watching a progress bar where the page is (the bar redraws over stdout).
fn bar_note(progress: bool, url: &str) {
    if progress {
        eprintln!("live view: {url}");
    }
}

/// Starts `cairn-view` as `view` if the demo shows or records the run; whether it did.
fn start_view(
    cfg: &DemoConfig,
    launch: &FleetLaunch,
    sup: &mut Supervisor,
) -> anyhow::Result<bool> {
    if cfg.view.is_none() && !cfg.record {
        return Ok(false);
    }
    let program = launch.bins.view.clone().ok_or_else(|| {
        anyhow::anyhow!(
            "cairn-view not found next to cairn-sim: build all binaries first (`cargo build \
             --release --bins`), or pass --no-record and no --view"
        )
    })?;
    let mut args: Vec<String> = vec![
        "--fleet".into(),
        launch.fleet.clone(),
        "--listen".into(),
        cfg.view.clone().unwrap_or_else(|| "127.0.0.1:0".into()),
        "--resolution".into(),
        launch.agent.resolution.to_string(),
        "--map-extent".into(),
        launch.agent.map_extent.to_string(),
    ];
    match &launch.secure {
        Some(dir) => args.extend([
            "--zenoh-config".to_owned(),
            dir.join("viewer.toml").display().to_string(),
        ]),
        None => args.extend(["--connect".to_owned(), launch.endpoint.clone()]),
    }
    if cfg.record {
        let path = cfg.out.join(RECORDING);
        args.extend(["--record".to_owned(), path.display().to_string()]);
    }
    sup.spawn(
        "view",
        crate::supervise::Spec {
            program,
            args,
            metrics_dir: None,
        },
    )?;
    Ok(true)
}

/// Runs the demo; see the module docs.
pub async fn run(cfg: DemoConfig) -> anyhow::Result<DemoOutcome> {
    anyhow::ensure!(
        cfg.robots >= 1 && cfg.robots <= 64,
        "--robots must be in 1..=64"
    );
    // Load the map once here, so a broken file fails before anything starts.
    cairn_core::mapio::load_map(&cfg.map, cfg.resolution)
        .with_context(|| format!("loading {}", cfg.map.display()))?;
    // The same for the world file; the agents get its footprint and laser range.
    let mut agent = cairn_agent::logic::AgentConfig::default();
    crate::world::WorldFile::from_flag(cfg.world_config.as_deref())?
        .unwrap_or_default()
        .inform(&mut agent);
    agent.mode = match cfg.strategy {
        Strategy::Hungarian | Strategy::Burgard => DecisionMode::Coordinated,
        Strategy::Nearest => DecisionMode::Nearest,
        Strategy::Utility => DecisionMode::Utility,
    };
    agent.localization = cfg.localization;
    let bins = Binaries::beside_this(cfg.bin_dir.as_deref())?;
    let logs = cfg.out.join("logs");
    let mut sup = Supervisor::new(&logs)?;
    let _ = std::fs::remove_file(cfg.out.join("report.json"));

    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let fleet_name = format!("demo{}", std::process::id() % 100_000);
    let fleet = Fleet::new(&fleet_name)?;
    let world = WorldRun {
        map: cfg.map.clone(),
        resolution: cfg.resolution,
        rate: cfg.rate,
        max_time: cfg.max_time,
        end_coverage: cfg.end_coverage,
        min_time: None,
        settle: None,
        seed: Some(cfg.seed),
        label: Some(cfg.strategy.name().into()),
        out: cfg.out.clone(),
        world_config: cfg.world_config.clone(),
        start_pose_only: cfg.localization == cairn_agent::logic::Localization::Slam,
        ros2: cfg.ros2,
    };
    let robots = u32::try_from(cfg.robots).context("--robots")?;
    let mut launch = FleetLaunch::new(bins, &fleet_name, &endpoint, robots, &cfg.out, world);
    launch.written_by = "cairn-sim demo".into();
    launch.agent = agent;
    // Uncoordinated strategies still get a coordinator (it has nothing to do): the demo runs
    // the same processes whatever the strategy.
    if cfg.strategy.is_coordinated() {
        launch.logic.strategy = cfg.strategy;
    }
    let viewer = if cfg.secure {
        let dir = cfg.out.join("fleet");
        cairn_coordinator::fleet_init::run(&cairn_coordinator::fleet_init::FleetInit {
            fleet: fleet_name.clone(),
            robots,
            out: dir.clone(),
            endpoint: endpoint.clone(),
            ros2_domain: cfg.ros2.then_some(0),
        })
        .context("--secure: fleet-init")?;
        launch.secure = Some(dir.clone());
        cairn_coordinator::fleet_init::IdentityFile::load(&dir.join("viewer.toml"))?.zenoh
    } else {
        ZenohSettings::client(endpoint.clone())
    };

    let started = Instant::now();
    // The view first: it waits for the router, so it records from the fleet's first sample.
    let view = start_view(&cfg, &launch, &mut sup)?;
    launch.start(&mut sup)?;
    if view {
        let ready = sup.ready("view", Duration::from_secs(60)).await?;
        if cfg.view.is_some() {
            let url = ready.url.unwrap_or_default();
            println!("cairn-sim demo: live view on {url}");
            bar_note(cfg.progress, &url);
        }
    }

    // Watch the run from our own client session.
    let counters = Counters::default();
    let session = cairn_transport::open(&viewer).await?;
    let link = Link::new(session, counters.clone(), SenderKind::Tool, 0, 1);
    let (truth_tx, mut truth_rx) = inbox::<(f64, f64)>(256, "truth", counters.clone());
    link.subscribe(
        &keys::sim_truth(&fleet),
        truth_tx,
        |r: Received<v1::GroundTruth>| (r.msg.sim_time, r.msg.coverage),
    )
    .await?;
    let (alive_tx, mut alive_rx) = inbox::<Presence>(256, "alive", counters.clone());
    link.watch_liveliness(&keys::all_robots_alive(&fleet), alive_tx)
        .await?;

    let bar = coverage_bar(cfg.progress);
    let mut alive: BTreeSet<String> = BTreeSet::new();
    let (mut sim_time, mut coverage) = (0.0, 0.0);
    let wall_limit = Duration::from_secs_f64(cfg.wall_limit);
    let mut failure: Option<String> = None;
    let mut poll = tokio::time::interval(Duration::from_millis(200));
    // The world's end (explored or out of time), or `None` if the run failed first.
    let world_end = 'watch: loop {
        tokio::select! {
            exit = sup.wait("world") => break exit,
            _ = poll.tick() => {}
        }
        while let Ok((t, c)) = truth_rx.try_recv() {
            if t >= sim_time {
                sim_time = t;
                coverage = c;
            }
        }
        while let Ok(p) = alive_rx.try_recv() {
            if p.alive {
                alive.insert(p.key);
            } else {
                alive.remove(&p.key);
            }
        }
        bar.set_position((coverage * 1000.0) as u64);
        bar.set_message(format!(
            "sim {sim_time:.0} s, robots alive {}/{}",
            alive.len(),
            cfg.robots
        ));
        for exit in sup.poll() {
            if exit.name == "world" {
                break 'watch Some(exit);
            }
            failure.get_or_insert(exit.to_string());
        }
        if failure.is_some() {
            break None;
        }
        if started.elapsed() > wall_limit {
            failure = Some(format!(
                "wall-clock limit of {:.0} s reached",
                cfg.wall_limit
            ));
            break None;
        }
    };
    bar.finish_and_clear();
    match world_end {
        Some(exit) => {
            if let Some(f) = exit.finish_problem() {
                failure.get_or_insert(f);
            }
        }
        None => {
            if let Some(exit) = sup.stop("world", STOP_GRACE).await
                && let Some(f) = exit.finish_problem()
            {
                tracing::warn!("{f}");
            }
        }
    }
    for exit in sup.stop_all(STOP_GRACE).await {
        if !exit.stopped_cleanly() {
            failure.get_or_insert(exit.to_string());
        }
    }
    let _ = link.session().close().await;
    let wall_seconds = started.elapsed().as_secs_f64();
    if let Some(f) = failure {
        bail!("demo failed: {f} (logs in {})", logs.display());
    }
    let report_path = cfg.out.join("report.json");
    let text = std::fs::read_to_string(&report_path)
        .with_context(|| format!("reading {}", report_path.display()))?;
    let runs: Vec<crate::report::RunSummary> = serde_json::from_str(&text)
        .with_context(|| format!("parsing {}", report_path.display()))?;
    let summary = runs
        .into_iter()
        .next()
        .ok_or_else(|| anyhow::anyhow!("{} holds no run", report_path.display()))?;
    if summary.coverage < cfg.min_coverage {
        bail!(
            "demo failed: coverage {:.1} % is below the required {:.1} % after {:.0} sim s (logs in {})",
            100.0 * summary.coverage,
            100.0 * cfg.min_coverage,
            summary.sim_seconds,
            logs.display()
        );
    }
    Ok(DemoOutcome {
        summary,
        wall_seconds,
    })
}
