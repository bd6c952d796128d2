//! A simulated network between the robots and the coordinator: seeded losses, delays, jitter,
//! duplication, reordering, bandwidth caps, partition schedules and radio range (with walls
//! blocking, given the endpoints' positions and a line-of-sight test), with per-link counters.
//!
//! The lockstep simulator routes every message through it; the live processes' fault layer
//! (`cairn-transport`) routes every received radio message through one, so a fault plan means
//! the same thing in both.
//!
//! Pure and deterministic: time is an argument (seconds, non-decreasing across calls), and each
//! directed link draws from its own stream [`crate::rng::stream`]`(seed, "net-link",
//! from_index * endpoints + to_index)` where robots have indices `0..robots` and the coordinator
//! `robots`. Every message drawn on a link consumes the same number of random values whatever
//! the settings, so changing one setting does not reshuffle the others' outcomes.
//!
//! [`Network::deliver`] returns messages in order of arrival time, ties broken by send order, so
//! a link without jitter or reordering is FIFO. Broadcast sends one copy over each link from the
//! sender to every other endpoint (in index order); each copy meets its link's faults
//! independently.

mod config;

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::fmt;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

pub use config::{Endpoint, Jitter, LinkConfig, LinkOverride, NetConfig, Partition, Radio};

/// Why the network refused a request.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetError {
    /// A configuration value is out of range; the message names the key.
    #[error("invalid network configuration: {0}")]
    InvalidConfig(String),
    /// An endpoint that is not part of this network.
    #[error("unknown endpoint {0}")]
    UnknownEndpoint(Endpoint),
    /// A time that is not finite or earlier than one already seen.
    #[error("time {now} s is not finite or goes back before {last} s")]
    BadTime {
        /// The time given.
        now: f64,
        /// The latest time seen so far.
        last: f64,
    },
}

/// Where a message goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Destination {
    /// One endpoint.
    To(Endpoint),
    /// Every endpoint except the sender.
    Broadcast,
}

impl From<Endpoint> for Destination {
    fn from(e: Endpoint) -> Self {
        Destination::To(e)
    }
}

/// What happened on one directed link so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkCounters {
    /// Messages handed to the link.
    pub sent: u64,
    /// Copies handed to the receiver (duplicates included).
    pub delivered: u64,
    /// Messages lost at random.
    pub dropped_loss: u64,
    /// Messages or copies dropped because a partition separated the endpoints.
    pub dropped_partition: u64,
    /// Messages dropped because the bandwidth queue was full.
    pub dropped_queue: u64,
    /// Messages or copies dropped because the endpoints were out of radio range or walls
    /// blocked the line of sight.
    pub dropped_radio: u64,
    /// Extra copies created.
    pub duplicated: u64,
}

impl LinkCounters {
    fn add(&mut self, o: &LinkCounters) {
        self.sent += o.sent;
        self.delivered += o.delivered;
        self.dropped_loss += o.dropped_loss;
        self.dropped_partition += o.dropped_partition;
        self.dropped_queue += o.dropped_queue;
        self.dropped_radio += o.dropped_radio;
        self.duplicated += o.duplicated;
    }
}

/// A message handed to its receiver.
#[derive(Debug, Clone, PartialEq)]
pub struct Delivery<T> {
    /// Receiver.
    pub to: Endpoint,
    /// Sender.
    pub from: Endpoint,
    /// Time it was sent, seconds.
    pub sent_at: f64,
    /// Time it arrived, seconds (at or before the `now` of the `deliver` call).
    pub arrived_at: f64,
    /// The payload.
    pub msg: T,
}

#[derive(Debug)]
struct Link {
    config: LinkConfig,
    rng: ChaCha8Rng,
    /// When the transmitter finishes the messages already accepted, seconds.
    busy_until: f64,
    counters: LinkCounters,
}

struct Pending<T> {
    arrive: f64,
    seq: u64,
    link: usize,
    sent_at: f64,
    msg: T,
}

impl<T> PartialEq for Pending<T> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl<T> Eq for Pending<T> {}
impl<T> PartialOrd for Pending<T> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<T> Ord for Pending<T> {
    // Reversed so the max-heap pops the earliest arrival, then the earliest send.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .arrive
            .total_cmp(&self.arrive)
            .then(other.seq.cmp(&self.seq))
    }
}

/// Size of a message in bytes, for bandwidth caps.
pub type SizeFn<T> = Box<dyn Fn(&T) -> usize + Send + Sync>;

/// Whether the straight line between two points (map frame, metres) is clear of walls.
pub type LineOfSight = Box<dyn Fn([f64; 2], [f64; 2]) -> bool + Send + Sync>;

/// The simulated network, generic over the payload.
pub struct Network<T> {
    robots: u32,
    config: NetConfig,
    links: Vec<Link>,
    pending: BinaryHeap<Pending<T>>,
    seq: u64,
    last_time: f64,
    size: SizeFn<T>,
    /// Whether any link has a bandwidth cap, so message sizes are computed only when needed.
    sized: bool,
    /// Robots' positions for the radio model (`None`: unknown, treated as in range).
    positions: Vec<Option<[f64; 2]>>,
    line_of_sight: Option<LineOfSight>,
}

