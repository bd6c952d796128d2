//! Expected information gain of viewpoints and the utility of targets (the next-best-view
//! formulation of J. Sturm, *Visual Navigation for Flying Robots*, lecture "Exploration,
//! Multi-Robot Coordination and Coverage", TU München, 2013).
//!
//! The expected gain of a viewpoint is the entropy, in bits, of the cells its sensor would
//! observe from there on the current log-odds map: each beam is traced cell by cell with
//! [`crate::raycast::traverse`] until it leaves the grid, reaches the maximum range or enters a
//! cell that is probably occupied (`p > occupied_prob`; that cell is observed, what lies behind
//! it is not). Each cell counts once per viewpoint however many beams cross it. An unknown cell
//! (log-odds 0, p = 0.5) contributes H(0.5) = 1 bit, a saturated cell almost nothing.
//!
//! Beams stop at the grid's edge: the map is expected to be grown around the robots by at least
//! the sensor range, otherwise the gain near the edge is underestimated.
//!
//! The utility of a target for a robot is `U = IG − α·cost` (Sturm, 2013; the same trade-off of
//! gain against travel cost as Burgard et al., IEEE Transactions on Robotics 2005), with `α` in
//! bits per metre of path.

use crate::frontier::Target;
use crate::grid::Grid;
use crate::planning::CostField;
use crate::raycast::traverse;

mod fan;
pub use fan::BeamFan;

/// Why an information-gain request was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IgError {
    /// A sensor parameter is out of range; the message names it.
    #[error("invalid sensor specification: {0}")]
    InvalidSensor(&'static str),
    /// The viewpoint is outside the map or not finite.
    #[error("viewpoint ({0}, {1}) lies outside the map")]
    ViewpointOutside(f64, f64),
    /// `alpha` must be finite and non-negative.
    #[error("alpha must be finite and non-negative, got {0}")]
    InvalidAlpha(f64),
}

/// A range sensor simulated to predict what a viewpoint would observe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSpec {
    /// Number of beams, at least 1.
    pub beams: u32,
    /// Field of view, radians, in `(0, 2π]`; a full circle spaces beams evenly around it,
    /// otherwise the first and last beams lie on the edges of the field of view.
    pub fov: f64,
    /// Maximum range, metres, positive.
    pub max_range: f64,
    /// A beam stops in a cell whose occupancy probability exceeds this, in `(0, 1)`.
    pub occupied_prob: f64,
    /// The ray-tracing speed-up of S. He, "Active Simultaneous Localization and Mapping in
    /// Unstructured Environment with a Quadrotor" (appendix C), adapted to a 2-D fan: beams are
    /// traced even ones first, and an odd beam is skipped when both its neighbours ended in the
    /// same cell, since it would almost surely end there too and cross cells its neighbours
    /// already counted. Approximate: it can miss cells between the neighbours; see the crate's
    /// benches for the speed and error.
    pub skip_shadowed: bool,
}

impl Default for SensorSpec {
    /// A 360° laser with 360 beams and 8 m range.
    fn default() -> Self {
        Self {
            beams: 360,
            fov: std::f64::consts::TAU,
            max_range: 8.0,
            occupied_prob: 0.65,
            skip_shadowed: false,
        }
    }
}

impl SensorSpec {
    /// Checks the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), IgError> {
        if self.beams == 0 {
            return Err(IgError::InvalidSensor("beams must be at least 1"));
        }
        if !(self.fov > 0.0 && self.fov <= std::f64::consts::TAU + 1e-9) {
            return Err(IgError::InvalidSensor("fov must be in (0, 2π]"));
        }
        if !(self.max_range.is_finite() && self.max_range > 0.0) {
            return Err(IgError::InvalidSensor(
                "max_range must be finite and positive",
            ));
        }
        if !(self.occupied_prob > 0.0 && self.occupied_prob < 1.0) {
            return Err(IgError::InvalidSensor("occupied_prob must be in (0, 1)"));
        }
        Ok(())
    }

    /// Bearing of beam `k` relative to the sensor's heading.
    fn bearing(&self, k: u32) -> f64 {
        if self.fov >= std::f64::consts::TAU - 1e-9 {
            k as f64 * std::f64::consts::TAU / self.beams as f64
        } else if self.beams == 1 {
            0.0
        } else {
            -self.fov / 2.0 + k as f64 * self.fov / (self.beams - 1) as f64
        }
    }
}

