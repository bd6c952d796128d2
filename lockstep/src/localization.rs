//! How well the agents knew where they were, and what their map says: the pose estimates
//! against the world's true poses (ATE and RPE, `cairn_slam::eval`), and the merged map's cells
//! against the true map.

use cairn_core::{Cell, Grid, Pose2};
use cairn_slam::eval::{self, Stamped};

/// Each robot's estimated and true poses at the same instants.
#[derive(Debug, Clone, Default)]
pub struct PoseLog {
    estimated: Vec<Vec<Stamped>>,
    truth: Vec<Vec<Stamped>>,
}

/// The figures of a [`PoseLog`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseErrors {
    /// ATE per robot (`NaN` with fewer than two samples), metres.
    pub ate_robots: Vec<f64>,
    /// ATE over all robots' samples (each robot aligned on its own), metres.
    pub ate: Option<f64>,
    /// RPE over all robots' consecutive samples, metres.
    pub rpe: Option<f64>,
}

impl PoseLog {
    /// An empty log of `robots` robots.
    pub fn new(robots: usize) -> Self {
        Self {
            estimated: vec![Vec::new(); robots],
            truth: vec![Vec::new(); robots],
        }
    }

    /// Robot `i`'s estimate (if it has one) and true pose at `t`.
    pub fn sample(&mut self, t: f64, i: usize, estimate: Option<Pose2>, truth: Pose2) {
        if let (Some(e), Some(es), Some(tr)) =
            (estimate, self.estimated.get_mut(i), self.truth.get_mut(i))
        {
            es.push(Stamped { t, pose: e });
            tr.push(Stamped { t, pose: truth });
        }
    }

    /// ATE and RPE, per robot and pooled.
    pub fn errors(&self) -> PoseErrors {
        let mut out = PoseErrors::default();
        let (mut ate_sq, mut ate_n, mut rpe_sq, mut rpe_n) = (0.0, 0usize, 0.0, 0usize);
        for (e, t) in self.estimated.iter().zip(&self.truth) {
            match eval::errors(e, t, 1e-6) {
                Some(r) => {
                    out.ate_robots.push(r.ate_rmse);
                    ate_sq += r.ate_rmse.powi(2) * r.matched as f64;
                    ate_n += r.matched;
                    let pairs = r.matched.saturating_sub(1);
                    rpe_sq += r.rpe_rmse.powi(2) * pairs as f64;
                    rpe_n += pairs;
                }
                None => out.ate_robots.push(f64::NAN),
            }
        }
        out.ate = (ate_n > 0).then(|| (ate_sq / ate_n as f64).sqrt());
        out.rpe = (rpe_n > 0).then(|| (rpe_sq / rpe_n as f64).sqrt());
        out
    }
}

/// The fraction of `map`'s known cells (free or occupied) whose class equals the true map's at
/// the cell's centre; cells outside the true map count as wrong. `None` if nothing is known.
pub fn map_accuracy(map: &Grid<Cell>, truth: &Grid<Cell>) -> Option<f64> {
    let g = map.geometry();
    let (mut known, mut right) = (0usize, 0usize);
    for y in 0..i64::from(map.height()) {
        for x in 0..i64::from(map.width()) {
            let c = *map.get(x, y).expect("within the grid");
            if c == Cell::Unknown {
                continue;
            }
            known += 1;
            let [wx, wy] = g.cell_center(x, y);
            let (tx, ty) = truth.geometry().world_to_cell(wx, wy);
            if truth.get(tx, ty) == Some(&c) {
                right += 1;
            }
        }
    }
    (known > 0).then(|| right as f64 / known as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_core::GridGeometry;

    #[test]
    fn exact_estimates_have_no_error_and_an_offset_one_is_measured() {
        let mut log = PoseLog::new(2);
        for k in 0..20 {
            let t = f64::from(k);
            let truth = Pose2::new(0.1 * t, 0.02 * t * t, 0.05 * t);
            log.sample(t, 0, Some(truth), truth);
            // Robot 1's estimate is off by 0.3 m on every other sample: not a rigid motion.
            let off = if k % 2 == 0 { 0.3 } else { 0.0 };
            log.sample(
                t,
                1,
                Some(Pose2::new(truth.x + off, truth.y, truth.yaw)),
                truth,
            );
        }
        let e = log.errors();
        assert!(e.ate_robots[0] < 1e-9, "{e:?}");
        assert!(e.ate_robots[1] > 0.1 && e.ate_robots[1] < 0.16, "{e:?}");
        let pooled = e.ate.expect("samples");
        assert!(
            pooled > e.ate_robots[0] && pooled < e.ate_robots[1],
            "{e:?}"
        );
        assert!(e.rpe.expect("pairs") > 0.2, "{e:?}");
    }

    #[test]
    fn map_accuracy_counts_known_cells_that_agree() {
        let geo = |res: f64| GridGeometry {
            width: 4,
            height: 1,
            resolution: res,
            origin: [0.0, 0.0],
        };
        let truth = Grid::from_vec(
            geo(1.0),
            vec![Cell::Free, Cell::Free, Cell::Occupied, Cell::Free],
        )
        .expect("4 cells");
        let map = Grid::from_vec(
            geo(1.0),
            vec![Cell::Free, Cell::Occupied, Cell::Occupied, Cell::Unknown],
        )
        .expect("4 cells");
        assert_eq!(map_accuracy(&map, &truth), Some(2.0 / 3.0));
        let unknown = Grid::filled(geo(1.0), Cell::Unknown);
        assert_eq!(map_accuracy(&unknown, &truth), None);
    }
}
