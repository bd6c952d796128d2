//! The real binaries in the order a field team meets: the robot's agent and driver (here the
//! world) up before the coordinator, then the coordinator restarted. The agent and the world
//! must connect when the coordinator's router appears, reconnect after its restart, and the
//! restarted coordinator must announce a strictly higher epoch and see the robot again.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cairn_tests::{bin, workspace};

/// Children killed if the test fails half-way.
struct Procs(Vec<Child>);

impl Drop for Procs {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn spawn(program: &Path, args: &[&str], log: &Path) -> Child {
    let f = std::fs::File::create(log).unwrap();
    Command::new(program)
        .current_dir(workspace())
        .args(args)
        .env("RUST_LOG", "info,zenoh=warn")
        .stdin(Stdio::null())
        .stdout(f.try_clone().unwrap())
        .stderr(f)
        .spawn()
        .unwrap()
}

fn wait_for_log(log: &Path, needle: &str, limit: Duration) -> String {
    let start = Instant::now();
    loop {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        if text.contains(needle) {
            return text;
        }
        assert!(
            start.elapsed() < limit,
            "{needle:?} not in {} after {limit:?}:\n{text}",
            log.display()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn interrupt(c: &Child) {
    // SAFETY: kill(2) on our own child's pid with a valid signal has no memory effects.
    unsafe {
        libc::kill(c.id() as libc::pid_t, libc::SIGINT);
    }
}

fn wait_exit(c: &mut Child, limit: Duration) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = c.try_wait().unwrap() {
            return s;
        }
        assert!(
            start.elapsed() < limit,
            "process did not exit within {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn epoch(log: &str) -> u64 {
    let i = log.find("epoch=").unwrap() + "epoch=".len();
    log[i..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect::<String>()
        .parse()
        .unwrap()
}

#[test]
fn agent_first_then_coordinator_restart() {
    let dir = std::env::temp_dir().join(format!("cairn-restart-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let out = dir.join("world");
    let out_s = out.display().to_string();
    let mut procs = Procs(Vec::new());
    procs.0.push(spawn(
        &bin("cairn-agent"),
        &["--robot-id", "0", "--connect", &ep, "--fleet", "restart"],
        &dir.join("agent.log"),
    ));
    procs.0.push(spawn(
        &bin("cairn-sim"),
        &[
            "world",
            "--map",
            "maps/navigation2/nav2_bringup/maps/tb3_sandbox.yaml",
            "--robots",
            "1",
            "--connect",
            &ep,
            "--fleet",
            "restart",
            "--rate",
            "1",
            "--max-time",
            "90",
            // High enough that the run outlasts the restart: at 0.8 the robot saw enough in
            // about 3 s of its first scans, and on a loaded machine the world could end before
            // the second coordinator published a round.
            "--end-coverage",
            "0.98",
            "--out",
            &out_s,
        ],
        &dir.join("world.log"),
    ));
    // The robot's side is up and waiting for a router before the coordinator starts.
    wait_for_log(
        &dir.join("agent.log"),
        "opening zenoh session",
        Duration::from_secs(30),
    );
    wait_for_log(
        &dir.join("world.log"),
        "world starting",
        Duration::from_secs(30),
    );
    let coord_args = [
        "run", "--listen", &ep, "--fleet", "restart", "--clock", "sim",
    ];
    let mut first = spawn(
        &bin("cairn-coordinator"),
        &coord_args,
        &dir.join("coord1.log"),
    );
    let log1 = wait_for_log(&dir.join("coord1.log"), "robot up", Duration::from_secs(30));
    wait_for_log(
        &dir.join("coord1.log"),
        "coordinator status",
        Duration::from_secs(30),
    );
    interrupt(&first);
    assert!(wait_exit(&mut first, Duration::from_secs(10)).success());

    let second = spawn(
        &bin("cairn-coordinator"),
        &coord_args,
        &dir.join("coord2.log"),
    );
    procs.0.push(second);
    let log2 = wait_for_log(&dir.join("coord2.log"), "robot up", Duration::from_secs(30));
    assert!(
        epoch(&log2) > epoch(&log1),
        "epochs {} then {}",
        epoch(&log1),
        epoch(&log2)
    );

    // The world ends the run (98 % seen, about 10 s in, or its time limit) and writes its
    // report.
    let world = &mut procs.0[1];
    assert!(wait_exit(world, Duration::from_secs(150)).success());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let coverage = report[0]["coverage"].as_f64().unwrap();
    assert!(
        coverage > 0.3,
        "the robot barely explored: coverage {coverage}"
    );
    for i in [0, 2] {
        interrupt(&procs.0[i]);
        assert!(wait_exit(&mut procs.0[i], Duration::from_secs(10)).success());
    }
    let agent = std::fs::read_to_string(dir.join("agent.log")).unwrap();
    assert!(agent.contains("agent stopped"), "{agent}");
    let coord2 = std::fs::read_to_string(dir.join("coord2.log")).unwrap();
    assert!(
        coord2.contains("sent.Assignment"),
        "the restarted coordinator published no round:\n{coord2}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
