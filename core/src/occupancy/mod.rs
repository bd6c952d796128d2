//! Log-odds occupancy mapping in growing tiles, one layer per robot, merged by a join.
//!
//! # Model
//!
//! Each cell holds the log-odds `l = ln(p / (1 - p))` of being occupied; `l = 0` (p = 0.5) is the
//! prior and means *unknown*. A laser beam is a binary Bayes filter update in log-odds form
//! (H. Moravec and A. Elfes, "High resolution maps from wide angle sonar", ICRA 1985; S. Thrun,
//! W. Burgard and D. Fox, *Probabilistic Robotics*, MIT Press, 2005, ch. 9):
//! `l += l_free` for every cell the beam crosses before its end point, `l += l_occ` in the cell of
//! the end point, nothing beyond it; every update is clamped to `[l_min, l_max]` so that a cell
//! can change its mind (the clamping of A. Hornung, K. M. Wurm, M. Bennewitz, C. Stachniss and
//! W. Burgard, "OctoMap: an efficient probabilistic 3D mapping framework based on octrees",
//! Autonomous Robots 34(3), 2013). A reading at or beyond the range limit, or a dropout
//! (NaN or +inf), clears the beam up to the limit and marks nothing occupied. See
//! [`SensorModel`] for the defaults and [`OccupancyMap::insert_scan`] for the exact rules.
//!
//! Log-odds are stored as fixed-point integers ([`LOGODDS_SCALE`] units per nat, `i16`). Integer
//! arithmetic is what makes the merged map a pure function of its inputs: sums of integers do not
//! depend on their order, sums of floats do.
//!
//! # Storage
//!
//! Cells live in square tiles of [`TILE_SIZE`]² cells, allocated on first write and keyed by
//! signed tile coordinates ([`TileKey`]) in `BTreeMap`s, so the map grows in every direction and
//! iterates in a fixed order. Cell `(x, y)` is the square `origin + [x, x+1) · resolution` (and
//! likewise in y); the origin and resolution are fixed when the map is made.
//!
//! # Layers and merging
//!
//! Every observation lives in exactly one *layer*: the layer of the robot that made it. A robot
//! inserts its scans into its own layer, whose tiles carry a version that the robot bumps on every
//! change; versions come from one counter per layer (the layer *clock*), so "everything since
//! version v" is a range query. Peers exchange whole tiles as [`TileDelta`]s. A map keeps, for
//! each `(robot, tile)`, the tile with the highest version it has seen. Taking the maximum is a
//! semilattice join: applying a set of deltas in any order, any grouping, with any duplicates
//! gives the same held set, hence the same map (tested bit for bit).
//!
//! The fused value of a cell is `clamp(Σ_layers l_layer, l_min, l_max)`. Summing treats the layers
//! as independent evidence, which they are: one robot's readings appear only in its own layer,
//! and a layer is *replaced* (never added again) when a newer version arrives, so receiving a
//! tile twice, or a newer version of it, never counts a reading twice. Two robots that see the
//! same wall are two independent measurements, and the sum rightly grows more certain. What the
//! sum cannot undo is a robot's own error, e.g. a wall smeared by bad odometry: that evidence is
//! counted once, at its face value. The per-layer clamp bounds how much any single robot can
//! contribute, and the final clamp keeps the fused map in the same range as a single layer.
//!
//! Sync: [`OccupancyMap::digest`] lists what a map holds, [`OccupancyMap::missing_from`] says
//! what to ask a peer for, [`OccupancyMap::newer_than`] what to send it.
//!
//! # Exports
//!
//! Dense windows as log-odds (`Grid<f32>`, 0.0 = unknown), ternary cells (`Grid<Cell>`), ROS
//! values (`Grid<i8>`, -1 unknown, 0..100) and PNG; a [`Mirror`] refreshes a dense copy inside a
//! dirty rectangle; [`OccupancyMap::entropy`] sums cell entropies (map entropy as in J. Sturm,
//! *Visual Navigation for Flying Robots*, TU München lecture notes, 2013).
//!
//! # Determinism
//!
//! No hashing, no clock, no randomness; every iteration is over `BTreeMap`s or in row-major order.
//! The same scans and deltas give the same bytes on every run.

