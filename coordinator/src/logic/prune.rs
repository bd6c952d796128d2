//! The cost matrix of a Hungarian round, filled only where it can matter.
//!
//! With `n` robots, every robot's target in some optimal assignment is among its `n` cheapest
//! exclusion groups (columns, without exclusion): if robot `i` held a group outside its `n`
//! cheapest, the other `n − 1` robots could fill at most `n − 1` of those `n`, so one is free
//! and moving `i` there does not raise the total (each group holds at least one robot, so this
//! holds with capacities too). Repeating the move for every robot outside its set ends in an
//! optimum in which every robot is inside it. So the exact minimum of the table in which each
//! row keeps only entries that can be among its `n` cheapest groups (the rest +∞) is the
//! minimum of the full table, and any optimum of the pruned table is one of the full table
//! (its entries are exact; a pruned entry only ever stands higher).
//!
//! Which entries can matter follows from a lower bound. An unreported target's estimate is
//! `cost_k + |v_k − v_j|` through the robot's own report `k` (see
//! [`UnreportedCost::ViaNearestOwn`]), so by the triangle inequality it is at least
//! `|p − v_j| + δ` with `p` the robot's position and `δ = min_k (cost_k − |p − v_k|)` over its
//! own finite reports; and every table entry is at least 0. Targets are visited in rings of
//! grid cells around `p` (by viewpoint); reported targets and the robot's kept target come
//! first, exactly. Once the `n`-th cheapest group seen so far costs no more than the bound for
//! everything beyond the next ring (`max(0, d + δ) − ig_scale · IG_max`, with `d` the distance
//! to that ring), the row is done: nothing unvisited can enter its `n` cheapest.
//!
//! A target is also left out when its own lower bound is no less than the `n`-th cheapest group
//! seen so far (that only falls as the row fills) or than its group's cheapest member so far,
//! and a whole grid cell when its bound (its distance, its largest gain) is. Every target that is
//! filled is computed bit for bit as in [`build_table_reusing`] (the same report: the first
//! nearest own report by centroid, found by [`nearest_finite`] as [`nearest_scan`] and the k-d
//! tree find it; the same arithmetic), and the matrix is written directly, without the robots ×
//! targets table. What a row reads of each target is stored by grid slot, so its ring sweep
//! reads memory in order. How much of the matrix gets filled: `docs/tuning.md#round-pruning`.
//!
//! Rows of fewer groups. The same rule with `need < n` keeps each row's `need` cheapest groups
//! exactly and gives the row a bound `b_i`, the `need`-th cheapest when its rings stop: every
//! group left out costs at least `b_i` in the full table, and every filled one at least the
//! lesser of its entry and `b_i`. The optimum of such a matrix is the full one's when the
//! solver's duals price everything left out (`u_i + max v ≤ b_i`; see
//! [`super::hungarian::Solver::certifies`]); the round tries rows of 8 first and fills rows of
//! `n` only when that fails. Robots spread over a site mostly want their own targets, so the
//! short rows usually hold the optimum (a robot's own reports are always filled); rows of 8
//! were chosen by measurement, see `docs/tuning.md#round-pruning`.

use std::sync::atomic::{AtomicU64, Ordering};

use cairn_core::fleet::Bid;

#[cfg(doc)]
use super::costs::build_table_reusing;
use super::costs::{
    UnreportedCost, fill_rows_on, gains, reported_pairs, reports_of, sanitize, table_threads,
};
use super::hungarian::{GroupCosts, Objective};
#[cfg(doc)]
use super::index::nearest_scan;
use super::index::{OwnReports, nearest_finite};
use super::targets::{MergedTarget, cell_index, dist};

