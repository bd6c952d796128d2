//! Tile deltas between maps, the max-version join, and digests for sync.

use super::store::{FusedTile, LayerTile, zeroed};
use super::{
    CellRect, OccupancyError, OccupancyMap, RobotId, TILE_CELLS, TILE_SIZE, TileKey, TileMask,
};

/// One tile of one robot's layer, as sent between maps.
///
/// `(robot, tile, version)` names one content: a robot never reuses a version for different
/// content (its layer clock only grows), so a receiver may treat equal versions as duplicates.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TileDelta {
    /// Whose layer.
    pub robot: RobotId,
    /// Which tile.
    pub tile: TileKey,
    /// The layer clock when the tile last changed (>= 1).
    pub version: u64,
    /// `TILE_CELLS` fixed-point log-odds (`LOGODDS_SCALE` per nat), row-major, row 0 at the
    /// bottom.
    pub cells: Box<[i16]>,
}

/// What [`OccupancyMap::apply_delta`] did with a valid delta.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ApplyOutcome {
    /// The delta was newer and replaced the layer tile.
    Applied {
        /// The tile's cells: refresh mirrors over it.
        dirty: CellRect,
        /// The version it replaced (`None`: the tile was new to this layer).
        replaced: Option<u64>,
        /// The cells of the tile whose value changed (all of them for the map's own layer,
        /// whose merge rule does not track cells).
        cells: Box<TileMask>,
    },
    /// The map already holds this version or a newer one; nothing changed.
    Stale {
        /// The version held.
        held: u64,
    },
}

/// One line of a map digest: the map holds `version` of `robot`'s `tile`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DigestEntry {
    /// Whose layer.
    pub robot: RobotId,
    /// Which tile.
    pub tile: TileKey,
    /// The version held.
    pub version: u64,
}

impl OccupancyMap {
    /// Checks a delta without applying it: cell count, tile range, version, and every cell
    /// within this map's clamp `[l_min, l_max]` (a layer never leaves it).
    pub fn validate_delta(&self, delta: &TileDelta) -> Result<(), OccupancyError> {
        if delta.cells.len() != TILE_CELLS {
            return Err(OccupancyError::CellCount {
                expected: TILE_CELLS,
                got: delta.cells.len(),
            });
        }
        if !self.limits.contains(delta.tile) {
            return Err(self.limits.outside(delta.tile));
        }
        if delta.version == 0 {
            return Err(OccupancyError::ZeroVersion);
        }
        let (min, max) = (self.q.min, self.q.max);
        if let Some((index, &value)) = delta
            .cells
            .iter()
            .enumerate()
            .find(|(_, v)| !(min..=max).contains(*v))
        {
            return Err(OccupancyError::ValueOutOfRange {
                index,
                value,
                min,
                max,
            });
        }
        Ok(())
    }

    /// Applies a delta under the join law: per `(robot, tile)` the highest version wins. Invalid
    /// deltas, and deltas that would exceed the map's limits, change nothing and return an error.
    ///
    /// A layer tracked with [`OccupancyMap::track_restarts`] (the map's own robot) follows the
    /// rejoin rule instead: see [`OccupancyMap::merge_own`].
    pub fn apply_delta(&mut self, delta: &TileDelta) -> Result<ApplyOutcome, OccupancyError> {
        self.validate_delta(delta)?;
        if self.is_tracked(delta.robot) {
            let held = self.held_version(delta.robot, delta.tile);
            return Ok(match self.merge_own(delta)? {
                super::OwnMerge::Adopted { dirty } | super::OwnMerge::Rebased { dirty, .. } => {
                    ApplyOutcome::Applied {
                        dirty,
                        replaced: (held > 0).then_some(held),
                        cells: Box::new(TileMask::FULL),
                    }
                }
                super::OwnMerge::NotNewer { held } => ApplyOutcome::Stale { held },
            });
        }
        let held = self
            .layers
            .get(&delta.robot)
            .and_then(|l| l.tiles.get(&delta.tile))
            .map(|t| t.version);
        if let Some(held) = held.filter(|&h| h >= delta.version) {
            return Ok(ApplyOutcome::Stale { held });
        }
        self.check_room(delta.robot, held.is_none())?;
        let layer = self.layers.entry(delta.robot).or_default();
        layer.clock = layer.clock.max(delta.version);
        let tile = layer.tiles.entry(delta.tile).or_insert_with(|| LayerTile {
            version: 0,
            cells: zeroed(),
            own: None,
        });
        if held.is_none() {
            self.layer_tiles += 1;
        }
        let fused = self.fused.entry(delta.tile).or_insert_with(FusedTile::new);
        let cells = replace_cells(&mut tile.cells, &delta.cells, fused);
        tile.version = delta.version;
        Ok(ApplyOutcome::Applied {
            dirty: delta.tile.rect(),
            replaced: held,
            cells: Box::new(cells),
        })
    }

