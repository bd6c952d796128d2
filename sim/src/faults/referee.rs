//! The referee: an observer session on the fault runner's own router (so the plan's faults do
//! not touch it) that records the ground truth, assignment rounds, map digests and liveliness;
//! and what is measured from those at the end: sync after a partition heals, and map agreement
//! from every live agent's whole map pulled through `map/pull`.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;

use cairn_core::occupancy::{CellThresholds, OccupancyMap};
use cairn_faults::FaultPlan;
use cairn_faults::net::Endpoint;
use cairn_proto::keys::{self, Fleet, RobotTopic};
use cairn_proto::v1::{self, SenderKind};
use cairn_transport::{
    Counters, Declared, InboxReceiver, Link, Presence, Received, ZenohSettings, inbox, wire,
};

use super::hostile::Hostiles;

/// What the referee saw of the rounds and the maps.
#[derive(Default)]
pub(super) struct Observed {
    pub(super) double_assignments: u64,
    pub(super) rounds: u64,
    /// (stamp, robots assigned) of every round seen.
    pub(super) rounds_log: Vec<(f64, BTreeSet<u32>)>,
    /// Latest digest per holder and the sim time it arrived.
    pub(super) digests: BTreeMap<u32, (f64, v1::MapDigest)>,
    /// Every digest after a heal: (arrival sim time, digest).
    pub(super) digest_log: Vec<(f64, v1::MapDigest)>,
}

enum Event {
    Assignment(v1::Assignment),
    Digest(v1::MapDigest),
}

/// The router and the observer's session, with what it has seen so far.
pub(super) struct Referee {
    pub(super) link: Link,
    truth: InboxReceiver<v1::GroundTruth>,
    events: InboxReceiver<Event>,
    presence: InboxReceiver<Presence>,
    pub(super) obs: Observed,
    /// Liveliness keys of the robots alive.
    pub(super) alive: BTreeSet<String>,
    /// The newest sim time and coverage of the ground truth.
    pub(super) sim_time: f64,
    pub(super) coverage: f64,
}

impl Referee {
    /// Hosts the router on `endpoint` and subscribes the observer, including the keys whose
    /// last message the hostile publishers replay or mutate.
    pub(super) async fn open(
        router: &ZenohSettings,
        fleet: &Fleet,
        hostiles: &Hostiles,
    ) -> anyhow::Result<Self> {
        let counters = Counters::default();
        let session = cairn_transport::open(router).await?;
        let link = Link::new(session, counters.clone(), SenderKind::Tool, 0, 1);
        let (truth_tx, truth) = inbox::<v1::GroundTruth>(1024, "truth", counters.clone());
        link.subscribe(
            &keys::sim_truth(fleet),
            truth_tx,
            |r: Received<v1::GroundTruth>| r.msg,
        )
        .await?;
        let (ev_tx, events) = inbox::<Event>(65_536, "events", counters.clone());
        link.subscribe(
            &keys::assignment(fleet),
            ev_tx.clone(),
            |r: Received<v1::Assignment>| Event::Assignment(r.msg),
        )
        .await?;
        link.subscribe(
            &keys::all_robots(fleet, RobotTopic::MapDigest),
            ev_tx,
            |r: Received<v1::MapDigest>| Event::Digest(r.msg),
        )
        .await?;
        let (alive_tx, presence) = inbox::<Presence>(1024, "alive", counters.clone());
        link.watch_liveliness(&keys::all_robots_alive(fleet), alive_tx)
            .await?;
        for k in hostiles.observed_keys(fleet) {
            let seen = hostiles.seen.clone();
            let (forged, leaked) = (hostiles.forged.clone(), hostiles.leaked.clone());
            // Raw bytes, undecoded: the hostile publishers replay and mutate what they saw.
            link.report_declared(Declared::Subscriber, &k);
            link.session()
                .declare_subscriber(&k)
                .allowed_origin(zenoh::sample::Locality::Remote)
                .callback(move |s| {
                    let bytes = s.payload().to_bytes().into_owned();
                    // A `wrong_identity` message that got through the router: counted, and not
                    // material for later attacks.
                    let incarnation = keys::parse(s.key_expr().as_str())
                        .ok()
                        .and_then(|k| cairn_proto::probe(k.payloads()[0], &bytes).ok())
                        .map(|h| h.incarnation);
                    if incarnation.is_some_and(|i| {
                        forged
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .contains(&i)
                    }) {
                        leaked.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        return;
                    }
                    seen.lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .insert(s.key_expr().as_str().to_owned(), bytes);
                })
                .background()
                .await
                .map_err(|e| anyhow::anyhow!("observing {k}: {e}"))?;
        }
        Ok(Self {
            link,
            truth,
            events,
            presence,
            obs: Observed::default(),
            alive: BTreeSet::new(),
            sim_time: 0.0,
            coverage: 0.0,
        })
    }

