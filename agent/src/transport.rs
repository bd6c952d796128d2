//! The agent's only contact with zenoh: subscriptions feeding the [`Node`], a publisher task
//! draining its outputs, the map-pull queryable, and the liveliness token.
//!
//! The decision loop never awaits the network: inputs arrive through bounded inboxes filled by
//! zenoh callbacks (full → dropped and counted), outputs leave through a bounded channel to a
//! publisher task (full → dropped and counted; tiles lost this way are repaired by the digest
//! and pull exchange).
//!
//! Once subscribed and announced it prints one machine-readable line on stdout (logs go to
//! stderr), `CAIRN_READY {"role":"agent","robot":N}`, for supervisors and tests.

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use cairn_faults::net::Endpoint;
use cairn_proto::keys::{self, Fleet, RobotTopic};
use cairn_proto::v1::{self, SenderKind};
use cairn_proto::{MessageKind, RejectReason, WireMessage};
use cairn_transport::faults::Deliver;
use cairn_transport::replay::future_epoch;
use cairn_transport::{Counters, Inbox, Link, Received, RunOptions, inbox, inbox_bytes, unix_now};
use tokio::sync::mpsc;
use zenoh::Wait;
use zenoh::query::Query;

use crate::config::AgentFile;
use crate::logic::{Agent, AgentConfig};
use crate::node::{Input, Node, Output};

/// Capacity of the sensor inbox (odometry, scans, localisation): a few control periods; older
/// samples are worthless once newer ones queue up.
const SENSOR_QUEUE: usize = 256;
/// Capacity of the fleet inbox (tiles, assignments, intents, poses, digests).
const FLEET_QUEUE: usize = 8192;
/// Payload bytes the fleet inbox may hold: 400 tiles of the largest size, far more of the usual
/// run-length-coded ones.
const FLEET_QUEUE_BYTES: usize = 64 << 20;
/// Capacity of the outgoing queue.
const OUT_QUEUE: usize = 4096;
/// How long a pull waits for replies.
const PULL_TIMEOUT: Duration = Duration::from_secs(2);

