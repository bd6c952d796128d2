//! The exact strategy: the round's cost matrix, solved by `cairn_core::assign` (the linear
//! assignment problem of H. W. Kuhn, "The Hungarian method for the assignment problem", Naval
//! Research Logistics Quarterly 2, 1955, and J. Munkres, "Algorithms for the assignment and
//! transportation problems", J. SIAM 5(1), 1957; solved here by shortest augmenting paths).

use cairn_core::fleet::Bid;

use super::LogicError;
use super::costs::RoundTable;
use super::targets::{MergedTarget, SeedGrid};

/// What the assignment minimises, per robot `i` and target `j`:
/// `path_ij − ig_scale · IG_j − keep_bonus · [j = keep_i]`, reduced to the cheapest member of
/// each exclusion group (see [`super::targets::exclusion_groups`]).
#[derive(Debug, Clone, Copy)]
pub struct Objective<'a> {
    /// Metres per bit of gain.
    pub ig_scale: f64,
    /// Each row's kept column, if any.
    pub keep: &'a [Option<usize>],
    /// The keep bonus, metres.
    pub keep_bonus: f64,
    /// Each target's exclusion group.
    pub group: &'a [u32],
    /// Number of groups.
    pub groups: usize,
    /// The second solve's discount of each robot's gains ([`Discount`]); `None` in the first.
    pub discount: Option<&'a Discount>,
}

impl Objective<'_> {
    /// Whether every target is its own group, numbered as its column.
    pub fn ungrouped(&self) -> bool {
        self.groups == self.group.len()
            && self.group.iter().enumerate().all(|(j, &g)| g as usize == j)
    }

    /// Robot `i`'s gain of target `j`, given the target's gain `gain` (bits): discounted in the
    /// second solve.
    pub fn gain(&self, i: usize, j: usize, gain: f64) -> f64 {
        self.discount.map_or(gain, |d| gain * d.factor(i, j))
    }

    /// Robot `i`'s cost of target `j`, whose path cost is `path` (metres) and gain `gain`
    /// (bits): +∞ where the path is.
    pub fn entry(&self, i: usize, j: usize, path: f64, gain: f64) -> f64 {
        if !path.is_finite() {
            return f64::INFINITY;
        }
        let c = path - self.ig_scale * self.gain(i, j, gain);
        // `c − 0` is `c` exactly: subtracting the bonus only where it applies is the same as
        // subtracting `bonus·[j = keep_i]` everywhere.
        if self.keep.get(i).copied().flatten() == Some(j) {
            c - self.keep_bonus
        } else {
            c
        }
    }

    /// Whether the objective fits a round of `rows` robots and `cols` targets.
    pub fn fits(&self, rows: usize, cols: usize) -> bool {
        self.discount.is_none_or(|d| d.fits(rows, cols))
            && self.group.len() == cols
            && self.keep.len() == rows
            && self.ig_scale.is_finite()
            && self.ig_scale >= 0.0
            && self.keep_bonus.is_finite()
            && self.group.iter().all(|&g| (g as usize) < self.groups)
            && (cols == 0 || self.groups > 0)
    }
}

/// Burgard's overlap discount (the linear overlap model of Burgard et al., IEEE Transactions on
/// Robotics 2005; see [`super::burgard`]), for the Hungarian round's second solve: robot `i`'s
/// gain of target `t` is scaled by `min(1, d_k / r)` for every other robot `k` whose
/// first-solve target lies within `r` of `t` (centroids), so the second solve weighs what is
/// left for robot `i` once the others are where the first solve sends them, as Burgard's greedy
/// does for the robots it has placed. A linear assignment cannot price that interaction;
/// re-solving once against the first solve's placement is how the exact round gets it.
///
/// `d_k` is a lower bound on the path between the two targets: the larger of their straight
/// distance and `|c_k(t) − c_k(j_k)|` when robot `k` reported both (its path costs; by the
/// triangle inequality the path between them is no shorter). Two dead ends of a maze a wall
/// apart are close in a straight line but far along the corridors, and one robot at one of
/// them sees nothing of the other; the straight distance alone would discount it as if it did.
#[derive(Debug, Clone, Default)]
pub struct Discount {
    rows: usize,
    /// Per target, its first pair in `pairs` (and one past the last target's end).
    start: Vec<u32>,
    /// (robot row, factor in [0, 1)), grouped by target.
    pairs: Vec<(u32, f64)>,
}