/// The matrix of a Hungarian round of `bids` (sorted by robot) against `targets`, in the
/// storage of `matrix`, with the entries that cannot be among a row's `need` cheapest groups
/// left at +∞ (module docs), and each row's bound on what it left out
/// ([`GroupCosts::bound`]). With `need = bids.len()` its optimum is the full table's; with
/// fewer, [`super::hungarian::Solver::certifies`] says whether it is. Hands the storage back as
/// `Err` when pruning cannot apply (estimates forbidden, no targets, a non-finite viewpoint, an
/// objective that does not fit): then the full table is the way.
pub(super) fn pruned_costs(
    bids: &[&Bid],
    targets: &[MergedTarget],
    unreported: UnreportedCost,
    objective: &Objective<'_>,
    matrix: GroupCosts,
    need: usize,
    threads: usize,
) -> Result<GroupCosts, GroupCosts> {
    let m = targets.len();
    if unreported != UnreportedCost::ViaNearestOwn || !objective.fits(bids.len(), m) {
        return Err(matrix);
    }
    let gains = gains(targets);
    let Some(grid) = ViewGrid::new(targets, &gains, objective.group) else {
        return Err(matrix);
    };
    let GroupCosts {
        mut costs,
        mut member,
        mut bound,
        ..
    } = matrix;
    let reported = reported_pairs(targets);
    let ctx = Ctx {
        targets,
        gain_max: gains.iter().copied().fold(0.0, f64::max),
        reported: &reported,
        objective,
        grid: &grid,
        need: need.clamp(1, bids.len().max(1)),
    };
    let cols = objective.groups;
    let grouped = !objective.ungrouped();
    let threads = table_threads(bids.len(), m, threads);
    // Entries start at +∞ (not needed); a row writes only what it fills. Bounds as bits, so
    // the threads can write their rows' through a shared slice.
    let bounds: Vec<AtomicU64> = bids.iter().map(|_| AtomicU64::new(0)).collect();
    fill_rows_on(
        bids,
        (cols, &mut costs, f64::INFINITY),
        (if grouped { cols } else { 0 }, &mut member, u32::MAX),
        threads,
        |first, b, out, arg| {
            let mut s = Scratch::new(&grid);
            let args = arg
                .chunks_exact_mut(cols)
                .map(Some)
                .chain(std::iter::repeat_with(|| None));
            for (k, ((bid, row), arg)) in b
                .iter()
                .zip(out.chunks_exact_mut(cols))
                .zip(args)
                .enumerate()
            {
                let b = ctx.fill_row(first + k, bid, objective.keep[first + k], row, arg, &mut s);
                bounds[first + k].store(b.to_bits(), Ordering::Relaxed);
            }
        },
    );
    if !grouped {
        member.clear();
    }
    bound.clear();
    bound.extend(
        bounds
            .iter()
            .map(|b| f64::from_bits(b.load(Ordering::Relaxed))),
    );
    Ok(GroupCosts {
        rows: bids.len(),
        cols,
        costs,
        member,
        bound,
    })
}

/// The targets bucketed by viewpoint in square cells (compressed rows, targets in index order
/// within a cell), with what a row reads of each target stored by slot, in grid order, so a
/// row's ring sweep reads memory in sequence.
struct ViewGrid {
    origin: [f64; 2],
    cell: f64,
    nx: i64,
    ny: i64,
    /// Per cell, its first slot (and one past the last cell's end).
    start: Vec<u32>,
    /// Per slot: the target.
    items: Vec<u32>,
    /// Per target: its slot.
    slot: Vec<u32>,
    /// Per slot: viewpoint, centroid, gain (as in the table: clamped at 0) and group.
    vx: Vec<f64>,
    vy: Vec<f64>,
    cx: Vec<f64>,
    cy: Vec<f64>,
    gain: Vec<f64>,
    group: Vec<u32>,
    /// Per cell: the largest gain in it (0 when empty).
    cell_gain: Vec<f64>,
}

