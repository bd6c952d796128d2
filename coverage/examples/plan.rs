//! Plans one map with every method and prints the figures, without the simulator:
//! `cargo run --release -p cairn-coverage --example plan -- MAP [TOOL_WIDTH] [RESOLUTION]`.
//! The single robot starts in the largest region it can drive in.

use std::time::Instant;

use cairn_coverage::{CoverConfig, Method, Planner, region::largest_region_start};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: plan MAP [TOOL_WIDTH] [RESOLUTION]")?;
    let width: f64 = args.get(2).map_or(Ok(0.3), |s| s.parse())?;
    let res: Option<f64> = args.get(3).map(|s| s.parse()).transpose()?;
    let map = cairn_core::mapio::load_map(std::path::Path::new(path), res)?;
    let cfg = CoverConfig {
        tool_width: width,
        ..Default::default()
    };
    let start = largest_region_start(&map.grid, cfg.inflation(map.grid.resolution()))?;
    for m in Method::ALL {
        let t = Instant::now();
        let planner = Planner::new(&map.grid, cfg.clone(), &[start])?;
        let plan = planner.plan(m)?;
        let dt = t.elapsed().as_secs_f64();
        let mt = planner.metrics(&[&plan.single.points]);
        let sweep: f64 = plan
            .single
            .points
            .windows(2)
            .zip(&plan.single.sweep)
            .filter(|(_, s)| **s)
            .map(|(w, _)| cairn_coverage::metrics::length(w))
            .sum();
        println!(
            "{:14} axis {:?} swept {:.4} length/(area/W) {:.3} twice {:.3} turns {} length {:.1} m (transit {:.1} m) graph {:?} {:.3} s",
            m.name(),
            plan.axis,
            mt.swept_fraction,
            mt.length_ratio,
            mt.redundancy,
            mt.turns,
            mt.length_m,
            mt.length_m - sweep,
            plan.graph,
            dt
        );
    }
    Ok(())
}
