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

#[cfg(test)]
mod tests {
    use super::*;

    fn geom() -> GridGeometry {
        GridGeometry {
            width: 4,
            height: 3,
            resolution: 0.5,
            origin: [-1.0, 2.0],
        }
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
