//! Rejoining after a restart: recovering the own layer from peers' copies.
//!
//! # The problem
//!
//! A robot's process that dies and starts again with the same robot id begins with an empty
//! own layer whose clock restarts at 0, while its peers still hold the layer it shared before
//! dying, at versions up to that run's last clock. Two things must hold: what it shared is not
//! lost, and what it observes now reaches the fleet (peers keep the highest version per tile, so
//! new tiles at versions 1, 2, … would be stale to them).
//!
//! # Combining the two parts of a layer, exactly
//!
//! A layer cell is a clamped running sum: each update is `x ↦ clamp(x + inc, l_min, l_max)`.
//! These maps are closed under composition: a run of them is `x ↦ clamp(x + s, a, b)` for some
//! `(s, a, b)` ([`Xf`]). A tracked layer ([`OccupancyMap::track_restarts`], the map's own robot)
//! keeps, per cell of every tile this process scanned, the composition of all updates this
//! process made — also the ones the clamp swallowed. The tile's cells are always that map
//! applied to the tile's *base*: nothing (0) at first, or the copy of what an earlier start
//! shared, once one is merged ([`OccupancyMap::merge_own`]). Merging a copy `B` sets the cells to
//! `T(B)`: exactly what the layer would hold had the process never died and made its new
//! updates on top of `B`. Nothing is counted twice (the copy and the new updates are disjoint
//! evidence of one robot, applied once each, in their real order), nothing is lost, and a later
//! copy (a higher version of the earlier start's tile, from another peer) replaces the base and
//! is combined the same way. A tile this process never scanned simply adopts the copy, at its
//! version. The cost is 8 bytes per cell (32 KiB per tile) for the own tiles scanned by this
//! process, kept for the process's lifetime.
//!
//! # Versions
//!
//! Which copies to take ([`OccupancyMap::wants_own`]): a tile version of the own layer that this
//! process did not make, above the base already merged. Versions made here only grow, so one
//! above the held version was not; below it, the versions made here for a tile lie in
//! `[first, pre_last]` (made before the layer learned of an earlier start) or above
//! `learned_at` (the layer clock right after the first copy was merged). A copy's version `v`
//! moves the layer clock to at least `v + REJOIN_GAP`, and a combined tile gets the next clock
//! value: above every version seen anywhere, so peers accept it, and far above, so that
//! versions of the earlier start that no peer has shown yet (fewer than `REJOIN_GAP` of them)
//! are below `learned_at` and are still told apart from new ones.
//!
//! Until the first copy arrives, the new process's versions are small, so peers holding the
//! earlier start's tiles keep them (they look newer): this is what keeps them from being lost
//! before the restarted process merged them. Its tiles that no peer held are accepted at once.
//!
//! # Limits
//!
//! - A version the new process made before learning of the earlier start can be in the range
//!   `[first, pre_last]` it used for a tile, and equal to (or, as the range is not the exact
//!   set, merely within it, as) the earlier start's latest version of that tile; it is then
//!   taken for its own and that copy is not merged, and the earlier observations of that tile
//!   are lost once peers take the new process's next version. It needs the tile changed by the
//!   new process, before it heard from any peer (within about one digest period of the
//!   restart), at clock values around the earlier start's last version of the tile: a tile
//!   last changed within the earlier start's first seconds. A distinct version space per start
//!   (from the incarnation) would remove it; not done.
//! - The header's `incarnation` is not used: a tile pulled from a peer carries the peer's header,
//!   so it does not say which start of the layer's owner made the tile; and letting a newer
//!   start's versions win at once would make peers drop the earlier copies before they were
//!   merged.
//! - Two live processes with the same robot id are not supported (each would take the other's
//!   tiles for an earlier start's).

use super::merge::replace_cells;
use super::model::Quantized;
use super::store::{FusedTile, LayerTile, zeroed};
use super::{CellRect, OccupancyError, OccupancyMap, RobotId, TILE_CELLS, TileDelta, TileKey};