/// Reusable buffers for [`information_gain`], so that scoring many viewpoints allocates only
/// when the map grows.
#[derive(Debug, Clone, Default)]
pub struct IgScratch {
    /// `stamps[i] == epoch` marks cell `i` as counted for the current viewpoint.
    stamps: Vec<u32>,
    epoch: u32,
    /// End cell of each beam, for the skip rule.
    ends: Vec<(i64, i64)>,
}

impl IgScratch {
    /// Empty buffers; they grow on first use.
    pub fn new() -> Self {
        Self::default()
    }

    fn begin(&mut self, cells: usize, beams: usize) {
        // Only grows: stamps past the map's cells are never read, and the ones in use are all
        // older than the epoch about to begin. (One scratch may serve maps of several sizes,
        // e.g. a thread scoring for several robots.)
        if self.stamps.len() < cells {
            self.stamps.resize(cells, 0);
        }
        if self.epoch == u32::MAX {
            self.stamps.fill(0);
            self.epoch = 0;
        }
        self.epoch += 1;
        self.ends.resize(beams, (i64::MIN, i64::MIN));
    }
}

/// Entropy of a binary cell with log-odds `l`, bits.
pub fn entropy_bits(l: f32) -> f64 {
    if l == 0.0 {
        return 1.0;
    }
    let p = 1.0 / (1.0 + (-(l as f64)).exp());
    let q = 1.0 - p;
    let term = |v: f64| if v > 0.0 { -v * v.log2() } else { 0.0 };
    term(p) + term(q)
}

/// The running gain of one viewpoint: each cell counts once (by its stamp) at its entropy, and a
/// beam goes on through a cell unless it is probably occupied.
struct Tally {
    epoch: u32,
    stop_above: f32,
    /// Saturated and unknown cells repeat the same few values; remembering the last two
    /// (a beam from known free space into the unknown alternates between two) saves most
    /// exp/log calls.
    last_l: f32,
    last_h: f64,
    prev_l: f32,
    prev_h: f64,
    total: f64,
}

impl Tally {
    fn new(epoch: u32, occupied_prob: f64) -> Self {
        Self {
            epoch,
            stop_above: (occupied_prob / (1.0 - occupied_prob)).ln() as f32,
            last_l: 0.0,
            last_h: 1.0,
            prev_l: 0.0,
            prev_h: 1.0,
            total: 0.0,
        }
    }

    /// Counts cell `i` of `data` unless its stamp says it was counted; whether a beam goes on.
    #[inline(always)]
    fn visit(&mut self, data: &[f32], stamps: &mut [u32], i: usize) -> bool {
        let l = data[i];
        if stamps[i] != self.epoch {
            stamps[i] = self.epoch;
            if l != self.last_l {
                let h = if l == self.prev_l {
                    self.prev_h
                } else {
                    entropy_bits(l)
                };
                self.prev_l = self.last_l;
                self.prev_h = self.last_h;
                self.last_l = l;
                self.last_h = h;
            }
            self.total += self.last_h;
        }
        l <= self.stop_above
    }
}

/// Checks the sensor and the viewpoint (finite, on the map) and readies `scratch` for one view.
fn begin_view(
    logodds: &Grid<f32>,
    pose: [f64; 3],
    sensor: &SensorSpec,
    scratch: &mut IgScratch,
) -> Result<(), IgError> {
    sensor.validate()?;
    let g = logodds.geometry();
    let (cx, cy) = g.world_to_cell(pose[0], pose[1]);
    let finite = pose[0].is_finite() && pose[1].is_finite() && pose[2].is_finite();
    if !(finite && g.contains(cx, cy)) {
        return Err(IgError::ViewpointOutside(pose[0], pose[1]));
    }
    scratch.begin(g.len(), sensor.beams as usize);
    Ok(())
}

