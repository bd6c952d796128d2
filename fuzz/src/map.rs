//! An `OccupancyMap` next to a reference model of what it must hold, compared after every
//! operation.
//!
//! The model is the map's contract (`core/src/occupancy`): per `(robot, tile)` the highest
//! version seen and its cells; a layer's clock is its highest version; the fused value of a
//! cell is the clamped sum of the layers' cells. Checked after every operation:
//!
//! - the outcome (applied, stale, or which error) is the one the model predicts;
//! - a rejected delta or scan leaves the map exactly as it was;
//! - versions never go down and held tiles are never lost: the map's digest and every held
//!   tile's cells equal the model's;
//! - every cell of the touched tile (and, in [`CheckedMap::check_all`], of every tile) fuses to
//!   the clamped sum, within the clamp range.

use std::collections::{BTreeMap, BTreeSet};

use cairn_core::CellRect;
use cairn_core::fleet::RobotId;
use cairn_core::occupancy::{
    ApplyOutcome, DigestEntry, LOGODDS_SCALE, MapLimits, OccupancyError, OccupancyMap, Scan,
    ScanUpdate, SensorModel, TILE_CELLS, TileDelta, TileKey,
};

use crate::wire::RESOLUTION;

/// The fixed-point clamp range of a sensor model (as `SensorModel::quantize` computes it).
pub fn clamp_range(model: &SensorModel) -> (i16, i16) {
    let q = |v: f64| (v * f64::from(LOGODDS_SCALE)).round() as i16;
    (q(model.l_min), q(model.l_max))
}

/// A map and its reference model.
#[derive(Debug, Clone)]
pub struct CheckedMap {
    /// The map under test.
    pub map: OccupancyMap,
    limits: MapLimits,
    min: i16,
    max: i16,
    /// Per `(robot, tile)`: version and cells.
    held: BTreeMap<(RobotId, TileKey), (u64, Box<[i16]>)>,
    /// Every delta the map took (applied or stale), in order, for replays.
    pub taken: Vec<TileDelta>,
}

/// The outcome the model predicts for a delta.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Expect {
    Applied(Option<u64>),
    Stale(u64),
    CellCount,
    TileOutOfRange,
    ZeroVersion,
    ValueOutOfRange,
    TooManyRobots,
    TooManyTiles,
}

impl CheckedMap {
    /// An empty map at [`RESOLUTION`] with the default sensor model.
    pub fn new(limits: MapLimits) -> CheckedMap {
        let model = SensorModel::default();
        let map = OccupancyMap::with_model(RESOLUTION, [0.0, 0.0], model, limits)
            .expect("default model is valid");
        let (min, max) = clamp_range(&model);
        CheckedMap {
            map,
            limits,
            min,
            max,
            held: BTreeMap::new(),
            taken: Vec::new(),
        }
    }

    /// The fixed-point clamp range.
    pub fn range(&self) -> (i16, i16) {
        (self.min, self.max)
    }

    /// What the model holds, as a digest.
    pub fn digest(&self) -> Vec<DigestEntry> {
        self.held
            .iter()
            .map(|(&(robot, tile), (version, _))| DigestEntry {
                robot,
                tile,
                version: *version,
            })
            .collect()
    }

    fn robots(&self) -> BTreeSet<RobotId> {
        self.held.keys().map(|k| k.0).collect()
    }

    fn expect(&self, d: &TileDelta) -> Expect {
        if d.cells.len() != TILE_CELLS {
            return Expect::CellCount;
        }
        if !self.limits.contains(d.tile) {
            return Expect::TileOutOfRange;
        }
        if d.version == 0 {
            return Expect::ZeroVersion;
        }
        if d.cells.iter().any(|v| !(self.min..=self.max).contains(v)) {
            return Expect::ValueOutOfRange;
        }
        let held = self.held.get(&(d.robot, d.tile)).map(|h| h.0);
        if let Some(h) = held.filter(|&h| h >= d.version) {
            return Expect::Stale(h);
        }
        // Layers without tiles (a scan that changed nothing) still count as robots.
        let layers = self.map.robots();
        if !layers.contains(&d.robot) && layers.len() >= self.limits.max_robots {
            return Expect::TooManyRobots;
        }
        if held.is_none() && self.held.len() >= self.limits.max_layer_tiles {
            return Expect::TooManyTiles;
        }
        Expect::Applied(held)
    }