/// Runs the agent for robot `id` until `shutdown` resolves; then stops the robot and leaves.
pub async fn run(
    file: AgentFile,
    id: u32,
    opts: RunOptions,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<()> {
    let fleet = Fleet::new(&file.fleet).context("fleet name")?;
    let agent_cfg: AgentConfig = file.agent.clone();
    let agent =
        Agent::new(cairn_core::fleet::RobotId(id), agent_cfg).context("agent configuration")?;
    let counters = Counters::default();
    let mut node = Node::new(agent, file.node_config(), counters.clone());

    tracing::info!(robot = id, fleet = fleet.as_str(), connect = ?file.zenoh.connect, "opening zenoh session");
    let session = cairn_transport::open(&file.zenoh).await?;
    let link = Link::new(
        session,
        counters.clone(),
        SenderKind::Robot,
        id,
        cairn_transport::incarnation(),
    );
    let link = opts
        .attach_faults(link, Endpoint::Robot(id), &fleet)
        .await
        .context("fault plan")?;

    let (sensors_tx, mut sensors) = inbox::<Input>(SENSOR_QUEUE, "sensors", counters.clone());
    let (fleet_tx, mut fleet_rx) =
        inbox_bytes::<Input>(FLEET_QUEUE, FLEET_QUEUE_BYTES, "fleet", counters.clone());
    let own = |t| keys::robot(&fleet, id, t);
    let all = |t| keys::all_robots(&fleet, t);
    // The robot's own streams: Cairn's keys, or the robot's ROS 2 topics.
    let ros = if file.ros2.enabled {
        let side = crate::ros2::attach(
            link.session().clone(),
            &file.ros2,
            file.agent.localization,
            id,
            counters.clone(),
            sensors_tx.clone(),
        )
        .await
        .context("ROS 2 interface")?;
        Some(Arc::new(side))
    } else {
        link.subscribe(
            &own(RobotTopic::Odom),
            sensors_tx.clone(),
            |r: Received<v1::Odometry>| Input::Odometry(r.msg),
        )
        .await?;
        link.subscribe(
            &own(RobotTopic::Scan),
            sensors_tx.clone(),
            |r: Received<v1::LaserScan>| Input::Scan(r.msg),
        )
        .await?;
        link.subscribe(
            &own(RobotTopic::Localization),
            sensors_tx,
            |r: Received<v1::PoseEstimate>| Input::Localization(r.msg),
        )
        .await?;
        None
    };
    link.subscribe(
        &all(RobotTopic::MapTiles),
        fleet_tx.clone(),
        |r: Received<v1::TileDelta>| Input::Tile(r.msg),
    )
    .await?;
    let assignment_key = keys::assignment(&fleet);
    link.subscribe(
        &assignment_key,
        fleet_tx.clone(),
        |r: Received<v1::Assignment>| Input::Assignment(r.msg),
    )
    .await?;
    link.subscribe(
        &all(RobotTopic::Intent),
        fleet_tx.clone(),
        |r: Received<v1::Intent>| Input::Intent(r.msg),
    )
    .await?;
    link.subscribe(
        &all(RobotTopic::Pose),
        fleet_tx.clone(),
        |r: Received<v1::PoseEstimate>| Input::PeerPose(r.msg),
    )
    .await?;
    link.subscribe(
        &all(RobotTopic::MapDigest),
        fleet_tx.clone(),
        |r: Received<v1::MapDigest>| Input::Digest(r.msg),
    )
    .await?;

    // Pull requests from peers: validated in the callback, answered by the loop (it owns the map).
    let (query_tx, mut queries) = inbox::<(Query, v1::TileRequest)>(256, "pull", counters.clone());
    let pull_key = own(RobotTopic::MapPull);
    {
        let cb_link = link.clone();
        let key = pull_key.clone();
        link.declare_queryable(&pull_key, move |query: Query| {
            let bytes = query
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            match cairn_proto::decode_at::<v1::TileRequest>(&key, &bytes) {
                Ok(req) => {
                    query_tx.push((query, req.into_inner()));
                }
                Err(e) => {
                    cb_link.reject(MessageKind::TileRequest, &key, e.reason(), &e.to_string())
                }
            }
        })
        .await
        .context("declaring the map/pull queryable")?;
    }
    let _token = link.declare_token(&keys::robot_alive(&fleet, id)).await?;
    tracing::info!(
        robot = id,
        "agent up: waiting for odometry, scans and localisation"
    );
    println!("CAIRN_READY {{\"role\":\"agent\",\"robot\":{id}}}");

    let (out_tx, out_rx) = mpsc::channel::<(f64, Out)>(OUT_QUEUE);
    let publisher = tokio::spawn(publish_loop(
        link.clone(),
        fleet.clone(),
        id,
        out_rx,
        fleet_tx.clone(),
        ros.clone(),
    ));
    let send = |stamp: f64, msgs: Vec<Output>| {
        for m in msgs {
            if out_tx.try_send((stamp, Out::Node(m))).is_err() {
                counters.incr("dropped.out.queue_full");
            }
        }
    };

    tokio::pin!(shutdown);
    opts.snapshot_metrics(&counters);
    let mut report = tokio::time::interval(Duration::from_secs(10));
    // ROS 2: the merged map every `map_period` when it changed; the goal when it moves.
    let map_period = ros.as_ref().map_or(3600.0, |r| r.map_period());
    let mut map_timer = tokio::time::interval(Duration::from_secs_f64(map_period));
    let mut map_published: Option<u64> = None;
    let mut goal_published: Option<[f64; 2]> = None;
    loop {
        tokio::select! {
            biased;
            () = &mut shutdown => break,
            // The robot's own sensors first, then peers' traffic: a flood of peer messages
            // must not slow the control loop.
            Some(input) = sensors.recv() => {
                node.handle(input);
                if let Some((stamp, msgs)) = node.maybe_tick() {
                    send(stamp, msgs);
                    let goal = node.agent().status().goal;
                    if ros.is_some() && goal.is_some() && goal != goal_published {
                        goal_published = goal;
                        send_ros(&out_tx, &counters, stamp, goal.map(crate::ros2::RosOutput::Goal));
                    }
                }
            }
            _ = map_timer.tick(), if ros.is_some() => {
                let map = node.agent().map();
                let generation = map.generation();
                // The ternary mirror the planner keeps up to date, not a fresh classification.
                if map_published != Some(generation)
                    && let Some(cells) = map.cells()
                {
                    map_published = Some(generation);
                    let stamp = node.clock().unwrap_or(0.0);
                    let frame = ros.as_ref().map_or("map", |r| r.map_frame());
                    let grid = cairn_transport::ros::occupancy_grid(cells, frame, stamp);
                    send_ros(&out_tx, &counters, stamp, Some(crate::ros2::RosOutput::Map(grid)));
                }
            }
            Some(input) = fleet_rx.recv() => {
                if let Input::Assignment(a) = &input
                    && future_epoch(a.epoch, unix_now())
                {
                    link.reject(
                        MessageKind::Assignment,
                        &assignment_key,
                        RejectReason::Future,
                        "epoch ahead of our clock",
                    );
                    continue;
                }
                if let Some(pull) = node.handle(input) {
                    send(node.clock().unwrap_or(0.0), vec![pull]);
                }
            }
            Some((query, req)) = queries.recv() => {
                let tiles = node.answer(&req);
                let stamp = node.clock().unwrap_or(0.0);
                let link = link.clone();
                let key = pull_key.clone();
                // Replying is a network operation: off the decision loop.
                tokio::task::spawn_blocking(move || reply(&link, &key, &query, tiles, stamp));
            }
            _ = report.tick() => {
                let s = node.agent().status();
                tracing::info!(
                    robot = id, phase = ?s.phase, mode = ?s.active, targets = s.targets,
                    goal = ?s.goal, plans = s.plans, clock = ?node.clock(),
                    counters = ?counters.snapshot(), "agent status"
                );
            }
        }
    }

    tracing::info!(robot = id, "shutting down: stopping the robot");
    let stop = v1::VelocityCommand {
        header: None,
        robot: id,
        v: 0.0,
        w: 0.0,
        timeout: file.cmd_timeout,
    };
    let _ = out_tx
        .send((node.clock().unwrap_or(0.0), Out::Node(Output::Cmd(stop))))
        .await;
    drop(out_tx);
    let _ = tokio::time::timeout(Duration::from_secs(2), publisher).await;
    drop(_token);
    if let Err(e) = link.session().close().await {
        tracing::warn!("closing the zenoh session: {e}");
    }
    opts.write_metrics(&counters);
    tracing::info!(robot = id, counters = ?counters.snapshot(), "agent stopped");
    Ok(())
}

/// What the publisher task sends: the node's outputs, and with `--ros2` the ROS-only ones.
#[derive(Debug)]
enum Out {
    Node(Output),
    Ros(crate::ros2::RosOutput),
}

/// Queues a ROS 2 publication behind the agent's other outputs.
fn send_ros(
    out_tx: &mpsc::Sender<(f64, Out)>,
    counters: &Counters,
    stamp: f64,
    out: Option<crate::ros2::RosOutput>,
) {
    if let Some(out) = out
        && out_tx.try_send((stamp, Out::Ros(out))).is_err()
    {
        counters.incr("dropped.out.queue_full");
    }
}

fn reply(link: &Link, key: &str, query: &Query, tiles: Vec<v1::TileDelta>, stamp: f64) {
    for mut t in tiles {
        t.header = Some(link.header(key, stamp));
        match cairn_proto::encode_checked(&t) {
            Ok(bytes) => {
                let n = bytes.len() as u64;
                if let Err(e) = query
                    .reply(key, bytes)
                    .encoding(MessageKind::TileDelta.content_type())
                    .wait()
                {
                    tracing::debug!("map/pull reply failed: {e}");
                    return;
                }
                link.counters().incr("sent.pull_reply");
                link.counters().add("sent_bytes.pull_reply", n);
            }
            Err(e) => tracing::warn!("not replying with an invalid tile: {e}"),
        }
    }
}

async fn publish_loop(
    link: Link,
    fleet: Fleet,
    id: u32,
    mut rx: mpsc::Receiver<(f64, Out)>,
    fleet_tx: Inbox<Input>,
    ros: Option<Arc<crate::ros2::RosSide>>,
) {
    use crate::ros2::RosOutput;
    let key = |t| keys::robot(&fleet, id, t);
    let (cmd, tiles, bid, intent, pose, status, digest) = (
        key(RobotTopic::CmdVel),
        key(RobotTopic::MapTiles),
        key(RobotTopic::Bid),
        key(RobotTopic::Intent),
        key(RobotTopic::Pose),
        key(RobotTopic::Status),
        key(RobotTopic::MapDigest),
    );
    while let Some((stamp, out)) = rx.recv().await {
        // With ROS 2 the robot obeys its cmd_vel topic, and RViz shows the bids' frontiers.
        let (ros_out, out) = match out {
            Out::Ros(r) => (Some(r), None),
            Out::Node(Output::Cmd(c)) if ros.is_some() => (Some(RosOutput::Cmd(c)), None),
            Out::Node(Output::Bid(b)) if ros.is_some() => {
                (Some(RosOutput::Bid(b.clone())), Some(Output::Bid(b)))
            }
            Out::Node(o) => (None, Some(o)),
        };
        if let (Some(side), Some(r)) = (&ros, ros_out)
            && let Err(e) = side.publish(stamp, r).await
        {
            tracing::warn!("ROS 2 publish failed: {e}");
        }
        let Some(out) = out else { continue };
        let r = match out {
            Output::Cmd(mut m) => put(&link, &cmd, stamp, &mut m).await,
            Output::Tile(mut m) => put(&link, &tiles, stamp, &mut m).await,
            Output::Bid(mut m) => put(&link, &bid, stamp, &mut m).await,
            Output::Intent(mut m) => put(&link, &intent, stamp, &mut m).await,
            Output::Pose(mut m) => put(&link, &pose, stamp, &mut m).await,
            Output::Status(mut m) => put(&link, &status, stamp, &mut m).await,
            Output::Digest(mut m) => put(&link, &digest, stamp, &mut m).await,
            Output::Pull {
                holder,
                mut request,
            } => {
                let key = keys::robot(&fleet, holder, RobotTopic::MapPull);
                request.header = Some(link.header(&key, stamp));
                pull(link.clone(), key, holder, request, fleet_tx.clone());
                Ok(())
            }
        };
        if let Err(e) = r {
            tracing::warn!("publish failed: {e}");
        }
    }
}

async fn put<M: WireMessage>(
    link: &Link,
    key: &str,
    stamp: f64,
    msg: &mut M,
) -> Result<(), cairn_transport::LinkError> {
    msg.set_header(link.header(key, stamp));
    link.put(key, msg).await
}

/// Sends a pull request to `holder` and feeds the replies to the loop as tiles. With a fault
/// layer the request meets the link towards the holder before it leaves, and each reply the link
/// back.
fn pull(link: Link, key: String, holder: u32, request: v1::TileRequest, fleet_tx: Inbox<Input>) {
    match link.faults().cloned() {
        Some(layer) => {
            let me = layer.me();
            let size = cairn_proto::encode_checked(&request).map_or(0, |b| b.len());
            let send: Deliver = Arc::new(move || {
                tokio::spawn(get_tiles(
                    link.clone(),
                    key.clone(),
                    holder,
                    request.clone(),
                    fleet_tx.clone(),
                ));
            });
            layer.route(me, Endpoint::Robot(holder), size, send);
        }
        None => {
            tokio::spawn(get_tiles(link, key, holder, request, fleet_tx));
        }
    }
}

async fn get_tiles(
    link: Link,
    key: String,
    holder: u32,
    request: v1::TileRequest,
    fleet_tx: Inbox<Input>,
) {
    link.counters().incr("sent.pull");
    let replies = match link.query(&key, &request, PULL_TIMEOUT).await {
        Ok(r) => r,
        Err(e) => {
            tracing::debug!("pull from {key} failed: {e}");
            return;
        }
    };
    while let Ok(reply) = replies.recv_async().await {
        let Ok(sample) = reply.result() else { continue };
        let rkey = sample.key_expr().as_str().to_owned();
        let bytes = sample.payload().to_bytes();
        match cairn_proto::decode_at::<v1::TileDelta>(&rkey, &bytes) {
            Ok(t) => {
                link.counters().incr("received.pull_reply");
                let tile = t.into_inner();
                match link.faults() {
                    Some(layer) => {
                        let tx = fleet_tx.clone();
                        let deliver: Deliver = Arc::new(move || {
                            tx.push(Input::Tile(tile.clone()));
                        });
                        layer.route(Endpoint::Robot(holder), layer.me(), bytes.len(), deliver);
                    }
                    None => {
                        fleet_tx.push(Input::Tile(tile));
                    }
                }
            }
            Err(e) => link.reject(MessageKind::TileDelta, &rkey, e.reason(), &e.to_string()),
        }
    }
}
