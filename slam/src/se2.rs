//! Rigid motions of the plane on [`Pose2`], through nalgebra's `Isometry2`, and the odometry
//! motion model's covariance.

use cairn_core::{Pose2, wrap_angle};
use nalgebra::{Isometry2, Matrix2x3, Matrix3, Vector2, Vector3};

/// The isometry that maps a frame-local point into the frame `p` is expressed in.
pub fn iso(p: Pose2) -> Isometry2<f64> {
    Isometry2::new(Vector2::new(p.x, p.y), p.yaw)
}

/// The pose of an isometry, yaw wrapped.
pub fn pose(i: &Isometry2<f64>) -> Pose2 {
    Pose2::wrapped(i.translation.x, i.translation.y, i.rotation.angle())
}

/// `a ⊕ b` ([`Pose2::compose`]).
pub fn compose(a: Pose2, b: Pose2) -> Pose2 {
    a.compose(b)
}

/// `a⁻¹ ⊕ b` ([`Pose2::between`]).
pub fn between(a: Pose2, b: Pose2) -> Pose2 {
    a.between(b)
}

/// `a⁻¹`.
pub fn inverse(a: Pose2) -> Pose2 {
    a.inverse()
}

/// A point given in frame `p`, in the frame `p` is given in ([`Pose2::transform`]).
#[inline]
pub fn transform(p: Pose2, point: [f64; 2]) -> [f64; 2] {
    p.transform(point)
}

/// Wheel odometry's error model for a differential drive (Siegwart, Nourbakhsh and Scaramuzza,
/// *Introduction to Autonomous Mobile Robots*, MIT Press, 2nd ed. 2011, §5.2.4): each wheel's
/// travel has a variance proportional to its length, `k·|Δs|`, independently per wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionModel {
    /// Variance per metre of the right wheel's travel, m²/m.
    pub k_r: f64,
    /// Variance per metre of the left wheel's travel, m²/m.
    pub k_l: f64,
    /// Distance between the wheels, metres.
    pub wheel_base: f64,
}

impl MotionModel {
    /// The covariance of a relative motion `delta` (the odometry increment, in the frame of the
    /// pose it starts from), propagated through the arc update's Jacobian with respect to the
    /// two wheels' travel: `F Σ_Δ Fᵀ`, `Σ_Δ = diag(k_r|Δs_r|, k_l|Δs_l|)`.
    pub fn covariance(&self, delta: Pose2) -> Matrix3<f64> {
        let ds = delta.x.hypot(delta.y).copysign(delta.x);
        let dth = delta.yaw;
        let b = self.wheel_base;
        let sr = ds + 0.5 * b * dth;
        let sl = ds - 0.5 * b * dth;
        let h = 0.5 * dth;
        let (s, c) = h.sin_cos();
        // ∂(x, y, θ)/∂(Δs, Δθ) at the start pose's frame, then ∂(Δs, Δθ)/∂(s_r, s_l).
        let f_motion = Matrix2x3::new(c, s, 0.0, -0.5 * ds * s, 0.5 * ds * c, 1.0).transpose();
        let f_wheels = nalgebra::Matrix2::new(0.5, 0.5, 1.0 / b, -1.0 / b);
        let f = f_motion * f_wheels;
        let sigma = nalgebra::Matrix2::new(self.k_r * sr.abs(), 0.0, 0.0, self.k_l * sl.abs());
        f * sigma * f.transpose()
    }
}

