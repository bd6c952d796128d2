//! Dense 2-D grids and their placement in the world.
//!
//! [`Grid<T>`] is the plain container every algorithm in the core works on: world maps, ternary
//! snapshots for planning and frontiers, log-odds windows, cost fields. Storage is row-major with
//! row 0 at the bottom (smallest `y`), so `index = y * width + x` and world `y` grows with the row.

use std::fmt;

/// Where a grid lies in the world and how fine it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeometry {
    /// Cells along x.
    pub width: u32,
    /// Cells along y.
    pub height: u32,
    /// Edge length of one square cell, metres.
    pub resolution: f64,
    /// World coordinates (metres) of the lower-left corner of cell `(0, 0)`.
    pub origin: [f64; 2],
}

impl GridGeometry {
    /// `width × height` cells of `resolution` metres, cell `(0, 0)`'s lower-left corner at
    /// `origin` (world metres).
    pub const fn new(width: u32, height: u32, resolution: f64, origin: [f64; 2]) -> Self {
        Self {
            width,
            height,
            resolution,
            origin,
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// True when the grid has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether `(x, y)` names a cell of this grid.
    #[inline]
    pub fn contains(&self, x: i64, y: i64) -> bool {
        x >= 0 && y >= 0 && x < self.width as i64 && y < self.height as i64
    }

    /// Row-major index of `(x, y)`, or `None` when outside.
    #[inline]
    pub fn index(&self, x: i64, y: i64) -> Option<usize> {
        self.contains(x, y)
            .then(|| y as usize * self.width as usize + x as usize)
    }

    /// Cell coordinates of an index.
    #[inline]
    pub fn coords(&self, index: usize) -> (u32, u32) {
        let w = self.width as usize;
        ((index % w) as u32, (index / w) as u32)
    }

    /// Continuous grid coordinates (in cells, cell `(x, y)` spans `[x, x+1) × [y, y+1)`) of a
    /// world point.
    #[inline]
    pub fn world_to_grid(&self, wx: f64, wy: f64) -> [f64; 2] {
        [
            (wx - self.origin[0]) / self.resolution,
            (wy - self.origin[1]) / self.resolution,
        ]
    }

    /// The cell containing a world point (it may lie outside the grid).
    #[inline]
    pub fn world_to_cell(&self, wx: f64, wy: f64) -> (i64, i64) {
        let [gx, gy] = self.world_to_grid(wx, wy);
        (gx.floor() as i64, gy.floor() as i64)
    }

    /// World coordinates of the centre of cell `(x, y)`.
    #[inline]
    pub fn cell_center(&self, x: i64, y: i64) -> [f64; 2] {
        [
            self.origin[0] + (x as f64 + 0.5) * self.resolution,
            self.origin[1] + (y as f64 + 0.5) * self.resolution,
        ]
    }
}

/// A rectangle of cells, half-open: `x0 <= x < x1`, `y0 <= y < y1`. Empty when `x1 <= x0` or
/// `y1 <= y0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct CellRect {
    /// First column.
    pub x0: i64,
    /// First row.
    pub y0: i64,
    /// One past the last column.
    pub x1: i64,
    /// One past the last row.
    pub y1: i64,
}

impl CellRect {
    /// The rectangle of the single cell `(x, y)`.
    pub fn cell(x: i64, y: i64) -> CellRect {
        CellRect {
            x0: x,
            y0: y,
            x1: x + 1,
            y1: y + 1,
        }
    }

    /// True when the rectangle holds no cell.
    pub fn is_empty(&self) -> bool {
        self.x1 <= self.x0 || self.y1 <= self.y0
    }

    /// Columns (0 when empty).
    pub fn width(&self) -> i64 {
        (self.x1 - self.x0).max(0)
    }

    /// Rows (0 when empty).
    pub fn height(&self) -> i64 {
        (self.y1 - self.y0).max(0)
    }

    /// Number of cells.
    pub fn area(&self) -> i64 {
        self.width().saturating_mul(self.height())
    }

    /// Whether cell `(x, y)` is inside.
    pub fn contains(&self, x: i64, y: i64) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }

