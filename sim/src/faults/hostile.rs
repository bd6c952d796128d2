//! The plan's hostile publishers: garbage, oversized, replayed, mutated and spoofed messages on
//! the fleet's keys, and who should count them as rejected.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Arc, Mutex};

use anyhow::bail;
use cairn_faults::{Attack, FaultPlan};
use cairn_proto::keys::{self, Access, Fleet, Key, Party, RobotTopic};
use cairn_proto::v1::{self, SenderKind};
use cairn_proto::{AnyMessage, HasHeader, MessageKind, RejectReason};
use rand::{Rng, SeedableRng};

use super::verdict::HostileReport;

/// The processes that should count hostile input on `key` as rejected: the key table's
/// subscribers that validate what they read and keep metrics
/// ([`Party::counts_rejections`]): the agent of robot `k` for its own sensor keys, every agent
/// for the fleet's shared keys, the coordinator for bids.
pub(super) fn subscribers(key: &Key, robots: u32) -> Result<Vec<String>, String> {
    let spec = key.spec();
    if spec.access != Access::Topic {
        return Err(format!(
            "{} is not put to subscribers ({}); choose a key the agents or the coordinator \
             subscribe to",
            spec.pattern,
            spec.access.describe()
        ));
    }
    let mut names = BTreeSet::new();
    for party in spec.subscribers.iter().filter(|p| p.counts_rejections()) {
        match party {
            Party::OwnAgent => {
                names.extend(key.robot().map(|r| format!("agent-{r}")));
            }
            Party::PeerAgents | Party::EveryAgent => {
                names.extend((0..robots).map(|i| format!("agent-{i}")));
            }
            Party::Coordinator => {
                names.insert("coordinator".to_owned());
            }
            _ => {}
        }
    }
    if names.is_empty() {
        return Err(format!(
            "no process that keeps metrics subscribes to {} (choose a key the agents or the \
             coordinator read)",
            spec.pattern
        ));
    }
    Ok(names.into_iter().collect())
}

/// A real message of `kind` from `bytes`, its header changed by `f`, encoded again without
/// validation.
pub(super) fn mutate(
    kind: MessageKind,
    bytes: &[u8],
    f: &dyn Fn(&mut v1::Header),
) -> Option<Vec<u8>> {
    let mut m = AnyMessage::decode_unvalidated(kind, bytes).ok()?;
    let mut header = m.header().cloned().unwrap_or_default();
    f(&mut header);
    m.set_header(header);
    Some(m.encode())
}

/// The hostile publishers of a plan.
pub(super) struct Hostiles {
    entries: Vec<HostileEntry>,
    /// Raw bytes last seen per key (for replays and mutations), filled by the observer.
    pub(super) seen: Arc<Mutex<BTreeMap<String, Vec<u8>>>>,
    rng: rand_chacha::ChaCha8Rng,
    pub(super) report: HostileReport,
    /// Hostile messages per (process, kind) it should reject.
    pub(super) expected: BTreeMap<(String, MessageKind), u64>,
    /// The same by the reason each should be rejected for.
    pub(super) expected_reasons: BTreeMap<(String, MessageKind, RejectReason), u64>,
    /// A secured fleet: the router's endpoint and `fleet-init`'s folder.
    pub(super) secure: Option<(String, std::path::PathBuf)>,
    /// Incarnations of the `wrong_identity` messages sent; the referee's observer counts any
    /// it sees in `leaked`.
    pub(super) forged: Arc<Mutex<BTreeSet<u64>>>,
    pub(super) leaked: Arc<std::sync::atomic::AtomicU64>,
}

struct HostileEntry {
    spec: cairn_faults::Hostile,
    key: String,
    parsed: Key,
    kind: MessageKind,
    subscribers: Vec<String>,
    sent: u64,
    /// The incarnation and last sequence number of this entry's `flood`.
    flood: Option<(u64, u64)>,
    /// The session of this entry's `wrong_identity`, once opened.
    impostor: Option<zenoh::Session>,
}

/// The robot id of `phantom_robot` and `flood`: outside a fleet of `robots`.
pub(super) fn phantom(robots: u32) -> u32 {
    robots + 7
}

