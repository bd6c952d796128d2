//! Tile storage, layers and scan insertion.

use std::collections::BTreeMap;
use std::fmt;

use super::model::{MAX_RANGE_CELLS, Quantized};
use super::rejoin::{OwnTrack, Xf};
use super::{
    CellRect, LOGODDS_SCALE, OccupancyError, RobotId, Scan, SensorModel, TILE_CELLS, TILE_SHIFT,
    TILE_SIZE, TileKey, TileMask,
};
use crate::GridGeometry;
use crate::raycast::traverse;

/// Resource limits that keep a map bounded against runaway or hostile input.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `max_robots` | 1024 | layers a map holds |
/// | `max_layer_tiles` | 65 536 | tiles over all layers (8 KiB each: 512 MiB) |
/// | `max_tile` | [`super::MAX_TILE_COORD`] | largest \|tile x\| or \|tile y\|: the map's extent |
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapLimits {
    /// Most robot layers.
    pub max_robots: usize,
    /// Most tiles summed over all layers.
    pub max_layer_tiles: usize,
    /// Largest |x| or |y| of a tile (at most [`super::MAX_TILE_COORD`]): scans and deltas that
    /// reach beyond are refused before anything grows.
    pub max_tile: i32,
}

impl Default for MapLimits {
    fn default() -> Self {
        MapLimits {
            max_robots: 1024,
            max_layer_tiles: 1 << 16,
            max_tile: super::MAX_TILE_COORD,
        }
    }
}

impl MapLimits {
    /// Limits whose extent is the square of half-width `half_width` metres around the map
    /// origin at `resolution` (rounded out to whole tiles, capped at
    /// [`super::MAX_TILE_COORD`]).
    pub fn with_extent(self, half_width: f64, resolution: f64) -> MapLimits {
        let tiles = (half_width / (resolution * TILE_SIZE as f64)).ceil();
        let max_tile = if tiles.is_finite() && tiles >= 0.0 {
            tiles.min(f64::from(super::MAX_TILE_COORD)) as i32
        } else {
            super::MAX_TILE_COORD
        };
        MapLimits { max_tile, ..self }
    }

    /// Whether `tile` lies within the extent.
    pub fn contains(&self, tile: TileKey) -> bool {
        let max = self.max_tile.clamp(0, super::MAX_TILE_COORD).unsigned_abs();
        tile.x.unsigned_abs() <= max && tile.y.unsigned_abs() <= max
    }

    /// The refusal of `tile`, outside the extent.
    pub(crate) fn outside(&self, tile: TileKey) -> OccupancyError {
        OccupancyError::TileOutOfRange {
            x: tile.x.into(),
            y: tile.y.into(),
            limit: self.max_tile.clamp(0, super::MAX_TILE_COORD),
        }
    }
}

/// What one [`OccupancyMap::insert_scan`] changed.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ScanUpdate {
    /// Every cell the scan touched lies inside (a superset of the cells whose value changed;
    /// empty when no beam was usable). Refresh mirrors and frontiers over it.
    pub dirty: CellRect,
    /// Tiles of the robot's layer whose content changed (their version is now `version`),
    /// sorted. These are the tiles to send to peers.
    pub tiles: Vec<TileKey>,
    /// The layer's clock after the scan: the version of every tile in `tiles`.
    pub version: u64,
    /// For each of `tiles`, in the same order, the cells whose value changed. Only their
    /// fused values (and so whatever is derived from them) can differ from before the scan.
    pub cells: Vec<TileMask>,
}

/// One tile of one robot's layer.
#[derive(Debug, Clone)]
pub(crate) struct LayerTile {
    /// Bumped (to the layer clock) whenever the content changes; never 0 once stored.
    pub version: u64,
    /// Fixed-point log-odds, row-major within the tile, row 0 at the bottom.
    pub cells: Box<[i16; TILE_CELLS]>,
    /// What this process did to the tile (tracked layers only, once it scanned the tile): see
    /// [`super::rejoin`].
    pub own: Option<Box<OwnTrack>>,
}

