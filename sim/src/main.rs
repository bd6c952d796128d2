//! `cairn-sim`: worlds, benchmarks and the demo.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "cairn-sim",
    version,
    about = "Cairn simulator, benchmarks and demo"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Inspect and convert map files.
    Map {
        #[command(subcommand)]
        command: MapCommand,
    },
    /// Run every (strategy, seed) pair in the lockstep simulator and write a report.
    ///
    /// Writes DIR/report.json (one object per run), DIR/report.md (tables and plots),
    /// DIR/coverage.png and one DIR/map-<strategy>-seed<seed>.png per strategy. Each run also
    /// gets t50_bound, t90_bound and t99_bound: the fastest any fleet leaving from its start
    /// could have seen those fractions (straight to where each cell is in sight, at the speed
    /// limit); report.md sets each strategy's t99 against it.
    Bench(BenchArgs),
    /// Serve N simulated robots over zenoh as real drivers would (odometry, laser scans,
    /// localisation, ground truth; consumes velocity commands).
    ///
    /// Ends when the coverage reaches --end-coverage, at --max-time, or on SIGINT, and then
    /// writes the report (as `bench` does) into --out if given.
    World(WorldArgs),
    /// Run the whole live system as separate processes on loopback: the coordinator, one agent
    /// per robot and the world, with a progress bar; writes the report and every process's log
    /// into --out. Exits 0 when every process ended cleanly and the coverage was reached.
    ///
    /// Needs cairn-agent and cairn-coordinator next to cairn-sim: `cargo build --release --bins`.
    Demo(DemoArgs),
    /// Run the live system (real processes over zenoh on loopback) under a fault plan and write
    /// DIR/verdict.json: coverage, t99, double assignments, map agreement, rejected inputs per
    /// process, crashes, reassignment latency of killed robots, sync after partitions heal, and
    /// each of the plan's expectations with pass/fail. Exits 0 only if every expectation passed.
    ///
    /// Plans (TOML) are documented in deploy/faults/README.md; examples in deploy/faults/.
    /// Needs cairn-agent and cairn-coordinator next to cairn-sim: `cargo build --release --bins`.
    Faults(FaultsArgs),
    /// Run the agent's SLAM on a recorded CARMEN laser log (FLASER lines with odometry), offline.
    ///
    /// Writes DIR/trajectory.tum (one pose per scan, the log's timestamps), DIR/map.png,
    /// DIR/map.yaml + map.pgm and DIR/slam.json (counters, time per scan, real-time factor);
    /// with --reference also DIR/ate.json (ate_rmse, rpe_rmse, matched: TUM metrics after the
    /// best rigid alignment). Prints the summary as JSON.
    ///
    /// Example: cairn-sim slam --log datasets/csail/csail.clf
    /// --reference datasets/csail/csail.reference.tum --out out/slam
    Slam(SlamArgs),
    /// Plan coverage of a map for a tool of width W and N robots, drive the fleet along the
    /// plans in the lockstep world (the agents' follower and safety envelope), and write
    /// DIR/cover.json (per robot the planned and driven path as [x, y] lists in the map frame,
    /// tool width, times, metrics), DIR/cover.md and PNGs (cells, tour, paths, passes).
    ///
    /// With --bench: plan every shipped map (under --maps-dir) for W = 0.3 and 0.6 m with
    /// every planner, print the table and write DIR/bench.md and DIR/bench.json.
    Cover(CoverArgs),
}

#[derive(Debug, clap::Args)]
struct CoverArgs {
    /// The map: a ROS map_server `.yaml`, a bare `.pgm`/`.png`, or a Moving AI `.map` file.
    #[arg(long, required_unless_present = "bench")]
    map: Option<PathBuf>,
    /// Cell size in metres, for files that carry none (bare images, `.map`).
    #[arg(long)]
    resolution: Option<f64>,
    /// Width of the strip the tool sweeps, metres.
    #[arg(long, default_value_t = 0.3, value_name = "M")]
    tool_width: f64,
    /// Robots (placed by the world's seeded start placement).
    #[arg(long, default_value_t = 4)]
    robots: usize,
    /// Root seed of the world.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Planner: boustrophedon, lawnmower or stc.
    #[arg(long, default_value = "boustrophedon")]
    method: String,
    /// Output folder (created if missing).
    #[arg(long, default_value = "cairn-cover")]
    out: PathBuf,
    /// Plan every shipped map with every planner and print a table instead.
    #[arg(long)]
    bench: bool,
    /// With --bench: the folder of the shipped maps.
    #[arg(long, default_value = "maps")]
    maps_dir: PathBuf,
    /// With --bench: only maps whose id contains this.
    #[arg(long)]
    only: Option<String>,
}

