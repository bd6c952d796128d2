//! Dense snapshots, incremental mirrors, PNG and map entropy.

use super::model::logit;
use super::store::cell_index;
use super::{
    CellRect, LOGODDS_SCALE, OccupancyError, OccupancyMap, TILE_SHIFT, TILE_SIZE, TileKey, TileMask,
};
use crate::{Cell, Grid};

/// Largest dense export, cells (2^28: a 16 384² window, 1 GiB as `f32`).
pub const MAX_EXPORT_CELLS: i64 = 1 << 28;

/// Probability thresholds that turn log-odds into [`Cell`]s.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `free_below` | 0.45 | `p < free_below` → `Free` (one pass-through, p = 0.4, is enough) |
/// | `occupied_above` | 0.55 | `p > occupied_above` → `Occupied` (one hit, p = 0.7, is enough) |
///
/// Anything in between, in particular never-observed cells (p = 0.5), is `Unknown`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellThresholds {
    /// Free below this probability.
    pub free_below: f64,
    /// Occupied above this probability.
    pub occupied_above: f64,
}

impl Default for CellThresholds {
    fn default() -> Self {
        CellThresholds {
            free_below: 0.45,
            occupied_above: 0.55,
        }
    }
}

impl CellThresholds {
    /// Checks `0 < free_below <= occupied_above < 1` and returns the fixed-point form, which
    /// classifies the map's integer log-odds exactly as [`OccupancyMap::to_cells`] does.
    pub fn fixed(&self) -> Result<FixedThresholds, OccupancyError> {
        let ok = |p: f64| p > 0.0 && p < 1.0;
        if !(ok(self.free_below) && ok(self.occupied_above))
            || self.free_below > self.occupied_above
        {
            return Err(OccupancyError::InvalidParameter {
                name: "thresholds",
                reason: "need 0 < free_below <= occupied_above < 1".into(),
            });
        }
        let scale = f64::from(LOGODDS_SCALE);
        Ok(FixedThresholds {
            // For an integer q: q < x ⇔ q < ceil(x), and q > x ⇔ q > floor(x).
            free: (logit(self.free_below) * scale).ceil() as i32,
            occupied: (logit(self.occupied_above) * scale).floor() as i32,
        })
    }
}

/// [`CellThresholds`] in the map's fixed-point log-odds units ([`LOGODDS_SCALE`] per nat).
#[derive(Debug, Clone, Copy)]
pub struct FixedThresholds {
    free: i32,
    occupied: i32,
}

impl FixedThresholds {
    /// The ternary class of a fused fixed-point log-odds value.
    #[inline]
    pub fn classify(&self, q: i32) -> Cell {
        if q > self.occupied {
            Cell::Occupied
        } else if q < self.free {
            Cell::Free
        } else {
            Cell::Unknown
        }
    }
}

/// The entropy of a window of the map, `H = −Σ p log₂ p + (1−p) log₂(1−p)` (map entropy as in
/// J. Sturm, *Visual Navigation for Flying Robots*, TU München lecture notes, 2013).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EntropyReport {
    /// Total entropy, bits; every unknown cell counts `H(0.5)` = 1 bit.
    pub bits: f64,
    /// Cells with non-zero log-odds.
    pub known_cells: u64,
    /// Cells at log-odds 0 (never observed, or exactly back at the prior).
    pub unknown_cells: u64,
}

impl EntropyReport {
    /// The entropy of the known cells alone, bits.
    pub fn known_bits(&self) -> f64 {
        self.bits - self.unknown_cells as f64
    }
}

/// Binary entropy in bits of a cell with log-odds `l` nats.
pub(crate) fn binary_entropy(l: f64) -> f64 {
    let p = 1.0 / (1.0 + (-l).exp());
    let h = |p: f64| if p > 0.0 { -p * p.log2() } else { 0.0 };
    h(p) + h(1.0 - p)
}

/// The result of [`OccupancyMap::refresh_mirror`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MirrorRefresh {
    /// Nothing to do (empty dirty rectangle).
    Unchanged,
    /// The mirror kept its window; these cells were rewritten.
    Updated(CellRect),
    /// The mirror was re-allocated over this (new) window and fully rewritten.
    Reallocated(CellRect),
}

/// A dense copy of the map over a window that grows as needed, refreshed only where a scan or
/// delta changed something. The window grows in whole tiles plus a margin, so a robot driving
/// outwards re-allocates once per margin, not once per scan.
#[derive(Debug, Clone)]
pub struct Mirror<T> {
    grid: Option<Grid<T>>,
    rect: CellRect,
    margin: i64,
}

