//! `cairn-agent`: one per robot.

use std::path::PathBuf;

use clap::Parser;

use cairn_agent::config::AgentFile;

/// Cairn robot agent: maps with the robot's laser, shares map tiles with peers, bids for
/// frontier targets, follows the coordinator's assignments (or decides alone when there is no
/// coordinator), and drives the robot with velocity commands.
///
/// Topics (under cairn/<fleet>/robot/<id>/): subscribes odom, scan, localization; publishes
/// cmd_vel, pose, status, bid, intent, map/tiles, map/digest; answers map/pull. See
/// proto/README.md for the messages, frames and units. With --ros2 the robot's own streams
/// (scan, odom, tf, cmd_vel) are ROS 2 topics over rmw_zenoh instead (deploy/README.md).
#[derive(Debug, Parser)]
#[command(name = "cairn-agent", version)]
struct Cli {
    /// This robot's id, 0..=65535 (overrides `robot_id` in the config file).
    #[arg(long)]
    robot_id: Option<u32>,
    /// Config file (TOML; annotated example: deploy/agent.toml). Without it, defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Fleet name (overrides the config file).
    #[arg(long)]
    fleet: Option<String>,
    /// zenoh endpoint of the router, e.g. tcp/127.0.0.1:7447 (overrides the config file).
    #[arg(long)]
    connect: Option<String>,
    /// Speak ROS 2 (rmw_zenoh) for the robot's own streams: subscribe to the robot's `scan`,
    /// `odom`, `tf` and `tf_static`, publish `cmd_vel`, the merged `map`, `cairn/goal` and
    /// `cairn/frontiers` (the `[ros2]` table of the config file has the rest).
    #[arg(long)]
    ros2: bool,
    /// The robot's ROS namespace, e.g. /robot1 ("/" for none; default /robot<id>).
    #[arg(long, requires = "ros2")]
    ros_namespace: Option<String>,
    /// ROS_DOMAIN_ID (default: the environment variable, else 0).
    #[arg(long, requires = "ros2")]
    ros_domain_id: Option<u32>,
    /// Log JSON lines instead of text.
    #[arg(long)]
    log_json: bool,
    #[command(flatten)]
    run: cairn_transport::RunFlags,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    cairn_transport::init_logging(cli.log_json);
    cairn_transport::exit_code("cairn-agent", run(cli))
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let mut file = match &cli.config {
        Some(p) => AgentFile::load(p)?,
        None => AgentFile::default(),
    };
    if let Some(f) = cli.fleet {
        file.fleet = f;
    }
    if let Some(c) = cli.connect {
        file.zenoh.connect = vec![c];
    }
    if cli.ros2 {
        file.ros2.enabled = true;
    }
    if let Some(ns) = cli.ros_namespace {
        file.ros2.namespace = Some(ns);
    }
    if let Some(d) = cli.ros_domain_id {
        file.ros2.domain_id = Some(d);
    }
    if let Some(id) = cli.robot_id {
        file.robot_id = Some(id);
    }
    file.validate()?;
    let id = file.robot_id.ok_or_else(|| {
        anyhow::anyhow!("no robot id: pass --robot-id N or set robot_id in the config")
    })?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let opts = cli.run.options()?;
    rt.block_on(cairn_agent::transport::run(
        file,
        id,
        opts,
        cairn_transport::shutdown_signal(),
    ))
}
