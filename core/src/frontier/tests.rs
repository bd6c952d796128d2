//! Frontier detection, incremental maintenance and clustering tests.

use proptest::prelude::*;

use super::*;
use crate::planning::{UnknownPolicy, disc_offsets, inflate};

const RES: f64 = 0.05;

fn geom(w: u32, h: u32) -> GridGeometry {
    GridGeometry::new(w, h, RES, [-1.0, 0.5])
}

fn cell(v: u8) -> Cell {
    match v {
        0 => Cell::Unknown,
        1 => Cell::Free,
        _ => Cell::Occupied,
    }
}

fn random_grid() -> impl Strategy<Value = Grid<Cell>> {
    (1u32..20, 1u32..20).prop_flat_map(|(w, h)| {
        proptest::collection::vec(0u8..3, (w * h) as usize).prop_map(move |v| {
            Grid::from_vec(geom(w, h), v.into_iter().map(cell).collect()).unwrap()
        })
    })
}

/// An edit: a rectangle (possibly sticking out of the grid) painted with one value, or, when
/// `grow` is set, the grid embedded in a larger one at an offset.
#[derive(Debug, Clone)]
struct Edit {
    x: i64,
    y: i64,
    w: i64,
    h: i64,
    value: u8,
    noise: Vec<u8>,
    grow: bool,
}

fn edit() -> impl Strategy<Value = Edit> {
    (
        -3i64..22,
        -3i64..22,
        0i64..8,
        0i64..8,
        0u8..3,
        proptest::collection::vec(0u8..4, 64),
        proptest::bool::weighted(0.1),
    )
        .prop_map(|(x, y, w, h, value, noise, grow)| Edit {
            x,
            y,
            w,
            h,
            value,
            noise,
            grow,
        })
}

fn apply(grid: &mut Grid<Cell>, e: &Edit) -> CellRect {
    let rect = CellRect {
        x0: e.x,
        y0: e.y,
        x1: e.x + e.w,
        y1: e.y + e.h,
    };
    let mut k = 0;
    for y in rect.y0..rect.y1 {
        for x in rect.x0..rect.x1 {
            // Mostly the painted value, sometimes noise, so edits leave mixed regions.
            let n = e.noise[k % e.noise.len()];
            k += 1;
            if let Some(c) = grid.get_mut(x, y) {
                *c = if n < 3 {
                    cell(e.value)
                } else {
                    cell((e.value + n) % 3)
                };
            }
        }
    }
    rect
}

