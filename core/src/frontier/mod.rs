//! Frontier detection on ternary snapshots, kept incrementally, and clustering into targets.
//!
//! A **frontier cell** (B. Yamauchi, "A frontier-based approach for autonomous exploration",
//! IEEE CIRA 1997) is a known free cell with at least one *4-adjacent* unknown cell inside
//! the grid. 4-adjacency is used because it is what a robot's sensor must cross: a free cell
//! that touches unknown space only at a corner has no unknown face to look through. Cells
//! outside the grid do not count as unknown: the snapshot is assumed to cover everything that
//! was observed (the occupancy map grows before it is observed past its edge).
//!
//! Frontier cells are grouped into **targets** by 8-connected components; components smaller
//! than [`FrontierConfig::min_cluster_cells`] are dropped, and components larger than
//! [`FrontierConfig::max_target_cells`] are split into connected pieces of near-equal size by
//! breadth-first chunks. Each target has a viewpoint: a free cell with robot-radius clearance
//! from which the frontier can be seen (see [`cluster`]).
//!
//! Cell indices are row-major (`y · width + x`) `u32`s of the snapshot they came from; target
//! ids number targets in order of their smallest cell index. Both are stable within one
//! snapshot only.

mod cluster;

pub use cluster::cluster;

use crate::grid::{Cell, Grid, GridGeometry};

/// Why a frontier request was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrontierError {
    /// A configuration value is out of range; the message names it.
    #[error("invalid frontier configuration: {0}")]
    InvalidConfig(&'static str),
    /// The grid has more cells than a `u32` index can name.
    #[error("grid of {width}x{height} cells is too large for u32 cell indices")]
    GridTooLarge {
        /// Grid width, cells.
        width: u32,
        /// Grid height, cells.
        height: u32,
    },
    /// The snapshot's geometry differs from the one the frontier set was built for.
    #[error("grid geometry differs from the frontier map's; call update first")]
    GeometryMismatch,
    /// A frontier cell index does not belong to the grid, or the cell is not a frontier cell.
    #[error("cell index {0} is not a frontier cell of this grid")]
    NotAFrontierCell(u32),
}

/// Clustering and viewpoint parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrontierConfig {
    /// Components with fewer frontier cells are ignored (sensor noise, slivers). Default 5.
    pub min_cluster_cells: u32,
    /// Components with more cells are split into pieces of at most this many. Default 60
    /// (3 m of frontier at 0.05 m cells).
    pub max_target_cells: u32,
    /// Clearance a viewpoint needs from occupied cells, metres. Default 0.2.
    pub robot_radius_m: f64,
    /// How far from a target's centroid to look for a viewpoint when no frontier cell of the
    /// target has clearance, metres. Default 1.0.
    pub viewpoint_search_m: f64,
}

impl Default for FrontierConfig {
    fn default() -> Self {
        Self {
            min_cluster_cells: 5,
            max_target_cells: 60,
            robot_radius_m: 0.2,
            viewpoint_search_m: 1.0,
        }
    }
}

impl FrontierConfig {
    /// Checks the ranges: `max_target_cells ≥ 1`, radii finite and non-negative.
    pub fn validate(&self) -> Result<(), FrontierError> {
        if self.max_target_cells == 0 {
            return Err(FrontierError::InvalidConfig(
                "max_target_cells must be at least 1",
            ));
        }
        if !(self.robot_radius_m.is_finite() && self.robot_radius_m >= 0.0) {
            return Err(FrontierError::InvalidConfig(
                "robot_radius_m must be finite and non-negative",
            ));
        }
        if !(self.viewpoint_search_m.is_finite() && self.viewpoint_search_m >= 0.0) {
            return Err(FrontierError::InvalidConfig(
                "viewpoint_search_m must be finite and non-negative",
            ));
        }
        Ok(())
    }
}

/// Where a robot should stand to observe a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewpoint {
    /// Grid cell.
    pub cell: (i64, i64),
    /// Centre of that cell, world metres.
    pub world: [f64; 2],
}

