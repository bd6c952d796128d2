//! `cairn-sim demo`: the whole live system as separate OS processes on loopback.
//!
//! Starts `cairn-coordinator run` (embedding the zenoh router on a free loopback port), one
//! `cairn-agent` per robot and `cairn-sim world`, each with its log in `DIR/logs/`, and the
//! config files it wrote for them in `DIR/`. A progress bar shows coverage, sim time and the
//! robots alive (from liveliness). When the world ends (explored or time limit) the others get
//! SIGINT and must exit cleanly. The world writes the report (`report.json`, `report.md`, PNGs).
//! Success: every process exited 0 and the coverage reached `min_coverage`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use cairn_coordinator::logic::Strategy;
use cairn_proto::keys::{self, Fleet};
use cairn_proto::v1::{self, SenderKind};
use cairn_transport::{Counters, Link, Presence, Received, ZenohSettings, inbox};
use tokio::process::{Child, Command};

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
}

/// What a demo run produced.
#[derive(Debug, Clone)]
pub struct DemoOutcome {
    /// The run's row of `report.json`.
    pub summary: crate::report::RunSummary,
    /// Wall seconds.
    pub wall_seconds: f64,
}

pub(crate) struct Proc {
    pub(crate) name: String,
    pub(crate) child: Child,
}

pub(crate) fn free_port() -> anyhow::Result<u16> {
    // The port is free now; the coordinator binds it a moment later. On the rare collision the
    // coordinator fails to start and the demo says so.
    let l = std::net::TcpListener::bind("127.0.0.1:0").context("finding a free loopback port")?;
    Ok(l.local_addr()?.port())
}

pub(crate) fn find_bin(dir: &Path, name: &str) -> anyhow::Result<PathBuf> {
    let p = dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    if p.is_file() {
        Ok(p)
    } else {
        bail!(
            "{} not found: build all binaries first (`cargo build --release --bins`), or pass \
             --bin-dir",
            p.display()
        )
    }
}

pub(crate) fn spawn(
    name: &str,
    program: &Path,
    args: &[String],
    logs: &Path,
) -> anyhow::Result<Proc> {
    let log_path = logs.join(format!("{name}.log"));
    let log = std::fs::File::create(&log_path)
        .with_context(|| format!("creating {}", log_path.display()))?;
    let err = log.try_clone()?;
    let child = Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(log))
        .stderr(Stdio::from(err))
        .env(
            "RUST_LOG",
            std::env::var("RUST_LOG").unwrap_or_else(|_| "info,zenoh=warn".into()),
        )
        .kill_on_drop(true)
        .spawn()
        .with_context(|| format!("starting {}", program.display()))?;
    Ok(Proc {
        name: name.to_owned(),
        child,
    })
}

pub(crate) fn interrupt(p: &Proc) {
    if let Some(pid) = p.child.id() {
        // SAFETY: kill(2) with a pid we own and a valid signal number has no memory effects.
        unsafe {
            libc::kill(pid as libc::pid_t, libc::SIGINT);
        }
    }
}

