//! `cairn-coordinator`: the fleet coordinator daemon and its tools.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(name = "cairn-coordinator", version, about = "Cairn fleet coordinator")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve a LAPMAT1 cost matrix REPS times, printing `<solve_ms> <total_cost>` per solve.
    Solve {
        /// Cost matrix in the LAPMAT1 format.
        file: PathBuf,
        /// How many times to solve it.
        reps: u32,
    },
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Solve { file, reps } => cairn_coordinator::solve::run(&file, reps),
    }
}
