//! One planning cycle: frontier targets, one cost field, scores; and target choice.
//!
//! Per cycle the agent (1) brings its [`FrontierMap`](cairn_core::frontier::FrontierMap) up to
//! date from the mirror's dirty region and clusters it, (2) inflates a copy of the ternary
//! mirror in which peers' footprints and temporarily blocked spots are stamped as obstacles,
//! (3) runs one Dijkstra cost field from the robot's cell, and (4) scores every target at a
//! reachable viewpoint: information gain by simulated beams on the gain mirror (see [`super::mapping`]), path cost
//! from the field, utility `IG − α·cost`. Planning uses [`UnknownPolicy::Blocked`]: paths run
//! through known free space only and end on the known/unknown border.

use std::cell::RefCell;
use std::collections::BTreeMap;

use cairn_core::frontier::FrontierConfig;
use cairn_core::ig::{self, BeamFan, IgScratch, SensorSpec};
use cairn_core::planning::{
    CostField, TightBand, Traversability, UnknownPolicy, astar, inflate_banded, reinflate_banded,
    smooth_path,
};
use cairn_core::{Cell, Grid, GridGeometry};
use rayon::prelude::*;

use super::Pose2;
use super::config::AgentConfig;
use super::mapping::MapState;

/// One target as scored for this robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// Target id within this cycle's snapshot.
    pub id: u32,
    /// Frontier centroid, world metres.
    pub centroid: [f64; 2],
    /// Reachable viewpoint (the frontier module's, moved to the nearest reachable cell when
    /// needed), world metres.
    pub viewpoint: [f64; 2],
    /// Frontier size, cells.
    pub size: u32,
    /// Expected information gain at the viewpoint, bits.
    pub ig: f64,
    /// Path cost to the viewpoint, metres (`f64::INFINITY` when unreachable).
    pub cost: f64,
    /// `ig − α·cost`.
    pub utility: f64,
}

/// The products of one planning cycle.
#[derive(Debug)]
pub struct PlanCycle {
    /// Traversability the field was computed on (blocked spots stamped; peers not).
    pub trav: Traversability,
    /// Cost field from the robot's (nearest traversable) cell, on `trav`: what targets are
    /// scored with.
    pub field: CostField,
    /// `trav` with nearby peers stamped as obstacles (`None` when no peer is near): what the
    /// path to the goal is planned on.
    pub peer_trav: Option<Traversability>,
    /// Every target, in snapshot order.
    pub scored: Vec<Scored>,
}

/// The information gains of earlier planning cycles, and the simulated sensor's beams.
///
/// A viewpoint's gain depends only on the gain mirror within the simulated sensor's range, so
/// it is reused as long as no cell there changed class ([`MapState::changed_since`]); the
/// result is exactly what recomputing would give. Entries not looked up in a cycle are dropped.
/// Gains are taken from the centre of the viewpoint's cell, with the beams traced once
/// ([`BeamFan`]).
///
/// The inflated mirror is kept too, with the generation it is of, and brought up to date from
/// the tiles that changed class since ([`MapState::changed_tiles_since`],
/// [`reinflate_banded`]): exactly the inflation afresh, for the changed area's work.
#[derive(Debug, Default)]
pub struct Planner {
    ig_cache: BTreeMap<(i64, i64), (f64, u64)>,
    ig_used: BTreeMap<(i64, i64), (f64, u64)>,
    fan: Option<BeamFan>,
    inflation: Option<Inflation>,
}