    /// Takes in everything that arrived since the last call.
    pub(super) fn drain(&mut self) {
        while let Ok(t) = self.truth.try_recv() {
            if t.sim_time >= self.sim_time {
                self.sim_time = t.sim_time;
                self.coverage = t.coverage;
            }
        }
        let obs = &mut self.obs;
        while let Ok(ev) = self.events.try_recv() {
            match ev {
                Event::Assignment(a) => {
                    obs.rounds += 1;
                    let mut ids = BTreeSet::new();
                    let dup = a.entries.iter().any(|e| !ids.insert(e.target_id));
                    if dup && a.targets as usize >= a.entries.len() {
                        obs.double_assignments += 1;
                        tracing::warn!(
                            epoch = a.epoch,
                            round = a.round,
                            "double assignment with enough targets"
                        );
                    }
                    let stamp = a.header.as_ref().map_or(self.sim_time, |h| h.stamp);
                    obs.rounds_log
                        .push((stamp, a.entries.iter().map(|e| e.robot).collect()));
                }
                Event::Digest(d) => {
                    obs.digests.insert(d.holder, (self.sim_time, d.clone()));
                    obs.digest_log.push((self.sim_time, d));
                }
            }
        }
        while let Ok(p) = self.presence.try_recv() {
            if p.alive {
                self.alive.insert(p.key);
            } else {
                self.alive.remove(&p.key);
            }
        }
    }
}

/// Seconds after `heal` until every live agent's digest covers every version its live peers
/// had published in their first digest after the heal.
pub(super) fn heal_sync(
    heal: f64,
    log: &[(f64, v1::MapDigest)],
    deaths: &[(u32, f64)],
    plan: &FaultPlan,
) -> Option<f64> {
    let live = |r: u32, t: f64| {
        !deaths.iter().any(|&(d, at)| {
            d == r
                && at <= t
                && plan
                    .kill
                    .iter()
                    .find(|k| k.target == Endpoint::Robot(r) && k.at == at)
                    .and_then(|k| k.restart_after)
                    .is_none_or(|ra| at + ra > t)
        })
    };
    let robots: Vec<u32> = (0..plan.run.robots).filter(|&r| live(r, heal)).collect();
    // Each owner's own layer at its first digest after the heal.
    let mut reference: BTreeMap<u32, Vec<(i32, i32, u64)>> = BTreeMap::new();
    let mut latest: BTreeMap<u32, BTreeMap<(u32, i32, i32), u64>> = BTreeMap::new();
    for (t, d) in log.iter().filter(|(t, _)| *t >= heal) {
        let held: BTreeMap<(u32, i32, i32), u64> = d
            .tiles
            .iter()
            .map(|e| ((e.layer, e.tile_x, e.tile_y), e.version))
            .collect();
        reference.entry(d.holder).or_insert_with(|| {
            d.tiles
                .iter()
                .filter(|e| e.layer == d.holder)
                .map(|e| (e.tile_x, e.tile_y, e.version))
                .collect()
        });
        latest.insert(d.holder, held);
        if !robots.iter().all(|r| reference.contains_key(r)) {
            continue;
        }
        let synced = robots.iter().all(|&a| {
            let Some(held) = latest.get(&a) else {
                return false;
            };
            robots.iter().filter(|&&o| o != a).all(|o| {
                reference[o]
                    .iter()
                    .all(|&(x, y, v)| held.get(&(*o, x, y)).is_some_and(|&have| have >= v))
            })
        });
        if synced {
            return Some(t - heal);
        }
    }
    None
}

