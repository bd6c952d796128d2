//! Clustering frontier cells into targets, splitting large clusters and choosing viewpoints.

use std::cmp::Ordering;
use std::collections::VecDeque;

use super::{
    BitGrid, FrontierConfig, FrontierError, Target, Viewpoint, check_size, is_frontier_at,
};
use crate::grid::{Cell, Grid};
use crate::planning::{MOVES, disc_offsets};
use crate::raycast::traverse;

/// Clusters frontier cells (ascending indices, as from [`super::find_frontier_cells`]) into
/// targets, sorted by their smallest cell index and numbered in that order.
///
/// Components are 8-connected. A component of `n > max_target_cells` cells is cut into
/// `k = ⌈n / max⌉` pieces of at most `⌈n / k⌉` cells: each piece is a breadth-first chunk grown
/// from the smallest remaining cell, so every piece is connected. Pieces are kept whatever their
/// size; `min_cluster_cells` applies to whole components.
///
/// The viewpoint is the target's cell nearest its centroid that has clearance (no occupied cell
/// within `robot_radius_m`, the disc [`crate::planning::inflate`] uses, so a viewpoint is
/// traversable under [`crate::planning::UnknownPolicy::Blocked`] or `Penalty`); a frontier cell
/// sees unknown space through its own face. Failing that, the nearest free cell with clearance
/// within `viewpoint_search_m` of the centroid that has a line of sight through free cells to
/// the target's cell nearest the centroid. Ties go to the smaller index.
pub fn cluster(
    grid: &Grid<Cell>,
    cells: &[u32],
    config: &FrontierConfig,
) -> Result<Vec<Target>, FrontierError> {
    check_size(grid.geometry())?;
    let n = grid.geometry().len();
    let mut bits = BitGrid::new(n);
    let (w, h) = (grid.width() as usize, grid.height() as usize);
    for &c in cells {
        let i = c as usize;
        if i >= n || !is_frontier_at(grid.data(), w, h, i % w, i / w) {
            return Err(FrontierError::NotAFrontierCell(c));
        }
        bits.set(c as usize, true);
    }
    let mut sorted = cells.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    cluster_bits(grid, &bits, &sorted, config)
}

/// [`cluster`] on a bit set of frontier cells and its ascending list.
pub(super) fn cluster_bits(
    grid: &Grid<Cell>,
    bits: &BitGrid,
    sorted: &[u32],
    config: &FrontierConfig,
) -> Result<Vec<Target>, FrontierError> {
    config.validate()?;
    let g = grid.geometry();
    let (w, h) = (g.width as i64, g.height as i64);
    let mut visited = BitGrid::new(g.len());
    let mut taken = BitGrid::new(g.len());
    let mut queue = VecDeque::new();
    let mut component = Vec::new();
    let mut pieces: Vec<Vec<u32>> = Vec::new();
    let neighbours = |i: u32| {
        let (x, y) = ((i as i64) % w, (i as i64) / w);
        MOVES.into_iter().filter_map(move |(dx, dy)| {
            let (nx, ny) = (x + dx, y + dy);
            (nx >= 0 && ny >= 0 && nx < w && ny < h).then_some((ny * w + nx) as u32)
        })
    };
    for &seed in sorted {
        if visited.get(seed as usize) {
            continue;
        }
        component.clear();
        visited.set(seed as usize, true);
        queue.push_back(seed);
        while let Some(c) = queue.pop_front() {
            component.push(c);
            for nb in neighbours(c) {
                if bits.get(nb as usize) && !visited.get(nb as usize) {
                    visited.set(nb as usize, true);
                    queue.push_back(nb);
                }
            }
        }
        if component.len() < config.min_cluster_cells as usize {
            continue;
        }
        let max = config.max_target_cells as usize;
        if component.len() <= max {
            let mut piece = component.clone();
            piece.sort_unstable();
            pieces.push(piece);
            continue;
        }
        let k = component.len().div_ceil(max);
        let chunk = component.len().div_ceil(k);
        component.sort_unstable();
        let mut next = 0;
        loop {
            while next < component.len() && taken.get(component[next] as usize) {
                next += 1;
            }
            let Some(&start) = component.get(next) else {
                break;
            };
            let mut piece = Vec::with_capacity(chunk);
            taken.set(start as usize, true);
            queue.clear();
            queue.push_back(start);
            while let Some(c) = queue.pop_front() {
                piece.push(c);
                for nb in neighbours(c) {
                    if piece.len() + queue.len() >= chunk {
                        break;
                    }
                    if bits.get(nb as usize) && !taken.get(nb as usize) {
                        taken.set(nb as usize, true);
                        queue.push_back(nb);
                    }
                }
            }
            piece.sort_unstable();
            pieces.push(piece);
        }
    }
    pieces.sort_unstable_by_key(|p| p[0]);
    let clearance = disc_offsets(config.robot_radius_m, g.resolution);
    // Neighbouring targets search overlapping discs for viewpoints: each cell's clearance is
    // decided once per call.
    let mut clear = ClearanceMemo {
        known: vec![0; g.len()],
        offsets: &clearance,
    };
    let mut targets = Vec::with_capacity(pieces.len());
    for (id, cells) in pieces.into_iter().enumerate() {
        targets.push(make_target(grid, id as u32, cells, &mut clear, config));
    }
    Ok(targets)
}