impl<T: Copy> Mirror<T> {
    /// An empty mirror that grows by `margin_cells` (at least 0) beyond what it must hold.
    pub fn new(margin_cells: i64) -> Mirror<T> {
        Mirror {
            grid: None,
            rect: CellRect::default(),
            margin: margin_cells.max(0),
        }
    }

    /// The dense copy (`None` until the first refresh with a non-empty rectangle).
    pub fn grid(&self) -> Option<&Grid<T>> {
        self.grid.as_ref()
    }

    /// The cells the copy covers (its grid's cell `(0, 0)` is map cell `(rect.x0, rect.y0)`).
    pub fn rect(&self) -> CellRect {
        self.rect
    }
}

/// Rounds a rectangle outwards to whole tiles.
fn tile_aligned(r: CellRect) -> CellRect {
    let down = |v: i64| v.div_euclid(TILE_SIZE) * TILE_SIZE;
    let up = |v: i64| (v + TILE_SIZE - 1).div_euclid(TILE_SIZE) * TILE_SIZE;
    CellRect {
        x0: down(r.x0),
        y0: down(r.y0),
        x1: up(r.x1),
        y1: up(r.y1),
    }
}

impl OccupancyMap {
    /// Writes `f(fused fixed-point log-odds)` for every cell of `region` into `out`, a
    /// row-major buffer covering `frame` (`region ⊆ frame`), through `put(tile, cell, value)`,
    /// tile after tile.
    fn write_region<T: Copy>(
        &self,
        region: CellRect,
        frame: CellRect,
        out: &mut [T],
        f: &impl Fn(i32) -> T,
        mut put: impl FnMut(TileKey, &mut T, T),
    ) {
        let width = frame.width() as usize;
        let unknown = f(0);
        for key in TileKey::covering(&region) {
            let part = key.rect().intersection(&region);
            let tile = self.fused.get(&key);
            for y in part.y0..part.y1 {
                let row = (y - frame.y0) as usize * width;
                let dst = &mut out
                    [row + (part.x0 - frame.x0) as usize..row + (part.x1 - frame.x0) as usize];
                match tile {
                    Some(t) => {
                        let src = cell_index(part.x0, y);
                        let n = dst.len();
                        for (d, &s) in dst.iter_mut().zip(&t.sum[src..src + n]) {
                            put(key, d, f(self.clamp(s)));
                        }
                    }
                    None => dst.iter_mut().for_each(|d| put(key, d, unknown)),
                }
            }
        }
    }

    /// A dense grid over `rect` of `f(fused fixed-point log-odds)`.
    pub fn export_with<T: Copy>(
        &self,
        rect: CellRect,
        f: impl Fn(i32) -> T,
    ) -> Result<Grid<T>, OccupancyError> {
        if rect.area() > MAX_EXPORT_CELLS {
            return Err(OccupancyError::WindowTooLarge {
                cells: rect.area(),
                limit: MAX_EXPORT_CELLS,
            });
        }
        let geometry = self.geometry_of(&rect);
        let mut grid = Grid::filled(geometry, f(0));
        if !rect.is_empty() {
            self.write_region(rect, rect, grid.data_mut(), &f, |_, d, v| *d = v);
        }
        Ok(grid)
    }

    /// Fused log-odds (nats, 0.0 = unknown) over `rect`: what information gain consumes.
    pub fn to_logodds(&self, rect: CellRect) -> Result<Grid<f32>, OccupancyError> {
        self.export_with(rect, |q| q as f32 / LOGODDS_SCALE)
    }

    /// Ternary cells over `rect`: what frontiers and planners consume.
    pub fn to_cells(
        &self,
        rect: CellRect,
        thresholds: &CellThresholds,
    ) -> Result<Grid<Cell>, OccupancyError> {
        let t = thresholds.fixed()?;
        self.export_with(rect, move |q| t.classify(q))
    }

    /// ROS `nav_msgs/OccupancyGrid` values over `rect`: -1 unknown (log-odds 0), else the
    /// occupancy probability in percent, 0..=100.
    pub fn to_ros(&self, rect: CellRect) -> Result<Grid<i8>, OccupancyError> {
        self.export_with(rect, |q| {
            if q == 0 {
                -1
            } else {
                let l = f64::from(q) / f64::from(LOGODDS_SCALE);
                (100.0 / (1.0 + (-l).exp())).round() as i8
            }
        })
    }