/// An inflation of the ternary mirror as of a map generation, with what it was inflated by.
#[derive(Debug)]
struct Inflation {
    trav: Traversability,
    generation: u64,
    radius: f64,
    band: TightBand,
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The frontier settings derived from the agent's configuration.
///
/// `min_frontier_cells` is capped at the cells across the robot's diameter: a frontier is
/// always at least as wide as the gap it is seen through, and a gap the robot fits through must
/// never be filtered out as noise. (On coarse maps, e.g. Moving AI grids at 0.5 m, a door is one
/// cell wide; with a fixed three-cell minimum every door was dropped and the robots found no
/// targets at all.)
pub fn frontier_config(cfg: &AgentConfig) -> FrontierConfig {
    let door_cells = ((2.0 * cfg.robot_radius / cfg.resolution).floor() as usize).max(1);
    FrontierConfig {
        min_cluster_cells: cfg.min_frontier_cells.min(door_cells) as u32,
        max_target_cells: cfg.max_frontier_cells as u32,
        robot_radius_m: cfg.blocking_radius(),
        viewpoint_search_m: cfg.motion.viewpoint_search_radius,
    }
}

/// The simulated sensor for information gain.
pub fn sensor_spec(cfg: &AgentConfig) -> SensorSpec {
    SensorSpec {
        beams: cfg.sensor.ig_beams,
        fov: cfg.sensor.ig_fov,
        max_range: cfg.objective.gain_range,
        occupied_prob: 0.65,
        skip_shadowed: false,
    }
}

/// The traversable cell nearest to the cell `c` within `max_cells`, ties to the smaller
/// `(dy, dx)` scan order; `None` when none.
fn nearest_traversable(trav: &Traversability, c: (i64, i64), max_cells: i64) -> Option<(i64, i64)> {
    if trav.is_traversable(c.0, c.1) {
        return Some(c);
    }
    let mut best: Option<((i64, i64), i64)> = None;
    for dy in -max_cells..=max_cells {
        for dx in -max_cells..=max_cells {
            let d2 = dx * dx + dy * dy;
            if d2 > max_cells * max_cells || best.is_some_and(|(_, b)| d2 >= b) {
                continue;
            }
            if trav.is_traversable(c.0 + dx, c.1 + dy) {
                best = Some(((c.0 + dx, c.1 + dy), d2));
            }
        }
    }
    best.map(|(c, _)| c)
}

/// The reachable cell nearest to `point` within `radius` metres (ties: the cheaper), with its
/// cost; `None` when nothing within reach is reachable.
pub fn reachable_near(
    field: &CostField,
    point: [f64; 2],
    radius: f64,
) -> Option<((i64, i64), f64)> {
    let g = field.geometry();
    let (cx, cy) = g.world_to_cell(point[0], point[1]);
    let direct = field.cost(cx, cy);
    if direct.is_finite() {
        return Some(((cx, cy), direct));
    }
    let k = (radius / g.resolution).ceil() as i64;
    let mut best: Option<((i64, i64), f64, f64)> = None;
    for y in cy - k..=cy + k {
        for x in cx - k..=cx + k {
            let c = field.cost(x, y);
            if !c.is_finite() {
                continue;
            }
            let d = dist(g.cell_center(x, y), point);
            if d > radius {
                continue;
            }
            let better = match best {
                None => true,
                Some((_, bd, bc)) => d < bd - 1e-12 || (d <= bd + 1e-12 && c < bc),
            };
            if better {
                best = Some(((x, y), d, c));
            }
        }
    }
    best.map(|(c, _, cost)| (c, cost))
}

/// Frontier cells sampled by [`reachable_on`].
const FRONTIER_SAMPLES: usize = 16;

/// The cheapest reachable cell within `2·radius` of one of the target's frontier cells (up to
/// [`FRONTIER_SAMPLES`] of them, evenly spread), with its cost.
///
/// For a target whose viewpoint cannot be reached: the viewpoint is the clear cell nearest the
/// centroid, and a frontier seen through a gap can have its centroid out beyond the gap, in
/// free space no path leads to yet, while the cells on this side are a few steps away. Without
/// this the whole target was unreachable; in a maze all robots stopped at 20 % with frontiers
/// like that in every corridor mouth.
fn reachable_on(
    field: &CostField,
    t: &cairn_core::frontier::Target,
    radius: f64,
) -> Option<((i64, i64), f64)> {
    let g = field.geometry();
    let stride = t.cells.len().div_ceil(FRONTIER_SAMPLES).max(1);
    t.cells
        .iter()
        .step_by(stride)
        .filter_map(|&i| {
            let (x, y) = g.coords(i as usize);
            reachable_near(field, g.cell_center(x.into(), y.into()), 2.0 * radius)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
}

/// The cells a disc of `radius` metres around each of `points` covers: every cell whose centre
/// is within `radius`, and always the cell holding the point (so `radius` 0 gives single
/// cells). Cells may lie outside the grid and repeat.
fn stamped_cells(g: &GridGeometry, points: &[[f64; 2]], radius: f64) -> Vec<(i64, i64)> {
    let k = (radius / g.resolution).ceil() as i64;
    let mut out = Vec::new();
    for p in points {
        let (cx, cy) = g.world_to_cell(p[0], p[1]);
        out.push((cx, cy));
        for y in cy - k..=cy + k {
            for x in cx - k..=cx + k {
                if dist(g.cell_center(x, y), *p) <= radius + 1e-9 {
                    out.push((x, y));
                }
            }
        }
    }
    out
}

/// The tight band of [`inflated`].
fn tight_band(cfg: &AgentConfig) -> TightBand {
    TightBand {
        radius_m: cfg.planning_radius(),
        factor: cfg.tight_factor,
    }
}

/// `cells` inflated for planning (unknown cells blocked): blocked within the footprint's
/// [`AgentConfig::blocking_radius`] of an obstacle, tight out to the preferred
/// [`AgentConfig::planning_radius`].
fn inflated(cells: &Grid<Cell>, cfg: &AgentConfig) -> Option<Traversability> {
    inflate_banded(
        cells,
        cfg.blocking_radius(),
        Some(tight_band(cfg)),
        UnknownPolicy::Blocked,
    )
    .ok()
}

/// [`inflated`] of `map`'s ternary mirror `cells`, from the inflation kept in `slot` brought up
/// to date where the mirror changed since, or afresh when that is not possible (none kept, the
/// mirror rebuilt, other settings, or more changed than a fresh inflation would cost); the
/// result is kept in `slot`.
fn inflated_from(
    slot: &mut Option<Inflation>,
    map: &MapState,
    cells: &Grid<Cell>,
    cfg: &AgentConfig,
) -> Option<Traversability> {
    let (radius, band) = (cfg.blocking_radius(), tight_band(cfg));
    let g = cells.geometry();
    let kept = slot
        .take()
        .filter(|k| k.radius == radius && k.band == band && k.trav.geometry() == g);
    let updated = kept.and_then(|mut k| {
        let mut changed = map.changed_tiles_since(k.generation)?;
        // Neighbouring tiles of one row as one rectangle: each rectangle's surroundings are
        // redone, so that of two side by side twice.
        changed.sort_unstable_by_key(|r| (r.y0, r.x0));
        changed.dedup_by(|next, run| {
            let joins = next.y0 == run.y0 && next.y1 == run.y1 && next.x0 == run.x1;
            if joins {
                run.x1 = next.x1;
            }
            joins
        });
        // Each rectangle's obstacles within twice the band's reach are stamped again: once
        // that adds up to the mirror's area, a fresh inflation is cheaper.
        let reach = 2 * (band.radius_m / g.resolution).ceil() as i64;
        let work: i64 = changed.iter().map(|r| r.expanded(reach).area()).sum();
        if work >= g.len() as i64 {
            return None;
        }
        reinflate_banded(
            &mut k.trav,
            cells,
            &changed,
            radius,
            Some(band),
            UnknownPolicy::Blocked,
        )
        .ok()?;
        Some(k.trav)
    });
    let trav = match updated {
        Some(t) => t,
        None => inflated(cells, cfg)?,
    };
    *slot = Some(Inflation {
        trav: trav.clone(),
        generation: map.generation(),
        radius,
        band,
    });
    Some(trav)
}

/// [`inflated`], with the cells `extra` as obstacles too.
fn traversability(
    cells: &Grid<Cell>,
    extra: &[(i64, i64)],
    cfg: &AgentConfig,
) -> Option<Traversability> {
    let mut trav = inflated(cells, cfg)?;
    trav.block_discs(extra, cfg.blocking_radius()).ok()?;
    Some(trav)
}

impl Planner {
    /// Runs one planning cycle from `pose`. `avoid` lists points to keep out of planning: the
    /// first `peers` are peers' positions (stamped with the peer radius plus the safety margin), the rest temporarily
    /// blocked spots (stamped as single cells). `None` when the map is still empty or the
    /// robot has no traversable cell near it.
    pub fn plan_cycle(
        &mut self,
        map: &mut MapState,
        pose: Pose2,
        avoid: &[[f64; 2]],
        peers: usize,
        cfg: &AgentConfig,
    ) -> Option<PlanCycle> {
        map.update_frontier();
        let map: &MapState = map;
        let cells = map.cells()?;
        let radius = cfg.blocking_radius();
        let (peer_pts, marks) = avoid.split_at(peers.min(avoid.len()));
        let g = *cells.geometry();
        // Two independent pieces, side by side: the frontier targets; the peer-free
        // traversability with its cost field, and the traversability with peers. One
        // inflation serves both maps: the marks, and the peers, are blocked into copies of it
        // (`Traversability::block_discs`: the same maps as marking them before inflating).
        //
        // Targets are scored on the map without peers: a peer standing in a door or corridor
        // is gone by the time the robot gets there, and treating it as a wall made everything
        // behind it unreachable (in small rooms with several robots, every target). Only the
        // path actually followed now avoids them (`peer_trav`).
        let mark_cells = stamped_cells(&g, marks, 0.0);
        let inflation = &mut self.inflation;
        let fields_of = || {
            let base = inflated_from(inflation, map, cells, cfg)?;
            let peer_trav = if peer_pts.is_empty() {
                None
            } else {
                // A path must pass a peer with the envelope's margin to spare, or the envelope
                // stops the robot beside it; one extra cell absorbs the grid's rounding.
                let peer_stamp = cfg.avoid.peer_radius + cfg.avoid.safety_margin + cfg.resolution;
                let mut extra = stamped_cells(&g, peer_pts, peer_stamp);
                extra.extend_from_slice(&mark_cells);
                let mut t = base.clone();
                t.block_discs(&extra, radius).ok().map(|()| t)
            };
            let mut trav = base;
            trav.block_discs(&mark_cells, radius).ok()?;
            let here = g.world_to_cell(pose.x, pose.y);
            // The robot may stand inside the inflation margin (it was pushed there, or the map
            // changed under it); plan from the nearest cell it could be on.
            let reach = ((radius + cfg.avoid.peer_radius) / g.resolution).ceil() as i64 + 1;
            let start = nearest_traversable(&trav, here, reach)?;
            let field = CostField::compute(&trav, start).ok()?;
            Some((trav, field, peer_trav))
        };
        let (targets, fields) =
            rayon::join(|| map.frontier_targets(&frontier_config(cfg)), fields_of);
        let targets = targets?;
        let (trav, field, peer_trav) = fields?;
        let generation = map.generation();
        // The beams end at `max_range`; a cell of slack for where they start and stop.
        let reach = cfg.objective.gain_range + 2.0 * g.resolution;
        let logodds = map.gain()?;
        let fan = fan_for(&mut self.fan, cfg, logodds)?;
        // Viewpoints and path costs first; then the gains not reusable from the last cycle,
        // each viewpoint cell once, side by side (each is a pure function of the gain mirror,
        // so the order they run in does not matter); then the scores in target order.
        let mut rows = Vec::with_capacity(targets.len());
        for t in &targets {
            let near_vp = t
                .viewpoint
                .and_then(|vp| reachable_near(&field, vp.world, 2.0 * radius));
            let (viewpoint, cost) = match near_vp.or_else(|| reachable_on(&field, t, radius)) {
                Some((c, cost)) => (g.cell_center(c.0, c.1), cost),
                None => match t.viewpoint {
                    Some(vp) => (vp.world, f64::INFINITY),
                    None => continue,
                },
            };
            rows.push((
                t,
                viewpoint,
                cost,
                g.world_to_cell(viewpoint[0], viewpoint[1]),
            ));
        }
        self.ig_used.clear();
        let mut missing = Vec::new();
        for &(_, viewpoint, cost, key) in &rows {
            if !cost.is_finite() || self.ig_used.contains_key(&key) {
                continue;
            }
            let cached = self
                .ig_cache
                .get(&key)
                .copied()
                .filter(|&(_, at)| !map.changed_since(viewpoint, reach, at));
            match cached {
                Some(entry) => {
                    self.ig_used.insert(key, entry);
                }
                None => {
                    // Marks the cell as handled; the gain is filled in below.
                    self.ig_used.insert(key, (0.0, generation));
                    missing.push((key, viewpoint));
                }
            }
        }
        let gains: Vec<f64> = missing
            .par_iter()
            .map(|(_, viewpoint)| gain_at(fan, logodds, *viewpoint))
            .collect();
        for ((key, _), ig) in missing.iter().zip(gains) {
            self.ig_used.insert(*key, (ig, generation));
        }
        let scored = rows
            .into_iter()
            .map(|(t, viewpoint, cost, key)| {
                let ig = match self.ig_used.get(&key) {
                    Some(&(ig, _)) if cost.is_finite() => ig,
                    _ => 0.0,
                };
                Scored {
                    id: t.id,
                    centroid: t.centroid,
                    viewpoint,
                    size: t.size_cells,
                    ig,
                    cost,
                    utility: ig::utility(ig, cost, cfg.objective.alpha),
                }
            })
            .collect();
        std::mem::swap(&mut self.ig_cache, &mut self.ig_used);
        Some(PlanCycle {
            trav,
            field,
            peer_trav,
            scored,
        })
    }

    /// Expected information gain of a full sensor sweep from the centre of the cell holding
    /// `point` on `map`'s gain mirror, bits (0 off the map).
    pub fn information_gain_at(
        &mut self,
        map: &MapState,
        point: [f64; 2],
        cfg: &AgentConfig,
    ) -> f64 {
        let Some(logodds) = map.gain() else {
            return 0.0;
        };
        match fan_for(&mut self.fan, cfg, logodds) {
            Some(fan) => gain_at(fan, logodds, point),
            None => 0.0,
        }
    }
}

/// The beam fan of `cfg`'s simulated sensor in `slot`, traced again when the sensor or the
/// map's cell size changed, prepared for `logodds`'s width; `None` when the sensor is invalid.
fn fan_for<'a>(
    slot: &'a mut Option<BeamFan>,
    cfg: &AgentConfig,
    logodds: &Grid<f32>,
) -> Option<&'a BeamFan> {
    let spec = sensor_spec(cfg);
    let g = logodds.geometry();
    if !slot.as_ref().is_some_and(|f| f.fits(&spec, g.resolution)) {
        *slot = BeamFan::new(&spec, g.resolution).ok();
    }
    let fan = slot.as_mut()?;
    fan.set_width(g.width);
    Some(fan)
}

thread_local! {
    /// Each thread's buffers for [`BeamFan::gain`]: viewpoints are scored side by side, and the
    /// buffers (a stamp per map cell) are too large to allocate per viewpoint.
    static IG_SCRATCH: RefCell<IgScratch> = RefCell::new(IgScratch::new());
}

/// Information gain from the centre of the cell holding `point`, bits; 0 off the map.
fn gain_at(fan: &BeamFan, logodds: &Grid<f32>, point: [f64; 2]) -> f64 {
    let cell = logodds.geometry().world_to_cell(point[0], point[1]);
    IG_SCRATCH.with(|scratch| {
        fan.gain(logodds, cell, &mut scratch.borrow_mut())
            .unwrap_or(0.0)
    })
}

/// A smoothed path (world metres) from the robot to the reachable cell nearest `goal` within
/// `motion.viewpoint_search_radius`, around nearby peers when there are any; `None` when there
/// is none (with peers: none that avoids them).
pub fn path_to(plan: &PlanCycle, goal: [f64; 2], cfg: &AgentConfig) -> Option<Vec<[f64; 2]>> {
    let (cell, _) = reachable_near(&plan.field, goal, cfg.motion.viewpoint_search_radius)?;
    let g = plan.field.geometry();
    let (trav, path) = match &plan.peer_trav {
        None => (&plan.trav, plan.field.path_to(cell)?),
        Some(pt) => {
            let start = nearest_traversable(pt, plan.field.start(), 2)?;
            let k = (cfg.motion.viewpoint_search_radius / g.resolution).ceil() as i64;
            let target = nearest_traversable(pt, cell, k)?;
            (pt, astar(pt, start, target).ok()??)
        }
    };
    let smooth = smooth_path(trav, &path.cells);
    Some(smooth.iter().map(|&(x, y)| g.cell_center(x, y)).collect())
}

/// [`path_to`] through peers: the path on the cycle's field, which does not know them.
pub fn path_through_peers(
    plan: &PlanCycle,
    goal: [f64; 2],
    cfg: &AgentConfig,
) -> Option<Vec<[f64; 2]>> {
    let (cell, _) = reachable_near(&plan.field, goal, cfg.motion.viewpoint_search_radius)?;
    let path = plan.field.path_to(cell)?;
    let smooth = smooth_path(&plan.trav, &path.cells);
    let g = plan.field.geometry();
    Some(smooth.iter().map(|&(x, y)| g.cell_center(x, y)).collect())
}

/// A smoothed path to `goal` planned on the mirror without peers (blocked spots `marks` still
/// stamped), by A* to the traversable cell nearest `goal`.
pub fn path_ignoring_peers(
    map: &MapState,
    pose: Pose2,
    goal: [f64; 2],
    marks: &[[f64; 2]],
    cfg: &AgentConfig,
) -> Option<Vec<[f64; 2]>> {
    let cells = map.cells()?;
    let radius = cfg.planning_radius();
    let g = *cells.geometry();
    let trav = traversability(cells, &stamped_cells(&g, marks, 0.0), cfg)?;
    let reach = (radius / g.resolution).ceil() as i64 + 1;
    let start = nearest_traversable(&trav, g.world_to_cell(pose.x, pose.y), reach)?;
    let k = (cfg.motion.viewpoint_search_radius / g.resolution).ceil() as i64;
    let target = nearest_traversable(&trav, g.world_to_cell(goal[0], goal[1]), k)?;
    let path = astar(&trav, start, target).ok()??;
    let smooth = smooth_path(&trav, &path.cells);
    Some(smooth.iter().map(|&(x, y)| g.cell_center(x, y)).collect())
}

/// Yamauchi's choice: the cheapest reachable target (ties: lower id).
pub fn choose_nearest<'a>(usable: &[&'a Scored]) -> Option<&'a Scored> {
    usable
        .iter()
        .copied()
        .min_by(|a, b| a.cost.total_cmp(&b.cost).then(a.id.cmp(&b.id)))
}

