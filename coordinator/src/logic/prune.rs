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
//! seen so far (that only falls as the row fills) or than its group's cheapest member so far.
//! Every target that is filled is computed bit for bit as in [`build_table_reusing`] (the same
//! report: the first nearest own report by centroid, found by [`nearest_finite`] as
//! [`nearest_scan`] and the k-d tree find it; the same arithmetic), and the matrix is written
//! directly, without the robots × targets table. In the test's round of 60 robots × 2400
//! targets, 4 % of the matrix is filled without exclusion groups and 14 % of the smaller matrix
//! of 3 m groups (a row needs as many groups as there are robots, and groups of about five
//! targets reach further).

use cairn_core::fleet::Bid;

#[cfg(doc)]
use super::costs::build_table_reusing;
use super::costs::{
    UnreportedCost, fill_rows_on, gains, reported_pairs, reports_of, sanitize, table_threads,
};
use super::hungarian::{GroupCosts, Objective};
use super::index::OwnReports;
#[cfg(doc)]
use super::index::{nearest_finite, nearest_scan};
use super::targets::{MergedTarget, dist};

/// The matrix of a Hungarian round of `bids` (sorted by robot) against `targets`, in the
/// storage of `matrix`, with the entries that cannot be among a row's `bids.len()` cheapest
/// groups left at +∞ (module docs). Hands the storage back as `Err` when pruning cannot apply
/// (estimates forbidden, no targets, a non-finite viewpoint, an objective that does not fit):
/// then the full table is the way.
pub(super) fn pruned_costs(
    bids: &[&Bid],
    targets: &[MergedTarget],
    unreported: UnreportedCost,
    objective: &Objective<'_>,
    matrix: GroupCosts,
) -> Result<GroupCosts, GroupCosts> {
    let m = targets.len();
    if unreported != UnreportedCost::ViaNearestOwn || !objective.fits(bids.len(), m) {
        return Err(matrix);
    }
    let Some(grid) = ViewGrid::new(targets) else {
        return Err(matrix);
    };
    let GroupCosts {
        mut costs,
        mut member,
        ..
    } = matrix;
    let gains = gains(targets);
    let reported = reported_pairs(targets);
    let ctx = Ctx {
        targets,
        gains: &gains,
        gain_max: gains.iter().copied().fold(0.0, f64::max),
        reported: &reported,
        objective,
        grid: &grid,
        need: bids.len(),
    };
    let cols = objective.groups;
    let grouped = !objective.ungrouped();
    let threads = table_threads(bids.len(), m);
    // Entries start at +∞ (not needed); a row writes only what it fills.
    fill_rows_on(
        bids,
        (cols, &mut costs, f64::INFINITY),
        (if grouped { cols } else { 0 }, &mut member, u32::MAX),
        threads,
        |first, b, out, arg| {
            let mut s = Scratch::new(m);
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
                ctx.fill_row(bid, objective.keep[first + k], row, arg, &mut s);
            }
        },
    );
    if !grouped {
        member.clear();
    }
    Ok(GroupCosts {
        rows: bids.len(),
        cols,
        costs,
        member,
    })
}

