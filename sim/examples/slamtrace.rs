//! Diagnosis of the agents' own SLAM in the lockstep simulator: one run with
//! `localization = slam`, printing each simulated second, per robot, the true pose, the
//! estimate, the error and the SLAM's counters (docs/tuning.md#slam, the maze). Run from the
//! repository root:
//!
//! ```sh
//! cargo run --release -p cairn-sim --example slamtrace -- maps/derived/maze-49-x4.yaml 1 300 1
//! ```
//!
//! Arguments: map, robots, sim seconds, seed.
use cairn_sim::runner::{Scenario, run_observed};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 4 {
        eprintln!("usage: slamtrace MAP ROBOTS SECONDS [SEED]");
        std::process::exit(2);
    }
    let map = cairn_core::mapio::load_map(std::path::Path::new(&a[1]), None).expect("map");
    let mut sc = Scenario::new(map.grid);
    sc.robots = a[2].parse().expect("robots");
    sc.max_time = a[3].parse().expect("seconds");
    sc.seed = a.get(4).map_or(1, |s| s.parse().expect("seed"));
    sc.agent.localization = cairn_agent::logic::Localization::Slam;
    let out = run_observed(&sc, |s| {
        for (i, n) in s.nodes.iter().enumerate() {
            let (Ok(t), Some(e)) = (s.world.true_pose(i), n.agent().pose()) else {
                continue;
            };
            let c = n.agent().slam().map(cairn_slam::Slam::counters);
            println!(
                "{:.0} r{i} truth {:.2} {:.2} {:.2} est {:.2} {:.2} {:.2} err {:.3} {c:?}",
                s.t,
                t.x,
                t.y,
                t.yaw,
                e.x,
                e.y,
                e.yaw,
                t.distance(&e)
            );
        }
    })
    .expect("run");
    println!("{:?}", out.record.summary);
}
