//! [`Solver`]: the reusable solving handle (buffers, duals, warm start).

use super::engine::{CapColumns, Engine, NONE, Outcome, UnitColumns};
use super::{AssignError, Assignment, CostMatrix, init, kernels};

/// Row sweeps the warm-start repair may spend per row before giving up and starting cold.
const WARM_SWEEPS_PER_ROW: usize = 3;

/// A reusable assignment solver.
///
/// It keeps its work buffers between calls (after the first solve of a given size, a solve into
/// an existing [`Assignment`] allocates nothing) and the last unit-capacity solve's column duals and
/// matching for [`Solver::solve_warm`].
#[derive(Debug, Default, Clone)]
pub struct Solver {
    eng: Engine,
    unit: UnitColumns,
    capc: CapColumns,
    /// The transposed matrix when robots outnumber targets (the engine matches the smaller side).
    tbuf: Vec<f64>,
    free_rows: Vec<usize>,
    scratch_a: Vec<usize>,
    scratch_b: Vec<usize>,
    /// Rows waiting in the warm-start repair's queue.
    queued: Vec<bool>,
    /// Shape `(rows, cols)` of the last unit-capacity solve, whose state is kept for warm starts.
    warm_shape: Option<(usize, usize)>,
    /// Whether the engine's column duals are those of the last solve's columns (a unit-capacity
    /// solve with no more rows than columns).
    duals_current: bool,
}

/// How a solve starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Start {
    Cold,
    Warm,
}

impl Solver {
    /// A solver with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Solves from scratch (see [`super::solve`]).
    pub fn solve(&mut self, m: &CostMatrix) -> Result<Assignment, AssignError> {
        let mut out = Assignment::default();
        self.solve_into(m, &mut out)?;
        Ok(out)
    }

    /// Solves starting from the previous solve's column duals and matching, when the previous
    /// unit-capacity solve had the same shape (else from scratch). The matrix may have changed
    /// arbitrarily: the result is exact either way; it is faster when costs changed a little.
    pub fn solve_warm(&mut self, m: &CostMatrix) -> Result<Assignment, AssignError> {
        let mut out = Assignment::default();
        self.solve_warm_into(m, &mut out)?;
        Ok(out)
    }

    /// [`Solver::solve`] into an existing result, reusing its storage.
    pub fn solve_into(&mut self, m: &CostMatrix, out: &mut Assignment) -> Result<(), AssignError> {
        self.solve_unit(m, out, Start::Cold);
        Ok(())
    }

    /// [`Solver::solve_warm`] into an existing result, reusing its storage.
    pub fn solve_warm_into(
        &mut self,
        m: &CostMatrix,
        out: &mut Assignment,
    ) -> Result<(), AssignError> {
        self.solve_unit(m, out, Start::Warm);
        Ok(())
    }

    /// The column duals `v` of the last solve, when it was a unit-capacity solve of a matrix
    /// with no more rows than columns (else `None`). With each matched row's dual
    /// `u_i = c[i][col(i)] − v[col(i)]`, every reduced cost `c[i][j] − u_i − v_j` of a matched
    /// row is non-negative up to rounding, and every free column carries the largest dual:
    /// what a caller needs to certify the optimum against entries the matrix left out.
    pub fn column_duals(&self) -> Option<&[f64]> {
        self.duals_current.then_some(self.eng.v.as_slice())
    }

    /// Solves with target capacities (see [`super::solve_with_capacities`]). Always cold.
    pub fn solve_with_capacities(
        &mut self,
        m: &CostMatrix,
        caps: &[u32],
    ) -> Result<Assignment, AssignError> {
        let mut out = Assignment::default();
        self.solve_with_capacities_into(m, caps, &mut out)?;
        Ok(out)
    }