    /// Whether `other` lies entirely inside (an empty `other` always does).
    pub fn contains_rect(&self, other: &CellRect) -> bool {
        other.is_empty()
            || (other.x0 >= self.x0
                && other.x1 <= self.x1
                && other.y0 >= self.y0
                && other.y1 <= self.y1)
    }

    /// The smallest rectangle holding both (an empty side is ignored).
    pub fn union(&self, other: &CellRect) -> CellRect {
        if self.is_empty() {
            return *other;
        }
        if other.is_empty() {
            return *self;
        }
        CellRect {
            x0: self.x0.min(other.x0),
            y0: self.y0.min(other.y0),
            x1: self.x1.max(other.x1),
            y1: self.y1.max(other.y1),
        }
    }

    /// The cells in both (possibly empty).
    pub fn intersection(&self, other: &CellRect) -> CellRect {
        CellRect {
            x0: self.x0.max(other.x0),
            y0: self.y0.max(other.y0),
            x1: self.x1.min(other.x1),
            y1: self.y1.min(other.y1),
        }
    }

    /// Grows the rectangle by `cells` on every side.
    pub fn expanded(&self, cells: i64) -> CellRect {
        CellRect {
            x0: self.x0 - cells,
            y0: self.y0 - cells,
            x1: self.x1 + cells,
            y1: self.y1 + cells,
        }
    }

    /// Clipped to a grid, as `usize` bounds `(x0, y0, x1, y1)`; `None` when empty after clipping.
    pub fn clip_to(&self, g: &GridGeometry) -> Option<(usize, usize, usize, usize)> {
        let x0 = self.x0.max(0);
        let y0 = self.y0.max(0);
        let x1 = self.x1.min(g.width as i64);
        let y1 = self.y1.min(g.height as i64);
        (x0 < x1 && y0 < y1).then_some((x0 as usize, y0 as usize, x1 as usize, y1 as usize))
    }
}

/// What is known about a cell, in the three-valued form planners and frontiers use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
#[repr(u8)]
pub enum Cell {
    /// Never observed (ROS value -1).
    #[default]
    Unknown = 0,
    /// Observed free (ROS value below the free threshold).
    Free = 1,
    /// Observed occupied (ROS value above the occupied threshold).
    Occupied = 2,
}

impl Cell {
    /// The ROS `nav_msgs/OccupancyGrid` value: -1 unknown, 0 free, 100 occupied.
    pub fn to_ros(self) -> i8 {
        match self {
            Cell::Unknown => -1,
            Cell::Free => 0,
            Cell::Occupied => 100,
        }
    }
}

/// A dense grid of `T` placed in the world by its [`GridGeometry`].
#[derive(Clone, PartialEq)]
pub struct Grid<T> {
    geometry: GridGeometry,
    data: Vec<T>,
}

impl<T: fmt::Debug> fmt::Debug for Grid<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Grid")
            .field("geometry", &self.geometry)
            .field("cells", &self.data.len())
            .finish()
    }
}

impl<T: Clone> Grid<T> {
    /// A grid with every cell set to `value`.
    pub fn filled(geometry: GridGeometry, value: T) -> Self {
        Self {
            data: vec![value; geometry.len()],
            geometry,
        }
    }
}

impl<T> Grid<T> {
    /// Wraps row-major data (row 0 at the bottom). Returns `None` if the length does not match.
    pub fn from_vec(geometry: GridGeometry, data: Vec<T>) -> Option<Self> {
        (data.len() == geometry.len()).then_some(Self { geometry, data })
    }

    /// Placement and size.
    #[inline]
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Cells along x.
    #[inline]
    pub fn width(&self) -> u32 {
        self.geometry.width
    }

    /// Cells along y.
    #[inline]
    pub fn height(&self) -> u32 {
        self.geometry.height
    }

    /// Cell size, metres.
    #[inline]
    pub fn resolution(&self) -> f64 {
        self.geometry.resolution
    }

    /// Row-major cells, row 0 at the bottom.
    #[inline]
    pub fn data(&self) -> &[T] {
        &self.data
    }

