//! Exact minimum-cost assignment of robots (rows) to targets (columns).
//!
//! Every coordination round solves a dense robot × target cost matrix. [`solve`] returns a
//! minimum-cost assignment of maximum size:
//! - rectangular either way, solved natively (never padded to a square): the smaller side is
//!   matched completely when forbidden pairs allow it;
//! - `+inf` marks a forbidden pair; when not every robot can get a target the assignment is still
//!   as large as possible, of minimum cost among those, and [`Assignment::unassigned_rows`] says
//!   who is left out; NaN and `-inf` are input errors;
//! - [`solve_with_capacities`] lets target `j` take up to `caps[j]` robots without copying its
//!   column;
//! - deterministic: the same matrix gives the same assignment (rows are inserted in index order,
//!   ties go to the lowest column index reached first).
//!
//! The problem is the linear assignment problem of the Hungarian method (H. W. Kuhn, Naval
//! Research Logistics Quarterly, 1955; J. Munkres, J. SIAM, 1957). Method: shortest augmenting
//! paths (Dijkstra over columns on dense arrays, in the manner of R. Jonker and A. Volgenant,
//! "A shortest augmenting path algorithm for dense and sparse linear assignment problems",
//! Computing 38, 1987, and D. F. Crouse's rectangular variant, "On implementing 2D rectangular
//! assignment algorithms", IEEE Transactions on Aerospace and Electronic Systems 52(4), 2016),
//! with the Jonker–Volgenant initialisation
//! (column reduction, reduction transfer, augmenting row reduction on a budget) on square
//! matrices. Every step is a contiguous sweep of one cost row against the column arrays, run as
//! AVX-512 or AVX2 vector code where the CPU has it (bit-identical to the portable code). A search
//! ends at a free column tied with the minimum label instead of settling the tie first (integer
//! costs have many ties). [`Solver`] keeps its buffers and column duals between calls;
//! [`Solver::solve_warm`] starts from the previous round's duals and matching, re-tightening
//! matches that went slack by raising their column's dual.
//!
//! Exactness: the result is optimal up to floating-point rounding of the reduced costs; on
//! integer-valued costs (|c| small enough that every sum stays below 2^53) every operation is
//! exact, so the optimum is exact too.

mod engine;
mod init;
mod kernels;
mod solver;

use thiserror::Error;

pub use solver::Solver;

/// Largest finite cost magnitude accepted. Reduced costs add and subtract a handful of costs and
/// duals; this bound keeps all of them finite.
pub const MAX_ABS_COST: f64 = 1e300;

/// Why a cost matrix or a solve request was rejected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AssignError {
    /// `data.len()` is not `rows * cols`.
    #[error("cost matrix is {rows}x{cols} but has {len} values")]
    DataLength {
        /// Rows declared.
        rows: usize,
        /// Columns declared.
        cols: usize,
        /// Values given.
        len: usize,
    },
    /// `rows * cols` does not fit in memory addressing.
    #[error("cost matrix of {rows}x{cols} is too large")]
    TooLarge {
        /// Rows declared.
        rows: usize,
        /// Columns declared.
        cols: usize,
    },
    /// A cost is NaN.
    #[error("cost at row {row}, column {col} is NaN")]
    NotANumber {
        /// Row of the offending cost.
        row: usize,
        /// Column of the offending cost.
        col: usize,
    },
    /// A cost is `-inf` (only `+inf`, a forbidden pair, is allowed).
    #[error("cost at row {row}, column {col} is -inf; use +inf to forbid a pair")]
    NegativeInfinity {
        /// Row of the offending cost.
        row: usize,
        /// Column of the offending cost.
        col: usize,
    },
    /// A finite cost exceeds [`MAX_ABS_COST`] in magnitude.
    #[error("cost {value:e} at row {row}, column {col} exceeds the supported magnitude 1e300")]
    OutOfRange {
        /// Row of the offending cost.
        row: usize,
        /// Column of the offending cost.
        col: usize,
        /// The cost.
        value: f64,
    },
    /// The capacity list does not have one entry per column.
    #[error("{got} capacities given for {cols} columns")]
    CapacityLength {
        /// Columns of the matrix.
        cols: usize,
        /// Capacities given.
        got: usize,
    },
}

/// A dense, validated, row-major cost matrix: `rows` robots × `cols` targets.
///
/// Entries are finite (|c| <= [`MAX_ABS_COST`]) or `+inf` (forbidden pair).
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
    has_forbidden: bool,
}

