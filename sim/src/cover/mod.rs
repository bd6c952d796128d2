//! `cairn-sim cover`: plan coverage of a map for a fleet, drive the fleet along the plans in
//! the lockstep world, and report (`cover.json`, `cover.md`, PNGs); `--bench` instead plans
//! every shipped map with every method and prints a table.

pub mod bench;
pub mod plot;

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use cairn_core::mapio::load_map;
use cairn_coverage::{CoverConfig, CoveragePlan, Method, Metrics, Planner};
use cairn_lockstep::cover::{DriveConfig, Driven, drive};
use cairn_lockstep::world::{World, WorldConfig};
use serde::Serialize;

/// One `cover` run.
#[derive(Debug, Clone)]
pub struct CoverRun {
    /// The map file.
    pub map: PathBuf,
    /// Cell size for files without one, metres.
    pub resolution: Option<f64>,
    /// Tool width, metres.
    pub tool_width: f64,
    /// Robots.
    pub robots: usize,
    /// Root seed of the world (start placement, odometry).
    pub seed: u64,
    /// Planner.
    pub method: Method,
    /// Output folder.
    pub out: PathBuf,
    /// The command line, for the report.
    pub command: String,
}

/// One robot in `cover.json`.
#[derive(Debug, Serialize)]
struct RobotOut {
    id: usize,
    start: [f64; 2],
    planned_length_m: f64,
    driven_length_m: f64,
    finish_s: Option<f64>,
    skipped_legs: usize,
    envelope_interventions: u64,
    collisions: u64,
    planned: Vec<[f64; 2]>,
    driven: Vec<[f64; 2]>,
}

/// `cover.json`.
#[derive(Debug, Serialize)]
struct Report {
    command: String,
    map: String,
    resolution_m: f64,
    tool_width_m: f64,
    robots: usize,
    seed: u64,
    method: &'static str,
    axis: cairn_coverage::Axis,
    /// Wall-clock seconds to prepare the map and plan (the only wall-clock figure here).
    planning_wall_s: f64,
    /// Reeb graph: vertices, odd-degree vertices, duplicated edges; decomposition cells.
    graph: [usize; 3],
    cells: usize,
    single_length_m: f64,
    single: Metrics,
    planned: Metrics,
    makespan_m: f64,
    /// Makespan over (single-robot length / robots).
    makespan_ratio: f64,
    driven: Metrics,
    /// Simulated seconds until the last robot finished (or the time limit).
    makespan_s: f64,
    sim_s: f64,
    collisions: u64,
    per_robot: Vec<RobotOut>,
}

/// What a run produced, for the caller's summary line.
#[derive(Debug, Clone, Copy)]
pub struct Outcome {
    /// The driven fleet's figures.
    pub driven: Metrics,
    /// The plan's figures.
    pub planned: Metrics,
    /// Makespan over single length / robots.
    pub makespan_ratio: f64,
    /// Simulated seconds until the last robot finished.
    pub makespan_s: f64,
}

