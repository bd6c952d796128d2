//! The fastest any fleet could observe the world: a lower bound on t50/t90/t99 that no
//! strategy can beat, for judging how close a strategy comes to the optimum.
//!
//! A cell is observed once some robot's laser passes over it. A robot that starts at `s` and
//! never drives faster than `v` cannot stand at `p` before `d(s, p) / v`, where `d` is the length
//! of the shortest collision-free path of its centre; and from `p` it can observe at most the
//! cells in line of sight within the laser's range. So cell `c` cannot be observed before
//! `min { d(S, p) : c visible from p } / v`, whatever the strategy, the number of robots or the
//! coordination. The bound drops everything that makes real runs slower: turning, accelerating,
//! avoiding each other, not knowing where the unexplored space is, and the fact that each robot
//! is in one place at a time (it is the bound of an unlimited fleet leaving from the start
//! positions).
//!
//! It is computed on the grid: `d` by Dijkstra over cell centres whose footprint is free
//! (8-connected, no corner cutting; the positions the coverage denominator counts as
//! reachable), visibility by casting as many rays per turn as the laser has beams (at least
//! 360), through the same exact cell traversal as the world laser, from the first cell reached
//! in each block of about 10 cm (every cell on grids of 10 cm or coarser). It is therefore a
//! lower bound only to within the grid's discretisation — a position is up to a block's diagonal
//! from where a robot could first stand, an 8-connected path can be up to 8 % longer than a
//! straight one where it runs at an angle that is not a multiple of 45°, and rays 1° apart can
//! miss a cell at long range that a neighbouring position then sees — not an exact one. The
//! lockstep tests check it against real runs (`t99 ≥ t99_bound`).
//!
//! Cost: one Dijkstra over the grid and a few hundred rays per block until 99 % is visible,
//! about 0.6 s for the 500 × 500 house at 5 cm and 0.05 s for the maze.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::TAU;

use cairn_core::Grid;

use super::vehicle::Blocked;

/// Lower bounds on the times to observe 50, 90 and 99 % of the reachable cells, sim seconds;
/// `None` where that fraction is not visible from anywhere reachable.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CoverageBound {
    /// 50 %.
    pub t50: Option<f64>,
    /// 90 %.
    pub t90: Option<f64>,
    /// 99 %.
    pub t99: Option<f64>,
}

/// Geometry of the bound: robot footprint, laser range and the number of rays per turn.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sight {
    /// Footprint radius, metres.
    pub radius: f64,
    /// How far a robot centre sees, metres (laser range plus the mount's offset).
    pub range: f64,
    /// Rays per full turn.
    pub rays: usize,
}

