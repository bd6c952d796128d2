//! The agent's map: its own layer and peers' layers (the occupancy module's layered map), dense
//! mirrors for planning and information gain, the incremental frontier set, and the delta rate
//! limit.
//!
//! Mirrors: a ternary `Grid<Cell>` and the gain mirror below, over a window of the map aligned
//! to tiles (the occupancy module's [`Mirror`]). A scan or a peer delta refreshes only the cells
//! it touched; when a change falls outside the window, the window grows (to the union, plus a
//! margin of one tile, so growth is rare) and is rebuilt, which also makes the frontier set
//! rebuild on its next update.
//!
//! Ternary classification of a fused log-odds value: the occupancy module's default
//! [`CellThresholds`] — `Free` below p = 0.45, `Occupied` above p = 0.55, `Unknown` in between
//! (never observed, or too uncertain to plan on). One free pass (p = 0.4) already counts as
//! free; one hit (p = 0.7) as occupied.
//!
//! Gain mirror: information gain is computed on a third mirror in which known cells (free or
//! occupied by the classification above) are saturated to ±16 nats (entropy ≈ 0) and the rest
//! stay 0 (1 bit), so a viewpoint's gain counts the not-yet-known cells its sensor would see —
//! the entropy a fully resolving observation would remove. On the raw log-odds every
//! well-observed free cell keeps H(0.12) = 0.53 bit under the default clamps, which would make
//! every viewpoint look informative and no target ever explored.
//!
//! Own layer after a restart: the map tracks this process's updates to the own layer, so that a
//! peer's copy of what an earlier start of the robot shared merges back without counting
//! anything twice ([`MapState::apply_own`], the occupancy module's `rejoin` rules).
//!
//! Delta rate limit: every tile of the own layer that a scan changed is queued; a queued tile is
//! sent (its latest version) once at least `delta_period` seconds passed since it was last
//! sent. Intermediate versions are never needed: a delta carries the whole tile and receivers
//! keep the highest version, so nothing is lost by skipping them.

use std::collections::{BTreeMap, BTreeSet};

use cairn_core::frontier::{self, FrontierConfig, FrontierMap, Target};
use cairn_core::occupancy::{
    ApplyOutcome, CellRect, CellThresholds, FixedThresholds, MapLimits, Mirror, MirrorRefresh,
    OccupancyError, OccupancyMap, OwnMerge, Scan, SensorModel, TILE_SIZE, TileDelta, TileKey,
    TileMask,
};
use cairn_core::{Cell, Grid, RobotId};

use super::config::AgentConfig;
use super::{LaserScan, Pose2};

/// Log-odds magnitude that known cells get in the gain mirror: H(p(16 nats)) ≈ 2e-6 bit.
const SATURATED_L: f32 = 16.0;

/// The default [`CellThresholds`] in the occupancy map's fixed point, plus the gain mirror's
/// saturation.
#[derive(Debug, Clone, Copy)]
struct Classifier(FixedThresholds);

impl Classifier {
    fn new() -> Self {
        Self(
            CellThresholds::default()
                .fixed()
                .expect("the default thresholds are valid"),
        )
    }

    #[inline]
    fn cell(&self, q: i32) -> Cell {
        self.0.classify(q)
    }

    #[inline]
    fn gain(&self, q: i32) -> f32 {
        match self.cell(q) {
            Cell::Unknown => 0.0,
            Cell::Free => -SATURATED_L,
            Cell::Occupied => SATURATED_L,
        }
    }
}

/// Layers, mirrors, frontier set and outgoing-delta queue.
#[derive(Debug)]
pub struct MapState {
    me: RobotId,
    map: OccupancyMap,
    class: Classifier,
    cells: Mirror<Cell>,
    gain: Mirror<f32>,
    frontier: Option<FrontierMap>,
    /// Changed region (mirror cells) since the frontier set was last updated.
    frontier_dirty: Option<CellRect>,
    queued: BTreeSet<TileKey>,
    /// Tiles whose class changed in the current refresh (scratch).
    changed: Vec<TileKey>,
    /// See [`MapState::generation`].
    generation: u64,
    /// The generation at which each tile last changed class.
    tile_generation: BTreeMap<TileKey, u64>,
    /// The generation of the last mirror rebuild.
    rebuilt_at: u64,
    last_sent: BTreeMap<TileKey, f64>,
    /// Scans the occupancy map refused (bad header or beyond its limits).
    pub rejected_scans: u64,
    /// Mirror refreshes refused (a window beyond the export limit).
    pub mirror_errors: u64,
}

