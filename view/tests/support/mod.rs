//! What the view's integration tests share: a zenoh router on a free loopback port, a scripted
//! fleet that publishes every kind of message through the transport's `Link` (validated, with
//! headers), the real `cairn-view` binary, and a reader of its event stream.
#![allow(clippy::unwrap_used, dead_code)]

pub mod chromium;

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use cairn_core::RobotId;
use cairn_core::occupancy::{TILE_CELLS, TileDelta, TileKey};
use cairn_proto::keys::{self, Fleet, RobotTopic};
use cairn_proto::v1::{self, SenderKind};
use cairn_transport::{Counters, Link, ZenohSettings};

/// Every wait in these tests ends after this long.
pub const LIMIT: Duration = Duration::from_secs(60);

/// A loopback port that is free now.
pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

/// A scripted fleet: robots that move, map a tile per frame each, bid, report their status;
/// a coordinator assigning every round; the simulator's truth with rising coverage. It hosts
/// the zenoh router (multicast scouting off, loopback only) that the view connects to.
pub struct ScriptedFleet {
    pub endpoint: String,
    pub fleet: Fleet,
    link: Link,
    robots: u32,
    tokens: BTreeMap<u32, zenoh::liveliness::LivelinessToken>,
    frame: u32,
}

fn cov() -> Option<v1::Covariance3> {
    Some(v1::Covariance3 {
        m: vec![0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
    })
}

fn pt(x: f64, y: f64) -> Option<v1::Point2D> {
    Some(v1::Point2D { x, y })
}

impl ScriptedFleet {
    /// The router and `robots` robots, each with its liveliness token.
    pub async fn start(name: &str, robots: u32) -> ScriptedFleet {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let settings = ZenohSettings {
            wait_for_router: false,
            ..ZenohSettings::router(endpoint.clone())
        };
        let session = cairn_transport::open(&settings).await.unwrap();
        let link = Link::new(session, Counters::default(), SenderKind::Tool, 1, 1);
        let fleet = Fleet::new(name).unwrap();
        let mut tokens = BTreeMap::new();
        for r in 0..robots {
            let t = link
                .declare_token(&keys::robot_alive(&fleet, r))
                .await
                .unwrap();
            tokens.insert(r, t);
        }
        ScriptedFleet {
            endpoint,
            fleet,
            link,
            robots,
            tokens,
            frame: 0,
        }
    }

    /// The router's session as a typed link (for publishers of their own).
    pub fn link(&self) -> &Link {
        &self.link
    }

    /// Robot `r` goes away (its token is undeclared).
    pub fn lose(&mut self, r: u32) {
        self.tokens.remove(&r);
    }

    /// Robots whose token is declared.
    pub fn alive(&self) -> Vec<u32> {
        self.tokens.keys().copied().collect()
    }

    /// The frames published so far (the next assignment's round is `frames() + 1`).
    pub fn frames(&self) -> u32 {
        self.frame
    }

    /// Publishes one frame: for each robot every per-robot message, then the truth and the
    /// assignment of round `frame + 1`.
    pub async fn frame(&mut self) {
        let k = self.frame;
        let stamp = 10.0 + f64::from(k);
        let f = self.fleet.clone();
        let key = |r: u32, t: RobotTopic| keys::robot(&f, r, t);
        for r in 0..self.robots {
            let (x, y) = (1.0 + 0.3 * f64::from(k), 1.0 + 2.0 * f64::from(r));
            let pose = v1::Pose2D { x, y, yaw: 0.1 };
            let h = || Some(self.link.header("x", stamp));
            self.put(
                &key(r, RobotTopic::Odom),
                &v1::Odometry {
                    header: h(),
                    robot: r,
                    pose: Some(pose),
                    v: 0.3,
                    w: 0.0,
                    covariance: None,
                },
            )
            .await;
            self.put(
                &key(r, RobotTopic::Scan),
                &v1::LaserScan {
                    header: h(),
                    robot: r,
                    angle_min: -1.0,
                    angle_increment: 0.5,
                    range_min: 0.1,
                    range_max: 10.0,
                    ranges: vec![1.0, 2.0, 3.0, 4.0, 5.0],
                    sensor_offset: None,
                },
            )
            .await;
            self.put(
                &key(r, RobotTopic::CmdVel),
                &v1::VelocityCommand {
                    header: h(),
                    robot: r,
                    v: 0.3,
                    w: 0.0,
                    timeout: 0.5,
                },
            )
            .await;
            for topic in [RobotTopic::Pose, RobotTopic::Localization] {
                self.put(
                    &key(r, topic),
                    &v1::PoseEstimate {
                        header: h(),
                        robot: r,
                        pose: Some(pose),
                        covariance: cov(),
                    },
                )
                .await;
            }
            self.put(
                &key(r, RobotTopic::Status),
                &v1::RobotStatus {
                    header: h(),
                    robot: r,
                    state: v1::RobotState::Exploring as i32,
                    mode: v1::DecisionMode::Coordinated as i32,
                    pose: Some(pose),
                    target: Some(v1::TargetRef {
                        target_id: r,
                        viewpoint: pt(x + 2.0, y),
                        epoch: 1,
                        round: u64::from(k.max(1)),
                    }),
                    scans_inserted: u64::from(k),
                    tiles_sent: u64::from(k),
                    distance: 0.3 * f64::from(k),
                    ..Default::default()
                },
            )
            .await;
            self.put(
                &key(r, RobotTopic::Bid),
                &v1::BidReport {
                    header: h(),
                    robot: r,
                    epoch: 1,
                    round: u64::from(k) + 1,
                    map_stamp: stamp,
                    position: pt(x, y),
                    targets: vec![v1::BidTarget {
                        id: 1,
                        centroid: pt(x + 2.5, y),
                        viewpoint: pt(x + 2.0, y),
                        size: 10,
                        information_gain: 30.0,
                        path_cost: 2.0,
                        utility: 28.0,
                    }],
                    objective: 1,
                },
            )
            .await;
            self.put(
                &key(r, RobotTopic::Intent),
                &v1::Intent {
                    header: h(),
                    robot: r,
                    target_id: 1,
                    viewpoint: pt(x + 2.0, y),
                    centroid: pt(x + 2.5, y),
                    valid_for: 5.0,
                },
            )
            .await;
            // Robot r maps tile (k, r) of its layer: all free.
            let delta = TileDelta {
                robot: RobotId(r),
                tile: TileKey {
                    x: k as i32,
                    y: r as i32,
                },
                version: u64::from(k) + 1,
                cells: vec![-2000i16; TILE_CELLS].into_boxed_slice(),
            };
            let tile =
                cairn_transport::wire::tile_to_wire(&delta, self.link.header("x", stamp), 0.05);
            self.put(&key(r, RobotTopic::MapTiles), &tile).await;
            self.put(
                &key(r, RobotTopic::MapDigest),
                &v1::MapDigest {
                    header: h(),
                    holder: r,
                    tiles: vec![v1::TileVersion {
                        layer: r,
                        tile_x: k as i32,
                        tile_y: r as i32,
                        version: u64::from(k) + 1,
                    }],
                },
            )
            .await;
        }
        let robots = (0..self.robots)
            .map(|r| v1::RobotTruth {
                robot: r,
                pose: Some(v1::Pose2D {
                    x: 1.0 + 0.3 * f64::from(k),
                    y: 1.0 + 2.0 * f64::from(r),
                    yaw: 0.1,
                }),
                v: 0.3,
                w: 0.0,
                alive: self.tokens.contains_key(&r),
            })
            .collect();
        self.put(
            &keys::sim_truth(&f),
            &v1::GroundTruth {
                header: Some(self.link.header("x", stamp)),
                sim_time: stamp,
                robots,
                coverage: (f64::from(k + 1) / 100.0).min(1.0),
                reachable_cells: 100_000,
            },
        )
        .await;
        let entries = (0..self.robots)
            .map(|r| v1::AssignmentEntry {
                robot: r,
                target_id: r,
                viewpoint: pt(3.0 + 0.3 * f64::from(k), 1.0 + 2.0 * f64::from(r)),
                centroid: pt(3.5 + 0.3 * f64::from(k), 1.0 + 2.0 * f64::from(r)),
            })
            .collect();
        self.put(
            &keys::assignment(&f),
            &v1::Assignment {
                header: Some(self.link.header("x", stamp)),
                coordinator: 0,
                epoch: 1,
                round: u64::from(k) + 1,
                entries,
                unassigned: vec![],
                released: vec![],
                targets: self.robots,
            },
        )
        .await;
        self.frame += 1;
    }

    /// Publishes `msg` on `key` with a fresh header (the Link numbers each key's messages).
    pub async fn put<M: cairn_proto::WireMessage>(&self, key: &str, msg: &M) {
        // A fresh header per key (the Link numbers each key's messages).
        let mut msg = msg.clone();
        let stamp = msg.header().map_or(0.0, |h| h.stamp);
        cairn_proto::HasHeader::set_header(&mut msg, self.link.header(key, stamp));
        self.link.put(key, &msg).await.unwrap();
    }
}

/// The `cairn-view` binary, running.
pub struct ViewProcess {
    child: Child,
    pub url: String,
    pub log: std::path::PathBuf,
}

impl ViewProcess {
    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Starts `cairn-view` with `args` (its stderr into `log`) and waits for its ready line.
    pub fn start(args: &[&str], log: &Path) -> ViewProcess {
        let mut child = Command::new(env!("CARGO_BIN_EXE_cairn-view"))
            .args(["--listen", "127.0.0.1:0"])
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(log).unwrap())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { return };
                if tx.send(line).is_err() {
                    return;
                }
            }
        });
        let deadline = Instant::now() + LIMIT;
        let url = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = rx.recv_timeout(left).unwrap_or_else(|_| {
                panic!(
                    "cairn-view printed no ready line within {LIMIT:?}; log:\n{}",
                    std::fs::read_to_string(log).unwrap_or_default()
                )
            });
            if let Some(json) = line.strip_prefix("CAIRN_READY ") {
                let v: serde_json::Value = serde_json::from_str(json).unwrap();
                break v["url"].as_str().unwrap().to_owned();
            }
        };
        ViewProcess {
            child,
            url,
            log: log.to_path_buf(),
        }
    }

    /// `host:port` of the page.
    pub fn addr(&self) -> String {
        self.url
            .trim_start_matches("http://")
            .trim_end_matches('/')
            .to_owned()
    }

    /// SIGINT, then waits (at most [`LIMIT`]) for a clean exit.
    pub fn stop(mut self) {
        let pid = libc::pid_t::try_from(self.child.id()).unwrap();
        // SAFETY: kill(2) on our own child with a valid signal has no memory effects.
        unsafe {
            libc::kill(pid, libc::SIGINT);
        }
        let deadline = Instant::now() + LIMIT;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("cairn-view did not stop within {LIMIT:?} of SIGINT");
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        let log = std::fs::read_to_string(&self.log).unwrap_or_default();
        assert!(status.success(), "cairn-view exited with {status}:\n{log}");
        assert!(!log.contains("panicked"), "cairn-view panicked:\n{log}");
    }
}