/// The best `IG·d − α·cost`, where `d` is `intent_discount` for targets within `intent_radius`
/// of a peer's announced viewpoint or centroid and 1 otherwise (ties: lower id).
pub fn choose_utility<'a>(
    usable: &[&'a Scored],
    intents: &[[[f64; 2]; 2]],
    cfg: &AgentConfig,
) -> Option<&'a Scored> {
    let value = |s: &Scored| {
        let near = intents.iter().any(|[vp, c]| {
            dist(*vp, s.viewpoint) < cfg.intent_radius || dist(*c, s.centroid) < cfg.intent_radius
        });
        let ig = if near {
            s.ig * cfg.intent_discount
        } else {
            s.ig
        };
        ig::utility(ig, s.cost, cfg.objective.alpha)
    };
    best_by(usable, value)
}

/// The target of largest `value` (ties: lower id).
fn best_by<'a>(usable: &[&'a Scored], value: impl Fn(&Scored) -> f64) -> Option<&'a Scored> {
    usable
        .iter()
        .copied()
        .map(|s| (value(s), s))
        .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.id.cmp(&a.1.id)))
        .map(|(_, s)| s)
}

/// The target a coordinated robot heads for while it waits for its next assignment: the best
/// `gain_weight · IG / IG_max − cost`, the coordinator's objective (`IG_max` over `usable`);
/// ties to the lower id.
pub fn choose_interim<'a>(usable: &[&'a Scored], cfg: &AgentConfig) -> Option<&'a Scored> {
    let max_ig = usable.iter().map(|s| s.ig).fold(0.0, f64::max);
    let scale = if max_ig > 0.0 {
        cfg.objective.gain_weight / max_ig
    } else {
        0.0
    };
    best_by(usable, |s| scale * s.ig - s.cost)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scored(id: u32, ig: f64, cost: f64, at: [f64; 2]) -> Scored {
        Scored {
            id,
            centroid: at,
            viewpoint: at,
            size: 10,
            ig,
            cost,
            utility: ig - 5.0 * cost,
        }
    }

    #[test]
    fn the_interim_pick_weighs_gains_as_the_coordinator_does() {
        let cfg = AgentConfig::default();
        // 16 m for the largest gain: 1000 bits 20 m away (−4) loses to 10 bits 1 m away (−0.84);
        // 1000 bits 10 m away (+6) wins.
        let near = scored(0, 10.0, 1.0, [1.0, 0.0]);
        let big = scored(1, 1000.0, 20.0, [20.0, 0.0]);
        assert_eq!(choose_interim(&[&near, &big], &cfg).map(|s| s.id), Some(0));
        let closer = scored(1, 1000.0, 10.0, [10.0, 0.0]);
        assert_eq!(
            choose_interim(&[&near, &closer], &cfg).map(|s| s.id),
            Some(1)
        );
        assert!(choose_interim(&[], &cfg).is_none());
        // All gains zero: the nearest.
        let (a, b) = (
            scored(3, 0.0, 4.0, [4.0, 0.0]),
            scored(2, 0.0, 2.0, [2.0, 0.0]),
        );
        assert_eq!(choose_interim(&[&a, &b], &cfg).map(|s| s.id), Some(2));
    }

    #[test]
    fn nearest_and_utility_choices() {
        let a = scored(0, 100.0, 5.0, [5.0, 0.0]);
        let b = scored(1, 20.0, 1.0, [1.0, 0.0]);
        let c = scored(2, 300.0, 8.0, [0.0, 8.0]);
        let all = [&a, &b, &c];
        assert_eq!(choose_nearest(&all).map(|s| s.id), Some(1));
        let cfg = AgentConfig::default(); // alpha 5
        // Utilities: a 75, b 15, c 260.
        assert_eq!(choose_utility(&all, &[], &cfg).map(|s| s.id), Some(2));
        // A peer heading for c discounts it to 30 - 40 < 75.
        let intents = [[[0.0, 8.5], [0.0, 9.0]]];
        assert_eq!(choose_utility(&all, &intents, &cfg).map(|s| s.id), Some(0));
        assert_eq!(choose_nearest(&[]), None);
    }

    #[test]
    fn the_kept_inflation_brought_up_to_date_equals_inflating_afresh() {
        use super::super::testsim::{TestWorld, grid_from_rows, upsample};
        use cairn_core::RobotId;
        // Three rooms along a corridor, 0.2 m characters upsampled to 0.1 m cells; the robot
        // maps it scan by scan, its peer from the far end, and every cycle's inflation (kept
        // and brought up to date) must be the fresh one.
        let mut rows = vec!["#".repeat(60)];
        for y in 0..20 {
            let door = (8..12).contains(&y);
            let row: String = (0..60)
                .map(|x| {
                    let wall = x == 0 || x == 59 || ((x == 20 || x == 40) && !door);
                    if wall { '#' } else { '.' }
                })
                .collect();
            rows.push(row);
        }
        rows.push("#".repeat(60));
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let world_map = upsample(&grid_from_rows(&refs, 0.2), 2);
        let mut cfg = AgentConfig {
            resolution: 0.1,
            ..AgentConfig::default()
        };
        cfg.sensor.max_range = 4.0;
        let mut map = MapState::new(RobotId(0), &cfg).unwrap();
        let mut peer = MapState::new(RobotId(1), &cfg).unwrap();
        let mut planner = Planner::default();
        let mut brought_up_to_date = 0;
        for k in 0..30 {
            let x = 1.0 + 0.35 * k as f64;
            let me = Pose2::new(x, 2.0 + 0.5 * (k % 3) as f64, 0.3 * k as f64);
            let other = Pose2::new(11.0 - x, 2.2, -0.2 * k as f64);
            let w = TestWorld::new(world_map.clone(), vec![me, other], 0.2);
            map.insert_scan(me, &w.scan(0, 90, 4.0));
            peer.insert_scan(other, &w.scan(1, 90, 4.0));
            if k % 2 == 1 {
                for d in peer.take_deltas(k as f64, 0.0) {
                    map.apply_peer(&d).unwrap();
                }
            }
            if let Some(kept) = &planner.inflation
                && map
                    .changed_tiles_since(kept.generation)
                    .is_some_and(|c| !c.is_empty())
                && kept.trav.geometry() == map.cells().unwrap().geometry()
            {
                brought_up_to_date += 1;
            }
            let Some(plan) = planner.plan_cycle(&mut map, me, &[], 0, &cfg) else {
                continue;
            };
            let fresh = inflated(map.cells().unwrap(), &cfg).unwrap();
            assert!(plan.trav == fresh, "cycle {k}: the kept inflation is stale");
        }
        assert!(
            brought_up_to_date > 5,
            "only {brought_up_to_date} cycles brought the kept inflation up to date"
        );
    }

    #[test]
    fn stamping_marks_discs() {
        let g = GridGeometry::new(10, 10, 0.1, [0.0, 0.0]);
        let set = |points: &[[f64; 2]], radius: f64| {
            let mut cells = stamped_cells(&g, points, radius);
            cells.sort_unstable();
            cells.dedup();
            cells
        };
        // The centre cell and its four neighbours.
        assert_eq!(
            set(&[[0.55, 0.55]], 0.1),
            vec![(4, 5), (5, 4), (5, 5), (5, 6), (6, 5)]
        );
        // Radius 0: the cell holding the point, wherever in the cell the point is.
        assert_eq!(
            set(&[[0.52, 0.57], [0.31, 0.99]], 0.0),
            vec![(3, 9), (5, 5)]
        );
    }

    #[test]
    fn a_target_whose_viewpoint_lies_beyond_a_gap_is_reached_from_its_near_cells() {
        // Free on the left (x < 10), a wall at x = 10 with a one-cell gap at y = 5, a strip of
        // free cells beyond it seen through the gap; unknown elsewhere. Top row is y = 9.
        let wall = "..........#?????????";
        let strip = "..........#.....????";
        let gap = "................????";
        let rows = [wall, wall, wall, strip, gap, strip, wall, wall, wall, wall];
        let grid = super::super::testsim::grid_from_rows(&rows, 0.1);
        let g = grid.geometry();
        let trav = cairn_core::planning::inflate(&grid, 0.15, UnknownPolicy::Blocked).unwrap();
        let field = CostField::compute(&trav, (2, 5)).unwrap();
        // One cluster: the strip's cells and the left side's cells by the gap.
        let w = i64::from(g.width);
        let idx = |x: i64, y: i64| (y * w + x) as u32;
        let mut cells: Vec<u32> = (4..=6).map(|y| idx(9, y)).collect();
        cells.extend((11..16).flat_map(|x| [idx(x, 4), idx(x, 6)]));
        cells.sort_unstable();
        let t = cairn_core::frontier::Target {
            id: 0,
            size_cells: cells.len() as u32,
            cells,
            centroid: [1.35, 0.55],
            extent_m: 0.5,
            viewpoint: Some(cairn_core::frontier::Viewpoint {
                cell: (13, 5),
                world: [1.35, 0.55],
            }),
        };
        assert_eq!(reachable_near(&field, [1.35, 0.55], 0.3), None);
        let ((x, y), cost) = reachable_on(&field, &t, 0.15).expect("reached from this side");
        assert!(cost.is_finite());
        assert!(x <= 8 && (3..=7).contains(&y), "({x}, {y})");
        // Nothing reachable near any cell: no viewpoint.
        let far = cairn_core::frontier::Target {
            cells: (12..16).map(|x| idx(x, 4)).collect(),
            ..t
        };
        assert_eq!(reachable_on(&field, &far, 0.15), None);
    }
}