#[derive(Debug, clap::Args)]
struct SlamArgs {
    /// The CARMEN log (.clf).
    #[arg(long)]
    log: PathBuf,
    /// A reference trajectory in the TUM format to score against (matched by time within
    /// 0.02 s).
    #[arg(long, value_name = "FILE")]
    reference: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(long, default_value = "cairn-slam")]
    out: PathBuf,
    /// Readings at or beyond this are "no return", metres (SICK lasers log 81.91).
    #[arg(long, default_value_t = 81.9, value_name = "M")]
    range_max: f64,
    /// Map cell size, metres.
    #[arg(long, default_value_t = 0.05, value_name = "M")]
    resolution: f64,
    /// Beams are used up to this range, metres (longer ones clear free space up to it).
    #[arg(long, default_value_t = 20.0, value_name = "M")]
    max_range: f64,
    /// Laser mounting in the robot frame: x, y (metres), yaw (radians).
    #[arg(long, num_args = 3, value_names = ["X", "Y", "YAW"], allow_negative_numbers = true)]
    sensor_offset: Option<Vec<f64>>,
}

#[derive(Debug, clap::Args)]
struct FaultsArgs {
    /// The fault plan (TOML), e.g. deploy/faults/loss30.toml.
    #[arg(long)]
    plan: PathBuf,
    /// Output folder (created if missing): verdict.json, report.json/md, PNGs, logs/, metrics/.
    #[arg(long, default_value = "cairn-faults")]
    out: PathBuf,
    /// Wall-clock limit, seconds.
    #[arg(long, default_value_t = 600.0)]
    wall_limit: f64,
    /// Folder with cairn-agent and cairn-coordinator (default: next to cairn-sim).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Run the fleet secured: identities and access control from `cairn-coordinator
    /// fleet-init` (in OUT/fleet); the plan's `rogue_session` and `wrong_identity` attacks need
    /// it.
    #[arg(long)]
    secure: bool,
}

/// The map flags of `world` and `bench`.
#[derive(Debug, clap::Args)]
struct MapArgs {
    /// The world: a ROS map_server `.yaml`, a bare `.pgm`/`.png`, or a Moving AI `.map` file.
    #[arg(long)]
    map: PathBuf,
    /// Cell size in metres, for files that carry none (bare images, `.map`).
    #[arg(long)]
    resolution: Option<f64>,
}