/// Whether a cell is free with no occupied cell within the robot's disc, remembered per cell
/// (0 = not decided yet, 1 = clear, 2 = not clear).
struct ClearanceMemo<'a> {
    known: Vec<u8>,
    offsets: &'a [(i64, i64)],
}

impl ClearanceMemo<'_> {
    fn is_clear(&mut self, grid: &Grid<Cell>, x: i64, y: i64) -> bool {
        let Some(i) = grid.geometry().index(x, y) else {
            return false;
        };
        match self.known[i] {
            1 => true,
            2 => false,
            _ => {
                let clear = grid.get(x, y) == Some(&Cell::Free)
                    && self
                        .offsets
                        .iter()
                        .all(|&(dx, dy)| grid.get(x + dx, y + dy) != Some(&Cell::Occupied));
                self.known[i] = if clear { 1 } else { 2 };
                clear
            }
        }
    }
}

/// A viewpoint candidate ordered by squared distance to the centroid, then by cell index.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate(f64, u32);

impl Eq for Candidate {}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}

fn make_target(
    grid: &Grid<Cell>,
    id: u32,
    cells: Vec<u32>,
    clear: &mut ClearanceMemo<'_>,
    config: &FrontierConfig,
) -> Target {
    let g = grid.geometry();
    let w = g.width as i64;
    let xy = |i: u32| ((i as i64) % w, (i as i64) / w);
    let (mut sx, mut sy) = (0.0, 0.0);
    let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
    for &c in &cells {
        let (x, y) = xy(c);
        sx += x as f64;
        sy += y as f64;
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    let n = cells.len() as f64;
    // Centroid in continuous cell coordinates (cell centres at +0.5).
    let (cx, cy) = (sx / n + 0.5, sy / n + 0.5);
    let centroid = [
        g.origin[0] + cx * g.resolution,
        g.origin[1] + cy * g.resolution,
    ];
    let d2 = |x: i64, y: i64| {
        let dx = x as f64 + 0.5 - cx;
        let dy = y as f64 + 0.5 - cy;
        dx * dx + dy * dy
    };
    let mut by_distance: Vec<(f64, u32)> = cells
        .iter()
        .map(|&c| {
            let (x, y) = xy(c);
            (d2(x, y), c)
        })
        .collect();
    by_distance.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut chosen = by_distance
        .iter()
        .map(|&(_, c)| xy(c))
        .find(|&(x, y)| clear.is_clear(grid, x, y));
    if chosen.is_none() {
        let anchor = xy(by_distance[0].1);
        let r = config.viewpoint_search_m / g.resolution;
        let (ccx, ccy) = (cx.floor() as i64, cy.floor() as i64);
        // Only free cells can qualify, nearest first, and the first few usually do: the disc
        // is searched in rings of doubling radius, each sorted, rather than sorted whole.
        let mut candidates: Vec<Candidate> = Vec::new();
        // Squared distances in (inner2, outer²]; the first ring starts below 0, at the centre.
        let (mut inner2, mut outer) = (-1.0f64, r.min(4.0));
        'rings: loop {
            let ro = outer.ceil() as i64;
            candidates.clear();
            for y in (ccy - ro).max(0)..=(ccy + ro).min(g.height as i64 - 1) {
                for x in (ccx - ro).max(0)..=(ccx + ro).min(w - 1) {
                    let d = d2(x, y);
                    if d > inner2 && d <= outer * outer && grid.get(x, y) == Some(&Cell::Free) {
                        candidates.push(Candidate(d, (y * w + x) as u32));
                    }
                }
            }
            candidates.sort_unstable();
            for &Candidate(_, c) in &candidates {
                let (x, y) = xy(c);
                if clear.is_clear(grid, x, y)
                    && traverse(
                        [x as f64 + 0.5, y as f64 + 0.5],
                        [anchor.0 as f64 + 0.5, anchor.1 as f64 + 0.5],
                        |tx, ty| grid.get(tx, ty) == Some(&Cell::Free),
                    )
                {
                    chosen = Some((x, y));
                    break 'rings;
                }
            }
            if outer >= r {
                break;
            }
            (inner2, outer) = (outer * outer, (2.0 * outer).min(r));
        }
    }
    Target {
        id,
        size_cells: cells.len() as u32,
        extent_m: ((x1 - x0).max(y1 - y0) + 1) as f64 * g.resolution,
        centroid,
        viewpoint: chosen.map(|(x, y)| Viewpoint {
            cell: (x, y),
            world: g.cell_center(x, y),
        }),
        cells,
    }
}
