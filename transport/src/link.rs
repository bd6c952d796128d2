//! [`Link`]: one process's typed view of its zenoh session.
//!
//! Publishing: every message gets a header (protocol version, sender, a sequence number per key,
//! the process's incarnation, a stamp), is validated and size-checked before it leaves
//! ([`cairn_proto::encode_checked`]), and goes out with the QoS the contract gives its key
//! ([`cairn_proto::keys::KEY_SPECS`]). Subscribing: callbacks decode with
//! [`cairn_proto::decode_at`] (so a message on the wrong key, a spoofed robot id, NaN, an
//! oversized or malformed payload never reaches the decision loop), count each rejection as
//! `rejected.<reason>` and `rejected.<kind>.<reason>`, pass radio traffic through the fault
//! layer when one is attached ([`crate::faults`]), refuse replays, duplicates and incarnations
//! from the future (windows over each sender's header sequence numbers,
//! [`crate::replay::ReplayFilter`]), and hand what passed
//! to an [`Inbox`] without blocking zenoh.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cairn_proto::keys::{self, Congestion, Priority, Qos};
use cairn_proto::v1::{Header, SenderKind};
use cairn_proto::{MessageKind, ProtoError, RejectReason, WireMessage};
use zenoh::sample::SampleKind;

use crate::faults::{Deliver, FaultLayer, radio_sender};
use crate::replay::{Replay, ReplayFilter};
use crate::{Counters, Inbox, unix_now};

/// Why a publish or a declaration failed.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The message would be rejected by every receiver; it was not sent.
    #[error("refusing to publish an invalid {kind} on {key}: {source}")]
    Invalid {
        /// What it was.
        kind: MessageKind,
        /// Where it was going.
        key: String,
        /// Why receivers would reject it.
        source: ProtoError,
    },
    /// zenoh refused (session closed, bad key expression, …).
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// A validated message and the key it arrived on.
#[derive(Debug, Clone)]
pub struct Received<M> {
    /// The key expression of the sample.
    pub key: String,
    /// The message, already validated against the key.
    pub msg: M,
}

/// A liveliness token appearing or disappearing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Presence {
    /// The token's key, e.g. `cairn/<fleet>/alive/robot/3`.
    pub key: String,
    /// `true` when the token appeared (or was there when we subscribed), `false` when it left.
    pub alive: bool,
}

/// The QoS of the contract's key `key` (the defaults of a sensor stream if the key is not one).
pub fn qos_of(key: &str) -> Qos {
    keys::parse(key)
        .ok()
        .and_then(|k| k.spec().qos)
        .unwrap_or(Qos {
            reliability: keys::Reliability::BestEffort,
            congestion: Congestion::Drop,
            priority: Priority::Data,
        })
}

fn zenoh_congestion(c: Congestion) -> zenoh::qos::CongestionControl {
    match c {
        Congestion::Drop => zenoh::qos::CongestionControl::Drop,
        Congestion::Block => zenoh::qos::CongestionControl::Block,
    }
}

fn zenoh_priority(p: Priority) -> zenoh::qos::Priority {
    use zenoh::qos::Priority as Z;
    match p {
        Priority::RealTime => Z::RealTime,
        Priority::InteractiveHigh => Z::InteractiveHigh,
        Priority::InteractiveLow => Z::InteractiveLow,
        Priority::DataHigh => Z::DataHigh,
        Priority::Data => Z::Data,
        Priority::DataLow => Z::DataLow,
        Priority::Background => Z::Background,
    }
}

/// What a process declared on a key: the roles of the key table ([`keys::KeySpec`]) as the
/// process really takes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Declared {
    /// Published on the key (reported at the first put).
    Publisher,
    /// Subscribed to it.
    Subscriber,
    /// Declared a queryable on it.
    Queryable,
    /// Queried it (reported at the first query).
    Query,
    /// Declared a liveliness token on it.
    Token,
    /// Watched liveliness tokens matching it.
    LivelinessSubscriber,
}

impl Declared {
    /// Every declaration, in a fixed order.
    pub const ALL: [Declared; 6] = [
        Declared::Publisher,
        Declared::Subscriber,
        Declared::Queryable,
        Declared::Query,
        Declared::Token,
        Declared::LivelinessSubscriber,
    ];