#[derive(Debug, clap::Args)]
struct WorldArgs {
    #[command(flatten)]
    world_map: MapArgs,
    /// Robots (ids 0..N).
    #[arg(long, default_value_t = 4)]
    robots: usize,
    /// Root seed (start placement, odometry, laser and localisation noise).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// zenoh router to connect to.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    connect: String,
    /// Join zenoh as this identity file says (its `[zenoh]` table, with credentials: the
    /// `sim.toml` of `cairn-coordinator fleet-init`) instead of --connect.
    #[arg(long, value_name = "FILE", conflicts_with = "connect")]
    zenoh_config: Option<PathBuf>,
    /// Fleet name.
    #[arg(long, default_value = "cairn")]
    fleet: String,
    /// Real-time factor: simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Time limit, sim seconds.
    #[arg(long, default_value_t = 900.0)]
    max_time: f64,
    /// End the run when this fraction of the reachable free cells has been observed.
    #[arg(long, default_value_t = 0.99)]
    end_coverage: f64,
    /// Coverage does not end the run before this sim time, seconds (the time limit still does).
    #[arg(long, default_value_t = 0.0)]
    min_time: f64,
    /// Write the report (report.json, report.md, PNGs) here at the end.
    #[arg(long)]
    out: Option<PathBuf>,
    /// After the run ends, hold the robots still this many sim seconds (the second half with
    /// the lasers off, the clock going on) so the agents finish publishing and syncing their maps.
    #[arg(long, default_value_t = 0.0)]
    settle: f64,
    /// Strategy name to put in the report.
    #[arg(long, default_value = "hungarian")]
    label: String,
    /// The robots' speed limit, m/s, for the report's lower bound on t50/t90/t99 (this process
    /// does not see the agents' settings). Default: the agents' default `motion.max_v`.
    #[arg(long)]
    bound_speed: Option<f64>,
    /// The simulated robots' hardware from this file: vehicles, laser and scan rate, odometry
    /// and localisation noise, start placement (annotated: deploy/world.toml; keys it leaves out
    /// keep their defaults).
    #[arg(long, value_name = "FILE")]
    world_config: Option<PathBuf>,
    /// What the robots' localisation topic carries: `truth` (the true pose plus the world
    /// file's noise, at 10 Hz) or `slam` (only each robot's exact start pose, until it moves:
    /// for agents with `localization = "slam"`).
    #[arg(long, value_enum, default_value = "truth")]
    localization: LocalizationArg,
    /// Serve the robots as ROS 2 drivers on rmw_zenoh (`/robot<i>/scan`, `odom`, `tf`,
    /// `tf_static`; obey `/robot<i>/cmd_vel`) instead of Cairn's robot keys, for agents run
    /// with `--ros2`.
    #[arg(long)]
    ros2: bool,
    /// ROS_DOMAIN_ID with --ros2 (default: the environment variable, else 0).
    #[arg(long, requires = "ros2")]
    ros_domain_id: Option<u32>,
}

#[derive(Debug, clap::Args)]
struct DemoArgs {
    /// The world map.
    #[arg(long, default_value = "maps/turtlebot3/maps/map_office_raw.yaml")]
    map: PathBuf,
    /// Cell size in metres, for files that carry none (bare images, `.map`).
    #[arg(long)]
    resolution: Option<f64>,
    /// Robots.
    #[arg(long, default_value_t = 4)]
    robots: usize,
    /// Output folder (created if missing).
    #[arg(long, default_value = "cairn-demo")]
    out: PathBuf,
    /// Strategy: hungarian, burgard (coordinator rounds), nearest or utility (agents alone).
    #[arg(long, default_value = "hungarian")]
    strategy: String,
    /// Root seed of the world.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Real-time factor of the world.
    #[arg(long, default_value_t = 4.0)]
    rate: f64,
    /// Time limit, sim seconds.
    #[arg(long, default_value_t = 400.0)]
    max_time: f64,
    /// The world ends the run at this coverage.
    #[arg(long, default_value_t = 0.99)]
    end_coverage: f64,
    /// The demo succeeds at this coverage or more.
    #[arg(long, default_value_t = 0.95)]
    min_coverage: f64,
    /// Wall-clock limit, seconds.
    #[arg(long, default_value_t = 300.0)]
    wall_limit: f64,
    /// Folder with cairn-agent and cairn-coordinator (default: next to cairn-sim).
    #[arg(long)]
    bin_dir: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// The simulated robots' hardware, handed to the world process (annotated:
    /// deploy/world.toml); checked before anything starts.
    #[arg(long, value_name = "FILE")]
    world_config: Option<PathBuf>,
    /// Where the agents' poses come from: `truth` (the world's localisation topic) or `slam`
    /// (each agent's own SLAM; the world publishes only the start poses).
    #[arg(long, value_enum, default_value = "truth")]
    localization: LocalizationArg,
    /// Run the fleet secured: identities and access control from `cairn-coordinator
    /// fleet-init` (written to OUT/fleet); each process logs in as itself and may publish only
    /// its own keys.
    #[arg(long)]
    secure: bool,
    /// Every robot on the ROS 2 interface: the world serves the robots as ROS 2 drivers on
    /// rmw_zenoh and the agents run with `--ros2`; the coordinator stays on Cairn's keys.
    #[arg(long)]
    ros2: bool,
    /// Serve the live view of the run (cairn-view) on this address, e.g. 127.0.0.1:8080; the
    /// URL is printed once the page is up.
    #[arg(long, value_name = "ADDR")]
    view: Option<String>,
    /// Do not record the run into OUT/recording.mcap (recorded by default; replay with
    /// `cairn-view --replay OUT/recording.mcap`, or open it in Foxglove).
    #[arg(long)]
    no_record: bool,
}

