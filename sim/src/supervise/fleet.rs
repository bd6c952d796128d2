//! Launching the live fleet under a [`Supervisor`]: `cairn-coordinator run`, one `cairn-agent`
//! per robot and `cairn-sim world`, named `coordinator`, `agent-<i>` and `world`.
//!
//! The daemons get config files written from their real config structs
//! ([`CoordinatorFile`], [`AgentFile`]) with serde, so whatever a file says is what the daemon
//! parses back; [`FleetLaunch::write_configs`] puts them in `DIR/coordinator.toml` and
//! `DIR/agent.toml`.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use cairn_agent::config::AgentFile;
use cairn_agent::logic::AgentConfig;
use cairn_coordinator::config::{Clock, CoordinatorFile};
use cairn_coordinator::fleet_init::IdentityFile;
use cairn_coordinator::logic::CoordinatorConfig;
use cairn_transport::ZenohSettings;

use super::{Spec, Supervisor};

/// A loopback port that is free now.
pub fn free_port() -> anyhow::Result<u16> {
    // The port is free now; the router binds it a moment later. On the rare collision the
    // router fails to start and the run says so.
    let l = std::net::TcpListener::bind("127.0.0.1:0").context("finding a free loopback port")?;
    Ok(l.local_addr()?.port())
}

/// The executable `name` in `dir`, or an error saying how to build it.
pub fn find_bin(dir: &Path, name: &str) -> anyhow::Result<PathBuf> {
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

/// The executables a fleet is made of.
#[derive(Debug, Clone)]
pub struct Binaries {
    /// `cairn-coordinator`.
    pub coordinator: PathBuf,
    /// `cairn-agent`.
    pub agent: PathBuf,
    /// `cairn-sim` (its `world` subcommand).
    pub sim: PathBuf,
    /// `cairn-view`, if it was built (the demo's live view and recording).
    pub view: Option<PathBuf>,
}

impl Binaries {
    /// `cairn-coordinator`, `cairn-agent` and `cairn-sim` in `dir`.
    pub fn in_dir(dir: &Path) -> anyhow::Result<Self> {
        Ok(Self {
            coordinator: find_bin(dir, "cairn-coordinator")?,
            agent: find_bin(dir, "cairn-agent")?,
            sim: find_bin(dir, "cairn-sim")?,
            view: find_bin(dir, "cairn-view").ok(),
        })
    }

    /// What `cairn-sim demo` and `cairn-sim faults` run: this executable as `cairn-sim`, the
    /// daemons from `bin_dir` (default: next to this executable).
    pub fn beside_this(bin_dir: Option<&Path>) -> anyhow::Result<Self> {
        let exe = std::env::current_exe().context("locating cairn-sim")?;
        let dir = match bin_dir {
            Some(d) => d.to_path_buf(),
            None => exe.parent().map(Path::to_path_buf).unwrap_or_default(),
        };
        Ok(Self {
            coordinator: find_bin(&dir, "cairn-coordinator")?,
            agent: find_bin(&dir, "cairn-agent")?,
            sim: exe,
            view: find_bin(&dir, "cairn-view").ok(),
        })
    }
}

/// Where the fleet's zenoh router lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Router {
    /// The coordinator embeds it, listening on the endpoint (`cairn-sim demo`, field set-ups).
    Coordinator,
    /// Another process hosts it (`cairn-sim faults`, so killing the coordinator keeps the
    /// network up): the coordinator connects like everyone else.
    External,
}

/// The world process's run: the `cairn-sim world` flags the launchers set. `None` leaves the
/// world's own default.
#[derive(Debug, Clone)]
pub struct WorldRun {
    /// Map file.
    pub map: PathBuf,
    /// Cell size for map files without one, metres.
    pub resolution: Option<f64>,
    /// Real-time factor.
    pub rate: f64,
    /// Sim-time limit, seconds.
    pub max_time: f64,
    /// The world ends the run at this coverage (fraction).
    pub end_coverage: f64,
    /// Coverage does not end the run before this sim time, seconds.
    pub min_time: Option<f64>,
    /// Sim seconds the robots are held still at the end.
    pub settle: Option<f64>,
    /// Root seed.
    pub seed: Option<u64>,
    /// Strategy name in the report.
    pub label: Option<String>,
    /// Where the world writes its report.
    pub out: PathBuf,
    /// World config file (`--world-config`).
    pub world_config: Option<PathBuf>,
    /// Only the robots' start poses on the localisation topic (`--localization slam`).
    pub start_pose_only: bool,
    /// The robots as ROS 2 drivers (`--ros2`), and the agents with `[ros2] enabled`.
    pub ros2: bool,
}

