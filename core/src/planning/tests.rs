//! Property tests of the planners against obviously-correct references.

use proptest::prelude::*;

use super::*;
use crate::grid::{Cell, Grid, GridGeometry};

const RES: f64 = 0.1;
const PENALTY: f64 = 3.0;

fn geom(w: u32, h: u32) -> GridGeometry {
    GridGeometry::new(w, h, RES, [1.0, -2.0])
}

/// Random passages: mostly free, some blocked, some penalised.
fn passages() -> impl Strategy<Value = (Grid<Passage>, usize)> {
    (1u32..9, 1u32..9).prop_flat_map(|(w, h)| {
        let n = (w * h) as usize;
        (
            proptest::collection::vec(
                prop_oneof![6 => Just(Passage::Free), 3 => Just(Passage::Blocked), 1 => Just(Passage::Penalised)],
                n,
            ),
            0..n,
        )
            .prop_map(move |(v, s)| (Grid::from_vec(geom(w, h), v).unwrap(), s))
    })
}

/// Free/occupied only, for path-length checks (no penalties).
fn free_grid() -> impl Strategy<Value = (Grid<Passage>, usize)> {
    (2u32..12, 2u32..12).prop_flat_map(|(w, h)| {
        let n = (w * h) as usize;
        (
            proptest::collection::vec(
                prop_oneof![7 => Just(Passage::Free), 3 => Just(Passage::Blocked)],
                n,
            ),
            0..n,
        )
            .prop_map(move |(v, s)| (Grid::from_vec(geom(w, h), v).unwrap(), s))
    })
}

/// First traversable cell at or after index `s` (wrapping), if any.
fn start_cell(t: &Traversability, s: usize) -> Option<(i64, i64)> {
    let g = *t.geometry();
    (0..g.len())
        .map(|k| g.coords((s + k) % g.len()))
        .map(|(x, y)| (x as i64, y as i64))
        .find(|&(x, y)| t.is_traversable(x, y))
}

fn step_cost(t: &Traversability, a: (i64, i64), b: (i64, i64)) -> f64 {
    let len = if a.0 != b.0 && a.1 != b.1 {
        std::f64::consts::SQRT_2
    } else {
        1.0
    };
    len * RES * t.factor(b.0, b.1).unwrap()
}

/// Textbook O(V²) Dijkstra over all cells using only the public move rule.
fn reference(t: &Traversability, start: (i64, i64)) -> Vec<f64> {
    let g = *t.geometry();
    let n = g.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    dist[g.index(start.0, start.1).unwrap()] = 0.0;
    while let Some(u) = (0..n)
        .filter(|&i| !done[i] && dist[i].is_finite())
        .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
    {
        done[u] = true;
        let (ux, uy) = g.coords(u);
        let a = (ux as i64, uy as i64);
        for (dx, dy) in MOVES {
            let b = (a.0 + dx, a.1 + dy);
            if t.move_allowed(a, b) {
                let v = g.index(b.0, b.1).unwrap();
                dist[v] = dist[v].min(dist[u] + step_cost(t, a, b));
            }
        }
    }
    dist
}

fn check_path(t: &Traversability, path: &Path, start: (i64, i64), goal: (i64, i64)) {
    assert_eq!(path.cells.first(), Some(&start));
    assert_eq!(path.cells.last(), Some(&goal));
    let mut sum = 0.0;
    for w in path.cells.windows(2) {
        assert!(t.move_allowed(w[0], w[1]), "illegal move {:?}", w);
        sum += step_cost(t, w[0], w[1]);
    }
    assert!(
        (sum - path.cost).abs() < 1e-9,
        "sum {sum} vs cost {}",
        path.cost
    );
}