#[derive(Debug, clap::Args)]
struct BenchArgs {
    #[command(flatten)]
    world_map: MapArgs,
    /// Robots per run.
    #[arg(long, default_value_t = 4)]
    robots: usize,
    /// Comma-separated strategies: hungarian, burgard, nearest, utility.
    #[arg(long, default_value = "hungarian,burgard,nearest,utility")]
    strategies: String,
    /// Comma-separated root seeds; `a..b` is a range (b excluded), e.g. `1..6`.
    #[arg(long, default_value = "1..6")]
    seeds: String,
    /// Output folder (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Time limit per run, sim seconds.
    #[arg(long, default_value_t = 900.0)]
    max_time: f64,
    /// The agents' map cell size, metres (default: the agent config's, 0.05). Independent of
    /// the world map's cell size: a world drawn at 0.8 m per cell is mapped at this one.
    #[arg(long, value_name = "M")]
    agent_resolution: Option<f64>,
    /// Threads: runs in parallel, and the spare ones step a run's agents side by side when there
    /// are fewer runs than threads (each run is deterministic; the output does not depend on it).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Apply this fault plan's [network] section (loss, delay, partitions, radio range) to the
    /// simulated network, exactly as `cairn-sim faults` applies it to the live processes.
    #[arg(long, value_name = "FILE")]
    plan: Option<PathBuf>,
    /// Also write DIR/trace-<strategy>-seed<seed>.jsonl: each simulated second, the coverage
    /// and every robot's position, phase, goal (with the coordinator's target id when it is an
    /// assignment) and target count (for diagnosing a run).
    #[arg(long)]
    trace: bool,
    /// Coordinator logic for every run from this config file's `[logic]` section (format:
    /// deploy/coordinator.toml; keys it leaves out keep their defaults); the strategy is still
    /// each run's. Default: the lockstep defaults, which match the agents'.
    #[arg(long, value_name = "FILE")]
    coordinator_config: Option<PathBuf>,
    /// The agents' logic for every run from this agent config file's `[agent]` section, and its
    /// driver settings (`control_rate`, `digest_period`, ...; format: deploy/agent.toml; keys it
    /// leaves out keep their defaults); the mode is still each run's strategy. Its `resolution`
    /// is the agents' own map cell size (default 0.05 m), whatever the world map's.
    /// Agents and coordinator share one objective (`[agent.objective]`, or the
    /// coordinator file's `[logic.objective]` without this flag); two files that disagree are
    /// refused.
    #[arg(long, value_name = "FILE")]
    agent_config: Option<PathBuf>,
    /// The simulated robots' hardware for every run from this file: vehicles, laser and scan
    /// rate, odometry and localisation noise, start placement (annotated: deploy/world.toml;
    /// keys it leaves out keep their defaults).
    #[arg(long, value_name = "FILE")]
    world_config: Option<PathBuf>,
    /// Where the agents' poses come from: `truth` (the simulator's localisation, truth plus
    /// noise, at 10 Hz) or `slam` (the agents' own SLAM on odometry and laser; the simulator
    /// gives each robot its exact start pose until it moves, and no localisation after).
    /// Overrides the agent config's `localization`. report.json has each run's ATE, RPE and map
    /// accuracy.
    #[arg(long, value_enum)]
    localization: Option<LocalizationArg>,
}

/// `--localization`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum LocalizationArg {
    /// The simulator's localisation.
    Truth,
    /// The agents' own SLAM from a known start.
    Slam,
}

impl From<LocalizationArg> for cairn_agent::logic::Localization {
    fn from(a: LocalizationArg) -> Self {
        match a {
            LocalizationArg::Truth => Self::External,
            LocalizationArg::Slam => Self::Slam,
        }
    }
}