/// Expected information gain, bits, of a sensor at `pose = [x, y, yaw]` (world metres and
/// radians) on a log-odds map.
pub fn information_gain(
    logodds: &Grid<f32>,
    pose: [f64; 3],
    sensor: &SensorSpec,
    scratch: &mut IgScratch,
) -> Result<f64, IgError> {
    begin_view(logodds, pose, sensor, scratch)?;
    let g = logodds.geometry();
    let mut tally = Tally::new(scratch.epoch, sensor.occupied_prob);
    let origin = g.world_to_grid(pose[0], pose[1]);
    let reach = sensor.max_range / g.resolution;
    let data = logodds.data();
    let w = g.width as usize;
    let trace = |k: u32, tally: &mut Tally, stamps: &mut [u32]| {
        let a = pose[2] + sensor.bearing(k);
        let end = [origin[0] + reach * a.cos(), origin[1] + reach * a.sin()];
        let mut last = (i64::MIN, i64::MIN);
        traverse(origin, end, |x, y| {
            if !g.contains(x, y) {
                return false;
            }
            last = (x, y);
            tally.visit(data, stamps, y as usize * w + x as usize)
        });
        last
    };
    let IgScratch { stamps, ends, .. } = scratch;
    if sensor.skip_shadowed && sensor.beams >= 3 {
        let n = sensor.beams;
        let full_circle = sensor.fov >= std::f64::consts::TAU - 1e-9;
        for k in (0..n).step_by(2) {
            ends[k as usize] = trace(k, &mut tally, stamps);
        }
        for k in (1..n).step_by(2) {
            let next = if k + 1 < n {
                Some(k + 1)
            } else if full_circle {
                Some(0)
            } else {
                None
            };
            let shadowed = next.is_some_and(|j| ends[(k - 1) as usize] == ends[j as usize]);
            if !shadowed {
                trace(k, &mut tally, stamps);
            }
        }
    } else {
        for k in 0..sensor.beams {
            trace(k, &mut tally, stamps);
        }
    }
    Ok(tally.total)
}

/// `U = ig − alpha·cost`. An unreachable target (`cost` infinite or NaN) has utility
/// `f64::NEG_INFINITY` whatever `alpha` is, so it never wins.
pub fn utility(ig: f64, cost: f64, alpha: f64) -> f64 {
    if !cost.is_finite() {
        return f64::NEG_INFINITY;
    }
    ig - alpha * cost
}

/// One target scored for one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetScore {
    /// The target's id.
    pub target: u32,
    /// Expected information gain at the target's viewpoint, bits (0 without a viewpoint).
    pub ig: f64,
    /// Path cost from the robot to the viewpoint, metres; `f64::INFINITY` when unreachable or
    /// without a viewpoint.
    pub cost: f64,
    /// [`utility`] of the two.
    pub utility: f64,
}

/// Scores every target for the robot whose cost field is `cost_field`: gain at the target's
/// viewpoint with the sensor facing the target's centroid, cost from the field, utility with
/// `alpha` bits per metre. Results are in the order of `targets`.
pub fn score_targets(
    targets: &[Target],
    cost_field: &CostField,
    logodds: &Grid<f32>,
    sensor: &SensorSpec,
    alpha: f64,
    scratch: &mut IgScratch,
) -> Result<Vec<TargetScore>, IgError> {
    if !(alpha.is_finite() && alpha >= 0.0) {
        return Err(IgError::InvalidAlpha(alpha));
    }
    sensor.validate()?;
    let mut out = Vec::with_capacity(targets.len());
    for t in targets {
        let Some(vp) = t.viewpoint else {
            out.push(TargetScore {
                target: t.id,
                ig: 0.0,
                cost: f64::INFINITY,
                utility: f64::NEG_INFINITY,
            });
            continue;
        };
        let [vx, vy] = vp.world;
        let (dx, dy) = (t.centroid[0] - vx, t.centroid[1] - vy);
        let yaw = if dx == 0.0 && dy == 0.0 {
            0.0
        } else {
            dy.atan2(dx)
        };
        let cost = cost_field.cost_at_world(vx, vy);
        let ig = match information_gain(logodds, [vx, vy, yaw], sensor, scratch) {
            Ok(v) => v,
            // A viewpoint off the log-odds map (the maps disagree in extent) sees nothing known.
            Err(IgError::ViewpointOutside(..)) => 0.0,
            Err(e) => return Err(e),
        };
        out.push(TargetScore {
            target: t.id,
            ig,
            cost,
            utility: utility(ig, cost, alpha),
        });
    }
    Ok(out)
}

/// What a viewpoint would see, by the voxel classes of S. He, "Active Simultaneous Localization
/// and Mapping in Unstructured Environment with a Quadrotor", adapted to a 2-D log-odds map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ViewClasses {
    /// Cells never observed (log-odds exactly 0): He's *new* voxels.
    pub new: u32,
    /// Probably-occupied cells with an unknown 4-neighbour: surface at the edge of the known.
    pub frontier: u32,
    /// Probably-occupied cells with no unknown 4-neighbour.
    pub surface: u32,
    /// Every distinct cell the beams reach.
    pub visible: u32,
}