/// One exploration target: a connected piece of frontier.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Position in the snapshot's sorted target list.
    pub id: u32,
    /// Frontier cell indices, ascending.
    pub cells: Vec<u32>,
    /// Mean of the cell centres, world metres.
    pub centroid: [f64; 2],
    /// Number of frontier cells.
    pub size_cells: u32,
    /// Larger side of the cells' bounding box, metres.
    pub extent_m: f64,
    /// A free cell with clearance from which the frontier is visible; `None` when no such cell
    /// lies within [`FrontierConfig::viewpoint_search_m`] of the centroid.
    pub viewpoint: Option<Viewpoint>,
}

pub use crate::grid::CellRect;

fn check_size(g: &GridGeometry) -> Result<(), FrontierError> {
    if g.len() > u32::MAX as usize {
        return Err(FrontierError::GridTooLarge {
            width: g.width,
            height: g.height,
        });
    }
    Ok(())
}

/// Whether `(x, y)` (inside the grid) is a frontier cell.
#[inline]
fn is_frontier_at(data: &[Cell], w: usize, h: usize, x: usize, y: usize) -> bool {
    let i = y * w + x;
    data[i] == Cell::Free
        && ((x > 0 && data[i - 1] == Cell::Unknown)
            || (x + 1 < w && data[i + 1] == Cell::Unknown)
            || (y > 0 && data[i - w] == Cell::Unknown)
            || (y + 1 < h && data[i + w] == Cell::Unknown))
}

/// All frontier cells of a snapshot, as ascending row-major indices.
pub fn find_frontier_cells(grid: &Grid<Cell>) -> Result<Vec<u32>, FrontierError> {
    check_size(grid.geometry())?;
    let (w, h) = (grid.width() as usize, grid.height() as usize);
    let data = grid.data();
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if is_frontier_at(data, w, h, x, y) {
                out.push((y * w + x) as u32);
            }
        }
    }
    Ok(out)
}

/// A set of grid cells as one bit per cell.
#[derive(Clone, PartialEq, Eq)]
pub(crate) struct BitGrid {
    words: Vec<u64>,
}

impl BitGrid {
    pub(crate) fn new(len: usize) -> Self {
        Self {
            words: vec![0; len.div_ceil(64)],
        }
    }

    #[inline]
    pub(crate) fn get(&self, i: usize) -> bool {
        self.words[i >> 6] >> (i & 63) & 1 == 1
    }

    #[inline]
    pub(crate) fn set(&mut self, i: usize, v: bool) {
        let m = 1u64 << (i & 63);
        if v {
            self.words[i >> 6] |= m;
        } else {
            self.words[i >> 6] &= !m;
        }
    }

    /// Set bits, ascending.
    pub(crate) fn ones(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for (wi, &word) in self.words.iter().enumerate() {
            let mut word = word;
            while word != 0 {
                let b = word.trailing_zeros();
                out.push((wi as u32) * 64 + b);
                word &= word - 1;
            }
        }
        out
    }

    fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }
}

/// How [`FrontierMap::update`] brought the map up to date.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateKind {
    /// Only the dirty rectangle (grown by one cell) was re-examined.
    Incremental,
    /// The snapshot's geometry changed (the map grew or moved), so every cell was re-examined.
    Rebuilt,
}

/// The frontier-cell set of a snapshot, kept up to date from the regions that change.
#[derive(Clone, PartialEq)]
pub struct FrontierMap {
    geometry: GridGeometry,
    bits: BitGrid,
}

impl std::fmt::Debug for FrontierMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrontierMap")
            .field("geometry", &self.geometry)
            .field("frontier_cells", &self.bits.count())
            .finish()
    }
}

impl FrontierMap {
    /// Detects every frontier cell of `grid`.
    pub fn new(grid: &Grid<Cell>) -> Result<Self, FrontierError> {
        check_size(grid.geometry())?;
        let g = *grid.geometry();
        let mut map = Self {
            geometry: g,
            bits: BitGrid::new(g.len()),
        };
        map.rescan(grid, 0, 0, g.width as usize, g.height as usize);
        Ok(map)
    }

