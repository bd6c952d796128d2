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
    /// DIR/coverage.png and one DIR/map-<strategy>-seed<seed>.png per strategy.
    Bench(BenchArgs),
}

#[derive(Debug, clap::Args)]
struct BenchArgs {
    /// The world: a ROS map_server `.yaml`, a bare `.pgm`/`.png`, or a Moving AI `.map` file.
    #[arg(long)]
    map: PathBuf,
    /// Cell size in metres, for files that carry none (bare images, `.map`).
    #[arg(long)]
    resolution: Option<f64>,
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
    /// Runs in parallel (each run is deterministic on its own; the output does not depend on it).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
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

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Map { command } => match command {
            MapCommand::Info { path, resolution } => {
                let json = cairn_sim::mapcmd::info(&path, resolution)?;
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
    }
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
    anyhow::ensure!(
        args.max_time.is_finite() && args.max_time > 0.0,
        "--max-time must be a positive number of seconds"
    );
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let cfg = cairn_sim::bench::BenchConfig {
        map: args.map,
        resolution: args.resolution,
        robots: args.robots,
        strategies,
        seeds,
        out: args.out,
        max_time: args.max_time,
        threads: args.threads,
        progress: !args.quiet,
        command,
    };
    let outcome = cairn_sim::bench::run(&cfg)?;
    for f in &outcome.files {
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}