/// Counts the classes of the cells visible from `pose` with the same beam model, stopping rule
/// and once-per-cell counting as [`information_gain`].
pub fn view_classes(
    logodds: &Grid<f32>,
    pose: [f64; 3],
    sensor: &SensorSpec,
    scratch: &mut IgScratch,
) -> Result<ViewClasses, IgError> {
    begin_view(logodds, pose, sensor, scratch)?;
    let g = logodds.geometry();
    let epoch = scratch.epoch;
    let p = sensor.occupied_prob;
    let stop_above = (p / (1.0 - p)).ln() as f32;
    let origin = g.world_to_grid(pose[0], pose[1]);
    let reach = sensor.max_range / g.resolution;
    let unknown = |x: i64, y: i64| logodds.get(x, y) == Some(&0.0);
    let mut out = ViewClasses::default();
    for k in 0..sensor.beams {
        let a = pose[2] + sensor.bearing(k);
        let end = [origin[0] + reach * a.cos(), origin[1] + reach * a.sin()];
        traverse(origin, end, |x, y| {
            let Some(i) = g.index(x, y) else {
                return false;
            };
            let l = logodds.data()[i];
            if scratch.stamps[i] != epoch {
                scratch.stamps[i] = epoch;
                out.visible += 1;
                if l == 0.0 {
                    out.new += 1;
                } else if l > stop_above {
                    if unknown(x + 1, y)
                        || unknown(x - 1, y)
                        || unknown(x, y + 1)
                        || unknown(x, y - 1)
                    {
                        out.frontier += 1;
                    } else {
                        out.surface += 1;
                    }
                }
            }
            l <= stop_above
        });
    }
    Ok(out)
}