/// How far a copy of an earlier start's tile moves the layer clock past its version (2³²).
pub const REJOIN_GAP: u64 = 1 << 32;

/// A composition of clamped increments, `x ↦ clamp(x + s, a, b)`, on fixed-point log-odds in
/// `[l_min, l_max]`; `s` is kept within `[a - l_max, b - l_min]`, where it changes nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Xf {
    s: i32,
    a: i16,
    b: i16,
}

impl Xf {
    /// The identity on `[l_min, l_max]`.
    pub(crate) fn identity(q: &Quantized) -> Xf {
        Xf {
            s: 0,
            a: q.min,
            b: q.max,
        }
    }

    /// Follows this map by `x ↦ clamp(x + inc, l_min, l_max)`.
    #[inline(always)]
    pub(crate) fn add(&mut self, inc: i16, q: &Quantized) {
        let (lo, hi, inc) = (i32::from(q.min), i32::from(q.max), i32::from(inc));
        let a = (i32::from(self.a) + inc).clamp(lo, hi);
        let b = (i32::from(self.b) + inc).clamp(lo, hi);
        self.s = (self.s + inc).clamp(a - hi, b - lo);
        self.a = a as i16;
        self.b = b as i16;
    }

    /// The map applied to `x` (in `[l_min, l_max]`).
    #[inline(always)]
    pub(crate) fn apply(self, x: i16) -> i16 {
        (i32::from(x) + self.s).clamp(i32::from(self.a), i32::from(self.b)) as i16
    }
}

/// What this process did to one tile of a tracked layer.
#[derive(Debug, Clone)]
pub(crate) struct OwnTrack {
    /// The first version this process gave the tile (0: none yet).
    pub first: u64,
    /// The last version this process gave the tile before the layer learned of an earlier start
    /// (0: none).
    pub pre_last: u64,
    /// The version of the earlier start's copy the cells are based on (0: none).
    pub base: u64,
    /// Per cell, the composition of this process's updates.
    pub xf: Box<[Xf]>,
}

/// What [`OccupancyMap::merge_own`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OwnMerge {
    /// The tile was not scanned by this process: the copy was taken as it is, at its version
    /// (peers hold it already; nothing to send).
    Adopted {
        /// The tile's cells.
        dirty: CellRect,
    },
    /// The copy was combined with this process's observations into a new version, above every
    /// version seen: send it to peers.
    Rebased {
        /// The tile's cells.
        dirty: CellRect,
        /// The new version.
        version: u64,
    },
    /// Not a copy this map wants (its own version, or one already merged); nothing changed.
    NotNewer {
        /// The version held.
        held: u64,
    },
}

impl OccupancyMap {
    /// Tracks this process's updates to `robot`'s layer (the map's own robot) so that copies of
    /// what an earlier start of it shared can be merged back exactly. Per cell of every tile
    /// this process scans, the layer keeps the composition of all its updates, `x ↦ clamp(x + s,
    /// a, b)` (8 bytes per cell), so merging a copy `B` of the tile sets the cells to what they
    /// would hold had the process never died and made its updates on top of `B`: nothing is
    /// counted twice and nothing is lost. Call it before inserting any scan; idempotent.
    pub fn track_restarts(&mut self, robot: RobotId) -> Result<(), OccupancyError> {
        self.check_room(robot, false)?;
        let layer = self.layers.entry(robot).or_default();
        layer.tracked = true;
        Ok(())
    }

    /// Whether `robot`'s layer is tracked.
    pub fn is_tracked(&self, robot: RobotId) -> bool {
        self.layers.get(&robot).is_some_and(|l| l.tracked)
    }