/// One robot's observations.
#[derive(Debug, Clone, Default)]
pub(crate) struct Layer {
    /// Highest version in the layer (or applied to it).
    pub clock: u64,
    pub tiles: BTreeMap<TileKey, LayerTile>,
    /// Whether this process's updates are tracked for a rejoin (the own layer; see
    /// [`super::rejoin`]).
    pub tracked: bool,
    /// Tracked layers: the clock right after the first copy of an earlier start's tile was
    /// merged (0: none yet). Versions this process makes from then on are above it.
    pub learned_at: u64,
}

/// The fused view of one tile: per cell the exact integer sum of all layers.
#[derive(Debug, Clone)]
pub(crate) struct FusedTile {
    pub sum: Box<[i32; TILE_CELLS]>,
    /// Cells with a non-zero sum (known cells).
    pub known: u32,
}

impl FusedTile {
    pub(crate) fn new() -> FusedTile {
        FusedTile {
            sum: zeroed(),
            known: 0,
        }
    }

    /// Moves cell `c` by `delta`, keeping `known` right.
    #[inline(always)]
    pub(crate) fn add(&mut self, c: usize, delta: i32) {
        let old = self.sum[c];
        let new = old + delta;
        self.sum[c] = new;
        self.known = self.known + u32::from(new != 0) - u32::from(old != 0);
    }
}

/// A zeroed tile array.
pub(crate) fn zeroed<T: Copy + Default + fmt::Debug>() -> Box<[T; TILE_CELLS]> {
    vec![T::default(); TILE_CELLS]
        .into_boxed_slice()
        .try_into()
        .expect("the vector has exactly TILE_CELLS elements")
}

/// Row-major index of cell `(cx, cy)` within its tile (two's complement `&` is a floor modulo).
#[inline(always)]
pub(crate) fn cell_index(cx: i64, cy: i64) -> usize {
    (((cy & 63) << TILE_SHIFT) | (cx & 63)) as usize
}

/// A log-odds occupancy map: per-robot layers of growing tiles and their fused sum.
///
/// See the [module docs](super) for the model, the merge law and the determinism guarantees.
#[derive(Clone)]
pub struct OccupancyMap {
    pub(crate) resolution: f64,
    pub(crate) origin: [f64; 2],
    pub(crate) model: SensorModel,
    pub(crate) q: Quantized,
    pub(crate) limits: MapLimits,
    pub(crate) layers: BTreeMap<RobotId, Layer>,
    pub(crate) fused: BTreeMap<TileKey, FusedTile>,
    /// Tiles over all layers.
    pub(crate) layer_tiles: usize,
    /// Per-scan working memory, reused between scans; not part of the map's state.
    scratch: Scratch,
}

impl fmt::Debug for OccupancyMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("OccupancyMap")
            .field("resolution", &self.resolution)
            .field("origin", &self.origin)
            .field("model", &self.model)
            .field("robots", &self.layers.len())
            .field("layer_tiles", &self.layer_tiles)
            .field("fused_tiles", &self.fused.len())
            .finish()
    }
}

impl OccupancyMap {
    /// An empty map with the default [`SensorModel`] and [`MapLimits`]. `resolution` is the cell
    /// edge in metres; `origin` the world point (metres) of cell `(0, 0)`'s lower-left corner.
    pub fn new(resolution: f64, origin: [f64; 2]) -> Result<OccupancyMap, OccupancyError> {
        OccupancyMap::with_model(
            resolution,
            origin,
            SensorModel::default(),
            MapLimits::default(),
        )
    }

    /// An empty map with a given model and limits.
    pub fn with_model(
        resolution: f64,
        origin: [f64; 2],
        model: SensorModel,
        limits: MapLimits,
    ) -> Result<OccupancyMap, OccupancyError> {
        if !(resolution.is_finite() && resolution > 0.0 && origin.iter().all(|v| v.is_finite())) {
            return Err(OccupancyError::InvalidGeometry { resolution, origin });
        }
        let q = model.quantize()?;
        if model.max_range / resolution > MAX_RANGE_CELLS {
            return Err(OccupancyError::InvalidParameter {
                name: "max_range",
                reason: format!("more than {MAX_RANGE_CELLS} cells at this resolution"),
            });
        }
        Ok(OccupancyMap {
            resolution,
            origin,
            model,
            q,
            limits,
            layers: BTreeMap::new(),
            fused: BTreeMap::new(),
            layer_tiles: 0,
            scratch: Scratch::default(),
        })
    }