    /// The name in a [`DECLARED_PREFIX`] line.
    pub fn as_str(self) -> &'static str {
        match self {
            Declared::Publisher => "publisher",
            Declared::Subscriber => "subscriber",
            Declared::Queryable => "queryable",
            Declared::Query => "query",
            Declared::Token => "token",
            Declared::LivelinessSubscriber => "liveliness_subscriber",
        }
    }

    /// The declaration a [`DECLARED_PREFIX`] line names.
    pub fn parse(s: &str) -> Option<Declared> {
        Declared::ALL.into_iter().find(|d| d.as_str() == s)
    }
}

/// Start of the line a process prints on stdout for each of its declarations when the
/// environment variable [`DECLARATIONS_ENV`] is set: `CAIRN_DECLARED {"as":"subscriber",
/// "key":"cairn/f/robot/*/pose"}` (one JSON object). Tests compare them with the key table.
pub const DECLARED_PREFIX: &str = "CAIRN_DECLARED ";

/// The environment variable that turns on [`DECLARED_PREFIX`] lines (any value).
pub const DECLARATIONS_ENV: &str = "CAIRN_DECLARATIONS";

/// The declarations a link has reported.
type Reported = BTreeSet<(Declared, String)>;

/// A process's session plus its identity on the wire. Cheap to clone.
#[derive(Clone)]
pub struct Link {
    session: zenoh::Session,
    counters: Counters,
    sender: SenderKind,
    id: u32,
    incarnation: u64,
    seq: Arc<Mutex<BTreeMap<String, u64>>>,
    faults: Option<Arc<FaultLayer>>,
    /// The keys already reported as published or queried, when declarations are reported.
    reported: Option<Arc<Mutex<Reported>>>,
}

impl std::fmt::Debug for Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Link")
            .field("sender", &self.sender)
            .field("id", &self.id)
            .field("incarnation", &self.incarnation)
            .finish_non_exhaustive()
    }
}

impl Link {
    /// Wraps an open session. `incarnation` tells this run of the process from earlier ones
    /// (e.g. start time in microseconds).
    pub fn new(
        session: zenoh::Session,
        counters: Counters,
        sender: SenderKind,
        id: u32,
        incarnation: u64,
    ) -> Self {
        Self {
            session,
            counters,
            sender,
            id,
            incarnation,
            seq: Arc::default(),
            faults: None,
            reported: std::env::var_os(DECLARATIONS_ENV).map(|_| Arc::default()),
        }
    }

    /// Reports a declaration on stdout as a [`DECLARED_PREFIX`] line, once per key and kind, if
    /// [`DECLARATIONS_ENV`] is set. Every declaration this type makes reports itself; call this
    /// only for one made on [`Link::session`] directly.
    pub fn report_declared(&self, what: Declared, key: &str) {
        let Some(reported) = &self.reported else {
            return;
        };
        let mut seen = reported.lock().unwrap_or_else(|p| p.into_inner());
        if seen.insert((what, key.to_owned())) {
            // Keys are validated ([a-z0-9_-] chunks, `*`, `/`): nothing to escape in JSON.
            println!(
                "{DECLARED_PREFIX}{{\"as\":\"{}\",\"key\":\"{key}\"}}",
                what.as_str()
            );
        }
    }

    /// Routes this link's received radio traffic through `layer` (subscriptions and liveliness
    /// watches declared from now on). Start the layer with [`FaultLayer::start`].
    pub fn with_faults(mut self, layer: Arc<FaultLayer>) -> Self {
        self.faults = Some(layer);
        self
    }

    /// The fault layer, if one is attached.
    pub fn faults(&self) -> Option<&Arc<FaultLayer>> {
        self.faults.as_ref()
    }

    /// Passes a validated message through a subscription's replay filter (each subscription has
    /// its own, so two subscriptions that both match a key each see every sample once); `false`
    /// (counted) if refused.
    pub fn admit(
        &self,
        filter: &Mutex<ReplayFilter>,
        kind: MessageKind,
        key: &str,
        header: Option<&Header>,
    ) -> bool {
        let Some(h) = header else { return true };
        // Subscriptions never deliver this session's own publications, so a message claiming
        // to come from this process is someone else's forgery or a replay of ours.
        if h.sender_kind == self.sender as i32 && h.sender_id == self.id {
            self.reject(
                kind,
                key,
                RejectReason::Spoofed,
                "claims to come from this process",
            );
            return false;
        }
        let verdict = filter
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .check(key, h, unix_now());
        match verdict {
            Ok(()) => true,
            Err(r) => {
                let (reason, detail) = match r {
                    Replay::Repeated => {
                        (RejectReason::Replayed, "sequence number already accepted")
                    }
                    Replay::Stale => (
                        RejectReason::Replayed,
                        "older than the reordering window or an earlier incarnation",
                    ),
                    Replay::Future => (
                        RejectReason::Future,
                        "incarnation ahead of our clock, or a second new one within a second",
                    ),
                };
                self.reject(kind, key, reason, detail);
                false
            }
        }
    }

