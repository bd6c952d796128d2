//! One ROS 2 node on a zenoh session, as rmw_zenoh makes one: its liveliness token, and
//! publishers and subscriptions with theirs, so `ros2 node list` and `ros2 topic list` show
//! it; payloads in CDR with the 33-byte attachment; transient-local topics through zenoh-ext's
//! advanced publisher (a cache of `depth` samples, publisher detection, sporadic heartbeats)
//! and advanced subscriber (history from late-joining publishers), as rmw_zenoh declares
//! them from Jazzy 0.2.2 and on Kilted.
//!
//! The formats are `cairn-ros2`'s (byte for byte as rmw_zenoh_cpp, checked against rosbags'
//! encoder in that crate's tests); this module only declares and moves bytes.
//!
//! Samples that fail to decode are counted as `rejected.ros2.<topic>` (and logged once per
//! topic), never delivered.

use std::marker::PhantomData;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cairn_ros2::keys::{IdCounter, NodeInfo, Token, TopicInfo};
use cairn_ros2::qos::{Durability, Qos, Reliability};
use cairn_ros2::{Attachment, Limits, Message, PublisherSequence};
use zenoh::liveliness::LivelinessToken;
use zenoh::qos::CongestionControl;
use zenoh_ext::{
    AdvancedPublisher, AdvancedPublisherBuilderExt, AdvancedSubscriberBuilderExt, CacheConfig,
    HistoryConfig, MissDetectionConfig,
};

use crate::metrics::Counters;

/// rmw_zenoh's heartbeat period for reliable transient-local publishers
/// (`SAMPLE_MISS_DETECTION_HEARTBEAT_PERIOD`).
const HEARTBEAT: Duration = Duration::from_millis(500);
/// How long an advanced subscriber waits for a late publisher's history.
const HISTORY_TIMEOUT: Duration = Duration::from_secs(10);

/// Declaring a ROS entity failed.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// A name, type or QoS that ROS refuses.
    #[error(transparent)]
    Ros(#[from] cairn_ros2::Error),
    /// zenoh refused a declaration or a publication.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

fn zerr(e: impl std::fmt::Display) -> RosError {
    RosError::Zenoh(e.to_string())
}

/// A ROS 2 node: the session it lives on, its name and its entities' tokens.
pub struct RosNode {
    session: zenoh::Session,
    info: NodeInfo,
    ids: Mutex<IdCounter>,
    counters: Counters,
    limits: Limits,
    tokens: Mutex<Vec<LivelinessToken>>,
}

impl std::fmt::Debug for RosNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosNode")
            .field("info", &self.info)
            .finish_non_exhaustive()
    }
}

impl RosNode {
    /// Declares node `name` in `namespace` (`""` or `/` for none) on `domain_id`.
    pub async fn new(
        session: zenoh::Session,
        domain_id: u32,
        namespace: &str,
        name: &str,
        counters: Counters,
    ) -> Result<Arc<Self>, RosError> {
        let mut ids = IdCounter::new();
        let info = NodeInfo {
            domain_id,
            zid: session.zid().to_string(),
            node_id: ids.next_id(),
            enclave: "/".into(),
            namespace: if namespace.is_empty() {
                "/".into()
            } else {
                namespace.to_owned()
            },
            name: name.to_owned(),
        };
        info.validate()?;
        let node = Arc::new(Self {
            session,
            info,
            ids: Mutex::new(ids),
            counters,
            limits: Limits::default(),
            tokens: Mutex::new(Vec::new()),
        });
        let token = Token::node(node.info.clone())?;
        node.declare_token(&token).await?;
        tracing::info!(token = token.key_expr(), "ROS 2 node declared");
        Ok(node)
    }

    /// The node as its tokens name it.
    pub fn info(&self) -> &NodeInfo {
        &self.info
    }

    fn next_id(&self) -> u64 {
        self.ids.lock().unwrap_or_else(|p| p.into_inner()).next_id()
    }

    async fn declare_token(&self, token: &Token) -> Result<(), RosError> {
        let t = self
            .session
            .liveliness()
            .declare_token(token.key_expr())
            .await
            .map_err(zerr)?;
        self.tokens
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(t);
        Ok(())
    }