/// Plans `run`, drives it and writes the report.
pub fn run(run: &CoverRun) -> anyhow::Result<Outcome> {
    anyhow::ensure!(run.robots >= 1, "--robots must be at least 1");
    std::fs::create_dir_all(&run.out)
        .with_context(|| format!("creating --out {}", run.out.display()))?;
    cairn_core::fsio::probe_dir(&run.out)
        .with_context(|| format!("--out {} is not a writable directory", run.out.display()))?;
    let map = load_map(&run.map, run.resolution)?;
    let wc = WorldConfig {
        robots: run.robots,
        seed: run.seed,
        ..Default::default()
    };
    let mut world = World::new(map.grid.clone(), wc.clone()).context("placing the robots")?;
    let starts: Vec<[f64; 2]> = (0..run.robots)
        .map(|i| world.true_pose(i).map(|p| p.position()))
        .collect::<Result<_, _>>()?;
    let cfg = plan_config(run.tool_width, &wc);
    let t0 = Instant::now();
    let planner = Planner::new(&map.grid, cfg, &starts)?;
    let plan = planner.plan(run.method)?;
    let planning_wall_s = t0.elapsed().as_secs_f64();
    let single = planner.metrics(&[&plan.single.points]);
    let planned_paths: Vec<&[[f64; 2]]> = plan.robots.iter().map(|r| r.points.as_slice()).collect();
    let planned = planner.metrics(&planned_paths);
    let plans: Vec<Vec<[f64; 2]>> = plan.robots.iter().map(|r| r.points.clone()).collect();
    let mut motion = DriveConfig::default().motion;
    // Pure pursuit cuts corners by up to its lookahead, and lanes are a tool width apart: look
    // no further ahead than that (the agents' 0.5 m at most).
    motion.lookahead = run.tool_width.clamp(0.2, motion.lookahead);
    let dc = DriveConfig {
        motion,
        robot_radius: wc.vehicle.radius,
        // Three times the longest plan at the follower's speed, and a minute: a limit only a
        // fleet stuck for good reaches.
        max_time: 60.0 + 3.0 * plan.makespan_m() / DriveConfig::default().motion.max_v,
        ..Default::default()
    };
    let driven = drive(&mut world, &map.grid, &plans, &dc)?;
    let driven_paths: Vec<&[[f64; 2]]> = driven.paths.iter().map(Vec::as_slice).collect();
    let driven_m = planner.metrics(&driven_paths);
    let makespan_ratio = ratio(&plan, run.robots);
    let makespan_s = driven
        .finish_s
        .iter()
        .map(|f| f.unwrap_or(driven.sim_s))
        .fold(0.0, f64::max);
    let report = Report {
        command: run.command.clone(),
        map: run.map.display().to_string(),
        resolution_m: map.grid.resolution(),
        tool_width_m: run.tool_width,
        robots: run.robots,
        seed: run.seed,
        method: run.method.name(),
        axis: plan.axis,
        planning_wall_s,
        graph: plan.graph,
        cells: plan.cells.len(),
        single_length_m: plan.single.length_m,
        single,
        planned,
        makespan_m: plan.makespan_m(),
        makespan_ratio,
        driven: driven_m,
        makespan_s,
        sim_s: driven.sim_s,
        collisions: driven.collisions.iter().sum(),
        per_robot: per_robot(&plan, &driven, &starts),
    };
    let json = serde_json::to_vec_pretty(&report).context("encoding cover.json")?;
    cairn_core::fsio::write_atomic(&run.out.join("cover.json"), &json)
        .context("writing cover.json")?;
    write_pictures(run, &map.grid, &planner, &plan, &driven)?;
    let md = markdown(&report, run.method == Method::Boustrophedon);
    cairn_core::fsio::write_atomic(&run.out.join("cover.md"), md.as_bytes())
        .context("writing cover.md")?;
    Ok(Outcome {
        driven: driven_m,
        planned,
        makespan_ratio,
        makespan_s,
    })
}

/// The planner's settings for a world: its vehicle's radius, and the clearance the agents'
/// planner prefers (`inflation_margin`, 0.05 m), above the 0.035 m their safety envelope
/// insists on, so that pure pursuit's small deviations from a path along a wall do not run
/// into the envelope (with 0.035 m, robots stood stopped beside walls for minutes).
pub fn plan_config(tool_width: f64, wc: &WorldConfig) -> CoverConfig {
    CoverConfig {
        tool_width,
        robot_radius: wc.vehicle.radius,
        clearance: wc
            .clearance
            .max(cairn_agent::logic::AgentConfig::default().inflation_margin),
        ..Default::default()
    }
}

/// Makespan over (single-robot length / robots).
pub fn ratio(plan: &CoveragePlan, robots: usize) -> f64 {
    let share = plan.single.length_m / robots as f64;
    if share > 0.0 {
        plan.makespan_m() / share
    } else {
        0.0
    }
}

fn per_robot(plan: &CoveragePlan, driven: &Driven, starts: &[[f64; 2]]) -> Vec<RobotOut> {
    plan.robots
        .iter()
        .enumerate()
        .map(|(i, r)| RobotOut {
            id: i,
            start: starts[i],
            planned_length_m: r.length_m,
            driven_length_m: cairn_coverage::metrics::length(&driven.paths[i]),
            finish_s: driven.finish_s[i],
            skipped_legs: driven.skipped_legs[i],
            envelope_interventions: driven.envelope_interventions[i],
            collisions: driven.collisions[i],
            planned: r.points.clone(),
            driven: driven.paths[i].clone(),
        })
        .collect()
}