#[derive(Debug, Subcommand)]
enum MapCommand {
    /// Print one JSON object with the map's size, resolution and cell counts.
    Info {
        /// A ROS map_server `.yaml`, a bare `.pgm`/`.png`, or a Moving AI `.map` file.
        path: PathBuf,
        /// Cell size in metres: required for a bare image; a `.map` defaults to 0.2; a `.yaml`
        /// sets its own (a different value here is an error).
        #[arg(long)]
        resolution: Option<f64>,
        /// Also report, under "robot", what a disc robot of this radius (metres) can reach:
        /// the fraction of the free space its body covers from the largest region it can drive
        /// in, the narrowest passage on the way, and the widest passage into the free space it
        /// cannot reach (the footprint model the simulator and the agents share).
        #[arg(long, value_name = "M")]
        robot_radius: Option<f64>,
        /// With --robot-radius: the gap the robot keeps from walls, metres (the agents'
        /// `avoid.safety_margin`); it drives as a disc of radius + clearance.
        #[arg(
            long,
            value_name = "M",
            default_value_t = 0.035,
            requires = "robot_radius"
        )]
        clearance: f64,
    },
    /// Convert a map: OUT ending in .yaml writes ROS map_server YAML + PGM, .png an 8-bit PNG.
    Convert {
        /// A ROS map_server `.yaml`, a bare `.pgm`/`.png`, or a Moving AI `.map` file.
        input: PathBuf,
        /// The file to write (`.yaml`/`.yml` or `.png`).
        output: PathBuf,
        /// Cell size in metres: required for a bare image; a `.map` defaults to 0.2; a `.yaml`
        /// sets its own (a different value here is an error).
        #[arg(long)]
        resolution: Option<f64>,
    },
}

/// Creates `out` and proves it writable before a run starts: a bad `--out` fails at once,
/// not after the simulation.
fn probe_out(out: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context as _;
    cairn_core::fsio::probe_dir(out)
        .with_context(|| format!("--out {} is not a writable directory", out.display()))
}

fn slam(args: SlamArgs) -> anyhow::Result<()> {
    probe_out(&args.out)?;
    let mut config = cairn_slam::SlamConfig {
        resolution: args.resolution,
        ..Default::default()
    };
    config.sensor.max_range = args.max_range;
    if let Some(o) = args.sensor_offset {
        config.sensor.sensor_offset = [o[0], o[1], o[2]];
    }
    let summary = cairn_sim::slamcmd::run(&cairn_sim::slamcmd::SlamRun {
        log: args.log,
        reference: args.reference,
        out: args.out,
        range_max: args.range_max,
        config,
    })?;
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Map { command } => match command {
            MapCommand::Info {
                path,
                resolution,
                robot_radius,
                clearance,
            } => {
                let robot = robot_radius.map(|radius| cairn_core::Footprint { radius, clearance });
                let json = cairn_sim::mapcmd::info(&path, resolution, robot)?;
                println!("{json}");
                Ok(())
            }
            MapCommand::Convert {
                input,
                output,
                resolution,
            } => cairn_sim::mapcmd::convert(&input, &output, resolution),
        },
        Command::Bench(args) => bench(args),
        Command::World(args) => world(args),
        Command::Demo(args) => demo(args),
        Command::Faults(args) => faults(args),
        Command::Slam(args) => slam(args),
        Command::Cover(args) => cover(args),
    }
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?)
}