    /// Whether a tracked layer wants a peer's copy of `tile` at `version`: a version this
    /// process did not make, newer than the copy already merged (see
    /// [`OccupancyMap::track_restarts`]).
    /// For other layers: whether `version` is above the one held.
    pub fn wants_own(&self, robot: RobotId, tile: TileKey, version: u64) -> bool {
        let Some(layer) = self.layers.get(&robot) else {
            return version > 0;
        };
        let Some(t) = layer.tiles.get(&tile) else {
            return version > 0;
        };
        if version > t.version {
            return true; // never made here: versions made here only grow
        }
        let Some(o) = t.own.as_deref().filter(|_| layer.tracked) else {
            return false; // held is a copy (or the plain join): older or the same
        };
        // Made here: within [first, pre_last] before the layer learned of an earlier start,
        // above `learned_at` after.
        let made_before = o.first > 0 && (o.first..=o.pre_last).contains(&version);
        let made_after = layer.learned_at > 0 && version > layer.learned_at;
        version > o.base && !made_before && !made_after
    }

    /// Merges a peer's copy of a tile of a tracked layer, made by an earlier start of this
    /// robot (see [`OccupancyMap::track_restarts`]). Invalid deltas, and deltas beyond the limits,
    /// change nothing and return an error. An untracked layer gets the plain join
    /// ([`OccupancyMap::apply_delta`]).
    pub fn merge_own(&mut self, delta: &TileDelta) -> Result<OwnMerge, OccupancyError> {
        self.validate_delta(delta)?;
        if !self.is_tracked(delta.robot) {
            return Ok(match self.apply_delta(delta)? {
                super::ApplyOutcome::Applied { dirty, .. } => OwnMerge::Adopted { dirty },
                super::ApplyOutcome::Stale { held } => OwnMerge::NotNewer { held },
            });
        }
        let held = self.held_version(delta.robot, delta.tile);
        if !self.wants_own(delta.robot, delta.tile, delta.version) {
            return Ok(OwnMerge::NotNewer { held });
        }
        let new_tile = !self
            .layers
            .get(&delta.robot)
            .is_some_and(|l| l.tiles.contains_key(&delta.tile));
        self.check_room(delta.robot, new_tile)?;
        let layer = self
            .layers
            .get_mut(&delta.robot)
            .expect("a tracked layer exists");
        layer.clock = layer.clock.max(delta.version.saturating_add(REJOIN_GAP));
        if layer.learned_at == 0 {
            layer.learned_at = layer.clock;
        }
        let tile = layer.tiles.entry(delta.tile).or_insert_with(|| LayerTile {
            version: 0,
            cells: zeroed(),
            own: None,
        });
        if new_tile {
            self.layer_tiles += 1;
        }
        let fused = self.fused.entry(delta.tile).or_insert_with(FusedTile::new);
        let dirty = delta.tile.rect();
        match tile.own.as_deref_mut() {
            None => {
                let _ = replace_cells(&mut tile.cells, &delta.cells, fused);
                tile.version = delta.version;
                Ok(OwnMerge::Adopted { dirty })
            }
            Some(own) => {
                let mut cells = vec![0i16; TILE_CELLS];
                for ((c, &b), xf) in cells.iter_mut().zip(delta.cells.iter()).zip(own.xf.iter()) {
                    *c = xf.apply(b);
                }
                own.base = delta.version;
                let _ = replace_cells(&mut tile.cells, &cells, fused);
                layer.clock += 1;
                tile.version = layer.clock;
                Ok(OwnMerge::Rebased {
                    dirty,
                    version: layer.clock,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn q() -> Quantized {
        crate::occupancy::SensorModel::default().quantize().unwrap()
    }

    proptest! {
        /// The composed map equals the clamped updates applied one by one, from any start.
        #[test]
        fn composition_equals_sequential_clamped_updates(
            start in -2040i16..=3560,
            incs in prop::collection::vec(prop_oneof![Just(867i16), Just(-415i16), -3000i16..3000], 0..200),
        ) {
            let q = q();
            let x0 = start.clamp(q.min, q.max);
            let mut xf = Xf::identity(&q);
            let mut x = x0;
            for &inc in &incs {
                x = (i32::from(x) + i32::from(inc)).clamp(i32::from(q.min), i32::from(q.max)) as i16;
                xf.add(inc, &q);
                prop_assert_eq!(xf.apply(x0), x);
                prop_assert!(xf.a <= xf.b);
            }
        }
    }
}
