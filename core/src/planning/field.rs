//! One-to-all cost fields by Dijkstra, advancing in bounded steps.

use super::bucket::BucketQueue;
use super::{MOVES, Path, PlanningError, Traversability};
use crate::grid::GridGeometry;

const NO_PARENT: u8 = u8::MAX;

/// Costs from one start cell to every cell of a traversability map, by Dijkstra over a
/// bucket queue one cheapest move wide (exact, see the queue's notes).
///
/// `cost(x, y)` is the least path cost in metres (times penalty factors where the path crosses
/// penalised cells), `f64::INFINITY` when the cell is unreachable or outside the grid.
#[derive(Clone)]
pub struct CostField {
    geometry: GridGeometry,
    stride: usize,
    start: (i64, i64),
    /// Padded like the traversability map it came from.
    costs: Vec<f64>,
    /// Index into [`MOVES`] of the move that reached each cell, [`NO_PARENT`] for the start and
    /// unreached cells.
    parents: Vec<u8>,
}

impl std::fmt::Debug for CostField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CostField")
            .field("geometry", &self.geometry)
            .field("start", &self.start)
            .finish_non_exhaustive()
    }
}

impl CostField {
    /// Runs Dijkstra from `start` over the whole map.
    pub fn compute(trav: &Traversability, start: (i64, i64)) -> Result<Self, PlanningError> {
        let mut search = FieldSearch::new(trav, start)?;
        while !search.step(trav, usize::MAX)? {}
        Ok(search.into_field())
    }

    /// Geometry of the grid the field covers.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The start cell.
    pub fn start(&self) -> (i64, i64) {
        self.start
    }

    /// Cost of reaching `(x, y)`, metres; `f64::INFINITY` when unreachable or outside.
    #[inline]
    pub fn cost(&self, x: i64, y: i64) -> f64 {
        if !self.geometry.contains(x, y) {
            return f64::INFINITY;
        }
        self.costs[(y as usize + 1) * self.stride + x as usize + 1]
    }

    /// Cost of reaching the cell containing a world point, metres.
    pub fn cost_at_world(&self, wx: f64, wy: f64) -> f64 {
        let (x, y) = self.geometry.world_to_cell(wx, wy);
        self.cost(x, y)
    }

    /// The least-cost path from the start to `goal`, or `None` when unreachable. Follows the
    /// move that last improved each cell's cost back to the start, so the path's cost is exactly
    /// the field's cost at `goal`.
    pub fn path_to(&self, goal: (i64, i64)) -> Option<Path> {
        let cost = self.cost(goal.0, goal.1);
        if !cost.is_finite() {
            return None;
        }
        let mut cells = vec![goal];
        let mut cur = goal;
        while cur != self.start {
            let i = (cur.1 as usize + 1) * self.stride + cur.0 as usize + 1;
            let (dx, dy) = *MOVES.get(self.parents[i] as usize)?;
            cur = (cur.0 - dx, cur.1 - dy);
            cells.push(cur);
            // A path visits each cell at most once; anything longer means corrupt parents.
            if cells.len() > self.geometry.len() {
                return None;
            }
        }
        cells.reverse();
        Some(Path { cells, cost })
    }
}

/// A Dijkstra search in progress, for callers that must bound the work per call.
#[derive(Debug)]
pub struct FieldSearch {
    field: CostField,
    queue: BucketQueue,
    /// Cells already expanded (a cell can be queued more than once).
    closed: Vec<bool>,
    /// Bucket width, metres: the cheapest move.
    width: f64,
    expanded: usize,
}

impl FieldSearch {
    /// Starts a search from `start`, which must be a traversable cell of `trav`.
    pub fn new(trav: &Traversability, start: (i64, i64)) -> Result<Self, PlanningError> {
        trav.check_start(start)?;
        let g = *trav.geometry();
        let n = trav.raw().len();
        let mut costs = vec![f64::INFINITY; n];
        let s = trav.padded(start.0, start.1);
        costs[s] = 0.0;
        // Buckets one cheapest move wide; the dearest move spans √2·factor of them, plus one for
        // the flooring of both ends.
        let width = g.resolution;
        let span = (std::f64::consts::SQRT_2 * trav.max_factor()).ceil() as usize + 1;
        let mut queue = BucketQueue::new(span);
        queue.push(0, s as u32);
        Ok(Self {
            field: CostField {
                geometry: g,
                stride: trav.stride(),
                start,
                costs,
                parents: vec![NO_PARENT; n],
            },
            queue,
            closed: vec![false; n],
            width,
            expanded: 0,
        })
    }

    /// Cells expanded so far.
    pub fn expanded(&self) -> usize {
        self.expanded
    }

    /// Expands at most `budget` cells. Returns `Ok(true)` when the search is complete. `trav`
    /// must be the map the search started on.
    pub fn step(&mut self, trav: &Traversability, budget: usize) -> Result<bool, PlanningError> {
        if trav.geometry() != &self.field.geometry || trav.raw().len() != self.field.costs.len() {
            return Err(PlanningError::GeometryMismatch);
        }
        let res = self.field.geometry.resolution;
        let stride = self.field.stride as isize;
        let cls = trav.raw();
        let factors = trav.factors();
        let offsets: [isize; 8] = MOVES.map(|(dx, dy)| dx as isize + dy as isize * stride);
        let lengths: [f64; 8] = std::array::from_fn(|k| {
            if k < 4 {
                res
            } else {
                res * std::f64::consts::SQRT_2
            }
        });
        let costs = &mut self.field.costs;
        let parents = &mut self.field.parents;
        let closed = &mut self.closed;
        let inv_width = 1.0 / self.width;
        let mut done = 0usize;
        while done < budget {
            let Some(i) = self.queue.pop() else {
                break;
            };
            let i = i as usize;
            if closed[i] {
                continue; // queued again after an improvement; already expanded
            }
            closed[i] = true;
            let d = costs[i];
            done += 1;
            for k in 0..8 {
                let n = (i as isize + offsets[k]) as usize;
                let c = cls[n];
                if c == 0 {
                    continue;
                }
                if k >= 4 {
                    let (dx, dy) = MOVES[k];
                    let side_x = (i as isize + dx as isize) as usize;
                    let side_y = (i as isize + dy as isize * stride) as usize;
                    if cls[side_x] == 0 || cls[side_y] == 0 {
                        continue;
                    }
                }
                let nd = d + lengths[k] * factors[c as usize];
                if nd < costs[n] && !closed[n] {
                    costs[n] = nd;
                    parents[n] = k as u8;
                    self.queue.push((nd * inv_width) as u64, n as u32);
                }
            }
        }
        self.expanded += done;
        Ok(self.queue.is_empty())
    }

    /// The field as computed so far: exact for every expanded cell, an upper bound (possibly
    /// infinite) elsewhere; complete once [`FieldSearch::step`] has returned `true`.
    pub fn into_field(self) -> CostField {
        self.field
    }
}
