//! The exact strategy: the round's cost matrix, solved by `cairn_core::assign`.

use super::LogicError;
use super::costs::RoundTable;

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
}

impl Objective<'_> {
    /// Whether every target is its own group, numbered as its column.
    pub fn ungrouped(&self) -> bool {
        self.groups == self.group.len()
            && self.group.iter().enumerate().all(|(j, &g)| g as usize == j)
    }

    /// Whether the objective fits a round of `rows` robots and `cols` targets.
    pub fn fits(&self, rows: usize, cols: usize) -> bool {
        self.group.len() == cols
            && self.keep.len() == rows
            && self.ig_scale.is_finite()
            && self.ig_scale >= 0.0
            && self.keep_bonus.is_finite()
            && self.group.iter().all(|&g| (g as usize) < self.groups)
            && (cols == 0 || self.groups > 0)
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
        let cost = |p: f64, g: f64| {
            if p.is_finite() {
                p - objective.ig_scale * g
            } else {
                f64::INFINITY
            }
        };
        for (i, row) in table.path_cost.chunks_exact(m.max(1)).enumerate().take(n) {
            // `c − 0` is `c` exactly, so subtracting the bonus only where it applies gives the
            // same costs as subtracting `bonus·[j = keep_i]` everywhere.
            let kept = objective
                .keep
                .get(i)
                .copied()
                .flatten()
                .filter(|&j| row.get(j).is_some_and(|p| p.is_finite()));
            let at = costs.len();
            if ungrouped {
                costs.extend(row.iter().zip(&table.gains).map(|(&p, &g)| cost(p, g)));
                if let Some(j) = kept {
                    costs[at + j] -= objective.keep_bonus;
                }
                continue;
            }
            costs.resize(at + cols, f64::INFINITY);
            member.resize(at + cols, u32::MAX);
            let (best, arg) = (&mut costs[at..], &mut member[at..]);
            let cells = row.iter().zip(&table.gains).zip(objective.group);
            for (j, ((&p, &g), &gr)) in cells.enumerate() {
                let mut c = cost(p, g);
                if kept == Some(j) {
                    c -= objective.keep_bonus;
                }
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
        let capacity = n.div_ceil(cols) as u32;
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
