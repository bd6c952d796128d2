//! `cairn-coordinator`: the fleet coordinator daemon and its tools.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use cairn_coordinator::config::{Clock, CoordinatorFile};
use cairn_coordinator::logic::Strategy;

#[derive(Debug, Parser)]
#[command(
    name = "cairn-coordinator",
    version,
    about = "Cairn fleet coordinator: collects the robots' bids, assigns targets exactly each round, \
             broadcasts the assignments over zenoh, and reassigns when a robot is lost"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the coordinator daemon until SIGINT/SIGTERM.
    ///
    /// By default its zenoh session is a router on tcp/127.0.0.1:7447, so agents and the
    /// simulator connect to it and nothing else is needed.
    Run(RunArgs),
    /// Write everything a secured fleet needs into --out: users and passwords, the router's
    /// access control (robot N's agent may publish only robot N's agent keys, its driver only
    /// its sensor keys, only the coordinator coord/**, the viewer nothing), the coordinator's
    /// config and one identity file per agent, driver, simulator and viewer.
    FleetInit {
        /// Fleet name.
        #[arg(long)]
        fleet: String,
        /// Number of robots (ids 0..N).
        #[arg(long)]
        robots: u32,
        /// Output folder (created).
        #[arg(long)]
        out: PathBuf,
        /// The router's endpoint: the coordinator listens there, everyone else connects.
        #[arg(long, default_value = "tcp/127.0.0.1:7447")]
        endpoint: String,
        /// The robots run ROS 2 on this ROS_DOMAIN_ID (agents with --ros2, each robot's topics
        /// in /robotN): the access control gets rules for their rmw_zenoh keys.
        #[arg(long)]
        ros2_domain_id: Option<u32>,
    },
    /// Solve a LAPMAT1 cost matrix REPS times, printing `<solve_ms> <total_cost>` per solve.
    Solve {
        /// Cost matrix in the LAPMAT1 format.
        file: PathBuf,
        /// How many times to solve it.
        reps: u32,
    },
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Config file (TOML; annotated example: deploy/coordinator.toml). Without it, defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Fleet name (overrides the config file).
    #[arg(long)]
    fleet: Option<String>,
    /// Listen on this endpoint as an embedded router, e.g. tcp/127.0.0.1:7447.
    #[arg(long, conflicts_with = "connect")]
    listen: Option<String>,
    /// Connect to an existing zenoh router instead of embedding one.
    #[arg(long)]
    connect: Option<String>,
    /// Clock source: system (UNIX time) or sim (cairn-sim's ground-truth time).
    #[arg(long, value_parser = parse_clock)]
    clock: Option<Clock>,
    /// Strategy: hungarian or burgard.
    #[arg(long, value_parser = parse_strategy)]
    strategy: Option<Strategy>,
    /// Seconds between periodic rounds (overrides logic.round_period).
    #[arg(long)]
    round_period: Option<f64>,
    /// Log JSON lines instead of text.
    #[arg(long)]
    log_json: bool,
    #[command(flatten)]
    run: cairn_transport::RunFlags,
}

fn parse_clock(s: &str) -> Result<Clock, String> {
    match s {
        "system" => Ok(Clock::System),
        "sim" => Ok(Clock::Sim),
        _ => Err(format!("unknown clock {s:?} (system or sim)")),
    }
}

fn parse_strategy(s: &str) -> Result<Strategy, String> {
    s.parse::<Strategy>()
        .ok()
        .filter(|s| s.is_coordinated())
        .ok_or_else(|| format!("unknown strategy {s:?} (hungarian or burgard)"))
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Solve { file, reps } => cairn_coordinator::solve::run(&file, reps),
        Command::FleetInit {
            fleet,
            robots,
            out,
            endpoint,
            ros2_domain_id,
        } => cairn_coordinator::fleet_init::run(&cairn_coordinator::fleet_init::FleetInit {
            fleet,
            robots,
            out,
            endpoint,
            ros2_domain: ros2_domain_id,
        })
        .map(|files| {
            for f in files {
                println!("{}", f.display());
            }
        }),
        Command::Run(args) => {
            cairn_transport::init_logging(args.log_json);
            run(args)
        }
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            eprintln!("cairn-coordinator: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(args: RunArgs) -> anyhow::Result<()> {
    let mut file = match &args.config {
        Some(p) => CoordinatorFile::load(p)?,
        None => CoordinatorFile::default(),
    };
    if let Some(f) = args.fleet {
        file.fleet = f;
    }
    if let Some(l) = args.listen {
        file.zenoh.mode = cairn_transport::Mode::Router;
        file.zenoh.listen = vec![l];
        file.zenoh.connect.clear();
    }
    if let Some(c) = args.connect {
        file.zenoh.mode = cairn_transport::Mode::Client;
        file.zenoh.connect = vec![c];
        file.zenoh.listen.clear();
        file.zenoh.wait_for_router = true;
    }
    if let Some(c) = args.clock {
        file.clock = c;
    }
    if let Some(s) = args.strategy {
        file.logic.strategy = s;
    }
    if let Some(p) = args.round_period {
        file.logic.round_period = p;
    }
    file.validate()?;
    let opts = args.run.options()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(cairn_coordinator::daemon::run(
        file,
        opts,
        cairn_transport::shutdown_signal(),
    ))
}