fn world(args: WorldArgs) -> anyhow::Result<()> {
    cairn_transport::init_logging(false);
    if let Some(out) = &args.out {
        probe_out(out)?;
    }
    let file =
        cairn_sim::world::WorldFile::from_flag(args.world_config.as_deref())?.unwrap_or_default();
    let (world, scan_rate) = (file.world(args.robots, args.seed), file.scan_rate);
    let cfg = cairn_sim::live::LiveConfig {
        map: args.world_map.map,
        resolution: args.world_map.resolution,
        robots: args.robots,
        seed: args.seed,
        fleet: args.fleet,
        zenoh: match &args.zenoh_config {
            Some(f) => cairn_coordinator::fleet_init::IdentityFile::load(f)?.zenoh,
            None => cairn_transport::ZenohSettings::client(args.connect),
        },
        rate: args.rate,
        max_time: args.max_time,
        end_coverage: args.end_coverage,
        min_time: args.min_time,
        settle: args.settle,
        out: args.out,
        label: args.label,
        world,
        scan_rate,
        bound_speed: args
            .bound_speed
            .unwrap_or_else(|| cairn_agent::logic::AgentConfig::default().motion.max_v),
        start_pose_only: args.localization == LocalizationArg::Slam,
        ros2: args.ros2.then(|| cairn_transport::ros::Ros2Settings {
            enabled: true,
            domain_id: args.ros_domain_id,
            ..cairn_transport::ros::Ros2Settings::default()
        }),
    };
    let outcome = runtime()?.block_on(cairn_sim::live::run(
        cfg,
        cairn_transport::shutdown_signal(),
    ))?;
    tracing::info!(?outcome, "world finished");
    Ok(())
}

fn demo(args: DemoArgs) -> anyhow::Result<()> {
    use anyhow::Context as _;
    cairn_transport::init_logging(false);
    let strategy = args
        .strategy
        .parse()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .context("--strategy")?;
    let out = args.out.clone();
    let recorded = !args.no_record;
    probe_out(&out)?;
    let cfg = cairn_sim::demo::DemoConfig {
        map: args.map,
        resolution: args.resolution,
        robots: args.robots,
        out: args.out,
        strategy,
        seed: args.seed,
        rate: args.rate,
        max_time: args.max_time,
        end_coverage: args.end_coverage,
        min_coverage: args.min_coverage,
        wall_limit: args.wall_limit,
        bin_dir: args.bin_dir,
        progress: !args.quiet,
        world_config: args.world_config,
        localization: args.localization.into(),
        secure: args.secure,
        ros2: args.ros2,
        view: args.view,
        record: !args.no_record,
    };
    let o = runtime()?.block_on(cairn_sim::demo::run(cfg))?;
    let s = &o.summary;
    let t = |v: Option<f64>| v.map_or("never".to_owned(), |v| format!("{v:.0} s"));
    eprintln!(
        "demo done in {:.0} s wall: coverage {:.1} %, t50 {}, t90 {}, t99 {}, {:.0} sim s, {} robots, {} rounds, {} collisions",
        o.wall_seconds,
        100.0 * s.coverage,
        t(s.t50),
        t(s.t90),
        t(s.t99),
        s.sim_seconds,
        s.robots,
        s.rounds,
        s.collisions
    );
    eprintln!(
        "report: {}/report.md, logs: {}/logs/",
        out.display(),
        out.display()
    );
    if recorded {
        eprintln!(
            "recording: {}/{} (cairn-view --replay FILE, or open it in Foxglove)",
            out.display(),
            cairn_sim::demo::RECORDING
        );
    }
    Ok(())
}

fn faults(args: FaultsArgs) -> anyhow::Result<()> {
    cairn_transport::init_logging(false);
    probe_out(&args.out)?;
    let cfg = cairn_sim::faults::FaultsConfig {
        secure: args.secure,
        plan: args.plan,
        out: args.out.clone(),
        bin_dir: args.bin_dir,
        wall_limit: args.wall_limit,
        progress: !args.quiet,
    };
    let v = runtime()?.block_on(cairn_sim::faults::run(cfg))?;
    let t = |x: Option<f64>| x.map_or("never".to_owned(), |x| format!("{x:.1} s"));
    eprintln!(
        "plan {}: coverage {:.1} %, t99 {}, double assignments {}, map agreement {}, crashes {}",
        v.plan,
        100.0 * v.coverage,
        t(v.t99),
        v.double_assignments,
        v.map_agreement
            .map_or("n/a".to_owned(), |a| format!("{:.2} %", 100.0 * a)),
        v.crashes.len()
    );
    for e in &v.expectations {
        eprintln!(
            "  {} {}: expected {}, got {}",
            if e.pass { "PASS" } else { "FAIL" },
            e.name,
            e.expected,
            e.actual
        );
    }
    eprintln!("verdict: {}/verdict.json", args.out.display());
    if !v.pass {
        eprintln!(
            "cairn-sim faults: plan {}: some expectations failed",
            v.plan
        );
        std::process::exit(1);
    }
    Ok(())
}

