//! The page and its event stream.
//!
//! - `GET /`: the page (`assets/index.html`), `GET /app.js`: its script; both embedded in the
//!   binary, no build step.
//! - `GET /events`: server-sent events. The first event, `snapshot`, is a JSON array of
//!   [`crate::state::Update`]s that builds the page from nothing; each `update` event after it
//!   is the batch of updates of one state step. A page that falls more than
//!   [`crate::PAGE_QUEUE`] batches behind gets a new `snapshot` and carries on from there.

use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::http::header;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse};
use axum::routing::get;
use futures_util::Stream;
use tokio::sync::{broadcast, watch};

use crate::Hub;

const INDEX: &str = include_str!("../assets/index.html");
const APP: &str = include_str!("../assets/app.js");

/// The HTTP routes over `hub`; event streams end when `stop` turns true.
pub(crate) fn router(hub: Arc<Hub>, stop: watch::Receiver<bool>) -> Router {
    Router::new()
        .route("/", get(|| async { Html(INDEX) }))
        .route(
            "/app.js",
            get(|| async { ([(header::CONTENT_TYPE, "text/javascript")], APP).into_response() }),
        )
        .route(
            "/events",
            get(move || {
                let (hub, stop) = (hub.clone(), stop.clone());
                async move {
                    Sse::new(events(hub, stop))
                        .keep_alive(KeepAlive::new().interval(Duration::from_secs(5)))
                }
            }),
        )
}

/// Where one page's stream stands.
enum Page {
    /// Send this snapshot next.
    Snapshot(String, broadcast::Receiver<Arc<str>>),
    /// Send what the feed brings.
    Following(broadcast::Receiver<Arc<str>>),
}

/// A page's events: a snapshot, then every batch; ends on `stop` or when the feed closes.
fn events(
    hub: Arc<Hub>,
    stop: watch::Receiver<bool>,
) -> impl Stream<Item = Result<Event, Infallible>> {
    let (snapshot, rx) = hub.join();
    let start = (Page::Snapshot(snapshot, rx), hub, stop);
    futures_util::stream::unfold(start, |(page, hub, mut stop)| async move {
        match page {
            Page::Snapshot(s, rx) => {
                let e = Event::default().event("snapshot").data(s);
                Some((Ok(e), (Page::Following(rx), hub, stop)))
            }
            Page::Following(mut rx) => {
                let next = tokio::select! {
                    r = rx.recv() => r,
                    _ = stop.wait_for(|s| *s) => return None,
                };
                match next {
                    Ok(batch) => {
                        let e = Event::default().event("update").data(&*batch);
                        Some((Ok(e), (Page::Following(rx), hub, stop)))
                    }
                    Err(broadcast::error::RecvError::Lagged(n)) => {
                        tracing::debug!(missed = n, "a page fell behind: sending a new snapshot");
                        let (s, rx) = hub.join();
                        let e = Event::default().event("snapshot").data(s);
                        Some((Ok(e), (Page::Following(rx), hub, stop)))
                    }
                    Err(broadcast::error::RecvError::Closed) => None,
                }
            }
        }
    })
}
