//! `cairn-sim bench`: every (strategy, seed) pair on one map, in lockstep, with a report.
//!
//! Runs are independent and deterministic, so they may run on several threads; results are put
//! back in (strategy, seed) order before anything is written, so the output never depends on the
//! thread count or on scheduling. The one wall-clock figure, `wall_seconds`, is measured around
//! each run here (the runner itself never reads a clock).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use cairn_coordinator::logic::{CoordinatorConfig, Strategy};
use cairn_core::{Cell, Grid};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::plot;
use crate::report::{self, ReportContext, ReportError, RunSummary};
use crate::runner::{self, LockstepError, RunOutput, Scenario};
use crate::world::{CoverageBound, WorldFile};

/// Errors of the bench command.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The map could not be loaded.
    #[error("cannot load map {path}: {source}")]
    Map {
        /// The map file.
        path: PathBuf,
        /// Why.
        source: cairn_core::mapio::MapError,
    },
    /// A run could not be set up or failed.
    #[error("run {strategy} seed {seed}: {source}")]
    Run {
        /// Strategy of the run.
        strategy: Strategy,
        /// Seed of the run.
        seed: u64,
        /// Why.
        source: LockstepError,
    },
    /// Writing the report failed.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// The output folder could not be made.
    #[error("cannot create {path}: {source}")]
    OutDir {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The agent and coordinator files give different objectives: the coordinator would refuse
    /// every bid.
    #[error(
        "the agent config's [agent.objective] ({agent:?}) differs from the coordinator config's \
         [logic.objective] ({coordinator:?}): they must be the same"
    )]
    Objectives {
        /// The agents'.
        agent: cairn_core::fleet::Objective,
        /// The coordinator's.
        coordinator: cairn_core::fleet::Objective,
    },
    /// Nothing to run.
    #[error("nothing to run: give at least one strategy and one seed")]
    Empty,
}

/// What to run.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// Map file (anything `cairn_core::mapio::load_map` reads).
    pub map: PathBuf,
    /// Cell size for files without one, metres.
    pub resolution: Option<f64>,
    /// Robots per run.
    pub robots: usize,
    /// Strategies, in report order.
    pub strategies: Vec<Strategy>,
    /// Root seeds.
    pub seeds: Vec<u64>,
    /// Output folder.
    pub out: PathBuf,
    /// Time limit per run, sim seconds.
    pub max_time: f64,
    /// Threads: runs in parallel (1 runs them one after the other), and the spare ones step a
    /// run's agents side by side when there are fewer runs than threads.
    pub threads: usize,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// The command line, restated in the report.
    pub command: String,
    /// The simulated network (a fault plan's `[network]`; default lossless).
    pub net: crate::net::NetConfig,
    /// Also write `DIR/trace-<strategy>-seed<seed>.jsonl`: one line per simulated second with
    /// the coverage and every robot's true position and decision state, for diagnosing runs.
    pub trace: bool,
    /// Coordinator logic settings for every run instead of the lockstep defaults (the
    /// strategy is still each run's); from a coordinator config file's `[logic]`.
    pub coordinator: Option<cairn_coordinator::logic::CoordinatorConfig>,
    /// The agents' logic for every run instead of the lockstep defaults, from an agent config
    /// file's `[agent]` (the mode is still each run's strategy; `resolution` is the agents' own map
    /// cell size, independent of the world map's).
    /// Without `coordinator`, the coordinator's `alpha` and `sensor_range` follow the agents'
    /// `alpha` and `sensor.ig_range`, as in the defaults.
    pub agent: Option<cairn_agent::logic::AgentConfig>,
    /// The agents' drivers for every run instead of the defaults, from the same file
    /// (`control_rate`, `status_period`, `cmd_timeout`, `digest_period`).
    pub node: Option<cairn_agent::node::NodeConfig>,
    /// The simulated robots' hardware for every run instead of the defaults (vehicles, laser and
    /// scan rate, odometry and localisation noise, start placement), from a world config file.
    /// The agents are told its footprint radius and laser range (`robot_radius`,
    /// `sensor.max_range`, and `sensor.ig_range` capped at it), over what `agent` says.
    pub world: Option<WorldFile>,
    /// The agents' map cell size, metres, over what `agent` says (`None`: the agent config's,
    /// 0.05 m by default). Independent of the world map's resolution.
    pub agent_resolution: Option<f64>,
    /// Where the agents' poses come from, over what `agent` says (`None`: the agent config's).
    pub localization: Option<cairn_agent::logic::Localization>,
}