impl Discount {
    /// The discount of `targets` around the targets `first` gives each of `bids`' robots
    /// (columns of `targets`), radius `radius` metres (> 0).
    pub fn new(
        bids: &[&Bid],
        targets: &[MergedTarget],
        first: &[Option<usize>],
        radius: f64,
    ) -> Self {
        let m = targets.len();
        let finite = |c: [f64; 2]| c.iter().all(|v| v.is_finite());
        let mut grid = SeedGrid::new(
            targets.iter().map(|t| t.centroid).filter(|&c| finite(c)),
            radius,
        );
        // Seed `g` is target `column[g]`.
        let mut column = Vec::with_capacity(m);
        for (j, t) in targets.iter().enumerate() {
            if finite(t.centroid) {
                grid.push(t.centroid);
                column.push(j as u32);
            }
        }
        let mut found: Vec<(u32, u32, f64)> = Vec::new();
        for (k, (bid, choice)) in bids.iter().zip(first).enumerate() {
            let Some(&j) = choice.as_ref().filter(|&&j| j < m) else {
                continue;
            };
            let c = targets[j].centroid;
            if !finite(c) {
                continue;
            }
            let base = targets[j]
                .report_of(bid.robot)
                .map(|r| r.path_cost)
                .filter(|p| p.is_finite());
            grid.within(c, radius, |g, mut d| {
                let t = column[g as usize];
                if let Some(b) = base {
                    let p = targets[t as usize]
                        .report_of(bid.robot)
                        .map(|r| r.path_cost);
                    if let Some(p) = p.filter(|p| p.is_finite()) {
                        d = d.max((p - b).abs());
                    }
                }
                if d < radius {
                    found.push((t, k as u32, d / radius));
                }
            });
        }
        found.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut start = Vec::with_capacity(m + 1);
        let mut at = 0;
        for t in 0..m as u32 {
            start.push(at as u32);
            while at < found.len() && found[at].0 == t {
                at += 1;
            }
        }
        start.push(at as u32);
        Self {
            rows: bids.len(),
            start,
            pairs: found.into_iter().map(|(_, k, f)| (k, f)).collect(),
        }
    }

    /// The fraction of target `j`'s gain left for robot row `i`: the product of the factors of
    /// the other robots placed near it.
    pub fn factor(&self, i: usize, j: usize) -> f64 {
        let (a, b) = (self.start[j] as usize, self.start[j + 1] as usize);
        self.pairs[a..b]
            .iter()
            .filter(|&&(k, _)| k as usize != i)
            .fold(1.0, |f, &(_, d)| f * d)
    }

    /// Whether it was built for a round of `rows` robots and `cols` targets.
    pub fn fits(&self, rows: usize, cols: usize) -> bool {
        self.rows == rows && self.start.len() == cols + 1
    }

    /// Whether any robot's gain is discounted at all.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }
}

/// The matrix a Hungarian round solves: robots × exclusion groups.
#[derive(Debug, Clone, Default)]
pub struct GroupCosts {
    /// Robots.
    pub rows: usize,
    /// Groups.
    pub cols: usize,
    /// Row-major: robot `i`'s cost of group `g` (its cheapest member), metres; +∞ = unreachable
    /// (or, from [`super::prune`], not needed).
    pub costs: Vec<f64>,
    /// Row-major: the target column each entry came from; empty when every group is the one
    /// target of the same index.
    pub member: Vec<u32>,
    /// Per row, what the entries left at +∞ for want of filling (by [`super::prune`]) are
    /// worth at least in the full matrix, and every filled entry at least the lesser of itself
    /// and this; +∞ for a complete row. Empty: every row is complete.
    pub bound: Vec<f64>,
}

impl GroupCosts {
    /// The target column behind entry `(i, g)`.
    pub fn column(&self, i: usize, g: usize) -> Option<usize> {
        if self.member.is_empty() {
            return Some(g);
        }
        let j = self.member[i * self.cols + g];
        (j != u32::MAX).then_some(j as usize)
    }