impl Drop for ViewProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The page's event stream, read by a thread: everything it has sent so far.
pub struct Events {
    rx: mpsc::Receiver<String>,
    pub text: String,
}

impl Events {
    /// Opens `GET /events` on `addr` (HTTP/1.0, so the body is not chunked).
    pub fn open(addr: &str) -> Events {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        s.write_all(b"GET /events HTTP/1.0\r\nAccept: text/event-stream\r\n\r\n")
            .unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut buf = [0u8; 65536];
            loop {
                match s.read(&mut buf) {
                    Ok(0) | Err(_) => return,
                    Ok(n) => {
                        if tx
                            .send(String::from_utf8_lossy(&buf[..n]).into_owned())
                            .is_err()
                        {
                            return;
                        }
                    }
                }
            }
        });
        Events {
            rx,
            text: String::new(),
        }
    }

    /// Reads until `needle` has been sent, or panics after [`LIMIT`].
    pub fn wait_for(&mut self, needle: &str) {
        assert!(
            self.seen_within(needle, LIMIT),
            "the view never sent {needle:?} within {LIMIT:?}"
        );
    }

    /// Reads until `needle` has been sent (true) or `limit` has passed (false).
    pub fn seen_within(&mut self, needle: &str, limit: Duration) -> bool {
        let deadline = Instant::now() + limit;
        while !self.text.contains(needle) {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.rx.recv_timeout(left) {
                Ok(chunk) => self.text.push_str(&chunk),
                Err(_) => return false,
            }
        }
        true
    }
}

/// Publishes frames until the view has shown frame `last`'s assignment (its round is
/// `last + 1`): the first frames may be published before the view's subscription reaches the
/// router, so the test goes by what the view saw, not by time.
pub async fn publish_until_seen(fleet: &mut ScriptedFleet, events: &mut Events, last: u32) {
    // Until the view's subscription is in place, a frame every 100 ms (bounded by LIMIT).
    let deadline = Instant::now() + LIMIT;
    while !events.text.contains("\"type\":\"assignment\"") {
        assert!(
            Instant::now() < deadline,
            "the view saw no frame within {LIMIT:?}"
        );
        fleet.frame().await;
        events.seen_within("\"type\":\"assignment\"", Duration::from_millis(100));
    }
    while fleet.frames() <= last {
        fleet.frame().await;
    }
    events.wait_for(&format!("\"round\":{}", last + 1));
}