mod export;
mod merge;
mod model;
mod rebuild;
mod rejoin;
mod store;
#[cfg(test)]
mod tests;

pub use crate::fleet::RobotId;
pub use export::{
    CellThresholds, EntropyReport, FixedThresholds, MAX_EXPORT_CELLS, Mirror, MirrorRefresh,
};
pub use merge::{ApplyOutcome, DigestEntry, TileDelta};
pub use model::{LOGODDS_SCALE, Scan, SensorModel};
pub use rebuild::LayerRebuild;
pub use rejoin::{OwnMerge, REJOIN_GAP};
pub use store::{MapLimits, OccupancyMap, ScanUpdate};

/// Cells along one edge of a tile.
pub const TILE_SIZE: i64 = 64;
/// `log2(TILE_SIZE)`.
const TILE_SHIFT: u32 = 6;
/// Cells in one tile.
pub const TILE_CELLS: usize = (TILE_SIZE * TILE_SIZE) as usize;
/// Largest absolute tile coordinate a map accepts (2^20 tiles of 64 cells: ±3 350 km at 5 cm).
pub const MAX_TILE_COORD: i32 = 1 << 20;

/// Signed coordinates of a tile: tile `(x, y)` holds cells `x·64 .. x·64+63` (and likewise in y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TileKey {
    /// Tile column.
    pub x: i32,
    /// Tile row.
    pub y: i32,
}

impl TileKey {
    /// The tile holding cell `(cx, cy)`. Cells beyond the `i32` tile range saturate; such tiles
    /// are outside [`MAX_TILE_COORD`] and refused wherever they could be created.
    #[inline]
    pub fn of_cell(cx: i64, cy: i64) -> TileKey {
        let sat = |v: i64| (v >> TILE_SHIFT).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
        TileKey {
            x: sat(cx),
            y: sat(cy),
        }
    }

    /// Whether both coordinates are within ±[`MAX_TILE_COORD`].
    #[inline]
    pub fn in_range(self) -> bool {
        self.x.unsigned_abs() <= MAX_TILE_COORD as u32
            && self.y.unsigned_abs() <= MAX_TILE_COORD as u32
    }

    /// The cells of this tile.
    pub fn rect(self) -> CellRect {
        let (x0, y0) = (self.x as i64 * TILE_SIZE, self.y as i64 * TILE_SIZE);
        CellRect {
            x0,
            y0,
            x1: x0 + TILE_SIZE,
            y1: y0 + TILE_SIZE,
        }
    }
}

/// Which cells of one tile changed: bit `x` of word `y` stands for the tile's cell `(x, y)`
/// (row 0 at the bottom, as in the tile's cell array). Lets a caller refresh what it derives
/// from the map (mirrors) for just those cells instead of the whole tile.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct TileMask(pub [u64; TILE_SIZE as usize]);

impl TileMask {
    /// No cell.
    pub const EMPTY: TileMask = TileMask([0; TILE_SIZE as usize]);
    /// Every cell.
    pub const FULL: TileMask = TileMask([u64::MAX; TILE_SIZE as usize]);

    /// Marks the cell with row-major index `c` (`y·64 + x`).
    #[inline(always)]
    pub fn set(&mut self, c: usize) {
        self.0[c >> TILE_SHIFT] |= 1 << (c & (TILE_SIZE as usize - 1));
    }

    /// Whether the cell with row-major index `c` is marked.
    #[inline]
    pub fn contains(&self, c: usize) -> bool {
        self.0[c >> TILE_SHIFT] & (1 << (c & (TILE_SIZE as usize - 1))) != 0
    }

    /// Marked cells.
    pub fn count(&self) -> u32 {
        self.0.iter().map(|w| w.count_ones()).sum()
    }