/// The viewpoint utility of S. He, "Active Simultaneous Localization and Mapping in
/// Unstructured Environment with a Quadrotor" (eq. 11), on [`ViewClasses`]:
/// `(surface + c_frontier·frontier + c_new·new) / (max(|d_yaw|, min_turn) · visible)`.
///
/// Adaptations, because a 2-D log-odds map has no TSDF weights and a ground robot no pitch:
/// each surface cell counts 1 (the paper weighs it by how new its observations are), and the
/// turning cost is floored at `min_turn` radians so that a viewpoint straight ahead does not
/// divide by zero (a floor below `f64::EPSILON` is raised to it). Returns 0 when nothing is
/// visible. The paper uses `c = 0.1` for both.
pub fn class_utility(
    classes: &ViewClasses,
    d_yaw: f64,
    c_frontier: f64,
    c_new: f64,
    min_turn: f64,
) -> f64 {
    if classes.visible == 0 {
        return 0.0;
    }
    let gain =
        classes.surface as f64 + c_frontier * classes.frontier as f64 + c_new * classes.new as f64;
    // A non-positive floor would divide by zero for a viewpoint straight ahead.
    let turn = d_yaw.abs().max(min_turn).max(f64::EPSILON);
    gain / (turn * classes.visible as f64)
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;
    use crate::frontier::Viewpoint;
    use crate::grid::GridGeometry;
    use crate::planning::{Passage, Traversability};

    const RES: f64 = 0.1;

    fn geom(w: u32, h: u32) -> GridGeometry {
        GridGeometry::new(w, h, RES, [0.0, 0.0])
    }

    fn beam(range_cells: f64) -> SensorSpec {
        SensorSpec {
            beams: 1,
            fov: 0.1,
            max_range: range_cells * RES,
            occupied_prob: 0.7,
            skip_shadowed: false,
        }
    }

    /// Reference: a set instead of stamps, fresh every call.
    fn reference(map: &Grid<f32>, pose: [f64; 3], s: &SensorSpec) -> f64 {
        let g = map.geometry();
        traced(map, g.world_to_grid(pose[0], pose[1]), pose[2], (0, 0), s)
    }

    /// The gain of `s`'s beams traced one by one from `origin` (grid coordinates) heading `yaw`,
    /// each visited cell shifted by `shift`, counted once each in a set.
    pub(super) fn traced(
        map: &Grid<f32>,
        origin: [f64; 2],
        yaw: f64,
        shift: (i64, i64),
        s: &SensorSpec,
    ) -> f64 {
        let g = map.geometry();
        let stop = (s.occupied_prob / (1.0 - s.occupied_prob)).ln() as f32;
        let o = origin;
        let r = s.max_range / g.resolution;
        let mut seen = BTreeSet::new();
        for k in 0..s.beams {
            let a = yaw + s.bearing(k);
            traverse(o, [o[0] + r * a.cos(), o[1] + r * a.sin()], |x, y| {
                let (x, y) = (x + shift.0, y + shift.1);
                let Some(&l) = map.get(x, y) else {
                    return false;
                };
                seen.insert((x, y));
                l <= stop
            });
        }
        seen.iter()
            .map(|&(x, y)| entropy_bits(*map.get(x, y).unwrap()))
            .sum()
    }

    #[test]
    fn entropy_of_cells() {
        assert_eq!(entropy_bits(0.0), 1.0);
        assert!((entropy_bits(2.0) - entropy_bits(-2.0)).abs() < 1e-12);
        assert!(entropy_bits(2.0) < 1.0 && entropy_bits(2.0) > 0.0);
        assert!(entropy_bits(60.0) < 1e-20);
    }

    #[test]
    fn one_beam_counts_cells_until_a_hit() {
        let mut map = Grid::filled(geom(20, 3), 0.0f32);
        let mut scratch = IgScratch::new();
        let pose = [0.05, 0.15, 0.0];
        // From the centre of cell 0 to the centre of cell 10: 11 unknown cells.
        let ig = information_gain(&map, pose, &beam(10.0), &mut scratch).unwrap();
        assert!((ig - 11.0).abs() < 1e-12, "{ig}");
        *map.get_mut(4, 1).unwrap() = 5.0;
        let ig = information_gain(&map, pose, &beam(10.0), &mut scratch).unwrap();
        assert!((ig - (4.0 + entropy_bits(5.0))).abs() < 1e-12, "{ig}");
        // Leaving the grid ends the beam.
        let ig = information_gain(
            &Grid::filled(geom(5, 3), 0.0),
            pose,
            &beam(10.0),
            &mut scratch,
        )
        .unwrap();
        assert!((ig - 5.0).abs() < 1e-12);
    }

    #[test]
    fn matches_reference_and_scratch_reuse_is_harmless() {
        // Known free room (l = -6) with walls (l = +6), unknown outside, one door.
        let mut map = Grid::filled(geom(60, 50), 0.0f32);
        for y in 10..40 {
            for x in 10..50 {
                let wall = y == 10 || y == 39 || x == 10 || x == 49;
                let door = x == 49 && (20..25).contains(&y);
                *map.get_mut(x, y).unwrap() = if wall && !door { 6.0 } else { -6.0 };
            }
        }
        let sensor = SensorSpec {
            beams: 180,
            max_range: 3.0,
            ..SensorSpec::default()
        };
        let mut scratch = IgScratch::new();
        for pose in [
            [2.0, 2.0, 0.0],
            [4.5, 2.2, 1.0],
            [4.8, 2.25, -0.3],
            [0.5, 0.5, 2.0],
        ] {
            let got = information_gain(&map, pose, &sensor, &mut scratch).unwrap();
            let want = reference(&map, pose, &sensor);
            assert!((got - want).abs() < 1e-9, "{pose:?}: {got} vs {want}");
            let fresh = information_gain(&map, pose, &sensor, &mut IgScratch::new()).unwrap();
            assert_eq!(got.to_bits(), fresh.to_bits());
            let skip = SensorSpec {
                skip_shadowed: true,
                ..sensor
            };
            let approx = information_gain(&map, pose, &skip, &mut scratch).unwrap();
            assert!(
                approx <= got + 1e-9,
                "skipping beams can only see fewer cells"
            );
        }
        // Facing the door from inside sees unknown space; facing a wall does not.
        let narrow = SensorSpec {
            beams: 30,
            fov: 0.3,
            max_range: 3.0,
            ..SensorSpec::default()
        };
        let door = information_gain(&map, [4.0, 2.25, 0.0], &narrow, &mut scratch).unwrap();
        let wall = information_gain(
            &map,
            [4.0, 2.25, std::f64::consts::PI],
            &narrow,
            &mut scratch,
        )
        .unwrap();
        assert!(door > wall + 10.0, "door {door} wall {wall}");
    }

    #[test]
    fn view_classes_count_new_frontier_and_surface() {
        // Known free strip along row 1 from x = 0, a wall cell at x = 6 with unknown above it.
        let mut map = Grid::filled(geom(20, 3), -5.0f32);
        *map.get_mut(6, 1).unwrap() = 5.0;
        for x in 0..20 {
            *map.get_mut(x, 2).unwrap() = if x == 6 { 0.0 } else { -5.0 };
        }
        let mut scratch = IgScratch::new();
        let c = view_classes(&map, [0.05, 0.15, 0.0], &beam(10.0), &mut scratch).unwrap();
        assert_eq!(
            c,
            ViewClasses {
                new: 0,
                frontier: 1,
                surface: 0,
                visible: 7
            }
        );
        *map.get_mut(6, 2).unwrap() = 5.0;
        let c = view_classes(&map, [0.05, 0.15, 0.0], &beam(10.0), &mut scratch).unwrap();
        assert_eq!((c.frontier, c.surface), (0, 1));
        let u = class_utility(&c, 0.0, 0.1, 0.1, 0.5);
        assert!((u - 1.0 / (0.5 * 7.0)).abs() < 1e-12);
        assert_eq!(
            class_utility(&ViewClasses::default(), 1.0, 0.1, 0.1, 0.5),
            0.0
        );
        // Unknown cells beyond a gap count as new.
        let open = Grid::filled(geom(20, 3), 0.0f32);
        let c = view_classes(&open, [0.05, 0.15, 0.0], &beam(10.0), &mut scratch).unwrap();
        assert_eq!((c.new, c.visible), (11, 11));
    }

    #[test]
    fn rejects_bad_input() {
        let map = Grid::filled(geom(5, 5), 0.0f32);
        let mut s = IgScratch::new();
        let bad = SensorSpec {
            beams: 0,
            ..SensorSpec::default()
        };
        assert!(matches!(
            information_gain(&map, [0.2, 0.2, 0.0], &bad, &mut s),
            Err(IgError::InvalidSensor(_))
        ));
        assert!(matches!(
            information_gain(&map, [-1.0, 0.2, 0.0], &SensorSpec::default(), &mut s),
            Err(IgError::ViewpointOutside(..))
        ));
        assert!(matches!(
            information_gain(&map, [f64::NAN, 0.2, 0.0], &SensorSpec::default(), &mut s),
            Err(IgError::ViewpointOutside(..))
        ));
    }

    #[test]
    fn utility_and_scores() {
        assert_eq!(utility(10.0, 2.0, 1.5), 7.0);
        assert_eq!(utility(10.0, f64::INFINITY, 0.0), f64::NEG_INFINITY);
        let trav =
            Traversability::from_passages(&Grid::filled(geom(20, 20), Passage::Free), 1.0).unwrap();
        let field = CostField::compute(&trav, (0, 0)).unwrap();
        let map = Grid::filled(geom(20, 20), 0.0f32);
        let target = |id, vp: Option<(i64, i64)>| Target {
            id,
            cells: vec![0],
            centroid: [1.0, 1.0],
            size_cells: 1,
            extent_m: RES,
            viewpoint: vp.map(|c| Viewpoint {
                cell: c,
                world: geom(20, 20).cell_center(c.0, c.1),
            }),
        };
        let targets = [
            target(0, Some((5, 0))),
            target(1, None),
            target(2, Some((0, 5))),
        ];
        let sensor = SensorSpec {
            beams: 8,
            max_range: 0.5,
            ..SensorSpec::default()
        };
        let scores =
            score_targets(&targets, &field, &map, &sensor, 2.0, &mut IgScratch::new()).unwrap();
        assert_eq!(
            scores.iter().map(|s| s.target).collect::<Vec<_>>(),
            vec![0, 1, 2]
        );
        assert!((scores[0].cost - 0.5).abs() < 1e-12);
        assert!(scores[0].ig > 0.0);
        assert_eq!(scores[0].utility, scores[0].ig - 2.0 * scores[0].cost);
        assert_eq!(scores[1].utility, f64::NEG_INFINITY);
        assert!(matches!(
            score_targets(&targets, &field, &map, &sensor, -1.0, &mut IgScratch::new()),
            Err(IgError::InvalidAlpha(_))
        ));
    }
}
