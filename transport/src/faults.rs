//! The fault layer: a process's received radio traffic routed through the same seeded network
//! model ([`cairn_faults::net::Network`]) the lockstep simulator uses, so a fault plan's
//! `[network]` section (loss, delay, jitter, duplication, reordering, bandwidth, partitions,
//! radio range with walls) means the same thing live as in the lockstep runner.
//!
//! Where it sits: a subscription's zenoh callback decodes and validates (rejections are counted
//! whatever the network does), then hands the message to the layer as sent by the endpoint the key
//! names (`robot/<id>/…` → that robot, `coord/assignment` → the coordinator) towards this
//! process's endpoint. A pump task delivers what has arrived every few milliseconds, in arrival
//! order, to the replay filter and the inbox. On-robot wiring (odometry, scans, localisation,
//! velocity commands between an agent and its driver) and the simulator's ground truth are not
//! radio traffic and bypass the layer. Map pulls (zenoh queries) meet the link towards the holder
//! before the query leaves and the link back for each reply. Liveliness seen through the layer
//! follows partitions and radio range: a robot behind a partition looks gone and comes back
//! when it heals.
//!
//! Time is the **world's clock**: the layer follows the simulator's ground truth
//! (`cairn/<fleet>/sim/truth`, also the source of the robots' positions for radio range) and
//! interpolates between its samples with the observed real-time factor. Before the first sample
//! the clock stands at 0.

use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use cairn_core::grid::{Cell, Grid};
use cairn_faults::FaultPlan;
use cairn_faults::net::{Endpoint, LineOfSight, NetConfig, Network};
use cairn_proto::keys::{self, Access, Fleet, Key, Party};
use cairn_proto::v1;

use crate::{Counters, Inbox, Link, LinkError, Presence, Received, inbox};

/// A delivery: what to do when a message arrives (push it to its inbox, send the query, …).
pub type Deliver = Arc<dyn Fn() + Send + Sync>;

/// How often the pump delivers what has arrived.
const PUMP_PERIOD: Duration = Duration::from_millis(5);

/// The endpoint that sends radio traffic on `key`, or `None` for traffic that is not radio
/// (on-robot sensor and command wiring, simulator truth, liveliness, unknown keys): the key
/// table's [`KeySpec::radio`](cairn_proto::keys::KeySpec::radio).
pub fn radio_sender(key: &str) -> Option<Endpoint> {
    let key = keys::parse(key).ok()?;
    party_endpoint(&key, key.spec().radio()?)
}

/// The endpoint whose liveliness token `key` is.
fn presence_endpoint(key: &str) -> Option<Endpoint> {
    let key = keys::parse(key).ok()?;
    let spec = key.spec();
    if spec.access != Access::Token {
        return None;
    }
    party_endpoint(&key, *spec.publishers.first()?)
}

/// The fault network's endpoint of a key's publisher.
fn party_endpoint(key: &Key, party: Party) -> Option<Endpoint> {
    match party {
        Party::OwnAgent => key.robot().map(Endpoint::Robot),
        Party::Coordinator => Some(Endpoint::Coordinator),
        _ => None,
    }
}

/// A line-of-sight test on a world map: occupied and unknown cells block, as they block the
/// simulated laser.
pub fn line_of_sight(grid: Grid<Cell>) -> LineOfSight {
    Box::new(move |a: [f64; 2], b: [f64; 2]| cairn_core::raycast::clear_line(&grid, a, b))
}

/// The world's clock as this process sees it; see the module docs.
#[derive(Debug)]
struct Clock {
    /// Last ground-truth time, sim seconds, and when it arrived.
    sim: f64,
    at: Instant,
    /// Sim seconds per wall second, estimated from the samples.
    rate: f64,
    /// The latest time handed out (the clock never goes back).
    last: f64,
}

impl Clock {
    fn new(rate: f64) -> Self {
        Self {
            sim: 0.0,
            at: Instant::now(),
            rate,
            last: 0.0,
        }
    }

    fn observe(&mut self, sim: f64) {
        if !sim.is_finite() || sim < self.sim {
            return;
        }
        let wall = self.at.elapsed().as_secs_f64();
        if sim > self.sim && wall > 1e-3 && self.sim > 0.0 {
            let r = ((sim - self.sim) / wall).clamp(0.01, 1000.0);
            self.rate = 0.8 * self.rate + 0.2 * r;
        }
        self.sim = sim;
        self.at = Instant::now();
    }

    fn now(&mut self) -> f64 {
        // Interpolate, but never run more than half a second of sim time past the last sample:
        // when the world pauses or ends, so does the layer's clock.
        let t = self.sim + (self.at.elapsed().as_secs_f64() * self.rate).min(0.5);
        self.last = self.last.max(t);
        self.last
    }
}

struct Watch {
    key: String,
    endpoint: Endpoint,
    alive: bool,
    shown: bool,
    inbox: Inbox<Presence>,
}