    /// Whether no cell is marked.
    pub fn is_empty(&self) -> bool {
        self.0.iter().all(|&w| w == 0)
    }

    /// The marked cells' row-major indices (`y·64 + x`), ascending.
    pub fn cells(&self) -> impl Iterator<Item = usize> + '_ {
        self.0.iter().enumerate().flat_map(|(y, &word)| {
            let mut bits = word;
            std::iter::from_fn(move || {
                (bits != 0).then(|| {
                    let x = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    (y << TILE_SHIFT) | x
                })
            })
        })
    }
}

impl std::fmt::Debug for TileMask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "TileMask({} cells)", self.count())
    }
}

pub use crate::grid::CellRect;

impl TileKey {
    /// The tiles the rectangle overlaps, in `TileKey` order (empty rectangle: none).
    pub fn covering(rect: &CellRect) -> Vec<TileKey> {
        if rect.is_empty() {
            return Vec::new();
        }
        let lo = TileKey::of_cell(rect.x0, rect.y0);
        let hi = TileKey::of_cell(rect.x1 - 1, rect.y1 - 1);
        let mut out = Vec::new();
        for x in lo.x..=hi.x {
            for y in lo.y..=hi.y {
                out.push(TileKey { x, y });
            }
        }
        out
    }
}

/// Everything that can go wrong in this module. Nothing is changed when an error is returned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OccupancyError {
    /// The resolution must be finite and positive, the origin finite.
    #[error("invalid map geometry: resolution {resolution} m, origin {origin:?}")]
    InvalidGeometry {
        /// Given resolution, metres.
        resolution: f64,
        /// Given origin, metres.
        origin: [f64; 2],
    },
    /// A sensor model, threshold or limit parameter is unusable.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// Which parameter.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A pose with a non-finite component.
    #[error("pose {0:?} is not finite")]
    InvalidPose([f64; 3]),
    /// A scan whose header cannot be used.
    #[error("invalid scan: {0}")]
    InvalidScan(String),
    /// A scan or delta would reach tiles beyond the map's extent (±`limit` tiles, at most
    /// ±[`MAX_TILE_COORD`]).
    #[error("tile ({x}, {y}) is beyond the map's extent of ±{limit} tiles")]
    TileOutOfRange {
        /// Tile column.
        x: i64,
        /// Tile row.
        y: i64,
        /// The extent, tiles.
        limit: i32,
    },
    /// A delta's cell array does not have `TILE_CELLS` entries.
    #[error("delta has {got} cells, expected {expected}")]
    CellCount {
        /// Required count.
        expected: usize,
        /// Count received.
        got: usize,
    },
    /// A delta cell lies outside the clamping range `[min, max]` (fixed-point).
    #[error("delta cell {index} has log-odds {value}, outside [{min}, {max}]")]
    ValueOutOfRange {
        /// Row-major index within the tile.
        index: usize,
        /// The offending value.
        value: i16,
        /// Lowest allowed.
        min: i16,
        /// Highest allowed.
        max: i16,
    },
    /// Version 0 means "nothing" and cannot be sent.
    #[error("delta version 0 is reserved")]
    ZeroVersion,
    /// The robot's layer clock is at `u64::MAX` (a delta of its own layer put it there), so a
    /// scan has no new version to give the tiles it changes.
    #[error("the layer clock of robot {robot} is exhausted")]
    ClockExhausted {
        /// Whose layer.
        robot: RobotId,
    },
    /// Accepting this would exceed the map's robot limit.
    #[error("more than {limit} robot layers")]
    TooManyRobots {
        /// The limit.
        limit: usize,
    },
    /// Accepting this would exceed the map's tile limit.
    #[error("more than {limit} layer tiles")]
    TooManyTiles {
        /// The limit.
        limit: usize,
    },
    /// An export window too large to allocate.
    #[error("window of {cells} cells exceeds the export limit of {limit}")]
    WindowTooLarge {
        /// Cells asked for.
        cells: i64,
        /// Largest allowed.
        limit: i64,
    },
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
}
