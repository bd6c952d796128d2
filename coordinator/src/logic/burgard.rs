//! Greedy sequential assignment with utility discounting: W. Burgard, M. Moors, C. Stachniss and
//! F. Schneider, "Coordinated multi-robot exploration", IEEE Transactions on Robotics 21(3),
//! 2005.
//!
//! Every target starts with utility = its information gain (bits). Repeatedly, among robots not
//! yet assigned, the pair (robot i, target j) with the largest `U_j − α·cost_ij` is fixed; then
//! every target t within sensor range `r` of j loses the part of its utility the robot at j is
//! expected to observe: `U_t ← U_t · (1 − P(d))` with the paper's linear overlap model
//! `P(d) = 1 − d / r` for `d < r` (so j itself drops to zero). Ties go to the lower robot index,
//! then the lower target index. A target may be chosen again once its utility is discounted (that
//! is how the method handles more robots than targets).

use super::costs::RoundTable;
use super::targets::{MergedTarget, dist};

/// Greedy assignment: for each row of `table`, `Some(column)` or `None` (nothing reachable).
///
/// `bonus[i]` is an optional (column, bits) the robot earns for keeping its previous target.
pub fn assign(
    table: &RoundTable,
    targets: &[MergedTarget],
    alpha: f64,
    sensor_range: f64,
    bonus: &[Option<(usize, f64)>],
) -> Vec<Option<usize>> {
    let n = table.robots.len();
    let m = table.cols();
    let mut utility: Vec<f64> = table.gains.clone();
    let mut result: Vec<Option<usize>> = vec![None; n];
    let mut done = vec![false; n];
    loop {
        let mut best: Option<(f64, usize, usize)> = None;
        for i in (0..n).filter(|&i| !done[i]) {
            for (j, &gain) in utility.iter().enumerate().take(m) {
                let c = table.path(i, j);
                if !c.is_finite() {
                    continue;
                }
                let keep = match bonus.get(i).copied().flatten() {
                    Some((bj, b)) if bj == j => b,
                    _ => 0.0,
                };
                let u = gain + keep - alpha * c;
                if best.is_none_or(|(bu, _, _)| u > bu) {
                    best = Some((u, i, j));
                }
            }
        }
        let Some((_, i, j)) = best else { break };
        result[i] = Some(j);
        done[i] = true;
        for (t, u) in utility.iter_mut().enumerate() {
            let d = dist(targets[j].centroid, targets[t].centroid);
            if d < sensor_range {
                *u *= d / sensor_range;
            }
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_core::fleet::RobotId;

    fn target(id: u32, c: [f64; 2], ig: f64) -> MergedTarget {
        MergedTarget {
            id,
            anchor: c,
            centroid: c,
            viewpoint: c,
            information_gain: ig,
            size: 1,
            reports: Vec::new(),
        }
    }

    #[test]
    fn discounting_spreads_robots_over_distant_targets() {
        // Two targets close together near both robots, one far away. Without discounting both
        // robots would go to the near cluster; with it the second robot prefers the far target.
        let targets = vec![
            target(0, [1.0, 0.0], 100.0),
            target(1, [1.5, 0.0], 100.0),
            target(2, [20.0, 0.0], 100.0),
        ];
        let table = RoundTable {
            robots: vec![RobotId(0), RobotId(1)],
            path_cost: vec![1.0, 1.5, 20.0, 1.0, 1.5, 20.0],
            gains: vec![100.0, 100.0, 100.0],
        };
        let a = assign(&table, &targets, 1.0, 8.0, &[None, None]);
        assert_eq!(a, vec![Some(0), Some(2)]);
    }

    #[test]
    fn more_robots_than_targets_share() {
        let targets = vec![target(0, [1.0, 0.0], 10.0)];
        let table = RoundTable {
            robots: vec![RobotId(0), RobotId(1)],
            path_cost: vec![1.0, 2.0],
            gains: vec![10.0],
        };
        assert_eq!(
            assign(&table, &targets, 1.0, 8.0, &[None, None]),
            vec![Some(0), Some(0)]
        );
    }

    #[test]
    fn unreachable_rows_stay_unassigned() {
        let targets = vec![target(0, [1.0, 0.0], 10.0)];
        let table = RoundTable {
            robots: vec![RobotId(0), RobotId(1)],
            path_cost: vec![1.0, f64::INFINITY],
            gains: vec![10.0],
        };
        assert_eq!(
            assign(&table, &targets, 1.0, 8.0, &[None, None]),
            vec![Some(0), None]
        );
    }
}