    /// Cell edge length, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// World coordinates (metres) of the lower-left corner of cell `(0, 0)`.
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }

    /// The sensor model scans are inserted with.
    pub fn model(&self) -> &SensorModel {
        &self.model
    }

    /// The resource limits.
    pub fn limits(&self) -> MapLimits {
        self.limits
    }

    /// The cell containing a world point.
    pub fn world_to_cell(&self, wx: f64, wy: f64) -> (i64, i64) {
        (
            ((wx - self.origin[0]) / self.resolution).floor() as i64,
            ((wy - self.origin[1]) / self.resolution).floor() as i64,
        )
    }

    /// World coordinates of the centre of cell `(x, y)`.
    pub fn cell_center(&self, x: i64, y: i64) -> [f64; 2] {
        [
            self.origin[0] + (x as f64 + 0.5) * self.resolution,
            self.origin[1] + (y as f64 + 0.5) * self.resolution,
        ]
    }

    /// The geometry of a dense grid covering `rect` (sizes saturate at `u32::MAX`).
    pub fn geometry_of(&self, rect: &CellRect) -> GridGeometry {
        GridGeometry {
            width: rect.width().min(u32::MAX as i64) as u32,
            height: rect.height().min(u32::MAX as i64) as u32,
            resolution: self.resolution,
            origin: [
                self.origin[0] + rect.x0 as f64 * self.resolution,
                self.origin[1] + rect.y0 as f64 * self.resolution,
            ],
        }
    }

    /// The robots with a layer, in id order.
    pub fn robots(&self) -> Vec<RobotId> {
        self.layers.keys().copied().collect()
    }

    /// The clock of a robot's layer: the highest version it holds (0 for no layer).
    pub fn layer_clock(&self, robot: RobotId) -> u64 {
        self.layers.get(&robot).map_or(0, |l| l.clock)
    }

    /// Fused fixed-point log-odds of a cell, clamped ([`LOGODDS_SCALE`] units per nat).
    #[inline]
    pub fn fused_fixed(&self, x: i64, y: i64) -> i32 {
        self.fused
            .get(&TileKey::of_cell(x, y))
            .map_or(0, |t| self.clamp(t.sum[cell_index(x, y)]))
    }

    /// Fused log-odds of a cell, nats (0.0 = unknown).
    pub fn logodds_at(&self, x: i64, y: i64) -> f32 {
        self.fused_fixed(x, y) as f32 / LOGODDS_SCALE
    }

    /// Fused probability of a cell being occupied (0.5 = unknown).
    pub fn probability_at(&self, x: i64, y: i64) -> f64 {
        let l = f64::from(self.logodds_at(x, y));
        1.0 / (1.0 + (-l).exp())
    }

    /// One layer's log-odds of a cell, nats (0.0 where that robot saw nothing).
    pub fn layer_logodds_at(&self, robot: RobotId, x: i64, y: i64) -> f32 {
        self.layers
            .get(&robot)
            .and_then(|l| l.tiles.get(&TileKey::of_cell(x, y)))
            .map_or(0.0, |t| {
                f32::from(t.cells[cell_index(x, y)]) / LOGODDS_SCALE
            })
    }

    #[inline(always)]
    pub(crate) fn clamp(&self, sum: i32) -> i32 {
        sum.clamp(i32::from(self.q.min), i32::from(self.q.max))
    }

    /// Inserts one scan into `robot`'s layer. `pose` is the robot's `[x, y, yaw]` in the world
    /// (metres, radians); the laser sits at [`SensorModel::sensor_offset`] from it.
    ///
    /// Rules, per scan:
    /// - a beam with a return at `r <= max_range` adds `l_occ` to the cell of its end point, and
    ///   `l_free` to every other cell it crosses (see [`crate::raycast`] for which cells);
    /// - a return beyond `max_range` but below `range_max` clears up to `max_range`; a max-range
    ///   reading or a dropout clears up to `min(max_range, range_max)` if `clear_on_dropout`;
    ///   nothing is ever marked beyond a beam's end;
    /// - each cell is updated at most once per scan, and a cell that any beam of this scan hit is
    ///   not also cleared by another beam of it (hits beat passes, as in OctoMap), so overlapping
    ///   beams near the robot do not count the same free space hundreds of times.
    ///
    /// Errors (nothing changed): non-finite pose, bad scan header, a beam reaching beyond
    /// the extent ([`MapLimits::max_tile`]), the robot/tile limits, or a layer clock at
    /// `u64::MAX`.
    pub fn insert_scan(
        &mut self,
        robot: RobotId,
        pose: [f64; 3],
        scan: &Scan,
    ) -> Result<ScanUpdate, OccupancyError> {
        if !pose.iter().all(|v| v.is_finite()) {
            return Err(OccupancyError::InvalidPose(pose));
        }
        scan.validate()?;
        let sensor = self.sensor_in_grid(pose);
        if !(sensor.0.iter().all(|v| v.is_finite()) && sensor.1.is_finite()) {
            return Err(OccupancyError::InvalidPose(pose));
        }
        let sc = &mut self.scratch;
        sc.collect_beams(sensor, scan, &self.model, self.resolution);
        if sc.beams.is_empty() {
            return Ok(ScanUpdate {
                dirty: CellRect::default(),
                tiles: Vec::new(),
                version: self.layer_clock(robot),
                cells: Vec::new(),
            });
        }
        let dirty = sc.bounds;
        let lo = TileKey::of_cell(dirty.x0, dirty.y0);
        let hi = TileKey::of_cell(dirty.x1 - 1, dirty.y1 - 1);
        for t in [lo, hi] {
            if !self.limits.contains(t) {
                return Err(self.limits.outside(t));
            }
        }
        let window_tiles = (hi.x - lo.x + 1) as usize * (hi.y - lo.y + 1) as usize;
        if self.layer_tiles + window_tiles > self.limits.max_layer_tiles {
            return Err(OccupancyError::TooManyTiles {
                limit: self.limits.max_layer_tiles,
            });
        }
        if !self.layers.contains_key(&robot) && self.layers.len() >= self.limits.max_robots {
            return Err(OccupancyError::TooManyRobots {
                limit: self.limits.max_robots,
            });
        }
        // The changed tiles get version `clock + 1`; there is none after `u64::MAX` (reachable
        // only through a delta of this layer at that version).
        if self.layers.get(&robot).is_some_and(|l| l.clock == u64::MAX) {
            return Err(OccupancyError::ClockExhausted { robot });
        }

        let layer = self.layers.entry(robot).or_default();
        let fused = &mut self.fused;
        let q = self.q;
        sc.begin(lo, hi);
        // Two passes mark the cells this scan updates, each once, in bitmaps over the window:
        // the beams cross the same cells near the robot many times, and marking is one load
        // and one store. A third pass applies the updates tile by tile in row-major order, so
        // the tiles' arrays are walked in memory order instead of along the beams. Each cell
        // gets exactly one update whatever the order, so the order does not change the result.
        let mut done = std::mem::take(&mut sc.done);
        let mut hit = std::mem::take(&mut sc.hit);
        let beams = std::mem::take(&mut sc.beams);
        let (x0, y0, ntx, start) = (sc.x0, sc.y0, sc.ntx, sc.start);
        let word_of = |cx: i64, cy: i64| {
            let lx = (cx - x0) as usize;
            let ly = (cy - y0) as usize;
            (ly * ntx + (lx >> TILE_SHIFT), 1u64 << (lx & 63))
        };
        // Pass 1: hits, so that pass 2 cannot clear a cell some beam of this scan hit.
        for b in beams.iter().filter(|b| b.hit) {
            let (w, bit) = word_of(b.cell.0, b.cell.1);
            done[w] |= bit;
            hit[w] |= bit;
        }
        // Pass 2: free space along every beam; a hit cell stays a hit.
        for b in &beams {
            traverse(start, b.free_end, |cx, cy| {
                let (w, bit) = word_of(cx, cy);
                done[w] |= bit;
                true
            });
        }
        // Pass 3: the updates, tile by tile.
        let nty = done.len() / (ntx * TILE_SIZE as usize);
        for ty in 0..nty {
            for tx in 0..ntx {
                for r in 0..TILE_SIZE as usize {
                    let w = (ty * TILE_SIZE as usize + r) * ntx + tx;
                    let mut bits = done[w];
                    while bits != 0 {
                        let b = bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        let inc = if hit[w] >> b & 1 == 1 { q.occ } else { q.free };
                        sc.apply(
                            layer,
                            fused,
                            (tx << TILE_SHIFT) | b,
                            (ty << TILE_SHIFT) | r,
                            inc,
                            &q,
                        );
                    }
                }
            }
        }
        sc.done = done;
        sc.hit = hit;
        sc.beams = beams;
        let (changed, created) = sc.finish(layer, fused);
        self.layer_tiles += created;
        let (tiles, cells) = changed.into_iter().unzip();
        Ok(ScanUpdate {
            dirty,
            tiles,
            version: layer.clock,
            cells,
        })
    }

    /// The laser's position in continuous grid coordinates, and its yaw.
    fn sensor_in_grid(&self, pose: [f64; 3]) -> ([f64; 2], f64) {
        let [ox, oy, oyaw] = self.model.sensor_offset;
        let (s, c) = pose[2].sin_cos();
        let wx = pose[0] + c * ox - s * oy;
        let wy = pose[1] + s * ox + c * oy;
        (
            [
                (wx - self.origin[0]) / self.resolution,
                (wy - self.origin[1]) / self.resolution,
            ],
            pose[2] + oyaw,
        )
    }
}