impl ViewGrid {
    /// `None` without targets or with a non-finite viewpoint.
    fn new(targets: &[MergedTarget], gains: &[f64], group: &[u32]) -> Option<Self> {
        if targets.is_empty() || targets.len() >= u32::MAX as usize {
            return None;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for t in targets {
            let v = t.viewpoint;
            if !(v[0].is_finite() && v[1].is_finite()) {
                return None;
            }
            for a in 0..2 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let m = targets.len() as f64;
        // About four targets per cell, and never more than about m cells (a line of targets
        // would otherwise get one cell per millimetre of its length).
        let cell = (4.0 * w * h / m).sqrt().max(4.0 * w.max(h) / m).max(1e-3);
        let nx = (w / cell).floor() as i64 + 1;
        let ny = (h / cell).floor() as i64 + 1;
        let key = |v: [f64; 2]| {
            let ix = cell_index((v[0] - lo[0]) / cell, nx);
            let iy = cell_index((v[1] - lo[1]) / cell, ny);
            (iy * nx + ix) as usize
        };
        let cells = (nx * ny) as usize;
        let mut start = vec![0u32; cells + 1];
        for t in targets {
            start[key(t.viewpoint) + 1] += 1;
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; targets.len()];
        let mut slot = vec![0u32; targets.len()];
        for (j, t) in targets.iter().enumerate() {
            let c = key(t.viewpoint);
            items[fill[c] as usize] = j as u32;
            slot[j] = fill[c];
            fill[c] += 1;
        }
        let by_slot = |f: &dyn Fn(usize) -> f64| -> Vec<f64> {
            items.iter().map(|&j| f(j as usize)).collect()
        };
        let vx = by_slot(&|j| targets[j].viewpoint[0]);
        let vy = by_slot(&|j| targets[j].viewpoint[1]);
        let cx = by_slot(&|j| targets[j].centroid[0]);
        let cy = by_slot(&|j| targets[j].centroid[1]);
        let gain = by_slot(&|j| gains[j]);
        let group = items.iter().map(|&j| group[j as usize]).collect();
        let cell_gain = (0..cells)
            .map(|c| {
                let slots = start[c] as usize..start[c + 1] as usize;
                gain[slots].iter().copied().fold(0.0, f64::max)
            })
            .collect();
        Some(Self {
            origin: lo,
            cell,
            nx,
            ny,
            start,
            items,
            slot,
            vx,
            vy,
            cx,
            cy,
            gain,
            group,
            cell_gain,
        })
    }

    /// The slots of cell `c`.
    fn slots(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c] as usize..self.start[c + 1] as usize
    }

    /// The distance from `p` to cell `c`'s square, as the ring bounds compute it.
    fn cell_distance(&self, p: [f64; 2], c: usize) -> f64 {
        let k = [c as i64 % self.nx, c as i64 / self.nx];
        let gap = |a: usize| {
            let lo = self.origin[a] + k[a] as f64 * self.cell;
            let hi = self.origin[a] + (k[a] + 1) as f64 * self.cell;
            (lo - p[a]).max(p[a] - hi).max(0.0)
        };
        let (dx, dy) = (gap(0), gap(1));
        (dx * dx + dy * dy).sqrt()
    }

    /// The cell of `p`, possibly outside the grid.
    fn cell_of(&self, p: [f64; 2]) -> (i64, i64) {
        let k = |a: usize| {
            let c = ((p[a] - self.origin[a]) / self.cell).floor();
            // Positions are validated (|x| <= 1e6), so this only guards the cast.
            c.clamp(-1e15, 1e15) as i64
        };
        (k(0), k(1))
    }

    /// A lower bound on the distance from `p` (in cell `(kx, ky)`) to any point of a cell at
    /// Chebyshev distance `r` or more from it.
    fn ring_distance(&self, p: [f64; 2], (kx, ky): (i64, i64), r: i64) -> f64 {
        if r <= 0 {
            return 0.0;
        }
        let edge = |k: i64, a: usize| {
            let lo = self.origin[a] + (k - r + 1) as f64 * self.cell;
            let hi = self.origin[a] + (k + r) as f64 * self.cell;
            (p[a] - lo).min(hi - p[a])
        };
        edge(kx, 0).min(edge(ky, 1)).max(0.0)
    }

    /// Calls `f` with every grid cell at Chebyshev distance exactly `r` from `(kx, ky)`.
    fn ring(&self, (kx, ky): (i64, i64), r: i64, mut f: impl FnMut(usize)) {
        let (y0, y1) = ((ky - r).max(0), (ky + r).min(self.ny - 1));
        let (x0, x1) = ((kx - r).max(0), (kx + r).min(self.nx - 1));
        let cell = |ix: i64, iy: i64| (iy * self.nx + ix) as usize;
        for iy in y0..=y1 {
            if iy == ky - r || iy == ky + r {
                for ix in x0..=x1 {
                    f(cell(ix, iy));
                }
            } else {
                // r > 0 here: row ky ± r took the r = 0 case.
                for ix in [kx - r, kx + r] {
                    if (0..self.nx).contains(&ix) {
                        f(cell(ix, iy));
                    }
                }
            }
        }
    }

    /// Whether the cells within Chebyshev distance `r` of `(kx, ky)` cover the grid.
    fn covered(&self, (kx, ky): (i64, i64), r: i64) -> bool {
        kx - r <= 0 && kx + r >= self.nx - 1 && ky - r <= 0 && ky + r >= self.ny - 1
    }

    /// The smallest `r` whose ring meets the grid.
    fn first_ring(&self, (kx, ky): (i64, i64)) -> i64 {
        0.max(-kx)
            .max(kx - (self.nx - 1))
            .max(-ky)
            .max(ky - (self.ny - 1))
    }
}

/// Per-thread storage for filling rows.
struct Scratch {
    own: OwnReports,
    /// Row generation that last filled each slot.
    seen: Vec<u32>,
    generation: u32,
    /// The groups with a finite cost this row.
    touched: Vec<u32>,
    select: Vec<f64>,
}

impl Scratch {
    fn new(grid: &ViewGrid) -> Self {
        Self {
            own: OwnReports::default(),
            seen: vec![0; grid.items.len()],
            generation: 0,
            touched: Vec::new(),
            select: Vec::new(),
        }
    }
}

/// What every row needs.
struct Ctx<'a> {
    targets: &'a [MergedTarget],
    gain_max: f64,
    reported: &'a [(cairn_core::fleet::RobotId, u32)],
    objective: &'a Objective<'a>,
    grid: &'a ViewGrid,
    /// Groups each row must keep exactly (at least 1).
    need: usize,
}