/// A heap entry: distance (metres) and cell, smallest distance first, ties by cell index.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry(f64, u32);

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The path lengths (metres) after which 50, 90 and 99 % of the `reachable` cells can have been
/// seen by robots leaving from `starts` (world metres); see the module docs.
pub(crate) fn sight_distances(
    blocked: &Blocked,
    sight: Sight,
    starts: &[[f64; 2]],
    reachable: &Grid<bool>,
) -> [Option<f64>; 3] {
    let g = *blocked.geometry();
    let total = reachable.data().iter().filter(|&&r| r).count();
    if total == 0 || reachable.geometry() != &g {
        return [None; 3];
    }
    const FRACTIONS: [f64; 3] = [0.5, 0.9, 0.99];
    let needed = FRACTIONS.map(|f| ((f * total as f64).ceil() as usize).max(1));
    let (w, h) = (i64::from(g.width), i64::from(g.height));
    let legal: Vec<bool> = (0..g.len())
        .map(|i| {
            let (x, y) = g.coords(i);
            let c = g.cell_center(i64::from(x), i64::from(y));
            !blocked.disc_hits(c[0], c[1], sight.radius)
        })
        .collect();
    let directions: Vec<(f64, f64)> = (0..sight.rays)
        .map(|k| (TAU * k as f64 / sight.rays as f64).sin_cos())
        .map(|(s, c)| (c, s))
        .collect();
    // One byte per cell for the ray loop: blocked, reachable, seen.
    const BLOCKED: u8 = 1;
    const REACHABLE: u8 = 2;
    const SEEN: u8 = 4;
    let mut state: Vec<u8> = (0..g.len())
        .map(|i| u8::from(blocked.cell(i)) * BLOCKED + u8::from(reachable.data()[i]) * REACHABLE)
        .collect();
    // Looking around from every cell of a fine grid costs seconds and adds nothing the bound's
    // discretisation does not already blur: one look per block of about 10 cm, from the
    // block's first cell reached (the earliest, so the bound stays on the low side).
    let stride = ((0.1 / g.resolution).floor() as i64).max(1);
    let blocks_w = (w + stride - 1) / stride;
    let mut looked = vec![false; (blocks_w * ((h + stride - 1) / stride)) as usize];
    let res = g.resolution;
    let diagonal = res * std::f64::consts::SQRT_2;
    let mut dist = vec![f64::INFINITY; g.len()];
    let mut heap = BinaryHeap::new();
    for s in starts {
        // A robot's cell, or where its centre is legal but the cell's centre is not (a fixed
        // pose close to a wall), the legal cells around it.
        let (x, y) = g.world_to_cell(s[0], s[1]);
        let own = g.index(x, y).filter(|&i| legal[i]);
        let around = (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (x + dx, y + dy)));
        for i in own
            .into_iter()
            .chain(around.filter_map(|(x, y)| g.index(x, y).filter(|&i| legal[i] && own.is_none())))
        {
            if dist[i] > 0.0 {
                dist[i] = 0.0;
                heap.push(Entry(0.0, i as u32));
            }
        }
    }
    let reach = sight.range / res;
    let mut count = 0usize;
    let mut out = [None; 3];
    let mut next = 0usize;
    while let Some(Entry(d, i)) = heap.pop() {
        let i = i as usize;
        if d > dist[i] {
            continue;
        }
        // `d` is final: look around from here (once per block) before going on.
        let (x, y) = g.coords(i);
        let (x, y) = (i64::from(x), i64::from(y));
        let block = ((y / stride) * blocks_w + x / stride) as usize;
        if !looked[block] {
            looked[block] = true;
            let from = [x as f64 + 0.5, y as f64 + 0.5];
            for &(dx, dy) in &directions {
                let to = [from[0] + dx * reach, from[1] + dy * reach];
                cairn_core::raycast::traverse(from, to, |cx, cy| {
                    if !(0..w).contains(&cx) || !(0..h).contains(&cy) {
                        return false;
                    }
                    let c = &mut state[(cy * w + cx) as usize];
                    if *c & (SEEN | REACHABLE) == REACHABLE {
                        count += 1;
                        while next < 3 && count >= needed[next] {
                            out[next] = Some(d);
                            next += 1;
                        }
                    }
                    *c |= SEEN;
                    *c & BLOCKED == 0
                });
            }
            if next == 3 {
                break;
            }
        }
        for (nx, ny) in [
            (x + 1, y),
            (x - 1, y),
            (x, y + 1),
            (x, y - 1),
            (x + 1, y + 1),
            (x + 1, y - 1),
            (x - 1, y + 1),
            (x - 1, y - 1),
        ] {
            if !(0..w).contains(&nx) || !(0..h).contains(&ny) {
                continue;
            }
            let j = (ny * w + nx) as usize;
            if !legal[j] {
                continue;
            }
            let step = if nx != x && ny != y {
                // No corner cutting: both cells beside the diagonal must be legal too.
                if !legal[(y * w + nx) as usize] || !legal[(ny * w + x) as usize] {
                    continue;
                }
                diagonal
            } else {
                res
            };
            let nd = d + step;
            if nd < dist[j] {
                dist[j] = nd;
                heap.push(Entry(nd, j as u32));
            }
        }
    }
    out
}