/// "No active tile" in [`Scratch::slot`].
const NONE: u32 = u32::MAX;

/// One usable beam, in grid coordinates.
#[derive(Debug, Clone, Copy)]
struct Beam {
    end: [f64; 2],
    /// Where clearing stops: `end`, or short of it for a grazing beam
    /// ([`SensorModel::angular_sigma`]).
    free_end: [f64; 2],
    cell: (i64, i64),
    hit: bool,
    /// Index of the reading in the scan.
    index: usize,
}

/// A tile taken out of the maps while a scan writes into it.
#[derive(Debug)]
struct Active {
    key: TileKey,
    layer: LayerTile,
    fused: FusedTile,
    /// The cells whose value changed (none: the tile did not change).
    mask: TileMask,
    new_layer_tile: bool,
    new_fused_tile: bool,
}

/// Per-scan working memory: the beams, and a dense window of tile slots over the scan's
/// bounding box so that a cell update is index arithmetic, not a tree lookup.
#[derive(Debug, Default)]
struct Scratch {
    beams: Vec<Beam>,
    start: [f64; 2],
    /// Bounding box of the sensor cell and all beam end cells.
    bounds: CellRect,
    /// Window origin, cells (tile-aligned).
    x0: i64,
    y0: i64,
    /// Window width, tiles.
    ntx: usize,
    /// Window tile → index into `active`, or `NONE`.
    slot: Vec<u32>,
    active: Vec<Active>,
    /// One bit per window cell: updated by this scan. A tile row of 64 cells is one word, so
    /// the window row `ly` starts at word `ly * ntx`.
    done: Vec<u64>,
    /// Same layout as `done`: the cells some beam of this scan ends in with a hit.
    hit: Vec<u64>,
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Scratch::default()
    }
}