/// Whether `attack` can be made on `key`, and if not why.
fn suits(attack: Attack, key: &Key) -> Result<(), String> {
    let topic = match key {
        Key::Robot { topic, .. } => Some(*topic),
        _ => None,
    };
    let ok = match attack {
        Attack::MaxEpoch => matches!(key, Key::Assignment { .. }),
        Attack::FutureStamp => matches!(
            topic,
            Some(RobotTopic::Odom | RobotTopic::Scan | RobotTopic::Localization)
        ),
        Attack::PhantomRobot => topic == Some(RobotTopic::Bid),
        Attack::FarTile => topic == Some(RobotTopic::MapTiles),
        Attack::Flood => topic == Some(RobotTopic::Pose),
        _ => true,
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "attack {attack} does not apply to this key (see cairn_faults::Attack)"
        ))
    }
}

/// The reason subscriber `s` should reject `attack` for; `None`: it accepts it (`flood`) or
/// never sees it (`oversize`). `claimed` is the sender the message's header names.
fn reason_at(attack: Attack, s: &str, claimed: Option<(i32, u32)>) -> Option<RejectReason> {
    // A message that decodes and names this very agent as its sender is refused as a forgery
    // of its own messages before anything else is looked at.
    let own =
        claimed.is_some_and(|(k, id)| k == SenderKind::Robot as i32 && s == format!("agent-{id}"));
    Some(match attack {
        Attack::Garbage => RejectReason::Malformed,
        Attack::Oversized => RejectReason::Oversized,
        Attack::NonFinite => RejectReason::NonFinite,
        Attack::BadVersion => RejectReason::BadVersion,
        Attack::OutOfRange => RejectReason::OutOfRange,
        Attack::Spoofed => RejectReason::Spoofed,
        Attack::Replay | Attack::MaxIncarnation | Attack::FarTile | Attack::Flood if own => {
            RejectReason::Spoofed
        }
        Attack::Replay => RejectReason::Replayed,
        Attack::MaxIncarnation | Attack::MaxEpoch | Attack::FutureStamp => RejectReason::Future,
        Attack::FarTile => RejectReason::OutOfRange,
        Attack::PhantomRobot => RejectReason::Absent,
        Attack::Flood | Attack::Oversize | Attack::RogueSession | Attack::WrongIdentity => {
            return None;
        }
    })
}

impl Hostiles {
    pub(super) fn new(plan: &FaultPlan, fleet: &Fleet) -> anyhow::Result<Self> {
        let mut entries = Vec::new();
        for (i, h) in plan.hostile.iter().enumerate() {
            let key = format!("{}/{fleet}/{}", keys::ROOT, h.key);
            let parsed = keys::parse(&key)
                .map_err(|e| anyhow::anyhow!("hostile[{i}].key {:?}: {e}", h.key))?;
            if parsed.robot().is_some_and(|r| r >= plan.run.robots) {
                bail!("hostile[{i}].key names a robot outside the fleet");
            }
            let kind = parsed.payloads()[0];
            // Attacks nobody counts (the router drops them, or they are load) need no counting
            // subscriber on the key.
            let subscribers = match subscribers(&parsed, plan.run.robots) {
                Ok(s) => s,
                Err(_) if h.attacks.iter().all(|a| !a.counted()) => Vec::new(),
                Err(e) => bail!("hostile[{i}].key {:?}: {e}", h.key),
            };
            for a in &h.attacks {
                suits(*a, &parsed)
                    .map_err(|e| anyhow::anyhow!("hostile[{i}].key {:?}: {e}", h.key))?;
            }
            entries.push(HostileEntry {
                spec: h.clone(),
                key,
                parsed,
                kind,
                subscribers,
                sent: 0,
                flood: None,
                impostor: None,
            });
        }
        Ok(Self {
            entries,
            seen: Arc::default(),
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(plan.run.seed ^ 0x4057_11e5),
            report: HostileReport::default(),
            expected: BTreeMap::new(),
            expected_reasons: BTreeMap::new(),
            secure: None,
            forged: Arc::default(),
            leaked: Arc::default(),
        })
    }

