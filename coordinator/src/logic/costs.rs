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

/// Builds the table for `bids` (sorted by robot) against `targets`.
pub fn build_table(
    bids: &[&Bid],
    targets: &[MergedTarget],
    unreported: UnreportedCost,
) -> RoundTable {
    let m = targets.len();
    let mut path_cost = Vec::with_capacity(bids.len() * m);
    for bid in bids {
        // The robot's own finite reports, for estimating the ones it did not make; kept as
        // flat coordinate arrays so the nearest-report search below is a tight loop over
        // squared distances (this table is the round's hot spot: robots × targets × reports).
        let own: Vec<&cairn_core::fleet::BidTarget> = targets
            .iter()
            .filter_map(|t| t.report_of(bid.robot))
            .filter(|t| t.path_cost.is_finite())
            .collect();
        let ox: Vec<f64> = own.iter().map(|r| r.centroid[0]).collect();
        let oy: Vec<f64> = own.iter().map(|r| r.centroid[1]).collect();
        for t in targets {
            let c = match t.report_of(bid.robot) {
                Some(r) => r.path_cost,
                None => match unreported {
                    UnreportedCost::Forbidden => f64::INFINITY,
                    UnreportedCost::ViaNearestOwn => {
                        let [tx, ty] = t.centroid;
                        let mut best = (f64::INFINITY, usize::MAX);
                        for (k, (x, y)) in ox.iter().zip(&oy).enumerate() {
                            let (dx, dy) = (x - tx, y - ty);
                            let d2 = dx * dx + dy * dy;
                            // Strictly smaller: the first of equally near reports wins.
                            if d2 < best.0 {
                                best = (d2, k);
                            }
                        }
                        own.get(best.1).map_or(f64::INFINITY, |r| {
                            r.path_cost + dist(r.viewpoint, t.viewpoint)
                        })
                    }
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
