//! Property tests of the whole planner on random maps: the decomposition partitions the
//! reachable space, plans stay on the inflated map's free cells, the fleet's pieces cover the
//! single plan, runs are deterministic.
#![allow(clippy::unwrap_used)]

use cairn_core::planning::segment_clear;
use cairn_core::{Cell, Grid, GridGeometry};
use cairn_coverage::bcd::{chains, decompose, join, merge_islands};
use cairn_coverage::region::{Axis, Frame};
use cairn_coverage::{CoverConfig, Method, Planner};
use proptest::prelude::*;

/// A walled `w × h` map at 0.05 m with rectangular obstacles `(x, y, w, h)` in cells.
fn map(w: u32, h: u32, rects: &[(u32, u32, u32, u32)]) -> Grid<Cell> {
    let g = GridGeometry::new(w, h, 0.05, [-1.0, 2.0]);
    let mut grid = Grid::filled(g, Cell::Free);
    for x in 0..w {
        *grid.get_mut(i64::from(x), 0).unwrap() = Cell::Occupied;
        *grid.get_mut(i64::from(x), i64::from(h - 1)).unwrap() = Cell::Occupied;
    }
    for y in 0..h {
        *grid.get_mut(0, i64::from(y)).unwrap() = Cell::Occupied;
        *grid.get_mut(i64::from(w - 1), i64::from(y)).unwrap() = Cell::Occupied;
    }
    for &(x, y, rw, rh) in rects {
        for yy in y..(y + rh).min(h) {
            for xx in x..(x + rw).min(w) {
                *grid.get_mut(i64::from(xx), i64::from(yy)).unwrap() = Cell::Occupied;
            }
        }
    }
    grid
}

fn config() -> CoverConfig {
    CoverConfig {
        tool_width: 0.2,
        robot_radius: 0.07,
        clearance: 0.0,
        ..Default::default()
    }
}

fn rects() -> impl Strategy<Value = Vec<(u32, u32, u32, u32)>> {
    proptest::collection::vec((2u32..45, 2u32..35, 1u32..8, 1u32..8), 0..7)
}

/// Some free start cell of the planner's region, world metres.
fn start_of(grid: &Grid<Cell>) -> Option<[f64; 2]> {
    cairn_coverage::region::largest_region_start(grid, config().inflation(0.05)).ok()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    /// Every reachable cell lies in exactly one decomposition cell and every cell's segments
    /// are reachable; the same for the merged cells and for the chains swept in one go, in
    /// both orientations.
    #[test]
    fn the_cells_partition_the_reachable_space(rs in rects()) {
        let grid = map(50, 40, &rs);
        let start = start_of(&grid).expect("seven small obstacles leave room to drive");
        let planner = Planner::new(&grid, config(), &[start]).unwrap();
        let r = planner.region();
        for axis in [Axis::X, Axis::Y] {
            let f = Frame::new(axis, &r.trav, &r.reachable, &r.tool_area).unwrap();
            let d = decompose(&f);
            let merged = merge_islands(&d, 8);
            let units: Vec<_> = chains(&merged, d.vertices.len())
                .iter()
                .map(|c| join(&merged, c))
                .collect();
            let simple: Vec<Vec<(i64, i64, i64)>> = d.cells.iter().map(|c| {
                c.segs.iter().enumerate().map(|(i, s)| (c.x0 + i as i64, s.0, s.1)).collect()
            }).collect();
            let from = |cells: &[cairn_coverage::bcd::SweepCell]| -> Vec<Vec<(i64, i64, i64)>> {
                cells.iter().map(|c| c.cols.iter().enumerate().flat_map(|(i, col)| {
                    col.iter().map(move |s| (c.x0 + i as i64, s.0, s.1))
                }).collect()).collect()
            };
            for parts in [simple, from(&merged), from(&units)] {
                let mut count = vec![0u32; (f.width * f.height) as usize];
                for part in &parts {
                    for &(x, lo, hi) in part {
                        for y in lo..=hi {
                            prop_assert!(f.is_legal(x, y), "({x}, {y}) not reachable");
                            count[(y * f.width + x) as usize] += 1;
                        }
                    }
                }
                for (i, &c) in count.iter().enumerate() {
                    prop_assert_eq!(c, u32::from(f.legal[i]), "cell {} in {} parts", i, c);
                }
            }
        }
    }

    /// Every segment of every plan (single and per robot, every method) runs over free
    /// cells of the inflated map only.
    #[test]
    fn plans_never_cross_blocked_cells(rs in rects(), robots in 1usize..4) {
        let grid = map(50, 40, &rs);
        let start = start_of(&grid).expect("seven small obstacles leave room to drive");
        let starts = vec![start; robots];
        let planner = Planner::new(&grid, config(), &starts).unwrap();
        let trav = &planner.region().trav;
        let g = *grid.geometry();
        for method in Method::ALL {
            let plan = planner.plan(method).unwrap();
            let paths = std::iter::once(&plan.single).chain(&plan.robots);
            for p in paths {
                for w in p.points.windows(2) {
                    let a = g.world_to_cell(w[0][0], w[0][1]);
                    let b = g.world_to_cell(w[1][0], w[1][1]);
                    prop_assert!(segment_clear(trav, a, b), "{method:?}: {a:?} -> {b:?}");
                }
            }
        }
    }

    /// The fleet's pieces together hold every sweeping segment of the single-robot plan, and
    /// planning twice gives the same plan.
    #[test]
    fn the_pieces_cover_the_single_plan_and_runs_repeat(rs in rects(), robots in 2usize..5) {
        let grid = map(50, 40, &rs);
        let start = start_of(&grid).expect("seven small obstacles leave room to drive");
        let starts = vec![start; robots];
        let planner = Planner::new(&grid, config(), &starts).unwrap();
        let plan = planner.plan(Method::Boustrophedon).unwrap();
        prop_assert_eq!(&plan, &planner.plan(Method::Boustrophedon).unwrap());
        prop_assert_eq!(plan.robots.len(), robots);
        // What the single plan's sweeping segments alone pass over (its transits sweep too,
        // and splitting drops the transit at the pieces' ends).
        let sweeps: Vec<[[f64; 2]; 2]> = plan.single.points.windows(2).zip(&plan.single.sweep)
            .filter(|(_, s)| **s).map(|(w, _)| [w[0], w[1]]).collect();
        let sweeps: Vec<&[[f64; 2]]> = sweeps.iter().map(|s| s.as_slice()).collect();
        let single = planner.metrics(&sweeps);
        let fleet: Vec<&[[f64; 2]]> = plan.robots.iter().map(|r| r.points.as_slice()).collect();
        let pieces = planner.metrics(&fleet);
        prop_assert!(pieces.swept_fraction + 1e-9 >= single.swept_fraction,
            "{} < {}", pieces.swept_fraction, single.swept_fraction);
        // No robot's plan is longer than the single plan plus its approach.
        let far = plan.single.length_m + 2.0 * 0.05 * (50.0f64).hypot(40.0);
        prop_assert!(plan.makespan_m() <= far);
    }
}

