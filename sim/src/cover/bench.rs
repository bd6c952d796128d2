//! `cairn-sim cover --bench`: every shipped map, tool widths 0.3 and 0.6 m, every planner;
//! swept coverage, length against area / W, turns, planning time, and the makespan ratio of
//! four robots. Planning only (no driving); times are wall clock, measured here and nowhere
//! asserted.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use cairn_core::mapio::load_map;
use cairn_core::{Cell, Grid, GridGeometry};
use cairn_coverage::{Method, Planner};
use cairn_lockstep::world::{World, WorldConfig};
use serde::Serialize;

/// The shipped maps: id, path under the maps folder, cell size for files without one.
pub const MAPS: [(&str, &str, Option<f64>); 22] = [
    (
        "A1 sandbox",
        "navigation2/nav2_bringup/maps/tb3_sandbox.yaml",
        None,
    ),
    ("A2 depot", "navigation2/nav2_bringup/maps/depot.yaml", None),
    (
        "A3 warehouse",
        "navigation2/nav2_bringup/maps/warehouse.yaml",
        None,
    ),
    (
        "A4 house",
        "aws-robomaker-small-house-world/maps/turtlebot3_waffle_pi/map.yaml",
        None,
    ),
    (
        "A5 aws warehouse",
        "aws-robomaker-small-warehouse-world/maps/002/map.yaml",
        None,
    ),
    (
        "A6 willow",
        "navigation_tutorials/navigation_stage/stage_config/maps/willow-full-0.05.pgm",
        Some(0.05),
    ),
    (
        "A7 lse arena",
        "navigation_tutorials/roomba_stage/maps/lse_arena.yaml",
        None,
    ),
    (
        "A8 stata",
        "f1tenth_gym/gym/f110_gym/envs/maps/stata_basement.yaml",
        None,
    ),
    ("A9 levine", "f1tenth_simulator/maps/levinelobby.yaml", None),
    ("A10 office", "turtlebot3/maps/map_office_raw.yaml", None),
    ("A11 den520d", "pibt2_movingai/map/den520d.map", None),
    ("A12 lak303d", "pibt2_movingai/map/lak303d.map", None),
    ("A13 ht_chantry", "pibt2_movingai/map/ht_chantry.map", None),
    ("A14 AR0603SR", "pibt2_movingai/map/AR0603SR.map", None),
    (
        "A15 mapf warehouse",
        "pibt2_movingai/map/warehouse-20-40-10-2-2.map",
        None,
    ),
    ("A16 Paris", "pibt2_movingai/map/Paris_1_256.map", None),
    ("A17 Boston", "pibt2_movingai/map/Boston_0_256.map", None),
    ("A18 room-64", "pibt2_movingai/map/room-64-64-8.map", None),
    (
        "A19 maze-128",
        "pibt2_movingai/map/maze-128-128-2.map",
        None,
    ),
    (
        "A20 random-64",
        "pibt2_movingai/map/random-64-64-20.map",
        None,
    ),
    ("D1 maze-49-x4", "derived/maze-49-x4.yaml", None),
    ("D2 rooms-16", "derived/rooms-16-doors-1.map", None),
];

/// Tool widths of the table, metres.
pub const WIDTHS: [f64; 2] = [0.3, 0.6];

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Map id.
    pub map: String,
    /// Tool width, metres.
    pub width: f64,
    /// Planner name.
    pub method: &'static str,
    /// Tool-reachable area, m².
    pub area_m2: f64,
    /// Swept fraction of it.
    pub swept: f64,
    /// Length over area / W.
    pub length_ratio: f64,
    /// Turns.
    pub turns: usize,
    /// Wall-clock seconds to prepare the map and plan one robot.
    pub plan_s: f64,
    /// Boustrophedon only: the four-robot makespan over single length / 4.
    pub makespan_ratio_4: Option<f64>,
}

/// Resamples `grid` by nearest neighbour to `side` cells on its longer side, padding the
/// shorter one with unknown cells to a square (the 2000 × 2000 timing case).
pub fn resample_square(grid: &Grid<Cell>, side: u32) -> Grid<Cell> {
    let g = grid.geometry();
    let f = f64::from(side) / f64::from(g.width.max(g.height));
    let res = g.resolution / f;
    let geo = GridGeometry::new(side, side, res, g.origin);
    let mut out = Grid::filled(geo, Cell::Unknown);
    for y in 0..side {
        for x in 0..side {
            let sx = (f64::from(x) / f) as i64;
            let sy = (f64::from(y) / f) as i64;
            if let (Some(c), Some(o)) = (grid.get(sx, sy), out.get_mut(i64::from(x), i64::from(y)))
            {
                *o = *c;
            }
        }
    }
    out
}