    /// The matrix of the full `table` (reusing `storage`): every entry computed.
    pub fn from_table(table: &RoundTable, objective: &Objective<'_>, storage: GroupCosts) -> Self {
        let n = table.robots.len();
        let m = table.cols();
        let GroupCosts {
            mut costs,
            mut member,
            mut bound,
            ..
        } = storage;
        costs.clear();
        member.clear();
        bound.clear();
        let ungrouped = objective.ungrouped();
        let cols = if ungrouped { m } else { objective.groups };
        costs.reserve(n * cols);
        for (i, row) in table.path_cost.chunks_exact(m.max(1)).enumerate().take(n) {
            let cells = row.iter().zip(&table.gains).enumerate();
            let entries = cells.map(|(j, (&p, &g))| objective.entry(i, j, p, g));
            if ungrouped {
                costs.extend(entries);
                continue;
            }
            let at = costs.len();
            costs.resize(at + cols, f64::INFINITY);
            member.resize(at + cols, u32::MAX);
            let (best, arg) = (&mut costs[at..], &mut member[at..]);
            for ((j, c), &gr) in entries.enumerate().zip(objective.group) {
                let gr = gr as usize;
                if c < best[gr] {
                    best[gr] = c;
                    arg[gr] = j as u32;
                }
            }
        }
        Self {
            rows: n,
            cols,
            costs,
            member,
            bound,
        }
    }
}

/// Keeps the solver's buffers and the cost matrix's storage across rounds (a 100 × 5000 round
/// would otherwise allocate and fault in two fresh 4 MB matrices). Every solve is cold, so the
/// result does not depend on earlier rounds.
#[derive(Debug, Clone, Default)]
pub(super) struct Solver {
    core: cairn_core::assign::Solver,
    /// The last solve's group of each row.
    last: Vec<Option<usize>>,
}

impl Solver {
    /// Minimum-cost assignment of robots to the groups of `matrix`; each robot gets the target
    /// behind its entry.
    ///
    /// When rows outnumber columns every column gets capacity `⌈rows / cols⌉`, so every robot
    /// that can reach something gets a target. Rows that reach nothing come back `None`. The
    /// matrix's storage is handed back through `matrix`.
    pub(super) fn assign(
        &mut self,
        matrix: &mut GroupCosts,
    ) -> Result<Vec<Option<usize>>, LogicError> {
        let (n, cols) = (matrix.rows, matrix.cols);
        if n == 0 || cols == 0 {
            return Ok(vec![None; n]);
        }
        self.assign_capped(matrix, n.div_ceil(cols) as u32)
    }

    /// [`Solver::assign`] with every column taking at most `capacity` robots (rows left over
    /// come back `None`).
    fn assign_capped(
        &mut self,
        matrix: &mut GroupCosts,
        capacity: u32,
    ) -> Result<Vec<Option<usize>>, LogicError> {
        let (n, cols) = (matrix.rows, matrix.cols);
        if n == 0 || cols == 0 {
            return Ok(vec![None; n]);
        }
        let costs = std::mem::take(&mut matrix.costs);
        let m = cairn_core::assign::CostMatrix::new(n, cols, costs)
            .map_err(|e| LogicError::Solver(e.to_string()))?;
        let solution = if capacity > 1 {
            let caps = vec![capacity; cols];
            self.core.solve_with_capacities(&m, &caps)
        } else {
            self.core.solve(&m)
        };
        matrix.costs = m.into_data();
        self.last = solution
            .map_err(|e| LogicError::Solver(e.to_string()))?
            .row_to_col;
        Ok(self
            .last
            .iter()
            .enumerate()
            .map(|(i, c)| c.and_then(|g| matrix.column(i, g)))
            .collect())
    }

