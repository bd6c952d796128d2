//! Point-to-point A* with the octile heuristic, advancing in bounded steps.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::{MOVES, Path, PlanningError, Traversability, octile};

const NO_PARENT: u8 = u8::MAX;

/// Where a bounded A* search stands after a call to [`AStar::step`].
#[derive(Debug, Clone, PartialEq)]
pub enum AStarStatus {
    /// The budget ran out; call `step` again to continue.
    Incomplete,
    /// Every cell reachable from the start was expanded without reaching the goal.
    Impossible,
    /// The least-cost path.
    Solved(Path),
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    index: u32,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // BinaryHeap is a max-heap: smallest f first, then the deepest (largest g, which heads
        // straight for the goal on ties), then the smallest index so the order is total.
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(other.index.cmp(&self.index))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// An A* search from a start cell to a goal cell of one traversability map.
///
/// The heuristic is the octile distance times the resolution, a lower bound because every move
/// costs at least its length (penalty factors are at least 1), and consistent, so each cell is
/// expanded at most once. Stale heap entries are skipped instead of decreasing keys.
#[derive(Debug)]
pub struct AStar {
    start: (i64, i64),
    goal: (i64, i64),
    goal_index: usize,
    g: Vec<f64>,
    parents: Vec<u8>,
    closed: Vec<bool>,
    open: BinaryHeap<Open>,
    expanded: usize,
    finished: Option<AStarStatus>,
}

impl AStar {
    /// Prepares a search. The start must be traversable; a blocked or outside goal is reported
    /// as [`AStarStatus::Impossible`] by the first `step`.
    pub fn new(
        trav: &Traversability,
        start: (i64, i64),
        goal: (i64, i64),
    ) -> Result<Self, PlanningError> {
        trav.check_start(start)?;
        let g = trav.geometry();
        let n = trav.raw().len();
        let s = trav.padded(start.0, start.1);
        let mut costs = vec![f64::INFINITY; n];
        costs[s] = 0.0;
        let mut open = BinaryHeap::new();
        let h = octile(start, goal) * g.resolution;
        open.push(Open {
            f: h,
            g: 0.0,
            index: s as u32,
        });
        let finished = (!trav.is_traversable(goal.0, goal.1)).then_some(AStarStatus::Impossible);
        let goal_index = if g.contains(goal.0, goal.1) {
            trav.padded(goal.0, goal.1)
        } else {
            usize::MAX
        };
        Ok(Self {
            start,
            goal,
            goal_index,
            g: costs,
            parents: vec![NO_PARENT; n],
            closed: vec![false; n],
            open,
            expanded: 0,
            finished,
        })
    }

    /// Cells expanded so far.
    pub fn expanded(&self) -> usize {
        self.expanded
    }

    /// Expands at most `budget` cells. `trav` must be the map the search started on.
    pub fn step(
        &mut self,
        trav: &Traversability,
        budget: usize,
    ) -> Result<AStarStatus, PlanningError> {
        if trav.raw().len() != self.g.len() {
            return Err(PlanningError::GeometryMismatch);
        }
        if let Some(done) = &self.finished {
            return Ok(done.clone());
        }
        let res = trav.geometry().resolution;
        let stride = trav.stride() as isize;
        let cls = trav.raw();
        let factors = trav.factors();
        let offsets: [isize; 8] = MOVES.map(|(dx, dy)| dx as isize + dy as isize * stride);
        let mut done = 0usize;
        while done < budget {
            let Some(Open { g, index, .. }) = self.open.pop() else {
                self.finished = Some(AStarStatus::Impossible);
                return Ok(AStarStatus::Impossible);
            };
            let i = index as usize;
            if self.closed[i] || g > self.g[i] {
                continue;
            }
            self.closed[i] = true;
            done += 1;
            self.expanded += 1;
            if i == self.goal_index {
                let path = self.extract(trav);
                let status = AStarStatus::Solved(path);
                self.finished = Some(status.clone());
                return Ok(status);
            }
            for k in 0..8 {
                let n = (i as isize + offsets[k]) as usize;
                let c = cls[n];
                if c == 0 || self.closed[n] {
                    continue;
                }
                let (dx, dy) = MOVES[k];
                let length = if k >= 4 {
                    let side_x = (i as isize + dx as isize) as usize;
                    let side_y = (i as isize + dy as isize * stride) as usize;
                    if cls[side_x] == 0 || cls[side_y] == 0 {
                        continue;
                    }
                    res * std::f64::consts::SQRT_2
                } else {
                    res
                };
                let ng = g + length * factors[c as usize];
                if ng < self.g[n] {
                    self.g[n] = ng;
                    self.parents[n] = k as u8;
                    let cell = trav.unpad(n);
                    let h = octile(cell, self.goal) * res;
                    self.open.push(Open {
                        f: ng + h,
                        g: ng,
                        index: n as u32,
                    });
                }
            }
        }
        Ok(AStarStatus::Incomplete)
    }

    fn extract(&self, trav: &Traversability) -> Path {
        let mut cells = vec![self.goal];
        let mut cur = self.goal;
        while cur != self.start {
            let i = trav.padded(cur.0, cur.1);
            let Some(&(dx, dy)) = MOVES.get(self.parents[i] as usize) else {
                break; // unreachable: every closed cell but the start has a parent
            };
            cur = (cur.0 - dx, cur.1 - dy);
            cells.push(cur);
        }
        cells.reverse();
        Path {
            cells,
            cost: self.g[self.goal_index],
        }
    }
}

/// Runs A* to completion: the least-cost path from `start` to `goal`, or `None` when the goal
/// is unreachable.
pub fn astar(
    trav: &Traversability,
    start: (i64, i64),
    goal: (i64, i64),
) -> Result<Option<Path>, PlanningError> {
    let mut search = AStar::new(trav, start, goal)?;
    loop {
        match search.step(trav, usize::MAX)? {
            AStarStatus::Incomplete => {}
            AStarStatus::Impossible => return Ok(None),
            AStarStatus::Solved(p) => return Ok(Some(p)),
        }
    }
}
