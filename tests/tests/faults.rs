//! The fault-injection campaign: `cairn-sim faults` with each CI plan of `deploy/faults/`, one
//! after the other (each run is a router, a coordinator, four agents and the world; running them
//! side by side on a 2-core machine would measure the machine, not Cairn).
//!
//! Each plan states its own expectations (coverage, no double assignment, map agreement,
//! reassignment latency, sync after a partition heals, hostile input counted, no crash); the
//! runner exits 0 only if all of them passed. This test also reads the verdict to check that the
//! fault the plan injected actually happened (a kill that never fired or a partition that never
//! healed would pass vacuously otherwise).
#![allow(clippy::unwrap_used)]

use std::process::Command;
use std::time::{Duration, Instant};

use cairn_proto::keys::Party;
use cairn_tests::declarations::check_declarations;
use cairn_tests::{bin, workspace};
use cairn_transport::DECLARATIONS_ENV;

const PLANS: [&str; 10] = [
    "lossless",
    "loss30",
    "partition",
    "partition_loss40",
    "agent_restart",
    "coordinator_restart",
    "garbage",
    "sensors",
    "forged",
    "identities",
];

/// The plans run with `--secure` (identities and access control).
const SECURE: [&str; 1] = ["identities"];

fn run_plan(name: &str) -> Result<serde_json::Value, String> {
    let sim = bin("cairn-sim");
    let bins = sim.parent().unwrap().to_path_buf();
    let out = std::env::temp_dir().join(format!("cairn-faults-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let started = Instant::now();
    let mut child = Command::new(&sim)
        .current_dir(workspace())
        .env(DECLARATIONS_ENV, "1")
        .args(["faults", "--quiet", "--wall-limit", "400"])
        .args(SECURE.contains(&name).then_some("--secure"))
        .arg("--plan")
        .arg(format!("deploy/faults/{name}.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--bin-dir")
        .arg(&bins)
        .spawn()
        .map_err(|e| e.to_string())?;
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
            break s;
        }
        if started.elapsed() > Duration::from_secs(480) {
            let _ = child.kill();
            return Err(format!(
                "{name}: cairn-sim faults did not finish within 480 s"
            ));
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let verdict = std::fs::read_to_string(out.join("verdict.json"))
        .map_err(|e| format!("{name}: no verdict.json ({e}); exit {status}"))?;
    let v: serde_json::Value = serde_json::from_str(&verdict).map_err(|e| e.to_string())?;
    if !status.success() {
        return Err(format!(
            "{name}: exit {status}, verdict:\n{}",
            serde_json::to_string_pretty(&v["expectations"]).unwrap()
        ));
    }
    eprintln!(
        "{name}: {:.0} s wall, coverage {}, t99 {}, agreement {} of {} cells, double {} of {} \
         rounds, reassign {}, heal sync {}, hostile {}, crashes {}",
        started.elapsed().as_secs_f64(),
        v["coverage"],
        v["t99"],
        v["map_agreement"],
        v["map_cells"],
        v["double_assignments"],
        v["rounds_seen"],
        v["reassign_latency_s"],
        v["heal_sync_s"],
        v["hostile"]["per_process"],
        v["crashes"]
    );
    if name == "loss30" {
        check_fault_layers(&out.join("logs"));
    }
    let _ = std::fs::remove_dir_all(&out);
    Ok(v)
}

/// Under a fault plan every daemon also runs a fault layer: its declarations (it follows the
/// simulator's truth) must be the key table's too. The plan's four agents and the coordinator,
/// none restarted.
fn check_fault_layers(logs: &std::path::Path) {
    let log = |name: &str| std::fs::read_to_string(logs.join(format!("{name}.log"))).unwrap();
    let coordinator = [Party::Coordinator, Party::FaultLayers];
    check_declarations("coordinator", &log("coordinator"), &coordinator, None);
    let agents = [
        Party::OwnAgent,
        Party::PeerAgents,
        Party::EveryAgent,
        Party::FaultLayers,
    ];
    for robot in 0..4 {
        let name = format!("agent-{robot}");
        check_declarations(&name, &log(&name), &agents, Some(robot));
    }
}

/// Whether the killed incarnation `killed` left its counters (a snapshot) and its restart
/// `restarted` shut down cleanly; `None` if both hold.
fn left_counters(v: &serde_json::Value, killed: &str, restarted: &str) -> Option<String> {
    let has = |name: &str| {
        v["rejected_inputs"]
            .as_object()
            .is_some_and(|o| o.contains_key(name))
    };
    let clean = v["clean_shutdowns"]
        .as_array()
        .is_some_and(|a| a.iter().any(|n| n == restarted));
    if !has(killed) {
        Some(format!("the killed {killed} left no counters"))
    } else if !clean {
        Some(format!("{restarted} did not shut down cleanly"))
    } else {
        None
    }
}

#[test]
fn fault_campaign() {
    let mut failures = Vec::new();
    for name in PLANS {
        match run_plan(name) {
            Ok(v) => {
                // The injected fault must have happened and been measured.
                let problem = match name {
                    "partition" | "partition_loss40" => {
                        (v["heal_sync_s"].as_array().map_or(0, Vec::len) != 1)
                            .then(|| "the partition did not heal within the run".to_owned())
                    }
                    "agent_restart" => {
                        if v["reassign_latency_s"]["robot2"].as_f64().is_none() {
                            Some("robot 2's death was not followed by a round".to_owned())
                        } else {
                            left_counters(&v, "agent-2", "agent-2.r1")
                        }
                    }
                    "coordinator_restart" => left_counters(&v, "coordinator", "coordinator.r1"),
                    "garbage" | "sensors" => (v["hostile"]["sent"]
                        .as_object()
                        .map_or(0, |o| o.values().filter_map(|x| x.as_u64()).sum::<u64>())
                        < 100)
                        .then(|| "fewer than 100 hostile messages were sent".to_owned()),
                    // Every kind of forgery was made (a plan that never played one would pass).
                    "forged" => [
                        "max_incarnation",
                        "max_epoch",
                        "future_stamp",
                        "phantom_robot",
                        "far_tile",
                        "flood",
                        "oversize",
                    ]
                    .into_iter()
                    .find(|a| v["hostile"]["sent"][a].as_u64().unwrap_or(0) == 0)
                    .map(|a| format!("no {a} message was sent")),
                    "identities" => ["rogue_session", "wrong_identity"]
                        .into_iter()
                        .find(|a| v["hostile"]["sent"][a].as_u64().unwrap_or(0) < 10)
                        .map(|a| format!("fewer than 10 {a} attempts")),
                    _ => None,
                };
                if let Some(p) = problem {
                    failures.push(format!("{name}: {p}"));
                }
            }
            Err(e) => failures.push(e),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
