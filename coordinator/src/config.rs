//! The `cairn-coordinator run` configuration: a TOML file (annotated example:
//! `deploy/coordinator.toml`), validated at start-up, with flags overriding it.

use std::path::{Path, PathBuf};

use cairn_transport::ZenohSettings;
use serde::Deserialize;

use crate::logic::CoordinatorConfig;

pub use cairn_transport::config::ConfigError;

/// Which clock the coordinator's rounds and bid ages run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Clock {
    /// UNIX time: robots' drivers stamp their data with it.
    #[default]
    System,
    /// The simulator's time from `cairn/<fleet>/sim/truth` (like ROS's `use_sim_time`): rounds
    /// wait until the first ground-truth message arrives.
    Sim,
}

/// Everything `cairn-coordinator run` reads from its config file.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoordinatorFile {
    /// Fleet name: every key lives under `cairn/<fleet>/`.
    pub fleet: String,
    /// This coordinator's id (its liveliness token is `cairn/<fleet>/alive/coord/<id>`).
    pub id: u32,
    /// Clock source.
    pub clock: Clock,
    /// How often the loop looks at its inputs and asks the logic whether a round is due, Hz of
    /// wall time.
    pub tick_rate: f64,
    /// File remembering the last epoch, so a restart always uses a strictly higher one even if
    /// the system clock stepped back. Absent: [`default_epoch_file`] (under the state
    /// directory).
    pub epoch_file: Option<PathBuf>,
    /// Whether the epoch is remembered at all; `false`: it is the start time in ms alone.
    pub remember_epoch: bool,
    /// zenoh session: by default an embedded router listening on 127.0.0.1:7447.
    pub zenoh: ZenohSettings,
    /// The assignment logic (the same struct the lockstep simulator uses).
    pub logic: CoordinatorConfig,
}

impl Default for CoordinatorFile {
    fn default() -> Self {
        Self {
            fleet: "cairn".to_owned(),
            id: 0,
            clock: Clock::System,
            tick_rate: 20.0,
            epoch_file: None,
            remember_epoch: true,
            zenoh: ZenohSettings {
                wait_for_router: false,
                ..ZenohSettings::router("tcp/127.0.0.1:7447")
            },
            logic: CoordinatorConfig::default(),
        }
    }
}

impl CoordinatorFile {
    /// Reads and validates `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let cfg: CoordinatorFile = cairn_transport::config::load_toml(path)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Parses and validates TOML text (`origin` names it in errors).
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: CoordinatorFile = cairn_transport::config::parse_toml(text, origin)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        cairn_proto::keys::Fleet::new(&self.fleet)
            .map_err(|e| ConfigError::Invalid(format!("fleet: {e}")))?;
        if self.id > cairn_proto::limits::MAX_ID {
            return Err(ConfigError::Invalid(format!(
                "id {} is above {}",
                self.id,
                cairn_proto::limits::MAX_ID
            )));
        }
        if !(self.tick_rate.is_finite() && self.tick_rate > 0.0 && self.tick_rate <= 1000.0) {
            return Err(ConfigError::Invalid(format!(
                "tick_rate = {} must be in (0, 1000] Hz",
                self.tick_rate
            )));
        }
        self.zenoh
            .validate()
            .map_err(|e| ConfigError::Invalid(format!("zenoh: {e}")))?;
        self.logic
            .validate()
            .map_err(|e| ConfigError::Invalid(e.to_string()))?;
        Ok(())
    }
}

impl CoordinatorFile {
    /// The file the epoch is remembered in: `epoch_file`, else [`default_epoch_file`]; `None`
    /// with `remember_epoch = false`.
    pub fn epoch_path(&self) -> Result<Option<PathBuf>, ConfigError> {
        if !self.remember_epoch {
            return Ok(None);
        }
        match &self.epoch_file {
            Some(p) => Ok(Some(p.clone())),
            None => default_epoch_file(&self.fleet, self.id).map(Some),
        }
    }
}

/// `<state>/cairn/<fleet>-coordinator-<id>.epoch`, where `<state>` is `$STATE_DIRECTORY`
/// (systemd's `StateDirectory=`), else `$XDG_STATE_HOME`, else `$HOME/.local/state`; the
/// directory is created.
pub fn default_epoch_file(fleet: &str, id: u32) -> Result<PathBuf, ConfigError> {
    let var = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    let state = var("STATE_DIRECTORY")
        .or_else(|| var("XDG_STATE_HOME"))
        .or_else(|| var("HOME").map(|h| h.join(".local/state")))
        .ok_or_else(|| {
            ConfigError::Invalid(
                "no state directory for the epoch file: set epoch_file, STATE_DIRECTORY, \
                 XDG_STATE_HOME or HOME, or remember_epoch = false"
                    .into(),
            )
        })?;
    let dir = state.join("cairn");
    std::fs::create_dir_all(&dir).map_err(|source| ConfigError::Read {
        path: dir.display().to_string(),
        source,
    })?;
    Ok(dir.join(format!("{fleet}-coordinator-{id}.epoch")))
}

/// The epoch for a new run: strictly above the one remembered in `file` (if any) and at least
/// `now_ms`, written back to `file` before it is used.
pub fn next_epoch(file: Option<&Path>, now_ms: u64) -> Result<u64, ConfigError> {
    let Some(path) = file else {
        return Ok(now_ms.max(1));
    };
    let stored = match std::fs::read_to_string(path) {
        Ok(s) => s
            .trim()
            .parse::<u64>()
            .map_err(|e| ConfigError::Invalid(format!("epoch file {}: {e}", path.display())))?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => 0,
        Err(source) => {
            return Err(ConfigError::Read {
                path: path.display().to_string(),
                source,
            });
        }
    };
    let epoch = now_ms.max(stored.saturating_add(1)).max(1);
    cairn_core::fsio::write_atomic(path, format!("{epoch}\n").as_bytes()).map_err(|source| {
        ConfigError::Read {
            path: path.display().to_string(),
            source,
        }
    })?;
    Ok(epoch)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_example_parses_to_the_defaults() {
        let text = include_str!("../../deploy/coordinator.toml");
        let cfg = CoordinatorFile::parse(text, "deploy/coordinator.toml").unwrap();
        assert_eq!(cfg, CoordinatorFile::default());
    }

    #[test]
    fn mistakes_are_named() {
        for (text, named) in [
            ("tick_rate = 0.0", "tick_rate"),
            ("[logic]\nround_period = -1.0", "round_period"),
            ("clock = \"sundial\"", "sundial"),
        ] {
            let e = CoordinatorFile::parse(text, "x").unwrap_err();
            assert!(e.to_string().contains(named), "{text}: {e}");
        }
    }

    #[test]
    fn epochs_only_go_up() {
        let dir = std::env::temp_dir().join(format!("cairn-epoch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("epoch");
        let _ = std::fs::remove_file(&f);
        assert_eq!(next_epoch(Some(&f), 1000).unwrap(), 1000);
        // The clock stepped back: still strictly higher.
        assert_eq!(next_epoch(Some(&f), 10).unwrap(), 1001);
        assert_eq!(next_epoch(Some(&f), 5000).unwrap(), 5000);
        std::fs::write(&f, "garbage").unwrap();
        assert!(next_epoch(Some(&f), 1).is_err());
        assert_eq!(next_epoch(None, 0).unwrap(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
