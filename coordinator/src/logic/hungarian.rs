//! The exact strategy: the round's cost matrix, solved by `cairn_core::assign`.

use super::LogicError;
use super::costs::RoundTable;

/// Keeps the solver's buffers and the cost matrix's storage across rounds (a 100 × 5000 round
/// would otherwise allocate and fault in two fresh 4 MB matrices). Every solve is cold, so the
/// result does not depend on earlier rounds.
#[derive(Debug, Clone, Default)]
pub(super) struct Solver {
    core: cairn_core::assign::Solver,
    costs: Vec<f64>,
}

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
        let mut costs = std::mem::take(&mut self.costs);
        costs.clear();
        costs.reserve(n * m);
        for (i, row) in table.path_cost.chunks_exact(m).enumerate() {
            let at = costs.len();
            costs.extend(row.iter().zip(&table.gains).map(|(&p, &g)| {
                if p.is_finite() {
                    p - ig_scale * g
                } else {
                    f64::INFINITY
                }
            }));
            // `c − 0` is `c` exactly, so subtracting the bonus only where it applies gives the
            // same costs as subtracting `bonus·[j = keep_i]` everywhere.
            if let Some(j) = keep.get(i).copied().flatten()
                && row.get(j).is_some_and(|p| p.is_finite())
            {
                costs[at + j] -= keep_bonus;
            }
        }
        let capacity = n.div_ceil(m) as u32;
        let matrix = cairn_core::assign::CostMatrix::new(n, m, costs)
            .map_err(|e| LogicError::Solver(e.to_string()))?;
        let solution = if capacity > 1 {
            let caps = vec![capacity; m];
            self.core.solve_with_capacities(&matrix, &caps)
        } else {
            self.core.solve(&matrix)
        };
        self.costs = matrix.into_data();
        Ok(solution
            .map_err(|e| LogicError::Solver(e.to_string()))?
            .row_to_col)
    }
}