    /// The round when robots outnumber the exclusion groups (but not necessarily the
    /// targets), on the full `table`: first one robot per group, exactly as when groups
    /// suffice (robots × groups, each entry the robot's cheapest member); then the robots left
    /// over, robots × targets, to targets nobody has yet, one robot each. Only robots that
    /// cannot all be placed so share targets: each target takes at most `⌈robots / targets⌉`
    /// robots in all, and a shared slot costs more than any difference of path costs, so as
    /// few robots as possible share. A robot left without a slot (it reaches only taken
    /// targets) first tries the cheapest swap: it takes a target whose robot can move to one
    /// nobody has. Failing that, it shares the target it costs least while robots outnumber
    /// targets; with at least as many targets as robots it is left unassigned, as the contract
    /// promises distinct targets then (`Assignment.targets`). The fault campaign found two
    /// robots sent to one frontier at the end of a run, the frontiers left being out of the
    /// second one's reach.
    ///
    /// Not capacities on the groups, as when groups suffice: they send the spare robots to each
    /// group's best member as well, leaving other frontiers they could reach to nobody (see
    /// `docs/tuning.md#spare-robots`). `storage` is the matrix's, handed back.
    pub(super) fn assign_outnumbered(
        &mut self,
        table: &RoundTable,
        objective: &Objective<'_>,
        storage: GroupCosts,
    ) -> Result<(Vec<Option<usize>>, GroupCosts), LogicError> {
        let (n, m) = (table.robots.len(), table.cols());
        let mut matrix = GroupCosts::from_table(table, objective, storage);
        let mut choice = self.assign_capped(&mut matrix, 1)?;
        let spare: Vec<usize> = (0..n).filter(|&i| choice[i].is_none()).collect();
        if spare.is_empty() || m == 0 {
            return Ok((choice, matrix));
        }
        // Each spare robot's cost of every target, row-major.
        let costs: Vec<f64> = spare
            .iter()
            .flat_map(|&i| (0..m).map(move |j| (i, j)))
            .map(|(i, j)| objective.entry(i, j, table.path(i, j), table.gains[j]))
            .collect();
        let mut held = vec![0u32; m];
        for &j in choice.iter().flatten() {
            held[j] += 1;
        }
        // Target `j`'s free slots: its robots number `held[j]` to `cap − 1`, counting from 0;
        // all but a robot number 0 share it.
        let cap = n.div_ceil(m) as u32;
        let slots: Vec<(usize, bool)> = (0..m)
            .flat_map(|j| (held[j]..cap).map(move |k| (j, k > 0)))
            .collect();
        if !slots.is_empty() {
            let (lo, hi) = costs
                .iter()
                .filter(|c| c.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &c| {
                    (lo.min(c), hi.max(c))
                });
            // More than the spare robots' costs could differ by in total.
            let share = if lo <= hi {
                (spare.len() as f64 + 1.0) * (hi - lo + 1.0)
            } else {
                0.0
            };
            let second = costs
                .chunks_exact(m)
                .flat_map(|row| {
                    let slot = move |&(j, shared): &(usize, bool)| {
                        row[j] + if shared { share } else { 0.0 }
                    };
                    slots.iter().map(slot)
                })
                .collect();
            let second = cairn_core::assign::CostMatrix::new(spare.len(), slots.len(), second)
                .map_err(|e| LogicError::Solver(e.to_string()))?;
            let solution = self
                .core
                .solve(&second)
                .map_err(|e| LogicError::Solver(e.to_string()))?;
            for (&i, c) in spare.iter().zip(solution.row_to_col) {
                choice[i] = c.map(|k| slots[k].0);
            }
        }
        let cost = |i: usize, j: usize| objective.entry(i, j, table.path(i, j), table.gains[j]);
        for (&i, row) in spare.iter().zip(costs.chunks_exact(m)) {
            if choice[i].is_some() {
                continue;
            }
            let mut taken = vec![false; m];
            for &j in choice.iter().flatten() {
                taken[j] = true;
            }
            // (extra cost, target for i, its robot, the free target that robot moves to)
            let mut swap: Option<(f64, usize, usize, usize)> = None;
            for (j, &cij) in row.iter().enumerate().filter(|(_, c)| c.is_finite()) {
                for h in (0..n).filter(|&h| choice[h] == Some(j)) {
                    for j2 in (0..m).filter(|&j2| !taken[j2]) {
                        let extra = cij + cost(h, j2) - cost(h, j);
                        if extra.is_finite() && swap.is_none_or(|s| extra < s.0) {
                            swap = Some((extra, j, h, j2));
                        }
                    }
                }
            }
            if let Some((_, j, h, j2)) = swap {
                choice[h] = Some(j2);
                choice[i] = Some(j);
                continue;
            }
            if n > m {
                choice[i] = row
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.is_finite())
                    .min_by(|a, b| a.1.total_cmp(b.1))
                    .map(|(j, _)| j);
            }
        }
        Ok((choice, matrix))
    }

    /// Whether the last [`Solver::assign`] of `matrix` is also an optimum of the full matrix
    /// its rows were cut from ([`GroupCosts::bound`]), by linear-programming duality. Needed:
    /// every row matched; the solver's column duals `v`, with every free column's at least
    /// every matched one's (checked here); row duals `u_i = c[i][g(i)] − v[g(i)]`, so that
    /// `u_i + v_g ≤ c[i][g]` for every entry (the solver's invariant) and `u_i + max v ≤ b_i`
    /// (checked here). Then `u_i + v_g ≤ min(c[i][g], b_i) ≤` the full entry everywhere, so any
    /// assignment of every row costs at least `Σ u_i + Σ v` over its columns in the full
    /// matrix, which is at least that sum over the chosen columns (the columns it adds were
    /// free, with the largest duals): the chosen total, on entries that are exact there. False
    /// whenever that cannot be shown; rounding counts against the certificate.
    pub(super) fn certifies(&self, matrix: &GroupCosts) -> bool {
        let (n, cols) = (matrix.rows, matrix.cols);
        let Some(v) = self.core.column_duals() else {
            return false;
        };
        if self.last.len() != n || v.len() != cols || matrix.costs.len() != n * cols {
            return false;
        }
        if matrix.bound.is_empty() {
            return true; // every row complete: the matrix is the full one
        }
        if matrix.bound.len() != n {
            return false;
        }
        let mut used = vec![false; cols];
        let mut u = Vec::with_capacity(n);
        for (i, c) in self.last.iter().enumerate() {
            let Some(g) = *c else {
                return false;
            };
            used[g] = true;
            u.push(matrix.costs[i * cols + g] - v[g]);
        }
        let (mut matched_max, mut free_min) = (f64::NEG_INFINITY, f64::INFINITY);
        for (&d, &taken) in v.iter().zip(&used) {
            if taken {
                matched_max = matched_max.max(d);
            } else {
                free_min = free_min.min(d);
            }
        }
        let top = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !(matched_max <= free_min && top.is_finite()) {
            return false;
        }
        u.iter().zip(&matrix.bound).all(|(&u, &b)| {
            b == f64::INFINITY || u + top <= b - 1e-9 * (1.0 + u.abs() + top.abs() + b.abs())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logic::merge_targets;
    use cairn_core::fleet::{BidTarget, RobotId};

    fn report(local_id: u32, c: [f64; 2], path_cost: f64) -> BidTarget {
        BidTarget {
            local_id,
            centroid: c,
            viewpoint: c,
            size: 5,
            information_gain: 100.0,
            path_cost,
            utility: 0.0,
        }
    }

    #[test]
    fn the_discount_follows_the_path_between_targets_where_a_robot_reported_both() {
        // Robot 0 is sent to target A; B is 3.5 m from A in a straight line. Robot 0 reports B
        // 20 m away (round a wall) and A 3 m away: the path between them is at least 17 m, so
        // robot 1 keeps B's whole gain. C, which robot 0 did not report, is discounted on the
        // straight distance; D, beyond the radius, is not at all.
        let bid = |robot: u32, position: [f64; 2], targets: Vec<BidTarget>| Bid {
            robot: RobotId(robot),
            seen_round: 0,
            stamp: 0.0,
            position,
            targets,
        };
        let bids = [
            bid(
                0,
                [0.0, 0.0],
                vec![report(0, [3.0, 0.0], 3.0), report(1, [3.0, 3.5], 20.0)],
            ),
            bid(
                1,
                [0.0, 9.0],
                vec![report(0, [6.0, 0.0], 9.0), report(1, [3.0, 12.0], 5.0)],
            ),
        ];
        let refs: Vec<&Bid> = bids.iter().collect();
        let targets = merge_targets(refs.iter().copied(), 1.0, usize::MAX);
        let at = |c: [f64; 2]| targets.iter().position(|t| t.centroid == c).unwrap();
        let (a, b, c, d) = (
            at([3.0, 0.0]),
            at([3.0, 3.5]),
            at([6.0, 0.0]),
            at([3.0, 12.0]),
        );
        let first = [Some(a), Some(d)];
        let discount = Discount::new(&refs, &targets, &first, 6.0);
        assert!(discount.fits(2, targets.len()));
        assert_eq!(discount.factor(1, a), 0.0);
        assert_eq!(discount.factor(1, b), 1.0);
        assert_eq!(discount.factor(1, c), 0.5);
        // Nobody's own placement discounts its own gains; robot 1's target D is 12 m from A.
        assert_eq!(discount.factor(0, a), 1.0);
        assert_eq!(discount.factor(1, d), 1.0);
        assert_eq!(discount.factor(0, d), 0.0);
        // Nobody placed: nothing discounted.
        assert!(Discount::new(&refs, &targets, &[None, None], 6.0).is_empty());
    }
}
