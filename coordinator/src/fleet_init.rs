//! `cairn-coordinator fleet-init`: everything a secured fleet needs, in one folder.
//!
//! - `users.txt`: every identity's user name and a fresh random password (the router's
//!   `dictionary_file`; readable by its owner only);
//! - `acl.json5`: the router's access control, from the key table
//!   ([`cairn_transport::identity`]);
//! - `coordinator.toml`: the coordinator with its embedded router using both;
//! - `agent-N.toml`: robot N's agent identity (fleet, robot id, `[zenoh]` with its credentials),
//!   a valid `cairn-agent --config` file on its own or the start of a longer one;
//! - `driver-N.toml`: robot N's driver and localisation identity, for the robot's bridge;
//! - `sim.toml`: the simulator's (`cairn-sim world --zenoh-config`), standing in for every
//!   driver;
//! - `viewer.toml`: a read-only identity for observers (`cairn-sim demo`, tools);
//! - `coordinator-client.toml`: the coordinator's identity, for a coordinator that is a client
//!   of a separate router (`cairn-coordinator run --config` with this as its start).

use std::path::{Path, PathBuf};

use anyhow::Context;
use cairn_core::fsio::write_atomic;
use cairn_proto::keys::Fleet;
use cairn_transport::identity::{Role, access_control};
use cairn_transport::{Mode, ZenohSettings};
use serde::{Deserialize, Serialize};

use crate::config::CoordinatorFile;

/// One process's identity file: the fleet, the robot if it is a robot's, and how it joins zenoh.
/// A subset of the agent's config file, so an agent reads it as one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentityFile {
    /// Fleet name.
    pub fleet: String,
    /// The robot, for robots' identities.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub robot_id: Option<u32>,
    /// The session, with the identity's credentials.
    pub zenoh: ZenohSettings,
}

impl IdentityFile {
    /// Reads `path`.
    pub fn load(path: &Path) -> Result<Self, cairn_transport::config::ConfigError> {
        let f: IdentityFile = cairn_transport::config::load_toml(path)?;
        f.zenoh
            .validate()
            .map_err(|e| cairn_transport::config::ConfigError::Invalid(format!("zenoh: {e}")))?;
        Ok(f)
    }
}

/// What `fleet-init` was asked for.
#[derive(Debug, Clone)]
pub struct FleetInit {
    /// Fleet name.
    pub fleet: String,
    /// Robots 0..robots.
    pub robots: u32,
    /// Output folder.
    pub out: PathBuf,
    /// Where the coordinator's router listens (and everyone else connects).
    pub endpoint: String,
    /// ROS 2 robots on this domain (agents with `--ros2`, robots' topics in `/robotN`): their
    /// keys get rules too.
    pub ros2_domain: Option<u32>,
}

/// A random password: 32 hex digits from the operating system's generator.
fn password() -> anyhow::Result<String> {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut bytes))
        .context("reading /dev/urandom for passwords")?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

fn write_toml<T: Serialize>(path: &Path, head: &str, value: &T) -> anyhow::Result<()> {
    let text = format!("{head}\n{}", toml::to_string(value)?);
    write_atomic(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

/// Writes the folder; returns the files written.
pub fn run(cfg: &FleetInit) -> anyhow::Result<Vec<PathBuf>> {
    let fleet = Fleet::new(&cfg.fleet).context("--fleet")?;
    anyhow::ensure!(
        cfg.robots >= 1 && cfg.robots <= cairn_proto::limits::MAX_ID,
        "--robots must be in 1..={}",
        cairn_proto::limits::MAX_ID
    );
    std::fs::create_dir_all(&cfg.out).with_context(|| format!("creating {}", cfg.out.display()))?;
    let out = cfg
        .out
        .canonicalize()
        .with_context(|| format!("resolving {}", cfg.out.display()))?;
    let mut written = Vec::new();

    let roles = Role::all(cfg.robots);
    let mut users = String::new();
    let mut passwords = std::collections::BTreeMap::new();
    for r in &roles {
        let p = password()?;
        users.push_str(&format!("{}:{p}\n", r.user()));
        passwords.insert(*r, p);
    }
    let users_path = out.join("users.txt");
    write_atomic(&users_path, users.as_bytes())
        .with_context(|| format!("writing {}", users_path.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&users_path, std::fs::Permissions::from_mode(0o600))?;
    }
    written.push(users_path.clone());

    let acl_path = out.join("acl.json5");
    let acl = serde_json::to_string_pretty(&access_control(
        &fleet,
        cfg.robots,
        cfg.ros2_domain
            .map(|domain| cairn_transport::identity::RosAcl { domain }),
    ))?;
    write_atomic(&acl_path, acl.as_bytes())
        .with_context(|| format!("writing {}", acl_path.display()))?;
    written.push(acl_path.clone());

    let router = ZenohSettings {
        mode: Mode::Router,
        listen: vec![cfg.endpoint.clone()],
        connect: Vec::new(),
        wait_for_router: false,
        dictionary_file: Some(users_path),
        access_control_file: Some(acl_path),
        loopback_only: cairn_transport::settings::on_loopback(&cfg.endpoint),
        ..ZenohSettings::default()
    };
    let coordinator = CoordinatorFile {
        fleet: cfg.fleet.clone(),
        zenoh: router,
        ..CoordinatorFile::default()
    };
    coordinator
        .zenoh
        .validate()
        .with_context(|| format!("the router's settings for {}", cfg.endpoint))?;
    let path = out.join("coordinator.toml");
    write_toml(
        &path,
        "# Written by cairn-coordinator fleet-init: the coordinator and its router, with the\n\
         # fleet's users and access control.",
        &coordinator,
    )?;
    written.push(path);

    for r in &roles {
        let (name, robot_id) = match r {
            Role::Agent(n) => (format!("agent-{n}.toml"), Some(*n)),
            Role::Driver(n) => (format!("driver-{n}.toml"), Some(*n)),
            Role::Simulator => ("sim.toml".to_owned(), None),
            Role::Viewer => ("viewer.toml".to_owned(), None),
            Role::Coordinator => ("coordinator-client.toml".to_owned(), None),
        };
        let mut zenoh = ZenohSettings::client(cfg.endpoint.clone());
        zenoh.loopback_only = coordinator.zenoh.loopback_only;
        zenoh.user = Some(r.user());
        zenoh.password = passwords.get(r).cloned();
        let file = IdentityFile {
            fleet: cfg.fleet.clone(),
            robot_id,
            zenoh,
        };
        let path = out.join(name);
        write_toml(
            &path,
            &format!(
                "# Written by cairn-coordinator fleet-init: the identity {} of fleet {}.",
                r.user(),
                cfg.fleet
            ),
            &file,
        )?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600))?;
        }
        written.push(path);
    }
    Ok(written)
}