impl CostMatrix {
    /// Validates `data` (row-major, `rows * cols` values) as a cost matrix.
    pub fn new(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self, AssignError> {
        let len = rows
            .checked_mul(cols)
            .ok_or(AssignError::TooLarge { rows, cols })?;
        if data.len() != len {
            return Err(AssignError::DataLength {
                rows,
                cols,
                len: data.len(),
            });
        }
        let mut has_forbidden = false;
        const CHUNK: usize = 64;
        for (c, chunk) in data.chunks(CHUNK).enumerate() {
            // Branch-free tests per chunk for the common cases (they vectorise): all finite, or
            // finite and forbidden (sparse matrices are mostly +inf); the slow path below names
            // the first problem, in order.
            let usable = chunk.iter().fold(true, |ok, &x| {
                ok & ((x.abs() <= MAX_ABS_COST) | (x == f64::INFINITY))
            });
            if usable {
                if !has_forbidden {
                    has_forbidden = chunk.iter().fold(false, |f, &x| f | (x == f64::INFINITY));
                }
                continue;
            }
            for (i, &x) in chunk.iter().enumerate() {
                if x.abs() <= MAX_ABS_COST {
                    continue;
                }
                let k = c * CHUNK + i;
                let (row, col) = (k / cols, k % cols);
                if x.is_nan() {
                    return Err(AssignError::NotANumber { row, col });
                }
                if x == f64::INFINITY {
                    has_forbidden = true;
                } else if x == f64::NEG_INFINITY {
                    return Err(AssignError::NegativeInfinity { row, col });
                } else {
                    return Err(AssignError::OutOfRange { row, col, value: x });
                }
            }
        }
        Ok(Self {
            rows,
            cols,
            data,
            has_forbidden,
        })
    }

    /// Builds a matrix from `f(row, col)`, validated as in [`CostMatrix::new`].
    pub fn from_fn(
        rows: usize,
        cols: usize,
        mut f: impl FnMut(usize, usize) -> f64,
    ) -> Result<Self, AssignError> {
        rows.checked_mul(cols)
            .ok_or(AssignError::TooLarge { rows, cols })?;
        let mut data = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                data.push(f(r, c));
            }
        }
        Self::new(rows, cols, data)
    }

    /// Number of rows (robots).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns (targets).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The costs, row-major.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    /// Cost of assigning `row` to `col` (`None` outside the matrix).
    pub fn get(&self, row: usize, col: usize) -> Option<f64> {
        (row < self.rows && col < self.cols).then(|| self.data[row * self.cols + col])
    }

    /// One row of costs (`None` outside the matrix).
    pub fn row(&self, row: usize) -> Option<&[f64]> {
        (row < self.rows).then(|| &self.data[row * self.cols..(row + 1) * self.cols])
    }

    /// Whether any pair is forbidden (`+inf`).
    pub fn has_forbidden(&self) -> bool {
        self.has_forbidden
    }

    /// Gives the costs back.
    pub fn into_data(self) -> Vec<f64> {
        self.data
    }
}

/// The result of a solve.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Assignment {
    /// Target of each robot, `None` for robots left out.
    pub row_to_col: Vec<Option<usize>>,
    /// Robots left out, in increasing order.
    pub unassigned_rows: Vec<usize>,
    /// Sum of the original costs of the assigned pairs (summed in row order).
    pub total_cost: f64,
}

impl Assignment {
    /// Number of assigned robots.
    pub fn assigned(&self) -> usize {
        self.row_to_col.len() - self.unassigned_rows.len()
    }

    /// The assigned `(row, col)` pairs in row order.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.row_to_col
            .iter()
            .enumerate()
            .filter_map(|(r, c)| c.map(|c| (r, c)))
    }
}

/// Minimum-cost maximum assignment, each target taking at most one robot.
pub fn solve(m: &CostMatrix) -> Result<Assignment, AssignError> {
    Solver::new().solve(m)
}

/// Minimum-cost maximum assignment where target `j` takes up to `caps[j]` robots (0 closes it).
pub fn solve_with_capacities(m: &CostMatrix, caps: &[u32]) -> Result<Assignment, AssignError> {
    Solver::new().solve_with_capacities(m, caps)
}

#[cfg(test)]
mod validation_tests {
    use super::*;

    #[test]
    fn the_first_bad_cost_is_named_past_the_first_chunk() {
        // 3 × 100 = 300 costs: several validation chunks; +inf only marks forbidden pairs.
        let mut data = vec![1.0; 300];
        data[70] = f64::INFINITY;
        let m = CostMatrix::new(3, 100, data.clone()).unwrap();
        assert!(m.has_forbidden());
        data[250] = f64::NEG_INFINITY;
        data[130] = f64::NAN;
        assert_eq!(
            CostMatrix::new(3, 100, data.clone()),
            Err(AssignError::NotANumber { row: 1, col: 30 })
        );
        data[130] = 2e300;
        assert!(matches!(
            CostMatrix::new(3, 100, data.clone()),
            Err(AssignError::OutOfRange {
                row: 1,
                col: 30,
                ..
            })
        ));
        data[130] = 1.0;
        assert_eq!(
            CostMatrix::new(3, 100, data),
            Err(AssignError::NegativeInfinity { row: 2, col: 50 })
        );
        assert!(
            !CostMatrix::new(3, 100, vec![-1e300; 300])
                .unwrap()
                .has_forbidden()
        );
    }
}