    /// Subscribes to `topic` (fully qualified) with `qos`; each sample that decodes as `M`
    /// goes to `deliver` with its attachment (`None` when absent or malformed: rmw_zenoh's
    /// own publishers always send one, other zenoh clients may not). Transient-local
    /// subscriptions also receive the history of publishers that were there first.
    pub async fn subscribe<M, F>(&self, topic: &str, qos: Qos, deliver: F) -> Result<(), RosError>
    where
        M: Message + Send + 'static,
        F: Fn(M, Option<Attachment>) + Send + Sync + 'static,
    {
        let info = TopicInfo::of::<M>(topic, qos)?;
        let key = info.data_key(self.info.domain_id)?;
        let token = Token::subscription(self.info.clone(), self.next_id(), info.clone())?;
        let counters = self.counters.clone();
        let limits = self.limits.clone();
        let name = topic.to_owned();
        let callback = move |sample: zenoh::sample::Sample| {
            let len = sample.payload().len();
            if len > limits.max_payload_bytes {
                reject(&counters, &name, &format!("{len} bytes"));
                return;
            }
            let bytes = sample.payload().to_bytes();
            match cairn_ros2::decode::<M>(&bytes, &limits) {
                Ok(msg) => {
                    counters.incr(&format!("received.ros2.{name}"));
                    let meta = sample
                        .attachment()
                        .and_then(|a| Attachment::decode(&a.to_bytes()).ok());
                    deliver(msg, meta);
                }
                Err(e) => reject(&counters, &name, &e.to_string()),
            }
        };
        let sub = self
            .session
            .declare_subscriber(key.clone())
            .allowed_origin(zenoh::sample::Locality::Remote);
        if info.qos.durability == Durability::TransientLocal {
            sub.callback(callback)
                .advanced()
                .history(
                    HistoryConfig::default()
                        .detect_late_publishers()
                        .max_samples(info.qos.depth.max(1) as usize),
                )
                .query_timeout(HISTORY_TIMEOUT)
                .subscriber_detection()
                .background()
                .await
                .map_err(zerr)?;
        } else {
            sub.callback(callback).background().await.map_err(zerr)?;
        }
        self.declare_token(&token).await?;
        tracing::debug!(key, "ROS 2 subscription declared");
        Ok(())
    }

    /// Declares a publisher of `M` on `topic` (fully qualified) with `qos`.
    pub async fn publisher<M: Message>(
        &self,
        topic: &str,
        qos: Qos,
    ) -> Result<RosPublisher<M>, RosError> {
        let info = TopicInfo::of::<M>(topic, qos)?;
        let key = info.data_key(self.info.domain_id)?;
        let token = Token::publisher(self.info.clone(), self.next_id(), info.clone())?;
        let reliable = info.qos.reliability == Reliability::Reliable;
        let mut builder = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Drop)
            .reliability(if reliable {
                zenoh::qos::Reliability::Reliable
            } else {
                zenoh::qos::Reliability::BestEffort
            })
            .advanced();
        if info.qos.durability == Durability::TransientLocal {
            builder = builder
                .publisher_detection()
                .cache(CacheConfig::default().max_samples(info.qos.depth.max(1) as usize));
            if reliable {
                builder = builder.sample_miss_detection(
                    MissDetectionConfig::default().sporadic_heartbeat(HEARTBEAT),
                );
            }
        }
        let publisher = builder.await.map_err(zerr)?;
        self.declare_token(&token).await?;
        tracing::debug!(key, "ROS 2 publisher declared");
        Ok(RosPublisher {
            publisher,
            sequence: Mutex::new(PublisherSequence::new(token.gid())),
            limits: self.limits.clone(),
            counters: self.counters.clone(),
            name: topic.to_owned(),
            _msg: PhantomData,
        })
    }
}

/// Counts a ROS 2 sample refused on `topic` as `rejected.ros2.<topic>` (whether it did not
/// decode or its contents were refused), logging the first one per topic as a warning.
pub fn reject(counters: &Counters, topic: &str, detail: &str) {
    let name = format!("rejected.ros2.{topic}");
    if counters.get(&name) == 0 {
        tracing::warn!(topic, detail, "rejected ROS 2 sample");
    } else {
        tracing::debug!(topic, detail, "rejected ROS 2 sample");
    }
    counters.incr(&name);
}

/// A publisher of `M` on one topic.
pub struct RosPublisher<M> {
    publisher: AdvancedPublisher<'static>,
    sequence: Mutex<PublisherSequence>,
    limits: Limits,
    counters: Counters,
    name: String,
    _msg: PhantomData<fn(&M)>,
}

impl<M> std::fmt::Debug for RosPublisher<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosPublisher")
            .field("topic", &self.name)
            .finish_non_exhaustive()
    }
}

impl<M: Message> RosPublisher<M> {
    /// Publishes `msg` with the next attachment, stamped now.
    pub async fn put(&self, msg: &M) -> Result<(), RosError> {
        let payload = cairn_ros2::encode_checked(msg, &self.limits)?;
        let now_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
        let attachment = self
            .sequence
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .next_attachment(now_ns)
            .encode();
        let n = payload.len() as u64;
        self.publisher
            .put(payload)
            .attachment(attachment.to_vec())
            .await
            .map_err(zerr)?;
        self.counters.incr(&format!("sent.ros2.{}", self.name));
        self.counters
            .add(&format!("sent_bytes.ros2.{}", self.name), n);
        Ok(())
    }
}
