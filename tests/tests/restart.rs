//! The real binaries in the order a field team meets: the robot's agent and driver (here the
//! world) up before the coordinator, then the coordinator restarted. The agent and the world
//! must connect when the coordinator's router appears, reconnect after its restart, and the
//! restarted coordinator must announce a strictly higher epoch and see the robot again.
//!
//! Every wait is on a machine-readable signal with a time limit: the processes' sockets to the
//! router's port (before there is a router), the daemons' `CAIRN_READY` lines, the assignments
//! seen over zenoh (their epoch and robots), exit statuses and the world's report.
#![allow(clippy::unwrap_used)]

use std::net::TcpListener;
use std::time::{Duration, Instant};

use cairn_proto::keys::{self, Fleet};
use cairn_proto::v1::{self, SenderKind};
use cairn_sim::supervise::{Binaries, FleetLaunch, Supervisor, WorldRun};
use cairn_tests::{bin, workspace};
use cairn_transport::{Counters, InboxReceiver, Link, Received, ZenohSettings, inbox};

const FLEET: &str = "restart";
/// How long a daemon has to exit after SIGINT.
const STOP: Duration = Duration::from_secs(10);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn agent_first_then_coordinator_restart() {
    let dir = std::env::temp_dir().join(format!("cairn-restart-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let bins = Binaries::in_dir(bin("cairn-sim").parent().unwrap()).unwrap();
    // Held until the coordinator starts: the agent's and the world's connection attempts wait
    // in its backlog, where the kernel's socket table shows them.
    let holder = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = holder.local_addr().unwrap().port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let out = dir.join("world");
    let world = WorldRun {
        map: workspace().join("maps/navigation2/nav2_bringup/maps/tb3_sandbox.yaml"),
        resolution: None,
        rate: 1.0,
        max_time: 90.0,
        // High enough that the run outlasts the restart: at 0.8 the robot saw enough in about
        // 3 s of its first scans, and on a loaded machine the world could end before the
        // second coordinator published a round.
        end_coverage: 0.98,
        min_time: None,
        settle: None,
        seed: None,
        label: None,
        out: out.clone(),
        world_config: None,
        start_pose_only: false,
        ros2: false,
    };
    let mut launch = FleetLaunch::new(bins, FLEET, &ep, 1, &dir, world);
    launch.written_by = "the restart test".into();
    launch.write_configs().unwrap();
    let mut sup = Supervisor::new(dir.join("logs")).unwrap();
    launch.start_agents(&mut sup).unwrap();
    launch.start_world(&mut sup).unwrap();

    // The robot's side is up and trying to reach a router before the coordinator starts.
    for name in ["agent-0", "world"] {
        wait_connecting(&mut sup, name, port, Duration::from_secs(30)).await;
    }
    drop(holder);
    launch.start_coordinator(&mut sup).unwrap();
    let first = epoch(&mut sup).await;
    sup.ready("agent-0", Duration::from_secs(60)).await.unwrap();
    round_assigning(&ep, first, 0, Duration::from_secs(60)).await;

    let old = sup.restart("coordinator", STOP).await.unwrap().unwrap();
    assert!(old.stopped_cleanly(), "{old}");
    let second = epoch(&mut sup).await;
    assert!(second > first, "epochs {first} then {second}");
    // A round of the new epoch with the robot in it: the agent reconnected and bid again.
    round_assigning(&ep, second, 0, Duration::from_secs(60)).await;

    // The world ends the run (98 % seen, about 10 s in, or its time limit) and writes its
    // report.
    let world = tokio::time::timeout(Duration::from_secs(150), sup.wait("world"))
        .await
        .expect("the world did not finish within 150 s")
        .unwrap();
    assert!(world.success(), "{world}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let coverage = report[0]["coverage"].as_f64().unwrap();
    assert!(
        coverage > 0.3,
        "the robot barely explored: coverage {coverage}"
    );
    for exit in sup.stop_all(STOP).await {
        assert!(
            exit.stopped_cleanly(),
            "{exit} (logs in {})",
            sup.logs().display()
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The running coordinator's epoch, from its ready line.
async fn epoch(sup: &mut Supervisor) -> u64 {
    let ready = sup
        .ready("coordinator", Duration::from_secs(30))
        .await
        .unwrap();
    ready.epoch.unwrap()
}

/// Waits for a round of `epoch` that names `robot` (assigned or unassigned: the coordinator
/// sees it), observed from a session of our own.
async fn round_assigning(ep: &str, epoch: u64, robot: u32, limit: Duration) {
    let fleet = Fleet::new(FLEET).unwrap();
    let counters = Counters::default();
    let session = cairn_transport::open(&ZenohSettings::client(ep))
        .await
        .unwrap();
    let link = Link::new(session, counters.clone(), SenderKind::Tool, 0, 1);
    let (tx, mut rx): (_, InboxReceiver<v1::Assignment>) = inbox(256, "rounds", counters);
    link.subscribe(
        &keys::assignment(&fleet),
        tx,
        |r: Received<v1::Assignment>| r.msg,
    )
    .await
    .unwrap();
    let deadline = Instant::now() + limit;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let a = tokio::time::timeout(left, rx.recv())
            .await
            .unwrap_or_else(|_| panic!("no round of epoch {epoch} with robot {robot} in {limit:?}"))
            .unwrap();
        let names = a.entries.iter().any(|e| e.robot == robot) || a.unassigned.contains(&robot);
        if a.epoch == epoch && names {
            break;
        }
    }
    let _ = link.session().close().await;
}

/// Waits until `name` has a TCP connection to 127.0.0.1:`port`: it is trying to reach a router
/// there.
async fn wait_connecting(sup: &mut Supervisor, name: &str, port: u16, limit: Duration) {
    let deadline = Instant::now() + limit;
    let mut look = tokio::time::interval(Duration::from_millis(50));
    loop {
        look.tick().await;
        if let Some(exit) = sup.poll().into_iter().next() {
            panic!("{exit} (logs in {})", sup.logs().display());
        }
        let pid = sup.pid(name).unwrap();
        if connects_to(pid, port) {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "{name} did not try to reach 127.0.0.1:{port} within {limit:?}"
        );
    }
}

/// Whether process `pid` holds a TCP socket whose peer is 127.0.0.1:`port`: its socket
/// descriptors (`/proc/<pid>/fd`) matched by inode against the kernel's table (`/proc/net/tcp`).
#[cfg(target_os = "linux")]
fn connects_to(pid: u32, port: u16) -> bool {
    let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else {
        return false;
    };
    let inodes: Vec<String> = fds
        .filter_map(|fd| {
            let link = std::fs::read_link(fd.ok()?.path()).ok()?;
            let inode = link.to_str()?.strip_prefix("socket:[")?.strip_suffix(']')?;
            Some(inode.to_owned())
        })
        .collect();
    let table = std::fs::read_to_string("/proc/net/tcp").unwrap_or_default();
    // Addresses are hex: the IPv4 address in host (little-endian) order, then the port.
    let peer = format!("0100007F:{port:04X}");
    table.lines().skip(1).any(|row| {
        let f: Vec<&str> = row.split_whitespace().collect();
        f.len() > 9 && f[2] == peer && inodes.iter().any(|i| i == f[9])
    })
}

/// Elsewhere the socket table is not at hand: the order is then not checked, only that the
/// daemons come up.
#[cfg(not(target_os = "linux"))]
fn connects_to(_pid: u32, _port: u16) -> bool {
    true
}
