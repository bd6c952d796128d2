//! The view's only contact with zenoh: a session opened from [`ZenohSettings`] (multicast
//! scouting and gossip off, explicit loopback endpoints unless configured otherwise), one
//! subscriber on everything of the fleet and one liveliness watch on its robots.
//!
//! The callbacks copy the sample and push it into the bounded input queue without waiting;
//! validation happens in the state, so a recording keeps even what the view rejects.

use cairn_proto::keys::{self, Fleet};
use cairn_transport::{Counters, ZenohSettings, unix_now};
use tokio::sync::mpsc;
use zenoh::sample::SampleKind;

use crate::ViewError;
use crate::state::Input;

/// Opens the session and starts feeding `tx`; the subscriptions live as long as the session.
pub(crate) async fn start(
    settings: &ZenohSettings,
    fleet: &Fleet,
    tx: mpsc::Sender<Input>,
    counters: Counters,
) -> Result<zenoh::Session, ViewError> {
    let session = cairn_transport::open(settings).await?;
    let push = {
        let counters = counters.clone();
        move |tx: &mpsc::Sender<Input>, input: Input| {
            if tx.try_send(input).is_err() {
                counters.incr("dropped.view.queue_full");
            }
        }
    };
    let samples = tx.clone();
    let push_sample = push.clone();
    session
        .declare_subscriber(keys::fleet_all(fleet))
        .callback(move |sample| {
            if sample.kind() != SampleKind::Put {
                return;
            }
            let input = Input::Sample {
                key: sample.key_expr().as_str().to_owned(),
                payload: sample.payload().to_bytes().into_owned(),
                time: unix_now(),
            };
            push_sample(&samples, input);
        })
        .background()
        .await
        .map_err(|e| ViewError::Zenoh(e.to_string()))?;
    session
        .liveliness()
        .declare_subscriber(keys::all_robots_alive(fleet))
        .history(true)
        .callback(move |sample| {
            let input = Input::Alive {
                key: sample.key_expr().as_str().to_owned(),
                alive: sample.kind() == SampleKind::Put,
                time: unix_now(),
            };
            push(&tx, input);
        })
        .background()
        .await
        .map_err(|e| ViewError::Zenoh(e.to_string()))?;
    tracing::info!(fleet = %fleet, "view subscribed to {}", keys::fleet_all(fleet));
    Ok(session)
}
