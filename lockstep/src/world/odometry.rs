//! Wheel odometry with the error model of Siegwart, Nourbakhsh and Scaramuzza,
//! *Introduction to Autonomous Mobile Robots*, 2nd ed., MIT Press 2011, §5.2.4.
//!
//! Per step the true wheel travels `Δs_r = Δs + bΔθ/2`, `Δs_l = Δs − bΔθ/2` are measured with
//! independent zero-mean Gaussian errors whose variances are proportional to the distance each
//! wheel rolled: `Σ_Δ = diag(k_r·|Δs_r|, k_l·|Δs_l|)`. The measured travels are integrated into
//! the odometry pose (`Δs = (Δs_r + Δs_l)/2`, `Δθ = (Δs_r − Δs_l)/b`, exact arc), and the pose
//! covariance is propagated to first order with the book's Jacobians:
//! `Σ_p' = F_p Σ_p F_pᵀ + F_Δ Σ_Δ F_Δᵀ`.
//!
//! With `k_r = k_l = 0` the odometry pose equals the true pose.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

use cairn_core::geom::Pose2;

/// Error constants of the odometry model.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdometryConfig {
    /// Right-wheel error constant `k_r`: variance per metre rolled, m²/m (= metres).
    /// Default 1e-4 (a 1 m wheel travel has a 1 cm standard deviation).
    pub k_r: f64,
    /// Left-wheel error constant `k_l`, m²/m. Default 1e-4.
    pub k_l: f64,
}

impl Default for OdometryConfig {
    fn default() -> Self {
        Self {
            k_r: 1e-4,
            k_l: 1e-4,
        }
    }
}

impl OdometryConfig {
    pub(crate) fn validate(&self) -> Result<(), String> {
        for (name, value) in [("k_r", self.k_r), ("k_l", self.k_l)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!(
                    "odometry.{name} must be finite and >= 0 (got {value})"
                ));
            }
        }
        Ok(())
    }
}

/// What a robot's wheel odometry reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryReading {
    /// Integrated odometry pose, in the world frame (odometry starts at the true start pose).
    pub pose: Pose2,
    /// Covariance of `pose` as `(x, y, yaw)`, row-major, m², m·rad, rad².
    pub covariance: [[f64; 3]; 3],
    /// Total measured right-wheel travel, metres (signed sum).
    pub wheel_right: f64,
    /// Total measured left-wheel travel, metres (signed sum).
    pub wheel_left: f64,
}

/// One robot's odometry integrator.
#[derive(Debug, Clone)]
pub(crate) struct Odometer {
    reading: OdometryReading,
}

impl Odometer {
    pub(crate) fn new(start: Pose2) -> Self {
        Self {
            reading: OdometryReading {
                pose: start,
                covariance: [[0.0; 3]; 3],
                wheel_right: 0.0,
                wheel_left: 0.0,
            },
        }
    }

    pub(crate) fn reading(&self) -> &OdometryReading {
        &self.reading
    }

    /// Integrates one step whose true motion was an arc of length `ds` turning by `dtheta`.
    /// Always draws exactly two normal samples, so the stream stays aligned whatever the motion.
    pub(crate) fn integrate<R: Rng + ?Sized>(
        &mut self,
        config: &OdometryConfig,
        wheel_base: f64,
        ds: f64,
        dtheta: f64,
        rng: &mut R,
    ) {
        let half_b = 0.5 * wheel_base;
        let true_r = ds + half_b * dtheta;
        let true_l = ds - half_b * dtheta;
        let var_r = config.k_r * true_r.abs();
        let var_l = config.k_l * true_l.abs();
        let n_r: f64 = StandardNormal.sample(rng);
        let n_l: f64 = StandardNormal.sample(rng);
        let (sr, sl) = if var_r == 0.0 && var_l == 0.0 {
            // Keep the noiseless case bit-identical to the truth (no `+ 0.0 · n` rounding).
            (true_r, true_l)
        } else {
            (true_r + var_r.sqrt() * n_r, true_l + var_l.sqrt() * n_l)
        };
        let (mds, mdth) = if var_r == 0.0 && var_l == 0.0 {
            (ds, dtheta)
        } else {
            (0.5 * (sr + sl), (sr - sl) / wheel_base)
        };

        let prev = self.reading.pose;
        let heading = prev.yaw + 0.5 * mdth;
        let (s, c) = heading.sin_cos();
        // Jacobians of the update (Siegwart et al. §5.2.4) p' = p + [Δs cos(θ+Δθ/2), Δs sin(θ+Δθ/2), Δθ].
        let fp = [[1.0, 0.0, -mds * s], [0.0, 1.0, mds * c], [0.0, 0.0, 1.0]];
        let k = mds / (2.0 * wheel_base);
        let fd = [
            [0.5 * c - k * s, 0.5 * c + k * s],
            [0.5 * s + k * c, 0.5 * s - k * c],
            [1.0 / wheel_base, -1.0 / wheel_base],
        ];
        let sp = self.reading.covariance;
        let mut out = [[0.0; 3]; 3];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                let mut acc = 0.0;
                for a in 0..3 {
                    for b in 0..3 {
                        acc += fp[i][a] * sp[a][b] * fp[j][b];
                    }
                }
                acc += fd[i][0] * var_r * fd[j][0] + fd[i][1] * var_l * fd[j][1];
                *cell = acc;
            }
        }
        self.reading.covariance = out;
        self.reading.pose = prev.advance(mds, mdth);
        self.reading.wheel_right += sr;
        self.reading.wheel_left += sl;
    }
}
