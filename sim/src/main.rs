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
    }
}