    /// [`Solver::solve_with_capacities`] into an existing result, reusing its storage.
    pub fn solve_with_capacities_into(
        &mut self,
        m: &CostMatrix,
        caps: &[u32],
        out: &mut Assignment,
    ) -> Result<(), AssignError> {
        if caps.len() != m.cols {
            return Err(AssignError::CapacityLength {
                cols: m.cols,
                got: caps.len(),
            });
        }
        if caps.iter().all(|&k| k == 1) {
            self.solve_unit(m, out, Start::Cold);
            return Ok(());
        }
        let (n, k) = (m.rows, m.cols);
        self.warm_shape = None;
        self.duals_current = false;
        self.eng.reset(n, k);
        self.capc.reset(caps);
        if k > 0 {
            for i in 0..n {
                // The outcome only matters to the matching itself, which the engine keeps.
                let _: Outcome = self.eng.augment(&m.data, k, &mut self.capc, i);
            }
        }
        fill_result(m, out, |r| self.eng.col4row.get(r).copied().unwrap_or(NONE));
        Ok(())
    }

    fn solve_unit(&mut self, m: &CostMatrix, out: &mut Assignment, start: Start) {
        let (rows, cols) = (m.rows, m.cols);
        self.duals_current = rows <= cols;
        if rows == 0 || cols == 0 {
            self.warm_shape = None;
            fill_result(m, out, |_| NONE);
            return;
        }
        let transposed = rows > cols;
        if transposed {
            transpose(&m.data, rows, cols, &mut self.tbuf);
        }
        let Self {
            eng,
            unit,
            tbuf,
            free_rows,
            scratch_a,
            scratch_b,
            queued,
            warm_shape,
            ..
        } = self;
        let (c, n, k): (&[f64], usize, usize) = if transposed {
            (tbuf.as_slice(), cols, rows)
        } else {
            (m.data.as_slice(), rows, cols)
        };

        let warm_ok = start == Start::Warm
            && *warm_shape == Some((rows, cols))
            && eng.col4row.len() == n
            && eng.v.len() == k
            && unit.row4col.len() == k
            && warm_repair(c, n, k, m.has_forbidden, eng, unit, scratch_b, queued);
        *warm_shape = Some((rows, cols));

        if warm_ok {
            unit.rebuild_free();
            eng.size_buffers(k);
            for i in 0..n {
                if eng.col4row[i] == NONE {
                    let _: Outcome = eng.augment(c, k, unit, i);
                }
            }
        } else {
            eng.reset(n, k);
            unit.reset(k);
            if n == k && !m.has_forbidden {
                init::jv_init(c, n, eng, unit, free_rows, scratch_a, scratch_b);
                unit.rebuild_free();
                for &i in free_rows.iter() {
                    let _: Outcome = eng.augment(c, k, unit, i);
                }
            } else {
                for i in 0..n {
                    let _: Outcome = eng.augment(c, k, unit, i);
                }
            }
        }

        if transposed {
            // Engine rows are targets here; `col4row[t]` is the robot holding target `t`.
            let robot_of_target = &eng.col4row;
            let target_of_robot = scratch_a;
            target_of_robot.clear();
            target_of_robot.resize(rows, NONE);
            for (t, &r) in robot_of_target.iter().enumerate() {
                if r != NONE {
                    target_of_robot[r] = t;
                }
            }
            fill_result(m, out, |r| target_of_robot[r]);
        } else {
            fill_result(m, out, |r| eng.col4row[r]);
        }
    }
}

