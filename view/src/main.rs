//! `cairn-view`: a live web view of a fleet, its recording, and replay.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;

use cairn_view::state::ViewConfig;
use cairn_view::{Config, Source};

/// Cairn fleet view: serves one web page showing the fleet's merged map (tile by tile, from the
/// agents' own tile stream), each robot's pose, trajectory, phase, goal and counters, bids and
/// the coordinator's assignment, and coverage over time. Optionally records every sample of
/// the fleet into an MCAP file (protobuf schemas embedded: Foxglove opens it without a plugin),
/// or replays such a file into the same page.
#[derive(Debug, Parser)]
#[command(name = "cairn-view", version)]
struct Cli {
    /// zenoh router of the fleet, e.g. tcp/127.0.0.1:7447.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    connect: String,
    /// Join zenoh as this identity file's `[zenoh]` table says (e.g. the `viewer.toml` of
    /// `cairn-coordinator fleet-init`) instead of --connect.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["connect", "replay"])]
    zenoh_config: Option<PathBuf>,
    /// Serve the page on this address (port 0 picks a free one; the URL is printed).
    #[arg(long, default_value = "127.0.0.1:8080")]
    listen: String,
    /// Fleet name.
    #[arg(long, default_value = "cairn")]
    fleet: String,
    /// Record every sample of the fleet (all keys, with receive times) into this MCAP file.
    #[arg(long, value_name = "FILE.mcap", conflicts_with = "replay")]
    record: Option<PathBuf>,
    /// Replay this MCAP recording into the page instead of joining a fleet.
    #[arg(long, value_name = "FILE.mcap")]
    replay: Option<PathBuf>,
    /// Replay speed: recorded seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0, requires = "replay")]
    speed: f64,
    /// The agents' map cell size, metres (their config's `resolution`); tiles of another grid
    /// are refused.
    #[arg(long)]
    resolution: Option<f64>,
    /// The agents' map half-width around the origin, metres (their config's `map_extent`);
    /// tiles beyond are refused.
    #[arg(long)]
    map_extent: Option<f64>,
    /// Log JSON lines instead of text.
    #[arg(long)]
    log_json: bool,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    cairn_transport::init_logging(cli.log_json);
    cairn_transport::exit_code("cairn-view", run(cli))
}

/// The `[zenoh]` table of an identity or daemon config file.
fn zenoh_of(path: &std::path::Path) -> anyhow::Result<cairn_transport::ZenohSettings> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let table: toml::Table =
        toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let zenoh = table
        .get("zenoh")
        .cloned()
        .with_context(|| format!("{} has no [zenoh] table", path.display()))?;
    zenoh
        .try_into()
        .with_context(|| format!("the [zenoh] table of {}", path.display()))
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let agent = cairn_agent::logic::AgentConfig::default();
    let view = ViewConfig {
        resolution: cli.resolution.unwrap_or(agent.resolution),
        map_extent: cli.map_extent.unwrap_or(agent.map_extent),
    };
    let source = match cli.replay {
        Some(file) => Source::Replay {
            file,
            speed: cli.speed,
        },
        None => Source::Live {
            zenoh: match &cli.zenoh_config {
                Some(f) => zenoh_of(f)?,
                None => cairn_transport::ZenohSettings::client(cli.connect),
            },
            fleet: cairn_proto::keys::Fleet::new(&cli.fleet).context("--fleet")?,
        },
    };
    let config = Config {
        source,
        view,
        record: cli.record,
    };
    config.validate()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(async {
        let listener = tokio::net::TcpListener::bind(&cli.listen)
            .await
            .with_context(|| format!("--listen {}", cli.listen))?;
        cairn_view::run(config, listener, cairn_transport::shutdown_signal()).await?;
        Ok(())
    })
}