    /// A greyscale PNG of `rect` in the ROS `map_saver` convention (occupied 0, free 254,
    /// unknown 205), north up: the top image row is the highest `y`.
    pub fn to_png(
        &self,
        rect: CellRect,
        thresholds: &CellThresholds,
    ) -> Result<Vec<u8>, OccupancyError> {
        let cells = self.to_cells(rect, thresholds)?;
        let (w, h) = (cells.width() as usize, cells.height() as usize);
        let mut pixels = Vec::with_capacity(w * h);
        for row in cells.data().chunks(w.max(1)).rev() {
            pixels.extend(row.iter().map(|c| match c {
                Cell::Occupied => 0u8,
                Cell::Free => 254,
                Cell::Unknown => 205,
            }));
        }
        crate::mapio::encode_png(&pixels, w as u32, h as u32, 1)
            .map_err(|e| OccupancyError::Png(e.to_string()))
    }

    /// Refreshes `mirror` over `dirty` with `f(fused fixed-point log-odds)`, growing it first if
    /// `dirty` reaches outside its window.
    pub fn refresh_mirror<T: Copy>(
        &self,
        mirror: &mut Mirror<T>,
        dirty: CellRect,
        f: impl Fn(i32) -> T,
    ) -> Result<MirrorRefresh, OccupancyError> {
        self.refresh_through(mirror, dirty, f, |_, d, v| *d = v)
    }

    /// [`OccupancyMap::refresh_mirror`] that also appends to `changed` every tile in which some
    /// mirror value actually changed (in tile order; nothing is appended when the mirror was
    /// reallocated, which the caller must treat as "everything may have changed"). Lets callers
    /// keep derived data (frontiers, cached information gains) for the many cells a scan
    /// re-observes without changing their class.
    pub fn refresh_mirror_tracked<T: Copy + PartialEq>(
        &self,
        mirror: &mut Mirror<T>,
        dirty: CellRect,
        f: impl Fn(i32) -> T,
        changed: &mut Vec<TileKey>,
    ) -> Result<MirrorRefresh, OccupancyError> {
        // Tiles come one after another, so a tile is new to `changed` unless it was the last one
        // appended.
        self.refresh_through(mirror, dirty, f, |key, d, v| {
            if *d != v {
                *d = v;
                if changed.last() != Some(&key) {
                    changed.push(key);
                }
            }
        })
    }

    /// [`OccupancyMap::refresh_mirror`] writing each cell of a window that already holds `dirty`
    /// through `put` (see [`OccupancyMap::write_region`]).
    fn refresh_through<T: Copy>(
        &self,
        mirror: &mut Mirror<T>,
        dirty: CellRect,
        f: impl Fn(i32) -> T,
        put: impl FnMut(TileKey, &mut T, T),
    ) -> Result<MirrorRefresh, OccupancyError> {
        if dirty.is_empty() {
            return Ok(MirrorRefresh::Unchanged);
        }
        if let Some(grid) = mirror
            .grid
            .as_mut()
            .filter(|_| mirror.rect.contains_rect(&dirty))
        {
            self.write_region(dirty, mirror.rect, grid.data_mut(), &f, put);
            return Ok(MirrorRefresh::Updated(dirty));
        }
        let want = if mirror.grid.is_some() {
            mirror.rect.union(&dirty)
        } else {
            dirty
        };
        let rect = tile_aligned(want.expanded(mirror.margin));
        let grid = self.export_with(rect, f)?;
        mirror.grid = Some(grid);
        mirror.rect = rect;
        Ok(MirrorRefresh::Reallocated(rect))
    }

    /// [`OccupancyMap::refresh_mirror_tracked`] for just the cells `cells` marks in tile `key`:
    /// only those are read and written, so every other cell of the tile must be unchanged since
    /// the mirror last saw it (`cells` as a scan's [`ScanUpdate::cells`](super::ScanUpdate) or a
    /// delta's [`ApplyOutcome::Applied`](super::ApplyOutcome) reports them). Appends `key` to
    /// `changed` when some mirror value changed. A mirror not holding the whole tile grows as
    /// [`OccupancyMap::refresh_mirror`] over the tile would (and nothing is appended).
    pub fn refresh_mirror_cells<T: Copy + PartialEq>(
        &self,
        mirror: &mut Mirror<T>,
        key: TileKey,
        cells: &TileMask,
        f: impl Fn(i32) -> T,
        changed: &mut Vec<TileKey>,
    ) -> Result<MirrorRefresh, OccupancyError> {
        let rect = key.rect();
        let Some(grid) = mirror
            .grid
            .as_mut()
            .filter(|_| mirror.rect.contains_rect(&rect))
        else {
            return self.refresh_mirror(mirror, rect, f);
        };
        let frame = mirror.rect;
        let width = frame.width() as usize;
        let out = grid.data_mut();
        let unknown = f(0);
        let tile = self.fused.get(&key);
        let mut any = false;
        let origin = (rect.y0 - frame.y0) as usize * width + (rect.x0 - frame.x0) as usize;
        for c in cells.cells() {
            let v = match tile {
                Some(t) => f(self.clamp(t.sum[c])),
                None => unknown,
            };
            let d = &mut out[origin + (c >> TILE_SHIFT) * width + (c & (TILE_SIZE as usize - 1))];
            any |= *d != v;
            *d = v;
        }
        if any {
            changed.push(key);
        }
        Ok(MirrorRefresh::Updated(rect))
    }