impl MapState {
    /// An empty map for robot `me` with the configured resolution and sensor model; cell
    /// `(0, 0)` has its corner at the world origin.
    pub fn new(me: RobotId, cfg: &AgentConfig) -> Result<Self, OccupancyError> {
        let s = &cfg.sensor;
        let mut model = SensorModel::from_probabilities(s.p_hit, s.p_miss, s.p_min, s.p_max);
        model.max_range = s.max_range;
        model.angular_sigma = s.heading_sigma;
        let limits = MapLimits::default().with_extent(cfg.map_extent, cfg.resolution);
        let mut map = OccupancyMap::with_model(cfg.resolution, [0.0, 0.0], model, limits)?;
        // This process may be a restart of `me`: its updates are tracked so that peers' copies of
        // what an earlier start shared merge back exactly (`apply_own`).
        map.track_restarts(me)?;
        Ok(Self {
            me,
            map,
            class: Classifier::new(),
            cells: Mirror::new(TILE_SIZE),
            gain: Mirror::new(TILE_SIZE),
            frontier: None,
            frontier_dirty: None,
            queued: BTreeSet::new(),
            changed: Vec::new(),
            generation: 0,
            tile_generation: BTreeMap::new(),
            rebuilt_at: 0,
            last_sent: BTreeMap::new(),
            rejected_scans: 0,
            mirror_errors: 0,
        })
    }

    /// The layered occupancy map.
    pub fn occupancy(&self) -> &OccupancyMap {
        &self.map
    }

    /// The ternary mirror (`None` before anything was observed).
    pub fn cells(&self) -> Option<&Grid<Cell>> {
        self.cells.grid()
    }

    /// The gain mirror: log-odds saturated by class (see the module docs), what information
    /// gain is computed on (`None` before anything was observed).
    pub fn gain(&self) -> Option<&Grid<f32>> {
        self.gain.grid()
    }

    /// Inserts a scan taken at `pose` into the own layer and refreshes the mirrors.
    ///
    /// A range is the distance to an obstacle's surface, and on a grid the surface is the edge
    /// of the occupied cell, so a reading ends on a cell boundary and the noise decides on
    /// which side: half the time the free cell in front of the wall would be marked occupied.
    /// Readings are therefore moved half a cell into the obstacle. At 5 cm cells the error was a
    /// wall 5 cm too thick; at 0.5 m (Moving AI maps) it closed every one-cell door.
    pub fn insert_scan(&mut self, pose: Pose2, scan: &LaserScan) {
        let s = self.to_scan(scan);
        match self
            .map
            .insert_scan(self.me, [pose.x, pose.y, pose.yaw], &s)
        {
            Ok(up) => {
                self.queued.extend(up.tiles.iter().copied());
                self.refresh(up.dirty, Some((&up.tiles, &up.cells)));
            }
            Err(_) => self.rejected_scans += 1,
        }
    }

