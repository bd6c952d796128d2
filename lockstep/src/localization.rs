//! How well the agents knew where they were: the pose estimates against the world's true poses
//! (ATE and RPE, `cairn_slam::eval`). The merged map against the true map is
//! [`cairn_core::Grid::agreement`].

use cairn_core::Pose2;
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