impl BenchConfig {
    /// `cairn-sim bench`'s defaults on `map`, writing into `out`: 4 robots, all four
    /// strategies, seeds 1 to 5, 900 s, 2 threads, no progress bar, a lossless network, no
    /// trace, no config files.
    pub fn new(map: PathBuf, out: PathBuf) -> Self {
        Self {
            map,
            resolution: None,
            agent_resolution: None,
            localization: None,
            robots: 4,
            strategies: vec![
                Strategy::Hungarian,
                Strategy::Burgard,
                Strategy::Nearest,
                Strategy::Utility,
            ],
            seeds: (1..6).collect(),
            out,
            max_time: 900.0,
            threads: 2,
            progress: false,
            command: String::new(),
            net: Default::default(),
            trace: false,
            coordinator: None,
            agent: None,
            node: None,
            world: None,
        }
    }
}

/// What a bench produced.
#[derive(Debug, Clone)]
pub struct BenchOutcome {
    /// One summary per run, in (strategy, seed) order.
    pub runs: Vec<RunSummary>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// The scenario the bench uses for one run: the lockstep defaults with the bench's choices.
pub fn scenario(
    map: Grid<Cell>,
    robots: usize,
    strategy: Strategy,
    seed: u64,
    max_time: f64,
) -> Scenario {
    Scenario {
        robots,
        strategy,
        seed,
        max_time,
        ..Scenario::new(map)
    }
}

/// The scenario of one run of `cfg`: [`scenario`] with the bench's network, threads per run
/// and config files applied.
pub fn scenario_of(
    cfg: &BenchConfig,
    map: Grid<Cell>,
    strategy: Strategy,
    seed: u64,
    threads: usize,
) -> Scenario {
    let mut sc = Scenario {
        net: cfg.net.clone(),
        threads,
        ..scenario(map, cfg.robots, strategy, seed, cfg.max_time)
    };
    if let Some(a) = &cfg.agent {
        sc.agent = a.clone();
    }
    if let Some(n) = &cfg.node {
        sc.node = n.clone();
    }
    if let Some(r) = cfg.agent_resolution {
        sc.agent.resolution = r;
    }
    if let Some(l) = cfg.localization {
        sc.agent.localization = l;
    }
    // One objective for both sides: the agent file's, else the coordinator file's (`run`
    // refuses two files that disagree), with the gain range capped by the world's laser below.
    if let (None, Some(c)) = (&cfg.agent, &cfg.coordinator) {
        sc.agent.objective = c.objective;
    }
    if let Some(w) = &cfg.world {
        sc.world = w.world(sc.robots, seed);
        sc.scan_rate = w.scan_rate;
        w.inform(&mut sc.agent);
    }
    sc.coordinator = match &cfg.coordinator {
        Some(c) => CoordinatorConfig {
            objective: sc.agent.objective,
            ..c.clone()
        },
        None => runner::coordinator_for(&sc.agent),
    };
    sc
}

/// Runs the bench and writes `report.json`, `report.md` and the PNGs into `cfg.out`.
pub fn run(cfg: &BenchConfig) -> Result<BenchOutcome, BenchError> {
    if cfg.strategies.is_empty() || cfg.seeds.is_empty() {
        return Err(BenchError::Empty);
    }
    if let (Some(a), Some(c)) = (&cfg.agent, &cfg.coordinator)
        && a.objective != c.objective
    {
        return Err(BenchError::Objectives {
            agent: a.objective,
            coordinator: c.objective,
        });
    }
    let loaded = cairn_core::mapio::load_map(&cfg.map, cfg.resolution).map_err(|source| {
        BenchError::Map {
            path: cfg.map.clone(),
            source,
        }
    })?;
    let map = loaded.grid;
    std::fs::create_dir_all(&cfg.out).map_err(|source| BenchError::OutDir {
        path: cfg.out.clone(),
        source,
    })?;
    let jobs: Vec<(Strategy, u64)> = cfg
        .strategies
        .iter()
        .flat_map(|&s| cfg.seeds.iter().map(move |&seed| (s, seed)))
        .collect();
    let bar = if cfg.progress {
        ProgressBar::with_draw_target(Some(jobs.len() as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} runs {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let results: Mutex<Vec<Option<Result<RunOutput, BenchError>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    // The coverage bound of each seed's start, shared by its strategies (outside the timed run).
    let bounds: Mutex<BTreeMap<u64, CoverageBound>> = Mutex::new(BTreeMap::new());
    let next = AtomicUsize::new(0);
    let threads = cfg.threads.clamp(1, jobs.len());
    let per_run = (cfg.threads / threads).max(1);
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(strategy, seed)) = jobs.get(k) else {
                        break;
                    };
                    let sc = scenario_of(cfg, map.clone(), strategy, seed, per_run);
                    let t0 = Instant::now();
                    let out = run_one(&sc, cfg, strategy, seed)
                        .map(|mut o| {
                            o.record.summary.wall_seconds = t0.elapsed().as_secs_f64();
                            o
                        })
                        .and_then(|mut o| {
                            let b = bound_of(&bounds, &sc).map_err(|source| BenchError::Run {
                                strategy,
                                seed,
                                source,
                            })?;
                            let summary = &mut o.record.summary;
                            (summary.t50_bound, summary.t90_bound, summary.t99_bound) =
                                (b.t50, b.t90, b.t99);
                            Ok(o)
                        });
                    if let Ok(o) = &out {
                        bar.set_message(format!(
                            "{strategy} seed {seed}: coverage {:.1} % at {:.0} s",
                            100.0 * o.record.summary.coverage,
                            o.record.summary.sim_seconds
                        ));
                    }
                    bar.inc(1);
                    if let Ok(mut r) = results.lock() {
                        r[k] = Some(out);
                    }
                }
            });
        }
    });
    bar.finish_and_clear();
    let results = results.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut outputs = Vec::with_capacity(jobs.len());
    for (k, r) in results.into_iter().enumerate() {
        match r {
            Some(r) => outputs.push(r?),
            None => {
                // A worker thread died before storing its result: report it as a run failure.
                let (strategy, seed) = jobs[k];
                return Err(BenchError::Run {
                    strategy,
                    seed,
                    source: LockstepError::Aborted,
                });
            }
        }
    }
    write_outputs(cfg, &map, &outputs)
}

