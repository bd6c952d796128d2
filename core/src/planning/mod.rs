//! Path costs on ternary snapshots: inflation by the robot radius, one-to-all cost fields,
//! point-to-point A*, path extraction and line-of-sight smoothing.
//!
//! Moves are 8-connected with lengths `resolution` and `√2·resolution` metres; a diagonal move
//! is allowed only when both orthogonal cells it squeezes between are traversable (no corner
//! cutting). Entering a cell costs the move length times the cell's factor: 1 for known free
//! cells, the configured penalty for unknown cells under [`UnknownPolicy::Penalty`].
//! Unreachable cells have cost `f64::INFINITY` and paths to them are `None`; there are no
//! sentinel values.

mod astar;
mod bucket;
mod field;
mod inflate;
mod smooth;

pub use astar::{AStar, AStarStatus, astar};
pub use field::{CostField, FieldSearch};
pub use inflate::{
    Passage, TightBand, Traversability, UnknownPolicy, disc_offsets, inflate, inflate_banded,
    reinflate_banded,
};
pub use smooth::{path_length, segment_clear, smooth_path};

/// Why a planning request was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanningError {
    /// The robot radius was negative or not finite.
    #[error("robot radius must be finite and non-negative, got {0} m")]
    InvalidRadius(f64),
    /// The unknown-cell penalty was below 1 or not finite (a factor below 1 would make the
    /// octile heuristic inadmissible and unknown space cheaper than known free space).
    #[error("unknown-cell penalty factor must be finite and at least 1, got {0}")]
    InvalidPenalty(f64),
    /// A cell named by the caller lies outside the grid.
    #[error("cell ({x}, {y}) lies outside the {width}x{height} grid")]
    OutsideGrid {
        /// Cell x.
        x: i64,
        /// Cell y.
        y: i64,
        /// Grid width, cells.
        width: u32,
        /// Grid height, cells.
        height: u32,
    },
    /// The start cell is blocked (an obstacle, inflated, or unknown under a blocking policy).
    #[error("start cell ({x}, {y}) is not traversable")]
    StartBlocked {
        /// Cell x.
        x: i64,
        /// Cell y.
        y: i64,
    },
    /// Two inputs that must describe the same grid do not.
    #[error("grid geometries differ")]
    GeometryMismatch,
    /// The grid is too large to index with `u32` after padding.
    #[error("grid of {width}x{height} cells is too large")]
    GridTooLarge {
        /// Grid width, cells.
        width: u32,
        /// Grid height, cells.
        height: u32,
    },
}

/// A path of grid cells from a start to a goal, both included.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// Cells in travel order.
    pub cells: Vec<(i64, i64)>,
    /// Cost of the path, metres (times the unknown-cell penalty where it crosses unknown cells).
    pub cost: f64,
}

/// The eight moves as `(dx, dy)`: four orthogonal first, then four diagonal. Indices into this
/// table are what cost fields store as parent directions.
pub(crate) const MOVES: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];

/// Octile distance between two cells, in cells: the length of the shortest 8-connected path on
/// an empty grid, and so a lower bound (admissible and consistent heuristic) for every path.
pub fn octile(a: (i64, i64), b: (i64, i64)) -> f64 {
    let dx = (a.0 - b.0).unsigned_abs() as f64;
    let dy = (a.1 - b.1).unsigned_abs() as f64;
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) + std::f64::consts::SQRT_2 * lo
}

#[cfg(test)]
mod tests;