/// A message in the model: its size in bytes (for bandwidth caps) and its delivery.
type Routed = (usize, Deliver);

struct State {
    net: Network<Routed>,
    clock: Clock,
    watches: Vec<Watch>,
}

/// One process's fault layer; see the module docs. Shared by every subscription of a [`Link`].
pub struct FaultLayer {
    me: Endpoint,
    robots: u32,
    state: Mutex<State>,
    counters: Counters,
}

impl std::fmt::Debug for FaultLayer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaultLayer")
            .field("me", &self.me)
            .field("robots", &self.robots)
            .finish_non_exhaustive()
    }
}

/// Why a fault layer could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FaultError {
    /// The plan's network section is invalid for this fleet.
    #[error(transparent)]
    Net(#[from] cairn_faults::net::NetError),
    /// This process is not one of the plan's endpoints.
    #[error("{0} is not part of the plan's fleet of {1} robots")]
    NotInPlan(Endpoint, u32),
    /// The map for radio walls could not be loaded.
    #[error("fault plan map: {0}")]
    Map(String),
}

impl FaultLayer {
    /// A layer for endpoint `me` in a fleet of `robots`, applying `net` with random streams from
    /// `seed` (the same streams the lockstep runner would draw for these links). `rate` is the
    /// expected real-time factor until the world's clock has been observed; `los` tests lines of
    /// sight for radio walls.
    pub fn new(
        net: NetConfig,
        robots: u32,
        me: Endpoint,
        seed: u64,
        rate: f64,
        los: Option<LineOfSight>,
        counters: Counters,
    ) -> Result<Arc<Self>, FaultError> {
        if let Endpoint::Robot(i) = me
            && i >= robots
        {
            return Err(FaultError::NotInPlan(me, robots));
        }
        let mut network = Network::new(robots, net, seed, |m: &Routed| m.0)?;
        if let Some(los) = los {
            network.set_line_of_sight(los);
        }
        Ok(Arc::new(Self {
            me,
            robots,
            state: Mutex::new(State {
                net: network,
                clock: Clock::new(if rate.is_finite() && rate > 0.0 {
                    rate
                } else {
                    1.0
                }),
                watches: Vec::new(),
            }),
            counters,
        }))
    }

    /// The layer a fault plan asks for at endpoint `me`: the plan's `[network]`, its fleet size,
    /// seed and rate, and, for radio walls, a line-of-sight test on the plan's map. `None` when
    /// the plan has no link faults at all (kills and hostile input need no layer).
    pub fn from_plan(
        plan: &FaultPlan,
        me: Endpoint,
        counters: Counters,
    ) -> Result<Option<Arc<Self>>, FaultError> {
        if !plan.has_link_faults() {
            return Ok(None);
        }
        let los = match (&plan.network.radio, &plan.run.map) {
            (Some(r), Some(map)) if r.walls => {
                let loaded = cairn_core::mapio::load_map(map, plan.run.resolution)
                    .map_err(|e| FaultError::Map(format!("{}: {e}", map.display())))?;
                Some(line_of_sight(loaded.grid))
            }
            (Some(r), None) if r.walls => {
                return Err(FaultError::Map(
                    "radio walls need the world's map: set run.map in the plan".into(),
                ));
            }
            _ => None,
        };
        Self::new(
            plan.network.clone(),
            plan.run.robots,
            me,
            cairn_faults::rng::derive_seed(plan.run.seed, cairn_faults::rng::PURPOSE_NETWORK, 0),
            plan.run.rate,
            los,
            counters,
        )
        .map(Some)
    }