    /// The session.
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// The counters (sent, rejected, dropped).
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The next header for a message on `key` stamped `stamp` seconds.
    pub fn header(&self, key: &str, stamp: f64) -> Header {
        let seq = {
            let mut seqs = self.seq.lock().unwrap_or_else(|p| p.into_inner());
            let s = seqs.entry(key.to_owned()).or_insert(0);
            *s += 1;
            *s
        };
        Header::new(self.sender, self.id, seq, stamp.max(0.0)).with_incarnation(self.incarnation)
    }

    fn encode<M: WireMessage>(&self, key: &str, msg: &M) -> Result<Vec<u8>, LinkError> {
        cairn_proto::encode_checked(msg).map_err(|source| {
            self.counters.incr(&format!("refused.{}", M::KIND.name()));
            LinkError::Invalid {
                kind: M::KIND,
                key: key.to_owned(),
                source,
            }
        })
    }

    /// Validates and publishes `msg` on `key` with the key's QoS.
    pub async fn put<M: WireMessage>(&self, key: &str, msg: &M) -> Result<(), LinkError> {
        let bytes = self.encode(key, msg)?;
        let qos = qos_of(key);
        let n = bytes.len() as u64;
        self.session
            .put(key, bytes)
            .encoding(M::KIND.content_type())
            .congestion_control(zenoh_congestion(qos.congestion))
            .priority(zenoh_priority(qos.priority))
            .await
            .map_err(|e| LinkError::Zenoh(e.to_string()))?;
        self.report_declared(Declared::Publisher, key);
        self.counters.incr(&format!("sent.{}", M::KIND.name()));
        self.counters
            .add(&format!("sent_bytes.{}", M::KIND.name()), n);
        Ok(())
    }

    /// Counts and logs a rejected input. The first rejection of each kind and reason is a
    /// warning; later ones are debug lines (the counters keep the totals).
    pub fn reject(&self, kind: MessageKind, key: &str, reason: RejectReason, detail: &str) {
        let name = format!("rejected.{}.{}", kind.name(), reason.as_str());
        let first = self.counters.get(&name) == 0;
        self.counters.incr(&name);
        self.counters.incr(&format!("rejected.{}", reason.as_str()));
        if first {
            tracing::warn!(%kind, key, reason = reason.as_str(), detail, "rejected input");
        } else {
            tracing::debug!(%kind, key, reason = reason.as_str(), detail, "rejected input");
        }
    }

    /// The last step of a subscription: the replay filter, then the inbox.
    fn accept<M: WireMessage, T>(
        &self,
        replay: &Mutex<ReplayFilter>,
        inbox: &Inbox<T>,
        wrap: fn(Received<M>) -> T,
        r: Received<M>,
        n: usize,
    ) {
        if self.admit(replay, M::KIND, &r.key, r.msg.header()) {
            self.counters.incr(&format!("received.{}", M::KIND.name()));
            inbox.push_sized(wrap(r), n);
        }
    }

    /// Subscribes to `key_expr`; every sample is decoded as `M` against its own key, and what
    /// passes goes to `inbox` as `wrap(received)`. The subscription lives as long as the session.
    pub async fn subscribe<M, T>(
        &self,
        key_expr: &str,
        inbox: Inbox<T>,
        wrap: fn(Received<M>) -> T,
    ) -> Result<(), LinkError>
    where
        M: WireMessage + Send + Sync + 'static,
        T: Send + 'static,
    {
        self.report_declared(Declared::Subscriber, key_expr);
        let link = self.clone();
        let replay: Arc<Mutex<ReplayFilter>> = Arc::default();
        self.session
            .declare_subscriber(key_expr)
            // A process never needs its own publications (an agent's own tiles, poses, intents).
            .allowed_origin(zenoh::sample::Locality::Remote)
            .callback(move |sample| {
                let key = sample.key_expr().as_str().to_owned();
                // Refused before the payload is copied into one buffer.
                let len = sample.payload().len();
                if len > M::KIND.max_payload() {
                    let e = ProtoError::Oversized {
                        kind: M::KIND,
                        len,
                        max: M::KIND.max_payload(),
                    };
                    link.reject(M::KIND, &key, e.reason(), &e.to_string());
                    return;
                }
                let bytes = sample.payload().to_bytes();
                match cairn_proto::decode_at::<M>(&key, &bytes) {
                    Ok(msg) => {
                        let received = Received {
                            key,
                            msg: msg.into_inner(),
                        };
                        // Only radio traffic through a fault layer is held back (and cloned,
                        // since the network may duplicate it); everything else goes straight on.
                        let radio = link.faults.as_ref().and_then(|layer| {
                            radio_sender(&received.key)
                                .filter(|from| *from != layer.me())
                                .map(|from| (layer, from))
                        });
                        match radio {
                            Some((layer, from)) => {
                                let (l, inbox, replay) =
                                    (link.clone(), inbox.clone(), replay.clone());
                                let n = bytes.len();
                                let deliver: Deliver = Arc::new(move || {
                                    l.accept(&replay, &inbox, wrap, received.clone(), n);
                                });
                                layer.route(from, layer.me(), bytes.len(), deliver);
                            }
                            None => link.accept(&replay, &inbox, wrap, received, bytes.len()),
                        }
                    }
                    Err(e) => link.reject(M::KIND, &key, e.reason(), &e.to_string()),
                }
            })
            .background()
            .await
            .map_err(|e| LinkError::Zenoh(e.to_string()))
    }