/// The coverage bound of `sc`'s start, from `cache` or computed into it.
fn bound_of(
    cache: &Mutex<BTreeMap<u64, CoverageBound>>,
    sc: &Scenario,
) -> Result<CoverageBound, LockstepError> {
    if let Some(b) = cache.lock().ok().and_then(|c| c.get(&sc.seed).copied()) {
        return Ok(b);
    }
    let b = runner::coverage_bound(sc)?;
    if let Ok(mut c) = cache.lock() {
        c.insert(sc.seed, b);
    }
    Ok(b)
}

/// One run, traced into `cfg.out` when `cfg.trace` is set.
fn run_one(
    sc: &Scenario,
    cfg: &BenchConfig,
    strategy: Strategy,
    seed: u64,
) -> Result<RunOutput, BenchError> {
    let failed = |source| BenchError::Run {
        strategy,
        seed,
        source,
    };
    if !cfg.trace {
        return runner::run(sc).map_err(failed);
    }
    let mut lines = String::new();
    let out = runner::run_observed(sc, |snap| {
        lines.push_str(&trace_line(snap));
        lines.push('\n');
    })
    .map_err(failed)?;
    let path = cfg.out.join(format!("trace-{strategy}-seed{seed}.jsonl"));
    report::write_file(&path, &lines)?;
    Ok(out)
}

fn trace_line(snap: &runner::Snapshot<'_>) -> String {
    // Centimetres are plenty for reading a trace and keep the lines short.
    let cm = |v: f64| (v * 100.0).round() / 100.0;
    let robots: Vec<serde_json::Value> = snap
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let s = n.agent().status();
            let truth = snap.world.true_pose(i).ok();
            serde_json::json!({
                "id": i,
                "x": truth.map(|p| cm(p.x)),
                "y": truth.map(|p| cm(p.y)),
                "phase": format!("{:?}", s.phase),
                "active": format!("{:?}", s.active),
                "goal": s.goal.map(|g| [cm(g[0]), cm(g[1])]),
                "goal_target": s.goal_target,
                "targets": s.targets,
                "assignment": s.assignment,
                "stalls": s.stalls,
                "vanished": s.vanished_goals,
                "plans": s.plans,
                "cycles": s.cycles,
            })
        })
        .collect();
    serde_json::json!({
        "t": (snap.t * 10.0).round() / 10.0,
        "coverage": snap.coverage,
        "robots": robots,
    })
    .to_string()
}