fn starts(grid: &Grid<Cell>, robots: usize) -> anyhow::Result<Vec<[f64; 2]>> {
    let world = World::new(
        grid.clone(),
        WorldConfig {
            robots,
            seed: 1,
            ..Default::default()
        },
    )
    .context("placing the robots")?;
    (0..robots)
        .map(|i| Ok(world.true_pose(i)?.position()))
        .collect()
}

/// Benches one map; `Ok(false)` when four robots cannot even be placed on it (a map whose
/// passages are narrower than the robot).
fn bench_map(name: &str, grid: &Grid<Cell>, rows: &mut Vec<Row>) -> anyhow::Result<bool> {
    let wc = WorldConfig::default();
    let Ok(four) = starts(grid, 4) else {
        return Ok(false);
    };
    for width in WIDTHS {
        let cfg = super::plan_config(width, &wc);
        for method in Method::ALL {
            let t = Instant::now();
            // The world places robots by its own footprint test; the planner keeps the wider
            // clearance the agents prefer, and on a map of passages barely wider than the robot
            // a start can have no free cell near it.
            let Ok(planner) = Planner::new(grid, cfg.clone(), &four[..1]) else {
                return Ok(false);
            };
            let plan = planner.plan(method)?;
            let plan_s = t.elapsed().as_secs_f64();
            let m = planner.metrics(&[&plan.single.points]);
            let makespan_ratio_4 = if method == Method::Boustrophedon {
                let fleet = Planner::new(grid, cfg.clone(), &four)?;
                let p4 = fleet.plan(method)?;
                Some(super::ratio(&p4, 4))
            } else {
                None
            };
            rows.push(Row {
                map: name.to_owned(),
                width,
                method: method.name(),
                area_m2: m.tool_area_m2,
                swept: m.swept_fraction,
                length_ratio: m.length_ratio,
                turns: m.turns,
                plan_s,
                makespan_ratio_4,
            });
        }
    }
    Ok(true)
}

/// The table as markdown.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| map | W (m) | method | area (m²) | swept | length / (area/W) | turns | plan (s) | N=4 makespan / (single/4) |\n|---|---:|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.0} | {:.2} % | {:.3} | {} | {:.3} | {} |\n",
            r.map,
            r.width,
            r.method,
            r.area_m2,
            100.0 * r.swept,
            r.length_ratio,
            r.turns,
            r.plan_s,
            r.makespan_ratio_4
                .map_or(String::new(), |x| format!("{x:.3}"))
        ));
    }
    s
}

/// Runs the bench over `maps_dir`, writes `out/bench.md` and `out/bench.json`, returns the
/// table.
pub fn run(maps_dir: &Path, out: &Path, only: Option<&str>) -> anyhow::Result<String> {
    std::fs::create_dir_all(out).with_context(|| format!("creating --out {}", out.display()))?;
    cairn_core::fsio::probe_dir(out)
        .with_context(|| format!("--out {} is not a writable directory", out.display()))?;
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for (name, file, res) in MAPS {
        if only.is_some_and(|o| !name.contains(o)) {
            continue;
        }
        let map = load_map(&maps_dir.join(file), res)?;
        if !bench_map(name, &map.grid, &mut rows).with_context(|| format!("map {name}"))? {
            skipped.push(name);
        }
        eprintln!("{name} done");
    }
    // The timing case: Willow Garage resampled to 2000 × 2000 cells.
    if only.is_none_or(|o| "2000".contains(o)) {
        let (_, file, res) = MAPS[5];
        let map = load_map(&maps_dir.join(file), res)?;
        let big = resample_square(&map.grid, 2000);
        bench_map("A6 willow at 2000×2000", &big, &mut rows)?;
    }
    let mut md = table(&rows);
    if !skipped.is_empty() {
        md.push_str(&format!(
            "\nNot planned: {} (the world cannot place four robots of radius 0.2 m there, or the first start has no cell with the planner's clearance near it: the passages are barely as wide as the robot).\n",
            skipped.join(", ")
        ));
    }
    cairn_core::fsio::write_atomic(&out.join("bench.md"), md.as_bytes())?;
    cairn_core::fsio::write_atomic(&out.join("bench.json"), &serde_json::to_vec_pretty(&rows)?)?;
    Ok(md)
}