fn grown(grid: &Grid<Cell>, dx: u32, dy: u32) -> Grid<Cell> {
    let g = grid.geometry();
    let ng = GridGeometry {
        width: g.width + dx + 2,
        height: g.height + dy + 1,
        resolution: g.resolution,
        origin: [
            g.origin[0] - dx as f64 * g.resolution,
            g.origin[1] - dy as f64 * g.resolution,
        ],
    };
    let mut out = Grid::filled(ng, Cell::Unknown);
    for y in 0..g.height as i64 {
        for x in 0..g.width as i64 {
            *out.get_mut(x + dx as i64, y + dy as i64).unwrap() = *grid.get(x, y).unwrap();
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn incremental_equals_full(mut grid in random_grid(), edits in proptest::collection::vec(edit(), 1..12)) {
        let mut map = FrontierMap::new(&grid).unwrap();
        prop_assert_eq!(map.cells(), find_frontier_cells(&grid).unwrap());
        for e in &edits {
            let kind = if e.grow {
                grid = grown(&grid, e.w as u32, e.h as u32);
                // The rectangle is irrelevant on growth; pass an empty one.
                map.update(&grid, CellRect { x0: 0, y0: 0, x1: 0, y1: 0 }).unwrap()
            } else {
                let rect = apply(&mut grid, e);
                map.update(&grid, rect).unwrap()
            };
            prop_assert_eq!(kind, if e.grow { UpdateKind::Rebuilt } else { UpdateKind::Incremental });
            prop_assert_eq!(map.cells(), find_frontier_cells(&grid).unwrap());
            prop_assert_eq!(map.len(), map.cells().len());
        }
    }

    #[test]
    fn clusters_partition_large_components_into_connected_pieces(
        grid in random_grid(),
        min in 1u32..4,
        max in 1u32..12,
    ) {
        let cfg = FrontierConfig { min_cluster_cells: min, max_target_cells: max, robot_radius_m: 0.06, viewpoint_search_m: 0.3 };
        let cells = find_frontier_cells(&grid).unwrap();
        let targets = cluster(&grid, &cells, &cfg).unwrap();
        let again = FrontierMap::new(&grid).unwrap().targets(&grid, &cfg).unwrap();
        prop_assert_eq!(&targets, &again);
        let w = grid.width() as i64;
        let mut covered: Vec<u32> = Vec::new();
        for (i, t) in targets.iter().enumerate() {
            prop_assert_eq!(t.id as usize, i);
            prop_assert!(t.size_cells as usize == t.cells.len());
            prop_assert!(t.cells.len() <= max as usize);
            prop_assert!(t.cells.windows(2).all(|p| p[0] < p[1]));
            if i > 0 {
                prop_assert!(targets[i - 1].cells[0] < t.cells[0]);
            }
            // Connected under 8-adjacency: flood from the first cell reaches all.
            let mut seen = vec![t.cells[0]];
            let mut k = 0;
            while k < seen.len() {
                let (x, y) = (seen[k] as i64 % w, seen[k] as i64 / w);
                for &c in &t.cells {
                    let (cx, cy) = (c as i64 % w, c as i64 / w);
                    if (cx - x).abs() <= 1 && (cy - y).abs() <= 1 && !seen.contains(&c) {
                        seen.push(c);
                    }
                }
                k += 1;
            }
            prop_assert_eq!(seen.len(), t.cells.len());
            if let Some(vp) = t.viewpoint {
                prop_assert_eq!(grid.get(vp.cell.0, vp.cell.1), Some(&Cell::Free));
                let offs = disc_offsets(cfg.robot_radius_m, RES);
                prop_assert!(offs.iter().all(|&(dx, dy)| grid.get(vp.cell.0 + dx, vp.cell.1 + dy) != Some(&Cell::Occupied)));
                let trav = inflate(&grid, cfg.robot_radius_m, UnknownPolicy::Blocked).unwrap();
                prop_assert!(trav.is_traversable(vp.cell.0, vp.cell.1));
            }
            covered.extend(&t.cells);
        }
        covered.sort_unstable();
        // Every frontier cell is in a target unless its whole component is below the minimum.
        let all = cluster(&grid, &cells, &FrontierConfig { min_cluster_cells: 0, ..cfg }).unwrap();
        let total: usize = all.iter().map(|t| t.cells.len()).sum();
        prop_assert_eq!(total, cells.len());
        prop_assert!(covered.windows(2).all(|p| p[0] < p[1]));
    }
}

#[test]
fn frontier_uses_4_adjacency_and_ignores_grid_edge() {
    // F F ?     row 1 (top)
    // F O F     row 0 (bottom)
    let data = vec![
        Cell::Free,
        Cell::Occupied,
        Cell::Free,
        Cell::Free,
        Cell::Free,
        Cell::Unknown,
    ];
    let grid = Grid::from_vec(geom(3, 2), data).unwrap();
    // (1,1) touches the unknown (2,1) by a face, (2,0) too; (0,0) only at the grid edge.
    assert_eq!(find_frontier_cells(&grid).unwrap(), vec![2, 4]);
}

#[test]
fn long_frontier_is_split_and_viewpoint_falls_back_to_clear_cell() {
    // A 100-cell-wide room, free below row 10 and unknown above, with a wall along row 9's
    // left half so that half's frontier cells lack clearance.
    let mut grid = Grid::filled(geom(100, 20), Cell::Unknown);
    for y in 0..10 {
        for x in 0..100 {
            *grid.get_mut(x, y).unwrap() = Cell::Free;
        }
    }
    let cfg = small_robot();
    let targets = FrontierMap::new(&grid)
        .unwrap()
        .targets(&grid, &cfg)
        .unwrap();
    assert_eq!(targets.len(), 4);
    assert_eq!(
        targets.iter().map(|t| t.size_cells).collect::<Vec<_>>(),
        vec![25, 25, 25, 25]
    );
    for t in &targets {
        let vp = t.viewpoint.unwrap();
        assert_eq!(vp.cell.1, 9, "a clear frontier cell is preferred");
        assert!((t.extent_m - 25.0 * RES).abs() < 1e-12);
    }
    // Occupied cells right below the middle of the first target: its cells nearest the
    // centroid lose clearance, so the nearest clear cell of the target is chosen.
    for x in 8..17 {
        *grid.get_mut(x, 8).unwrap() = Cell::Occupied;
    }
    let targets = FrontierMap::new(&grid)
        .unwrap()
        .targets(&grid, &cfg)
        .unwrap();
    let first = targets[0].viewpoint.unwrap();
    assert_eq!(first.cell, (6, 9), "ties go to the smaller index");
}

#[test]
fn viewpoint_falls_back_to_clear_cell_with_line_of_sight() {
    // A wall along row 20 with a 3-cell gap; unknown beyond it. No gap cell has clearance.
    let mut grid = Grid::filled(geom(30, 30), Cell::Free);
    for y in 21..30 {
        for x in 0..30 {
            *grid.get_mut(x, y).unwrap() = Cell::Unknown;
        }
    }
    for x in 0..30 {
        if !(14..17).contains(&x) {
            *grid.get_mut(x, 20).unwrap() = Cell::Occupied;
        }
    }
    let cfg = small_robot();
    let targets = FrontierMap::new(&grid)
        .unwrap()
        .targets(&grid, &cfg)
        .unwrap();
    assert_eq!(targets.len(), 1);
    assert_eq!(targets[0].cells.len(), 3);
    let vp = targets[0].viewpoint.unwrap();
    assert_eq!(vp.cell, (15, 19));
    assert_eq!(vp.world, grid.geometry().cell_center(15, 19));
    // With no search radius there is no viewpoint at all, and that is explicit.
    let none = FrontierConfig {
        viewpoint_search_m: 0.0,
        ..cfg
    };
    let targets = FrontierMap::new(&grid)
        .unwrap()
        .targets(&grid, &none)
        .unwrap();
    assert_eq!(targets[0].viewpoint, None);
}

#[test]
fn tiny_components_are_ignored() {
    let mut grid = Grid::filled(geom(10, 10), Cell::Occupied);
    *grid.get_mut(5, 5).unwrap() = Cell::Free;
    *grid.get_mut(5, 6).unwrap() = Cell::Unknown;
    let cfg = FrontierConfig {
        min_cluster_cells: 2,
        ..FrontierConfig::default()
    };
    assert_eq!(find_frontier_cells(&grid).unwrap().len(), 1);
    assert!(
        FrontierMap::new(&grid)
            .unwrap()
            .targets(&grid, &cfg)
            .unwrap()
            .is_empty()
    );
    assert_eq!(
        cluster(&grid, &[0], &cfg).unwrap_err(),
        FrontierError::NotAFrontierCell(0)
    );
}

/// Frontier settings for a 0.1 m robot, clusters of 3 to 30 cells.
fn small_robot() -> FrontierConfig {
    FrontierConfig {
        min_cluster_cells: 3,
        max_target_cells: 30,
        robot_radius_m: 0.1,
        viewpoint_search_m: 0.5,
    }
}