    /// [`OccupancyMap::refresh_mirror`] for a ternary mirror.
    pub fn refresh_cells(
        &self,
        mirror: &mut Mirror<Cell>,
        dirty: CellRect,
        thresholds: &CellThresholds,
    ) -> Result<MirrorRefresh, OccupancyError> {
        let t = thresholds.fixed()?;
        self.refresh_mirror(mirror, dirty, move |q| t.classify(q))
    }

    /// [`OccupancyMap::refresh_mirror`] for a log-odds mirror (nats).
    pub fn refresh_logodds(
        &self,
        mirror: &mut Mirror<f32>,
        dirty: CellRect,
    ) -> Result<MirrorRefresh, OccupancyError> {
        self.refresh_mirror(mirror, dirty, |q| q as f32 / LOGODDS_SCALE)
    }

    /// The union of the tiles holding known cells (`None` for an empty map).
    pub fn tile_bounds(&self) -> Option<CellRect> {
        self.fused
            .iter()
            .filter(|(_, t)| t.known > 0)
            .map(|(k, _)| k.rect())
            .reduce(|a, b| a.union(&b))
    }

    /// The smallest rectangle holding every known cell (non-zero fused log-odds), or `None`.
    /// Costs a scan of the tiles on the edges of [`OccupancyMap::tile_bounds`].
    pub fn bounds(&self) -> Option<CellRect> {
        let tb = self.tile_bounds()?;
        let (tx0, ty0) = (tb.x0 / TILE_SIZE, tb.y0 / TILE_SIZE);
        let (tx1, ty1) = (tb.x1 / TILE_SIZE - 1, tb.y1 / TILE_SIZE - 1);
        let mut r = CellRect {
            x0: i64::MAX,
            y0: i64::MAX,
            x1: i64::MIN,
            y1: i64::MIN,
        };
        for (k, t) in &self.fused {
            let (kx, ky) = (i64::from(k.x), i64::from(k.y));
            if t.known == 0 || !(kx == tx0 || kx == tx1 || ky == ty0 || ky == ty1) {
                continue;
            }
            let base = k.rect();
            for (i, &s) in t.sum.iter().enumerate() {
                if self.clamp(s) != 0 {
                    let (x, y) = (base.x0 + (i as i64 & 63), base.y0 + (i as i64 >> 6));
                    r.x0 = r.x0.min(x);
                    r.y0 = r.y0.min(y);
                    r.x1 = r.x1.max(x + 1);
                    r.y1 = r.y1.max(y + 1);
                }
            }
        }
        Some(r)
    }

    /// Entropy over `rect` ([`EntropyReport`]), unknown cells at 1 bit each. For the map as known
    /// so far pass [`OccupancyMap::bounds`]; for an area to explore, pass that area. Summed in a
    /// fixed order, so the same map gives the same bits.
    pub fn entropy(&self, rect: CellRect) -> EntropyReport {
        let (min, max) = (i32::from(self.q.min), i32::from(self.q.max));
        let table: Vec<f64> = (min..=max)
            .map(|q| binary_entropy(f64::from(q) / f64::from(LOGODDS_SCALE)))
            .collect();
        let mut report = EntropyReport::default();
        for key in TileKey::covering(&rect) {
            let part = key.rect().intersection(&rect);
            let Some(t) = self.fused.get(&key) else {
                report.unknown_cells += part.area() as u64;
                report.bits += part.area() as f64;
                continue;
            };
            for y in part.y0..part.y1 {
                let i0 = cell_index(part.x0, y);
                for &s in &t.sum[i0..i0 + part.width() as usize] {
                    let q = self.clamp(s);
                    if q == 0 {
                        report.unknown_cells += 1;
                    } else {
                        report.known_cells += 1;
                    }
                    report.bits += table[(q - min) as usize];
                }
            }
        }
        report
    }
}