impl Scratch {
    /// Classifies the readings into beams (see [`OccupancyMap::insert_scan`]) and computes their
    /// bounding box.
    fn collect_beams(
        &mut self,
        (start, yaw): ([f64; 2], f64),
        scan: &Scan,
        model: &SensorModel,
        resolution: f64,
    ) {
        self.beams.clear();
        self.start = start;
        let reach = model.max_range.min(scan.range_max);
        let sx = start[0].floor() as i64;
        let sy = start[1].floor() as i64;
        let (mut x0, mut y0, mut x1, mut y1) = (sx, sy, sx, sy);
        for (i, &r) in scan.ranges.iter().enumerate() {
            let r = f64::from(r);
            let (len, hit) = if r.is_nan() || r == f64::INFINITY || r >= scan.range_max {
                if !model.clear_on_dropout {
                    continue;
                }
                (reach, false)
            } else if r < scan.range_min {
                // Also -inf: "too close" in REP 117.
                continue;
            } else if r > model.max_range {
                (model.max_range, false)
            } else {
                (r, true)
            };
            let angle = yaw + scan.angle_min + i as f64 * scan.angle_increment;
            let (s, c) = angle.sin_cos();
            let d = len / resolution;
            let end = [start[0] + d * c, start[1] + d * s];
            if !(end[0].is_finite() && end[1].is_finite()) {
                // Only reachable with coordinates near f64::MAX; such a beam has no cell.
                continue;
            }
            let cell = (end[0].floor() as i64, end[1].floor() as i64);
            x0 = x0.min(cell.0);
            y0 = y0.min(cell.1);
            x1 = x1.max(cell.0);
            y1 = y1.max(cell.1);
            self.beams.push(Beam {
                end,
                free_end: end,
                cell,
                hit,
                index: i,
            });
        }
        if model.angular_sigma > 0.0 {
            self.shorten_grazing(start, model.angular_sigma);
        }
        self.bounds = CellRect {
            x0,
            y0,
            x1: x1.saturating_add(1),
            y1: y1.saturating_add(1),
        };
    }