/// The residual of a relative-pose measurement `z` of `b` in `a`'s frame, in `z`'s frame:
/// `[R_zᵀ(R_aᵀ(t_b − t_a) − t_z); wrap(θ_b − θ_a − θ_z)]`, and its Jacobians with respect to
/// `a` and `b` (the sparse pose adjustment's edge, Konolige et al., "Efficient Sparse Pose
/// Adjustment for 2D Mapping", IROS 2010).
pub fn edge_residual(a: Pose2, b: Pose2, z: Pose2) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let (sa, ca) = a.yaw.sin_cos();
    let (sz, cz) = z.yaw.sin_cos();
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let local = [ca * dx + sa * dy, -sa * dx + ca * dy];
    let (ex, ey) = (local[0] - z.x, local[1] - z.y);
    let e = Vector3::new(
        cz * ex + sz * ey,
        -sz * ex + cz * ey,
        wrap_angle(b.yaw - a.yaw - z.yaw),
    );
    let rz = nalgebra::Matrix2::new(cz, sz, -sz, cz);
    let ra_t = nalgebra::Matrix2::new(ca, sa, -sa, ca);
    let d_ra_t = nalgebra::Matrix2::new(-sa, ca, -ca, -sa);
    let dtheta = rz * d_ra_t * Vector2::new(dx, dy);
    let dt = rz * ra_t;
    let mut ja = Matrix3::zeros();
    let mut jb = Matrix3::zeros();
    ja.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-dt));
    ja.fixed_view_mut::<2, 1>(0, 2).copy_from(&dtheta);
    ja[(2, 2)] = -1.0;
    jb.fixed_view_mut::<2, 2>(0, 0).copy_from(&dt);
    jb[(2, 2)] = 1.0;
    (e, ja, jb)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Pose2, b: Pose2) -> bool {
        (a.x - b.x).abs() < 1e-9
            && (a.y - b.y).abs() < 1e-9
            && wrap_angle(a.yaw - b.yaw).abs() < 1e-9
    }

    #[test]
    fn compose_between_and_the_isometries_agree() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let b = Pose2::new(-0.3, 0.4, -2.9);
        let ab = compose(a, b);
        assert!(close(ab, pose(&(iso(a) * iso(b)))));
        assert!(close(between(a, ab), b));
        assert!(close(compose(a, inverse(a)), Pose2::default()));
        let p = transform(a, [0.5, 0.25]);
        let q = iso(a) * nalgebra::Point2::new(0.5, 0.25);
        assert!((p[0] - q.x).abs() < 1e-12 && (p[1] - q.y).abs() < 1e-12);
    }

    #[test]
    fn edge_jacobians_match_finite_differences() {
        let a = Pose2::new(0.3, 1.1, 2.8);
        let b = Pose2::new(2.0, -0.5, -2.9);
        let z = Pose2::new(0.9, 0.2, 0.4);
        let (e0, ja, jb) = edge_residual(a, b, z);
        let h = 1e-6;
        for k in 0..3 {
            let bump = |p: Pose2| {
                let mut v = [p.x, p.y, p.yaw];
                v[k] += h;
                Pose2::new(v[0], v[1], v[2])
            };
            let da = (edge_residual(bump(a), b, z).0 - e0) / h;
            let db = (edge_residual(a, bump(b), z).0 - e0) / h;
            for r in 0..3 {
                assert!(
                    (da[r] - ja[(r, k)]).abs() < 1e-5,
                    "ja[{r},{k}] {} vs {}",
                    da[r],
                    ja[(r, k)]
                );
                assert!(
                    (db[r] - jb[(r, k)]).abs() < 1e-5,
                    "jb[{r},{k}] {} vs {}",
                    db[r],
                    jb[(r, k)]
                );
            }
        }
    }

    #[test]
    fn odometry_covariance_grows_with_travel_and_is_symmetric() {
        let m = MotionModel {
            k_r: 1e-3,
            k_l: 1e-3,
            wheel_base: 0.4,
        };
        let short = m.covariance(Pose2::new(0.1, 0.0, 0.0));
        let long = m.covariance(Pose2::new(1.0, 0.0, 0.2));
        assert!(long.trace() > short.trace());
        assert!((long - long.transpose()).norm() < 1e-15);
        assert!(m.covariance(Pose2::default()).norm() == 0.0);
        // Straight ahead: the forward variance is (k_r + k_l)/4 · Δs.
        assert!((short[(0, 0)] - (1e-3 + 1e-3) / 4.0 * 0.1).abs() < 1e-12);
    }
}