/// Writes report.json, report.md and the PNGs for `outputs` into `cfg.out` (also used by the
/// live world, `cairn-sim world`, so the demo reports exactly like the bench).
pub fn write_outputs(
    cfg: &BenchConfig,
    map: &Grid<Cell>,
    outputs: &[RunOutput],
) -> Result<BenchOutcome, BenchError> {
    let runs: Vec<RunSummary> = outputs.iter().map(|o| o.record.summary.clone()).collect();
    let mut files = Vec::new();
    let json_path = cfg.out.join("report.json");
    report::write_file(&json_path, &report::to_json(&runs)?)?;
    files.push(json_path);

    let mut images = Vec::new();
    // Strategies in the order given on the command line.
    let mut curves: Vec<plot::StrategyCurves> = Vec::new();
    for o in outputs {
        let name = &o.record.summary.strategy;
        let curve = o.record.coverage_curve.clone();
        match curves.iter_mut().find(|(n, _)| n == name) {
            Some((_, v)) => v.push(curve),
            None => curves.push((name.clone(), vec![curve])),
        }
    }
    let t_max = outputs
        .iter()
        .map(|o| o.record.summary.sim_seconds)
        .fold(0.0, f64::max);
    let cov_path = cfg.out.join("coverage.png");
    let drawn = plot::coverage_plot(&cov_path, &curves, t_max)?;
    images.push((
        "coverage.png".to_owned(),
        match drawn {
            plot::Drawn::WithText => "Coverage against sim time: median over seeds (line), min–max (band)".to_owned(),
            plot::Drawn::WithoutText => "Coverage against sim time (drawn without text: no font found); colours in the order of --strategies: blue, orange, green, red".to_owned(),
        },
    ));
    files.push(cov_path);

    let scale = (1200 / map.width().max(map.height()).max(1)).clamp(1, 8);
    for o in outputs {
        let s = &o.record.summary;
        // One map per strategy: the first seed's run.
        if Some(&s.seed) != cfg.seeds.first() {
            continue;
        }
        let file = format!("map-{}-seed{}.png", s.strategy, s.seed);
        let path = cfg.out.join(&file);
        plot::map_plot(&path, &o.merged_map, &o.record.trajectories, scale)?;
        images.push((
            file,
            format!(
                "{} seed {}: final merged map with each robot's trajectory in its own colour",
                s.strategy, s.seed
            ),
        ));
        files.push(path);
    }

    // What the robots' footprint can reach of this map, so a reader sees at once whether
    // doors are shut to it (`cairn-sim map info --robot-radius`).
    let footprint = cairn_core::Footprint {
        radius: cfg
            .world
            .as_ref()
            .map_or(crate::world::VehicleConfig::default().radius, |w| {
                w.vehicle.radius
            }),
        clearance: cfg
            .agent
            .as_ref()
            .map_or(crate::world::WorldConfig::default().clearance, |a| {
                a.avoid.safety_margin
            }),
    };
    let ctx = ReportContext {
        map: cfg.map.display().to_string(),
        size: (map.width(), map.height()),
        resolution: map.resolution(),
        reachable_cells: outputs.first().map_or(0, |o| o.reachable_cells),
        passability: crate::world::passability(map, footprint).ok(),
        robots: cfg.robots,
        max_time: cfg.max_time,
        command: cfg.command.clone(),
        images,
    };
    let md_path = cfg.out.join("report.md");
    report::write_file(&md_path, &report::to_markdown(&runs, &ctx))?;
    files.push(md_path);
    Ok(BenchOutcome { runs, files })
}