    /// Applies a delta and checks the outcome and the whole map against the model.
    pub fn apply(&mut self, d: &TileDelta) -> Result<ApplyOutcome, OccupancyError> {
        let expect = self.expect(d);
        let before = self.map.tile_delta(d.robot, d.tile);
        let got = self.map.apply_delta(d);
        let seen = match &got {
            Ok(ApplyOutcome::Applied {
                dirty,
                replaced,
                cells,
            }) => {
                assert_eq!(*dirty, d.tile.rect());
                // The changed cells reported are exactly those whose value differs.
                for (i, &new) in d.cells.iter().enumerate() {
                    let old = before.as_ref().map_or(0, |b| b.cells[i]);
                    assert_eq!(cells.contains(i), old != new, "cell {i}");
                }
                Expect::Applied(*replaced)
            }
            Ok(ApplyOutcome::Stale { held }) => Expect::Stale(*held),
            Err(OccupancyError::CellCount { .. }) => Expect::CellCount,
            Err(OccupancyError::TileOutOfRange { .. }) => Expect::TileOutOfRange,
            Err(OccupancyError::ZeroVersion) => Expect::ZeroVersion,
            Err(OccupancyError::ValueOutOfRange { .. }) => Expect::ValueOutOfRange,
            Err(OccupancyError::TooManyRobots { .. }) => Expect::TooManyRobots,
            Err(OccupancyError::TooManyTiles { .. }) => Expect::TooManyTiles,
            Err(e) => panic!("unexpected error {e:?}"),
        };
        assert_eq!(seen, expect, "apply_delta({:?} v{})", d.tile, d.version);
        match seen {
            Expect::Applied(_) => {
                self.held
                    .insert((d.robot, d.tile), (d.version, d.cells.clone()));
                self.taken.push(d.clone());
            }
            Expect::Stale(_) => self.taken.push(d.clone()),
            _ => {}
        }
        self.check(Some((d.robot, d.tile)));
        got
    }

    /// Inserts a scan into `robot`'s layer and checks what changed against the model.
    pub fn scan(
        &mut self,
        robot: RobotId,
        pose: [f64; 3],
        scan: &Scan,
    ) -> Result<ScanUpdate, OccupancyError> {
        let clock = self.map.layer_clock(robot);
        let got = self.map.insert_scan(robot, pose, scan);
        if let Ok(up) = &got {
            assert_eq!(up.version, self.map.layer_clock(robot));
            if up.tiles.is_empty() {
                assert_eq!(
                    up.version, clock,
                    "a scan that changed nothing moved the clock"
                );
            } else {
                assert!(up.version > clock, "a changed layer's clock did not go up");
                assert!(up.tiles.windows(2).all(|w| w[0] < w[1]));
            }
            for &tile in &up.tiles {
                assert!(
                    !up.dirty.intersection(&tile.rect()).is_empty(),
                    "a changed tile outside the dirty rectangle"
                );
                let d = self
                    .map
                    .tile_delta(robot, tile)
                    .expect("a changed tile is held");
                assert_eq!(d.version, up.version);
                assert!(d.cells.iter().all(|v| (self.min..=self.max).contains(v)));
                if let Some((old, _)) = self.held.get(&(robot, tile)) {
                    assert!(d.version > *old);
                }
                self.held.insert((robot, tile), (d.version, d.cells));
            }
            assert!(self.map.robots().len() <= self.limits.max_robots);
        }
        self.check(None);
        for &tile in got.as_ref().map(|u| &u.tiles[..]).unwrap_or(&[]) {
            self.check_fused(tile, false);
        }
        if got.is_err() {
            // Nothing changed: the layer's tiles are all still the model's.
            self.check_cells(|r, _| r == robot);
        }
        got
    }

    /// The map equals the model: digest and clocks; plus the cells and fused cells of the
    /// `touched` layer tile (the only one an operation may change; [`CheckedMap::check_all`]
    /// compares every tile).
    pub fn check(&self, touched: Option<(RobotId, TileKey)>) {
        let digest = self.map.digest();
        assert_eq!(digest, self.digest(), "the map's digest is not the model's");
        assert!(digest.len() <= self.limits.max_layer_tiles);
        let layers = self.map.robots();
        assert!(layers.len() <= self.limits.max_robots);
        for r in self.robots() {
            assert!(layers.contains(&r));
            let top = self
                .held
                .range(
                    (
                        r,
                        TileKey {
                            x: i32::MIN,
                            y: i32::MIN,
                        },
                    )
                        ..=(
                            r,
                            TileKey {
                                x: i32::MAX,
                                y: i32::MAX,
                            },
                        ),
                )
                .map(|(_, (v, _))| *v)
                .max()
                .unwrap_or(0);
            assert_eq!(self.map.layer_clock(r), top, "layer clock of {r:?}");
        }
        if let Some((robot, tile)) = touched {
            self.check_cells(|r, t| r == robot && t == tile);
            self.check_fused(tile, false);
        }
    }

