//! The page in a real browser (headless Chromium, driven through the DevTools protocol): it
//! must draw the robots that are alive and no others, show coverage rising and the
//! coordinator's assignment lines, live from a fleet and replayed from a recording. Screenshots
//! go to `target/tmp/browser/`.
//!
//! Built only with the `browser` feature (it needs /usr/bin/chromium, which `.ci/run`
//! installs), and then it must pass: a missing browser fails it.
#![cfg(feature = "browser")]
#![allow(clippy::unwrap_used)]

mod support;

use std::path::PathBuf;
use std::time::Duration;

use support::chromium::Browser;
use support::{Events, ScriptedFleet, ViewProcess, publish_until_seen};

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("browser");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn num(s: &serde_json::Value, key: &str) -> f64 {
    s[key]
        .as_str()
        .unwrap_or_default()
        .parse()
        .unwrap_or(f64::NAN)
}

const PAGE_LIMIT: Duration = Duration::from_secs(30);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_live_page_draws_the_robots_alive_coverage_and_assignments() {
    let dir = out_dir();
    let mut fleet = ScriptedFleet::start("browser", 3).await;
    let view = ViewProcess::start(
        &["--connect", &fleet.endpoint, "--fleet", "browser"],
        &dir.join("live-view.log"),
    );
    let mut events = Events::open(&view.addr());
    publish_until_seen(&mut fleet, &mut events, 3).await;
    fleet.lose(2);
    events.wait_for("\"id\":2,\"alive\":false");
    let last = fleet.frames();
    publish_until_seen(&mut fleet, &mut events, last).await;

    let mut page = Browser::open(&view.url, &dir.join("live-profile"));
    let round = last + 1;
    let a = page.wait_stats(
        &format!("+s.round >= {round} && s.robotsAlive === '0,1' && s.robotsDrawn === '0,1'"),
        PAGE_LIMIT,
    );
    // Robot 2 is still in the assignment, but it is gone: its line is not drawn.
    assert_eq!(num(&a, "assignmentLines"), 2.0, "{a}");
    assert_eq!(fleet.alive(), vec![0, 1]);
    assert!(num(&a, "tiles") >= 1.0, "{a}");
    page.screenshot(&dir.join("live-1.png"));

    // More frames: more tiles known, the simulator's coverage higher, the page follows.
    let more = fleet.frames() + 3;
    publish_until_seen(&mut fleet, &mut events, more).await;
    // The curve gets a point each second; wait for one after the new frames.
    let points = num(&a, "coveragePoints");
    let b = page.wait_stats(
        &format!(
            "+s.round >= {} && +s.coveragePoints > {points} + 1",
            more + 1
        ),
        PAGE_LIMIT,
    );
    assert!(num(&b, "knownM2") > num(&a, "knownM2"), "{a} then {b}");
    assert!(num(&b, "coverage") > num(&a, "coverage"), "{a} then {b}");
    assert!(num(&b, "tiles") > num(&a, "tiles"), "{a} then {b}");
    assert_eq!(b["robotsDrawn"], "0,1", "{b}");
    page.screenshot(&dir.join("live-2.png"));

    // Clicking a robot shows its status.
    let shown = page.eval(
        "document.querySelector('#robots li[data-robot=\"1\"]').click(); \
         document.getElementById('robot-status').dataset.robot",
    );
    assert_eq!(shown, "1");
    drop(page);
    view.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_recording_replays_into_the_page() {
    let dir = out_dir();
    let file = dir.join("replay.mcap");
    let _ = std::fs::remove_file(&file);
    let mut fleet = ScriptedFleet::start("replayed", 3).await;
    let recorder = ViewProcess::start(
        &[
            "--connect",
            &fleet.endpoint,
            "--fleet",
            "replayed",
            "--record",
            file.to_str().unwrap(),
        ],
        &dir.join("record-view.log"),
    );
    let mut events = Events::open(&recorder.addr());
    publish_until_seen(&mut fleet, &mut events, 4).await;
    fleet.lose(2);
    events.wait_for("\"id\":2,\"alive\":false");
    recorder.stop();
    let last_round = fleet.frames();
    drop(fleet);

    let replay = ViewProcess::start(
        &["--replay", file.to_str().unwrap(), "--speed", "4"],
        &dir.join("replay-view.log"),
    );
    let mut page = Browser::open(&replay.url, &dir.join("replay-profile"));
    let s = page.wait_stats(
        &format!("+s.round >= {last_round} && s.robotsDrawn === '0,1' && +s.coveragePoints >= 1"),
        PAGE_LIMIT,
    );
    assert_eq!(num(&s, "assignmentLines"), 2.0, "{s}");
    assert!(num(&s, "tiles") >= 3.0 && num(&s, "knownM2") > 0.0, "{s}");
    assert!(num(&s, "coverage") > 0.0, "{s}");
    page.screenshot(&dir.join("replay.png"));
    drop(page);
    replay.stop();
}