    /// Stops the clearing of every hit beam `2·σ·r / tan α` before its end, α being the angle
    /// between the beam and the surface through its end point and the nearer end point of the
    /// neighbouring readings (see [`SensorModel`]). A beam without a neighbouring hit keeps its
    /// full length. The nearer neighbour is taken so that a beam through a gap is measured
    /// against the surface it hit, not against the gap's edge.
    fn shorten_grazing(&mut self, start: [f64; 2], sigma: f64) {
        let n = self.beams.len();
        for k in 0..n {
            let b = self.beams[k];
            if !b.hit {
                continue;
            }
            let neighbour = |j: usize| {
                let o = self.beams[j];
                (o.hit && o.index.abs_diff(b.index) == 1).then_some(o.end)
            };
            let d2 = |p: [f64; 2]| (p[0] - b.end[0]).powi(2) + (p[1] - b.end[1]).powi(2);
            let prev = k.checked_sub(1).and_then(neighbour);
            let next = (k + 1 < n).then(|| neighbour(k + 1)).flatten();
            let other = match (prev, next) {
                (Some(p), Some(q)) => Some(if d2(p) <= d2(q) { p } else { q }),
                (p, q) => p.or(q),
            };
            let Some(o) = other else {
                continue;
            };
            let (tx, ty) = (o[0] - b.end[0], o[1] - b.end[1]);
            let (ux, uy) = (b.end[0] - start[0], b.end[1] - start[1]);
            let r = ux.hypot(uy);
            let t = tx.hypot(ty);
            if r <= 0.0 || t <= 0.0 {
                continue;
            }
            // |sin α| and |cos α| between the beam and the surface tangent.
            let sin = (ux * ty - uy * tx).abs() / (r * t);
            let cos = (ux * tx + uy * ty).abs() / (r * t);
            let cut = if sin <= 1e-9 {
                r
            } else {
                (2.0 * sigma * r * cos / sin).min(r)
            };
            let f = (r - cut) / r;
            self.beams[k].free_end = [start[0] + ux * f, start[1] + uy * f];
        }
    }

    /// Sets up the tile window `lo..=hi` (already range-checked).
    fn begin(&mut self, lo: TileKey, hi: TileKey) {
        self.x0 = i64::from(lo.x) << TILE_SHIFT;
        self.y0 = i64::from(lo.y) << TILE_SHIFT;
        self.ntx = (hi.x - lo.x + 1) as usize;
        let nty = (hi.y - lo.y + 1) as usize;
        self.slot.clear();
        self.slot.resize(self.ntx * nty, NONE);
        self.done.clear();
        self.done.resize(self.ntx * nty * TILE_SIZE as usize, 0);
        self.hit.clear();
        self.hit.resize(self.ntx * nty * TILE_SIZE as usize, 0);
        self.active.clear();
    }

