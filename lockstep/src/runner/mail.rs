//! The runner's mail: the wire messages between the drivers, sealed (stamped and validated)
//! as the live publishers seal them, taken in by the receiving driver, and posted over the
//! simulated network.

use std::sync::Arc;

use cairn_agent::node::{Input, Node, Output};
use cairn_proto::v1::{self, SenderKind};
use cairn_proto::{Validated, WireMessage};
use cairn_transport::Counters;

use crate::net::{Endpoint, NetError, Network};

/// What travels over the simulated network: the wire messages the live processes exchange over
/// zenoh, each validated once when sent (as the live publisher encodes it). Shared (`Arc`) so
/// that one message to N peers is not copied N times.
#[derive(Debug, Clone)]
pub enum Message {
    /// A tile of a robot's own layer, robot → robots.
    Tile(Arc<v1::TileDelta>),
    /// A robot's bid, robot → coordinator.
    Bid(Arc<v1::BidReport>),
    /// A round's assignment, coordinator → robots.
    Assignment(Arc<v1::Assignment>),
    /// A robot's self-chosen target, robot → robots.
    Intent(Arc<v1::Intent>),
    /// A robot's pose estimate, robot → robots, so peers can yield.
    Pose(Arc<v1::PoseEstimate>),
    /// What a robot holds, robot → robots (anti-entropy).
    Digest(Arc<v1::MapDigest>),
    /// A request for tiles, requester → holder (a zenoh query live).
    Pull(Arc<v1::TileRequest>),
    /// A tile answering a pull, holder → requester (a query reply live).
    Reply(Arc<v1::TileDelta>),
}

impl Message {
    /// Encoded size, bytes (for bandwidth caps).
    pub fn size_bytes(&self) -> usize {
        use prost::Message as _;
        match self {
            Message::Tile(m) | Message::Reply(m) => m.encoded_len(),
            Message::Bid(m) => m.encoded_len(),
            Message::Assignment(m) => m.encoded_len(),
            Message::Intent(m) => m.encoded_len(),
            Message::Pose(m) => m.encoded_len(),
            Message::Digest(m) => m.encoded_len(),
            Message::Pull(m) => m.encoded_len(),
        }
    }
}

/// `msg` stamped by `kind` `id` at `t`, if it passes the contract's validation; what fails is
/// counted in `counters` and not sent, as the live publisher refuses to encode it.
pub(super) fn seal<M: WireMessage>(
    mut msg: M,
    kind: SenderKind,
    id: u32,
    t: f64,
    counters: &Counters,
) -> Option<Arc<M>> {
    msg.set_header(v1::Header::new(kind, id, 0, t));
    match Validated::new(msg) {
        Ok(m) => Some(Arc::new(m.into_inner())),
        Err(e) => {
            counters.incr(&format!(
                "unsent.{}.{}",
                M::KIND.name(),
                e.reason().as_str()
            ));
            None
        }
    }
}

/// Where a message from a robot goes.
#[derive(Debug, Clone, Copy)]
pub(super) enum To {
    /// Every other robot.
    Peers,
    /// One robot.
    Robot(u32),
    /// The coordinator.
    Coordinator,
}

/// One robot's messages of one step, with where each goes, in the order its driver made them.
pub(super) type Outbox = Vec<(To, Message)>;

/// A robot's driver takes in what the network delivered; pull requests and their answers go
/// out.
pub(super) fn take_in(node: &mut Node, msgs: Vec<Message>, t: f64, counters: &Counters) -> Outbox {
    let me = node.id().0;
    let mut out = Outbox::new();
    for m in msgs {
        let input = match m {
            Message::Tile(x) | Message::Reply(x) => Input::Tile(Arc::unwrap_or_clone(x)),
            Message::Assignment(x) => Input::Assignment(Arc::unwrap_or_clone(x)),
            Message::Intent(x) => Input::Intent(Arc::unwrap_or_clone(x)),
            Message::Pose(x) => Input::PeerPose(Arc::unwrap_or_clone(x)),
            Message::Digest(x) => Input::Digest(Arc::unwrap_or_clone(x)),
            Message::Pull(req) => {
                for tile in node.answer(&req) {
                    if let Some(tile) = seal(tile, SenderKind::Robot, me, t, counters) {
                        out.push((To::Robot(req.requester), Message::Reply(tile)));
                    }
                }
                continue;
            }
            Message::Bid(_) => continue,
        };
        if let Some(pull) = node.handle(input) {
            out.extend(route(pull, me, t, counters));
        }
    }
    out
}

/// Where one of a driver's outputs goes, sealed; `None` for what stays on the robot (its
/// status) or fails validation. Velocity commands are handled by the caller.
fn route(o: Output, me: u32, t: f64, counters: &Counters) -> Option<(To, Message)> {
    let robot = SenderKind::Robot;
    Some(match o {
        Output::Tile(m) => (To::Peers, Message::Tile(seal(m, robot, me, t, counters)?)),
        Output::Bid(m) => (
            To::Coordinator,
            Message::Bid(seal(m, robot, me, t, counters)?),
        ),
        Output::Intent(m) => (To::Peers, Message::Intent(seal(m, robot, me, t, counters)?)),
        Output::Pose(m) => (To::Peers, Message::Pose(seal(m, robot, me, t, counters)?)),
        Output::Digest(m) => (To::Peers, Message::Digest(seal(m, robot, me, t, counters)?)),
        Output::Pull { holder, request } => (
            To::Robot(holder),
            Message::Pull(seal(request, robot, me, t, counters)?),
        ),
        Output::Status(_) | Output::Cmd(_) => return None,
    })
}

/// A robot's driver takes in this step's sensor messages and ticks if a control period of its
/// sensor clock has passed: its velocity command (if it ticked) and its messages.
pub(super) fn sense_and_tick(
    node: &mut Node,
    inputs: Vec<Input>,
    counters: &Counters,
) -> Option<(Option<v1::VelocityCommand>, Outbox)> {
    for input in inputs {
        node.handle(input);
    }
    let (t, outputs) = node.maybe_tick()?;
    let me = node.id().0;
    let mut cmd = None;
    let mut out = Outbox::new();
    for o in outputs {
        match o {
            Output::Cmd(c) => cmd = Some(c),
            o => out.extend(route(o, me, t, counters)),
        }
    }
    Some((cmd, out))
}

/// Sends one robot's outbox over the network, in order.
pub(super) fn post(
    net: &mut Network<Message>,
    t: f64,
    from: usize,
    robots: usize,
    has_coordinator: bool,
    outbox: Outbox,
) -> Result<(), NetError> {
    let me = Endpoint::Robot(from as u32);
    for (to, msg) in outbox {
        match to {
            To::Peers => {
                for j in (0..robots).filter(|&j| j != from) {
                    net.send(t, me, Endpoint::Robot(j as u32), msg.clone())?;
                }
            }
            To::Robot(j) => net.send(t, me, Endpoint::Robot(j), msg)?,
            To::Coordinator if has_coordinator => net.send(t, me, Endpoint::Coordinator, msg)?,
            To::Coordinator => {}
        }
    }
    Ok(())
}