#[test]
fn an_empty_room_is_swept_almost_exactly_once() {
    let grid = map(80, 60, &[]);
    let planner = Planner::new(&grid, config(), &[[-0.5, 2.5]]).unwrap();
    for method in [Method::Boustrophedon, Method::Lawnmower] {
        let plan = planner.plan(method).unwrap();
        let m = planner.metrics(&[&plan.single.points]);
        assert!(m.swept_fraction > 0.99, "{method:?} {m:?}");
        assert!(m.length_ratio < 1.15, "{method:?} {m:?}");
    }
    // Spanning-tree coverage sweeps each block's sub-cells once: no redundancy at all.
    let stc = planner.plan(Method::SpanningTree).unwrap();
    let m = planner.metrics(&[&stc.single.points]);
    assert!(m.redundancy < 0.01, "{m:?}");
}

#[test]
fn four_robots_share_a_room_evenly() {
    let grid = map(120, 80, &[(30, 20, 10, 30), (70, 40, 20, 6)]);
    let s = [[0.0, 3.0], [0.2, 3.0], [0.0, 3.2], [0.2, 3.2]];
    let planner = Planner::new(&grid, config(), &s).unwrap();
    let plan = planner.plan(Method::Boustrophedon).unwrap();
    let share = plan.single.length_m / 4.0;
    assert!(
        plan.makespan_m() < 1.3 * share,
        "{} vs {share}",
        plan.makespan_m()
    );
    let fleet: Vec<&[[f64; 2]]> = plan.robots.iter().map(|r| r.points.as_slice()).collect();
    assert!(planner.metrics(&fleet).swept_fraction > 0.97);
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let grid = map(30, 30, &[]);
    let bad = CoverConfig {
        tool_width: 0.0,
        ..config()
    };
    assert!(Planner::new(&grid, bad, &[[0.0, 3.0]]).is_err());
    assert!(Planner::new(&grid, config(), &[]).is_err());
    assert!(Planner::new(&grid, config(), &[[100.0, 100.0]]).is_err());
    assert!(Planner::new(&grid, config(), &[[f64::NAN, 3.0]]).is_err());
    let walls = Grid::filled(*grid.geometry(), Cell::Occupied);
    assert!(Planner::new(&walls, config(), &[[-0.5, 2.5]]).is_err());
}