    /// Geometry of the snapshot the set describes.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Brings the set up to date with `grid`, in which only cells inside `dirty` changed since
    /// the last update. Cells in `dirty` grown by one cell are re-examined (a cell's frontier
    /// status depends on its 4-neighbours). When `grid`'s geometry differs from the previous
    /// snapshot's (the map grew, possibly moving its origin, which renumbers every cell) the
    /// whole set is recomputed.
    pub fn update(
        &mut self,
        grid: &Grid<Cell>,
        dirty: CellRect,
    ) -> Result<UpdateKind, FrontierError> {
        if grid.geometry() != &self.geometry {
            *self = Self::new(grid)?;
            return Ok(UpdateKind::Rebuilt);
        }
        if let Some((x0, y0, x1, y1)) = dirty.expanded(1).clip_to(&self.geometry) {
            self.rescan(grid, x0, y0, x1, y1);
        }
        Ok(UpdateKind::Incremental)
    }

    fn rescan(&mut self, grid: &Grid<Cell>, x0: usize, y0: usize, x1: usize, y1: usize) {
        let (w, h) = (grid.width() as usize, grid.height() as usize);
        let data = grid.data();
        let unknown = Cell::Unknown as u8;
        let free = Cell::Free as u8;
        for y in y0..y1 {
            let row = &data[y * w..(y + 1) * w];
            // Missing rows and columns beyond the grid count as "not unknown" (see module docs).
            let below = if y > 0 {
                &data[(y - 1) * w..y * w]
            } else {
                row
            };
            let above = if y + 1 < h {
                &data[(y + 1) * w..(y + 2) * w]
            } else {
                row
            };
            let (below_ok, above_ok) = (y > 0, y + 1 < h);
            // Bits are gathered into whole words so each bitset word is written once.
            let mut x = x0;
            while x < x1 {
                let bit0 = (y * w + x) & 63;
                let n = (64 - bit0).min(x1 - x);
                let mut word = 0u64;
                for k in 0..n {
                    let xx = x + k;
                    let c = row[xx] as u8;
                    let left = xx > 0 && row[xx - 1] as u8 == unknown;
                    let right = xx + 1 < w && row[xx + 1] as u8 == unknown;
                    let down = below_ok & (below[xx] as u8 == unknown);
                    let up = above_ok & (above[xx] as u8 == unknown);
                    let f = (c == free) & (left | right | down | up);
                    word |= (f as u64) << (bit0 + k);
                }
                let mask = if n == 64 {
                    u64::MAX
                } else {
                    ((1u64 << n) - 1) << bit0
                };
                let wi = (y * w + x) >> 6;
                self.bits.words[wi] = (self.bits.words[wi] & !mask) | word;
                x += n;
            }
        }
    }

    /// Whether `(x, y)` is a frontier cell.
    pub fn contains(&self, x: i64, y: i64) -> bool {
        self.geometry.index(x, y).is_some_and(|i| self.bits.get(i))
    }

    /// Number of frontier cells.
    pub fn len(&self) -> usize {
        self.bits.count()
    }

    /// True when there is no frontier left.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frontier cell indices, ascending.
    pub fn cells(&self) -> Vec<u32> {
        self.bits.ones()
    }

    /// Clusters the current frontier into targets. `grid` must be the snapshot of the last
    /// update (its geometry is checked; its contents are used for viewpoints).
    pub fn targets(
        &self,
        grid: &Grid<Cell>,
        config: &FrontierConfig,
    ) -> Result<Vec<Target>, FrontierError> {
        if grid.geometry() != &self.geometry {
            return Err(FrontierError::GeometryMismatch);
        }
        cluster::cluster_bits(grid, &self.bits, &self.bits.ones(), config)
    }
}

#[cfg(test)]
mod tests;