    /// Publishes what is due at sim time `t`.
    pub(super) async fn play(&mut self, session: &zenoh::Session, t: f64, robots: u32) {
        for ei in 0..self.entries.len() {
            loop {
                let e = &self.entries[ei];
                let due = e.spec.start + e.sent as f64 / e.spec.rate;
                if t < due || due >= e.spec.end {
                    break;
                }
                let attack = e.spec.attacks[(e.sent as usize) % e.spec.attacks.len()];
                self.entries[ei].sent += 1;
                if attack.needs_identities() {
                    self.impersonate(ei, attack, robots).await;
                    continue;
                }
                let (key, bytes) = match self.build(ei, attack, robots) {
                    Some(kb) => kb,
                    None => {
                        *self.report.skipped.entry(attack.to_string()).or_insert(0) += 1;
                        continue;
                    }
                };
                let kind = self.entries[ei].kind;
                let claimed = AnyMessage::decode_unvalidated(kind, &bytes)
                    .ok()
                    .and_then(|m| m.header().map(|h| (h.sender_kind, h.sender_id)));
                // Blocking congestion control: a hostile message the router dropped under load
                // (the oversized ones are megabytes) would not be an attack that was made.
                let put = session
                    .put(&key, bytes)
                    .congestion_control(zenoh::qos::CongestionControl::Block);
                if let Err(e) = put.await {
                    tracing::warn!("hostile publish on {key} failed: {e}");
                    continue;
                }
                *self.report.sent.entry(attack.to_string()).or_insert(0) += 1;
                let e = &self.entries[ei];
                // A replay of robot k's own message on its own key reaches agent k too; it
                // refuses it as a message claiming to come from itself, so it counts there as well.
                for s in &e.subscribers {
                    let Some(reason) = reason_at(attack, s, claimed) else {
                        continue;
                    };
                    *self.expected.entry((s.clone(), e.kind)).or_insert(0) += 1;
                    *self
                        .expected_reasons
                        .entry((s.clone(), e.kind, reason))
                        .or_insert(0) += 1;
                }
            }
        }
    }

    /// A `rogue_session` or `wrong_identity` attempt: a session of its own, not the router's.
    async fn impersonate(&mut self, ei: usize, attack: Attack, robots: u32) {
        let Some((endpoint, dir)) = self.secure.clone() else {
            return;
        };
        let s = &mut self.report.sessions;
        match attack {
            Attack::RogueSession => {
                s.rogue_attempted += 1;
                let mut z = cairn_transport::ZenohSettings::client(endpoint);
                z.wait_for_router = false;
                if let Ok(session) = cairn_transport::open(&z).await {
                    s.rogue_admitted += 1;
                    let _ = session.close().await;
                }
            }
            Attack::WrongIdentity => {
                if self.entries[ei].impostor.is_none() {
                    // Another robot's identity: the next robot's for a robot's key, robot 0's
                    // for the fleet's keys.
                    let whose = self.entries[ei]
                        .parsed
                        .robot()
                        .map_or(0, |r| (r + 1) % robots.max(1));
                    let file = dir.join(format!("agent-{whose}.toml"));
                    match cairn_coordinator::fleet_init::IdentityFile::load(&file) {
                        Ok(id) => match cairn_transport::open(&id.zenoh).await {
                            Ok(session) => self.entries[ei].impostor = Some(session),
                            Err(e) => tracing::warn!("wrong_identity: {e}"),
                        },
                        Err(e) => tracing::warn!("wrong_identity: {e}"),
                    }
                }
                let e = &self.entries[ei];
                let captured = self
                    .seen
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .get(&e.key)
                    .cloned();
                let (Some(session), Some(bytes)) = (&e.impostor, captured) else {
                    *self.report.skipped.entry(attack.to_string()).or_insert(0) += 1;
                    return;
                };
                let inc = cairn_transport::incarnation();
                let Some(bytes) = mutate(e.kind, &bytes, &|h| h.incarnation = inc) else {
                    return;
                };
                self.forged
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .insert(inc);
                if session.put(&e.key, bytes).await.is_ok() {
                    self.report.sessions.wrong_identity_sent += 1;
                }
            }
            _ => return,
        }
        *self.report.sent.entry(attack.to_string()).or_insert(0) += 1;
    }

    /// Closes the impostors' sessions.
    pub(super) async fn close(&mut self) {
        for e in &mut self.entries {
            if let Some(s) = e.impostor.take() {
                let _ = s.close().await;
            }
        }
    }

