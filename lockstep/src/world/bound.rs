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
//! It is computed on the grid: `d` by the planner's Dijkstra ([`CostField`]) over cell centres
//! whose footprint is free (8-connected, no corner cutting; the positions the coverage denominator counts as
//! reachable), visibility by casting as many rays per turn as the laser has beams (at least
//! 360), through the same exact cell traversal as the world laser, from the first cell reached
//! in each block of about 10 cm (every cell on grids of 10 cm or coarser). It is therefore a
//! lower bound only to within the grid's discretisation — a position is up to a block's diagonal
//! from where a robot could first stand, an 8-connected path can be up to 8 % longer than a
//! straight one where it runs at an angle that is not a multiple of 45°, and rays 1° apart can
//! miss a cell at long range that a neighbouring position then sees — not an exact one. The
//! lockstep tests check it against real runs (`t99 ≥ t99_bound`).
//!
//! Cost: one Dijkstra over the grid per robot and a few hundred rays per block until 99 % is
//! visible, about 0.7 s for the 500 × 500 house at 5 cm with 4 robots and 0.25 s for the maze.

use std::f64::consts::TAU;

use cairn_core::Grid;
use cairn_core::planning::{CostField, Passage, Traversability};

use super::start::legal_centre;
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
            legal_centre(blocked, sight.radius, i64::from(x), i64::from(y))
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
    // Shortest paths: the planner's Dijkstra (8-connected, no corner cutting) on the legal
    // centres, from every robot's cell, or where its centre is legal but the cell's centre is
    // not (a fixed pose close to a wall) from the legal cells around it.
    let passages = Grid::from_vec(
        g,
        legal
            .iter()
            .map(|&l| if l { Passage::Free } else { Passage::Blocked })
            .collect(),
    );
    let Some(trav) = passages.and_then(|p| Traversability::from_passages(&p, 1.0).ok()) else {
        return [None; 3];
    };
    let mut dist = vec![f64::INFINITY; g.len()];
    for s in starts {
        let (x, y) = g.world_to_cell(s[0], s[1]);
        let own = g.index(x, y).filter(|&i| legal[i]).map(|_| (x, y));
        let around = (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (x + dx, y + dy)));
        let cells: Vec<(i64, i64)> = match own {
            Some(c) => vec![c],
            None => around
                .filter(|&(x, y)| g.index(x, y).is_some_and(|i| legal[i]))
                .collect(),
        };
        for c in cells {
            let Ok(field) = CostField::compute(&trav, c) else {
                continue;
            };
            for (i, d) in dist.iter_mut().enumerate() {
                let (x, y) = g.coords(i);
                *d = d.min(field.cost(i64::from(x), i64::from(y)));
            }
        }
    }
    // Nearest first (ties by cell index): each cell's first look is from its nearest place.
    let mut order: Vec<u32> = (0..g.len() as u32)
        .filter(|&i| dist[i as usize].is_finite())
        .collect();
    order.sort_by(|&a, &b| {
        dist[a as usize]
            .total_cmp(&dist[b as usize])
            .then(a.cmp(&b))
    });
    let reach = sight.range / g.resolution;
    let mut count = 0usize;
    let mut out = [None; 3];
    let mut next = 0usize;
    for i in order {
        let d = dist[i as usize];
        // Look around from here, once per block.
        let (x, y) = g.coords(i as usize);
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
    }
    out
}