impl Ctx<'_> {
    /// Fills `row` (one entry per group, all +∞ on entry) and, for grouped objectives, `arg`
    /// (the member behind each entry). Returns the row's bound: every group left at +∞ costs
    /// at least that much in the full table, and every filled group at least the lesser of
    /// its entry and it. It is the `need`-th cheapest group when the rows stop (+∞ if none
    /// was left out against it): every target left out had a lower bound no less than that,
    /// or than its group's entry.
    fn fill_row(
        &self,
        i: usize,
        bid: &Bid,
        keep: Option<usize>,
        row: &mut [f64],
        arg: Option<&mut [u32]>,
        s: &mut Scratch,
    ) -> f64 {
        let (targets, grid) = (self.targets, self.grid);
        let mine = reports_of(targets, self.reported, bid.robot);
        s.own.clear();
        for (_, r) in mine.clone().filter(|(_, r)| r.path_cost.is_finite()) {
            s.own.push(r.centroid, r.path_cost, r.viewpoint);
        }
        s.generation = s.generation.wrapping_add(1);
        if s.generation == 0 {
            s.seen.fill(0);
            s.generation = 1;
        }
        s.touched.clear();
        let Scratch {
            own,
            seen,
            generation,
            touched,
            select,
        } = s;
        let own = &*own;
        let generation = *generation;
        let finite = own.all_finite();
        let mut acc = Acc {
            ctx: self,
            row: i,
            generation,
            seen,
            best: row,
            arg,
            touched,
        };
        // Exact first: the robot's reports, then its kept target.
        for (j, r) in mine {
            acc.record(grid.slot[j] as usize, sanitize(r.path_cost));
        }
        if let Some(j) = keep.filter(|&j| j < targets.len()) {
            let k = grid.slot[j] as usize;
            if !acc.seen(k) {
                acc.record(k, sanitize(own.via_nearest(&targets[j], finite)));
            }
        }
        if own.is_empty() {
            // Nothing can be estimated: every other entry is +∞ in the full table too.
            return f64::INFINITY;
        }
        // The estimate of slot `k`: through the first nearest own report, by the vectorised
        // search when everything is finite, else by the table's scan.
        let via = |k: usize| {
            let q = [grid.cx[k], grid.cy[k]];
            if !(finite && q[0].is_finite() && q[1].is_finite()) {
                let j = grid.items[k] as usize;
                return sanitize(own.via_nearest(&targets[j], finite));
            }
            let near = nearest_finite(own, q);
            sanitize(near.map_or(f64::INFINITY, |n| own.via(n, grid.vx[k], grid.vy[k])))
        };
        let p = bid.position;
        let mut delta = f64::INFINITY;
        for k in 0..own.len() {
            delta = delta.min(own.cost[k] - dist(p, [own.vx[k], own.vy[k]]));
        }
        let prunable = p.iter().all(|v| v.is_finite()) && delta.is_finite();
        let at = grid.cell_of(if prunable { p } else { [0.0, 0.0] });
        let mut r = grid.first_ring(at);
        let ig_scale = self.objective.ig_scale;
        let reach = ig_scale * self.gain_max;
        // Far below any rounding of the sums compared (metres, |values| <= ~1e7).
        let margin = |d: f64| 1e-9 * (1.0 + d.abs() + delta.abs() + reach);
        // The n-th cheapest group cost so far: it only falls as the row fills, so a target
        // whose lower bound is no less can be left out now (it cannot enter the n cheapest);
        // so can one whose group already has a member no dearer (it cannot lower the group),
        // and a whole cell whose bound (its distance, its largest gain) is no less.
        let mut cap = f64::INFINITY;
        loop {
            grid.ring(at, r, |c| {
                if prunable && cap < f64::INFINITY {
                    let d = grid.cell_distance(p, c);
                    let lower = (d + delta).max(0.0) - ig_scale * grid.cell_gain[c] - margin(d);
                    if lower >= cap {
                        return;
                    }
                }
                for k in grid.slots(c) {
                    if acc.seen(k) {
                        continue;
                    }
                    if prunable {
                        let d = dist(p, [grid.vx[k], grid.vy[k]]);
                        let lower = (d + delta).max(0.0) - ig_scale * grid.gain[k] - margin(d);
                        if lower >= cap || lower >= acc.best[grid.group[k] as usize] {
                            continue;
                        }
                    }
                    acc.record(k, via(k));
                }
            });
            if grid.covered(at, r) {
                // Every target was visited; those left out against `cap` cost at least that.
                return cap;
            }
            r += 1;
            if !prunable || acc.touched.len() < self.need {
                continue;
            }
            select.clear();
            select.extend(acc.touched.iter().map(|&g| acc.best[g as usize]));
            let (_, nth, _) = select.select_nth_unstable_by(self.need - 1, f64::total_cmp);
            cap = *nth;
            let d = grid.ring_distance(p, at, r);
            if cap <= (d + delta).max(0.0) - reach - margin(d) {
                return cap;
            }
        }
    }
}