/// A fleet to launch: see the module docs. Build it with [`FleetLaunch::new`] and adjust the
/// fields.
#[derive(Debug, Clone)]
pub struct FleetLaunch {
    /// The executables.
    pub bins: Binaries,
    /// Fleet name.
    pub fleet: String,
    /// The router's endpoint, `tcp/127.0.0.1:<port>`.
    pub endpoint: String,
    /// Who hosts the router.
    pub router: Router,
    /// Robots (agents `0..robots`).
    pub robots: u32,
    /// The agents' decision logic.
    pub agent: AgentConfig,
    /// The coordinator's assignment logic.
    pub logic: CoordinatorConfig,
    /// Folder of `agent.toml` and `coordinator.toml`.
    pub config_dir: PathBuf,
    /// Named in the files' first line (`# Written by <this>: …`).
    pub written_by: String,
    /// Given to the daemons as `--fault-plan`.
    pub fault_plan: Option<PathBuf>,
    /// If set, each daemon incarnation writes its counters to `DIR/<name>.json`.
    pub metrics_dir: Option<PathBuf>,
    /// The world's run.
    pub world: WorldRun,
    /// A secured fleet: the folder `cairn-coordinator fleet-init` wrote for this fleet and
    /// endpoint. Each agent then has its own identity (`agent-N.toml`), the world the
    /// simulator's (`sim.toml`), and the coordinator's router the users and access control.
    pub secure: Option<PathBuf>,
}

impl FleetLaunch {
    /// A fleet whose coordinator hosts the router, with default logic, no fault plan and no
    /// metrics.
    pub fn new(
        bins: Binaries,
        fleet: impl Into<String>,
        endpoint: impl Into<String>,
        robots: u32,
        config_dir: impl Into<PathBuf>,
        world: WorldRun,
    ) -> Self {
        Self {
            bins,
            fleet: fleet.into(),
            endpoint: endpoint.into(),
            router: Router::Coordinator,
            robots,
            agent: AgentConfig::default(),
            logic: CoordinatorConfig::default(),
            config_dir: config_dir.into(),
            written_by: "cairn-sim".into(),
            fault_plan: None,
            metrics_dir: None,
            world,
            secure: None,
        }
    }

    /// The identity file `name` of the secured fleet, if the fleet is secured.
    fn identity(&self, name: &str) -> anyhow::Result<Option<IdentityFile>> {
        self.secure
            .as_ref()
            .map(|d| IdentityFile::load(&d.join(name)).with_context(|| format!("--secure: {name}")))
            .transpose()
    }

    /// Where [`FleetLaunch::write_configs`] puts the agents' file (one per agent when secured:
    /// each has its own credentials).
    pub fn agent_toml(&self) -> PathBuf {
        self.config_dir.join("agent.toml")
    }

    /// The config file of agent `i`.
    pub fn agent_toml_of(&self, i: u32) -> PathBuf {
        if self.secure.is_some() {
            self.config_dir.join(format!("agent-{i}.toml"))
        } else {
            self.agent_toml()
        }
    }

    /// Where [`FleetLaunch::write_configs`] puts the coordinator's file.
    pub fn coordinator_toml(&self) -> PathBuf {
        self.config_dir.join("coordinator.toml")
    }

    /// The agents' config file (the robot id comes from `--robot-id`).
    pub fn agent_file(&self) -> AgentFile {
        let mut file = AgentFile {
            fleet: self.fleet.clone(),
            zenoh: ZenohSettings::client(self.endpoint.clone()),
            agent: self.agent.clone(),
            ..AgentFile::default()
        };
        file.ros2.enabled = self.world.ros2;
        file
    }