impl<T> fmt::Debug for Network<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Network")
            .field("robots", &self.robots)
            .field("config", &self.config)
            .field("in_flight", &self.pending.len())
            .finish_non_exhaustive()
    }
}

impl<T: Clone> Network<T> {
    /// A network joining robots `0..robots` and the coordinator. `size` gives a message's size
    /// in bytes (used only by links with a bandwidth cap).
    pub fn new(
        robots: u32,
        config: NetConfig,
        seed: u64,
        size: impl Fn(&T) -> usize + Send + Sync + 'static,
    ) -> Result<Self, NetError> {
        config.validate(robots)?;
        let n = robots as usize + 1;
        let mut links = Vec::with_capacity(n * n);
        for f in 0..n {
            for t in 0..n {
                let (from, to) = (endpoint_at(robots, f), endpoint_at(robots, t));
                links.push(Link {
                    config: config.link(from, to),
                    rng: crate::rng::stream(seed, crate::rng::PURPOSE_LINK, (f * n + t) as u64),
                    busy_until: 0.0,
                    counters: LinkCounters::default(),
                });
            }
        }
        let sized = links.iter().any(|l| l.config.bandwidth.is_some());
        Ok(Self {
            robots,
            config,
            links,
            pending: BinaryHeap::new(),
            seq: 0,
            last_time: f64::NEG_INFINITY,
            size: Box::new(size),
            sized,
            positions: vec![None; robots as usize],
            line_of_sight: None,
        })
    }

    /// Where the robots are now (index = robot), for the radio model; robots beyond the slice or
    /// `None` are treated as in range of everyone.
    pub fn set_positions(&mut self, positions: &[Option<[f64; 2]>]) {
        for (slot, p) in self.positions.iter_mut().zip(positions) {
            *slot = p.filter(|q| q[0].is_finite() && q[1].is_finite());
        }
    }

    /// How to test a line of sight on the world map (radio `walls`). Without one, walls do not
    /// block.
    pub fn set_line_of_sight(&mut self, los: LineOfSight) {
        self.line_of_sight = Some(los);
    }

    fn position(&self, e: Endpoint, radio: &Radio) -> Option<[f64; 2]> {
        match e {
            Endpoint::Robot(i) => self.positions.get(i as usize).copied().flatten(),
            Endpoint::Coordinator => radio.base,
        }
    }

    /// Whether `a` and `b` can reach each other at time `t`: no partition separates them and the
    /// radio model lets them hear each other (random loss aside).
    pub fn can_reach(&self, t: f64, a: Endpoint, b: Endpoint) -> bool {
        !self.config.partitions.iter().any(|p| p.separates(t, a, b)) && self.in_radio_range(a, b)
    }

    /// Whether the radio model lets `a` and `b` hear each other now (always without one).
    pub fn in_radio_range(&self, a: Endpoint, b: Endpoint) -> bool {
        let Some(radio) = &self.config.radio else {
            return true;
        };
        let (Some(p), Some(q)) = (self.position(a, radio), self.position(b, radio)) else {
            return true;
        };
        if (p[0] - q[0]).hypot(p[1] - q[1]) > radio.range {
            return false;
        }
        !radio.walls || self.line_of_sight.as_ref().is_none_or(|los| los(p, q))
    }

    /// Replaces the settings (as a fault plan changes them mid-run). Random streams, counters,
    /// queues and messages in flight are kept; messages already in flight keep their arrival
    /// times, but the new partitions apply to them on arrival.
    pub fn set_config(&mut self, config: NetConfig) -> Result<(), NetError> {
        config.validate(self.robots)?;
        let n = self.endpoint_count();
        for (i, link) in self.links.iter_mut().enumerate() {
            link.config = config.link(
                endpoint_at(self.robots, i / n),
                endpoint_at(self.robots, i % n),
            );
        }
        self.sized = self.links.iter().any(|l| l.config.bandwidth.is_some());
        self.config = config;
        Ok(())
    }

    /// The current settings.
    pub fn config(&self) -> &NetConfig {
        &self.config
    }

    /// Robots plus the coordinator.
    pub fn endpoint_count(&self) -> usize {
        self.robots as usize + 1
    }

    /// All endpoints in index order: robots, then the coordinator.
    pub fn endpoints(&self) -> Vec<Endpoint> {
        (0..self.endpoint_count())
            .map(|i| endpoint_at(self.robots, i))
            .collect()
    }

    fn index(&self, e: Endpoint) -> Result<usize, NetError> {
        match e {
            Endpoint::Robot(i) if i < self.robots => Ok(i as usize),
            Endpoint::Robot(_) => Err(NetError::UnknownEndpoint(e)),
            Endpoint::Coordinator => Ok(self.robots as usize),
        }
    }

    fn advance_clock(&mut self, now: f64) -> Result<(), NetError> {
        if !now.is_finite() || now < self.last_time {
            return Err(NetError::BadTime {
                now,
                last: self.last_time,
            });
        }
        self.last_time = now;
        Ok(())
    }