/// Pulls every live agent's whole map and compares the classifications cell by cell over the
/// cells some agent knows.
pub(super) async fn agreement(
    link: &Link,
    fleet: &Fleet,
    agents: &[u32],
    digests: &BTreeMap<u32, (f64, v1::MapDigest)>,
    resolution: f64,
) -> (Option<f64>, u64) {
    if agents.len() < 2 {
        return (agents.len().eq(&1).then_some(1.0), 0);
    }
    let mut maps: Vec<OccupancyMap> = Vec::new();
    for &a in agents {
        let Some((_, d)) = digests.get(&a) else {
            tracing::warn!(agent = a, "no digest seen: cannot compare its map");
            return (None, 0);
        };
        match pull_map(link, fleet, a, d, resolution).await {
            Ok(m) => maps.push(m),
            Err(e) => {
                tracing::warn!(agent = a, "pulling its map failed: {e:#}");
                return (None, 0);
            }
        }
    }
    let Some(rect) = maps
        .iter()
        .filter_map(|m| m.bounds())
        .reduce(|a, b| a.union(&b))
    else {
        return (Some(1.0), 0);
    };
    let th = CellThresholds::default();
    let mut grids = Vec::new();
    for m in &maps {
        match m.to_cells(rect, &th) {
            Ok(g) => grids.push(g),
            Err(e) => {
                tracing::warn!("exporting a pulled map failed: {e}");
                return (None, 0);
            }
        }
    }
    let (mut known, mut agree) = (0u64, 0u64);
    let n = grids[0].data().len();
    for i in 0..n {
        let first = grids[0].data()[i];
        let any_known = grids
            .iter()
            .any(|g| g.data()[i] != cairn_core::grid::Cell::Unknown);
        if !any_known {
            continue;
        }
        known += 1;
        if grids.iter().all(|g| g.data()[i] == first) {
            agree += 1;
        }
    }
    if known == 0 {
        return (Some(1.0), 0);
    }
    (Some(agree as f64 / known as f64), known)
}

/// One agent's whole map, pulled tile by tile with the versions of its last digest.
async fn pull_map(
    link: &Link,
    fleet: &Fleet,
    agent: u32,
    digest: &v1::MapDigest,
    resolution: f64,
) -> anyhow::Result<OccupancyMap> {
    let key = keys::robot(fleet, agent, RobotTopic::MapPull);
    let mut map = OccupancyMap::new(resolution, [0.0, 0.0])?;
    // At most 65536 entries per request.
    for chunk in digest.tiles.chunks(65_536) {
        let request = v1::TileRequest {
            header: Some(link.header(&key, 0.0)),
            requester: agent,
            // The holder answers with its current copy of each (version or newer).
            wanted: chunk.to_vec(),
        };
        let replies = link.query(&key, &request, Duration::from_secs(5)).await?;
        while let Ok(reply) = replies.recv_async().await {
            let Ok(sample) = reply.result() else { continue };
            let t = cairn_proto::decode_at::<v1::TileDelta>(
                sample.key_expr().as_str(),
                &sample.payload().to_bytes(),
            )?;
            let delta = wire::tile_from_wire(&t, resolution)?;
            map.apply_delta(&delta)?;
        }
    }
    Ok(map)
}
