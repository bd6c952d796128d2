//! `cairn-coordinator run`: the coordinator state machine on a zenoh session. The only module
//! of this crate that talks to zenoh.
//!
//! Inputs: bids on `cairn/<fleet>/robot/*/bid` (validated by the transport: wrong keys, spoofed
//! ids, NaN, oversized payloads are rejected and counted), the robot roster from liveliness
//! tokens on `cairn/<fleet>/alive/robot/*`, and with `clock = "sim"` the simulator's time.
//! Output: assignments on `cairn/<fleet>/coord/assignment`. The loop wakes `tick_rate` times per
//! second, hands everything queued to the logic, and publishes a round when the logic says one is
//! due; publishing happens in a separate task, so a slow network never delays a round.
//!
//! Once subscribed and announced it prints one machine-readable line on stdout (logs go to
//! stderr), `CAIRN_READY {"role":"coordinator","epoch":N}`, for supervisors and tests.

use std::future::Future;
use std::time::Duration;

use anyhow::Context;
use cairn_core::fleet::RobotId;
use cairn_faults::net::Endpoint;
use cairn_proto::keys::{self, Fleet, RobotTopic};
use cairn_proto::v1::{self, SenderKind};
use cairn_transport::{
    Counters, Link, Presence, Received, RunOptions, inbox, inbox_bytes, unix_now,
};
use tokio::sync::mpsc;

use crate::config::{Clock, CoordinatorFile, next_epoch};
use crate::driver::Driver;
use crate::logic::Coordinator;

#[derive(Debug)]
enum Input {
    Bid(v1::BidReport),
    Time(f64),
}

/// Runs the coordinator until `shutdown` resolves.
pub async fn run(
    file: CoordinatorFile,
    opts: RunOptions,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<()> {
    let fleet = Fleet::new(&file.fleet).context("fleet name")?;
    let epoch_path = file.epoch_path()?;
    let epoch = next_epoch(epoch_path.as_deref(), (unix_now() * 1000.0) as u64)?;
    let mut logic = file.logic.clone();
    if logic.threads == 0 {
        // Asked once here, not per round: on Linux the answer reads cgroup files.
        logic.threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    }
    let coord = Coordinator::new(epoch, logic).context("coordinator logic")?;
    let mut driver = Driver::new(coord, file.id);
    let counters = Counters::default();

    tracing::info!(
        fleet = fleet.as_str(), epoch, epoch_file = ?epoch_path, mode = ?file.zenoh.mode, listen = ?file.zenoh.listen,
        connect = ?file.zenoh.connect, strategy = file.logic.strategy.name(), clock = ?file.clock,
        "coordinator starting"
    );
    let session = cairn_transport::open(&file.zenoh).await?;
    let link = Link::new(
        session,
        counters.clone(),
        SenderKind::Coordinator,
        file.id,
        epoch,
    );
    let link = opts
        .attach_faults(link, Endpoint::Coordinator, &fleet)
        .await
        .context("fault plan")?;

    // Bids are up to 12 MiB each: the queue holds at most 256 MiB of them.
    let (in_tx, mut inputs) = inbox_bytes::<Input>(8192, 256 << 20, "bids", counters.clone());
    link.subscribe(
        &keys::all_robots(&fleet, RobotTopic::Bid),
        in_tx.clone(),
        |r: Received<v1::BidReport>| Input::Bid(r.msg),
    )
    .await?;
    if file.clock == Clock::Sim {
        link.subscribe(
            &keys::sim_truth(&fleet),
            in_tx,
            |r: Received<v1::GroundTruth>| Input::Time(r.msg.sim_time),
        )
        .await?;
    }
    let (presence_tx, mut presence) = inbox::<Presence>(4096, "presence", counters.clone());
    link.watch_liveliness(&keys::all_robots_alive(&fleet), presence_tx)
        .await?;
    let _token = link
        .declare_token(&keys::coordinator_alive(&fleet, file.id))
        .await?;
    tracing::info!(epoch, "coordinator up");
    println!("CAIRN_READY {{\"role\":\"coordinator\",\"epoch\":{epoch}}}");

    let (out_tx, mut out_rx) = mpsc::channel::<(f64, v1::Assignment)>(64);
    let publisher = {
        let link = link.clone();
        let key = keys::assignment(&fleet);
        tokio::spawn(async move {
            while let Some((stamp, mut a)) = out_rx.recv().await {
                a.header = Some(link.header(&key, stamp));
                if let Err(e) = link.put(&key, &a).await {
                    tracing::warn!("publishing the assignment failed: {e}");
                }
            }
        })
    };

    let mut sim_time: Option<f64> = None;
    let start = unix_now();
    let mut period = tokio::time::interval(Duration::from_secs_f64(1.0 / file.tick_rate));
    period.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    opts.snapshot_metrics(&counters);
    let mut report = tokio::time::interval(Duration::from_secs(10));
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            biased;
            () = &mut shutdown => break,
            _ = period.tick() => {}
            _ = report.tick() => {
                tracing::info!(
                    round = driver.coordinator().round(), robots_up = ?driver.coordinator().robots_up(),
                    stats = ?driver.coordinator().stats(),
                    counters = ?counters.snapshot(), "coordinator status"
                );
                continue;
            }
        }
        // Time first, so presence and bids are stamped with the newest clock.
        let mut bids = Vec::new();
        while let Ok(i) = inputs.try_recv() {
            match i {
                Input::Time(t) => {
                    if sim_time.is_none_or(|s| t > s) {
                        sim_time = Some(t);
                    }
                }
                Input::Bid(b) => bids.push(b),
            }
        }
        let now = match file.clock {
            Clock::System => unix_now(),
            Clock::Sim => match sim_time {
                Some(t) => t,
                None => {
                    // No time yet: keep the roster, hold bids until the clock starts.
                    continue;
                }
            },
        };
        while let Ok(p) = presence.try_recv() {
            let Ok(id) = keys::parse(&p.key).map(|k| k.robot()) else {
                counters.incr("rejected.liveliness_key");
                continue;
            };
            let Some(id) = id else { continue };
            let robot = RobotId(id);
            if p.alive {
                driver.robot_up(now, robot);
            } else {
                driver.robot_down(now, robot);
            }
        }
        for b in &bids {
            if let Err(e) = driver.bid(now, b) {
                let reason = e.reason();
                let name = format!("rejected.BidReport.{reason}");
                if counters.get(&name) == 0 {
                    tracing::warn!("{e}");
                } else {
                    tracing::debug!("{e}");
                }
                counters.incr(&name);
                counters.incr(&format!("rejected.{reason}"));
            }
        }
        if let Some(msg) = driver.tick(now)
            && out_tx.try_send((now, msg)).is_err()
        {
            counters.incr("dropped.assignment.queue_full");
        }
    }
    tracing::info!(
        rounds = driver.coordinator().stats().rounds, uptime_s = unix_now() - start,
        counters = ?counters.snapshot(), "coordinator shutting down"
    );
    drop(out_tx);
    let _ = tokio::time::timeout(Duration::from_secs(2), publisher).await;
    drop(_token);
    opts.write_metrics(&counters);
    if let Err(e) = link.session().close().await {
        tracing::warn!("closing the zenoh session: {e}");
    }
    Ok(())
}