    /// Hands `msg` to the network at time `now` (seconds).
    pub fn send(
        &mut self,
        now: f64,
        from: Endpoint,
        to: impl Into<Destination>,
        msg: T,
    ) -> Result<(), NetError> {
        let f = self.index(from)?;
        let targets: Vec<usize> = match to.into() {
            Destination::To(e) => vec![self.index(e)?],
            Destination::Broadcast => (0..self.endpoint_count()).filter(|&t| t != f).collect(),
        };
        self.advance_clock(now)?;
        let size = if self.sized { (self.size)(&msg) } else { 0 };
        let n = self.endpoint_count();
        for t in targets {
            self.send_on(
                now,
                f * n + t,
                from,
                endpoint_at(self.robots, t),
                size,
                msg.clone(),
            );
        }
        Ok(())
    }

    fn send_on(&mut self, now: f64, li: usize, from: Endpoint, to: Endpoint, size: usize, msg: T) {
        let partitioned = self
            .config
            .partitions
            .iter()
            .any(|p| p.separates(now, from, to));
        let out_of_range = !self.in_radio_range(from, to);
        let link = &mut self.links[li];
        let c = link.config;
        // Fixed draws per message, in a fixed order (see the module docs).
        let u_loss: f64 = link.rng.random();
        let u_dup: f64 = link.rng.random();
        let u_reorder: f64 = link.rng.random();
        let jitter_a = draw_jitter(&c.jitter, &mut link.rng);
        let jitter_b = draw_jitter(&c.jitter, &mut link.rng);
        link.counters.sent += 1;
        if partitioned {
            link.counters.dropped_partition += 1;
            return;
        }
        if out_of_range {
            link.counters.dropped_radio += 1;
            return;
        }
        if u_loss < c.loss {
            link.counters.dropped_loss += 1;
            return;
        }
        let depart = match c.bandwidth {
            None => now,
            Some(rate) => {
                let backlog = (link.busy_until - now).max(0.0) * rate;
                if backlog + size as f64 > c.queue_bytes as f64 {
                    link.counters.dropped_queue += 1;
                    return;
                }
                link.busy_until = link.busy_until.max(now) + size as f64 / rate;
                link.busy_until
            }
        };
        let hold = if u_reorder < c.reorder {
            c.reorder_delay
        } else {
            0.0
        };
        let arrive = depart + (c.delay + jitter_a).max(0.0) + hold;
        let duplicate = u_dup < c.duplicate;
        if duplicate {
            link.counters.duplicated += 1;
            let copy_arrive = depart + (c.delay + jitter_b).max(0.0);
            self.push(copy_arrive, li, now, msg.clone());
        }
        self.push(arrive, li, now, msg);
    }

    fn push(&mut self, arrive: f64, link: usize, sent_at: f64, msg: T) {
        self.pending.push(Pending {
            arrive,
            seq: self.seq,
            link,
            sent_at,
            msg,
        });
        self.seq += 1;
    }

    /// Every message that has arrived by `now` (seconds), in arrival order.
    pub fn deliver(&mut self, now: f64) -> Result<Vec<Delivery<T>>, NetError> {
        self.advance_clock(now)?;
        let n = self.endpoint_count();
        let mut out = Vec::new();
        while self.pending.peek().is_some_and(|p| p.arrive <= now) {
            let Some(p) = self.pending.pop() else { break };
            let from = endpoint_at(self.robots, p.link / n);
            let to = endpoint_at(self.robots, p.link % n);
            let cut = self
                .config
                .partitions
                .iter()
                .any(|q| q.separates(p.arrive, from, to));
            let counters = &mut self.links[p.link].counters;
            if cut {
                counters.dropped_partition += 1;
                continue;
            }
            counters.delivered += 1;
            out.push(Delivery {
                to,
                from,
                sent_at: p.sent_at,
                arrived_at: p.arrive,
                msg: p.msg,
            });
        }
        Ok(out)
    }

    /// Messages (and copies) still travelling.
    pub fn in_flight(&self) -> usize {
        self.pending.len()
    }

    /// Counters of the directed link `from → to`.
    pub fn counters(&self, from: Endpoint, to: Endpoint) -> Result<LinkCounters, NetError> {
        let li = self.index(from)? * self.endpoint_count() + self.index(to)?;
        Ok(self.links[li].counters)
    }

    /// Counters summed over all links.
    pub fn totals(&self) -> LinkCounters {
        let mut t = LinkCounters::default();
        for l in &self.links {
            t.add(&l.counters);
        }
        t
    }
}

fn endpoint_at(robots: u32, index: usize) -> Endpoint {
    if index < robots as usize {
        Endpoint::Robot(index as u32)
    } else {
        Endpoint::Coordinator
    }
}

/// One jitter value, seconds. Draws one uniform and one normal sample whatever the kind.
fn draw_jitter<R: Rng + ?Sized>(j: &Jitter, rng: &mut R) -> f64 {
    let u: f64 = rng.random();
    let g: f64 = StandardNormal.sample(rng);
    match *j {
        Jitter::None => 0.0,
        Jitter::Uniform { max } => u * max,
        Jitter::Gaussian { sigma } => g * sigma,
    }
}

#[cfg(test)]
mod tests;