    /// Whether one more tile (`new_tile`) of `robot`'s layer fits the limits.
    pub(crate) fn check_room(&self, robot: RobotId, new_tile: bool) -> Result<(), OccupancyError> {
        if !self.layers.contains_key(&robot) && self.layers.len() >= self.limits.max_robots {
            return Err(OccupancyError::TooManyRobots {
                limit: self.limits.max_robots,
            });
        }
        if new_tile && self.layer_tiles >= self.limits.max_layer_tiles {
            return Err(OccupancyError::TooManyTiles {
                limit: self.limits.max_layer_tiles,
            });
        }
        Ok(())
    }

    /// The delta for one held layer tile.
    pub fn tile_delta(&self, robot: RobotId, tile: TileKey) -> Option<TileDelta> {
        let t = self.layers.get(&robot)?.tiles.get(&tile)?;
        Some(TileDelta {
            robot,
            tile,
            version: t.version,
            cells: t.cells.to_vec().into_boxed_slice(),
        })
    }

    /// Every tile of `robot`'s layer with a version above `since`, in tile order: what a peer
    /// that has seen the layer up to clock `since` is missing.
    pub fn deltas_since(&self, robot: RobotId, since: u64) -> Vec<TileDelta> {
        let Some(layer) = self.layers.get(&robot) else {
            return Vec::new();
        };
        layer
            .tiles
            .iter()
            .filter(|(_, t)| t.version > since)
            .filter_map(|(&k, _)| self.tile_delta(robot, k))
            .collect()
    }

    /// Everything this map holds: one entry per `(robot, tile)`, sorted by robot then tile.
    pub fn digest(&self) -> Vec<DigestEntry> {
        self.layers
            .iter()
            .flat_map(|(&robot, l)| {
                l.tiles.iter().map(move |(&tile, t)| DigestEntry {
                    robot,
                    tile,
                    version: t.version,
                })
            })
            .collect()
    }

    pub(crate) fn held_version(&self, robot: RobotId, tile: TileKey) -> u64 {
        self.layers
            .get(&robot)
            .and_then(|l| l.tiles.get(&tile))
            .map_or(0, |t| t.version)
    }

    /// The entries of a peer's digest that are newer than what this map holds: exactly the
    /// tiles to ask the peer for. Sorted, duplicates removed (the highest version kept). For a
    /// tracked layer (the own one) "newer" is [`OccupancyMap::wants_own`]: copies of what an
    /// earlier start of this robot shared, not yet merged.
    pub fn missing_from(&self, peer_digest: &[DigestEntry]) -> Vec<DigestEntry> {
        let mut out: Vec<DigestEntry> = peer_digest
            .iter()
            .filter(|e| {
                if self.is_tracked(e.robot) {
                    self.wants_own(e.robot, e.tile, e.version)
                } else {
                    e.version > self.held_version(e.robot, e.tile)
                }
            })
            .copied()
            .collect();
        out.sort_unstable();
        // Sorted by (robot, tile, version): keep the last of each (robot, tile).
        out.reverse();
        out.dedup_by_key(|e| (e.robot, e.tile));
        out.reverse();
        out
    }

    /// The deltas a peer with `peer_digest` lacks (tiles it does not hold, or holds older), in
    /// digest order: what to send it.
    pub fn newer_than(&self, peer_digest: &[DigestEntry]) -> Vec<TileDelta> {
        let mut peer: Vec<DigestEntry> = peer_digest.to_vec();
        peer.sort_unstable();
        let peer_version = |robot: RobotId, tile: TileKey| {
            // The highest version the peer lists for (robot, tile), 0 if none.
            let hi = peer.partition_point(|e| (e.robot, e.tile) <= (robot, tile));
            peer[..hi]
                .last()
                .filter(|e| e.robot == robot && e.tile == tile)
                .map_or(0, |e| e.version)
        };
        self.digest()
            .into_iter()
            .filter(|e| e.version > peer_version(e.robot, e.tile))
            .filter_map(|e| self.tile_delta(e.robot, e.tile))
            .collect()
    }
}

/// Replaces a layer tile's cells by `new`, keeping the fused sums and known count right.
pub(crate) fn replace_cells(
    old: &mut [i16; TILE_CELLS],
    new: &[i16],
    fused: &mut FusedTile,
) -> TileMask {
    // A newer version of a tile usually differs in a few rows: equal rows are skipped whole.
    let mut known = i64::from(fused.known);
    let mut mask = TileMask::EMPTY;
    let row = TILE_SIZE as usize;
    for (y, word) in mask.0.iter_mut().enumerate() {
        let r = y * row..(y + 1) * row;
        if old[r.clone()] == new[r.clone()] {
            continue;
        }
        let mut bits = 0u64;
        for (x, ((old, &new), sum)) in old[r.clone()]
            .iter_mut()
            .zip(&new[r.clone()])
            .zip(fused.sum[r].iter_mut())
            .enumerate()
        {
            let before = *sum;
            let after = before + i32::from(new) - i32::from(*old);
            *sum = after;
            known += i64::from(after != 0) - i64::from(before != 0);
            bits |= u64::from(new != *old) << x;
            *old = new;
        }
        *word = bits;
    }
    fused.known = u32::try_from(known).expect("known counts cells of one tile");
    mask
}