fn bench(args: BenchArgs) -> anyhow::Result<()> {
    use anyhow::Context as _;
    let strategies = cairn_sim::bench::parse_strategies(&args.strategies)
        .map_err(anyhow::Error::msg)
        .context("--strategies")?;
    let seeds = cairn_sim::bench::parse_seeds(&args.seeds)
        .map_err(anyhow::Error::msg)
        .context("--seeds")?;
    anyhow::ensure!(args.robots >= 1, "--robots must be at least 1");
    probe_out(&args.out)?;
    anyhow::ensure!(
        args.max_time.is_finite() && args.max_time > 0.0,
        "--max-time must be a positive number of seconds"
    );
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let net = match &args.plan {
        Some(p) => {
            let plan = cairn_faults::FaultPlan::load(p)?;
            anyhow::ensure!(
                plan.network.validate(args.robots as u32).is_ok(),
                "{}: the plan's [network] names robots beyond --robots {}",
                p.display(),
                args.robots
            );
            plan.network
        }
        None => Default::default(),
    };
    let agent_file = match &args.agent_config {
        Some(p) => Some(
            cairn_agent::config::AgentFile::load(p)
                .with_context(|| format!("--agent-config {}", p.display()))?,
        ),
        None => None,
    };
    let cfg = cairn_sim::bench::BenchConfig {
        map: args.world_map.map,
        resolution: args.world_map.resolution,
        robots: args.robots,
        strategies,
        seeds,
        out: args.out,
        max_time: args.max_time,
        threads: args.threads,
        progress: !args.quiet,
        command,
        net,
        trace: args.trace,
        coordinator: match &args.coordinator_config {
            Some(p) => Some(
                cairn_coordinator::config::CoordinatorFile::load(p)
                    .with_context(|| format!("--coordinator-config {}", p.display()))?
                    .logic,
            ),
            None => None,
        },
        agent: agent_file.as_ref().map(|f| f.agent.clone()),
        node: agent_file.as_ref().map(|f| f.node_config()),
        world: cairn_sim::world::WorldFile::from_flag(args.world_config.as_deref())?,
        agent_resolution: args.agent_resolution,
        localization: args.localization.map(Into::into),
    };
    let outcome = cairn_sim::bench::run(&cfg)?;
    for f in &outcome.files {
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}

fn cover(args: CoverArgs) -> anyhow::Result<()> {
    use anyhow::Context as _;
    if args.bench {
        let table = cairn_sim::cover::bench::run(&args.maps_dir, &args.out, args.only.as_deref())?;
        println!("{table}");
        return Ok(());
    }
    let method = match args.method.as_str() {
        "boustrophedon" => cairn_coverage::Method::Boustrophedon,
        "lawnmower" => cairn_coverage::Method::Lawnmower,
        "stc" => cairn_coverage::Method::SpanningTree,
        other => anyhow::bail!("--method {other}: expected boustrophedon, lawnmower or stc"),
    };
    let map = args.map.context("--map is required")?;
    let o = cairn_sim::cover::run(&cairn_sim::cover::CoverRun {
        map,
        resolution: args.resolution,
        tool_width: args.tool_width,
        robots: args.robots,
        seed: args.seed,
        method,
        out: args.out.clone(),
        command: std::env::args().collect::<Vec<_>>().join(" "),
    })?;
    eprintln!(
        "cover: planned swept {:.1} %, length {:.3} x area/W, makespan {:.3} x single/N; driven swept {:.1} %, last robot done after {:.0} s; report {}/cover.md",
        100.0 * o.planned.swept_fraction,
        o.planned.length_ratio,
        o.makespan_ratio,
        100.0 * o.driven.swept_fraction,
        o.makespan_s,
        args.out.display()
    );
    Ok(())
}