    /// Replaces the own layer by `scans` inserted afresh (the own SLAM moved their poses: see
    /// [`super::slam`]); the changed tiles are queued for sending at their new version.
    pub fn rebuild<'a>(&mut self, scans: impl Iterator<Item = (Pose2, &'a LaserScan)>) {
        let scans: Vec<([f64; 3], Scan)> = scans
            .map(|(p, s)| ([p.x, p.y, p.yaw], self.to_scan(s)))
            .collect();
        match self
            .map
            .rebuild_layer(self.me, scans.iter().map(|(p, s)| (*p, s)))
        {
            Ok(r) => {
                self.rejected_scans += r.refused as u64;
                let up = r.update;
                self.queued.extend(up.tiles.iter().copied());
                self.refresh(up.dirty, Some((&up.tiles, &up.cells)));
            }
            Err(_) => self.rejected_scans += 1,
        }
    }

    /// A laser scan in the occupancy map's terms, each return moved half a cell into the
    /// surface (see [`MapState::insert_scan`]).
    fn to_scan(&self, scan: &LaserScan) -> Scan {
        let into_surface = (0.5 * self.map.resolution()) as f32;
        let max = scan.range_max as f32;
        let ranges = scan
            .ranges
            .iter()
            .map(|&r| {
                if r.is_finite() && r > 0.0 && r < max {
                    r + into_surface
                } else {
                    r
                }
            })
            .collect();
        Scan {
            angle_min: scan.angle_min,
            angle_increment: scan.angle_increment,
            range_min: 0.0,
            // Unchanged: a no-return reading (at `range_max`) must stay one.
            range_max: scan.range_max,
            ranges,
        }
    }

    /// Merges a peer's delta; returns whether the map changed.
    pub fn apply_peer(&mut self, delta: &TileDelta) -> Result<bool, OccupancyError> {
        match self.map.apply_delta(delta)? {
            ApplyOutcome::Applied { dirty, cells, .. } => {
                self.refresh(dirty, Some((&[delta.tile], &[*cells])));
                Ok(true)
            }
            ApplyOutcome::Stale { .. } => Ok(false),
        }
    }

    /// Merges a peer's copy of a tile of the own layer: what an earlier start of this robot
    /// shared, combined with what this process observed since (see
    /// [`OccupancyMap::merge_own`]). `Some(resend)` when the map changed; a combined tile has a
    /// new version and is queued for sending (`resend`), an adopted one is already what peers
    /// hold. `None`: the agent's own version, relayed back, or a copy already merged.
    pub fn apply_own(&mut self, delta: &TileDelta) -> Result<Option<bool>, OccupancyError> {
        match self.map.merge_own(delta)? {
            OwnMerge::Adopted { dirty } => {
                self.refresh(dirty, None);
                Ok(Some(false))
            }
            OwnMerge::Rebased { dirty, .. } => {
                self.queued.insert(delta.tile);
                self.refresh(dirty, None);
                Ok(Some(true))
            }
            OwnMerge::NotNewer { .. } => Ok(None),
        }
    }

    /// Deltas of queued own tiles whose last send is at least `period` seconds old, in tile
    /// order.
    pub fn take_deltas(&mut self, now: f64, period: f64) -> Vec<TileDelta> {
        let mut out = Vec::new();
        let mut sent = Vec::new();
        for key in &self.queued {
            if self.last_sent.get(key).is_some_and(|t| now - t < period) {
                continue;
            }
            if let Some(d) = self.map.tile_delta(self.me, *key) {
                out.push(d);
            }
            sent.push(*key);
        }
        for key in sent {
            self.queued.remove(&key);
            self.last_sent.insert(key, now);
        }
        out
    }

    /// Refreshes the mirrors over `dirty` (map cells), growing them first if needed.
    ///
    /// A scan's dirty region is its whole bounding box, but most of it is re-observed without
    /// any cell changing class; only the tiles whose ternary class actually changed are passed
    /// on to the gain mirror (a function of the class), the frontier set, and the change
    /// generations that cached information gains are checked against.
    ///
    /// `touched`, when known, lists every tile in which some cell may have changed, each with
    /// the cells that did (a scan's changed cells, a peer tile's): inside the window only those
    /// cells are read, in both mirrors: a scan's changed tiles also hold every cell its beams
    /// missed or left at the clamp, and a peer's newer tile mostly cells as they were.
    fn refresh(&mut self, dirty: CellRect, touched: Option<(&[TileKey], &[TileMask])>) {
        let class = self.class;
        self.changed.clear();
        let touched = touched.filter(|_| self.cells.rect().contains_rect(&dirty));
        let (r, g) = match touched {
            Some((tiles, masks)) => {
                // Inside the window every refresh is an update in place; a tile whose class
                // changed gets its gain cells refreshed at once, at the same cells.
                let mut r = Ok(MirrorRefresh::Updated(dirty));
                let mut g = Ok(MirrorRefresh::Unchanged);
                let mut sink = Vec::new();
                for (key, mask) in tiles.iter().zip(masks) {
                    let before = self.changed.len();
                    let one = self.map.refresh_mirror_cells(
                        &mut self.cells,
                        *key,
                        mask,
                        |q| class.cell(q),
                        &mut self.changed,
                    );
                    if let Err(e) = one {
                        r = Err(e);
                    }
                    if self.changed.len() > before {
                        g = g.and(self.map.refresh_mirror_cells(
                            &mut self.gain,
                            *key,
                            mask,
                            |q| class.gain(q),
                            &mut sink,
                        ));
                    }
                }
                (r, g)
            }
            None => {
                let r = self.map.refresh_mirror_tracked(
                    &mut self.cells,
                    dirty,
                    |q| class.cell(q),
                    &mut self.changed,
                );
                let g = match r {
                    Ok(MirrorRefresh::Updated(_)) => {
                        let mut res = Ok(MirrorRefresh::Unchanged);
                        for key in &self.changed {
                            let rect = key.rect().intersection(&dirty);
                            res = res.and(
                                self.map
                                    .refresh_mirror(&mut self.gain, rect, |q| class.gain(q)),
                            );
                        }
                        res
                    }
                    _ => self
                        .map
                        .refresh_mirror(&mut self.gain, dirty, |q| class.gain(q)),
                };
                (r, g)
            }
        };
        if g.is_err() {
            self.mirror_errors += 1;
        }
        match r {
            Ok(MirrorRefresh::Unchanged) => {}
            Ok(MirrorRefresh::Updated(_)) => {
                if self.changed.is_empty() {
                    return;
                }
                self.generation += 1;
                let w = self.cells.rect();
                let mut rect = CellRect::default();
                for key in &self.changed {
                    self.tile_generation.insert(*key, self.generation);
                    rect = rect.union(&key.rect().intersection(&dirty));
                }
                let local = CellRect {
                    x0: rect.x0 - w.x0,
                    y0: rect.y0 - w.y0,
                    x1: rect.x1 - w.x0,
                    y1: rect.y1 - w.y0,
                };
                self.frontier_dirty = Some(match self.frontier_dirty {
                    Some(d) => d.union(&local),
                    None => local,
                });
            }
            Ok(MirrorRefresh::Reallocated(_)) => {
                // The window moved: every mirror cell is renumbered; rebuild the frontier set.
                self.frontier = None;
                self.frontier_dirty = None;
                self.generation += 1;
                self.rebuilt_at = self.generation;
            }
            Err(_) => self.mirror_errors += 1,
        }
    }

    /// A counter that grows whenever some cell of the ternary mirror changes class (0 before
    /// any change). See [`MapState::changed_since`].
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Whether some cell within `radius` metres (a square, tile-granular) of the world point
    /// `at` may have changed class after generation `generation`: conservative (a whole tile
    /// counts as changed, and a mirror rebuild as a change everywhere), so a value derived from
    /// that neighbourhood at `generation` is still exact when this returns `false`.
    pub fn changed_since(&self, at: [f64; 2], radius: f64, generation: u64) -> bool {
        if self.rebuilt_at > generation {
            return true;
        }
        let r = self.map.resolution();
        let o = self.map.origin();
        let cell = |v: f64, o: f64| ((v - o) / r).floor() as i64;
        let rect = CellRect {
            x0: cell(at[0] - radius, o[0]),
            y0: cell(at[1] - radius, o[1]),
            x1: cell(at[0] + radius, o[0]) + 1,
            y1: cell(at[1] + radius, o[1]) + 1,
        };
        TileKey::covering(&rect)
            .iter()
            .any(|k| self.tile_generation.get(k).is_some_and(|&g| g > generation))
    }

    /// The tiles of the ternary mirror in which some cell may have changed class after
    /// generation `generation`, as rectangles of mirror cells (clipped to the mirror), for
    /// bringing what was derived from the mirror at that generation up to date; `None` when
    /// only a full recomputation is safe: the mirror was rebuilt since (its cells renumbered),
    /// or a refresh ever failed (its changes may have gone unrecorded).
    pub fn changed_tiles_since(&self, generation: u64) -> Option<Vec<CellRect>> {
        if self.rebuilt_at > generation || self.mirror_errors > 0 {
            return None;
        }
        let w = self.cells.rect();
        Some(
            self.tile_generation
                .iter()
                .filter(|&(_, &g)| g > generation)
                .map(|(key, _)| {
                    let r = key.rect().intersection(&w);
                    CellRect {
                        x0: r.x0 - w.x0,
                        y0: r.y0 - w.y0,
                        x1: r.x1 - w.x0,
                        y1: r.y1 - w.y0,
                    }
                })
                .filter(|r| !r.is_empty())
                .collect(),
        )
    }

    /// Brings the frontier set up to date with the ternary mirror (see
    /// [`MapState::frontier_targets`]).
    pub fn update_frontier(&mut self) {
        let Some(cells) = self.cells.grid() else {
            return;
        };
        match self.frontier.as_mut() {
            None => {
                self.frontier = FrontierMap::new(cells).ok();
            }
            Some(f) => {
                if let Some(d) = self.frontier_dirty {
                    let r = frontier::CellRect {
                        x0: d.x0,
                        y0: d.y0,
                        x1: d.x1,
                        y1: d.y1,
                    };
                    if f.update(cells, r).is_err() {
                        self.frontier = FrontierMap::new(cells).ok();
                    }
                }
            }
        }
        self.frontier_dirty = None;
    }

    /// Frontier targets on the ternary mirror, as of the last [`MapState::update_frontier`]
    /// (`None` before it, or after a change it has not seen yet).
    pub fn frontier_targets(&self, cfg: &FrontierConfig) -> Option<Vec<Target>> {
        if self.frontier_dirty.is_some() {
            return None;
        }
        let cells = self.cells.grid()?;
        self.frontier.as_ref()?.targets(cells, cfg).ok()
    }

    /// The ternary map over the occupancy map's known bounds (independent of the mirror's
    /// growth history, so two agents holding the same tiles export the same grid); `None` for
    /// an empty map.
    pub fn export_all(&self) -> Option<Grid<Cell>> {
        let b = self.map.bounds()?;
        self.map.to_cells(b, &CellThresholds::default()).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classification_matches_the_thresholds() {
        let c = Classifier::new();
        let q = |l: f64| (l * f64::from(cairn_core::occupancy::LOGODDS_SCALE)).round() as i32;
        assert_eq!(c.cell(0), Cell::Unknown);
        assert_eq!(c.cell(q(-0.405)), Cell::Free);
        assert_eq!(c.cell(q(0.847)), Cell::Occupied);
        assert_eq!(c.cell(q(0.1)), Cell::Unknown);
        assert_eq!(c.gain(q(-0.405)), -SATURATED_L);
        assert_eq!(c.gain(0), 0.0);
    }
}
