//! `cairn-view`: a live web view of a fleet, MCAP recordings of what it hears, and replay.
//!
//! - [`state`]: the pure core. Samples (key, payload bytes, receive time), liveliness changes and
//!   clock ticks in; the updates a page needs out, and a snapshot for a new page. The merged map
//!   is the agents' own `OccupancyMap` fed with their tile stream.
//! - [`record`]: MCAP files with the contract's protobuf schemas, and reading them back.
//! - `transport`: the only module that touches zenoh (a client session from
//!   [`cairn_transport::ZenohSettings`], so multicast scouting is off), feeding the state.
//! - `replay`: feeds a recording instead, at its recorded pace times a speed.
//! - `server`: the page (embedded assets) and its server-sent event stream (a snapshot, then
//!   batches of updates).
//!
//! [`run`] wires them: one task owns the state and applies inputs in batches, broadcasting each
//! batch's updates to every page; the recorder writes on its own thread.

use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cairn_proto::keys::Fleet;
use cairn_transport::{Counters, ZenohSettings};
use tokio::sync::{broadcast, mpsc, watch};

pub mod record;
mod replay;
mod server;
pub mod state;
mod transport;

use state::{Input, Update, ViewConfig, ViewState};

/// Inputs queued between zenoh's callbacks and the state task; when full, new samples are
/// dropped and counted (`dropped.view.queue_full`): the page then misses them, the fleet does
/// not notice.
pub const INPUT_QUEUE: usize = 16_384;

/// Samples queued for the recorder thread; when full, dropped and counted
/// (`dropped.record.queue_full`).
pub const RECORD_QUEUE: usize = 65_536;

/// Batches of updates buffered per page; a page that falls further behind gets a fresh
/// snapshot instead.
pub const PAGE_QUEUE: usize = 256;

/// Inputs applied per batch at most (one broadcast per batch).
const BATCH: usize = 512;

/// Where the view's inputs come from.
#[derive(Debug, Clone)]
pub enum Source {
    /// A live fleet.
    Live {
        /// How to join zenoh (a client of the fleet's router).
        zenoh: ZenohSettings,
        /// The fleet.
        fleet: Fleet,
    },
    /// A recording, replayed at its recorded pace times `speed`.
    Replay {
        /// The MCAP file.
        file: PathBuf,
        /// Recorded seconds per wall second.
        speed: f64,
    },
}

/// Everything `cairn-view` needs.
#[derive(Debug, Clone)]
pub struct Config {
    /// Live or replay.
    pub source: Source,
    /// The agents' map grid.
    pub view: ViewConfig,
    /// Record every sample into this MCAP file (live only).
    pub record: Option<PathBuf>,
}