    /// This process's endpoint.
    pub fn me(&self) -> Endpoint {
        self.me
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn known(&self, e: Endpoint) -> bool {
        match e {
            Endpoint::Robot(i) => i < self.robots,
            Endpoint::Coordinator => true,
        }
    }

    /// The layer's current time, sim seconds.
    pub fn now(&self) -> f64 {
        self.lock().clock.now()
    }

    /// Hands `deliver`, a message of `size` bytes, to the link `from → to`; it runs when (and
    /// if) the message arrives. Traffic from an endpoint outside the plan (a robot id beyond its
    /// fleet) is delivered at once and counted as `faults.unknown_endpoint`.
    pub fn route(&self, from: Endpoint, to: Endpoint, size: usize, deliver: Deliver) {
        if !self.known(from) || !self.known(to) {
            self.counters.incr("faults.unknown_endpoint");
            deliver();
            return;
        }
        let mut s = self.lock();
        let now = s.clock.now();
        if let Err(e) = s.net.send(now, from, to, (size, deliver)) {
            // Only a clock going backwards or an unknown endpoint can fail, and neither can
            // happen here; count it rather than lose the message silently.
            tracing::debug!("fault layer: {e}");
            self.counters.incr("faults.error");
        }
    }

    /// Whether `a` and `b` can reach each other now (partitions and radio range; not loss).
    pub fn reachable(&self, a: Endpoint, b: Endpoint) -> bool {
        let mut s = self.lock();
        let now = s.clock.now();
        s.net.can_reach(now, a, b)
    }

    fn observe_truth(&self, truth: &v1::GroundTruth) {
        let mut positions: Vec<Option<[f64; 2]>> = vec![None; self.robots as usize];
        for r in &truth.robots {
            if let (Some(slot), Some(p)) = (positions.get_mut(r.robot as usize), &r.pose) {
                *slot = Some([p.x, p.y]);
            }
        }
        let mut s = self.lock();
        s.clock.observe(truth.sim_time);
        s.net.set_positions(&positions);
    }

    fn watch(&self, key: String, alive: bool, inbox: &Inbox<Presence>) {
        let Some(endpoint) = presence_endpoint(&key) else {
            inbox.push(Presence { key, alive });
            return;
        };
        let mut s = self.lock();
        match s.watches.iter_mut().find(|w| w.key == key) {
            Some(w) => w.alive = alive,
            None => s.watches.push(Watch {
                key,
                endpoint,
                alive,
                shown: false,
                inbox: inbox.clone(),
            }),
        }
        // The pump shows the change on its next pass, through the partition and radio filter.
    }

    /// One pump pass: deliveries due, then liveliness as seen through partitions and range.
    fn pump(&self) {
        let (due, changes) = {
            let mut s = self.lock();
            let now = s.clock.now();
            let due = s.net.deliver(now).unwrap_or_default();
            let mut changes = Vec::new();
            let me = self.me;
            let State { net, watches, .. } = &mut *s;
            for w in watches.iter_mut() {
                let shown = w.alive && (w.endpoint == me || net.can_reach(now, w.endpoint, me));
                if shown != w.shown {
                    w.shown = shown;
                    changes.push((
                        w.inbox.clone(),
                        Presence {
                            key: w.key.clone(),
                            alive: shown,
                        },
                    ));
                }
            }
            (due, changes)
        };
        for d in due {
            (d.msg.1)();
        }
        for (inbox, p) in changes {
            inbox.push(p);
        }
    }

    /// Starts the pump and follows the world's clock and robot positions from the simulator's
    /// ground truth on `fleet`. Call once, inside a tokio runtime, after [`Link::with_faults`].
    pub async fn start(self: &Arc<Self>, link: &Link, fleet: &Fleet) -> Result<(), LinkError> {
        let (tx, mut rx) = inbox::<v1::GroundTruth>(64, "fault_truth", self.counters.clone());
        link.subscribe(
            &keys::sim_truth(fleet),
            tx,
            |r: Received<v1::GroundTruth>| r.msg,
        )
        .await?;
        let layer = Arc::clone(self);
        tokio::spawn(async move {
            while let Some(t) = rx.recv().await {
                layer.observe_truth(&t);
            }
        });
        let layer = Arc::clone(self);
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(PUMP_PERIOD);
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            loop {
                tick.tick().await;
                layer.pump();
            }
        });
        tracing::info!(me = %self.me, "fault layer active");
        Ok(())
    }

    /// Routes a liveliness change through the layer (see [`Link::watch_liveliness`]).
    pub(crate) fn presence(&self, key: String, alive: bool, inbox: &Inbox<Presence>) {
        self.watch(key, alive, inbox);
    }
}

/// Writes `counters` as a JSON object (name → count) to `path`: what `--metrics-out` of the
/// daemons writes at a clean shutdown, for fault-injection verdicts.
pub fn write_metrics(path: &std::path::Path, counters: &Counters) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(&counters.snapshot()).map_err(std::io::Error::other)?;
    cairn_core::fsio::write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_name_the_radio_sender() {
        assert_eq!(
            radio_sender("cairn/f/robot/3/map/tiles"),
            Some(Endpoint::Robot(3))
        );
        assert_eq!(
            radio_sender("cairn/f/coord/assignment"),
            Some(Endpoint::Coordinator)
        );
        assert_eq!(radio_sender("cairn/f/robot/3/scan"), None);
        assert_eq!(radio_sender("cairn/f/robot/3/cmd_vel"), None);
        assert_eq!(radio_sender("cairn/f/sim/truth"), None);
        assert_eq!(radio_sender("not a key"), None);
    }

    #[test]
    fn walls_block_the_line_of_sight() {
        use cairn_core::grid::GridGeometry;
        let geometry = GridGeometry::new(10, 10, 1.0, [0.0, 0.0]);
        let mut cells = vec![Cell::Free; 100];
        for y in 0..10 {
            cells[y * 10 + 5] = Cell::Occupied;
        }
        let Some(grid) = Grid::from_vec(geometry, cells) else {
            panic!("grid")
        };
        let los = line_of_sight(grid);
        assert!(los([0.5, 0.5], [4.5, 9.5]));
        assert!(!los([0.5, 0.5], [7.5, 0.5]));
    }
}