/// Parses a comma-separated list of seeds, with `a..b` ranges (`b` excluded): `1,2,5..8`.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        if let Some((a, b)) = part.split_once("..") {
            let a: u64 = a.parse().map_err(|_| format!("bad seed range {part:?}"))?;
            let b: u64 = b.parse().map_err(|_| format!("bad seed range {part:?}"))?;
            if b <= a || b - a > 10_000 {
                return Err(format!("seed range {part:?} is empty or too long"));
            }
            out.extend(a..b);
        } else {
            out.push(part.parse().map_err(|_| format!("bad seed {part:?}"))?);
        }
    }
    if out.is_empty() {
        return Err("no seeds given".to_owned());
    }
    Ok(out)
}

/// Parses a comma-separated list of strategy names.
pub fn parse_strategies(s: &str) -> Result<Vec<Strategy>, String> {
    let v: Result<Vec<Strategy>, _> = s
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(str::parse)
        .collect();
    let v = v.map_err(|e| e.to_string())?;
    if v.is_empty() {
        return Err("no strategies given".to_owned());
    }
    Ok(v)
}

/// The folder part of a path for messages.
pub fn display_dir(p: &Path) -> String {
    p.display().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_and_strategies_parse() {
        assert_eq!(parse_seeds("1,2, 5..8").unwrap(), vec![1, 2, 5, 6, 7]);
        assert!(parse_seeds("x").is_err());
        assert!(parse_seeds("5..5").is_err());
        assert_eq!(
            parse_strategies("hungarian,nearest").unwrap(),
            vec![Strategy::Hungarian, Strategy::Nearest]
        );
        assert!(parse_strategies("hungarian,magic").is_err());
    }

    #[test]
    fn config_files_shape_each_runs_scenario() {
        let map = Grid::filled(
            cairn_core::GridGeometry::new(20, 20, 0.1, [0.0, 0.0]),
            Cell::Free,
        );
        let mut cfg = BenchConfig {
            robots: 3,
            max_time: 10.0,
            ..BenchConfig::new(PathBuf::new(), PathBuf::new())
        };
        let plain = scenario_of(&cfg, map.clone(), Strategy::Hungarian, 4, 1);
        assert_eq!(plain.agent, Scenario::new(map.clone()).agent);
        assert_eq!(plain.coordinator, Scenario::new(map.clone()).coordinator);

        cfg.world = Some(
            WorldFile::parse(
                "scan_rate = 5.0\n[vehicle]\nradius = 0.3\n[laser]\nrange_max = 3.5\n",
                "w",
            )
            .unwrap(),
        );
        cfg.agent = Some(toml::from_str("robot_radius = 0.1\n[objective]\nalpha = 2.0\n").unwrap());
        cfg.node = Some(cairn_agent::node::NodeConfig {
            control_rate: 5.0,
            ..Default::default()
        });
        let sc = scenario_of(&cfg, map.clone(), Strategy::Nearest, 4, 1);
        assert_eq!((sc.scan_rate, sc.node.control_rate), (5.0, 5.0));
        assert_eq!(
            (sc.world.vehicle.radius, sc.world.laser.range_max),
            (0.3, 3.5)
        );
        // The world's footprint and range win over the agent file's; the gain range is capped.
        assert_eq!(sc.agent.robot_radius, 0.3);
        assert_eq!(sc.agent.sensor.max_range, 3.5);
        assert_eq!(sc.agent.objective.gain_range, 3.5);
        assert_eq!(sc.agent.objective.alpha, 2.0);
        assert_eq!(
            (
                sc.coordinator.objective.alpha,
                sc.coordinator.objective.gain_range
            ),
            (2.0, 3.5)
        );

        // A coordinator file's settings win, but for the objective, which is the agents'.
        let own = cairn_coordinator::logic::CoordinatorConfig {
            keep_bonus: 9.0,
            ..Default::default()
        };
        cfg.coordinator = Some(own.clone());
        let sc = scenario_of(&cfg, map.clone(), Strategy::Hungarian, 4, 1);
        assert_eq!(sc.coordinator.keep_bonus, 9.0);
        assert_eq!(sc.coordinator.objective, sc.agent.objective);
        // Without an agent file, the agents take the coordinator file's objective.
        cfg.agent = None;
        let mut own = own;
        own.objective.alpha = 7.0;
        cfg.coordinator = Some(own);
        let sc = scenario_of(&cfg, map, Strategy::Hungarian, 4, 1);
        assert_eq!(sc.agent.objective.alpha, 7.0);
        assert_eq!(sc.coordinator.objective, sc.agent.objective);
    }
}