fn write_pictures(
    run: &CoverRun,
    map: &cairn_core::Grid<cairn_core::Cell>,
    planner: &Planner,
    plan: &CoveragePlan,
    driven: &Driven,
) -> anyhow::Result<()> {
    let out = |f: &str| run.out.join(f);
    if !plan.cells.is_empty() {
        plot::cells(map, plan, &out("cells.png"))?;
    }
    plot::tour(map, plan, &out("tour.png"))?;
    let planned: Vec<&[[f64; 2]]> = plan.robots.iter().map(|r| r.points.as_slice()).collect();
    let dp: Vec<&[[f64; 2]]> = driven.paths.iter().map(Vec::as_slice).collect();
    plot::paths(map, &planned, &dp, &out("paths.png"))?;
    let area = &planner.region().tool_area;
    let counts = cairn_coverage::metrics::passes(area.geometry(), &dp, run.tool_width);
    plot::passes(map, area, &counts, &out("passes.png"))?;
    Ok(())
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

fn markdown(r: &Report, bcd: bool) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "# Coverage: {} robots, tool {} m, {}\n\nMap `{}` ({} m per cell), seed {}, sweep axis {:?}. Command: `{}`\n\n",
        r.robots, r.tool_width_m, r.method, r.map, r.resolution_m, r.seed, r.axis, r.command
    ));
    if bcd {
        s.push_str(&format!(
            "Decomposition: {} cells; Reeb graph: {} vertices, {} of odd degree, {} edges duplicated by the matching.\n\n",
            r.cells, r.graph[0], r.graph[1], r.graph[2]
        ));
    }
    s.push_str("| | swept | length (m) | length / (area / W) | swept twice | turns |\n|---|---:|---:|---:|---:|---:|\n");
    for (name, m) in [
        ("single-robot plan", &r.single),
        ("fleet plan", &r.planned),
        ("fleet driven", &r.driven),
    ] {
        s.push_str(&format!(
            "| {name} | {} | {:.1} | {:.3} | {} | {} |\n",
            pct(m.swept_fraction),
            m.length_m,
            m.length_ratio,
            pct(m.redundancy),
            m.turns
        ));
    }
    s.push_str(&format!(
        "\nTool-reachable area {:.1} m². Planning took {:.3} s (wall clock). Planned makespan {:.1} m = {:.3} × (single length / {}). Driven: last robot done after {:.1} s simulated, {} collisions.\n\n",
        r.single.tool_area_m2, r.planning_wall_s, r.makespan_m, r.makespan_ratio, r.robots, r.makespan_s, r.collisions
    ));
    s.push_str("| robot | planned (m) | driven (m) | finished (s) | legs skipped | envelope interventions | collisions |\n|---:|---:|---:|---:|---:|---:|---:|\n");
    for p in &r.per_robot {
        s.push_str(&format!(
            "| {} | {:.1} | {:.1} | {} | {} | {} | {} |\n",
            p.id,
            p.planned_length_m,
            p.driven_length_m,
            p.finish_s.map_or("no".to_owned(), |t| format!("{t:.1}")),
            p.skipped_legs,
            p.envelope_interventions,
            p.collisions
        ));
    }
    if bcd {
        s.push_str("\n## Cells\n\n![cells](cells.png)\n");
    }
    s.push_str("\n## Single-robot tour (blue → red; grey: transit)\n\n![tour](tour.png)\n");
    s.push_str("\n## Paths (light: planned, dark: driven)\n\n![paths](paths.png)\n");
    s.push_str("\n## Driven passes (red: missed, green: once, blue: twice or more)\n\n![passes](passes.png)\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_map_is_planned_driven_and_reported() {
        let dir = std::env::temp_dir().join(format!("cairn-cover-{}", std::process::id()));
        let map = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../maps/navigation_tutorials/roomba_stage/maps/lse_arena.yaml");
        let o = run(&CoverRun {
            map,
            resolution: None,
            tool_width: 0.3,
            robots: 2,
            seed: 1,
            method: Method::Boustrophedon,
            out: dir.clone(),
            command: "test".into(),
        })
        .unwrap();
        assert!(o.planned.swept_fraction > 0.95, "{o:?}");
        // The follower rounds the U-turns, so the driven sweep is somewhat below the plan's.
        assert!(o.driven.swept_fraction > 0.8, "{o:?}");
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("cover.json")).unwrap()).unwrap();
        assert_eq!(v["tool_width_m"], 0.3);
        let robots = v["per_robot"].as_array().unwrap();
        assert_eq!(robots.len(), 2);
        for r in robots {
            assert!(r["planned"].as_array().unwrap().len() >= 2);
            assert!(r["driven"].as_array().unwrap().len() >= 2);
            assert!(r["finish_s"].as_f64().is_some(), "{r}");
        }
        for f in [
            "cover.md",
            "cells.png",
            "tour.png",
            "paths.png",
            "passes.png",
        ] {
            assert!(dir.join(f).is_file(), "{f}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
