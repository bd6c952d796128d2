//! What every daemon does around its transport module: command-line flags for fault plans and
//! metrics, opening the session, the run's incarnation, shutdown signals and logging.

use std::time::Duration;

use crate::faults::{self, FaultLayer};
use crate::link::{Link, LinkError};
use crate::metrics::Counters;
use crate::settings::{SettingsError, ZenohSettings};

/// Test and operations options of the daemons, beyond their config files.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// A fault plan whose `[network]` the process applies to its received radio traffic
    /// (`--fault-plan`; used by `cairn-sim faults`).
    pub faults: Option<cairn_faults::FaultPlan>,
    /// Where to write the process's counters as JSON at a clean shutdown (`--metrics-out`).
    pub metrics_out: Option<std::path::PathBuf>,
}

/// The daemons' `--fault-plan` and `--metrics-out` flags (flattened into their command lines).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RunFlags {
    /// Apply this fault plan's [network] section (loss, delay, partitions, radio range) to
    /// received radio traffic, on the world's clock. For fault-injection runs (cairn-sim faults);
    /// examples in deploy/faults/.
    #[arg(long, value_name = "FILE")]
    pub fault_plan: Option<std::path::PathBuf>,
    /// Write this process's counters (received, rejected by reason, dropped, …) as JSON to FILE
    /// at a clean shutdown.
    #[arg(long, value_name = "FILE")]
    pub metrics_out: Option<std::path::PathBuf>,
}

impl RunFlags {
    /// Loads the plan, if any.
    pub fn options(&self) -> Result<RunOptions, cairn_faults::PlanError> {
        Ok(RunOptions {
            faults: self
                .fault_plan
                .as_deref()
                .map(cairn_faults::FaultPlan::load)
                .transpose()?,
            metrics_out: self.metrics_out.clone(),
        })
    }
}

impl RunOptions {
    /// Builds the fault layer for endpoint `me` (if the plan has link faults), attaches it to
    /// `link` and starts it.
    pub async fn attach_faults(
        &self,
        link: Link,
        me: cairn_faults::net::Endpoint,
        fleet: &cairn_proto::keys::Fleet,
    ) -> Result<Link, AttachError> {
        let Some(plan) = &self.faults else {
            return Ok(link);
        };
        let Some(layer) = FaultLayer::from_plan(plan, me, link.counters().clone())? else {
            return Ok(link);
        };
        let link = link.with_faults(layer.clone());
        layer.start(&link, fleet).await?;
        Ok(link)
    }

    /// Writes the counters to `metrics_out`, if set (logged, never fatal), at a clean shutdown:
    /// with [`CLEAN_SHUTDOWN`] set to 1, which the periodic snapshots do not carry.
    pub fn write_metrics(&self, counters: &Counters) {
        let _one_writer = METRICS_WRITE.lock().unwrap_or_else(|p| p.into_inner());
        counters.add(CLEAN_SHUTDOWN, 1);
        if let Some(p) = &self.metrics_out {
            match faults::write_metrics(p, counters) {
                Ok(()) => tracing::info!(path = %p.display(), "metrics written"),
                Err(e) => tracing::warn!(path = %p.display(), "cannot write metrics: {e}"),
            }
        }
    }
}

/// The counter a clean shutdown's metrics carry (1); a snapshot left by a killed process has
/// none.
pub const CLEAN_SHUTDOWN: &str = "process.clean_shutdown";

/// Held while metrics are written, so a snapshot never lands after the final write.
static METRICS_WRITE: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Seconds between the periodic metrics snapshots.
pub const METRICS_PERIOD: Duration = Duration::from_secs(1);

impl RunOptions {
    /// Writes the counters to `metrics_out` (if set) every [`METRICS_PERIOD`] until the process
    /// ends, each time atomically: a process that is killed leaves its counters of at most a
    /// second ago.
    pub fn snapshot_metrics(&self, counters: &Counters) {
        let Some(path) = self.metrics_out.clone() else {
            return;
        };
        let counters = counters.clone();
        tokio::spawn(async move {
            let mut every = tokio::time::interval(METRICS_PERIOD);
            let mut warned = false;
            loop {
                every.tick().await;
                let written = {
                    let _one_writer = METRICS_WRITE.lock().unwrap_or_else(|p| p.into_inner());
                    if counters.get(CLEAN_SHUTDOWN) > 0 {
                        break;
                    }
                    faults::write_metrics(&path, &counters)
                };
                if let Err(e) = written
                    && !warned
                {
                    warned = true;
                    tracing::warn!(path = %path.display(), "cannot write a metrics snapshot: {e}");
                }
            }
        });
    }
}

/// Why the fault layer could not be attached.
#[derive(Debug, thiserror::Error)]
pub enum AttachError {
    /// The plan does not fit this process.
    #[error(transparent)]
    Faults(#[from] faults::FaultError),
    /// zenoh refused the layer's subscription.
    #[error(transparent)]
    Link(#[from] LinkError),
}

/// Opens a zenoh session from validated settings.
pub async fn open(settings: &ZenohSettings) -> Result<zenoh::Session, OpenError> {
    let config = settings.to_config()?;
    zenoh::open(config)
        .await
        .map_err(|e| OpenError::Zenoh(e.to_string()))
}

/// Why a session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The settings are invalid.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// zenoh failed to open the session (router unreachable, bad credentials, port in use, …).
    #[error("could not open the zenoh session: {0}")]
    Zenoh(String),
}

/// An id for this run of a process (`Header.incarnation`): the start time in microseconds, so a
/// restarted publisher is not mistaken for one whose sequence numbers went backwards.
pub fn incarnation() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(1, |d| d.as_micros() as u64)
        .max(1)
}

/// The wall clock, UNIX seconds (0 if the system clock is before 1970).
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Resolves on SIGINT (Ctrl-C) or SIGTERM: the daemons' clean-shutdown trigger.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(e) => {
                tracing::warn!("cannot watch SIGTERM ({e}); only Ctrl-C stops this process");
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
    tracing::info!("shutdown requested");
}

/// A daemon's exit status for `result`: success, or the error (with its causes, as `{:#}`
/// prints them) logged and printed on stderr as `<binary>: <error>`.
pub fn exit_code<E: std::fmt::Display>(
    binary: &str,
    result: Result<(), E>,
) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            eprintln!("{binary}: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Sets up `tracing` logs on stderr: `RUST_LOG` filters (default `info`); `json` selects JSON
/// lines instead of human-readable ones.
pub fn init_logging(json: bool) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,zenoh=warn"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr);
    if json {
        builder.json().init();
    } else {
        builder.init();
    }
}