/// One row's bookkeeping: which targets are filled and each group's cheapest cost.
struct Acc<'c, 's> {
    ctx: &'c Ctx<'c>,
    /// The row's index (for the second solve's discount and the kept target).
    row: usize,
    generation: u32,
    seen: &'s mut [u32],
    /// The row of the matrix: each group's cheapest cost so far.
    best: &'s mut [f64],
    /// The member behind each entry (grouped objectives only).
    arg: Option<&'s mut [u32]>,
    touched: &'s mut Vec<u32>,
}

impl Acc<'_, '_> {
    fn seen(&self, k: usize) -> bool {
        self.seen[k] == self.generation
    }

    /// Counts the target in slot `k`, at path cost `path`, towards its group.
    fn record(&mut self, k: usize, path: f64) {
        self.seen[k] = self.generation;
        if !path.is_finite() {
            return;
        }
        let (obj, grid) = (self.ctx.objective, self.ctx.grid);
        let j = grid.items[k] as usize;
        let c = obj.entry(self.row, j, path, grid.gain[k]);
        let g = grid.group[k] as usize;
        if self.best[g] == f64::INFINITY {
            self.touched.push(g as u32);
        }
        if c < self.best[g] {
            self.best[g] = c;
            if let Some(arg) = self.arg.as_deref_mut() {
                arg[g] = j as u32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::costs::{RoundTable, build_table_reusing};
    use super::super::hungarian::Discount;
    use super::super::hungarian::Solver;
    use super::super::index::TargetIndex;
    use super::super::targets::{exclusion_groups, merge_targets};
    use super::*;
    use cairn_core::fleet::{BidTarget, RobotId};
    use proptest::prelude::*;

    /// Robots scattered over a field, each reporting targets around itself with path costs
    /// that are sometimes shorter than the straight line (so `δ` goes negative), sometimes
    /// infinite or negative, and gains that vary.
    fn bids_strategy() -> impl Strategy<Value = Vec<Bid>> {
        let report = (
            -30i32..30,
            -30i32..30,
            prop_oneof![6 => 0.8f64..2.0, 1 => 0.0f64..0.8, 1 => Just(f64::INFINITY), 1 => Just(-1.0)],
            prop_oneof![Just(10.0f64), 1.0f64..500.0],
        );
        let robot = (-80i32..80, -80i32..80, prop::collection::vec(report, 0..25));
        // Robots spread over the field, or crowded into a few metres, competing for the same
        // targets (then optima use entries deep in each row).
        let spread = prop_oneof![Just(1.0f64), Just(0.05)];
        (prop::collection::vec(robot, 1..12), spread).prop_map(|(robots, spread)| {
            robots
                .into_iter()
                .enumerate()
                .map(|(r, (rx, ry, reports))| {
                    let p = [f64::from(rx) * spread, f64::from(ry) * spread];
                    Bid {
                        robot: RobotId(r as u32 * 2),
                        seen_round: 0,
                        stamp: 0.0,
                        position: p,
                        targets: reports
                            .into_iter()
                            .enumerate()
                            .map(|(k, (x, y, stretch, ig))| {
                                let c = [p[0] + f64::from(x), p[1] + f64::from(y)];
                                let v = [c[0] - 0.3, c[1]];
                                BidTarget {
                                    local_id: k as u32,
                                    centroid: c,
                                    viewpoint: v,
                                    size: 5,
                                    information_gain: ig,
                                    path_cost: stretch * dist(p, v),
                                    utility: 0.0,
                                }
                            })
                            .collect(),
                    }
                })
                .collect()
        })
    }

    /// Row `i`'s objective for target `j`, on `table`.
    fn cost(table: &RoundTable, obj: &Objective<'_>, i: usize, j: usize) -> f64 {
        let mut c = table.path(i, j) - obj.ig_scale * obj.gain(i, j, table.gains[j]);
        if obj.keep[i] == Some(j) && table.path(i, j).is_finite() {
            c -= obj.keep_bonus;
        }
        c
    }

    /// The full table's matrix and the pruned one (rows of `need`) for the same round; checks
    /// what the pruning argument and the rows' bounds promise, and that both solve to the same
    /// total: always with rows of every robot, when the duals certify it with fewer. Returns
    /// the filled fraction and, for fewer, whether the optimum was certified.
    fn check(
        bids: &[Bid],
        obj: &Objective<'_>,
        need: usize,
    ) -> Result<(f64, Option<bool>), TestCaseError> {
        let refs: Vec<&Bid> = bids.iter().collect();
        let targets = merge_targets(refs.iter().copied(), 1.0, usize::MAX);
        let index = TargetIndex::new(&targets);
        let full = build_table_reusing(
            &refs,
            &targets,
            &index,
            UnreportedCost::ViaNearestOwn,
            Vec::new(),
            1,
        );
        let f = GroupCosts::from_table(&full, obj, GroupCosts::default());
        let p = pruned_costs(
            &refs,
            &targets,
            UnreportedCost::ViaNearestOwn,
            obj,
            GroupCosts::default(),
            need,
            2,
        )
        .map_err(|_| TestCaseError::fail("pruning did not apply"))?;
        prop_assert_eq!((p.rows, p.cols), (f.rows, f.cols));
        let n = refs.len();
        prop_assert_eq!(p.bound.len(), n);
        for i in 0..n {
            let row = |m: &GroupCosts| m.costs[i * m.cols..(i + 1) * m.cols].to_vec();
            let (pr, fr) = (row(&p), row(&f));
            let bound = p.bound[i];
            for (g, (&pc, &fc)) in pr.iter().zip(&fr).enumerate() {
                // A pruned entry is a group minimum over fewer members: never below the full
                // one, and exactly the full table's objective of the member behind it.
                prop_assert!(pc >= fc, "row {} group {}: {} < {}", i, g, pc, fc);
                if pc.is_finite() {
                    let j = p.column(i, g).unwrap();
                    prop_assert_eq!(obj.group[j] as usize, g);
                    prop_assert_eq!(pc.to_bits(), cost(&full, obj, i, j).to_bits());
                }
                // What the certificate needs: nothing left out is below the row's bound.
                prop_assert!(
                    fc >= pc.min(bound),
                    "row {} group {}: full {} below entry {} and bound {}",
                    i,
                    g,
                    fc,
                    pc,
                    bound
                );
            }
            // What the argument needs: each row's `need` cheapest group costs are the full
            // ones.
            let cheapest = |mut v: Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v.truncate(need.min(n));
                v
            };
            prop_assert_eq!(cheapest(pr), cheapest(fr), "row {}", i);
        }
        let mut solver = Solver::default();
        let (mut f, mut p) = (f, p);
        let a = solver.assign(&mut f).unwrap();
        let b = solver.assign(&mut p).unwrap();
        let certified = (need < n).then(|| solver.certifies(&p));
        let filled = p.costs.iter().filter(|c| c.is_finite()).count();
        let filled = filled as f64 / p.costs.len().max(1) as f64;
        if certified == Some(false) {
            return Ok((filled, certified));
        }
        // The same robots get something, at the same total cost on the full table.
        prop_assert_eq!(
            a.iter().map(Option::is_some).collect::<Vec<_>>(),
            b.iter().map(Option::is_some).collect::<Vec<_>>()
        );
        let total = |choice: &[Option<usize>]| -> f64 {
            choice
                .iter()
                .enumerate()
                .filter_map(|(i, c)| c.map(|j| cost(&full, obj, i, j)))
                .sum()
        };
        let (ta, tb) = (total(&a), total(&b));
        prop_assert!(
            (ta - tb).abs() <= 1e-9 * (1.0 + ta.abs()),
            "full {} pruned {}",
            ta,
            tb
        );
        Ok((filled, certified))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        #[test]
        fn the_pruned_matrix_has_the_full_tables_optimum(
            bids in bids_strategy(),
            gain_weight in prop_oneof![Just(0.0f64), Just(16.0), 1.0f64..80.0],
            radius in prop_oneof![Just(0.0f64), Just(3.0), 0.5f64..12.0],
            keep_bonus in prop_oneof![Just(0.0f64), Just(3.0)],
            keep_pick in prop::collection::vec(prop::option::of(0usize..400), 12),
            need in prop_oneof![Just(usize::MAX), 1usize..4],
            first_pick in prop::collection::vec(prop::option::of(0usize..400), 12),
            spread in prop_oneof![Just(0.0f64), 0.5f64..15.0],
        ) {
            let targets = merge_targets(bids.iter(), 1.0, usize::MAX);
            prop_assume!(!targets.is_empty());
            let m = targets.len();
            let keep: Vec<Option<usize>> = (0..bids.len())
                .map(|i| keep_pick[i].map(|k| k % m))
                .collect();
            let gain_max = targets.iter().map(|t| t.information_gain).fold(0.0, f64::max);
            let (group, groups) = exclusion_groups(&targets, radius);
            // The second solve's discount around some placement of the robots.
            let first: Vec<Option<usize>> = (0..bids.len())
                .map(|i| first_pick[i].map(|k| k % m))
                .collect();
            let refs: Vec<&Bid> = bids.iter().collect();
            let discount = Discount::new(&refs, &targets, &first, spread);
            let obj = Objective {
                ig_scale: gain_weight / gain_max.max(1e-9),
                keep: &keep,
                keep_bonus,
                group: &group,
                groups,
                discount: (spread > 0.0).then_some(&discount),
            };
            check(&bids, &obj, need.min(bids.len()))?;
        }
    }

    #[test]
    fn a_large_round_fills_a_fraction_of_the_matrix() {
        // 60 robots 20 m apart, 40 targets each around them: a row needs its 60 cheapest of
        // 2400 columns, which lie within a few neighbours.
        let bids: Vec<Bid> = (0..60u32)
            .map(|r| {
                let p = [f64::from(r % 10) * 20.0, f64::from(r / 10) * 20.0];
                Bid {
                    robot: RobotId(r),
                    seen_round: 0,
                    stamp: 0.0,
                    position: p,
                    targets: (0..40u32)
                        .map(|k| {
                            let a = f64::from(k) * 0.7 + f64::from(r);
                            let c = [p[0] + 7.0 * a.cos(), p[1] + 7.0 * a.sin() * 0.9];
                            BidTarget {
                                local_id: k,
                                centroid: c,
                                viewpoint: c,
                                size: 5,
                                information_gain: 5.0 + f64::from((k * 7 + r) % 50),
                                path_cost: 1.2 * dist(p, c),
                                utility: 0.0,
                            }
                        })
                        .collect(),
                }
            })
            .collect();
        let targets = merge_targets(bids.iter(), 1.0, usize::MAX);
        let keep = vec![None; bids.len()];
        for radius in [0.0, 3.0] {
            let (group, groups) = exclusion_groups(&targets, radius);
            let obj = Objective {
                ig_scale: 16.0 / 54.0,
                keep: &keep,
                keep_bonus: 3.0,
                group: &group,
                groups,
                discount: None,
            };
            let (filled, _) = check(&bids, &obj, bids.len()).unwrap();
            assert!(
                filled < 0.25,
                "radius {radius}: {filled} of the matrix filled"
            );
            // Robots this far apart each keep to their own targets: rows of their 8 cheapest
            // groups already hold the optimum, and the duals show it.
            let (few, certified) = check(&bids, &obj, 8).unwrap();
            assert_eq!(certified, Some(true), "radius {radius}");
            assert!(
                few < filled / 2.0,
                "radius {radius}: {few} filled with 8 a row, {filled} with 60"
            );
        }
    }
}