    /// Mutable row-major cells.
    #[inline]
    pub fn data_mut(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// Consumes the grid, returning its cells.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }

    /// The cell at `(x, y)`, or `None` when outside.
    #[inline]
    pub fn get(&self, x: i64, y: i64) -> Option<&T> {
        self.geometry.index(x, y).map(|i| &self.data[i])
    }

    /// The cell at `(x, y)` mutably, or `None` when outside.
    #[inline]
    pub fn get_mut(&mut self, x: i64, y: i64) -> Option<&mut T> {
        self.geometry.index(x, y).map(|i| &mut self.data[i])
    }

    /// Builds a grid of the same geometry by mapping every cell.
    pub fn map<U>(&self, f: impl FnMut(&T) -> U) -> Grid<U> {
        Grid {
            geometry: self.geometry,
            data: self.data.iter().map(f).collect(),
        }
    }
}

impl Grid<Cell> {
    /// The fraction of this map's known cells (free or occupied) whose class `truth` has at the
    /// cell's centre, whatever the two grids' geometries; cells outside `truth` count as
    /// wrong. `None` if nothing is known. How a SLAM map is judged against the true map.
    pub fn agreement(&self, truth: &Grid<Cell>) -> Option<f64> {
        let (mut known, mut right) = (0usize, 0usize);
        for (i, &c) in self.data.iter().enumerate() {
            if c == Cell::Unknown {
                continue;
            }
            known += 1;
            let (x, y) = self.geometry.coords(i);
            let [wx, wy] = self.geometry.cell_center(i64::from(x), i64::from(y));
            let (tx, ty) = truth.geometry.world_to_cell(wx, wy);
            right += usize::from(truth.get(tx, ty) == Some(&c));
        }
        (known > 0).then(|| right as f64 / known as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agreement_counts_known_cells_that_match_the_truth() {
        let geo = |res: f64| GridGeometry::new(4, 1, res, [0.0, 0.0]);
        let truth = Grid::from_vec(
            geo(1.0),
            vec![Cell::Free, Cell::Free, Cell::Occupied, Cell::Free],
        )
        .expect("4 cells");
        let map = Grid::from_vec(
            geo(1.0),
            vec![Cell::Free, Cell::Occupied, Cell::Occupied, Cell::Unknown],
        )
        .expect("4 cells");
        assert_eq!(map.agreement(&truth), Some(2.0 / 3.0));
        assert_eq!(
            Grid::filled(geo(1.0), Cell::Unknown).agreement(&truth),
            None
        );
        // A finer map over the same ground: each half cell judged at its own centre.
        let fine = Grid::from_vec(
            GridGeometry::new(2, 1, 0.5, [2.0, 0.0]),
            vec![Cell::Occupied; 2],
        )
        .expect("2 cells");
        assert_eq!(fine.agreement(&truth), Some(1.0));
    }

    fn geom() -> GridGeometry {
        GridGeometry::new(4, 3, 0.5, [-1.0, 2.0])
    }

    #[test]
    fn index_and_coords_round_trip() {
        let g = geom();
        for i in 0..g.len() {
            let (x, y) = g.coords(i);
            assert_eq!(g.index(x as i64, y as i64), Some(i));
        }
        assert_eq!(g.index(4, 0), None);
        assert_eq!(g.index(0, -1), None);
    }

    #[test]
    fn world_and_cell_agree() {
        let g = geom();
        assert_eq!(g.world_to_cell(-1.0, 2.0), (0, 0));
        assert_eq!(g.world_to_cell(-0.51, 2.49), (0, 0));
        assert_eq!(g.world_to_cell(-0.5, 2.5), (1, 1));
        let c = g.cell_center(2, 1);
        assert_eq!(g.world_to_cell(c[0], c[1]), (2, 1));
    }

    #[test]
    fn from_vec_checks_length() {
        assert!(Grid::from_vec(geom(), vec![0u8; 12]).is_some());
        assert!(Grid::from_vec(geom(), vec![0u8; 11]).is_none());
    }
}