    /// The (key, payload) of one hostile message, or `None` if nothing suitable exists yet.
    fn build(&mut self, ei: usize, attack: Attack, robots: u32) -> Option<(String, Vec<u8>)> {
        let e = &self.entries[ei];
        let key = e.key.clone();
        let seen = self.seen.lock().unwrap_or_else(|p| p.into_inner());
        let captured = seen.get(&key).cloned();
        let bytes = match attack {
            Attack::Garbage => {
                let n = self.rng.random_range(1..512);
                // A leading 0xff byte is never a valid protobuf tag, so this cannot parse.
                let mut b: Vec<u8> = (0..n).map(|_| self.rng.random()).collect();
                b[0] = 0xff;
                b
            }
            Attack::Oversized => vec![0u8; e.kind.max_payload() + 1],
            Attack::Replay => captured?,
            Attack::NonFinite => mutate(e.kind, &captured?, &|h| h.stamp = f64::NAN)?,
            Attack::BadVersion => mutate(e.kind, &captured?, &|h| h.protocol_version = 9999)?,
            Attack::OutOfRange => mutate(e.kind, &captured?, &|h| h.stamp = -1.0)?,
            Attack::MaxIncarnation => mutate(e.kind, &captured?, &|h| h.incarnation = u64::MAX)?,
            Attack::FutureStamp => mutate(e.kind, &captured?, &|h| {
                h.stamp += 1e6;
                h.incarnation = cairn_transport::incarnation();
            })?,
            Attack::MaxEpoch => {
                let mut m = AnyMessage::decode_unvalidated(e.kind, &captured?).ok()?;
                let AnyMessage::Assignment(a) = &mut m else {
                    return None;
                };
                a.epoch = u64::MAX;
                if let Some(h) = a.header.as_mut() {
                    h.incarnation = cairn_transport::incarnation();
                }
                m.encode()
            }
            Attack::FarTile => {
                let mut m = AnyMessage::decode_unvalidated(e.kind, &captured?).ok()?;
                let AnyMessage::TileDelta(t) = &mut m else {
                    return None;
                };
                t.tile_x = 400_000;
                if let Some(h) = t.header.as_mut() {
                    h.incarnation = cairn_transport::incarnation();
                }
                m.encode()
            }
            Attack::PhantomRobot => {
                let Key::Robot { fleet, .. } = &e.parsed else {
                    return None;
                };
                let ghost = phantom(robots);
                let mut m = AnyMessage::decode_unvalidated(e.kind, &captured?).ok()?;
                let AnyMessage::BidReport(b) = &mut m else {
                    return None;
                };
                b.robot = ghost;
                if let Some(h) = b.header.as_mut() {
                    h.sender_id = ghost;
                    h.incarnation = cairn_transport::incarnation();
                }
                return Some((keys::robot(fleet, ghost, RobotTopic::Bid), m.encode()));
            }
            Attack::Flood => {
                // One forged run with ever new sequence numbers: every message is new.
                let (inc, seq) = self.entries[ei]
                    .flood
                    .map_or((cairn_transport::incarnation(), 1), |(i, s)| (i, s + 1));
                self.entries[ei].flood = Some((inc, seq));
                mutate(self.entries[ei].kind, &captured?, &|h| {
                    h.incarnation = inc;
                    h.seq = seq;
                })?
            }
            Attack::Oversize => vec![0u8; 64 << 20],
            Attack::RogueSession | Attack::WrongIdentity => return None,
            Attack::Spoofed => {
                // Another robot's real message on this robot's key.
                let Key::Robot {
                    robot,
                    topic,
                    fleet,
                } = &e.parsed
                else {
                    return None;
                };
                (0..robots)
                    .filter(|r| r != robot)
                    .find_map(|r| seen.get(&keys::robot(fleet, r, *topic)).cloned())?
            }
        };
        Some((key, bytes))
    }

    /// The keys the observer must watch so replays and mutations have material.
    pub(super) fn observed_keys(&self, fleet: &Fleet) -> BTreeSet<String> {
        let mut ks = BTreeSet::new();
        for e in &self.entries {
            match &e.parsed {
                Key::Robot { topic, .. } => {
                    ks.insert(keys::all_robots(fleet, *topic));
                }
                _ => {
                    ks.insert(e.key.clone());
                }
            }
        }
        ks
    }
}