/// The targets bucketed by viewpoint in square cells (compressed rows, targets in index order
/// within a cell).
struct ViewGrid {
    origin: [f64; 2],
    cell: f64,
    nx: i64,
    ny: i64,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl ViewGrid {
    /// `None` without targets or with a non-finite viewpoint.
    fn new(targets: &[MergedTarget]) -> Option<Self> {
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
            let ix = (((v[0] - lo[0]) / cell).floor() as i64).clamp(0, nx - 1);
            let iy = (((v[1] - lo[1]) / cell).floor() as i64).clamp(0, ny - 1);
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
        for (j, t) in targets.iter().enumerate() {
            let c = key(t.viewpoint);
            items[fill[c] as usize] = j as u32;
            fill[c] += 1;
        }
        Some(Self {
            origin: lo,
            cell,
            nx,
            ny,
            start,
            items,
        })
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

    /// Calls `f` with the targets of every grid cell at Chebyshev distance exactly `r` from
    /// `(kx, ky)`.
    fn ring(&self, (kx, ky): (i64, i64), r: i64, mut f: impl FnMut(usize)) {
        let (y0, y1) = ((ky - r).max(0), (ky + r).min(self.ny - 1));
        let (x0, x1) = ((kx - r).max(0), (kx + r).min(self.nx - 1));
        let mut cell = |ix: i64, iy: i64| {
            let c = (iy * self.nx + ix) as usize;
            let (a, b) = (self.start[c] as usize, self.start[c + 1] as usize);
            for &j in &self.items[a..b] {
                f(j as usize);
            }
        };
        for iy in y0..=y1 {
            if iy == ky - r || iy == ky + r {
                for ix in x0..=x1 {
                    cell(ix, iy);
                }
            } else {
                // r > 0 here: row ky ± r took the r = 0 case.
                for ix in [kx - r, kx + r] {
                    if (0..self.nx).contains(&ix) {
                        cell(ix, iy);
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
    /// Row generation that last filled each column.
    seen: Vec<u32>,
    generation: u32,
    /// The groups with a finite cost this row.
    touched: Vec<u32>,
    select: Vec<f64>,
    /// Squared distances to the own reports.
    d2: Vec<f64>,
}

impl Scratch {
    fn new(m: usize) -> Self {
        Self {
            own: OwnReports::default(),
            seen: vec![0; m],
            generation: 0,
            touched: Vec::new(),
            select: Vec::new(),
            d2: Vec::new(),
        }
    }
}

/// What every row needs.
struct Ctx<'a> {
    targets: &'a [MergedTarget],
    gains: &'a [f64],
    gain_max: f64,
    reported: &'a [(cairn_core::fleet::RobotId, u32)],
    objective: &'a Objective<'a>,
    grid: &'a ViewGrid,
    /// Groups each row must keep exactly: the number of rows.
    need: usize,
}

impl Ctx<'_> {
    /// Fills `row` (one entry per group, all +∞ on entry) and, for grouped objectives, `arg`
    /// (the member behind each entry).
    fn fill_row(
        &self,
        bid: &Bid,
        keep: Option<usize>,
        row: &mut [f64],
        arg: Option<&mut [u32]>,
        s: &mut Scratch,
    ) {
        let targets = self.targets;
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
            d2,
        } = s;
        let own = &*own;
        let finite = own.all_finite();
        let mut via = |j: usize| sanitize(own.via_nearest(&targets[j], finite, d2));
        let mut acc = Acc {
            ctx: self,
            keep,
            generation: *generation,
            seen,
            best: row,
            arg,
            touched,
        };
        // Exact first: the robot's reports, then its kept target.
        for (j, r) in mine {
            acc.record(j, sanitize(r.path_cost));
        }
        if let Some(j) = keep.filter(|&j| j < targets.len() && !acc.seen(j)) {
            acc.record(j, via(j));
        }
        if own.is_empty() {
            return; // nothing can be estimated: every other entry is +∞ in the full table too
        }
        let p = bid.position;
        let mut delta = f64::INFINITY;
        for k in 0..own.len() {
            delta = delta.min(own.cost[k] - dist(p, [own.vx[k], own.vy[k]]));
        }
        let prunable = p.iter().all(|v| v.is_finite()) && delta.is_finite();
        let at = self.grid.cell_of(if prunable { p } else { [0.0, 0.0] });
        let mut r = self.grid.first_ring(at);
        let (ig_scale, gains) = (self.objective.ig_scale, self.gains);
        let reach = ig_scale * self.gain_max;
        // Far below any rounding of the sums compared (metres, |values| <= ~1e7).
        let margin = |d: f64| 1e-9 * (1.0 + d.abs() + delta.abs() + reach);
        // The n-th cheapest group cost so far: it only falls as the row fills, so a target
        // whose lower bound is no less can be left out now (it cannot enter the n cheapest);
        // so can one whose group already has a member no dearer (it cannot lower the group).
        let mut cap = f64::INFINITY;
        loop {
            self.grid.ring(at, r, |j| {
                if acc.seen(j) {
                    return;
                }
                if prunable {
                    let v = targets[j].viewpoint;
                    let d = dist(p, v);
                    let lower = (d + delta).max(0.0) - ig_scale * gains[j] - margin(d);
                    if lower >= cap || lower >= acc.group_best(j) {
                        return;
                    }
                }
                acc.record(j, via(j));
            });
            if self.grid.covered(at, r) {
                break;
            }
            r += 1;
            if !prunable || acc.touched.len() < self.need {
                continue;
            }
            select.clear();
            select.extend(acc.touched.iter().map(|&g| acc.best[g as usize]));
            let (_, nth, _) = select.select_nth_unstable_by(self.need - 1, f64::total_cmp);
            cap = *nth;
            let d = self.grid.ring_distance(p, at, r);
            if cap <= (d + delta).max(0.0) - reach - margin(d) {
                break;
            }
        }
    }
}

/// One row's bookkeeping: which targets are filled and each group's cheapest cost.
struct Acc<'c, 's> {
    ctx: &'c Ctx<'c>,
    keep: Option<usize>,
    generation: u32,
    seen: &'s mut [u32],
    /// The row of the matrix: each group's cheapest cost so far.
    best: &'s mut [f64],
    /// The member behind each entry (grouped objectives only).
    arg: Option<&'s mut [u32]>,
    touched: &'s mut Vec<u32>,
}

impl Acc<'_, '_> {
    fn seen(&self, j: usize) -> bool {
        self.seen[j] == self.generation
    }

    /// The cheapest cost so far of target `j`'s group.
    fn group_best(&self, j: usize) -> f64 {
        self.best[self.ctx.objective.group[j] as usize]
    }

    /// Counts target `j`, at path cost `path`, towards its group.
    fn record(&mut self, j: usize, path: f64) {
        self.seen[j] = self.generation;
        if !path.is_finite() {
            return;
        }
        let obj = self.ctx.objective;
        let mut c = path - obj.ig_scale * self.ctx.gains[j];
        if self.keep == Some(j) {
            c -= obj.keep_bonus;
        }
        let g = obj.group[j] as usize;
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
        let mut c = table.path(i, j) - obj.ig_scale * table.gains[j];
        if obj.keep[i] == Some(j) && table.path(i, j).is_finite() {
            c -= obj.keep_bonus;
        }
        c
    }

    /// The full table's matrix and the pruned one for the same round; checks what the pruning
    /// argument needs and that both solve to the same total. Returns the filled fraction.
    fn check(bids: &[Bid], obj: &Objective<'_>) -> Result<f64, TestCaseError> {
        let refs: Vec<&Bid> = bids.iter().collect();
        let targets = merge_targets(refs.iter().copied(), 1.0, usize::MAX);
        let index = TargetIndex::new(&targets);
        let full = build_table_reusing(
            &refs,
            &targets,
            &index,
            UnreportedCost::ViaNearestOwn,
            Vec::new(),
        );
        let f = GroupCosts::from_table(&full, obj, GroupCosts::default());
        let p = pruned_costs(
            &refs,
            &targets,
            UnreportedCost::ViaNearestOwn,
            obj,
            GroupCosts::default(),
        )
        .map_err(|_| TestCaseError::fail("pruning did not apply"))?;
        prop_assert_eq!((p.rows, p.cols), (f.rows, f.cols));
        let n = refs.len();
        for i in 0..n {
            let row = |m: &GroupCosts| m.costs[i * m.cols..(i + 1) * m.cols].to_vec();
            let (pr, fr) = (row(&p), row(&f));
            for (g, (&pc, &fc)) in pr.iter().zip(&fr).enumerate() {
                // A pruned entry is a group minimum over fewer members: never below the full
                // one, and exactly the full table's objective of the member behind it.
                prop_assert!(pc >= fc, "row {} group {}: {} < {}", i, g, pc, fc);
                if pc.is_finite() {
                    let j = p.column(i, g).unwrap();
                    prop_assert_eq!(obj.group[j] as usize, g);
                    prop_assert_eq!(pc.to_bits(), cost(&full, obj, i, j).to_bits());
                }
            }
            // What the argument needs: each row's n cheapest group costs are the full ones.
            let cheapest = |mut v: Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v.truncate(n);
                v
            };
            prop_assert_eq!(cheapest(pr), cheapest(fr), "row {}", i);
        }
        let mut solver = Solver::default();
        let (mut f, mut p) = (f, p);
        let a = solver.assign(&mut f).unwrap();
        let b = solver.assign(&mut p).unwrap();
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
        let filled = p.costs.iter().filter(|c| c.is_finite()).count();
        Ok(filled as f64 / p.costs.len().max(1) as f64)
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
        ) {
            let targets = merge_targets(bids.iter(), 1.0, usize::MAX);
            prop_assume!(!targets.is_empty());
            let m = targets.len();
            let keep: Vec<Option<usize>> = (0..bids.len())
                .map(|i| keep_pick[i].map(|k| k % m))
                .collect();
            let gain_max = targets.iter().map(|t| t.information_gain).fold(0.0, f64::max);
            let (group, groups) = exclusion_groups(&targets, radius);
            let obj = Objective {
                ig_scale: gain_weight / gain_max.max(1e-9),
                keep: &keep,
                keep_bonus,
                group: &group,
                groups,
            };
            check(&bids, &obj)?;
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
            };
            let filled = check(&bids, &obj).unwrap();
            assert!(
                filled < 0.25,
                "radius {radius}: {filled} of the matrix filled"
            );
        }
    }
}