    /// The coordinator's config file: on the world's clock, hosting the router or a client
    /// of it.
    pub fn coordinator_file(&self) -> CoordinatorFile {
        let zenoh = match self.router {
            // As `--listen` makes it: nothing to wait for, nothing else to connect to.
            Router::Coordinator => ZenohSettings {
                wait_for_router: false,
                ..ZenohSettings::router(self.endpoint.clone())
            },
            Router::External => ZenohSettings::client(self.endpoint.clone()),
        };
        CoordinatorFile {
            fleet: self.fleet.clone(),
            clock: Clock::Sim,
            zenoh,
            // The run's own directory: a restarted coordinator continues this run's epochs.
            epoch_file: Some(self.config_dir.join("coordinator.epoch")),
            logic: self.logic.clone(),
            ..CoordinatorFile::default()
        }
    }

    /// Writes `agent.toml` (or, secured, `agent-N.toml` each) and `coordinator.toml` into
    /// `config_dir` (created if missing).
    pub fn write_configs(&self) -> anyhow::Result<()> {
        std::fs::create_dir_all(&self.config_dir)
            .with_context(|| format!("creating {}", self.config_dir.display()))?;
        let mut coordinator = self.coordinator_file();
        let mut files = Vec::new();
        if let Some(dir) = &self.secure {
            coordinator.zenoh = match self.router {
                // fleet-init's router: its users and access control.
                Router::Coordinator => {
                    CoordinatorFile::load(&dir.join("coordinator.toml"))
                        .context("--secure: coordinator.toml")?
                        .zenoh
                }
                // A client of the router with the coordinator's own identity.
                Router::External => {
                    self.identity("coordinator-client.toml")?
                        .context("secured fleet")?
                        .zenoh
                }
            };
            for i in 0..self.robots {
                let id = self
                    .identity(&format!("agent-{i}.toml"))?
                    .context("secured fleet")?;
                let file = AgentFile {
                    robot_id: Some(i),
                    zenoh: id.zenoh,
                    ..self.agent_file()
                };
                let text = toml::to_string(&file).context("serialising an agent's file")?;
                files.push((self.agent_toml_of(i), format!("agent {i}'s"), text));
            }
        } else {
            let agent =
                toml::to_string(&self.agent_file()).context("serialising the agents' file")?;
            files.push((self.agent_toml(), "agents'".to_owned(), agent));
        }
        let coordinator = toml::to_string(&coordinator).context("serialising the coordinator's")?;
        files.push((
            self.coordinator_toml(),
            "coordinator's".to_owned(),
            coordinator,
        ));
        for (path, whose, text) in files {
            let head = format!(
                "# Written by {}: the {whose} settings for this run.\n",
                self.written_by
            );
            cairn_core::fsio::write_atomic(&path, (head + &text).as_bytes())
                .with_context(|| format!("writing {}", path.display()))?;
        }
        Ok(())
    }

    /// `--fault-plan` for the daemons, if any.
    fn plan_args(&self) -> Vec<String> {
        self.fault_plan
            .iter()
            .flat_map(|p| ["--fault-plan".into(), p.display().to_string()])
            .collect()
    }

    /// Starts `coordinator` with `coordinator.toml`.
    pub fn start_coordinator(&self, sup: &mut Supervisor) -> anyhow::Result<()> {
        let mut args = vec![
            "run".into(),
            "--config".into(),
            self.coordinator_toml().display().to_string(),
        ];
        args.extend(self.plan_args());
        sup.spawn(
            "coordinator",
            Spec {
                program: self.bins.coordinator.clone(),
                args,
                metrics_dir: self.metrics_dir.clone(),
            },
        )
    }

    /// Starts `agent-0` … `agent-<robots-1>` with `agent.toml`.
    pub fn start_agents(&self, sup: &mut Supervisor) -> anyhow::Result<()> {
        for i in 0..self.robots {
            let mut args = vec![
                "--robot-id".into(),
                i.to_string(),
                "--config".into(),
                self.agent_toml_of(i).display().to_string(),
            ];
            args.extend(self.plan_args());
            sup.spawn(
                &format!("agent-{i}"),
                Spec {
                    program: self.bins.agent.clone(),
                    args,
                    metrics_dir: self.metrics_dir.clone(),
                },
            )?;
        }
        Ok(())
    }