    /// Applies `inc` to window cell `(lx, ly)`, once per scan.
    #[inline]
    fn apply(
        &mut self,
        layer: &mut Layer,
        fused: &mut BTreeMap<TileKey, FusedTile>,
        lx: usize,
        ly: usize,
        inc: i16,
        q: &Quantized,
    ) {
        let s = (ly >> TILE_SHIFT) * self.ntx + (lx >> TILE_SHIFT);
        let c = ((ly & 63) << TILE_SHIFT) | (lx & 63);
        let mut a = self.slot[s];
        if a == NONE {
            a = self.activate(s, layer, fused, q);
        }
        let t = &mut self.active[a as usize];
        if let Some(own) = t.layer.own.as_deref_mut() {
            // Every update counts, also one the clamp swallows: it matters for another start.
            own.xf[c].add(inc, q);
        }
        let old = t.layer.cells[c];
        let new = (i32::from(old) + i32::from(inc)).clamp(i32::from(q.min), i32::from(q.max));
        if new != i32::from(old) {
            t.layer.cells[c] = new as i16;
            t.fused.add(c, new - i32::from(old));
            t.mask.set(c);
        }
    }

    /// Takes the tiles of slot `s` out of the maps (or makes them) into `active`.
    #[cold]
    fn activate(
        &mut self,
        s: usize,
        layer: &mut Layer,
        fused: &mut BTreeMap<TileKey, FusedTile>,
        q: &Quantized,
    ) -> u32 {
        let key = TileKey {
            x: ((self.x0 >> TILE_SHIFT) + (s % self.ntx) as i64) as i32,
            y: ((self.y0 >> TILE_SHIFT) + (s / self.ntx) as i64) as i32,
        };
        let (mut layer_tile, new_layer_tile) = match layer.tiles.remove(&key) {
            Some(t) => (t, false),
            None => (
                LayerTile {
                    version: 0,
                    cells: zeroed(),
                    own: None,
                },
                true,
            ),
        };
        if layer.tracked && layer_tile.own.is_none() {
            // Untouched by this process so far: whatever it holds came from an earlier start
            // (its version is that copy's), or nothing.
            layer_tile.own = Some(Box::new(OwnTrack {
                first: 0,
                pre_last: 0,
                base: layer_tile.version,
                xf: vec![Xf::identity(q); TILE_CELLS].into_boxed_slice(),
            }));
        }
        let (fused_tile, new_fused_tile) = match fused.remove(&key) {
            Some(t) => (t, false),
            None => (FusedTile::new(), true),
        };
        let a = self.active.len() as u32;
        self.active.push(Active {
            key,
            layer: layer_tile,
            fused: fused_tile,
            mask: TileMask::EMPTY,
            new_layer_tile,
            new_fused_tile,
        });
        self.slot[s] = a;
        a
    }

    /// Puts the active tiles back, bumping the versions of changed ones. Returns the changed
    /// tiles (sorted) with their changed cells, and how many layer tiles were created.
    fn finish(
        &mut self,
        layer: &mut Layer,
        fused: &mut BTreeMap<TileKey, FusedTile>,
    ) -> (Vec<(TileKey, TileMask)>, usize) {
        let any = self.active.iter().any(|a| !a.mask.is_empty());
        if any {
            layer.clock += 1;
        }
        let mut changed = Vec::new();
        let mut created = 0;
        for mut a in self.active.drain(..) {
            let changed_tile = !a.mask.is_empty();
            if changed_tile {
                a.layer.version = layer.clock;
                if let Some(own) = a.layer.own.as_deref_mut() {
                    if own.first == 0 {
                        own.first = layer.clock;
                    }
                    if layer.learned_at == 0 {
                        own.pre_last = layer.clock;
                    }
                }
                changed.push((a.key, a.mask));
            }
            // A layer tile exists once something was written to it; the fused tile exists iff
            // some layer tile does, so both are kept exactly when the layer tile is.
            let keep = !a.new_layer_tile || changed_tile;
            if keep {
                created += usize::from(a.new_layer_tile);
                layer.tiles.insert(a.key, a.layer);
            }
            if keep || !a.new_fused_tile {
                fused.insert(a.key, a.fused);
            }
        }
        changed.sort_unstable_by_key(|&(key, _)| key);
        (changed, created)
    }
}