/// Turns the previous solve's state into a valid starting point for matrix `c`: every kept match
/// is tight (its row's minimum reduced cost) under the kept duals, and where some columns may stay
/// free at the end (rectangular, or forbidden pairs) every free column carries the largest dual,
/// so that leaving it free stays optimal. Returns false when that does not settle quickly.
///
/// Square matrices without forbidden pairs just drop the matches that are no longer tight (their
/// columns need no common dual). Otherwise a match that went slack is re-tightened by raising its
/// column's dual (costs changed a little, so a little), as long as that stays below the free
/// columns' dual; only if it cannot is the row dropped and its column raised to the free level.
/// Raising a column makes it cheaper for the other rows, so those it now undercuts are checked
/// again (one column read, not a row sweep, decides which).
// The arguments are disjoint borrows of the solver's fields, split so each can be borrowed mutably.
#[allow(clippy::too_many_arguments)]
fn warm_repair(
    c: &[f64],
    n: usize,
    k: usize,
    has_forbidden: bool,
    eng: &mut Engine,
    unit: &mut UnitColumns,
    queue: &mut Vec<usize>,
    queued: &mut Vec<bool>,
) -> bool {
    if eng.v.iter().any(|x| !x.is_finite()) {
        return false;
    }
    if n == k && !has_forbidden {
        for i in 0..n {
            let j = eng.col4row[i];
            if j == NONE {
                continue;
            }
            let row = &c[i * k..(i + 1) * k];
            let (min, _) = kernels::min_reduced(row, &eng.v);
            if row[j] - eng.v[j] > min {
                eng.col4row[i] = NONE;
                unit.row4col[j] = NONE;
            }
        }
        return true;
    }
    let top = eng.v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for (vj, &r) in eng.v.iter_mut().zip(&unit.row4col) {
        if r == NONE {
            *vj = top;
        }
    }
    queue.clear();
    queue.extend((0..n).filter(|&i| eng.col4row[i] != NONE));
    queued.clear();
    queued.resize(n, false);
    for &i in queue.iter() {
        queued[i] = true;
    }
    let mut budget = WARM_SWEEPS_PER_ROW.saturating_mul(n);
    let mut head = 0;
    while head < queue.len() {
        let i = queue[head];
        head += 1;
        queued[i] = false;
        let j = eng.col4row[i];
        if j == NONE {
            continue;
        }
        if budget == 0 {
            return false;
        }
        budget -= 1;
        let row = &c[i * k..(i + 1) * k];
        let (min, _) = kernels::min_reduced(row, &eng.v);
        if row[j].is_finite() && row[j] - eng.v[j] <= min {
            continue;
        }
        // Re-tighten by raising v[j] to make row[j] - v[j] the minimum, if that is exact and
        // stays at or below the free columns' dual; else drop the match.
        let raised = row[j] - min;
        if row[j].is_finite() && min.is_finite() && row[j] - raised <= min && raised <= top {
            eng.v[j] = raised;
        } else {
            eng.col4row[i] = NONE;
            unit.row4col[j] = NONE;
            eng.v[j] = top;
        }
        // Column j got cheaper: queue the kept rows it now undercuts.
        for l in 0..n {
            let jl = eng.col4row[l];
            if l == i || jl == NONE || queued[l] {
                continue;
            }
            if c[l * k + j] - eng.v[j] < c[l * k + jl] - eng.v[jl] {
                queued[l] = true;
                queue.push(l);
            }
        }
    }
    true
}

/// Writes the result for a matrix given the target of each robot (`NONE` if left out).
fn fill_result(m: &CostMatrix, out: &mut Assignment, target_of: impl Fn(usize) -> usize) {
    out.row_to_col.clear();
    out.unassigned_rows.clear();
    let mut total = 0.0;
    for r in 0..m.rows {
        let t = target_of(r);
        if t == NONE {
            out.row_to_col.push(None);
            out.unassigned_rows.push(r);
        } else {
            out.row_to_col.push(Some(t));
            total += m.data[r * m.cols + t];
        }
    }
    out.total_cost = total;
}

/// Transposes a row-major `rows × cols` matrix into `out` (`cols × rows`), in tiles so both sides
/// stay in cache.
fn transpose(a: &[f64], rows: usize, cols: usize, out: &mut Vec<f64>) {
    const T: usize = 16;
    out.clear();
    out.resize(rows * cols, 0.0);
    for r0 in (0..rows).step_by(T) {
        for c0 in (0..cols).step_by(T) {
            for r in r0..(r0 + T).min(rows) {
                for c in c0..(c0 + T).min(cols) {
                    out[c * rows + r] = a[r * cols + c];
                }
            }
        }
    }
}