    /// Starts `world`: `cairn-sim world` with [`FleetLaunch::world`].
    pub fn start_world(&self, sup: &mut Supervisor) -> anyhow::Result<()> {
        let w = &self.world;
        let mut args: Vec<String> = vec![
            "world".into(),
            "--map".into(),
            w.map.display().to_string(),
            "--robots".into(),
            self.robots.to_string(),
            "--fleet".into(),
            self.fleet.clone(),
            "--rate".into(),
            w.rate.to_string(),
            "--max-time".into(),
            w.max_time.to_string(),
            "--end-coverage".into(),
            w.end_coverage.to_string(),
            "--out".into(),
            w.out.display().to_string(),
        ];
        match &self.secure {
            Some(dir) => args.extend([
                "--zenoh-config".to_owned(),
                dir.join("sim.toml").display().to_string(),
            ]),
            None => args.extend(["--connect".to_owned(), self.endpoint.clone()]),
        }
        let mut opt = |flag: &str, v: Option<String>| {
            if let Some(v) = v {
                args.extend([flag.to_owned(), v]);
            }
        };
        opt("--resolution", w.resolution.map(|r| r.to_string()));
        opt("--min-time", w.min_time.map(|t| t.to_string()));
        opt("--settle", w.settle.map(|t| t.to_string()));
        opt("--seed", w.seed.map(|s| s.to_string()));
        opt("--label", w.label.clone());
        opt(
            "--world-config",
            w.world_config.as_ref().map(|p| p.display().to_string()),
        );
        if w.start_pose_only {
            args.extend(["--localization".to_owned(), "slam".to_owned()]);
        }
        if w.ros2 {
            args.push("--ros2".to_owned());
        }
        sup.spawn(
            "world",
            Spec {
                program: self.bins.sim.clone(),
                args,
                metrics_dir: None,
            },
        )
    }

    /// Writes the config files and starts the coordinator, the agents and the world, in that
    /// order.
    pub fn start(&self, sup: &mut Supervisor) -> anyhow::Result<()> {
        self.write_configs()?;
        self.start_coordinator(sup)?;
        self.start_agents(sup)?;
        self.start_world(sup)
    }

    /// The daemons' names: `coordinator`, `agent-0`, ….
    pub fn daemon_names(&self) -> Vec<String> {
        std::iter::once("coordinator".to_owned())
            .chain((0..self.robots).map(|i| format!("agent-{i}")))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_agent::logic::DecisionMode;
    use cairn_coordinator::logic::Strategy;

    fn launch(dir: &Path, router: Router) -> FleetLaunch {
        let bins = Binaries {
            coordinator: "cairn-coordinator".into(),
            agent: "cairn-agent".into(),
            sim: "cairn-sim".into(),
            view: None,
        };
        let world = WorldRun {
            map: "map.yaml".into(),
            resolution: None,
            rate: 1.0,
            max_time: 60.0,
            end_coverage: 0.9,
            min_time: None,
            settle: None,
            seed: None,
            label: None,
            out: dir.to_path_buf(),
            world_config: None,
            start_pose_only: false,
            ros2: false,
        };
        let mut l = FleetLaunch::new(bins, "roundtrip", "tcp/127.0.0.1:17447", 2, dir, world);
        l.router = router;
        // Values away from the defaults, so a field the file drops shows.
        l.agent.mode = DecisionMode::Utility;
        l.agent.resolution = 0.1;
        l.agent.localization = cairn_agent::logic::Localization::Slam;
        l.agent.robot_radius = 0.173;
        l.agent.sensor.max_range = 3.5;
        l.agent.objective.gain_range = 1.0 / 3.0;
        l.logic.strategy = Strategy::Burgard;
        l
    }

    #[test]
    fn written_files_parse_back_to_the_same_values() {
        let dir = std::env::temp_dir().join(format!("cairn-fleet-files-{}", std::process::id()));
        for router in [Router::Coordinator, Router::External] {
            let l = launch(&dir, router);
            l.write_configs().unwrap();
            let agent = AgentFile::load(&l.agent_toml()).unwrap();
            assert_eq!(agent, l.agent_file());
            assert_ne!(agent, AgentFile::default());
            let coordinator = CoordinatorFile::load(&l.coordinator_toml()).unwrap();
            assert_eq!(coordinator, l.coordinator_file());
            assert_eq!(coordinator.logic.strategy, Strategy::Burgard);
            let text = std::fs::read_to_string(l.coordinator_toml()).unwrap();
            assert!(text.starts_with("# Written by cairn-sim: "), "{text}");
        }
        let hosting = launch(&dir, Router::Coordinator).coordinator_file().zenoh;
        assert!(hosting.connect.is_empty() && !hosting.wait_for_router);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
