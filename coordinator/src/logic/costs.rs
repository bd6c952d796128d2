//! The robot × target table a round decides on: path costs (reported or estimated) and gains.

use cairn_core::fleet::{Bid, RobotId};

use super::targets::{MergedTarget, dist};

/// What the coordinator does with a target a robot did not report.
///
/// Robots bid only their top K targets, and a robot's map may lag its peers' by a few deltas, so
/// a target is often missing from some robots' bids.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnreportedCost {
    /// Path cost of the robot's own reported target nearest to it, plus the straight-line distance
    /// between the two viewpoints: the cost of going there via a place the robot can reach. It
    /// is an estimate, not a bound (the straight leg may be blocked); a robot with no finite
    /// report gets +∞.
    #[default]
    ViaNearestOwn,
    /// +∞: only robots that reported a target may get it.
    Forbidden,
}

/// Path costs and gains for one round, rows = robots (sorted by id), columns = merged targets.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundTable {
    /// The robots, sorted by id.
    pub robots: Vec<RobotId>,
    /// Row-major `robots.len() × gains.len()` path costs, metres; +∞ = forbidden.
    pub path_cost: Vec<f64>,
    /// Each target's information gain, bits.
    pub gains: Vec<f64>,
}

impl RoundTable {
    /// Number of targets (columns).
    pub fn cols(&self) -> usize {
        self.gains.len()
    }

    /// Path cost of row `i` to column `j`, metres.
    pub fn path(&self, i: usize, j: usize) -> f64 {
        self.path_cost[i * self.cols() + j]
    }
}

/// The index of the point `(xs[k], ys[k])` nearest to `q`, the first of equally near ones
/// (`None` without points). `d2` is scratch space of the same length.
fn nearest(xs: &[f64], ys: &[f64], d2: &mut [f64], q: [f64; 2]) -> Option<usize> {
    for ((d, x), y) in d2.iter_mut().zip(xs).zip(ys) {
        let (dx, dy) = (x - q[0], y - q[1]);
        *d = dx * dx + dy * dy;
    }
    // Four accumulators so the minimum is not one long dependency chain.
    let mut m = [f64::INFINITY; 4];
    let mut chunks = d2.chunks_exact(4);
    for c in &mut chunks {
        for (mi, v) in m.iter_mut().zip(c) {
            *mi = mi.min(*v);
        }
    }
    let mut min = m[0].min(m[1]).min(m[2].min(m[3]));
    for v in chunks.remainder() {
        min = min.min(*v);
    }
    d2.iter().position(|&v| v == min)
}

/// Builds the table for `bids` (sorted by robot) against `targets`.
pub fn build_table(
    bids: &[&Bid],
    targets: &[MergedTarget],
    unreported: UnreportedCost,
) -> RoundTable {
    let m = targets.len();
    let mut path_cost = Vec::with_capacity(bids.len() * m);
    for bid in bids {
        // The robot's own finite reports, for estimating the ones it did not make. The nearest
        // one to each unreported target is found by brute force in three branch-free passes
        // (squared distances, their minimum, its first position), which the compiler vectorises:
        // this table is the round's hot spot (robots × targets × own reports).
        let own: Vec<&cairn_core::fleet::BidTarget> = targets
            .iter()
            .filter_map(|t| t.report_of(bid.robot))
            .filter(|t| t.path_cost.is_finite())
            .collect();
        let ox: Vec<f64> = own.iter().map(|r| r.centroid[0]).collect();
        let oy: Vec<f64> = own.iter().map(|r| r.centroid[1]).collect();
        let mut d2 = vec![0.0f64; own.len()];
        for t in targets {
            let c = match t.report_of(bid.robot) {
                Some(r) => r.path_cost,
                None => match unreported {
                    UnreportedCost::Forbidden => f64::INFINITY,
                    // The first of equally near reports wins.
                    UnreportedCost::ViaNearestOwn => nearest(&ox, &oy, &mut d2, t.centroid)
                        .and_then(|k| own.get(k))
                        .map_or(f64::INFINITY, |r| {
                            r.path_cost + dist(r.viewpoint, t.viewpoint)
                        }),
                },
            };
            // Negative path costs are nonsense from a sender; treat them as free travel rather
            // than let them outweigh everything.
            path_cost.push(if c.is_nan() {
                f64::INFINITY
            } else {
                c.max(0.0)
            });
        }
    }
    RoundTable {
        robots: bids.iter().map(|b| b.robot).collect(),
        path_cost,
        gains: targets
            .iter()
            .map(|t| t.information_gain.max(0.0))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::super::targets::merge_targets;
    use super::*;
    use cairn_core::fleet::BidTarget;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn nearest_is_the_first_nearest(
            pts in prop::collection::vec((-20i32..20, -20i32..20), 0..70),
            q in (-60i32..60, -60i32..60),
        ) {
            // Integer lattices make ties common; the first of them must win.
            let xs: Vec<f64> = pts.iter().map(|p| f64::from(p.0)).collect();
            let ys: Vec<f64> = pts.iter().map(|p| f64::from(p.1)).collect();
            let q = [f64::from(q.0) * 0.5, f64::from(q.1) * 0.5];
            let mut want = None;
            let mut best = f64::INFINITY;
            for k in 0..xs.len() {
                let d = (xs[k] - q[0]).powi(2) + (ys[k] - q[1]).powi(2);
                if d < best {
                    best = d;
                    want = Some(k);
                }
            }
            let mut d2 = vec![0.0; xs.len()];
            prop_assert_eq!(nearest(&xs, &ys, &mut d2, q), want);
        }
    }

    fn t(local_id: u32, c: [f64; 2], cost: f64) -> BidTarget {
        BidTarget {
            local_id,
            centroid: c,
            viewpoint: c,
            size: 5,
            information_gain: 10.0,
            path_cost: cost,
            utility: 10.0 - cost,
        }
    }

    #[test]
    fn unreported_targets_are_estimated_or_forbidden() {
        let a = Bid {
            robot: RobotId(0),
            seen_round: 0,
            stamp: 0.0,
            position: [0.0, 0.0],
            targets: vec![t(0, [1.0, 0.0], 1.0)],
        };
        let b = Bid {
            robot: RobotId(1),
            seen_round: 0,
            stamp: 0.0,
            position: [0.0, 0.0],
            targets: vec![t(0, [4.0, 0.0], 2.0)],
        };
        let targets = merge_targets([&a, &b], 0.5, 10);
        let table = build_table(&[&a, &b], &targets, UnreportedCost::ViaNearestOwn);
        assert_eq!(table.path(0, 0), 1.0);
        assert_eq!(table.path(0, 1), 1.0 + 3.0);
        assert_eq!(table.path(1, 0), 2.0 + 3.0);
        let table = build_table(&[&a, &b], &targets, UnreportedCost::Forbidden);
        assert_eq!(table.path(0, 1), f64::INFINITY);
        assert_eq!(table.path(1, 1), 2.0);
    }
}