/// Waits for `p` up to `limit`; kills it after that. Returns its exit description if abnormal.
pub(crate) async fn finish(p: &mut Proc, limit: Duration) -> Option<String> {
    match tokio::time::timeout(limit, p.child.wait()).await {
        Ok(Ok(status)) if status.success() => None,
        Ok(Ok(status)) => Some(format!("{} exited with {status}", p.name)),
        Ok(Err(e)) => Some(format!("{}: {e}", p.name)),
        Err(_) => {
            let _ = p.child.kill().await;
            Some(format!(
                "{} did not stop within {limit:?} of SIGINT and was killed",
                p.name
            ))
        }
    }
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

/// Runs the demo; see the module docs.
pub async fn run(cfg: DemoConfig) -> anyhow::Result<DemoOutcome> {
    anyhow::ensure!(
        cfg.robots >= 1 && cfg.robots <= 64,
        "--robots must be in 1..=64"
    );
    let exe = std::env::current_exe().context("locating cairn-sim")?;
    let bin_dir = match &cfg.bin_dir {
        Some(d) => d.clone(),
        None => exe.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    // Load the map once here, so a broken file fails before anything starts.
    let loaded = cairn_core::mapio::load_map(&cfg.map, cfg.resolution)
        .with_context(|| format!("loading {}", cfg.map.display()))?;
    let resolution = loaded.grid.resolution();
    // The same for the world file; the agents get its footprint and laser range.
    let mut agent = cairn_agent::logic::AgentConfig::default();
    crate::world::WorldFile::from_flag(cfg.world_config.as_deref())?
        .unwrap_or_default()
        .inform(&mut agent);
    let coordinator_bin = find_bin(&bin_dir, "cairn-coordinator")?;
    let agent_bin = find_bin(&bin_dir, "cairn-agent")?;
    let logs = cfg.out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let _ = std::fs::remove_file(cfg.out.join("report.json"));

    let port = free_port()?;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let fleet_name = format!("demo{}", std::process::id() % 100_000);
    let fleet = Fleet::new(&fleet_name)?;
    let mode = match cfg.strategy {
        Strategy::Hungarian | Strategy::Burgard => "coordinated",
        Strategy::Nearest => "nearest",
        Strategy::Utility => "utility",
    };
    let agent_toml = cfg.out.join("agent.toml");
    std::fs::write(
        &agent_toml,
        format!(
            "# Written by cairn-sim demo: the agents' settings for this run.\nfleet = \"{fleet_name}\"\n\n[zenoh]\nconnect = [\"{endpoint}\"]\n\n[agent]\nmode = \"{mode}\"\nresolution = {resolution}\nrobot_radius = {radius:?}\n\n[agent.sensor]\nmax_range = {range:?}\nig_range = {ig:?}\n",
            radius = agent.robot_radius,
            range = agent.sensor.max_range,
            ig = agent.sensor.ig_range,
        ),
    )?;
    let coord_toml = cfg.out.join("coordinator.toml");
    let strategy = if cfg.strategy.is_coordinated() {
        cfg.strategy
    } else {
        Strategy::Hungarian
    };
    std::fs::write(
        &coord_toml,
        format!(
            "# Written by cairn-sim demo: the coordinator's settings for this run.\nfleet = \"{fleet_name}\"\nclock = \"sim\"\n\n[zenoh]\nmode = \"router\"\nlisten = [\"{endpoint}\"]\n\n[logic]\nstrategy = \"{}\"\n",
            strategy.name()
        ),
    )?;

    let started = Instant::now();
    let mut procs: Vec<Proc> = Vec::new();
    procs.push(spawn(
        "coordinator",
        &coordinator_bin,
        &[
            "run".into(),
            "--config".into(),
            coord_toml.display().to_string(),
        ],
        &logs,
    )?);
    for i in 0..cfg.robots {
        procs.push(spawn(
            &format!("agent-{i}"),
            &agent_bin,
            &[
                "--robot-id".into(),
                i.to_string(),
                "--config".into(),
                agent_toml.display().to_string(),
            ],
            &logs,
        )?);
    }
    let mut world_args: Vec<String> = vec![
        "world".into(),
        "--map".into(),
        cfg.map.display().to_string(),
        "--robots".into(),
        cfg.robots.to_string(),
        "--connect".into(),
        endpoint.clone(),
        "--fleet".into(),
        fleet_name.clone(),
        "--rate".into(),
        cfg.rate.to_string(),
        "--max-time".into(),
        cfg.max_time.to_string(),
        "--end-coverage".into(),
        cfg.end_coverage.to_string(),
        "--seed".into(),
        cfg.seed.to_string(),
        "--label".into(),
        cfg.strategy.name().into(),
        "--out".into(),
        cfg.out.display().to_string(),
    ];
    if let Some(r) = cfg.resolution {
        world_args.extend(["--resolution".into(), r.to_string()]);
    }
    if let Some(w) = &cfg.world_config {
        world_args.extend(["--world-config".into(), w.display().to_string()]);
    }
    let mut world = spawn("world", &exe, &world_args, &logs)?;

    // Watch the run from our own client session.
    let counters = Counters::default();
    let session = cairn_transport::open(&ZenohSettings::client(endpoint.clone())).await?;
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
    let world_status = loop {
        tokio::select! {
            status = world.child.wait() => break Some(status),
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
        for p in procs.iter_mut() {
            if let Ok(Some(status)) = p.child.try_wait() {
                failure.get_or_insert(format!("{} exited early with {status}", p.name));
            }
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
    match world_status {
        Some(Ok(s)) if s.success() => {}
        Some(Ok(s)) => {
            failure.get_or_insert(format!("world exited with {s}"));
        }
        Some(Err(e)) => {
            failure.get_or_insert(format!("world: {e}"));
        }
        None => {
            interrupt(&world);
            if let Some(f) = finish(&mut world, Duration::from_secs(10)).await {
                tracing::warn!("{f}");
            }
        }
    }
    for p in &procs {
        interrupt(p);
    }
    for p in procs.iter_mut() {
        if let Some(f) = finish(p, Duration::from_secs(10)).await {
            failure.get_or_insert(f);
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