/// Independent collision check: sample the segment densely and test each sample's cell.
fn sampled_clear(t: &Traversability, a: (i64, i64), b: (i64, i64)) -> bool {
    let (ax, ay) = (a.0 as f64 + 0.5, a.1 as f64 + 0.5);
    let (bx, by) = (b.0 as f64 + 0.5, b.1 as f64 + 0.5);
    let steps = 200;
    (0..=steps).all(|k| {
        let s = k as f64 / steps as f64;
        let (x, y) = (ax + s * (bx - ax), ay + s * (by - ay));
        t.is_traversable(x.floor() as i64, y.floor() as i64)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn field_equals_reference_dijkstra((grid, s) in passages()) {
        let t = Traversability::from_passages(&grid, PENALTY).unwrap();
        let Some(start) = start_cell(&t, s) else { return Ok(()); };
        let field = CostField::compute(&t, start).unwrap();
        let want = reference(&t, start);
        let g = *t.geometry();
        for (i, &w) in want.iter().enumerate() {
            let (x, y) = g.coords(i);
            let got = field.cost(x as i64, y as i64);
            if w.is_finite() {
                prop_assert!((got - w).abs() < 1e-9, "cell {:?}: {} vs {}", (x, y), got, w);
            } else {
                prop_assert!(got == f64::INFINITY);
            }
        }
    }

    #[test]
    fn costs_never_beat_octile_and_paths_match_field((grid, s) in passages()) {
        let t = Traversability::from_passages(&grid, PENALTY).unwrap();
        let Some(start) = start_cell(&t, s) else { return Ok(()); };
        let field = CostField::compute(&t, start).unwrap();
        let g = *t.geometry();
        for i in 0..g.len() {
            let (x, y) = g.coords(i);
            let goal = (x as i64, y as i64);
            let c = field.cost(goal.0, goal.1);
            prop_assert!(c >= octile(start, goal) * RES - 1e-9);
            match field.path_to(goal) {
                Some(p) => {
                    prop_assert!(c.is_finite());
                    check_path(&t, &p, start, goal);
                }
                None => prop_assert!(c == f64::INFINITY),
            }
        }
    }

    #[test]
    fn astar_matches_field_at_any_budget((grid, s) in passages(), goal_i in 0usize..81, budget in 1usize..5) {
        let t = Traversability::from_passages(&grid, PENALTY).unwrap();
        let Some(start) = start_cell(&t, s) else { return Ok(()); };
        let g = *t.geometry();
        let (gx, gy) = g.coords(goal_i % g.len());
        let goal = (gx as i64, gy as i64);
        let field = CostField::compute(&t, start).unwrap();
        let mut search = AStar::new(&t, start, goal).unwrap();
        let status = loop {
            match search.step(&t, budget).unwrap() {
                AStarStatus::Incomplete => {}
                done => break done,
            }
        };
        let want = field.cost(goal.0, goal.1);
        match status {
            AStarStatus::Solved(p) => {
                prop_assert!((p.cost - want).abs() < 1e-9, "{} vs {}", p.cost, want);
                check_path(&t, &p, start, goal);
            }
            AStarStatus::Impossible => prop_assert!(want == f64::INFINITY),
            AStarStatus::Incomplete => unreachable!(),
        }
        let once = astar(&t, start, goal).unwrap().map_or(f64::INFINITY, |p| p.cost);
        prop_assert!(once == want || (once - want).abs() < 1e-9);
    }

    #[test]
    fn stepped_field_equals_full((grid, s) in passages(), budget in 1usize..7) {
        let t = Traversability::from_passages(&grid, PENALTY).unwrap();
        let Some(start) = start_cell(&t, s) else { return Ok(()); };
        let full = CostField::compute(&t, start).unwrap();
        let mut search = FieldSearch::new(&t, start).unwrap();
        while !search.step(&t, budget).unwrap() {}
        let stepped = search.into_field();
        let g = *t.geometry();
        for i in 0..g.len() {
            let (x, y) = g.coords(i);
            prop_assert_eq!(full.cost(x as i64, y as i64).to_bits(), stepped.cost(x as i64, y as i64).to_bits());
        }
    }

    #[test]
    fn free_paths_have_field_length_and_smooth_shorter((grid, s) in free_grid(), goal_i in 0usize..144) {
        let t = Traversability::from_passages(&grid, PENALTY).unwrap();
        let Some(start) = start_cell(&t, s) else { return Ok(()); };
        let g = *t.geometry();
        let (gx, gy) = g.coords(goal_i % g.len());
        let goal = (gx as i64, gy as i64);
        let field = CostField::compute(&t, start).unwrap();
        let Some(path) = field.path_to(goal) else { return Ok(()); };
        let raw = path_length(&path.cells, RES);
        prop_assert!((raw - path.cost).abs() < 1e-9);
        let smooth = smooth_path(&t, &path.cells);
        prop_assert_eq!(smooth.first(), path.cells.first());
        prop_assert_eq!(smooth.last(), path.cells.last());
        prop_assert!(path_length(&smooth, RES) <= raw + 1e-9);
        for w in smooth.windows(2) {
            prop_assert!(sampled_clear(&t, w[0], w[1]), "segment {:?} collides", w);
        }
    }
}

#[test]
fn straight_corridor_smooths_to_one_segment() {
    let grid = Grid::filled(geom(10, 3), Cell::Free);
    let t = inflate(&grid, 0.0, UnknownPolicy::Blocked).unwrap();
    let field = CostField::compute(&t, (0, 0)).unwrap();
    let p = field.path_to((9, 2)).unwrap();
    assert!((p.cost - (7.0 + 2.0 * std::f64::consts::SQRT_2) * RES).abs() < 1e-9);
    assert_eq!(smooth_path(&t, &p.cells), vec![(0, 0), (9, 2)]);
}

#[test]
fn wall_blocks_and_start_errors_are_explicit() {
    // A wall across the middle column with no gap.
    let mut grid = Grid::filled(geom(5, 4), Cell::Free);
    for y in 0..4 {
        *grid.get_mut(2, y).unwrap() = Cell::Occupied;
    }
    let t = inflate(&grid, 0.0, UnknownPolicy::Blocked).unwrap();
    let field = CostField::compute(&t, (0, 0)).unwrap();
    assert_eq!(field.cost(4, 3), f64::INFINITY);
    assert_eq!(field.path_to((4, 3)), None);
    assert_eq!(astar(&t, (0, 0), (4, 3)).unwrap(), None);
    assert_eq!(
        CostField::compute(&t, (2, 1)).unwrap_err(),
        PlanningError::StartBlocked { x: 2, y: 1 }
    );
    assert!(matches!(
        CostField::compute(&t, (7, 1)),
        Err(PlanningError::OutsideGrid { .. })
    ));
}

#[test]
fn penalty_policy_prefers_known_space() {
    // Row 1 is unknown; going through it is shorter but costs 3× per cell.
    let mut grid = Grid::filled(geom(6, 3), Cell::Free);
    for x in 1..5 {
        *grid.get_mut(x, 1).unwrap() = Cell::Unknown;
    }
    let t = inflate(&grid, 0.0, UnknownPolicy::Penalty(PENALTY)).unwrap();
    let field = CostField::compute(&t, (0, 1)).unwrap();
    let p = field.path_to((5, 1)).unwrap();
    assert!(p.cells.iter().all(|&(x, y)| !(1..5).contains(&x) || y != 1));
    let blocked = inflate(&grid, 0.0, UnknownPolicy::Blocked).unwrap();
    assert!(!blocked.is_traversable(2, 1));
}
