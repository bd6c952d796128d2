//! zenoh session settings that are safe by construction.
//!
//! zenoh's default configuration scouts the local network by multicast. A fleet must never join
//! whatever mesh happens to be on the LAN, and the project's tests and demo must only ever touch
//! loopback, so every session Cairn opens is built here: multicast scouting is always off and the
//! endpoints are explicit. Field deployments put their routers' addresses in `connect`/`listen`.

use std::path::PathBuf;

use serde::Deserialize;

/// The role of a session in the zenoh topology.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// A full router: the coordinator embeds one so a small fleet needs nothing else.
    Router,
    /// A client routes everything through its router (agents, the simulator).
    #[default]
    Client,
    /// A peer; peers must be meshed explicitly (gossip is off).
    Peer,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Router => "router",
            Mode::Client => "client",
            Mode::Peer => "peer",
        }
    }
}

/// How a process joins zenoh. Deserialised from the `[zenoh]` table of each binary's config file.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZenohSettings {
    /// Session role.
    pub mode: Mode,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447` (port 0 picks a free port).
    pub listen: Vec<String>,
    /// Endpoints to connect to, e.g. `tcp/127.0.0.1:7447`.
    pub connect: Vec<String>,
    /// Link lease, milliseconds: a hung peer or a dead link is declared gone after this long.
    /// Keep-alives go out every lease/4.
    pub lease_ms: u64,
    /// Keep retrying to reach the `connect` endpoints instead of failing at start-up, so
    /// processes can start in any order. Reconnection after a router restart is automatic.
    pub wait_for_router: bool,
    /// User name for zenoh's user/password authentication (`auth_usrpwd`).
    pub user: Option<String>,
    /// Password for zenoh's user/password authentication.
    pub password: Option<String>,
    /// Router side: a `user:password` per line file of accepted credentials.
    pub dictionary_file: Option<PathBuf>,
    /// Router side: a JSON5 file holding zenoh's `access_control` section (which identity may
    /// publish what; `cairn-coordinator fleet-init` writes one from the key table). Needs
    /// `dictionary_file`: the rules name users.
    pub access_control_file: Option<PathBuf>,
    /// Refuse endpoints that are not on the loopback interface. On by default: a field
    /// deployment turns it off explicitly in its config file.
    pub loopback_only: bool,
}

impl Default for ZenohSettings {
    fn default() -> Self {
        Self {
            mode: Mode::Client,
            listen: Vec::new(),
            connect: vec!["tcp/127.0.0.1:7447".to_owned()],
            lease_ms: 1000,
            wait_for_router: true,
            user: None,
            password: None,
            dictionary_file: None,
            access_control_file: None,
            loopback_only: true,
        }
    }
}

/// What is wrong with a [`ZenohSettings`].
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// An endpoint that is not `proto/host:port`.
    #[error("zenoh endpoint {endpoint:?} is not of the form tcp/HOST:PORT")]
    BadEndpoint {
        /// The offending endpoint.
        endpoint: String,
    },
    /// A non-loopback endpoint while `loopback_only` is set.
    #[error(
        "zenoh endpoint {endpoint:?} is not on loopback; set `loopback_only = false` in the \
         [zenoh] section to use a real network"
    )]
    NotLoopback {
        /// The offending endpoint.
        endpoint: String,
    },
    /// A client or peer with nothing to connect to, or a router with nothing to listen on.
    #[error("zenoh mode {mode} needs at least one {what} endpoint")]
    NoEndpoints {
        /// The mode.
        mode: &'static str,
        /// `connect` or `listen`.
        what: &'static str,
    },
    /// Lease outside 100 ms ..= 60 s.
    #[error("zenoh lease_ms {0} is outside 100..=60000")]
    Lease(u64),
    /// User without password or the other way round.
    #[error("zenoh user and password must be given together")]
    Credentials,
    /// A non-loopback endpoint without authentication: anyone on that network could join the
    /// fleet and command it.
    #[error(
        "zenoh endpoint {endpoint} is not on loopback and {need}: anyone on that network could \
         command the fleet (deploy/README.md, \"Topology\")"
    )]
    Unauthenticated {
        /// The endpoint.
        endpoint: String,
        /// What is missing.
        need: &'static str,
    },
    /// Access control without authentication: the rules name users nobody proves to be.
    #[error("zenoh access_control_file needs a dictionary_file (the rules name users)")]
    AclWithoutUsers,
    /// The access-control file cannot be read.
    #[error("cannot read zenoh access_control_file {path}: {message}")]
    AclFile {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// zenoh refused a setting.
    #[error("zenoh rejected setting {key}: {message}")]
    Zenoh {
        /// The configuration key.
        key: &'static str,
        /// zenoh's message.
        message: String,
    },
}

impl ZenohSettings {
    /// A router listening on the given loopback endpoint (the coordinator's default shape).
    pub fn router(listen: impl Into<String>) -> Self {
        Self {
            mode: Mode::Router,
            listen: vec![listen.into()],
            connect: Vec::new(),
            ..Self::default()
        }
    }

    /// A client of the router at `connect`.
    pub fn client(connect: impl Into<String>) -> Self {
        Self {
            mode: Mode::Client,
            connect: vec![connect.into()],
            ..Self::default()
        }
    }

    /// Checks the settings; call at start-up so mistakes surface before anything runs.
    pub fn validate(&self) -> Result<(), SettingsError> {
        for e in self.listen.iter().chain(&self.connect) {
            let host = endpoint_host(e).ok_or_else(|| SettingsError::BadEndpoint {
                endpoint: e.clone(),
            })?;
            if self.loopback_only && !is_loopback_host(host) {
                return Err(SettingsError::NotLoopback {
                    endpoint: e.clone(),
                });
            }
        }
        match self.mode {
            Mode::Router if self.listen.is_empty() => {
                return Err(SettingsError::NoEndpoints {
                    mode: "router",
                    what: "listen",
                });
            }
            Mode::Client | Mode::Peer if self.connect.is_empty() && self.listen.is_empty() => {
                return Err(SettingsError::NoEndpoints {
                    mode: self.mode.as_str(),
                    what: "connect",
                });
            }
            _ => {}
        }
        if !(100..=60_000).contains(&self.lease_ms) {
            return Err(SettingsError::Lease(self.lease_ms));
        }
        if self.user.is_some() != self.password.is_some() {
            return Err(SettingsError::Credentials);
        }
        if self.access_control_file.is_some() && self.dictionary_file.is_none() {
            return Err(SettingsError::AclWithoutUsers);
        }
        let off_loopback = |e: &String| endpoint_host(e).is_some_and(|h| !is_loopback_host(h));
        if let Some(e) = self.listen.iter().find(|e| off_loopback(e))
            && self.dictionary_file.is_none()
        {
            return Err(SettingsError::Unauthenticated {
                endpoint: e.clone(),
                need: "no dictionary_file says who may connect",
            });
        }
        if let Some(e) = self.connect.iter().find(|e| off_loopback(e))
            && self.user.is_none()
        {
            return Err(SettingsError::Unauthenticated {
                endpoint: e.clone(),
                need: "no user and password are given",
            });
        }
        Ok(())
    }

    /// Builds the zenoh configuration. Multicast scouting is always off.
    pub fn to_config(&self) -> Result<zenoh::Config, SettingsError> {
        self.validate()?;
        let mut c = zenoh::Config::default();
        let mut set = |key: &'static str, value: String| {
            c.insert_json5(key, &value)
                .map_err(|e| SettingsError::Zenoh {
                    key,
                    message: e.to_string(),
                })
        };
        set("mode", json_str(self.mode.as_str()))?;
        set("scouting/multicast/enabled", "false".into())?;
        // Gossip would make peers discover each other's addresses beyond what is configured.
        set("scouting/gossip/enabled", "false".into())?;
        set("listen/endpoints", json_list(&self.listen))?;
        set("connect/endpoints", json_list(&self.connect))?;
        set("transport/link/tx/lease", self.lease_ms.to_string())?;
        if self.wait_for_router {
            set("connect/timeout_ms", "-1".into())?;
            set("connect/exit_on_failure", "false".into())?;
        }
        // zenoh reassembles messages of up to 1 GiB by default: one hostile put of that size is
        // that much memory in every receiver before Cairn sees it. Nothing larger than the
        // contract's largest message is worth reassembling.
        set(
            "transport/link/rx/max_message_size",
            max_message_size().to_string(),
        )?;
        // The admin space and timestamps are not needed; keeping the session lean.
        set("adminspace/enabled", "false".into())?;
        if let (Some(u), Some(p)) = (&self.user, &self.password) {
            set("transport/auth/usrpwd/user", json_str(u))?;
            set("transport/auth/usrpwd/password", json_str(p))?;
        }
        if let Some(d) = &self.dictionary_file {
            set(
                "transport/auth/usrpwd/dictionary_file",
                json_str(&d.display().to_string()),
            )?;
        }
        if let Some(f) = &self.access_control_file {
            let text = std::fs::read_to_string(f).map_err(|e| SettingsError::AclFile {
                path: f.display().to_string(),
                message: e.to_string(),
            })?;
            set("access_control", text)?;
        }
        Ok(c)
    }
}

/// Bytes allowed for zenoh's message reassembly: the contract's largest payload
/// ([`cairn_proto::MessageKind::max_payload`]) and 64 KiB for zenoh's own framing, key and
/// encoding.
pub fn max_message_size() -> usize {
    cairn_proto::MessageKind::ALL
        .iter()
        .map(|k| k.max_payload())
        .max()
        .unwrap_or(0)
        + 64 * 1024
}

fn json_str(s: &str) -> String {
    let escaped = s.replace('\\', "\\\\").replace('"', "\\\"");
    format!("\"{escaped}\"")
}

fn json_list(items: &[String]) -> String {
    let inner: Vec<String> = items.iter().map(|s| json_str(s)).collect();
    format!("[{}]", inner.join(","))
}

/// Whether `endpoint` (`proto/host:port`) is on the loopback interface.
pub fn on_loopback(endpoint: &str) -> bool {
    endpoint_host(endpoint).is_some_and(is_loopback_host)
}

/// The host part of `proto/host:port[?…]`.
fn endpoint_host(endpoint: &str) -> Option<&str> {
    let (proto, rest) = endpoint.split_once('/')?;
    if proto.is_empty() {
        return None;
    }
    let addr = rest.split(['?', '#']).next()?;
    let (host, port) = addr.rsplit_once(':')?;
    port.parse::<u16>().ok()?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    (!host.is_empty()).then_some(host)
}

fn is_loopback_host(host: &str) -> bool {
    if host == "localhost" {
        return true;
    }
    host.parse::<std::net::IpAddr>()
        .map(|ip| ip.is_loopback())
        .unwrap_or(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_loopback_and_valid() {
        let s = ZenohSettings::default();
        s.validate().unwrap();
        let c = s.to_config().unwrap();
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
    }

    #[test]
    fn refuses_non_loopback_unless_told() {
        let mut s = ZenohSettings::client("tcp/10.1.2.3:7447");
        assert!(matches!(
            s.validate(),
            Err(SettingsError::NotLoopback { .. })
        ));
        s.loopback_only = false;
        // Off loopback, a client must authenticate and a router must say who may connect.
        assert!(matches!(
            s.validate(),
            Err(SettingsError::Unauthenticated { .. })
        ));
        s.user = Some("robot-1".into());
        s.password = Some("secret".into());
        s.validate().unwrap();
        let mut r = ZenohSettings::router("tcp/0.0.0.0:7447");
        r.loopback_only = false;
        assert!(matches!(
            r.validate(),
            Err(SettingsError::Unauthenticated { .. })
        ));
        r.dictionary_file = Some("fleet/users.txt".into());
        r.validate().unwrap();
    }

    #[test]
    fn reassembly_is_bounded_by_the_largest_message() {
        let c = ZenohSettings::default().to_config().unwrap();
        let got = c.get_json("transport/link/rx/max_message_size").unwrap();
        assert_eq!(got, max_message_size().to_string());
        assert!(max_message_size() < 16 << 20, "{}", max_message_size());
    }

    #[test]
    fn endpoint_parsing() {
        assert_eq!(endpoint_host("tcp/127.0.0.1:0"), Some("127.0.0.1"));
        assert_eq!(endpoint_host("tcp/[::1]:7447"), Some("::1"));
        assert_eq!(
            endpoint_host("tcp/localhost:7447?prio=6-7"),
            Some("localhost")
        );
        assert_eq!(endpoint_host("127.0.0.1:7447"), None);
        assert_eq!(endpoint_host("tcp/127.0.0.1"), None);
        assert!(is_loopback_host("::1"));
        assert!(!is_loopback_host("192.168.1.2"));
    }

    #[test]
    fn router_needs_listen_and_lease_is_bounded() {
        let mut s = ZenohSettings::router("tcp/127.0.0.1:0");
        s.validate().unwrap();
        s.listen.clear();
        assert!(matches!(
            s.validate(),
            Err(SettingsError::NoEndpoints { .. })
        ));
        let s = ZenohSettings {
            lease_ms: 5,
            ..ZenohSettings::default()
        };
        assert!(matches!(s.validate(), Err(SettingsError::Lease(5))));
    }

    #[test]
    fn parses_from_toml() {
        let s: ZenohSettings = toml::from_str(
            "mode = \"router\"\nlisten = [\"tcp/127.0.0.1:7447\"]\nlease_ms = 2000\n",
        )
        .unwrap();
        assert_eq!(s.mode, Mode::Router);
        assert_eq!(s.lease_ms, 2000);
        assert!(toml::from_str::<ZenohSettings>("bogus = 1").is_err());
    }
}