    /// The cells of every held layer tile that `which` selects are the model's.
    pub fn check_cells(&self, which: impl Fn(RobotId, TileKey) -> bool) {
        for (&(robot, tile), (version, cells)) in &self.held {
            if which(robot, tile) {
                let d = self.map.tile_delta(robot, tile).expect("held tile");
                assert_eq!(d.version, *version);
                assert!(d.cells == *cells, "cells of {robot:?} {tile:?} changed");
            }
        }
    }

    /// Cells of `tile` fuse to the clamped sum of the model's layers: a sample of 64 cells
    /// (`fused_fixed`, after every operation), or all of them (a dense export, `full`).
    ///
    /// The sample keeps the per-operation cost low (every comparison is instrumented); a wrong
    /// fused sum persists, so the full check at the end of an input still sees it.
    pub fn check_fused(&self, tile: TileKey, full: bool) {
        if !tile.in_range() {
            return;
        }
        let layers: Vec<&[i16]> = self
            .held
            .iter()
            .filter(|(k, _)| k.1 == tile)
            .map(|(_, (_, cells))| &cells[..])
            .collect();
        let (lo, hi) = (i32::from(self.min), i32::from(self.max));
        let want = |i: usize| -> i32 {
            layers
                .iter()
                .map(|c| i32::from(c[i]))
                .sum::<i32>()
                .clamp(lo, hi)
        };
        let rect: CellRect = tile.rect();
        if full {
            let grid = self
                .map
                .export_with(rect, |q| q)
                .expect("one tile is exportable");
            let expected: Vec<i32> = (0..TILE_CELLS).map(want).collect();
            assert!(grid.data() == &expected[..], "fused cells of {tile:?}");
        } else {
            for k in 0..64 {
                // One cell in every row, at a different column each time.
                let i = k * 64 + (k * 37 + 11) % 64;
                let (x, y) = (rect.x0 + (i % 64) as i64, rect.y0 + (i / 64) as i64);
                assert_eq!(
                    self.map.fused_fixed(x, y),
                    want(i),
                    "fused cell {i} of {tile:?}"
                );
            }
        }
    }

    /// Every tile's fused cells, and the join law: replaying everything the map took, newest
    /// first, into an empty map gives the same map.
    pub fn check_all(&self) {
        self.check(None);
        self.check_cells(|_, _| true);
        let tiles: BTreeSet<TileKey> = self.held.keys().map(|k| k.1).collect();
        for &t in &tiles {
            self.check_fused(t, true);
        }
        let mut replay =
            OccupancyMap::with_model(RESOLUTION, [0.0, 0.0], SensorModel::default(), self.limits)
                .expect("default model is valid");
        for (&(robot, tile), _) in self.held.iter().rev() {
            let d = self.map.tile_delta(robot, tile).expect("held tile");
            let got = replay.apply_delta(&d);
            assert!(matches!(got, Ok(ApplyOutcome::Applied { .. })), "{got:?}");
        }
        // Older versions (and duplicates) after the newest: all stale. (Equal versions are the
        // held tiles again, skipped to save time.)
        for d in self.taken.iter().rev() {
            if self
                .held
                .get(&(d.robot, d.tile))
                .is_some_and(|h| h.0 == d.version)
            {
                continue;
            }
            let got = replay.apply_delta(d);
            assert!(matches!(got, Ok(ApplyOutcome::Stale { .. })), "{got:?}");
        }
        assert_eq!(replay.digest(), self.map.digest());
        for (&(robot, tile), (_, cells)) in &self.held {
            let d = replay.tile_delta(robot, tile).expect("replayed tile");
            assert!(
                d.cells == *cells,
                "replay holds other cells for {robot:?} {tile:?}"
            );
        }
        for &t in &tiles {
            let a = self.map.export_with(t.rect(), |q| q).unwrap();
            let b = replay.export_with(t.rect(), |q| q).unwrap();
            assert!(a.data() == b.data(), "replay fuses {t:?} differently");
        }
    }
}
