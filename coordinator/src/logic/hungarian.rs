//! The exact strategy: the round's cost matrix, solved by `cairn_core::assign`.

use super::LogicError;
use super::costs::RoundTable;

/// Keeps the solver's state across rounds (warm start where the solver offers it).
#[derive(Debug, Clone, Default)]
pub(super) struct Solver {}

impl Solver {
    /// Minimum-cost assignment of `cost_ij = path_ij − ig_scale·IG_j − keep_bonus·[j = keep_i]`.
    ///
    /// When rows outnumber columns every column gets capacity `⌈rows / cols⌉`, so every robot
    /// that can reach something gets a target. Rows that reach nothing come back `None`.
    pub(super) fn assign(
        &mut self,
        table: &RoundTable,
        ig_scale: f64,
        keep: &[Option<usize>],
        keep_bonus: f64,
    ) -> Result<Vec<Option<usize>>, LogicError> {
        let n = table.robots.len();
        let m = table.cols();
        if n == 0 || m == 0 {
            return Ok(vec![None; n]);
        }
        let mut costs = Vec::with_capacity(n * m);
        for i in 0..n {
            for j in 0..m {
                let p = table.path(i, j);
                let c = if p.is_finite() {
                    let bonus = if keep.get(i).copied().flatten() == Some(j) {
                        keep_bonus
                    } else {
                        0.0
                    };
                    p - ig_scale * table.gains[j] - bonus
                } else {
                    f64::INFINITY
                };
                costs.push(c);
            }
        }
        let capacity = n.div_ceil(m) as u32;
        solve(&costs, n, m, capacity)
    }
}

/// Solves the `n × m` row-major matrix with every column of capacity `capacity`.
fn solve(
    costs: &[f64],
    n: usize,
    m: usize,
    capacity: u32,
) -> Result<Vec<Option<usize>>, LogicError> {
    let matrix = cairn_core::assign::CostMatrix::new(n, m, costs.to_vec())
        .map_err(|e| LogicError::Solver(e.to_string()))?;
    let solution = if capacity > 1 {
        let caps = vec![capacity; m];
        cairn_core::assign::solve_with_capacities(&matrix, &caps)
    } else {
        cairn_core::assign::solve(&matrix)
    }
    .map_err(|e| LogicError::Solver(e.to_string()))?;
    Ok(solution.row_to_col)
}