    /// Declares this process's liveliness token on `key`; it lives as long as the session.
    pub async fn declare_token(
        &self,
        key: &str,
    ) -> Result<zenoh::liveliness::LivelinessToken, LinkError> {
        self.report_declared(Declared::Token, key);
        self.session
            .liveliness()
            .declare_token(key)
            .await
            .map_err(|e| LinkError::Zenoh(e.to_string()))
    }

    /// Watches liveliness tokens matching `key_expr`, starting with the ones already there.
    /// With a fault layer, a token is shown only while its owner is reachable (partitions,
    /// radio range).
    pub async fn watch_liveliness(
        &self,
        key_expr: &str,
        inbox: Inbox<Presence>,
    ) -> Result<(), LinkError> {
        self.report_declared(Declared::LivelinessSubscriber, key_expr);
        let faults = self.faults.clone();
        self.session
            .liveliness()
            .declare_subscriber(key_expr)
            .history(true)
            .callback(move |sample| {
                let key = sample.key_expr().as_str().to_owned();
                let alive = sample.kind() == SampleKind::Put;
                match &faults {
                    Some(layer) => layer.presence(key, alive, &inbox),
                    None => {
                        inbox.push(Presence { key, alive });
                    }
                }
            })
            .background()
            .await
            .map_err(|e| LinkError::Zenoh(e.to_string()))
    }
}

impl Link {
    /// Declares a queryable on `key`, calling `callback` with each query; it lives as long as
    /// the session.
    pub async fn declare_queryable(
        &self,
        key: &str,
        callback: impl Fn(zenoh::query::Query) + Send + Sync + 'static,
    ) -> Result<(), LinkError> {
        self.report_declared(Declared::Queryable, key);
        self.session
            .declare_queryable(key)
            .callback(callback)
            .background()
            .await
            .map_err(|e| LinkError::Zenoh(e.to_string()))
    }

    /// Validates `request` and sends it as a query on `key`; every reply is kept (they all carry
    /// the same key, so zenoh's default consolidation would keep one), until `timeout`.
    pub async fn query<M: WireMessage>(
        &self,
        key: &str,
        request: &M,
        timeout: Duration,
    ) -> Result<zenoh::handlers::FifoChannelHandler<zenoh::query::Reply>, LinkError> {
        let bytes = self.encode(key, request)?;
        self.report_declared(Declared::Query, key);
        self.session
            .get(key)
            .payload(bytes)
            .encoding(M::KIND.content_type())
            .consolidation(zenoh::query::ConsolidationMode::None)
            .timeout(timeout)
            .await
            .map_err(|e| LinkError::Zenoh(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qos_follows_the_key_table() {
        let a = qos_of("cairn/f/coord/assignment");
        assert_eq!(a.congestion, Congestion::Block);
        let s = qos_of("cairn/f/robot/3/scan");
        assert_eq!(s.congestion, Congestion::Drop);
        assert_eq!(s.priority, Priority::DataHigh);
        let c = qos_of("cairn/f/robot/12/cmd_vel");
        assert_eq!(c.priority, Priority::RealTime);
        // Every key of the table gets exactly the table's QoS.
        let fleet = keys::Fleet::new("f").unwrap();
        for spec in keys::KEY_SPECS {
            if let Some(q) = spec.qos {
                assert_eq!(qos_of(&spec.shape.build(&fleet, 3)), q, "{}", spec.pattern);
            }
        }
    }
}