/// What can stop the view.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The configuration is unusable.
    #[error("{0}")]
    Config(String),
    /// The map could not be set up with the given grid.
    #[error("map: {0}")]
    Map(#[from] cairn_core::occupancy::OccupancyError),
    /// zenoh could not be joined.
    #[error(transparent)]
    Open(#[from] cairn_transport::OpenError),
    /// zenoh refused a declaration.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The recording could not be written or read.
    #[error(transparent)]
    Record(#[from] record::RecordError),
    /// The HTTP server failed.
    #[error("http: {0}")]
    Http(#[from] std::io::Error),
}

/// The shared state behind the pages: the view, and the feed of update batches (JSON arrays).
/// A batch is broadcast while the state's lock is held, so a page that takes a snapshot and
/// subscribes under the same lock misses nothing and sees nothing twice.
#[derive(Debug)]
pub(crate) struct Hub {
    pub state: Mutex<ViewState>,
    pub feed: broadcast::Sender<Arc<str>>,
}

impl Hub {
    /// The snapshot as JSON and a subscription to every batch after it.
    pub fn join(&self) -> (String, broadcast::Receiver<Arc<str>>) {
        let state = self.state.lock().unwrap_or_else(|p| p.into_inner());
        let rx = self.feed.subscribe();
        (to_json(&state.snapshot()), rx)
    }
}

fn to_json(updates: &[Update]) -> String {
    // Plain data of strings and finite numbers: serialisation cannot fail.
    serde_json::to_string(updates).unwrap_or_else(|_| "[]".into())
}

impl Config {
    /// Checks the settings before anything starts.
    pub fn validate(&self) -> Result<(), ViewError> {
        let v = &self.view;
        if !(v.resolution.is_finite() && v.resolution > 0.0) {
            return Err(ViewError::Config(format!(
                "resolution {} must be a positive number of metres",
                v.resolution
            )));
        }
        if !(v.map_extent.is_finite() && v.map_extent > 0.0) {
            return Err(ViewError::Config(format!(
                "map extent {} must be a positive number of metres",
                v.map_extent
            )));
        }
        match &self.source {
            Source::Live { zenoh, .. } => zenoh
                .validate()
                .map_err(|e| ViewError::Config(e.to_string())),
            Source::Replay { speed, .. } => {
                if self.record.is_some() {
                    return Err(ViewError::Config(
                        "a replay cannot be recorded again: drop --record".into(),
                    ));
                }
                if speed.is_finite() && *speed > 0.0 {
                    Ok(())
                } else {
                    Err(ViewError::Config(format!(
                        "speed {speed} must be a positive number"
                    )))
                }
            }
        }
    }
}

/// Runs the view on `listener` until `shutdown` resolves; see the crate docs. Prints
/// `CAIRN_READY {"role":"view","url":"http://ADDR/"}` on stdout once the page is served and
/// the source is running.
pub async fn run(
    config: Config,
    listener: tokio::net::TcpListener,
    shutdown: impl Future<Output = ()>,
) -> Result<(), ViewError> {
    config.validate()?;
    let state = ViewState::new(config.view)?;
    let counters = Counters::default();
    let (feed, _) = broadcast::channel(PAGE_QUEUE);
    let hub = Arc::new(Hub {
        state: Mutex::new(state),
        feed,
    });
    let (input_tx, input_rx) = mpsc::channel::<Input>(INPUT_QUEUE);
    let (stop_tx, stop_rx) = watch::channel(false);

    let recorder = match &config.record {
        Some(path) => Some(record::spawn_writer(path, counters.clone())?),
        None => None,
    };

    // The source: zenoh (kept open while the view runs) or a recording.
    let mut session = None;
    match &config.source {
        Source::Live { zenoh, fleet } => {
            session =
                Some(transport::start(zenoh, fleet, input_tx.clone(), counters.clone()).await?);
            tokio::spawn(ticks(input_tx.clone(), stop_rx.clone()));
        }
        Source::Replay { file, speed } => {
            let inputs = record::read_file(file)?;
            tracing::info!(file = %file.display(), messages = inputs.len(), speed, "replaying");
            tokio::spawn(replay::play(
                inputs,
                *speed,
                input_tx.clone(),
                stop_rx.clone(),
            ));
        }
    }
    drop(input_tx);
    let applier = tokio::spawn(apply_inputs(
        hub.clone(),
        input_rx,
        recorder.as_ref().map(|r| r.sender()),
        counters.clone(),
    ));

    let addr: SocketAddr = listener.local_addr()?;
    let app = server::router(hub.clone(), stop_rx.clone());
    println!("CAIRN_READY {{\"role\":\"view\",\"url\":\"http://{addr}/\"}}");
    tracing::info!("view on http://{addr}/");
    let mut stopped = stop_rx.clone();
    let serve = axum::serve(listener, app).with_graceful_shutdown(async move {
        let _ = stopped.wait_for(|s| *s).await;
    });
    let serving = tokio::spawn(async move { serve.await });
    shutdown.await;
    let _ = stop_tx.send(true);
    // Pages' streams end on the stop signal, so the server's graceful shutdown finishes.
    match tokio::time::timeout(Duration::from_secs(5), serving).await {
        Ok(Ok(Ok(()))) => {}
        Ok(Ok(Err(e))) => return Err(e.into()),
        Ok(Err(e)) => tracing::warn!("http server task: {e}"),
        Err(_) => tracing::warn!("http server did not stop within 5 s"),
    }
    if let Some(s) = session {
        let _ = s.close().await;
    }
    // The source is gone: the applier drains what is queued and ends.
    let _ = tokio::time::timeout(Duration::from_secs(5), applier).await;
    if let Some(r) = recorder {
        let messages = r.finish()?;
        tracing::info!(messages, "recording written");
    }
    tracing::info!("view stopped");
    Ok(())
}

/// Every second, a clock tick (coverage curve, counters).
async fn ticks(tx: mpsc::Sender<Input>, mut stop: watch::Receiver<bool>) {
    let mut every = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            _ = every.tick() => {}
            _ = stop.wait_for(|s| *s) => return,
        }
        let time = cairn_transport::unix_now();
        if tx.send(Input::Tick { time }).await.is_err() {
            return;
        }
    }
}

/// The state task: applies inputs in batches, hands samples to the recorder, broadcasts each
/// batch's updates.
async fn apply_inputs(
    hub: Arc<Hub>,
    mut rx: mpsc::Receiver<Input>,
    recorder: Option<std::sync::mpsc::SyncSender<Input>>,
    counters: Counters,
) {
    let mut batch = Vec::with_capacity(BATCH);
    while rx.recv_many(&mut batch, BATCH).await > 0 {
        if let Some(r) = &recorder {
            for input in batch.iter().filter(|i| !matches!(i, Input::Tick { .. })) {
                if r.try_send(input.clone()).is_err() {
                    counters.incr("dropped.record.queue_full");
                }
            }
        }
        let state = &mut *hub.state.lock().unwrap_or_else(|p| p.into_inner());
        let mut updates = Vec::new();
        for input in batch.drain(..) {
            updates.extend(state.apply(input));
        }
        for u in &mut updates {
            if let Update::Counters { counters: c } = u {
                c.extend(counters.snapshot());
            }
        }
        if !updates.is_empty() {
            // No page listening is not an error.
            let _ = hub.feed.send(to_json(&updates).into());
        }
    }
}
